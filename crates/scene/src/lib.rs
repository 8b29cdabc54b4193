//! Ray queries against a scene of triangles, each triangle knowing its element.
//!
//! [`Scene::build`] turns an [`geom::Model`] into a binned-SAH BVH (built in parallel with
//! rayon) over triangle references. Long thin triangles are pre-split into several references
//! with tight clipped bounds ("early split clipping"): the geometry itself is never changed, so
//! the watertight ray/triangle test stays watertight. [`BruteForce`] is the test oracle.
//!
//! Geometry is stored in `f32` relative to [`Scene::origin`] (world `f64` coordinates can be
//! georeferenced and large).
//!
//! ```
//! use geom::{DVec3, Mesh};
//! use scene::{RayCaster, Scene};
//! let mut mesh = Mesh::default();
//! mesh.push_box(DVec3::splat(-1.0), DVec3::splat(1.0));
//! let mut model = geom::Model::default();
//! model.elements.push(geom::Element { mesh, ..Default::default() });
//! let s = Scene::build(&model);
//! let hit = s.cast(s.to_local(DVec3::ZERO), geom::Vec3::X, f32::INFINITY).unwrap();
//! assert!((hit.t - 1.0).abs() < 1e-6);
//! assert_eq!(hit.element, 0);
//! ```
#![deny(missing_docs)]

mod bvh;
#[cfg(feature = "embree")]
pub mod embree;
pub mod raster;
pub mod synthetic;
pub use bvh::{closest_on_triangle, BuildStats};
pub use raster::{RasterStats, ScanRaster};

use geom::{intersect_triangle_watertight, Aabb, DVec3, PreparedRay, Vec3};

/// The nearest hit of a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter (the distance when the direction is a unit vector).
    pub t: f32,
    /// Triangle index (global, in model element order).
    pub prim: u32,
    /// Element index in the model.
    pub element: u32,
    /// Barycentric u.
    pub u: f32,
    /// Barycentric v.
    pub v: f32,
}

/// The nearest surface point of a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NearestHit {
    /// Unsigned distance (m).
    pub distance: f64,
    /// Signed distance: negative behind the triangle (against its winding normal).
    pub signed: f64,
    /// Element index.
    pub element: u32,
    /// Triangle index.
    pub prim: u32,
    /// Closest point (world).
    pub point: DVec3,
}

/// A ray query interface, after pbrt's `Primitive::Intersect/IntersectP`.
pub trait RayCaster: Sync {
    /// Nearest hit with `0 < t < t_max`; ties go to the lower triangle index.
    fn cast(&self, origin: Vec3, dir: Vec3, t_max: f32) -> Option<Hit>;
    /// True when anything is hit with `0 < t < t_max`.
    fn occluded(&self, origin: Vec3, dir: Vec3, t_max: f32) -> bool {
        self.cast(origin, dir, t_max).is_some()
    }
}

/// Triangles of a model in local `f32` coordinates, with their element ids.
#[derive(Clone, Debug)]
pub struct Triangles {
    /// Local origin in world coordinates.
    pub origin: DVec3,
    /// Vertices of each triangle, local coordinates.
    pub tris: Vec<[Vec3; 3]>,
    /// Element of each triangle.
    pub element: Vec<u32>,
    /// Corner normals of the triangles of curved elements (triangle index, normals), sorted by
    /// triangle index; see [`geom::curved`].
    pub curved: Vec<(u32, [Vec3; 3])>,
    /// The elements' exact curved surfaces and which triangles lie on them.
    pub surfaces: Surfaces,
}

/// Exact curved surfaces of a scene ([`geom::analytic`]): the patches of every element and
/// the patch each triangle lies on.
#[derive(Clone, Debug, Default)]
pub struct Surfaces {
    patches: Vec<geom::analytic::Patch>,
    /// Patch of each global triangle ([`geom::analytic::NO_PATCH`]: none); empty when no
    /// element has surfaces.
    of_triangle: Vec<u32>,
    /// First and end patch of each element.
    element_range: Vec<[u32; 2]>,
}

/// Marks the facets of elements with exact surfaces that lie on none of them (flat faces).
const FLAT_FACE: u32 = u32::MAX - 1;

/// What a facet is to the exact surfaces ([`Surfaces::facet`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Facet {
    /// On patch `i` (global index).
    Exact(u32),
    /// A flat face of an element with exact surfaces.
    Flat,
    /// Of an element whose exact surfaces are unknown.
    Unknown,
}

/// A ray's hit on an exact surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceHit {
    /// Ray parameter (world).
    pub t: f64,
    /// Unit normal.
    pub normal: DVec3,
    /// Index of the patch hit (global).
    pub patch: u32,
}

impl Surfaces {
    /// Tags every triangle of `model` with the element's patch it lies on.
    pub fn from_model(model: &geom::Model) -> Surfaces {
        use rayon::prelude::*;
        if model.elements.iter().all(|e| e.surfaces.is_empty()) {
            return Surfaces::default();
        }
        let tags: Vec<Vec<u32>> = model
            .elements
            .par_iter()
            .map(|e| {
                if e.surfaces.is_empty() {
                    return vec![geom::analytic::NO_PATCH; e.mesh.triangle_count()];
                }
                geom::analytic::tag_triangles(&e.mesh, &e.surfaces, surface_tolerance(e))
            })
            .collect();
        let mut out = Surfaces::default();
        for (e, tags) in model.elements.iter().zip(tags) {
            let base = out.patches.len() as u32;
            out.element_range
                .push([base, base + e.surfaces.len() as u32]);
            out.patches.extend_from_slice(&e.surfaces);
            // Untagged facets of an element with exact surfaces are its flat faces.
            let untagged = if e.surfaces.is_empty() {
                geom::analytic::NO_PATCH
            } else {
                FLAT_FACE
            };
            out.of_triangle.extend(tags.into_iter().map(|t| {
                if t == geom::analytic::NO_PATCH {
                    untagged
                } else {
                    base + t
                }
            }));
        }
        out
    }

    /// True when no triangle lies on an exact surface.
    pub fn is_empty(&self) -> bool {
        self.of_triangle.is_empty()
    }

    /// Number of triangles that lie on exact surfaces.
    pub fn triangle_count(&self) -> usize {
        self.of_triangle
            .iter()
            .filter(|&&t| t != geom::analytic::NO_PATCH && t != FLAT_FACE)
            .count()
    }

    /// What triangle `prim` is: on a patch, a flat face of an element with exact surfaces,
    /// or a facet whose exact surface is unknown.
    pub fn facet(&self, prim: u32) -> Facet {
        match self.of_triangle.get(prim as usize) {
            None | Some(&geom::analytic::NO_PATCH) => Facet::Unknown,
            Some(&FLAT_FACE) => Facet::Flat,
            Some(&p) => Facet::Exact(p),
        }
    }

    /// Patch `i`.
    pub fn patch(&self, i: u32) -> &geom::analytic::Patch {
        &self.patches[i as usize]
    }

    /// The exact hit of the ray `o + t·d` (world) whose flat hit at `t_flat` is on a
    /// triangle of `element` lying on patch `own`: on that patch, or, when that root lies outside
    /// the patch (a ray by a rim), on the element's other patch nearest to `t_flat`. `window`
    /// bounds the search around `t_flat`.
    pub fn hit(
        &self,
        own: u32,
        element: u32,
        o: DVec3,
        d: DVec3,
        t_flat: f64,
        window: f64,
    ) -> Option<SurfaceHit> {
        let at = |i: u32| {
            self.patches[i as usize]
                .intersect(o, d, t_flat, window)
                .map(|h| SurfaceHit {
                    t: h.t,
                    normal: h.normal,
                    patch: i,
                })
        };
        if let Some(h) = at(own) {
            return Some(h);
        }
        let [a, b] = self.element_range[element as usize];
        (a..b)
            .filter(|&i| i != own)
            .filter_map(at)
            .min_by(|x, y| (x.t - t_flat).abs().total_cmp(&(y.t - t_flat).abs()))
    }

    fn memory_bytes(&self) -> usize {
        self.patches.len() * std::mem::size_of::<geom::analytic::Patch>()
            + self.of_triangle.len() * 4
            + self.element_range.len() * 8
    }
}

/// How far a triangle corner may lie off its exact surface and still count as on it: the
/// importers' coordinate precision (single-precision kernels) at the element's size.
fn surface_tolerance(e: &geom::Element) -> f64 {
    let size = e.mesh.bounds().extent().max_element();
    2e-5 + 1e-6 * size.max(0.0)
}

impl Triangles {
    /// Collects the triangles of every element; the local origin is the rounded centre of the model.
    pub fn from_model(model: &geom::Model) -> Self {
        let b = model.bounds();
        let origin = if b.is_empty() {
            DVec3::ZERO
        } else {
            b.center().round()
        };
        let n = model.triangle_count();
        let mut tris = Vec::with_capacity(n);
        let mut element = Vec::with_capacity(n);
        let mut curved = Vec::new();
        // Corner normals of curved elements, in parallel (the per-element welding dominates).
        use rayon::prelude::*;
        let all_normals: Vec<Vec<[DVec3; 3]>> = model
            .elements
            .par_iter()
            .map(|e| {
                if e.curved {
                    geom::curved::corner_normals(&e.mesh, CREASE_DEG)
                } else {
                    vec![]
                }
            })
            .collect();
        for ((ei, e), normals) in model.elements.iter().enumerate().zip(all_normals) {
            for i in 0..e.mesh.triangle_count() {
                let t = e.mesh.triangle(i);
                if let Some(cn) = normals.get(i) {
                    if geom::curved::is_curved(&t, cn) {
                        curved.push((tris.len() as u32, cn.map(|v| v.as_vec3())));
                    }
                }
                tris.push(t.map(|p| (p - origin).as_vec3()));
                element.push(ei as u32);
            }
        }
        Triangles {
            origin,
            tris,
            element,
            curved,
            surfaces: Surfaces::from_model(model),
        }
    }
}

/// Crease angle (degrees) below which neighbouring facets of a curved element are smoothed.
pub const CREASE_DEG: f64 = 45.0;

/// A scene ready for ray casting.
pub struct Scene {
    origin: DVec3,
    bounds: Aabb,
    nodes: Vec<bvh::Node>,
    /// Triangle copies in leaf order (one per reference).
    leaf_tris: Vec<[Vec3; 3]>,
    /// Global triangle index of each reference.
    leaf_prim: Vec<u32>,
    /// Element of each global triangle.
    prim_element: Vec<u32>,
    /// First reference of each global triangle.
    prim_ref: Vec<u32>,
    /// Index into `curved_normals` per global triangle (`u32::MAX`: flat); empty when no
    /// triangle is curved.
    curved_index: Vec<u32>,
    curved_normals: Vec<[Vec3; 3]>,
    surfaces: Surfaces,
    stats: BuildStats,
}

impl Scene {
    /// Builds the scene of a model.
    pub fn build(model: &geom::Model) -> Scene {
        Scene::from_triangles(Triangles::from_model(model))
    }

    /// Builds the scene from triangles.
    pub fn from_triangles(t: Triangles) -> Scene {
        let mut bounds = Aabb::empty();
        for tri in &t.tris {
            for p in tri {
                bounds.grow(t.origin + p.as_dvec3());
            }
        }
        let (nodes, order, stats) = bvh::build(&t.tris);
        let leaf_tris = order.iter().map(|&i| t.tris[i as usize]).collect();
        let mut prim_ref = vec![u32::MAX; t.tris.len()];
        for (r, &p) in order.iter().enumerate().rev() {
            prim_ref[p as usize] = r as u32;
        }
        let mut curved_index = vec![];
        let mut curved_normals = Vec::with_capacity(t.curved.len());
        if !t.curved.is_empty() {
            curved_index = vec![u32::MAX; t.tris.len()];
            for (i, n) in &t.curved {
                curved_index[*i as usize] = curved_normals.len() as u32;
                curved_normals.push(*n);
            }
        }
        Scene {
            curved_index,
            curved_normals,
            surfaces: t.surfaces,
            origin: t.origin,
            bounds,
            nodes,
            leaf_tris,
            leaf_prim: order,
            prim_element: t.element,
            prim_ref,
            stats,
        }
    }

    /// Local origin (world coordinates of local zero).
    pub fn origin(&self) -> DVec3 {
        self.origin
    }
    /// World bounding box.
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }
    /// World → local coordinates.
    pub fn to_local(&self, p: DVec3) -> Vec3 {
        (p - self.origin).as_vec3()
    }
    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.prim_element.len()
    }
    /// Build statistics (references, nodes, time, memory).
    pub fn stats(&self) -> &BuildStats {
        &self.stats
    }
    /// Bytes of memory held by the scene.
    pub fn memory_bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<bvh::Node>()
            + self.leaf_tris.len() * std::mem::size_of::<[Vec3; 3]>()
            + self.leaf_prim.len() * 4
            + self.prim_element.len() * 4
            + self.prim_ref.len() * 4
            + self.curved_index.len() * 4
            + self.curved_normals.len() * std::mem::size_of::<[Vec3; 3]>()
            + self.surfaces.memory_bytes()
    }

    /// The exact curved surfaces.
    pub fn surfaces(&self) -> &Surfaces {
        &self.surfaces
    }

    /// Corner normals of triangle `prim` when it belongs to a curved surface.
    pub fn corner_normals(&self, prim: u32) -> Option<&[Vec3; 3]> {
        let i = *self.curved_index.get(prim as usize)?;
        self.curved_normals.get(i as usize)
    }

    /// Number of triangles on curved surfaces.
    pub fn curved_triangle_count(&self) -> usize {
        self.curved_normals.len()
    }

    /// Nearest hit plus the index of the reference that produced it (for [`Scene::reference_triangle`]).
    pub fn cast_ref(&self, origin: Vec3, dir: Vec3, t_max: f32) -> Option<(Hit, u32)> {
        self.cast_ref_hint(origin, dir, t_max, None)
    }

    /// As [`Scene::cast_ref`], testing reference `hint` (e.g. the previous ray's) first. The
    /// result is identical to a cast without hint; coherent rays get faster.
    pub fn cast_ref_hint(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_max: f32,
        hint: Option<u32>,
    ) -> Option<(Hit, u32)> {
        let r = PreparedRay::new(origin, dir);
        let (best_t, best_ref, u, v) = bvh::traverse(
            &self.nodes,
            &self.leaf_tris,
            &self.leaf_prim,
            &r,
            t_max,
            hint,
        )?;
        let prim = self.leaf_prim[best_ref as usize];
        Some((
            Hit {
                t: best_t,
                prim,
                element: self.prim_element[prim as usize],
                u,
                v,
            },
            best_ref,
        ))
    }

    /// Nearest surface point to world point `p` within `max_d` (m): (distance, element,
    /// signed distance — positive on the side the triangle's winding faces, closest point in world).
    pub fn nearest(&self, p: DVec3, max_d: f64) -> Option<NearestHit> {
        let local = p - self.origin;
        let (d, r, q) = bvh::nearest(&self.nodes, &self.leaf_tris, local, max_d)?;
        let t = self.leaf_tris[r as usize];
        let n = (t[1] - t[0]).as_dvec3().cross((t[2] - t[0]).as_dvec3());
        let side = (local - q).dot(n);
        let prim = self.leaf_prim[r as usize];
        Some(NearestHit {
            distance: d,
            signed: if side < 0.0 { -d } else { d },
            element: self.prim_element[prim as usize],
            prim,
            point: q + self.origin,
        })
    }

    /// The (unsigned, signed) distance of each of `n` points (`point(i)`, world) to the model,
    /// searched up to `max_d` ([`Scene::nearest_exact`]; NaN beyond): the one distance search
    /// of the evaluation and the viewer. Parallel; the result is in point order.
    pub fn distances_exact(
        &self,
        n: usize,
        point: impl Fn(usize) -> DVec3 + Sync,
        max_d: f64,
    ) -> Vec<(f64, f64)> {
        use rayon::prelude::*;
        (0..n)
            .into_par_iter()
            .map(|i| {
                self.nearest_exact(point(i), max_d)
                    .map(|h| (h.distance, h.signed))
                    .unwrap_or((f64::NAN, f64::NAN))
            })
            .collect()
    }

    /// As [`Scene::nearest`], measured to the exact surface where the nearest facet lies on
    /// one (a cylinder, torus or surface of revolution of its element): the distance to the
    /// nearest of that element's patches, signed by the facet's side. Elsewhere the facet's.
    pub fn nearest_exact(&self, p: DVec3, max_d: f64) -> Option<NearestHit> {
        let mut h = self.nearest(p, max_d)?;
        if let Facet::Exact(_) = self.surfaces.facet(h.prim) {
            let [a, b] = self.surfaces.element_range[h.element as usize];
            let d = geom::analytic::distance_to_patches(
                &self.surfaces.patches[a as usize..b as usize],
                p,
            );
            if d.is_finite() {
                h.distance = d;
                h.signed = d.copysign(h.signed);
            }
        }
        Some(h)
    }

    /// A reference of global triangle `prim` (for [`Scene::reference_triangle`]).
    pub fn prim_ref(&self, prim: u32) -> u32 {
        self.prim_ref[prim as usize]
    }

    /// The element of global triangle `prim`.
    pub fn prim_element(&self, prim: u32) -> u32 {
        self.prim_element[prim as usize]
    }

    /// The vertices (local) of global triangle `prim`.
    pub fn prim_triangle(&self, prim: u32) -> [Vec3; 3] {
        self.leaf_tris[self.prim_ref[prim as usize] as usize]
    }

    /// The vertices (local) of reference `r`.
    pub fn reference_triangle(&self, r: u32) -> [Vec3; 3] {
        self.leaf_tris[r as usize]
    }
}

impl RayCaster for Scene {
    fn cast(&self, origin: Vec3, dir: Vec3, t_max: f32) -> Option<Hit> {
        self.cast_ref(origin, dir, t_max).map(|h| h.0)
    }
}

/// Tests every triangle: the reference implementation the BVH is checked against.
pub struct BruteForce {
    /// The triangles.
    pub tris: Triangles,
}

impl RayCaster for BruteForce {
    fn cast(&self, origin: Vec3, dir: Vec3, t_max: f32) -> Option<Hit> {
        let r = PreparedRay::new(origin, dir);
        let mut best: Option<Hit> = None;
        for (i, t) in self.tris.tris.iter().enumerate() {
            let lim = best.map_or(t_max, |b| b.t);
            if let Some(h) = intersect_triangle_watertight(&r, t[0], t[1], t[2], 0.0, lim) {
                best = Some(Hit {
                    t: h.t,
                    prim: i as u32,
                    element: self.tris.element[i],
                    u: h.u,
                    v: h.v,
                });
            }
        }
        best
    }
}

#[cfg(test)]
mod tests;
