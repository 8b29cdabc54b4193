//! Reading ASCII XYZ clouds: ours (columns named by the `.columns.json` sidecar, or in our
//! order when it is missing), files with a header line naming the columns, or plain `x y z`.

use super::Columns;
use crate::read::{bad, Cloud, CloudError};
use geom::DVec3;
use std::path::Path;

/// The column layout of `path`: its sidecar, else a header line, else ours when the rows have
/// our column count, else `x y z` only.
fn layout(path: &Path, first_row: Option<&[&str]>) -> Result<(Vec<String>, bool), CloudError> {
    let side = Columns::path_for(path);
    if side.exists() {
        let text = std::fs::read(&side).map_err(|e| bad(&side, e))?;
        let c: Columns = serde_json::from_slice(&text)
            .map_err(|e| bad(&side, format!("not a columns file: {e}")))?;
        return Ok((c.columns.into_iter().map(|c| c.name).collect(), false));
    }
    let Some(row) = first_row else {
        return Ok((vec![], false));
    };
    if row.iter().any(|v| v.parse::<f64>().is_err()) {
        return Ok((row.iter().map(|s| s.to_string()).collect(), true));
    }
    let names = if row.len() == super::COLUMNS.len() {
        super::COLUMNS.iter().map(|(n, _)| n.to_string()).collect()
    } else {
        vec!["x".into(), "y".into(), "z".into()]
    };
    Ok((names, false))
}

/// Reads an ASCII cloud.
pub fn read_cloud(path: &Path) -> Result<Cloud, CloudError> {
    let text = std::fs::read_to_string(path).map_err(|e| bad(path, e))?;
    let mut c = Cloud {
        path: path.display().to_string(),
        ..Default::default()
    };
    let is_data = |l: &&str| !l.trim().is_empty() && !l.starts_with('#') && !l.starts_with("//");
    let first: Option<Vec<&str>> = text
        .lines()
        .find(is_data)
        .map(|l| l.split_whitespace().collect());
    let (header, header_line) = layout(path, first.as_deref())?;
    let col_of = |name: &str| header.iter().position(|h| h == name);
    let (c1, c2, c3, lab, ins) = (
        col_of("class_l1"),
        col_of("class_l2"),
        col_of("class_l3"),
        col_of("label"),
        col_of("instance"),
    );
    let mut skip_header = header_line;
    for (ln, line) in text.lines().enumerate() {
        if !is_data(&line) {
            continue;
        }
        if skip_header {
            skip_header = false;
            continue;
        }
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|v| v.parse())
            .collect::<Result<_, _>>()
            .map_err(|_| bad(path, format!("line {}: not numbers", ln + 1)))?;
        if v.len() < 3 {
            return Err(bad(path, format!("line {}: needs x y z", ln + 1)));
        }
        if c.xyz.is_empty() {
            c.origin = DVec3::new(v[0].round(), v[1].round(), v[2].round());
        }
        c.xyz.push([
            (v[0] - c.origin.x) as f32,
            (v[1] - c.origin.y) as f32,
            (v[2] - c.origin.z) as f32,
        ]);
        let get = |i: Option<usize>| i.and_then(|i| v.get(i)).map_or(0, |x| *x as u32);
        c.classes
            .push([get(c1) as u16, get(c2.or(lab)) as u16, get(c3) as u16]);
        c.instance.push(get(ins));
    }
    c.has_taxonomy = c1.is_some();
    Ok(c)
}
