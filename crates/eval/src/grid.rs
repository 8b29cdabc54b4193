//! A uniform hash grid over a cloud for exact radius queries.

use rustc_hash::FxHashMap;

/// A cell's tight bounds (min, max).
type Neighbour3 = ((f32, f32, f32), (f32, f32, f32));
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
        let keyed = sorted_by_cell(pts, cell);
        let mut cells = FxHashMap::default();
        let mut i = 0;
        while i < keyed.len() {
            let k = keyed[i].0;
            let mut j = i + 1;
            while j < keyed.len() && keyed[j].0 == k {
                j += 1;
            }
            cells.insert(k, (i as u32, (j - i) as u32));
            i = j;
        }
        let order = keyed.into_iter().map(|k| k.1).collect();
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
}

/// Every point's cell key and index, sorted by key then index (keys computed once per point,
/// not once per comparison).
fn sorted_by_cell(pts: &[[f32; 3]], cell: f32) -> Vec<((i32, i32, i32), u32)> {
    use rayon::prelude::*;
    let key = |p: &[f32; 3]| {
        (
            (p[0] / cell).floor() as i32,
            (p[1] / cell).floor() as i32,
            (p[2] / cell).floor() as i32,
        )
    };
    let mut keyed: Vec<((i32, i32, i32), u32)> = pts
        .par_iter()
        .enumerate()
        .map(|(i, p)| (key(p), i as u32))
        .collect();
    keyed.par_sort_unstable();
    keyed
}

/// Exact neighbour counts within `r` for every point (the point itself included), processed cell
/// by cell on a grid of cell size r/2: cells entirely inside a point's sphere are counted without
/// visiting their points, so dense regions (near the scanner) stay cheap.
pub fn count_all_within(pts: &[[f32; 3]], r: f32) -> Vec<u32> {
    use rayon::prelude::*;
    let table = CellTable::new(pts, r / 2.0);
    let t = &table;
    let r2 = r * r;
    let sorted: Vec<u32> = (0..t.keys.len())
        .into_par_iter()
        .flat_map_iter(|c| {
            let nb = t.neighbours(c, 2);
            let (s, n) = t.spans[c];
            (s..s + n).map(move |j| {
                let j = j as usize;
                count_point([t.xs[j], t.ys[j], t.zs[j]], &nb, [&t.xs, &t.ys, &t.zs], r2)
            })
        })
        .collect();
    let mut counts = vec![0u32; pts.len()];
    for (&i, c) in table.order.iter().zip(sorted) {
        counts[i as usize] = c;
    }
    counts
}

/// The occupied cells of a grid in key order: each cell's span of the points (copied in cell
/// order as separate coordinate arrays, so the brute-force count runs as vector instructions)
/// and tight bounds, with an index of the (x, y) columns.
struct CellTable {
    /// Original index of each point, in cell order.
    order: Vec<u32>,
    xs: Vec<f32>,
    ys: Vec<f32>,
    zs: Vec<f32>,
    /// Cell keys, sorted (x, then y, then z).
    keys: Vec<(i32, i32, i32)>,
    /// (start, count) of each cell's points.
    spans: Vec<(u32, u32)>,
    /// Tight bounds of each cell's points: points on a surface fill a thin slab of their cell,
    /// so more neighbour cells fall wholly inside or outside a sphere than their cubes would.
    bounds: Vec<Neighbour3>,
    /// Range of `keys` of each (x, y) column.
    columns: FxHashMap<(i32, i32), (u32, u32)>,
}

impl CellTable {
    fn new(pts: &[[f32; 3]], cell: f32) -> CellTable {
        use rayon::prelude::*;
        let keyed = sorted_by_cell(pts, cell);
        let (mut keys, mut spans) = (vec![], vec![]);
        for (i, k) in keyed.iter().enumerate() {
            if keys.last() != Some(&k.0) {
                keys.push(k.0);
                spans.push((i as u32, 0));
            }
            spans.last_mut().expect("a cell").1 += 1;
        }
        let mut columns = FxHashMap::default();
        for (c, k) in keys.iter().enumerate() {
            columns.entry((k.0, k.1)).or_insert((c as u32, 0)).1 += 1;
        }
        let order: Vec<u32> = keyed.into_iter().map(|k| k.1).collect();
        let axis =
            |a: usize| -> Vec<f32> { order.par_iter().map(|&i| pts[i as usize][a]).collect() };
        let (xs, ys, zs) = (axis(0), axis(1), axis(2));
        let bounds = spans
            .par_iter()
            .map(|&(s, n)| {
                let span = s as usize..(s + n) as usize;
                let lo = |v: &[f32]| v.iter().fold(f32::INFINITY, |a, &b| -fmax(-a, -b));
                let hi = |v: &[f32]| v.iter().fold(f32::NEG_INFINITY, |a, &b| fmax(a, b));
                let (x, y, z) = (&xs[span.clone()], &ys[span.clone()], &zs[span]);
                ((lo(x), lo(y), lo(z)), (hi(x), hi(y), hi(z)))
            })
            .collect();
        CellTable {
            order,
            xs,
            ys,
            zs,
            keys,
            spans,
            bounds,
            columns,
        }
    }

    /// The occupied cells within `m` cells of cell `c` along every axis (itself included).
    fn neighbours(&self, c: usize, m: i32) -> Vec<Neighbour> {
        let k = self.keys[c];
        let mut nb = Vec::with_capacity(64);
        for dx in -m..=m {
            for dy in -m..=m {
                let Some(&(a, n)) = self.columns.get(&(k.0 + dx, k.1 + dy)) else {
                    continue;
                };
                let col = &self.keys[a as usize..(a + n) as usize];
                let first = col.partition_point(|q| q.2 < k.2 - m);
                for (i, q) in col.iter().enumerate().skip(first) {
                    if q.2 > k.2 + m {
                        break;
                    }
                    let cc = a as usize + i;
                    let (mn, mx) = self.bounds[cc];
                    nb.push((mn, mx, self.spans[cc].0, self.spans[cc].1));
                }
            }
        }
        nb
    }
}

/// `if a > b { a } else { b }`: one `maxss`, without `f32::max`'s NaN handling.
#[inline(always)]
fn fmax(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

/// Points within √`r2` of `q` among the neighbour cells `nb` (coordinates `xyz` in cell
/// order): cells wholly outside the sphere skipped, cells wholly inside counted whole, the rest
/// point by point.
#[inline(always)]
fn count_point(q: [f32; 3], nb: &[Neighbour], xyz: [&[f32]; 3], r2: f32) -> u32 {
    let mut c = 0u32;
    for &(mn, mx, s2, n2) in nb {
        // Nearest and farthest distance from q to the cell's box, per axis (lo ≤ hi).
        let dmin = |a: f32, lo: f32, hi: f32| fmax(fmax(lo - a, a - hi), 0.0);
        let dmax = |a: f32, lo: f32, hi: f32| fmax(a - lo, hi - a);
        let (nx, ny, nz) = (
            dmin(q[0], mn.0, mx.0),
            dmin(q[1], mn.1, mx.1),
            dmin(q[2], mn.2, mx.2),
        );
        if nx * nx + ny * ny + nz * nz > r2 {
            continue;
        }
        let (fx, fy, fz) = (
            dmax(q[0], mn.0, mx.0),
            dmax(q[1], mn.1, mx.1),
            dmax(q[2], mn.2, mx.2),
        );
        // A margin keeps the shortcut exact under f32 rounding.
        if fx * fx + fy * fy + fz * fz < r2 * (1.0 - 1e-5) {
            c += n2;
            continue;
        }
        let span = s2 as usize..(s2 + n2) as usize;
        c += count_in_sphere(
            &xyz[0][span.clone()],
            &xyz[1][span.clone()],
            &xyz[2][span],
            q,
            r2,
        );
    }
    c
}

/// How many of the points (`xs`, `ys`, `zs`) lie within √`r2` of `q`: a branch-free loop the
/// compiler vectorises.
fn count_in_sphere(xs: &[f32], ys: &[f32], zs: &[f32], q: [f32; 3], r2: f32) -> u32 {
    let mut c = 0u32;
    for ((x, y), z) in xs.iter().zip(ys).zip(zs) {
        let d2 = (x - q[0]) * (x - q[0]) + (y - q[1]) * (y - q[1]) + (z - q[2]) * (z - q[2]);
        c += u32::from(d2 <= r2);
    }
    c
}
