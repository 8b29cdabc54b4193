//! `bim2scan bench --eval` and `--features`: how fast clouds are read and measured.

use crate::{density, read_cloud, EvalError};
use std::fmt;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How fast a cloud is read and its density computed ([`bench_cloud`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct CloudBench {
    /// Points.
    pub points: usize,
    /// Seconds to read the layers `eval` needs.
    pub read_s: f64,
    /// Seconds for the density at the radius.
    pub density_s: f64,
}

impl std::ops::AddAssign for CloudBench {
    fn add_assign(&mut self, o: CloudBench) {
        self.points += o.points;
        self.read_s += o.read_s;
        self.density_s += o.density_s;
    }
}

/// Reads `path` and computes its density at radius `r`, timing both.
pub fn bench_cloud(path: &Path, r: f64) -> Result<CloudBench, EvalError> {
    let t = Instant::now();
    let c = read_cloud(path)?;
    let read_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let d = density(&c, r);
    Ok(CloudBench {
        points: d.len(),
        read_s,
        density_s: t.elapsed().as_secs_f64(),
    })
}

/// [`bench_cloud`] of several files, each and in all (prints as the report).
pub struct CloudsBench {
    /// Each file.
    pub files: Vec<(PathBuf, CloudBench)>,
    /// All of them.
    pub total: CloudBench,
}

/// [`bench_cloud`] of every file of `paths` at radius `r`.
pub fn bench_clouds(paths: &[PathBuf], r: f64) -> Result<CloudsBench, EvalError> {
    let mut out = CloudsBench {
        files: vec![],
        total: CloudBench::default(),
    };
    for p in paths {
        let b = bench_cloud(p, r)?;
        out.total += b;
        out.files.push((p.clone(), b));
    }
    Ok(out)
}

impl fmt::Display for CloudsBench {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        for (p, b) in &self.files {
            writeln!(
                f,
                "{}: {} points, read {:.2} s, density {:.2} s",
                p.display(),
                b.points,
                b.read_s,
                b.density_s
            )?;
        }
        let t = &self.total;
        let rate = |s: f64| t.points as f64 / s / 1e6;
        writeln!(
            f,
            "{} points: read {:.2} M points/s, density {:.2} M points/s ({:.1} s, {} threads)",
            t.points,
            rate(t.read_s),
            rate(t.density_s),
            t.density_s,
            rayon::current_num_threads()
        )
    }
}

/// Per-point features of one cloud, timed on the cloud subsampled to voxels and on all of
/// it ([`bench_features`]).
pub struct FeatureBench {
    /// The file.
    pub path: PathBuf,
    /// The settings.
    pub options: features::FeatureOptions,
    /// The voxel size (m).
    pub voxel: f64,
    /// (points, seconds) of the subsampled cloud, then of the whole one.
    pub runs: [(usize, f64); 2],
}

/// Reads `path`, keeps the first point of each voxel of `voxel` metres (a world-aligned grid,
/// in file order), and times [`features::compute`] with `options` on that and on the whole
/// cloud.
pub fn bench_features(
    path: &Path,
    voxel: f64,
    options: &features::FeatureOptions,
) -> Result<FeatureBench, EvalError> {
    let c = read_cloud(path)?;
    let all: Vec<[f64; 3]> = (0..c.len()).map(|i| c.world(i).to_array()).collect();
    let mut seen = rustc_hash::FxHashSet::default();
    let sub: Vec<[f64; 3]> = all
        .iter()
        .filter(|p| seen.insert(p.map(|v| (v / voxel).floor() as i64)))
        .copied()
        .collect();
    let time = |xyz: &[[f64; 3]]| -> Result<(usize, f64), EvalError> {
        let t = Instant::now();
        features::compute(xyz, options)?;
        Ok((xyz.len(), t.elapsed().as_secs_f64()))
    };
    Ok(FeatureBench {
        path: path.to_path_buf(),
        options: options.clone(),
        voxel,
        runs: [time(&sub)?, time(&all)?],
    })
}

impl fmt::Display for FeatureBench {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        let o = &self.options;
        writeln!(
            f,
            "{}: features at radii {:?} m (pyramid {}, ground cell {} m), {} threads",
            self.path.display(),
            o.radii,
            o.pyramid,
            o.ground_cell,
            rayon::current_num_threads()
        )?;
        let names = [
            format!("subsampled to {} m voxels", self.voxel),
            "whole".into(),
        ];
        for (name, (n, s)) in names.iter().zip(self.runs) {
            let rate = n as f64 / s / 1e6;
            writeln!(f, "  {name}: {n} points in {s:.2} s: {rate:.2} M points/s")?;
        }
        Ok(())
    }
}
