//! The neighbourhoods of one radius: exactly those of one k-d tree query per point, found
//! in two steps:
//! - one k-d tree (kiddo) query per coarse cell of the [`Level`] (a sphere around its points'
//!   bounding box, r wider) gives the candidates of all its points;
//! - per fine cell, the candidates are narrowed to those within r of the cell's bounding box,
//!   which its points then filter, two at a time, to their own neighbours.

use crate::lanes::{self, F2};
use crate::level::Level;
use crate::{moment_features, FeatureError, Moments};
use geom::{Aabb, DVec3};
use kiddo::immutable::float::kdtree::ImmutableKdTree;
use kiddo::SquaredEuclidean;
use rayon::prelude::*;

/// A [`Level`] with its k-d tree.
pub(crate) struct Index {
    /// The level.
    pub level: Level,
    tree: ImmutableKdTree<f64, u64, 3, 32>,
    /// The radius (m).
    r: f64,
}

impl Index {
    /// The index of `points` at radius `r` ([`Level::build`]).
    pub fn build(points: &[[f64; 3]], r: f64, pyramid: f64) -> Result<Index, FeatureError> {
        let level = Level::build(points, r, pyramid)?;
        let tree = ImmutableKdTree::new_from_slice(&level.points);
        Ok(Index { level, tree, r })
    }
}

/// The eigenvalue features of every point of the index's level at its radius, in level order.
pub(crate) fn radius_features(index: &Index) -> Vec<[f64; 10]> {
    let (level, tree, r) = (&index.level, &index.tree, index.r);
    let r2 = r * r;
    let per_coarse: Vec<Vec<[f64; 10]>> = (0..level.coarse_cells())
        .into_par_iter()
        .map_init(Scratch::default, |s, c| {
            let points = &level.points;
            let reach_box = bounds(&points[level.coarse_points(c)]);
            let reach = r + half_diagonal(&reach_box);
            s.coarse.clear();
            for nb in tree
                .within_unsorted::<SquaredEuclidean>(&reach_box.center().to_array(), reach * reach)
            {
                let i = nb.item as usize;
                s.coarse.push(points[i], level.weights[i] as f64);
            }
            let mut out = Vec::with_capacity(level.coarse_points(c).len());
            for cell in level.fine_cells(c) {
                let queries = &points[cell];
                s.coarse.near_box(&bounds(queries), r2, &mut s.fine);
                for pair in queries.chunks(PAIR) {
                    // A lone last query fills both lanes.
                    let q = [pair[0], pair[pair.len() - 1]];
                    let m = s.fine.within(q, r2);
                    out.extend(m[..pair.len()].iter().map(|m| moment_features(m, r)));
                }
            }
            out
        })
        .collect();
    per_coarse.concat()
}

/// The bounding box of some points.
fn bounds(points: &[[f64; 3]]) -> Aabb {
    let mut b = Aabb::empty();
    for p in points {
        b.grow(DVec3::from_array(*p));
    }
    b
}

/// Half the diagonal of `b`.
fn half_diagonal(b: &Aabb) -> f64 {
    (0.5 * b.extent()).length()
}

/// Per-thread buffers of [`radius_features`].
#[derive(Default)]
struct Scratch {
    coarse: Candidates,
    fine: Candidates,
}

/// Candidate neighbours: x, y, z and the number of input points each stands for.
#[derive(Default)]
struct Candidates {
    /// Storage; only the first `len` are candidates.
    p: Vec<[f64; 4]>,
    len: usize,
}

impl Candidates {
    fn clear(&mut self) {
        self.p.clear();
        self.len = 0;
    }
    fn as_slice(&self) -> &[[f64; 4]] {
        &self.p[..self.len]
    }
    fn push(&mut self, p: [f64; 3], w: f64) {
        self.p.truncate(self.len);
        self.p.push([p[0], p[1], p[2], w]);
        self.len += 1;
    }
    /// Writes into `out` the candidates for which `keep` holds, in order. Branch-free: every
    /// candidate is written at the next free place, which only a kept one advances.
    #[inline(always)]
    fn keep_if(&self, out: &mut Candidates, keep: impl Fn(&[f64; 4]) -> bool) {
        let src = self.as_slice();
        if out.p.len() < src.len() {
            out.p.resize(src.len(), [0.0; 4]);
        }
        let dst = &mut out.p[..src.len()];
        let mut k = 0;
        for (j, c) in src.iter().enumerate() {
            // k ≤ j always; the min tells the compiler so (no bounds check).
            let at = k.min(j);
            dst[at] = *c;
            k = at + keep(c) as usize;
        }
        out.len = k;
    }
    /// Writes into `out` the candidates within √`r2` of the box `b`.
    fn near_box(&self, b: &Aabb, r2: f64, out: &mut Candidates) {
        let (lo, hi) = (b.min, b.max);
        let gap = |v: f64, k: usize| v - v.max(lo[k]).min(hi[k]);
        self.keep_if(out, |c| {
            let (gx, gy, gz) = (gap(c[0], 0), gap(c[1], 1), gap(c[2], 2));
            gx * gx + gy * gy + gz * gz <= r2
        });
    }
    /// The moments of the candidates within √`r2` of each of the two query points `q`,
    /// branch-free (each candidate adds itself times 0 or 1). The queries are the two lanes
    /// of the sums, so each query's sums keep the candidates' order.
    fn within(&self, q: [[f64; 3]; PAIR], r2: f64) -> [Moments; PAIR] {
        #[allow(unused_unsafe)]
        // SAFETY: the kernel only needs SSE2, which every x86-64 CPU has.
        unsafe {
            within_pair(self.as_slice(), q, r2)
        }
    }
}

lanes::kernel! {
    /// [`Candidates::within`]'s loop.
    fn within_pair(cands: &[[f64; 4]], q: [[f64; 3]; PAIR], r2: f64) -> [Moments; PAIR] {
        let (qx, qy, qz) = (
            F2::new(q[0][0], q[1][0]),
            F2::new(q[0][1], q[1][1]),
            F2::new(q[0][2], q[1][2]),
        );
        let limit = F2::splat(r2);
        let zero = F2::splat(0.0);
        let (mut n, mut w, mut sx, mut sy, mut sz) = (zero, zero, zero, zero, zero);
        let (mut xx, mut xy, mut xz, mut yy, mut yz, mut zz) = (zero, zero, zero, zero, zero, zero);
        for c in cands {
            let dx = F2::splat(c[0]).sub(qx);
            let dy = F2::splat(c[1]).sub(qy);
            let dz = F2::splat(c[2]).sub(qz);
            let inside = dx.mul(dx).add(dy.mul(dy)).add(dz.mul(dz)).le_as_one(limit);
            let (mx, my, mz) = (inside.mul(dx), inside.mul(dy), inside.mul(dz));
            n = n.add(inside);
            w = w.add(inside.mul(F2::splat(c[3])));
            sx = sx.add(mx);
            sy = sy.add(my);
            sz = sz.add(mz);
            xx = xx.add(mx.mul(dx));
            xy = xy.add(mx.mul(dy));
            xz = xz.add(mx.mul(dz));
            yy = yy.add(my.mul(dy));
            yz = yz.add(my.mul(dz));
            zz = zz.add(mz.mul(dz));
        }
        let lanes = [n, w, sx, sy, sz, xx, xy, xz, yy, yz, zz].map(|v| v.to_array());
        std::array::from_fn(|l| Moments {
            n: lanes[0][l],
            weight: lanes[1][l],
            sum: [lanes[2][l], lanes[3][l], lanes[4][l]],
            sum_sq: [5, 6, 7, 8, 9, 10].map(|k| lanes[k][l]),
        })
    }
}

/// Query points [`Candidates::within`] takes at once.
const PAIR: usize = 2;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_two_lane_kernel_adds_exactly_what_a_scalar_loop_adds() {
        let mut next = crate::test_rng(5);
        let mut cands = Candidates::default();
        for _ in 0..333 {
            cands.push([next(), next(), next()], (next() * 5.0).floor() + 1.0);
        }
        let q = [[0.4, 0.5, 0.6], [0.1, 0.9, 0.2]];
        let r2 = 0.3 * 0.3;
        let got = cands.within(q, r2);
        for l in 0..2 {
            let mut want = Moments::default();
            for c in cands.as_slice() {
                let d = [c[0] - q[l][0], c[1] - q[l][1], c[2] - q[l][2]];
                if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= r2 {
                    want.add(d, c[3]);
                }
            }
            assert!(want.n > 10.0);
            let m = got[l];
            assert_eq!(
                (m.n, m.weight, m.sum, m.sum_sq),
                (want.n, want.weight, want.sum, want.sum_sq)
            );
        }
    }
}
