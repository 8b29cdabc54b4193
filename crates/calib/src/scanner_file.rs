//! The calibrated scanner file: the base scanner with what the scans measured, each value
//! preceded by a comment saying where it came from.

use crate::{Calibration, Result, ScanCalibration};
use scanner::{Resolution, ScannerSpec};

/// Pulses with several returns from which a scan is taken as a pulsed scanner's (a phase
/// scanner records one range per pulse; a few cells can share a point after a registration
/// or merge, hence a floor).
const MULTIPLE_RETURNS_MIN: usize = 10;

/// The base scanner when none is given.
pub const DEFAULT_BASE: &str = "faro-focus-s150";

/// A grid whose cells are filled at least this much is taken as uncropped: its extent is the
/// scanner's field of view.
const UNCROPPED_FILL: f64 = 0.9;

/// The reference reflectance written for a flat noise: returns from surfaces brighter than this
/// at the reference range stay at the floor.
const FLAT_REFERENCE_REFLECTANCE: f64 = 0.05;

/// The calibrated values and where each came from.
struct Calibrated {
    spec: ScannerSpec,
    /// (key, comment) for the values the scans set.
    notes: Vec<(&'static str, String)>,
}

/// The scanner file (TOML text with comments) for `cal`, from its scans' estimates pooled
/// ([`pooled`]).
pub fn write(cal: &Calibration, name: &str) -> Result<String> {
    let c = calibrated(cal, name)?;
    let body = toml::to_string(&c.spec).map_err(|e| crate::CalibError::Input(e.to_string()))?;
    let mut out = format!(
        "# Scanner file written by `bim2scan calibrate` ({} {}) from {}.\n# Values without a \
         comment are the base scanner's ({}); the report (calibration.md) shows every fit.\n",
        cal.tool,
        cal.version,
        cal.scans
            .iter()
            .map(|s| format!("{} ({})", s.file, s.scan))
            .collect::<Vec<_>>()
            .join(", "),
        cal.base
    );
    for line in body.lines() {
        let key = line.split(['=', ' ']).next().unwrap_or("");
        for (k, note) in &c.notes {
            if *k == key || (line.starts_with("[[resolutions]]") && *k == "resolutions") {
                out.push_str(&format!("# {note}\n"));
            }
        }
        out.push_str(line);
        out.push('\n');
    }
    // The file must be one `scan --scanner` accepts.
    ScannerSpec::from_toml(&out, name)?;
    Ok(out)
}

/// The base scanner: what a scan cannot tell, loaded once per calibration.
#[derive(Clone, Debug)]
pub struct Base {
    /// The preset name or scanner file as given.
    pub name: String,
    /// Its scanner.
    pub spec: ScannerSpec,
}

impl Base {
    /// Loads the preset or scanner file `name`.
    pub fn load(name: &str) -> Result<Base> {
        Ok(Base {
            name: name.to_string(),
            spec: scanner::load(name)?,
        })
    }
}

/// The base scanner with what scan `s` measured (its beam included where fitted).
pub fn measured_spec(base: &Base, s: &ScanCalibration, name: &str) -> ScannerSpec {
    scan_calibrated(base, s, name).spec
}

fn calibrated(cal: &Calibration, name: &str) -> Result<Calibrated> {
    if cal.scans.is_empty() {
        return Err(crate::CalibError::Input("no scan was calibrated".into()));
    }
    let s = pooled(&cal.scans);
    let mut c = scan_calibrated(&Base::load(&cal.base)?, &s, name);
    if cal.scans.len() > 1 {
        c.spec.description = format!("calibrated from {} scans", cal.scans.len());
        c.notes.push((
            "description",
            format!(
                "pooled over {} scans: the steps, field of view, intensity and dropouts of the \
                 largest ({}, {}); the range noise over every scan's flat patches; the beam over \
                 every scan's modelled edges; the returns of all",
                cal.scans.len(),
                s.file,
                s.scan
            ),
        ));
    }
    Ok(c)
}

/// The estimates of several scans of one scanner as one: the largest scan's, with the range
/// noise pooled over every scan's patches (σ² weighted by patches), the footprint scale over
/// every scan's modelled edges (weighted by them), and the returns of all scans.
pub fn pooled(scans: &[ScanCalibration]) -> ScanCalibration {
    let mut out = scans
        .iter()
        .max_by_key(|s| s.points)
        .cloned()
        .expect("at least one scan");
    if scans.len() < 2 {
        return out;
    }
    let noisy: Vec<&crate::patches::Noise> =
        scans.iter().filter_map(|s| s.noise.as_ref()).collect();
    if let Some(n) = out.noise.as_mut() {
        let patches: usize = noisy.iter().map(|n| n.patches).sum();
        let var = noisy
            .iter()
            .map(|n| n.patches as f64 * n.sigma_m.value.powi(2))
            .sum::<f64>()
            / patches.max(1) as f64;
        n.sigma_m.value = var.sqrt();
        n.sigma_m.samples = patches;
        n.patches = patches;
    }
    let fits: Vec<&crate::beam::BeamFit> = scans.iter().filter_map(|s| s.beam.as_ref()).collect();
    if let Some(b) = out.beam.as_mut() {
        let edges: usize = fits.iter().map(|f| f.edges_modelled).sum();
        let k = fits
            .iter()
            .map(|f| f.edges_modelled as f64 * f.scale.value)
            .sum::<f64>()
            / edges.max(1) as f64;
        let ratio = k / b.scale.value;
        b.scale.value = k;
        b.scale.samples = edges;
        b.exit_diameter_m *= ratio;
        b.divergence_rad *= ratio;
        b.footprint_sigma_m *= ratio;
        b.edges_modelled = edges;
    }
    out.multiple_returns = scans.iter().map(|s| s.multiple_returns).sum();
    out.max_returns_per_pulse = scans
        .iter()
        .map(|s| s.max_returns_per_pulse)
        .max()
        .unwrap_or(0);
    out.points = scans.iter().map(|s| s.points).sum();
    out
}

fn scan_calibrated(base: &Base, s: &ScanCalibration, name: &str) -> Calibrated {
    let mut spec = base.spec.clone();
    let mut notes = Vec::new();
    spec.name = name.to_string();
    spec.description = format!("calibrated from {} ({})", s.file, s.scan);
    spec.source = format!(
        "bim2scan calibrate from {}; values it could not measure from {}",
        s.file, base.name
    );
    let (h, v) = (&s.steps.horizontal_step_deg, &s.steps.vertical_step_deg);
    let per_turn = |step: f64| (360.0 / step).round() as u32;
    let mirror = (per_turn(v.value) != per_turn(h.value)).then(|| per_turn(v.value));
    spec.resolutions = vec![Resolution {
        name: "calibrated".into(),
        points_per_360: per_turn(h.value),
        mirror_points_per_360: mirror,
    }];
    spec.default_resolution = "calibrated".into();
    notes.push((
        "resolutions",
        format!(
            "steps measured on the grid: horizontal {:.5}° ± {:.1e}°, vertical {:.5}° ± {:.1e}° \
             (median neighbour angles, {} and {} pairs)",
            h.value, h.std_error, v.value, v.std_error, h.samples, v.samples
        ),
    ));
    notes.push(("default_resolution", "the measured grid".into()));
    field_of_view(&mut spec, &mut notes, s);
    returns(&mut spec, &mut notes, s);
    noise(&mut spec, &mut notes, s);
    beam(&mut spec, &mut notes, s);
    dropouts(&mut spec, &mut notes, s);
    intensity(&mut spec, &mut notes, s);
    Calibrated { spec, notes }
}

/// The intensity mode, and for normalised intensity its incidence exponent.
fn intensity(spec: &mut ScannerSpec, notes: &mut Vec<(&'static str, String)>, s: &ScanCalibration) {
    if let Some(i) = &s.intensity {
        spec.intensity = if i.normalised {
            scanner::IntensityMode::Normalised
        } else {
            scanner::IntensityMode::Raw
        };
        notes.push((
            "intensity",
            format!(
                "intensity changes by {:+.0} % per doubling of range on flat patches",
                100.0 * i.change_per_range_doubling
            ),
        ));
        if i.normalised {
            let c = (i.incidence_exponent * 100.0).round() / 100.0;
            spec.intensity_incidence_exponent = Some(c.clamp(0.0, 5.0));
            notes.push((
                "intensity_incidence_exponent",
                format!("intensity ∝ cos(incidence)^{c:.2} on flat patches (log-linear fit)"),
            ));
        }
    }
}

fn field_of_view(
    spec: &mut ScannerSpec,
    notes: &mut Vec<(&'static str, String)>,
    s: &crate::ScanCalibration,
) {
    let st = &s.steps;
    if st.fill >= UNCROPPED_FILL {
        spec.horizontal_fov_deg = (st.horizontal_fov_deg * 10.0).round() / 10.0;
        spec.vertical_fov_deg = (st.vertical_fov_deg * 10.0).round() / 10.0;
        notes.push((
            "horizontal_fov_deg",
            "the grid's extent (uncropped scan)".into(),
        ));
        notes.push((
            "vertical_fov_deg",
            "the grid's extent (uncropped scan)".into(),
        ));
    } else {
        notes.push((
            "horizontal_fov_deg",
            format!(
                "the base's: the scan is cropped ({:.0} % of its {:.1}° × {:.1}° grid filled)",
                100.0 * st.fill,
                st.horizontal_fov_deg,
                st.vertical_fov_deg
            ),
        ));
    }
}

fn noise(
    spec: &mut ScannerSpec,
    notes: &mut Vec<(&'static str, String)>,
    s: &crate::ScanCalibration,
) {
    let Some(n) = &s.noise else { return };
    spec.range_noise_m = n.sigma_m.value;
    spec.range_noise_ref_range_m = n.reference_range_m;
    notes.push((
        "range_noise_m",
        format!(
            "instrument range noise on {} flat patches: {:.2} mm ± {:.2} mm (roughness removed: \
             {:.0} % of the 5 × 5 variance was the surfaces')",
            n.patches,
            1e3 * n.sigma_m.value,
            1e3 * n.sigma_m.std_error,
            100.0 * n.roughness_share
        ),
    ));
    let flat = n.range_exponent < 0.5;
    notes.push((
        "range_noise_ref_range_m",
        if flat {
            "the farthest measured range: the noise holds flat up to it".to_string()
        } else {
            "the patches' median range".to_string()
        },
    ));
    if flat {
        // Flat over the measured ranges: the floor keeps σ at σ_ref below the reference range,
        // set to the farthest measured bin so it holds across them.
        if let Some(far) = n.against_range.last() {
            spec.range_noise_ref_range_m = far.x_max;
        }
        spec.range_noise_floor = 1.0;
        // σ = σ_ref·√(P_ref/P) above the floor: a dark reference keeps weaker returns at the
        // floor too, so the noise stays flat over the measured ranges and surfaces.
        spec.range_noise_ref_reflectance = FLAT_REFERENCE_REFLECTANCE;
        notes.push((
            "range_noise_ref_reflectance",
            format!(
                "{FLAT_REFERENCE_REFLECTANCE}: the flat noise holds down to dark surfaces at the farthest range"
            ),
        ));
        notes.push((
            "range_noise_floor",
            format!(
                "noise flat over the measured ranges (σ ∝ R^{:.2}): floored at σ_ref",
                n.range_exponent
            ),
        ));
    }
}

/// Several returns per pulse: a pulsed (waveform) scanner recording up to the most seen.
fn returns(spec: &mut ScannerSpec, notes: &mut Vec<(&'static str, String)>, s: &ScanCalibration) {
    let share = s.multiple_returns as f64 / s.points.max(1) as f64;
    if s.multiple_returns < MULTIPLE_RETURNS_MIN || s.max_returns_per_pulse < 2 {
        return;
    }
    spec.ranging = scanner::Ranging::Pulse;
    spec.max_returns = (s.max_returns_per_pulse as u32).min(15);
    let why = format!(
        "{} pulses ({:.3} % of the points) recorded several returns, up to {}: pulsed ranging \
         (echoes apart by more than half the base's pulse length)",
        s.multiple_returns,
        100.0 * share,
        s.max_returns_per_pulse
    );
    notes.push(("ranging", why.clone()));
    notes.push(("max_returns", why));
}

/// The fitted beam footprint, and the instrument noise without the footprint's spread the
/// simulation adds on slanted surfaces.
fn beam(spec: &mut ScannerSpec, notes: &mut Vec<(&'static str, String)>, s: &ScanCalibration) {
    let Some(b) = &s.beam else { return };
    spec.beam_divergence_rad = b.divergence_rad;
    spec.beam_exit_diameter_m = b.exit_diameter_m;
    let why = format!(
        "the base's footprint × {:.2} ± {:.2}, fitted to the mixed pixels: {:.0} % of {} depth \
         edges, {:.0} % by the straight-step model of {} of them",
        b.scale.value,
        b.scale.std_error,
        100.0 * s.mixed_pixels.mixed_share,
        s.mixed_pixels.edges,
        100.0 * b.modelled_share,
        b.edges_modelled,
    );
    notes.push(("beam_divergence_rad", why.clone()));
    notes.push(("beam_exit_diameter_m", why));
    let Some(n) = &s.noise else { return };
    let measured = n.sigma_m.value;
    // The footprint's spread never takes more than three quarters of the variance.
    let instrument = (measured.powi(2) - b.footprint_sigma_m.powi(2))
        .max(0.25 * measured.powi(2))
        .sqrt();
    spec.range_noise_m = instrument;
    notes.push((
        "range_noise_m",
        format!(
            "the footprint's median spread on the patches at the fitted beam ({:.2} mm) taken \
             out in quadrature: {:.2} mm",
            1e3 * b.footprint_sigma_m,
            1e3 * instrument
        ),
    ));
}

fn dropouts(
    spec: &mut ScannerSpec,
    notes: &mut Vec<(&'static str, String)>,
    s: &crate::ScanCalibration,
) {
    // Weak returns are told by normalised intensity / range² only.
    let normalised = s.intensity.as_ref().is_some_and(|i| i.normalised);
    if let (true, Some(w)) = (normalised, &s.dropouts.weak_decades) {
        spec.weak_dropout_decades = w.value.clamp(0.0, 20.0);
        notes.push((
            "weak_dropout_decades",
            format!(
                "dropouts rise as returns weaken: from none to all over {:.2} ± {:.2} decades \
                 of normalised intensity / range² (maximum likelihood over {} surface cells; \
                 the floor itself stays the base's maximum range)",
                w.value, w.std_error, w.samples
            ),
        ));
    }
    if let Some(a) = &s.dropouts.grazing_start_deg {
        spec.grazing_dropout_start_deg = a.value.clamp(0.0, 89.0);
        notes.push((
            "grazing_dropout_start_deg",
            format!(
                "grazing dropouts from {:.1}° ± {:.1}° of incidence (maximum likelihood over {} \
                 surface cells past 30°)",
                a.value, a.std_error, a.samples
            ),
        ));
    }
}
