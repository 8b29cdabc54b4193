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
            println!("{}", g.describe(&spec));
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
