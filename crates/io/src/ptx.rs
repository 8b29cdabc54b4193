//! PTX (Leica Cyclone's gridded ASCII export) in: every scan of a file with its grid and pose.
//!
//! A scan is a header of ten lines — columns, rows, the scanner's position, its three axes,
//! and the 4 × 4 registration matrix (row vectors: the last row is the translation) — then
//! `columns × rows` lines `x y z intensity [r g b]` in the scanner's frame, column by column
//! (a column is one vertical sweep: its rows are the cells along a mirror line). A point at
//! exactly 0 0 0 is a pulse without a return. Several scans follow each other in one file.

use crate::read::{bad, CloudError, ScannerScan};
use geom::{DMat3, DQuat, DVec3};
use std::io::BufRead;
use std::path::Path;

/// Every scan of the PTX file `path`, in the scanner's frame with the registration as pose.
pub fn read_scans(path: &Path) -> Result<Vec<ScannerScan>, CloudError> {
    let file = std::fs::File::open(path).map_err(|e| bad(path, e))?;
    let mut lines = Lines {
        inner: std::io::BufReader::new(file).lines(),
        number: 0,
        path,
    };
    let mut scans = Vec::new();
    while let Some(first) = lines.next_nonempty()? {
        scans.push(read_scan(&mut lines, &first, scans.len())?);
    }
    if scans.is_empty() {
        return Err(bad(
            path,
            "no scan in the file (a PTX scan starts with its column count)",
        ));
    }
    Ok(scans)
}

/// Numbered lines of the file.
struct Lines<'p, R> {
    inner: std::io::Lines<R>,
    number: usize,
    path: &'p Path,
}

impl<R: BufRead> Lines<'_, R> {
    fn next_nonempty(&mut self) -> Result<Option<String>, CloudError> {
        for line in self.inner.by_ref() {
            self.number += 1;
            let line = line.map_err(|e| bad(self.path, e))?;
            if !line.trim().is_empty() {
                return Ok(Some(line));
            }
        }
        Ok(None)
    }

    /// The next line's numbers (at least `min` of them).
    fn numbers(&mut self, min: usize, what: &str) -> Result<Vec<f64>, CloudError> {
        let line = self.next_nonempty()?.ok_or_else(|| {
            bad(
                self.path,
                format!("the file ends where {what} was expected"),
            )
        })?;
        self.parse(&line, min, what)
    }

    fn parse(&self, line: &str, min: usize, what: &str) -> Result<Vec<f64>, CloudError> {
        let v: Result<Vec<f64>, _> = line.split_whitespace().map(str::parse).collect();
        match v {
            Ok(v) if v.len() >= min && v.iter().all(|x| x.is_finite()) => Ok(v),
            _ => Err(bad(
                self.path,
                format!(
                    "line {}: expected {what} ({min} numbers), got '{}'",
                    self.number,
                    line.chars().take(80).collect::<String>()
                ),
            )),
        }
    }
}

fn read_scan<R: BufRead>(
    lines: &mut Lines<'_, R>,
    first: &str,
    index: usize,
) -> Result<ScannerScan, CloudError> {
    let count = |v: f64, what: &str, line: usize| {
        if v >= 1.0 && v.fract() == 0.0 && v < 1e9 {
            Ok(v as usize)
        } else {
            Err(bad(
                lines.path,
                format!("line {line}: the {what} count must be a positive whole number, got {v}"),
            ))
        }
    };
    let cols = count(
        lines.parse(first, 1, "the column count")?[0],
        "column",
        lines.number,
    )?;
    let rows = count(lines.numbers(1, "the row count")?[0], "row", lines.number)?;
    for what in [
        "the scanner position",
        "the scanner's x axis",
        "the scanner's y axis",
        "the scanner's z axis",
    ] {
        lines.numbers(3, what)?;
    }
    let mut m = [[0.0; 4]; 4];
    for row in &mut m {
        let v = lines.numbers(4, "a row of the registration matrix")?;
        row.copy_from_slice(&v[..4]);
    }
    // Row vectors: world = local · M, so M's upper 3 × 3 rows are the scanner's axes.
    let axes = DMat3::from_cols(
        DVec3::new(m[0][0], m[0][1], m[0][2]),
        DVec3::new(m[1][0], m[1][1], m[1][2]),
        DVec3::new(m[2][0], m[2][1], m[2][2]),
    );
    let mut scan = ScannerScan {
        name: format!("scan {index}"),
        origin: DVec3::new(m[3][0], m[3][1], m[3][2]),
        rotation: DQuat::from_mat3(&axes).normalize(),
        has_grid: true,
        has_intensity: true,
        ..Default::default()
    };
    for k in 0..cols * rows {
        let v = lines.numbers(4, "a point: x y z intensity")?;
        if v[0] == 0.0 && v[1] == 0.0 && v[2] == 0.0 {
            continue;
        }
        scan.local.push([v[0], v[1], v[2]]);
        scan.intensity.push(v[3] as f32);
        scan.row.push((k % rows) as i64);
        scan.column.push((k / rows) as i64);
    }
    Ok(scan)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(text: &str) -> tempfile::NamedTempFile {
        let f = tempfile::NamedTempFile::new().unwrap();
        std::fs::write(f.path(), text).unwrap();
        f
    }

    const HEADER: &str = "2\n3\n1 2 3\n1 0 0\n0 1 0\n0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n1 2 3 1\n";

    #[test]
    fn scans_come_with_their_grid_their_pose_and_no_returns_left_out() {
        let points =
            "1 0 0 0.5\n1 0 0.1 0.6\n0 0 0 0.5\n1 0.1 0 0.7\n1 0.1 0.1 0.8\n1 0.1 0.2 0.9\n";
        let f = write(&format!("{HEADER}{points}{HEADER}{points}"));
        let scans = read_scans(f.path()).unwrap();
        assert_eq!(scans.len(), 2);
        let s = &scans[0];
        assert_eq!(s.local.len(), 5, "the 0 0 0 point is a no-return");
        assert_eq!(s.row, [0, 1, 0, 1, 2]);
        assert_eq!(s.column, [0, 0, 1, 1, 1]);
        assert_eq!(s.intensity[4], 0.9);
        assert_eq!(s.origin, DVec3::new(1.0, 2.0, 3.0));
        assert!(s.rotation.angle_between(DQuat::IDENTITY) < 1e-12);
    }

    #[test]
    fn damaged_files_name_the_line() {
        let f = write(&format!("{HEADER}1 0 0 0.5\n1 0 x 0.6\n"));
        let e = read_scans(f.path()).unwrap_err().to_string();
        assert!(
            e.contains("line 12") && e.contains("x y z intensity"),
            "{e}"
        );
        let f = write(&format!("{HEADER}1 0 0 0.5\n"));
        let e = read_scans(f.path()).unwrap_err().to_string();
        assert!(e.contains("ends where a point"), "{e}");
        let f = write("-3\n");
        assert!(read_scans(f.path())
            .unwrap_err()
            .to_string()
            .contains("line 1"));
        let f = write("");
        assert!(read_scans(f.path())
            .unwrap_err()
            .to_string()
            .contains("no scan"));
    }
}
