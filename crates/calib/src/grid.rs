//! A real scan on its grid: every point's cell (row along a mirror line, column = the line),
//! range, direction and intensity, in the scanner's frame.

use crate::{CalibError, Result};
use geom::DVec3;

/// No point in a cell.
pub const EMPTY: u32 = u32::MAX;

/// One measured point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Position in the scanner's frame (m).
    pub local: DVec3,
    /// Range (m).
    pub range: f64,
    /// Azimuth (rad, atan2(y, x)).
    pub azimuth: f64,
    /// Elevation (rad).
    pub elevation: f64,
    /// Intensity as stored.
    pub intensity: f64,
}

/// A scan's points on its grid.
#[derive(Clone, Debug)]
pub struct Grid {
    /// The scan's name.
    pub name: String,
    /// Cells along a mirror line (the vertical sweep).
    pub rows: usize,
    /// Mirror lines (the horizontal steps).
    pub cols: usize,
    /// Point index per cell (`rows × cols`, row-major by column: `col * rows + row`), or
    /// [`EMPTY`].
    pub cell: Vec<u32>,
    /// The points.
    pub samples: Vec<Sample>,
    /// Cells that held more than one point (later returns: the first return is kept, by its
    /// return number where the file records one, else the first in file order).
    pub multiple: usize,
    /// Most points in one cell.
    pub max_per_cell: usize,
    /// Whether the file recorded intensity.
    pub has_intensity: bool,
}

impl Grid {
    /// The grid of a scan whose file records row and column indices. The index that varies
    /// along a mirror line (the one whose neighbours share an azimuth) becomes the row.
    pub fn of(scan: &io::read::ScannerScan, file: &str) -> Result<Grid> {
        if !scan.has_grid {
            return Err(CalibError::Input(format!(
                "{file}: scan '{}' has no row/column indices; give a file that records its grid \
                 (E57 rowIndex/columnIndex, bim2scan's line/sample)",
                scan.name
            )));
        }
        if scan.local.len() < 1000 {
            return Err(CalibError::Input(format!(
                "{file}: scan '{}' has {} points; calibration needs at least 1000",
                scan.name,
                scan.local.len()
            )));
        }
        let swap = rows_are_lines(scan);
        let (a, b) = if swap {
            (&scan.column, &scan.row)
        } else {
            (&scan.row, &scan.column)
        };
        let (r0, r1) = min_max(a);
        let (c0, c1) = min_max(b);
        let (rows, cols) = ((r1 - r0 + 1) as usize, (c1 - c0 + 1) as usize);
        if rows.saturating_mul(cols) > 2_000_000_000 {
            return Err(CalibError::Input(format!(
                "{file}: scan '{}' has a {rows} × {cols} grid; its indices look wrong",
                scan.name
            )));
        }
        let mut cell = vec![EMPTY; rows * cols];
        let mut count = vec![0u8; rows * cols];
        let samples: Vec<Sample> = scan
            .local
            .iter()
            .zip(&scan.intensity)
            .map(|(p, &i)| sample(DVec3::from_array(*p), i as f64))
            .collect();
        let ret = |k: usize| scan.return_number.get(k).copied().unwrap_or(1).max(1);
        for k in 0..samples.len() {
            let i = ((b[k] - c0) as usize) * rows + (a[k] - r0) as usize;
            count[i] = count[i].saturating_add(1);
            let slot = &mut cell[i];
            if *slot == EMPTY || ret(k) < ret(*slot as usize) {
                *slot = k as u32;
            }
        }
        let multiple = count.iter().filter(|&&n| n > 1).count();
        let max_per_cell = count.iter().copied().max().unwrap_or(0) as usize;
        Ok(Grid {
            name: scan.name.clone(),
            rows,
            cols,
            cell,
            samples,
            multiple,
            max_per_cell,
            has_intensity: scan.has_intensity,
        })
    }

    /// The point in cell (`row`, `col`), if any.
    pub fn at(&self, row: usize, col: usize) -> Option<&Sample> {
        match self.cell[col * self.rows + row] {
            EMPTY => None,
            k => Some(&self.samples[k as usize]),
        }
    }

    /// Share of the grid's cells with a point.
    pub fn fill(&self) -> f64 {
        (self.cell.len() - self.cell.iter().filter(|&&k| k == EMPTY).count()) as f64
            / self.cell.len() as f64
    }
}

fn sample(local: DVec3, intensity: f64) -> Sample {
    Sample {
        local,
        range: local.length(),
        azimuth: local.y.atan2(local.x),
        elevation: local.z.atan2(local.x.hypot(local.y)),
        intensity,
    }
}

fn min_max(v: &[i64]) -> (i64, i64) {
    v.iter()
        .fold((i64::MAX, i64::MIN), |(a, b), &x| (a.min(x), b.max(x)))
}

/// True when the file's "row" index steps from line to line (azimuth changes along it) and
/// its "column" index along a line, so the two must be swapped.
fn rows_are_lines(scan: &io::read::ScannerScan) -> bool {
    // Median azimuth change between points one row apart in the same column, and one column
    // apart in the same row, from a sort by (column, row) and (row, column).
    let az = |k: usize| {
        let p = scan.local[k];
        p[1].atan2(p[0])
    };
    let along = |major: &[i64], minor: &[i64]| {
        let mut idx: Vec<usize> = (0..major.len()).collect();
        idx.sort_unstable_by_key(|&k| (major[k], minor[k]));
        let mut d: Vec<f64> = idx
            .windows(2)
            .filter(|w| major[w[0]] == major[w[1]] && minor[w[1]] - minor[w[0]] == 1)
            .map(|w| wrap(az(w[1]) - az(w[0])).abs())
            .collect();
        crate::stats::median(&mut d).unwrap_or(0.0)
    };
    // Along a row index (fixed column) vs along a column index (fixed row).
    along(&scan.column, &scan.row) > along(&scan.row, &scan.column)
}

/// An angle difference wrapped into (−π, π].
pub fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let a = a.rem_euclid(t);
    if a > std::f64::consts::PI {
        a - t
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cell_keeps_its_first_return_whatever_the_file_order() {
        // A 40 × 30 grid of directions at 5 m; cell (3, 4) also holds a later return at 7 m,
        // listed before its first return.
        let mut scan = io::read::ScannerScan {
            name: "s".into(),
            has_grid: true,
            ..Default::default()
        };
        let mut push = |r: i64, c: i64, range: f64, ret: u8| {
            let (az, el) = (0.01 * c as f64, 0.01 * r as f64);
            let d = geom::direction_from_angles(az, el) * range;
            scan.local.push(d.to_array());
            scan.intensity.push(0.5);
            scan.row.push(r);
            scan.column.push(c);
            scan.return_number.push(ret);
        };
        push(3, 4, 7.0, 2);
        for c in 0..30 {
            for r in 0..40 {
                push(r, c, 5.0, 1);
            }
        }
        let g = Grid::of(&scan, "test").unwrap();
        assert_eq!((g.rows, g.cols, g.multiple, g.max_per_cell), (40, 30, 1, 2));
        assert!((g.at(3, 4).unwrap().range - 5.0).abs() < 1e-9);
    }
}
