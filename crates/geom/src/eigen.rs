//! Eigen decomposition of a symmetric 3 × 3 matrix by cyclic Jacobi rotations (accurate to
//! rounding for repeated eigenvalues too).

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

#[cfg(test)]
mod tests {
    use super::*;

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
