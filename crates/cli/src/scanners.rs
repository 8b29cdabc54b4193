//! `bim2scan scanners`.

use anyhow::Result;
use scanner::{ScanGrid, Timing};

/// Arguments of `scanners`.
#[derive(clap::Args)]
pub struct ScannersArgs {
    /// Show one scanner (preset name or scanner TOML file).
    #[arg(long)]
    show: Option<String>,
    /// Resolution setting for --show (default: the scanner's).
    #[arg(long)]
    resolution: Option<String>,
    /// Pulse rate (Hz) for --show.
    #[arg(long)]
    pulse_rate: Option<f64>,
    /// Print the scanner file (TOML) to copy and edit.
    #[arg(long)]
    toml: bool,
}

/// Prints the grid a scanner setting gives.
pub fn describe_grid(spec: &scanner::ScannerSpec, g: &ScanGrid) -> String {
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

/// Runs `scanners`.
pub fn run(a: ScannersArgs) -> Result<()> {
    match a.show {
        None => {
            println!("{:<18} {:<62} resolutions", "preset", "description");
            for n in scanner::preset_names() {
                let s = scanner::preset(n)?;
                let res: Vec<&str> = s.resolutions.iter().map(|r| r.name.as_str()).collect();
                println!("{:<18} {:<62} {}", n, s.description, res.join(" "));
            }
            println!("\nShow one: bim2scan scanners --show faro-focus-s150 --resolution 1/5 (add --toml for its file)");
        }
        Some(name) => {
            let spec = scanner::load(&name)?;
            if a.toml {
                match scanner::preset_toml(&name) {
                    Some(t) => print!("{t}"),
                    None => print!("{}", toml::to_string_pretty(&spec)?),
                }
                return Ok(());
            }
            let res = a
                .resolution
                .unwrap_or_else(|| spec.default_resolution.clone());
            let g = ScanGrid::resolve(&spec, &Timing::Resolution(res.clone()), a.pulse_rate)?;
            println!(
                "{} — {}\nsource: {}\nresolution: {}",
                spec.name, spec.description, spec.source, res
            );
            println!("{}", describe_grid(&spec, &g));
            println!(
                "noise: range sigma {} mm at {} m ({}% reflectance), ranging error +-{} mm, angular {:.1} urad; beam divergence {} mrad, exit {} mm, {} sub-rays",
                spec.range_noise_m * 1e3,
                spec.range_noise_ref_range_m,
                spec.range_noise_ref_reflectance * 100.0,
                spec.ranging_error_m * 1e3,
                spec.angular_accuracy_rad * 1e6,
                spec.beam_divergence_rad * 1e3,
                spec.beam_exit_diameter_m * 1e3,
                spec.subrays
            );
        }
    }
    Ok(())
}
