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
//!
//! With the multi-scale pyramid (Hackel et al. 2016; [`FeatureOptions::pyramid`]), each radius
//! r works on the cloud subsampled to voxels of r / `pyramid`: the neighbourhoods are taken
//! from the voxels' first points (weighted by the points they stand for), and every point
//! takes the features of its voxel's first point, at most one voxel diagonal away. Without it
//! (`pyramid` 0) every point has its own exact neighbourhood.
//!
//! Modules: `level` (the pyramid level and its cell grid, one sort), `search` (the k-d tree
//! query per coarse cell, the narrowing per fine cell, the two-lane filter), `lanes` (two f64
//! lanes in SSE2).
#![deny(missing_docs)]

mod lanes;
mod level;
mod search;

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
    /// Features at radius r are computed on the cloud subsampled to voxels of r / `pyramid`
    /// (the first point of each voxel, weighted by the points it stands for in `density`), and
    /// shared by the points of a voxel: Hackel et al. 2016's multi-scale pyramid, at most
    /// ≈ 3 `pyramid`² points per neighbourhood on a surface (about 50 at the default 4). 0:
    /// every point, exactly.
    pub pyramid: f64,
}

impl Default for FeatureOptions {
    fn default() -> Self {
        FeatureOptions {
            radii: vec![0.1, 0.25, 0.5],
            ground_cell: 2.0,
            pyramid: 4.0,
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

/// The eigenvalue features of a neighbourhood from its [`Moments`], at radius `r`.
pub fn moment_features(m: &Moments, r: f64) -> [f64; 10] {
    let density = m.weight / (4.0 / 3.0 * std::f64::consts::PI * r * r * r);
    let mut out = [0.0; 10];
    out[9] = density;
    if m.n < 3.0 {
        return out;
    }
    let e = geom::eigen::smallest3(m.covariance());
    let (values, normal) = (e.values, e.normal);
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
    // The radii's indexes at once (each one's k-d tree is built on one thread), beside the
    // ground grid (serial too).
    let (indexes, ground) = rayon::join(
        || {
            opts.radii
                .par_iter()
                .map(|&r| search::Index::build(&local, r, opts.pyramid))
                .collect::<Result<Vec<_>, _>>()
        },
        || height(xyz, opts.ground_cell),
    );
    let indexes = indexes?;
    for (index, &r) in indexes.iter().zip(&opts.radii) {
        let values = search::radius_features(index);
        out.spread(&values, &index.level.voxel_of, r);
    }
    out.names.push("height".into());
    out.columns.push(ground);
    Ok(out)
}

impl Features {
    /// Adds the columns of the level points' features `values` at radius `r`, spread to the
    /// input points (`voxel_of`).
    fn spread(&mut self, values: &[[f64; 10]], voxel_of: &[u32], r: f64) {
        for (k, f) in EIGEN_FEATURES.iter().enumerate() {
            // Per level point first: the spread then reads a small column, not the rows.
            let column: Vec<f32> = values.par_iter().map(|v| v[k] as f32).collect();
            self.names.push(column_name(f, r));
            self.columns
                .push(voxel_of.par_iter().map(|&v| column[v as usize]).collect());
        }
    }
}

/// A tiny deterministic generator of uniform [0, 1) values for the unit tests.
#[cfg(test)]
pub(crate) fn test_rng(mut s: u64) -> impl FnMut() -> f64 {
    move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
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
