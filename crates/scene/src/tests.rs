use super::*;
use geom::{Mesh, Rng};

fn model_of(meshes: Vec<Mesh>) -> geom::Model {
    geom::Model::from_meshes(meshes, "mesh")
}

/// Random triangles, many of them long slivers in random directions, plus pipes.
fn random_scene(seed: u64, n: usize) -> geom::Model {
    let mut rng = Rng::new(seed);
    let mut u = || rng.uniform();
    let mut meshes = Vec::new();
    for e in 0..n {
        let mut m = Mesh::default();
        let c = DVec3::new(u() * 20.0 - 10.0, u() * 20.0 - 10.0, u() * 6.0 - 3.0);
        if e % 5 == 0 {
            let d = DVec3::new(u() - 0.5, u() - 0.5, u() - 0.5).normalize() * (2.0 + 8.0 * u());
            m.push_cylinder(c, c + d, 0.05 + 0.2 * u(), 12 + (u() * 12.0) as u32);
        } else {
            let a = c;
            let b = c + DVec3::new(u() - 0.5, u() - 0.5, u() - 0.5) * 12.0;
            let w =
                DVec3::new(u() - 0.5, u() - 0.5, u() - 0.5) * if e % 2 == 0 { 0.05 } else { 3.0 };
            m.positions = vec![a, b, a + w];
            m.indices = vec![[0, 1, 2]];
        }
        meshes.push(m);
    }
    model_of(meshes)
}

#[test]
fn bvh_equals_brute_force_on_random_scenes() {
    for seed in 0..4 {
        let model = random_scene(seed, 400);
        let tris = Triangles::from_model(&model);
        let bf = BruteForce { tris: tris.clone() };
        let s = Scene::from_triangles(tris);
        assert!(s.stats().references >= s.triangle_count());
        let mut rng = Rng::new(1000 + seed);
        for i in 0..20_000 {
            let o = if i % 2 == 0 {
                Vec3::ZERO
            } else {
                Vec3::new(
                    rng.uniform() as f32 * 30.0 - 15.0,
                    rng.uniform() as f32 * 30.0 - 15.0,
                    rng.uniform() as f32 * 10.0 - 5.0,
                )
            };
            let d = Vec3::new(
                rng.normal() as f32,
                rng.normal() as f32,
                rng.normal() as f32,
            )
            .normalize();
            let a = bf.cast(o, d, f32::INFINITY);
            let b = s.cast(o, d, f32::INFINITY);
            match (a, b) {
                (None, None) => {}
                (Some(a), Some(b)) => {
                    assert_eq!(a.prim, b.prim, "seed {seed} ray {i}");
                    assert_eq!(a.t.to_bits(), b.t.to_bits(), "seed {seed} ray {i}");
                }
                _ => panic!("seed {seed} ray {i}: brute force {a:?} vs bvh {b:?}"),
            }
        }
    }
}

#[test]
fn closed_box_room_never_leaks() {
    let mut m = Mesh::default();
    m.push_box(DVec3::new(-5.0, -4.0, -1.5), DVec3::new(6.0, 3.0, 2.5));
    let s = Scene::build(&model_of(vec![m]));
    let mut rng = Rng::new(3);
    for _ in 0..200_000 {
        let d = Vec3::new(
            rng.normal() as f32,
            rng.normal() as f32,
            rng.normal() as f32,
        )
        .normalize();
        let o = s.to_local(DVec3::ZERO);
        assert!(
            s.cast(o, d, f32::INFINITY).is_some(),
            "ray {d:?} escaped the closed room"
        );
    }
}

#[test]
fn occluder_blocks_wall() {
    let mut wall = Mesh::default();
    wall.push_box(DVec3::new(10.0, -5.0, -5.0), DVec3::new(10.1, 5.0, 5.0));
    let mut occ = Mesh::default();
    occ.push_sphere(DVec3::new(5.0, 0.0, 0.0), 1.0, 32, 16);
    let s = Scene::build(&model_of(vec![wall, occ]));
    let o = s.to_local(DVec3::ZERO);
    let h = s.cast(o, Vec3::X, f32::INFINITY).unwrap();
    assert_eq!(h.element, 1);
    assert!((h.t - 4.0).abs() < 0.01);
    let h = s
        .cast(o, Vec3::new(1.0, 0.3, 0.0).normalize(), f32::INFINITY)
        .unwrap();
    assert_eq!(h.element, 0);
    assert!(!s.occluded(o, Vec3::X, 3.9));
    assert!(s.occluded(o, Vec3::X, 4.1));
}

#[test]
fn empty_scene_has_no_hits() {
    let s = Scene::build(&geom::Model::default());
    assert!(s.cast(Vec3::ZERO, Vec3::X, f32::INFINITY).is_none());
}

/// Many long parallel pipes (a pipe rack) inside a closed hall: every ray from inside hits,
/// and the BVH agrees with brute force.
#[test]
fn pipe_rack_hall_matches_brute_force() {
    let mut rng = Rng::new(77);
    let mut meshes = Vec::new();
    let mut hall = Mesh::default();
    hall.push_box(DVec3::ZERO, DVec3::new(60.0, 40.0, 15.0));
    meshes.push(hall);
    for i in 0..3000 {
        let mut m = Mesh::default();
        let r = 0.02 + 0.2 * rng.uniform();
        let z = 3.0 + (i % 5) as f64 * 1.8 + r;
        let y = 4.0 + (i % 7) as f64 * 5.0 + rng.uniform() * 3.0;
        let x0 = rng.uniform() * 40.0;
        if i % 4 == 3 {
            let p = DVec3::new(
                rng.uniform() * 60.0,
                rng.uniform() * 40.0,
                1.0 + rng.uniform() * 12.0,
            );
            let d = DVec3::new(
                rng.uniform() - 0.5,
                rng.uniform() - 0.5,
                0.3 * (rng.uniform() - 0.5),
            )
            .normalize()
                * 6.0;
            m.push_cylinder(p, p + d, r, 16 + (i % 17) as u32);
        } else {
            m.push_cylinder(
                DVec3::new(x0, y, z),
                DVec3::new(x0 + 5.0 + rng.uniform() * 15.0, y, z),
                r,
                16 + (i % 17) as u32,
            );
        }
        meshes.push(m);
    }
    let model = model_of(meshes);
    let tris = Triangles::from_model(&model);
    let bf = BruteForce { tris: tris.clone() };
    let s = Scene::from_triangles(tris);
    let o = s.to_local(DVec3::new(30.37, 20.21, 1.5));
    for i in 0..3000 {
        let d = Vec3::new(
            rng.normal() as f32,
            rng.normal() as f32,
            rng.normal() as f32,
        )
        .normalize();
        let a = bf.cast(o, d, f32::INFINITY);
        let b = s.cast(o, d, f32::INFINITY);
        assert!(a.is_some(), "ray {i} escaped the hall");
        assert_eq!(
            a.map(|h| (h.prim, h.t.to_bits())),
            b.map(|h| (h.prim, h.t.to_bits())),
            "ray {i} dir {d:?}"
        );
    }
}

#[test]
fn nearest_matches_brute_force() {
    let model = random_scene(11, 300);
    let tris = Triangles::from_model(&model);
    let s = Scene::from_triangles(tris.clone());
    let mut rng = Rng::new(5);
    for _ in 0..3000 {
        let p = DVec3::new(
            rng.uniform() * 30.0 - 15.0,
            rng.uniform() * 30.0 - 15.0,
            rng.uniform() * 10.0 - 5.0,
        );
        let local = p - tris.origin;
        let bf = tris
            .tris
            .iter()
            .map(|t| {
                (closest_on_triangle(local, t[0].as_dvec3(), t[1].as_dvec3(), t[2].as_dvec3())
                    - local)
                    .length()
            })
            .fold(f64::INFINITY, f64::min);
        let h = s.nearest(p, 100.0).unwrap();
        assert!((h.distance - bf).abs() < 1e-9, "{} vs {}", h.distance, bf);
    }
    // A point 0.25 m in front of a unit box face.
    let mut b = Mesh::default();
    b.push_box(DVec3::ZERO, DVec3::ONE);
    let s = Scene::build(&model_of(vec![b]));
    let h = s.nearest(DVec3::new(0.5, 0.5, 1.25), 10.0).unwrap();
    assert!((h.signed - 0.25).abs() < 1e-9);
    let h = s.nearest(DVec3::new(0.5, 0.5, 0.9), 10.0).unwrap();
    assert!((h.signed + 0.1).abs() < 1e-6, "{}", h.signed);
    assert!(s.nearest(DVec3::new(5.0, 5.0, 5.0), 1.0).is_none());
}

/// Every cell of a scan grid: the rasteriser's hit against the BVH's and brute force's.
fn raster_matches(model: &geom::Model, origin: DVec3, heads: &[f64], mirrors: &[f64], brute: bool) {
    let tris = Triangles::from_model(model);
    let bf = BruteForce { tris: tris.clone() };
    let s = Scene::from_triangles(tris);
    let o = s.to_local(origin);
    let t_max = 60.0f32;
    let r = ScanRaster::new(&s, o, heads, mirrors, t_max, 7);
    let mut cells = Vec::new();
    let (mut hits, mut n) = (0usize, 0usize);
    let l1 = heads.len() as u32;
    let mut l0 = 0;
    while l0 < l1 {
        let le = (l0 + 5).min(l1);
        r.cast_lines(l0, le, &mut cells);
        for l in l0..le {
            for (k, &m) in mirrors.iter().enumerate() {
                let d = geom::direction_from_angles(heads[l as usize], m).as_vec3();
                let key = cells[(l - l0) as usize * mirrors.len() + k];
                let got = r.hit(key, l, k as u32).map(|h| h.0);
                let want = s.cast_ref(o, d, t_max).map(|h| h.0);
                assert_eq!(got, want, "line {l} sample {k}");
                if brute {
                    assert_eq!(
                        got,
                        bf.cast(o, d, t_max),
                        "brute force, line {l} sample {k}"
                    );
                }
                if let Some(h) = got {
                    assert_eq!(h.prim, key as u32);
                    hits += 1;
                }
                n += 1;
            }
        }
        l0 = le;
    }
    assert!(hits > n / 10, "{hits} hits of {n} rays");
}

fn grid(
    lines: usize,
    samples: usize,
    head0: f64,
    head_turn: f64,
    m0: f64,
    m1: f64,
) -> (Vec<f64>, Vec<f64>) {
    let hs = head_turn / lines as f64;
    let ms = (m1 - m0) / (samples as f64 - 1.0);
    (
        (0..lines).map(|l| head0 + l as f64 * hs).collect(),
        (0..samples).map(|s| m0 + s as f64 * ms).collect(),
    )
}

#[test]
fn raster_equals_plain_ray_cast_on_random_scenes() {
    use std::f64::consts::PI;
    for seed in 0..3 {
        let model = random_scene(seed, 300);
        // Panoramic grid (mirror over the top), scanner among the triangles.
        let (h, m) = grid(180, 200, 0.3, PI, -PI / 3.0, PI + PI / 3.0);
        raster_matches(
            &model,
            DVec3::new(0.3, -0.2, 0.1 * seed as f64),
            &h,
            &m,
            true,
        );
        // One-sided mirror, full head turn with a heading beyond 2π.
        let (h, m) = grid(240, 120, 7.0, 2.0 * PI, -1.0, 1.4);
        raster_matches(&model, DVec3::new(-4.0, 3.0, 1.0), &h, &m, false);
    }
}

#[test]
fn raster_equals_plain_ray_cast_in_a_pipe_hall() {
    use std::f64::consts::PI;
    // Dense grid: slivers of long pipes cover many cells, floor and ceiling cross the poles.
    let mut meshes = Vec::new();
    let mut floor = Mesh::default();
    floor.push_box(DVec3::new(-15.0, -15.0, -2.0), DVec3::new(15.0, 15.0, 6.0));
    meshes.push(floor);
    let mut rng = Rng::new(9);
    for i in 0..60 {
        let mut m = Mesh::default();
        let y = -12.0 + i as f64 * 0.4;
        let z = 1.0 + rng.uniform() * 4.0;
        m.push_cylinder(
            DVec3::new(-14.0, y, z),
            DVec3::new(14.0, y + rng.uniform() - 0.5, z),
            0.02 + 0.15 * rng.uniform(),
            16,
        );
        meshes.push(m);
    }
    let model = model_of(meshes);
    let (h, m) = grid(500, 700, 0.0, PI, -PI / 3.0, PI + PI / 3.0);
    raster_matches(&model, DVec3::new(0.37, 0.21, -0.5), &h, &m, false);
}

/// Embree (feature `embree`) sees the same triangles: on a random scene its nearest hits agree
/// with ours in triangle or distance.
#[cfg(feature = "embree")]
#[test]
fn embree_agrees_with_the_bvh() {
    let model = random_scene(11, 300);
    let s = Scene::build(&model);
    let e = crate::embree::EmbreeScene::new(&s).unwrap();
    let mut rng = Rng::new(5);
    let (mut n, mut agree) = (0, 0);
    for _ in 0..20_000 {
        let d = Vec3::new(
            rng.normal() as f32,
            rng.normal() as f32,
            rng.normal() as f32,
        );
        let a = s.cast(Vec3::ZERO, d, 100.0).map(|h| (h.t, h.prim));
        let b = e.cast(Vec3::ZERO, d, 100.0);
        n += 1;
        agree += match (a, b) {
            (None, None) => 1,
            (Some(a), Some(b)) => (a.1 == b.1 || (a.0 - b.0).abs() < 1e-4) as i32,
            _ => 0,
        };
    }
    assert!(agree as f64 >= 0.999 * n as f64, "{agree} of {n}");
}
