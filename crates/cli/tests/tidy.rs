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
        assert!(
            doc.contains(&format!("| `{m}` |")),
            "crate {m} is missing from the crate table"
        );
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
    assert!(lines <= 1500, "crates/cli/src has {lines} lines");
}

/// Lengths of the functions of a source file outside `#[cfg(test)]` modules: a `fn` line and
/// the `}` at its indentation that closes it.
fn function_lengths(text: &str) -> Vec<(String, usize, usize)> {
    let lines: Vec<&str> = text.lines().collect();
    let end = lines
        .iter()
        .position(|l| l.starts_with("#[cfg(test)]"))
        .unwrap_or(lines.len());
    let mut out = vec![];
    let mut i = 0;
    while i < end {
        let l = lines[i];
        let t = l.trim_start();
        let indent = l.len() - t.len();
        let t = t
            .strip_prefix("pub(crate) ")
            .or_else(|| t.strip_prefix("pub "))
            .unwrap_or(t);
        let t = t.strip_prefix("const ").unwrap_or(t);
        if let Some(rest) = t.strip_prefix("fn ") {
            if !l.trim_end().ends_with(';') {
                let name: String = rest
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                let close = format!("{}}}", " ".repeat(indent));
                let mut j = i + 1;
                while j < end && lines[j].trim_end() != close {
                    j += 1;
                }
                out.push((name, i + 1, j - i + 1));
                i = j;
            }
        }
        i += 1;
    }
    out
}

#[test]
fn no_function_is_longer_than_150_lines() {
    let mut files = vec![];
    for e in std::fs::read_dir(root().join("crates")).unwrap().flatten() {
        rust_files(&e.path().join("src"), &mut files);
    }
    files.retain(|f| !f.to_string_lossy().ends_with("tests.rs"));
    assert!(files.len() > 50, "{} source files", files.len());
    let mut long = vec![];
    for f in &files {
        for (name, line, n) in function_lengths(&std::fs::read_to_string(f).unwrap()) {
            if n > 150 {
                long.push(format!("{}:{line}: fn {name} has {n} lines", f.display()));
            }
        }
    }
    assert!(
        long.is_empty(),
        "split these into named steps:\n{}",
        long.join("\n")
    );
}

#[test]
fn function_lengths_are_measured() {
    let text = "fn a() {\n    x();\n}\n\npub fn b(\n    y: u8,\n) {\n    if y > 0 {\n    }\n}\n#[cfg(test)]\nfn c() {\n}\n";
    let got = function_lengths(text);
    assert_eq!(got, vec![("a".to_string(), 1, 3), ("b".to_string(), 5, 6)]);
}
