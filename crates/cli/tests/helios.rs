//! HELIOS++ survey compatibility: `bim2scan scan SURVEY.xml`.
use std::path::Path;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_bim2scan"))
}

const SCANNERS: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<document>
  <scanner id="test_vz" name="Test VZ" accuracy_m="0.005" beamDivergence_rad="0.0003"
           optics="rotating" pulseFreqs_Hz="100000" pulseLength_ns="5" rangeMin_m="0.5"
           scanAngleMax_deg="180" scanAngleEffectiveMax_deg="150" scanFreqMin_Hz="1" scanFreqMax_Hz="200">
    <beamOrigin x="0" y="0" z="0.2"/>
  </scanner>
</document>"#;

const PLATFORMS: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<document><platform id="tripod" name="TLS Tripod" type="static"><scannerMount x="0" y="0" z="1.5"/></platform></document>"#;

/// A unit-cube room [0,1]³ (OBJ), scaled ×10 and moved by (−5, −5, 0) by the scene filters:
/// the room [−5,5]×[−5,5]×[0,10].
fn layout(root: &Path) -> std::path::PathBuf {
    for d in [
        "data/surveys",
        "data/scenes",
        "data/sceneparts",
        "python/pyhelios/data",
    ] {
        std::fs::create_dir_all(root.join(d)).unwrap();
    }
    let mut obj = String::new();
    for i in 0..8 {
        obj += &format!("v {} {} {}\n", i & 1, (i >> 1) & 1, (i >> 2) & 1);
    }
    obj += "usemtl concrete\nf 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
    std::fs::write(root.join("data/sceneparts/room.obj"), obj).unwrap();
    std::fs::write(
        root.join("data/scenes/room.xml"),
        r#"<?xml version="1.0" encoding="UTF-8"?>
<document><scene id="room_scene" name="Room">
  <part>
    <filter type="objloader"><param type="string" key="filepath" value="data/sceneparts/room.obj"/></filter>
    <filter type="scale"><param type="double" key="scale" value="10"/></filter>
    <filter type="translate"><param type="vec3" key="offset" value="-5;-5;0"/></filter>
  </part>
</scene></document>"#,
    )
    .unwrap();
    std::fs::write(root.join("python/pyhelios/data/platforms.xml"), PLATFORMS).unwrap();
    std::fs::write(root.join("python/pyhelios/data/scanners_tls.xml"), SCANNERS).unwrap();
    let survey = root.join("data/surveys/room_tls.xml");
    std::fs::write(
        &survey,
        r#"<?xml version="1.0" encoding="UTF-8"?>
<document>
  <scannerSettings id="base" active="true" pulseFreq_hz="100000" scanFreq_hz="50"/>
  <survey name="room_tls" scene="data/scenes/room.xml#room_scene" platform="data/platforms.xml#tripod" scanner="data/scanners_tls.xml#test_vz">
    <leg>
      <platformSettings x="1" y="-2" z="0" onGround="true"/>
      <scannerSettings template="base" headRotatePerSec_deg="20" headRotateStart_deg="0" headRotateStop_deg="180" verticalAngleMin_deg="-60" verticalAngleMax_deg="240"/>
    </leg>
    <leg>
      <platformSettings x="-2" y="2" z="0"/>
      <scannerSettings template="base" headRotatePerSec_deg="20" headRotateStart_deg="0" headRotateStop_deg="90" verticalAngleMin_deg="-40" verticalAngleMax_deg="60"/>
    </leg>
    <leg>
      <platformSettings x="0" y="0" z="0"/>
      <scannerSettings template="base" active="false" headRotatePerSec_deg="20"/>
    </leg>
  </survey>
</document>"#,
    )
    .unwrap();
    survey
}

#[test]
fn helios_survey_runs_with_its_transforms_legs_and_asset_paths() {
    let t = tempfile::tempdir().unwrap();
    let survey = layout(t.path());
    let out = t.path().join("out");
    // Run from an unrelated working directory: assets resolve via the survey's parents and
    // their python/pyhelios/ data folder.
    let cwd = t.path().join("elsewhere");
    std::fs::create_dir_all(&cwd).unwrap();
    let o = bin()
        .current_dir(&cwd)
        .args([
            "scan",
            survey.to_str().unwrap(),
            "--ideal",
            "--format",
            "xyz",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("helios:"),
        "reports what it does not reproduce: {err}"
    );
    // Two active legs → two scans; points on the transformed room's walls.
    assert!(out.join("scan_000.xyz").exists() && out.join("scan_001.xyz").exists());
    assert!(!out.join("scan_002.xyz").exists(), "inactive leg skipped");
    for f in ["scan_000.xyz", "scan_001.xyz"] {
        let text = std::fs::read_to_string(out.join(f)).unwrap();
        let mut n = 0;
        for l in text.lines().skip(1) {
            let v: Vec<f64> = l
                .split_whitespace()
                .take(3)
                .map(|x| x.parse().unwrap())
                .collect();
            if v.len() < 3 {
                continue;
            }
            let d = [
                v[0] + 5.0,
                5.0 - v[0],
                v[1] + 5.0,
                5.0 - v[1],
                v[2],
                10.0 - v[2],
            ]
            .into_iter()
            .fold(f64::INFINITY, f64::min);
            assert!(d.abs() < 1e-3, "{f}: point {v:?} not on the room ({d})");
            n += 1;
        }
        assert!(n > 1000, "{f}: {n} points");
    }
    let man: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap();
    let pos = man["positions"].as_array().unwrap();
    // Leg 1 on the ground: floor z = 0, + 1.5 m mount + 0.2 m beam origin. Leg 2: z + mount.
    let z0 = pos[0]["position"][2].as_f64().unwrap();
    let z1 = pos[1]["position"][2].as_f64().unwrap();
    assert!(
        (z0 - 1.7).abs() < 1e-6 && (z1 - 1.7).abs() < 1e-6,
        "{z0} {z1}"
    );
    assert_eq!(man["legs"].as_array().unwrap().len(), 2);
    // Leg 2 is a 100° vertical window: its grid has fewer pulses than the panoramic leg 1.
    let g0 = man["legs"][0]["grid"]["samples"].as_u64().unwrap();
    let g1 = man["legs"][1]["grid"]["samples"].as_u64().unwrap();
    assert!(g1 < g0);
    // HELIOS++'s mirror sweeps [−180°, 180°): leg 1's window −60°…240° is −60°…180° there.
    let fov = man["legs"][0]["spec"]["vertical_fov_deg"].as_f64().unwrap();
    assert_eq!(fov, 240.0, "{}", man["legs"][0]["spec"]);
    assert!(err.contains("never reached"), "{err}");
}

#[test]
fn helios_errors_name_the_file() {
    let t = tempfile::tempdir().unwrap();
    let survey = layout(t.path());
    // Unknown scanner id.
    let text = std::fs::read_to_string(&survey)
        .unwrap()
        .replace("#test_vz", "#nope");
    let s2 = t.path().join("data/surveys/bad.xml");
    std::fs::write(&s2, text).unwrap();
    let o = bin().args(["scan", s2.to_str().unwrap()]).output().unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("no <scanner> with id 'nope'") && e.contains("test_vz"),
        "{e}"
    );
    // Malformed XML.
    std::fs::write(&s2, "<document><survey").unwrap();
    let o = bin().args(["scan", s2.to_str().unwrap()]).output().unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("bad.xml") && e.contains("malformed XML"),
        "{e}"
    );
    // Missing scene part.
    std::fs::remove_file(t.path().join("data/sceneparts/room.obj")).unwrap();
    let o = bin()
        .args(["scan", survey.to_str().unwrap()])
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("room.obj") && e.contains("not found"),
        "{e}"
    );
}

#[test]
#[ignore = "needs ../shared/data (run by .ci/run with --include-ignored)"]
fn shared_helios_demo_surveys_run() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/helios");
    assert!(
        root.exists(),
        "shared HELIOS data not found at {}",
        root.display()
    );
    let t = tempfile::tempdir().unwrap();
    let o = bin()
        .current_dir(&root)
        .args([
            "scan",
            "data/surveys/toyblocks/tls_toyblocks.xml",
            "--subrays",
            "1",
            "--out",
            t.path().to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for i in 0..3 {
        assert!(t.path().join(format!("scan_{i:03}.las")).exists());
    }
}

#[test]
fn helios_export_reads_back_with_the_same_grid() {
    let t = tempfile::tempdir().unwrap();
    let obj = t.path().join("room.obj");
    let mut s = String::new();
    for i in 0..8 {
        s += &format!(
            "v {} {} {}\n",
            if i & 1 == 0 { -4 } else { 5 },
            if i & 2 == 0 { -3 } else { 4 },
            if i & 4 == 0 { -1.5 } else { 2.5 }
        );
    }
    s += "g floor\nf 1 3 4 2\ng ceiling\nf 5 6 8 7\ng walls\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
    std::fs::write(&obj, s).unwrap();
    let exp = t.path().join("helios");
    let common = [
        "--model",
        obj.to_str().unwrap(),
        "--position",
        "0,0,0,30",
        "--position",
        "1,1,0.5",
        "--resolution",
        "1/32",
        "--ideal",
    ];
    let o = bin()
        .arg("scan")
        .args(common)
        .args(["--export-helios", exp.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["survey.xml", "scene.xml", "scanners.xml", "platforms.xml"] {
        assert!(exp.join(f).exists(), "{f}");
    }
    let mtl: String = std::fs::read_dir(exp.join("sceneparts"))
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().extension().is_some_and(|x| x == "mtl"))
        .map(|e| std::fs::read_to_string(e.path()).unwrap())
        .collect();
    assert!(mtl.contains("helios_classification") && mtl.contains("helios_reflectance"));
    // Classes HELIOS++'s 5-bit LAS classification keeps, with the map beside the survey.
    let map: survey::helios::ClassMap =
        serde_json::from_slice(&std::fs::read(exp.join("classes.json")).unwrap()).unwrap();
    assert!(!map.classes.is_empty());
    for c in &map.classes {
        assert!((1..=31).contains(&c.helios_class), "{c:?}");
        assert!(mtl.contains(&format!("helios_classification {}\n", c.helios_class)));
    }
    // The FARO's panoramic lines as HELIOS++ fires them: the mirror's front half (-60° to
    // the zenith) while the head turns a whole revolution (HELIOS's beam angles stop at 180°).
    let xml = std::fs::read_to_string(exp.join("survey.xml")).unwrap();
    assert_eq!(
        xml.matches("verticalAngleMax_deg=\"90\"").count(),
        2,
        "{xml}"
    );
    assert_eq!(
        xml.matches("verticalAngleMin_deg=\"-60\"").count(),
        2,
        "{xml}"
    );
    let turn = |leg: &str| {
        let num = |k: &str| -> f64 {
            let i = leg.find(&format!("{k}=\"")).unwrap() + k.len() + 2;
            leg[i..].split('"').next().unwrap().parse().unwrap()
        };
        num("headRotateStop_deg") - num("headRotateStart_deg")
    };
    for leg in xml.split("<leg>").skip(1) {
        assert!((turn(leg) - 360.0).abs() < 0.5, "{leg}");
    }
    // Original scan and the scan of the export: same pulses per scan, same geometry.
    let a = t.path().join("a");
    let b = t.path().join("b");
    let o = bin()
        .arg("scan")
        .args(common)
        .args(["--out", a.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success());
    let o = bin()
        .args([
            "scan",
            exp.join("survey.xml").to_str().unwrap(),
            "--ideal",
            "--out",
            b.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let man = |d: &Path| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(d.join("manifest.json")).unwrap()).unwrap()
    };
    let (ma, mb) = (man(&a), man(&b));
    for i in 0..2 {
        let pa = ma["scans"][i]["pulses"].as_u64().unwrap();
        let pb = mb["scans"][i]["pulses"].as_u64().unwrap();
        assert_eq!(pa, pb, "scan {i}: pulses {pa} vs {pb}");
        let na = ma["scans"][i]["points"].as_u64().unwrap() as f64;
        let nb = mb["scans"][i]["points"].as_u64().unwrap() as f64;
        assert!((na - nb).abs() / na < 0.01, "scan {i}: points {na} vs {nb}");
        for k in 0..3 {
            let xa = ma["positions"][i]["position"][k].as_f64().unwrap();
            let xb = mb["positions"][i]["position"][k].as_f64().unwrap();
            assert!((xa - xb).abs() < 1e-9);
        }
    }
}
