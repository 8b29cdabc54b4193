//! The layouts, one module each. A scene is written into the work folder and renamed into
//! place whole (folder or file by file, labels before points), so a loader never sees half a
//! scene; [`Writer::finish`] writes the files that list every scene.

mod pointcept;
mod s3dis;
mod semantic3d;

pub(crate) use s3dis::area as area_of;

use crate::error::os;
use crate::{ClassMap, FileRecord, Layout, Result, SceneData, Split};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes scenes in one layout.
pub(crate) struct Writer {
    pub(crate) root: PathBuf,
    pub(crate) work: PathBuf,
    pub(crate) layout: Layout,
    pub(crate) level: u8,
    pub(crate) classes: ClassMap,
    /// Scene paths (relative to the root) per split, in writing order.
    pub(crate) listed: [Vec<String>; 3],
    /// Scene names per split (S3DIS areas).
    pub(crate) names: [Vec<String>; 3],
    /// Points left out of S3DIS annotation files (instances of a single point).
    pub(crate) single_points: u64,
}

/// What one scene wrote.
pub(crate) struct Written {
    /// The scene's path as the split files list it.
    pub(crate) path: String,
    pub(crate) files: Vec<FileRecord>,
    pub(crate) offset: [f64; 3],
}

impl Writer {
    pub(crate) fn new(
        root: &Path,
        work: &Path,
        layout: Layout,
        level: u8,
        classes: ClassMap,
    ) -> Writer {
        Writer {
            root: root.into(),
            work: work.into(),
            layout,
            level,
            classes,
            listed: Default::default(),
            names: Default::default(),
            single_points: 0,
        }
    }

    /// Writes `scene` of `split`.
    pub(crate) fn scene(&mut self, scene: &SceneData, split: Split) -> Result<Written> {
        let written = match self.layout {
            Layout::Pointcept => pointcept::write(self, scene, split)?,
            Layout::S3dis => s3dis::write(self, scene, split)?,
            Layout::Semantic3d => semantic3d::write(self, scene, split)?,
        };
        self.list(split, &written.path, &scene.name);
        Ok(written)
    }

    /// Lists a written scene in its split (and S3DIS area).
    pub(crate) fn list(&mut self, split: Split, path: &str, name: &str) {
        self.listed[split.index()].push(path.to_string());
        self.names[split.index()].push(name.to_string());
    }

    /// Writes `splits/<split>.json` (scene paths relative to the root, as Pointcept's JSON
    /// split files) and the layout's own lists; returns their records.
    pub(crate) fn finish(&mut self) -> Result<Vec<FileRecord>> {
        let mut files = Vec::new();
        for split in Split::ALL {
            let rel = format!("splits/{}.json", split.name());
            let json = serde_json::to_vec_pretty(&self.listed[split.index()])
                .expect("a list of strings serializes");
            io::write_atomic(&self.root.join(&rel), &json)?;
            files.push(FileRecord::of(&self.root, &rel)?);
        }
        if self.layout == Layout::S3dis {
            files.extend(s3dis::alignment_files(self)?);
        }
        Ok(files)
    }

    /// A fresh folder in the work area for `name`.
    fn work_dir(&self, name: &str) -> Result<PathBuf> {
        let d = self.work.join(format!("scene-{name}"));
        if d.exists() {
            std::fs::remove_dir_all(&d).map_err(os(&d))?;
        }
        std::fs::create_dir_all(&d).map_err(os(&d))?;
        Ok(d)
    }
}

/// Renames the finished scene folder `dir` to `rel` under the root and records its files.
fn place_scene_dir(w: &Writer, dir: &Path, rel: String) -> Result<Written> {
    put_in_place(dir, &w.root.join(&rel))?;
    Ok(Written {
        files: records_under(&w.root, &rel)?,
        path: rel,
        offset: [0.0; 3],
    })
}

/// Moves a finished file or folder into the data set.
pub(crate) fn move_into(from: &Path, to: &Path) -> Result<()> {
    put_in_place(from, to)
}

/// Renames `from` to `to`, making `to`'s parent.
fn put_in_place(from: &Path, to: &Path) -> Result<()> {
    if let Some(p) = to.parent() {
        std::fs::create_dir_all(p).map_err(os(p))?;
    }
    // A scene made again (--resume) replaces the damaged one.
    if from.is_dir() && to.is_dir() {
        std::fs::remove_dir_all(to).map_err(os(to))?;
    }
    std::fs::rename(from, to).map_err(os(to))
}

/// Records every file under `root/rel_dir`, sorted by path.
fn records_under(root: &Path, rel_dir: &str) -> Result<Vec<FileRecord>> {
    let dir = root.join(rel_dir);
    let mut out = Vec::new();
    let mut stack = vec![(dir, rel_dir.to_string())];
    while let Some((d, rel)) = stack.pop() {
        for e in std::fs::read_dir(&d).map_err(os(&d))? {
            let e = e.map_err(os(&d))?;
            let name = e.file_name().to_string_lossy().to_string();
            let r = format!("{rel}/{name}");
            if e.path().is_dir() {
                stack.push((e.path(), r));
            } else {
                out.push(FileRecord::of(root, &r)?);
            }
        }
    }
    out.sort_by(|a, b| a.path.cmp(&b.path));
    Ok(out)
}

/// A buffered text file.
fn text_file(path: &Path) -> Result<std::io::BufWriter<std::fs::File>> {
    let f = std::fs::File::create(path).map_err(os(path))?;
    Ok(std::io::BufWriter::with_capacity(1 << 20, f))
}

/// Appends `v` with three decimals (millimetres), as `%.3f` does, without float formatting.
fn push_mm(out: &mut Vec<u8>, v: f64) {
    let mm = (v * 1000.0).round() as i64;
    if mm < 0 {
        out.push(b'-');
    }
    let a = mm.unsigned_abs();
    push_u64(out, a / 1000);
    out.push(b'.');
    let f = a % 1000;
    out.extend_from_slice(&[
        b'0' + (f / 100) as u8,
        b'0' + (f / 10 % 10) as u8,
        b'0' + (f % 10) as u8,
    ]);
}

/// Appends a decimal integer.
fn push_u64(out: &mut Vec<u8>, mut v: u64) {
    let mut buf = [0u8; 20];
    let mut i = buf.len();
    loop {
        i -= 1;
        buf[i] = b'0' + (v % 10) as u8;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    out.extend_from_slice(&buf[i..]);
}

/// Writes one text line per row of `rows`, each made by `line` into the buffer.
fn write_lines(
    path: &Path,
    rows: impl IntoIterator<Item = usize>,
    mut line: impl FnMut(&mut Vec<u8>, usize),
) -> Result<()> {
    let mut f = text_file(path)?;
    let mut buf = Vec::with_capacity(1 << 17);
    for i in rows {
        line(&mut buf, i);
        buf.push(b'\n');
        flush_if_full(&mut f, &mut buf, path)?;
    }
    f.write_all(&buf).map_err(os(path))?;
    f.flush().map_err(os(path))
}

/// Appends `g g g` (an intensity grey as r g b), each after a space.
fn push_grey_rgb(buf: &mut Vec<u8>, g: u8) {
    for _ in 0..3 {
        buf.push(b' ');
        push_u64(buf, g as u64);
    }
}

/// Flushes a line buffer into `w` when it is large.
fn flush_if_full(w: &mut impl Write, buf: &mut Vec<u8>, path: &Path) -> Result<()> {
    if buf.len() >= 1 << 16 {
        w.write_all(buf).map_err(os(path))?;
        buf.clear();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn millimetres_print_as_printf_does() {
        for v in [0.0, 1.2345, -0.0004, -0.0006, -12.5, 123456.789, 0.9995] {
            let mut b = Vec::new();
            push_mm(&mut b, v);
            let want = format!("{:.3}", (v * 1000.0f64).round() / 1000.0);
            let want = if want == "-0.000" {
                "0.000".to_string()
            } else {
                want
            };
            assert_eq!(String::from_utf8(b).unwrap(), want, "{v}");
        }
    }
}
