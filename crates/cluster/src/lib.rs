//! Recipes for running a survey or a data set on a cluster: a Slurm submit script (an `sbatch`
//! array of `--task auto --resume` tasks plus the merge job that depends on them) and a
//! Kubernetes Indexed Job with its merge Job. We write scripts for existing schedulers; we
//! schedule nothing.
#![deny(missing_docs)]

use std::path::{Path, PathBuf};
use survey::{Overrides, Plan};

/// Errors of writing a recipe.
#[derive(Debug, thiserror::Error)]
pub enum ClusterError {
    /// The survey could not be planned.
    #[error(transparent)]
    Survey(#[from] survey::SurveyError),
    /// The data set's request could not be read.
    #[error(transparent)]
    Dataset(#[from] dataset::DatasetError),
    /// A recipe could not be written.
    #[error(transparent)]
    Io(#[from] io::IoError),
    /// A file system error.
    #[error(transparent)]
    Os(#[from] std::io::Error),
    /// An invalid setting, with what to do.
    #[error("{0}")]
    Invalid(String),
}

/// Result of this crate.
pub type Result<T, E = ClusterError> = std::result::Result<T, E>;

macro_rules! bail {
    ($($t:tt)*) => { return Err(ClusterError::Invalid(format!($($t)*))) };
}

/// What both recipes take: the survey or prepared data set, the scheduler's settings and the
/// overrides the tasks get.
#[derive(Debug, Clone)]
pub struct Recipe {
    /// The survey file (TOML or HELIOS++ XML), or a data set folder prepared with
    /// `bim2scan dataset … --out DIR --prepare`.
    pub survey: PathBuf,
    /// Where the recipe goes.
    pub out: PathBuf,
    /// Tasks (default: one per scan).
    pub tasks: Option<u32>,
    /// Slurm partition.
    pub partition: Option<String>,
    /// Cores per task (also the task's --threads).
    pub cpus_per_task: u32,
    /// Time limit per task (Slurm `--time`, e.g. 01:00:00).
    pub time: String,
    /// Memory per task (Slurm `--mem`, e.g. 8G).
    pub mem: String,
    /// Container image with bim2scan on the PATH (k8s).
    pub image: String,
    /// The bim2scan executable the jobs run (default: this one).
    pub bim2scan: Option<PathBuf>,
    /// Everything a survey file can also say (the tasks get the same options).
    pub overrides: Overrides,
}

/// What a recipe needs of the survey.
struct Job {
    /// The directory the jobs run in (where the recipe was made): survey and model paths as
    /// given resolve there, as in a local run.
    cwd: PathBuf,
    survey: String,
    out: PathBuf,
    tasks: u32,
    scans: usize,
    extra: Vec<String>,
    exe: String,
    /// A data set (one item per plant) rather than a survey (one per scan).
    dataset: bool,
}

/// The bim2scan the jobs run: `--bim2scan`, else this one.
fn executable(a: &Recipe) -> Result<String> {
    let p = match &a.bim2scan {
        Some(p) => std::path::absolute(p)?,
        None => std::env::current_exe()?,
    };
    Ok(p.display().to_string())
}

/// A shell word in single quotes.
fn quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c))
    {
        return s.to_string();
    }
    format!("'{}'", s.replace('\'', r"'\''"))
}

impl Job {
    fn of(a: &Recipe) -> Result<Job> {
        if a.survey.is_dir() {
            return Job::dataset(a);
        }
        if a.overrides.share.any() {
            bail!("the recipe sets each task's share and resume itself: give only the recipe's number of tasks");
        }
        let plan = Plan::resolve(Some(&a.survey), &a.overrides)?;
        let scans = plan.stations.len();
        let tasks = a.tasks.unwrap_or(scans as u32).clamp(1, scans as u32);
        let cwd = std::env::current_dir()?;
        let exe = executable(a)?;
        Ok(Job {
            survey: a.survey.display().to_string(),
            out: cwd.join(&plan.out),
            cwd,
            tasks,
            scans,
            extra: forwarded(&a.overrides),
            exe,
            dataset: false,
        })
    }

    /// A data set folder with its request (`dataset --prepare`): one task per plant.
    fn dataset(a: &Recipe) -> Result<Job> {
        let req = dataset::parts::read_request(&a.survey)?;
        let plants = match &req.inputs {
            dataset::Inputs::Generated { count, .. } => *count as usize,
            dataset::Inputs::Files { paths, .. } => paths.len(),
        };
        let cwd = std::env::current_dir()?;
        let exe = executable(a)?;
        Ok(Job {
            survey: String::new(),
            out: std::path::absolute(&a.survey)?,
            cwd,
            tasks: a
                .tasks
                .unwrap_or(plants as u32)
                .clamp(1, plants.max(1) as u32),
            scans: plants,
            extra: vec![],
            exe,
            dataset: true,
        })
    }

    /// What the array runs: scans or plants.
    fn items(&self) -> &'static str {
        if self.dataset {
            "plants"
        } else {
            "scans"
        }
    }

    /// The task's command line (one shell line).
    fn task_command(&self, exe: &str, threads: u32) -> String {
        let out = quote(&self.out.display().to_string());
        let mut w = if self.dataset {
            vec![quote(exe), "dataset".into(), "run".into(), out]
        } else {
            vec![
                quote(exe),
                "scan".into(),
                quote(&self.survey),
                "--out".into(),
                out,
            ]
        };
        w.extend([
            "--task".into(),
            "auto".into(),
            "--tasks".into(),
            self.tasks.to_string(),
            "--resume".into(),
            "--threads".into(),
            threads.to_string(),
        ]);
        w.extend(self.extra.iter().map(|s| quote(s)));
        w.join(" ")
    }

    fn merge_command(&self, exe: &str) -> String {
        let what = if self.dataset { "dataset" } else { "survey" };
        format!(
            "{} {what} merge {}",
            quote(exe),
            quote(&self.out.display().to_string())
        )
    }
}

/// The overrides given on the command line, as arguments for the tasks.
fn forwarded(o: &Overrides) -> Vec<String> {
    let mut v = Vec::new();
    let mut opt = |flag: &str, val: Option<String>| {
        if let Some(x) = val {
            v.push(flag.to_string());
            v.push(x);
        }
    };
    opt("--scanner", o.scanner.clone());
    opt("--resolution", o.resolution.clone());
    opt("--seed", o.seed.map(|s| s.to_string()));
    opt(
        "--realism",
        o.realism.map(|r| format!("{r:?}").to_ascii_lowercase()),
    );
    opt("--subrays", o.subrays.map(|s| s.to_string()));
    opt(
        "--taxonomy",
        o.taxonomy.as_ref().map(|p| p.display().to_string()),
    );
    opt(
        "--materials",
        o.materials.as_ref().map(|p| p.display().to_string()),
    );
    opt("--format", o.format.map(|f| f.extension().to_string()));
    if o.ideal {
        v.push("--ideal".into());
    }
    for m in &o.models {
        v.push("--model".into());
        v.push(m.display().to_string());
    }
    v
}

/// Writes the Slurm recipe; returns the script's path.
pub fn slurm(a: &Recipe) -> Result<PathBuf> {
    let j = Job::of(a)?;
    let logs = j.out.join("logs");
    let mut opts = format!(
        "--cpus-per-task={} --time={} --mem={}",
        a.cpus_per_task,
        quote(&a.time),
        quote(&a.mem)
    );
    if let Some(p) = &a.partition {
        opts.push_str(&format!(" --partition={}", quote(p)));
    }
    let script = format!(
        r#"#!/usr/bin/env bash
# Written by `bim2scan cluster slurm {input}`: {scans} {items} as a Slurm array of
# {tasks} tasks (item i in task i mod {tasks}), each with --resume so a resubmission redoes only
# missing or damaged {items}, then the merge once every task has succeeded.
# Run it with bash (again after a failure or a preemption: finished {items} are kept).
set -euo pipefail
BIM2SCAN=${{BIM2SCAN:-{exe}}}
cd {cwd}
mkdir -p {logs}
array=$(sbatch --parsable --job-name=bim2scan-scan --chdir={cwd} --array=0-{last} {opts} \
  --output={logs}/scan_%a.out --wrap="{task}")
array=${{array%%;*}}
merge=$(sbatch --parsable --job-name=bim2scan-merge --chdir={cwd} --dependency=afterok:$array \
  --cpus-per-task=1 --time={time} --mem=2G --output={logs}/merge.out --wrap="{merge}")
echo "submitted the array $array ({tasks} tasks) and the merge job $merge; logs in {logs}"
echo "$array $merge" > {logs}/jobs
"#,
        input = a.survey.display(),
        items = j.items(),
        scans = j.scans,
        tasks = j.tasks,
        exe = quote(&j.exe),
        cwd = quote(&j.cwd.display().to_string()),
        logs = quote(&logs.display().to_string()),
        last = j.tasks - 1,
        opts = opts,
        time = quote(&a.time),
        task = j
            .task_command("$BIM2SCAN", a.cpus_per_task)
            .replace('"', "\\\""),
        merge = j.merge_command("$BIM2SCAN").replace('"', "\\\""),
    );
    write_script(&a.out, "submit.sh", &script)
}

/// Writes the Kubernetes recipe; returns the submit script's path.
pub fn k8s(a: &Recipe) -> Result<PathBuf> {
    let j = Job::of(a)?;
    let args = |cmd: String| -> String {
        format!(
            "[\"/bin/sh\", \"-c\", {}]",
            serde_json::to_string(&format!(
                "cd {} && {cmd}",
                quote(&j.cwd.display().to_string())
            ))
            .expect("a string")
        )
    };
    let job = format!(
        "# Written by `bim2scan cluster k8s`: {scans} {items} as an Indexed Job of {tasks} completions;\n\
         # each pod runs its share (--task auto: JOB_COMPLETION_INDEX) with --resume. The inputs, the\n\
         # models and the output folder {out} must be on a volume mounted at the same path.\n\
         apiVersion: batch/v1\nkind: Job\nmetadata:\n  name: bim2scan-scan\nspec:\n  completions: {tasks}\n  parallelism: {tasks}\n  completionMode: Indexed\n  backoffLimitPerIndex: 2\n  template:\n    spec:\n      restartPolicy: Never\n      containers:\n      - name: scan\n        image: {image}\n        command: {cmd}\n        resources:\n          requests: {{cpu: \"{cpus}\", memory: \"{mem}\"}}\n",
        scans = j.scans,
        tasks = j.tasks,
        out = j.out.display(),
        items = j.items(),
        image = a.image,
        cmd = args(j.task_command("bim2scan", a.cpus_per_task)),
        cpus = a.cpus_per_task,
        mem = a.mem.replace('G', "Gi"),
    );
    let merge = format!(
        "# The merge Job: apply once bim2scan-scan is complete (submit.sh waits for it).\n\
         apiVersion: batch/v1\nkind: Job\nmetadata:\n  name: bim2scan-merge\nspec:\n  template:\n    spec:\n      restartPolicy: Never\n      containers:\n      - name: merge\n        image: {image}\n        command: {cmd}\n",
        image = a.image,
        cmd = args(j.merge_command("bim2scan")),
    );
    write_script(&a.out, "job.yaml", &job)?;
    write_script(&a.out, "merge.yaml", &merge)?;
    let dir = quote(&std::path::absolute(&a.out)?.display().to_string());
    let submit = format!(
        "#!/usr/bin/env bash\n# Written by `bim2scan cluster k8s`: the Indexed Job, then the merge Job once it completes.\nset -euo pipefail\nkubectl apply -f {dir}/job.yaml\nkubectl wait --for=condition=complete --timeout=24h job/bim2scan-scan\nkubectl apply -f {dir}/merge.yaml\n"
    );
    write_script(&a.out, "submit.sh", &submit)
}

fn write_script(dir: &Path, name: &str, text: &str) -> Result<PathBuf> {
    let p = dir.join(name);
    io::write_atomic(&p, text.as_bytes())?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        if name.ends_with(".sh") {
            std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755))?;
        }
    }
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_are_quoted_for_the_shell() {
        assert_eq!(quote("plant.survey.toml"), "plant.survey.toml");
        assert_eq!(quote("my plant's.toml"), r"'my plant'\''s.toml'");
        assert_eq!(quote(""), "''");
    }
}
