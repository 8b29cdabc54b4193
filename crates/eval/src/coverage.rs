//! Coverage: the share of the model's surface with a point within a distance, of the whole
//! surface and of the *scannable* part (what a line of sight from some scanner position
//! reaches at all; the underside of a ground slab is not), per class and per element.
//!
//! The surface is sampled uniformly (a fixed budget of samples, seeded per element); each
//! sample is covered when a cloud point lies within the distance, scannable when covered or
//! when the segment from a scanner position to it crosses no other surface.

use crate::cloud::Cloud;
use crate::{grid, metrics, ClassInfo};
use geom::{DVec3, Rng};
use rayon::prelude::*;
use scene::RayCaster;
use std::collections::BTreeMap;

/// Sampled, covered and scannable area of one element (m²).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ElementArea {
    /// Surface area represented by the samples.
    pub sampled: f64,
    /// Of it, with a point within the distance.
    pub covered: f64,
    /// Of it, in sight of a scanner position (covered samples included).
    pub scannable: f64,
}

/// Lines of sight from the scanner positions, for [`coverage`].
pub struct Sight<'a> {
    /// The model's scene.
    pub scene: &'a scene::Scene,
    /// Scanner positions (world).
    pub positions: &'a [DVec3],
}

impl Sight<'_> {
    /// True when some position sees world point `p` (on the surface) unobstructed.
    fn sees(&self, p: DVec3) -> bool {
        self.positions.iter().any(|&o| {
            let v = p - o;
            let len = v.length();
            if len < 1e-6 {
                return true;
            }
            // Stop short of the sample's own triangle (its hit lies at `len`).
            let t_max = (len - 1e-3 - 1e-5 * len) as f32;
            t_max <= 0.0
                || !self
                    .scene
                    .occluded(self.scene.to_local(o), (v / len).as_vec3(), t_max)
        })
    }
}

/// Coverage of each element by all `clouds` together within `d` (m), from at most about
/// `max_samples` surface samples; scannable area when `sight` is given.
pub fn coverage(
    model: &geom::Model,
    clouds: &[&Cloud],
    d: f64,
    max_samples: usize,
    seed: u64,
    sight: Option<&Sight>,
) -> Vec<ElementArea> {
    let Some(first) = clouds.first() else {
        return vec![ElementArea::default(); model.elements.len()];
    };
    // One shared frame: the first cloud's origin.
    let origin = first.origin;
    let pts = shared_frame_points(clouds, origin);
    let g = grid::Grid::new(&pts, d.max(0.005) as f32);
    let total_area: f64 = model.elements.iter().map(|e| e.mesh.area()).sum();
    let per_m2 = (max_samples as f64 / total_area.max(1e-9)).min(2500.0);
    model
        .elements
        .par_iter()
        .enumerate()
        .map(|(ei, e)| {
            let mut rng = Rng::new(geom::mix64(seed ^ ei as u64));
            let mut n = ElementArea::default();
            for t in 0..e.mesh.triangle_count() {
                for p in triangle_samples(e.mesh.triangle(t), per_m2, &mut rng) {
                    let q = p - origin;
                    let mut covered = false;
                    g.for_each_within([q.x as f32, q.y as f32, q.z as f32], d as f32, |_, _| {
                        covered = true
                    });
                    n.sampled += 1.0;
                    n.covered += f64::from(u8::from(covered));
                    n.scannable += f64::from(u8::from(covered || sight.is_some_and(|s| s.sees(p))));
                }
            }
            let w = if n.sampled > 0.0 {
                e.mesh.area() / n.sampled
            } else {
                0.0
            };
            ElementArea {
                sampled: n.sampled * w,
                covered: n.covered * w,
                scannable: n.scannable * w,
            }
        })
        .collect()
}

/// Every cloud's points in the frame of `origin`.
fn shared_frame_points(clouds: &[&Cloud], origin: DVec3) -> Vec<[f32; 3]> {
    let mut pts: Vec<[f32; 3]> = Vec::with_capacity(clouds.iter().map(|c| c.len()).sum());
    for c in clouds {
        let off = (c.origin - origin).as_vec3();
        pts.extend(
            c.xyz
                .iter()
                .map(|p| [p[0] + off.x, p[1] + off.y, p[2] + off.z]),
        );
    }
    pts
}

/// Uniform samples on a triangle: `area × per_m2` of them on average (the fraction drawn).
fn triangle_samples([a, b, c]: [DVec3; 3], per_m2: f64, rng: &mut Rng) -> Vec<DVec3> {
    let expect = geom::triangle_area(a, b, c) * per_m2;
    let n = expect.floor() as usize + usize::from(rng.uniform() < expect.fract());
    (0..n)
        .map(|_| {
            let (mut u, mut v) = (rng.uniform(), rng.uniform());
            if u + v > 1.0 {
                u = 1.0 - u;
                v = 1.0 - v;
            }
            a + (b - a) * u + (c - a) * v
        })
        .collect()
}

/// The coverage distance a cloud's point spacing suggests: 1.5 × the spacing of a regular
/// grid of the median density (`1/√density`), within 5 mm – 20 cm.
pub fn distance_from_density(median_density: f64) -> f64 {
    if !(median_density > 0.0) {
        return 0.01;
    }
    (1.5 / median_density.sqrt()).clamp(0.005, 0.2)
}

/// How coverage is measured: the distance and what chose it.
pub struct CoverageSettings<'a> {
    /// Distance (m).
    pub distance: f64,
    /// "given" or "from the point spacing".
    pub source: &'a str,
}

/// The coverage section of `metrics.json`: totals, scannable share, per class (L1, L2) and
/// the least covered elements (of more than 0.5 m²).
pub(crate) fn coverage_metrics(
    model: &geom::Model,
    clouds: &[&Cloud],
    sight: Option<&Sight>,
    settings: &CoverageSettings,
    info: &ClassInfo,
) -> metrics::Coverage {
    let cov = coverage(model, clouds, settings.distance, 2_000_000, 7, sight);
    let sum = cov.iter().fold(ElementArea::default(), |a, c| ElementArea {
        sampled: a.sampled + c.sampled,
        covered: a.covered + c.covered,
        scannable: a.scannable + c.scannable,
    });
    let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { 0.0 };
    metrics::Coverage {
        distance: settings.distance,
        distance_source: settings.source.to_string(),
        share: ratio(sum.covered, sum.sampled),
        area_m2: sum.sampled,
        covered_m2: sum.covered,
        scannable: sight.map(|s| metrics::Scannable {
            area_m2: sum.scannable,
            share_of_surface: ratio(sum.scannable, sum.sampled),
            covered_share: ratio(sum.covered, sum.scannable),
            positions: s.positions.len(),
        }),
        per_class: class_coverage(&cov, info),
        least_covered: least_covered(model, &cov, 20),
    }
}

/// Coverage per class of levels 1 and 2 (instances are element index + 1 in labels.json).
fn class_coverage(cov: &[ElementArea], info: &ClassInfo) -> Vec<metrics::ClassCoverage> {
    let mut per_class: BTreeMap<(u8, u16), (f64, f64)> = BTreeMap::new();
    for (i, c) in cov.iter().enumerate() {
        if let Some(cl) = info.instance_classes.get(&(i as u32 + 1)) {
            for (lv, id) in [(1u8, cl[0]), (2u8, cl[1])] {
                let e = per_class.entry((lv, id)).or_default();
                e.0 += c.sampled;
                e.1 += c.covered;
            }
        }
    }
    per_class
        .iter()
        .map(|(&(lv, id), &(a, c))| metrics::ClassCoverage {
            level: lv,
            id,
            name: info.name(lv, id),
            area_m2: a,
            share: if a > 0.0 { c / a } else { 0.0 },
        })
        .collect()
}

/// The `n` least covered elements of more than 0.5 m² (ties: the larger first).
fn least_covered(
    model: &geom::Model,
    cov: &[ElementArea],
    n: usize,
) -> Vec<metrics::ElementCoverage> {
    let mut least: Vec<(usize, f64, f64)> = cov
        .iter()
        .enumerate()
        .filter(|(_, c)| c.sampled > 0.5)
        .map(|(i, c)| (i, c.covered / c.sampled, c.sampled))
        .collect();
    least.sort_by(|a, b| a.1.total_cmp(&b.1).then(b.2.total_cmp(&a.2)));
    least
        .iter()
        .take(n)
        .map(|&(i, s, a)| {
            let e = &model.elements[i];
            metrics::ElementCoverage {
                element: i,
                instance: i + 1,
                name: e.name.clone(),
                guid: e.attributes.get("guid").cloned(),
                ifc_class: e.attributes.get("ifc_class").cloned(),
                area_m2: a,
                share: s,
            }
        })
        .collect()
}
