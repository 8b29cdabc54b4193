//! Geometry fallback: what a mesh looks like when no rule names it.

use geom::{DVec3, Mesh};

/// The classifier's guess.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum ShapeGuess {
    /// A cylinder (pipe-like) of this radius; `vertical` when its axis is within 30° of Z.
    Cylinder {
        /// Fitted radius (m).
        radius: f64,
        /// Axis near vertical.
        vertical: bool,
        /// 0–1.
        confidence: f64,
    },
    /// A long prism with a non-circular section (beam/column/member).
    Prism {
        /// Axis near vertical.
        vertical: bool,
        /// Length over section size.
        elongation: f64,
        /// 0–1.
        confidence: f64,
    },
    /// Anything else (box-like, compact).
    Compact {
        /// 0–1.
        confidence: f64,
    },
}

/// Guesses the shape of a mesh: principal axis by area-weighted PCA, then a least-squares
/// circle fit of the vertices projected across that axis.
pub fn shape_guess(mesh: &Mesh) -> ShapeGuess {
    if mesh.positions.len() < 3 {
        return ShapeGuess::Compact { confidence: 0.0 };
    }
    let n = mesh.positions.len() as f64;
    let c = mesh.positions.iter().fold(DVec3::ZERO, |a, p| a + *p) / n;
    let mut cov = [[0.0; 3]; 3];
    for p in &mesh.positions {
        let d = *p - c;
        for i in 0..3 {
            for j in 0..3 {
                cov[i][j] += d[i] * d[j] / n;
            }
        }
    }
    let axis = DVec3::from_array(geom::eigen::symmetric3(cov).vectors[0]).normalize_or_zero();
    let (u, v) = geom::orthonormal_basis(axis);
    let (mut tmin, mut tmax) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut pts2 = Vec::with_capacity(mesh.positions.len());
    for p in &mesh.positions {
        let d = *p - c;
        let t = d.dot(axis);
        tmin = tmin.min(t);
        tmax = tmax.max(t);
        pts2.push((d.dot(u), d.dot(v)));
    }
    let len = tmax - tmin;
    let (mut umin, mut umax, mut vmin, mut vmax) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(a, b) in &pts2 {
        umin = umin.min(a);
        umax = umax.max(a);
        vmin = vmin.min(b);
        vmax = vmax.max(b);
    }
    let cross = (umax - umin).max(vmax - vmin).max(1e-9);
    let elongation = len / cross;
    let vertical = axis.z.abs() > 30f64.to_radians().cos();
    // Kåsa circle fit, refitted on inliers (cap centres and stray vertices are outliers).
    let fit = |pts: &[(f64, f64)]| -> Option<(f64, f64, f64)> {
        let mut m = [[0.0f64; 3]; 3];
        let mut r = [0.0f64; 3];
        for &(x, y) in pts {
            let row = [x, y, 1.0];
            let rhs = -(x * x + y * y);
            for i in 0..3 {
                for j in 0..3 {
                    m[i][j] += row[i] * row[j];
                }
                r[i] += row[i] * rhs;
            }
        }
        let det = |m: &[[f64; 3]; 3]| {
            m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
        };
        let d0 = det(&m);
        if d0.abs() < 1e-300 {
            return None;
        }
        let mut sol = [0.0; 3];
        for k in 0..3 {
            let mut mk = m;
            for i in 0..3 {
                mk[i][k] = r[i];
            }
            sol[k] = det(&mk) / d0;
        }
        let (cx, cy) = (-sol[0] / 2.0, -sol[1] / 2.0);
        let rad2 = cx * cx + cy * cy - sol[2];
        (rad2 > 0.0).then(|| (cx, cy, rad2.sqrt()))
    };
    let mut circle = None;
    if let Some((cx, cy, rad)) = fit(&pts2) {
        let inl: Vec<(f64, f64)> = pts2
            .iter()
            .copied()
            .filter(|&(x, y)| {
                ((((x - cx).powi(2) + (y - cy).powi(2)).sqrt() - rad).abs()) < 0.25 * rad
            })
            .collect();
        if inl.len() >= 6 {
            if let Some((cx, cy, rad)) = fit(&inl) {
                let mut sectors = [false; 16];
                let mut close = 0usize;
                for &(x, y) in &pts2 {
                    if ((((x - cx).powi(2) + (y - cy).powi(2)).sqrt() - rad).abs()) < 0.05 * rad {
                        close += 1;
                        let a = (y - cy).atan2(x - cx);
                        sectors[(((a + std::f64::consts::PI) / std::f64::consts::TAU * 16.0)
                            as usize)
                            .min(15)] = true;
                    }
                }
                // A true round section covers most directions (a rectangle's 4 corners are concyclic too).
                let covered = sectors.iter().filter(|&&b| b).count();
                let share = if covered >= 10 {
                    close as f64 / pts2.len() as f64
                } else {
                    0.0
                };
                circle = Some((rad, share));
            }
        }
    }
    if elongation > 2.5 {
        if let Some((rad, share)) = circle {
            if share > 0.7 && (rad * 2.0 - cross).abs() < 0.25 * cross {
                return ShapeGuess::Cylinder {
                    radius: rad,
                    vertical,
                    confidence: share * (elongation / 5.0).min(1.0),
                };
            }
        }
        return ShapeGuess::Prism {
            vertical,
            elongation,
            confidence: ((elongation - 2.5) / 5.0).clamp(0.1, 1.0),
        };
    }
    ShapeGuess::Compact {
        confidence: (1.0 - elongation / 2.5).clamp(0.1, 1.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn cylinder_prism_and_box() {
        let mut m = Mesh::default();
        m.push_cylinder(
            DVec3::new(1.0, 2.0, 3.0),
            DVec3::new(7.0, 4.0, 3.5),
            0.1,
            24,
        );
        match shape_guess(&m) {
            ShapeGuess::Cylinder {
                radius, vertical, ..
            } => {
                assert!((radius - 0.1).abs() < 0.01, "{radius}");
                assert!(!vertical);
            }
            g => panic!("expected a cylinder, got {g:?}"),
        }
        let mut b = Mesh::default();
        b.push_box(DVec3::ZERO, DVec3::new(0.3, 0.2, 6.0));
        assert!(
            matches!(shape_guess(&b), ShapeGuess::Prism { vertical: true, .. }),
            "{:?}",
            shape_guess(&b)
        );
        let mut c = Mesh::default();
        c.push_box(DVec3::ZERO, DVec3::new(1.0, 1.2, 0.9));
        assert!(matches!(shape_guess(&c), ShapeGuess::Compact { .. }));
    }
}
