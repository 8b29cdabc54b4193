//! Reading point clouds into memory for evaluation and viewing: [`read_cloud`] picks the
//! format's reader by extension (`las::reader`, `ply::reader`, `xyz::reader`, `e57::reader`),
//! the counterparts of the writers. Files of other tools are read too (x, y, z at least).

use geom::DVec3;
use std::path::Path;

/// A cloud in memory: f32 coordinates relative to `origin`, plus labels.
#[derive(Clone, Debug, Default)]
pub struct Cloud {
    /// Path read.
    pub path: String,
    /// Local origin (world).
    pub origin: DVec3,
    /// Coordinates relative to `origin`.
    pub xyz: Vec<[f32; 3]>,
    /// Classes (L1, L2, L3); zeros when the file has none.
    pub classes: Vec<[u16; 3]>,
    /// Instance ids; zeros when the file has none.
    pub instance: Vec<u32>,
    /// True when the file carried bim2scan's class_l1..3 extra bytes (else `classes[1]` = LAS classification).
    pub has_taxonomy: bool,
}

impl Cloud {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.xyz.len()
    }
    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.xyz.is_empty()
    }
    /// World position of point `i`.
    pub fn world(&self, i: usize) -> DVec3 {
        let p = self.xyz[i];
        self.origin + DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
    }
}

/// Errors reading clouds.
#[derive(Debug, thiserror::Error)]
pub enum CloudError {
    /// Unreadable or malformed.
    #[error("{path}: {message}")]
    Bad {
        /// File.
        path: String,
        /// What is wrong.
        message: String,
    },
}

pub(crate) fn bad(path: &Path, m: impl std::fmt::Display) -> CloudError {
    CloudError::Bad {
        path: path.display().to_string(),
        message: m.to_string(),
    }
}

/// Reads a cloud by extension: .las/.laz, .ply (binary little endian, ours or any with x y z), .xyz/.txt.
pub fn read_cloud(path: &Path) -> Result<Cloud, CloudError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match crate::Format::from_extension(&ext) {
        Some(f) => (f.entry().read)(path),
        None => {
            let known: Vec<&str> = crate::FORMATS.iter().map(|f| f.extension).collect();
            Err(bad(
                path,
                format!("unsupported cloud format '{ext}' ({})", known.join(", ")),
            ))
        }
    }
}
