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
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct AsBuiltReport {
    /// Elements moved/rotated.
    pub moved: usize,
    /// Elements removed (left out of the scene).
    pub removed: usize,
    /// Clutter objects added.
    pub clutter: usize,
    /// RMS translation of moved elements (m).
    pub rms_translation_m: f64,
}

/// Deviation magnitudes.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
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
}

impl Default for AsBuiltParams {
    fn default() -> Self {
        AsBuiltParams {
            small_items_sigma_m: 0.015,
            other_sigma_m: 0.005,
            small_items_rotation_deg: 0.5,
            remove_secondary_share: 0.1,
            clutter_per_100m2: 1.0,
        }
    }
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
    model: &import::Model,
    labels: &Labelling,
    tax: &crate::Taxonomy,
    p: &AsBuiltParams,
    seed: u64,
    keep_clear: &[DVec3],
) -> (import::Model, Vec<usize>, AsBuiltReport) {
    let mut out = import::Model {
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
            seed ^ 0xA5B1_17 ^ (i as u64).wrapping_mul(0x9E37_79B9),
        ));
        let l2 = l2name(i);
        let l3 = l3name(i);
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
        let sigma = if small {
            p.small_items_sigma_m
        } else {
            p.other_sigma_m
        };
        let mut e2 = e.clone();
        if sigma > 0.0 {
            let t = DVec3::new(rng.normal(), rng.normal(), rng.normal() * 0.5) * sigma;
            let b = e.mesh.bounds();
            let c = b.center();
            if small && p.small_items_rotation_deg > 0.0 {
                let axis = DVec3::new(rng.normal(), rng.normal(), rng.normal());
                if axis.length() > 1e-9 {
                    rotate_about(
                        &mut e2.mesh,
                        c,
                        axis,
                        (rng.normal() * p.small_items_rotation_deg).to_radians(),
                    );
                }
            }
            e2.mesh.transform(|q| q + t);
            sum2 += t.length_squared();
            rep.moved += 1;
        }
        out.elements.push(e2);
        kept.push(i);
    }
    rep.rms_translation_m = if rep.moved > 0 {
        (sum2 / rep.moved as f64).sqrt()
    } else {
        0.0
    };
    // Clutter on the lowest floor.
    let b = model.bounds();
    if !b.is_empty() && p.clutter_per_100m2 > 0.0 {
        let floor_z = model
            .elements
            .iter()
            .enumerate()
            .filter(|(i, _)| l2name(*i) == "slab")
            .map(|(_, e)| e.mesh.bounds().max.z)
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
            out.elements.push(import::Element {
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
    (out, kept, rep)
}
