//! Surveys in parts: a task's share of the scans, the part manifest each finished scan leaves
//! (`parts/scan_NNN.json`), the plan file that lets `survey merge` re-plan the run
//! (`parts/plan.json`), and the checks that decide whether a scan is already done.

use crate::error::{bail, invalid, Result};
use crate::manifest::{RegistrationError, ScanEntry};
use crate::{Overrides, Plan};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The folder of the part manifests inside a survey's output.
pub const PARTS_DIR: &str = "parts";

/// Which scans a task runs: those whose index ≡ `index` (mod `count`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct TaskShare {
    /// 0-based task index.
    pub index: u32,
    /// Number of tasks.
    pub count: u32,
}

impl TaskShare {
    /// True when station `i` is this task's.
    pub fn owns(&self, i: u32) -> bool {
        i % self.count == self.index
    }

    /// `--task K --tasks N`, or `--task auto` from the array job's environment (Slurm
    /// `SLURM_ARRAY_TASK_ID` − `SLURM_ARRAY_TASK_MIN` of `SLURM_ARRAY_TASK_COUNT`; Kubernetes
    /// Indexed Jobs `JOB_COMPLETION_INDEX`; AWS Batch `AWS_BATCH_JOB_ARRAY_INDEX` of
    /// `AWS_BATCH_JOB_ARRAY_SIZE`; `--tasks` gives the count where the engine does not).
    pub fn resolve(
        task: Option<&str>,
        tasks: Option<u32>,
        env: impl Fn(&str) -> Option<String>,
    ) -> Result<Option<TaskShare>> {
        let Some(task) = task else {
            if tasks.is_some() {
                bail!("a number of tasks needs the task (its 0-based index, or auto)");
            }
            return Ok(None);
        };
        let num = |name: &str| -> Result<Option<u32>> {
            env(name)
                .map(|v| {
                    v.trim()
                        .parse::<u32>()
                        .map_err(|_| invalid!("{name}={v} is not a task number"))
                })
                .transpose()
        };
        let (index, count) = if task.eq_ignore_ascii_case("auto") {
            if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
                let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
                let count = tasks.or(num("SLURM_ARRAY_TASK_COUNT")?);
                (id.checked_sub(min), count)
            } else if let Some(id) = num("JOB_COMPLETION_INDEX")? {
                (Some(id), tasks)
            } else if let Some(id) = num("AWS_BATCH_JOB_ARRAY_INDEX")? {
                (Some(id), tasks.or(num("AWS_BATCH_JOB_ARRAY_SIZE")?))
            } else {
                bail!(
                    "task auto found no array index: none of SLURM_ARRAY_TASK_ID, JOB_COMPLETION_INDEX, AWS_BATCH_JOB_ARRAY_INDEX is set (give the task's index and the number of tasks)"
                );
            }
        } else {
            let k = task.trim().parse::<u32>().map_err(|_| {
                invalid!("the task must be a task number (0-based) or auto, got '{task}'")
            })?;
            (Some(k), tasks)
        };
        let Some(count) = count else {
            bail!("the number of tasks is unknown: give it with the task");
        };
        let Some(index) = index.filter(|&i| i < count) else {
            bail!("task index out of range: tasks are 0..{count}");
        };
        if count == 0 {
            bail!("the number of tasks must be at least 1");
        }
        Ok(Some(TaskShare { index, count }))
    }
}

/// Which share of a survey's or data set's items a run makes, and whether it reuses finished
/// ones (`--task K|auto --tasks N --resume` on the command line).
#[derive(Debug, Default, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct TaskRequest {
    /// Run only this task's share (0-based; item i belongs to task i mod N), or `auto`: from
    /// SLURM_ARRAY_TASK_ID, JOB_COMPLETION_INDEX or AWS_BATCH_JOB_ARRAY_INDEX. Finish with
    /// `bim2scan survey merge OUT` (scans) or `bim2scan dataset merge DIR` (data sets).
    pub task: Option<String>,
    /// Number of tasks N of --task (auto: from SLURM_ARRAY_TASK_COUNT or
    /// AWS_BATCH_JOB_ARRAY_SIZE when not given).
    pub tasks: Option<u32>,
    /// Skip what is already done (valid part manifests and file checksums); redo the rest.
    pub resume: bool,
}

impl TaskRequest {
    /// The share this request says, from the process environment for `auto`.
    pub fn task_share(&self) -> Result<Option<TaskShare>> {
        TaskShare::resolve(self.task.as_deref(), self.tasks, |k| std::env::var(k).ok())
    }
    /// True when any of the flags is given.
    pub fn any(&self) -> bool {
        self != &TaskRequest::default()
    }
}

/// A scan file as a part manifest records it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PartFile {
    /// File name in the output folder.
    pub name: String,
    /// Size in bytes.
    pub bytes: u64,
    /// SHA-256.
    pub sha256: String,
}

/// `parts/scan_NNN.json`: everything the survey's manifest needs of one finished scan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PartManifest {
    /// The plan's checksum ([`plan_checksum`]): a part of another plan is not reused.
    pub plan_checksum: String,
    /// The manifest entry.
    pub entry: ScanEntry,
    /// The scan file.
    pub file: PartFile,
    /// Points per L1 class id.
    pub class_counts: BTreeMap<u16, u64>,
    /// Its registration error (realism full).
    pub registration: Option<RegistrationError>,
    /// Its warnings (an empty scan).
    pub warnings: Vec<String>,
    /// Its point spool (`parts/scan_NNN.points`), when the plan asks for the merged or
    /// per-class clouds and the run is in parts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spool: Option<PartFile>,
}

impl PartManifest {
    /// The path of station `index`'s part manifest under `out`.
    pub fn path(out: &Path, index: u32) -> PathBuf {
        out.join(PARTS_DIR).join(format!("scan_{index:03}.json"))
    }

    /// Reads a part manifest.
    pub fn read(path: &Path) -> Result<PartManifest> {
        let text = std::fs::read_to_string(path)?;
        serde_json::from_str(&text)
            .map_err(|e| invalid!("{}: not a part manifest: {e}", path.display()))
    }

    /// Writes it (atomically).
    pub fn write(&self, out: &Path) -> Result<()> {
        io::write_json(&Self::path(out, self.entry.index), self)?;
        Ok(())
    }

    /// The path of station `index`'s point spool under `out` (its exact points, for the
    /// merged and per-class clouds of a survey in parts).
    pub fn spool_path(out: &Path, index: u32) -> PathBuf {
        out.join(PARTS_DIR).join(format!("scan_{index:03}.points"))
    }

    /// Why station `index`'s part under `out` cannot be reused (Ok: it is whole). With
    /// `need_spool` (the plan asks for the merged or per-class clouds), its point spool must be
    /// whole too.
    pub fn check(
        out: &Path,
        index: u32,
        checksum: &str,
        need_spool: bool,
    ) -> std::result::Result<PartManifest, String> {
        let path = Self::path(out, index);
        if !path.exists() {
            return Err("missing (no part manifest)".into());
        }
        let part = Self::read(&path).map_err(|e| e.to_string())?;
        if part.plan_checksum != checksum {
            return Err("made by another plan (plan checksum differs)".into());
        }
        check_file(out, &part.file)?;
        match (&part.spool, need_spool) {
            (Some(spool), true) => check_file(out, spool)?,
            (None, true) => {
                return Err(
                    "no spool of its points for the merged or per-class clouds (scanned by a run that was neither a task nor resumed)"
                        .into(),
                )
            }
            (_, false) => {}
        }
        Ok(part)
    }
}

/// Why a file a part manifest records is not whole (Ok: its size and SHA-256 match).
fn check_file(out: &Path, f: &PartFile) -> std::result::Result<(), String> {
    let file = out.join(&f.name);
    let meta = std::fs::metadata(&file).map_err(|_| format!("{} is missing", f.name))?;
    if meta.len() != f.bytes {
        return Err(format!(
            "{} has {} bytes, its part manifest says {} (truncated or damaged)",
            f.name,
            meta.len(),
            f.bytes
        ));
    }
    let sha = io::sha256_file(&file).map_err(|e| e.to_string())?;
    if sha != f.sha256 {
        return Err(format!("{} does not match its SHA-256 (damaged)", f.name));
    }
    Ok(())
}

impl PartFile {
    /// Describes the complete file `name` under `out`.
    pub fn of(out: &Path, name: &str) -> Result<PartFile> {
        let file = out.join(name);
        Ok(PartFile {
            name: name.to_string(),
            bytes: std::fs::metadata(&file)?.len(),
            sha256: io::sha256_file(&file)?,
        })
    }
}

/// What a plan was resolved from: the survey file and the overrides as given, and the
/// working directory they are relative to.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PlanOrigin {
    /// The working directory of the run.
    pub cwd: PathBuf,
    /// The survey file, if any, as given.
    pub survey: Option<PathBuf>,
    /// The overrides as given (output folder, task, tasks and resume cleared).
    pub overrides: Overrides,
}

impl PlanOrigin {
    /// The origin of a run from the current directory.
    pub fn here(survey: Option<&Path>, o: &Overrides) -> PlanOrigin {
        PlanOrigin {
            cwd: std::env::current_dir().unwrap_or_default(),
            survey: survey.map(Path::to_owned),
            overrides: o.for_plan_file(),
        }
    }
    /// The survey and overrides to plan it again from the current directory: as given when it
    /// is the run's (so model paths read the same in labels.json and manifest.json), else
    /// with relative paths taken from the run's directory.
    pub fn replanned(&self) -> (Option<PathBuf>, Overrides) {
        if std::env::current_dir().ok().as_deref() == Some(self.cwd.as_path()) {
            return (self.survey.clone(), self.overrides.clone());
        }
        let at = |p: &Path| self.cwd.join(p);
        let mut o = self.overrides.clone();
        o.models = o.models.iter().map(|p| at(p)).collect();
        for p in [&mut o.taxonomy, &mut o.materials].into_iter().flatten() {
            *p = at(p);
        }
        (self.survey.as_deref().map(at), o)
    }
}

/// Checks every station's part before a merge and returns them by station index; the error
/// names each missing or damaged scan.
pub fn check_all(plan: &Plan) -> Result<BTreeMap<u32, PartManifest>> {
    let checksum = plan_checksum(plan)?;
    let mut parts = BTreeMap::new();
    let mut bad: Vec<String> = Vec::new();
    for s in &plan.stations {
        let i = s.station.index;
        match PartManifest::check(&plan.out, i, &checksum, plan.needs_points()) {
            Ok(p) => {
                parts.insert(i, p);
            }
            Err(why) => bad.push(format!("scan {i} ({}): {why}", s.station.name)),
        }
    }
    if !bad.is_empty() {
        bail!(
            "cannot merge {}: {} of {} scans are not whole:\n  {}\nrun the missing tasks again, resuming",
            plan.out.display(),
            bad.len(),
            plan.stations.len(),
            bad.join("\n  ")
        );
    }
    Ok(parts)
}

/// `parts/plan.json`: how the run was planned, so `survey merge OUT` can plan it again.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PlanFile {
    /// The survey file and overrides.
    pub origin: PlanOrigin,
    /// The plan's checksum.
    pub plan_checksum: String,
}

impl PlanFile {
    /// Path under `out`.
    pub fn path(out: &Path) -> PathBuf {
        out.join(PARTS_DIR).join("plan.json")
    }
    /// Writes it under `out` (atomically; every task writes the same bytes).
    pub fn write(&self, out: &Path) -> Result<()> {
        io::write_json(&Self::path(out), self)?;
        Ok(())
    }
    /// Reads `out`'s plan file.
    pub fn read(out: &Path) -> Result<PlanFile> {
        let path = Self::path(out);
        let text = std::fs::read_to_string(&path).map_err(|_| {
            invalid!(
                "{}: no plan file; is {} the output folder of a `bim2scan scan` run?",
                path.display(),
                out.display()
            )
        })?;
        serde_json::from_str(&text).map_err(|e| invalid!("{}: {e}", path.display()))
    }
}

impl Overrides {
    /// The same overrides with the output folder and the task settings cleared (what
    /// `parts/plan.json` stores).
    pub fn for_plan_file(&self) -> Overrides {
        let mut o = self.clone();
        // The output folder is where the plan file lies; `survey merge OUT` says it.
        o.out = None;
        o.share = TaskRequest::default();
        o
    }
}

/// SHA-256 of what decides a plan's scans: the serialized [`Plan`] (every setting, the
/// scanner, the taxonomy's classes and rules, the material table, the stations; only what
/// says where or how the run goes is skipped there) and the content of every model file.
/// An edited taxonomy, material table or scanner file between tasks changes it, so
/// `--resume` rescans.
pub fn plan_checksum(plan: &Plan) -> Result<String> {
    let mut h = Sha256::new();
    for m in &plan.models {
        h.update(io::sha256_file(&m.path)?.as_bytes());
    }
    let settings =
        serde_json::to_vec(plan).map_err(|e| invalid!("the plan does not serialise: {e}"))?;
    h.update(&settings);
    Ok(format!("{:x}", h.finalize()))
}

/// Completes the survey whose tasks wrote `out`: plans it again from `parts/plan.json`,
/// checks the plan's checksum and every scan's part (size, SHA-256), then writes the
/// survey-wide outputs exactly as a local run does. Scans nothing.
pub fn merge(out: &Path, progress: &mut dyn crate::Progress) -> Result<crate::Summary> {
    let pf = PlanFile::read(out)?;
    let (survey, mut o) = pf.origin.replanned();
    o.out = Some(out.to_owned());
    let mut plan = Plan::resolve(survey.as_deref(), &o)?;
    plan.merge_only = true;
    if plan_checksum(&plan)? != pf.plan_checksum {
        bail!(
            "cannot merge {}: the plan changed since its scans were made (a model file, the survey or a setting differs from {}); scan again",
            out.display(),
            PlanFile::path(out).display()
        );
    }
    crate::run(&plan, progress)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| {
            vars.iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        }
    }

    #[test]
    fn task_shares_from_flags_and_array_engines() {
        let none = env(&[]);
        assert_eq!(TaskShare::resolve(None, None, &none).unwrap(), None);
        let t = TaskShare::resolve(Some("1"), Some(3), &none)
            .unwrap()
            .unwrap();
        assert_eq!(t, TaskShare { index: 1, count: 3 });
        assert!(t.owns(4) && !t.owns(3));
        let slurm = env(&[
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_MIN", "4"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ]);
        assert_eq!(
            TaskShare::resolve(Some("auto"), None, &slurm).unwrap(),
            Some(TaskShare { index: 1, count: 3 })
        );
        let k8s = env(&[("JOB_COMPLETION_INDEX", "2")]);
        assert_eq!(
            TaskShare::resolve(Some("auto"), Some(4), &k8s).unwrap(),
            Some(TaskShare { index: 2, count: 4 })
        );
        let aws = env(&[
            ("AWS_BATCH_JOB_ARRAY_INDEX", "0"),
            ("AWS_BATCH_JOB_ARRAY_SIZE", "2"),
        ]);
        assert_eq!(
            TaskShare::resolve(Some("auto"), None, &aws).unwrap(),
            Some(TaskShare { index: 0, count: 2 })
        );
        for (task, tasks, vars, msg) in [
            (Some("auto"), None, &[][..], "found no array index"),
            (
                Some("auto"),
                None,
                &[("JOB_COMPLETION_INDEX", "2")][..],
                "the number of tasks is unknown",
            ),
            (Some("3"), Some(3), &[][..], "out of range"),
            (Some("x"), Some(3), &[][..], "task number"),
            (None, Some(3), &[][..], "needs the task"),
        ] {
            let e = TaskShare::resolve(task, tasks, env(vars))
                .unwrap_err()
                .to_string();
            assert!(e.contains(msg), "{e}");
        }
    }
}
