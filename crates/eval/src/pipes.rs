//! Pipe cross-sections: the most-scanned large pipes' points projected on the plane across
//! their axis, with residuals against the ideal circle and the model. Mixed pixels (returns
//! between a pipe's edge and what lies behind it) are counted apart, so the robust figures
//! (median, MAD, p95) describe the pipe's surface and one outlier cannot squash a histogram.

use crate::cloud::Cloud;
use crate::{metrics, pca_axis, stats};
use geom::DVec3;
use std::path::Path;

/// How far (m) beyond five scaled MADs a residual must lie at least to count as a mixed pixel.
const MIXED_PIXEL_FLOOR: f64 = 0.005;

fn is_pipe(e: &geom::Element) -> bool {
    e.attributes
        .get("ifc_class")
        .is_some_and(|c| c == "IfcPipeSegment" || c == "IfcFlowSegment")
        || e.label_source.to_ascii_lowercase().contains("pipe")
}

/// The `n` most-scanned of the 40 largest pipe elements (at least 20 points each).
fn most_scanned_pipes(model: &geom::Model, clouds: &[Cloud], n: usize) -> Vec<usize> {
    let mut pipes: Vec<(usize, f64)> = model
        .elements
        .iter()
        .enumerate()
        .filter(|(_, e)| is_pipe(e))
        .map(|(i, e)| (i, e.mesh.area()))
        .collect();
    pipes.sort_by(|a, b| b.1.total_cmp(&a.1));
    let mut counts: Vec<(usize, usize)> = pipes
        .iter()
        .take(40)
        .map(|&(i, _)| {
            let on = |c: &Cloud| c.instance.iter().filter(|&&x| x as usize == i + 1).count();
            (i, clouds.iter().map(on).sum())
        })
        .collect();
    counts.sort_by_key(|c| std::cmp::Reverse(c.1));
    counts
        .into_iter()
        .take(n)
        .filter(|c| c.1 >= 20)
        .map(|c| c.0)
        .collect()
}

/// One pipe's points in its cross-section frame.
struct SectionPoints {
    /// In-plane coordinates (m).
    plane: Vec<(f64, f64)>,
    /// Radial residual against the circle (m).
    circle: Vec<f64>,
    /// Signed distance to the model (m).
    model: Vec<f64>,
}

fn section_points(
    ei: usize,
    clouds: &[Cloud],
    scene: &scene::Scene,
    (c, axis): (DVec3, DVec3),
    radius: f64,
) -> SectionPoints {
    let (u, v) = geom::orthonormal_basis(axis);
    let mut s = SectionPoints {
        plane: vec![],
        circle: vec![],
        model: vec![],
    };
    for cl in clouds {
        for i in (0..cl.len()).filter(|&i| cl.instance[i] as usize == ei + 1) {
            let w = cl.world(i);
            let d = w - c;
            let q = d - axis * d.dot(axis);
            s.plane.push((q.dot(u), q.dot(v)));
            s.circle.push(q.length() - radius);
            s.model
                .push(scene.nearest_exact(w, 1.0).map_or(f64::NAN, |h| h.signed));
        }
    }
    s
}

/// Which residuals are mixed pixels: farther from the median than five scaled MADs and
/// [`MIXED_PIXEL_FLOOR`].
pub(crate) fn mixed_pixels(residuals: &[f64]) -> Vec<bool> {
    let med = median(residuals.to_vec());
    let mad = median(residuals.iter().map(|r| (r - med).abs()).collect());
    let band = (5.0 * 1.4826 * mad).max(MIXED_PIXEL_FLOOR);
    residuals.iter().map(|r| (r - med).abs() > band).collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    stats(&mut v).median
}

/// Residual statistics of every point and robust ones of the points that are not `mixed`.
pub(crate) fn residual(values: &[f64], mixed: &[bool]) -> metrics::Residual {
    let mut all: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    let rms = (all.iter().map(|x| x * x).sum::<f64>() / all.len().max(1) as f64).sqrt();
    let kept: Vec<f64> = values
        .iter()
        .zip(mixed)
        .filter(|(x, m)| !**m && x.is_finite())
        .map(|(x, _)| *x)
        .collect();
    let robust_median = median(kept.clone());
    let mut abs: Vec<f64> = kept.iter().map(|x| x.abs()).collect();
    metrics::Residual {
        rms,
        stats: stats(&mut all),
        robust_median,
        robust_mad: median(kept.iter().map(|x| (x - robust_median).abs()).collect()),
        robust_p95_abs: stats(&mut abs).p95,
    }
}

/// Measures and plots up to `n` pipes (a cross-section scatter and a residual histogram in mm,
/// mixed pixels left out, each).
pub(crate) fn pipe_sections(
    model: &geom::Model,
    clouds: &[Cloud],
    scene: &scene::Scene,
    out: &Path,
    images: &mut Vec<(String, String)>,
    n: usize,
) -> Vec<metrics::PipeSection> {
    let mut res = vec![];
    for ei in most_scanned_pipes(model, clouds, n) {
        let e = &model.elements[ei];
        let (c, axis) = pca_axis(&e.mesh.positions);
        let radius = e
            .mesh
            .positions
            .iter()
            .map(|p| {
                let d = *p - c;
                (d - axis * d.dot(axis)).length()
            })
            .fold(0.0, f64::max);
        let s = section_points(ei, clouds, scene, (c, axis), radius);
        let mixed = mixed_pixels(&s.circle);
        let tag = format!("pipe{}", res.len());
        let _ = pictures::chart::section(
            &out.join(format!("{tag}_section.png")),
            &format!("{} — cross-section", e.name),
            &s.plane,
            radius,
        );
        images.push((
            format!("{tag}_section.png"),
            format!(
                "pipe {}: points projected on the cross-section (red: ideal circle)",
                e.name
            ),
        ));
        let kept_mm: Vec<f64> = s
            .circle
            .iter()
            .zip(&mixed)
            .filter(|(_, m)| !**m)
            .map(|(r, _)| r * 1e3)
            .collect();
        let _ = pictures::chart::histogram(
            &out.join(format!("{tag}_residuals.png")),
            &format!("{}: radial residual vs ideal circle", e.name),
            "mm, mixed pixels left out",
            &kept_mm,
            50,
        );
        images.push((
            format!("{tag}_residuals.png"),
            format!("pipe {}: residuals against the ideal circle", e.name),
        ));
        res.push(metrics::PipeSection {
            element: ei,
            instance: ei + 1,
            name: e.name.clone(),
            guid: e.attributes.get("guid").cloned(),
            radius,
            points: s.plane.len(),
            mixed_pixels: mixed.iter().filter(|m| **m).count(),
            residual_circle: residual(&s.circle, &mixed),
            residual_mesh: residual(&s.model, &mixed),
        });
    }
    res
}
