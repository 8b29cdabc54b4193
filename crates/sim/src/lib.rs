//! Scan simulation: fires every pulse of a [`ScanGrid`] from a [`Station`] into a [`Scene`]
//! and streams the resulting [`ScanPoint`]s, in pulse order, to a sink.
//!
//! Pulses are processed in fixed jobs of whole mirror lines, in parallel with rayon; each pulse
//! draws its random numbers from `Rng::for_pulse(seed, station, pulse)`, and jobs are delivered
//! in index order, so the output is byte-identical whatever the thread count.
//!
//! The pulse model (design/domain-notes.md §3): the footprint of the beam (exit diameter +
//! divergence) is sampled by sub-rays; each sub-ray's received power follows the radar
//! equation, P ∝ w·f(α)/R², with the BRDF f of the surface's [`SurfaceMaterial`]
//! (Lambert + Phong lobe; transparent materials pass a share of the rays). A phase scanner
//! returns one power-weighted mean range per pulse (footprints straddling an edge give mixed
//! pixels); a pulsed scanner separates echoes farther apart than half the pulse length and
//! records up to `max_returns` of them. Echoes weaker than the scanner's detection power (a
//! 90 % target at maximum range) are lost — dark and specular surfaces drop out — and grazing
//! returns drop out with a probability rising towards 90°. Then range noise (from the received
//! power, plus the footprint spread on slanted surfaces), the per-scan ranging bias and
//! angular noise are applied; intensity is the log of the received power. Curved elements are
//! hit on their smooth surface ([`geom::curved`]), so pipes are round.
//! With `ideal`, only the central ray is cast and nothing is perturbed.
#![deny(missing_docs)]

use geom::{orthonormal_basis, DVec3, Rng, Vec3};
use io::ScanPoint;
use scanner::{BeamPattern, ScanGrid, ScannerSpec};
use scene::Scene;

pub mod materials;
pub use materials::{MaterialTable, SurfaceMaterial};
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

impl ElementLabels {
    /// `n` elements of class 1 at every level, instances 1..=n (benchmarks, geometry tests).
    pub fn one_class(n: usize) -> ElementLabels {
        ElementLabels {
            label: vec![1; n],
            instance: (1..=n as u32).collect(),
            classes: vec![[1, 1, 1]; n],
        }
    }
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
    /// Surface materials (index 0 is the fallback for elements without an entry).
    pub materials: Vec<SurfaceMaterial>,
    /// Material index per element.
    pub element_material: Vec<u16>,
    /// Minimum share of the beam energy an echo needs to be detected.
    pub detection_threshold: f64,
    /// Intersect the smooth surface of curved elements (round pipes) instead of their facets.
    pub round_surfaces: bool,
    /// Returns per pulse (pulse ranging only).
    pub max_returns: u32,
    /// Footprint sampling shortcut: cast the sub-rays on the hull of the beam pattern first;
    /// when they all hit one opaque triangle, the inner sub-rays' hits on it are computed
    /// directly instead of traced (identical unless something thinner than the footprint sits
    /// inside it untouched by the hull rays).
    pub adaptive_footprint: bool,
    /// Whether the grid is rasterised ([`scene::ScanRaster`]: central rays' hits, footprints'
    /// candidate triangles) instead of tracing every ray through the BVH. Identical hits
    /// either way; only the speed differs.
    pub raster: RasterUse,
}

/// When a scan rasterises its grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RasterUse {
    /// When it is expected to be faster: the raster visits every triangle once per station,
    /// the BVH costs per ray, so grids with fewer than [`AUTO_RASTER_PULSES_PER_TRIANGLE`]
    /// pulses per scene triangle are traced.
    Auto,
    /// Always rasterise.
    Always,
    /// Always trace (`scan --trace-rays`).
    Never,
}

/// Pulses per scene triangle from which [`RasterUse::Auto`] rasterises (measured crossover,
/// see BENCHMARKS.md).
pub const AUTO_RASTER_PULSES_PER_TRIANGLE: f64 = 2.0;

impl RasterUse {
    /// The decision for a grid of `pulses` over a scene of `triangles`.
    pub fn rasterise(self, pulses: u64, triangles: usize) -> bool {
        match self {
            RasterUse::Always => true,
            RasterUse::Never => false,
            RasterUse::Auto => pulses as f64 >= AUTO_RASTER_PULSES_PER_TRIANGLE * triangles as f64,
        }
    }
}

impl ScanConfig {
    /// A configuration with the scanner's defaults; every surface a matte 50 % reflector.
    pub fn new(spec: ScannerSpec, grid: ScanGrid, seed: u64) -> Self {
        let subrays = spec.subrays;
        let max_returns = spec.max_returns;
        ScanConfig {
            spec,
            grid,
            seed,
            ideal: false,
            subrays,
            materials: vec![SurfaceMaterial::lambert("default", 0.5)],
            element_material: vec![],
            detection_threshold: 0.1,
            round_surfaces: true,
            max_returns,
            adaptive_footprint: true,
            raster: RasterUse::Auto,
        }
    }

    /// The material of element `e`.
    pub fn material(&self, e: u32) -> &SurfaceMaterial {
        let i = self.element_material.get(e as usize).copied().unwrap_or(0) as usize;
        self.materials.get(i).unwrap_or(&self.materials[0])
    }
}

/// How the hits on curved elements were measured.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct SurfaceHits {
    /// On the element's exact surface ([`geom::analytic`]).
    pub exact: u64,
    /// On the smooth (Phong) surface through the facets' corner normals: elements whose
    /// exact surfaces are unknown.
    pub smooth: u64,
    /// Left on the flat facet: the exact or smooth surface had no hit near it.
    pub facet: u64,
    /// Rays that hit a facet lying outside the exact solid (a sliver by a rim) and went on.
    pub passed: u64,
    /// Sum over the smooth hits of how far the smooth surface lies from the facet there
    /// (normal to the facet, nanometres): what the smooth surface adds to an uncertain
    /// ground truth. Integers, so sums do not depend on the order.
    #[serde(default)]
    pub smooth_offset_sum_nm: u64,
    /// The largest such offset (nanometres).
    #[serde(default)]
    pub smooth_offset_max_nm: u64,
}

impl SurfaceHits {
    /// Mean offset of the smooth hits from their facets (m); 0 without smooth hits.
    pub fn smooth_offset_mean_m(&self) -> f64 {
        if self.smooth == 0 {
            0.0
        } else {
            self.smooth_offset_sum_nm as f64 * 1e-9 / self.smooth as f64
        }
    }
}

impl std::ops::AddAssign for SurfaceHits {
    fn add_assign(&mut self, o: SurfaceHits) {
        self.exact += o.exact;
        self.smooth += o.smooth;
        self.facet += o.facet;
        self.passed += o.passed;
        self.smooth_offset_sum_nm += o.smooth_offset_sum_nm;
        self.smooth_offset_max_nm = self.smooth_offset_max_nm.max(o.smooth_offset_max_nm);
    }
}

#[derive(Clone, Copy)]
enum SurfaceMethod {
    Exact,
    /// With the offset from the facet (m).
    Smooth(f64),
    Facet,
    Passed,
}

/// A facet hit refined.
enum Refined {
    /// Range and incidence cosine on the surface.
    Surface(f64, f64),
    /// The facet's exact surface has no hit near it: the flat range and cosine.
    Missed { t: f64, cos_inc: f64 },
}

thread_local! {
    /// Per-thread tally of [`SurfaceHits`]; a scan job takes it when it ends (a job runs on
    /// one thread, and sums do not depend on the order).
    static SURFACE_HITS: std::cell::Cell<SurfaceHits> = const { std::cell::Cell::new(SurfaceHits { exact: 0, smooth: 0, facet: 0, passed: 0, smooth_offset_sum_nm: 0, smooth_offset_max_nm: 0 }) };
}

fn count_surface_hit(m: SurfaceMethod) {
    SURFACE_HITS.with(|c| {
        let mut v = c.get();
        match m {
            SurfaceMethod::Exact => v.exact += 1,
            SurfaceMethod::Smooth(offset) => {
                let nm = (offset.abs() * 1e9).round() as u64;
                v.smooth += 1;
                v.smooth_offset_sum_nm += nm;
                v.smooth_offset_max_nm = v.smooth_offset_max_nm.max(nm);
            }
            SurfaceMethod::Facet => v.facet += 1,
            SurfaceMethod::Passed => v.passed += 1,
        }
        c.set(v);
    });
}

fn take_surface_hits() -> SurfaceHits {
    SURFACE_HITS.with(|c| c.replace(SurfaceHits::default()))
}

fn longest_edge(p: &[DVec3; 3]) -> f64 {
    (p[1] - p[0])
        .length()
        .max((p[2] - p[1]).length())
        .max((p[0] - p[2]).length())
}

/// What a scan did.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct ScanStats {
    /// Hits on curved elements by how they were measured (sub-rays included).
    pub surface_hits: SurfaceHits,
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
    beam: BeamPattern,
    /// Per sub-ray: on the hull of the pattern (traced first by the footprint shortcut).
    on_hull: Vec<bool>,
    bias: f64,
    time_offset: f64,
    window: f64,
    p_min: f64,
    /// 65535 / ln(p_max / p_min): intensity = ln(p / p_min) times this, clamped.
    intensity_scale: f64,
    /// Per sample: sine and cosine of the mirror angle, and the elevation (degrees).
    mirror_sc: Vec<(f64, f64, f64)>,
    /// Per line: sine and cosine of the head angle.
    head_sc: Vec<(f64, f64)>,
    /// Sum of the sub-ray weights.
    beam_weight: f64,
    /// Angular radius (rad) and origin offset (m) of the footprint's sub-rays.
    fp_angle: f64,
    fp_offset: f64,
}

/// One sub-ray's hit.
#[derive(Clone, Copy)]
struct SubHit {
    /// Range along the central axis.
    t: f64,
    /// Share of the beam energy.
    weight: f64,
    /// Relative received power: weight · BRDF / R².
    power: f64,
    element: u32,
    cos_inc: f64,
    /// Triangle and BVH reference of the hit, and whether its material is opaque.
    prim: u32,
    r: u32,
    opaque: bool,
}

/// A detected echo before measurement errors.
struct Echo {
    range: f64,
    power: f64,
    element: u32,
    cos_inc: f64,
    /// Filled in once the echoes of a pulse are known.
    incidence_deg: f64,
}

impl Pulser<'_> {
    /// Exact (f64) distance along `dir` from `o` (world) to the hit triangle's plane, or to
    /// its exact or smooth surface for curved elements; and the incidence cosine.
    fn refine(&self, r: u32, prim: u32, o: DVec3, dir: DVec3, t: f32) -> Refined {
        let tri = self.scene.reference_triangle(r);
        let base = self.scene.origin();
        let p = tri.map(|v| base + v.as_dvec3());
        let n = (p[1] - p[0]).cross(p[2] - p[0]);
        let denom = n.dot(dir);
        let nl = n.length();
        let cos_inc = if nl > 0.0 { (denom / nl).abs() } else { 1.0 };
        let t = if denom != 0.0 {
            n.dot(p[0] - o) / denom
        } else {
            t as f64
        };
        if !self.cfg.round_surfaces {
            return Refined::Surface(t, cos_inc);
        }
        let surfaces = self.scene.surfaces();
        match surfaces.facet(prim) {
            scene::Facet::Exact(own) => {
                let element = self.scene.prim_element(prim);
                let window = 2.0 * longest_edge(&p) + 1e-3;
                return match surfaces.hit(own, element, o, dir, t, window) {
                    Some(h) => {
                        count_surface_hit(SurfaceMethod::Exact);
                        Refined::Surface(h.t, h.normal.dot(dir).abs())
                    }
                    None => Refined::Missed { t, cos_inc },
                };
            }
            // An element with exact surfaces: its other facets are its flat faces.
            scene::Facet::Flat => return Refined::Surface(t, cos_inc),
            scene::Facet::Unknown => {}
        }
        if let Some(cn) = self.scene.corner_normals(prim) {
            let cn = cn.map(|v| v.as_dvec3());
            if let Some((tc, nc)) = geom::curved::intersect_phong(&p, &cn, o, dir, t) {
                count_surface_hit(SurfaceMethod::Smooth((tc - t) * cos_inc));
                return Refined::Surface(tc, nc.dot(dir).abs());
            }
            count_surface_hit(SurfaceMethod::Facet);
        }
        Refined::Surface(t, cos_inc)
    }

    /// True when the footprint's hit triangles `c` (all of one element) form one smooth
    /// surface at the footprint's scale: coplanar flat triangles, or a curved element whose
    /// curvature gives a sagitta below 0.02 mm over the footprint.
    fn flat_or_smooth(&self, c: &[(u32, u32, u32)], first: (u32, u32, u32), dir: DVec3) -> bool {
        if !self.cfg.round_surfaces || self.scene.corner_normals(first.0).is_none() {
            return c.len() == 1
                || c.iter().all(|x| self.scene.corner_normals(x.0).is_none()) && self.coplanar(c);
        }
        // Curvature from the corner normals' spread over the triangle.
        let mut kappa = 0.0f64;
        for x in c {
            let Some(cn) = self.scene.corner_normals(x.0) else {
                return false;
            };
            let t = self.scene.reference_triangle(x.1);
            for i in 0..3 {
                let j = (i + 1) % 3;
                let ang = cn[i].angle_between(cn[j]) as f64;
                let len = (t[i] - t[j]).length() as f64;
                if len > 0.0 {
                    kappa = kappa.max(ang / len);
                }
            }
        }
        let rho = self.fp_radius_at(first, dir);
        kappa * rho * rho / 2.0 < 2e-5
    }

    /// Footprint radius (m) at the central ray's distance to triangle `c`.
    fn fp_radius_at(&self, c: (u32, u32, u32), dir: DVec3) -> f64 {
        let t = self.scene.reference_triangle(c.1).map(|v| v.as_dvec3());
        let o = self.origin_local.as_dvec3();
        let n = (t[1] - t[0]).cross(t[2] - t[0]);
        let den = n.dot(dir);
        let range = if den != 0.0 {
            (n.dot(t[0] - o) / den).abs()
        } else {
            0.0
        };
        range * self.fp_angle + self.fp_offset
    }

    /// Uniform draw in [0, 1) for sub-ray `k` of pulse `pulse` at transparent layer `layer`:
    /// independent of the order in which sub-rays are cast.
    fn draw(&self, pulse: u64, k: usize, layer: u32) -> f64 {
        let h = geom::mix64(
            self.cfg.seed
                ^ (self.station.index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
                ^ pulse.wrapping_mul(0xD1B5_4A32_D192_ED03)
                ^ ((k as u64) << 48)
                ^ ((layer as u64) << 56),
        );
        (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// First opaque hit along the ray; transparent surfaces (glass) let a share of the rays
    /// through.
    #[allow(clippy::too_many_arguments)]
    fn cast(
        &self,
        o_world: DVec3,
        o_local: Vec3,
        dir: DVec3,
        t_max: f32,
        hint: &mut Option<u32>,
        pulse: u64,
        k: usize,
        pre: Option<Option<(scene::Hit, u32)>>,
    ) -> Option<SubHit> {
        let mut start = 0.0f64;
        for layer in 0..8 {
            let (o, ol) = if layer == 0 {
                (o_world, o_local)
            } else {
                let o = o_world + dir * start;
                (o, self.scene.to_local(o))
            };
            let lim = t_max - start as f32;
            if lim <= 0.0 {
                return None;
            }
            let res = if let (0, Some(p)) = (layer, pre) {
                p
            } else if layer == 0 {
                let res = self.scene.cast_ref_hint(ol, dir.as_vec3(), lim, *hint);
                *hint = res.map(|r| r.1);
                res
            } else {
                self.scene.cast_ref(ol, dir.as_vec3(), lim)
            };
            let (hit, r) = res?;
            let (t, cos_inc) = match self.refine(r, hit.prim, o, dir, hit.t) {
                Refined::Surface(t, c) => (t, c),
                // The facet lies outside the exact solid here (a sliver by a rim): the ray
                // goes on.
                Refined::Missed { t, .. } if layer < 7 => {
                    count_surface_hit(SurfaceMethod::Passed);
                    start += t.max(0.0) + 1e-5;
                    continue;
                }
                Refined::Missed { t, cos_inc } => {
                    count_surface_hit(SurfaceMethod::Facet);
                    (t, cos_inc)
                }
            };
            let m = self.cfg.material(hit.element);
            if !self.cfg.ideal
                && m.transmission > 0.0
                && self.draw(pulse, k, layer) < m.transmission
            {
                start += t.max(0.0) + 1e-4;
                continue;
            }
            let range = start + t;
            return Some(SubHit {
                t: range,
                weight: 1.0,
                power: m.brdf(cos_inc) / (range * range).max(1e-6),
                element: hit.element,
                cos_inc,
                prim: hit.prim,
                r,
                opaque: layer == 0 && m.transmission <= 0.0,
            });
        }
        None
    }

    /// True when the candidate triangles lie in one plane.
    fn coplanar(&self, c: &[(u32, u32, u32)]) -> bool {
        let plane = |r: u32| {
            let t = self.scene.reference_triangle(r).map(|v| v.as_dvec3());
            let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero();
            (n, n.dot(t[0]))
        };
        let (n0, d0) = plane(c[0].1);
        c[1..].iter().all(|x| {
            let (n, d) = plane(x.1);
            let s = n.dot(n0);
            s.abs() > 1.0 - 1e-9 && (d - d0 * s.signum()).abs() < 1e-6
        })
    }

    /// Nearest of the candidate triangles along a ray (local coordinates): its `t` and index
    /// in `c`, with the traversal's tie rule (equal `t`: the lower triangle index wins).
    fn first_of(
        &self,
        c: &[(u32, u32, u32)],
        o_local: Vec3,
        dir: DVec3,
        t_max: f32,
    ) -> Option<(f32, usize)> {
        let ray = geom::PreparedRay::new(o_local, dir.as_vec3());
        let mut best: Option<(f32, usize)> = None;
        for (i, x) in c.iter().enumerate() {
            let t = self.scene.reference_triangle(x.1);
            if let Some(h) = geom::intersect_triangle_watertight(&ray, t[0], t[1], t[2], 0.0, t_max)
            {
                let better = match best {
                    None => true,
                    Some((bt, b)) => h.t < bt || (h.t <= bt && x.0 < c[b].0),
                };
                if better {
                    best = Some((h.t, i));
                }
            }
        }
        best
    }

    /// The hit of a ray known to hit triangle `prim` (reference `r`) first: what
    /// [`Pulser::cast`] returns for it, without traversal.
    fn on_triangle(&self, o: DVec3, dir: DVec3, prim: u32, r: u32, element: u32) -> SubHit {
        let (t, cos_inc) = match self.refine(r, prim, o, dir, 0.0) {
            Refined::Surface(t, c) => (t, c),
            Refined::Missed { t, cos_inc } => {
                count_surface_hit(SurfaceMethod::Facet);
                (t, cos_inc)
            }
        };
        let m = self.cfg.material(element);
        SubHit {
            t,
            weight: 1.0,
            power: m.brdf(cos_inc) / (t * t).max(1e-6),
            element,
            cos_inc,
            prim,
            r,
            opaque: true,
        }
    }

    /// Groups sub-ray hits into echoes as the scanner's ranging principle does.
    fn echoes(&self, hits: &mut [SubHit], out: &mut Vec<Echo>) {
        let cfg = self.cfg;
        hits.sort_by(|a, b| a.t.total_cmp(&b.t));
        let group = |g: &[SubHit], out: &mut Vec<Echo>| {
            let w: f64 = g.iter().map(|h| h.weight).sum();
            let p: f64 = g.iter().map(|h| h.power).sum();
            if w < cfg.detection_threshold || p < self.p_min || p <= 0.0 {
                return false;
            }
            let range = g.iter().map(|h| h.power * h.t).sum::<f64>() / p;
            let best = g
                .iter()
                .max_by(|a, b| a.power.total_cmp(&b.power))
                .expect("non-empty echo");
            out.push(Echo {
                range,
                power: p,
                element: best.element,
                cos_inc: best.cos_inc,
                incidence_deg: 0.0,
            });
            true
        };
        match cfg.spec.ranging {
            scanner::Ranging::Phase => {
                group(hits, out);
            }
            scanner::Ranging::Pulse => {
                let mut i = 0;
                while i < hits.len() && (out.len() as u32) < cfg.max_returns.max(1) {
                    let start = hits[i].t;
                    let mut j = i;
                    while j < hits.len() && hits[j].t - start <= self.window {
                        j += 1;
                    }
                    group(&hits[i..j], out);
                    i = j;
                }
            }
        }
    }

    /// Simulates one pulse: its echoes (central ray, or the footprint's sub-rays from the
    /// rasteriser's cover or traced), then their measurement with the error model.
    #[allow(clippy::too_many_arguments)]
    fn pulse(
        &self,
        line: u32,
        sample: u32,
        rays: &mut u64,
        hits: &mut Vec<SubHit>,
        slots: &mut Vec<Option<SubHit>>,
        echoes: &mut Vec<Echo>,
        hints: &mut [Option<u32>],
        pre: Option<Option<(scene::Hit, u32)>>,
        cover: Option<[u64; scene::raster::COVER]>,
        out: &mut Vec<ScanPoint>,
    ) {
        let cfg = self.cfg;
        let g = &cfg.grid;
        // The tables hold exactly what `ScanGrid::direction_from_angles` computes.
        let (sh, ch) = self.head_sc[line as usize];
        let (sm, cm, elevation) = self.mirror_sc[sample as usize];
        let beam = PulseBeam {
            line,
            sample,
            id: line as u64 * g.samples as u64 + sample as u64,
            dir: DVec3::new(cm * ch, cm * sh, sm),
            angles: Angles { sh, ch, sm, cm },
            elevation,
        };
        echoes.clear();
        if cfg.ideal || cfg.subrays <= 1 {
            *rays += 1;
            if let Some(e) = self.central_echo(&beam, &mut hints[0], pre) {
                echoes.push(e);
            }
        } else {
            let fp = Footprint::new(self.station.position, beam.dir, &cfg.spec);
            slots.clear();
            slots.resize(self.beam.rays.len(), None);
            let exact = match cover {
                Some(cov) => match self.footprint_from_cover(&fp, &cov, slots) {
                    CoverOutcome::NoEcho => return,
                    CoverOutcome::Exact => true,
                    CoverOutcome::Trace => false,
                },
                None => false,
            };
            if !exact && !self.footprint_traced(&fp, beam.id, rays, hints, slots) {
                return;
            }
            hits.clear();
            hits.extend(slots.iter().flatten().copied());
            if hits.is_empty() {
                return;
            }
            self.echoes(hits, echoes);
        }
        if !echoes.is_empty() {
            self.measure(&beam, echoes, out);
        }
    }

    /// The echo of the central ray alone (ideal scans, one sub-ray), if it is detected.
    #[inline]
    fn central_echo(
        &self,
        beam: &PulseBeam,
        hint: &mut Option<u32>,
        pre: Option<Option<(scene::Hit, u32)>>,
    ) -> Option<Echo> {
        let t_max = trace_limit(&self.cfg.spec);
        let pos = self.station.position;
        let h = self.cast(
            pos,
            self.origin_local,
            beam.dir,
            t_max,
            hint,
            beam.id,
            0,
            pre,
        )?;
        (self.cfg.ideal || h.power >= self.p_min).then_some(Echo {
            range: h.t,
            power: h.power,
            element: h.element,
            cos_inc: h.cos_inc,
            incidence_deg: 0.0,
        })
    }

    /// A sub-ray's hit in beam terms: its energy share, and its range along the central axis.
    fn weigh(&self, k: usize, fp: &Footprint, d: DVec3, h: Option<SubHit>) -> Option<SubHit> {
        h.map(|mut h| {
            let w = self.beam.rays[k].weight;
            h.weight = w;
            h.power *= w;
            h.t *= d.dot(fp.dir);
            h
        })
    }

    /// Rasterised footprint: the cell names the triangles its footprint can reach, with lower
    /// bounds of where. When every sub-ray's nearest hit among all but the last named triangle
    /// is opaque and nearer than the last one's bound, tracing would find exactly these hits,
    /// which fill `slots`; otherwise the pulse is traced.
    fn footprint_from_cover(
        &self,
        fp: &Footprint,
        cov: &[u64; scene::raster::COVER],
        slots: &mut [Option<SubHit>],
    ) -> CoverOutcome {
        use scene::raster::{COVER, EMPTY};
        let cfg = self.cfg;
        let t_max = trace_limit(&cfg.spec);
        let n = self.beam.rays.len();
        // Nothing the footprint can reach (the central ray's own triangle would be named).
        if cov[0] == EMPTY {
            return CoverOutcome::NoEcho;
        }
        let full = cov[COVER - 1] != EMPTY;
        let bound = if full {
            f32::from_bits((cov[COVER - 1] >> 32) as u32)
        } else {
            f32::INFINITY
        };
        let mut cands: [Candidate; COVER] = [(0, 0, 0); COVER];
        let mut nc = 0;
        for &k in &cov[..if full { COVER - 1 } else { COVER }] {
            if k != EMPTY {
                let prim = k as u32;
                cands[nc] = (
                    prim,
                    self.scene.prim_ref(prim),
                    self.scene.prim_element(prim),
                );
                nc += 1;
            }
        }
        if nc == 0 || n > 64 {
            return CoverOutcome::Trace;
        }
        // Per sub-ray: the index of its candidate, or MISS. With fewer than COVER triangles
        // named, they are every triangle the footprint can reach, so a sub-ray that hits none
        // of them hits nothing.
        const MISS: usize = usize::MAX;
        let mut hit_of = [MISS; 64];
        for k in 0..n {
            let (o, d) = fp.ray(&self.beam, k);
            match self.first_of(&cands[..nc], self.scene.to_local(o), d, t_max) {
                Some((t, ci)) if t < bound && cfg.material(cands[ci].2).transmission <= 0.0 => {
                    hit_of[k] = ci;
                }
                None if !full => hit_of[k] = MISS,
                _ => return CoverOutcome::Trace,
            }
        }
        let one_surface = hit_of[0] != MISS && {
            let first = cands[hit_of[0]];
            (0..n).all(|k| hit_of[k] != MISS && cands[hit_of[k]].2 == first.2)
                && self.flat_or_smooth(&cands[..nc], first, fp.dir)
        };
        if cfg.adaptive_footprint && one_surface {
            // The whole footprint lies on one smooth surface (a plane or a gently curved
            // element): its echo is the central sub-ray's (the pattern is symmetric, so the
            // footprint's power-weighted mean range differs from it only to second order)
            // carrying the whole beam energy.
            let first = cands[hit_of[0]];
            let (o, d) = fp.ray(&self.beam, 0);
            let mut h = self.on_triangle(o, d, first.0, first.1, first.2);
            h.t *= d.dot(fp.dir);
            h.weight = self.beam_weight;
            h.power *= self.beam_weight;
            slots[0] = Some(h);
        } else {
            for k in (0..n).filter(|&k| hit_of[k] != MISS) {
                let (o, d) = fp.ray(&self.beam, k);
                let c = cands[hit_of[k]];
                slots[k] = self.weigh(k, fp, d, Some(self.on_triangle(o, d, c.0, c.1, c.2)));
            }
        }
        CoverOutcome::Exact
    }

    /// Traces the footprint's sub-rays into `slots`. Hull rays first: when they all hit opaque,
    /// coplanar triangles (at most four), an inner ray hits one of them unless something sits
    /// inside the footprint untouched by the hull rays, so it is tested against those
    /// triangles only (the traversal's arithmetic and tie rule) and traced only if it hits
    /// none. False when the hull rays all miss (sky): no echo.
    fn footprint_traced(
        &self,
        fp: &Footprint,
        pulse_id: u64,
        rays: &mut u64,
        hints: &mut [Option<u32>],
        slots: &mut [Option<SubHit>],
    ) -> bool {
        let cfg = self.cfg;
        let t_max = trace_limit(&cfg.spec);
        let n = self.beam.rays.len();
        let cast = |k: usize, hint: &mut Option<u32>, rays: &mut u64| {
            let (o, d) = fp.ray(&self.beam, k);
            *rays += 1;
            (
                d,
                self.cast(o, self.scene.to_local(o), d, t_max, hint, pulse_id, k, None),
            )
        };
        let mut cands: [Candidate; 4] = [(0, 0, 0); 4];
        let mut nc = 0usize;
        let tried = cfg.adaptive_footprint && self.beam.hull.len() < n;
        let mut shortcut = tried;
        if tried {
            let mut misses = 0usize;
            for &k in &self.beam.hull {
                let (d, h) = cast(k, &mut hints[k], rays);
                match &h {
                    None => misses += 1,
                    Some(h) if h.opaque => {
                        if !cands[..nc].iter().any(|c| c.0 == h.prim) {
                            if nc < 4 {
                                cands[nc] = (h.prim, h.r, h.element);
                                nc += 1;
                            } else {
                                shortcut = false;
                            }
                        }
                    }
                    _ => shortcut = false,
                }
                slots[k] = self.weigh(k, fp, d, h);
            }
            if misses == self.beam.hull.len() {
                return false;
            }
            if shortcut && nc > 1 {
                shortcut = self.coplanar(&cands[..nc]);
            }
        }
        for k in 0..n {
            if tried && self.on_hull[k] {
                continue;
            }
            let (o, d) = fp.ray(&self.beam, k);
            let direct = if shortcut {
                self.first_of(&cands[..nc], self.scene.to_local(o), d, t_max)
                    .map(|(_, i)| cands[i])
            } else {
                None
            };
            let h = match direct {
                Some((p, r, e)) => Some(self.on_triangle(o, d, p, r, e)),
                None => cast(k, &mut hints[k], rays).1,
            };
            slots[k] = self.weigh(k, fp, d, h);
        }
        true
    }

    /// Measures the detected echoes of a pulse: incidence, grazing dropouts, range limits,
    /// range and angular noise, intensity; one point per surviving echo.
    #[inline]
    fn measure(&self, beam: &PulseBeam, echoes: &mut Vec<Echo>, out: &mut Vec<ScanPoint>) {
        let cfg = self.cfg;
        let spec = &cfg.spec;
        let g = &cfg.grid;
        for e in echoes.iter_mut() {
            e.incidence_deg = geom::acos_unit(e.cos_inc).to_degrees();
        }
        let mut rng = Rng::for_pulse(cfg.seed, self.station.index, beam.id);
        if !cfg.ideal {
            // Grazing-incidence and weak-return dropouts.
            echoes.retain(|e| {
                let p = spec.dropout_probability(e.incidence_deg, e.power);
                !(p > 0.0 && rng.uniform() < p)
            });
        }
        echoes.retain(|e| e.range >= spec.min_range_m && e.range <= spec.max_range_m);
        let n = echoes.len() as u8;
        for (k, e) in echoes.iter().enumerate() {
            let (measured, mdir) = if cfg.ideal {
                (e.range, beam.dir)
            } else {
                let sr = spec.range_sigma_power(e.power, g.pulse_rate_hz);
                let sg = spec.footprint_sigma(e.range, e.cos_inc);
                let r = noisy_range(e.range, self.bias, sr, sg, rng.normal());
                let sa = spec.angular_accuracy_rad;
                let (dh, dm) = (sa * rng.normal(), sa * rng.normal());
                (r, beam.angles.perturbed(dh, dm))
            };
            let ei = e.element as usize;
            out.push(ScanPoint {
                position: self.station.position + mdir * measured,
                intensity: match spec.intensity {
                    scanner::IntensityMode::Raw => {
                        intensity(e.power, self.p_min, self.intensity_scale)
                    }
                    scanner::IntensityMode::Normalised => normalised_intensity(
                        e.power * incidence_factor(spec.intensity_incidence_exponent, e.cos_inc),
                        e.range,
                        self.beam_weight,
                    ),
                },
                gps_time: self.time_offset + g.pulse_time(beam.line, beam.sample),
                label: self.labels.label.get(ei).copied().unwrap_or(0),
                instance: self.labels.instance.get(ei).copied().unwrap_or(0),
                classes: self.labels.classes.get(ei).copied().unwrap_or([0; 3]),
                range: measured as f32,
                incidence_deg: e.incidence_deg as f32,
                elevation_deg: beam.elevation as f32,
                scan: self.station.index.min(u16::MAX as u32) as u16,
                line: beam.line,
                sample: beam.sample,
                return_number: k as u8 + 1,
                returns: n,
            });
        }
    }
}

/// A footprint candidate: triangle, BVH reference, element.
type Candidate = (u32, u32, u32);

/// What the rasteriser's cover of a footprint decides.
enum CoverOutcome {
    /// The footprint reaches nothing.
    NoEcho,
    /// The named triangles give every sub-ray's exact hit (in the slots).
    Exact,
    /// The pulse must be traced.
    Trace,
}

/// Sines and cosines of a pulse's head (h) and mirror (m) angles.
#[derive(Clone, Copy, Debug)]
struct Angles {
    sh: f64,
    ch: f64,
    sm: f64,
    cm: f64,
}

impl Angles {
    /// The beam direction at (head + δh, mirror + δm), by the angle addition formulas on the
    /// tabulated sines ([`small_sin_cos`] for the small angles).
    #[inline]
    fn perturbed(self, dh: f64, dm: f64) -> DVec3 {
        let ((sdh, cdh), (sdm, cdm)) = (small_sin_cos(dh), small_sin_cos(dm));
        let (sh2, ch2) = (self.sh * cdh + self.ch * sdh, self.ch * cdh - self.sh * sdh);
        let (sm2, cm2) = (self.sm * cdm + self.cm * sdm, self.cm * cdm - self.sm * sdm);
        DVec3::new(cm2 * ch2, cm2 * sh2, sm2)
    }
}

/// `(sin d, cos d)`, by their series to fourth order for |d| < 10⁻³ (error below d⁵/120,
/// i.e. < 10⁻¹⁷ rad: far below the angular noise itself).
#[inline]
fn small_sin_cos(d: f64) -> (f64, f64) {
    if d.abs() < 1e-3 {
        let d2 = d * d;
        (d * (1.0 - d2 / 6.0), 1.0 - d2 / 2.0 + d2 * d2 / 24.0)
    } else {
        d.sin_cos()
    }
}

/// A measured range: the true range plus the scan's bias plus a normal deviate `z` scaled by
/// the power-dependent ranging σ and the footprint spread σ combined.
#[inline]
fn noisy_range(range: f64, bias: f64, sigma_ranging: f64, sigma_footprint: f64, z: f64) -> f64 {
    let sigma = (sigma_ranging * sigma_ranging + sigma_footprint * sigma_footprint).sqrt();
    range + bias + sigma * z
}

/// Intensity 0–65535: logarithmic in the received power between `p_min` and its maximum
/// (`scale` = 65535 / ln(p_max / p_min)).
#[inline]
fn intensity(power: f64, p_min: f64, scale: f64) -> u16 {
    let p = power.max(1e-15);
    ((p / p_min).ln() * scale).clamp(0.0, 65535.0).round() as u16
}

/// Vendor-normalised intensity 0–65535: the received power with its range dependence removed,
/// P·R² over the beam's whole weight (ρ times the BRDF at the incidence; a white Lambertian
/// target at normal incidence gives 65535), linear and clamped.
#[inline]
fn normalised_intensity(power: f64, range: f64, beam_weight: f64) -> u16 {
    (power * range * range / beam_weight.max(1e-12) * 65535.0)
        .clamp(0.0, 65535.0)
        .round() as u16
}

/// The factor cos(α)^(c−1) that gives normalised intensity the incidence dependence
/// cos(α)^c on Lambertian surfaces (1 without an exponent: the physical BRDF).
#[inline]
fn incidence_factor(exponent: Option<f64>, cos_inc: f64) -> f64 {
    match exponent {
        Some(c) => cos_inc.clamp(0.05, 1.0).powf(c - 1.0),
        None => 1.0,
    }
}

/// One pulse: its grid cell, id, central direction and angles.
struct PulseBeam {
    line: u32,
    sample: u32,
    id: u64,
    dir: DVec3,
    angles: Angles,
    elevation: f64,
}

/// The geometry of a pulse's footprint: the central ray and the basis its sub-rays are
/// spread over (exit radius at the origin, half the divergence in angle).
struct Footprint {
    pos: DVec3,
    dir: DVec3,
    u: DVec3,
    v: DVec3,
    half_div: f64,
    exit_r: f64,
}

impl Footprint {
    fn new(pos: DVec3, dir: DVec3, spec: &ScannerSpec) -> Self {
        let (u, v) = orthonormal_basis(dir);
        Footprint {
            pos,
            dir,
            u,
            v,
            half_div: spec.beam_divergence_rad / 2.0,
            exit_r: spec.beam_exit_diameter_m / 2.0,
        }
    }
    /// Origin and direction of sub-ray `k` of the beam pattern.
    fn ray(&self, beam: &BeamPattern, k: usize) -> (DVec3, DVec3) {
        let s = &beam.rays[k];
        let off = self.u * s.x + self.v * s.y;
        (
            self.pos + off * self.exit_r,
            (self.dir + off * self.half_div).normalize(),
        )
    }
}

#[cfg(test)]
mod error_model_tests {
    use super::*;

    #[test]
    fn small_angle_sines_match_the_library() {
        for d in [0.0, 1e-9, -3e-6, 2e-4, -9.9e-4, 1e-3, -0.02, 0.5] {
            let (s, c) = small_sin_cos(d);
            // The series' first omitted term bounds its error: d⁵/120 (< 10⁻¹⁷ below 10⁻³).
            let tail = if d.abs() < 1e-3 {
                d.abs().powi(5) / 120.0
            } else {
                0.0
            };
            assert!((s - d.sin()).abs() <= tail + 2e-16 * d.abs(), "{d}");
            assert!((c - d.cos()).abs() <= 2e-16, "{d}");
        }
    }

    #[test]
    fn perturbed_direction_is_the_direction_at_the_shifted_angles() {
        let (h, m, dh, dm) = (0.7f64, -0.3f64, 4e-4, -2e-4);
        let a = Angles {
            sh: h.sin(),
            ch: h.cos(),
            sm: m.sin(),
            cm: m.cos(),
        };
        let d = a.perturbed(dh, dm);
        let want = geom::direction_from_angles(h + dh, m + dm);
        assert!((d - want).length() < 1e-15, "{d} vs {want}");
        assert!((d.length() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn range_noise_adds_bias_and_combined_sigma() {
        assert_eq!(noisy_range(10.0, 0.001, 0.0, 0.0, 3.0), 10.001);
        // σ = hypot(0.003, 0.004) = 0.005.
        assert!((noisy_range(10.0, 0.0, 0.003, 0.004, -2.0) - 9.99).abs() < 1e-15);
    }

    #[test]
    fn normalised_intensity_is_the_reflected_share_whatever_the_range() {
        // A 25 % Lambertian target at normal incidence, the whole beam on it: P = 0.25 / R².
        for r in [1.0, 7.0, 40.0] {
            assert_eq!(normalised_intensity(0.25 / (r * r), r, 1.0), 16384);
        }
        // Half the beam on it (weights sum to 2 for a two-ray pattern with one ray hitting).
        assert_eq!(normalised_intensity(0.5 / 4.0, 2.0, 2.0), 16384);
        assert_eq!(normalised_intensity(10.0, 1.0, 1.0), 65535, "clamped");
    }

    #[test]
    fn intensity_is_logarithmic_between_the_limits() {
        let (p_min, p_max) = (1e-6f64, 1.0);
        let scale = 65535.0 / (p_max / p_min).ln();
        assert_eq!(intensity(p_min, p_min, scale), 0);
        assert_eq!(intensity(p_max, p_min, scale), 65535);
        assert_eq!(intensity(1e-3, p_min, scale), 32768, "half way in log");
        assert_eq!(intensity(10.0, p_min, scale), 65535, "clamped");
        assert_eq!(intensity(0.0, p_min, scale), 0, "clamped");
    }
}

/// Ray parameter up to which hits are searched for a scanner: 5 % (+ 1 m) beyond its
/// maximum range, so echoes near the limit are decided by the range check, not the cast.
pub fn trace_limit(spec: &ScannerSpec) -> f32 {
    (spec.max_range_m * 1.05 + 1.0) as f32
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
    sink: &mut dyn io::PointSink,
    progress: &(dyn Fn(u64) + Sync),
    cancel: &AtomicBool,
) -> Result<ScanStats, SimError> {
    let t0 = Instant::now();
    // The grid's angles, once: the pulse tables and the rasteriser use the same values.
    let heads = cfg.grid.head_angles(station.heading_deg.to_radians());
    let mirrors = cfg.grid.mirror_angles();
    let p = Pulser::new(scene, labels, cfg, station, time_offset, &heads, &mirrors);
    let jobs = Jobs::plan(&p, &heads, &mirrors);
    let mut stats = ScanStats {
        pulses: cfg.grid.pulses(),
        ..Default::default()
    };
    run_jobs(&p, &jobs, sink, progress, cancel, &mut stats)?;
    stats.seconds = t0.elapsed().as_secs_f64();
    Ok(stats)
}

impl<'a> Pulser<'a> {
    /// The per-station constants of the pulses: the station's range bias, the beam pattern
    /// and footprint, the power and intensity scales, and the angle tables.
    fn new(
        scene: &'a Scene,
        labels: &'a ElementLabels,
        cfg: &'a ScanConfig,
        station: &'a Station,
        time_offset: f64,
        heads: &[f64],
        mirrors: &[f64],
    ) -> Pulser<'a> {
        let mut brng = Rng::new(geom::mix64(cfg.seed ^ 0x5EED_B1A5) ^ station.index as u64);
        let bias = if cfg.ideal {
            0.0
        } else {
            (brng.uniform() * 2.0 - 1.0) * cfg.spec.ranging_error_m
        };
        let beam = BeamPattern::new(if cfg.ideal { 1 } else { cfg.subrays });
        let beam_weight = beam.rays.iter().map(|r| r.weight).sum();
        let reach = beam.rays.iter().map(|r| r.x.hypot(r.y)).fold(0.0, f64::max);
        let mut on_hull = vec![false; beam.rays.len()];
        for &k in &beam.hull {
            on_hull[k] = true;
        }
        Pulser {
            scene,
            labels,
            cfg,
            station,
            origin_local: scene.to_local(station.position),
            on_hull,
            beam,
            bias,
            time_offset,
            window: 0.5 * 0.299_792_458 * cfg.spec.pulse_length_ns,
            p_min: cfg.spec.min_power(),
            intensity_scale: 65535.0
                / (1.0 / cfg.spec.min_range_m.max(0.1).powi(2) / cfg.spec.min_power()).ln(),
            mirror_sc: mirrors
                .iter()
                .map(|m| {
                    let (sm, cm) = m.sin_cos();
                    (sm, cm, sm.asin().to_degrees())
                })
                .collect(),
            beam_weight,
            fp_angle: reach * cfg.spec.beam_divergence_rad / 2.0,
            fp_offset: reach * cfg.spec.beam_exit_diameter_m / 2.0,
            head_sc: heads.iter().map(|h| h.sin_cos()).collect(),
        }
    }
}

/// How a station's grid is cut into jobs of whole mirror lines, and the raster they read.
struct Jobs<'s> {
    /// Central rays only (the raster's hits are the points' hits).
    central: bool,
    lines_per_job: u32,
    count: u32,
    raster: Option<scene::ScanRaster<'s>>,
}

impl<'s> Jobs<'s> {
    /// Rasterise the grid, one sector of lines per job (bigger jobs: a triangle's setup is
    /// shared by the lines of a sector). Central rays: the hits themselves; footprints: also
    /// the triangles each footprint can reach.
    fn plan(p: &Pulser<'s>, heads: &[f64], mirrors: &[f64]) -> Jobs<'s> {
        let (cfg, scene, g) = (p.cfg, p.scene, &p.cfg.grid);
        let central = cfg.ideal || cfg.subrays <= 1;
        let use_raster = cfg.raster.rasterise(g.pulses(), scene.triangle_count())
            && g.lines > 0
            && g.samples > 0;
        let lines_per_job = (if use_raster { 262_144 } else { 32_768 } / g.samples.max(1)).max(1);
        let raster = use_raster.then(|| {
            let footprint = (!central).then_some((p.fp_angle, p.fp_offset));
            scene::ScanRaster::with_footprint(
                scene,
                p.origin_local,
                heads,
                mirrors,
                trace_limit(&cfg.spec),
                lines_per_job,
                footprint,
            )
        });
        Jobs {
            central,
            lines_per_job,
            count: g.lines.div_ceil(lines_per_job),
            raster,
        }
    }
}

/// What one job made: its points, rays cast and surface hits.
struct JobOutput {
    points: Vec<ScanPoint>,
    rays: u64,
    surface_hits: SurfaceHits,
}

/// Written point buffers come back for reuse: fresh multi-megabyte buffers would cost the
/// kernel a page clear each (≈ 10 % of a scan).
type BufferPool = std::sync::Mutex<Vec<Vec<ScanPoint>>>;

/// Fires the pulses of job `job` (its lines, line-major) into a buffer from `pool`.
fn simulate_job(
    p: &Pulser,
    jobs: &Jobs,
    job: u32,
    pool: &BufferPool,
    progress: &(dyn Fn(u64) + Sync),
    cancel: &AtomicBool,
) -> JobOutput {
    let g = &p.cfg.grid;
    let mut out = pool
        .lock()
        .ok()
        .and_then(|mut b| b.pop())
        .unwrap_or_default();
    let mut rays = 0u64;
    take_surface_hits();
    let mut hits = Vec::with_capacity(64);
    let mut echoes = Vec::with_capacity(4);
    let mut slots = Vec::with_capacity(64);
    let mut hints = vec![None; p.beam.rays.len()];
    let l0 = job * jobs.lines_per_job;
    let l1 = (l0 + jobs.lines_per_job).min(g.lines);
    let (mut cells, mut cover) = (Vec::new(), Vec::new());
    let raster = jobs.raster.as_ref();
    if let Some(r) = raster {
        r.cast_lines_footprint(l0, l1, &mut cells, &mut cover);
    }
    for line in l0..l1 {
        if cancel.load(Ordering::Relaxed) {
            break;
        }
        for s in 0..g.samples {
            let i = (line - l0) as usize * g.samples as usize + s as usize;
            // Central rays take their hit from the raster; footprints only need the cell's
            // named triangles.
            let pre = raster
                .filter(|_| jobs.central)
                .map(|r| r.hit(cells[i], line, s));
            let cov = cover.get(i).copied();
            p.pulse(
                line,
                s,
                &mut rays,
                &mut hits,
                &mut slots,
                &mut echoes,
                &mut hints,
                pre,
                cov,
                &mut out,
            );
        }
    }
    progress(((l1 - l0) * g.samples) as u64);
    JobOutput {
        points: out,
        rays,
        surface_hits: take_surface_hits(),
    }
}

/// Runs the jobs on the pool in batches and hands their points to `sink` in job order. The
/// sink runs on its own thread, fed through a bounded channel, so writing overlaps with ray
/// casting; the order (and so the bytes written) does not change. The channel holds two
/// batches: while the sink waits for a parallel LAZ compression, the next batch can still be
/// handed over instead of stalling the pool.
fn run_jobs(
    p: &Pulser,
    jobs: &Jobs,
    sink: &mut dyn io::PointSink,
    progress: &(dyn Fn(u64) + Sync),
    cancel: &AtomicBool,
    stats: &mut ScanStats,
) -> Result<(), SimError> {
    use rayon::prelude::*;
    let batch = (rayon::current_num_threads() as u32 * 4).max(8);
    let pool: BufferPool = std::sync::Mutex::new(Vec::new());
    let pool = &pool;
    std::thread::scope(|scope| {
        let (tx, rx) = std::sync::mpsc::sync_channel::<Vec<ScanPoint>>(2 * batch as usize);
        let writer = scope.spawn(move || -> Result<(), io::IoError> {
            for mut pts in rx {
                sink.write(&pts)?;
                pts.clear();
                if let Ok(mut b) = pool.lock() {
                    if b.len() < 64 {
                        b.push(pts);
                    }
                }
            }
            Ok(())
        });
        let mut j0 = 0;
        let mut res: Result<(), SimError> = Ok(());
        while j0 < jobs.count {
            if cancel.load(Ordering::Relaxed) {
                res = Err(SimError::Interrupted);
                break;
            }
            let j1 = (j0 + batch).min(jobs.count);
            let results: Vec<JobOutput> = (j0..j1)
                .into_par_iter()
                .map(|job| simulate_job(p, jobs, job, pool, progress, cancel))
                .collect();
            if cancel.load(Ordering::Relaxed) {
                res = Err(SimError::Interrupted);
                break;
            }
            if !deliver(results, &tx, stats) {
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
    })
}

/// Counts a batch's jobs and sends their points to the sink thread, in job order; false when
/// the sink thread has stopped (its error is then the scan's).
fn deliver(
    results: Vec<JobOutput>,
    tx: &std::sync::mpsc::SyncSender<Vec<ScanPoint>>,
    stats: &mut ScanStats,
) -> bool {
    for r in results {
        stats.points += r.points.len() as u64;
        stats.rays += r.rays;
        stats.surface_hits += r.surface_hits;
        if tx.send(r.points).is_err() {
            return false;
        }
    }
    true
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod realism_tests;
