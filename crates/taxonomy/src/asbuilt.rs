//! As-built deviation: the model as it was built, not as planned (design/domain-notes.md §3.9).
//!
//! Seeded and per class: small translations and rotations of elements (larger for small-bore
//! pipes, valves and fittings), removal of a share of secondary elements (supports, bracing,
//! instruments), and clutter objects (people, boxes, scaffold tubes) added on the lowest floor
//! and labelled with the taxonomy's `clutter` class (or `other`). Labels follow the perturbed
//! model; the as-planned model stays available for evaluation.

use crate::Labelling;
use geom::{DVec3, Mesh, Rng};

/// What the deviation did.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AsBuiltReport {
    /// Elements moved/rotated.
    pub moved: usize,
    /// Elements removed (left out of the scene).
    pub removed: usize,
    /// Clutter objects added.
    pub clutter: usize,
    /// RMS translation of moved elements (m).
    pub rms_translation_m: f64,
    /// Slabs shifted and tilted.
    pub slabs_tilted: usize,
    /// Pipes given sag between supports.
    pub pipes_sagged: usize,
    /// Largest sag applied (m).
    pub max_sag_m: f64,
}

/// Deviation magnitudes (the `[as_built]` section of a survey file; omitted keys keep their
/// defaults).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AsBuiltParams {
    /// σ of the translation of small-bore pipes, valves, fittings, instruments (m).
    pub small_items_sigma_m: f64,
    /// σ of the translation of other elements (m).
    pub other_sigma_m: f64,
    /// σ of the rotation of small items (degrees).
    pub small_items_rotation_deg: f64,
    /// Share of secondary elements (supports, bracing, instruments) removed.
    pub remove_secondary_share: f64,
    /// Clutter objects per 100 m² of floor.
    pub clutter_per_100m2: f64,
    /// σ of the slab surface height (flatness waviness, DIN 18202 allows ±8–12 mm over
    /// 4–10 m; plus a level offset of half this; m).
    pub slab_sigma_m: f64,
    /// σ of the tilt of slabs (degrees).
    pub slab_tilt_deg: f64,
    /// Support spacing of horizontal pipes (m); they sag between supports.
    pub pipe_support_span_m: f64,
    /// Mid-span sag as a share of the span (1/1000 → 6 mm on 6 m), scaled by U(0.5, 1.5) per pipe.
    pub pipe_sag_ratio: f64,
}

impl Default for AsBuiltParams {
    fn default() -> Self {
        AsBuiltParams {
            small_items_sigma_m: 0.02,
            other_sigma_m: 0.01,
            small_items_rotation_deg: 0.5,
            remove_secondary_share: 0.1,
            clutter_per_100m2: 1.0,
            slab_sigma_m: 0.01,
            slab_tilt_deg: 0.03,
            pipe_support_span_m: 6.0,
            pipe_sag_ratio: 0.001,
        }
    }
}

/// Principal axis (unit) and extent along it of a mesh's vertices.
fn principal_axis(m: &Mesh) -> (DVec3, DVec3, f64) {
    let n = m.positions.len().max(1) as f64;
    let c = m.positions.iter().fold(DVec3::ZERO, |a, p| a + *p) / n;
    let mut cov = geom::DMat3::ZERO;
    for p in &m.positions {
        let d = *p - c;
        cov += geom::DMat3::from_cols(d * d.x, d * d.y, d * d.z);
    }
    let b = m.bounds().extent();
    let mut v = if b.x >= b.y && b.x >= b.z {
        DVec3::X
    } else if b.y >= b.z {
        DVec3::Y
    } else {
        DVec3::Z
    };
    for _ in 0..50 {
        let w = cov * v;
        if w.length() < 1e-300 {
            break;
        }
        v = w.normalize();
    }
    let (lo, hi) = m
        .positions
        .iter()
        .map(|p| (*p - c).dot(v))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), t| {
            (a.min(t), b.max(t))
        });
    (c + v * lo, v, hi - lo)
}

fn rotate_about(m: &mut Mesh, c: DVec3, axis: DVec3, angle: f64) {
    let q = geom::DMat3::from_axis_angle(axis.normalize(), angle);
    for p in &mut m.positions {
        *p = c + q * (*p - c);
    }
}

/// Applies the as-built deviation. Returns the perturbed model, the indices of the kept
/// original elements (in order; clutter follows them), and a report. `keep_clear` are points
/// (scan positions) clutter must stay 1.5 m away from.
pub fn as_built(
    model: &geom::Model,
    labels: &Labelling,
    tax: &crate::Taxonomy,
    p: &AsBuiltParams,
    seed: u64,
    keep_clear: &[DVec3],
) -> (geom::Model, Vec<usize>, AsBuiltReport) {
    let mut out = geom::Model {
        sources: model.sources.clone(),
        warnings: model.warnings.clone(),
        ..Default::default()
    };
    let mut kept = vec![];
    let mut rep = AsBuiltReport::default();
    let mut sum2 = 0.0;
    let l2name = |i: usize| {
        tax.class_name(2, labels.instances[i].class_l2)
            .unwrap_or("")
            .to_string()
    };
    let l3name = |i: usize| {
        tax.class_name(3, labels.instances[i].class_l3)
            .unwrap_or("")
            .to_string()
    };
    for (i, e) in model.elements.iter().enumerate() {
        let mut rng = Rng::new(geom::mix64(
            seed ^ 0x00A5_B117 ^ (i as u64).wrapping_mul(0x9E37_79B9),
        ));
        let (l2, l3) = (l2name(i), l3name(i));
        let secondary = matches!(
            l2.as_str(),
            "pipe_support" | "inline_instrument" | "instrument"
        ) || l3 == "brace";
        if secondary && rng.uniform() < p.remove_secondary_share {
            rep.removed += 1;
            continue;
        }
        let small = matches!(
            l2.as_str(),
            "valve" | "pipe_fitting" | "inline_instrument" | "instrument"
        ) || l3 == "pipe_small_bore";
        let mut e2 = e.clone();
        if l2 == "slab" && (p.slab_sigma_m > 0.0 || p.slab_tilt_deg > 0.0) {
            e2.mesh = deform_slab(e, p, &mut rng);
            e2.surfaces.clear();
            rep.slabs_tilted += 1;
        } else {
            if l2 == "pipe" && p.pipe_sag_ratio > 0.0 && p.pipe_support_span_m > 0.0 {
                if let Some((mesh, sag)) = sag_pipe(e, p, &mut rng) {
                    e2.mesh = mesh;
                    // A sagging pipe is no longer a cylinder: the smooth surface stays.
                    e2.surfaces.clear();
                    rep.pipes_sagged += 1;
                    rep.max_sag_m = rep.max_sag_m.max(sag);
                }
            }
            let sigma = if small {
                p.small_items_sigma_m
            } else {
                p.other_sigma_m
            };
            if sigma > 0.0 {
                let (t, motion) = displace(e, &mut e2.mesh, p, sigma, small, &mut rng);
                e2.surfaces = e2
                    .surfaces
                    .iter()
                    .filter_map(|s| s.transformed(&motion))
                    .collect();
                sum2 += t.length_squared();
                rep.moved += 1;
            }
        }
        out.elements.push(e2);
        kept.push(i);
    }
    rep.rms_translation_m = if rep.moved > 0 {
        (sum2 / rep.moved as f64).sqrt()
    } else {
        0.0
    };
    let slabs: Vec<&geom::Element> = (0..model.elements.len())
        .filter(|&i| l2name(i) == "slab")
        .map(|i| &model.elements[i])
        .collect();
    add_clutter(model, &slabs, &mut out, tax, p, seed, keep_clear, &mut rep);
    (out, kept, rep)
}

/// A slab's level offset, tilt, and flatness: a smooth random height field (six plane waves
/// of 2–12 m wavelength, σ = slab_sigma_m) on its mesh refined to ≈1 m.
fn deform_slab(e: &geom::Element, p: &AsBuiltParams, rng: &mut Rng) -> Mesh {
    let mut mesh;
    let c = e.mesh.bounds().center();
    let dz = rng.normal() * p.slab_sigma_m * 0.5;
    let (tx, ty) = (
        (rng.normal() * p.slab_tilt_deg).to_radians(),
        (rng.normal() * p.slab_tilt_deg).to_radians(),
    );
    let waves: Vec<(f64, f64, f64)> = (0..6)
        .map(|_| {
            let ang = rng.uniform() * std::f64::consts::TAU;
            let k = std::f64::consts::TAU / (2.0 + 10.0 * rng.uniform());
            (
                k * ang.cos(),
                k * ang.sin(),
                rng.uniform() * std::f64::consts::TAU,
            )
        })
        .collect();
    let amp = p.slab_sigma_m * (2.0f64 / waves.len() as f64).sqrt();
    let max_len = (e.mesh.area() / 200_000.0).sqrt().max(1.0);
    mesh = geom::curved::slice(&e.mesh, None, DVec3::X, max_len);
    mesh = geom::curved::slice(&mesh, None, DVec3::Y, max_len);
    mesh.transform(|q| {
        let d = q - c;
        let h: f64 = waves
            .iter()
            .map(|(kx, ky, ph)| (kx * q.x + ky * q.y + ph).cos())
            .sum::<f64>()
            * amp;
        q + DVec3::Z * (dz + d.x * tx.tan() + d.y * ty.tan() + h)
    });
    mesh
}

/// A horizontal pipe sagging between supports every span: its mesh, refined along its axis,
/// and the sag; `None` for vertical or short pipes.
fn sag_pipe(e: &geom::Element, p: &AsBuiltParams, rng: &mut Rng) -> Option<(Mesh, f64)> {
    let (start, axis, len) = principal_axis(&e.mesh);
    let span = p.pipe_support_span_m;
    if !(axis.z.abs() < 0.2 && len > 0.5 * span) {
        return None;
    }
    let sag = span * p.pipe_sag_ratio * (0.5 + rng.uniform());
    let phase = rng.uniform() * span;
    let normals = e
        .curved
        .then(|| geom::curved::corner_normals(&e.mesh, 45.0));
    let mut mesh = geom::curved::slice(&e.mesh, normals.as_deref(), axis, span / 8.0);
    mesh.transform(|q| {
        let s = (q - start).dot(axis) + phase;
        let w = (1.0 - (std::f64::consts::TAU * s / span).cos()) * 0.5;
        q - DVec3::Z * (sag * w)
    });
    Some((mesh, sag))
}

/// Moves an element by a random translation (σ per axis, half vertically) and, for small
/// items, a random rotation about its centre; returns the translation and the whole rigid
/// motion (for the element's exact surfaces).
fn displace(
    e: &geom::Element,
    mesh: &mut Mesh,
    p: &AsBuiltParams,
    sigma: f64,
    small: bool,
    rng: &mut Rng,
) -> (DVec3, geom::DMat4) {
    let t = DVec3::new(rng.normal(), rng.normal(), rng.normal() * 0.5) * sigma;
    let b = e.mesh.bounds();
    let c = b.center();
    let mut motion = geom::DMat4::IDENTITY;
    if small && p.small_items_rotation_deg > 0.0 {
        let axis = DVec3::new(rng.normal(), rng.normal(), rng.normal());
        if axis.length() > 1e-9 {
            let angle = (rng.normal() * p.small_items_rotation_deg).to_radians();
            rotate_about(mesh, c, axis, angle);
            let q = geom::DMat3::from_axis_angle(axis.normalize(), angle);
            motion = geom::DMat4::from_translation(c)
                * geom::DMat4::from_mat3(q)
                * geom::DMat4::from_translation(-c);
        }
    }
    mesh.transform(|q| q + t);
    (t, geom::DMat4::from_translation(t) * motion)
}

/// Clutter on the lowest floor (people, boxes, scaffold tubes), away from the scan positions
/// and from other objects.
#[allow(clippy::too_many_arguments)]
fn add_clutter(
    model: &geom::Model,
    slabs: &[&geom::Element],
    out: &mut geom::Model,
    tax: &crate::Taxonomy,
    p: &AsBuiltParams,
    seed: u64,
    keep_clear: &[DVec3],
    rep: &mut AsBuiltReport,
) {
    let b = model.bounds();
    if !b.is_empty() && p.clutter_per_100m2 > 0.0 {
        let floor_z = slabs
            .iter()
            .map(|e| e.mesh.bounds().max.z)
            .fold(f64::INFINITY, f64::min);
        let floor_z = if floor_z.is_finite() {
            floor_z
        } else {
            b.min.z
        };
        let area = (b.max.x - b.min.x) * (b.max.y - b.min.y);
        let n = ((area / 100.0) * p.clutter_per_100m2).round() as usize;
        let boxes: Vec<geom::Aabb> = out
            .elements
            .iter()
            .map(|e| e.mesh.bounds())
            .filter(|bb| {
                bb.extent().z < 50.0 && bb.max.z > floor_z + 0.2 && bb.min.z < floor_z + 2.0
            })
            .collect();
        let mut rng = Rng::new(geom::mix64(seed ^ 0xC1A77E));
        let class = if tax.levels[2].iter().any(|c| c.name == "clutter") {
            "clutter"
        } else {
            "other"
        };
        let mut tries = 0;
        while rep.clutter < n && tries < n * 50 {
            tries += 1;
            let c = DVec3::new(
                b.min.x + rng.uniform() * (b.max.x - b.min.x),
                b.min.y + rng.uniform() * (b.max.y - b.min.y),
                floor_z,
            );
            let kind = (rng.uniform() * 3.0) as u32;
            let (half, h) = match kind {
                0 => (DVec3::new(0.25, 0.25, 0.0), 1.75),
                1 => (
                    DVec3::new(0.3 + rng.uniform() * 0.4, 0.3 + rng.uniform() * 0.4, 0.0),
                    0.4 + rng.uniform() * 0.8,
                ),
                _ => (DVec3::new(0.03, 0.03, 0.0), 2.0 + rng.uniform() * 2.0),
            };
            let mn = c - half;
            let mx = c + half + DVec3::Z * h;
            let clear = keep_clear
                .iter()
                .all(|k| (k.truncate() - c.truncate()).length() > 1.5);
            let free = boxes.iter().all(|bb| {
                mx.x < bb.min.x - 0.1
                    || mn.x > bb.max.x + 0.1
                    || mx.y < bb.min.y - 0.1
                    || mn.y > bb.max.y + 0.1
            });
            if !clear || !free {
                continue;
            }
            let mut mesh = Mesh::default();
            match kind {
                0 => mesh.push_cylinder(c, c + DVec3::Z * h, 0.25, 16),
                2 => mesh.push_cylinder(c, c + DVec3::Z * h, 0.024, 12),
                _ => mesh.push_box(mn, mx),
            }
            let name = ["person", "box", "scaffold tube"][kind as usize];
            out.elements.push(geom::Element {
                name: format!("clutter {name} {}", rep.clutter + 1),
                label_source: class.to_string(),
                source: "<as-built clutter>".into(),
                source_id: format!("clutter-{}", rep.clutter + 1),
                mesh,
                ..Default::default()
            });
            rep.clutter += 1;
        }
    }
}

#[cfg(test)]
mod refine_tests {
    use super::*;
    #[test]
    fn principal_axis_of_a_pipe() {
        let mut m = Mesh::default();
        m.push_cylinder(
            DVec3::new(1.0, 2.0, 3.0),
            DVec3::new(1.0, 8.0, 3.0),
            0.1,
            16,
        );
        let (start, axis, len) = principal_axis(&m);
        assert!(axis.y.abs() > 0.999 && (len - 6.0).abs() < 1e-9);
        assert!((start.y - if axis.y > 0.0 { 2.0 } else { 8.0 }).abs() < 1e-9);
    }
}
