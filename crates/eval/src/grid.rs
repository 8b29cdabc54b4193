//! A uniform hash grid over a cloud for exact radius queries.

use rustc_hash::FxHashMap;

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
        let key = |p: &[f32; 3]| ((p[0] / cell).floor() as i32, (p[1] / cell).floor() as i32, (p[2] / cell).floor() as i32);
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
        Grid { pts, cell, order, cells }
    }

    /// Calls `f(index, distance²)` for every point within `r` (≤ cell size) of `q`.
    pub fn for_each_within(&self, q: [f32; 3], r: f32, mut f: impl FnMut(u32, f32)) {
        let r2 = r * r;
        let c = self.cell;
        let k = ((q[0] / c).floor() as i32, (q[1] / c).floor() as i32, (q[2] / c).floor() as i32);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(&(s, n)) = self.cells.get(&(k.0 + dx, k.1 + dy, k.2 + dz)) {
                        for &i in &self.order[s as usize..(s + n) as usize] {
                            let p = self.pts[i as usize];
                            let d2 = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2);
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
        let k = ((q[0] / c).floor() as i32, (q[1] / c).floor() as i32, (q[2] / c).floor() as i32);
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
                                let d2 = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2);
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
