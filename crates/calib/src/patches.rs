//! Flat patches found on the grid, and what they say: range noise against range and intensity,
//! surface roughness apart from instrument noise, and intensity against range and incidence.
//!
//! Method. Every third cell in both directions centres a 5 × 5 window and its inner 3 × 3; a
//! window counts when all its cells hold a point, its ranges stay within 10 cm + 5 % of the
//! centre's (no depth edge), and the plane fitted to it (by the covariance's smallest
//! eigenvector) is seen under 75° of incidence or less. Noise is measured along the rays: the
//! residual variance of the ranges about a plane in the grid indices, σ²(w) = Σ e² / (n − 3),
//! at both sizes (a plane's range is smooth in the angles; measuring along the normal instead
//! fails where the noise is as large as the point spacing). Surface shape and roughness grow
//! with the window, instrument noise does not: the instrument's noise is taken from the
//! smallest window, σ₀² = σ²(3), and the surface's share is what the 5 × 5 window adds,
//! 1 − σ²(3)/σ²(5). (Roughness at the scale of the point spacing itself cannot be told from
//! noise in one scan; a plane's range curvature inside 3 × 3 cells is below a tenth of a
//! millimetre at the steps and ranges of terrestrial scans.) Over a set of patches (a bin)
//! each variance is the median of the patches' divided by the median of χ²ₖ/k for its k = 6
//! or 22 degrees of freedom: unbiased for normal noise, robust to the odd edge. Patches whose
//! 5 × 5 residual is more than three times the 3 × 3 one plus 0.5 mm (an edge or a strongly
//! curved surface) are left out.

use crate::grid::Grid;
use crate::stats::{bins, linear_fit, quantile, robust, Bin, Estimate};
use geom::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// One flat patch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Patch {
    /// Centre cell.
    pub row: usize,
    /// Centre column.
    pub col: usize,
    /// Range of the centre (m).
    pub range: f64,
    /// Cosine of the incidence angle.
    pub cos_incidence: f64,
    /// Mean intensity of the 3 × 3 window.
    pub intensity: f64,
    /// Residual variance of the ranges in the 3 × 3 window (m²).
    pub var3: f64,
    /// Residual variance of the ranges in the 5 × 5 window (m²).
    pub var5: f64,
}

/// Median of χ²ₖ / k for k = 6 and 22 (the 3 × 3 and 5 × 5 windows' degrees of freedom).
const CHI2_MEDIAN: [f64; 2] = [0.8914, 0.9698];

/// Instrument noise σ₀ (m) and the surface share of the 5 × 5 variance of a set of patches.
pub fn pooled(ps: &[&Patch]) -> Option<(f64, f64)> {
    let m = |f: &dyn Fn(&Patch) -> f64, k: usize| {
        let mut v: Vec<f64> = ps.iter().map(|p| f(p)).collect();
        crate::stats::median(&mut v).map(|x| x / CHI2_MEDIAN[k])
    };
    let (v3, v5) = (m(&|p| p.var3, 0)?, m(&|p| p.var5, 1)?);
    Some((
        v3.sqrt(),
        if v5 > 0.0 {
            (1.0 - v3 / v5).max(0.0)
        } else {
            0.0
        },
    ))
}

/// Every flat patch of `g`.
pub fn find(g: &Grid) -> Vec<Patch> {
    let cols: Vec<usize> = (2..g.cols.saturating_sub(2)).step_by(3).collect();
    cols.par_iter()
        .flat_map_iter(|&c| {
            (2..g.rows.saturating_sub(2))
                .step_by(3)
                .filter_map(move |r| patch(g, r, c))
        })
        .collect()
}

/// Points of the (2h+1)² window at (r, c), or None if a cell is empty.
fn window(g: &Grid, r: usize, c: usize, h: usize) -> Option<Vec<(DVec3, f64)>> {
    let mut out = Vec::with_capacity((2 * h + 1).pow(2));
    for cc in c - h..=c + h {
        for rr in r - h..=r + h {
            let s = g.at(rr, cc)?;
            out.push((s.local, s.intensity));
        }
    }
    Some(out)
}

/// The residual variance of the ranges of a (2h+1)² window about a plane in its grid indices.
fn range_variance(pts: &[(DVec3, f64)], h: usize) -> Option<f64> {
    let w = 2 * h + 1;
    let xs: Vec<Vec<f64>> = (0..pts.len())
        .map(|k| vec![(k / w) as f64 - h as f64, (k % w) as f64 - h as f64])
        .collect();
    let ys: Vec<f64> = pts.iter().map(|p| p.0.length()).collect();
    let c = linear_fit(&xs, &ys)?;
    let ss: f64 = xs
        .iter()
        .zip(&ys)
        .map(|(x, y)| (y - c[0] - c[1] * x[0] - c[2] * x[1]).powi(2))
        .sum();
    Some(ss / (pts.len() - 3) as f64)
}

/// The plane through `pts`: its unit normal.
fn plane(pts: &[(DVec3, f64)]) -> DVec3 {
    let n = pts.len() as f64;
    let mean = pts.iter().map(|p| p.0).sum::<DVec3>() / n;
    let mut a = [[0.0; 3]; 3];
    for (p, _) in pts {
        let d = (*p - mean).to_array();
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] += d[i] * d[j];
            }
        }
    }
    DVec3::from_array(geom::eigen::smallest3(a).normal)
}

fn patch(g: &Grid, r: usize, c: usize) -> Option<Patch> {
    let big = window(g, r, c, 2)?;
    let centre = g.at(r, c)?;
    let reach = 0.1 + 0.05 * centre.range;
    if big
        .iter()
        .any(|(p, _)| (p.length() - centre.range).abs() > reach)
    {
        return None;
    }
    let small = window(g, r, c, 1)?;
    let cos = plane(&big).dot(centre.local / centre.range).abs();
    let (v3, v5) = (range_variance(&small, 1)?, range_variance(&big, 2)?);
    // (0.5 mm)² keeps noise-free planes, whose 3 × 3 residual is nil, from counting as edges.
    if cos < 75f64.to_radians().cos() || v5 > 9.0 * v3 + 2.5e-7 {
        return None;
    }
    Some(Patch {
        row: r,
        col: c,
        range: centre.range,
        cos_incidence: cos,
        intensity: small.iter().map(|p| p.1).sum::<f64>() / small.len() as f64,
        var3: v3,
        var5: v5,
    })
}

/// Range noise as the patches show it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Noise {
    /// Flat patches used.
    pub patches: usize,
    /// Instrument range noise σ (m) against range (m).
    pub against_range: Vec<Bin>,
    /// Instrument range noise σ (m) against intensity (as stored).
    pub against_intensity: Vec<Bin>,
    /// Apparent range residual σ (m, 5 × 5 windows) against range: noise plus roughness.
    pub apparent_against_range: Vec<Bin>,
    /// Median instrument range noise σ over all patches (m).
    pub sigma_m: Estimate,
    /// Median range of the patches (m): the reference range of `sigma_m`.
    pub reference_range_m: f64,
    /// Exponent α of σ ∝ R^α fitted to the range bins (0: flat, 1: linear in range).
    pub range_exponent: f64,
    /// Median share of a patch's 5 × 5 variance that is the surface's, not the instrument's.
    pub roughness_share: f64,
}

/// `patches` in up to `n` bins of equal counts (at least `min` each) by `key`, each with its
/// pooled noise: (lowest key, highest key, median key, σ₀, patches).
fn pooled_bins(patches: &[Patch], key: &dyn Fn(&Patch) -> f64, n: usize, min: usize) -> Vec<Bin> {
    let mut ps: Vec<&Patch> = patches.iter().filter(|p| key(p).is_finite()).collect();
    ps.sort_unstable_by(|a, b| key(a).total_cmp(&key(b)));
    crate::stats::equal_count_runs(&ps, n, min)
        .filter_map(|s| {
            let (sigma, _) = pooled(s)?;
            // The standard error of a median-based σ: about 1.25 σ / √(2 · dof · n).
            let se = 1.2533 * sigma / (2.0 * 6.0 * s.len() as f64).sqrt();
            Some(Bin {
                x_min: key(s[0]),
                x_max: key(s[s.len() - 1]),
                x: key(s[s.len() / 2]),
                y: Estimate {
                    value: sigma,
                    std_error: se,
                    samples: s.len(),
                },
            })
        })
        .collect()
}

/// The noise estimates from `patches`; None without patches.
pub fn noise(patches: &[Patch]) -> Option<Noise> {
    let all: Vec<&Patch> = patches.iter().collect();
    let (sigma, roughness_share) = pooled(&all)?;
    let against_range = pooled_bins(patches, &|p| p.range, 8, 20);
    let logs: Vec<(f64, f64)> = against_range
        .iter()
        .filter(|b| b.y.value > 0.0)
        .map(|b| (b.x.ln(), b.y.value.ln()))
        .collect();
    let range_exponent = if logs.len() >= 2 {
        let xs: Vec<Vec<f64>> = logs.iter().map(|p| vec![p.0]).collect();
        let ys: Vec<f64> = logs.iter().map(|p| p.1).collect();
        linear_fit(&xs, &ys).map_or(0.0, |c| c[1])
    } else {
        0.0
    };
    Some(Noise {
        patches: patches.len(),
        against_intensity: pooled_bins(patches, &|p| p.intensity, 8, 20),
        apparent_against_range: bins(
            patches.iter().map(|p| (p.range, p.var5.sqrt())).collect(),
            8,
            20,
        ),
        reference_range_m: robust(patches.iter().map(|p| p.range).collect())?.value,
        roughness_share,
        sigma_m: Estimate {
            value: sigma,
            std_error: 1.2533 * sigma / (12.0 * patches.len() as f64).sqrt(),
            samples: patches.len(),
        },
        against_range,
        range_exponent,
    })
}

/// How intensity depends on range and incidence on flat patches, and its distribution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Intensity {
    /// Exponent b of I ∝ R^b (linear raw received power: about −2; vendor-normalised: about
    /// 0), from the patches seen within 30° of normal incidence.
    pub range_exponent: f64,
    /// Exponent c of I ∝ cos(incidence)^c (Lambertian raw power: about 1).
    pub incidence_exponent: f64,
    /// Relative change of intensity per doubling of range on the same kind of surface
    /// (2^b − 1): about −75 % for linear raw power, −20 to −30 % for bim2scan's log-scale raw
    /// intensity, about 0 for vendor-normalised intensity.
    pub change_per_range_doubling: f64,
    /// Whether the intensity looks vendor-normalised: it changes by less than 15 % per
    /// doubling of range (bim2scan's own log-scale raw intensity changes by 20–30 %, a
    /// normalised one by 0–10 % where materials differ with range).
    pub normalised: bool,
    /// Quantiles 1, 5, 25, 50, 75, 95, 99 % of every point's intensity (as stored).
    pub quantiles: [f64; 7],
    /// Intensity against range on the patches.
    pub against_range: Vec<Bin>,
    /// Intensity against incidence (degrees) on the patches.
    pub against_incidence: Vec<Bin>,
}

/// Largest change of intensity per doubling of range for intensity taken as normalised.
const NORMALISED_CHANGE: f64 = 0.15;

/// The exponents (b, c) of I ∝ R^b · cos(incidence)^c. Range and incidence go together on a
/// floor seen from a tripod (cos α = h / R), so b comes from the patches seen within 30° of
/// normal incidence alone (when there are 50), and c from all of them with b fixed.
fn intensity_exponents(ok: &[&Patch]) -> Option<(f64, f64)> {
    let normal: Vec<&&Patch> = ok.iter().filter(|p| p.cos_incidence > 0.866).collect();
    let b = if normal.len() >= 50 {
        let xs: Vec<Vec<f64>> = normal.iter().map(|p| vec![p.range.ln()]).collect();
        let ys: Vec<f64> = normal.iter().map(|p| p.intensity.ln()).collect();
        linear_fit(&xs, &ys)?[1]
    } else {
        let xs: Vec<Vec<f64>> = ok
            .iter()
            .map(|p| vec![p.range.ln(), p.cos_incidence.ln()])
            .collect();
        let ys: Vec<f64> = ok.iter().map(|p| p.intensity.ln()).collect();
        linear_fit(&xs, &ys)?[1]
    };
    let xs: Vec<Vec<f64>> = ok.iter().map(|p| vec![p.cos_incidence.ln()]).collect();
    let ys: Vec<f64> = ok
        .iter()
        .map(|p| p.intensity.ln() - b * p.range.ln())
        .collect();
    Some((b, linear_fit(&xs, &ys)?[1]))
}

/// The intensity model of `g` from its `patches`; None without intensity or patches.
pub fn intensity(g: &Grid, patches: &[Patch]) -> Option<Intensity> {
    if !g.has_intensity {
        return None;
    }
    let ok: Vec<&Patch> = patches.iter().filter(|p| p.intensity > 0.0).collect();
    let (b, c) = intensity_exponents(&ok)?;
    let mut all: Vec<f64> = g.samples.iter().map(|s| s.intensity).collect();
    all.sort_unstable_by(f64::total_cmp);
    let q = [0.01, 0.05, 0.25, 0.5, 0.75, 0.95, 0.99].map(|q| quantile(&all, q));
    Some(Intensity {
        range_exponent: b,
        incidence_exponent: c,
        change_per_range_doubling: 2f64.powf(b) - 1.0,
        normalised: (2f64.powf(b) - 1.0).abs() < NORMALISED_CHANGE,
        quantiles: q,
        against_range: bins(ok.iter().map(|p| (p.range, p.intensity)).collect(), 8, 20),
        against_incidence: bins(
            ok.iter()
                .map(|p| (p.cos_incidence.acos().to_degrees(), p.intensity))
                .collect(),
            8,
            20,
        ),
    })
}
