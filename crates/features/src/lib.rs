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

/// The eigenvalue features of the points `p` (the neighbourhood, the point included), at
/// radius `r`, with `weight` points (the points the neighbours stand for) for the density.
pub fn neighbourhood_features(p: &[[f64; 3]], r: f64, weight: f64) -> [f64; 10] {
    let density = weight / (4.0 / 3.0 * std::f64::consts::PI * r * r * r);
    let mut out = [0.0; 10];
    out[9] = density;
    if p.len() < 3 {
        return out;
    }
    let n = p.len() as f64;
    let mut mean = [0.0; 3];
    for q in p {
        for k in 0..3 {
            mean[k] += q[k] / n;
        }
    }
    let mut c = [[0.0; 3]; 3];
    for q in p {
        let d = [q[0] - mean[0], q[1] - mean[1], q[2] - mean[2]];
        for i in 0..3 {
            for j in 0..3 {
                c[i][j] += d[i] * d[j] / n;
            }
        }
    }
    let e = geom::eigen::symmetric3(c);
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
        let tree: ImmutableKdTree<f64, u64, 3, 32> = ImmutableKdTree::new_from_slice(&level.points);
        let per_point: Vec<[f64; 10]> = local
            .par_iter()
            .map_init(Vec::new, |buf, q| {
                buf.clear();
                let mut weight = 0.0;
                for nb in tree.within_unsorted::<SquaredEuclidean>(q, r * r) {
                    buf.push(level.points[nb.item as usize]);
                    weight += level.weights[nb.item as usize] as f64;
                }
                neighbourhood_features(buf, r, weight)
            })
            .collect();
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
