//! The generated plant end to end: generate → IfcOpenShell opens it → classify (no unmatched) →
//! scan its survey → eval, with metrics cross-checked against scipy where available.
use std::path::Path;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_bim2scan"))
}

fn python_has(module: &str) -> bool {
    let ok = Command::new("python3")
        .args(["-c", &format!("import {module}")])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !ok && std::env::var("CI").is_ok() {
        panic!("python module {module} must be installed in CI (see .ci/run)");
    }
    ok
}

fn ok(mut c: Command) -> String {
    let o = c.output().unwrap();
    assert!(
        o.status.success(),
        "{:?} failed: {}",
        c,
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).to_string()
}

#[test]
fn generated_plant_end_to_end() {
    let t = tempfile::tempdir().unwrap();
    let ifc = t.path().join("plant.ifc");
    let mut c = bin();
    c.args([
        "generate",
        "plant",
        "--size",
        "small",
        "--seed",
        "3",
        "--out",
        ifc.to_str().unwrap(),
        "--resolution",
        "1/32",
    ]);
    ok(c);
    let survey = t.path().join("plant.survey.toml");
    assert!(survey.exists());
    // Deterministic by seed.
    let ifc2 = t.path().join("again.ifc");
    let mut c = bin();
    c.args([
        "generate",
        "plant",
        "--size",
        "small",
        "--seed",
        "3",
        "--out",
        ifc2.to_str().unwrap(),
    ]);
    ok(c);
    assert_eq!(std::fs::read(&ifc).unwrap(), std::fs::read(&ifc2).unwrap());
    // Every element classified by rules.
    let mut c = bin();
    c.args(["classify", ifc.to_str().unwrap()]);
    let out = ok(c);
    assert!(out.contains("unmatched: none"), "{out}");
    for craft in [
        "structure",
        "piping",
        "hvac",
        "electrical_instrumentation",
        "equipment",
    ] {
        assert!(out.contains(craft), "{craft} missing in\n{out}");
    }
    // IfcOpenShell opens it and finds the same products with geometry.
    if python_has("ifcopenshell") {
        let script = r#"
import sys, ifcopenshell, ifcopenshell.geom
f = ifcopenshell.open(sys.argv[1])
s = ifcopenshell.geom.settings()
it = ifcopenshell.geom.iterator(s, f)
n = 0
if it.initialize():
    while True:
        n += 1
        if not it.next(): break
print(f.schema, n, len(f.by_type("IfcPipeSegment")), len(f.by_type("IfcDistributionSystem")))
"#;
        let o = Command::new("python3")
            .args(["-c", script, ifc.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let s = String::from_utf8_lossy(&o.stdout);
        let v: Vec<&str> = s.split_whitespace().collect();
        assert_eq!(v[0], "IFC4");
        let inspect = {
            let mut c = bin();
            c.args(["inspect", ifc.to_str().unwrap()]);
            ok(c)
        };
        let ours: usize = inspect.split_whitespace().nth(1).unwrap().parse().unwrap();
        assert_eq!(
            v[1].parse::<usize>().unwrap(),
            ours,
            "IfcOpenShell shapes vs our elements"
        );
        assert!(v[2].parse::<usize>().unwrap() > 3 && v[3].parse::<usize>().unwrap() > 2);
    }
    // Convert to meshes and read them back (ours; trimesh for GLB where available).
    for ext in ["ply", "obj", "glb"] {
        let mp = t.path().join(format!("plant.{ext}"));
        let mut c = bin();
        c.args([
            "convert",
            ifc.to_str().unwrap(),
            "--out",
            mp.to_str().unwrap(),
        ]);
        ok(c);
        let mut c = bin();
        c.args(["inspect", mp.to_str().unwrap()]);
        let out = ok(c);
        let tris: usize = out.split_whitespace().nth(3).unwrap().parse().unwrap();
        let mut c = bin();
        c.args(["inspect", ifc.to_str().unwrap()]);
        let ifc_tris: usize = ok(c).split_whitespace().nth(3).unwrap().parse().unwrap();
        assert_eq!(tris, ifc_tris, "{ext}: triangles after round trip");
    }
    if python_has("trimesh") {
        let o = Command::new("python3")
            .args([
                "-c",
                "import sys, trimesh; s = trimesh.load(sys.argv[1]); print(len(s.geometry))",
                t.path().join("plant.glb").to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(
            String::from_utf8_lossy(&o.stdout)
                .trim()
                .parse::<usize>()
                .unwrap()
                > 10
        );
    }
    // Scan the generated survey, then evaluate.
    let scans = t.path().join("scans");
    let mut c = bin();
    c.args([
        "scan",
        survey.to_str().unwrap(),
        "--out",
        scans.to_str().unwrap(),
        "--split-level",
        "1",
    ]);
    ok(c);
    assert!(scans.join("class_split_l1.png").exists());
    assert!(scans.join("classes_l1").join("piping.las").exists());
    let rep = t.path().join("report");
    let mut c = bin();
    c.args([
        "eval",
        scans.join("scan_000.las").to_str().unwrap(),
        "--model",
        ifc.to_str().unwrap(),
        "--out",
        rep.to_str().unwrap(),
    ]);
    ok(c);
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(rep.join("metrics.json")).unwrap()).unwrap();
    let c0 = &m["clouds"][0];
    for k in [
        "path",
        "points",
        "density",
        "distance_to_model",
        "coverage",
        "class_split",
    ] {
        assert!(!c0[k].is_null(), "metrics key {k}");
    }
    for k in ["radius", "median", "p25", "p75", "mean"] {
        assert!(c0["density"][k].is_number(), "density.{k}");
    }
    for k in ["median", "p25", "p75", "mean", "max"] {
        assert!(
            c0["distance_to_model"][k].is_number(),
            "distance_to_model.{k}"
        );
    }
    // Noise-level distances: the default realism keeps points within millimetres of the model.
    assert!(c0["distance_to_model"]["median"].as_f64().unwrap() < 0.005);
    let html = std::fs::read_to_string(rep.join("report.html")).unwrap();
    assert!(html.contains("data:image/png;base64,"));
    assert!(rep.join("report.md").exists());
    if python_has("laspy") && python_has("scipy") {
        let script = r#"
import sys, json, laspy, numpy as np
from scipy.spatial import cKDTree
f = laspy.read(sys.argv[1])
p = np.vstack([f.x, f.y, f.z]).T
t = cKDTree(p)
r = 0.05
idx = np.arange(0, len(p), max(1, len(p)//4000))
counts = np.array([len(t.query_ball_point(p[i], r)) for i in idx])
print(json.dumps({"n": int(len(p)), "median_sample": float(np.median(counts / (np.pi * r * r)))}))
"#;
        let o = Command::new("python3")
            .args(["-c", script, scans.join("scan_000.las").to_str().unwrap()])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["n"].as_u64(), c0["points"].as_u64());
        let ours = c0["density"]["median"].as_f64().unwrap();
        let theirs = v["median_sample"].as_f64().unwrap();
        assert!(
            (ours - theirs).abs() / theirs < 0.1,
            "density median {ours} vs scipy sample median {theirs}"
        );
    }
    // Realism levels: none < scanner < full in distance to the as-planned model.
    let mut medians = vec![];
    for r in ["none", "scanner", "full"] {
        let d = t.path().join(format!("r_{r}"));
        let mut c = bin();
        c.args([
            "scan",
            survey.to_str().unwrap(),
            "--realism",
            r,
            "--out",
            d.to_str().unwrap(),
        ]);
        ok(c);
        let e = t.path().join(format!("e_{r}"));
        let mut c = bin();
        c.args([
            "eval",
            d.join("scan_000.las").to_str().unwrap(),
            "--model",
            ifc.to_str().unwrap(),
            "--out",
            e.to_str().unwrap(),
        ]);
        ok(c);
        let m: serde_json::Value =
            serde_json::from_slice(&std::fs::read(e.join("metrics.json")).unwrap()).unwrap();
        medians.push(
            m["clouds"][0]["distance_to_model"]["median"]
                .as_f64()
                .unwrap(),
        );
        if r == "full" {
            let man: serde_json::Value =
                serde_json::from_slice(&std::fs::read(d.join("manifest.json")).unwrap()).unwrap();
            assert!(
                man["realism"]["as_built"]["report"]["moved"]
                    .as_u64()
                    .unwrap()
                    > 10
            );
            assert_eq!(
                man["registration"].as_array().unwrap().len(),
                man["scans"].as_array().unwrap().len()
            );
            assert!(d.join("as_built.ply").exists());
            let labels: serde_json::Value =
                serde_json::from_slice(&std::fs::read(d.join("labels.json")).unwrap()).unwrap();
            let n_clutter = man["realism"]["as_built"]["report"]["clutter"]
                .as_u64()
                .unwrap() as usize;
            let found = labels["instances"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|i| i["source"] == "<as-built clutter>")
                .count();
            assert_eq!(found, n_clutter);
        }
    }
    assert!(
        medians[0] < medians[1] && medians[1] < medians[2],
        "{medians:?}"
    );
    // The reference study measured a 5–15 mm median distance of real scans to the as-planned
    // model; `full` realism lands there (flatness, placement, sag, registration, noise).
    assert!(
        (0.004..0.016).contains(&medians[2]),
        "full realism median distance {} m",
        medians[2]
    );
    let _ = Path::new("");
}

/// A generated plant as imported.
struct Imported {
    /// Elements.
    count: usize,
    /// x and y extent of every element (m, rounded): min x, min y, max x, max y.
    footprint: [i64; 4],
    /// Every element's box centre to the centimetre.
    centres: Vec<[i64; 3]>,
}

fn imported(dir: &Path, seed: u64, variety: plantgen::Variety) -> Imported {
    let p = plantgen::generate(&plantgen::PlantParams::drawn(
        plantgen::Size::Small,
        seed,
        variety,
    ));
    let path = dir.join(format!("plant_{seed}_{variety}.ifc"));
    std::fs::write(&path, &p.ifc).unwrap();
    let m = import::load(&path, &import::ImportOptions::default()).unwrap();
    // Every product has its geometry (the spatial structure has none to have).
    let spatial = ["IfcSite", "IfcBuilding", "IfcBuildingStorey"];
    let failed: Vec<_> = m
        .failures
        .iter()
        .filter(|f| !spatial.contains(&f.ifc_class.as_str()))
        .collect();
    assert!(failed.is_empty(), "seed {seed}: {failed:?}");
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let centres = m
        .elements
        .iter()
        .map(|e| {
            let b = e.mesh.bounds();
            for a in 0..2 {
                lo[a] = lo[a].min(b.min[a]);
                hi[a] = hi[a].max(b.max[a]);
            }
            let c = b.center();
            [c.x, c.y, c.z].map(|v| (v * 100.0).round() as i64)
        })
        .collect();
    Imported {
        count: m.elements.len(),
        footprint: [lo[0], lo[1], hi[0], hi[1]].map(|v| v.round() as i64),
        centres,
    }
}

/// The largest share of one plant's elements whose centre another plant also has.
fn largest_repeat(plants: &[Imported]) -> f64 {
    (0..plants.len())
        .map(|i| {
            let others: std::collections::HashSet<[i64; 3]> = plants
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .flat_map(|(_, p)| p.centres.iter().copied())
                .collect();
            let c = &plants[i].centres;
            c.iter().filter(|x| others.contains(*x)).count() as f64 / c.len() as f64
        })
        .fold(0.0, f64::max)
}

#[test]
fn plants_of_high_variety_differ_from_seed_to_seed() {
    // Twenty small plants of high variety import without a failure, differ in element count
    // and footprint, and no plant has more than 2 % of its elements where another plant has
    // one (centre to the centimetre). Today's plants (variety low) repeat most of theirs.
    let d = tempfile::tempdir().unwrap();
    let high: Vec<_> = (0..20)
        .map(|s| imported(d.path(), s, plantgen::Variety::High))
        .collect();
    let counts: std::collections::BTreeSet<usize> = high.iter().map(|p| p.count).collect();
    let footprints: std::collections::BTreeSet<[i64; 4]> =
        high.iter().map(|p| p.footprint).collect();
    assert!(counts.len() >= 8, "element counts {counts:?}");
    assert_eq!(footprints.len(), 20, "{footprints:?}");
    let repeat = largest_repeat(&high);
    assert!(repeat <= 0.02, "{repeat}");
    let low: Vec<_> = (0..3)
        .map(|s| imported(d.path(), s, plantgen::Variety::Low))
        .collect();
    assert!(largest_repeat(&low) > 0.2, "{}", largest_repeat(&low));
    assert!(low
        .iter()
        .all(|p| p.count == low[0].count && p.footprint == low[0].footprint));
}
