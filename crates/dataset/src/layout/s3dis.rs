//! S3DIS: `Area_k/<scene>/<scene>.txt` (every point) and `Area_k/<scene>/Annotations/<class>_<n>.txt`
//! (one file per object, exactly `x y z r g b`, r g b = intensity as grey, at least 2 points),
//! plus `Area_k/Area_k_alignmentAngle.txt` listing the area's scenes. Areas are the splits:
//! Area_1 = train, Area_2 = val, Area_3 = test (each needs ≥ 2 scenes, as Pointcept's
//! preprocessing reads the alignment file as rows). Unlabelled points are only in
//! `<scene>.txt`: S3DIS has no ignore class.

use super::{place_scene_dir, push_grey_rgb, push_mm, write_lines, Writer, Written};
use crate::error::os;
use crate::scene::grey;
use crate::{FileRecord, Result, SceneData, Split};
use std::collections::BTreeMap;
use std::path::Path;

/// The area folder of a split.
pub(crate) fn area(split: Split) -> String {
    format!("Area_{}", split.index() + 1)
}

/// Writes one scene folder and renames it into its area.
pub(super) fn write(w: &mut Writer, s: &SceneData, split: Split) -> Result<Written> {
    let dir = w.work_dir(&s.name)?;
    let all: Vec<usize> = (0..s.len()).collect();
    write_rows(&dir.join(format!("{}.txt", s.name)), s, &all)?;
    let ann = dir.join("Annotations");
    std::fs::create_dir_all(&ann).map_err(os(&ann))?;
    for (file, rows) in objects(w, s) {
        if rows.len() < 2 {
            w.single_points += rows.len() as u64;
            continue;
        }
        write_rows(&ann.join(format!("{file}.txt")), s, &rows)?;
    }
    place_scene_dir(w, &dir, format!("{}/{}", area(split), s.name))
}

/// The labelled points grouped by object, named `<class>_<n>` (n = 1.. per class, in order
/// of the instance ids).
fn objects(w: &Writer, s: &SceneData) -> Vec<(String, Vec<usize>)> {
    let seg = &s.segment[w.level as usize - 1];
    let mut groups: BTreeMap<(i32, i32), Vec<usize>> = BTreeMap::new();
    for i in 0..s.len() {
        if seg[i] >= 0 {
            groups.entry((seg[i], s.instance[i])).or_default().push(i);
        }
    }
    let mut n_of_class: BTreeMap<i32, usize> = BTreeMap::new();
    groups
        .into_iter()
        .map(|((class, _), rows)| {
            let n = n_of_class.entry(class).or_default();
            *n += 1;
            (
                format!("{}_{}", w.classes.s3dis_name(w.level, class), n),
                rows,
            )
        })
        .collect()
}

fn write_rows(path: &Path, s: &SceneData, rows: &[usize]) -> Result<()> {
    write_lines(path, rows.iter().copied(), |buf, i| {
        let p = s.point(i);
        for (k, v) in p.into_iter().enumerate() {
            if k > 0 {
                buf.push(b' ');
            }
            push_mm(buf, v);
        }
        push_grey_rgb(buf, grey(s.intensity[i]));
    })
}

/// `Area_k/Area_k_alignmentAngle.txt` for every area with scenes (angle 0: scans are in
/// world coordinates).
pub(super) fn alignment_files(w: &Writer) -> Result<Vec<FileRecord>> {
    let mut out = Vec::new();
    for split in Split::ALL {
        let names = &w.names[split.index()];
        if names.is_empty() {
            continue;
        }
        let a = area(split);
        let mut text = format!(
            "## Global alignment angle per disjoint space in {a} ##\n## Disjoint Space Name Global Alignment Angle ##\n"
        );
        for n in names {
            text.push_str(&format!("{n} 0\n"));
        }
        let rel = format!("{a}/{a}_alignmentAngle.txt");
        io::write_atomic(&w.root.join(&rel), text.as_bytes())?;
        out.push(FileRecord::of(&w.root, &rel)?);
    }
    Ok(out)
}
