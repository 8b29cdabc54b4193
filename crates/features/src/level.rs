//! The points one radius's neighbourhoods are taken from, and the grid its queries are
//! grouped in.

use crate::FeatureError;
use geom::{Aabb, DVec3};
use rayon::prelude::*;

/// Fine cells per coarse cell along each axis.
const FINE_PER_COARSE: u64 = 4;

/// The points neighbourhoods at one radius are taken from (one per voxel of the pyramid, or
/// every input point), sorted by coarse cell, then fine cell (about r/2), then voxel. The
/// level points are also the query points: each input point takes its voxel's features.
pub(crate) struct Level {
    /// Points, in cell order.
    pub points: Vec<[f64; 3]>,
    /// The number of input points each stands for.
    pub weights: Vec<u32>,
    /// Per input point, the index of the level point standing for it.
    pub voxel_of: Vec<u32>,
    /// The first level point of each fine cell, and `points.len()` at the end.
    pub fine_starts: Vec<u32>,
    /// The first fine cell of each coarse cell, and the number of fine cells at the end.
    pub coarse_starts: Vec<u32>,
}

/// How a point's integer voxel coordinates map to its sort key.
struct Grid {
    /// Voxel size (m).
    voxel: f64,
    /// Voxels per fine cell along each axis.
    per_fine: u64,
    /// Bits of a voxel's place in its fine cell, per axis.
    voxel_bits: u32,
    /// Bits of a coarse cell's coordinate, per axis.
    coarse_bits: u32,
    /// The cloud's lowest corner.
    min: [f64; 3],
}

impl Grid {
    /// Voxels of r / `pyramid` grouped in fine cells of about r/2 (`pyramid` 0: cells of r/2,
    /// each point its own voxel).
    fn new(points: &[[f64; 3]], r: f64, pyramid: f64) -> Result<Grid, FeatureError> {
        let (voxel, per_fine) = if pyramid > 0.0 {
            (r / pyramid, (pyramid / 2.0).round().max(1.0) as u64)
        } else {
            (r / 2.0, 1)
        };
        let cloud = points
            .par_iter()
            .fold(Aabb::empty, |mut b, p| {
                b.grow(DVec3::from_array(*p));
                b
            })
            .reduce(Aabb::empty, |a, b| a.union(&b));
        let (min, max) = (cloud.min.to_array(), cloud.max.to_array());
        let voxel_bits = u64::BITS - (per_fine - 1).leading_zeros();
        let coarse_span = (0..3)
            .map(|k| ((max[k] - min[k]) / voxel) as u64 / per_fine / FINE_PER_COARSE + 1)
            .max()
            .unwrap_or(1);
        let coarse_bits = u64::BITS - coarse_span.leading_zeros();
        // A key and a point's index share one u128 (a 16-byte sort).
        if 3 * (coarse_bits + 2 + voxel_bits) > 96 {
            return Err(FeatureError::Invalid(format!(
                "the cloud spans {coarse_span} cells of {:.3} m at radius {r} m: use larger radii \
                 or a smaller pyramid, or split the cloud",
                voxel * (per_fine * FINE_PER_COARSE) as f64
            )));
        }
        Ok(Grid {
            voxel,
            per_fine,
            voxel_bits,
            coarse_bits,
            min: if points.is_empty() { [0.0; 3] } else { min },
        })
    }
    /// The sort key of `p`: coarse cell, fine cell in it, voxel in that (most significant
    /// first).
    fn key(&self, p: &[f64; 3]) -> u128 {
        let v = [0, 1, 2].map(|k| ((p[k] - self.min[k]) / self.voxel).max(0.0) as u64);
        let fine = v.map(|c| c / self.per_fine);
        let mut key = 0u128;
        for c in fine.map(|f| f / FINE_PER_COARSE) {
            key = key << self.coarse_bits | c as u128;
        }
        for f in fine.map(|f| f % FINE_PER_COARSE) {
            key = key << 2 | f as u128;
        }
        for w in v.map(|c| c % self.per_fine) {
            key = key << self.voxel_bits | w as u128;
        }
        key
    }
    /// The part of a key naming the fine cell.
    fn fine_of(&self, key: u128) -> u128 {
        key >> (3 * self.voxel_bits)
    }
    /// The part of a key naming the coarse cell.
    fn coarse_of(&self, key: u128) -> u128 {
        key >> (3 * self.voxel_bits + 6)
    }
}

impl Level {
    /// The level of `points` at radius `r`: the first point (in input order) of each voxel of
    /// r / `pyramid`, or every point for `pyramid` 0.
    pub fn build(points: &[[f64; 3]], r: f64, pyramid: f64) -> Result<Level, FeatureError> {
        let grid = Grid::new(points, r, pyramid)?;
        // The key above a point's index, sorted: by cell, then input order.
        let mut keyed: Vec<u128> = points
            .par_iter()
            .enumerate()
            .map(|(i, p)| grid.key(p) << 32 | i as u128)
            .collect();
        keyed.par_sort_unstable();
        let key = |k: u128| k >> 32;
        let index = |k: u128| (k & u32::MAX as u128) as usize;
        let voxels: Vec<&[u128]> = if pyramid > 0.0 {
            keyed.chunk_by(|a, b| key(*a) == key(*b)).collect()
        } else {
            keyed.chunks(1).collect()
        };
        let mut voxel_of = vec![0u32; points.len()];
        let (mut fine_starts, mut coarse_starts) = (vec![], vec![]);
        for (v, members) in voxels.iter().enumerate() {
            for &k in *members {
                voxel_of[index(k)] = v as u32;
            }
            let (this, prev) = (key(members[0]), key(voxels[v.saturating_sub(1)][0]));
            if v == 0 || grid.fine_of(this) != grid.fine_of(prev) {
                if v == 0 || grid.coarse_of(this) != grid.coarse_of(prev) {
                    coarse_starts.push(fine_starts.len() as u32);
                }
                fine_starts.push(v as u32);
            }
        }
        fine_starts.push(voxels.len() as u32);
        coarse_starts.push(fine_starts.len() as u32 - 1);
        Ok(Level {
            points: voxels.iter().map(|g| points[index(g[0])]).collect(),
            weights: voxels.iter().map(|g| g.len() as u32).collect(),
            voxel_of,
            fine_starts,
            coarse_starts,
        })
    }
    /// The number of coarse cells.
    pub fn coarse_cells(&self) -> usize {
        self.coarse_starts.len() - 1
    }
    /// The fine cells of coarse cell `c`, each as the range of its level points.
    pub fn fine_cells(&self, c: usize) -> impl Iterator<Item = std::ops::Range<usize>> + '_ {
        let cells = self.coarse_starts[c] as usize..self.coarse_starts[c + 1] as usize;
        cells.map(|f| self.fine_starts[f] as usize..self.fine_starts[f + 1] as usize)
    }
    /// The level points of coarse cell `c`.
    pub fn coarse_points(&self, c: usize) -> std::ops::Range<usize> {
        let first = self.coarse_starts[c] as usize;
        let end = self.coarse_starts[c + 1] as usize;
        self.fine_starts[first] as usize..self.fine_starts[end] as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud(n: usize) -> Vec<[f64; 3]> {
        let mut next = crate::test_rng(9);
        (0..n)
            .map(|_| [next() * 3.0 - 7.0, next() * 2.0, next() * 0.5])
            .collect()
    }

    /// Every cell holds points of one cube of its size; the cells partition the level.
    fn check_cells(l: &Level, fine: f64) {
        let extent = |pts: &[[f64; 3]]| {
            (0..3)
                .map(|k| {
                    let v = pts.iter().map(|p| p[k]);
                    v.clone().fold(f64::MIN, f64::max) - v.fold(f64::MAX, f64::min)
                })
                .fold(0.0, f64::max)
        };
        let mut seen = 0;
        for c in 0..l.coarse_cells() {
            let range = l.coarse_points(c);
            assert_eq!(range.start, seen);
            assert!(extent(&l.points[range.clone()]) < fine * FINE_PER_COARSE as f64);
            for f in l.fine_cells(c) {
                assert_eq!(f.start, seen);
                assert!(!f.is_empty() && extent(&l.points[f.clone()]) < fine);
                seen = f.end;
            }
            assert_eq!(seen, range.end);
        }
        assert_eq!(seen, l.points.len());
    }

    #[test]
    fn without_a_pyramid_every_point_is_its_own_voxel() {
        let p = cloud(5000);
        let l = Level::build(&p, 0.2, 0.0).unwrap();
        assert_eq!(l.points.len(), p.len());
        assert!(l.weights.iter().all(|&w| w == 1));
        for (i, &v) in l.voxel_of.iter().enumerate() {
            assert_eq!(l.points[v as usize], p[i]);
        }
        check_cells(&l, 0.1);
    }

    #[test]
    fn a_pyramid_keeps_the_first_point_of_each_voxel() {
        let p = cloud(20000);
        let (r, k) = (1.0, 4.0);
        let l = Level::build(&p, r, k).unwrap();
        assert!(l.points.len() < p.len() / 2);
        // Each level point stands for the input points mapped to it: it is the first of
        // them, they lie in one voxel, and its weight counts them.
        let mut members = vec![vec![]; l.points.len()];
        for (i, &v) in l.voxel_of.iter().enumerate() {
            members[v as usize].push(i);
        }
        for (v, m) in members.iter().enumerate() {
            assert_eq!(l.points[v], p[m[0]]);
            assert_eq!(l.weights[v] as usize, m.len());
            let spread = (0..3)
                .map(|a| {
                    let x = m.iter().map(|&i| p[i][a]);
                    x.clone().fold(f64::MIN, f64::max) - x.fold(f64::MAX, f64::min)
                })
                .fold(0.0, f64::max);
            assert!(spread < r / k);
        }
        check_cells(&l, r / k * 2.0);
    }

    #[test]
    fn an_empty_cloud_has_no_cells() {
        let l = Level::build(&[], 0.1, 4.0).unwrap();
        assert_eq!(l.coarse_cells(), 0);
    }
}
