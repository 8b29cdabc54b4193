//! Reading ASCII XYZ clouds (ours with the header line, or plain `x y z …`).

use crate::read::{bad, Cloud, CloudError};
use geom::DVec3;
use std::path::Path;

/// Reads an ASCII cloud: `x y z` and, after a header line naming them, our label columns.
pub fn read_cloud(path: &Path) -> Result<Cloud, CloudError> {
    let text = std::fs::read_to_string(path).map_err(|e| bad(path, e))?;
    let mut c = Cloud {
        path: path.display().to_string(),
        ..Default::default()
    };
    let mut header: Vec<String> = vec![];
    let mut first = true;
    for (ln, line) in text.lines().enumerate() {
        let t: Vec<&str> = line.split_whitespace().collect();
        if t.is_empty() || line.starts_with('#') || line.starts_with("//") {
            continue;
        }
        let nums: Option<Vec<f64>> = t.iter().map(|v| v.parse().ok()).collect();
        let Some(v) = nums else {
            if first {
                header = t.iter().map(|s| s.to_string()).collect();
                first = false;
                continue;
            }
            return Err(bad(path, format!("line {}: not numbers", ln + 1)));
        };
        first = false;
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
        let col = |name: &str| {
            header
                .iter()
                .position(|h| h == name)
                .and_then(|i| v.get(i))
                .map(|x| *x as u32)
                .unwrap_or(0)
        };
        c.classes.push([
            col("class_l1") as u16,
            if header.is_empty() {
                0
            } else {
                col("class_l2").max(if header.iter().any(|h| h == "class_l2") {
                    0
                } else {
                    col("label")
                }) as u16
            },
            col("class_l3") as u16,
        ]);
        c.instance.push(col("instance"));
    }
    c.has_taxonomy = header.iter().any(|h| h == "class_l1");
    Ok(c)
}
