use crate::IoError;
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// A file written under a temporary name and renamed on [`AtomicFile::commit`].
/// Dropping it uncommitted deletes the temporary file.
pub struct AtomicFile {
    tmp: PathBuf,
    dest: PathBuf,
    w: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Creates the temporary file beside `dest`.
    pub fn create(dest: &Path) -> Result<Self, IoError> {
        let name = dest
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_else(|| "out".into());
        let tmp = dest.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
        let write_err = |e| IoError::Write {
            path: dest.into(),
            source: e,
        };
        // A missing output folder is made, as a user naming `out/plant.ifc` expects.
        if let Some(dir) = dest.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(write_err)?;
        }
        let f = File::create(&tmp).map_err(write_err)?;
        Ok(AtomicFile {
            tmp,
            dest: dest.into(),
            w: Some(BufWriter::with_capacity(1 << 20, f)),
        })
    }
    /// Destination path.
    pub fn dest(&self) -> &Path {
        &self.dest
    }
    fn err(&self, e: std::io::Error) -> IoError {
        IoError::Write {
            path: self.dest.clone(),
            source: e,
        }
    }
    /// Appends bytes.
    pub fn write_all(&mut self, b: &[u8]) -> Result<(), IoError> {
        let r = self
            .w
            .as_mut()
            .expect("writer present until commit")
            .write_all(b);
        r.map_err(|e| self.err(e))
    }
    /// Overwrites bytes at `offset` (flushing first), then returns to the end.
    pub fn write_at(&mut self, offset: u64, b: &[u8]) -> Result<(), IoError> {
        let w = self.w.as_mut().expect("writer present until commit");
        let r = (|| {
            w.flush()?;
            let f = w.get_mut();
            f.seek(SeekFrom::Start(offset))?;
            f.write_all(b)?;
            f.seek(SeekFrom::End(0))?;
            Ok(())
        })();
        r.map_err(|e| self.err(e))
    }
    /// Flushes and renames to the destination. Readers and interrupted runs never see a partial
    /// file. The data is synced to disk first only when `BIM2SCAN_FSYNC=1` (durability across
    /// an operating-system crash costs ≈ 3 s per GB on this machine's disk, more than
    /// encoding the points).
    pub fn commit(mut self) -> Result<PathBuf, IoError> {
        let w = self.w.take().expect("writer present until commit");
        let f = w.into_inner().map_err(|e| IoError::Write {
            path: self.dest.clone(),
            source: e.into_error(),
        })?;
        if std::env::var_os("BIM2SCAN_FSYNC").is_some_and(|v| v == "1") {
            f.sync_all().map_err(|e| self.err(e))?;
        }
        drop(f);
        std::fs::rename(&self.tmp, &self.dest).map_err(|e| self.err(e))?;
        Ok(self.dest.clone())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.w.is_some() {
            self.w = None;
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.w
            .as_mut()
            .expect("writer present until commit")
            .write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.w
            .as_mut()
            .expect("writer present until commit")
            .flush()
    }
}

impl Seek for AtomicFile {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.w
            .as_mut()
            .expect("writer present until commit")
            .seek(pos)
    }
}

/// Writes `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes)?;
    f.commit()?;
    Ok(())
}
