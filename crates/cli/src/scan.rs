//! `bim2scan scan`: resolve the plan from a survey file and the command line, run it with a
//! progress bar and Ctrl-C handling, print the summary.

use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// Runs `scan`.
pub fn run(a: crate::args::survey::ScanArgs) -> Result<()> {
    let plan = survey::Plan::resolve(a.survey.as_deref(), &a.flags.overrides())?;
    for w in &plan.warnings {
        eprintln!("{w}");
    }
    let summary = survey::run(&plan, &mut Terminal::new())?;
    if plan.export_helios.is_none() {
        print_summary(&summary);
    }
    Ok(())
}

/// Runs `survey merge`.
pub fn survey(c: crate::args::survey::SurveyCommand) -> Result<()> {
    let crate::args::survey::SurveyCommand::Merge { out } = c;
    print_summary(&survey::merge(&out, &mut Terminal::new())?);
    Ok(())
}

/// Progress on the terminal: messages on stderr, a bar per scan ("scan k/N") with the survey's
/// ETA, each scan's result when it ends, Ctrl-C as the cancel flag.
pub struct Terminal {
    bar: Mutex<Option<ProgressBar>>,
    cancel: Arc<AtomicBool>,
    /// When the first scan started.
    survey: Mutex<Option<std::time::Instant>>,
}

impl Terminal {
    /// A terminal reporter; installs the Ctrl-C handler (a second Ctrl-C exits at once).
    pub fn new() -> Self {
        Terminal {
            bar: Mutex::new(None),
            cancel: install_ctrlc(),
            survey: Mutex::new(None),
        }
    }
}

impl survey::Progress for Terminal {
    fn info(&self, text: &str) {
        eprintln!("{text}");
    }
    fn warning(&self, text: &str) {
        eprintln!("warning: {text}");
    }
    fn scan_started(&self, s: &survey::ScanStart) {
        let t0 = *self
            .survey
            .lock()
            .expect("survey lock")
            .get_or_insert_with(std::time::Instant::now);
        // The survey's ETA from its mean rate so far (none before the first scan ends).
        let eta = (s.pulses_before > 0).then(|| {
            let rate = s.pulses_before as f64 / t0.elapsed().as_secs_f64().max(1e-9);
            (s.survey_pulses - s.pulses_before) as f64 / rate
        });
        let pb = ProgressBar::new(s.pulses);
        pb.set_style(
            ProgressStyle::with_template(
                "{prefix} [{bar:30}] {percent}% {human_pos}/{human_len} pulses {per_sec} ETA {eta} {msg}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        pb.set_prefix(format!("scan {}/{} {}", s.number, s.of, s.name));
        if let Some(e) = eta {
            pb.set_message(format!("(survey ETA {:.0} s)", e));
        }
        *self.bar.lock().expect("progress bar lock") = Some(pb);
    }
    fn pulses_done(&self, n: u64) {
        if let Some(pb) = self.bar.lock().expect("progress bar lock").as_ref() {
            pb.inc(n);
        }
    }
    fn scan_finished(&self, s: &survey::ScanSummary) {
        if let Some(pb) = self.bar.lock().expect("progress bar lock").take() {
            pb.finish_and_clear();
        }
        if s.pulses > 0 {
            let rate = s.pulses as f64 / s.seconds.max(1e-9) / 1e6;
            eprintln!(
                "{}: {} points of {} pulses -> {} ({:.1} s, {rate:.1} M pulses/s)",
                s.name,
                indicatif::HumanCount(s.points),
                indicatif::HumanCount(s.pulses),
                s.file.display(),
                s.seconds,
            );
        }
    }
    fn cancel_flag(&self) -> &AtomicBool {
        &self.cancel
    }
}

/// Prints the survey's class split and where the outputs are (each scan's line was printed
/// when it ended).
pub fn print_summary(s: &survey::Summary) {
    println!("class split by L1 craft ({} points):", s.points);
    let mut v: Vec<_> = s.class_points.iter().collect();
    v.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
    for (name, n) in v {
        println!(
            "  {:<32} {:>12} {:>6.2} %",
            name,
            n,
            100.0 * *n as f64 / s.points.max(1) as f64
        );
    }
    let h = &s.surface_hits;
    if h.exact + h.smooth + h.facet + h.passed > 0 {
        println!(
            "curved surfaces: {} hits exact, {} smooth (offset from the facets mean {:.3} mm, max {:.3} mm), {} on facets, {} passed by",
            h.exact,
            h.smooth,
            h.smooth_offset_mean_m() * 1e3,
            h.smooth_offset_max_nm as f64 * 1e-6,
            h.facet,
            h.passed
        );
    }
    println!("outputs in {}", s.out.display());
}

fn install_ctrlc() -> Arc<AtomicBool> {
    static FLAG: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
    FLAG.get_or_init(|| {
        let f = Arc::new(AtomicBool::new(false));
        let g = f.clone();
        let _ = ctrlc::set_handler(move || {
            if g.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
        });
        f
    })
    .clone()
}
