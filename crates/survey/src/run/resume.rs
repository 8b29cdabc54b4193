//! Surveys in parts, as the run sees them: the plan file, what to do with each station (scan,
//! reuse its part, or fail in a merge), point spools and part manifests.

use super::*;

/// Writes `parts/plan.json` (when the plan was resolved from a survey and overrides);
/// returns the plan's checksum.
pub(super) fn write_plan_file(plan: &Plan) -> Result<String> {
    let checksum = crate::parts::plan_checksum(plan)?;
    if let Some(origin) = &plan.origin {
        crate::parts::PlanFile {
            origin: origin.clone(),
            plan_checksum: checksum.clone(),
        }
        .write(&plan.out)?;
    }
    Ok(checksum)
}

/// Removes what a killed run left of station `index`'s files (`.scan_NNN.*.tmp` beside the
/// scans and in `parts/`, from another process): the scan is made again now, under this
/// process's temporary names. A run stopped cleanly leaves none.
pub(super) fn remove_stale_temporaries(out: &Path, index: u32) {
    let prefix = format!(".scan_{index:03}.");
    let ours = format!(".{}.tmp", std::process::id());
    for dir in [out.to_owned(), out.join(crate::parts::PARTS_DIR)] {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if name.starts_with(&prefix) && name.ends_with(".tmp") && !name.ends_with(&ours) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// What to do with a station.
pub(super) enum Action {
    /// Scan it.
    Scan,
    /// Another task's.
    Skip,
    /// Done already: its part manifest and file are valid.
    Reuse(Box<crate::parts::PartManifest>),
}

/// Whether to scan a station: another task's is skipped; with `--resume` a station whose
/// part manifest and file checksums are valid is reused; a merge reuses the parts it checked.
pub(super) fn station_action(
    plan: &Plan,
    s: &sim::Station,
    checksum: &str,
    checked: &mut BTreeMap<u32, crate::parts::PartManifest>,
    progress: &dyn Progress,
) -> Result<Action> {
    if plan.task.is_some_and(|t| !t.owns(s.index)) {
        return Ok(Action::Skip);
    }
    if plan.merge_only {
        let part = checked
            .remove(&s.index)
            .expect("a merge checked every station's part");
        return Ok(Action::Reuse(Box::new(part)));
    }
    if !plan.resume {
        return Ok(Action::Scan);
    }
    match crate::parts::PartManifest::check(&plan.out, s.index, checksum, plan.needs_points()) {
        Ok(p) => Ok(Action::Reuse(Box::new(p))),
        Err(why) => {
            progress.info(&format!("{}: scanning again: {why}", s.name));
            Ok(Action::Scan)
        }
    }
}

/// A station's spool: its exact points as the survey-long sinks receive them. With only the
/// voxel-subsampled merged cloud asked, only the first point of each voxel within the scan is
/// kept: the survey's first point per voxel (in scan order) is always one of those.
pub(super) fn open_spool(plan: &Plan, s: &sim::Station) -> Result<Box<dyn PointSink>> {
    let spool = io::spool::SpoolWriter::create(&crate::parts::PartManifest::spool_path(
        &plan.out, s.index,
    ))?;
    Ok(
        match (
            plan.subsample_voxel,
            plan.subsample_min_distance,
            plan.split_level,
        ) {
            (Some(v), None, None) => Box::new(VoxelSubsample::new(spool, v)),
            _ => Box::new(spool),
        },
    )
}

/// Streams a reused scan's spool into the survey-long sinks (none in a task), as its scan
/// would have; gives the sinks back.
pub(super) fn feed_spool<'a>(
    plan: &Plan,
    part: &crate::parts::PartManifest,
    shared: Vec<Box<dyn PointSink + 'a>>,
) -> Result<Vec<Box<dyn PointSink + 'a>>> {
    if shared.is_empty() {
        return Ok(shared);
    }
    let spool = part
        .spool
        .as_ref()
        .expect("a reused part of a plan with survey-long clouds has a checked spool");
    let mut tee = Tee::new(shared);
    io::spool::SpoolReader::open(&plan.out.join(&spool.name))?.copy_to(&mut tee)?;
    Ok(tee.into_sinks())
}

/// Records a reused scan as if it had run now.
pub(super) fn reuse_part(
    out: &mut Scans,
    class_table: &mut [u64],
    part: crate::parts::PartManifest,
    dir: &Path,
    progress: &dyn Progress,
) {
    for (&c, &n) in &part.class_counts {
        class_table[c as usize] += n;
    }
    out.registration.extend(part.registration);
    out.warnings.extend(part.warnings);
    progress.info(&format!(
        "{}: reused ({}, checksum valid)",
        part.entry.name, part.file.name
    ));
    out.summaries.push(ScanSummary {
        name: part.entry.name.clone(),
        file: dir.join(&part.file.name),
        points: part.entry.points,
        pulses: part.entry.pulses,
        seconds: 0.0,
    });
    out.entries.push(part.entry);
}

/// The part manifest of the scan just recorded (its file is described once complete).
pub(super) fn part_of(
    out: &Scans,
    warnings_before: usize,
    counts_before: &[u64],
    class_table: &[u64],
    plan: &Plan,
    checksum: &str,
) -> crate::parts::PartManifest {
    let entry = out.entries.last().expect("the scan was recorded").clone();
    crate::parts::PartManifest {
        plan_checksum: checksum.to_string(),
        file: crate::parts::PartFile {
            name: entry.file.clone().unwrap_or_default(),
            bytes: 0,
            sha256: String::new(),
        },
        class_counts: (0..=u16::MAX)
            .zip(class_table.iter().zip(counts_before))
            .filter(|&(_, (a, b))| a > b)
            .map(|(c, (a, b))| (c, a - b))
            .collect(),
        registration: (plan.realism == Realism::Full)
            .then(|| out.registration.last().cloned())
            .flatten(),
        warnings: out.warnings[warnings_before..].to_vec(),
        spool: None,
        entry,
    }
}

/// Describes the completed scan file (and spool) in its part manifest and writes it.
pub(super) fn write_part(
    mut part: crate::parts::PartManifest,
    dir: &Path,
    spooled: bool,
) -> Result<()> {
    part.file = crate::parts::PartFile::of(dir, &part.file.name)?;
    if spooled {
        let index = part.entry.index;
        let spool = crate::parts::PartManifest::spool_path(Path::new(""), index);
        part.spool = Some(crate::parts::PartFile::of(dir, &spool.to_string_lossy())?);
    }
    part.write(dir)
}
