use super::*;
use geom::Mesh;

fn cloud_of(pts: Vec<DVec3>) -> Cloud {
    let n = pts.len();
    Cloud {
        path: "t".into(),
        origin: DVec3::ZERO,
        xyz: pts
            .iter()
            .map(|p| [p.x as f32, p.y as f32, p.z as f32])
            .collect(),
        classes: vec![[1, 1, 1]; n],
        instance: vec![1; n],
        has_taxonomy: true,
    }
}

#[test]
fn density_of_a_regular_grid_is_analytic() {
    // Spacing s on a plane: interior density → 1/s² as r/s grows; exact lattice count for r = 0.05, s = 0.01.
    let s = 0.01;
    let mut pts = vec![];
    for i in 0..200 {
        for j in 0..200 {
            pts.push(DVec3::new(i as f64 * s, j as f64 * s, 0.0));
        }
    }
    let c = cloud_of(pts);
    let d = density(&c, 0.0505);
    // Lattice points with i²+j² ≤ 25.5: 81 (Gauss circle N(5)); r avoids points exactly on the sphere.
    let centre = 100 * 200 + 100;
    let expect = 81.0 / (std::f64::consts::PI * 0.0505 * 0.0505);
    assert!(
        (d[centre] - expect).abs() < 1e-6 * expect,
        "{} vs {}",
        d[centre],
        expect
    );
}

#[test]
fn density_matches_brute_force_on_random_cloud() {
    let mut rng = geom::Rng::new(3);
    let pts: Vec<DVec3> = (0..3000)
        .map(|_| DVec3::new(rng.uniform(), rng.uniform(), rng.uniform() * 0.2))
        .collect();
    let c = cloud_of(pts.clone());
    let r = 0.07;
    let d = density(&c, r);
    for i in (0..pts.len()).step_by(37) {
        let n = c
            .xyz
            .iter()
            .filter(|q| {
                let p = c.xyz[i];
                (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2)
                    <= (r as f32).powi(2)
            })
            .count();
        assert_eq!((d[i] * std::f64::consts::PI * r * r).round(), n as f64);
    }
}

fn model_of(m: Mesh) -> geom::Model {
    geom::Model::from_meshes([m], "e")
}

#[test]
fn distance_to_analytic_surfaces() {
    let mut b = Mesh::default();
    b.push_box(DVec3::ZERO, DVec3::new(2.0, 2.0, 2.0));
    let model = model_of(b);
    let s = scene::Scene::build(&model);
    let pts = vec![
        DVec3::new(1.0, 1.0, 2.3),
        DVec3::new(1.0, 1.0, 1.9),
        DVec3::new(-0.5, 1.0, 1.0),
        DVec3::new(3.0, 3.0, 1.0),
    ];
    let c = cloud_of(pts);
    let d = distance_to_model(&c, &s, 10.0);
    let want = [
        (0.3, 0.3),
        (0.1, -0.1),
        (0.5, 0.5),
        (2f64.sqrt(), 2f64.sqrt()),
    ];
    for (g, w) in d.iter().zip(want) {
        assert!(
            (g.0 - w.0).abs() < 1e-5 && (g.1 - w.1).abs() < 1e-5,
            "{g:?} vs {w:?}"
        );
    }
    // Cylinder: a point at distance 0.5 from the axis of a 256-gon of radius 1 lies ≈0.5 inside.
    let mut cy = Mesh::default();
    cy.push_cylinder(DVec3::ZERO, DVec3::new(0.0, 0.0, 4.0), 1.0, 256);
    let s = scene::Scene::build(&model_of(cy));
    let c = cloud_of(vec![DVec3::new(1.5, 0.0, 2.0)]);
    let d = distance_to_model(&c, &s, 10.0);
    assert!((d[0].0 - 0.5).abs() < 1e-3, "{:?}", d[0]);
}

#[test]
fn coverage_of_box_scanned_from_inside() {
    // Points densely on the inner faces of a room box: inner faces covered, nothing of a hidden box outside.
    let mut room = Mesh::default();
    room.push_box(DVec3::ZERO, DVec3::new(2.0, 2.0, 2.0));
    let mut hidden = Mesh::default();
    hidden.push_box(DVec3::new(5.0, 5.0, 5.0), DVec3::new(6.0, 6.0, 6.0));
    let model = geom::Model::from_meshes([room, hidden], "box");
    let mut pts = vec![];
    let n = 200;
    for i in 0..=n {
        for j in 0..=n {
            let (u, v) = (2.0 * i as f64 / n as f64, 2.0 * j as f64 / n as f64);
            for p in [
                DVec3::new(u, v, 0.0),
                DVec3::new(u, v, 2.0),
                DVec3::new(0.0, u, v),
                DVec3::new(2.0, u, v),
                DVec3::new(u, 0.0, v),
                DVec3::new(u, 2.0, v),
            ] {
                pts.push(p);
            }
        }
    }
    let c = cloud_of(pts);
    let cov = coverage::coverage(&model, &[&c], 0.01, 200_000, 1, None);
    assert!(
        (cov[0].covered / cov[0].sampled - 1.0).abs() < 1e-9,
        "{:?}",
        cov[0]
    );
    assert_eq!(cov[1].covered, 0.0);
    // Seen from inside the room, the room is scannable whole and the box outside not at all.
    let s = scene::Scene::build(&model);
    let inside = [DVec3::splat(1.0)];
    let sight = coverage::Sight {
        scene: &s,
        positions: &inside,
    };
    let cov = coverage::coverage(&model, &[&c], 0.01, 200_000, 1, Some(&sight));
    assert!(
        (cov[0].scannable / cov[0].sampled - 1.0).abs() < 1e-9,
        "{:?}",
        cov[0]
    );
    assert_eq!(cov[1].scannable, 0.0);
}

#[test]
fn scannable_surface_is_what_a_line_of_sight_reaches() {
    // From (10, 5.5, 5.5) a cube [5, 6]³ shows exactly one face (1/6 of its surface) and the
    // room [0, 2]³ three (x = 2, y = 2, z = 2: half), none hiding the other.
    let mut room = Mesh::default();
    room.push_box(DVec3::ZERO, DVec3::splat(2.0));
    let mut cube = Mesh::default();
    cube.push_box(DVec3::splat(5.0), DVec3::splat(6.0));
    let model = geom::Model::from_meshes([room, cube], "box");
    let s = scene::Scene::build(&model);
    let eye = [DVec3::new(10.0, 5.5, 5.5)];
    let sight = coverage::Sight {
        scene: &s,
        positions: &eye,
    };
    let far = cloud_of(vec![DVec3::splat(-50.0)]);
    let cov = coverage::coverage(&model, &[&far], 0.01, 400_000, 2, Some(&sight));
    let share = |i: usize| cov[i].scannable / cov[i].sampled;
    assert!((share(0) - 0.5).abs() < 0.01, "room {}", share(0));
    assert!((share(1) - 1.0 / 6.0).abs() < 0.01, "cube {}", share(1));
    assert_eq!(cov[0].covered + cov[1].covered, 0.0);
}

#[test]
fn coverage_distance_follows_the_point_spacing() {
    // A 1 cm grid has 10 000 points/m²: spacing 1 cm, distance 1.5 cm; clamped at the ends.
    assert!((coverage::distance_from_density(10_000.0) - 0.015).abs() < 1e-12);
    assert_eq!(coverage::distance_from_density(1e9), 0.005);
    assert_eq!(coverage::distance_from_density(1.0), 0.2);
    assert_eq!(coverage::distance_from_density(0.0), 0.01);
}

#[test]
fn mixed_pixels_are_counted_apart_from_the_pipe_surface() {
    // 1000 residuals of ±0.1 mm noise plus 30 mixed pixels 5–20 cm behind the pipe.
    let mut r: Vec<f64> = (0..1000).map(|i| ((i % 21) as f64 - 10.0) * 1e-5).collect();
    r.extend((0..30).map(|i| 0.05 + i as f64 * 0.005));
    let mixed = pipes::mixed_pixels(&r);
    assert_eq!(mixed.iter().filter(|m| **m).count(), 30);
    let res = pipes::residual(&r, &mixed);
    assert!(res.robust_median.abs() < 1e-9);
    assert!(res.robust_p95_abs <= 1e-4 + 1e-12);
    assert!(res.stats.max > 0.19 && res.rms > 1e-2);
}

#[test]
fn pipe_section_on_polygon_shows_sagitta() {
    // Points on the exact circle vs a 12-gon mesh: signed distances to the mesh range from 0 (at
    // vertices) to the sagitta r(1 − cos 15°) outside, at mid-edges.
    let r = 0.5;
    let mut m = Mesh::default();
    m.push_cylinder(DVec3::ZERO, DVec3::new(0.0, 0.0, 5.0), r, 12);
    let s = scene::Scene::build(&model_of(m));
    let pts: Vec<DVec3> = (0..720)
        .map(|k| {
            let a = (k as f64 / 720.0) * std::f64::consts::TAU;
            DVec3::new(r * a.cos(), r * a.sin(), 2.5)
        })
        .collect();
    let c = cloud_of(pts);
    let d = distance_to_model(&c, &s, 1.0);
    let sag = r * (1.0 - (std::f64::consts::PI / 12.0).cos());
    let max = d.iter().map(|x| x.1).fold(f64::NEG_INFINITY, f64::max);
    let min = d.iter().map(|x| x.1).fold(f64::INFINITY, f64::min);
    assert!((max - sag).abs() < 1e-4, "max {max} vs sagitta {sag}");
    assert!(min.abs() < 1e-4);
}

#[test]
fn distance_is_to_the_exact_surface_where_the_element_has_one() {
    // The same 12-gon pipe, now carrying its exact cylinder: points on the true circle are at
    // 0 from it, and a point 2 cm outside at 2 cm, signed outward.
    let r = 0.5;
    let mut m = Mesh::default();
    m.push_cylinder(DVec3::ZERO, DVec3::new(0.0, 0.0, 5.0), r, 12);
    let mut model = model_of(m);
    model.elements[0].surfaces =
        vec![geom::analytic::Patch::cylinder(DVec3::ZERO, DVec3::Z, r, 5.0).unwrap()];
    let s = scene::Scene::build(&model);
    let mut pts: Vec<DVec3> = (0..720)
        .map(|k| {
            let a = (k as f64 / 720.0) * std::f64::consts::TAU + 0.01;
            DVec3::new(r * a.cos(), r * a.sin(), 2.5)
        })
        .collect();
    pts.push(DVec3::new(0.0, r + 0.02, 1.0));
    let d = distance_to_model(&cloud_of(pts), &s, 1.0);
    let (last, on) = d.split_last().unwrap();
    assert!(
        on.iter().all(|x| x.0 < 1e-6),
        "{:?}",
        on.iter().map(|x| x.0).fold(0.0, f64::max)
    );
    assert!((last.1 - 0.02).abs() < 1e-6, "{last:?}");
}

#[test]
fn laz_parallel_read_equals_las_read() {
    // Same points written as LAS and as LAZ (several LASzip chunks) read back identically.
    let dir = std::env::temp_dir().join(format!("eval-laz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut rng = geom::Rng::new(3);
    let pts: Vec<io::ScanPoint> = (0..180_000u32)
        .map(|i| io::ScanPoint {
            position: DVec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 30.0
                + DVec3::new(500.0, -20.0, 3.0),
            intensity: i as u16,
            gps_time: i as f64,
            label: (i % 9) as u16,
            classes: [(i % 6) as u16 + 1, (i % 36) as u16 + 1, (i % 84) as u16 + 1],
            instance: i / 7,
            range: 1.0,
            incidence_deg: 0.0,
            elevation_deg: 0.0,
            scan: 0,
            line: i,
            sample: 0,
            return_number: 1,
            returns: 1,
        })
        .collect();
    // u16 and u8 class fields (the writer picks u8 when the class limit allows).
    for class_limit in [[u32::MAX; 3], [7, 37, 85]] {
        let mut clouds = vec![];
        for f in [io::Format::Las, io::Format::Laz] {
            let p = dir.join(format!("t{}.{}", class_limit[0], f.extension()));
            let mut s = io::create_sink(
                f,
                &p,
                &io::SinkHeader {
                    offset: DVec3::new(500.0, 0.0, 0.0),
                    scale: 1e-5,
                    source_id: 0,
                    pose: None,
                    index_limit: u32::MAX,
                    class_limit,
                    ..Default::default()
                },
            )
            .unwrap();
            for c in pts.chunks(10_000) {
                s.write(c).unwrap();
            }
            s.finish().unwrap();
            clouds.push(crate::cloud::read_cloud(&p).unwrap());
        }
        let (a, b) = (&clouds[0], &clouds[1]);
        assert_eq!(a.len(), pts.len());
        assert_eq!(a.origin, b.origin);
        assert_eq!(a.xyz, b.xyz);
        assert_eq!(a.classes, b.classes);
        assert_eq!(a.instance, b.instance);
        assert!(b.has_taxonomy);
        assert_eq!(b.instance[700], 100);
        assert!(a.classes.iter().zip(&pts).all(|(c, p)| *c == p.classes));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn neighbour_counts_equal_brute_force_on_dense_and_sparse_surfaces() {
    // Two planes and a cylinder, with densities varying 100× (near and far from a scanner),
    // against the O(n²) count: the cell shortcuts and tight cell bounds must change nothing.
    let mut rng = geom::Rng::new(11);
    let mut pts: Vec<[f32; 3]> = vec![];
    for i in 0..6000 {
        let u = rng.uniform().powi(3) * 2.0;
        let v = rng.uniform() * 0.6;
        pts.push([u as f32, v as f32, 0.0]);
        if i % 2 == 0 {
            pts.push([u as f32, 0.0, v as f32]);
        }
        let a = rng.uniform() * std::f64::consts::TAU;
        pts.push([
            (0.1 * a.cos()) as f32 + 1.0,
            (0.1 * a.sin()) as f32,
            (u * 0.3) as f32,
        ]);
    }
    let r = 0.05f32;
    let got = grid::count_all_within(&pts, r);
    for (i, p) in pts.iter().enumerate().step_by(7) {
        let want = pts
            .iter()
            .filter(|q| {
                (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2) <= r * r
            })
            .count() as u32;
        assert_eq!(got[i], want, "point {i} {p:?}");
    }
}

#[test]
fn cloud_to_cloud_distances_are_the_brute_force_ones() {
    // Two clouds that overlap in part: some points have a neighbour within 2 m, some not.
    let mut rng = geom::Rng::new(7);
    let mut cloud = |n: usize, shift: f64| {
        cloud_of(
            (0..n)
                .map(|_| {
                    DVec3::new(
                        rng.uniform() * 6.0 + shift,
                        rng.uniform() * 3.0,
                        rng.uniform(),
                    )
                })
                .collect(),
        )
    };
    let (a, b) = (cloud(3000, 0.0), cloud(2000, 4.0));
    let mut brute: Vec<f64> = a
        .xyz
        .iter()
        .filter_map(|p| {
            let d2 = b
                .xyz
                .iter()
                .map(|q| (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2))
                .fold(f32::INFINITY, f32::min);
            let d = d2.sqrt();
            (d <= 2.0).then_some(d as f64)
        })
        .collect();
    assert!(brute.len() > 500 && brute.len() < 3000, "{}", brute.len());
    assert_eq!(c2c(&a, &b), stats(&mut brute));
}
