//! Output bytes are part of the contract: a small generated plant, scanned in every point
//! format with every post-processing stage (as-built, registration, merged + subsampled
//! clouds, per-class split, HELIOS++ export), must give exactly the files whose SHA-256
//! digests are checked in (`tests/data/golden.sha256`).
//!
//! A change that alters output bytes on purpose re-blesses the digests with
//! `BIM2SCAN_BLESS=1 cargo test --release -p bim2scan --test golden` and says why in its commit.
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

fn bim2scan(dir: &Path, args: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_bim2scan"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("run bim2scan");
    assert!(
        o.status.success(),
        "bim2scan {args:?} failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// `relative path -> sha256` of every file under `dir` (sorted, `/` separators).
fn digests(root: &Path, dir: &Path, out: &mut BTreeMap<String, String>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            digests(root, &p, out);
        } else {
            let rel = p
                .strip_prefix(root)
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/");
            // The plan file records the working directory (for `survey merge`).
            if rel.ends_with("parts/plan.json") {
                continue;
            }
            let sha = Sha256::digest(std::fs::read(&p).unwrap());
            let hex: String = sha.iter().map(|b| format!("{b:02x}")).collect();
            out.insert(rel, hex);
        }
    }
}

/// The scan runs whose outputs are fixed: (output folder, extra arguments).
const RUNS: &[(&str, &[&str])] = &[
    (
        "las_full",
        &[
            "--realism",
            "full",
            "--merged",
            "--subsample-voxel",
            "0.05",
            "--split-level",
            "1",
        ],
    ),
    (
        "laz",
        &[
            "--format",
            "laz",
            "--seed",
            "3",
            "--subsample-min-distance",
            "0.04",
        ],
    ),
    ("e57", &["--format", "e57", "--merged", "--ideal"]),
    (
        "ply",
        &["--format", "ply", "--flat-surfaces", "--label-level", "3"],
    ),
    ("xyz", &["--format", "xyz", "--subrays", "1"]),
    ("helios", &["--export-helios", "helios"]),
];

#[test]
fn survey_outputs_are_byte_identical_to_the_checked_in_digests() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    bim2scan(
        d,
        &[
            "generate",
            "plant",
            "--size",
            "small",
            "--seed",
            "5",
            "--out",
            "plant.ifc",
            "--resolution",
            "1/32",
        ],
    );
    for (out, extra) in RUNS {
        let mut args = vec!["scan", "plant.survey.toml", "--out", out];
        args.extend_from_slice(extra);
        bim2scan(d, &args);
    }
    let mut got = BTreeMap::new();
    digests(d, d, &mut got);
    let text: String = got.iter().map(|(p, h)| format!("{h}  {p}\n")).collect();
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/golden.sha256");
    if std::env::var_os("BIM2SCAN_BLESS").is_some() {
        std::fs::write(&golden, &text).unwrap();
        return;
    }
    let want = std::fs::read_to_string(&golden)
        .expect("tests/data/golden.sha256 (bless with BIM2SCAN_BLESS=1)");
    let want: BTreeMap<&str, &str> = want
        .lines()
        .filter_map(|l| l.split_once("  ").map(|(h, p)| (p, h)))
        .collect();
    let mut diffs = Vec::new();
    for (p, h) in &got {
        match want.get(p.as_str()) {
            Some(w) if w == h => {}
            Some(_) => diffs.push(format!("changed: {p}")),
            None => diffs.push(format!("new: {p}")),
        }
    }
    for p in want.keys() {
        if !got.contains_key(*p) {
            diffs.push(format!("missing: {p}"));
        }
    }
    assert!(
        diffs.is_empty(),
        "outputs differ from the digests:\n{}",
        diffs.join("\n")
    );
}
