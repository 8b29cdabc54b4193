//! Binned-SAH BVH over triangle references with early split clipping.

use geom::{intersect_triangle_watertight, PreparedRay, Vec3};
use std::time::Instant;

/// A flattened BVH node (32 bytes). Inner nodes: `count == 0`, left child is the next node,
/// right child is `index`. Leaves: references `index .. index + count`.
#[derive(Clone, Copy, Debug)]
#[repr(C)]
pub(crate) struct Node {
    min: [f32; 3],
    index: u32,
    max: [f32; 3],
    count: u32,
}

/// Statistics of a build.
#[derive(Clone, Debug, Default)]
pub struct BuildStats {
    /// Input triangles.
    pub triangles: usize,
    /// References after splitting long thin triangles.
    pub references: usize,
    /// BVH nodes.
    pub nodes: usize,
    /// Seconds spent building.
    pub seconds: f64,
}

#[derive(Clone, Copy)]
struct Ref {
    min: Vec3,
    max: Vec3,
    prim: u32,
}

impl Ref {
    #[inline]
    fn centroid(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }
}

const MAX_LEAF: usize = 4;
const BINS: usize = 16;
const MAX_SPLIT_DEPTH: u32 = 5;
/// Beyond this depth nodes are split at the median, so the tree depth stays below the stack size.
const MAX_SAH_DEPTH: u32 = 96;
const STACK: usize = 160;

fn area(min: Vec3, max: Vec3) -> f32 {
    let d = (max - min).max(Vec3::ZERO);
    d.x * d.y + d.y * d.z + d.z * d.x
}

/// Splits the triangle's bounds recursively along the longest axis while its longest extent
/// exceeds `limit` and the clipped part fills its box poorly.
fn split_refs(prim: u32, tri: &[Vec3; 3], limit: f32, out: &mut Vec<Ref>) {
    let poly: Vec<[f64; 3]> = tri
        .iter()
        .map(|p| [p.x as f64, p.y as f64, p.z as f64])
        .collect();
    split_poly(prim, &poly, limit, MAX_SPLIT_DEPTH, out);
}

fn poly_bounds(poly: &[[f64; 3]]) -> (Vec3, Vec3) {
    let mut mn = [f64::INFINITY; 3];
    let mut mx = [f64::NEG_INFINITY; 3];
    for p in poly {
        for k in 0..3 {
            mn[k] = mn[k].min(p[k]);
            mx[k] = mx[k].max(p[k]);
        }
    }
    // Round outward so the f32 box conservatively contains the f64 polygon.
    let down = |x: f64| {
        let f = x as f32;
        if f as f64 > x {
            f.next_down()
        } else {
            f
        }
    };
    let up = |x: f64| {
        let f = x as f32;
        if (f as f64) < x {
            f.next_up()
        } else {
            f
        }
    };
    (
        Vec3::new(down(mn[0]), down(mn[1]), down(mn[2])),
        Vec3::new(up(mx[0]), up(mx[1]), up(mx[2])),
    )
}

fn split_poly(prim: u32, poly: &[[f64; 3]], limit: f32, depth: u32, out: &mut Vec<Ref>) {
    let (mn, mx) = poly_bounds(poly);
    let ext = mx - mn;
    let axis = if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    };
    if depth == 0 || ext[axis] <= limit || poly.len() < 3 {
        out.push(Ref {
            min: mn,
            max: mx,
            prim,
        });
        return;
    }
    // Split plane at an f32-representable coordinate.
    let plane = ((mn[axis] + mx[axis]) * 0.5) as f64;
    let mut left = Vec::with_capacity(poly.len() + 1);
    let mut right = Vec::with_capacity(poly.len() + 1);
    for i in 0..poly.len() {
        let a = poly[i];
        let b = poly[(i + 1) % poly.len()];
        let (da, db) = (a[axis] - plane, b[axis] - plane);
        if da <= 0.0 {
            left.push(a);
        }
        if da >= 0.0 {
            right.push(a);
        }
        if (da < 0.0 && db > 0.0) || (da > 0.0 && db < 0.0) {
            let s = da / (da - db);
            let mut p = [
                a[0] + (b[0] - a[0]) * s,
                a[1] + (b[1] - a[1]) * s,
                a[2] + (b[2] - a[2]) * s,
            ];
            p[axis] = plane;
            left.push(p);
            right.push(p);
        }
    }
    for part in [left, right] {
        if part.len() >= 3 {
            split_poly(prim, &part, limit, depth - 1, out);
        } else if !part.is_empty() {
            // A vertex or edge lying on the plane: keep a (flat) box so nothing is lost.
            out.push({
                let (a, b) = poly_bounds(&part);
                Ref {
                    min: a,
                    max: b,
                    prim,
                }
            });
        }
    }
}

enum BNode {
    Leaf {
        start: usize,
        count: usize,
        min: Vec3,
        max: Vec3,
    },
    Inner {
        min: Vec3,
        max: Vec3,
        l: Box<BNode>,
        r: Box<BNode>,
    },
}

fn bounds_of(refs: &[Ref]) -> (Vec3, Vec3, Vec3, Vec3) {
    let mut mn = Vec3::splat(f32::INFINITY);
    let mut mx = Vec3::splat(f32::NEG_INFINITY);
    let mut cmn = mn;
    let mut cmx = mx;
    for r in refs {
        mn = mn.min(r.min);
        mx = mx.max(r.max);
        let c = r.centroid();
        cmn = cmn.min(c);
        cmx = cmx.max(c);
    }
    (mn, mx, cmn, cmx)
}

fn build_rec(refs: &mut [Ref], offset: usize, depth: u32) -> BNode {
    let (mn, mx, cmn, cmx) = bounds_of(refs);
    let n = refs.len();
    if n <= MAX_LEAF {
        return BNode::Leaf {
            start: offset,
            count: n,
            min: mn,
            max: mx,
        };
    }
    // Binned SAH over the three axes, all binned in one pass over the references.
    let mut best = (f32::INFINITY, 0usize, 0usize); // cost, axis, split bin
    let cext = cmx - cmn;
    let scale3 = Vec3::new(
        if cext.x > 0.0 {
            BINS as f32 / cext.x
        } else {
            0.0
        },
        if cext.y > 0.0 {
            BINS as f32 / cext.y
        } else {
            0.0
        },
        if cext.z > 0.0 {
            BINS as f32 / cext.z
        } else {
            0.0
        },
    );
    let mut cnt = [[0usize; BINS]; 3];
    let mut bmin = [[Vec3::splat(f32::INFINITY); BINS]; 3];
    let mut bmax = [[Vec3::splat(f32::NEG_INFINITY); BINS]; 3];
    for r in refs.iter() {
        let c = r.centroid();
        for axis in 0..3 {
            let b = (((c[axis] - cmn[axis]) * scale3[axis]) as usize).min(BINS - 1);
            cnt[axis][b] += 1;
            bmin[axis][b] = bmin[axis][b].min(r.min);
            bmax[axis][b] = bmax[axis][b].max(r.max);
        }
    }
    for axis in 0..3 {
        if cext[axis] <= 0.0 {
            continue;
        }
        let (cnt, bmin, bmax) = (&cnt[axis], &bmin[axis], &bmax[axis]);
        let mut right_area = [0f32; BINS];
        let mut right_cnt = [0usize; BINS];
        let (mut rmn, mut rmx, mut rc) = (
            Vec3::splat(f32::INFINITY),
            Vec3::splat(f32::NEG_INFINITY),
            0,
        );
        for b in (1..BINS).rev() {
            rmn = rmn.min(bmin[b]);
            rmx = rmx.max(bmax[b]);
            rc += cnt[b];
            right_area[b] = area(rmn, rmx);
            right_cnt[b] = rc;
        }
        let (mut lmn, mut lmx, mut lc) = (
            Vec3::splat(f32::INFINITY),
            Vec3::splat(f32::NEG_INFINITY),
            0,
        );
        for b in 0..BINS - 1 {
            lmn = lmn.min(bmin[b]);
            lmx = lmx.max(bmax[b]);
            lc += cnt[b];
            if lc == 0 || right_cnt[b + 1] == 0 {
                continue;
            }
            let cost = area(lmn, lmx) * lc as f32 + right_area[b + 1] * right_cnt[b + 1] as f32;
            if cost < best.0 {
                best = (cost, axis, b + 1);
            }
        }
    }
    let mid = if best.0.is_finite() && depth < MAX_SAH_DEPTH {
        let leaf_cost = area(mn, mx) * n as f32;
        // Traversal cost relative to one triangle test, as in pbrt (1/8 ... 1): use 1.
        if n <= 2 * MAX_LEAF && leaf_cost <= best.0 + area(mn, mx) {
            return BNode::Leaf {
                start: offset,
                count: n,
                min: mn,
                max: mx,
            };
        }
        let (axis, split) = (best.1, best.2);
        let scale = BINS as f32 / cext[axis];
        let mut i = 0;
        let mut j = n;
        while i < j {
            let b = (((refs[i].centroid()[axis] - cmn[axis]) * scale) as usize).min(BINS - 1);
            if b < split {
                i += 1;
            } else {
                j -= 1;
                refs.swap(i, j);
            }
        }
        i
    } else {
        // All centroids coincide: split in the middle of the list.
        n / 2
    };
    let mid = if mid == 0 || mid == n { n / 2 } else { mid };
    let (a, b) = refs.split_at_mut(mid);
    let (l, r) = if n > 4096 {
        rayon::join(
            || build_rec(a, offset, depth + 1),
            || build_rec(b, offset + mid, depth + 1),
        )
    } else {
        (
            build_rec(a, offset, depth + 1),
            build_rec(b, offset + mid, depth + 1),
        )
    };
    BNode::Inner {
        min: mn,
        max: mx,
        l: Box::new(l),
        r: Box::new(r),
    }
}

fn flatten(n: &BNode, nodes: &mut Vec<Node>) {
    match n {
        BNode::Leaf {
            start,
            count,
            min,
            max,
        } => nodes.push(Node {
            min: min.to_array(),
            max: max.to_array(),
            index: *start as u32,
            count: *count as u32,
        }),
        BNode::Inner { min, max, l, r } => {
            let me = nodes.len();
            nodes.push(Node {
                min: min.to_array(),
                max: max.to_array(),
                index: 0,
                count: 0,
            });
            flatten(l, nodes);
            nodes[me].index = nodes.len() as u32;
            flatten(r, nodes);
        }
    }
}

/// Builds the BVH. Returns the nodes, the global triangle index of each reference (leaf order)
/// and statistics.
pub(crate) fn build(tris: &[[Vec3; 3]]) -> (Vec<Node>, Vec<u32>, BuildStats) {
    use rayon::prelude::*;
    let t0 = Instant::now();
    let mut stats = BuildStats {
        triangles: tris.len(),
        ..Default::default()
    };
    if tris.is_empty() {
        stats.seconds = t0.elapsed().as_secs_f64();
        // An empty box: `traverse` returns early for empty scenes.
        return (
            vec![Node {
                min: [f32::INFINITY; 3],
                max: [f32::NEG_INFINITY; 3],
                index: 0,
                count: 0,
            }],
            vec![],
            stats,
        );
    }
    // Split limit: a fraction of the scene's extent.
    let (mut mn, mut mx) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for t in tris {
        for p in t {
            mn = mn.min(*p);
            mx = mx.max(*p);
        }
    }
    let limit = (mx - mn).max_element() / 64.0;
    let chunks: Vec<Vec<Ref>> = tris
        .par_chunks(16384)
        .enumerate()
        .map(|(ci, ch)| {
            let mut out = Vec::with_capacity(ch.len() + ch.len() / 4);
            for (k, t) in ch.iter().enumerate() {
                let prim = (ci * 16384 + k) as u32;
                let tmn = t[0].min(t[1]).min(t[2]);
                let tmx = t[0].max(t[1]).max(t[2]);
                let ext = tmx - tmn;
                // Split only when long and poorly filling its box (slivers, diagonal pipes).
                let tri_area = 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length();
                if ext.max_element() > limit && tri_area < 0.3 * area(tmn, tmx) {
                    split_refs(prim, t, limit, &mut out);
                } else {
                    out.push(Ref {
                        min: tmn,
                        max: tmx,
                        prim,
                    });
                }
            }
            out
        })
        .collect();
    let mut refs: Vec<Ref> = chunks.concat();
    stats.references = refs.len();
    let root = build_rec(&mut refs, 0, 0);
    let mut nodes = Vec::with_capacity(2 * refs.len() / MAX_LEAF + 1);
    flatten(&root, &mut nodes);
    // Drop the tree in the background-free way: it is freed here.
    drop(root);
    stats.nodes = nodes.len();
    let order: Vec<u32> = refs.iter().map(|r| r.prim).collect();
    stats.seconds = t0.elapsed().as_secs_f64();
    (nodes, order, stats)
}

#[inline]
fn slab(n: &Node, r: &PreparedRay, t_max: f32) -> Option<f32> {
    let o = r.origin;
    let inv = r.inv_dir;
    let t0 = (Vec3::from_array(n.min) - o) * inv;
    let t1 = (Vec3::from_array(n.max) - o) * inv;
    let tn = t0.min(t1);
    let tf = t0.max(t1);
    // NaN (0 * inf) is ignored by min/max on each component.
    let tnear = tn.x.max(tn.y).max(tn.z).max(0.0);
    let tfar = tf.x.min(tf.y).min(tf.z).min(t_max) * (1.0 + 4.0 * f32::EPSILON);
    if tnear <= tfar {
        Some(tnear)
    } else {
        None
    }
}

/// Closest hit: (t, reference index, u, v). Ties go to the lower global triangle index.
#[inline]
pub(crate) fn traverse(
    nodes: &[Node],
    tris: &[[Vec3; 3]],
    prims: &[u32],
    r: &PreparedRay,
    t_max: f32,
    hint: Option<u32>,
) -> Option<(f32, u32, f32, f32)> {
    let mut best_t = t_max;
    let mut best: Option<(u32, f32, f32)> = None;
    // Coherence: the previous ray's triangle often is this ray's; testing it first gives a
    // tight distance bound that prunes the traversal. The result is unchanged.
    if let Some(k) = hint {
        if let Some(t) = tris.get(k as usize) {
            if let Some(h) = intersect_triangle_watertight(r, t[0], t[1], t[2], 0.0, best_t) {
                best_t = h.t;
                best = Some((k, h.u, h.v));
            }
        }
    }
    if tris.is_empty() {
        return None;
    }
    let mut stack: [(u32, f32); STACK] = [(0, 0.0); STACK];
    let mut sp = 0usize;
    slab(&nodes[0], r, t_max)?;
    let mut cur = 0u32;
    loop {
        let n = &nodes[cur as usize];
        if n.count > 0 {
            let start = n.index as usize;
            for k in start..start + n.count as usize {
                let t = &tris[k];
                let lim = if best.is_some() {
                    best_t.next_up()
                } else {
                    best_t
                };
                if let Some(h) = intersect_triangle_watertight(r, t[0], t[1], t[2], 0.0, lim) {
                    let better = match best {
                        None => true,
                        Some((bref, _, _)) => h.t < best_t || prims[k] < prims[bref as usize],
                    };
                    if better {
                        best_t = h.t;
                        best = Some((k as u32, h.u, h.v));
                    }
                }
            }
        } else {
            let l = cur + 1;
            let rr = n.index;
            let lim = best_t;
            let tl = slab(&nodes[l as usize], r, lim);
            let tr = slab(&nodes[rr as usize], r, lim);
            match (tl, tr) {
                (Some(a), Some(b)) => {
                    let (first, second, ts) = if a <= b { (l, rr, b) } else { (rr, l, a) };
                    stack[sp] = (second, ts);
                    sp += 1;
                    cur = first;
                    continue;
                }
                (Some(_), None) => {
                    cur = l;
                    continue;
                }
                (None, Some(_)) => {
                    cur = rr;
                    continue;
                }
                (None, None) => {}
            }
        }
        // Pop the next node that can still hold a nearer hit.
        loop {
            if sp == 0 {
                return best.map(|(k, u, v)| (best_t, k, u, v));
            }
            sp -= 1;
            let (nidx, tn) = stack[sp];
            if tn <= best_t {
                cur = nidx;
                break;
            }
        }
    }
}

/// Closest point on triangle `abc` to `p` (Ericson, Real-Time Collision Detection 5.1.5), in f64.
pub fn closest_on_triangle(
    p: geom::DVec3,
    a: geom::DVec3,
    b: geom::DVec3,
    c: geom::DVec3,
) -> geom::DVec3 {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

fn box_dist2(n: &Node, p: Vec3) -> f32 {
    let mn = Vec3::from_array(n.min);
    let mx = Vec3::from_array(n.max);
    let d = (mn - p).max(p - mx).max(Vec3::ZERO);
    d.length_squared()
}

/// Nearest reference to `p` within `max_d`: (distance, reference index, closest point), f64 local.
pub(crate) fn nearest(
    nodes: &[Node],
    tris: &[[Vec3; 3]],
    p: geom::DVec3,
    max_d: f64,
) -> Option<(f64, u32, geom::DVec3)> {
    if tris.is_empty() {
        return None;
    }
    let pf = p.as_vec3();
    let mut best_d2 = max_d * max_d;
    let mut best: Option<(u32, geom::DVec3)> = None;
    let mut stack: Vec<(u32, f32)> = Vec::with_capacity(64);
    stack.push((0, box_dist2(&nodes[0], pf)));
    // Box distances are in f32; pad so rounding never prunes the true nearest.
    let pad = |d2: f64| (d2.sqrt() + 1e-4).powi(2);
    while let Some((ni, bd2)) = stack.pop() {
        if bd2 as f64 > pad(best_d2) {
            continue;
        }
        let n = &nodes[ni as usize];
        if n.count > 0 {
            for k in n.index as usize..(n.index + n.count) as usize {
                let t = &tris[k];
                let q = closest_on_triangle(p, t[0].as_dvec3(), t[1].as_dvec3(), t[2].as_dvec3());
                let d2 = (q - p).length_squared();
                if d2 < best_d2 || (d2 == best_d2 && best.is_some_and(|b| (k as u32) < b.0)) {
                    best_d2 = d2;
                    best = Some((k as u32, q));
                }
            }
        } else {
            let l = ni + 1;
            let r = n.index;
            let dl = box_dist2(&nodes[l as usize], pf);
            let dr = box_dist2(&nodes[r as usize], pf);
            // Push the farther first so the nearer is explored first.
            if dl <= dr {
                stack.push((r, dr));
                stack.push((l, dl));
            } else {
                stack.push((l, dl));
                stack.push((r, dr));
            }
        }
    }
    best.map(|(k, q)| (best_d2.sqrt(), k, q))
}
