//! ASCII XYZ: the writer and the reader side by side.
//!
//! The file has no header line (Open3D reads none, CloudCompare takes a header's unknown
//! names as colours): one point per line, the columns of [`COLUMNS`], separated by one space,
//! the integer columns written as `12.0` (CloudCompare's column guess takes three integer
//! columns within 0–255 for red, green and blue, but keeps decimal numbers as scalar fields).
//! Beside `cloud.xyz` the writer puts `cloud.xyz.columns.json` ([`Columns`]), naming them;
//! the reader follows it, and reads files without it (ours of that order, or plain `x y z`).

pub mod reader;
pub mod writer;

use serde::{Deserialize, Serialize};

/// One column of an XYZ file.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Column {
    /// Name (as the LAS extra byte / PLY property).
    pub name: String,
    /// What it holds.
    pub description: String,
}

/// The sidecar `<file>.columns.json`: the file's columns in order.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Columns {
    /// Format tag.
    pub format: String,
    /// Columns, left to right.
    pub columns: Vec<Column>,
}

/// Names and meanings of the columns bim2scan writes, in order.
pub const COLUMNS: &[(&str, &str)] = &[
    ("x", "world X (m)"),
    ("y", "world Y (m)"),
    ("z", "world Z (m)"),
    ("intensity", "return intensity, 0-65535"),
    ("label", "class id of the taxonomy's label level"),
    ("instance", "element instance id (labels.json), 0 = none"),
    ("class_l1", "class id, level 1"),
    ("class_l2", "class id, level 2"),
    ("class_l3", "class id, level 3"),
];

impl Columns {
    /// The columns bim2scan writes.
    pub fn ours() -> Columns {
        Columns {
            format: "bim2scan xyz 1".into(),
            columns: COLUMNS
                .iter()
                .map(|(n, d)| Column {
                    name: n.to_string(),
                    description: d.to_string(),
                })
                .collect(),
        }
    }

    /// The sidecar path of `xyz`.
    pub fn path_for(xyz: &std::path::Path) -> std::path::PathBuf {
        let mut s = xyz.as_os_str().to_owned();
        s.push(".columns.json");
        s.into()
    }

    /// Index of column `name`.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c.name == name)
    }
}
