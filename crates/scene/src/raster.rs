//! Angular rasterisation of a terrestrial scan: the nearest hit of every ray of a scan grid,
//! found by visiting each triangle's cells instead of tracing each ray through the BVH.
//!
//! A terrestrial scan fires all its rays from one point, in directions
//! [`geom::direction_from_angles`]`(heads[l], mirrors[s])` (rounded to `f32`): every mirror
//! line `l` lies in the vertical plane through the scanner at head angle `heads[l]`. For each
//! triangle, the lines whose plane comes near it follow from its azimuths; in each such plane
//! the triangle (clipped to a thin slab around the plane) projects to a convex polygon whose
//! mirror angles bound the samples it can be hit by. Those cells are tested with the very ray
//! test the BVH uses ([`geom::intersect_triangle_watertight`]), and every cell keeps the
//! minimum of `(t, triangle)`: the result is identical, bit for bit, to a plain ray cast.
//!
//! Why the bounds are exact: the ray test is evaluated in `f64`, so a ray reports a hit only
//! when its `f32` direction passes through the triangle up to ~10⁻¹⁵ rad; the `f32` rounding of
//! the direction moves it by < 2·10⁻⁷ rad from the ideal grid direction. A hit of the ideal
//! direction `d` within angle ε of point `p` of the triangle puts `p` within `|p|·ε` of `d`'s
//! plane, and the projection of `p` on that plane within ε of `d`: clipping the triangle to
//! that slab and widening the projected angles by ε (here 10⁻⁶ rad plus a term for badly
//! conditioned triangles) cannot lose a cell.
//!
//! Triangles are processed nearest first (by their distance to the scanner): a cell already
//! holding a hit nearer than a triangle's nearest point is not tested again, and directions
//! outside a triangle's edge planes (widened by ε) are rejected before a ray is prepared. One
//! setup serves a group of 8 lines: the triangle is clipped to the wedge of azimuths
//! their slabs reach and projected on the middle plane. Work is split in sectors of whole
//! lines, so sectors run in parallel and the output does not depend on the thread count.
//!
//! With a footprint ([`ScanRaster::with_footprint`]) every triangle's cells are widened by the
//! beam's angular radius and origin offset, and each cell names the [`COVER`] triangles its
//! footprint can reach with the smallest lower bounds on where, which lets the simulator
//! compute sub-ray hits without tracing. Design notes: `shared/design/tls-raster.md`.

use crate::{Hit, Scene};
use geom::{intersect_triangle_watertight, DVec3, PreparedRay, Vec3};
use rayon::prelude::*;
use std::f64::consts::{PI, TAU};

/// Angular margin (rad) of every triangle's cell bounds.
const EPS: f64 = 1e-6;

/// Triangles recorded per cell by [`ScanRaster::cast_lines_footprint`].
pub const COVER: usize = 4;

/// Lines sharing one triangle setup (see [`ScanRaster::raster_group`]).
const GROUP: u32 = 8;

/// The cell of a ray that hits nothing.
pub const EMPTY: u64 = u64::MAX;

/// A triangle prepared for one station.
/// What preparing a triangle for a scan needs: the scanner origin, the head angles, the
/// range limit and the footprint's angular radius and origin offset.
struct TriangleSetup<'a> {
    o64: DVec3,
    heads: &'a [f64],
    head_step: f64,
    lines: u32,
    t_max: f64,
    fp_angle: f64,
    fp_offset: f64,
}

impl TriangleSetup<'_> {
    /// A triangle's bounds and the line intervals its cells can reach (up to 4; a plane is
    /// met twice when the head turns a full circle), or `None` beyond the range limit.
    fn prepare(&self, scene: &Scene, prim: u32) -> Option<PrimLines> {
        let TriangleSetup {
            o64,
            heads,
            head_step,
            lines,
            fp_angle,
            fp_offset,
            ..
        } = *self;
        let t_max64 = self.t_max;
        let tri = scene.prim_triangle(prim);
        let v = tri.map(|p| p.as_dvec3() - o64);
        let r_max = v.iter().map(|p| p.length()).fold(0.0, f64::max);
        let q = crate::closest_on_triangle(DVec3::ZERO, v[0], v[1], v[2]);
        let r_min = q.length();
        if (r_min - fp_offset) * (1.0 - 1e-6) >= t_max64 || r_max == 0.0 {
            return None;
        }
        // Conditioning: the angle each edge subtends (tiny for edges seen end-on).
        let mut s_min = f64::INFINITY;
        for i in 0..3 {
            let (a, b) = (v[i], v[(i + 1) % 3]);
            let den = a.length() * b.length();
            s_min = s_min.min(if den > 0.0 {
                a.cross(b).length() / den
            } else {
                0.0
            });
        }
        // A ray leaving within `fp_offset` of the scanner reaches a point at distance
        // ≥ r_min within asin(fp_offset / r_min) of the direction from the scanner.
        let fp = if fp_offset > 0.0 {
            fp_angle + (1.01 * fp_offset / r_min.max(1e-9)).min(1.0).asin()
        } else {
            fp_angle
        };
        let eps = (EPS + 1e-12 / s_min.max(1e-300) + fp).min(4.0);
        let r_min = (r_min - fp_offset).max(0.0);
        let w = eps * r_max * (1.0 + 1e-9) + 1e-12;
        let touching = r_min <= 2.0 * w || eps >= 1.0;
        let t_lo = (r_min * (1.0 - 1e-6)) as f32;
        let prep = Prep {
            prim,
            t_lo_bits: if touching { 0 } else { t_lo.to_bits() },
            eps,
            w,
            touching,
            beta: 0.0,
        };
        let all = ([(0, lines.saturating_sub(1)), (0, 0), (0, 0), (0, 0)], 1u8);
        let p2 = v.map(|p| (p.x, p.y));
        let rho = origin_distance_2d(&p2);
        if touching || rho <= w * (1.0 + 1e-9) + 1e-12 {
            return Some((prep, all.0, all.1));
        }
        let a0 = atan2_fast(p2[0].1, p2[0].0);
        let d1 = wrap(atan2_fast(p2[1].1, p2[1].0) - a0);
        let d2 = wrap(atan2_fast(p2[2].1, p2[2].0) - a0);
        let beta = (w / rho).min(1.0).asin() + eps + 2.0 * ATAN2_ERR;
        let prep = Prep {
            beta: if beta < 1e-3 { beta } else { 0.0 },
            ..prep
        };
        let lo = a0 + d1.min(d2).min(0.0) - beta;
        let hi = a0 + d1.max(d2).max(0.0) + beta;
        if hi - lo >= PI {
            return Some((prep, all.0, all.1));
        }
        let (h0, h1) = (heads[0], heads[heads.len() - 1]);
        let k0 = ((h0 - hi) / PI).floor() as i64;
        let k1 = ((h1 - lo) / PI).ceil() as i64;
        let mut out = [(0u32, 0u32); 4];
        let mut n = 0u8;
        for k in k0..=k1 {
            let off = k as f64 * PI;
            if let Some(r) = index_range(heads, head_step, lo + off, hi + off) {
                if n == 4 {
                    return Some((prep, all.0, all.1));
                }
                out[n as usize] = r;
                n += 1;
            }
        }
        (n > 0).then_some((prep, out, n))
    }
}

/// Sector lists, nearest first, built in parallel over groups of sectors (each group scans the
/// sorted triangles and keeps those reaching its lines).
fn sector_lists(
    scene: &Scene,
    per_prim: &[PrimLines],
    order: &[(u32, u32)],
    sectors: usize,
    sector_lines: u32,
) -> Vec<Vec<Entry>> {
    let up = |x: f64| {
        let f = x as f32;
        if (f as f64) < x {
            f.next_up()
        } else {
            f
        }
    };
    let groups = (rayon::current_num_threads() * 4).clamp(1, sectors.max(1));
    let per_group = sectors.div_ceil(groups).max(1);
    let lists: Vec<Vec<Vec<Entry>>> = (0..groups)
        .into_par_iter()
        .map(|g| {
            let s0 = g * per_group;
            let s1 = ((g + 1) * per_group).min(sectors);
            let mut v: Vec<Vec<Entry>> = vec![Vec::new(); s1.saturating_sub(s0)];
            if s0 >= s1 {
                return v;
            }
            let (la, lb) = (s0 as u32 * sector_lines, s1 as u32 * sector_lines - 1);
            for &(_, i) in order {
                let (prep, iv, n) = &per_prim[i as usize];
                let mut entry: Option<Entry> = None;
                for &(a, b) in &iv[..*n as usize] {
                    if b < la || a > lb {
                        continue;
                    }
                    let e = *entry.get_or_insert_with(|| Entry {
                        tri: scene.prim_triangle(prep.prim),
                        prim: prep.prim,
                        t_lo_bits: prep.t_lo_bits,
                        eps: up(prep.eps),
                        w: if prep.touching {
                            f32::INFINITY
                        } else {
                            up(prep.w)
                        },
                        beta: up(prep.beta),
                        l0: 0,
                        l1: 0,
                    });
                    let first = ((a / sector_lines) as usize).max(s0);
                    let last = ((b / sector_lines) as usize).min(s1 - 1);
                    for sc in first..=last {
                        let sc32 = sc as u32;
                        v[sc - s0].push(Entry {
                            l0: a.max(sc32 * sector_lines),
                            l1: b.min((sc32 + 1) * sector_lines - 1),
                            ..e
                        });
                    }
                }
            }
            v
        })
        .collect();
    lists.into_iter().flatten().collect()
}

/// A triangle's setup with its line intervals (up to 4) and how many are used.
type PrimLines = (Prep, [(u32, u32); 4], u8);

#[derive(Clone, Copy)]
struct Prep {
    prim: u32,
    /// Lower bound of any hit's `t` (as `f32` bits; positive floats order as integers).
    t_lo_bits: u32,
    /// Angular margin (rad).
    eps: f64,
    /// Half width (m) of the slab around a line's plane the triangle is clipped to.
    w: f64,
    /// The scanner (nearly) touches the triangle: every sample of its lines is a candidate.
    touching: bool,
    /// Azimuth margin (rad) of the slab around any line's plane, where the triangle lies;
    /// 0 when the triangle comes near the vertical axis (lines are then handled one by one).
    beta: f64,
}

/// One triangle's line interval inside a sector list, with what rasterising it needs (kept
/// inline: sectors stream their entries instead of gathering triangles from the scene).
#[derive(Clone, Copy)]
struct Entry {
    tri: [Vec3; 3],
    prim: u32,
    t_lo_bits: u32,
    /// Angular margin (rad), rounded up.
    eps: f32,
    /// Slab half width (m), rounded up; infinite when the scanner touches the triangle.
    w: f32,
    /// Azimuth margin (rad), rounded up; 0: rasterise line by line.
    beta: f32,
    l0: u32,
    l1: u32,
}

/// Statistics of a rasterised scan.
#[derive(Clone, Debug, Default)]
pub struct RasterStats {
    /// Triangles that can be hit (within range).
    pub triangles: usize,
    /// (triangle, line interval) entries over all sectors.
    pub entries: usize,
    /// Seconds spent preparing (bounds, sorting, binning).
    pub prepare_seconds: f64,
}

/// A scan grid prepared for angular rasterisation against one [`Scene`].
pub struct ScanRaster<'s> {
    scene: &'s Scene,
    origin: Vec3,
    o64: DVec3,
    heads: Vec<f64>,
    head_sc: Vec<(f64, f64)>,
    mirrors: Vec<f64>,
    mirror_sc: Vec<(f64, f64)>,
    mirror_step: f64,
    t_max: f32,
    sector_lines: u32,
    /// Prepared with a footprint: cells record the [`COVER`] triangles their footprint can
    /// reach with the smallest distance bounds.
    footprint: bool,
    /// The footprint's origin offset (m).
    fp_offset: f64,
    /// Turns `k` such that a mirror angle range shifted by `k·2π` can meet the mirror angles.
    mirror_turns: (i64, i64),
    /// Per sector of lines: its triangles' entries, nearest first.
    sector_entries: Vec<Vec<Entry>>,
    stats: RasterStats,
}

/// Wraps an angle difference (within ±3π) into (−π, π].
#[inline]
fn wrap(mut a: f64) -> f64 {
    while a > PI {
        a -= TAU;
    }
    while a <= -PI {
        a += TAU;
    }
    a
}

/// Error bound (rad) of [`atan2_fast`].
const ATAN2_ERR: f64 = 1e-9;

/// `atan2(y, x)` in [−π, π] to within [`ATAN2_ERR`]: octant reduction, then
/// `atan(t) = π/4 + atan((t − 1)/(t + 1))` above tan(π/8) and a degree-19 odd Taylor
/// polynomial (truncation error < 4·10⁻¹⁰ for |u| ≤ tan(π/8)).
#[inline]
fn atan2_fast(y: f64, x: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    let swap = ay > ax;
    let (num, den) = if swap { (ax, ay) } else { (ay, ax) };
    if den == 0.0 {
        return 0.0;
    }
    let t = num / den;
    let (u, base) = if t > 0.414_213_562_373_095_1 {
        ((t - 1.0) / (t + 1.0), PI / 4.0)
    } else {
        (t, 0.0)
    };
    let u2 = u * u;
    let mut p = -1.0 / 19.0;
    for k in (0..9).rev() {
        let c = if k % 2 == 0 { 1.0 } else { -1.0 } / (2 * k + 1) as f64;
        p = p * u2 + c;
    }
    let mut a = base + p * u;
    if swap {
        a = PI / 2.0 - a;
    }
    if x < 0.0 {
        a = PI - a;
    }
    if y < 0.0 {
        -a
    } else {
        a
    }
}

/// Distance of the origin to the 2-D triangle `p` (0 when inside).
fn origin_distance_2d(p: &[(f64, f64); 3]) -> f64 {
    let cross = |a: (f64, f64), b: (f64, f64)| a.0 * b.1 - a.1 * b.0;
    let s: [f64; 3] = [0, 1, 2].map(|i| cross(p[i], p[(i + 1) % 3]));
    if (s[0] >= 0.0 && s[1] >= 0.0 && s[2] >= 0.0) || (s[0] <= 0.0 && s[1] <= 0.0 && s[2] <= 0.0) {
        return 0.0;
    }
    let mut best = f64::INFINITY;
    for i in 0..3 {
        let (a, b) = (p[i], p[(i + 1) % 3]);
        let d = (b.0 - a.0, b.1 - a.1);
        let l2 = d.0 * d.0 + d.1 * d.1;
        let t = if l2 > 0.0 {
            (-(a.0 * d.0 + a.1 * d.1) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let q = (a.0 + d.0 * t, a.1 + d.1 * t);
        best = best.min((q.0 * q.0 + q.1 * q.1).sqrt());
    }
    best
}

/// Indices `i` of the sorted `angles` with `lo <= angles[i] <= hi` (empty when `lo > hi`):
/// estimated from the mean step `step` (angles are usually uniform), then corrected exactly.
#[inline]
fn index_range(angles: &[f64], step: f64, lo: f64, hi: f64) -> Option<(u32, u32)> {
    let n = angles.len();
    let (first, last) = (angles[0], angles[n - 1]);
    if hi < first || lo > last || lo > hi {
        return None;
    }
    let est = |x: f64| {
        if step > 0.0 {
            (((x - first) / step).max(0.0) as usize).min(n - 1)
        } else {
            0
        }
    };
    // a: first index with angles[a] >= lo.
    let mut a = est(lo);
    while a > 0 && angles[a - 1] >= lo {
        a -= 1;
    }
    while a < n && angles[a] < lo {
        a += 1;
    }
    // b: one past the last index with angles[b - 1] <= hi.
    let mut b = est(hi);
    while b < n && angles[b] <= hi {
        b += 1;
    }
    while b > 0 && angles[b - 1] > hi {
        b -= 1;
    }
    (a < b).then(|| (a as u32, b as u32 - 1))
}

impl<'s> ScanRaster<'s> {
    /// Prepares the scan of `scene` from `origin` (local coordinates) over the grid of
    /// strictly increasing head angles `heads` (one per line) and mirror angles `mirrors` (one
    /// per sample, spanning less than a full turn), hits with `0 < t < t_max`. Sectors of
    /// `sector_lines` lines are the unit of work of [`ScanRaster::cast_lines`].
    pub fn new(
        scene: &'s Scene,
        origin: Vec3,
        heads: &[f64],
        mirrors: &[f64],
        t_max: f32,
        sector_lines: u32,
    ) -> ScanRaster<'s> {
        Self::with_footprint(scene, origin, heads, mirrors, t_max, sector_lines, None)
    }

    /// As [`ScanRaster::new`], for beams whose rays leave within `offset` (m) of `origin` and
    /// within `angle` (rad) of the cell's direction, `footprint = Some((angle, offset))`:
    /// every triangle's cells are widened so that
    /// [`ScanRaster::cast_lines_footprint`] can name all triangles any such ray can hit.
    pub fn with_footprint(
        scene: &'s Scene,
        origin: Vec3,
        heads: &[f64],
        mirrors: &[f64],
        t_max: f32,
        sector_lines: u32,
        footprint: Option<(f64, f64)>,
    ) -> ScanRaster<'s> {
        let (fp_angle, fp_offset) = footprint.unwrap_or((0.0, 0.0));
        let t0 = std::time::Instant::now();
        let o64 = origin.as_dvec3();
        let lines = heads.len() as u32;
        let sector_lines = sector_lines.max(1);
        let sectors = lines.div_ceil(sector_lines) as usize;
        let t_max64 = t_max as f64;
        let head_step = mean_step(heads);
        let setup = TriangleSetup {
            o64,
            heads,
            head_step,
            lines,
            t_max: t_max64,
            fp_angle,
            fp_offset,
        };
        let per_prim: Vec<PrimLines> = (0..scene.triangle_count() as u32)
            .into_par_iter()
            .filter_map(|prim| setup.prepare(scene, prim))
            .collect();
        let mut order: Vec<(u32, u32)> = per_prim
            .iter()
            .enumerate()
            .map(|(i, p)| (p.0.t_lo_bits, i as u32))
            .collect();
        order.par_sort_unstable();
        let sector_entries = sector_lists(scene, &per_prim, &order, sectors, sector_lines);
        let (m0, m1) = (mirrors[0], mirrors[mirrors.len() - 1]);
        let mirror_turns = (
            ((m0 - 3.0 * PI - 1.0) / TAU).floor() as i64,
            ((m1 + PI + 1.0) / TAU).ceil() as i64,
        );
        let stats = RasterStats {
            triangles: order.len(),
            entries: sector_entries.iter().map(|v| v.len()).sum(),
            prepare_seconds: t0.elapsed().as_secs_f64(),
        };
        ScanRaster {
            scene,
            origin,
            o64,
            head_sc: heads.iter().map(|h| h.sin_cos()).collect(),
            heads: heads.to_vec(),
            mirror_sc: mirrors.iter().map(|m| m.sin_cos()).collect(),
            mirror_step: mean_step(mirrors),
            mirrors: mirrors.to_vec(),
            t_max,
            sector_lines,
            footprint: footprint.is_some(),
            fp_offset,
            mirror_turns,
            sector_entries,
            stats,
        }
    }

    /// Preparation statistics.
    pub fn stats(&self) -> &RasterStats {
        &self.stats
    }

    /// The exact (f64) grid direction of cell `(line, sample)`.
    #[inline]
    fn ideal_dir(&self, line: usize, sample: usize) -> DVec3 {
        let (sh, ch) = self.head_sc[line];
        let (sm, cm) = self.mirror_sc[sample];
        DVec3::new(cm * ch, cm * sh, sm)
    }

    /// The reach test of entry `e`: its edge planes seen from the scanner, widened by its
    /// margin (everything passes for triangles the scanner touches or that are degenerate).
    fn reach(&self, e: &Entry) -> Reach {
        if e.w == f32::INFINITY {
            return Reach::All;
        }
        let v = e.tri.map(|q| q.as_dvec3() - self.o64);
        let mut n = [DVec3::ZERO; 3];
        for i in 0..3 {
            n[i] = v[i].cross(v[(i + 1) % 3]);
        }
        let side = n[0].dot(v[2]);
        let len = n.map(|x| x.length());
        if !(side.abs() > 1e-9 * len[0] * v[2].length()) || len.iter().any(|&l| !(l > 0.0)) {
            return Reach::All;
        }
        let sg = side.signum();
        let pn = n[0] + n[1] + n[2];
        let pn = pn / pn.length().max(1e-300);
        Reach::Cone {
            n: [0, 1, 2].map(|i| n[i] * (sg / len[i])),
            sin_phi: (e.eps as f64).min(1.0).sin(),
            plane_n: pn,
            plane_d: (pn.dot(v[0]).abs() - self.fp_offset).max(0.0),
            phi: e.eps as f64,
        }
    }

    /// The ray of cell `(line, sample)`: exactly the simulator's central ray.
    #[inline]
    fn ray(&self, line: usize, sample: usize) -> PreparedRay {
        PreparedRay::new(self.origin, self.ideal_dir(line, sample).as_vec3())
    }

    /// Nearest hits of lines `l0..l1`: `out[(l - l0) * samples + s]` is the minimum of
    /// `(t.to_bits() << 32 | triangle)` over the hits of ray `(l, s)`, or [`EMPTY`].
    pub fn cast_lines(&self, l0: u32, l1: u32, out: &mut Vec<u64>) {
        self.cast_lines_footprint(l0, l1, out, &mut Vec::new());
    }

    /// As [`ScanRaster::cast_lines`]; when the raster was prepared with a footprint, `cover`
    /// receives for every cell the [`COVER`] triangles (`b.to_bits() << 32 | triangle`,
    /// sorted; [`EMPTY`] when fewer) with the smallest `b` among all that any ray of the footprint
    /// around the cell's ray could hit, `b` a lower bound of the distance of such a hit.
    pub fn cast_lines_footprint(
        &self,
        l0: u32,
        l1: u32,
        out: &mut Vec<u64>,
        cover: &mut Vec<[u64; COVER]>,
    ) {
        let ns = self.mirrors.len();
        out.clear();
        out.resize((l1 - l0) as usize * ns, EMPTY);
        cover.clear();
        if self.footprint {
            cover.resize((l1 - l0) as usize * ns, [EMPTY; COVER]);
        }
        if l0 >= l1 {
            return;
        }
        for sector in (l0 / self.sector_lines) as usize..=((l1 - 1) / self.sector_lines) as usize {
            for e in &self.sector_entries[sector] {
                let (a, b) = (e.l0.max(l0), e.l1.min(l1 - 1));
                if e.beta > 0.0 && e.w != f32::INFINITY {
                    let mut g = a;
                    while g <= b {
                        let ge = (g + GROUP - 1).min(b);
                        self.raster_group(e, g, ge, l0, out, cover);
                        g = ge + 1;
                    }
                } else {
                    for l in a..=b {
                        let i = (l - l0) as usize * ns;
                        let cov = if cover.is_empty() {
                            &mut [][..]
                        } else {
                            &mut cover[i..i + ns]
                        };
                        self.raster_line(e, l as usize, &mut out[i..i + ns], cov);
                    }
                }
            }
        }
    }

    /// Tests the cells of lines `ga..=gb` (rows of `out` from line `l0`) that entry `e`'s
    /// triangle can cover, with one setup for the group: the triangle is clipped to the
    /// wedge of azimuths the lines' slabs can reach there (heads ± β), and projected on the
    /// group's middle plane; a point's projected angle on any line's plane differs from that
    /// by at most 2δ² (δ: the wedge's half width), which widens the sample range.
    fn raster_group(
        &self,
        e: &Entry,
        ga: u32,
        gb: u32,
        l0: u32,
        out: &mut [u64],
        cover: &mut [[u64; COVER]],
    ) {
        let ns = self.mirrors.len();
        let beta = e.beta as f64;
        let delta = 0.5 * (self.heads[gb as usize] - self.heads[ga as usize]) + beta;
        // Wedge planes at head(ga) − β and head(gb) + β by the angle addition formulas
        // (β < 10⁻³: sin β and cos β to fourth order are exact in f64); the middle plane is
        // the bisector.
        let (sbeta, cbeta) = (beta * (1.0 - beta * beta / 6.0), 1.0 - beta * beta / 2.0);
        let (sha, cha) = self.head_sc[ga as usize];
        let (shb, chb) = self.head_sc[gb as usize];
        let (sa, ca) = (sha * cbeta - cha * sbeta, cha * cbeta + sha * sbeta);
        let (sb, cb) = (shb * cbeta + chb * sbeta, chb * cbeta - shb * sbeta);
        let norm = ((ca + cb) * (ca + cb) + (sa + sb) * (sa + sb)).sqrt();
        let (sc, cc) = ((sa + sb) / norm, (ca + cb) / norm);
        // (x on the middle plane, z, distance past plane a, distance past plane b).
        let mut base = [(0.0f64, 0.0f64, 0.0f64, 0.0f64); 5];
        for (k, q) in e.tri.iter().enumerate() {
            let v = q.as_dvec3() - self.o64;
            base[k] = (
                cc * v.x + sc * v.y,
                v.z,
                -sa * v.x + ca * v.y,
                -sb * v.x + cb * v.y,
            );
        }
        let margin = e.eps as f64 + ATAN2_ERR + 2.0 * delta * delta + 1e-12;
        let reach = self.reach(e);
        // Front wedge: da >= 0, db <= 0; back wedge (beyond the axis): da <= 0, db >= 0.
        for side in [1.0f64, -1.0] {
            let mut poly = base;
            let mut n = 3;
            let out_a = (0..3).filter(|&k| side * poly[k].2 < 0.0).count();
            let out_b = (0..3).filter(|&k| side * poly[k].3 > 0.0).count();
            if out_a == 3 || out_b == 3 {
                continue;
            }
            if out_a > 0 {
                n = clip4(&mut poly, n, |q| -side * q.2);
            }
            if out_b > 0 && n > 0 {
                n = clip4(&mut poly, n, |q| side * q.3);
            }
            if n == 0 {
                continue;
            }
            // The sample runs are the same for every line of the group.
            let (runs, nr) = match angle_range(&poly[..n], margin) {
                None => ([(0, ns as u32 - 1); 4], 1),
                Some((lo, hi)) => self.sample_runs(lo, hi),
            };
            for l in ga..=gb {
                let i = (l - l0) as usize * ns;
                let cells = &mut out[i..i + ns];
                let cov = if cover.is_empty() {
                    &mut [][..]
                } else {
                    &mut cover[i..i + ns]
                };
                for &(a, b) in &runs[..nr] {
                    self.test_cells(e, l as usize, a as usize, b as usize, cells, cov, &reach);
                }
            }
        }
    }

    /// Tests samples `a..=b` of line `l` against entry `e`'s triangle; with footprints,
    /// records the triangle among the [`COVER`] nearest (by distance bound) each cell's
    /// footprint can reach.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn test_cells(
        &self,
        e: &Entry,
        l: usize,
        a: usize,
        b: usize,
        cells: &mut [u64],
        cover: &mut [[u64; COVER]],
        reach: &Reach,
    ) {
        let tri = e.tri;
        for s in a..=b {
            // Directions outside the triangle's widened edge planes cannot hit it (nor reach
            // it with a footprint): skip them before preparing a ray.
            let d = self.ideal_dir(l, s);
            if !reach.covers(d) {
                continue;
            }
            if !cover.is_empty() && ((e.t_lo_bits as u64) << 32) < cover[s][COVER - 1] {
                // Keep the COVER triangles with the smallest bound on where any ray of the
                // footprint can hit them.
                let bound = reach.plane_bound(d);
                let b = (bound.max(f32::from_bits(e.t_lo_bits) as f64) * (1.0 - 1e-6)) as f32;
                let key = (b.to_bits() as u64) << 32 | e.prim as u64;
                let c = &mut cover[s];
                if c.iter().all(|&k| k as u32 != e.prim || k == EMPTY) {
                    let mut key = key;
                    for slot in c.iter_mut() {
                        if key < *slot {
                            std::mem::swap(&mut key, slot);
                        }
                    }
                }
            }
            if ((cells[s] >> 32) as u32) < e.t_lo_bits {
                continue;
            }
            let ray = PreparedRay::new(self.origin, d.as_vec3());
            if let Some(h) =
                intersect_triangle_watertight(&ray, tri[0], tri[1], tri[2], 0.0, self.t_max)
            {
                let key = (h.t.to_bits() as u64) << 32 | e.prim as u64;
                if key < cells[s] {
                    cells[s] = key;
                }
            }
        }
    }

    /// The runs of samples whose mirror angle lies in `[lo, hi]` modulo 2π.
    #[inline]
    fn sample_runs(&self, lo: f64, hi: f64) -> ([(u32, u32); 4], usize) {
        let ns = self.mirrors.len();
        let (m0, m1) = (self.mirrors[0], self.mirrors[ns - 1]);
        let mut runs = [(0, 0); 4];
        let mut n = 0;
        for k in self.mirror_turns.0..=self.mirror_turns.1 {
            let off = k as f64 * TAU;
            if hi + off < m0 || lo + off > m1 || n == 4 {
                continue;
            }
            if let Some(r) = index_range(&self.mirrors, self.mirror_step, lo + off, hi + off) {
                runs[n] = r;
                n += 1;
            }
        }
        (runs, n)
    }

    /// Tests the cells of line `l` that entry `e`'s triangle can cover: the triangle clipped to
    /// the slab around the line's plane, projected on it.
    #[inline]
    fn raster_line(&self, e: &Entry, l: usize, cells: &mut [u64], cover: &mut [[u64; COVER]]) {
        let ns = self.mirrors.len();
        let reach = self.reach(e);
        if e.w == f32::INFINITY {
            self.test_cells(e, l, 0, ns - 1, cells, cover, &reach);
            return;
        }
        let w = e.w as f64;
        let (sh, ch) = self.head_sc[l];
        // (in-plane horizontal coordinate, z, signed distance to the plane, unused) of each
        // vertex.
        let mut poly = [(0.0f64, 0.0f64, 0.0f64, 0.0f64); 5];
        let mut n = 0;
        let (mut above, mut below) = (0, 0);
        for q in e.tri {
            let v = q.as_dvec3() - self.o64;
            let d = -sh * v.x + ch * v.y;
            above += (d > w) as u32;
            below += (d < -w) as u32;
            poly[n] = (ch * v.x + sh * v.y, v.z, d, 0.0);
            n += 1;
        }
        if above == 3 || below == 3 {
            return;
        }
        if above > 0 {
            n = clip4(&mut poly, n, |q| q.2 - w);
        }
        if below > 0 && n > 0 {
            n = clip4(&mut poly, n, |q| -q.2 - w);
        }
        if n == 0 {
            return;
        }
        match angle_range(&poly[..n], e.eps as f64 + ATAN2_ERR) {
            None => self.test_cells(e, l, 0, ns - 1, cells, cover, &reach),
            Some((lo, hi)) => {
                let (runs, nr) = self.sample_runs(lo, hi);
                for &(a, b) in &runs[..nr] {
                    self.test_cells(e, l, a as usize, b as usize, cells, cover, &reach);
                }
            }
        }
    }

    /// The hit of a cell value from [`ScanRaster::cast_lines`] for ray `(line, sample)`, with
    /// the reference index for [`Scene::reference_triangle`]: what [`Scene::cast_ref`] returns
    /// for that ray.
    pub fn hit(&self, key: u64, line: u32, sample: u32) -> Option<(Hit, u32)> {
        if key == EMPTY {
            return None;
        }
        let prim = key as u32;
        let tri = self.scene.prim_triangle(prim);
        let r = self.ray(line as usize, sample as usize);
        let h = intersect_triangle_watertight(&r, tri[0], tri[1], tri[2], 0.0, self.t_max)?;
        Some((
            Hit {
                t: h.t,
                prim,
                element: self.scene.prim_element[prim as usize],
                u: h.u,
                v: h.v,
            },
            self.scene.prim_ref[prim as usize],
        ))
    }
}

/// Which cell directions a triangle's footprint coverage includes: all, or those within
/// angle φ of the triangle's cone (inside its three edge planes widened by φ; a superset of
/// the φ-neighbourhood).
enum Reach {
    All,
    Cone {
        /// Unit edge-plane normals, pointing inwards.
        n: [DVec3; 3],
        sin_phi: f64,
        /// Unit normal of the triangle's plane and its distance from the scanner, less the
        /// footprint's origin offset.
        plane_n: DVec3,
        plane_d: f64,
        phi: f64,
    },
}

impl Reach {
    /// False when no ray within the margin φ of direction `d` (or of the footprint around it)
    /// can hit the triangle.
    #[inline]
    fn covers(&self, d: DVec3) -> bool {
        match self {
            Reach::All => true,
            Reach::Cone { n, sin_phi, .. } => n.iter().all(|n| n.dot(d) >= -sin_phi),
        }
    }

    /// For a direction it [`covers`](Reach::covers): a lower bound of the distance of a hit
    /// by a ray leaving within the footprint offset with a direction within φ of `d`; such a
    /// ray meets the plane at ≥ (|plane distance| − offset) / (|n·d| + φ).
    #[inline]
    fn plane_bound(&self, d: DVec3) -> f64 {
        match self {
            Reach::All => 0.0,
            Reach::Cone {
                plane_n,
                plane_d,
                phi,
                ..
            } => plane_d / (plane_n.dot(d).abs() + phi),
        }
    }
}

/// Mean step of sorted angles.
fn mean_step(a: &[f64]) -> f64 {
    if a.len() > 1 {
        (a[a.len() - 1] - a[0]) / (a.len() - 1) as f64
    } else {
        0.0
    }
}

/// Angular range `[lo, hi]` (widened by `margin`) of the directions (x, z) of a convex
/// polygon's vertices seen from the origin, or `None` when the origin lies inside or on it.
#[inline]
fn angle_range(poly: &[(f64, f64, f64, f64)], margin: f64) -> Option<(f64, f64)> {
    let n = poly.len();
    let cross = |a: &(f64, f64, f64, f64), b: &(f64, f64, f64, f64)| a.0 * b.1 - a.1 * b.0;
    let (mut pos, mut neg) = (0, 0);
    for i in 0..n {
        let c = cross(&poly[i], &poly[(i + 1) % n]);
        pos += (c > 0.0) as usize;
        neg += (c < 0.0) as usize;
    }
    let (mut lo, mut hi) = (poly[0], poly[0]);
    for q in &poly[1..] {
        if cross(&lo, q) < 0.0 {
            lo = *q;
        }
        if cross(q, &hi) < 0.0 {
            hi = *q;
        }
    }
    let c = cross(&lo, &hi);
    if (n >= 3 && (pos == n || neg == n))
        || c < 0.0
        || (c == 0.0 && lo.0 * hi.0 + lo.1 * hi.1 < 0.0)
    {
        return None;
    }
    let a = atan2_fast(lo.1, lo.0) - margin;
    let mut b = atan2_fast(hi.1, hi.0) + margin;
    if b < a - 2.0 * margin {
        b += TAU;
    }
    Some((a, b))
}

/// Clips a polygon to `dist(q) <= 0`, in place.
#[inline(always)]
fn clip4(
    poly: &mut [(f64, f64, f64, f64); 5],
    n: usize,
    dist: impl Fn(&(f64, f64, f64, f64)) -> f64,
) -> usize {
    let src = *poly;
    let mut m = 0;
    for i in 0..n {
        let a = src[i];
        let b = src[(i + 1) % n];
        let (da, db) = (dist(&a), dist(&b));
        if da <= 0.0 {
            if m < 5 {
                poly[m] = a;
            }
            m += 1;
        }
        if (da < 0.0 && db > 0.0) || (da > 0.0 && db < 0.0) {
            let t = da / (da - db);
            if m < 5 {
                poly[m] = (
                    a.0 + (b.0 - a.0) * t,
                    a.1 + (b.1 - a.1) * t,
                    a.2 + (b.2 - a.2) * t,
                    a.3 + (b.3 - a.3) * t,
                );
            }
            m += 1;
        }
    }
    m.min(5)
}

#[cfg(test)]
mod tests {
    #[test]
    fn fast_atan2_is_within_its_bound() {
        let mut rng = geom::Rng::new(3);
        let mut worst = 0.0f64;
        for i in 0..200_000 {
            let (y, x) = if i < 8 {
                [
                    (0.0, 1.0),
                    (1.0, 0.0),
                    (0.0, -1.0),
                    (-1.0, 0.0),
                    (1.0, 1.0),
                    (-1.0, -1.0),
                    (1e-300, -1.0),
                    (-3.0, 1e-12),
                ][i]
            } else {
                (
                    rng.normal() * 10f64.powf(rng.uniform() * 6.0 - 3.0),
                    rng.normal(),
                )
            };
            let e = (super::atan2_fast(y, x) - y.atan2(x)).abs();
            worst = worst.max(e.min(std::f64::consts::TAU - e));
        }
        assert!(worst < super::ATAN2_ERR, "worst error {worst}");
    }
}
