//! The calibration report: `calibration.json` (typed [`Calibration`]), `calibration.md` with a
//! table per scan, and one plot per fit.

use crate::stats::Bin;
use crate::{Calibration, Result, ScanCalibration};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Writes the report into `dir`; returns the Markdown file's path.
pub fn write(cal: &Calibration, dir: &Path) -> Result<PathBuf> {
    std::fs::create_dir_all(dir)
        .map_err(|e| crate::CalibError::Input(format!("cannot create {}: {e}", dir.display())))?;
    io::write_json(&dir.join("calibration.json"), cal)?;
    let mut md = format!(
        "# Scanner calibration\n\n{} {}, base scanner `{}`.\n",
        cal.tool, cal.version, cal.base
    );
    for (k, s) in cal.scans.iter().enumerate() {
        scan_section(&mut md, s);
        plots(&mut md, s, dir, k);
    }
    let path = dir.join("calibration.md");
    io::write_atomic(&path, md.as_bytes())?;
    Ok(path)
}

fn scan_section(md: &mut String, s: &ScanCalibration) {
    let st = &s.steps;
    let _ = write!(
        md,
        "\n## {} — {}\n\n{} points on a {} × {} grid ({:.1} % filled; {} cells with more than \
         one point).\n\n| quantity | estimate | ± (1σ) | from |\n|---|---|---|---|\n\
         | horizontal step (°) | {:.5} | {:.1e} | {} neighbour pairs |\n\
         | vertical step (°) | {:.5} | {:.1e} | {} neighbour pairs |\n\
         | grid extent (°) | {:.1} × {:.1} | | the grid (cropped: a lower bound of the field of view) |\n",
        s.file,
        s.scan,
        s.points,
        st.grid[0],
        st.grid[1],
        100.0 * st.fill,
        s.multiple_returns,
        st.horizontal_step_deg.value,
        st.horizontal_step_deg.std_error,
        st.horizontal_step_deg.samples,
        st.vertical_step_deg.value,
        st.vertical_step_deg.std_error,
        st.vertical_step_deg.samples,
        st.horizontal_fov_deg,
        st.vertical_fov_deg,
    );
    if let Some(n) = &s.noise {
        let _ = write!(
            md,
            "| range noise σ (mm) | {:.3} | {:.3} | {} flat patches, median range {:.2} m |\n\
             | noise ∝ range^α | α = {:.2} | | the range bins below |\n\
             | surface share of the 5 × 5 variance | {:.0} % | | roughness and curvature |\n",
            1e3 * n.sigma_m.value,
            1e3 * n.sigma_m.std_error,
            n.patches,
            n.reference_range_m,
            n.range_exponent,
            100.0 * n.roughness_share,
        );
    }
    if let Some(i) = &s.intensity {
        let _ = write!(
            md,
            "| intensity ∝ range^b | b = {:.2} | | {} |\n| intensity ∝ cos(incidence)^c | c = {:.2} | | |\n\
             | intensity median (p5–p95) | {:.3} ({:.3}–{:.3}) | | every point |\n",
            i.range_exponent,
            if i.normalised {
                "vendor-normalised (under 15 % change per doubling of range)"
            } else {
                "raw received power (falls with range)"
            },
            i.incidence_exponent,
            i.quantiles[3],
            i.quantiles[1],
            i.quantiles[5],
        );
    }
    let d = &s.dropouts;
    let m = &s.mixed_pixels;
    let _ = write!(
        md,
        "| cropped share of the grid | {:.1} % | | empty margins of rows and columns |\n\
         | no-returns inside the region | {:.2} % | | of {} cells |\n\
         | dropouts on surfaces | {:.3} % | | empty cells ringed by points |\n\
         | depth edges with mixed pixels | {:.1} % | | of {} edges; {:.2} points per such edge |\n",
        100.0 * d.cropped_share,
        100.0 * d.no_return_share,
        d.inside_cells,
        100.0 * d.dropout_rate,
        100.0 * m.mixed_share,
        m.edges,
        m.per_mixed_edge,
    );
    let _ = writeln!(
        md,
        "| … along mirror lines | {:.1} % | | of {} edges (the footprint's signature) |",
        100.0 * m.along_line_share,
        m.along_line_edges
    );
    if let Some(b) = &s.beam {
        let _ = writeln!(
            md,
            "| beam footprint (1/e) | {:.2} mm + {:.3} mrad · R | ± {:.0} % | the base's × {:.2}, \
             fitted to the mixed pixels of {} edges (straight-step model: {:.1} %) |",
            1e3 * b.exit_diameter_m,
            1e3 * b.divergence_rad,
            100.0 * b.scale.std_error / b.scale.value,
            b.scale.value,
            b.edges_modelled,
            100.0 * b.modelled_share
        );
    }
    if let Some(n) = &s.noise {
        md.push_str("\nRange noise against range:\n\n| range (m) | σ (mm) | ± | patches |\n|---|---|---|---|\n");
        for b in &n.against_range {
            bin_row(md, b, 1e3);
        }
    }
}

fn bin_row(md: &mut String, b: &Bin, scale: f64) {
    let _ = writeln!(
        md,
        "| {:.2}–{:.2} | {:.3} | {:.3} | {} |",
        b.x_min,
        b.x_max,
        scale * b.y.value,
        scale * b.y.std_error,
        b.y.samples
    );
}

fn plots(md: &mut String, s: &ScanCalibration, dir: &Path, k: usize) {
    let mut plot = |name: String, title: &str, xl: &str, yl: &str, pts: Vec<(f64, f64)>| {
        if pts.len() >= 2
            && pictures::chart::line(&dir.join(&name), title, xl, yl, &pts, false).is_ok()
        {
            let _ = writeln!(md, "\n![{title}]({name})");
        }
    };
    if let Some(n) = &s.noise {
        let pts = n
            .against_range
            .iter()
            .map(|b| (b.x, 1e3 * b.y.value))
            .collect();
        plot(
            format!("noise_vs_range_{k}.png"),
            "Range noise",
            "range (m)",
            "σ (mm)",
            pts,
        );
    }
    if let Some(i) = &s.intensity {
        let pts = i.against_range.iter().map(|b| (b.x, b.y.value)).collect();
        plot(
            format!("intensity_vs_range_{k}.png"),
            "Intensity",
            "range (m)",
            "intensity",
            pts,
        );
        let pts = i
            .against_incidence
            .iter()
            .map(|b| (b.x, b.y.value))
            .collect();
        plot(
            format!("intensity_vs_incidence_{k}.png"),
            "Intensity",
            "incidence (°)",
            "intensity",
            pts,
        );
    }
    let pts = s
        .dropouts
        .against_incidence
        .iter()
        .map(|b| (0.5 * (b.x_min + b.x_max), 100.0 * b.rate))
        .collect();
    plot(
        format!("dropouts_vs_incidence_{k}.png"),
        "Dropouts",
        "incidence (°)",
        "rate (%)",
        pts,
    );
}
