//! Running a plan, in named stages: load the model, classify it, apply the as-built deviation,
//! build the scene, snap stations to the ground, assign materials, scan every station into its
//! sink chain, then write the labels, the manifest and the class split chart.

use crate::error::{Context, Result};
use crate::manifest::{self, Manifest};
use crate::{Plan, Realism, StationPlan};
use io::filters::{MinDistance, RigidTransform, SplitBy, Tee, Transform, VoxelSubsample};
use io::PointSink;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

mod progress;
mod resume;
mod setup;
mod sinks;

pub use progress::{Progress, Quiet, ScanStart};
use resume::*;
pub use setup::Labelled;
use setup::*;
use sinks::*;

/// One scan file written.
#[derive(Clone, Debug)]
pub struct ScanSummary {
    /// Station name.
    pub name: String,
    /// File written.
    pub file: PathBuf,
    /// Points written.
    pub points: u64,
    /// Pulses fired.
    pub pulses: u64,
    /// Wall-clock seconds of the simulation.
    pub seconds: f64,
}

/// What a survey produced.
#[derive(Clone, Debug, Default)]
pub struct Summary {
    /// Output directory.
    pub out: PathBuf,
    /// The scans, in station order.
    pub scans: Vec<ScanSummary>,
    /// Points per L1 class name.
    pub class_points: BTreeMap<String, u64>,
    /// Total points.
    pub points: u64,
    /// How the hits on curved elements were measured, over every scan.
    pub surface_hits: sim::SurfaceHits,
}

/// Loads and runs a plan.
pub fn run(plan: &Plan, progress: &mut dyn Progress) -> Result<Summary> {
    check_parted(plan)?;
    let model = load_model(plan, &*progress)?;
    run_on_model(plan, &model, progress)
}

/// Stage 1: every model file of the plan, with its transform, as one model.
pub fn load_model(plan: &Plan, progress: &dyn Progress) -> Result<import::Model> {
    let t0 = Instant::now();
    let mut model = import::Model::default();
    for m in &plan.models {
        let mut part = import::load(&m.path, &m.opts)?;
        if let Some(t) = m.transform {
            for e in &mut part.elements {
                e.mesh.transform(|q| t.transform_point3(q));
            }
        }
        model.extend(part);
    }
    for w in model.warnings.iter().take(20) {
        progress.warning(w);
    }
    if model.warnings.len() > 20 {
        progress.warning(&format!("… {} more warnings", model.warnings.len() - 20));
    }
    progress.info(&format!(
        "loaded {} elements, {} triangles in {:.2} s",
        model.elements.len(),
        model.triangle_count(),
        t0.elapsed().as_secs_f64()
    ));
    Ok(model)
}

/// Runs a plan on a loaded model: scans every station and writes the outputs (or, with
/// `export_helios`, writes the HELIOS++ survey instead).
pub fn run_on_model(
    plan: &Plan,
    model: &import::Model,
    progress: &mut dyn Progress,
) -> Result<Summary> {
    let progress: &dyn Progress = progress;
    let grid = plan.grid()?;
    let setups = station_setups(plan, &grid)?;
    // The manifest's bounds are the as-planned model's (elements and triangles are the
    // scanned, possibly as-built, model's).
    let planned_bounds = model.bounds();
    warn_outside_bounds(plan, planned_bounds, progress);
    let labelled = classify(plan, model, progress);
    let model = labelled.model.as_ref();
    let tb = Instant::now();
    let scene = scene::Scene::build(model);
    describe_scene(&scene, tb, progress);
    progress.info(&grid.describe(&plan.spec));
    let stations = snap_to_ground(plan, &scene, progress);
    let placement = position_warnings(&scene, model, &stations);
    for w in &placement {
        progress.warning(w);
    }
    std::fs::create_dir_all(&plan.out)
        .with_context(|| format!("cannot create output directory {}", plan.out.display()))?;
    if plan.realism == Realism::Full {
        io::write_atomic(
            &plan.out.join("as_built.ply"),
            &import::formats::labelled::ply(
                model,
                &crate::mesh::tags(model, &labelled.labelling, &plan.taxonomy),
            ),
        )?;
    }
    let cfg = scan_config(plan, &grid, model, &labelled.labelling);
    if let Some(dir) = &plan.export_helios {
        return export_helios(plan, dir, &labelled, &cfg, &stations, &setups, progress);
    }
    let mut scans = scan_stations(plan, &scene, &labelled, &cfg, &stations, &setups, progress)?;
    scans.warnings.splice(0..0, placement);
    io::write_json(&plan.out.join("labels.json"), &labelled.labelling)?;
    if plan.task.is_some() {
        // A task's share: its scans and their parts; `survey merge` writes the rest.
        if scans.interrupted {
            return Err(sim::SimError::Interrupted.into());
        }
        return Ok(summary_of(plan, &labelled, scans));
    }
    let manifest = manifest(
        plan,
        model,
        planned_bounds,
        &grid,
        &labelled,
        &cfg,
        &scene,
        &stations,
        &setups,
        &scans,
    )?;
    manifest.write(&plan.out.join("manifest.json"))?;
    if scans.interrupted {
        return Err(sim::SimError::Interrupted.into());
    }
    class_split_chart(plan, &scans.class_counts, progress);
    Ok(summary_of(plan, &labelled, scans))
}

/// What the run reports of its scans.
fn summary_of(plan: &Plan, labelled: &Labelled, scans: Scans) -> Summary {
    Summary {
        out: plan.out.clone(),
        class_points: scans
            .class_counts
            .iter()
            .map(|(&id, &n)| {
                (
                    labelled
                        .labelling
                        .class_name(1, id)
                        .unwrap_or("unlabelled")
                        .to_string(),
                    n,
                )
            })
            .collect(),
        points: scans.entries.iter().map(|e| e.points).sum(),
        surface_hits: scans
            .entries
            .iter()
            .fold(sim::SurfaceHits::default(), |mut a, e| {
                a += e.surface_hits;
                a
            }),
        scans: scans.summaries,
    }
}

/// Tasks, resumed runs and merges scan in parts: a HELIOS++ export, which scans nothing, is
/// refused there.
fn check_parted(plan: &Plan) -> Result<()> {
    let parted = plan.task.is_some() || plan.resume || plan.merge_only;
    if parted && plan.export_helios.is_some() {
        crate::error::bail!(
            "a HELIOS++ export writes a survey and scans nothing: it cannot be a task's share or resume"
        );
    }
    Ok(())
}

fn export_helios(
    plan: &Plan,
    dir: &Path,
    labelled: &Labelled,
    cfg: &sim::ScanConfig,
    stations: &[sim::Station],
    setups: &[StationSetup],
    progress: &dyn Progress,
) -> Result<Summary> {
    let legs = stations
        .iter()
        .zip(setups)
        .map(|(s, x)| (s, x.spec, &x.grid))
        .collect();
    let files = crate::helios::export(
        dir,
        &crate::helios::ExportInput {
            model: &labelled.model,
            labelling: &labelled.labelling,
            taxonomy: &plan.taxonomy,
            materials: &cfg.materials,
            element_material: &cfg.element_material,
            stations: legs,
            subrays: if plan.ideal { 1 } else { plan.subrays },
        },
    )?;
    progress.info(&format!(
        "HELIOS++ export: {} files in {} (run there: helios++ survey.xml; or bim2scan scan {}/survey.xml)",
        files.len(),
        dir.display(),
        dir.display()
    ));
    Ok(Summary {
        out: dir.to_owned(),
        ..Summary::default()
    })
}

/// What scanning the stations produced.
#[derive(Default)]
struct Scans {
    entries: Vec<manifest::ScanEntry>,
    summaries: Vec<ScanSummary>,
    registration: Vec<manifest::RegistrationError>,
    merged: Option<manifest::MergedOutput>,
    split: Vec<manifest::SplitFile>,
    class_counts: BTreeMap<u16, u64>,
    /// Problems worth a line in the manifest (positions inside solids, empty scans).
    warnings: Vec<String>,
    /// Ctrl-C stopped the survey after `entries`.
    interrupted: bool,
}

/// Stage 6: every station scanned into its chain — registration error (realism full) →
/// class count → tee of the scan file and the survey-long sinks (merged, split).
fn scan_stations(
    plan: &Plan,
    scene: &scene::Scene,
    labelled: &Labelled,
    cfg: &sim::ScanConfig,
    stations: &[sim::Station],
    setups: &[StationSetup],
    progress: &dyn Progress,
) -> Result<Scans> {
    let limits = Limits::of(&labelled.labels, setups);
    let colours = plan
        .pictures
        .then(|| pictures::ClassColours::of(&labelled.labelling));
    let ext = plan.format.extension();
    let meta = std::sync::Arc::new(file_meta(plan, stations));
    let mut shared = survey_sinks(plan, limits, stations[0].position, &meta)?;
    let files = ScanFiles {
        limits,
        meta: &meta,
        colours: colours.as_ref(),
    };
    let mut class_table = vec![0u64; 1 << 16];
    let checksum = write_plan_file(plan)?;
    // A merge checks (hashes) every part first, so nothing is written for a survey with a
    // missing or damaged scan, and reuses the checked parts.
    let mut checked = match plan.merge_only {
        true => crate::parts::check_all(plan)?,
        false => BTreeMap::new(),
    };
    // A scan file is completed (the last LAZ chunks compressed, renamed into place) on its own
    // thread while the next scan runs; the scope waits for it even on an error or an interrupt
    // in the next scan, so no file is left half-written.
    std::thread::scope(|scope| {
        let mut finishing: Option<std::thread::ScopedJoinHandle<Result<()>>> = None;
        let mut out = Scans::default();
        let mut time_offset = 0.0;
        for (s, setup) in stations.iter().zip(setups) {
            match station_action(plan, s, &checksum, &mut checked, progress)? {
                Action::Scan => {}
                Action::Skip => {
                    time_offset += setup.grid.duration_s();
                    continue;
                }
                Action::Reuse(part) => {
                    shared = feed_spool(plan, &part, shared)?;
                    reuse_part(&mut out, &mut class_table, *part, &plan.out, progress);
                    time_offset += setup.grid.duration_s();
                    continue;
                }
            }
            let counts_before = class_table.clone();
            let cfg = station_config(cfg, setup);
            let grid = &setup.grid;
            let file = plan.out.join(format!("scan_{:03}.{ext}", s.index));
            let sink = open_scan_file(plan, s, &file, grid, &files, progress)?;
            let mut sinks = vec![sink];
            let spooled = plan.spools();
            if spooled {
                sinks.push(open_spool(plan, s)?);
            }
            sinks.append(&mut shared);
            let mut chain = ClassCount {
                table: &mut class_table,
                inner: Tee::new(sinks),
            };
            progress.scan_started(&ScanStart {
                name: &s.name,
                number: out.entries.len() + 1,
                of: stations.len(),
                pulses: grid.pulses(),
                pulses_before: setups[..out.entries.len()]
                    .iter()
                    .map(|x| x.grid.pulses())
                    .sum(),
                survey_pulses: setups.iter().map(|x| x.grid.pulses()).sum(),
            });
            let station = StationRun {
                plan,
                scene,
                labelled,
                cfg: &cfg,
                station: s,
                time_offset,
            };
            let (back, stats) = station.run(chain, &mut out, progress);
            chain = back;
            let stats = match stats {
                Ok(st) => st,
                Err(e) => {
                    progress.scan_finished(&ScanSummary {
                        name: s.name.clone(),
                        file: file.clone(),
                        points: 0,
                        pulses: 0,
                        seconds: 0.0,
                    });
                    if !matches!(e, sim::SimError::Interrupted) {
                        return Err(e.into());
                    }
                    // Interrupted: the scans already done stay (their files are completed),
                    // this one and the survey-long outputs are dropped (their temporary files
                    // removed); the caller records what was done.
                    drop(chain);
                    drop(shared);
                    if let Some(h) = finishing.take() {
                        h.join().expect("finishing a scan file does not panic")?;
                    }
                    out.interrupted = true;
                    return Ok(out);
                }
            };
            let mut sinks = chain.inner.into_sinks();
            shared = sinks.split_off(1 + spooled as usize);
            let spool = spooled.then(|| sinks.pop().expect("the spool follows the scan file"));
            let sink = sinks.pop().expect("the scan file is the tee's first sink");
            if let Some(h) = finishing.take() {
                h.join().expect("finishing a scan file does not panic")?;
            }
            let warnings_before = out.warnings.len();
            record_scan(&mut out, s, file, &stats, progress);
            let part = part_of(
                &out,
                warnings_before,
                &counts_before,
                &class_table,
                plan,
                &checksum,
            );
            let dir = &plan.out;
            finishing = Some(scope.spawn(move || {
                sink.finish()?;
                let spooled = spool.is_some();
                if let Some(spool) = spool {
                    spool.finish()?;
                }
                write_part(part, dir, spooled)
            }));
            time_offset += grid.duration_s();
        }
        if let Some(h) = finishing.take() {
            h.join().expect("finishing a scan file does not panic")?;
        }
        finish_survey_sinks(plan, shared, &mut out)?;
        out.class_counts = (0..=u16::MAX)
            .zip(class_table)
            .filter(|&(_, n)| n > 0)
            .collect();
        Ok(out)
    })
}

/// The scan configuration of a station: a HELIOS++ leg's own scanner and grid, else the plan's.
fn station_config<'c>(cfg: &'c sim::ScanConfig, setup: &StationSetup) -> Cow<'c, sim::ScanConfig> {
    match &setup.plan.leg {
        Some(_) => {
            let mut c = cfg.clone();
            c.spec = setup.spec.clone();
            c.grid = setup.grid.clone();
            Cow::Owned(c)
        }
        None => Cow::Borrowed(cfg),
    }
}

/// One station's simulation.
struct StationRun<'r> {
    plan: &'r Plan,
    scene: &'r scene::Scene,
    labelled: &'r Labelled<'r>,
    cfg: &'r sim::ScanConfig,
    station: &'r sim::Station,
    time_offset: f64,
}

impl StationRun<'_> {
    /// Scans into `chain` (moved by the station's registration error with realism full, which
    /// is recorded in `out`); gives the chain back with the result.
    fn run<'c, S: PointSink>(
        &self,
        mut chain: ClassCount<'c, S>,
        out: &mut Scans,
        progress: &dyn Progress,
    ) -> (
        ClassCount<'c, S>,
        std::result::Result<sim::ScanStats, sim::SimError>,
    ) {
        let cancel = progress.cancel_flag();
        let on_pulses = |n| progress.pulses_done(n);
        let scan = |sink: &mut dyn PointSink| {
            sim::scan_station(
                self.scene,
                &self.labelled.labels,
                self.cfg,
                self.station,
                self.time_offset,
                sink,
                &on_pulses,
                cancel,
            )
        };
        if self.plan.realism != Realism::Full {
            let stats = scan(&mut chain);
            return (chain, stats);
        }
        let (motion, record) = registration_error(self.plan, self.station);
        out.registration.push(record);
        let mut moved = Transform::new(chain, motion);
        let stats = scan(&mut moved);
        (moved.into_inner(), stats)
    }
}

/// Records a finished scan: its manifest entry, its summary (reported), a warning when it
/// has no points.
fn record_scan(
    out: &mut Scans,
    s: &sim::Station,
    file: PathBuf,
    stats: &sim::ScanStats,
    progress: &dyn Progress,
) {
    if stats.points == 0 {
        let w = format!(
            "scan {} ({}) returned no points: nothing within range in its field of view",
            s.index, s.name
        );
        progress.warning(&w);
        out.warnings.push(w);
    }
    out.entries.push(manifest::ScanEntry {
        index: s.index,
        name: s.name.clone(),
        file: file.file_name().map(|f| f.to_string_lossy().to_string()),
        position: s.position.to_array(),
        heading_deg: s.heading_deg,
        pulses: stats.pulses,
        points: stats.points,
        rays: stats.rays,
        surface_hits: stats.surface_hits,
    });
    let summary = ScanSummary {
        name: s.name.clone(),
        file,
        points: stats.points,
        pulses: stats.pulses,
        seconds: stats.seconds,
    };
    progress.scan_finished(&summary);
    out.summaries.push(summary);
}

/// Stage 7: the manifest.
#[allow(clippy::too_many_arguments)]
fn manifest(
    plan: &Plan,
    model: &import::Model,
    bounds: geom::Aabb,
    grid: &scanner::ScanGrid,
    labelled: &Labelled,
    cfg: &sim::ScanConfig,
    scene: &scene::Scene,
    stations: &[sim::Station],
    setups: &[StationSetup],
    scans: &Scans,
) -> Result<Manifest> {
    let inputs = model
        .sources
        .iter()
        .map(|src| {
            let path = Path::new(&src.path);
            let sha256 = if path.exists() {
                Some(io::sha256_file(path)?)
            } else {
                None
            };
            Ok(manifest::InputFile {
                path: src.path.clone(),
                bytes: src.bytes,
                sha256,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let mut elements_per_material = BTreeMap::new();
    for &m in &cfg.element_material {
        *elements_per_material
            .entry(cfg.materials[m as usize].name.clone())
            .or_default() += 1;
    }
    Ok(Manifest {
        tool: "bim2scan".into(),
        version: env!("CARGO_PKG_VERSION").into(),
        inputs,
        model: manifest::ModelSummary {
            elements: model.elements.len(),
            triangles: model.triangle_count(),
            bounds_min: bounds.min.to_array(),
            bounds_max: bounds.max.to_array(),
        },
        scanner: manifest::ScannerSection {
            spec: plan.spec.clone(),
            timing: plan.timing.clone(),
            grid: grid.clone(),
            derived: manifest::GridDerived::of(grid),
            subrays: if plan.ideal { 1 } else { plan.subrays },
        },
        seed: plan.seed,
        ideal: plan.ideal,
        format: plan.format,
        positions: stations.to_vec(),
        legs: setups
            .iter()
            .filter(|s| s.plan.leg.is_some())
            .map(|s| manifest::Leg {
                spec: s.spec.clone(),
                grid: s.grid.clone(),
            })
            .collect(),
        scans: scans.entries.clone(),
        complete: !scans.interrupted,
        warnings: scans.warnings.clone(),
        merged: scans.merged.clone(),
        taxonomy: plan.taxonomy.source.clone(),
        realism: manifest::RealismSection {
            mode: plan.realism,
            registration_params: (plan.realism == Realism::Full).then_some(plan.registration),
            as_built: labelled.as_built.clone(),
            materials: manifest::MaterialsSection {
                table: cfg.materials.clone(),
                elements_per_material,
            },
            round_surfaces: manifest::RoundSurfaces {
                enabled: plan.round_surfaces,
                curved_triangles: scene.curved_triangle_count(),
            },
            max_returns: plan.max_returns,
        },
        registration: scans.registration.clone(),
        label_level: plan.label_level,
        split: manifest::SplitSection {
            level: plan.split_level,
            files: scans.split.clone(),
        },
        points: scans.entries.iter().map(|e| e.points).sum(),
    })
}

/// Stage 8: the L1 class split as a bar chart (taxonomy colours); a failure is a warning.
fn class_split_chart(plan: &Plan, counts: &BTreeMap<u16, u64>, progress: &dyn Progress) {
    let total = counts.values().sum::<u64>().max(1) as f64;
    let bars: Vec<(String, f64, String)> = counts
        .iter()
        .map(|(&id, &n)| {
            let c = plan.taxonomy.class(1, id);
            (
                c.map(|c| c.name.clone())
                    .unwrap_or_else(|| "unlabelled".into()),
                100.0 * n as f64 / total,
                c.map(|c| c.color.clone())
                    .unwrap_or_else(|| "#808080".into()),
            )
        })
        .collect();
    if let Err(e) = pictures::chart::bars(
        &plan.out.join("class_split_l1.png"),
        "Class split of the scans (L1 craft)",
        "% of points",
        &bars,
    ) {
        progress.warning(&format!("could not draw class_split_l1.png: {e}"));
    }
}
