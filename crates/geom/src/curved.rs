//! Smooth surfaces from tessellated curved geometry: crease-angle corner normals and ray
//! intersection with Phong-curved triangles (Boubekeur & Alexa 2008).
//!
//! A pipe tessellated as an n-gon lies inside the true cylinder by up to the sagitta
//! r·(1 − cos(π/n)) — several millimetres for a DN200 pipe with 12 sides, more than a scanner's
//! noise. With the corner normals of the true surface, Phong tessellation with shape factor
//! α = ½ reproduces circular arcs (and so cylinders, tori and spheres) to O(θ⁴): for a 24-gon
//! the radial error is 1.1·10⁻⁴·r. [`intersect_phong`] finds the ray's hit on that curved patch
//! by Newton iteration started from the flat triangle's hit.

use crate::Mesh;
use glam::DVec3;
use std::collections::HashMap;

/// Phong shape factor that makes circular arcs exact to second order.
pub const PHONG_ALPHA: f64 = 0.5;

/// Per-corner unit normals of every triangle of `mesh`: the corner-angle weighted mean of the
/// face normals of all triangles around the corner's position (vertices are welded by
/// position, so split vertices count as one) whose normal lies within `crease_deg` of the
/// triangle's own. Sharp edges (a pipe's rim, a flange's face) keep their facet normal.
pub fn corner_normals(mesh: &Mesh, crease_deg: f64) -> Vec<[DVec3; 3]> {
    let n = mesh.indices.len();
    let b = mesh.bounds();
    let scale = b.extent().max_element().max(1e-9);
    let q = 1e-7 * scale;
    let key = |p: DVec3| -> (i64, i64, i64) {
        (
            (p.x / q).round() as i64,
            (p.y / q).round() as i64,
            (p.z / q).round() as i64,
        )
    };
    let mut face_n = Vec::with_capacity(n);
    let mut corner_angle = Vec::with_capacity(n);
    // Corners sorted by welded position (sorting beats a hash map of vectors here).
    let mut corners: Vec<((i64, i64, i64), u32, u8)> = Vec::with_capacity(3 * n);
    for (i, t) in mesh.indices.iter().enumerate() {
        let p = t.map(|k| mesh.positions[k as usize]);
        face_n.push((p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero());
        let mut ang = [0.0; 3];
        for c in 0..3 {
            let e1 = p[(c + 1) % 3] - p[c];
            let e2 = p[(c + 2) % 3] - p[c];
            ang[c] = e1.angle_between(e2);
            if !ang[c].is_finite() {
                ang[c] = 0.0;
            }
            corners.push((key(p[c]), i as u32, c as u8));
        }
        corner_angle.push(ang);
    }
    corners.sort_unstable();
    let cos_crease = crease_deg.to_radians().cos();
    let mut out: Vec<[DVec3; 3]> = face_n.iter().map(|n| [*n; 3]).collect();
    let mut g0 = 0;
    while g0 < corners.len() {
        let mut g1 = g0 + 1;
        while g1 < corners.len() && corners[g1].0 == corners[g0].0 {
            g1 += 1;
        }
        let group = &corners[g0..g1];
        for &(_, i, c) in group {
            let nf = face_n[i as usize];
            let mut sum = DVec3::ZERO;
            for &(_, j, cj) in group {
                let nj = face_n[j as usize];
                if nj.dot(nf) >= cos_crease {
                    sum += nj * corner_angle[j as usize][cj as usize];
                }
            }
            let s = sum.normalize_or_zero();
            if s != DVec3::ZERO {
                out[i as usize][c as usize] = s;
            }
        }
        g0 = g1;
    }
    out
}

/// True when the corner normals differ from the facet normal (the triangle is curved).
pub fn is_curved(tri: &[DVec3; 3], normals: &[DVec3; 3]) -> bool {
    let nf = (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize_or_zero();
    normals.iter().any(|n| n.dot(nf) < 1.0 - 1e-9)
}

/// Point of the Phong-curved triangle at barycentric `(u, v)` (weights `1−u−v, u, v`).
pub fn phong_point(p: &[DVec3; 3], n: &[DVec3; 3], u: f64, v: f64) -> DVec3 {
    let b = [1.0 - u - v, u, v];
    let x = p[0] + (p[1] - p[0]) * u + (p[2] - p[0]) * v;
    let mut q = x;
    for i in 0..3 {
        q -= PHONG_ALPHA * b[i] * n[i].dot(x - p[i]) * n[i];
    }
    q
}

/// Hit of the ray `o + t·d` with the Phong-curved triangle (`p` corners, `n` unit corner
/// normals), searched by Newton iteration from the flat triangle's hit at `t_flat`. Returns
/// `(t, unit normal)` when the iteration converges inside the triangle (small tolerance, so
/// neighbouring patches join without gaps); `None` leaves the flat hit in place (grazing rays
/// at a silhouette).
pub fn intersect_phong(
    p: &[DVec3; 3],
    n: &[DVec3; 3],
    o: DVec3,
    d: DVec3,
    t_flat: f64,
) -> Option<(f64, DVec3)> {
    let e1 = p[1] - p[0];
    let e2 = p[2] - p[0];
    // Barycentrics of the flat hit.
    let x0 = o + d * t_flat - p[0];
    let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let den = d11 * d22 - d12 * d12;
    if den.abs() < 1e-300 {
        return None;
    }
    let (b1, b2) = (x0.dot(e1), x0.dot(e2));
    let mut u = (d22 * b1 - d12 * b2) / den;
    let mut v = (d11 * b2 - d12 * b1) / den;
    let mut t = t_flat;
    let edge = d11.max(d22).max((p[2] - p[1]).length_squared()).sqrt();
    let tol = 1e-10 * (1.0 + t_flat.abs());
    let db = [[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]];
    for _ in 0..8 {
        let b = [1.0 - u - v, u, v];
        let x = p[0] + e1 * u + e2 * v;
        let h = [n[0].dot(x - p[0]), n[1].dot(x - p[1]), n[2].dot(x - p[2])];
        let mut q = x;
        let mut qu = e1;
        let mut qv = e2;
        for i in 0..3 {
            let a = PHONG_ALPHA * n[i];
            q -= a * (b[i] * h[i]);
            qu -= a * (db[i][0] * h[i] + b[i] * n[i].dot(e1));
            qv -= a * (db[i][1] * h[i] + b[i] * n[i].dot(e2));
        }
        let f = q - (o + d * t);
        if f.length() < tol {
            break;
        }
        // Solve [qu qv -d] · δ = -f (Cramer).
        let md = -d;
        let det = qu.dot(qv.cross(md));
        if det.abs() < 1e-300 {
            return None;
        }
        let rhs = -f;
        let du = rhs.dot(qv.cross(md)) / det;
        let dv = qu.dot(rhs.cross(md)) / det;
        let dt = qu.dot(qv.cross(rhs)) / det;
        u += du;
        v += dv;
        t += dt;
        if !(u.is_finite() && v.is_finite() && t.is_finite()) {
            return None;
        }
    }
    let f = phong_point(p, n, u, v) - (o + d * t);
    let eps = 1e-3;
    if f.length() > 1e-7 * (1.0 + t.abs())
        || u < -eps
        || v < -eps
        || u + v > 1.0 + eps
        || t <= 0.0
        || (t - t_flat).abs() > 0.5 * edge
    {
        return None;
    }
    let nn = (n[0] * (1.0 - u - v) + n[1] * u + n[2] * v).normalize_or_zero();
    Some((t, nn))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cylinder(r: f64, seg: u32) -> Mesh {
        let mut m = Mesh::default();
        m.push_cylinder(
            DVec3::new(0.0, 0.0, -1.0),
            DVec3::new(0.0, 0.0, 1.0),
            r,
            seg,
        );
        m
    }

    #[test]
    fn cylinder_normals_are_radial_and_caps_flat() {
        let m = cylinder(0.1, 24);
        let cn = corner_normals(&m, 45.0);
        for (i, t) in m.indices.iter().enumerate() {
            let tri = m.triangle(i);
            let nf = (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize();
            for c in 0..3 {
                let p = m.positions[t[c] as usize];
                if nf.z.abs() > 0.99 {
                    assert!((cn[i][c] - nf).length() < 1e-12, "cap stays flat");
                } else {
                    let radial = DVec3::new(p.x, p.y, 0.0).normalize();
                    assert!((cn[i][c] - radial).length() < 1e-9, "side normal radial");
                }
            }
        }
    }

    #[test]
    fn rays_hit_the_true_cylinder() {
        // Against an analytic truth: hits on the curved patches lie on the exact cylinder, the
        // flat facets up to the sagitta inside it.
        let r = 0.1;
        for seg in [12u32, 24, 48] {
            let m = cylinder(r, seg);
            let cn = corner_normals(&m, 45.0);
            let sag = r * (1.0 - (std::f64::consts::PI / seg as f64).cos());
            let mut worst: f64 = 0.0;
            let mut worst_flat: f64 = 0.0;
            let mut hits = 0;
            for k in 0..400 {
                let ang = k as f64 * 0.0157;
                let o = DVec3::new(
                    3.0 * ang.cos(),
                    3.0 * ang.sin(),
                    0.3 * (k as f64 * 0.1).sin(),
                );
                let target = DVec3::new(0.03 * (k as f64 * 0.7).sin(), 0.0, 0.2);
                let d = (target - o).normalize();
                // Brute-force flat hit.
                let pr = crate::PreparedRay::new((o).as_vec3(), d.as_vec3());
                let mut best: Option<(f64, usize)> = None;
                for i in 0..m.triangle_count() {
                    let t = m.triangle(i).map(|x| x.as_vec3());
                    if let Some(h) =
                        crate::intersect_triangle_watertight(&pr, t[0], t[1], t[2], 0.0, 1e9)
                    {
                        if best.is_none_or(|b| (h.t as f64) < b.0) {
                            best = Some((h.t as f64, i));
                        }
                    }
                }
                let Some((tf, i)) = best else { continue };
                let tri = m.triangle(i);
                // exact flat t in f64
                let nrm = (tri[1] - tri[0]).cross(tri[2] - tri[0]);
                let tf = nrm.dot(tri[0] - o) / nrm.dot(d) + 0.0 * tf;
                let pf = o + d * tf;
                worst_flat = worst_flat.max(r - pf.truncate().length());
                if let Some((t, nn)) = intersect_phong(&tri, &cn[i], o, d, tf) {
                    let x = o + d * t;
                    worst = worst.max((x.truncate().length() - r).abs());
                    assert!(nn.dot(DVec3::new(x.x, x.y, 0.0).normalize()) > 0.999);
                    hits += 1;
                }
            }
            assert!(hits > 300, "{seg}: {hits} curved hits");
            let bound = 0.375 * (std::f64::consts::PI / seg as f64).powi(4) * r * 1.5 + 1e-9;
            assert!(worst < bound, "{seg}-gon: curved error {worst} > {bound}");
            assert!(
                worst < 0.06 * sag,
                "{seg}-gon: curved error {worst} vs sagitta {sag}"
            );
            assert!(worst_flat > 0.5 * sag, "flat facets show the sagitta");
        }
    }
}

/// Point at parameter `s` of the edge `a`→`b` of a Phong-curved triangle (depends only on the
/// edge's ends and their normals, so neighbouring triangles agree).
pub fn phong_edge_point(a: DVec3, na: DVec3, b: DVec3, nb: DVec3, s: f64) -> DVec3 {
    let x = a + (b - a) * s;
    x - PHONG_ALPHA * ((1.0 - s) * na * na.dot(x - a) + s * nb * nb.dot(x - b))
}

#[derive(Clone, Copy)]
enum PolyVertex {
    Orig(usize),
    Edge(usize, usize, f64, i64),
}

/// Cuts every triangle of `mesh` with the planes `axis·x = k·step` (k integer), so no piece is
/// longer than `step` along `axis`: a linear number of pieces even for long slivers (unlike
/// longest-edge bisection). With `normals` (corner normals, see [`corner_normals`]) the new
/// vertices go onto the Phong-curved surface, so a sliced pipe stays round.
pub fn slice(mesh: &Mesh, normals: Option<&[[DVec3; 3]]>, axis: DVec3, step: f64) -> Mesh {
    let axis = axis.normalize();
    let mut out = Mesh {
        positions: mesh.positions.clone(),
        indices: Vec::with_capacity(mesh.indices.len()),
    };
    let mut cut: HashMap<(u32, u32, i64), u32> = HashMap::new();
    for (ti, t) in mesh.indices.iter().enumerate() {
        let p = t.map(|i| mesh.positions[i as usize]);
        let s = p.map(|q| q.dot(axis));
        let (lo, hi) = (s[0].min(s[1]).min(s[2]), s[0].max(s[1]).max(s[2]));
        let k0 = (lo / step).floor() as i64;
        let k1 = (hi / step).ceil() as i64;
        if k1 - k0 <= 1 || !(step > 0.0) || k1 - k0 > 100_000 {
            out.indices.push(*t);
            continue;
        }
        let n = normals.map(|v| v[ti]);
        let mut resolve = |v: PolyVertex, out: &mut Mesh| -> u32 {
            match v {
                PolyVertex::Orig(k) => t[k],
                PolyVertex::Edge(a, b, u, plane) => {
                    let (ga, gb) = (t[a], t[b]);
                    let (key, u2, (ia, ib)) = if ga < gb {
                        ((ga, gb, plane), u, (a, b))
                    } else {
                        ((gb, ga, plane), 1.0 - u, (b, a))
                    };
                    *cut.entry(key).or_insert_with(|| {
                        let q = match n {
                            Some(n) => phong_edge_point(p[ia], n[ia], p[ib], n[ib], u2),
                            None => p[ia] + (p[ib] - p[ia]) * u2,
                        };
                        out.positions.push(q);
                        out.positions.len() as u32 - 1
                    })
                }
            }
        };
        // Axis parameter of a polygon vertex.
        let param = |v: PolyVertex| -> f64 {
            match v {
                PolyVertex::Orig(k) => s[k],
                PolyVertex::Edge(a, b, u, _) => s[a] + (s[b] - s[a]) * u,
            }
        };
        // Original edge a polygon edge lies on (both ends on the same triangle edge), if any.
        let on_edge = |v: PolyVertex, w: PolyVertex| -> Option<(usize, usize)> {
            // The triangle corners a polygon vertex lies between (one or two).
            let ends = |x: PolyVertex| -> ([usize; 2], usize) {
                match x {
                    PolyVertex::Orig(k) => ([k, k], 1),
                    PolyVertex::Edge(a, b, _, _) => ([a, b], 2),
                }
            };
            let ((va, vn), (wa, wn)) = (ends(v), ends(w));
            let (ev, ew) = (&va[..vn], &wa[..wn]);
            for &a in ev {
                for &b in ew {
                    if a != b && ev.iter().chain(ew.iter()).all(|x| *x == a || *x == b) {
                        return Some((a, b));
                    }
                }
            }
            None
        };
        for k in k0..k1 {
            let mut poly = vec![
                PolyVertex::Orig(0),
                PolyVertex::Orig(1),
                PolyVertex::Orig(2),
            ];
            for (plane, keep_above) in [(k, true), (k + 1, false)] {
                let level = plane as f64 * step;
                let inside = |sv: f64| if keep_above { sv >= level } else { sv <= level };
                let mut next = Vec::with_capacity(poly.len() + 2);
                for i in 0..poly.len() {
                    let (v, w) = (poly[i], poly[(i + 1) % poly.len()]);
                    let (sv, sw) = (param(v), param(w));
                    if inside(sv) {
                        next.push(v);
                    }
                    if inside(sv) != inside(sw) && (sv - level) * (sw - level) < 0.0 {
                        if let Some((a, b)) = on_edge(v, w) {
                            let u = (level - s[a]) / (s[b] - s[a]);
                            next.push(PolyVertex::Edge(a, b, u, plane));
                        }
                    }
                }
                poly = next;
                if poly.len() < 3 {
                    break;
                }
            }
            if poly.len() < 3 {
                continue;
            }
            let ids: Vec<u32> = poly.iter().map(|v| resolve(*v, &mut out)).collect();
            for i in 1..ids.len() - 1 {
                let tri = [ids[0], ids[i], ids[i + 1]];
                if tri[0] != tri[1] && tri[1] != tri[2] && tri[0] != tri[2] {
                    out.indices.push(tri);
                }
            }
        }
    }
    out.remove_degenerate();
    out
}

#[cfg(test)]
mod slice_tests {
    use super::*;
    #[test]
    fn sliced_pipe_is_linear_in_length_and_stays_round() {
        let r = 0.1;
        let mut m = Mesh::default();
        m.push_cylinder(DVec3::ZERO, DVec3::new(6.0, 0.0, 0.0), r, 16);
        let cn = corner_normals(&m, 45.0);
        let s = slice(&m, Some(&cn), DVec3::X, 0.5);
        let area = |m: &Mesh| m.area();
        assert!((area(&s) - area(&m)).abs() / area(&m) < 0.01);
        assert!(
            s.triangle_count() < 16 * 2 * 12 * 3 + 64,
            "{}",
            s.triangle_count()
        );
        let bound = 0.375 * (std::f64::consts::PI / 16.0).powi(4) * r * 1.5;
        for t in &s.indices {
            let p = t.map(|i| s.positions[i as usize]);
            let (lo, hi) = (
                p.iter().map(|q| q.x).fold(f64::INFINITY, f64::min),
                p.iter().map(|q| q.x).fold(f64::NEG_INFINITY, f64::max),
            );
            assert!(hi - lo <= 0.5 + 1e-9);
            for q in p {
                let d = DVec3::new(0.0, q.y, q.z).length();
                assert!(
                    d < 1e-12 || (d - r).abs() < bound,
                    "vertex off the pipe: {d}"
                );
            }
        }
        // Closed: every edge is shared by two triangles (no cracks).
        let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
        for t in &s.indices {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                *edges.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        let open = edges.values().filter(|c| **c != 2).count();
        assert_eq!(open, 0, "{open} open edges");
    }
}
