//! Per-point geometric features for classical point-cloud classification (Weinmann et al.
//! 2015; Hackel et al. 2016): at each radius, the eigenvalues λ1 ≥ λ2 ≥ λ3 of the covariance of
//! the point's neighbours (the point included), normalised to sum 1 (e1, e2, e3), give
//!
//! | name | value |
//! |---|---|
//! | `linearity` | (e1 − e2) / e1 |
//! | `planarity` | (e2 − e3) / e1 |
//! | `scattering` | e3 / e1 |
//! | `omnivariance` | (e1 e2 e3)^(1/3) |
//! | `anisotropy` | (e1 − e3) / e1 |
//! | `eigenentropy` | −Σ ei ln ei (terms with ei = 0 are 0) |
//! | `change_of_curvature` | e3 / (e1 + e2 + e3) |
//! | `verticality` | 1 − \|nz\| (n: the eigenvector of λ3, the normal) |
//! | `normal_z` | \|nz\| |
//! | `density` | neighbours / (4/3 π r³) |
//!
//! named `NAME_rR` (`planarity_r0.1`), plus `height` (above the lowest point of the point's
//! cell of a 2D grid). A neighbourhood of fewer than three points gives 0 for every eigenvalue
//! feature. Neighbours are searched in a k-d tree (kiddo); points run in parallel, and the
//! result does not depend on the thread count.
#![deny(missing_docs)]

use kiddo::immutable::float::kdtree::ImmutableKdTree;
use kiddo::SquaredEuclidean;
use rayon::prelude::*;
use std::collections::HashMap;

/// Errors of feature computation.
#[derive(Debug, thiserror::Error)]
pub enum FeatureError {
    /// Bad settings.
    #[error("{0}")]
    Invalid(String),
}

/// What to compute.
#[derive(Clone, Debug, PartialEq)]
pub struct FeatureOptions {
    /// Neighbourhood radii (m).
    pub radii: Vec<f64>,
    /// Cell size of the ground grid (m) for `height`.
    pub ground_cell: f64,
    /// Neighbourhoods at radius r are taken from the cloud subsampled to voxels of r /
    /// `pyramid` (the first point of each voxel, weighted by the points it stands for, in
    /// `density`): Hackel et al. 2016's multi-scale pyramid, at most ≈ 3 `pyramid`² points per
    /// neighbourhood on a surface. 0: every point (exact).
    pub pyramid: f64,
}

impl Default for FeatureOptions {
    fn default() -> Self {
        FeatureOptions {
            radii: vec![0.1, 0.25, 0.5],
            ground_cell: 2.0,
            pyramid: 8.0,
        }
    }
}

/// The eigenvalue features of one neighbourhood, in the order of [`EIGEN_FEATURES`].
pub const EIGEN_FEATURES: [&str; 10] = [
    "linearity",
    "planarity",
    "scattering",
    "omnivariance",
    "anisotropy",
    "eigenentropy",
    "change_of_curvature",
    "verticality",
    "normal_z",
    "density",
];

/// Named float32 columns, one value per point.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Features {
    /// Column names.
    pub names: Vec<String>,
    /// Columns, in the order of `names`.
    pub columns: Vec<Vec<f32>>,
}

impl Features {
    /// The column called `name`.
    pub fn get(&self, name: &str) -> Option<&[f32]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
    }
}

/// The name of feature `f` at radius `r` (`planarity_r0.1`).
pub fn column_name(f: &str, r: f64) -> String {
    format!("{f}_r{r}")
}

/// The sums a neighbourhood's covariance comes from: its points relative to the query point.
#[derive(Clone, Copy, Debug, Default)]
pub struct Moments {
    /// Points.
    pub n: f64,
    /// The input points they stand for (density).
    pub weight: f64,
    /// Σ d.
    pub sum: [f64; 3],
    /// Σ d dᵀ (upper triangle: xx, xy, xz, yy, yz, zz).
    pub sum_sq: [f64; 6],
}

impl Moments {
    /// Adds the point at `d` from the query point, standing for `weight` points.
    #[inline]
    pub fn add(&mut self, d: [f64; 3], weight: f64) {
        self.n += 1.0;
        self.weight += weight;
        for k in 0..3 {
            self.sum[k] += d[k];
        }
        let [x, y, z] = d;
        let sq = [x * x, x * y, x * z, y * y, y * z, z * z];
        for k in 0..6 {
            self.sum_sq[k] += sq[k];
        }
    }
    /// The covariance (divided by n).
    fn covariance(&self) -> [[f64; 3]; 3] {
        let m = self.sum.map(|v| v / self.n);
        let s = self.sum_sq.map(|v| v / self.n);
        let (xx, xy, xz) = (s[0] - m[0] * m[0], s[1] - m[0] * m[1], s[2] - m[0] * m[2]);
        let (yy, yz, zz) = (s[3] - m[1] * m[1], s[4] - m[1] * m[2], s[5] - m[2] * m[2]);
        [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]
    }
}

/// The eigenvalue features of the points `p` (the neighbourhood, the point included) around
/// the query point `q`, at radius `r`, with `weight` points (the points the neighbours stand
/// for) for the density.
pub fn neighbourhood_features(q: [f64; 3], p: &[[f64; 3]], r: f64, weight: f64) -> [f64; 10] {
    let mut m = Moments::default();
    for x in p {
        m.add([x[0] - q[0], x[1] - q[1], x[2] - q[2]], 0.0);
    }
    m.weight = weight;
    moment_features(&m, r)
}

/// The eigenvalue features of a neighbourhood from its [`Moments`], at radius `r`.
pub fn moment_features(m: &Moments, r: f64) -> [f64; 10] {
    let density = m.weight / (4.0 / 3.0 * std::f64::consts::PI * r * r * r);
    let mut out = [0.0; 10];
    out[9] = density;
    if m.n < 3.0 {
        return out;
    }
    let e = geom::eigen::symmetric3(m.covariance());
    let (values, normal) = (e.values, e.vectors[2]);
    let sum: f64 = values.iter().sum();
    if !(sum > 0.0) {
        return out;
    }
    let [e1, e2, e3] = values.map(|v| (v / sum).max(0.0));
    let nz = normal[2].abs();
    out[0] = (e1 - e2) / e1;
    out[1] = (e2 - e3) / e1;
    out[2] = e3 / e1;
    out[3] = (e1 * e2 * e3).cbrt();
    out[4] = (e1 - e3) / e1;
    out[5] = -[e1, e2, e3]
        .iter()
        .filter(|&&e| e > 0.0)
        .map(|e| e * e.ln())
        .sum::<f64>();
    out[6] = e3 / (e1 + e2 + e3);
    out[7] = 1.0 - nz;
    out[8] = nz;
    out
}

/// Every feature of `xyz` (world metres).
pub fn compute(xyz: &[[f64; 3]], opts: &FeatureOptions) -> Result<Features, FeatureError> {
    if opts.radii.is_empty() || opts.radii.iter().any(|r| !(*r > 0.0)) {
        return Err(FeatureError::Invalid(format!(
            "radii must be positive metres, got {:?}",
            opts.radii
        )));
    }
    if !(opts.ground_cell > 0.0) {
        return Err(FeatureError::Invalid("ground_cell must be positive".into()));
    }
    if xyz.iter().flatten().any(|v| !v.is_finite()) {
        return Err(FeatureError::Invalid("coordinates must be finite".into()));
    }
    let origin = xyz.first().copied().unwrap_or([0.0; 3]);
    let local: Vec<[f64; 3]> = xyz
        .iter()
        .map(|p| [p[0] - origin[0], p[1] - origin[1], p[2] - origin[2]])
        .collect();
    if opts.pyramid < 0.0 || !opts.pyramid.is_finite() {
        return Err(FeatureError::Invalid(
            "pyramid must be 0 or positive".into(),
        ));
    }
    let mut out = Features::default();
    for &r in &opts.radii {
        let level = match opts.pyramid {
            0.0 => Level::exact(&local),
            k => Level::subsampled(&local, r / k),
        };
        let per_point = radius_features(&local, &level, r);
        for (k, f) in EIGEN_FEATURES.iter().enumerate() {
            out.names.push(column_name(f, r));
            out.columns
                .push(per_point.iter().map(|v| v[k] as f32).collect());
        }
    }
    out.names.push("height".into());
    out.columns.push(height(xyz, opts.ground_cell));
    Ok(out)
}

/// The eigenvalue features of every point at radius `r` over `level`. The points are grouped
/// in cells of r/2: one k-d tree query per cell (around its centre, out to r plus the cell's
/// half diagonal) gives candidates that every point of the cell then filters to its own
/// neighbours within r, so the result is exactly that of one query per point.
fn radius_features(points: &[[f64; 3]], level: &Level, r: f64) -> Vec<[f64; 10]> {
    let tree: ImmutableKdTree<f64, u64, 3, 32> = ImmutableKdTree::new_from_slice(&level.points);
    let cell = r;
    let key = |p: &[f64; 3]| p.map(|v| (v / cell).floor() as i64);
    let mut order: Vec<([i64; 3], u32)> = points
        .iter()
        .enumerate()
        .map(|(i, p)| (key(p), i as u32))
        .collect();
    order.par_sort_unstable();
    let groups: Vec<&[([i64; 3], u32)]> = order.chunk_by(|a, b| a.0 == b.0).collect();
    let reach = r + cell * 3f64.sqrt() / 2.0;
    let r2 = r * r;
    let per_group: Vec<Vec<(u32, [f64; 10])>> = groups
        .par_iter()
        .map_init(Candidates::default, |cand, g| {
            let centre = g[0].0.map(|v| (v as f64 + 0.5) * cell);
            cand.clear();
            for nb in tree.within_unsorted::<SquaredEuclidean>(&centre, reach * reach) {
                let i = nb.item as usize;
                cand.push(level.points[i], level.weights[i] as f64);
            }
            g.iter()
                .map(|&(_, i)| (i, moment_features(&cand.within(points[i as usize], r2), r)))
                .collect()
        })
        .collect();
    let mut out = vec![[0.0; 10]; points.len()];
    for (i, f) in per_group.into_iter().flatten() {
        out[i as usize] = f;
    }
    out
}

/// A cell's candidate neighbours, column by column (so the distance test vectorises).
#[derive(Default)]
struct Candidates {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    w: Vec<f64>,
}

impl Candidates {
    fn clear(&mut self) {
        for c in [&mut self.x, &mut self.y, &mut self.z, &mut self.w] {
            c.clear();
        }
    }
    fn push(&mut self, p: [f64; 3], w: f64) {
        self.x.push(p[0]);
        self.y.push(p[1]);
        self.z.push(p[2]);
        self.w.push(w);
    }
    /// The moments of the candidates within √`r2` of `q` (branch-free: each candidate adds
    /// itself times 0 or 1).
    fn within(&self, q: [f64; 3], r2: f64) -> Moments {
        let (mut n, mut w) = (0.0, 0.0);
        let mut s = [0.0f64; 3];
        let mut ss = [0.0f64; 6];
        for j in 0..self.x.len() {
            let (dx, dy, dz) = (self.x[j] - q[0], self.y[j] - q[1], self.z[j] - q[2]);
            let inside = if dx * dx + dy * dy + dz * dz <= r2 {
                1.0
            } else {
                0.0
            };
            n += inside;
            w += inside * self.w[j];
            let (mx, my, mz) = (inside * dx, inside * dy, inside * dz);
            s[0] += mx;
            s[1] += my;
            s[2] += mz;
            ss[0] += mx * dx;
            ss[1] += mx * dy;
            ss[2] += mx * dz;
            ss[3] += my * dy;
            ss[4] += my * dz;
            ss[5] += mz * dz;
        }
        Moments {
            n,
            weight: w,
            sum: s,
            sum_sq: ss,
        }
    }
}

/// The points neighbourhoods are taken from at one radius, each with the number of input
/// points it stands for.
struct Level {
    points: Vec<[f64; 3]>,
    weights: Vec<u32>,
}

impl Level {
    /// Every point.
    fn exact(p: &[[f64; 3]]) -> Level {
        Level {
            points: p.to_vec(),
            weights: vec![1; p.len()],
        }
    }
    /// The first point of each voxel of `size`, in input order.
    fn subsampled(p: &[[f64; 3]], size: f64) -> Level {
        let mut index: HashMap<[i64; 3], usize> = HashMap::new();
        let mut level = Level {
            points: vec![],
            weights: vec![],
        };
        for q in p {
            let key = q.map(|v| (v / size).floor() as i64);
            let i = *index.entry(key).or_insert_with(|| {
                level.points.push(*q);
                level.weights.push(0);
                level.points.len() - 1
            });
            level.weights[i] += 1;
        }
        level
    }
}

/// Height above the lowest point of each point's cell of a 2D grid of `cell` metres.
pub fn height(xyz: &[[f64; 3]], cell: f64) -> Vec<f32> {
    let key = |p: &[f64; 3]| ((p[0] / cell).floor() as i64, (p[1] / cell).floor() as i64);
    let mut lowest: HashMap<(i64, i64), f64> = HashMap::new();
    for p in xyz {
        let e = lowest.entry(key(p)).or_insert(f64::INFINITY);
        *e = e.min(p[2]);
    }
    xyz.iter()
        .map(|p| (p[2] - lowest[&key(p)]) as f32)
        .collect()
}
