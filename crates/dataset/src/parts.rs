//! Data sets in parts: each finished plant leaves `parts/plant_NNN.json` (its record, its
//! scenes with every file's size and SHA-256, its class counts), and `parts/request.json`
//! holds the request, so tasks can share the plants (`--task K --tasks N`), a run can resume,
//! and `dataset merge` writes the split files, `classes.json` and `dataset.json`.

use crate::error::os;
use crate::{DatasetError, FileRecord, PlantRecord, Request, Result, SceneRecord, SplitCounts};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The folder of the part manifests.
pub const PARTS_DIR: &str = "parts";

/// `parts/plant_NNN.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlantPart {
    /// The plant's position in the request.
    pub index: usize,
    /// The plant.
    pub plant: PlantRecord,
    /// Its scenes, in scan order.
    pub scenes: Vec<SceneRecord>,
    /// Its points per class index, per level.
    pub counts: [Vec<SplitCounts>; 3],
    /// Points of single-point objects left out of S3DIS annotation files.
    pub single_points: u64,
    /// Its points sampled for the diversity measure ([`crate::diversity`]).
    #[serde(default)]
    pub sample: Option<FileRecord>,
}

impl PlantPart {
    /// Path of plant `index`'s part under `out`.
    pub fn path(out: &Path, index: usize) -> PathBuf {
        out.join(PARTS_DIR).join(format!("plant_{index:03}.json"))
    }
    /// Writes it (atomically), after its files.
    pub fn write(&self, out: &Path) -> Result<()> {
        io::write_json(&Self::path(out, self.index), self)?;
        Ok(())
    }
    /// Plant `index`'s part if it and every file it names are whole, else why not.
    pub fn check(out: &Path, index: usize) -> std::result::Result<PlantPart, String> {
        let path = Self::path(out, index);
        let text =
            std::fs::read_to_string(&path).map_err(|_| "missing (no part manifest)".to_string())?;
        let part: PlantPart =
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        let files = part
            .scenes
            .iter()
            .flat_map(|s| &s.files)
            .chain(part.plant.model.iter())
            .chain(part.sample.iter())
            .chain(std::iter::once(&part.plant.labels));
        for f in files {
            check_file(out, f)?;
        }
        Ok(part)
    }
}

/// Whether `f` under `out` has its recorded size and SHA-256.
fn check_file(out: &Path, f: &FileRecord) -> std::result::Result<(), String> {
    let p = out.join(&f.path);
    let meta = std::fs::metadata(&p).map_err(|_| format!("{} is missing", f.path))?;
    if meta.len() != f.bytes {
        return Err(format!(
            "{} has {} bytes, its part manifest says {} (truncated or damaged)",
            f.path,
            meta.len(),
            f.bytes
        ));
    }
    if io::sha256_file(&p).map_err(|e| e.to_string())? != f.sha256 {
        return Err(format!("{} does not match its SHA-256 (damaged)", f.path));
    }
    Ok(())
}

/// `parts/request.json`: the request every task of a data set shares.
pub fn request_path(out: &Path) -> PathBuf {
    out.join(PARTS_DIR).join("request.json")
}

/// Reads a data set folder's request.
pub fn read_request(out: &Path) -> Result<Request> {
    let p = request_path(out);
    let text = std::fs::read_to_string(&p).map_err(|_| {
        DatasetError::Invalid(format!(
            "{}: no request; is {} a folder written by `bim2scan dataset`?",
            p.display(),
            out.display()
        ))
    })?;
    serde_json::from_str(&text).map_err(|e| DatasetError::Invalid(format!("{}: {e}", p.display())))
}

/// Records `req` in `out`, or checks that the folder's request is the same.
pub fn claim(out: &Path, req: &Request) -> Result<()> {
    let p = request_path(out);
    if p.exists() {
        let theirs = read_request(out)?;
        if &theirs != req {
            return Err(DatasetError::Invalid(format!(
                "{}: this folder holds another data set (its parts/request.json differs); give a new folder",
                out.display()
            )));
        }
        return Ok(());
    }
    std::fs::create_dir_all(out.join(PARTS_DIR)).map_err(os(out))?;
    io::write_json(&p, req)?;
    Ok(())
}
