//! The beam's footprint from the mixed pixels at depth edges, and the footprint's share of
//! the range noise on flat patches.
//!
//! Method. A phase-shift scanner measures one power-weighted range over its footprint, so
//! pulses whose footprint straddles a depth edge land between the two surfaces: how many do
//! grows with the footprint's diameter against the point spacing, and depends on each edge's
//! range, depth step and direction. The fit uses the edges crossed along a mirror line (all
//! edges when fewer than [`MIN_EDGES`] are): across lines, at the head's step, grazing
//! surfaces resolved into a few points also lie between two sides without any footprint
//! mixing them (on ray-traced rooms, 8–15 % of such edges at any footprint; along lines 2 %).
//! It models each of these edges (up to [`MAX_EDGES`], evenly picked) as a straight step at its near range and depth, crossed by pulses one
//! angular step apart (the vertical step along a mirror line, the horizontal one along a row)
//! at [`PHASES`] offsets of the edge between two pulses and [`TURNS`] turns of the beam
//! pattern about its axis: each pulse's sub-rays (the simulation's own `BeamPattern`, radius
//! exit/2 + divergence/2 · range, weights and 1/R² power as `sim` weighs them) fall on the near
//! or the far side, and its range is their power-weighted mean, as `sim`'s phase ranging makes
//! it. An edge shows mixed pixels when a pulse lands between the sides by more than the
//! detector's margin ([`crate::coverage::stability_margin`]). The share of edges with mixed
//! pixels is then a function of the footprint alone. Edges at a few metres cannot tell the
//! beam's exit diameter from its divergence, so both are scaled together from the base
//! scanner's, D(R) = k·(D₀ + γ·R), with k found by bisection on its logarithm between
//! [`MIN_SCALE`] and [`MAX_SCALE`] until the modelled share matches the real one. Its
//! uncertainty is the change of k that moves the share by the real share's binomial standard
//! error. The model is tested against full ray-traced scans of a room made with known
//! footprints.
//!
//! The range noise measured on real flat patches already holds the footprint's spread on
//! slanted surfaces, which the simulation adds on top (`ScannerSpec::footprint_sigma`): the
//! instrument noise written is the measured one with the median footprint variance over the
//! patches, at the fitted beam, taken away.

use crate::coverage::{stability_margin, Edge};
#[cfg(test)]
use crate::grid::Grid;
use crate::patches::Patch;
#[cfg(test)]
use geom::DVec3;
use scanner::{BeamPattern, Ranging, ScannerSpec};
use serde::{Deserialize, Serialize};
#[cfg(test)]
use std::sync::atomic::AtomicBool;

/// Smallest footprint scale searched.
pub const MIN_SCALE: f64 = 0.02;
/// Largest footprint scale searched.
pub const MAX_SCALE: f64 = 20.0;
/// Most real edges modelled.
pub const MAX_EDGES: usize = 5000;
/// Offsets of an edge between two pulses modelled per edge.
pub const PHASES: usize = 8;
/// Turns of the beam pattern modelled per offset.
pub const TURNS: usize = 3;
/// Bisection steps (the scale to 0.2 % of the searched span's ratio).
const STEPS: usize = 12;
/// The divergence of a base scanner without a beam (rad): what the scale multiplies.
const UNIT_DIVERGENCE_RAD: f64 = 3e-4;
/// Fewest real edges the fit is made from.
pub const MIN_EDGES: usize = 50;

/// The fitted beam.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BeamFit {
    /// The footprint's scale from the base scanner's.
    pub scale: crate::stats::Estimate,
    /// Beam diameter at the exit window, 1/e (m): the base's times the scale.
    pub exit_diameter_m: f64,
    /// Beam divergence, full angle at 1/e (rad): the base's times the scale.
    pub divergence_rad: f64,
    /// Real edges modelled.
    pub edges_modelled: usize,
    /// The real scan's share of the modelled edges with mixed pixels.
    pub real_share: f64,
    /// The modelled share at the fitted footprint.
    pub modelled_share: f64,
    /// Median footprint range spread σ on the real flat patches at the fitted beam (m).
    pub footprint_sigma_m: f64,
}

/// Angular steps (rad) the edges were crossed at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CrossingSteps {
    /// Between two cells of a mirror line (vertical).
    pub along_line_rad: f64,
    /// Between two lines (horizontal).
    pub across_lines_rad: f64,
}

/// The footprint of `spec`'s beam that gives the real `edges` (crossed at `steps`) their
/// mixed pixels. None when the scanner does not mix ranges (pulse ranging) or the scan shows
/// too few edges.
pub fn fit(
    spec: &ScannerSpec,
    edges: &[Edge],
    steps: CrossingSteps,
    patches: &[Patch],
) -> Option<BeamFit> {
    if spec.ranging != Ranging::Phase || edges.len() < MIN_EDGES {
        return None;
    }
    let along: Vec<Edge> = edges.iter().filter(|e| e.along_line).copied().collect();
    let edges = if along.len() >= MIN_EDGES {
        &along[..]
    } else {
        edges
    };
    let stride = edges.len().div_ceil(MAX_EDGES);
    let picked: Vec<Edge> = edges.iter().step_by(stride).copied().collect();
    let goal = picked.iter().filter(|e| e.between > 0).count() as f64 / picked.len() as f64;
    let turned = TurnedPattern::new(&BeamPattern::new(spec.subrays));
    let share = |k: f64| modelled_share(&scaled(spec, k), &turned, &picked, steps);
    let (mut lo, mut hi) = (MIN_SCALE.ln(), MAX_SCALE.ln());
    let best = if goal <= share(lo.exp()) {
        lo
    } else if goal >= share(hi.exp()) {
        hi
    } else {
        for _ in 0..STEPS {
            let mid = 0.5 * (lo + hi);
            if share(mid.exp()) < goal {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    let k = best.exp();
    let beam = scaled(spec, k);
    Some(BeamFit {
        scale: crate::stats::Estimate {
            value: k,
            std_error: uncertainty(&share, k, goal, picked.len()),
            samples: picked.len(),
        },
        exit_diameter_m: beam.beam_exit_diameter_m,
        divergence_rad: beam.beam_divergence_rad,
        edges_modelled: picked.len(),
        real_share: goal,
        modelled_share: share(k),
        footprint_sigma_m: footprint_sigma(&beam, patches),
    })
}

/// `spec` with its footprint scaled by `k`.
pub fn scaled(spec: &ScannerSpec, k: f64) -> ScannerSpec {
    let mut s = spec.clone();
    if s.beam_exit_diameter_m <= 0.0 && s.beam_divergence_rad <= 0.0 {
        s.beam_divergence_rad = UNIT_DIVERGENCE_RAD;
    }
    s.beam_exit_diameter_m *= k;
    s.beam_divergence_rad *= k;
    s
}

/// The scale change that moves the modelled share by the real share's standard error, from
/// the share's slope over ±10 % of `k`.
fn uncertainty(share: &dyn Fn(f64) -> f64, k: f64, p: f64, n: usize) -> f64 {
    let slope = (share(k * 1.1) - share(k * 0.9)) / (0.2 * k);
    let se = (p * (1.0 - p) / n as f64).sqrt();
    if slope > 0.0 {
        se / slope
    } else {
        k
    }
}

/// A beam pattern's sub-rays at [`TURNS`] turns about the beam's axis: per turn, each
/// sub-ray's offset across an edge (in 1/e radii) and its weight. The same for every edge and
/// every footprint tried, so made once per fit.
pub struct TurnedPattern {
    turns: Vec<Vec<(f64, f64)>>,
}

impl TurnedPattern {
    /// The turns of `pattern`.
    pub fn new(pattern: &BeamPattern) -> TurnedPattern {
        let turns = (0..TURNS)
            .map(|turn| {
                let (sin, cos) = (std::f64::consts::PI * turn as f64 / TURNS as f64).sin_cos();
                pattern
                    .rays
                    .iter()
                    .map(|s| (s.x * cos + s.y * sin, s.weight))
                    .collect()
            })
            .collect();
        TurnedPattern { turns }
    }
}

/// Share of `edges` that `spec`'s beam gives mixed pixels, by the straight-step model.
pub fn modelled_share(
    spec: &ScannerSpec,
    pattern: &TurnedPattern,
    edges: &[Edge],
    steps: CrossingSteps,
) -> f64 {
    let mixed: f64 = edges
        .iter()
        .map(|e| {
            let step = if e.along_line {
                steps.along_line_rad
            } else {
                steps.across_lines_rad
            };
            mixed_probability(spec, pattern, e.near_m, e.gap_m, step)
        })
        .sum();
    mixed / edges.len().max(1) as f64
}

/// Probability that a straight step from `near` to `near + gap` (m), crossed by pulses `step`
/// (rad) apart, shows a pulse between its sides.
fn mixed_probability(
    spec: &ScannerSpec,
    pattern: &TurnedPattern,
    near: f64,
    gap: f64,
    step: f64,
) -> f64 {
    let far = near + gap;
    let margin = stability_margin(near);
    // Beam radius (1/e) at a range, as an angle seen from the scanner.
    let radius =
        |r: f64| (spec.beam_exit_diameter_m / 2.0 + spec.beam_divergence_rad / 2.0 * r) / r;
    let rn = radius(near);
    let mut hits = 0;
    for across in &pattern.turns {
        for phase in 0..PHASES {
            let u = (phase as f64 + 0.5) / PHASES as f64;
            // Pulses at angles (j + u)·step from the edge (the near side below 0).
            let between = (-3..3).any(|j| {
                let a = (j as f64 + u) * step;
                let (mut p, mut pt) = (0.0, 0.0);
                for &(x, w) in across {
                    // A sub-ray on the near side hits it; else it reaches the far side.
                    let t = if a + x * rn < 0.0 { near } else { far };
                    let power = w / (t * t);
                    p += power;
                    pt += power * t;
                }
                let range = pt / p;
                range > near + margin && range < far - margin
            });
            hits += between as usize;
        }
    }
    hits as f64 / (TURNS * PHASES) as f64
}

/// Median footprint range spread of `s`'s beam over the patches.
fn footprint_sigma(s: &ScannerSpec, patches: &[Patch]) -> f64 {
    let mut v: Vec<f64> = patches
        .iter()
        .map(|p| s.footprint_sigma(p.range, p.cos_incidence).powi(2))
        .collect();
    crate::stats::median(&mut v).unwrap_or(0.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A plant-room-like scene: a room with 40 boxes and 6 pipes placed at random, so that
    /// its edges meet the grid at every offset.
    fn room() -> geom::Model {
        let mut walls = geom::Mesh::default();
        walls.push_box(DVec3::new(-5.0, -4.0, -1.5), DVec3::new(6.0, 5.0, 2.5));
        let mut inner = geom::Mesh::default();
        let mut rng = geom::Rng::new(11);
        let mut u = |lo: f64, hi: f64| lo + (hi - lo) * rng.uniform();
        for _ in 0..40 {
            let (r, a) = (u(1.2, 4.0), u(0.0, std::f64::consts::TAU));
            let c = DVec3::new(r * a.cos(), r * a.sin(), u(-1.2, 1.5));
            let h = DVec3::new(u(0.1, 0.4), u(0.1, 0.4), u(0.1, 0.5));
            inner.push_box(c - h, c + h);
        }
        for _ in 0..6 {
            let (r, a) = (u(1.5, 4.0), u(0.0, std::f64::consts::TAU));
            let c = DVec3::new(r * a.cos(), r * a.sin(), 0.0);
            inner.push_cylinder(c - DVec3::Z * 1.5, c + DVec3::Z * 2.5, u(0.03, 0.15), 32);
        }
        geom::Model::from_meshes([walls, inner], "room")
    }

    /// The real scan's grid (0.25° × 0.0675°) and noise on the FARO preset.
    fn pump_room_scanner() -> ScannerSpec {
        let mut spec = scanner::preset("faro-focus-s150").unwrap();
        spec.resolutions = vec![scanner::Resolution {
            name: "c".into(),
            points_per_360: 1438,
            mirror_points_per_360: Some(5333),
        }];
        spec.default_resolution = "c".into();
        spec.range_noise_m = 0.0023;
        spec.range_noise_floor = 1.0;
        spec
    }

    /// The steps of [`pump_room_scanner`].
    fn room_steps() -> CrossingSteps {
        CrossingSteps {
            along_line_rad: std::f64::consts::TAU / 5333.0,
            across_lines_rad: std::f64::consts::TAU / 1438.0,
        }
    }

    /// A scan of the room by `spec` on its grid (a 120° × 100° window), as a calibration grid.
    fn room_scan(spec: &ScannerSpec) -> Grid {
        let mut s = spec.clone();
        s.vertical_fov_deg = 100.0;
        let timing = scanner::Timing::Resolution(s.default_resolution.clone());
        let grid = scanner::ScanGrid::resolve_fov(&s, &timing, None, Some(240.0)).unwrap();
        let scene = scene::Scene::build(&room());
        let cfg = sim::ScanConfig::new(s, grid, 7);
        let station = sim::Station {
            index: 0,
            name: "room".into(),
            position: DVec3::new(0.0, 0.0, 0.1),
            heading_deg: -60.3,
        };
        let mut scan = io::read::ScannerScan {
            name: "room".into(),
            has_grid: true,
            ..Default::default()
        };
        sim::scan_station(
            &scene,
            &sim::ElementLabels::one_class(2),
            &cfg,
            &station,
            0.0,
            &mut io::filters::FnSink(|pts: &[io::ScanPoint]| {
                for p in pts {
                    scan.local.push((p.position - station.position).to_array());
                    scan.intensity.push(p.intensity as f32);
                    scan.row.push(p.sample as i64);
                    scan.column.push(p.line as i64);
                }
                Ok(())
            }),
            &|_| {},
            &AtomicBool::new(false),
        )
        .unwrap();
        Grid::of(&scan, "room").unwrap()
    }

    #[test]
    fn the_fit_recovers_the_footprint_that_scanned_a_room() {
        // The straight-step model against full ray-traced scans (sub-rays through the BVH,
        // phase mixing, noise) of a room with boxes and pipes.
        let spec = pump_room_scanner();
        for k in [0.3, 1.0] {
            // A room scanned with a known footprint: the fit on its grid (through its own
            // replica, not the room) gives that footprint back.
            let g = room_scan(&scaled(&spec, k));
            let (_, edges) = crate::coverage::depth_edges(&g);
            let fit = fit(&spec, &edges, room_steps(), &[]).expect("a fit");
            let got = fit.scale.value;
            assert!((got / k - 1.0).abs() < 0.2, "made with {k}, fitted {got}");
            assert!(fit.scale.std_error > 0.0 && fit.scale.std_error < 0.3 * k);
            assert!(
                (fit.modelled_share - fit.real_share).abs() < 0.05,
                "{fit:?}"
            );
        }
    }

    #[test]
    fn mixed_pixels_grow_with_the_footprint() {
        let spec = pump_room_scanner();
        let shares: Vec<f64> = [0.05, 0.3, 1.0, 4.0]
            .iter()
            .map(|&k| crate::coverage::mixed_pixels(&room_scan(&scaled(&spec, k))).mixed_share)
            .collect();
        assert!(shares.windows(2).all(|w| w[0] < w[1]), "{shares:?}");
    }

    #[test]
    fn pulsed_scanners_get_no_fit() {
        let mut spec = pump_room_scanner();
        let (_, edges) = crate::coverage::depth_edges(&room_scan(&spec));
        assert!(fit(&spec, &edges, room_steps(), &[]).is_some());
        spec.ranging = Ranging::Pulse;
        assert!(fit(&spec, &edges, room_steps(), &[]).is_none());
        assert!(fit(&pump_room_scanner(), &edges[..10], room_steps(), &[]).is_none());
    }
}
