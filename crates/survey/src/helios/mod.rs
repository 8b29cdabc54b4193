//! HELIOS++ survey compatibility: `bim2scan scan SURVEY.xml` reads a HELIOS++ survey, its scene
//! (OBJ parts with scale/rotate/translate filters), platform and scanner XML, and turns every
//! leg into a scan position with its own scanner settings.
//!
//! Asset paths resolve as HELIOS++ does — relative to the working directory, then to its asset
//! search paths (`--assets DIR`) — and, for surveys used outside their repository, relative to
//! every directory above the survey file and its `python/pyhelios/` data folder. What cannot be
//! reproduced is reported as a warning, never silently ignored.

//!
//! [`read`] (the survey, its scene, platform and scanner files) and [`plan`] are the reading
//! side; [`write`] exports a survey for HELIOS++ (`scan --export-helios`).

mod read;
mod write;

pub use read::{read, Leg, Part, Survey};
pub use write::{export, ClassMap, ClassMapEntry, ExportInput};

use geom::DVec3;
use std::path::{Path, PathBuf};

use crate::error::Result;

/// Builds the plan of a HELIOS++ survey: its scene parts, and one scan per active leg with
/// the leg's scanner settings. Overrides apply as for TOML surveys; the output folder
/// defaults to `output/<survey name>` as in HELIOS++.
pub fn plan(path: &Path, o: &crate::Overrides) -> Result<crate::Plan> {
    let hs = read(path, &o.assets)?;
    let first = &hs.legs[0];
    // Everything the XML does not say (format, realism, taxonomy …) comes from the overrides;
    // the scene parts and legs from the XML.
    let mut file = crate::SurveyFile::default();
    file.model = hs
        .parts
        .iter()
        .map(|part| crate::file::ModelSection {
            path: part.path.display().to_string(),
            up: Some(part.up),
            scale: None,
            curve_quality: None,
            chord_tolerance: None,
        })
        .collect();
    let mut o = o.clone();
    o.models.clear();
    o.positions.clear();
    o.up = None;
    o.out = o
        .out
        .or_else(|| Some(PathBuf::from("output").join(&hs.name)));
    let subrays = o.subrays;
    let max_returns = o.max_returns;
    let stations = hs
        .legs
        .iter()
        .enumerate()
        .map(|(i, l)| crate::StationPlan {
            station: sim::Station {
                index: i as u32,
                name: format!("leg{i:03}"),
                position: l.position + DVec3::Z * if l.on_ground { 0.0 } else { l.mount_z },
                heading_deg: l.heading_deg,
            },
            leg: Some(crate::LegSettings {
                spec: l.spec.clone(),
                timing: l.timing.clone(),
                hfov_deg: Some(l.hfov_deg),
            }),
            ground_snap: l.on_ground.then_some(l.mount_z),
        })
        .collect();
    let mut p = crate::Plan::merge_settings(&file, &o, stations)?;
    for (m, part) in p.models.iter_mut().zip(&hs.parts) {
        m.transform = Some(part.transform);
    }
    p.spec = first.spec.clone();
    p.timing = first.timing.clone();
    p.hfov_deg = Some(first.hfov_deg);
    p.pulse_rate_hz = None;
    p.warnings = hs.warnings.iter().map(|w| format!("helios: {w}")).collect();
    p.subrays = subrays.unwrap_or(p.spec.subrays);
    p.max_returns = max_returns.unwrap_or(p.spec.max_returns);
    Ok(p)
}
