//! The sink chain of every scan (registration error, class counts, the scan file, the merged
//! and per-class clouds, panoramas) and the survey-wide sinks, with their file metadata.

use super::*;

/// Sink header bounds shared by every file of the survey.
#[derive(Clone, Copy)]
pub(super) struct Limits {
    pub(super) class: [u32; 3],
    pub(super) index: u32,
}

impl Limits {
    pub(super) fn of(labels: &sim::ElementLabels, setups: &[StationSetup]) -> Limits {
        // Bound of the class ids points carry (LAS stores them as u8 when it allows).
        let class = [0, 1, 2].map(|k| {
            labels
                .classes
                .iter()
                .map(|c| c[k] as u32 + 1)
                .max()
                .unwrap_or(1)
        });
        // Bound of the line/sample indices of every scan (u16 in LAS when it allows).
        let index = setups
            .iter()
            .map(|s| s.grid.lines.max(s.grid.samples))
            .max()
            .unwrap_or(u32::MAX);
        Limits { class, index }
    }
    /// Header of a multi-scan file (merged, per class) in world coordinates near `origin`.
    pub(super) fn shared_header(
        self,
        origin: geom::DVec3,
        meta: &std::sync::Arc<io::meta::FileMeta>,
    ) -> io::SinkHeader {
        io::SinkHeader {
            offset: origin.round(),
            scale: 1e-5,
            source_id: 0,
            pose: None,
            index_limit: self.index,
            class_limit: self.class,
            meta: meta.clone(),
        }
    }
}

/// Counts points per L1 class id (a flat table: a map look-up per point shows in profiles).
pub(super) struct ClassCount<'a, S> {
    pub(super) table: &'a mut [u64],
    pub(super) inner: S,
}

impl<S: PointSink> PointSink for ClassCount<'_, S> {
    fn write(&mut self, points: &[io::ScanPoint]) -> Result<(), io::IoError> {
        for q in points {
            self.table[q.classes[0] as usize] += 1;
        }
        self.inner.write(points)
    }
    fn finish(self: Box<Self>) -> Result<io::SinkSummary, io::IoError> {
        Box::new(self.inner).finish()
    }
}

/// What the files say about themselves: the plan's CRS and date, the station names, the
/// scanner, and the survey's identity (its inputs and settings) from which GUIDs derive.
pub(super) fn file_meta(plan: &Plan, stations: &[sim::Station]) -> io::meta::FileMeta {
    let mut identity = String::new();
    for m in &plan.models {
        let name = m
            .path
            .file_name()
            .map(|n| n.to_string_lossy())
            .unwrap_or_default();
        let bytes = std::fs::metadata(&m.path).map(|md| md.len()).unwrap_or(0);
        identity += &format!("model {name} {bytes}\n");
    }
    identity += &format!(
        "scanner {} {:?} seed {} realism {:?} ideal {}\n",
        plan.spec.name, plan.timing, plan.seed, plan.realism, plan.ideal
    );
    for s in stations {
        identity += &format!(
            "station {} {} {:?} {}\n",
            s.index, s.name, s.position, s.heading_deg
        );
    }
    let mut scan_names = vec![];
    for s in stations {
        let i = s.index as usize;
        if scan_names.len() <= i {
            scan_names.resize(i + 1, String::new());
        }
        scan_names[i] = s.name.clone();
    }
    // "FARO Focus S 150 (phase-based, …)": vendor FARO, model Focus S 150.
    let product = plan
        .spec
        .description
        .split(" (")
        .next()
        .unwrap_or("")
        .trim();
    let (vendor, model) = match product.split_once(' ') {
        Some((v, m)) => (v.to_string(), m.to_string()),
        None => (product.to_string(), String::new()),
    };
    io::meta::FileMeta {
        crs: plan.crs.clone(),
        created: plan.created,
        identity,
        scan_names,
        sensor: io::meta::Sensor {
            vendor,
            model,
            serial: format!("bim2scan simulated {}", plan.spec.name),
        },
    }
}

/// The sinks that live for the whole survey: the merged cloud (subsampled as asked) and the
/// per-class split, in that order.
pub(super) fn survey_sinks<'a>(
    plan: &'a Plan,
    limits: Limits,
    origin: geom::DVec3,
    meta: &std::sync::Arc<io::meta::FileMeta>,
) -> Result<Vec<Box<dyn PointSink + 'a>>> {
    let ext = plan.format.extension();
    let mut sinks: Vec<Box<dyn PointSink + 'a>> = Vec::new();
    if !plan.writes_survey_clouds() {
        return Ok(sinks);
    }
    if plan.merged {
        let m = io::create_sink(
            plan.format,
            &plan.out.join(format!("merged.{ext}")),
            &limits.shared_header(origin, meta),
        )?;
        sinks.push(match (plan.subsample_min_distance, plan.subsample_voxel) {
            (Some(d), _) => Box::new(MinDistance::new(m, d)),
            (None, Some(v)) => Box::new(VoxelSubsample::new(m, v)),
            (None, None) => m,
        });
    }
    if let Some(level) = plan.split_level {
        let dir = plan.out.join(format!("classes_l{level}"));
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        let header = limits.shared_header(origin, meta);
        let open = move |c: u16| -> Result<Box<dyn PointSink + 'a>, io::IoError> {
            let name = plan.taxonomy.class_name(level, c).unwrap_or("unlabelled");
            io::create_sink(plan.format, &dir.join(format!("{name}.{ext}")), &header)
        };
        sinks.push(Box::new(SplitBy::new(level, Box::new(open))));
    }
    Ok(sinks)
}

/// The registration error of a scan (realism full): a seeded pose perturbation.
pub(super) fn registration_error(
    plan: &Plan,
    s: &sim::Station,
) -> (RigidTransform, manifest::RegistrationError) {
    let mut r = geom::Rng::new(geom::mix64(plan.seed ^ 0x4E6_1571 ^ s.index as u64));
    let rp = &plan.registration;
    let t = geom::DVec3::new(r.normal(), r.normal(), r.normal()) * rp.translation_sigma_m;
    let ax = (r.normal() * rp.tilt_sigma_deg).to_radians();
    let ay = (r.normal() * rp.tilt_sigma_deg).to_radians();
    let az = (r.normal() * rp.heading_sigma_deg).to_radians();
    let motion = RigidTransform {
        centre: s.position,
        rotation: geom::DMat3::from_rotation_z(az)
            * geom::DMat3::from_rotation_y(ay)
            * geom::DMat3::from_rotation_x(ax),
        translation: t,
    };
    let record = manifest::RegistrationError {
        scan: s.index,
        translation_m: t.to_array(),
        rotation_deg: [ax.to_degrees(), ay.to_degrees(), az.to_degrees()],
    };
    (motion, record)
}

/// What every scan file of a survey shares.
pub(super) struct ScanFiles<'a> {
    pub(super) limits: Limits,
    pub(super) meta: &'a std::sync::Arc<io::meta::FileMeta>,
    /// The class colours of the panoramas (`--pictures`).
    pub(super) colours: Option<&'a pictures::ClassColours>,
}

/// A station's scan file sink, tee'd with its panorama (`--pictures`) and the caller's tap,
/// if any.
pub(super) fn open_scan_file(
    plan: &Plan,
    s: &sim::Station,
    file: &Path,
    grid: &scanner::ScanGrid,
    files: &ScanFiles,
    progress: &dyn Progress,
) -> Result<Box<dyn PointSink>> {
    let (limits, meta) = (files.limits, files.meta);
    remove_stale_temporaries(&plan.out, s.index);
    let header = io::SinkHeader {
        offset: s.position.round(),
        scale: 1e-5,
        source_id: s.index as u16,
        pose: Some((s.position, s.heading_deg)),
        index_limit: grid.lines.max(grid.samples),
        class_limit: limits.class,
        meta: meta.clone(),
    };
    let mut sink = io::create_sink(plan.format, file, &header)?;
    if let Some(colours) = files.colours {
        let panorama = pictures::panorama::PanoramaSink::new(grid, colours.clone(), file);
        sink = Box::new(Tee::new(vec![sink, Box::new(panorama)]));
    }
    if let Some(tap) = progress.scan_tap(s, &header) {
        sink = Box::new(Tee::new(vec![sink, tap]));
    }
    Ok(sink)
}

/// Completes the merged cloud and the per-class clouds and records them.
pub(super) fn finish_survey_sinks<'a>(
    plan: &Plan,
    shared: Vec<Box<dyn PointSink + 'a>>,
    out: &mut Scans,
) -> Result<()> {
    if !plan.writes_survey_clouds() {
        return Ok(());
    }
    let mut shared = shared.into_iter();
    if plan.merged {
        let s = shared
            .next()
            .expect("the merged sink comes first")
            .finish()?;
        out.merged = Some(manifest::MergedOutput {
            file: s.path.file_name().map(|f| f.to_string_lossy().to_string()),
            points: s.points,
            subsample_voxel_m: plan.subsample_voxel,
            subsample_min_distance_m: plan.subsample_min_distance,
        });
    }
    if let Some(level) = plan.split_level {
        let split = shared.next().expect("the split sink comes last").finish()?;
        for part in split.parts {
            let class = part.class.expect("split parts name their class");
            out.split.push(manifest::SplitFile {
                class,
                name: plan.taxonomy.class_name(level, class).map(str::to_string),
                file: part
                    .path
                    .strip_prefix(&plan.out)
                    .unwrap_or(&part.path)
                    .display()
                    .to_string(),
                points: part.points,
            });
        }
    }
    Ok(())
}
