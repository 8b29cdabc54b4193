//! `cluster slurm|k8s`'s flags, into a [`cluster::Recipe`].

use std::path::PathBuf;

/// `bim2scan cluster …`.
#[derive(clap::Subcommand, Debug, Clone)]
pub enum ClusterCommand {
    /// Write DIR/submit.sh: `bash DIR/submit.sh` submits the survey (or the data set) as an
    /// sbatch array (one task per scan or plant, --resume on, a log per task) and the merge job
    /// (--dependency=afterok).
    Slurm(ClusterFlags),
    /// Write DIR/job.yaml (an Indexed Job, one index per task), DIR/merge.yaml (the merge Job)
    /// and DIR/submit.sh applying them with kubectl.
    K8s(ClusterFlags),
}

impl ClusterCommand {
    /// Writes the recipe; returns the path of its submit script.
    pub fn run(self) -> cluster::Result<PathBuf> {
        match self {
            ClusterCommand::Slurm(a) => cluster::slurm(&a.recipe()),
            ClusterCommand::K8s(a) => cluster::k8s(&a.recipe()),
        }
    }
}

/// What both recipes take.
#[derive(clap::Args, Debug, Clone)]
pub struct ClusterFlags {
    /// The survey file (TOML or HELIOS++ XML), or a data set folder prepared with
    /// `bim2scan dataset … --out DIR --prepare`.
    pub survey: PathBuf,
    /// Where the recipe goes.
    #[arg(long, default_value = "cluster")]
    pub out: PathBuf,
    /// Tasks (default: one per scan).
    #[arg(long)]
    pub tasks: Option<u32>,
    /// Slurm partition.
    #[arg(long)]
    pub partition: Option<String>,
    /// Cores per task (also the task's --threads).
    #[arg(long, default_value_t = 4)]
    pub cpus_per_task: u32,
    /// Time limit per task (Slurm `--time`, e.g. 01:00:00).
    #[arg(long, default_value = "01:00:00")]
    pub time: String,
    /// Memory per task (Slurm `--mem`, e.g. 8G).
    #[arg(long, default_value = "8G")]
    pub mem: String,
    /// Container image with bim2scan on the PATH (k8s).
    #[arg(long, default_value = "bim2scan:latest")]
    pub image: String,
    /// The bim2scan executable the jobs run (default: this one).
    #[arg(long)]
    pub bim2scan: Option<PathBuf>,
    /// Everything a survey file can also say (the tasks get the same options).
    #[command(flatten)]
    pub overrides: super::survey::ScanFlags,
}

impl ClusterFlags {
    /// The recipe these flags ask for.
    pub fn recipe(self) -> cluster::Recipe {
        cluster::Recipe {
            survey: self.survey,
            out: self.out,
            tasks: self.tasks,
            partition: self.partition,
            cpus_per_task: self.cpus_per_task,
            time: self.time,
            mem: self.mem,
            image: self.image,
            bim2scan: self.bim2scan,
            overrides: self.overrides.overrides(),
        }
    }
}
