//! Angular steps and field of view from the grid.
//!
//! Method: the vertical step is the median angle between the directions of neighbouring cells
//! of a mirror line (rows one apart, same column); the horizontal step the median azimuth
//! change between neighbouring lines (columns one apart, same row), from points within 60° of
//! the horizon where azimuth is well defined. Standard errors are the medians'
//! (1.2533 · 1.4826 · MAD / √n). The field of view is the grid's extent times the steps: for a
//! cropped scan (cells outside the cropped region are empty) only a lower bound.

use crate::grid::{wrap, Grid};
use crate::stats::{robust, Estimate};
use serde::{Deserialize, Serialize};

/// The grid's angular geometry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Steps {
    /// Horizontal step between mirror lines (degrees).
    pub horizontal_step_deg: Estimate,
    /// Vertical step along a mirror line (degrees).
    pub vertical_step_deg: Estimate,
    /// Horizontal extent of the grid (degrees).
    pub horizontal_fov_deg: f64,
    /// Vertical extent of the grid (degrees).
    pub vertical_fov_deg: f64,
    /// Grid size: cells along a line, lines.
    pub grid: [usize; 2],
    /// Share of the grid's cells with a point.
    pub fill: f64,
}

/// The steps and extent of `g`; None when no two neighbouring cells hold points.
pub fn estimate(g: &Grid) -> Option<Steps> {
    let mut vertical = Vec::new();
    let mut horizontal = Vec::new();
    let horizon = 60f64.to_radians();
    for c in 0..g.cols {
        for r in 0..g.rows {
            let Some(p) = g.at(r, c) else { continue };
            if r + 1 < g.rows {
                if let Some(q) = g.at(r + 1, c) {
                    let d = p
                        .local
                        .normalize()
                        .dot(q.local.normalize())
                        .clamp(-1.0, 1.0);
                    vertical.push(d.acos().to_degrees());
                }
            }
            if c + 1 < g.cols && p.elevation.abs() < horizon {
                if let Some(q) = g.at(r, c + 1) {
                    horizontal.push(wrap(q.azimuth - p.azimuth).abs().to_degrees());
                }
            }
        }
    }
    let v = robust(vertical)?;
    let h = robust(horizontal)?;
    Some(Steps {
        horizontal_fov_deg: g.cols as f64 * h.value,
        vertical_fov_deg: g.rows as f64 * v.value,
        horizontal_step_deg: h,
        vertical_step_deg: v,
        grid: [g.rows, g.cols],
        fill: g.fill(),
    })
}
