//! Reading a HELIOS++ survey: the survey XML, its scene (OBJ parts and their filters), the
//! platform and the scanner, resolved as HELIOS++ resolves asset paths.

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
            "{}: {what} file '{file}' not found (looked relative to the working directory, the asset directories and the survey's parent directories)",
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
        weak_dropout_decades: 0.0,
        intensity: scanner::IntensityMode::Raw,
        intensity_incidence_exponent: None,
        range_noise_floor: 1.0,
        pulse_rates_hz: vec![],
        default_pulse_rate_hz: rates.first().copied().unwrap_or(100_000.0),
        default_resolution: "helios".into(),
        max_scan_freq_hz: None,
        max_head_rotation_deg_s: g("headRotatePerSecMax_deg")?,
        resolutions: vec![scanner::Resolution {
            name: "helios".into(),
            points_per_360: 3600,
            mirror_points_per_360: None,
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
