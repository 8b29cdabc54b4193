//! The grid of a scan whose file records none (LAS/PLY from other tools), rebuilt from the
//! angles as seen from the scan position.
//!
//! Method. Every point's azimuth θ and elevation φ; a k-d tree (kiddo) over (θ·cos φ, φ) gives
//! each point's eight nearest angular neighbours. A neighbour lying within 15° of the vertical
//! (|Δθ·cos φ| < tan 15° · |Δφ|) is a vertical one, within 15° of the horizontal a horizontal
//! one; the vertical step is the median over points of their nearest vertical neighbour's
//! |Δφ|, the horizontal step the median of their nearest horizontal neighbour's |Δθ| (points
//! within 60° of the horizon). Cells are then `round((θ − θ₀) / h)` and `round((φ − φ₀) / v)`:
//! the scan as an azimuth × elevation panorama, which has the steps and the neighbours the
//! estimates need (a panoramic scanner's two half-lines fall into their own columns).

use crate::stats::median;
use crate::{CalibError, Result};
use kiddo::immutable::float::kdtree::ImmutableKdTree;
use kiddo::SquaredEuclidean;
use rayon::prelude::*;

/// `scan` with row and column indices rebuilt from its angles.
pub fn rebuild(scan: &io::read::ScannerScan, file: &str) -> Result<io::read::ScannerScan> {
    let angles: Vec<[f64; 2]> = scan
        .local
        .iter()
        .map(|p| [p[1].atan2(p[0]), p[2].atan2(p[0].hypot(p[1]))])
        .collect();
    let (h, v) = steps(&angles).ok_or_else(|| {
        CalibError::Input(format!(
            "{file}: scan '{}': no regular grid of directions found around the given position \
             (is it the position the scan was made from?)",
            scan.name
        ))
    })?;
    let t0 = angles.iter().map(|a| a[0]).fold(f64::INFINITY, f64::min);
    let f0 = angles.iter().map(|a| a[1]).fold(f64::INFINITY, f64::min);
    let mut out = scan.clone();
    out.column = angles
        .iter()
        .map(|a| ((a[0] - t0) / h).round() as i64)
        .collect();
    out.row = angles
        .iter()
        .map(|a| ((a[1] - f0) / v).round() as i64)
        .collect();
    out.has_grid = true;
    Ok(out)
}

/// The horizontal and vertical steps (rad) from the angular neighbours.
fn steps(angles: &[[f64; 2]]) -> Option<(f64, f64)> {
    let pts: Vec<[f64; 2]> = angles.iter().map(|a| [a[0] * a[1].cos(), a[1]]).collect();
    let tree: ImmutableKdTree<f64, u64, 2, 32> = ImmutableKdTree::new_from_slice(&pts);
    let tan = 15f64.to_radians().tan();
    let horizon = 60f64.to_radians();
    let nearest: Vec<(f64, f64)> = pts
        .par_iter()
        .zip(angles)
        .map(|(p, a)| {
            let (mut vert, mut hor) = (f64::INFINITY, f64::INFINITY);
            for n in tree.nearest_n::<SquaredEuclidean>(p, std::num::NonZeroUsize::new(9).unwrap())
            {
                let q = angles[n.item as usize];
                let dt = crate::grid::wrap(q[0] - a[0]);
                let (dx, dy) = ((dt * a[1].cos()).abs(), (q[1] - a[1]).abs());
                if dx == 0.0 && dy == 0.0 {
                    continue;
                }
                if dx < tan * dy {
                    vert = vert.min(dy);
                } else if dy < tan * dx && a[1].abs() < horizon {
                    hor = hor.min(dt.abs());
                }
            }
            (hor, vert)
        })
        .collect();
    let h = median(&mut nearest.iter().map(|n| n.0).collect())?;
    let v = median(&mut nearest.iter().map(|n| n.1).collect())?;
    (h > 0.0 && v > 0.0).then_some((h, v))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_grid_without_indices_is_rebuilt_with_its_steps() {
        // 0.1° between lines, 0.04° along them, ranges 2–12 m, a few cells empty.
        let (h, v) = (0.1f64.to_radians(), 0.04f64.to_radians());
        let mut rng = geom::Rng::new(3);
        let mut scan = io::read::ScannerScan {
            name: "t".into(),
            has_grid: false,
            ..Default::default()
        };
        for c in 0..300 {
            for r in 0..500 {
                if rng.uniform() < 0.05 {
                    continue;
                }
                let (t, f) = (0.3 + c as f64 * h, -0.2 + r as f64 * v);
                let range = 2.0 + 10.0 * rng.uniform();
                scan.local.push([
                    range * f.cos() * t.cos(),
                    range * f.cos() * t.sin(),
                    range * f.sin(),
                ]);
                scan.intensity.push(0.5);
                scan.row.push(0);
                scan.column.push(0);
            }
        }
        let g = rebuild(&scan, "t").unwrap();
        assert!(g.has_grid);
        let (c0, r0) = (g.column[0], g.row[0]);
        // Cell k of the original grid is cell k again (up to the origin).
        let mut k = 0;
        let mut rng = geom::Rng::new(3);
        for c in 0..300i64 {
            for r in 0..500i64 {
                if rng.uniform() < 0.05 {
                    continue;
                }
                rng.uniform();
                assert_eq!((g.column[k] - c0, g.row[k] - r0), (c, r), "point {k}");
                k += 1;
            }
        }
    }
}
