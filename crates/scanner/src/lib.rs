//! Terrestrial laser scanner models: presets, the rotating-head/rotating-mirror scan pattern,
//! the beam (footprint sub-rays) and the measurement error model.
//!
//! A scanner is described by a [`ScannerSpec`] (a TOML file of ours; presets are shipped in
//! `presets/`). Users pick the timing either the vendor way (a resolution setting such as
//! FARO's `1/5`, plus a pulse rate) or the HELIOS++ way (pulse frequency, mirror scan frequency,
//! head rotation speed); both resolve to a [`ScanGrid`] of mirror lines × samples.
//!
//! ```
//! let spec = scanner::preset("faro-focus-s150").unwrap();
//! let grid = scanner::ScanGrid::resolve(&spec, &scanner::Timing::Resolution("1/5".into()), None).unwrap();
//! assert_eq!(grid.panorama_columns(), 8192);
//! assert_eq!(grid.panorama_rows(), 3413);
//! assert_eq!(grid.pulses(), 27_959_296);
//! ```
#![deny(missing_docs)]

use geom::DVec3;
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

mod beam;
pub use beam::{BeamPattern, SubRay};

/// Errors of scanner configuration.
#[derive(Debug, thiserror::Error)]
pub enum ScannerError {
    /// Unknown preset name.
    #[error("unknown scanner preset '{0}'{hint}; run `bim2scan scanners` for the list, or pass a scanner TOML file", hint = closest_preset(.0).map(|p| format!(" (did you mean '{p}'?)")).unwrap_or_default())]
    UnknownPreset(String),
    /// A scanner file could not be read or parsed.
    #[error("{path}: {message}")]
    File {
        /// Path of the scanner file.
        path: String,
        /// What is wrong (with line/column when known).
        message: String,
    },
    /// The requested settings are impossible for this scanner.
    #[error("scanner '{scanner}': {message}")]
    Settings {
        /// Scanner name.
        scanner: String,
        /// What is wrong and what is allowed.
        message: String,
    },
}

/// A named resolution setting.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Resolution {
    /// Setting name as on the device (`1/5`, `6mm`, `high` …).
    pub name: String,
    /// Pulses per full 360° of head rotation, and of mirror rotation unless
    /// `mirror_points_per_360` says otherwise.
    pub points_per_360: u32,
    /// Pulses per full 360° of mirror rotation when the vertical step differs from the
    /// horizontal one (real scanners' settings often do; `bim2scan calibrate` writes it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mirror_points_per_360: Option<u32>,
}

fn d_ref_range() -> f64 {
    10.0
}
fn d_ref_refl() -> f64 {
    0.9
}
fn d_subrays() -> u32 {
    19
}
fn d_pulse_len() -> f64 {
    4.0
}
fn d_one() -> u32 {
    1
}
fn d_grazing() -> f64 {
    75.0
}
fn d_floor() -> f64 {
    0.1
}
fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// What the intensity of a point measures.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum IntensityMode {
    /// The received power, in log scale between the weakest detectable and the strongest
    /// return: it falls with range (design/domain-notes.md §3.4).
    #[default]
    Raw,
    /// Vendor-normalised, as most scanners deliver it: the received power with the range
    /// dependence removed (P·R², the surface's reflectance times its BRDF at the incidence),
    /// linear, 1 = a white Lambertian target at normal incidence.
    Normalised,
}

impl IntensityMode {
    fn is_raw(&self) -> bool {
        *self == IntensityMode::Raw
    }
}

/// How the scanner turns the returned light into one range.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Ranging {
    /// Phase-shift (FARO, Z+F): one range per pulse, the power-weighted mean of everything in
    /// the footprint, so footprints straddling an edge give mixed pixels between foreground and
    /// background ("comet tails").
    #[default]
    Phase,
    /// Pulsed / waveform digitising (Leica, RIEGL, Trimble): echoes separate when farther apart
    /// than half the pulse length; up to `max_returns` echoes per pulse.
    Pulse,
}

/// A scanner description (the scanner file format; see `presets/*.toml`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ScannerSpec {
    /// Short name (`faro-focus-s150`).
    pub name: String,
    /// One-line description.
    pub description: String,
    /// Where the numbers come from (datasheet, paper).
    pub source: String,
    /// Laser wavelength.
    pub wavelength_nm: f64,
    /// Horizontal field of view (degrees).
    pub horizontal_fov_deg: f64,
    /// Vertical field of view (degrees). Above 180° the scanner is panoramic: the mirror sweeps
    /// over the zenith and each mirror line covers both sides of the head, so the head turns
    /// only half the horizontal field of view.
    pub vertical_fov_deg: f64,
    /// Centre elevation of the vertical field for non-panoramic scanners (degrees).
    #[serde(default)]
    pub vertical_center_deg: f64,
    /// Minimum range (m).
    pub min_range_m: f64,
    /// Maximum range (m) at 90 % reflectance.
    pub max_range_m: f64,
    /// Range noise, 1σ (m), at the reference range, reflectance and pulse rate.
    pub range_noise_m: f64,
    /// Reference range of `range_noise_m`.
    #[serde(default = "d_ref_range")]
    pub range_noise_ref_range_m: f64,
    /// Reference reflectance of `range_noise_m`.
    #[serde(default = "d_ref_refl")]
    pub range_noise_ref_reflectance: f64,
    /// Pulse rate at which `range_noise_m` holds (noise grows with √rate). Default: the default rate.
    #[serde(default)]
    pub range_noise_ref_rate_hz: Option<f64>,
    /// Systematic ranging error bound (m): a per-scan constant bias in ±this.
    #[serde(default)]
    pub ranging_error_m: f64,
    /// Angular noise, 1σ (rad), on both angles.
    pub angular_accuracy_rad: f64,
    /// Beam divergence, full angle at 1/e (rad).
    pub beam_divergence_rad: f64,
    /// Beam diameter at the exit window, 1/e (m).
    #[serde(default)]
    pub beam_exit_diameter_m: f64,
    /// Sub-rays sampling the beam footprint (1 = central ray only).
    #[serde(default = "d_subrays")]
    pub subrays: u32,
    /// Pulse length (ns): returns closer than c·τ/2 merge into one (mixed pixels).
    #[serde(default = "d_pulse_len")]
    pub pulse_length_ns: f64,
    /// Ranging principle (phase: mixed pixels; pulse: separate echoes).
    #[serde(default)]
    pub ranging: Ranging,
    /// Returns recorded per pulse (pulse ranging only; 1 = first return).
    #[serde(default = "d_one")]
    pub max_returns: u32,
    /// Incidence angle (degrees) above which returns drop out with a probability rising
    /// quadratically to 1 at 90° (design/domain-notes.md §3.4).
    #[serde(default = "d_grazing")]
    pub grazing_dropout_start_deg: f64,
    /// Weak returns drop out too: within this many decades of the detection power
    /// ([`ScannerSpec::min_power`]) a return is lost with a probability falling linearly in
    /// log power from 1 at the detection power to 0 this many decades above it (0 = only the
    /// hard detection limit; `bim2scan calibrate` fits it where a scan shows dropouts rising
    /// as returns weaken).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub weak_dropout_decades: f64,
    /// What intensity measures (default raw received power; `bim2scan calibrate` sets
    /// `normalised` for scanners whose intensity does not fall with range).
    #[serde(default, skip_serializing_if = "IntensityMode::is_raw")]
    pub intensity: IntensityMode,
    /// Normalised intensity only: its incidence dependence c, intensity = P·R² · cos(α)^(c−1),
    /// so that a Lambertian surface gives ρ·cos(α)^c (0: the vendor removes the incidence as
    /// well; unset: the physical BRDF, c = 1 for Lambertian surfaces). `bim2scan calibrate`
    /// fits it on flat patches.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub intensity_incidence_exponent: Option<f64>,
    /// Noise floor as a share of `range_noise_m` (strong returns are never quieter).
    #[serde(default = "d_floor")]
    pub range_noise_floor: f64,
    /// Selectable pulse (measurement) rates.
    pub pulse_rates_hz: Vec<f64>,
    /// Pulse rate used when none is given.
    pub default_pulse_rate_hz: f64,
    /// Resolution used when none is given.
    pub default_resolution: String,
    /// Highest mirror (scan) frequency, if limited.
    #[serde(default)]
    pub max_scan_freq_hz: Option<f64>,
    /// Highest head rotation speed (°/s), if limited.
    #[serde(default)]
    pub max_head_rotation_deg_s: Option<f64>,
    /// Resolution settings.
    pub resolutions: Vec<Resolution>,
}

const PRESETS: &[(&str, &str)] = &[
    (
        "faro-focus-s150",
        include_str!("../presets/faro-focus-s150.toml"),
    ),
    ("leica-rtc360", include_str!("../presets/leica-rtc360.toml")),
    ("leica-p50", include_str!("../presets/leica-p50.toml")),
    (
        "zf-imager-5016",
        include_str!("../presets/zf-imager-5016.toml"),
    ),
];

/// Names of the built-in presets.
pub fn preset_names() -> Vec<&'static str> {
    PRESETS.iter().map(|p| p.0).collect()
}

/// The TOML text of a preset (to copy and edit).
pub fn preset_toml(name: &str) -> Option<&'static str> {
    PRESETS
        .iter()
        .find(|p| p.0.eq_ignore_ascii_case(name.trim()))
        .map(|p| p.1)
}

/// The preset name closest to `name` (edit distance), for "did you mean".
pub fn closest_preset(name: &str) -> Option<&'static str> {
    let name = name.to_ascii_lowercase();
    PRESETS
        .iter()
        .map(|p| (edit_distance(&name, p.0), p.0))
        .filter(|(d, p)| *d <= p.len() / 2)
        .min()
        .map(|(_, p)| p)
}

/// Levenshtein distance of two short strings.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for j in 0..b.len() {
            let cur = row[j + 1];
            row[j + 1] = (prev + (ca != b[j]) as usize).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// A built-in preset by name.
pub fn preset(name: &str) -> Result<ScannerSpec, ScannerError> {
    let text = preset_toml(name).ok_or_else(|| ScannerError::UnknownPreset(name.to_string()))?;
    ScannerSpec::from_toml(
        text,
        &format!("<preset {}>", name.trim().to_ascii_lowercase()),
    )
}

/// A preset name or a path to a scanner TOML file.
pub fn load(name_or_path: &str) -> Result<ScannerSpec, ScannerError> {
    if let Some(t) = preset_toml(name_or_path) {
        return ScannerSpec::from_toml(t, name_or_path);
    }
    let p = std::path::Path::new(name_or_path);
    if p.extension().is_some_and(|e| e == "toml") || p.exists() {
        let text = std::fs::read_to_string(p).map_err(|e| ScannerError::File {
            path: name_or_path.into(),
            message: format!("cannot read: {e}"),
        })?;
        return ScannerSpec::from_toml(&text, name_or_path);
    }
    Err(ScannerError::UnknownPreset(name_or_path.to_string()))
}

impl ScannerSpec {
    /// Parses and validates a scanner file.
    pub fn from_toml(text: &str, path: &str) -> Result<Self, ScannerError> {
        let spec: ScannerSpec = toml::from_str(text).map_err(|e| ScannerError::File {
            path: path.into(),
            message: e.to_string(),
        })?;
        spec.validate().map_err(|m| ScannerError::File {
            path: path.into(),
            message: m,
        })?;
        Ok(spec)
    }

    fn validate(&self) -> Result<(), String> {
        let pos = |v: f64, n: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("'{n}' must be a positive number, got {v}"))
            }
        };
        let nonneg = |v: f64, n: &str| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(format!("'{n}' must be zero or positive, got {v}"))
            }
        };
        pos(self.horizontal_fov_deg, "horizontal_fov_deg")?;
        pos(self.vertical_fov_deg, "vertical_fov_deg")?;
        if self.horizontal_fov_deg > 360.0 || self.vertical_fov_deg > 360.0 {
            return Err("fields of view cannot exceed 360°".into());
        }
        pos(self.max_range_m, "max_range_m")?;
        nonneg(self.min_range_m, "min_range_m")?;
        if self.min_range_m >= self.max_range_m {
            return Err(format!(
                "min_range_m ({}) must be below max_range_m ({})",
                self.min_range_m, self.max_range_m
            ));
        }
        nonneg(self.range_noise_m, "range_noise_m")?;
        nonneg(self.angular_accuracy_rad, "angular_accuracy_rad")?;
        nonneg(self.beam_divergence_rad, "beam_divergence_rad")?;
        nonneg(self.beam_exit_diameter_m, "beam_exit_diameter_m")?;
        nonneg(self.ranging_error_m, "ranging_error_m")?;
        pos(self.default_pulse_rate_hz, "default_pulse_rate_hz")?;
        pos(self.range_noise_ref_range_m, "range_noise_ref_range_m")?;
        pos(
            self.range_noise_ref_reflectance,
            "range_noise_ref_reflectance",
        )?;
        if self.subrays == 0 {
            return Err("'subrays' must be at least 1".into());
        }
        if self.max_returns == 0 || self.max_returns > 15 {
            return Err(format!(
                "'max_returns' must be 1 to 15 (LAS limit), got {}",
                self.max_returns
            ));
        }
        if let Some(c) = self.intensity_incidence_exponent {
            if !(0.0..=5.0).contains(&c) {
                return Err(format!(
                    "'intensity_incidence_exponent' must be within 0..=5, got {c}"
                ));
            }
        }
        if !(self.weak_dropout_decades >= 0.0 && self.weak_dropout_decades <= 20.0) {
            return Err(format!(
                "'weak_dropout_decades' must be within 0..=20, got {}",
                self.weak_dropout_decades
            ));
        }
        if !(self.grazing_dropout_start_deg >= 0.0 && self.grazing_dropout_start_deg <= 90.0) {
            return Err(format!(
                "'grazing_dropout_start_deg' must be within 0..=90, got {}",
                self.grazing_dropout_start_deg
            ));
        }
        nonneg(self.range_noise_floor, "range_noise_floor")?;
        if self.resolutions.is_empty() {
            return Err("at least one entry in 'resolutions' is needed".into());
        }
        for r in &self.resolutions {
            if r.points_per_360 < 8 || r.mirror_points_per_360.is_some_and(|m| m < 8) {
                return Err(format!(
                    "resolution '{}' has too few points_per_360 ({})",
                    r.name, r.points_per_360
                ));
            }
        }
        if !self
            .resolutions
            .iter()
            .any(|r| r.name == self.default_resolution)
        {
            return Err(format!(
                "default_resolution '{}' is not one of the resolutions",
                self.default_resolution
            ));
        }
        Ok(())
    }

    /// True when the mirror sweeps over the zenith (vertical FOV above 180°).
    pub fn panoramic(&self) -> bool {
        self.vertical_fov_deg > 180.0
    }

    /// Range noise σ (m) for a return at `range` with reflectance `rho`, incidence cosine
    /// `cos_inc`, at pulse rate `rate`: σ = σ_ref · √(P_ref/P) · √(rate/rate_ref) with the
    /// Lambertian received power P ∝ ρ·cos α / R² (design/domain-notes.md §3.1), floored at
    /// 10 % of σ_ref.
    pub fn range_sigma(&self, range: f64, rho: f64, cos_inc: f64, rate: f64) -> f64 {
        let p = rho.max(1e-3) * cos_inc.clamp(0.087, 1.0) / (range * range).max(1e-6);
        self.range_sigma_power(p, rate)
    }

    /// Relative received power of the reference condition (ρ_ref / R_ref², normal incidence).
    pub fn reference_power(&self) -> f64 {
        self.range_noise_ref_reflectance
            / (self.range_noise_ref_range_m * self.range_noise_ref_range_m)
    }

    /// Weakest detectable relative received power: a 90 % Lambertian target at normal
    /// incidence is seen up to `max_range_m`, darker ones to R_max·√(ρ/0.9).
    pub fn min_power(&self) -> f64 {
        0.9 / (self.max_range_m * self.max_range_m)
    }

    /// Range noise σ (m) for relative received power `p` (ρ·BRDF/R², see
    /// [`ScannerSpec::range_sigma`]) at pulse rate `rate`: σ_ref·√(P_ref/P)·√(rate/rate_ref),
    /// floored at `range_noise_floor`·σ_ref.
    pub fn range_sigma_power(&self, p: f64, rate: f64) -> f64 {
        let rate_ref = self
            .range_noise_ref_rate_hz
            .unwrap_or(self.default_pulse_rate_hz);
        (self.range_noise_m
            * (self.reference_power() / p.max(1e-12)).sqrt()
            * (rate / rate_ref).sqrt())
        .max(self.range_noise_floor * self.range_noise_m)
    }

    /// Footprint diameter (1/e, m) at `range`.
    pub fn footprint_m(&self, range: f64) -> f64 {
        self.beam_exit_diameter_m + self.beam_divergence_rad * range
    }

    /// Extra range spread on slanted surfaces, σ_geom = D(R)/4 · tan α (α clipped at 85°;
    /// design/domain-notes.md §3.1).
    pub fn footprint_sigma(&self, range: f64, cos_inc: f64) -> f64 {
        let c = cos_inc.clamp(0.087, 1.0);
        self.footprint_m(range) / 4.0 * (1.0 - c * c).sqrt() / c
    }

    /// Probability that a return of relative power `power` (see [`ScannerSpec::min_power`])
    /// at incidence angle `inc_deg` drops out: grazing and weak-return dropouts are
    /// independent, 1 − (1 − p_grazing)(1 − p_weak).
    pub fn dropout_probability(&self, inc_deg: f64, power: f64) -> f64 {
        1.0 - (1.0 - self.grazing_dropout(inc_deg)) * (1.0 - self.weak_dropout(power))
    }

    /// Probability that a return of relative power `power` drops out for being weak:
    /// 1 − log10(P / P_min) / `weak_dropout_decades`, within 0..=1 (0 when the decades are 0).
    pub fn weak_dropout(&self, power: f64) -> f64 {
        let d = self.weak_dropout_decades;
        if d <= 0.0 {
            return 0.0;
        }
        let decades = (power.max(1e-300) / self.min_power()).log10();
        (1.0 - decades / d).clamp(0.0, 1.0)
    }

    /// Probability that a return at incidence angle `inc_deg` drops out.
    pub fn grazing_dropout(&self, inc_deg: f64) -> f64 {
        let a0 = self.grazing_dropout_start_deg;
        if inc_deg <= a0 || a0 >= 90.0 {
            0.0
        } else {
            (((inc_deg - a0) / (90.0 - a0)).min(1.0)).powi(2)
        }
    }
}

/// How the user sets the scan timing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Timing {
    /// Vendor style: a named resolution setting (`1/5`); the pulse rate is given separately.
    Resolution(String),
    /// HELIOS++ style rates.
    Rates {
        /// Pulse frequency (Hz).
        pulse_freq_hz: f64,
        /// Mirror (scan) frequency: full mirror revolutions per second.
        scan_freq_hz: f64,
        /// Head rotation speed (°/s).
        head_rotate_deg_s: f64,
    },
}

/// The derived angular grid and timing of one scan.
///
/// Mirror line `l` is emitted at head angle `head_start + l·head_step`; its sample `j` at mirror
/// angle `mirror_start + j·mirror_step` (0 = horizontal forward, π/2 = zenith, beyond π/2 the beam
/// points behind the head). Pulse `(l, j)` is emitted at `l·line_period + j / pulse_rate`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScanGrid {
    /// Mirror lines (head steps).
    pub lines: u32,
    /// Pulses per line inside the vertical FOV.
    pub samples: u32,
    /// Head angle of line 0 (rad, relative to the station heading).
    pub head_start_rad: f64,
    /// Head step per line (rad).
    pub head_step_rad: f64,
    /// Mirror angle of sample 0 (rad).
    pub mirror_start_rad: f64,
    /// Mirror step per pulse (rad).
    pub mirror_step_rad: f64,
    /// Pulse rate (Hz).
    pub pulse_rate_hz: f64,
    /// Time per mirror line (s) = 1 / scan frequency.
    pub line_period_s: f64,
    /// True when lines cover both sides of the head.
    pub panoramic: bool,
    /// The resolution setting name, or "rates".
    pub setting: String,
}

impl ScanGrid {
    /// Resolves user timing against a scanner; `hfov_deg` overrides the horizontal FOV.
    pub fn resolve(
        spec: &ScannerSpec,
        timing: &Timing,
        pulse_rate_hz: Option<f64>,
    ) -> Result<ScanGrid, ScannerError> {
        Self::resolve_fov(spec, timing, pulse_rate_hz, None)
    }

    /// As [`ScanGrid::resolve`] with an optional horizontal FOV (degrees) narrower than the scanner's.
    pub fn resolve_fov(
        spec: &ScannerSpec,
        timing: &Timing,
        pulse_rate_hz: Option<f64>,
        hfov_deg: Option<f64>,
    ) -> Result<ScanGrid, ScannerError> {
        let bad = |m: String| ScannerError::Settings {
            scanner: spec.name.clone(),
            message: m,
        };
        let hfov = hfov_deg.unwrap_or(spec.horizontal_fov_deg);
        if !(hfov > 0.0 && hfov <= spec.horizontal_fov_deg) {
            return Err(bad(format!(
                "horizontal FOV must be in (0, {}]°, got {hfov}",
                spec.horizontal_fov_deg
            )));
        }
        let pan = spec.panoramic();
        let vfov = spec.vertical_fov_deg.to_radians();
        // Head turn needed: panoramic scanners see both sides per line.
        let head_turn = if pan {
            (hfov / 2.0).to_radians()
        } else {
            hfov.to_radians()
        };
        let center = if pan {
            PI / 2.0
        } else {
            spec.vertical_center_deg.to_radians()
        };
        match timing {
            Timing::Resolution(name) => {
                let r = spec
                    .resolutions
                    .iter()
                    .find(|r| &r.name == name)
                    .ok_or_else(|| {
                        bad(format!(
                            "resolution '{name}' is not supported; choose one of: {}",
                            spec.resolutions
                                .iter()
                                .map(|r| r.name.as_str())
                                .collect::<Vec<_>>()
                                .join(", ")
                        ))
                    })?;
                let rate = pulse_rate_hz.unwrap_or(spec.default_pulse_rate_hz);
                if !spec.pulse_rates_hz.is_empty()
                    && !spec
                        .pulse_rates_hz
                        .iter()
                        .any(|&p| (p - rate).abs() < 1e-6 * p)
                {
                    return Err(bad(format!(
                        "pulse rate {rate} Hz is not selectable; choose one of {:?}",
                        spec.pulse_rates_hz
                    )));
                }
                let n = r.points_per_360 as f64;
                // The mirror's pulses per turn (the vertical step), the head's (horizontal).
                let nm = r.mirror_points_per_360.unwrap_or(r.points_per_360) as f64;
                let step = TAU / nm;
                let samples = if pan {
                    2 * (nm * (vfov / 2.0) / TAU).round() as u32
                } else {
                    (nm * vfov / TAU).round() as u32
                };
                let lines = (n * head_turn / TAU).round().max(1.0) as u32;
                Ok(ScanGrid {
                    lines,
                    samples,
                    head_start_rad: 0.0,
                    head_step_rad: TAU / n,
                    mirror_start_rad: center - (samples as f64 - 1.0) / 2.0 * step,
                    mirror_step_rad: step,
                    pulse_rate_hz: rate,
                    line_period_s: nm / rate,
                    panoramic: pan,
                    setting: name.clone(),
                })
            }
            Timing::Rates {
                pulse_freq_hz,
                scan_freq_hz,
                head_rotate_deg_s,
            } => {
                let (pf, sf, hr) = (*pulse_freq_hz, *scan_freq_hz, *head_rotate_deg_s);
                let positive = |v: f64| v.is_finite() && v > 0.0;
                if !(positive(pf) && positive(sf) && positive(hr)) {
                    return Err(bad(format!("pulse frequency ({pf}), scan frequency ({sf}) and head rotation ({hr} °/s) must all be positive")));
                }
                if let Some(m) = spec.max_scan_freq_hz {
                    if sf > m {
                        return Err(bad(format!(
                            "scan frequency {sf} Hz exceeds the scanner's maximum {m} Hz"
                        )));
                    }
                }
                if let Some(m) = spec.max_head_rotation_deg_s {
                    if hr > m {
                        return Err(bad(format!(
                            "head rotation {hr} °/s exceeds the scanner's maximum {m} °/s"
                        )));
                    }
                }
                let step = TAU * sf / pf;
                let samples = (vfov / step).floor() as u32;
                if samples < 1 {
                    return Err(bad(format!("scan frequency {sf} Hz is too high for pulse frequency {pf} Hz: not one pulse per line in the {}° vertical FOV", spec.vertical_fov_deg)));
                }
                let head_step = (hr / sf).to_radians();
                let lines = (head_turn / head_step).round() as u32;
                if lines < 1 {
                    return Err(bad(format!(
                        "head rotation {hr} °/s at {sf} Hz covers the FOV in less than one line"
                    )));
                }
                Ok(ScanGrid {
                    lines,
                    samples,
                    head_start_rad: 0.0,
                    head_step_rad: head_step,
                    mirror_start_rad: center - (samples as f64 - 1.0) / 2.0 * step,
                    mirror_step_rad: step,
                    pulse_rate_hz: pf,
                    line_period_s: 1.0 / sf,
                    panoramic: pan,
                    setting: "rates".into(),
                })
            }
        }
    }

    /// Total pulses.
    pub fn pulses(&self) -> u64 {
        self.lines as u64 * self.samples as u64
    }
    /// Columns of the equivalent (azimuth × elevation) panorama.
    pub fn panorama_columns(&self) -> u32 {
        if self.panoramic {
            2 * self.lines
        } else {
            self.lines
        }
    }
    /// Rows of the equivalent panorama.
    pub fn panorama_rows(&self) -> u32 {
        if self.panoramic {
            self.samples / 2
        } else {
            self.samples
        }
    }
    /// The panorama pixel (column, row; row 0 at the top) of pulse `(line, sample)`, as
    /// scanner software shows a scan: azimuth across, elevation down. A panoramic grid's lines
    /// cover both sides of the head: the first half of a line's samples (rising to the zenith)
    /// is column `line`, the second half (falling on the other side) column `line + lines`.
    /// None for pulses outside the grid (and, with an odd number of samples per panoramic line,
    /// for the zenith pulse between the halves).
    pub fn panorama_pixel(&self, line: u32, sample: u32) -> Option<(u32, u32)> {
        if line >= self.lines || sample >= self.samples {
            return None;
        }
        if !self.panoramic {
            return Some((line, self.samples - 1 - sample));
        }
        let half = self.samples / 2;
        if sample < half {
            Some((line, half - 1 - sample))
        } else if sample >= self.samples - half {
            Some((line + self.lines, sample - (self.samples - half)))
        } else {
            None
        }
    }
    /// Scan duration (s).
    pub fn duration_s(&self) -> f64 {
        self.lines as f64 * self.line_period_s
    }
    /// Point spacing (m) on a perpendicular surface at `range`, vertical and horizontal.
    pub fn spacing_at(&self, range: f64) -> (f64, f64) {
        (self.mirror_step_rad * range, self.head_step_rad * range)
    }
    /// Scan frequency (mirror revolutions per second).
    pub fn scan_freq_hz(&self) -> f64 {
        1.0 / self.line_period_s
    }

    /// The grid a scanner setting gives, as `bim2scan scanners --show` prints it.
    pub fn describe(&self, spec: &ScannerSpec) -> String {
        let g = self;
        let (sv, sh) = g.spacing_at(10.0);
        format!(
            "grid: {} columns x {} rows (panorama) = {} pulses ({} mirror lines x {} samples)\n\
             angular step: {:.4} mrad vertical, {:.4} mrad horizontal\n\
             point spacing at 10 m: {:.2} mm vertical, {:.2} mm horizontal\n\
             pulse rate: {} Hz, scan (mirror) frequency: {:.3} Hz, head rotation: {:.4} deg/s\n\
             duration: {:.1} s ({:.1} min)\n\
             fov: {} deg horizontal x {} deg vertical, range {}-{} m",
            g.panorama_columns(),
            g.panorama_rows(),
            g.pulses(),
            g.lines,
            g.samples,
            g.mirror_step_rad * 1e3,
            g.head_step_rad * 1e3,
            sv * 1e3,
            sh * 1e3,
            g.pulse_rate_hz,
            g.scan_freq_hz(),
            g.head_step_rad.to_degrees() * g.scan_freq_hz(),
            g.duration_s(),
            g.duration_s() / 60.0,
            spec.horizontal_fov_deg,
            spec.vertical_fov_deg,
            spec.min_range_m,
            spec.max_range_m
        )
    }
    /// Head angle (rad) of a line, including the station heading.
    #[inline]
    pub fn head_angle(&self, line: u32, heading_rad: f64) -> f64 {
        heading_rad + self.head_start_rad + line as f64 * self.head_step_rad
    }
    /// Head angle (rad) of every line, including the station heading.
    pub fn head_angles(&self, heading_rad: f64) -> Vec<f64> {
        (0..self.lines)
            .map(|l| self.head_angle(l, heading_rad))
            .collect()
    }
    /// Mirror angle (rad) of every sample of a line.
    pub fn mirror_angles(&self) -> Vec<f64> {
        (0..self.samples).map(|s| self.mirror_angle(s)).collect()
    }
    /// Mirror angle (rad) of a sample.
    #[inline]
    pub fn mirror_angle(&self, sample: u32) -> f64 {
        self.mirror_start_rad + sample as f64 * self.mirror_step_rad
    }
    /// Unit beam direction in the scanner frame (Z up) for a head and mirror angle.
    #[inline]
    pub fn direction_from_angles(head: f64, mirror: f64) -> DVec3 {
        geom::direction_from_angles(head, mirror)
    }
    /// Unit direction of pulse `(line, sample)`.
    #[inline]
    pub fn direction(&self, line: u32, sample: u32, heading_rad: f64) -> DVec3 {
        Self::direction_from_angles(
            self.head_angle(line, heading_rad),
            self.mirror_angle(sample),
        )
    }
    /// Emission time (s from scan start) of pulse `(line, sample)`.
    #[inline]
    pub fn pulse_time(&self, line: u32, sample: u32) -> f64 {
        line as f64 * self.line_period_s + sample as f64 / self.pulse_rate_hz
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn preset_names_ignore_case_and_suggest() {
        assert_eq!(preset("FARO-Focus-S150").unwrap().name, "faro-focus-s150");
        let e = preset("faro-focus-s15").unwrap_err().to_string();
        assert!(e.contains("did you mean 'faro-focus-s150'"), "{e}");
        let e = preset("zzz").unwrap_err().to_string();
        assert!(!e.contains("did you mean"), "{e}");
    }

    #[test]
    fn a_resolution_may_step_the_mirror_finer_than_the_head() {
        // 0.25° between lines, 0.0625° along a line (1440 and 5760 pulses per turn).
        let mut s = preset("faro-focus-s150").unwrap();
        s.resolutions.push(Resolution {
            name: "uneven".into(),
            points_per_360: 1440,
            mirror_points_per_360: Some(5760),
        });
        let g = ScanGrid::resolve(&s, &Timing::Resolution("uneven".into()), None).unwrap();
        assert!((g.head_step_rad.to_degrees() - 0.25).abs() < 1e-12);
        assert!((g.mirror_step_rad.to_degrees() - 0.0625).abs() < 1e-12);
        // Panoramic: the head turns half the 360° field, the mirror line spans the 300° one.
        assert_eq!(g.lines, 720);
        assert_eq!(g.samples, 2 * (5760.0_f64 * 150.0 / 360.0).round() as u32);
        // A mirror turn takes 5760 pulses.
        assert!((g.line_period_s - 5760.0 / g.pulse_rate_hz).abs() < 1e-15);
    }

    #[test]
    fn faro_grids() {
        let s = preset("faro-focus-s150").unwrap();
        let g = ScanGrid::resolve(&s, &Timing::Resolution("1/5".into()), None).unwrap();
        assert_eq!(
            (g.panorama_columns(), g.panorama_rows(), g.pulses()),
            (8192, 3413, 27_959_296)
        );
        // Spacing ≈ 7.7 mm at 10 m.
        assert!((g.spacing_at(10.0).0 - 0.00767).abs() < 1e-4);
        // Elevation span: symmetric about the zenith, lowest ≈ −60°.
        let lowest = g.mirror_angle(0).to_degrees();
        assert!((lowest + 60.0).abs() < 0.05, "{lowest}");
        assert!((g.mirror_angle(g.samples - 1).to_degrees() - 240.0).abs() < 0.05);
        for (r, n) in [
            ("1/1", 40960),
            ("1/2", 20480),
            ("1/4", 10240),
            ("1/8", 5120),
            ("1/10", 4096),
            ("1/16", 2560),
            ("1/20", 2048),
            ("1/32", 1280),
        ] {
            let g = ScanGrid::resolve(&s, &Timing::Resolution(r.into()), None).unwrap();
            assert_eq!(g.panorama_columns(), n);
        }
        assert!(matches!(
            ScanGrid::resolve(&s, &Timing::Resolution("1/3".into()), None),
            Err(ScannerError::Settings { .. })
        ));
        assert!(ScanGrid::resolve(&s, &Timing::Resolution("1/5".into()), Some(100_000.0)).is_err());
    }

    #[test]
    fn helios_rates() {
        let s = preset("faro-focus-s150").unwrap();
        let g = ScanGrid::resolve(
            &s,
            &Timing::Rates {
                pulse_freq_hz: 122_000.0,
                scan_freq_hz: 16.0,
                head_rotate_deg_s: 1.29,
            },
            None,
        )
        .unwrap();
        let step = 360.0 * 16.0 / 122_000.0;
        assert!((g.mirror_step_rad.to_degrees() - step).abs() < 1e-12);
        assert_eq!(g.samples, (300.0 / step) as u32);
        assert_eq!(g.lines, (180.0_f64 / (1.29 / 16.0)).round() as u32);
        assert!((g.duration_s() - g.lines as f64 / 16.0).abs() < 1e-9);
        assert!(ScanGrid::resolve(
            &s,
            &Timing::Rates {
                pulse_freq_hz: 10.0,
                scan_freq_hz: 16.0,
                head_rotate_deg_s: 1.0
            },
            None
        )
        .is_err());
        assert!(ScanGrid::resolve(
            &s,
            &Timing::Rates {
                pulse_freq_hz: 1e5,
                scan_freq_hz: 500.0,
                head_rotate_deg_s: 1.0
            },
            None
        )
        .is_err());
    }

    #[test]
    fn panorama_pixels_are_one_per_pulse_and_follow_the_directions() {
        let spec = preset("faro-focus-s150").unwrap();
        let g = ScanGrid::resolve(&spec, &Timing::Resolution("1/32".into()), None).unwrap();
        let (w, h) = (g.panorama_columns(), g.panorama_rows());
        let mut seen = vec![false; (w * h) as usize];
        for line in (0..g.lines).step_by(7) {
            for sample in 0..g.samples {
                let (c, r) = g.panorama_pixel(line, sample).unwrap();
                assert!(c < w && r < h);
                assert!(!std::mem::replace(&mut seen[(r * w + c) as usize], true));
                // Row 0 is the zenith; rows go down in elevation on both sides, and the
                // second half of a line looks the other way.
                let d = g.direction(line, sample, 0.0);
                let elevation = d.z.asin();
                let expect = std::f64::consts::FRAC_PI_2 - (r as f64 + 0.5) * g.mirror_step_rad;
                assert!((elevation - expect).abs() < 1e-6, "{line} {sample}");
                let az = g.head_angle(line, 0.0) + if c >= g.lines { PI } else { 0.0 };
                let a = d.y.atan2(d.x);
                assert!((a - az).sin().abs() < 1e-6 && (a - az).cos() > 0.0);
            }
        }
        assert_eq!(g.panorama_pixel(g.lines, 0), None);
    }

    #[test]
    fn directions_cover_sphere_both_sides() {
        let s = preset("faro-focus-s150").unwrap();
        let g = ScanGrid::resolve(&s, &Timing::Resolution("1/32".into()), None).unwrap();
        let d0 = g.direction(0, 0, 0.0);
        assert!((d0.z - (-60f64).to_radians().sin()).abs() < 1e-2 && d0.x > 0.0);
        let dl = g.direction(0, g.samples - 1, 0.0);
        assert!(dl.x < 0.0, "last sample looks behind the head");
        for p in presets_all() {
            assert!(p.validate().is_ok());
        }
    }

    fn presets_all() -> Vec<ScannerSpec> {
        preset_names()
            .into_iter()
            .map(|n| preset(n).unwrap())
            .collect()
    }

    #[test]
    fn bad_files_name_the_problem() {
        let e = ScannerSpec::from_toml("name = 3", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.toml") && e.contains("line"), "{e}");
        let mut t = preset_toml("faro-focus-s150")
            .unwrap()
            .replace("min_range_m = 0.6", "min_range_m = 200.0");
        assert!(ScannerSpec::from_toml(&t, "y.toml")
            .unwrap_err()
            .to_string()
            .contains("min_range_m"));
        t = preset_toml("faro-focus-s150")
            .unwrap()
            .replace("subrays = 19", "subrays = 19\nbogus = 1");
        assert!(ScannerSpec::from_toml(&t, "z.toml")
            .unwrap_err()
            .to_string()
            .contains("bogus"));
    }

    #[test]
    fn noise_model_scales() {
        let s = preset("faro-focus-s150").unwrap();
        let r = s.default_pulse_rate_hz;
        assert!((s.range_sigma(10.0, 0.9, 1.0, r) - 0.0003).abs() < 1e-12);
        assert!((s.range_sigma(20.0, 0.9, 1.0, r) - 0.0006).abs() < 1e-12);
        assert!(s.range_sigma(10.0, 0.9, 0.5, r) > 0.0004);
        assert!((s.range_sigma(10.0, 0.9, 1.0, 4.0 * r) - 0.0006).abs() < 1e-12);
    }
}
