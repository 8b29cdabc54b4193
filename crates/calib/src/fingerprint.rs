//! The realism fingerprint: the calibration's statistics of a synthetic scan beside a real
//! one's, measured by the same functions, with the ratio synthetic / real.

use crate::ScanCalibration;
use serde::{Deserialize, Serialize};

/// One statistic of both scans.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// What is measured.
    pub quantity: String,
    /// Its unit.
    pub unit: String,
    /// The synthetic scan's value.
    pub synthetic: f64,
    /// The real scan's value.
    pub real: f64,
    /// synthetic / real (NaN where the real value is 0 and the synthetic one is not).
    pub ratio: f64,
}

/// The fingerprint of a synthetic scan against a real one.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Fingerprint {
    /// The statistics, in a fixed order.
    pub rows: Vec<Row>,
    /// What could not be compared (a scan without intensity or flat patches …).
    pub missing: Vec<String>,
    /// The curves both scans have (noise, intensity, dropouts and point spacing against range
    /// or incidence), to plot on one axis.
    #[serde(default)]
    pub curves: Vec<Curve>,
}

/// One statistic against another for both scans, bin by bin.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Curve {
    /// What is plotted (also the picture's file stem, see [`Curve::file_name`]).
    pub quantity: String,
    /// The x axis, with its unit.
    pub x_label: String,
    /// The y axis, with its unit.
    pub y_label: String,
    /// The synthetic scan's (x, y) per bin.
    pub synthetic: Vec<(f64, f64)>,
    /// The real scan's (x, y) per bin.
    pub real: Vec<(f64, f64)>,
}

impl Curve {
    /// `fingerprint_<quantity in snake case>.png`.
    pub fn file_name(&self) -> String {
        let stem: String = self
            .quantity
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
            .collect();
        format!("fingerprint_{stem}.png")
    }
}

type CurveOf = fn(&ScanCalibration) -> Option<Vec<(f64, f64)>>;

/// Every compared curve: name, axes and how to read it from a calibration.
fn curve_kinds() -> Vec<(&'static str, &'static str, &'static str, CurveOf)> {
    vec![
        ("range noise against range", "range (m)", "σ (mm)", |s| {
            let n = s.noise.as_ref()?;
            Some(
                n.against_range
                    .iter()
                    .map(|b| (b.x, 1e3 * b.y.value))
                    .collect(),
            )
        }),
        (
            "point spacing against range",
            "range (m)",
            "spacing (mm)",
            |s| {
                let n = s.noise.as_ref()?;
                let step = s
                    .steps
                    .horizontal_step_deg
                    .value
                    .max(s.steps.vertical_step_deg.value)
                    .to_radians();
                Some(
                    n.against_range
                        .iter()
                        .map(|b| (b.x, 1e3 * b.x * step))
                        .collect(),
                )
            },
        ),
        (
            "intensity against range",
            "range (m)",
            "intensity (as stored)",
            |s| {
                let i = s.intensity.as_ref()?;
                Some(i.against_range.iter().map(|b| (b.x, b.y.value)).collect())
            },
        ),
        (
            "intensity against incidence",
            "incidence (°)",
            "intensity (as stored)",
            |s| {
                let i = s.intensity.as_ref()?;
                Some(
                    i.against_incidence
                        .iter()
                        .map(|b| (b.x, b.y.value))
                        .collect(),
                )
            },
        ),
        (
            "dropouts against incidence",
            "incidence (°)",
            "dropout rate",
            |s| {
                let d = &s.dropouts.against_incidence;
                Some(
                    d.iter()
                        .map(|b| (0.5 * (b.x_min + b.x_max), b.rate))
                        .collect(),
                )
            },
        ),
    ]
}

/// The curves both scans have.
fn curves(synthetic: &ScanCalibration, real: &ScanCalibration) -> Vec<Curve> {
    curve_kinds()
        .into_iter()
        .filter_map(|(quantity, x_label, y_label, get)| {
            let (s, r) = (get(synthetic)?, get(real)?);
            (!s.is_empty() && !r.is_empty()).then(|| Curve {
                quantity: quantity.into(),
                x_label: x_label.into(),
                y_label: y_label.into(),
                synthetic: s,
                real: r,
            })
        })
        .collect()
}

/// The statistics both scans have, side by side.
pub fn compare(synthetic: &ScanCalibration, real: &ScanCalibration) -> Fingerprint {
    let mut f = Fingerprint::default();
    for (quantity, unit, get) in statistics() {
        match (get(synthetic), get(real)) {
            (Some(s), Some(r)) => f.rows.push(Row {
                quantity: quantity.into(),
                unit: unit.into(),
                synthetic: s,
                real: r,
                ratio: if r != 0.0 {
                    s / r
                } else if s == 0.0 {
                    1.0
                } else {
                    f64::NAN
                },
            }),
            _ => f.missing.push(quantity.into()),
        }
    }
    f.curves = curves(synthetic, real);
    f
}

type Statistic = (
    &'static str,
    &'static str,
    fn(&ScanCalibration) -> Option<f64>,
);

/// Every compared statistic: name, unit and how to read it from a calibration.
fn statistics() -> Vec<Statistic> {
    vec![
        ("horizontal step", "°", |s| {
            Some(s.steps.horizontal_step_deg.value)
        }),
        ("vertical step", "°", |s| {
            Some(s.steps.vertical_step_deg.value)
        }),
        ("point spacing at the median patch range", "mm", |s| {
            let r = s.noise.as_ref()?.reference_range_m;
            let step = s
                .steps
                .horizontal_step_deg
                .value
                .max(s.steps.vertical_step_deg.value);
            Some(1e3 * r * step.to_radians())
        }),
        ("range noise σ on flat patches", "mm", |s| {
            Some(1e3 * s.noise.as_ref()?.sigma_m.value)
        }),
        ("range noise growth σ ∝ R^α", "α", |s| {
            Some(s.noise.as_ref()?.range_exponent)
        }),
        ("surface share of the 5 × 5 variance", "", |s| {
            Some(s.noise.as_ref()?.roughness_share)
        }),
        ("intensity range exponent", "b", |s| {
            Some(s.intensity.as_ref()?.range_exponent)
        }),
        ("intensity incidence exponent", "c", |s| {
            Some(s.intensity.as_ref()?.incidence_exponent)
        }),
        ("intensity p95 / p5", "", |s| {
            let q = s.intensity.as_ref()?.quantiles;
            (q[1] > 0.0).then(|| q[5] / q[1])
        }),
        ("depth edges with mixed pixels", "share", |s| {
            Some(s.mixed_pixels.mixed_share)
        }),
        (
            "depth edges along mirror lines with mixed pixels",
            "share",
            |s| (s.mixed_pixels.along_line_edges > 0).then_some(s.mixed_pixels.along_line_share),
        ),
        (
            "beam footprint fitted to the mixed pixels (1/e diameter at 5 m)",
            "mm",
            |s| {
                let b = s.beam.as_ref()?;
                Some(1e3 * (b.exit_diameter_m + b.divergence_rad * 5.0))
            },
        ),
        ("mixed pixels per such edge", "points", |s| {
            Some(s.mixed_pixels.per_mixed_edge)
        }),
        ("dropouts on surfaces", "share", |s| {
            Some(s.dropouts.dropout_rate)
        }),
        ("no-returns inside the scanned region", "share", |s| {
            Some(s.dropouts.no_return_share)
        }),
    ]
}

impl Fingerprint {
    /// A Markdown table of the rows.
    pub fn markdown(&self) -> String {
        let mut md = String::from(
            "\n## Realism fingerprint (synthetic beside real)\n\n| statistic | unit | synthetic | real | synthetic / real |\n|---|---|---|---|---|\n",
        );
        for r in &self.rows {
            md.push_str(&format!(
                "| {} | {} | {:.4} | {:.4} | {:.2} |\n",
                r.quantity, r.unit, r.synthetic, r.real, r.ratio
            ));
        }
        if !self.missing.is_empty() {
            md.push_str(&format!(
                "\nNot compared (one scan lacks them): {}.\n",
                self.missing.join(", ")
            ));
        }
        md
    }
}
