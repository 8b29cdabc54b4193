//! The scene's triangles in an Embree 3 scene (cargo feature `embree`, Debian
//! `libembree-dev`): a reference for benchmarks on identical rays. Never needed to scan.

use crate::Scene;
use embree3::{BufferUsage, Device, Format, GeometryKind, IntersectContext, Ray, RayHit};
use geom::Vec3;

/// An Embree scene holding the triangles of a [`Scene`], triangle ids preserved.
pub struct EmbreeScene {
    scene: embree3::Scene<'static>,
    _device: Device,
}

impl EmbreeScene {
    /// Builds the Embree BVH of every triangle of `s` (local coordinates).
    pub fn new(s: &Scene) -> Result<EmbreeScene, String> {
        let err = |e: embree3::Error| format!("embree: {e:?}");
        let device = Device::new().map_err(err)?;
        let n = s.triangle_count();
        let mut g = device
            .create_geometry(GeometryKind::TRIANGLE)
            .map_err(err)?;
        {
            let mut v = g
                .set_new_buffer::<[f32; 3]>(
                    BufferUsage::VERTEX,
                    0,
                    Format::FLOAT3,
                    12,
                    3 * n.max(1),
                )
                .map_err(err)?;
            for p in 0..n {
                let t = s.prim_triangle(p as u32);
                for k in 0..3 {
                    v[3 * p + k] = t[k].to_array();
                }
            }
        }
        {
            let mut ix = g
                .set_new_buffer::<[u32; 3]>(BufferUsage::INDEX, 0, Format::UINT3, 12, n.max(1))
                .map_err(err)?;
            for p in 0..n {
                let b = 3 * p as u32;
                ix[p] = [b, b + 1, b + 2];
            }
        }
        let geometry = g.commit();
        let mut scene = device.create_scene().map_err(err)?;
        scene.attach_geometry(&geometry);
        scene.commit();
        Ok(EmbreeScene {
            scene,
            _device: device,
        })
    }

    /// Nearest hit `(t, triangle)` with `0 < t < t_max`.
    #[inline]
    pub fn cast(&self, o: Vec3, d: Vec3, t_max: f32) -> Option<(f32, u32)> {
        let mut ctx = IntersectContext::coherent();
        let mut rh = RayHit::from(Ray::segment(o.to_array(), d.to_array(), 0.0, t_max));
        self.scene.intersect(&mut ctx, &mut rh);
        (rh.hit.geomID != embree3::INVALID_ID).then_some((rh.ray.tfar, rh.hit.primID))
    }
}
