//! No-returns and dropouts, and mixed pixels at depth edges, from the grid.
//!
//! Dropouts. A cell lies inside the scanned region when its row and its column both hold
//! points on either side of it: a cropped scan's empty margins are then outside, not dropouts.
//! Inside, an empty cell whose eight neighbours all hold points is a dropout on a surface
//! (a larger hole is sky, a surface out of range or an occlusion: a no-return, counted apart).
//! Each surface cell takes the incidence, range and intensity of the nearest flat patch within
//! four cells; the dropout rate is the share of such cells that are empty, per bin. Against
//! log10(intensity / range²), the received power's log up to a constant for vendor-normalised
//! intensity (for weak-return dropouts, which can empty most of a surface), a cell counts when
//! five of its eight neighbours hold points of one surface, and takes their mean.
//!
//! Mixed pixels. Along every mirror line and every row, a depth edge is a step between two
//! stable runs (neighbours within 2 cm + 1 % of range) whose ranges differ by more than
//! 10 cm + 5 %, at most five cells apart with every cell between holding a point. The points
//! between whose range lies between the two sides (by more than the stability margin) are
//! mixed pixels; the share of edges with any, and their count per such edge, are reported.

use crate::grid::Grid;
use crate::patches::Patch;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// One bin of a rate against a quantity.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RateBin {
    /// Lowest x in the bin.
    pub x_min: f64,
    /// Highest x in the bin.
    pub x_max: f64,
    /// Cells in the bin.
    pub cells: usize,
    /// Share of them that are empty.
    pub rate: f64,
}

/// No-returns and dropouts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dropouts {
    /// Cells inside the scanned region.
    pub inside_cells: usize,
    /// Share of the grid's cells outside it (cropping).
    pub cropped_share: f64,
    /// Share of inside cells without a point (dropouts and no-returns).
    pub no_return_share: f64,
    /// Share of surface cells (all eight neighbours hold points) without a point.
    pub dropout_rate: f64,
    /// Dropout rate against incidence (degrees).
    pub against_incidence: Vec<RateBin>,
    /// Dropout rate against range (m).
    pub against_range: Vec<RateBin>,
    /// Dropout rate against intensity (as stored).
    pub against_intensity: Vec<RateBin>,
    /// Dropout rate against log10(intensity / range²): the log of the received power, up to a
    /// constant, for vendor-normalised intensity.
    #[serde(default)]
    pub against_power: Vec<RateBin>,
    /// Weak-return dropouts: the decades above the detection floor over which the dropout
    /// probability falls from 1 to 0 (see [`weak_decades`]); None where the scan shows none.
    #[serde(default)]
    pub weak_decades: Option<crate::stats::Estimate>,
    /// The incidence (degrees) from which returns drop out at grazing angles, by the
    /// simulation's model (see [`grazing_start`]); None where the scan shows no such rise.
    #[serde(default)]
    pub grazing_start_deg: Option<crate::stats::Estimate>,
}

/// Mixed pixels at depth edges.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MixedPixels {
    /// Depth edges crossed.
    pub edges: usize,
    /// Share of edges with at least one point between the two surfaces.
    pub mixed_share: f64,
    /// Mean points between the surfaces at an edge that has any.
    pub per_mixed_edge: f64,
    /// Edges with 0, 1, 2, 3 and 4 points between.
    pub histogram: [usize; 5],
    /// Edges crossed along a mirror line (over the vertical step).
    #[serde(default)]
    pub along_line_edges: usize,
    /// Share of those with at least one point between the two surfaces (the footprint's
    /// signature: across lines, grazing surfaces add between-points of their own).
    #[serde(default)]
    pub along_line_share: f64,
}

/// Per cell: whether its row and its column hold points on both sides.
fn inside(g: &Grid) -> Vec<bool> {
    let filled = |r: usize, c: usize| g.cell[c * g.rows + r] != crate::grid::EMPTY;
    let span = |n: usize, f: &dyn Fn(usize) -> bool| {
        let first = (0..n).find(|&k| f(k));
        let last = (0..n).rev().find(|&k| f(k));
        first.zip(last)
    };
    let col_span: Vec<_> = (0..g.cols)
        .map(|c| span(g.rows, &|r| filled(r, c)))
        .collect();
    let row_span: Vec<_> = (0..g.rows)
        .map(|r| span(g.cols, &|c| filled(r, c)))
        .collect();
    let mut out = vec![false; g.cell.len()];
    for c in 0..g.cols {
        for r in 0..g.rows {
            let within = |s: Option<(usize, usize)>, k| s.is_some_and(|(a, b)| a <= k && k <= b);
            out[c * g.rows + r] = within(col_span[c], r) && within(row_span[r], c);
        }
    }
    out
}

/// The dropout statistics of `g` with its `patches`.
pub fn dropouts(g: &Grid, patches: &[Patch]) -> Dropouts {
    let inside = inside(g);
    let filled = |r: usize, c: usize| g.cell[c * g.rows + r] != crate::grid::EMPTY;
    let near = nearest_patch(g, patches);
    let inside_cells = inside.iter().filter(|&&x| x).count();
    let empty_inside = (0..g.cell.len())
        .filter(|&k| inside[k] && g.cell[k] == crate::grid::EMPTY)
        .count();
    let mut cells: Vec<(&Patch, bool)> = Vec::new();
    let (mut surface, mut dropped) = (0usize, 0usize);
    for c in 1..g.cols.saturating_sub(1) {
        for r in 1..g.rows.saturating_sub(1) {
            let ring = (c - 1..=c + 1)
                .flat_map(|cc| (r - 1..=r + 1).map(move |rr| (rr, cc)))
                .filter(|&(rr, cc)| (rr, cc) != (r, c))
                .all(|(rr, cc)| filled(rr, cc));
            if !ring {
                continue;
            }
            let empty = !filled(r, c);
            surface += 1;
            dropped += empty as usize;
            if let Some(p) = near(r, c) {
                cells.push((p, empty));
            }
        }
    }
    let by =
        |f: &dyn Fn(&Patch) -> f64| rate_bins(cells.iter().map(|(p, e)| (f(p), *e)).collect(), 6);
    let weak = weak_cells(g);
    Dropouts {
        inside_cells,
        cropped_share: 1.0 - inside_cells as f64 / g.cell.len().max(1) as f64,
        no_return_share: empty_inside as f64 / inside_cells.max(1) as f64,
        dropout_rate: dropped as f64 / surface.max(1) as f64,
        against_incidence: by(&|p| p.cos_incidence.acos().to_degrees()),
        against_range: by(&|p| p.range),
        against_intensity: by(&|p| p.intensity),
        against_power: rate_bins(weak.clone(), 6),
        weak_decades: weak_decades(&weak),
        grazing_start_deg: grazing_start(
            &cells
                .iter()
                .map(|(p, e)| (p.cos_incidence.acos().to_degrees(), *e))
                .collect::<Vec<_>>(),
        ),
    }
}

/// Least weak-return dropout probability, at the weakest tenth of the cells, worth a model.
pub const WEAK_RISE: f64 = 0.05;

/// The simulation's weak-return model p = 1 − (x − x₀)/d (within 0..1) over cells
/// (x = log10 power up to a constant, empty) by maximum likelihood: the cells histogrammed in
/// 0.01-decade bins, x₀ searched in 0.02 steps over the cells' span, d over 0.1–10 decades in
/// 2 % steps, on top of a rate of other dropouts ε searched too (1e-4 to 0.3, 12 steps). Its
/// standard error (statistical only) is half the width of d's interval within ½ of the
/// maximum at the best x₀ and ε. None without [`GRAZING_EVIDENCE`] log-likelihood units over
/// no weak-return dropouts, or when the model loses less than [`WEAK_RISE`] of the weakest
/// tenth of the cells' returns.
pub fn weak_decades(cells: &[(f64, bool)]) -> Option<crate::stats::Estimate> {
    let xs: Vec<f64> = cells
        .iter()
        .map(|c| c.0)
        .filter(|x| x.is_finite())
        .collect();
    let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !(hi > lo) || xs.len() < 1000 {
        return None;
    }
    let n = ((hi - lo) / 0.01).ceil() as usize + 1;
    let (mut total, mut empty) = (vec![0f64; n], vec![0f64; n]);
    for &(x, e) in cells.iter().filter(|c| c.0.is_finite()) {
        let i = ((x - lo) / 0.01) as usize;
        total[i] += 1.0;
        empty[i] += e as u8 as f64;
    }
    // The bins holding cells: (centre, empty, held).
    let held: Vec<(f64, f64, f64)> = (0..n)
        .filter(|&i| total[i] > 0.0)
        .map(|i| (lo + 0.01 * (i as f64 + 0.5), empty[i], total[i] - empty[i]))
        .collect();
    // ln p and ln(1 − p) of a bin's dropout probability p for a weak-return share w.
    let logs = |w: f64, base: f64| {
        let p = (1.0 - (1.0 - w) * (1.0 - base)).clamp(1e-9, 1.0 - 1e-9);
        (p.ln(), (1.0 - p).ln())
    };
    let log_l = |x0: f64, d: f64, base: f64| -> f64 {
        // Bins past the ramp (w = 0) or before it (w = 1) share their logarithms.
        let (none, all) = (logs(0.0, base), logs(1.0, base));
        held.iter()
            .map(|&(x, e, h)| {
                let w = if d > 0.0 {
                    (1.0 - (x - x0) / d).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let (lp, lq) = match w {
                    0.0 => none,
                    1.0 => all,
                    _ => logs(w, base),
                };
                e * lp + h * lq
            })
            .sum()
    };
    let bases: Vec<f64> = (0..12)
        .map(|k| 1e-4 * (3000f64).powf(k as f64 / 11.0))
        .collect();
    let none = bases
        .iter()
        .map(|&b| log_l(lo, 0.0, b))
        .fold(f64::NEG_INFINITY, f64::max);
    let ds: Vec<f64> = (0..=233).map(|k| 0.1 * 1.02f64.powi(k)).collect();
    let x0s: Vec<f64> = (0..=((hi - lo) / 0.02) as usize)
        .map(|k| lo - 1.0 + 0.02 * k as f64)
        .collect();
    let mut params: Vec<(f64, f64, f64)> = Vec::new();
    for &b in &bases {
        for &x0 in &x0s {
            params.extend(ds.iter().map(|&d| (x0, d, b)));
        }
    }
    // The first of the best in `params`' order, whatever the threads.
    let best = params
        .par_iter()
        .enumerate()
        .map(|(k, &(x0, d, b))| (log_l(x0, d, b), k))
        .reduce(
            || (f64::NEG_INFINITY, usize::MAX),
            |a, b| {
                if b.0 > a.0 || (b.0 == a.0 && b.1 < a.1) {
                    b
                } else {
                    a
                }
            },
        );
    let best = (best.0, params[best.1].0, params[best.1].1, params[best.1].2);
    // Evidence, and a rise that matters: 5 % or more of the weakest tenth's returns lost.
    let mut sorted = xs.clone();
    sorted.sort_unstable_by(f64::total_cmp);
    let weakest = crate::stats::quantile(&sorted, 0.1);
    if best.0 - none < GRAZING_EVIDENCE || 1.0 - (weakest - best.1) / best.2 < WEAK_RISE {
        return None;
    }
    let within: Vec<f64> = ds
        .iter()
        .copied()
        .filter(|&d| log_l(best.1, d, best.3) >= best.0 - 0.5)
        .collect();
    Some(crate::stats::Estimate {
        value: best.2,
        std_error: 0.5 * (within[within.len() - 1] - within[0]).max(0.02 * best.2),
        samples: xs.len(),
    })
}

/// Fewer log-likelihood units than this over "no grazing dropouts" is no evidence of them.
pub const GRAZING_EVIDENCE: f64 = 5.0;

/// The start angle a₀ of grazing dropouts by maximum likelihood over surface cells
/// (incidence, empty): the simulation's model p(α) = ((α − a₀) / (90° − a₀))² above a₀, on top
/// of the rate seen under 45° (dropouts of any other cause), searched in 0.25° steps from
/// 30° to 89.75°. Its standard error is half the width of the interval where the
/// log-likelihood stays within ½ of its maximum. None when the best a₀ explains the empty
/// cells less than [`GRAZING_EVIDENCE`] log-likelihood units better than no grazing dropouts.
pub fn grazing_start(cells: &[(f64, bool)]) -> Option<crate::stats::Estimate> {
    let low: Vec<&(f64, bool)> = cells.iter().filter(|c| c.0 < 45.0).collect();
    let base = (low.iter().filter(|c| c.1).count() as f64 / low.len().max(1) as f64).max(1e-4);
    let steep: Vec<(f64, bool)> = cells.iter().filter(|c| c.0 >= 30.0).copied().collect();
    // ln p or ln(1 − p), by whether the cell is empty, of the dropout probability p at a
    // grazing share g.
    let log = |g: f64, empty: bool| {
        let p = (1.0 - (1.0 - g) * (1.0 - base)).clamp(1e-9, 1.0 - 1e-9);
        if empty {
            p.ln()
        } else {
            (1.0 - p).ln()
        }
    };
    // Cells at or under a₀ (most of them) share their logarithms.
    let under = [log(0.0, false), log(0.0, true)];
    let log_l = |a0: f64| -> f64 {
        steep
            .iter()
            .map(|&(a, empty)| {
                if a > a0 {
                    log(((a - a0) / (90.0 - a0)).min(1.0).powi(2), empty)
                } else {
                    under[empty as usize]
                }
            })
            .sum()
    };
    let grid: Vec<f64> = (0..240).map(|i| 30.0 + 0.25 * i as f64).collect();
    let ls: Vec<f64> = grid.par_iter().map(|&a| log_l(a)).collect();
    let (best, &lmax) = ls.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    if lmax - log_l(90.0) < GRAZING_EVIDENCE {
        return None;
    }
    let within: Vec<f64> = grid
        .iter()
        .zip(&ls)
        .filter(|(_, &l)| l >= lmax - 0.5)
        .map(|(&a, _)| a)
        .collect();
    let (lo, hi) = (within[0], within[within.len() - 1]);
    Some(crate::stats::Estimate {
        value: grid[best],
        std_error: (0.5 * (hi - lo)).max(0.125),
        samples: steep.len(),
    })
}

/// Cells on a surface for the weak-return dropouts, which can be too many for a full ring or
/// a flat patch: a cell at least five of whose eight neighbours hold points of one surface
/// (ranges stable), with log10(intensity / range²) averaged over them. Dropouts independent
/// from pulse to pulse leave the rate unbiased by that choice of cells.
fn weak_cells(g: &Grid) -> Vec<(f64, bool)> {
    let mut out = Vec::new();
    let mut buf: [Option<&crate::grid::Sample>; 8] = [None; 8];
    for c in 1..g.cols.saturating_sub(1) {
        for r in 1..g.rows.saturating_sub(1) {
            let mut k = 0;
            for cc in c - 1..=c + 1 {
                for rr in r - 1..=r + 1 {
                    if (rr, cc) != (r, c) {
                        if let Some(s) = g.at(rr, cc) {
                            buf[k] = Some(s);
                            k += 1;
                        }
                    }
                }
            }
            let ring = buf[..k].iter().flatten();
            if k < 5 {
                continue;
            }
            let lo = ring.clone().map(|s| s.range).fold(f64::INFINITY, f64::min);
            let hi = ring.clone().map(|s| s.range).fold(0.0, f64::max);
            if hi - lo >= stability_margin(lo) {
                continue;
            }
            let power = ring
                .map(|s| (s.intensity.max(1e-9) / (s.range * s.range)).log10())
                .sum::<f64>()
                / k as f64;
            out.push((power, g.at(r, c).is_none()));
        }
    }
    out
}

/// The patch whose centre is nearest to a cell, within four cells.
fn nearest_patch<'p>(g: &Grid, patches: &'p [Patch]) -> impl Fn(usize, usize) -> Option<&'p Patch> {
    // Patch centres lie on every third cell: a coarse grid of them.
    let (rows, cols) = (g.rows / 3 + 1, g.cols / 3 + 1);
    let mut at = vec![u32::MAX; rows * cols];
    for (k, p) in patches.iter().enumerate() {
        at[(p.col / 3) * rows + p.row / 3] = k as u32;
    }
    move |r: usize, c: usize| {
        let (r3, c3) = (r / 3, c / 3);
        let mut best: Option<(usize, &Patch)> = None;
        for cc in c3.saturating_sub(1)..=(c3 + 1).min(cols - 1) {
            for rr in r3.saturating_sub(1)..=(r3 + 1).min(rows - 1) {
                let k = at[cc * rows + rr];
                if k == u32::MAX {
                    continue;
                }
                let p = &patches[k as usize];
                let d = p.row.abs_diff(r).max(p.col.abs_diff(c));
                if d <= 4 && best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, p));
                }
            }
        }
        best.map(|b| b.1)
    }
}

/// `(x, empty)` in up to `n` bins of equal counts: the empty share per bin.
fn rate_bins(mut v: Vec<(f64, bool)>, n: usize) -> Vec<RateBin> {
    v.retain(|p| p.0.is_finite());
    v.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    crate::stats::equal_count_runs(&v, n, 50)
        .map(|s| RateBin {
            x_min: s[0].0,
            x_max: s[s.len() - 1].0,
            cells: s.len(),
            rate: s.iter().filter(|p| p.1).count() as f64 / s.len() as f64,
        })
        .collect()
}

/// Mixed pixels at the depth edges of `g`, along its lines and its rows.
pub fn mixed_pixels(g: &Grid) -> MixedPixels {
    depth_edges(g).0
}

/// One depth edge crossed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Edge {
    /// Range of the near side (m).
    pub near_m: f64,
    /// Depth step to the far side (m).
    pub gap_m: f64,
    /// Crossed along a mirror line (over the vertical step), else along a row (horizontal).
    pub along_line: bool,
    /// Points between the two sides.
    pub between: usize,
}

/// Mixed pixels at the depth edges of `g`, and every edge crossed.
pub fn depth_edges(g: &Grid) -> (MixedPixels, Vec<Edge>) {
    let mut found = Vec::new();
    let range = |r: usize, c: usize| g.at(r, c).map(|s| s.range);
    for c in 0..g.cols {
        let seq: Vec<Option<f64>> = (0..g.rows).map(|r| range(r, c)).collect();
        edges_of(&seq, true, &mut found);
    }
    for r in 0..g.rows {
        let seq: Vec<Option<f64>> = (0..g.cols).map(|c| range(r, c)).collect();
        edges_of(&seq, false, &mut found);
    }
    let histogram = histogram(&found);
    let along: Vec<&Edge> = found.iter().filter(|e| e.along_line).collect();
    let edges: usize = histogram.iter().sum();
    let mixed: usize = histogram[1..].iter().sum();
    let between: usize = histogram.iter().enumerate().map(|(k, n)| k * n).sum();
    let m = MixedPixels {
        edges,
        mixed_share: mixed as f64 / edges.max(1) as f64,
        per_mixed_edge: between as f64 / mixed.max(1) as f64,
        histogram,
        along_line_edges: along.len(),
        along_line_share: along.iter().filter(|e| e.between > 0).count() as f64
            / along.len().max(1) as f64,
    };
    (m, found)
}

/// Edges by the points between their sides: 0, 1, 2, 3, and 4 or more.
fn histogram(edges: &[Edge]) -> [usize; 5] {
    let mut h = [0usize; 5];
    for e in edges {
        h[e.between.min(4)] += 1;
    }
    h
}

/// Ranges within this of each other (m, at range `r`) lie on one surface; a point between two
/// sides must be this far from both.
pub fn stability_margin(r: f64) -> f64 {
    0.02 + 0.01 * r
}

/// The depth edges of one sequence of ranges, with the points between their sides, appended
/// to `edges`.
fn edges_of(seq: &[Option<f64>], along_line: bool, edges: &mut Vec<Edge>) {
    let stable = |a: f64, b: f64| (a - b).abs() < stability_margin(a.min(b));
    let pair = |i: usize| Some((seq.get(i).copied()??, seq.get(i + 1).copied()??));
    let mut i = 0;
    while i + 2 < seq.len() {
        // Near side: cells i−1, i stable; far side: the first stable pair j, j+1 after it.
        let Some((a0, a)) = pair(i) else {
            i += 1;
            continue;
        };
        if !stable(a0, a) {
            i += 1;
            continue;
        }
        let near = i + 1;
        let mut found = None;
        for j in near + 1..(near + 6).min(seq.len() - 1) {
            let Some((b, b1)) = pair(j) else { break };
            if stable(b, b1) {
                if (b - a).abs() > 0.1 + 0.05 * a.min(b) {
                    found = Some((j, b));
                }
                break;
            }
        }
        let Some((j, b)) = found else {
            i += 1;
            continue;
        };
        let (lo, hi) = (a.min(b), a.max(b));
        let margin = stability_margin(lo);
        let between = (near + 1..j)
            .filter(|&k| seq[k].is_some_and(|x| x > lo + margin && x < hi - margin))
            .count();
        if (near + 1..j).all(|k| seq[k].is_some()) {
            edges.push(Edge {
                near_m: lo,
                gap_m: hi - lo,
                along_line,
                between,
            });
        }
        i = j;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weak_return_decades_are_found_where_the_model_put_them() {
        // Cells from −4 to −1 in log power, emptied by p = 1 − (x + 3.5)/1.2 (and 0.2 %
        // anywhere), seeded.
        let mut rng = geom::Rng::new(3);
        let mut u = || rng.uniform();
        let cells: Vec<(f64, bool)> = (0..100_000)
            .map(|i| {
                let x = -4.0 + 3.0 * (i as f64 + 0.5) / 100_000.0;
                let w = (1.0 - (x + 3.5) / 1.2).clamp(0.0, 1.0);
                (x, u() < 1.0 - (1.0 - w) * 0.998)
            })
            .collect();
        let e = weak_decades(&cells).unwrap();
        assert!((e.value / 1.2 - 1.0).abs() < 0.05, "{e:?}");
        let flat: Vec<(f64, bool)> = cells.iter().map(|c| (c.0, u() < 0.002)).collect();
        assert!(weak_decades(&flat).is_none());
    }

    #[test]
    fn the_grazing_start_is_found_where_the_model_put_it() {
        // Cells evenly over 0–75° of incidence, emptied by the model from 62° (and 0.1 %
        // anywhere), seeded.
        let mut rng = geom::Rng::new(7);
        let mut u = || rng.uniform();
        let cells: Vec<(f64, bool)> = (0..200_000)
            .map(|i| {
                let a = 75.0 * (i as f64 + 0.5) / 200_000.0;
                let g = if a > 62.0 {
                    ((a - 62.0) / 28.0).powi(2)
                } else {
                    0.0
                };
                (a, u() < 1.0 - (1.0 - g) * 0.999)
            })
            .collect();
        let e = grazing_start(&cells).unwrap();
        assert!((e.value - 62.0).abs() < 1.0 && e.std_error < 1.0, "{e:?}");
        // No rise: no start angle.
        let flat: Vec<(f64, bool)> = cells.iter().map(|c| (c.0, u() < 0.001)).collect();
        assert!(grazing_start(&flat).is_none());
    }

    #[test]
    fn edges_count_the_points_between_two_surfaces() {
        let s = |v: &[f64]| v.iter().map(|&x| Some(x)).collect::<Vec<_>>();
        let mut e = Vec::new();
        // A clean step from 2 m to 5 m, then one with two points in between.
        edges_of(&s(&[2.0, 2.0, 2.0, 5.0, 5.0, 5.0]), true, &mut e);
        assert_eq!(histogram(&e), [1, 0, 0, 0, 0]);
        edges_of(&s(&[2.0, 2.0, 2.0, 3.0, 4.0, 5.0, 5.0, 5.0]), false, &mut e);
        assert_eq!(histogram(&e), [1, 0, 1, 0, 0]);
        let sides: Vec<_> = e
            .iter()
            .map(|e| (e.near_m, e.gap_m, e.along_line, e.between))
            .collect();
        assert_eq!(sides, [(2.0, 3.0, true, 0), (2.0, 3.0, false, 2)]);
        // No edge on a smooth slope or a small step.
        let mut e = Vec::new();
        edges_of(&s(&[2.0, 2.01, 2.02, 2.03, 2.04, 2.05]), true, &mut e);
        edges_of(&s(&[2.0, 2.0, 2.0, 2.05, 2.05, 2.05]), true, &mut e);
        assert_eq!(histogram(&e), [0; 5]);
    }
}
