//! End-to-end tests of the `bim2scan` binary.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_bim2scan"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("run bim2scan")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// A closed box room [-4,5]x[-3,4]x[-1.5,2.5] as OBJ, walls as groups with materials.
fn box_room(dir: &Path) -> PathBuf {
    let p = dir.join("room.obj");
    let (a, b) = ([-4.0, -3.0, -1.5], [5.0, 4.0, 2.5]);
    let mut s = String::from("# box room\n");
    for i in 0..8 {
        let x = if i & 1 == 0 { a[0] } else { b[0] };
        let y = if i & 2 == 0 { a[1] } else { b[1] };
        let z = if i & 4 == 0 { a[2] } else { b[2] };
        s += &format!("v {x} {y} {z}\n");
    }
    s += "g floor\nusemtl concrete\nf 1 3 4 2\ng ceiling\nf 5 6 8 7\ng walls\nusemtl plaster\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
    std::fs::write(&p, s).unwrap();
    p
}

fn read_las(p: &Path) -> (las::Header, las::PointData) {
    let mut r = las::Reader::from_path(p).unwrap();
    let h = r.header().clone();
    let pd = r.read_all().unwrap();
    (h, pd)
}

#[test]
fn ideal_box_room_scan_via_cli() {
    let t = tempfile::tempdir().unwrap();
    let m = box_room(t.path());
    let out = t.path().join("out");
    let o = run(&[
        "scan",
        "--model",
        m.to_str().unwrap(),
        "--scanner",
        "faro-focus-s150",
        "--resolution",
        "1/32",
        "--position",
        "0.3,0.2,0.1",
        "--ideal",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (h, pd) = read_las(&out.join("scan_000.las"));
    // 1/32: 1280 columns x 533 rows.
    assert_eq!(h.number_of_points(), 1280 * 533);
    let xs: Vec<f64> = pd.x().collect();
    let ys: Vec<f64> = pd.y().collect();
    let zs: Vec<f64> = pd.z().collect();
    for i in 0..xs.len() {
        let d = [
            xs[i] + 4.0,
            5.0 - xs[i],
            ys[i] + 3.0,
            4.0 - ys[i],
            zs[i] + 1.5,
            2.5 - zs[i],
        ];
        let m = d.iter().fold(f64::INFINITY, |a, &b| a.min(b.abs()));
        assert!(
            m < 1e-5,
            "point {i} ({}, {}, {}) is {m} m off the box",
            xs[i],
            ys[i],
            zs[i]
        );
    }
    let labels: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("labels.json")).unwrap()).unwrap();
    assert!(!labels["labels"].as_array().unwrap().is_empty());
    let classes_json = labels["classes"].as_array().unwrap();
    for c in classes_json {
        for k in ["level", "id", "name", "parent", "color"] {
            assert!(c.get(k).is_some(), "class key {k}");
        }
    }
    let inst = labels["instances"].as_array().unwrap();
    assert_eq!(inst.len(), 3);
    for i in inst {
        for k in [
            "id",
            "label",
            "name",
            "source",
            "source_id",
            "guid",
            "ifc_class",
            "type",
            "systems",
            "class_l1",
            "class_l2",
            "class_l3",
        ] {
            assert!(i.get(k).is_some(), "instance key {k}");
        }
        assert_eq!(
            i["label"], i["class_l2"],
            "LAS classification holds level 2 by default"
        );
    }
    // Every point's instance exists and its classes match its element's. The fields are
    // found through the Extra Bytes VLR (types: 1 u8, 3 u16, 5 u32).
    let vlr = h
        .vlrs()
        .iter()
        .find(|v| v.user_id == "LASF_Spec" && v.record_id == 4)
        .expect("extra bytes VLR");
    let mut fields = std::collections::HashMap::new();
    let mut off = 0usize;
    for rec in vlr.data.chunks(192) {
        let name = String::from_utf8_lossy(&rec[4..36])
            .trim_end_matches('\0')
            .to_string();
        let size = match rec[2] {
            1 => 1,
            3 => 2,
            5 => 4,
            t => panic!("unexpected type {t}"),
        };
        fields.insert(name, (off, size));
        off += size;
    }
    let field = |p: &las::Point, name: &str| -> u64 {
        let (o, n) = fields[name];
        p.extra_bytes[o..o + n]
            .iter()
            .rev()
            .fold(0u64, |v, &b| v << 8 | b as u64)
    };
    assert_eq!(fields["class_l1"].1, 1, "L1 ids below 256: u8");
    let classes: Vec<u8> = pd.classification().collect();
    let pts: Vec<las::Point> = pd.points().map(|p| p.unwrap()).collect();
    for (p, c) in pts.iter().zip(classes) {
        let id = field(p, "instance") as u32;
        let e = inst
            .iter()
            .find(|i| i["id"].as_u64() == Some(id as u64))
            .expect("instance in labels.json");
        assert_eq!(e["label"].as_u64().unwrap(), c as u64);
        for key in ["class_l1", "class_l2", "class_l3"] {
            assert_eq!(e[key].as_u64().unwrap(), field(p, key));
        }
    }
    let man: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(man["scans"][0]["points"].as_u64().unwrap(), 1280 * 533);
    assert_eq!(man["inputs"][0]["sha256"].as_str().unwrap().len(), 64);
    assert_eq!(man["scanner"]["derived"]["columns"].as_u64().unwrap(), 1280);
}

/// `scan` of model `m` at resolution 1/32 from `positions` into `out`, plus `flags`.
fn scan_1_32(m: &Path, out: &Path, positions: &[&str], flags: &[&str]) -> Output {
    let mut args = vec!["scan", "-m", m.to_str().unwrap(), "--resolution", "1/32"];
    for p in positions {
        args.extend_from_slice(&["-p", p]);
    }
    args.extend_from_slice(flags);
    args.extend_from_slice(&["-o", out.to_str().unwrap()]);
    run(&args)
}

/// `scan` of model `m` at 1/32 from two stations (the second turned by 30°) with `seed`
/// into `out`, plus `flags`.
fn two_station_scan(m: &Path, seed: &str, out: &Path, flags: &[&str]) -> Output {
    let mut f = vec!["--seed", seed];
    f.extend_from_slice(flags);
    scan_1_32(m, out, &["0,0,0", "1,1,0.5,30"], &f)
}

#[test]
fn identical_bytes_across_threads_different_with_seed() {
    let t = tempfile::tempdir().unwrap();
    let m = box_room(t.path());
    let mut outs = vec![];
    for (threads, seed) in [("1", "7"), ("2", "7"), ("2", "8")] {
        let out = t.path().join(format!("o{threads}_{seed}"));
        let o = two_station_scan(&m, seed, &out, &["--threads", threads, "--merged"]);
        assert!(o.status.success(), "{}", stderr(&o));
        outs.push(out);
    }
    for f in [
        "scan_000.las",
        "scan_001.las",
        "merged.las",
        "labels.json",
        "manifest.json",
    ] {
        assert_eq!(
            std::fs::read(outs[0].join(f)).unwrap(),
            std::fs::read(outs[1].join(f)).unwrap(),
            "{f} differs between thread counts"
        );
    }
    assert_ne!(
        std::fs::read(outs[0].join("scan_000.las")).unwrap(),
        std::fs::read(outs[2].join("scan_000.las")).unwrap()
    );
    // Rasterised footprints sampled exactly and BVH-traced ones give the same bytes.
    let mut exact = vec![];
    for extra in [&[][..], &["--trace-rays"][..]] {
        let out = t.path().join(format!("exact{}", extra.len()));
        let mut flags = vec!["--trace-all-subrays"];
        flags.extend_from_slice(extra);
        let o = two_station_scan(&m, "7", &out, &flags);
        assert!(o.status.success(), "{}", stderr(&o));
        exact.push(out);
    }
    for f in ["scan_000.las", "scan_001.las"] {
        let same =
            std::fs::read(exact[0].join(f)).unwrap() == std::fs::read(exact[1].join(f)).unwrap();
        assert!(same, "{f}: rasterised and traced scans differ");
    }
    let (h, pd) = read_las(&outs[0].join("merged.las"));
    let (h0, _) = read_las(&outs[0].join("scan_000.las"));
    let (h1, _) = read_las(&outs[0].join("scan_001.las"));
    assert_eq!(
        h.number_of_points(),
        h0.number_of_points() + h1.number_of_points()
    );
    let src: Vec<u16> = pd.point_source_id().collect();
    assert_eq!(
        src.iter().filter(|&&s| s == 1).count() as u64,
        h1.number_of_points()
    );
    // Voxel subsampling: at most one point per 13 cm voxel (faces of the room are not on voxel planes), and fewer points.
    let out = t.path().join("vox");
    let o = scan_1_32(
        &m,
        &out,
        &["0,0,0", "1,1,0.5"],
        &["--subsample-voxel", "0.13"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (hv, pdv) = read_las(&out.join("merged.las"));
    assert!(hv.number_of_points() < h.number_of_points() && hv.number_of_points() > 1000);
    let mut keys = std::collections::HashSet::new();
    let mut dup = 0;
    for ((x, y), z) in pdv.x().zip(pdv.y()).zip(pdv.z()) {
        if !keys.insert((
            (x / 0.13).floor() as i64,
            (y / 0.13).floor() as i64,
            (z / 0.13).floor() as i64,
        )) {
            dup += 1;
        }
    }
    // Voxels are keyed before the 10 µm LAS quantisation: a point within 5 µm of a voxel face may
    // read back in the neighbour voxel.
    assert!(
        dup * 500 <= hv.number_of_points() as usize,
        "{dup} voxels hold two points"
    );
}

#[test]
fn ply_and_xyz_outputs() {
    let t = tempfile::tempdir().unwrap();
    let m = box_room(t.path());
    for fmt in ["ply", "xyz"] {
        let out = t.path().join(fmt);
        let o = scan_1_32(&m, &out, &["0,0,0"], &["--ideal", "--format", fmt]);
        assert!(o.status.success(), "{}", stderr(&o));
        let bytes = std::fs::read(out.join(format!("scan_000.{fmt}"))).unwrap();
        if fmt == "xyz" {
            // No header line; the columns are named by the sidecar.
            let text = String::from_utf8(bytes).unwrap();
            assert_eq!(text.lines().count(), 1280 * 533);
            assert_eq!(text.lines().next().unwrap().split(' ').count(), 9);
            let side = std::fs::read_to_string(out.join("scan_000.xyz.columns.json")).unwrap();
            let names: Vec<String> = serde_json::from_str::<serde_json::Value>(&side).unwrap()
                ["columns"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| c["name"].as_str().unwrap().to_string())
                .collect();
            assert_eq!(
                names.join(" "),
                "x y z intensity label instance class_l1 class_l2 class_l3"
            );
        } else {
            let text = String::from_utf8_lossy(&bytes);
            assert!(text.contains(&format!("element vertex {:020}", 1280 * 533)));
        }
    }
}

#[test]
fn survey_file_with_overrides() {
    let t = tempfile::tempdir().unwrap();
    box_room(t.path());
    let survey = t.path().join("survey.toml");
    std::fs::write(
        &survey,
        "seed = 3\nformat = \"xyz\"\nout = \"from_survey\"\n[scanner]\npreset = \"faro-focus-s150\"\nresolution = \"1/32\"\n[[model]]\npath = \"room.obj\"\n[[position]]\nxyz = [0.0, 0.0, 0.0]\n[[position]]\nname = \"second\"\nxyz = [1.0, 0.5, 0.0]\nheading_deg = 45.0\n",
    )
    .unwrap();
    let o = run(&["scan", survey.to_str().unwrap(), "--format", "las"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = t.path().join("from_survey");
    assert!(out.join("scan_000.las").exists() && out.join("scan_001.las").exists());
    let man: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(man["seed"].as_u64(), Some(3));
    assert_eq!(man["positions"][1]["name"].as_str(), Some("second"));
    // HELIOS-style rates instead of the resolution.
    let out2 = t.path().join("rates");
    let o = run(&[
        "scan",
        survey.to_str().unwrap(),
        "--pulse-freq",
        "122000",
        "--scan-freq",
        "50",
        "--head-rotation",
        "20",
        "-o",
        out2.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let man: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out2.join("manifest.json")).unwrap()).unwrap();
    let samples = (300.0f64 / (360.0 * 50.0 / 122000.0)).floor() as u64;
    let lines = (180.0f64 / (20.0 / 50.0)).round() as u64;
    assert_eq!(
        man["scanner"]["derived"]["pulses"].as_u64(),
        Some(samples * lines)
    );
}

#[test]
fn bad_inputs_fail_cleanly() {
    let t = tempfile::tempdir().unwrap();
    let m = box_room(t.path());
    let bad = t.path().join("bad.obj");
    std::fs::write(&bad, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n").unwrap();
    let empty = t.path().join("empty.obj");
    std::fs::write(&empty, "# nothing\nv 0 0 0\n").unwrap();
    let ms = m.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["-m", "/does/not/exist.obj", "-p", "0,0,0"],
            "/does/not/exist.obj",
        ),
        (
            vec!["-m", bad.to_str().unwrap(), "-p", "0,0,0"],
            "bad.obj:4",
        ),
        (
            vec!["-m", ms, "--scanner", "nope-9000", "-p", "0,0,0"],
            "nope-9000",
        ),
        (vec!["-m", ms, "--resolution", "1/3", "-p", "0,0,0"], "1/3"),
        (
            vec!["-m", empty.to_str().unwrap(), "-p", "0,0,0"],
            "no triangles",
        ),
        (vec!["-m", ms, "-p", "0,0"], "position"),
        (vec!["-m", ms], "position"),
    ];
    for (args, needle) in cases {
        let out = t.path().join("never");
        let mut a = vec!["scan"];
        a.extend(args.iter());
        a.extend(["-o", out.to_str().unwrap()]);
        let o = run(&a);
        assert!(!o.status.success(), "{a:?} should fail");
        let e = stderr(&o);
        assert!(
            e.contains(needle),
            "{a:?}: message {e:?} should mention {needle}"
        );
        assert!(!out.exists(), "{a:?} left output behind");
    }
    // Outside the model: a warning, not an error.
    let out = t.path().join("outside");
    let o = scan_1_32(Path::new(ms), &out, &["50,0,0"], &[]);
    assert!(o.status.success());
    assert!(stderr(&o).contains("outside the model"), "{}", stderr(&o));
}

#[test]
fn scanners_show_faro_grid() {
    let o = run(&[
        "scanners",
        "--show",
        "faro-focus-s150",
        "--resolution",
        "1/5",
    ]);
    assert!(o.status.success());
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("8192 columns x 3413 rows"), "{s}");
    assert!(s.contains("27959296 pulses"), "{s}");
    assert!(s.contains("7.67 mm"), "{s}");
    let o = run(&["scanners"]);
    let s = String::from_utf8_lossy(&o.stdout);
    for p in [
        "faro-focus-s150",
        "leica-rtc360",
        "leica-p50",
        "zf-imager-5016",
    ] {
        assert!(s.contains(p));
    }
    // A user scanner file from a preset's TOML round-trips.
    let o = run(&["scanners", "--show", "leica-rtc360", "--toml"]);
    let t = tempfile::tempdir().unwrap();
    let f = t.path().join("my.toml");
    std::fs::write(&f, &o.stdout).unwrap();
    let o = run(&[
        "scanners",
        "--show",
        f.to_str().unwrap(),
        "--resolution",
        "12mm",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn interrupt_leaves_no_half_file() {
    let t = tempfile::tempdir().unwrap();
    let m = box_room(t.path());
    let out = t.path().join("int");
    let mut child = bin()
        .args([
            "scan",
            "-m",
            m.to_str().unwrap(),
            "--resolution",
            "1/1",
            "-p",
            "0,0,0",
            "-o",
            out.to_str().unwrap(),
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the output directory exists (scanning has started), then interrupt.
    for _ in 0..200 {
        if out.exists() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    let _ = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    let st = child.wait().unwrap();
    assert!(!st.success());
    let mut left: Vec<String> = std::fs::read_dir(&out)
        .map(|d| {
            d.flatten()
                .map(|e| e.file_name().to_string_lossy().to_string())
                .collect()
        })
        .unwrap_or_default();
    left.sort();
    // No half scan, no temporary file: the labels and a manifest marked incomplete, listing
    // the scans finished before Ctrl-C (none here), and the plan for --resume with no part of
    // a scan.
    assert_eq!(
        left,
        ["labels.json", "manifest.json", "parts"],
        "left behind: {left:?}"
    );
    let parts: Vec<String> = std::fs::read_dir(out.join("parts"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    assert_eq!(parts, ["plan.json"]);
    let man: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(man["complete"], false);
    assert_eq!(man["scans"], serde_json::json!([]));
}

#[test]
fn pye57_reads_our_e57() {
    if !python_has("pye57") {
        return;
    }
    let t = tempfile::tempdir().unwrap();
    let m = box_room(t.path());
    let out = t.path().join("e");
    let o = scan_1_32(
        &m,
        &out,
        &["0.5,0.25,0.1,30"],
        &["--ideal", "--format", "e57"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let script = r#"
import sys, json, pye57, numpy as np
from pye57 import libe57
e = pye57.E57(sys.argv[1])
def labels():
    # The README's snippet.
    h = e.get_header(0)
    n = h.point_count
    labels = {k: np.zeros(n, np.float64) for k in ["class_l1", "class_l2", "class_l3", "instance"]}
    bufs = libe57.VectorSourceDestBuffer()
    for k, a in labels.items():
        bufs.append(libe57.SourceDestBuffer(e.image_file, "bim2scan:" + k, a, n, True, True))
    h.points.reader(bufs).read()
    return {k: sorted(set(int(x) for x in np.unique(a))) for k, a in labels.items()}
h = e.get_header(0)
d = e.read_scan(0, ignore_missing_fields=True, intensity=True, row_column=True)
w = e.read_scan(0, ignore_missing_fields=True, transform=True)
x, y, z = w["cartesianX"], w["cartesianY"], w["cartesianZ"]
m = np.minimum.reduce([np.abs(x + 4), np.abs(5 - x), np.abs(y + 3), np.abs(4 - y), np.abs(z + 1.5), np.abs(2.5 - z)])
print(json.dumps({"scans": e.scan_count, "n": int(h.point_count), "t": list(map(float, h.translation)), "maxoff": float(m.max()),
  "rows": int(d["rowIndex"].max()), "cols": int(d["columnIndex"].max()),
  "guid": h.guid, "file_guid": e.root["guid"].value(), "name": h["name"].value(),
  "vendor": h["sensorVendor"].value(), "model": h["sensorModel"].value(),
  "crs": e.root["coordinateMetadata"].value(), "labels": labels()}))
"#;
    let o = Command::new("python3")
        .args(["-c", script, out.join("scan_000.e57").to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["scans"], 1);
    assert_eq!(v["n"], 1280 * 533);
    assert_eq!(v["t"], serde_json::json!([0.5, 0.25, 0.1]));
    // With the pose applied, every point lies on the room's walls.
    assert!(v["maxoff"].as_f64().unwrap() < 1e-5, "{}", v["maxoff"]);
    assert_eq!(v["rows"], 1065);
    assert_eq!(v["cols"], 639);
    // Identifiers derived from the survey (RFC 9562 version 8), names from the positions and
    // the scanner file, the CRS as WKT.
    let guid = v["guid"].as_str().unwrap();
    assert_eq!((guid.len(), &guid[14..15]), (36, "8"), "{guid}");
    assert_ne!(v["file_guid"], v["guid"]);
    assert_eq!(v["name"], "scan_000", "the position's name");
    assert_eq!(
        (v["vendor"].as_str(), v["model"].as_str()),
        (Some("FARO"), Some("Focus S 150"))
    );
    assert!(v["crs"].as_str().unwrap().starts_with("LOCAL_CS["));
    // The box room's three elements (floor, ceiling, walls) arrive as instances 1-3.
    assert_eq!(v["labels"]["instance"], serde_json::json!([1, 2, 3]));
    assert!(v["labels"]["class_l1"]
        .as_array()
        .unwrap()
        .iter()
        .all(|c| c.as_u64() > Some(0)));
    // Our eval reads the E57 back (pose applied) with its labels.
    let rep = t.path().join("rep");
    let o = run(&[
        "eval",
        out.join("scan_000.e57").to_str().unwrap(),
        "--model",
        m.to_str().unwrap(),
        "-o",
        rep.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mj: serde_json::Value =
        serde_json::from_slice(&std::fs::read(rep.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(mj["clouds"][0]["points"], 1280 * 533);
    assert!(
        mj["clouds"][0]["distance_to_model"]["max"]
            .as_f64()
            .unwrap()
            < 1e-5
    );
    assert!(mj["coverage"]["per_class"]
        .as_array()
        .is_some_and(|a| !a.is_empty()));
}

/// True when python3 imports `modules` (e.g. `"laspy, lazrs"`); in CI, where .ci/run installs
/// them, their absence is a failure.
fn python_has(modules: &str) -> bool {
    let have = Command::new("python3")
        .args(["-c", &format!("import {modules}")])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !have {
        assert!(
            std::env::var("CI").is_err(),
            "{modules} must be installed in CI (see .ci/run)"
        );
        eprintln!("skipping: python3 cannot import {modules}");
    }
    have
}

#[test]
fn laspy_reads_our_las() {
    if !python_has("laspy") {
        return;
    }
    let t = tempfile::tempdir().unwrap();
    let m = box_room(t.path());
    let out = t.path().join("o");
    let o = scan_1_32(&m, &out, &["0.5,0.5,0.5"], &[]);
    assert!(o.status.success());
    let las = out.join("scan_000.las");
    let script = r#"
import sys, json, laspy, numpy as np
f = laspy.read(sys.argv[1])
names = list(f.point_format.extra_dimension_names)
print(json.dumps({"version": str(f.header.version), "format": f.header.point_format.id, "n": int(f.header.point_count),
  "names": names, "instance_dtype": str(f["instance"].dtype),
  "range_stored": [str(f.point_format.dimension_by_name(d).dtype) for d in ["range", "incidence_angle", "line"]],
  "range_scale": [float(f.point_format.dimension_by_name(d).scales[0]) for d in ["range", "incidence_angle"]],
  "inc_max": float(np.max(np.asarray(f["incidence_angle"]))),
  "inst_set": sorted(set(int(i) for i in np.unique(f["instance"]))),
  "range_err": float(np.max(np.abs(np.sqrt((f.x-0.5)**2+(f.y-0.5)**2+(f.z-0.5)**2) - f["range"]))),
  "src": sorted(set(int(s) for s in np.unique(f.point_source_id))),
  "cls": sorted(set(int(s) for s in np.unique(f.classification))),
  "gps_monotonic": bool(np.all(np.diff(f.gps_time) > 0)),
  "wkt_bit": bool(f.header.global_encoding.wkt),
  "vlrs": sorted([int(v.record_id) for v in f.header.vlrs]),
  "date": str(f.header.creation_date)}))
"#;
    let o = Command::new("python3")
        .args(["-c", script, las.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["version"], "1.4");
    assert_eq!(v["format"], 6);
    assert_eq!(
        v["wkt_bit"], true,
        "PDAL < 2.7.2 refuses format 6 without it"
    );
    assert_eq!(
        v["vlrs"],
        serde_json::json!([4, 2112]),
        "Extra Bytes and the WKT CRS"
    );
    assert_eq!(v["date"], "2000-01-01");
    assert_eq!(
        v["names"],
        serde_json::json!([
            "instance",
            "class_l1",
            "class_l2",
            "class_l3",
            "range",
            "incidence_angle",
            "line",
            "sample"
        ])
    );
    assert_eq!(v["instance_dtype"], "uint32");
    // Physical values are scaled integers; laspy applies the VLR's scales.
    assert_eq!(
        v["range_stored"],
        serde_json::json!(["uint32", "uint16", "uint16"])
    );
    assert_eq!(v["range_scale"], serde_json::json!([1e-4, 0.01]));
    let inc_max = v["inc_max"].as_f64().unwrap();
    assert!(inc_max > 10.0 && inc_max <= 90.0, "{inc_max}");
    assert_eq!(v["inst_set"], serde_json::json!([1, 2, 3]));
    let labels: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("labels.json")).unwrap()).unwrap();
    let mut want: Vec<u64> = labels["instances"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["class_l2"].as_u64().unwrap())
        .collect();
    want.sort();
    want.dedup();
    assert_eq!(v["cls"], serde_json::json!(want));
    assert_eq!(v["src"], serde_json::json!([0]));
    assert_eq!(v["gps_monotonic"], true);
    // Range is the measured range; the point lies along the (noisy) direction at that range.
    assert!(
        v["range_err"].as_f64().unwrap() < 1e-4,
        "{}",
        v["range_err"]
    );
    // LAZ: laspy (lazrs backend) reads the same points.
    let out2 = t.path().join("z");
    let o = scan_1_32(&m, &out2, &["0.5,0.5,0.5"], &["--format", "laz"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let cmp = r#"
import sys, laspy, numpy as np
a = laspy.read(sys.argv[1]); b = laspy.read(sys.argv[2])
assert len(a.points) == len(b.points) and len(a.points) > 0
for d in ["X", "Y", "Z", "intensity", "classification", "gps_time", "instance", "class_l1", "class_l2", "class_l3", "range"]:
    assert np.array_equal(np.asarray(a[d]), np.asarray(b[d])), d
print("same")
"#;
    let o = Command::new("python3")
        .args([
            "-c",
            cmp,
            las.to_str().unwrap(),
            out2.join("scan_000.laz").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn min_distance_subsampling_checked_by_scipy() {
    if !python_has("scipy, numpy") {
        return;
    }
    let t = tempfile::tempdir().unwrap();
    let m = box_room(t.path());
    let out = t.path().join("o");
    let o = run(&[
        "scan",
        "--model",
        m.to_str().unwrap(),
        "--position",
        "0,0,0",
        "--position",
        "2,1,0.5",
        "--resolution",
        "1/32",
        "--format",
        "xyz",
        "--subsample-min-distance",
        "0.1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let script = r#"
import numpy as np, sys
from scipy.spatial import cKDTree
load = lambda f: np.loadtxt(f, usecols=(0, 1, 2))
m = load(sys.argv[1]); a = np.vstack([load(sys.argv[2]), load(sys.argv[3])])
t = cKDTree(m)
pairs = t.query_pairs(0.1 - 1e-4)
d, _ = t.query(a)
print(len(m), len(a), len(pairs), d.max())
"#;
    let o = Command::new("python3")
        .args(["-c", script])
        .arg(out.join("merged.xyz"))
        .arg(out.join("scan_000.xyz"))
        .arg(out.join("scan_001.xyz"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let s = String::from_utf8_lossy(&o.stdout);
    let v: Vec<f64> = s.split_whitespace().map(|x| x.parse().unwrap()).collect();
    assert!(
        v[0] > 100.0 && v[0] < 0.5 * v[1],
        "kept {} of {}",
        v[0],
        v[1]
    );
    assert_eq!(v[2], 0.0, "pairs closer than the minimum distance");
    // Every dropped point has a kept point within the distance (xyz rounding aside).
    assert!(v[3] < 0.1 + 1e-4, "largest gap {}", v[3]);
}

#[test]
fn bench_formats_round_trips() {
    let o = run(&["bench", "--formats", "70000", "--format", "laz"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(
        s.lines()
            .any(|l| l.starts_with("laz") && l.contains("70000")),
        "{s}"
    );
    let o = run(&["bench", "--formats", "1000", "--format", "nope"]);
    assert!(!o.status.success());
}

#[test]
fn eval_reads_clouds_written_by_laspy() {
    // Files from another writer: LAS 1.2 point format 3 (classification in the low 5 bits of
    // byte 15) and LAS 1.4 point format 6 with our extra-bytes names, as LAS and as LAZ
    // (lazrs). `eval` must read the same coordinates, classes and instances laspy wrote.
    if !python_has("laspy, lazrs") {
        return;
    }
    let t = tempfile::tempdir().unwrap();
    let script = r#"
import sys, laspy, numpy as np
d = sys.argv[1]
rng = np.random.default_rng(4)
n = 300_001
x = 500000 + rng.uniform(0, 80, n); y = 4000000 + rng.uniform(0, 60, n); z = rng.uniform(-2, 30, n)
h = laspy.LasHeader(point_format=3, version="1.2"); h.offsets = [500000, 4000000, 0]; h.scales = [0.001] * 3
a = laspy.LasData(h); a.x = x; a.y = y; a.z = z; a.classification = (np.arange(n) % 31).astype(np.uint8)
a.write(d + "/pf3.las")
h = laspy.LasHeader(point_format=6, version="1.4"); h.offsets = [500000, 4000000, 0]; h.scales = [0.0001] * 3
h.add_extra_dims([laspy.ExtraBytesParams(name="instance", type=np.uint32),
                  laspy.ExtraBytesParams(name="class_l1", type=np.uint8),
                  laspy.ExtraBytesParams(name="class_l2", type=np.uint16),
                  laspy.ExtraBytesParams(name="class_l3", type=np.uint16)])
b = laspy.LasData(h); b.x = x; b.y = y; b.z = z
b.classification = (np.arange(n) % 200).astype(np.uint8)
b.instance = (np.arange(n) * 7919 % 100003).astype(np.uint32)
b.class_l1 = (np.arange(n) % 6 + 1).astype(np.uint8)
b.class_l2 = (np.arange(n) % 300).astype(np.uint16)
b.class_l3 = (np.arange(n) % 4000).astype(np.uint16)
b.write(d + "/pf6.las")
b.write(d + "/pf6.laz", laz_backend=laspy.LazBackend.Lazrs)
"#;
    let o = Command::new("python3")
        .args(["-c", script, t.path().to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let n = 300_001usize;
    for name in ["pf3.las", "pf6.las", "pf6.laz"] {
        let c = eval::cloud::read_cloud(&t.path().join(name)).unwrap();
        assert_eq!(c.len(), n, "{name}");
        let pf6 = name.starts_with("pf6");
        assert_eq!(c.has_taxonomy, pf6, "{name}");
        // The same pseudo-random coordinates laspy wrote (checked by range and spread).
        let (mut lo, mut hi) = ([f64::MAX; 3], [f64::MIN; 3]);
        for i in 0..n {
            let p = c.world(i);
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        assert!(
            lo[0] >= 500000.0 && hi[0] <= 500080.0 && hi[0] - lo[0] > 79.9,
            "{name} x"
        );
        assert!(lo[1] >= 4000000.0 && hi[1] <= 4000060.0, "{name} y");
        assert!(
            lo[2] >= -2.0 && hi[2] <= 30.0 && hi[2] - lo[2] > 31.9,
            "{name} z"
        );
        for i in [0, 1, 17, 4242, n - 1] {
            if pf6 {
                assert_eq!(
                    c.classes[i],
                    [(i % 6 + 1) as u16, (i % 300) as u16, (i % 4000) as u16],
                    "{name} {i}"
                );
                assert_eq!(c.instance[i], (i * 7919 % 100003) as u32, "{name} {i}");
            } else {
                assert_eq!(c.classes[i][1], (i % 31) as u16, "{name} {i}");
            }
        }
    }
    // LAS and LAZ of the same points read the same.
    let a = eval::cloud::read_cloud(&t.path().join("pf6.las")).unwrap();
    let b = eval::cloud::read_cloud(&t.path().join("pf6.laz")).unwrap();
    assert_eq!(a.xyz, b.xyz);
    assert_eq!(a.classes, b.classes);
    assert_eq!(a.instance, b.instance);
}

#[test]
fn messages_users_hit() {
    let t = tempfile::tempdir().unwrap();
    let m = box_room(t.path());
    // A model where a survey is expected.
    let o = run(&["scan", m.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("is a model, not a survey: give it as a model with scan positions"),
        "{}",
        stderr(&o)
    );
    // Presets ignore case; a near miss gets a suggestion; a bad resolution fails before the
    // model is loaded.
    let out = t.path().join("o");
    let o = scan_1_32(&m, &out, &["0,0,0"], &["--scanner", "faro-focus-s15"]);
    assert!(
        stderr(&o).contains("did you mean 'faro-focus-s150'"),
        "{}",
        stderr(&o)
    );
    let o = run(&[
        "scan",
        "-m",
        m.to_str().unwrap(),
        "-p",
        "0,0,0",
        "--resolution",
        "1/3",
    ]);
    assert!(!o.status.success());
    assert!(!stderr(&o).contains("loaded"), "{}", stderr(&o));
    assert!(stderr(&o).contains("choose one of"), "{}", stderr(&o));
    // A file error names the file once.
    let r = t.path().join("r0");
    let o = run(&[
        "eval",
        t.path().join("missing.las").to_str().unwrap(),
        "-o",
        r.to_str().unwrap(),
    ]);
    let e = stderr(&o);
    assert_eq!(e.matches("not found").count(), 1, "{e}");
    assert!(e.contains("missing.las"), "{e}");
    // A position inside a closed solid: a warning naming the element, in the manifest too.
    let cube = t.path().join("cube.obj");
    let mut s = String::from("o block\n");
    for i in 0..8 {
        let c = |b: usize| if i & b == 0 { -1.0 } else { 1.0 };
        s += &format!("v {} {} {}\n", c(1), c(2), c(4));
    }
    s += "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
    std::fs::write(&cube, s).unwrap();
    let out = t.path().join("inside");
    let o = scan_1_32(
        &cube,
        &out,
        &["0.2,0.1,0.3"],
        &["--ideal", "--format", "xyz"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("lies inside element 'block'"),
        "{}",
        stderr(&o)
    );
    let man: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap();
    assert!(
        man["warnings"][0]
            .as_str()
            .unwrap()
            .contains("inside element"),
        "{man}"
    );
    // A cloud without points is an error for eval, not "median 0".
    let empty = t.path().join("empty.xyz");
    std::fs::write(&empty, "").unwrap();
    let o = run(&[
        "eval",
        empty.to_str().unwrap(),
        "-o",
        t.path().join("r").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("has no points"), "{}", stderr(&o));
}

#[test]
fn report_shows_classes_elements_and_the_run() {
    let t = tempfile::tempdir().unwrap();
    let m = box_room(t.path());
    let out = t.path().join("s");
    let o = scan_1_32(&m, &out, &["0.5,0.5,0.5"], &["--seed", "3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rep = t.path().join("rep");
    let o = run(&[
        "eval",
        out.join("scan_000.las").to_str().unwrap(),
        "--model",
        m.to_str().unwrap(),
        "--labels",
        out.join("labels.json").to_str().unwrap(),
        "-o",
        rep.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mj: serde_json::Value =
        serde_json::from_slice(&std::fs::read(rep.join("metrics.json")).unwrap()).unwrap();
    let d = &mj["clouds"][0]["distance_to_model"];
    let worst: Vec<&str> = d["worst_elements"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["name"].as_str().unwrap())
        .collect();
    let mut sorted = worst.clone();
    sorted.sort();
    assert_eq!(sorted, ["ceiling", "floor", "walls"]);
    // Sorted by median distance, largest first; p95 above the median.
    let med: Vec<f64> = d["worst_elements"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["median"].as_f64().unwrap())
        .collect();
    assert!(med.windows(2).all(|w| w[0] >= w[1]), "{med:?}");
    assert!(!d["per_class_l2"].as_array().unwrap().is_empty());
    let md = std::fs::read_to_string(rep.join("report.md")).unwrap();
    assert!(
        md.contains("**Run**: bim2scan") && md.contains("faro-focus-s150"),
        "{md}"
    );
    assert!(md.contains("Elements farthest from the model"), "{md}");
    assert!(md.contains("| L2 |") && md.contains("p95 (mm)"), "{md}");
    assert!(
        !md.contains("e-"),
        "no scientific notation in the tables: {md}"
    );
    assert!(
        !md.contains("| p75 | max |"),
        "no two columns both called p75"
    );
}
