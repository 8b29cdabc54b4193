//! Scan simulation: fires every pulse of a [`ScanGrid`] from a [`Station`] into a [`Scene`]
//! and streams the resulting [`ScanPoint`]s, in pulse order, to a sink.
//!
//! Pulses are processed in fixed jobs of whole mirror lines, in parallel with rayon; each pulse
//! draws its random numbers from `Rng::for_pulse(seed, station, pulse)`, and jobs are delivered
//! in index order, so the output is byte-identical whatever the thread count.
//!
//! The pulse model: the footprint of the beam (exit diameter + divergence) is sampled by
//! sub-rays; their hits are grouped along the range into echoes no closer than half a pulse
//! length; the first echo carrying enough energy is the return (a first-return scanner), its
//! range the energy-weighted mean of its sub-rays (so footprints straddling edges give mixed
//! pixels). Then range noise, the per-scan ranging bias and angular noise are applied.
//! With `ideal`, only the central ray is cast and nothing is perturbed.
#![deny(missing_docs)]

use geom::{orthonormal_basis, DVec3, Rng, Vec3};
use io::ScanPoint;
use scanner::{BeamPattern, ScanGrid, ScannerSpec};
use scene::Scene;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Errors of a simulation run.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// Interrupted by the user.
    #[error("interrupted")]
    Interrupted,
    /// The sink failed.
    #[error(transparent)]
    Sink(#[from] io::IoError),
}

/// A scanner position.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct Station {
    /// Scan index (0-based), used for seeds, file names and `point_source_id`.
    pub index: u32,
    /// Name (for reports).
    pub name: String,
    /// Position of the scanner's optical centre (world metres).
    pub position: DVec3,
    /// Heading of the head's zero direction (degrees, counter-clockwise from +X).
    pub heading_deg: f64,
}

/// Class and instance of every element.
#[derive(Clone, Debug, Default)]
pub struct ElementLabels {
    /// Class id per element.
    pub label: Vec<u16>,
    /// Instance id per element.
    pub instance: Vec<u32>,
    /// Class ids (L1, L2, L3) per element.
    pub classes: Vec<[u16; 3]>,
}

/// Everything that fixes the output of a scan besides the scene and station.
#[derive(Clone, Debug)]
pub struct ScanConfig {
    /// The scanner.
    pub spec: ScannerSpec,
    /// Its resolved grid.
    pub grid: ScanGrid,
    /// Random seed of the survey.
    pub seed: u64,
    /// No measurement errors; central ray only.
    pub ideal: bool,
    /// Sub-rays per pulse (1 = central ray).
    pub subrays: u32,
    /// Reflectance assumed for every surface.
    pub reflectance: f64,
    /// Minimum share of the beam energy an echo needs to be detected.
    pub detection_threshold: f64,
}

impl ScanConfig {
    /// A configuration with the scanner's defaults.
    pub fn new(spec: ScannerSpec, grid: ScanGrid, seed: u64) -> Self {
        let subrays = spec.subrays;
        ScanConfig {
            spec,
            grid,
            seed,
            ideal: false,
            subrays,
            reflectance: 0.5,
            detection_threshold: 0.1,
        }
    }
}

/// What a scan did.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct ScanStats {
    /// Pulses fired.
    pub pulses: u64,
    /// Points returned.
    pub points: u64,
    /// Rays cast (sub-rays included).
    pub rays: u64,
    /// Wall-clock seconds.
    pub seconds: f64,
}

struct Pulser<'a> {
    scene: &'a Scene,
    labels: &'a ElementLabels,
    cfg: &'a ScanConfig,
    station: &'a Station,
    origin_local: Vec3,
    heading: f64,
    beam: BeamPattern,
    bias: f64,
    time_offset: f64,
    window: f64,
}

struct SubHit {
    t: f64,
    weight: f64,
    element: u32,
    cos_inc: f64,
}

impl Pulser<'_> {
    /// Exact (f64) distance to the hit triangle's plane along `dir` from `o` (world).
    fn refine(&self, r: u32, o: DVec3, dir: DVec3, t: f32) -> (f64, f64) {
        let tri = self.scene.reference_triangle(r);
        let base = self.scene.origin();
        let a = base + tri[0].as_dvec3();
        let b = base + tri[1].as_dvec3();
        let c = base + tri[2].as_dvec3();
        let n = (b - a).cross(c - a);
        let denom = n.dot(dir);
        let nl = n.length();
        let cos_inc = if nl > 0.0 { (denom / nl).abs() } else { 1.0 };
        let t = if denom != 0.0 {
            n.dot(a - o) / denom
        } else {
            t as f64
        };
        (t, cos_inc)
    }

    fn cast(
        &self,
        o_world: DVec3,
        o_local: Vec3,
        dir: DVec3,
        t_max: f32,
        hint: &mut Option<u32>,
    ) -> Option<SubHit> {
        let res = self
            .scene
            .cast_ref_hint(o_local, dir.as_vec3(), t_max, *hint);
        *hint = res.map(|r| r.1);
        let (hit, r) = res?;
        let (t, cos_inc) = self.refine(r, o_world, dir, hit.t);
        Some(SubHit {
            t,
            weight: 1.0,
            element: hit.element,
            cos_inc,
        })
    }

    fn pulse(
        &self,
        line: u32,
        sample: u32,
        rays: &mut u64,
        hits: &mut Vec<SubHit>,
        hints: &mut [Option<u32>],
    ) -> Option<ScanPoint> {
        let cfg = self.cfg;
        let spec = &cfg.spec;
        let g = &cfg.grid;
        let head = g.head_angle(line, self.heading);
        let mirror = g.mirror_angle(sample);
        let dir = ScanGrid::direction_from_angles(head, mirror);
        let pos = self.station.position;
        let t_max = (spec.max_range_m * 1.05 + 1.0) as f32;
        let mut rng = Rng::for_pulse(
            cfg.seed,
            self.station.index,
            line as u64 * g.samples as u64 + sample as u64,
        );
        let (range, elem, cos_inc) = if cfg.ideal || cfg.subrays <= 1 {
            *rays += 1;
            let h = self.cast(pos, self.origin_local, dir, t_max, &mut hints[0])?;
            (h.t, h.element, h.cos_inc)
        } else {
            let (u, v) = orthonormal_basis(dir);
            let half_div = spec.beam_divergence_rad / 2.0;
            let exit_r = spec.beam_exit_diameter_m / 2.0;
            hits.clear();
            for (s, hint) in self.beam.rays.iter().zip(hints.iter_mut()) {
                let off = u * s.x + v * s.y;
                let d = (dir + off * half_div).normalize();
                let o = pos + off * exit_r;
                *rays += 1;
                if let Some(mut h) = self.cast(o, self.scene.to_local(o), d, t_max, hint) {
                    h.weight = s.weight;
                    // Range along the central axis.
                    h.t *= d.dot(dir);
                    hits.push(h);
                }
            }
            if hits.is_empty() {
                return None;
            }
            hits.sort_by(|a, b| a.t.total_cmp(&b.t));
            // First echo with enough energy.
            let mut i = 0;
            let mut found = None;
            while i < hits.len() {
                let start = hits[i].t;
                let mut j = i;
                let (mut e, mut et) = (0.0, 0.0);
                let mut best = i;
                while j < hits.len() && hits[j].t - start <= self.window {
                    e += hits[j].weight;
                    et += hits[j].weight * hits[j].t;
                    if hits[j].weight > hits[best].weight {
                        best = j;
                    }
                    j += 1;
                }
                if e >= cfg.detection_threshold {
                    found = Some((et / e, hits[best].element, hits[best].cos_inc));
                    break;
                }
                i = j;
            }
            found?
        };
        let rho = cfg.reflectance;
        let max_range = if cfg.ideal {
            spec.max_range_m
        } else {
            spec.max_range_m * (rho / 0.9).sqrt()
        };
        if range < spec.min_range_m || range > max_range {
            return None;
        }
        let (measured, mdir) = if cfg.ideal {
            (range, dir)
        } else {
            let sigma = spec.range_sigma(range, rho, cos_inc, g.pulse_rate_hz);
            let r = range + self.bias + sigma * rng.normal();
            let sa = spec.angular_accuracy_rad;
            let d = ScanGrid::direction_from_angles(
                head + sa * rng.normal(),
                mirror + sa * rng.normal(),
            );
            (r, d)
        };
        let p = (rho * cos_inc / (range * range)).max(1e-12);
        let (p_min, p_max) = (0.02 / (150.0f64 * 150.0), 1.0 / (0.6f64 * 0.6));
        let intensity = ((p / p_min).log10() / (p_max / p_min).log10()).clamp(0.0, 1.0) * 65535.0;
        let elevation = mirror.sin().asin().to_degrees();
        let ei = elem as usize;
        Some(ScanPoint {
            position: pos + mdir * measured,
            intensity: intensity.round() as u16,
            gps_time: self.time_offset + g.pulse_time(line, sample),
            label: self.labels.label.get(ei).copied().unwrap_or(0),
            instance: self.labels.instance.get(ei).copied().unwrap_or(0),
            classes: self.labels.classes.get(ei).copied().unwrap_or([0; 3]),
            range: measured as f32,
            incidence_deg: cos_inc.clamp(0.0, 1.0).acos().to_degrees() as f32,
            elevation_deg: elevation as f32,
            scan: self.station.index.min(u16::MAX as u32) as u16,
            line,
            sample,
            return_number: 1,
            returns: 1,
        })
    }
}

/// Simulates one station. Points reach `sink` in pulse order (line-major), in batches.
/// `progress` is called with the number of pulses done since the last call. `time_offset`
/// (s) is added to every pulse time (the survey time at which this scan starts).
#[allow(clippy::too_many_arguments)]
pub fn scan_station(
    scene: &Scene,
    labels: &ElementLabels,
    cfg: &ScanConfig,
    station: &Station,
    time_offset: f64,
    sink: &mut (dyn FnMut(&[ScanPoint]) -> Result<(), io::IoError> + Send),
    progress: &(dyn Fn(u64) + Sync),
    cancel: &AtomicBool,
) -> Result<ScanStats, SimError> {
    use rayon::prelude::*;
    let t0 = Instant::now();
    let g = &cfg.grid;
    let mut brng = Rng::new(geom::mix64(cfg.seed ^ 0x5EED_B1A5) ^ station.index as u64);
    let bias = if cfg.ideal {
        0.0
    } else {
        (brng.uniform() * 2.0 - 1.0) * cfg.spec.ranging_error_m
    };
    let p = Pulser {
        scene,
        labels,
        cfg,
        station,
        origin_local: scene.to_local(station.position),
        heading: station.heading_deg.to_radians(),
        beam: BeamPattern::new(if cfg.ideal { 1 } else { cfg.subrays }),
        bias,
        time_offset,
        window: 0.5 * 0.299_792_458 * cfg.spec.pulse_length_ns,
    };
    let lines_per_job = (32_768 / g.samples.max(1)).max(1);
    let jobs = g.lines.div_ceil(lines_per_job);
    let batch = (rayon::current_num_threads() as u32 * 4).max(8);
    let mut stats = ScanStats {
        pulses: g.pulses(),
        ..Default::default()
    };
    // The sink runs on its own thread, fed in job order through a bounded channel, so writing
    // overlaps with ray casting; the order (and so the bytes written) does not change.
    let outcome: Result<(), SimError> = std::thread::scope(|scope| {
        let (tx, rx) = std::sync::mpsc::sync_channel::<Vec<ScanPoint>>(4);
        let writer = scope.spawn(move || -> Result<(), io::IoError> {
            for pts in rx {
                sink(&pts)?;
            }
            Ok(())
        });
        let mut j0 = 0;
        let mut res: Result<(), SimError> = Ok(());
        while j0 < jobs {
            if cancel.load(Ordering::Relaxed) {
                res = Err(SimError::Interrupted);
                break;
            }
            let j1 = (j0 + batch).min(jobs);
            let results: Vec<(Vec<ScanPoint>, u64)> = (j0..j1)
                .into_par_iter()
                .map(|job| {
                    let mut out = Vec::new();
                    let mut rays = 0u64;
                    let mut hits = Vec::with_capacity(64);
                    let mut hints = vec![None; p.beam.rays.len()];
                    let l0 = job * lines_per_job;
                    let l1 = (l0 + lines_per_job).min(g.lines);
                    for line in l0..l1 {
                        if cancel.load(Ordering::Relaxed) {
                            break;
                        }
                        for s in 0..g.samples {
                            if let Some(pt) = p.pulse(line, s, &mut rays, &mut hits, &mut hints) {
                                out.push(pt);
                            }
                        }
                    }
                    progress(((l1 - l0) * g.samples) as u64);
                    (out, rays)
                })
                .collect();
            if cancel.load(Ordering::Relaxed) {
                res = Err(SimError::Interrupted);
                break;
            }
            let mut closed = false;
            for (pts, rays) in results {
                stats.points += pts.len() as u64;
                stats.rays += rays;
                if tx.send(pts).is_err() {
                    closed = true;
                    break;
                }
            }
            if closed {
                break;
            }
            j0 = j1;
        }
        drop(tx);
        let w = writer.join().expect("the sink thread does not panic");
        match (res, w) {
            (_, Err(e)) => Err(SimError::Sink(e)),
            (r, Ok(())) => r,
        }
    });
    outcome?;
    stats.seconds = t0.elapsed().as_secs_f64();
    Ok(stats)
}

#[cfg(test)]
mod tests;
