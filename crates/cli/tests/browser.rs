//! `bim2scan view` pages opened in a real browser: Debian's Chromium, headless, WebGL on
//! SwiftShader (software GL). The page reports the points it uploaded, its legend lists exactly
//! the classes present, the screenshot shows their colours, and hiding a class removes its
//! colour. `.ci/run` installs Chromium; elsewhere a missing browser skips with a message (in CI
//! it is a failure).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

fn bim2scan(dir: &Path, args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_bim2scan"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// The browser, or None (outside CI) when none is installed.
fn browser() -> Option<&'static str> {
    let found = ["chromium", "chromium-browser", "google-chrome"]
        .into_iter()
        .find(|b| Command::new(b).arg("--version").output().is_ok());
    if found.is_none() {
        assert!(
            std::env::var("CI").is_err(),
            "chromium must be installed in CI (see .ci/run)"
        );
        eprintln!("skipping: no chromium installed");
    }
    found
}

/// Headless Chromium on `page` with `query`: `--dump-dom` (returned) or a screenshot.
fn chromium(exe: &str, page: &Path, query: &str, screenshot: Option<&Path>) -> String {
    let url = format!("file://{}{query}", page.display());
    // A fresh profile, and no background connections (this machine's network is closed).
    let profile = tempfile::tempdir().unwrap();
    let mut c = Command::new(exe);
    c.arg(format!("--user-data-dir={}", profile.path().display()));
    c.args([
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--headless",
        "--no-sandbox",
        "--enable-unsafe-swiftshader",
        "--use-angle=swiftshader",
        "--window-size=1000,700",
        "--virtual-time-budget=20000",
    ]);
    match screenshot {
        Some(s) => c.arg(format!("--screenshot={}", s.display())),
        None => c.arg("--dump-dom"),
    };
    let o = c.arg(url).output().unwrap();
    assert!(
        o.status.success(),
        "chromium: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// The value of `<body NAME="…">` in a dumped DOM.
fn body_attr(dom: &str, name: &str) -> Option<String> {
    let body = &dom[dom.find("<body")?..];
    let tag = &body[..body.find('>')?];
    let at = tag.find(&format!("{name}=\""))? + name.len() + 2;
    Some(tag[at..at + tag[at..].find('"')?].to_string())
}

/// The class ids the legend lists.
fn legend_classes(dom: &str) -> BTreeSet<u16> {
    dom.match_indices("<li data-class=\"")
        .map(|(i, m)| {
            let s = &dom[i + m.len()..];
            s[..s.find('"').unwrap()].parse().unwrap()
        })
        .collect()
}

/// Pixels per exact colour in a screenshot.
fn colours(png: &Path) -> BTreeMap<[u8; 3], usize> {
    let img = image::open(png).unwrap().to_rgb8();
    let mut out = BTreeMap::new();
    for p in img.pixels() {
        *out.entry(p.0).or_insert(0) += 1;
    }
    out
}

/// L2 class id → colour, from labels.json.
fn l2_colours(labels: &Path) -> BTreeMap<u16, [u8; 3]> {
    let l: serde_json::Value = serde_json::from_slice(&std::fs::read(labels).unwrap()).unwrap();
    l["classes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["level"] == 2)
        .map(|c| {
            let h = c["color"].as_str().unwrap();
            let byte = |k: usize| u8::from_str_radix(&h[k..k + 2], 16).unwrap();
            (
                c["id"].as_u64().unwrap() as u16,
                [byte(1), byte(3), byte(5)],
            )
        })
        .collect()
}

/// A small generated plant scanned from one position at 1/32 into `scans/` (with `extra` flags).
fn scanned_plant(dir: &Path, extra: &[&str]) -> PathBuf {
    bim2scan(
        dir,
        &[
            "generate",
            "plant",
            "--size",
            "small",
            "--seed",
            "3",
            "--positions",
            "1",
            "--resolution",
            "1/32",
            "--out",
            "plant.ifc",
        ],
    );
    let mut args = vec!["scan", "plant.survey.toml", "--out", "scans"];
    args.extend_from_slice(extra);
    bim2scan(dir, &args);
    dir.join("scans/scan_000.las")
}

#[test]
fn viewer_uploads_lists_and_toggles_the_classes_present() {
    let Some(exe) = browser() else { return };
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    let scan = scanned_plant(dir, &[]);
    let cloud = io::read_points(&scan).unwrap();
    let mut per_class: BTreeMap<u16, usize> = BTreeMap::new();
    for &c in &cloud.class_l2 {
        *per_class.entry(c).or_insert(0) += 1;
    }

    // `bim2scan view` of the scan into `out`, with `extra` flags.
    let view = |out: &str, extra: &[&str]| {
        let mut args = vec!["view", "scans/scan_000.las", "--out", out];
        args.extend_from_slice(extra);
        bim2scan(dir, &args)
    };
    // Decimated: the page says how many points it uploaded.
    let small = dir.join("small.html");
    let line = view("small.html", &["--max-points", "40000"]);
    assert!(
        line.contains(&format!("40000 of {} points", cloud.len())),
        "{line}"
    );
    let html = std::fs::read_to_string(&small).unwrap();
    // Deterministic: the same page again; another seed keeps other points.
    view("again.html", &["--max-points", "40000"]);
    assert!(std::fs::read(dir.join("again.html")).unwrap() == html.as_bytes());
    view("s1.html", &["--max-points", "40000", "--seed", "1"]);
    assert!(std::fs::read(dir.join("s1.html")).unwrap() != html.as_bytes());
    let meta = view::page::read_meta(&html).unwrap();
    assert_eq!(
        (meta.points, meta.total_points),
        (40000, cloud.len() as u64)
    );
    assert!(
        !html.contains("<script src") && !html.contains("<link"),
        "the page loads nothing"
    );
    let dom = chromium(exe, &small, "", None);
    assert_eq!(
        body_attr(&dom, "data-points").as_deref(),
        Some("40000"),
        "{}",
        &dom[..dom.len().min(400)]
    );

    // Whole: the legend lists exactly the L2 classes of the file.
    let all = dir.join("all.html");
    view("all.html", &[]);
    let dom = chromium(exe, &all, "?color=l2", None);
    assert_eq!(
        body_attr(&dom, "data-points"),
        Some(cloud.len().to_string())
    );
    assert_eq!(legend_classes(&dom), per_class.keys().copied().collect());

    // The screenshot shows the colours of the classes with ≥ 2 % of the points; hiding one
    // removes its colour and keeps the others.
    let palette = l2_colours(&dir.join("scans/labels.json"));
    let shot = dir.join("all.png");
    chromium(exe, &all, "?color=l2&ui=0", Some(&shot));
    let seen = colours(&shot);
    let big: Vec<u16> = per_class
        .iter()
        .filter(|&(c, &n)| n * 50 >= cloud.len() && palette.contains_key(c))
        .map(|(&c, _)| c)
        .collect();
    assert!(big.len() >= 2, "{per_class:?}");
    for c in &big {
        assert!(
            seen.get(&palette[c]).is_some_and(|&n| n > 20),
            "class {c} not in the picture"
        );
    }
    check_picking(exe, dir, &all, &cloud);

    let hide = big[big.len() - 1];
    let shot2 = dir.join("hidden.png");
    chromium(
        exe,
        &all,
        &format!("?color=l2&ui=0&hide={hide}"),
        Some(&shot2),
    );
    let seen2 = colours(&shot2);
    assert_eq!(
        seen2.get(&palette[&hide]),
        None,
        "hidden class {hide} still drawn"
    );
    for c in big.iter().filter(|&&c| c != hide) {
        assert!(
            seen2.get(&palette[c]).is_some_and(|&n| n > 20),
            "class {c} lost"
        );
    }
}

/// Pixels of a PNG that are not black (no return).
fn returns_drawn(png: &[u8]) -> (u32, u32, usize, BTreeSet<[u8; 3]>) {
    let img = image::load_from_memory(png).unwrap().to_rgb8();
    let drawn: Vec<[u8; 3]> = img
        .pixels()
        .map(|p| p.0)
        .filter(|p| *p != [0, 0, 0])
        .collect();
    let colours = drawn.iter().copied().collect();
    (img.width(), img.height(), drawn.len(), colours)
}

#[test]
fn panoramas_have_the_grid_size_and_one_pixel_per_return_in_the_report() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    scanned_plant(dir, &["--pictures"]);
    let man: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("scans/manifest.json")).unwrap()).unwrap();
    let derived = &man["scanner"]["derived"];
    let (cols, rows) = (
        derived["columns"].as_u64().unwrap() as u32,
        derived["rows"].as_u64().unwrap() as u32,
    );
    let cloud = io::read_points(&dir.join("scans/scan_000.las")).unwrap();
    let first_returns = cloud.return_number.iter().filter(|&&r| r == 1).count();
    let palette: BTreeSet<[u8; 3]> = l2_colours(&dir.join("scans/labels.json"))
        .into_values()
        .collect();
    for kind in ["l1", "l2", "intensity", "range"] {
        let png = std::fs::read(dir.join(format!("scans/scan_000.panorama_{kind}.png"))).unwrap();
        let (w, h, n, colours) = returns_drawn(&png);
        assert_eq!((w, h), (cols, rows), "{kind}: the grid's columns × rows");
        assert_eq!(
            n, first_returns,
            "{kind}: one drawn pixel per pulse with a return"
        );
        if kind == "l2" {
            assert!(colours.is_subset(&palette), "{kind}: only class colours");
        }
    }

    // eval puts them (and the perspective render) in the report.
    bim2scan(
        dir,
        &[
            "eval",
            "scans/scan_000.las",
            "--model",
            "plant.ifc",
            "--out",
            "report",
        ],
    );
    let html = std::fs::read_to_string(dir.join("report/report.html")).unwrap();
    for kind in ["L1 class", "L2 class", "intensity", "range"] {
        assert!(
            html.contains(&format!("panorama by {kind}")),
            "{kind} missing from the report"
        );
    }
    let same = std::fs::read(dir.join("report/cloud0_panorama_l2.png")).unwrap()
        == std::fs::read(dir.join("scans/scan_000.panorama_l2.png")).unwrap();
    assert!(same);
    let render = image::open(dir.join("report/perspective.png"))
        .unwrap()
        .to_rgb8();
    let drawn: BTreeSet<[u8; 3]> = render.pixels().map(|p| p.0).collect();
    assert!(
        drawn.iter().filter(|c| palette.contains(*c)).count() >= 3,
        "class colours in the render"
    );
    // The report opens in the browser with its pictures.
    let Some(exe) = browser() else { return };
    let dom = chromium(exe, &dir.join("report/report.html"), "", None);
    assert!(dom.matches("<img").count() >= 6 && dom.contains("panorama by L2 class"));
}

/// Picking: looking at a point from its scanner's side (nothing can be in front of it), the point
/// picked at the screen centre lies near it, and the panel names its instance's element and
/// GlobalId from labels.json.
fn check_picking(exe: &str, dir: &Path, page: &Path, cloud: &io::PointColumns) {
    let labels: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("scans/labels.json")).unwrap()).unwrap();
    let guid_of = |instance: u32| {
        labels["instances"]
            .as_array()
            .unwrap()
            .iter()
            .find(|i| i["id"] == instance)
            .map(|i| i["guid"].as_str().unwrap().to_string())
    };
    // A point of an element, 6–20 m from the scanner.
    let k = (0..cloud.len())
        .find(|&k| cloud.instance[k] > 0 && (6.0..20.0).contains(&cloud.range[k]))
        .unwrap();
    let p: Vec<f64> = cloud.xyz[3 * k..3 * k + 3].to_vec();
    let man: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("scans/manifest.json")).unwrap()).unwrap();
    let s = man["scans"][0]["position"].as_array().unwrap();
    let s: Vec<f64> = s.iter().map(|v| v.as_f64().unwrap()).collect();
    let d = (0..3).map(|a| s[a] - p[a]).collect::<Vec<_>>();
    let len = d.iter().map(|x| x * x).sum::<f64>().sqrt();
    // The eye 2 m back towards the scanner.
    let eye: Vec<f64> = (0..3).map(|a| p[a] + d[a] / len * 2.0).collect();
    let view = format!(
        "?size=3&view={},{},{},{},{},{}&pick=500,350",
        eye[0], eye[1], eye[2], p[0], p[1], p[2]
    );
    let dom = chromium(exe, page, &view, None);
    let picked = body_attr(&dom, "data-picked").expect("a point is picked");
    let expected = guid_of(cloud.instance[k]).unwrap();
    assert!(
        dom.contains("GlobalId") && dom.contains("IFC class"),
        "the panel lists the fields"
    );
    // The picked point is on the element looked at, or right beside it.
    let near: BTreeSet<String> = (0..cloud.len())
        .filter(|&j| {
            (0..3)
                .map(|a| (cloud.xyz[3 * j + a] - p[a]).powi(2))
                .sum::<f64>()
                < 0.01
        })
        .filter_map(|j| guid_of(cloud.instance[j]))
        .collect();
    assert!(
        picked == expected || near.contains(&picked),
        "picked {picked}, looked at {expected}"
    );
}
