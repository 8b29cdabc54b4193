use super::*;
use geom::Mesh;
use scanner::Timing;

fn model(meshes: Vec<Mesh>) -> geom::Model {
    geom::Model::from_meshes(meshes, "mesh")
}

fn labels(n: usize) -> ElementLabels {
    ElementLabels {
        label: (0..n).map(|i| i as u16 + 1).collect(),
        instance: (0..n).map(|i| i as u32 + 1).collect(),
        classes: (0..n).map(|i| [1, i as u16 + 1, 100]).collect(),
    }
}

fn run(scene: &Scene, cfg: &ScanConfig, st: &Station, n: usize) -> Vec<ScanPoint> {
    let mut out = Vec::new();
    let cancel = AtomicBool::new(false);
    scan_station(
        scene,
        &labels(n),
        cfg,
        st,
        0.0,
        &mut io::filters::FnSink(|p: &[ScanPoint]| {
            out.extend_from_slice(p);
            Ok(())
        }),
        &|_| {},
        &cancel,
    )
    .unwrap();
    out
}

fn faro(res: &str, seed: u64) -> ScanConfig {
    let spec = scanner::preset("faro-focus-s150").unwrap();
    let grid = ScanGrid::resolve(&spec, &Timing::Resolution(res.into()), None).unwrap();
    ScanConfig::new(spec, grid, seed)
}

fn dist_to_box(p: DVec3, mn: DVec3, mx: DVec3) -> f64 {
    // Distance from an inside point to the nearest face.
    let d = (p - mn).min(mx - p);
    d.x.min(d.y).min(d.z).abs()
}

#[test]
fn ideal_box_room_from_inside() {
    let (mn, mx) = (DVec3::new(-4.0, -3.0, -1.5), DVec3::new(5.0, 4.0, 2.5));
    let mut b = Mesh::default();
    b.push_box(mn, mx);
    let scene = Scene::build(&model(vec![b]));
    let mut cfg = faro("1/32", 1);
    cfg.ideal = true;
    let st = Station {
        index: 0,
        name: "c".into(),
        position: DVec3::new(0.3, 0.2, 0.1),
        heading_deg: 17.0,
    };
    let pts = run(&scene, &cfg, &st, 1);
    assert_eq!(
        pts.len() as u64,
        cfg.grid.pulses(),
        "every pulse in the FOV hits the closed room"
    );
    for p in &pts {
        assert!(
            dist_to_box(p.position, mn, mx) < 1e-5,
            "{:?} is off the box surface",
            p.position
        );
        let d = (p.position - st.position).normalize();
        let e = cfg
            .grid
            .direction(p.line, p.sample, st.heading_deg.to_radians());
        assert!(
            (d - e).length() < 1e-6,
            "direction does not follow the pattern"
        );
        assert!((p.range as f64 - (p.position - st.position).length()).abs() < 1e-4);
        assert_eq!((p.label, p.instance), (1, 1));
    }
    // Pulse order: line-major.
    assert!(pts
        .windows(2)
        .all(|w| (w[0].line, w[0].sample) < (w[1].line, w[1].sample)));
    assert!(pts.windows(2).all(|w| w[0].gps_time < w[1].gps_time));
}

#[test]
fn occluder_casts_a_shadow() {
    // Wall at x = 8, sphere of radius 1 at x = 4 in front of the scanner.
    let mut wall = Mesh::default();
    wall.push_box(DVec3::new(8.0, -10.0, -10.0), DVec3::new(8.2, 10.0, 10.0));
    let mut sphere = Mesh::default();
    let (c, r) = (DVec3::new(4.0, 0.0, 0.0), 1.0);
    sphere.push_sphere(c, r, 64, 32);
    let scene = Scene::build(&model(vec![wall, sphere]));
    let mut cfg = faro("1/20", 2);
    cfg.ideal = true;
    let st = Station {
        index: 0,
        name: "s".into(),
        position: DVec3::ZERO,
        heading_deg: 0.0,
    };
    let pts = run(&scene, &cfg, &st, 2);
    let mut wall_pts = 0;
    let mut sphere_pts = 0;
    for p in &pts {
        let d = p.position.normalize();
        // Angle between the ray and the sphere centre direction.
        let ang = d.dot(c.normalize()).acos();
        let shadow = (r / c.length()).asin();
        if p.instance == 1 {
            wall_pts += 1;
            // Inscribed polygon sphere: allow the sagitta.
            assert!(
                ang > shadow * 0.99,
                "wall point {:?} lies behind the occluder",
                p.position
            );
        } else {
            sphere_pts += 1;
            assert!(((p.position - c).length() - r).abs() < 0.01);
        }
    }
    assert!(wall_pts > 1000 && sphere_pts > 100);
}

#[test]
fn deterministic_across_threads_and_seeds() {
    let mut b = Mesh::default();
    b.push_box(DVec3::new(-6.0, -5.0, -2.0), DVec3::new(7.0, 5.0, 3.0));
    let mut s = Mesh::default();
    s.push_sphere(DVec3::new(2.0, 1.0, 0.0), 0.7, 24, 12);
    let scene = Scene::build(&model(vec![b, s]));
    let cfg = faro("1/32", 42);
    let st = Station {
        index: 3,
        name: "s".into(),
        position: DVec3::new(0.0, 0.0, 0.0),
        heading_deg: 0.0,
    };
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| run(&scene, &cfg, &st, 2));
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap()
        .install(|| run(&scene, &cfg, &st, 2));
    assert_eq!(one.len(), two.len());
    assert!(one.iter().zip(&two).all(|(a, b)| a == b));
    let other = run(&scene, &faro("1/32", 43), &st, 2);
    let diff = one
        .iter()
        .zip(&other)
        .filter(|(a, b)| a.position != b.position)
        .count();
    assert!(
        diff > one.len() / 2,
        "a different seed must give different noise"
    );
}

#[test]
fn range_noise_matches_the_model() {
    // Large wall at 10 m, perpendicular to the central beam: residual σ ≈ model σ.
    let mut wall = Mesh::default();
    wall.push_box(DVec3::new(10.0, -3.0, -3.0), DVec3::new(10.5, 3.0, 3.0));
    let scene = Scene::build(&model(vec![wall]));
    let mut cfg = faro("1/20", 5);
    cfg.subrays = 1;
    cfg.spec.ranging_error_m = 0.0;
    let st = Station {
        index: 0,
        name: "s".into(),
        position: DVec3::ZERO,
        heading_deg: 0.0,
    };
    let pts = run(&scene, &cfg, &st, 1);
    let near: Vec<f64> = pts
        .iter()
        .filter(|p| p.position.y.abs() < 1.0 && p.position.z.abs() < 1.0)
        .map(|p| p.position.x - 10.0)
        .collect();
    assert!(near.len() > 500);
    let mean = near.iter().sum::<f64>() / near.len() as f64;
    let sd = (near.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / near.len() as f64).sqrt();
    let expect = cfg.spec.range_sigma(
        10.0,
        cfg.materials[0].reflectance,
        1.0,
        cfg.grid.pulse_rate_hz,
    );
    assert!((sd / expect - 1.0).abs() < 0.2, "σ {sd} vs model {expect}");
    assert!(mean.abs() < 3.0 * expect);
}

#[test]
fn footprint_straddling_an_edge_mixes() {
    // Two parallel planes 0.05 m apart in range: sub-ray echoes merge (pulse length 4 ns = 0.6 m)
    // so points near the step get intermediate ranges (mixed pixels).
    let mut near = Mesh::default();
    near.push_box(DVec3::new(10.0, -3.0, -3.0), DVec3::new(10.01, 0.0, 3.0));
    let mut far = Mesh::default();
    far.push_box(DVec3::new(10.05, 0.0, -3.0), DVec3::new(10.06, 3.0, 3.0));
    let scene = Scene::build(&model(vec![near, far]));
    let mut cfg = faro("1/20", 5);
    cfg.spec.range_noise_m = 0.0;
    cfg.spec.angular_accuracy_rad = 0.0;
    cfg.spec.ranging_error_m = 0.0;
    cfg.spec.beam_divergence_rad = 0.01; // exaggerated footprint: 10 cm at 10 m
    let st = Station {
        index: 0,
        name: "s".into(),
        position: DVec3::ZERO,
        heading_deg: 0.0,
    };
    let pts = run(&scene, &cfg, &st, 2);
    let mixed = pts
        .iter()
        .filter(|p| p.position.z.abs() < 1.0 && p.position.x > 10.005 && p.position.x < 10.045)
        .count();
    assert!(
        mixed > 5,
        "expected mixed pixels between the two planes, got {mixed}"
    );
}

/// A room with pipes and small boxes (some flagged curved) and an off-centre station with a
/// heading.
fn clutter_room() -> (Scene, usize, Station) {
    clutter(true)
}

/// Boxes and pipes around the station, inside a closed room or in the open (`room` false:
/// footprints straddle edges against the sky).
fn clutter(room: bool) -> (Scene, usize, Station) {
    let mut meshes = Vec::new();
    let mut walls = Mesh::default();
    if room {
        walls.push_box(DVec3::new(-9.0, -7.0, -1.6), DVec3::new(11.0, 8.0, 4.5));
    } else {
        // A floor only.
        walls.push_box(DVec3::new(-9.0, -7.0, -1.7), DVec3::new(11.0, 8.0, -1.6));
    }
    meshes.push(walls);
    let mut rng = geom::Rng::new(77);
    for i in 0..40 {
        let mut m = Mesh::default();
        let c = DVec3::new(
            rng.uniform() * 16.0 - 8.0,
            rng.uniform() * 12.0 - 6.0,
            rng.uniform() * 5.0 - 1.5,
        );
        if i % 3 == 0 {
            let d = DVec3::new(
                rng.uniform() - 0.5,
                rng.uniform() - 0.5,
                rng.uniform() - 0.5,
            ) * 10.0;
            m.push_cylinder(c, c + d, 0.03 + 0.2 * rng.uniform(), 16);
        } else {
            m.push_box(
                c,
                c + DVec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 0.8,
            );
        }
        meshes.push(m);
    }
    let n = meshes.len();
    let mut model = model(meshes);
    for e in model.elements.iter_mut().skip(1).step_by(3) {
        e.curved = true;
    }
    let scene = Scene::build(&model);
    let st = Station {
        index: 2,
        name: "s".into(),
        position: DVec3::new(0.7, -0.4, 0.2),
        heading_deg: 33.0,
    };
    (scene, n, st)
}

#[test]
fn rasterised_scans_equal_traced_scans() {
    for room in [true, false] {
        rasterised_equals_traced(room);
    }
}

fn rasterised_equals_traced(room: bool) {
    let (scene, n, st) = clutter(room);
    // Ideal, one ray per pulse, and footprints of 19 sub-rays (the datasheet beam and one 20×
    // wider, so that many footprints straddle edges): the rasterised footprint shortcut must
    // give exactly what tracing every sub-ray gives.
    for (ideal, subrays, widen) in [
        (true, 1, 1.0),
        (false, 1, 1.0),
        (false, 19, 1.0),
        (false, 19, 20.0),
    ] {
        let mut cfg = faro(if subrays > 1 { "1/32" } else { "1/20" }, 4);
        cfg.ideal = ideal;
        cfg.subrays = subrays;
        cfg.adaptive_footprint = false;
        cfg.spec.beam_divergence_rad *= widen;
        cfg.spec.beam_exit_diameter_m *= widen;
        cfg.raster = RasterUse::Always;
        let a = run(&scene, &cfg, &st, n);
        cfg.raster = RasterUse::Never;
        let b = run(&scene, &cfg, &st, n);
        assert!(a.len() > 40_000, "{} points", a.len());
        assert_eq!(a.len(), b.len());
        for (i, (p, q)) in a.iter().zip(&b).enumerate() {
            assert_eq!(format!("{p:?}"), format!("{q:?}"), "point {i}");
        }
    }
}

#[test]
fn fast_footprints_have_the_distribution_of_full_sampling() {
    // Default footprint handling (a footprint wholly on one opaque triangle echoes like its
    // central sub-ray) against tracing all 19 sub-rays of every pulse.
    use std::collections::HashMap;
    let (scene, n, st) = clutter_room();
    for widen in [1.0, 20.0] {
        let mut cfg = faro("1/32", 9);
        cfg.subrays = 19;
        cfg.spec.beam_divergence_rad *= widen;
        cfg.spec.beam_exit_diameter_m *= widen;
        cfg.raster = RasterUse::Always;
        let fast = run(&scene, &cfg, &st, n);
        cfg.raster = RasterUse::Never;
        cfg.adaptive_footprint = false;
        let full = run(&scene, &cfg, &st, n);
        let key = |p: &ScanPoint| (p.line, p.sample, p.return_number);
        let full_map: HashMap<_, _> = full.iter().map(|p| (key(p), p)).collect();
        let (a, b) = (fast.len() as f64, full.len() as f64);
        assert!(
            (a - b).abs() <= 0.005 * b,
            "{a} vs {b} points (widen {widen})"
        );
        let mut common = 0usize;
        let mut same_instance = 0usize;
        let mut dr: Vec<f64> = vec![];
        for p in &fast {
            if let Some(q) = full_map.get(&key(p)) {
                common += 1;
                same_instance += (p.instance == q.instance) as usize;
                dr.push((p.range as f64 - q.range as f64).abs());
            }
        }
        assert!(common as f64 >= 0.99 * b, "{common} common of {b}");
        assert!(same_instance as f64 >= 0.995 * common as f64);
        dr.sort_by(f64::total_cmp);
        let q = |f: f64| dr[((dr.len() - 1) as f64 * f) as usize];
        // The noise draws are the same, so ranges differ only by the model.
        eprintln!(
            "widen {widen}: {a} vs {b} points, |Δrange| median {:.2e} p99 {:.2e} max {:.2e}",
            q(0.5),
            q(0.99),
            q(1.0)
        );
        assert!(
            q(0.5) < 2e-5 * widen,
            "median |Δrange| {} (widen {widen})",
            q(0.5)
        );
        assert!(
            q(0.99) < 5e-4 * widen,
            "p99 |Δrange| {} (widen {widen})",
            q(0.99)
        );
    }
}
