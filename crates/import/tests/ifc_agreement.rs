//! Agreement of our IFC import with IfcOpenShell 0.9.0 on every shared IFC file with a reference
//! (`../shared/data/reference/**/*.json`): share of reference elements matched by GlobalId whose
//! bounding box corners agree within 1 cm (after removing one global translation) and whose area
//! agrees within 5 %.
use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn shared() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    p.exists().then_some(p)
}

/// Every file below `dir` with extension `ext`, sorted.
fn files_with_extension(dir: &Path, ext: &str) -> Vec<PathBuf> {
    fn walk(d: &Path, ext: &str, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, ext, out);
            } else if p.extension().is_some_and(|x| x == ext) {
                out.push(p);
            }
        }
    }
    let mut out = vec![];
    walk(dir, ext, &mut out);
    out.sort();
    out
}

struct Row {
    file: String,
    reference: usize,
    ours: usize,
    agree: usize,
    share: f64,
    seconds: f64,
    ref_seconds: f64,
    worst: Vec<String>,
    /// Elements checked against an independent truth instead of a faulty reference.
    artifacts: Vec<String>,
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn compare(
    ifc: &Path,
    reference: &serde_json::Value,
    label: &str,
    opts: &import::ImportOptions,
) -> Row {
    let t0 = std::time::Instant::now();
    let model = import::load(ifc, opts);
    let seconds = t0.elapsed().as_secs_f64();
    let refs = reference["elements"].as_array().unwrap();
    let model = match model {
        Ok(m) => m,
        Err(e) => {
            return Row {
                file: label.into(),
                reference: refs.len(),
                ours: 0,
                agree: 0,
                share: if refs.is_empty() { 1.0 } else { 0.0 },
                seconds,
                ref_seconds: reference["seconds"].as_f64().unwrap_or(0.0),
                worst: vec![format!("load failed: {e}")],
                artifacts: vec![],
            }
        }
    };
    let by_guid: HashMap<&str, &import::Element> = model
        .elements
        .iter()
        .map(|e| (e.source_id.as_str(), e))
        .collect();
    let fails: HashMap<&str, &import::ElementFailure> = model
        .failures
        .iter()
        .map(|f| (f.guid.as_str(), f))
        .collect();
    let v3 = |v: &serde_json::Value| {
        [
            v[0].as_f64().unwrap(),
            v[1].as_f64().unwrap(),
            v[2].as_f64().unwrap(),
        ]
    };
    // Global translation: median offset of the min corners of matched elements.
    let mut d = [vec![], vec![], vec![]];
    for r in refs {
        if let Some(e) = by_guid.get(r["guid"].as_str().unwrap()) {
            let b = e.mesh.bounds();
            let rm = v3(&r["bbox_min"]);
            for k in 0..3 {
                d[k].push(b.min[k] - rm[k]);
            }
        }
    }
    let t = [
        median(d[0].clone()),
        median(d[1].clone()),
        median(d[2].clone()),
    ];
    let mut agree = 0;
    let mut worst: Vec<(f64, String)> = vec![];
    let mut artifacts = vec![];
    for r in refs {
        let g = r["guid"].as_str().unwrap();
        let class = r["ifc_class"].as_str().unwrap_or("");
        let Some(e) = by_guid.get(g) else {
            let why = fails
                .get(g)
                .map(|f| f.reason.clone())
                .unwrap_or_else(|| "not produced".into());
            worst.push((f64::INFINITY, format!("{class} {g}: missing ({why})")));
            continue;
        };
        let b = e.mesh.bounds();
        let (rmn, rmx) = (v3(&r["bbox_min"]), v3(&r["bbox_max"]));
        let mut dev: f64 = 0.0;
        for k in 0..3 {
            dev = dev
                .max((b.min[k] - t[k] - rmn[k]).abs())
                .max((b.max[k] - t[k] - rmx[k]).abs());
        }
        let ra = r["area_m2"].as_f64().unwrap();
        let oa = e.mesh.area();
        if let Some(check) = reference_artifact(g) {
            match check(e) {
                Ok(()) => {
                    agree += 1;
                    artifacts.push(format!("{class} {g}: {}", check_note(g)));
                }
                Err(why) => worst.push((f64::INFINITY, format!("{class} {g}: {why}"))),
            }
            continue;
        }
        let rel = if ra > 0.0 { (oa - ra).abs() / ra } else { oa };
        if dev <= 0.01 && rel <= 0.05 {
            agree += 1;
        } else {
            worst.push((
                dev.max(rel),
                format!(
                    "{class} {g}: bbox off by {:.4} m, area {:.4} vs {:.4} m2 ({:+.1} %)",
                    dev,
                    oa,
                    ra,
                    100.0 * (oa - ra) / ra.max(1e-12)
                ),
            ));
        }
    }
    worst.sort_by(|a, b| b.0.total_cmp(&a.0));
    Row {
        file: label.into(),
        reference: refs.len(),
        ours: model.elements.len(),
        agree,
        share: if refs.is_empty() {
            1.0
        } else {
            agree as f64 / refs.len() as f64
        },
        seconds,
        ref_seconds: reference["seconds"].as_f64().unwrap_or(0.0),
        worst: worst.into_iter().take(5).map(|w| w.1).collect(),
        artifacts,
    }
}

/// A check of one element against an independent truth: `Err` says what disagrees.
type Check = fn(&import::Element) -> Result<(), String>;

/// Reference elements whose IfcOpenShell 0.9 tessellation is itself wrong, each with the
/// independent truth (read from the IFC text by hand) our geometry is checked against instead.
fn reference_artifact(guid: &str) -> Option<Check> {
    match guid {
        // 1001--reinforcingBar--segfault.ifc: an 8 mm bar (IfcSweptDiskSolid, radius 4 mm)
        // along a 23-segment composite curve whose points all lie between z = 36679 and
        // 39826 mm; BarLength = 14580.56 mm. The directrix has an 11.8 mm gap before its last
        // arc, and IfcOpenShell's sweep there reaches down to z = 36.647 m, 28 mm below the
        // lowest point of the directrix minus the radius (36.675 m). Checked instead: the z
        // extent is the directrix's +- the radius (1 mm), the swept length (area / 2 pi r) is
        // the authored bar length (1 %), and x/y agree with the reference (1 cm).
        "1UcV7raTrDpPwBikH5OR6i" => Some(|e| {
            let b = e.mesh.bounds();
            let (zmin, zmax) = (36.679 - 0.004, 39.826 + 0.004);
            if (b.min.z - zmin).abs() > 1e-3 || (b.max.z - zmax).abs() > 1e-3 {
                return Err(format!(
                    "z extent {:.4} .. {:.4} m, the directrix gives {zmin:.4} .. {zmax:.4}",
                    b.min.z, b.max.z
                ));
            }
            let length = e.mesh.area() / (2.0 * std::f64::consts::PI * 0.004);
            if (length / 14.58056 - 1.0).abs() > 0.01 {
                return Err(format!("swept length {length:.3} m, BarLength 14.581 m"));
            }
            let (rmin, rmax) = ([20.90912, 12.688103], [21.160774, 12.940784]);
            for k in 0..2 {
                if (b.min[k] - rmin[k]).abs() > 0.01 || (b.max[k] - rmax[k]).abs() > 0.01 {
                    return Err(format!("x/y extent {:?} .. {:?}", b.min, b.max));
                }
            }
            Ok(())
        }),
        // ISSUE_171_IfcSurfaceCurveSweptAreaSolid.ifc, the parapet: three profiles (#2851,
        // #2884, #2900) swept around the same closed planar polyline (#2915). IfcOpenShell
        // fails on the third item (#2922, "Failed to process shape") and leaves it out, and
        // closes the first (#2918) with two coincident mitre faces at its seam (2 x 0.1847 m2
        // of inner surface). Checked instead, with the points read from the file text here:
        // the area is the sum over the three profiles of each profile edge times the perimeter
        // of the directrix offset by the edge's mean lateral coordinate (offset polygons by
        // line intersection), the z extent is 5.4 .. 6.4 m (base 5.5 m, profile x -0.1 ..
        // 0.9), and x/y are the offset polygons' extent at each profile's lateral extremes.
        "34NVzrh5jAM8RBktlh_PA$" => Some(|e| {
            let text = std::fs::read_to_string(
                shared()
                    .unwrap()
                    .join("thatopen-engine_web-ifc/ISSUE_171_IfcSurfaceCurveSweptAreaSolid.ifc"),
            )
            .map_err(|e| e.to_string())?;
            let polyline = |id: u32| -> Vec<[f64; 2]> {
                let rec = |id: &str| {
                    let head = format!("\n{id}=");
                    let at = text.find(&head).unwrap() + head.len();
                    text[at..at + text[at..].find(';').unwrap()].to_string()
                };
                let r = rec(&format!("#{id}"));
                let inner = &r[r.find("((").unwrap() + 2..r.rfind("))").unwrap()];
                let mut v: Vec<[f64; 2]> = inner
                    .split(',')
                    .map(|p| {
                        let c = rec(p.trim());
                        let c = &c[c.find("((").unwrap() + 2..c.find("))").unwrap()];
                        let mut it = c.split(',').map(|x| x.trim().parse::<f64>().unwrap());
                        [it.next().unwrap(), it.next().unwrap()]
                    })
                    .collect();
                if v.first() == v.last() {
                    v.pop();
                }
                v
            };
            let d = polyline(2915);
            // Directrix offset by y to the right of travel (Axis2 = t x z), closed.
            let offset = |y: f64| -> Vec<[f64; 2]> {
                let n = d.len();
                let line = |k: usize| {
                    let (a, b) = (d[k], d[(k + 1) % n]);
                    let l = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
                    let t = [(b[0] - a[0]) / l, (b[1] - a[1]) / l];
                    ([a[0] + y * t[1], a[1] - y * t[0]], t)
                };
                (0..n)
                    .map(|k| {
                        let ((p, u), (r, v)) = (line((k + n - 1) % n), line(k));
                        // p + s u = r + w v
                        let det = u[0] * (-v[1]) - u[1] * (-v[0]);
                        let s = ((r[0] - p[0]) * (-v[1]) - (r[1] - p[1]) * (-v[0])) / det;
                        [p[0] + s * u[0], p[1] + s * u[1]]
                    })
                    .collect()
            };
            let dist =
                |a: [f64; 2], b: [f64; 2]| ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            let perimeter = |y: f64| {
                let o = offset(y);
                (0..o.len())
                    .map(|k| dist(o[k], o[(k + 1) % o.len()]))
                    .sum::<f64>()
            };
            let (mut want, mut lo, mut hi) = (0.0, [f64::MAX; 2], [f64::MIN; 2]);
            for profile in [2851, 2884, 2900] {
                let q = polyline(profile);
                want += (0..q.len())
                    .map(|j| {
                        let (a, b) = (q[j], q[(j + 1) % q.len()]);
                        dist(a, b) * perimeter(0.5 * (a[1] + b[1]))
                    })
                    .sum::<f64>();
                let ys = q.iter().map(|p| p[1]);
                for y in [
                    ys.clone().fold(f64::MAX, f64::min),
                    ys.fold(f64::MIN, f64::max),
                ] {
                    for p in offset(y) {
                        for k in 0..2 {
                            lo[k] = f64::min(lo[k], p[k]);
                            hi[k] = f64::max(hi[k], p[k]);
                        }
                    }
                }
            }
            let got = e.mesh.area();
            if (got / want - 1.0).abs() > 1e-4 {
                return Err(format!("area {got:.4} m2, the three sweeps give {want:.4}"));
            }
            let b = e.mesh.bounds();
            if (b.min.z - 5.4).abs() > 1e-3 || (b.max.z - 6.4).abs() > 1e-3 {
                return Err(format!("z extent {:.4} .. {:.4} m", b.min.z, b.max.z));
            }
            for k in 0..2 {
                if (b.min[k] - lo[k]).abs() > 1e-3 || (b.max[k] - hi[k]).abs() > 1e-3 {
                    return Err(format!(
                        "x/y extent {:?} .. {:?}, want {lo:?} .. {hi:?}",
                        b.min, b.max
                    ));
                }
            }
            Ok(())
        }),
        _ => None,
    }
}

fn check_note(guid: &str) -> &'static str {
    match guid {
        "1UcV7raTrDpPwBikH5OR6i" => {
            "reference sweep overshoots 28 mm at a directrix gap; checked against the \
             directrix extent and BarLength instead"
        }
        "34NVzrh5jAM8RBktlh_PA$" => {
            "IfcOpenShell drops one of three swept items and adds seam faces to another; \
             checked against the analytic area and extent of the three mitred sweeps"
        }
        _ => "checked against an independent truth",
    }
}

/// Required share of agreeing reference elements, on every file.
const TARGET: f64 = 0.99;

#[test]
#[ignore = "needs ../shared/data (run by .ci/run with --include-ignored)"]
fn ifc_agrees_with_ifcopenshell() {
    let data = shared().expect("../shared/data not found");
    let refdir = data.join("reference");
    let files = files_with_extension(&refdir, "json");
    let tmp = std::env::temp_dir().join(format!("bim2scan-ifc-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let mut rows = vec![];
    for f in &files {
        let rel = f.strip_prefix(&refdir).unwrap().with_extension("ifc");
        let mut ifc = data.join(&rel);
        if !ifc.exists() {
            let zip = ifc.with_extension("zip");
            if !zip.exists() {
                continue;
            }
            let st = std::process::Command::new("unzip")
                .args([
                    "-o",
                    "-q",
                    zip.to_str().unwrap(),
                    "-d",
                    tmp.to_str().unwrap(),
                ])
                .status();
            if !st.map(|s| s.success()).unwrap_or(false) {
                eprintln!("cannot unzip {}", zip.display());
                continue;
            }
            ifc = tmp.join(rel.file_name().unwrap());
        }
        let reference: serde_json::Value =
            serde_json::from_slice(&std::fs::read(f).unwrap()).unwrap();
        let label = rel.display().to_string();
        rows.push(compare(&ifc, &reference, &label, &Default::default()));
        // Circular extrusions tessellated by us to a tight chord tolerance must agree too.
        let fine = import::ImportOptions {
            chord_tolerance: Some(0.002),
            ..Default::default()
        };
        rows.push(compare(
            &ifc,
            &reference,
            &format!("{label} [2 mm chords]"),
            &fine,
        ));
    }
    println!(
        "\n{:<70} {:>6} {:>6} {:>6} {:>7} {:>8} {:>8}",
        "file", "ref", "ours", "agree", "share", "ours s", "ios s"
    );
    let mut bad = vec![];
    for r in &rows {
        println!(
            "{:<70} {:>6} {:>6} {:>6} {:>6.1}% {:>8.2} {:>8.2}",
            r.file,
            r.reference,
            r.ours,
            r.agree,
            100.0 * r.share,
            r.seconds,
            r.ref_seconds
        );
        for a in &r.artifacts {
            println!("      reference artifact: {a}");
        }
        if r.share < TARGET {
            for w in &r.worst {
                println!("      {w}");
            }
        }
        if r.share + 1e-9 < TARGET {
            bad.push(r.file.clone());
        }
    }
    std::fs::remove_dir_all(&tmp).ok();
    assert!(rows.len() >= 20, "expected the shared reference files");
    assert!(bad.is_empty(), "below the {TARGET} target: {bad:?}");
}

/// Shared IFC files IfcOpenShell has no reference for (schemas it cannot read, such as
/// IFC2X_FINAL or IFC4X3_RC2) must still load: at least one element, every element with
/// triangles, a positive area and finite bounds, the whole model within 100 km and its
/// elements inside it.
#[test]
#[ignore = "needs ../shared/data (run by .ci/run with --include-ignored)"]
fn unreferenced_files_load_with_plausible_geometry() {
    let data = shared().expect("../shared/data not found");
    let files = files_with_extension(&data, "ifc");
    let mut checked = 0;
    for f in files {
        let rel = f.strip_prefix(&data).unwrap();
        if data
            .join("reference")
            .join(rel)
            .with_extension("json")
            .exists()
        {
            continue;
        }
        let m = import::load(&f, &import::ImportOptions::default())
            .unwrap_or_else(|e| panic!("{}: {e}", rel.display()));
        assert!(!m.elements.is_empty(), "{}: no elements", rel.display());
        let b = m.bounds();
        let extent = (b.max - b.min).max_element();
        assert!(
            b.min.is_finite() && b.max.is_finite() && extent < 1e5,
            "{}: model bounds {:?} .. {:?}",
            rel.display(),
            b.min,
            b.max
        );
        let area: f64 = m.elements.iter().map(|e| e.mesh.area()).sum();
        for e in &m.elements {
            assert!(
                e.mesh.triangle_count() > 0 && e.mesh.area() > 0.0,
                "{}: {} has no surface",
                rel.display(),
                e.source_id
            );
        }
        println!(
            "{:<70} {:>5} elements {:>9} triangles {:>12.1} m2, extent {:.1} m",
            rel.display(),
            m.elements.len(),
            m.elements
                .iter()
                .map(|e| e.mesh.triangle_count())
                .sum::<usize>(),
            area,
            extent
        );
        checked += 1;
    }
    assert!(
        checked >= 3,
        "expected the shared files without a reference"
    );
}
