//! Synthetic scenes for benchmarks and scaling curves (`bim2scan bench`): sliver-heavy plant
//! halls of a chosen size, deterministic by seed.

use geom::{DVec3, Element, Mesh, Model, Rng};

/// A synthetic plant hall of about `target_tris` triangles: floor, walls, roof, racks of long
/// pipes (16–32 sides), diagonal and vertical runs, boxes.
pub fn plant_hall(target_tris: usize, seed: u64) -> Model {
    let mut rng = Rng::new(seed);
    let mut els = Vec::new();
    let (lx, ly, lz) = (60.0, 40.0, 15.0);
    let mut room = Mesh::default();
    room.push_box(DVec3::new(0.0, 0.0, 0.0), DVec3::new(lx, ly, lz));
    els.push(Element {
        name: "hall".into(),
        label_source: "structure".into(),
        mesh: room,
        ..Default::default()
    });
    let mut tris = 12;
    let mut i = 0;
    while tris < target_tris {
        let mut m = Mesh::default();
        let kind = i % 10;
        if kind < 8 {
            // Pipe along x or y on one of 5 racks with 5 tiers, or a diagonal/vertical run.
            let r = 0.02 + 0.28 * rng.uniform().powi(2);
            let seg = 16 + (rng.uniform() * 17.0) as u32;
            let rack = (rng.uniform() * 5.0) as usize;
            let tier = (rng.uniform() * 5.0) as usize;
            let z = 3.0 + tier as f64 * 1.8 + r;
            let (a, b) = if kind < 6 {
                let y = 4.0 + rack as f64 * 8.0 + rng.uniform() * 3.0;
                let x0 = rng.uniform() * 40.0;
                (
                    DVec3::new(x0, y, z),
                    DVec3::new(x0 + 5.0 + rng.uniform() * 15.0, y, z),
                )
            } else if kind == 6 {
                let x = rng.uniform() * lx;
                let y = rng.uniform() * ly;
                (
                    DVec3::new(x, y, 0.5),
                    DVec3::new(x, y, 0.5 + 2.0 + rng.uniform() * 10.0),
                )
            } else {
                let p = DVec3::new(
                    rng.uniform() * lx,
                    rng.uniform() * ly,
                    1.0 + rng.uniform() * 12.0,
                );
                let d = DVec3::new(
                    rng.uniform() - 0.5,
                    rng.uniform() - 0.5,
                    0.3 * (rng.uniform() - 0.5),
                )
                .normalize()
                    * (2.0 + rng.uniform() * 6.0);
                (p, p + d)
            };
            m.push_cylinder(a, b, r, seg);
            els.push(Element {
                name: format!("pipe {i}"),
                label_source: "pipe".into(),
                mesh: m,
                ..Default::default()
            });
        } else {
            let c = DVec3::new(rng.uniform() * lx, rng.uniform() * ly, rng.uniform() * 12.0);
            let s = DVec3::new(
                0.2 + rng.uniform() * 2.0,
                0.2 + rng.uniform() * 2.0,
                0.2 + rng.uniform() * 2.0,
            );
            m.push_box(c, c + s);
            els.push(Element {
                name: format!("box {i}"),
                label_source: "equipment".into(),
                mesh: m,
                ..Default::default()
            });
        }
        tris += els.last().map(|e| e.mesh.triangle_count()).unwrap_or(0);
        i += 1;
    }
    Model {
        elements: els,
        ..Default::default()
    }
}
