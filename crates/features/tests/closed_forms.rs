//! Feature values against closed-form truths: a plane, a line, a ball, a cylinder's surface,
//! the ground height; the pyramid against exact neighbourhoods.

use features::{compute, FeatureOptions};

fn opts(radius: f64, pyramid: f64) -> FeatureOptions {
    FeatureOptions {
        radii: vec![radius],
        ground_cell: 2.0,
        pyramid,
    }
}

/// A tiny deterministic generator (no dependency).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn mean(v: &[f32]) -> f64 {
    v.iter().map(|&x| x as f64).sum::<f64>() / v.len() as f64
}

#[test]
fn a_plane_is_planar_with_a_vertical_normal() {
    let p: Vec<[f64; 3]> = (0..200)
        .flat_map(|i| (0..200).map(move |j| [i as f64 * 0.005, j as f64 * 0.005, 1.5]))
        .collect();
    let f = compute(&p, &opts(0.1, 0.0)).unwrap();
    // Points whose neighbourhood is a whole disc (away from the edges).
    let inner: Vec<usize> = (0..p.len())
        .filter(|&k| (0.1..=0.89).contains(&p[k][0]) && (0.1..=0.89).contains(&p[k][1]))
        .collect();
    let col = |n: &str| {
        let c = f.get(&format!("{n}_r0.1")).unwrap();
        inner.iter().map(|&k| c[k]).collect::<Vec<f32>>()
    };
    // A disc: e1 = e2, e3 = 0, so planarity 1, linearity 0, normal z 1.
    assert!(
        col("planarity").iter().all(|&x| x > 0.97),
        "{:?}",
        &col("planarity")[..5]
    );
    assert!(col("linearity").iter().all(|&x| x < 0.03));
    assert!(col("scattering").iter().all(|&x| x.abs() < 1e-9));
    assert!(col("normal_z").iter().all(|&x| (x - 1.0).abs() < 1e-6));
    assert!(col("verticality").iter().all(|&x| x.abs() < 1e-6));
    assert!(col("eigenentropy")
        .iter()
        .all(|&x| (x as f64 - 2f64.ln()).abs() < 0.02));
    // Density: the disc's points in the sphere's volume (π r² / 0.005² points).
    let expect = (std::f64::consts::PI * 0.01 / 2.5e-5) / (4.0 / 3.0 * std::f64::consts::PI * 1e-3);
    assert!((mean(&col("density")) / expect - 1.0).abs() < 0.05);
    assert!(f.get("height").unwrap().iter().all(|&h| h == 0.0));
}

#[test]
fn a_line_is_linear() {
    let p: Vec<[f64; 3]> = (0..400).map(|i| [i as f64 * 0.01, 2.0, 3.0]).collect();
    let f = compute(&p, &opts(0.25, 0.0)).unwrap();
    let lin = f.get("linearity_r0.25").unwrap();
    assert!(lin[30..370].iter().all(|&x| (x - 1.0).abs() < 1e-6));
    let ani = f.get("anisotropy_r0.25").unwrap();
    assert!(ani[30..370].iter().all(|&x| (x - 1.0).abs() < 1e-6));
}

#[test]
fn a_ball_scatters_and_a_cylinder_is_a_vertical_line() {
    let mut r = Lcg(7);
    let mut ball = vec![];
    while ball.len() < 20000 {
        let q = [
            r.next() * 2.0 - 1.0,
            r.next() * 2.0 - 1.0,
            r.next() * 2.0 - 1.0,
        ];
        if q.iter().map(|v| v * v).sum::<f64>() <= 1.0 {
            ball.push(q);
        }
    }
    let f = compute(&ball, &opts(0.25, 0.0)).unwrap();
    let inner: Vec<usize> = (0..ball.len())
        .filter(|&k| ball[k].iter().map(|v| v * v).sum::<f64>() < 0.5)
        .collect();
    let sc = f.get("scattering_r0.25").unwrap();
    // Isotropic: e1 = e2 = e3 up to sampling, scattering near 1, omnivariance near 1/3.
    assert!(inner.iter().map(|&k| sc[k] as f64).sum::<f64>() / (inner.len() as f64) > 0.6);
    let om = f.get("omnivariance_r0.25").unwrap();
    assert!(
        (inner.iter().map(|&k| om[k] as f64).sum::<f64>() / inner.len() as f64 - 1.0 / 3.0).abs()
            < 0.03
    );

    // A vertical pipe of radius 5 cm, 4 m long, seen at 0.5 m: e1 from the axis, e2 = e3 from
    // the circle: linearity ≈ 1 − (R²/2)/(h²/3) with h the half-height the sphere cuts, the
    // normal (weakest direction) horizontal.
    let radius = 0.05;
    let pipe: Vec<[f64; 3]> = (0..400)
        .flat_map(|i| {
            (0..24).map(move |k| {
                let a = k as f64 / 24.0 * std::f64::consts::TAU;
                [radius * a.cos(), radius * a.sin(), i as f64 * 0.01]
            })
        })
        .collect();
    let f = compute(&pipe, &opts(0.5, 0.0)).unwrap();
    let mid = 200 * 24;
    let h = (0.25f64 - 0.0025 * 2.0).sqrt().min(0.5);
    let expect = 1.0 - (radius * radius / 2.0) / (h * h / 3.0);
    let lin = f.get("linearity_r0.5").unwrap()[mid] as f64;
    assert!((lin - expect).abs() < 0.01, "{lin} vs {expect}");
    assert!(f.get("verticality_r0.5").unwrap()[mid] > 0.999);
    assert!(f.get("planarity_r0.5").unwrap()[mid] < 0.02);
}

#[test]
fn height_is_above_the_lowest_point_of_the_cell() {
    let p = [
        [0.5, 0.5, 1.0],
        [1.5, 1.0, 3.0],
        [2.5, 0.5, 7.0],
        [3.0, 1.0, 4.0],
    ];
    let f = compute(&p, &opts(0.1, 0.0)).unwrap();
    assert_eq!(f.get("height").unwrap(), &[0.0, 2.0, 3.0, 0.0]);
}

#[test]
fn the_pyramid_keeps_the_features_of_smooth_surfaces() {
    // A plane at 5 mm spacing: the pyramid (r/8 voxels) keeps planarity and density, and the
    // points of one voxel share its features.
    let p: Vec<[f64; 3]> = (0..300)
        .flat_map(|i| (0..300).map(move |j| [i as f64 * 0.005, j as f64 * 0.005, 0.0]))
        .collect();
    let exact = compute(&p, &opts(0.25, 0.0)).unwrap();
    let fast = compute(&p, &opts(0.25, 8.0)).unwrap();
    let centre = 150 * 300 + 150;
    for n in ["planarity_r0.25", "normal_z_r0.25"] {
        let (a, b) = (exact.get(n).unwrap()[centre], fast.get(n).unwrap()[centre]);
        assert!((a - b).abs() < 0.02, "{n}: {a} vs {b}");
    }
    let (a, b) = (
        exact.get("density_r0.25").unwrap()[centre],
        fast.get("density_r0.25").unwrap()[centre],
    );
    assert!((a / b - 1.0).abs() < 0.05, "density {a} vs {b}");
    // Voxels of 0.25 / 8 m: points 5 mm apart in x (same row) mostly share one.
    let planarity = fast.get("planarity_r0.25").unwrap();
    let shared = (0..299)
        .filter(|&i| planarity[i * 300 + 150] == planarity[(i + 1) * 300 + 150])
        .count();
    assert!(
        shared > 200,
        "{shared} of 299 neighbours share their voxel's features"
    );
    assert!(compute(
        &p,
        &FeatureOptions {
            radii: vec![-1.0],
            ..opts(0.1, 0.0)
        }
    )
    .is_err());
}
