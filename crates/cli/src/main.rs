//! `bim2scan`: the command-line front end. Thin: parses arguments and calls the library crates.

// Doc comments of argument structs are the terminal help text (`<stem>`, `[,HEADING]`).
#![allow(rustdoc::invalid_html_tags, rustdoc::broken_intra_doc_links)]

mod args;
mod bench;
mod calibrate;
mod classify;
mod convert;
mod dataset;
mod demo;
mod eval;
mod generate;
mod inspect;
mod materials;
mod scan;
mod scanners;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Labelled terrestrial laser scans from BIM/CAD models.
#[derive(Parser)]
#[command(name = "bim2scan", version, about, long_about = None)]
struct Cli {
    /// Worker threads (default: all cores; RAYON_NUM_THREADS is honoured).
    #[arg(long, global = true)]
    threads: Option<usize>,
    #[command(subcommand)]
    cmd: Cmd,
}

// Parsed once per run: the size of the largest variant does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum Cmd {
    /// Simulate a survey: scan a model from one or more positions.
    Scan(args::survey::ScanArgs),
    /// List scanner presets or show one with its derived grid.
    Scanners(scanners::ScannersArgs),
    /// Run the whole job on a built-in scene (no files needed).
    Demo(demo::DemoArgs),
    /// Per-class table of a model (counts, triangles, area, skipped elements); --elements writes JSON.
    Inspect(inspect::InspectArgs),
    /// Classify a model's elements with the taxonomy (counts, unmatched patterns, --explain GUID).
    Classify(classify::ClassifyArgs),
    /// Generate a synthetic process plant (IFC4) and its survey: `generate plant --size small --out plant.ifc`.
    Generate(args::generate::GenerateArgs),
    /// Evaluate clouds: density, distance to model, coverage, class split, pipe sections; report.html.
    Eval(args::eval::EvalArgs),
    /// Write the triangulated, labelled scene as a mesh (.ply, .obj, .glb).
    Convert(convert::ConvertArgs),
    /// Survey outputs: `survey merge OUT` completes a survey run as tasks (--task K --tasks N).
    #[command(subcommand)]
    Survey(args::survey::SurveyCommand),
    /// Cluster recipes: `cluster slurm SURVEY` writes submit.sh (sbatch array + merge), `cluster k8s` an Indexed Job.
    #[command(subcommand)]
    Cluster(args::cluster::ClusterCommand),
    /// Scan many plants into a data set (Pointcept, S3DIS or Semantic3D layout).
    Dataset(args::dataset::DatasetArgs),
    /// One self-contained HTML page showing labelled clouds (and the model) in the browser.
    View(args::view::ViewFlags),
    /// Calibrate a scanner from real scans: steps, noise, intensity, dropouts, mixed pixels → a scanner file.
    Calibrate(args::calibrate::CalibrateArgs),
    /// Measure scene build and ray casting speed.
    Bench(bench::BenchArgs),
    /// Surface materials (reflectance, specular, transmission): the table and a model's assignment.
    Materials(materials::MaterialsArgs),
}

fn main() -> ExitCode {
    // Behave like other Unix tools when the reader of stdout goes away (`bim2scan … | head`):
    // exit quietly instead of panicking on a broken pipe.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    if let Some(n) = cli.threads {
        if n == 0 {
            eprintln!("error: --threads must be at least 1");
            return ExitCode::from(2);
        }
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global();
    }
    let r = match cli.cmd {
        Cmd::Scan(a) => scan::run(a),
        Cmd::Scanners(a) => scanners::run(a),
        Cmd::Demo(a) => demo::run(a),
        Cmd::Bench(a) => bench::run(a),
        Cmd::Calibrate(a) => calibrate::run(a),
        Cmd::Convert(a) => convert::run(a),
        Cmd::Eval(a) => eval::run(a),
        Cmd::Dataset(a) => dataset::run(a),
        Cmd::Survey(c) => scan::survey(c),
        Cmd::Cluster(c) => c
            .run()
            .map(|p| println!("{}", p.display()))
            .map_err(Into::into),
        Cmd::View(a) => view::run(&a.request())
            .map(|s| println!("{}", s.describe()))
            .map_err(Into::into),
        Cmd::Generate(a) => generate::run(a),
        Cmd::Classify(a) => classify::run(a),
        Cmd::Inspect(a) => inspect::run(a),
        Cmd::Materials(a) => materials::run(a),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let interrupted = e
                .downcast_ref::<sim::SimError>()
                .is_some_and(|s| matches!(s, sim::SimError::Interrupted))
                || e.downcast_ref::<survey::SurveyError>()
                    .is_some_and(|s| s.is_interrupted())
                || e.downcast_ref::<::dataset::DatasetError>()
                    .is_some_and(|s| s.is_interrupted());
            if interrupted {
                eprintln!("interrupted: unfinished files were removed");
                return ExitCode::from(130);
            }
            eprintln!("error: {}", message(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes, each said once (library errors already name their source).
fn message(e: &anyhow::Error) -> String {
    e.chain()
        .map(|c| c.to_string())
        .fold(String::new(), |out, s| match () {
            _ if out.contains(&s) => out,
            _ if out.is_empty() => s,
            _ => out + ": " + &s,
        })
}
