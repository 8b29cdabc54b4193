//! `bim2scan calibrate` against scans whose parameters are known: steps set in a scanner file
//! and the noise the simulation actually added (a noisy scan minus the same grid scanned
//! ideally, pulse by pulse); the written scanner file is one `scan` accepts; bad input is
//! named and nothing is written. The shared real scan runs end to end (ignored without it).

use std::path::Path;
use std::process::Command;

fn bim2scan(dir: &Path, args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_bim2scan"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap()
}

fn ok(dir: &Path, args: &[&str]) -> String {
    let o = bim2scan(dir, args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// A JSON file the run wrote.
fn json(dir: &Path, file: &str) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(dir.join(file)).unwrap()).unwrap()
}

/// `eval CLOUD --reference REFERENCE --out OUT` and its fingerprint's ratio per quantity.
fn fingerprint(dir: &Path, cloud: &str, reference: &str, out: &str) -> impl Fn(&str) -> f64 {
    ok(
        dir,
        &["eval", cloud, "--reference", reference, "--out", out],
    );
    let m = json(dir, &format!("{out}/metrics.json"));
    let rows = m["reference"]["fingerprint"]["rows"]
        .as_array()
        .unwrap()
        .clone();
    move |q: &str| {
        let r = rows.iter().find(|r| r["quantity"] == q);
        r.unwrap_or_else(|| panic!("no {q}"))["ratio"]
            .as_f64()
            .unwrap()
    }
}

/// A small generated plant in `dir` (`plant.ifc`) and the FARO preset's scanner file text.
fn plant_and_faro(dir: &Path) -> String {
    ok(
        dir,
        &["generate", "plant", "--size", "small", "--out", "plant.ifc"],
    );
    let o = bim2scan(dir, &["scanners", "--show", "faro-focus-s150", "--toml"]);
    assert!(o.status.success());
    String::from_utf8(o.stdout).unwrap()
}

/// `text` with its top-level `key` set to `value`: replaced, or added after the name.
fn set_key(text: &str, key: &str, value: &str) -> String {
    match text.lines().find(|l| l.starts_with(&format!("{key} ="))) {
        Some(line) => text.replacen(line, &format!("{key} = {value}"), 1),
        None => text.replacen("\nname =", &format!("\n{key} = {value}\nname ="), 1),
    }
}

/// The number a scanner file gives `key`, if it names it.
fn key_value(text: &str, key: &str) -> Option<f64> {
    let line = text.lines().find(|l| l.starts_with(&format!("{key} =")))?;
    line.split('=').nth(1)?.trim().parse().ok()
}

/// A FARO-like scanner with 0.05° between lines, 0.2° along a line, no angular noise, the
/// central ray of a beam without width (no footprint spread on slanted surfaces), and 2 mm
/// range noise held by the floor (the reference, a 1 % target at
/// 100 m, is weaker than any return here: the noise is flat).
fn known_scanner(dir: &Path) {
    let o = bim2scan(dir, &["scanners", "--show", "faro-focus-s150", "--toml"]);
    assert!(o.status.success());
    let mut t = String::from_utf8(o.stdout).unwrap();
    let set = |t: &mut String, key: &str, value: &str| *t = set_key(t, key, value);
    set(&mut t, "name", "\"known\"");
    set(&mut t, "range_noise_m", "0.002");
    set(&mut t, "range_noise_ref_range_m", "100.0");
    set(&mut t, "range_noise_ref_reflectance", "0.01");
    set(&mut t, "angular_accuracy_rad", "0.0");
    set(&mut t, "subrays", "1");
    set(&mut t, "beam_divergence_rad", "1e-9");
    set(&mut t, "beam_exit_diameter_m", "1e-9");
    set(&mut t, "range_noise_floor", "1.0");
    set(&mut t, "default_resolution", "\"known\"");
    let t = t.replacen(
        "resolutions = [",
        "resolutions = [\n  { name = \"known\", points_per_360 = 7200, mirror_points_per_360 = 1800 },",
        1,
    );
    assert!(
        t.contains("range_noise_floor = 1.0") && t.contains("mirror_points_per_360"),
        "{t}"
    );
    std::fs::write(dir.join("known.toml"), t).unwrap();
}

/// Range from the scan position of every (line, sample) of a LAS scan seen under 60° of
/// incidence or less (the footprint's own range spread grows with the incidence's tangent;
/// flat patches are found on such surfaces).
fn ranges(path: &Path, origin: [f64; 3]) -> std::collections::HashMap<(u32, u32), f64> {
    let c = io::read_points(path).unwrap();
    (0..c.len())
        .filter(|&k| c.incidence[k] <= 60.0)
        .map(|k| {
            let d: f64 = (0..3).map(|a| (c.xyz[3 * k + a] - origin[a]).powi(2)).sum();
            ((c.line[k], c.sample[k]), d.sqrt())
        })
        .collect()
}

#[test]
fn calibrate_recovers_the_steps_and_the_noise_of_a_known_scanner() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    ok(
        dir,
        &["generate", "plant", "--size", "small", "--out", "plant.ifc"],
    );
    known_scanner(dir);
    let scan = |extra: &[&str], out: &str| {
        let mut a = vec!["scan", "--model", "plant.ifc", "-p", "0,0,1.6", "--scanner"];
        a.extend(["known.toml", "--hfov", "40", "--out", out]);
        a.extend(extra);
        ok(dir, &a);
    };
    scan(&["--format", "e57"], "e57");
    scan(&["--format", "las"], "las");
    scan(&["--format", "las", "--ideal"], "ideal");
    ok(
        dir,
        &[
            "calibrate",
            "e57/scan_000.e57",
            "--out",
            "cal.toml",
            "--report",
            "rep",
        ],
    );
    let cal = json(dir, "rep/calibration.json");
    let s = &cal["scans"][0];
    let h = s["steps"]["horizontal_step_deg"]["value"].as_f64().unwrap();
    let v = s["steps"]["vertical_step_deg"]["value"].as_f64().unwrap();
    assert!(
        (h / 0.05 - 1.0).abs() < 0.01 && (v / 0.2 - 1.0).abs() < 0.01,
        "{h} {v}"
    );
    // The noise the simulation added, per range bin of the calibration: noisy − ideal range
    // of the same pulse (beyond 5 cm the two saw different surfaces).
    let (noisy, ideal) = (
        ranges(&dir.join("las/scan_000.las"), [0.0, 0.0, 1.6]),
        ranges(&dir.join("ideal/scan_000.las"), [0.0, 0.0, 1.6]),
    );
    let sigma = s["noise"]["sigma_m"]["value"].as_f64().unwrap();
    assert!((sigma / 0.002 - 1.0).abs() < 0.15, "{sigma}");
    let bins = s["noise"]["against_range"].as_array().unwrap();
    assert!(bins.len() >= 4, "{bins:?}");
    for b in bins {
        let (lo, hi) = (b["x_min"].as_f64().unwrap(), b["x_max"].as_f64().unwrap());
        let d: Vec<f64> = ideal
            .iter()
            .filter(|(_, &r)| r >= lo && r <= hi)
            .filter_map(|(k, r)| noisy.get(k).map(|n| n - r))
            .filter(|e| e.abs() < 0.05)
            .collect();
        let truth = (d.iter().map(|e| e * e).sum::<f64>() / d.len() as f64).sqrt();
        let got = b["y"]["value"].as_f64().unwrap();
        assert!(
            (got / truth - 1.0).abs() < 0.15,
            "{lo}–{hi} m: {got} against {truth}"
        );
    }
    // The scanner file: its grid is the measured one, and `scan` takes it.
    let text = std::fs::read_to_string(dir.join("cal.toml")).unwrap();
    assert!(
        text.contains("points_per_360 = 7200") && text.contains("mirror_points_per_360 = 1800"),
        "{text}"
    );
    assert!(text.contains("# instrument range noise on"), "{text}");
    ok(
        dir,
        &[
            "scan",
            "--model",
            "plant.ifc",
            "-p",
            "0,0,1.6",
            "--scanner",
            "cal.toml",
            "--hfov",
            "10",
            "--out",
            "again",
        ],
    );
    assert!(dir.join("again/scan_000.las").is_file());
    // LAS with the scan position gives the same steps.
    ok(
        dir,
        &[
            "calibrate",
            "las/scan_000.las",
            "--position",
            "0,0,1.6",
            "--out",
            "las.toml",
        ],
    );
    assert!(std::fs::read_to_string(dir.join("las.toml"))
        .unwrap()
        .contains("points_per_360 = 7200"));
    // The same points in a plain LAS another tool wrote (no line/sample): the grid is rebuilt
    // from the angles, with the same steps.
    plain_las(&dir.join("las/scan_000.las"), &dir.join("plain.las"));
    ok(
        dir,
        &[
            "calibrate",
            "plain.las",
            "--position",
            "0,0,1.6",
            "--out",
            "plain.toml",
        ],
    );
    let text = std::fs::read_to_string(dir.join("plain.toml")).unwrap();
    let value = |key: &str| key_value(&text, key).unwrap_or_else(|| panic!("no {key}: {text}"));
    let (h, v) = (value("points_per_360"), value("mirror_points_per_360"));
    assert!(
        (h / 7200.0 - 1.0).abs() < 0.01 && (v / 1800.0 - 1.0).abs() < 0.01,
        "{text}"
    );
    // Two scans of the same scanner pool into one file: the steps of either, the noise over
    // both scans' patches.
    let mut a = vec![
        "scan",
        "--model",
        "plant.ifc",
        "-p",
        "4,3,1.6",
        "--scanner",
        "known.toml",
    ];
    a.extend(["--hfov", "40", "--format", "e57", "--out", "e57b"]);
    ok(dir, &a);
    ok(
        dir,
        &[
            "calibrate",
            "e57/scan_000.e57",
            "e57b/scan_000.e57",
            "--out",
            "both.toml",
        ],
    );
    let text = std::fs::read_to_string(dir.join("both.toml")).unwrap();
    assert!(text.contains("pooled over 2 scans"), "{text}");
    assert!(text.contains("points_per_360 = 7200"), "{text}");
    let noise = key_value(&text, "range_noise_m").unwrap();
    assert!((noise / 0.002 - 1.0).abs() < 0.15, "{noise}");
    // The same scan as Leica PTX (its grid and registration, no-returns as 0 0 0): the same
    // grid.
    ptx_from_las(
        &dir.join("las/scan_000.las"),
        &dir.join("scan.ptx"),
        [0.0, 0.0, 1.6],
    );
    ok(dir, &["calibrate", "scan.ptx", "--out", "ptx.toml"]);
    let text = std::fs::read_to_string(dir.join("ptx.toml")).unwrap();
    assert!(
        text.contains("points_per_360 = 7200") && text.contains("mirror_points_per_360 = 1800"),
        "{text}"
    );
}

/// The points of a bim2scan LAS scan as one PTX scan: columns its lines, rows its samples,
/// coordinates in the scanner's frame, the registration the translation to `origin`.
fn ptx_from_las(from: &Path, to: &Path, origin: [f64; 3]) {
    let c = io::read_points(from).unwrap();
    let (l0, l1) = (c.line.iter().min().unwrap(), c.line.iter().max().unwrap());
    let (s0, s1) = (
        c.sample.iter().min().unwrap(),
        c.sample.iter().max().unwrap(),
    );
    let (cols, rows) = ((l1 - l0 + 1) as usize, (s1 - s0 + 1) as usize);
    let mut cells = vec![None; cols * rows];
    for k in 0..c.len() {
        let cell = (c.line[k] - l0) as usize * rows + (c.sample[k] - s0) as usize;
        let p: Vec<f64> = (0..3).map(|a| c.xyz[3 * k + a] - origin[a]).collect();
        cells[cell] = Some((p, c.intensity[k] as f64 / 65535.0));
    }
    let [x, y, z] = origin;
    let mut text = format!(
        "{cols}\n{rows}\n{x} {y} {z}\n1 0 0\n0 1 0\n0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n{x} {y} {z} 1\n"
    );
    for cell in cells {
        match cell {
            Some((p, i)) => text.push_str(&format!("{} {} {} {i}\n", p[0], p[1], p[2])),
            None => text.push_str("0 0 0 0.5\n"),
        }
    }
    std::fs::write(to, text).unwrap();
}

#[test]
fn calibrate_recovers_where_grazing_dropouts_start() {
    // The FARO preset with grazing dropouts from 65° instead of 75°: the plant's floor and
    // walls seen obliquely from a tripod show them, and the calibrated file starts them within
    // 2° of 65°.
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    let text = set_key(&plant_and_faro(dir), "grazing_dropout_start_deg", "65.0");
    std::fs::write(dir.join("g65.toml"), text).unwrap();
    let mut a = vec![
        "scan",
        "--model",
        "plant.ifc",
        "-p",
        "0,0,1.6",
        "--scanner",
        "g65.toml",
    ];
    a.extend([
        "--hfov",
        "90",
        "--resolution",
        "1/10",
        "--format",
        "e57",
        "--out",
        "s",
    ]);
    ok(dir, &a);
    ok(dir, &["calibrate", "s/scan_000.e57", "--out", "g.toml"]);
    let text = std::fs::read_to_string(dir.join("g.toml")).unwrap();
    let start = key_value(&text, "grazing_dropout_start_deg").unwrap();
    assert!((start - 65.0).abs() < 2.0, "{start}: {text}");
    assert!(text.contains("grazing dropouts from"), "{text}");
}

#[test]
fn calibrate_recovers_weak_return_dropouts() {
    // A FARO with normalised intensity, its detection floor at 40 m (60 m) and weak returns
    // dropping out over 1.5 (2) decades above it: the plant's far and dark surfaces are
    // thinned; the calibrated file's decades are within 15 % of each.
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    let base = plant_and_faro(dir);
    for (range, decades) in [(40.0, 1.5), (60.0, 2.0)] {
        let text = set_key(&base, "max_range_m", &range.to_string());
        let text = set_key(&text, "intensity", "\"normalised\"");
        let text = set_key(&text, "weak_dropout_decades", &decades.to_string());
        std::fs::write(dir.join("weak.toml"), text).unwrap();
        let out = format!("s{decades}");
        let mut a = vec![
            "scan",
            "--model",
            "plant.ifc",
            "-p",
            "0,0,1.6",
            "--scanner",
            "weak.toml",
        ];
        a.extend([
            "--hfov",
            "60",
            "--resolution",
            "1/10",
            "--format",
            "e57",
            "--out",
            &out,
        ]);
        ok(dir, &a);
        ok(
            dir,
            &[
                "calibrate",
                &format!("{out}/scan_000.e57"),
                "--out",
                "w.toml",
            ],
        );
        let text = std::fs::read_to_string(dir.join("w.toml")).unwrap();
        let got = key_value(&text, "weak_dropout_decades")
            .unwrap_or_else(|| panic!("no weak_dropout_decades: {text}"));
        assert!((got / decades - 1.0).abs() < 0.15, "{decades}: {got}");
    }
}

#[test]
fn several_returns_per_pulse_make_a_pulsed_scanner() {
    // A waveform scanner's scan with up to three returns per pulse, as LAS (return numbers)
    // and as E57 (several points in one cell): the calibrated file ranges by pulses and
    // records as many returns as the scan shows; a phase scanner's scan stays phase.
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    ok(
        dir,
        &["generate", "plant", "--size", "small", "--out", "plant.ifc"],
    );
    let scan = |scanner: &str, format: &str, out: &str| {
        let mut a = vec![
            "scan",
            "--model",
            "plant.ifc",
            "-p",
            "0,0,1.6",
            "--hfov",
            "60",
        ];
        a.extend(["--scanner", scanner, "--format", format, "--out", out]);
        if scanner == "leica-p50" {
            a.extend(["--resolution", "25mm", "--max-returns", "3"]);
        } else {
            a.extend(["--resolution", "1/20"]);
        }
        ok(dir, &a);
    };
    scan("leica-p50", "las", "las");
    scan("leica-p50", "e57", "e57");
    scan("faro-focus-s150", "e57", "faro");
    let c = io::read_points(&dir.join("las/scan_000.las")).unwrap();
    let most = *c.return_number.iter().max().unwrap() as usize;
    assert!(most >= 2, "the scan has later returns");
    ok(
        dir,
        &[
            "calibrate",
            "las/scan_000.las",
            "--position",
            "0,0,1.6",
            "--out",
            "las.toml",
        ],
    );
    ok(dir, &["calibrate", "e57/scan_000.e57", "--out", "e57.toml"]);
    ok(
        dir,
        &["calibrate", "faro/scan_000.e57", "--out", "faro.toml"],
    );
    for f in ["las.toml", "e57.toml"] {
        let text = std::fs::read_to_string(dir.join(f)).unwrap();
        assert!(text.contains("ranging = \"pulse\""), "{f}: {text}");
        assert!(
            text.contains(&format!("max_returns = {most}")),
            "{f}: {text}"
        );
    }
    let text = std::fs::read_to_string(dir.join("faro.toml")).unwrap();
    assert!(text.contains("ranging = \"phase\"") && text.contains("max_returns = 1"));
}

/// The points of `from` in a LAS 1.4 of point format 6 with nothing but x, y, z and intensity.
fn plain_las(from: &Path, to: &Path) {
    use las::Writer;
    let c = io::read_points(from).unwrap();
    let mut b = las::Builder::from((1, 4));
    b.point_format = las::point::Format::new(6).unwrap();
    b.transforms = las::Vector {
        x: las::Transform {
            scale: 1e-4,
            offset: 0.0,
        },
        y: las::Transform {
            scale: 1e-4,
            offset: 0.0,
        },
        z: las::Transform {
            scale: 1e-4,
            offset: 0.0,
        },
    };
    let mut w = Writer::from_path(to, b.into_header().unwrap()).unwrap();
    for k in 0..c.len() {
        w.write_point(las::Point {
            x: c.xyz[3 * k],
            y: c.xyz[3 * k + 1],
            z: c.xyz[3 * k + 2],
            intensity: c.intensity[k],
            gps_time: Some(0.0),
            ..Default::default()
        })
        .unwrap();
    }
    w.close().unwrap();
}

#[test]
fn calibrate_names_what_is_missing_and_writes_nothing() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    ok(
        dir,
        &["generate", "plant", "--size", "small", "--out", "plant.ifc"],
    );
    ok(
        dir,
        &[
            "scan",
            "--model",
            "plant.ifc",
            "-p",
            "0,0,1.6",
            "--resolution",
            "1/32",
            "--hfov",
            "5",
            "--out",
            "s",
        ],
    );
    let fail = |args: &[&str], msg: &str| {
        let o = bim2scan(dir, args);
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && e.contains(msg), "{args:?}: {e}");
        assert!(!dir.join("out.toml").exists());
    };
    fail(
        &["calibrate", "s/scan_000.las", "--out", "out.toml"],
        "records no scan position",
    );
    std::fs::write(dir.join("notes.txt"), "not a scan").unwrap();
    fail(
        &["calibrate", "notes.txt", "--out", "out.toml"],
        "notes.txt",
    );
    fail(
        &["calibrate", "plant.ifc", "--out", "out.toml"],
        "plant.ifc",
    );
    fail(
        &[
            "calibrate",
            "s/scan_000.las",
            "--position",
            "0,0,1.6",
            "--base",
            "nope",
            "--out",
            "out.toml",
        ],
        "nope",
    );
}

/// A plant room as OBJ: an 11 m × 9 m × 4 m room with 40 boxes (0.2–0.8 m) at 1.2–4 m from
/// the origin, placed by a seeded `geom::Rng`.
fn room_obj() -> String {
    let mut rng = geom::Rng::new(12345);
    let mut u = |lo: f64, hi: f64| lo + (hi - lo) * rng.uniform();
    let mut boxes = vec![([-5.0, -4.0, -1.5], [6.0, 5.0, 2.5])];
    for _ in 0..40 {
        let (r, a) = (u(1.2, 4.0), u(0.0, std::f64::consts::TAU));
        let c = [r * a.cos(), r * a.sin(), u(-1.2, 1.5)];
        let h = [u(0.1, 0.4), u(0.1, 0.4), u(0.1, 0.5)];
        let lo = [c[0] - h[0], c[1] - h[1], c[2] - h[2]];
        boxes.push((lo, [c[0] + h[0], c[1] + h[1], c[2] + h[2]]));
    }
    let mut obj = String::new();
    for (k, (lo, hi)) in boxes.iter().enumerate() {
        obj.push_str(&format!("o box{k}\n"));
        for i in 0..8 {
            let p = |axis: usize| {
                if i >> axis & 1 == 1 {
                    hi[axis]
                } else {
                    lo[axis]
                }
            };
            obj.push_str(&format!("v {} {} {}\n", p(0), p(1), p(2)));
        }
        let b = 8 * k as u32 + 1;
        for q in geom::BOX_FACES {
            let (a, c, d, e) = (b + q[0], b + q[1], b + q[2], b + q[3]);
            obj.push_str(&format!("f {a} {c} {d}\nf {a} {d} {e}\n"));
        }
    }
    obj
}

#[test]
#[ignore = "needs ../shared/data (the real plant-room scan); run by .ci/run"]
fn calibrate_the_shared_real_scan_end_to_end() {
    let real = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/realscans/pumpAVisualReferenceImage.e57");
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    let log = ok(
        dir,
        &[
            "calibrate",
            real.to_str().unwrap(),
            "--out",
            "real.toml",
            "--report",
            "rep",
        ],
    );
    assert!(log.contains("points"), "{log}");
    let cal = json(dir, "rep/calibration.json");
    let s = &cal["scans"][0];
    // The file's grid: 345 lines 0.25° apart, 1074 cells along each, 0.0676° apart.
    let h = s["steps"]["horizontal_step_deg"]["value"].as_f64().unwrap();
    let v = s["steps"]["vertical_step_deg"]["value"].as_f64().unwrap();
    assert!(
        (h - 0.25).abs() < 0.005 && (v - 0.0676).abs() < 0.002,
        "{h} {v}"
    );
    assert!(
        s["dropouts"]["cropped_share"].as_f64().unwrap() > 0.2,
        "a cropped scan"
    );
    let noise = s["noise"]["sigma_m"]["value"].as_f64().unwrap();
    assert!(noise > 2e-4 && noise < 1e-2, "{noise}");
    let text = std::fs::read_to_string(dir.join("real.toml")).unwrap();
    assert!(text.contains("intensity = \"normalised\""), "{text}");
    assert!(text.contains("fitted to the mixed pixels"), "{text}");
    // A scan made with it of a room with surfaces at the pump room's ranges (boxes and walls
    // from 1 to 6 m): its range noise on flat patches and its mixed pixels within 25 % of the
    // real scan's, by the fingerprint. The share of edges with mixed pixels depends on the
    // scene's edges (their depth steps, here larger than the pump room's); the footprint
    // fitted to them does not.
    std::fs::write(dir.join("room.obj"), room_obj()).unwrap();
    ok(
        dir,
        &[
            "scan",
            "--model",
            "room.obj",
            "-p",
            "0,0,0.1",
            "--scanner",
            "real.toml",
            "--hfov",
            "120",
            "--format",
            "e57",
            "--out",
            "synthetic",
        ],
    );
    let ratio = fingerprint(dir, "synthetic/scan_000.e57", real.to_str().unwrap(), "ev");
    let noise = ratio("range noise σ on flat patches");
    assert!((0.75..1.25).contains(&noise), "noise ratio {noise}");
    let m = json(dir, "ev/metrics.json");
    let row = |q: &str| {
        let rows = m["reference"]["fingerprint"]["rows"].as_array().unwrap();
        let r = rows.iter().find(|r| r["quantity"] == q).unwrap();
        (
            r["synthetic"].as_f64().unwrap(),
            r["real"].as_f64().unwrap(),
        )
    };
    // The intensity's incidence dependence is the real one's (the real scan's is flat).
    let (syn, real) = row("intensity incidence exponent");
    assert!(
        (syn - real).abs() < 0.25,
        "incidence exponent {syn} against {real}"
    );
    let mixed = ratio("beam footprint fitted to the mixed pixels (1/e diameter at 5 m)");
    assert!(
        (0.75..1.25).contains(&mixed),
        "mixed-pixel footprint ratio {mixed}"
    );
    assert!((ratio("vertical step") - 1.0).abs() < 0.01);
}

#[test]
fn the_fingerprint_of_a_scan_against_itself_is_one_everywhere() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    ok(
        dir,
        &["generate", "plant", "--size", "small", "--out", "plant.ifc"],
    );
    let scan = [
        "scan",
        "--model",
        "plant.ifc",
        "-p",
        "0,0,1.6",
        "--hfov",
        "90",
        "--format",
        "e57",
    ];
    ok(
        dir,
        &[&scan[..], &["--resolution", "1/32", "--out", "s"]].concat(),
    );
    ok(
        dir,
        &[
            "eval",
            "s/scan_000.e57",
            "--reference",
            "s/scan_000.e57",
            "--out",
            "ev",
        ],
    );
    let m = json(dir, "ev/metrics.json");
    let rows = m["reference"]["fingerprint"]["rows"].as_array().unwrap();
    assert!(rows.len() >= 10, "{rows:?}");
    for r in rows {
        assert_eq!(r["ratio"].as_f64(), Some(1.0), "{r}");
    }
    let report = std::fs::read_to_string(dir.join("ev/report.md")).unwrap();
    assert!(report.contains("Realism fingerprint"), "{report}");
    // Its curves: both scans' the same, each plotted on one axis and shown in the report.
    let curves = m["reference"]["fingerprint"]["curves"].as_array().unwrap();
    assert!(curves.len() >= 4, "{curves:?}");
    for c in curves {
        assert_eq!(c["synthetic"], c["real"], "{c}");
        assert!(!c["real"].as_array().unwrap().is_empty());
    }
    for name in [
        "fingerprint_range_noise_against_range.png",
        "fingerprint_intensity_against_incidence.png",
        "fingerprint_dropouts_against_incidence.png",
    ] {
        assert!(dir.join("ev").join(name).is_file(), "{name}");
        assert!(report.contains(name), "{name} not in the report");
    }
    // Against another scanner's settings (a finer grid, no noise) the ratios move.
    ok(
        dir,
        &[
            &scan[..],
            &["--ideal", "--resolution", "1/20", "--out", "i"],
        ]
        .concat(),
    );
    let ratio = fingerprint(dir, "i/scan_000.e57", "s/scan_000.e57", "ev2");
    assert!((ratio("horizontal step") - 1280.0 / 2048.0).abs() < 0.01);
    assert!(ratio("range noise σ on flat patches") < 0.2);
}

#[test]
fn calibrate_tells_normalised_intensity_from_raw_power() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    let raw = plant_and_faro(dir);
    let normalised = raw.replacen("\nname =", "\nintensity = \"normalised\"\nname =", 1);
    std::fs::write(dir.join("normalised.toml"), normalised).unwrap();
    let scan = [
        "scan",
        "--model",
        "plant.ifc",
        "-p",
        "0,0,1.6",
        "--resolution",
        "1/20",
        "--hfov",
        "90",
        "--format",
        "e57",
    ];
    ok(dir, &[&scan[..], &["--out", "raw"]].concat());
    ok(
        dir,
        &[
            &scan[..],
            &["--scanner", "normalised.toml", "--out", "norm"],
        ]
        .concat(),
    );
    let intensity = |what: &str| {
        ok(
            dir,
            &[
                "calibrate",
                &format!("{what}/scan_000.e57"),
                "--out",
                &format!("{what}.toml"),
                "--report",
                what,
            ],
        );
        let cal = json(dir, &format!("{what}/calibration.json"));
        let i = cal["scans"][0]["intensity"].clone();
        (
            i["normalised"].as_bool().unwrap(),
            std::fs::read_to_string(dir.join(format!("{what}.toml"))).unwrap(),
        )
    };
    let (n, text) = intensity("raw");
    assert!(!n && !text.contains("intensity = \"normalised\""));
    let (n, text) = intensity("norm");
    assert!(n && text.contains("intensity = \"normalised\""), "{text}");
}
