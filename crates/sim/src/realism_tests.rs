//! Measured effects of the realism models against their analytic predictions
//! (design/domain-notes.md §3; issue "Realism").

use super::*;
use geom::Mesh;
use scanner::Timing;

fn scene_of(meshes: Vec<(Mesh, bool)>) -> Scene {
    let curved: Vec<bool> = meshes.iter().map(|m| m.1).collect();
    let mut m = geom::Model::from_meshes(meshes.into_iter().map(|m| m.0), "mesh");
    for (e, c) in m.elements.iter_mut().zip(curved) {
        e.curved = c;
    }
    Scene::build(&m)
}

fn run(scene: &Scene, cfg: &ScanConfig) -> Vec<ScanPoint> {
    run_with_stats(scene, cfg).0
}

/// Scans from the origin; the points and the scan statistics.
fn run_with_stats(scene: &Scene, cfg: &ScanConfig) -> (Vec<ScanPoint>, ScanStats) {
    let mut out = Vec::new();
    let cancel = AtomicBool::new(false);
    let n = 8;
    let labels = ElementLabels {
        label: vec![1; n],
        instance: (0..n as u32).collect(),
        classes: vec![[1, 1, 1]; n],
    };
    let st = Station {
        index: 0,
        name: "s".into(),
        position: DVec3::ZERO,
        heading_deg: 0.0,
    };
    let stats = scan_station(
        scene,
        &labels,
        cfg,
        &st,
        0.0,
        &mut io::filters::FnSink(|p: &[ScanPoint]| {
            out.extend_from_slice(p);
            Ok(())
        }),
        &|_| {},
        &cancel,
    )
    .unwrap();
    (out, stats)
}

fn cfg(preset: &str, res: &str, hfov: Option<f64>) -> ScanConfig {
    let spec = scanner::preset(preset).unwrap();
    let grid = ScanGrid::resolve_fov(&spec, &Timing::Resolution(res.into()), None, hfov).unwrap();
    let mut c = ScanConfig::new(spec, grid, 11);
    c.spec.ranging_error_m = 0.0;
    c
}

fn sd(v: &[f64]) -> f64 {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
}

/// A plane x = d facing the scanner (a thin box).
fn wall(d: f64, half: f64) -> Mesh {
    let mut m = Mesh::default();
    m.push_box(DVec3::new(d, -half, -half), DVec3::new(d + 0.2, half, half));
    m
}

#[test]
fn faro_white_plane_at_10m_has_the_datasheet_noise() {
    // FARO Focus S 150: 0.3 mm (1σ) at 10 m on a 90 % target at 122 kHz. Full 19-sub-ray beam.
    let scene = scene_of(vec![(wall(10.0, 25.0), false)]);
    let mut c = cfg("faro-focus-s150", "1/16", None);
    c.materials = vec![SurfaceMaterial::lambert("white", 0.9)];
    let pts = run(&scene, &c);
    let normal: Vec<f64> = pts
        .iter()
        .filter(|p| p.incidence_deg < 3.0 && p.position.x < 10.1)
        .map(|p| p.position.x - 10.0)
        .collect();
    assert!(
        normal.len() > 300,
        "{} points near normal incidence",
        normal.len()
    );
    let s = sd(&normal);
    let datasheet = c.spec.range_noise_m;
    assert!(
        (s / datasheet - 1.0).abs() < 0.2,
        "σ {s} vs datasheet {datasheet}"
    );
    // Grazing incidence raises the noise as the model says: at 55–65° the distance-to-plane σ
    // is the model's range σ (received power ∝ cos α, plus footprint spread) times cos α.
    let (mut res, mut pred) = (vec![], vec![]);
    for p in pts
        .iter()
        .filter(|p| (55.0..65.0).contains(&p.incidence_deg) && p.position.x < 10.1)
    {
        let range = p.position.length();
        let ca = (p.incidence_deg as f64).to_radians().cos();
        let sr = c
            .spec
            .range_sigma_power(0.9 * ca / (range * range), c.grid.pulse_rate_hz);
        let sg = c.spec.footprint_sigma(range, ca);
        // Angular noise moves the point across the beam: its share normal to the plane is sin α.
        let sa = c.spec.angular_accuracy_rad * range;
        res.push(p.position.x - 10.0);
        pred.push((sr * sr + sg * sg) * ca * ca + sa * sa * (1.0 - ca * ca));
    }
    assert!(res.len() > 300);
    let s60 = sd(&res);
    eprintln!(
        "normal {s}, 60° {s60}, mean {}",
        res.iter().sum::<f64>() / res.len() as f64
    );
    let p60 = (pred.iter().sum::<f64>() / pred.len() as f64).sqrt();
    assert!(
        (s60 / p60 - 1.0).abs() < 0.2,
        "σ at 60° {s60} vs model {p60}"
    );
    assert!(s60 > 1.5 * s, "grazing incidence is noisier ({s60} vs {s})");
}

#[test]
fn round_pipes_have_noise_residuals_not_the_sagitta() {
    // A DN200 pipe (r = 0.1095 m) tessellated with 16 sides: sagitta 2.1 mm, far above the
    // FARO noise. With round surfaces the cross-section residual RMS is the noise.
    let r = 0.1095;
    let seg = 16;
    let mut pipe = Mesh::default();
    pipe.push_cylinder(
        DVec3::new(4.0, 0.0, -1.5),
        DVec3::new(4.0, 0.0, 1.5),
        r,
        seg,
    );
    let sag = r * (1.0 - (std::f64::consts::PI / seg as f64).cos());
    let mut out = vec![];
    for round in [true, false] {
        let scene = scene_of(vec![(pipe.clone(), true)]);
        let mut c = cfg("faro-focus-s150", "1/4", Some(20.0));
        c.subrays = 1;
        c.round_surfaces = round;
        c.materials = vec![SurfaceMaterial::lambert("pipe", 0.35)];
        let pts = run(&scene, &c);
        let (mut res, mut pred) = (vec![], vec![]);
        for p in pts
            .iter()
            .filter(|p| p.incidence_deg < 60.0 && p.position.z.abs() < 1.2)
        {
            let q = p.position - DVec3::new(4.0, 0.0, p.position.z);
            res.push(q.length() - r);
            let range = p.position.length();
            let ca = (p.incidence_deg as f64).to_radians().cos();
            let sr = c
                .spec
                .range_sigma_power(0.35 * ca / (range * range), c.grid.pulse_rate_hz);
            let sg = c.spec.footprint_sigma(range, ca);
            let sa = c.spec.angular_accuracy_rad * range;
            // Range noise acts along the beam (radial share cos α), angular noise across it.
            let sin2 = 1.0 - ca * ca;
            pred.push((sr * sr + sg * sg) * ca * ca + sa * sa * sin2);
        }
        assert!(res.len() > 500, "{} points", res.len());
        let rms = (res.iter().map(|x| x * x).sum::<f64>() / res.len() as f64).sqrt();
        let model = (pred.iter().sum::<f64>() / pred.len() as f64).sqrt();
        out.push((rms, model));
    }
    let (round, model) = out[0];
    let (flat, _) = out[1];
    eprintln!("pipe residual RMS: round {round}, noise model {model}, flat {flat}, sagitta {sag}");
    assert!(
        (round / model - 1.0).abs() < 0.2,
        "round pipe residual RMS {round} vs noise {model}"
    );
    assert!(
        flat > 2.0 * round && flat > 0.5 * sag,
        "facets show the sagitta: {flat} vs {round}"
    );
}

#[test]
fn dark_specular_and_transparent_surfaces() {
    let spec = scanner::preset("faro-focus-s150").unwrap();
    let dark = SurfaceMaterial::lambert("rubber", 0.03);
    let r_max = spec.max_range_m * (0.03f64 / 0.9).sqrt();
    // Dark: seen inside R_max(ρ), lost beyond.
    for (d, expect) in [(0.6 * r_max, true), (1.3 * r_max, false)] {
        let scene = scene_of(vec![(wall(d, 2.0), false)]);
        let mut c = cfg("faro-focus-s150", "1/16", Some(30.0));
        c.materials = vec![dark.clone()];
        let n = run(&scene, &c).len();
        assert_eq!(
            n > 50,
            expect,
            "dark wall at {d:.1} m (R_max {r_max:.1} m): {n} points"
        );
    }
    // Specular (polished stainless) at 30 m: returns only near the mirror direction.
    let table = MaterialTable::default_table();
    let steel = table.materials[table.assign("stainless") as usize].clone();
    let scene = scene_of(vec![(wall(30.0, 12.0), false)]);
    let mut c = cfg("faro-focus-s150", "1/16", Some(60.0));
    c.materials = vec![steel];
    let pts = run(&scene, &c);
    assert!(pts.len() > 20, "mirror lobe returns");
    assert!(
        pts.iter().all(|p| p.incidence_deg < 12.0),
        "specular surface drops out off the lobe"
    );
    // Glass in front of a wall: most rays pass through.
    let glass = table.materials[table.assign("glass") as usize].clone();
    let scene = scene_of(vec![(wall(5.0, 2.0), false), (wall(8.0, 6.0), false)]);
    let mut c = cfg("faro-focus-s150", "1/16", Some(30.0));
    c.materials = vec![glass, SurfaceMaterial::lambert("wall", 0.5)];
    c.element_material = vec![0, 1];
    c.subrays = 1;
    let pts = run(&scene, &c);
    let behind = pts
        .iter()
        .filter(|p| p.instance == 1 && p.position.x > 7.9)
        .count();
    let on_glass = pts.iter().filter(|p| p.instance == 0).count();
    let through = behind as f64 / (behind + on_glass) as f64;
    assert!(
        (through - 0.92).abs() < 0.05,
        "share through glass {through}"
    );
}

#[test]
fn weak_returns_drop_out_by_their_distance_to_the_detection_power() {
    // A 90 % Lambertian wall at normal incidence is detected up to the maximum range (150 m),
    // so at 15 m its returns are 100× (two decades) above the detection power: with
    // `weak_dropout_decades` d, a share 1 − 2/d of them is lost (0 for d ≤ 2).
    let scene = scene_of(vec![(wall(15.0, 1.0), false)]);
    let count = |decades: f64| {
        let mut c = cfg("faro-focus-s150", "1/16", Some(20.0));
        c.materials = vec![SurfaceMaterial::lambert("white", 0.9)];
        c.spec.weak_dropout_decades = decades;
        run(&scene, &c).len() as f64
    };
    let all = count(0.0);
    assert!(all > 1000.0, "{all}");
    // (Off the axis the wall is a little farther and more oblique, and at its rim part of a
    // footprint misses it: those returns sit just under two decades.)
    assert!(
        count(2.0) / all > 0.99,
        "two decades above the floor: next to nothing lost"
    );
    for (d, lost) in [(4.0, 0.5), (8.0, 0.75)] {
        let kept = count(d) / all;
        assert!((kept - (1.0 - lost)).abs() < 0.04, "d = {d}: kept {kept}");
    }
}

#[test]
fn normalised_intensity_has_the_incidence_exponent_of_the_scanner_file() {
    // An 80 % Lambertian plane turned 60° from facing the scanner's +x: every point's
    // normalised intensity is 0.8·cos(α)^c of full scale (c = 1 by the BRDF when unset).
    let n = DVec3::new(0.5, 0.75f64.sqrt(), 0.0);
    let (u, v) = (DVec3::new(-n.y, n.x, 0.0), DVec3::Z);
    let c0 = DVec3::new(10.0, 0.0, 0.0);
    let q = |a: f64, b: f64| c0 + u * a + v * b;
    let mut plane = Mesh::default();
    plane.push_triangle([q(-8.0, -4.0), q(8.0, -4.0), q(8.0, 4.0)]);
    plane.push_triangle([q(-8.0, -4.0), q(8.0, 4.0), q(-8.0, 4.0)]);
    let scene = scene_of(vec![(plane, false)]);
    for exponent in [None, Some(0.0), Some(2.0)] {
        let mut c = cfg("faro-focus-s150", "1/16", Some(20.0));
        c.materials = vec![SurfaceMaterial::lambert("m", 0.8)];
        c.spec.intensity = scanner::IntensityMode::Normalised;
        c.spec.intensity_incidence_exponent = exponent;
        let ratios: Vec<f64> = run(&scene, &c)
            .iter()
            .filter(|p| p.incidence_deg < 70.0)
            .map(|p| {
                let cos = p.incidence_deg.to_radians().cos() as f64;
                p.intensity as f64 / 65535.0 / (0.8 * cos.powf(exponent.unwrap_or(1.0)))
            })
            .collect();
        assert!(ratios.len() > 500, "{}", ratios.len());
        let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
        assert!((mean - 1.0).abs() < 0.03, "{exponent:?}: {mean}");
    }
}

#[test]
fn intensity_follows_the_radar_equation() {
    let mut means = vec![];
    for (d, rho) in [(5.0, 0.8), (5.0, 0.1), (20.0, 0.8)] {
        let scene = scene_of(vec![(wall(d, 1.0), false)]);
        let mut c = cfg("faro-focus-s150", "1/16", Some(20.0));
        c.materials = vec![SurfaceMaterial::lambert("m", rho)];
        let pts = run(&scene, &c);
        let near: Vec<f64> = pts
            .iter()
            .filter(|p| p.incidence_deg < 5.0)
            .map(|p| p.intensity as f64)
            .collect();
        means.push(near.iter().sum::<f64>() / near.len() as f64);
    }
    // I = 65535·log10(P/P_min)/log10(P_max/P_min): equal log steps for ×8 reflectance and ×16 range².
    let spec = scanner::preset("faro-focus-s150").unwrap();
    let span = (1.0 / (spec.min_range_m * spec.min_range_m) / spec.min_power()).log10();
    let step = |f: f64| 65535.0 * f.log10() / span;
    assert!((means[0] - means[1] - step(8.0)).abs() < 200.0, "{means:?}");
    assert!(
        (means[0] - means[2] - step(16.0)).abs() < 200.0,
        "{means:?}"
    );
}

#[test]
fn pulsed_scanner_records_multiple_returns() {
    // Thin horizontal bars 3 m in front of a wall, footprint enlarged: pulses straddling a bar
    // return a first echo from the bar and a second from the wall.
    let mut bars = Mesh::default();
    for k in -5..=5 {
        let z = k as f64 * 0.3;
        bars.push_box(DVec3::new(7.0, -3.0, z), DVec3::new(7.02, 3.0, z + 0.02));
    }
    let scene = scene_of(vec![(bars, false), (wall(10.0, 6.0), false)]);
    let mut c = cfg("leica-p50", "25mm", Some(20.0));
    c.spec.beam_divergence_rad = 0.006; // 6 cm at 10 m
    c.max_returns = 3;
    let pts = run(&scene, &c);
    let doubles: Vec<&ScanPoint> = pts.iter().filter(|p| p.returns == 2).collect();
    assert!(
        doubles.len() > 50,
        "{} points of 2-return pulses",
        doubles.len()
    );
    for p in &doubles {
        match p.return_number {
            1 => assert!(p.position.x < 7.5, "first return on the bar"),
            2 => assert!(p.position.x > 9.5, "second return on the wall"),
            n => panic!("return number {n}"),
        }
    }
    // Each 2-return pulse appears twice, first return first.
    let firsts = doubles.iter().filter(|p| p.return_number == 1).count();
    assert_eq!(firsts * 2, doubles.len());
    // The same pulses with max_returns 1 give first returns only.
    c.max_returns = 1;
    let pts1 = run(&scene, &c);
    assert!(pts1.iter().all(|p| p.returns == 1 && p.return_number == 1));
}

#[test]
fn adaptive_footprint_matches_full_sub_ray_sampling() {
    // Room with boxes, thin bars, a round pipe and a glass pane: the hull shortcut gives the
    // same points as tracing all 19 sub-rays.
    let mut room = Mesh::default();
    room.push_box(DVec3::new(-6.0, -5.0, -1.5), DVec3::new(7.0, 6.0, 3.0));
    let mut boxes = Mesh::default();
    let mut rng = geom::Rng::new(5);
    for _ in 0..25 {
        let c = DVec3::new(
            rng.uniform() * 10.0 - 4.0,
            rng.uniform() * 8.0 - 3.0,
            rng.uniform() * 3.0 - 1.5,
        );
        let h = DVec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 0.4 + DVec3::splat(0.01);
        if c.length() > 1.5 {
            boxes.push_box(c - h, c + h);
        }
    }
    let mut pipe = Mesh::default();
    pipe.push_cylinder(
        DVec3::new(3.0, -3.0, 0.5),
        DVec3::new(3.0, 3.0, 0.5),
        0.1,
        20,
    );
    let glass = wall(2.5, 0.8);
    let mut floor = Mesh::default();
    floor.push_box(DVec3::new(-20.0, -20.0, -1.7), DVec3::new(20.0, 20.0, -1.5));
    let scenes = [
        (
            "closed room",
            scene_of(vec![
                (room, false),
                (boxes.clone(), false),
                (pipe.clone(), true),
                (glass.clone(), false),
            ]),
        ),
        (
            "open air",
            scene_of(vec![
                (floor, false),
                (boxes, false),
                (pipe, true),
                (glass, false),
            ]),
        ),
    ];
    for (name, scene) in &scenes {
        let mut c = cfg("faro-focus-s150", "1/32", None);
        let table = MaterialTable::default_table();
        c.materials = vec![
            SurfaceMaterial::lambert("a", 0.5),
            table.materials[table.assign("glass") as usize].clone(),
        ];
        c.element_material = vec![0, 0, 0, 1];
        c.spec.beam_divergence_rad = 0.003; // large footprints: many straddle edges
        let mut stats = vec![];
        let mut clouds = vec![];
        // Hull shortcut (traced), full trace, and the default (rasterised footprints).
        for (raster, adaptive) in [
            (RasterUse::Never, true),
            (RasterUse::Never, false),
            (RasterUse::Always, true),
        ] {
            c.raster = raster;
            c.adaptive_footprint = adaptive;
            let (out, s) = run_with_stats(scene, &c);
            stats.push(s);
            clouds.push(out);
        }
        // Compare pulse by pulse (line, sample, return).
        let key = |p: &ScanPoint| (p.line, p.sample, p.return_number);
        let ma: std::collections::HashMap<_, _> = clouds[0].iter().map(|p| (key(p), *p)).collect();
        let mb: std::collections::HashMap<_, _> = clouds[1].iter().map(|p| (key(p), *p)).collect();
        let same = ma.iter().filter(|(k, p)| mb.get(*k) == Some(*p)).count();
        let union = ma.len() + mb.keys().filter(|k| !ma.contains_key(*k)).count();
        eprintln!(
            "adaptive ({name}): {same} of {union} pulses identical, rays {} vs {}",
            stats[0].rays, stats[1].rays
        );
        // Differences only where an object smaller than the (here 10x enlarged) footprint
        // sits inside it between the hull rays.
        assert!(
            same as f64 >= 0.995 * union as f64,
            "{name}: {same} of {union} pulses identical"
        );
        assert!(
            stats[0].rays < stats[1].rays / 2,
            "{name}: rays {} vs {}",
            stats[0].rays,
            stats[1].rays
        );
        // The default: the same pulses, ranges within the fast model's second-order error.
        let mut dr = vec![];
        let mut present = 0usize;
        for p in &clouds[2] {
            if let Some(q) = mb.get(&key(p)) {
                present += 1;
                dr.push((p.range - q.range).abs());
            }
        }
        dr.sort_by(f32::total_cmp);
        let p99 = dr[(dr.len() - 1) * 99 / 100];
        eprintln!(
            "default ({name}): {present} of {} pulses present, p99 |Δrange| {p99:.2e} m, rays {} vs {}",
            clouds[2].len(),
            stats[2].rays,
            stats[1].rays
        );
        assert!(present as f64 >= 0.995 * mb.len().max(clouds[2].len()) as f64);
        assert!(p99 < 1e-3, "{name}: p99 |Δrange| {p99}");
        assert!(
            stats[2].rays < stats[1].rays / 4,
            "{name}: rays {} vs {}",
            stats[2].rays,
            stats[1].rays
        );
    }
}
