//! The PLY and XYZ files we write, opened by the tools Scan-to-BIM people have: Debian's
//! CloudCompare (command line, offscreen) and Open3D from PyPI. Every label field must arrive
//! with the right value for every point. `.ci/run` installs both; elsewhere a missing tool
//! skips its test with a message (in CI, a missing tool is a failure).

use std::path::{Path, PathBuf};
use std::process::Command;

fn run(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_bim2scan"))
        .args(args)
        .output()
        .expect("run bim2scan")
}

fn have(what: &str, ok: bool) -> bool {
    if !ok {
        assert!(
            std::env::var("CI").is_err(),
            "{what} must be installed in CI (see .ci/run)"
        );
        eprintln!("skipping: {what} is not installed");
    }
    ok
}

fn have_cloudcompare() -> bool {
    let ok = Command::new("CloudCompare")
        .args(["-SILENT", "-LOG_FILE", "/dev/null"])
        .env("QT_QPA_PLATFORM", "offscreen")
        .output()
        .is_ok();
    have("CloudCompare", ok)
}

fn have_open3d() -> bool {
    let ok = Command::new("python3")
        .args(["-c", "import open3d, numpy"])
        .output()
        .is_ok_and(|o| o.status.success());
    have("open3d (python)", ok)
}

/// A generated plant (370 elements) scanned at 1/32 (the first scan is used) in `format`.
fn scan_plant(dir: &Path, format: &str) -> PathBuf {
    let ifc = dir.join("plant.ifc");
    if !ifc.exists() {
        // 3 racks of 8 bays: more than 256 instances, so a tool wrapping ids at 8 bits shows.
        let o = run(&[
            "generate",
            "plant",
            "--size",
            "small",
            "--seed",
            "4",
            "--racks",
            "3",
            "--bays",
            "8",
            "-o",
            ifc.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let survey = dir.join("plant.survey.toml");
    let out = dir.join(format!("out_{format}"));
    let o = run(&[
        "scan",
        survey.to_str().unwrap(),
        "--resolution",
        "1/32",
        "--format",
        format,
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out.join(format!("scan_000.{format}"))
}

/// The per-point labels as our reader gives them (checked against the writer by the io
/// round-trip tests): instance, class_l1, class_l2, class_l3.
fn expected(path: &Path) -> Vec<[f64; 4]> {
    let c = io::read_cloud(path).unwrap();
    (0..c.len())
        .map(|i| {
            let k = c.classes[i];
            [c.instance[i] as f64, k[0] as f64, k[1] as f64, k[2] as f64]
        })
        .collect()
}

/// Reads an ASCII PLY CloudCompare wrote: property names and rows.
fn read_ascii_ply(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let (head, body) = text.split_once("end_header\n").unwrap();
    let names = head
        .lines()
        .filter_map(|l| l.strip_prefix("property "))
        .map(|l| l.split_whitespace().last().unwrap().to_string())
        .collect();
    let rows = body
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    (names, rows)
}

/// Opens `input` in CloudCompare's command line and saves it as ASCII PLY.
fn cloudcompare_roundtrip(input: &Path, out: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let o = Command::new("CloudCompare")
        .env("QT_QPA_PLATFORM", "offscreen")
        .args(["-SILENT", "-AUTO_SAVE", "OFF", "-O"])
        .arg(input)
        .args([
            "-C_EXPORT_FMT",
            "PLY",
            "-PLY_EXPORT_FMT",
            "ASCII",
            "-SAVE_CLOUDS",
            "FILE",
        ])
        .arg(out)
        .output()
        .unwrap();
    assert!(
        out.exists(),
        "CloudCompare wrote nothing: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    read_ascii_ply(out)
}

/// Every expected label column equals CloudCompare's column `cols[k]`, point by point.
fn assert_columns(rows: &[Vec<f64>], cols: [usize; 4], want: &[[f64; 4]], what: &str) {
    assert_eq!(rows.len(), want.len(), "{what}: point count");
    for (i, (r, w)) in rows.iter().zip(want).enumerate() {
        for k in 0..4 {
            assert_eq!(r[cols[k]], w[k], "{what}: point {i}, label field {k}");
        }
    }
}

#[test]
fn cloudcompare_keeps_every_label_of_our_ply_and_xyz() {
    if !have_cloudcompare() {
        return;
    }
    let t = tempfile::tempdir().unwrap();
    let ply = scan_plant(t.path(), "ply");
    let want = expected(&ply);
    assert!(
        want.len() > 10_000 && want.iter().any(|w| w[0] > 255.0),
        "a varied scan"
    );
    let (names, rows) = cloudcompare_roundtrip(&ply, &t.path().join("cc_ply.ply"));
    let col = |n: &str| {
        names
            .iter()
            .position(|p| p == n || p == &format!("scalar_{n}"))
            .unwrap_or_else(|| panic!("CloudCompare lost {n}: {names:?}"))
    };
    let cols = [
        col("instance"),
        col("class_l1"),
        col("class_l2"),
        col("class_l3"),
    ];
    assert_columns(&rows, cols, &want, "PLY via CloudCompare");
    for n in [
        "intensity",
        "range",
        "incidence_angle",
        "line",
        "sample",
        "gps_time",
    ] {
        col(n);
    }
    // XYZ: the columns in the documented order, unnamed scalar fields in CloudCompare.
    let xyz = scan_plant(t.path(), "xyz");
    let side: io::xyz::Columns =
        serde_json::from_slice(&std::fs::read(io::xyz::Columns::path_for(&xyz)).unwrap()).unwrap();
    assert_eq!(side, io::xyz::Columns::ours());
    let (names, rows) = cloudcompare_roundtrip(&xyz, &t.path().join("cc_xyz.ply"));
    assert_eq!(
        names.len(),
        side.columns.len(),
        "every column arrives: {names:?}"
    );
    assert!(
        !names.iter().any(|n| n == "red"),
        "no column taken for colours: {names:?}"
    );
    let idx = |n: &str| side.index(n).unwrap();
    let cols = [
        idx("instance"),
        idx("class_l1"),
        idx("class_l2"),
        idx("class_l3"),
    ];
    assert_columns(&rows, cols, &expected(&xyz), "XYZ via CloudCompare");
}

#[test]
fn open3d_keeps_every_label_of_our_ply_and_reads_our_xyz() {
    if !have_open3d() {
        return;
    }
    let t = tempfile::tempdir().unwrap();
    let ply = scan_plant(t.path(), "ply");
    let want = expected(&ply);
    let script = r#"
import sys, json, numpy as np, open3d as o3d
p = o3d.t.io.read_point_cloud(sys.argv[1])
out = {"n": int(p.point.positions.shape[0])}
for k in ["instance", "class_l1", "class_l2", "class_l3", "intensity", "line", "sample", "range"]:
    name = "scalar_" + k
    out[k] = p.point[name].numpy().reshape(-1).astype(np.float64).tolist() if name in p.point else None
x = o3d.io.read_point_cloud(sys.argv[2])
out["xyz_n"] = len(x.points)
out["xyz_first"] = np.asarray(x.points)[0].tolist() if len(x.points) else None
print(json.dumps(out))
"#;
    let xyz = scan_plant(t.path(), "xyz");
    let o = Command::new("python3")
        .args(["-c", script])
        .arg(&ply)
        .arg(&xyz)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["n"], want.len());
    for (k, name) in ["instance", "class_l1", "class_l2", "class_l3"]
        .iter()
        .enumerate()
    {
        let got = v[name]
            .as_array()
            .unwrap_or_else(|| panic!("Open3D dropped {name}"));
        for (i, g) in got.iter().enumerate() {
            assert_eq!(g.as_f64().unwrap(), want[i][k], "{name} of point {i}");
        }
    }
    for name in ["intensity", "line", "sample", "range"] {
        assert!(v[name].is_array(), "Open3D dropped {name}");
    }
    // XYZ carries coordinates only for Open3D; all points arrive.
    let c = io::read_cloud(&xyz).unwrap();
    assert_eq!(v["xyz_n"], c.len());
    let first = c.world(0);
    let got: Vec<f64> = serde_json::from_value(v["xyz_first"].clone()).unwrap();
    assert!((got[0] - first.x).abs() < 1e-4 && (got[2] - first.z).abs() < 1e-4);
}
