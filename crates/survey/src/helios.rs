//! HELIOS++ survey compatibility: `bim2scan scan SURVEY.xml` reads a HELIOS++ survey, its scene
//! (OBJ parts with scale/rotate/translate filters), platform and scanner XML, and turns every
//! leg into a scan position with its own scanner settings.
//!
//! Asset paths resolve as HELIOS++ does — relative to the working directory, then to its asset
//! search paths (`--assets DIR`) — and, for surveys used outside their repository, relative to
//! every directory above the survey file and its `python/pyhelios/` data folder. What cannot be
//! reproduced is reported as a warning, never silently ignored.

use crate::error::{bail, invalid, Context, Result};
use geom::{DMat3, DMat4, DVec3};
use std::path::{Path, PathBuf};

/// One leg: a scan position with its own scanner settings.
#[derive(Debug, Clone)]
pub struct Leg {
    /// Scanner position (world, metres) before ground snapping.
    pub position: DVec3,
    /// Place the platform on the ground below `position` (HELIOS `onGround`).
    pub on_ground: bool,
    /// Height of the optical centre above the platform position (mount + beam origin).
    pub mount_z: f64,
    /// Head start angle (degrees).
    pub heading_deg: f64,
    /// Scanner description for this leg.
    pub spec: scanner::ScannerSpec,
    /// Timing.
    pub timing: scanner::Timing,
    /// Horizontal FOV (degrees).
    pub hfov_deg: f64,
}

/// A scene part: an OBJ file and its transform.
#[derive(Debug, Clone)]
pub struct Part {
    /// OBJ file.
    pub path: PathBuf,
    /// Up axis.
    pub up: import::UpAxis,
    /// File → world transform (the filters in order).
    pub transform: DMat4,
}

/// A HELIOS++ survey resolved to bim2scan terms.
#[derive(Debug, Clone)]
pub struct Survey {
    /// Survey name.
    pub name: String,
    /// Scene parts.
    pub parts: Vec<Part>,
    /// Active legs.
    pub legs: Vec<Leg>,
    /// What is not reproduced exactly.
    pub warnings: Vec<String>,
}

fn resolve(p: &str, survey: &Path, assets: &[PathBuf]) -> Option<PathBuf> {
    let pp = Path::new(p);
    if pp.is_absolute() {
        return pp.exists().then(|| pp.to_owned());
    }
    let mut cands = vec![pp.to_owned()];
    for a in assets {
        cands.push(a.join(pp));
    }
    let dir = survey
        .canonicalize()
        .ok()
        .and_then(|c| c.parent().map(Path::to_owned))
        .unwrap_or_default();
    for anc in dir.ancestors() {
        cands.push(anc.join(pp));
        cands.push(anc.join("python/pyhelios").join(pp));
    }
    cands.into_iter().find(|c| c.exists())
}

fn split_ref(r: &str) -> (&str, Option<&str>) {
    match r.split_once('#') {
        Some((a, b)) => (a, Some(b)),
        None => (r, None),
    }
}

/// Resolves a `file#id` reference of the survey and reads the file: (path, id, text).
fn open_asset(
    r: &str,
    what: &str,
    survey: &Path,
    assets: &[PathBuf],
) -> Result<(PathBuf, Option<String>, String)> {
    let (file, id) = split_ref(r);
    let path = resolve(file, survey, assets).ok_or_else(|| {
        invalid!(
            "{}: {what} file '{file}' not found (looked relative to the working directory, --assets DIR and the survey's parent directories)",
            survey.display()
        )
    })?;
    let text = read_doc(&path)?;
    Ok((path, id.map(str::to_string), text))
}

fn read_doc(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))
}

fn parse_doc<'a>(text: &'a str, path: &Path) -> Result<roxmltree::Document<'a>> {
    roxmltree::Document::parse(text).map_err(|e| invalid!("{}: malformed XML: {e}", path.display()))
}

fn find_by_id<'a, 'i>(
    doc: &'a roxmltree::Document<'i>,
    tag: &str,
    id: Option<&str>,
    path: &Path,
) -> Result<roxmltree::Node<'a, 'i>> {
    let all: Vec<_> = doc.descendants().filter(|n| n.has_tag_name(tag)).collect();
    match id {
        Some(id) => all
            .iter()
            .find(|n| n.attribute("id") == Some(id))
            .copied()
            .ok_or_else(|| {
                invalid!(
                    "{}: no <{tag}> with id '{id}' (found: {})",
                    path.display(),
                    all.iter()
                        .filter_map(|n| n.attribute("id"))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            }),
        None => all
            .first()
            .copied()
            .ok_or_else(|| invalid!("{}: no <{tag}> element", path.display())),
    }
}

fn num(n: &roxmltree::Node, key: &str, path: &Path) -> Result<Option<f64>> {
    match n.attribute(key) {
        None => Ok(None),
        Some(v) => v.trim().parse::<f64>().map(Some).map_err(|_| {
            invalid!(
                "{}:{}: attribute {key}=\"{v}\" is not a number",
                path.display(),
                n.document().text_pos_at(n.range().start).row
            )
        }),
    }
}

fn rotation_of(node: roxmltree::Node, path: &Path) -> Result<DMat3> {
    let mut m = DMat3::IDENTITY;
    for r in node.children().filter(|c| c.has_tag_name("rot")) {
        let a = num(&r, "angle_deg", path)?.unwrap_or(0.0).to_radians();
        let axis = match r
            .attribute("axis")
            .unwrap_or("z")
            .to_ascii_lowercase()
            .as_str()
        {
            "x" => DVec3::X,
            "y" => DVec3::Y,
            "z" => DVec3::Z,
            o => bail!(
                "{}: rotation axis '{o}' (expected x, y or z)",
                path.display()
            ),
        };
        m = DMat3::from_axis_angle(axis, a) * m;
    }
    Ok(m)
}

/// Reads the scene XML `r` ("file#id") into parts.
fn scene(r: &str, survey: &Path, assets: &[PathBuf], warn: &mut Vec<String>) -> Result<Vec<Part>> {
    let (path, id, text) = open_asset(r, "scene", survey, assets)?;
    let id = id.as_deref();
    let doc = parse_doc(&text, &path)?;
    let sc = find_by_id(&doc, "scene", id, &path)?;
    let mut parts = vec![];
    for part in sc.children().filter(|c| c.has_tag_name("part")) {
        let mut file: Option<PathBuf> = None;
        let mut up = import::UpAxis::Z;
        let mut t = DMat4::IDENTITY;
        for f in part.children().filter(|c| c.has_tag_name("filter")) {
            let ty = f.attribute("type").unwrap_or("");
            let param = |key: &str| {
                f.children()
                    .find(|c| c.has_tag_name("param") && c.attribute("key") == Some(key))
            };
            match ty {
                "objloader" => {
                    let Some(p) = param("filepath").and_then(|p| p.attribute("value")) else {
                        warn.push(format!("{}: objloader without filepath (efilepath wildcards are not supported); part skipped", path.display()));
                        continue;
                    };
                    file = Some(resolve(p, survey, assets).ok_or_else(|| {
                        invalid!("{}: scene part '{p}' not found", path.display())
                    })?);
                    if let Some(u) = param("up").and_then(|p| p.attribute("value")) {
                        up = u.parse().map_err(|e| invalid!("{}: {e}", path.display()))?;
                    }
                }
                "scale" => {
                    let s = param("scale")
                        .and_then(|p| p.attribute("value"))
                        .and_then(|v| v.trim().parse::<f64>().ok())
                        .ok_or_else(|| invalid!("{}: scale filter needs a numeric 'scale' param", path.display()))?;
                    t = DMat4::from_scale(DVec3::splat(s)) * t;
                }
                "translate" => {
                    if let Some(v) = param("offset").and_then(|p| p.attribute("value")) {
                        let c: Vec<f64> = v
                            .split(';')
                            .map(|x| x.trim().parse::<f64>())
                            .collect::<Result<_, _>>()
                            .map_err(|_| invalid!("{}: translate offset '{v}' must be x;y;z", path.display()))?;
                        if c.len() != 3 {
                            bail!("{}: translate offset '{v}' must be x;y;z", path.display());
                        }
                        t = DMat4::from_translation(DVec3::new(c[0], c[1], c[2])) * t;
                    }
                    if param("onGround").and_then(|p| p.attribute("value")).is_some_and(|v| v.trim() != "0") {
                        warn.push(format!("{}: translate onGround is not supported (part kept at its offset)", path.display()));
                    }
                }
                "rotate" => {
                    if let Some(p) = param("rotation") {
                        let m = rotation_of(p, &path)?;
                        t = DMat4::from_mat3(m) * t;
                    }
                }
                other => warn.push(format!(
                    "{}: scene part filter '{other}' is not supported (only objloader, scale, translate, rotate); part skipped",
                    path.display()
                )),
            }
        }
        if let Some(f) = file {
            parts.push(Part {
                path: f,
                up,
                transform: t,
            });
        }
    }
    if parts.is_empty() {
        bail!(
            "{}: scene '{}' has no OBJ part bim2scan can load",
            path.display(),
            id.unwrap_or("")
        );
    }
    Ok(parts)
}

/// Builds a scanner spec from a HELIOS scanner element.
fn scanner_spec(
    n: roxmltree::Node,
    path: &Path,
    warn: &mut Vec<String>,
) -> Result<(scanner::ScannerSpec, f64, f64)> {
    let id = n.attribute("id").unwrap_or("helios-scanner").to_string();
    if let Some(ch) = n.children().find(|c| c.has_tag_name("channels")) {
        let k = ch.children().filter(|c| c.has_tag_name("channel")).count();
        bail!(
            "{}: scanner '{id}' is a multi-channel sensor ({k} channels): not supported; bim2scan simulates single-beam terrestrial scanners with a rotating mirror (e.g. riegl_vz400, panoscanner)",
            path.display()
        );
    }
    let g = |k: &str| num(&n, k, path);
    let optics = n.attribute("optics").unwrap_or("rotating");
    if optics != "rotating" {
        warn.push(format!(
            "scanner '{id}': optics '{optics}' is simulated as a rotating mirror"
        ));
    }
    let rates: Vec<f64> = n
        .attribute("pulseFreqs_Hz")
        .unwrap_or("")
        .split(',')
        .filter_map(|v| v.trim().parse().ok())
        .collect();
    let scan_angle_max = g("scanAngleMax_deg")?.unwrap_or(180.0);
    let eff = g("scanAngleEffectiveMax_deg")?.unwrap_or(scan_angle_max);
    let beam_z = n
        .children()
        .find(|c| c.has_tag_name("beamOrigin"))
        .map(|b| num(&b, "z", path))
        .transpose()?
        .flatten()
        .unwrap_or(0.0);
    let nor = g("maxNOR")?.unwrap_or(0.0) as u32;
    let accuracy = g("accuracy_m")?.unwrap_or(0.0);
    let max_range = g("rangeMax_m")?.unwrap_or(1000.0);
    let spec = scanner::ScannerSpec {
        name: id.clone(),
        description: n.attribute("name").unwrap_or(&id).to_string(),
        source: format!("HELIOS++ scanner '{id}' in {}", path.display()),
        wavelength_nm: g("wavelength_nm")?.unwrap_or(1064.0),
        horizontal_fov_deg: 360.0,
        vertical_fov_deg: (2.0 * eff).min(360.0),
        vertical_center_deg: 0.0,
        min_range_m: g("rangeMin_m")?.unwrap_or(0.0),
        max_range_m: max_range,
        // HELIOS's σ is constant: reference at maximum range with floor 1.
        range_noise_m: accuracy,
        range_noise_ref_range_m: max_range,
        range_noise_ref_reflectance: 0.9,
        range_noise_ref_rate_hz: None,
        ranging_error_m: 0.0,
        angular_accuracy_rad: 0.0,
        // HELIOS gives 1/e² full angle; ours is 1/e.
        beam_divergence_rad: g("beamDivergence_rad")?.unwrap_or(0.0003) / std::f64::consts::SQRT_2,
        beam_exit_diameter_m: 0.0,
        subrays: 19,
        pulse_length_ns: g("pulseLength_ns")?.unwrap_or(4.0),
        ranging: scanner::Ranging::Pulse,
        max_returns: if nor == 0 { 4 } else { nor.min(15) },
        grazing_dropout_start_deg: 90.0,
        range_noise_floor: 1.0,
        pulse_rates_hz: vec![],
        default_pulse_rate_hz: rates.first().copied().unwrap_or(100_000.0),
        default_resolution: "helios".into(),
        max_scan_freq_hz: None,
        max_head_rotation_deg_s: g("headRotatePerSecMax_deg")?,
        resolutions: vec![scanner::Resolution {
            name: "helios".into(),
            points_per_360: 3600,
        }],
    };
    Ok((spec, scan_angle_max, beam_z))
}

/// Reads a HELIOS++ survey XML.
pub fn read(path: &Path, assets: &[PathBuf]) -> Result<Survey> {
    let text = read_doc(path)?;
    let doc = parse_doc(&text, path)?;
    let sv = find_by_id(&doc, "survey", None, path)?;
    let mut warn = vec![];
    let attr = |k: &str| {
        sv.attribute(k)
            .ok_or_else(|| invalid!("{}: <survey> needs a '{k}' attribute", path.display()))
    };
    let parts = scene(attr("scene")?, path, assets, &mut warn)?;
    let mount_z = platform_mount_z(attr("platform")?, path, assets, &mut warn)?;
    // Scanner.
    let (sc_path, sid, sc_text) = open_asset(attr("scanner")?, "scanner", path, assets)?;
    let sid = sid.as_deref();
    let sc_doc = parse_doc(&sc_text, &sc_path)?;
    let sc = find_by_id(&sc_doc, "scanner", sid, &sc_path)?;
    let (base, scan_angle_max, beam_z) = scanner_spec(sc, &sc_path, &mut warn)?;
    let templates: Vec<roxmltree::Node> = doc
        .descendants()
        .filter(|n| n.has_tag_name("scannerSettings") && n.attribute("id").is_some())
        .collect();
    let ctx = LegContext {
        path,
        templates: &templates,
        base: &base,
        scan_angle_max,
        mount_z: mount_z + beam_z,
    };
    let mut legs = vec![];
    for (li, leg) in sv.children().filter(|c| c.has_tag_name("leg")).enumerate() {
        if let Some(l) = read_leg(&ctx, leg, li, &mut warn)? {
            legs.push(l);
        }
    }
    if legs.is_empty() {
        bail!("{}: the survey has no active leg", path.display());
    }
    warn.push("HELIOS++ full-waveform output, trajectories and spectral reflectances (helios_spectra) are not reproduced; materials come from bim2scan's table".into());
    Ok(Survey {
        name: sv.attribute("name").unwrap_or("survey").to_string(),
        parts,
        legs,
        warnings: warn,
    })
}

/// Height of the platform's scanner mount (static platforms; others and mount rotations
/// are reported).
fn platform_mount_z(
    r: &str,
    path: &Path,
    assets: &[PathBuf],
    warn: &mut Vec<String>,
) -> Result<f64> {
    let (pf_path, pid, pf_text) = open_asset(r, "platform", path, assets)?;
    let pid = pid.as_deref();
    let pf_doc = parse_doc(&pf_text, &pf_path)?;
    let plat = find_by_id(&pf_doc, "platform", pid, &pf_path)?;
    if plat.attribute("type").is_some_and(|t| t != "static") {
        warn.push(format!(
            "platform '{}' is of type '{}': only static (tripod) platforms are simulated; each leg is a static scan",
            pid.unwrap_or(""),
            plat.attribute("type").unwrap_or("")
        ));
    }
    let mount = plat.children().find(|c| c.has_tag_name("scannerMount"));
    let mount_z = mount
        .map(|m| num(&m, "z", &pf_path))
        .transpose()?
        .flatten()
        .unwrap_or(0.0);
    if let Some(m) = mount {
        if m.children().any(|c| c.has_tag_name("rot")) {
            warn.push("scanner mount rotations (e.g. tripod_down) are not supported; the head axis stays vertical".into());
        }
    }
    Ok(mount_z)
}

/// What every leg of a survey shares.
struct LegContext<'a, 'd, 'i> {
    path: &'a Path,
    templates: &'a [roxmltree::Node<'d, 'i>],
    base: &'a scanner::ScannerSpec,
    /// HELIOS's scanAngleMax (degrees).
    scan_angle_max: f64,
    /// Optical centre above the platform position.
    mount_z: f64,
}

/// A leg's vertical window as HELIOS++ reads it.
struct VerticalWindow {
    min: Option<f64>,
    max: Option<f64>,
    scan_angle: Option<f64>,
}

impl VerticalWindow {
    /// Sets `spec`'s vertical field of view. HELIOS++ sweeps the mirror over
    /// [−scanAngleMax, scanAngleMax) and fires only inside the window, so angles beyond the
    /// sweep are never reached: they are clipped, with the warning returned.
    fn apply(&self, spec: &mut scanner::ScannerSpec, scan_angle_max: f64) -> Option<String> {
        let clip = |v: Option<f64>| v.map(|x| x.clamp(-scan_angle_max, scan_angle_max));
        let (a, b) = (clip(self.min), clip(self.max));
        match (a, b) {
            (Some(a), Some(b)) if b > a => {
                spec.vertical_fov_deg = (b - a).min(360.0);
                spec.vertical_center_deg = (a + b) / 2.0;
            }
            _ => {
                let sa = self.scan_angle.unwrap_or(scan_angle_max).min(180.0);
                spec.vertical_fov_deg = (2.0 * sa).min(360.0);
                spec.vertical_center_deg = 0.0;
            }
        }
        (a != self.min || b != self.max).then(|| {
            format!("vertical angles beyond ±{scan_angle_max}° (the mirror's sweep) are never reached; clipped as HELIOS++ does")
        })
    }
}

/// One leg: its position and scanner settings (its own, else its template's); `None` when
/// the leg is inactive.
fn read_leg(
    ctx: &LegContext,
    leg: roxmltree::Node,
    li: usize,
    warn: &mut Vec<String>,
) -> Result<Option<Leg>> {
    let LegContext {
        path,
        templates,
        base,
        scan_angle_max,
        mount_z,
    } = *ctx;
    let ps = leg
        .children()
        .find(|c| c.has_tag_name("platformSettings"))
        .ok_or_else(|| {
            invalid!(
                "{}: leg {} has no <platformSettings>",
                path.display(),
                li + 1
            )
        })?;
    let ss = leg
        .children()
        .find(|c| c.has_tag_name("scannerSettings"))
        .ok_or_else(|| {
            invalid!(
                "{}: leg {} has no <scannerSettings>",
                path.display(),
                li + 1
            )
        })?;
    let tpl = match ss.attribute("template") {
        Some(t) => Some(
            templates
                .iter()
                .find(|n| n.attribute("id") == Some(t))
                .copied()
                .ok_or_else(|| {
                    invalid!(
                        "{}: leg {}: unknown scannerSettings template '{t}'",
                        path.display(),
                        li + 1
                    )
                })?,
        ),
        None => None,
    };
    let get = |k: &str| -> Result<Option<f64>> {
        match num(&ss, k, path)? {
            Some(v) => Ok(Some(v)),
            None => match tpl {
                Some(t) => num(&t, k, path),
                None => Ok(None),
            },
        }
    };
    let active = ss
        .attribute("active")
        .or_else(|| tpl.and_then(|t| t.attribute("active")))
        .unwrap_or("true");
    if active == "false" {
        return Ok(None);
    }
    let pos = DVec3::new(
        num(&ps, "x", path)?.unwrap_or(0.0),
        num(&ps, "y", path)?.unwrap_or(0.0),
        num(&ps, "z", path)?.unwrap_or(0.0),
    );
    let on_ground = ps.attribute("onGround") == Some("true");
    let mut spec = base.clone();
    let pf_hz = get("pulseFreq_hz")?.unwrap_or(spec.default_pulse_rate_hz);
    let window = VerticalWindow {
        min: get("verticalAngleMin_deg")?,
        max: get("verticalAngleMax_deg")?,
        scan_angle: get("scanAngle_deg")?,
    };
    if let Some(w) = window.apply(&mut spec, scan_angle_max) {
        warn.push(format!("leg {}: {w}", li + 1));
    }
    let start = get("headRotateStart_deg")?.unwrap_or(0.0);
    let stop = get("headRotateStop_deg")?.unwrap_or(start + 360.0);
    let mut turn = stop - start;
    if turn <= 0.0 {
        turn += 360.0;
    }
    if turn > 360.0 + 1e-9 {
        warn.push(format!(
            "leg {}: head rotation over {turn}° is clipped to 360°",
            li + 1
        ));
    }
    // Panoramic scanners see both sides per mirror line: a 180° head turn covers 360°.
    let hfov = if spec.panoramic() {
        (2.0 * turn).min(360.0)
    } else {
        turn.min(360.0)
    };
    // HELIOS samples a mirror line over 2·scanAngleMax per revolution; bim2scan over 360°.
    // Keep HELIOS's angular steps (the point pattern) by scaling the frequencies.
    let k = 2.0 * scan_angle_max / 360.0;
    let (scan_freq, head_rate) = match (get("scanFreq_hz")?, get("headRotatePerSec_deg")?) {
        (Some(f), Some(h)) => (f, h),
        (f, h) => {
            let dv = get("verticalResolution_deg")?;
            let dh = get("horizontalResolution_deg")?;
            match (dv, dh) {
                (Some(dv), Some(dh)) => {
                    let f = pf_hz * dv / (2.0 * scan_angle_max);
                    (f, dh * f)
                }
                _ => bail!(
                    "{}: leg {}: give scanFreq_hz and headRotatePerSec_deg, or verticalResolution_deg and horizontalResolution_deg (found scanFreq_hz={f:?}, headRotatePerSec_deg={h:?})",
                    path.display(),
                    li + 1
                ),
            }
        }
    };
    spec.max_head_rotation_deg_s = None;
    let timing = scanner::Timing::Rates {
        pulse_freq_hz: pf_hz,
        scan_freq_hz: scan_freq * k,
        head_rotate_deg_s: head_rate * k,
    };
    // Validate now, naming the leg.
    scanner::ScanGrid::resolve_fov(&spec, &timing, None, Some(hfov))
        .with_context(|| format!("{}: leg {}", path.display(), li + 1))?;
    Ok(Some(Leg {
        position: pos,
        on_ground,
        mount_z,
        heading_deg: start,
        spec,
        timing,
        hfov_deg: hfov,
    }))
}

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
