//! A survey run as tasks (`scan --task K --tasks N`, `--task auto` from Slurm's environment)
//! and merged (`survey merge`) is byte-identical to a local run; `--resume` redoes only missing
//! or damaged scans; a merge names the scans that are not whole.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

fn bim2scan(dir: &Path, args: &[&str], env: &[(&str, &str)]) -> std::process::Output {
    let out = Command::new(env!("CARGO_BIN_EXE_bim2scan"))
        .current_dir(dir)
        .args(args)
        .envs(env.iter().copied())
        .output()
        .unwrap();
    out
}

fn ok(dir: &Path, args: &[&str], env: &[(&str, &str)]) -> String {
    let o = bim2scan(dir, args, env);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// Every file under `root`, relative path → bytes.
fn tree(root: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![root.to_owned()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(root).unwrap().to_string_lossy().to_string();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

fn assert_same(a: &Path, b: &Path) {
    let (ta, tb) = (tree(a), tree(b));
    assert_eq!(ta.keys().collect::<Vec<_>>(), tb.keys().collect::<Vec<_>>());
    for (k, v) in &ta {
        assert!(v == &tb[k], "{k} differs");
    }
}

#[test]
fn tasks_merge_and_resume_equal_a_local_run() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    ok(
        dir,
        &[
            "generate",
            "plant",
            "--size",
            "small",
            "--seed",
            "3",
            "--positions",
            "6",
            "--resolution",
            "1/32",
            "--out",
            "plant.ifc",
        ],
        &[],
    );
    ok(dir, &["scan", "plant.survey.toml", "--out", "local"], &[]);
    // Three tasks, the second from Slurm's array environment (ids 4..6).
    ok(
        dir,
        &[
            "scan",
            "plant.survey.toml",
            "--out",
            "tasks",
            "--task",
            "0",
            "--tasks",
            "3",
        ],
        &[],
    );
    let slurm = [
        ("SLURM_ARRAY_TASK_ID", "5"),
        ("SLURM_ARRAY_TASK_MIN", "4"),
        ("SLURM_ARRAY_TASK_COUNT", "3"),
    ];
    ok(
        dir,
        &[
            "scan",
            "plant.survey.toml",
            "--out",
            "tasks",
            "--task",
            "auto",
        ],
        &slurm,
    );
    // Before the last task: the merge names what is missing.
    let o = bim2scan(dir, &["survey", "merge", "tasks"], &[]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success()
            && e.contains("2 of 6 scans")
            && e.contains("scan 2 (")
            && e.contains("scan 5 ("),
        "{e}"
    );
    ok(
        dir,
        &[
            "scan",
            "plant.survey.toml",
            "--out",
            "tasks",
            "--task",
            "2",
            "--tasks",
            "3",
        ],
        &[],
    );
    let tasks = dir.join("tasks");
    // A task writes its scans and parts, no manifest.
    assert!(!tasks.join("manifest.json").exists());
    ok(dir, &["survey", "merge", "tasks"], &[]);
    assert_same(&dir.join("local"), &tasks);

    // A truncated scan: the merge names it; --resume redoes only it.
    let f = tasks.join("scan_004.las");
    let len = std::fs::metadata(&f).unwrap().len();
    std::fs::OpenOptions::new()
        .write(true)
        .open(&f)
        .unwrap()
        .set_len(len / 2)
        .unwrap();
    let o = bim2scan(dir, &["survey", "merge", "tasks"], &[]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("scan_004.las") && e.contains("truncated"),
        "{e}"
    );
    let log = ok(
        dir,
        &[
            "scan",
            "plant.survey.toml",
            "--out",
            "tasks",
            "--task",
            "1",
            "--tasks",
            "3",
            "--resume",
        ],
        &[],
    );
    assert!(
        log.contains("scan_001.las, checksum valid") && log.contains("scanning again"),
        "{log}"
    );
    assert_eq!(log.matches("points of").count(), 1, "{log}");
    ok(dir, &["survey", "merge", "tasks"], &[]);
    assert_same(&dir.join("local"), &tasks);

    // A local --resume after losing a part manifest rescans that scan only, and removes what
    // a killed process left of it (its temporary files).
    std::fs::remove_file(tasks.join("parts/scan_002.json")).unwrap();
    std::fs::write(tasks.join(".scan_002.las.4000000.tmp"), b"killed").unwrap();
    let log = ok(
        dir,
        &["scan", "plant.survey.toml", "--out", "tasks", "--resume"],
        &[],
    );
    assert_eq!(log.matches("points of").count(), 1, "{log}");
    assert_same(&dir.join("local"), &tasks);

    // Another plan's parts are not reused, nor are parts made without panoramas when they
    // are asked for.
    let other = [
        "scan",
        "plant.survey.toml",
        "--out",
        "tasks",
        "--resume",
        "--seed",
        "9",
    ];
    let log = ok(dir, &other, &[]);
    assert_eq!(log.matches("points of").count(), 6, "{log}");
    let log = ok(dir, &[&other[..], &["--pictures"]].concat(), &[]);
    assert_eq!(log.matches("points of").count(), 6, "{log}");
    assert!(tasks.join("scan_005.panorama_l2.png").is_file());
}

#[test]
fn an_edited_taxonomy_or_material_table_between_tasks_is_scanned_again() {
    // The resume checksum is the serialized plan plus the models' contents: the taxonomy
    // and the material table enter it by content, not by path.
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    let gen = ["generate", "plant", "--size", "small", "--positions", "2"];
    ok(
        dir,
        &[&gen[..], &["--resolution", "1/32", "--out", "plant.ifc"]].concat(),
        &[],
    );
    let tax = bim2scan(dir, &["classify", "--print-default", "plant.ifc"], &[]);
    assert!(tax.status.success());
    std::fs::write(dir.join("tax.toml"), &tax.stdout).unwrap();
    let mat = bim2scan(dir, &["materials", "--print-default"], &[]);
    assert!(mat.status.success());
    std::fs::write(dir.join("mat.toml"), &mat.stdout).unwrap();
    let task = |k: &str, resume: bool| {
        let mut a = vec!["scan", "plant.survey.toml", "--out", "out", "--task", k];
        a.extend([
            "--tasks",
            "2",
            "--taxonomy",
            "tax.toml",
            "--materials",
            "mat.toml",
        ]);
        if resume {
            a.push("--resume");
        }
        ok(dir, &a, &[]).matches("points of").count()
    };
    assert_eq!(task("0", false), 1);
    assert_eq!(task("0", true), 0, "an unchanged plan reuses the scan");
    // A class colour edited in place (same path): the plan is another one.
    let text = String::from_utf8(tax.stdout).unwrap();
    let edited = text.replacen("color = \"#9e9e9e\"", "color = \"#123456\"", 1);
    assert_ne!(
        edited, text,
        "the default taxonomy has the colour this test edits"
    );
    std::fs::write(dir.join("tax.toml"), edited).unwrap();
    assert_eq!(task("0", true), 1, "an edited taxonomy rescans");
    assert_eq!(task("0", true), 0);
    // The same for a material's reflectance.
    let text = String::from_utf8(mat.stdout).unwrap();
    let edited = text.replacen("reflectance = 0.8", "reflectance = 0.7", 1);
    assert_ne!(edited, text);
    std::fs::write(dir.join("mat.toml"), edited).unwrap();
    assert_eq!(task("0", true), 1, "an edited material table rescans");
    // The other task, then the merge, with the edited files: consistent.
    assert_eq!(task("1", false), 1);
    ok(dir, &["survey", "merge", "out"], &[]);
    assert!(dir.join("out/manifest.json").is_file());
}

/// Every file of `a` outside `parts/` is in `b` with the same bytes, and the other way round.
fn assert_same_outputs(a: &Path, b: &Path) {
    let outputs = |p: &Path| {
        let mut t = tree(p);
        t.retain(|k, _| !k.starts_with("parts"));
        t
    };
    let (ta, tb) = (outputs(a), outputs(b));
    assert_eq!(ta.keys().collect::<Vec<_>>(), tb.keys().collect::<Vec<_>>());
    for (k, v) in &ta {
        assert!(v == &tb[k], "{k} differs");
    }
}

#[test]
fn merged_and_per_class_clouds_from_parts_equal_a_local_run() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    ok(
        dir,
        &[
            "generate",
            "plant",
            "--size",
            "small",
            "--seed",
            "5",
            "--positions",
            "4",
            "--resolution",
            "1/32",
            "--out",
            "plant.ifc",
        ],
        &[],
    );
    // Voxel (pre-filtered per scan in the spools), min-distance with a per-class split, a
    // plain merged cloud in another format.
    let cases: [&[&str]; 3] = [
        &["--subsample-voxel", "0.05"],
        &[
            "--subsample-min-distance",
            "0.04",
            "--split-level",
            "2",
            "--format",
            "ply",
        ],
        &["--merged", "--format", "e57"],
    ];
    for (n, flags) in cases.iter().enumerate() {
        let run = |out: &str, extra: &[&str]| {
            let mut args = vec!["scan", "plant.survey.toml", "--out", out];
            args.extend_from_slice(flags);
            args.extend_from_slice(extra);
            ok(dir, &args, &[])
        };
        let (local, tasks, resumed) = (format!("l{n}"), format!("t{n}"), format!("r{n}"));
        run(&local, &[]);
        // As two tasks and a merge.
        for k in ["0", "1"] {
            run(&tasks, &["--task", k, "--tasks", "2"]);
        }
        assert!(!dir.join(&tasks).join("manifest.json").exists());
        ok(dir, &["survey", "merge", &tasks], &[]);
        assert_same_outputs(&dir.join(&local), &dir.join(&tasks));
        // Half the scans as a task, the rest by a local --resume, which makes the clouds.
        run(&resumed, &["--task", "1", "--tasks", "2"]);
        let log = run(&resumed, &["--resume"]);
        assert_eq!(log.matches("points of").count(), 2, "{log}");
        assert_same_outputs(&dir.join(&local), &dir.join(&resumed));
    }
    // A damaged spool is named by the merge.
    let spool = dir.join("t0/parts/scan_002.points");
    let len = std::fs::metadata(&spool).unwrap().len();
    std::fs::OpenOptions::new()
        .write(true)
        .open(&spool)
        .unwrap()
        .set_len(len - 70)
        .unwrap();
    let o = bim2scan(dir, &["survey", "merge", "t0"], &[]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("scan 2") && e.contains("scan_002.points"),
        "{e}"
    );
    // A local run without --resume keeps no spools; resuming it with the clouds asked
    // scans again the scans that have none.
    run_plain_then_resume(dir);
}

/// A plain local run with a merged cloud, interrupted after the fact (its merged cloud and
/// manifest removed), resumed: every scan is scanned again since none has a spool.
fn run_plain_then_resume(dir: &Path) {
    let args = [
        "scan",
        "plant.survey.toml",
        "--out",
        "p",
        "--subsample-voxel",
        "0.05",
    ];
    ok(dir, &args, &[]);
    assert!(!dir.join("p/parts/scan_000.points").exists());
    let mut resume = args.to_vec();
    resume.push("--resume");
    let log = ok(dir, &resume, &[]);
    assert_eq!(log.matches("points of").count(), 4, "{log}");
    assert!(log.contains("no spool of its points"), "{log}");
    assert_same_outputs(&dir.join("l0"), &dir.join("p"));
}

#[test]
fn cluster_recipes_name_the_array_the_merge_and_resume() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    ok(
        dir,
        &[
            "generate",
            "plant",
            "--size",
            "small",
            "--seed",
            "3",
            "--positions",
            "5",
            "--out",
            "plant.ifc",
        ],
        &[],
    );
    let o = bim2scan(
        dir,
        &[
            "cluster",
            "slurm",
            "plant.survey.toml",
            "--out",
            "recipe",
            "--partition",
            "cpu",
            "--resolution",
            "1/32",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout)
        .trim()
        .ends_with("recipe/submit.sh"));
    let s = std::fs::read_to_string(dir.join("recipe/submit.sh")).unwrap();
    for want in [
        "--array=0-4",
        "--task auto --tasks 5 --resume",
        "--dependency=afterok:$array",
        "survey merge",
        "--partition=cpu",
        "--resolution 1/32",
        "--output=",
    ] {
        assert!(s.contains(want), "{want} not in\n{s}");
    }
    // The script is valid bash.
    assert!(Command::new("bash")
        .arg("-n")
        .arg(dir.join("recipe/submit.sh"))
        .status()
        .unwrap()
        .success());
    ok(
        dir,
        &[
            "cluster",
            "k8s",
            "plant.survey.toml",
            "--out",
            "k8s",
            "--tasks",
            "2",
        ],
        &[],
    );
    let job = std::fs::read_to_string(dir.join("k8s/job.yaml")).unwrap();
    for want in [
        "completionMode: Indexed",
        "completions: 2",
        "--task auto --tasks 2 --resume",
    ] {
        assert!(job.contains(want), "{want} not in\n{job}");
    }
    assert!(std::fs::read_to_string(dir.join("k8s/merge.yaml"))
        .unwrap()
        .contains("survey merge"));
    // A data set of 4 s3dis plants prepared in folder `out`, with `extra` options: its
    // recorded request.
    let prepare = |out: &str, extra: &[&str]| {
        let mut a = vec![
            "dataset", "--layout", "s3dis", "--plants", "4", "--out", out,
        ];
        a.extend(extra);
        a.push("--prepare");
        ok(dir, &a, &[]);
        let path = dir.join(out).join("parts/request.json");
        serde_json::from_slice::<serde_json::Value>(&std::fs::read(path).unwrap()).unwrap()
    };
    // A data set prepared in a folder: one task per plant, `dataset run` and `dataset merge`.
    prepare("data", &[]);
    // The split seed is its own: the same plants (seeds from --seed) split another way.
    let req = prepare("data2", &["--seed", "3", "--split-seed", "8"]);
    assert_eq!(req["split_seed"], 8, "{req}");
    assert_eq!(req["inputs"]["generated"]["seed"], 3, "{req}");
    ok(dir, &["cluster", "slurm", "data", "--out", "drecipe"], &[]);
    let s = std::fs::read_to_string(dir.join("drecipe/submit.sh")).unwrap();
    for want in [
        "--array=0-3",
        "dataset run",
        "--task auto --tasks 4 --resume",
        "dataset merge",
    ] {
        assert!(s.contains(want), "{want} not in\n{s}");
    }
    // Options the recipe sets itself are refused.
    let o = bim2scan(
        dir,
        &["cluster", "slurm", "plant.survey.toml", "--task", "1"],
        &[],
    );
    assert!(!o.status.success());
}
