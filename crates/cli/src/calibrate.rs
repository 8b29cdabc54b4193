//! `bim2scan calibrate`: a scanner file from real scans (the calib crate).

use anyhow::Result;

/// Runs `calibrate`.
pub fn run(a: crate::args::calibrate::CalibrateArgs) -> Result<()> {
    let cal = calib::calibrate(&a.request()?)?;
    let name = a
        .out
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "calibrated".into());
    let text = calib::scanner_file::write(&cal, &name)?;
    io::write_atomic(&a.out, text.as_bytes())?;
    if let Some(dir) = &a.report {
        let md = calib::report::write(&cal, dir)?;
        eprintln!("report: {}", md.display());
    }
    for s in &cal.scans {
        eprintln!("{}", describe(s));
    }
    println!("{}", a.out.display());
    Ok(())
}

/// One line per scan for the terminal.
fn describe(s: &calib::ScanCalibration) -> String {
    let st = &s.steps;
    let noise = s.noise.as_ref().map_or("no flat patch".to_string(), |n| {
        format!(
            "noise {:.2} mm at {:.1} m ({} patches)",
            1e3 * n.sigma_m.value,
            n.reference_range_m,
            n.patches
        )
    });
    format!(
        "{} ({}): {} points, steps {:.4}° × {:.4}° (h × v), {noise}, mixed pixels at {:.0} % of {} edges, dropouts {:.2} %",
        s.file,
        s.scan,
        s.points,
        st.horizontal_step_deg.value,
        st.vertical_step_deg.value,
        100.0 * s.mixed_pixels.mixed_share,
        s.mixed_pixels.edges,
        100.0 * s.dropouts.dropout_rate
    )
}
