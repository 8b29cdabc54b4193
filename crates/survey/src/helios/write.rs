//! Writing a survey in HELIOS++ format: survey, scene, scanner and platform XML, and one OBJ
//! scene part per L2 class.

use crate::error::{Context, Result};
use std::path::{Path, PathBuf};

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn safe_name(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// What [`export`] needs to know about the survey.
pub struct ExportInput<'a> {
    /// The model (after as-built deviation, if any).
    pub model: &'a import::Model,
    /// Its labelling.
    pub labelling: &'a taxonomy::Labelling,
    /// The taxonomy (class names).
    pub taxonomy: &'a taxonomy::Taxonomy,
    /// Materials and the material of every element.
    pub materials: &'a [sim::SurfaceMaterial],
    /// Material index per element.
    pub element_material: &'a [u16],
    /// Stations with their scanner and grid.
    pub stations: Vec<(
        &'a sim::Station,
        &'a scanner::ScannerSpec,
        &'a scanner::ScanGrid,
    )>,
    /// Sub-rays per pulse.
    pub subrays: u32,
}

/// Writes the scene and survey in HELIOS++ format into `dir`: `survey.xml`, `scene.xml`,
/// `scanners.xml`, `platforms.xml` and one OBJ/MTL per L2 class in `sceneparts/` (materials
/// carry `helios_classification` = L2 class id and `helios_reflectance`). Run it from `dir`
/// (`helios++ survey.xml`); `bim2scan scan dir/survey.xml` reads it back.
pub fn export(dir: &Path, x: &ExportInput) -> Result<Vec<PathBuf>> {
    use std::collections::BTreeMap;
    use std::fmt::Write as _;
    std::fs::create_dir_all(dir.join("sceneparts"))
        .with_context(|| format!("cannot create {}", dir.display()))?;
    let mut written = vec![];
    // Group elements by L2 class.
    let mut groups: BTreeMap<u16, Vec<usize>> = BTreeMap::new();
    for i in 0..x.model.elements.len() {
        groups
            .entry(x.labelling.element_classes(i)[1])
            .or_default()
            .push(i);
    }
    // HELIOS++'s LAS writer keeps 5 bits of classification: L2 classes are renumbered
    // 1..=31 per export, the map written beside the survey (`classes.json`).
    let map = ClassMap::of(groups.keys().copied(), x.taxonomy);
    let mut parts = vec![];
    for (l2, els) in &groups {
        let (op, part) = scene_part(dir, x, *l2, map.helios_class(*l2), els)?;
        written.push(op);
        parts.push(part);
    }
    let p = dir.join("classes.json");
    io::write_json(&p, &map)?;
    written.push(p);
    let mut scene = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<document>\n    <scene id=\"bim2scan_scene\" name=\"bim2scan export\">\n");
    for p in &parts {
        let _ = writeln!(scene, "        <part>\n            <filter type=\"objloader\">\n                <param type=\"string\" key=\"filepath\" value=\"{}\" />\n                <param type=\"string\" key=\"up\" value=\"z\" />\n            </filter>\n        </part>", xml_escape(p));
    }
    scene += "    </scene>\n</document>\n";
    // Scanners: one per distinct spec (id = name, suffixed when legs differ).
    let mut scanners = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<document>\n");
    let (_, spec0, _) = x.stations[0];
    let id = safe_name(&spec0.name);
    let rates = if spec0.pulse_rates_hz.is_empty() {
        vec![spec0.default_pulse_rate_hz]
    } else {
        spec0.pulse_rates_hz.clone()
    };
    let mut rates = rates;
    for (_, _, g) in &x.stations {
        if !rates.iter().any(|r| (r - g.pulse_rate_hz).abs() < 1e-6 * r) {
            rates.push(g.pulse_rate_hz);
        }
    }
    let max_scan = x
        .stations
        .iter()
        .map(|(_, _, g)| g.scan_freq_hz())
        .fold(spec0.max_scan_freq_hz.unwrap_or(0.0), f64::max);
    // Beam sample quality q gives 1 + Σ rings; 19 sub-rays ≈ quality 3.
    let quality = if x.subrays <= 1 {
        1
    } else if x.subrays <= 7 {
        2
    } else {
        3
    };
    let _ = writeln!(
        scanners,
        "    <scanner id=\"{id}\" name=\"{}\" accuracy_m=\"{}\" beamDivergence_rad=\"{}\" optics=\"rotating\" pulseFreqs_Hz=\"{}\" pulseLength_ns=\"{}\" rangeMin_m=\"{}\" rangeMax_m=\"{}\" scanAngleMax_deg=\"180\" scanAngleEffectiveMax_deg=\"{}\" scanFreqMin_Hz=\"0\" scanFreqMax_Hz=\"{}\" headRotatePerSecMax_deg=\"{}\" wavelength_nm=\"{}\" maxNOR=\"{}\">\n        <FWFSettings beamSampleQuality=\"{quality}\"/>\n        <beamOrigin x=\"0\" y=\"0\" z=\"0\"/>\n        <headRotateAxis x=\"0\" y=\"0\" z=\"1\"/>\n    </scanner>",
        xml_escape(&spec0.description),
        spec0.range_noise_m,
        spec0.beam_divergence_rad * std::f64::consts::SQRT_2,
        rates.iter().map(|r| format!("{r}")).collect::<Vec<_>>().join(","),
        spec0.pulse_length_ns,
        spec0.min_range_m,
        spec0.max_range_m,
        (spec0.vertical_fov_deg / 2.0).min(180.0),
        max_scan.max(1.0),
        spec0.max_head_rotation_deg_s.unwrap_or(360.0).max(
            x.stations
                .iter()
                .map(|(_, _, g)| g.head_step_rad.to_degrees() / g.line_period_s)
                .fold(0.0, f64::max)
        ),
        spec0.wavelength_nm,
        spec0.max_returns
    );
    scanners += "</document>\n";
    let platforms = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<document>\n    <!-- Legs give the optical centre's position: no mount offset. -->\n    <platform id=\"tripod\" name=\"bim2scan tripod\" type=\"static\">\n        <scannerMount x=\"0\" y=\"0\" z=\"0\"/>\n    </platform>\n</document>\n";
    let survey = survey_xml(x, &id);
    for (name, text) in [
        ("scene.xml", scene),
        ("scanners.xml", scanners),
        ("platforms.xml", platforms.to_string()),
        ("survey.xml", survey),
    ] {
        let p = dir.join(name);
        io::write_atomic(&p, text.as_bytes())?;
        written.push(p);
    }
    Ok(written)
}

/// The classification numbers of an export: HELIOS++ writes LAS classification in 5 bits, so
/// the exported L2 classes get 1..=31 (more than 31 share 31, with a note).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ClassMap {
    /// What the numbers mean.
    pub note: String,
    /// One entry per exported L2 class.
    pub classes: Vec<ClassMapEntry>,
}

/// One class of a [`ClassMap`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ClassMapEntry {
    /// The classification HELIOS++ writes.
    pub helios_class: u8,
    /// The bim2scan L2 class id (labels.json).
    pub class_l2: u16,
    /// Its name.
    pub name: String,
}

impl ClassMap {
    fn of(l2: impl Iterator<Item = u16>, tax: &taxonomy::Taxonomy) -> ClassMap {
        let classes: Vec<ClassMapEntry> = l2
            .enumerate()
            .map(|(k, id)| ClassMapEntry {
                helios_class: (k + 1).min(31) as u8,
                class_l2: id,
                name: tax.class_name(2, id).unwrap_or("unclassified").to_string(),
            })
            .collect();
        let shared = if classes.len() > 31 {
            format!(" {} classes share 31.", classes.len() - 30)
        } else {
            String::new()
        };
        ClassMap {
            note: format!(
                "HELIOS++ writes LAS classification in 5 bits (0-31): helios_class is what its \
                 LAS files hold, class_l2 the bim2scan class.{shared}"
            ),
            classes,
        }
    }

    /// The HELIOS++ class of L2 class `l2`.
    pub fn helios_class(&self, l2: u16) -> u8 {
        self.classes
            .iter()
            .find(|c| c.class_l2 == l2)
            .map_or(0, |c| c.helios_class)
    }
}

/// One scene part: the OBJ and MTL of the elements of L2 class `l2` (materials carry the
/// class and reflectance); returns the OBJ's path and its reference from `scene.xml`.
fn scene_part(
    dir: &Path,
    x: &ExportInput,
    l2: u16,
    helios_class: u8,
    els: &[usize],
) -> Result<(PathBuf, String)> {
    use std::fmt::Write as _;
    let cname = safe_name(x.taxonomy.class_name(2, l2).unwrap_or("unclassified"));
    let stem = format!("{l2:03}_{cname}");
    let mut obj = format!("# bim2scan export: L2 class {l2} ({cname})\nmtllib {stem}.mtl\n");
    let mut mtl = String::from("# bim2scan export\n");
    let mut used = std::collections::BTreeSet::new();
    let mut base = 1usize;
    for &i in els {
        let e = &x.model.elements[i];
        let m = x.element_material.get(i).copied().unwrap_or(0) as usize;
        let mat = &x.materials[m.min(x.materials.len() - 1)];
        let mname = format!("{cname}__{}", safe_name(&mat.name));
        if used.insert(mname.clone()) {
            let _ = writeln!(
                mtl,
                "newmtl {mname}\nKd {r:.4} {r:.4} {r:.4}\nKs {s:.4} {s:.4} {s:.4}\nNs {n:.1}\nhelios_classification {helios_class}\nhelios_reflectance {r:.4}\n",
                r = mat.reflectance,
                s = mat.specular,
                n = mat.shininess
            );
        }
        let gid = e
            .attributes
            .get("guid")
            .cloned()
            .unwrap_or_else(|| e.source_id.clone());
        let _ = writeln!(
            obj,
            "o {}\nusemtl {mname}",
            safe_name(&format!("{}_{}", i, gid))
        );
        for p in &e.mesh.positions {
            let _ = writeln!(obj, "v {:.6} {:.6} {:.6}", p.x, p.y, p.z);
        }
        for t in &e.mesh.indices {
            let _ = writeln!(
                obj,
                "f {} {} {}",
                t[0] as usize + base,
                t[1] as usize + base,
                t[2] as usize + base
            );
        }
        base += e.mesh.positions.len();
    }
    let op = dir.join("sceneparts").join(format!("{stem}.obj"));
    io::write_atomic(&op, obj.as_bytes())?;
    io::write_atomic(
        &dir.join("sceneparts").join(format!("{stem}.mtl")),
        mtl.as_bytes(),
    )?;
    Ok((op, format!("sceneparts/{stem}.obj")))
}

/// Head rotation and vertical window of one HELIOS++ leg.
struct LegWindow {
    start: f64,
    stop: f64,
    vmin: f64,
    vmax: f64,
}

/// The HELIOS++ legs that fire our pattern. HELIOS's rotating mirror sweeps beam angles in
/// [−scanAngleMax, scanAngleMax) = [−180°, 180°) and emits a pulse only when the angle lies in
/// (verticalAngleMin, verticalAngleMax] (`PolygonMirrorBeamDeflector::lastPulseLeftDevice`),
/// so a panoramic window over the zenith (FARO: −60° … 240°) cannot be one window: 240° is
/// −120° there and half the sweep is lost. Our panoramic pattern (each mirror line covers
/// both sides while the head turns T) is the same set of directions as the front half
/// (−60° … 90°) while the head turns T and then T more from the opposite side: one leg over
/// 2T when T is a half turn, else two legs of T.
fn leg_windows(
    st: &sim::Station,
    spec: &scanner::ScannerSpec,
    g: &scanner::ScanGrid,
) -> Vec<LegWindow> {
    let turn = g.lines as f64 * g.head_step_rad.to_degrees();
    let start = st.heading_deg + g.head_start_rad.to_degrees();
    if !g.panoramic {
        let (lo, hi) = (
            spec.vertical_center_deg - spec.vertical_fov_deg / 2.0,
            spec.vertical_center_deg + spec.vertical_fov_deg / 2.0,
        );
        return vec![LegWindow {
            start,
            stop: start + turn,
            vmin: lo,
            vmax: hi,
        }];
    }
    let vmin = 90.0 - spec.vertical_fov_deg / 2.0;
    if turn >= 180.0 - 1e-6 {
        return vec![LegWindow {
            start,
            stop: start + 2.0 * turn,
            vmin,
            vmax: 90.0,
        }];
    }
    [start, start + 180.0]
        .map(|s| LegWindow {
            start: s,
            stop: s + turn,
            vmin,
            vmax: 90.0,
        })
        .into()
}

/// `survey.xml`: one leg per station with its grid's rates, head start/stop and vertical window.
fn survey_xml(x: &ExportInput, scanner_id: &str) -> String {
    use std::fmt::Write as _;
    let id = scanner_id;
    let mut survey = format!("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<document>\n    <!-- Exported by bim2scan {}; run from this directory: helios++ survey.xml -->\n    <survey name=\"bim2scan_survey\" scene=\"scene.xml#bim2scan_scene\" platform=\"platforms.xml#tripod\" scanner=\"scanners.xml#{id}\">\n", env!("CARGO_PKG_VERSION"));
    for (st, spec, g) in &x.stations {
        for w in leg_windows(st, spec, g) {
            let _ = writeln!(
                survey,
                "        <leg>\n            <!-- {} -->\n            <platformSettings x=\"{}\" y=\"{}\" z=\"{}\" onGround=\"false\"/>\n            <scannerSettings active=\"true\" pulseFreq_hz=\"{}\" scanFreq_hz=\"{}\" headRotatePerSec_deg=\"{}\" headRotateStart_deg=\"{}\" headRotateStop_deg=\"{}\" verticalAngleMin_deg=\"{}\" verticalAngleMax_deg=\"{}\"/>\n        </leg>",
                xml_escape(&st.name),
                st.position.x,
                st.position.y,
                st.position.z,
                g.pulse_rate_hz,
                g.scan_freq_hz(),
                g.head_step_rad.to_degrees() / g.line_period_s,
                w.start,
                w.stop,
                w.vmin,
                w.vmax
            );
        }
    }
    survey += "    </survey>\n</document>\n";
    survey
}
