//! A uniform hash grid over a cloud for exact radius queries.

use rustc_hash::FxHashMap;

/// A neighbouring cell's bounds (min, max), start and count.
type Neighbour = ((f32, f32, f32), (f32, f32, f32), u32, u32);

/// Points bucketed by cell (cell size = query radius).
pub struct Grid<'a> {
    pts: &'a [[f32; 3]],
    cell: f32,
    order: Vec<u32>,
    cells: FxHashMap<(i32, i32, i32), (u32, u32)>,
}

impl<'a> Grid<'a> {
    /// Builds the grid.
    pub fn new(pts: &'a [[f32; 3]], cell: f32) -> Self {
        use rayon::prelude::*;
        let key = |p: &[f32; 3]| {
            (
                (p[0] / cell).floor() as i32,
                (p[1] / cell).floor() as i32,
                (p[2] / cell).floor() as i32,
            )
        };
        let mut order: Vec<u32> = (0..pts.len() as u32).collect();
        order.par_sort_unstable_by_key(|&i| {
            let k = key(&pts[i as usize]);
            (k, i)
        });
        let mut cells = FxHashMap::default();
        let mut i = 0;
        while i < order.len() {
            let k = key(&pts[order[i] as usize]);
            let mut j = i + 1;
            while j < order.len() && key(&pts[order[j] as usize]) == k {
                j += 1;
            }
            cells.insert(k, (i as u32, (j - i) as u32));
            i = j;
        }
        Grid {
            pts,
            cell,
            order,
            cells,
        }
    }

    /// Calls `f(index, distance²)` for every point within `r` (≤ cell size) of `q`.
    pub fn for_each_within(&self, q: [f32; 3], r: f32, mut f: impl FnMut(u32, f32)) {
        let r2 = r * r;
        let c = self.cell;
        let k = (
            (q[0] / c).floor() as i32,
            (q[1] / c).floor() as i32,
            (q[2] / c).floor() as i32,
        );
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(&(s, n)) = self.cells.get(&(k.0 + dx, k.1 + dy, k.2 + dz)) {
                        for &i in &self.order[s as usize..(s + n) as usize] {
                            let p = self.pts[i as usize];
                            let d2 = (p[0] - q[0]).powi(2)
                                + (p[1] - q[1]).powi(2)
                                + (p[2] - q[2]).powi(2);
                            if d2 <= r2 {
                                f(i, d2);
                            }
                        }
                    }
                }
            }
        }
    }

    /// Number of points within `r` of `q` (the point itself included when it is in the cloud).
    pub fn count_within(&self, q: [f32; 3], r: f32) -> u32 {
        let mut n = 0;
        self.for_each_within(q, r, |_, _| n += 1);
        n
    }

    /// Distance to the nearest point within `max` (searching rings of cells), if any.
    pub fn nearest(&self, q: [f32; 3], max: f32) -> Option<f32> {
        let c = self.cell;
        let k = (
            (q[0] / c).floor() as i32,
            (q[1] / c).floor() as i32,
            (q[2] / c).floor() as i32,
        );
        let rings = (max / c).ceil() as i32 + 1;
        let mut best = f32::INFINITY;
        for ring in 0..=rings {
            if best.sqrt() < (ring as f32 - 1.0).max(0.0) * c {
                break;
            }
            for dx in -ring..=ring {
                for dy in -ring..=ring {
                    for dz in -ring..=ring {
                        if dx.abs() != ring && dy.abs() != ring && dz.abs() != ring {
                            continue;
                        }
                        if let Some(&(s, n)) = self.cells.get(&(k.0 + dx, k.1 + dy, k.2 + dz)) {
                            for &i in &self.order[s as usize..(s + n) as usize] {
                                let p = self.pts[i as usize];
                                let d2 = (p[0] - q[0]).powi(2)
                                    + (p[1] - q[1]).powi(2)
                                    + (p[2] - q[2]).powi(2);
                                best = best.min(d2);
                            }
                        }
                    }
                }
            }
        }
        let d = best.sqrt();
        (d <= max).then_some(d)
    }
}

/// Exact neighbour counts within `r` for every point (the point itself included), processed cell
/// by cell on a grid of cell size r/2: cells entirely inside a point's sphere are counted without
/// visiting their points, so dense regions (near the scanner) stay cheap.
pub fn count_all_within(pts: &[[f32; 3]], r: f32) -> Vec<u32> {
    use rayon::prelude::*;
    let g = Grid::new(pts, r / 2.0);
    let (cell, order, cells) = (g.cell, &g.order, &g.cells);
    let keys: Vec<(i32, i32, i32)> = cells.keys().copied().collect();
    // Points copied in cell order: the inner loops then read contiguous memory instead of
    // jumping through `order` across the whole cloud.
    let sp: Vec<[f32; 3]> = order.par_iter().map(|&i| pts[i as usize]).collect();
    let r2 = r * r;
    let results: Vec<Vec<(u32, u32)>> = keys
        .par_iter()
        .map(|&k| {
            let (s, n) = cells[&k];
            let mut nb: Vec<Neighbour> = Vec::with_capacity(125);
            for dx in -2..=2 {
                for dy in -2..=2 {
                    for dz in -2..=2 {
                        let kk = (k.0 + dx, k.1 + dy, k.2 + dz);
                        if let Some(&(s2, n2)) = cells.get(&kk) {
                            let mn = (kk.0 as f32 * cell, kk.1 as f32 * cell, kk.2 as f32 * cell);
                            nb.push((mn, (mn.0 + cell, mn.1 + cell, mn.2 + cell), s2, n2));
                        }
                    }
                }
            }
            let mut out = Vec::with_capacity(n as usize);
            for (qi, &pi) in order[s as usize..(s + n) as usize].iter().enumerate() {
                let q = sp[s as usize + qi];
                let mut c = 0u32;
                for &(mn, mx, s2, n2) in &nb {
                    let dmin = |a: f32, lo: f32, hi: f32| {
                        if a < lo {
                            lo - a
                        } else if a > hi {
                            a - hi
                        } else {
                            0.0
                        }
                    };
                    let dmax = |a: f32, lo: f32, hi: f32| (a - lo).abs().max((a - hi).abs());
                    let near = dmin(q[0], mn.0, mx.0).powi(2)
                        + dmin(q[1], mn.1, mx.1).powi(2)
                        + dmin(q[2], mn.2, mx.2).powi(2);
                    if near > r2 {
                        continue;
                    }
                    // A margin keeps the shortcut exact under f32 rounding.
                    let far = dmax(q[0], mn.0, mx.0).powi(2)
                        + dmax(q[1], mn.1, mx.1).powi(2)
                        + dmax(q[2], mn.2, mx.2).powi(2);
                    if far < r2 * (1.0 - 1e-5) {
                        c += n2;
                        continue;
                    }
                    c += sp[s2 as usize..(s2 + n2) as usize]
                        .iter()
                        .filter(|p| {
                            (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)
                                <= r2
                        })
                        .count() as u32;
                }
                out.push((pi, c));
            }
            out
        })
        .collect();
    let mut counts = vec![0u32; pts.len()];
    for v in results {
        for (i, c) in v {
            counts[i as usize] = c;
        }
    }
    counts
}
