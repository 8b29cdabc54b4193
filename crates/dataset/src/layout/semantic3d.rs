//! Semantic3D: one flat folder of `<scene>.txt` (`x y z intensity r g b`, coordinates centred
//! on the scene, intensity 0–2047 so that float16 parsers read it exactly) and `<scene>.labels`
//! (one label per line, 0 = unlabelled, classes 1..K). Loaders take a `.txt` with a `.labels`
//! beside it as training data and one without as test data, so the test scenes' labels go to
//! `test-labels/` (ground truth for scoring, outside the folder the loaders glob).

use super::{push_grey_rgb, push_mm, push_u64, put_in_place, write_lines, Writer, Written};
use crate::error::os;
use crate::scene::grey;
use crate::{FileRecord, Result, SceneData, Split};

/// Writes `<scene>.labels` then `<scene>.txt` into place.
pub(super) fn write(w: &Writer, s: &SceneData, split: Split) -> Result<Written> {
    let dir = w.work_dir(&s.name)?;
    let offset = s.rounded_centre();
    let labels = dir.join(format!("{}.labels", s.name));
    write_labels(&labels, &s.segment[w.level as usize - 1])?;
    let txt = dir.join(format!("{}.txt", s.name));
    write_points(&txt, s, offset)?;
    let labels_rel = match split {
        Split::Test => format!("test-labels/{}.labels", s.name),
        _ => format!("{}.labels", s.name),
    };
    let txt_rel = format!("{}.txt", s.name);
    put_in_place(&labels, &w.root.join(&labels_rel))?;
    put_in_place(&txt, &w.root.join(&txt_rel))?;
    std::fs::remove_dir(&dir).map_err(os(&dir))?;
    Ok(Written {
        files: vec![
            FileRecord::of(&w.root, &txt_rel)?,
            FileRecord::of(&w.root, &labels_rel)?,
        ],
        path: txt_rel,
        offset,
    })
}

fn write_labels(path: &std::path::Path, segment: &[i32]) -> Result<()> {
    write_lines(path, 0..segment.len(), |buf, i| {
        push_u64(buf, (segment[i] + 1).max(0) as u64)
    })
}

fn write_points(path: &std::path::Path, s: &SceneData, offset: [f64; 3]) -> Result<()> {
    write_lines(path, 0..s.len(), |buf, i| {
        let p = s.point(i);
        for k in 0..3 {
            push_mm(buf, p[k] - offset[k]);
            buf.push(b' ');
        }
        push_u64(buf, (s.intensity[i] >> 5) as u64);
        push_grey_rgb(buf, grey(s.intensity[i]));
    })
}
