//! Tidy checks (after rust-analyzer's): the architecture document and the code agree.
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Crate directory names of the workspace members, from the root Cargo.toml.
fn members() -> Vec<String> {
    let text = std::fs::read_to_string(root().join("Cargo.toml")).unwrap();
    let line = text
        .lines()
        .find(|l| l.trim_start().starts_with("members"))
        .expect("a members line");
    line.split('"')
        .filter(|s| s.starts_with("crates/"))
        .map(|s| s.trim_start_matches("crates/").to_string())
        .collect()
}

#[test]
fn every_workspace_member_has_an_architecture_invariant() {
    let doc = std::fs::read_to_string(root().join("ARCHITECTURE.md")).unwrap();
    let section = doc
        .split("## Architecture invariants")
        .nth(1)
        .and_then(|s| s.split("\n## ").next())
        .expect("ARCHITECTURE.md has an 'Architecture invariants' section");
    let ms = members();
    assert!(ms.len() >= 10, "members: {ms:?}");
    for m in &ms {
        assert!(
            section.contains(&format!("- `{m}`:")),
            "crate {m} has no '- `{m}`: …' invariant line in ARCHITECTURE.md"
        );
        assert!(doc.contains(&format!("| `{m}` |")), "crate {m} is missing from the crate table");
    }
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn the_survey_library_does_not_print() {
    let mut files = vec![];
    rust_files(&root().join("crates/survey/src"), &mut files);
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        for (i, l) in text.lines().enumerate() {
            for m in ["println!", "eprintln!", "print!(", "eprint!("] {
                assert!(
                    !l.contains(m) || l.trim_start().starts_with("//"),
                    "{}:{}: the survey library reports through Progress, not {m}",
                    f.display(),
                    i + 1
                );
            }
        }
    }
}

#[test]
fn the_binary_stays_thin() {
    let mut files = vec![];
    rust_files(&root().join("crates/cli/src"), &mut files);
    let lines: usize = files
        .iter()
        .map(|f| std::fs::read_to_string(f).unwrap().lines().count())
        .sum();
    // The engine lives in the library crates; the binary parses, calls and prints.
    assert!(lines <= 1700, "crates/cli/src has {lines} lines");
}
