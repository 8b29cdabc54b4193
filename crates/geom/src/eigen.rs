//! Eigen decomposition of a symmetric 3 × 3 matrix: by cyclic Jacobi rotations (accurate to
//! rounding for repeated eigenvalues too), and in closed form where only the eigenvalues and
//! the smallest one's vector (a normal) are needed and that vector is well conditioned.

/// Eigenvalues and unit eigenvectors of a symmetric 3 × 3 matrix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SymmetricEigen {
    /// Eigenvalues, largest first.
    pub values: [f64; 3],
    /// The unit eigenvector of each value.
    pub vectors: [[f64; 3]; 3],
}

/// The eigen decomposition of the symmetric matrix `a`.
pub fn symmetric3(mut a: [[f64; 3]; 3]) -> SymmetricEigen {
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _sweep in 0..32 {
        let off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
        let diag = a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2];
        if off <= 1e-30 * diag || off == 0.0 {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            for k in 0..3 {
                let (akp, akq) = (a[k][p], a[k][q]);
                a[k][p] = c * akp - s * akq;
                a[k][q] = s * akp + c * akq;
            }
            for k in 0..3 {
                let (apk, aqk) = (a[p][k], a[q][k]);
                a[p][k] = c * apk - s * aqk;
                a[q][k] = s * apk + c * aqk;
            }
            for row in v.iter_mut() {
                let (vp, vq) = (row[p], row[q]);
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| a[j][j].total_cmp(&a[i][i]));
    SymmetricEigen {
        values: order.map(|i| a[i][i]),
        vectors: order.map(|k| [v[0][k], v[1][k], v[2][k]]),
    }
}

/// The eigenvalues (largest first) and the unit eigenvector of the smallest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Smallest {
    /// Eigenvalues, largest first.
    pub values: [f64; 3],
    /// The unit eigenvector of `values[2]`.
    pub normal: [f64; 3],
}

/// The eigenvalues and the smallest one's unit eigenvector of the symmetric matrix `a`, in
/// closed form: the roots of the characteristic cubic by trigonometry (Smith 1961), the vector
/// as the longest cross product of two rows of A − λ3 I. Several times faster than
/// [`symmetric3`]. A simple eigenvalue is exact to rounding (one Newton step on the cubic);
/// the split of a nearly repeated pair only to about √ε of λ1 (1e-8, below an f32's
/// resolution). Where the vector is ill conditioned (λ2 − λ3 below 10⁻⁴ of λ1 − λ3, repeated
/// smallest eigenvalues included) it falls back to [`symmetric3`].
pub fn smallest3(a: [[f64; 3]; 3]) -> Smallest {
    closed_form_smallest(a).unwrap_or_else(|| {
        let e = symmetric3(a);
        Smallest {
            values: e.values,
            normal: e.vectors[2],
        }
    })
}

fn closed_form_smallest(a: [[f64; 3]; 3]) -> Option<Smallest> {
    let off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    if off == 0.0 || !off.is_finite() {
        return None;
    }
    let q = (a[0][0] + a[1][1] + a[2][2]) / 3.0;
    let d = [a[0][0] - q, a[1][1] - q, a[2][2] - q];
    let p = ((d[0] * d[0] + d[1] * d[1] + d[2] * d[2] + 2.0 * off) / 6.0).sqrt();
    let b = |i: usize, j: usize| if i == j { d[i] / p } else { a[i][j] / p };
    let det = b(0, 0) * (b(1, 1) * b(2, 2) - b(1, 2) * b(2, 1))
        - b(0, 1) * (b(1, 0) * b(2, 2) - b(1, 2) * b(2, 0))
        + b(0, 2) * (b(1, 0) * b(2, 1) - b(1, 1) * b(2, 0));
    // B = (A − qI)/p is traceless with tr B² = 6, so its eigenvalues β are the roots of
    // β³ − 3β − det B, which are 2 cos(φ + 2πk/3).
    let phi = (det / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
    let third = 2.0 * std::f64::consts::PI / 3.0;
    // One Newton step on each simple root: near a repeated pair the arccosine loses half the
    // digits, the step brings the other root back to rounding.
    let refine = |b: f64| {
        let slope = 3.0 * b * b - 3.0;
        if slope.abs() > 1e-3 {
            b - (b * b * b - 3.0 * b - det) / slope
        } else {
            b
        }
    };
    let l1 = q + p * refine(2.0 * phi.cos());
    let l3 = q + p * refine(2.0 * (phi + third).cos());
    let l2 = 3.0 * q - l1 - l3;
    if !(l2 - l3 > 1e-4 * (l1 - l3)) {
        return None;
    }
    let m = |i: usize| [0, 1, 2].map(|j| a[i][j] - if i == j { l3 } else { 0.0 });
    let cross = |u: [f64; 3], v: [f64; 3]| {
        [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ]
    };
    let norm2 = |v: &[f64; 3]| v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    let (r0, r1, r2) = (m(0), m(1), m(2));
    let best = [cross(r0, r1), cross(r0, r2), cross(r1, r2)]
        .into_iter()
        .max_by(|u, v| norm2(u).total_cmp(&norm2(v)))?;
    let len = norm2(&best).sqrt();
    if !(len > 0.0) {
        return None;
    }
    Some(Smallest {
        values: [l1, l2, l3],
        normal: best.map(|v| v / len),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// R diag(d) Rᵀ for the rotation by `angle` about the unit axis `u`.
    fn rotated(d: [f64; 3], u: [f64; 3], angle: f64) -> ([[f64; 3]; 3], [[f64; 3]; 3]) {
        let (c, s) = (angle.cos(), angle.sin());
        let k = [[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]];
        let mut r = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                r[i][j] = c * (i == j) as u8 as f64 + s * k[i][j] + (1.0 - c) * u[i] * u[j];
            }
        }
        let mut a = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] = (0..3).map(|k| r[i][k] * d[k] * r[j][k]).sum();
            }
        }
        (a, r)
    }

    #[test]
    fn the_closed_form_agrees_with_jacobi() {
        let mut seed = 1u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut closed = 0;
        for case in 0..2000 {
            // Spectra of every kind: distinct, a repeated largest pair (a disc), a repeated
            // smallest pair (a line), all equal, tiny smallest (a plane).
            let mut d = [next(), next(), next()].map(|v| v * 4.0 + 0.1);
            match case % 5 {
                1 => d[1] = d[0],
                2 => d[2] = d[1],
                3 => d = [d[0]; 3],
                4 => d[2] = 1e-12 * d[0],
                _ => {}
            }
            let u = [next() - 0.5, next() - 0.5, next() - 0.5];
            let len = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
            let (a, _) = rotated(d, u.map(|v| v / len), next() * 6.0);
            let j = symmetric3(a);
            let f = smallest3(a);
            closed += closed_form_smallest(a).is_some() as u32;
            // A simple root to rounding; a repeated pair's split to √ε (see `smallest3`).
            for k in 0..3 {
                let tol = if case % 5 == 0 { 1e-12 } else { 1e-7 };
                let err = (f.values[k] - j.values[k]).abs();
                assert!(err < tol * j.values[0], "{case} {k}: {f:?} {j:?}");
            }
            // The smallest alone is a simple root except where it is repeated.
            if case % 5 != 2 && case % 5 != 3 {
                assert!(
                    (f.values[2] - j.values[2]).abs() < 1e-12 * j.values[0],
                    "{case}"
                );
            }
            // The normal where it is defined (λ3 apart from λ2).
            if j.values[1] - j.values[2] > 1e-3 * j.values[0] {
                let dot: f64 = (0..3).map(|i| f.normal[i] * j.vectors[2][i]).sum();
                assert!((dot.abs() - 1.0).abs() < 1e-10, "{case}: {dot}");
            }
        }
        assert!(closed > 1000, "{closed}");
    }

    #[test]
    fn diagonal_and_rotated_matrices() {
        let e = symmetric3([[1.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.0, 2.0]]);
        let (l, n) = (e.values, e.vectors[2]);
        assert_eq!(l, [3.0, 2.0, 1.0]);
        assert_eq!(n.map(f64::abs), [1.0, 0.0, 0.0]);
        // A = R diag(5, 2, 0.5) Rᵀ for a rotation about (1, 1, 1).
        let (c, s) = (0.3f64.cos(), 0.3f64.sin());
        let u = [1.0 / 3f64.sqrt(); 3];
        let mut r = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                let cross = match (i, j) {
                    (0, 1) => -u[2],
                    (0, 2) => u[1],
                    (1, 0) => u[2],
                    (1, 2) => -u[0],
                    (2, 0) => -u[1],
                    (2, 1) => u[0],
                    _ => 0.0,
                };
                r[i][j] = c * (i == j) as u8 as f64 + s * cross + (1.0 - c) * u[i] * u[j];
            }
        }
        let d = [5.0, 2.0, 0.5];
        let mut a = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] = (0..3).map(|k| r[i][k] * d[k] * r[j][k]).sum();
            }
        }
        let e = symmetric3(a);
        let (l, n) = (e.values, e.vectors[2]);
        for k in 0..3 {
            assert!((l[k] - d[k]).abs() < 1e-12, "{l:?}");
        }
        let dot: f64 = (0..3).map(|i| n[i] * r[i][2]).sum();
        assert!((dot.abs() - 1.0).abs() < 1e-12);
    }
}
