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
    // `args/` only declares flags and converts them into the libraries' requests; the rest
    // of the binary parses, calls and prints. The engine lives in the library crates.
    let args = root().join("crates/cli/src/args");
    let lines: usize = files
        .iter()
        .filter(|f| !f.starts_with(&args))
        .map(|f| std::fs::read_to_string(f).unwrap().lines().count())
        .sum();
    assert!(
        lines <= 1500,
        "crates/cli/src (without args/) has {lines} lines"
    );
}

#[test]
fn only_the_binary_knows_the_command_line() {
    // Libraries take typed requests and name what is wrong in their own terms; clap (and with
    // it flag syntax) is the binary's alone.
    let ms = members();
    for m in ms.iter().filter(|m| m.as_str() != "cli") {
        let toml =
            std::fs::read_to_string(root().join("crates").join(m).join("Cargo.toml")).unwrap();
        assert!(
            !toml.lines().any(|l| l.trim_start().starts_with("clap")),
            "crate {m} depends on clap: argument structs belong to crates/cli/src/args"
        );
    }
    let python = std::fs::read_to_string(root().join("python/Cargo.toml")).unwrap();
    assert!(!python.lines().any(|l| l.trim_start().starts_with("clap")));
}

/// The line after the item that starts at `i` (its attributes skipped): the line after its
/// `;`, or after the `}` at its indentation that closes it.
fn item_end(lines: &[&str], mut i: usize) -> usize {
    while i < lines.len() && lines[i].trim_start().starts_with("#[") {
        i += 1;
    }
    let Some(first) = lines.get(i) else {
        return i;
    };
    if first.trim_end().ends_with(';') {
        return i + 1;
    }
    let indent = first.len() - first.trim_start().len();
    let close = format!("{}}}", " ".repeat(indent));
    let mut j = i + 1;
    while j < lines.len() && lines[j].trim_end() != close {
        j += 1;
    }
    j + 1
}

/// Lengths of every function of a source file but those inside `#[cfg(test)]` items (test
/// modules anywhere in the file, test-only functions): a `fn` line and the `}` at its
/// indentation that closes it.
fn function_lengths(text: &str) -> Vec<(String, usize, usize)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = vec![];
    let mut i = 0;
    while i < lines.len() {
        let l = lines[i];
        let t = l.trim_start();
        if t.starts_with("#[cfg(test)]") {
            i = item_end(&lines, i + 1);
            continue;
        }
        let t = t
            .strip_prefix("pub(crate) ")
            .or_else(|| t.strip_prefix("pub(super) "))
            .or_else(|| t.strip_prefix("pub "))
            .unwrap_or(t);
        let t = t.strip_prefix("const ").unwrap_or(t);
        let t = t.strip_prefix("unsafe ").unwrap_or(t);
        if let Some(rest) = t.strip_prefix("fn ") {
            if !l.trim_end().ends_with(';') {
                let name: String = rest
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                let end = item_end(&lines, i);
                out.push((name, i + 1, end - i));
                i = end;
                continue;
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
    // A test module in the middle of the file hides nothing after it; test-only items
    // (functions, `mod tests;` declarations) are skipped wherever they are.
    let text = "fn a() {\n    x();\n}\n#[cfg(test)]\nmod tests {\n    fn t() {\n    }\n}\n\npub fn b(\n    y: u8,\n) {\n    if y > 0 {\n    }\n}\n#[cfg(test)]\nmod more;\nimpl S {\n    pub(crate) fn m(&self) {\n        z();\n    }\n    #[cfg(test)]\n    #[allow(dead_code)]\n    fn only_for_tests() {\n    }\n}\n#[cfg(test)]\nfn c() {\n}\nunsafe fn d() {\n}\n";
    let got = function_lengths(text);
    let want = [("a", 1, 3), ("b", 10, 6), ("m", 19, 3), ("d", 30, 2)];
    let want: Vec<_> = want
        .iter()
        .map(|&(n, l, k)| (n.to_string(), l, k))
        .collect();
    assert_eq!(got, want);
}
