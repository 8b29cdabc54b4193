//! Making a data set, in stages: check the output folder, plan every plant (so bad input fails
//! before anything is scanned), assign splits, then per plant: run its survey, read each scan
//! back, write its scenes, drop them; finally the split files, `classes.json` and
//! `dataset.json`. A failed or interrupted run removes what it wrote.

use crate::error::os;
use crate::layout::Writer;
use crate::manifest::{
    DatasetManifest, FileRecord, Generator, PlantRecord, PlantSource, SceneRecord,
};
use crate::parts::PlantPart;
use crate::positions::{automatic_positions, INSTRUMENT_HEIGHT_M};
use crate::{
    assign_splits, ClassMap, DatasetError, Inputs, Layout, Request, Result, SceneData, SceneKind,
    Split, SplitCounts,
};
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;

/// The work folder inside the output (removed at the end).
const WORK: &str = ".bim2scan-work";

/// A plant ready to scan.
struct PlantJob {
    /// Position in the request.
    index: usize,
    name: String,
    source: PlantSource,
    plan: survey::Plan,
    /// A generated model to move into `models/`.
    generated_model: Option<PathBuf>,
}

/// How a run shares the plants: a task's share (None: every plant), and whether plants whose
/// part is whole are reused.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Share {
    /// Plant k belongs to task k mod N.
    pub task: Option<survey::TaskShare>,
    /// Reuse the plants whose part manifest and files are whole.
    pub resume: bool,
}

impl Share {
    /// The share a task request says (`--task auto` from the process environment).
    pub fn of(task: &survey::TaskRequest) -> Result<Share> {
        Ok(Share {
            task: task.task_share()?,
            resume: task.resume,
        })
    }
}

/// Checks `req` and records it in `out/parts/request.json` without scanning, for tasks that
/// later make it from there ([`make_prepared`]; `bim2scan cluster slurm OUT`).
pub fn prepare(req: &Request, out: &Path) -> Result<()> {
    req.check()?;
    crate::parts::claim(out, req)
}

/// Makes this run's share of the data set prepared in `dir` ([`prepare`]).
pub fn make_prepared(
    dir: &Path,
    share: Share,
    progress: &mut dyn survey::Progress,
) -> Result<Option<DatasetManifest>> {
    let req = crate::parts::read_request(dir)?;
    make_shared(&req, dir, share, progress)
}

/// Makes the data set `req` in `out` (absent or empty), reporting through `progress`.
pub fn make(
    req: &Request,
    out: &Path,
    progress: &mut dyn survey::Progress,
) -> Result<DatasetManifest> {
    Ok(make_shared(req, out, Share::default(), progress)?.expect("a whole run finishes"))
}

/// Makes this run's share of the data set: a task's plants (returns None: `dataset merge`
/// finishes), or every plant (resuming those already whole with `share.resume`).
pub fn make_shared(
    req: &Request,
    out: &Path,
    share: Share,
    progress: &mut dyn survey::Progress,
) -> Result<Option<DatasetManifest>> {
    req.check()?;
    let whole_run = share == Share::default();
    let created = if whole_run {
        prepare_out(out)?
    } else {
        std::fs::create_dir_all(out).map_err(os(out))?;
        false
    };
    let result = crate::parts::claim(out, req).and_then(|()| make_in(req, out, share, progress));
    if result.is_err() {
        if whole_run {
            remove_written(out, created);
        } else {
            // The finished plants stay for --resume; this run's work files go.
            let _ = std::fs::remove_dir_all(work_dir(out, share));
        }
    }
    result
}

/// Completes a data set made by tasks: checks every plant's part and files, then writes the
/// split files, `classes.json` and `dataset.json` as a whole run does.
pub fn merge(out: &Path, progress: &mut dyn survey::Progress) -> Result<DatasetManifest> {
    let req = crate::parts::read_request(out)?;
    let taxonomy = taxonomy::Taxonomy::load_or_builtin(req.taxonomy.as_deref())?;
    finish(&req, out, &taxonomy, true, progress)
}

fn make_in(
    req: &Request,
    out: &Path,
    share: Share,
    progress: &mut dyn survey::Progress,
) -> Result<Option<DatasetManifest>> {
    let work = work_dir(out, share);
    let taxonomy = taxonomy::Taxonomy::load_or_builtin(req.taxonomy.as_deref())?;
    let classes = ClassMap::new(&taxonomy);
    let names = plant_names(req);
    let splits = assign_splits(names.len(), req.split, req.split_seed);
    let todo: Vec<usize> = (0..names.len())
        .filter(|&k| share.task.is_none_or(|t| t.owns(k as u32)))
        .filter(|&k| !(share.resume && reusable(out, k, &names[k], &*progress)))
        .collect();
    let jobs = plan_plants(req, &work, &names, &todo, &*progress)?;
    if todo.len() == names.len() {
        check_layout(req, &jobs, &splits)?;
    }
    let mut writer = Writer::new(out, &work, req.layout, req.level, classes.clone());
    for (n, job) in jobs.iter().enumerate() {
        progress.info(&format!(
            "plant {}/{}: {} ({} scans, {})",
            n + 1,
            jobs.len(),
            job.name,
            job.plan.stations.len(),
            splits[job.index].name()
        ));
        let ctx = PlantContext {
            req,
            out,
            classes: &classes,
            split: splits[job.index],
        };
        run_plant(&ctx, job, &mut writer, progress)?.write(out)?;
    }
    if work.exists() {
        std::fs::remove_dir_all(&work).map_err(os(&work))?;
    }
    if share.task.is_some() {
        return Ok(None);
    }
    finish(req, out, &taxonomy, false, progress).map(Some)
}

/// The work folder of a run (one per task, so tasks sharing a folder do not collide).
fn work_dir(out: &Path, share: Share) -> PathBuf {
    out.join(match share.task {
        Some(t) => format!("{WORK}-{}", t.index),
        None => WORK.to_string(),
    })
}

/// True (with a line of progress) when plant `k`'s part and files are whole.
fn reusable(out: &Path, k: usize, name: &str, progress: &dyn survey::Progress) -> bool {
    match crate::parts::PlantPart::check(out, k) {
        Ok(_) => {
            progress.info(&format!(
                "{name}: reused (part manifest and checksums valid)"
            ));
            true
        }
        Err(why) => {
            progress.info(&format!("{name}: scanning: {why}"));
            false
        }
    }
}

/// The split files, `classes.json` and `dataset.json` from every plant's part (checked
/// against its files with `verify`).
fn finish(
    req: &Request,
    out: &Path,
    taxonomy: &taxonomy::Taxonomy,
    verify: bool,
    progress: &dyn survey::Progress,
) -> Result<DatasetManifest> {
    let parts = read_parts(out, &plant_names(req), verify)?;
    let classes = ClassMap::new(taxonomy);
    let mut writer = Writer::new(out, &out.join(WORK), req.layout, req.level, classes.clone());
    let mut counts: [Vec<SplitCounts>; 3] =
        std::array::from_fn(|l| vec![SplitCounts::default(); classes.len(l as u8 + 1)]);
    let (mut plants, mut scenes, mut single) = (vec![], vec![], 0);
    let samples: Vec<(crate::Split, PathBuf)> = parts
        .iter()
        .filter_map(|p| Some((p.plant.split, out.join(&p.sample.as_ref()?.path))))
        .collect();
    let diversity = crate::diversity::measure(&samples)?;
    for p in parts {
        for s in &p.scenes {
            writer.list(s.split, &s.path, &s.name);
        }
        for (l, level) in p.counts.iter().enumerate() {
            for (c, k) in counts[l].iter_mut().zip(level) {
                c.train += k.train;
                c.val += k.val;
                c.test += k.test;
            }
        }
        single += p.single_points;
        plants.push(p.plant);
        scenes.extend(p.scenes);
    }
    if single > 0 {
        progress.warning(&format!(
            "{single} points of single-point objects are only in the S3DIS scene files (annotation files need ≥ 2 points)"
        ));
    }
    let mut files = writer.finish()?;
    io::write_json(&out.join("classes.json"), &classes.file(req.level, &counts))?;
    files.insert(0, FileRecord::of(out, "classes.json")?);
    let manifest = DatasetManifest {
        format: "bim2scan-dataset".into(),
        format_version: 1,
        generator: Generator::this(),
        request: req.clone(),
        taxonomy: taxonomy.source.clone(),
        points: scenes.iter().map(|s: &SceneRecord| s.points).sum(),
        plants,
        scenes,
        files,
        diversity,
    };
    io::write_json(&out.join("dataset.json"), &manifest)?;
    Ok(manifest)
}

/// Every plant's part, in plant order; the error names each missing or damaged plant.
fn read_parts(out: &Path, names: &[String], verify: bool) -> Result<Vec<PlantPart>> {
    let mut parts = Vec::new();
    let mut bad = Vec::new();
    for (k, name) in names.iter().enumerate() {
        let got = if verify {
            PlantPart::check(out, k)
        } else {
            std::fs::read_to_string(PlantPart::path(out, k))
                .map_err(|e| e.to_string())
                .and_then(|t| serde_json::from_str(&t).map_err(|e| e.to_string()))
        };
        match got {
            Ok(p) => parts.push(p),
            Err(why) => bad.push(format!("{name}: {why}")),
        }
    }
    if !bad.is_empty() {
        return Err(DatasetError::Invalid(format!(
            "cannot finish the data set in {}: {} of {} plants are not whole:\n  {}\nrun their tasks again, resuming",
            out.display(),
            bad.len(),
            names.len(),
            bad.join("\n  ")
        )));
    }
    Ok(parts)
}

/// Makes `out` if absent; refuses a folder with files in it. True when it was made.
fn prepare_out(out: &Path) -> Result<bool> {
    if out.exists() {
        let mut entries = std::fs::read_dir(out).map_err(os(out))?;
        if entries.next().is_some() {
            return Err(DatasetError::Invalid(format!(
                "{}: the output folder is not empty; give a new or empty folder (a data set is written whole)",
                out.display()
            )));
        }
        return Ok(false);
    }
    std::fs::create_dir_all(out).map_err(os(out))?;
    Ok(true)
}

/// Removes what a failed run wrote: the folder it made, or the contents of the empty one it was given.
fn remove_written(out: &Path, created: bool) {
    if created {
        let _ = std::fs::remove_dir_all(out);
    } else if let Ok(entries) = std::fs::read_dir(out) {
        for e in entries.flatten() {
            let p = e.path();
            let _ = if p.is_dir() {
                std::fs::remove_dir_all(&p)
            } else {
                std::fs::remove_file(&p)
            };
        }
    }
}

/// The overrides every plant's survey gets.
fn overrides(req: &Request, scans: &Path) -> survey::Overrides {
    survey::Overrides {
        scanner: req.scanner.clone(),
        resolution: req.resolution.clone(),
        realism: Some(req.realism),
        format: Some(io::Format::Las),
        out: Some(scans.to_owned()),
        taxonomy: req.taxonomy.clone(),
        merged: req.scene == SceneKind::Plant,
        subsample_voxel: req
            .subsample_voxel
            .filter(|_| req.scene == SceneKind::Plant),
        ..Default::default()
    }
}

/// The plants' names in request order: `plant_000` … or the files' stems (made unique).
fn plant_names(req: &Request) -> Vec<String> {
    match &req.inputs {
        Inputs::Generated { count, .. } => (0..*count).map(|k| format!("plant_{k:03}")).collect(),
        Inputs::Files { paths, .. } => {
            let mut names = Vec::new();
            for p in paths {
                unique_name(&mut names, p);
            }
            names
        }
    }
}

/// The plants `todo` of the request, materialised (generated models written) and planned.
fn plan_plants(
    req: &Request,
    work: &Path,
    names: &[String],
    todo: &[usize],
    progress: &dyn survey::Progress,
) -> Result<Vec<PlantJob>> {
    let mut jobs = Vec::with_capacity(todo.len());
    for &k in todo {
        let mut job = match &req.inputs {
            Inputs::Generated {
                size: size_name,
                seed,
                positions,
                variety,
                ..
            } => {
                let size: plantgen::Size = size_name.parse().map_err(DatasetError::Invalid)?;
                let mut params = plantgen::PlantParams::drawn(size, seed + k as u64, *variety);
                params.positions = positions.unwrap_or(params.positions);
                generated_plant(req, work, &params, size_name, &names[k])?
            }
            Inputs::Files { paths, positions } => {
                file_plant(req, work, &paths[k], names[k].clone(), *positions, progress)?
            }
        };
        job.index = k;
        jobs.push(job);
    }
    Ok(jobs)
}

fn generated_plant(
    req: &Request,
    work: &Path,
    params: &plantgen::PlantParams,
    size_name: &str,
    name: &str,
) -> Result<PlantJob> {
    let name = name.to_string();
    let dir = work.join(&name);
    let seed = params.seed;
    let plant = plantgen::generate(params);
    let ifc = dir.join(format!("{name}.ifc"));
    let resolution = req.resolution.clone().unwrap_or_else(|| "1/20".into());
    let survey_file = survey::write_generated_plant(&ifc, &plant, &resolution, seed)?;
    let plan = survey::Plan::resolve(Some(&survey_file), &overrides(req, &dir.join("scans")))?;
    Ok(PlantJob {
        name,
        source: PlantSource::Generated {
            size: size_name.to_string(),
            seed,
        },
        plan,
        generated_model: Some(ifc),
        index: 0,
    })
}

/// A user's file: a survey (TOML/XML), or a model scanned from the survey beside it or from
/// automatic positions.
fn file_plant(
    req: &Request,
    work: &Path,
    path: &Path,
    name: String,
    positions: u32,
    progress: &dyn survey::Progress,
) -> Result<PlantJob> {
    let scans = work.join(&name).join("scans");
    let mut o = overrides(req, &scans);
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    let beside = path.with_file_name(format!("{stem}.survey.toml"));
    let (plan, survey_used) = if ext == "toml" || ext == "xml" {
        (
            survey::Plan::resolve(Some(path), &o)?,
            path.display().to_string(),
        )
    } else if beside.is_file() {
        o.models = vec![path.to_owned()];
        (
            survey::Plan::resolve(Some(&beside), &o)?,
            beside.display().to_string(),
        )
    } else {
        let model = import::load(path, &import::ImportOptions::default())?;
        o.models = vec![path.to_owned()];
        o.positions = automatic_positions(&model, positions);
        let mut plan = survey::Plan::resolve(None, &o)?;
        for s in &mut plan.stations {
            s.ground_snap = Some(INSTRUMENT_HEIGHT_M);
        }
        progress.info(&format!(
            "{}: no survey beside it ({}); {} automatic positions",
            path.display(),
            beside.display(),
            plan.stations.len()
        ));
        (plan, "automatic".to_string())
    };
    Ok(PlantJob {
        name,
        source: PlantSource::File {
            path: path.display().to_string(),
            sha256: io::sha256_file(path)?,
            survey: survey_used,
        },
        plan,
        generated_model: None,
        index: 0,
    })
}

/// A scene-safe name from a file stem (letters, digits, `-`, `_`), unique among `taken`.
fn unique_name(taken: &mut Vec<String>, path: &Path) -> String {
    let stem = path
        .file_name()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    let stem = stem.split('.').next().unwrap_or_default();
    let mut base: String = stem
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '-'
            }
        })
        .collect();
    if base.is_empty() {
        base = "model".into();
    }
    let mut name = base.clone();
    let mut k = 2;
    while taken.contains(&name) {
        name = format!("{base}-{k}");
        k += 1;
    }
    taken.push(name.clone());
    name
}

/// S3DIS areas (the splits) need ≥ 2 scenes each: Pointcept reads the alignment file as rows.
fn check_layout(req: &Request, jobs: &[PlantJob], splits: &[Split]) -> Result<()> {
    if req.layout != Layout::S3dis {
        return Ok(());
    }
    for split in Split::ALL {
        let scenes: usize = jobs
            .iter()
            .zip(splits)
            .filter(|(_, s)| **s == split)
            .map(|(j, _)| match req.scene {
                SceneKind::Scan => j.plan.stations.len(),
                SceneKind::Plant => 1,
            })
            .sum();
        if scenes == 1 {
            return Err(DatasetError::Invalid(format!(
                "the s3dis layout needs at least 2 scenes per area, and {} ({}) would have 1: use more plants, scenes of single scans, or split fractions without {}",
                crate::layout::area_of(split),
                split.name(),
                split.name()
            )));
        }
    }
    Ok(())
}

/// What every plant's scenes share.
struct PlantContext<'a> {
    req: &'a Request,
    out: &'a Path,
    classes: &'a ClassMap,
    split: Split,
}

/// Runs one plant's survey and writes its scenes.
fn run_plant(
    ctx: &PlantContext,
    job: &PlantJob,
    writer: &mut Writer,
    progress: &mut dyn survey::Progress,
) -> Result<PlantPart> {
    let mut counts: [Vec<SplitCounts>; 3] =
        std::array::from_fn(|l| vec![SplitCounts::default(); ctx.classes.len(l as u8 + 1)]);
    writer.single_points = 0;
    let summary = survey::run(&job.plan, progress)?;
    let model = match &job.generated_model {
        Some(m) => {
            let rel = format!("models/{}.ifc", job.name);
            crate::layout::move_into(m, &ctx.out.join(&rel))?;
            Some(FileRecord::of(ctx.out, &rel)?)
        }
        None => None,
    };
    let labels = copy_labels(ctx, job, model.as_ref())?;
    let files: Vec<(Option<usize>, String, PathBuf)> = match ctx.req.scene {
        SceneKind::Scan => summary
            .scans
            .iter()
            .enumerate()
            .map(|(i, s)| (Some(i), format!("{}_scan_{i:03}", job.name), s.file.clone()))
            .collect(),
        SceneKind::Plant => vec![(None, job.name.clone(), job.plan.out.join("merged.las"))],
    };
    let mut scenes = Vec::new();
    let mut samples = Vec::new();
    for (scan, name, file) in files {
        if progress.cancel_flag().load(Ordering::SeqCst) {
            return Err(survey::SurveyError::interrupted().into());
        }
        let cols = io::read_points(&file)?;
        let voxel = ctx
            .req
            .subsample_voxel
            .filter(|_| ctx.req.scene == SceneKind::Scan);
        let scene = SceneData::from_columns(name, &cols, ctx.classes, voxel);
        drop(cols);
        std::fs::remove_file(&file).map_err(os(&file))?;
        if scene.is_empty() {
            progress.warning(&format!("{}: no points; the scene is left out", scene.name));
            continue;
        }
        count_classes(&scene, ctx.split, &mut counts);
        samples.extend(crate::diversity::sample_scene(&scene));
        let written = writer.scene(&scene, ctx.split)?;
        scenes.push(SceneRecord {
            name: scene.name.clone(),
            path: written.path,
            split: ctx.split,
            plant: job.name.clone(),
            scan,
            points: scene.len() as u64,
            offset: written.offset,
            files: written.files,
        });
    }
    let sample = crate::diversity::write_samples(ctx.out, job.index, &samples)?;
    let dir = job.plan.out.parent().unwrap_or(&job.plan.out).to_owned();
    std::fs::remove_dir_all(&dir).map_err(os(&dir))?;
    let plant = PlantRecord {
        name: job.name.clone(),
        split: ctx.split,
        source: job.source.clone(),
        model,
        labels,
        scanner: job.plan.spec.name.clone(),
        scans: summary.scans.len(),
        survey_seed: job.plan.seed,
    };
    Ok(PlantPart {
        index: job.index,
        plant,
        scenes,
        counts,
        single_points: writer.single_points,
        sample: Some(sample),
    })
}

/// `labels/<plant>.json`: the survey's labels.json with instance sources relative to the data set.
fn copy_labels(
    ctx: &PlantContext,
    job: &PlantJob,
    model: Option<&FileRecord>,
) -> Result<FileRecord> {
    let mut l = taxonomy::Labelling::read(&job.plan.out.join("labels.json"))?;
    if let Some(m) = model {
        for i in &mut l.instances {
            i.source = m.path.clone();
        }
    }
    let rel = format!("labels/{}.json", job.name);
    io::write_json(&ctx.out.join(&rel), &l)?;
    FileRecord::of(ctx.out, &rel)
}

fn count_classes(scene: &SceneData, split: Split, counts: &mut [Vec<SplitCounts>; 3]) {
    for l in 0..3 {
        let mut n = vec![0u64; counts[l].len()];
        for &c in &scene.segment[l] {
            if c >= 0 {
                n[c as usize] += 1;
            }
        }
        for (c, k) in counts[l].iter_mut().zip(n) {
            c.add(split, k);
        }
    }
}
