//! `scan`'s flags (everything a survey file can also say), the task flags of `scan` and
//! `dataset`, and `survey merge`.

use super::choice;
use std::path::PathBuf;

/// Arguments of `scan`.
#[derive(clap::Args, Debug, Default, Clone)]
pub struct ScanArgs {
    /// Survey file (TOML, or a HELIOS++ survey XML). Command-line options override its values.
    pub survey: Option<PathBuf>,
    /// Everything a survey file can also say.
    #[command(flatten)]
    pub flags: ScanFlags,
}

/// Values given on the command line; each overrides the survey file's, which override the
/// defaults ([`survey::Overrides`], field for field).
// The field docs are `bim2scan scan --help`, written for a terminal, not for rustdoc.
#[allow(rustdoc::broken_intra_doc_links, rustdoc::invalid_html_tags)]
#[derive(clap::Args, Debug, Default, Clone)]
pub struct ScanFlags {
    /// Model file (repeat for several files forming one scene).
    #[arg(long = "model", short = 'm')]
    pub models: Vec<PathBuf>,
    /// Up axis of the model files.
    #[arg(long, value_parser = choice::<import::UpAxis>(), ignore_case = true)]
    pub up: Option<import::UpAxis>,
    /// Scale from model units to metres.
    #[arg(long)]
    pub scale: Option<f64>,
    /// Tessellation density of curved surfaces (default: high).
    #[arg(long, value_parser = choice::<import::CurveQuality>(), ignore_case = true)]
    pub curve_quality: Option<import::CurveQuality>,
    /// Largest chord error (m) on circular extrusions (pipes, vessels), which bim2scan
    /// tessellates itself; default: the curve quality's density, refined to 5 mm.
    #[arg(long, value_name = "M")]
    pub chord_tolerance: Option<f64>,
    /// Scanner preset or scanner TOML file.
    #[arg(long)]
    pub scanner: Option<String>,
    /// Resolution setting as on the device (e.g. 1/5 for FARO).
    #[arg(long)]
    pub resolution: Option<String>,
    /// Pulse (measurement) rate in Hz for the resolution setting.
    #[arg(long)]
    pub pulse_rate: Option<f64>,
    /// HELIOS++-style pulse frequency (Hz); needs --scan-freq and --head-rotation.
    #[arg(long)]
    pub pulse_freq: Option<f64>,
    /// HELIOS++-style mirror scan frequency (Hz).
    #[arg(long)]
    pub scan_freq: Option<f64>,
    /// HELIOS++-style head rotation speed (deg/s).
    #[arg(long)]
    pub head_rotation: Option<f64>,
    /// Horizontal field of view (degrees) if narrower than the scanner's.
    #[arg(long)]
    pub hfov: Option<f64>,
    /// Scanner position X,Y,Z[,HEADING_DEG] (repeat for several scans).
    #[arg(long = "position", short = 'p', allow_hyphen_values = true)]
    pub positions: Vec<String>,
    /// Random seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output format.
    #[arg(long, value_parser = choice::<io::Format>(), ignore_case = true)]
    pub format: Option<io::Format>,
    /// Switch off every measurement error (exact first hit of the central ray).
    #[arg(long)]
    pub ideal: bool,
    /// Sub-rays per pulse sampling the beam footprint (1 = central ray only).
    #[arg(long)]
    pub subrays: Option<u32>,
    /// Also write merged.<ext> with all scans (point_source_id = scan index).
    #[arg(long)]
    pub merged: bool,
    /// Also write each scan's panoramas beside it (scan_NNN.panorama_l1/l2/intensity/range.png:
    /// one pixel per pulse of the grid, coloured by L1 and L2 class, intensity and range; black:
    /// no return).
    #[arg(long)]
    pub pictures: bool,
    /// Realism: none (no measurement errors), scanner (default: the scanner's errors) or full
    /// (plus as-built deviation of the model and per-scan registration error).
    #[arg(long, value_parser = choice::<survey::Realism>(), ignore_case = true)]
    pub realism: Option<survey::Realism>,
    /// Voxel size (m) for uniform subsampling of the merged cloud (first point per voxel, in scan order).
    #[arg(long)]
    pub subsample_voxel: Option<f64>,
    /// Minimum distance (m) between points of the merged cloud (Poisson-disk-like subsampling:
    /// a point is kept when no kept point lies closer; in scan order).
    #[arg(long)]
    pub subsample_min_distance: Option<f64>,
    /// Output directory.
    #[arg(long, short = 'o')]
    pub out: Option<PathBuf>,
    /// Taxonomy file (TOML) replacing the built-in one.
    #[arg(long)]
    pub taxonomy: Option<PathBuf>,
    /// Taxonomy level written to LAS `classification` (1, 2 or 3).
    #[arg(long)]
    pub label_level: Option<u8>,
    /// Also write one cloud per class of this level (1, 2 or 3) into DIR/classes_l<N>/.
    #[arg(long)]
    pub split_level: Option<u8>,
    /// Surface material table (TOML; see `bim2scan materials --print-default`).
    #[arg(long)]
    pub materials: Option<PathBuf>,
    /// Returns recorded per pulse (pulsed scanners; default: the scanner file's max_returns).
    #[arg(long)]
    pub max_returns: Option<u32>,
    /// Scan the flat facets of curved elements instead of their smooth (round) surfaces.
    #[arg(long)]
    pub flat_surfaces: bool,
    /// CRS of the model's coordinates, written into LAS (WKT VLR) and E57: EPSG:<code> (the
    /// UTM zones of WGS 84 and ETRS89, 4326), a WKT string or @<file with WKT>; default: a
    /// local engineering CRS (the model's frame in metres).
    #[arg(long)]
    pub crs: Option<String>,
    /// Creation date written into the files (YYYY-MM-DD); default: SOURCE_DATE_EPOCH when set,
    /// else 2000-01-01, so runs stay reproducible.
    #[arg(long, value_name = "YYYY-MM-DD")]
    pub creation_date: Option<String>,
    /// Trace every sub-ray (no footprint shortcut; slower, differs only where an object smaller
    /// than the footprint sits inside it).
    #[arg(long)]
    pub trace_all_subrays: bool,
    /// Trace every central ray through the BVH instead of rasterising the scan grid
    /// (identical points; slower; for checking).
    #[arg(long)]
    pub trace_rays: bool,
    /// HELIOS++ asset search directory for XML surveys (repeatable; searched after the working
    /// directory).
    #[arg(long = "assets")]
    pub assets: Vec<PathBuf>,
    /// Write the scene and survey in HELIOS++ format into DIR (survey.xml, scene.xml,
    /// scanners.xml, platforms.xml, sceneparts/*.obj) instead of scanning.
    #[arg(long)]
    pub export_helios: Option<PathBuf>,
    /// --task, --tasks, --resume: a task's share of the scans, reusing finished ones.
    #[command(flatten)]
    pub share: TaskFlags,
}

impl ScanFlags {
    /// The survey library's overrides these flags say.
    pub fn overrides(self) -> survey::Overrides {
        survey::Overrides {
            models: self.models,
            up: self.up,
            scale: self.scale,
            curve_quality: self.curve_quality,
            chord_tolerance: self.chord_tolerance,
            scanner: self.scanner,
            resolution: self.resolution,
            pulse_rate: self.pulse_rate,
            pulse_freq: self.pulse_freq,
            scan_freq: self.scan_freq,
            head_rotation: self.head_rotation,
            hfov: self.hfov,
            positions: self.positions,
            seed: self.seed,
            format: self.format,
            ideal: self.ideal,
            subrays: self.subrays,
            merged: self.merged,
            pictures: self.pictures,
            realism: self.realism,
            subsample_voxel: self.subsample_voxel,
            subsample_min_distance: self.subsample_min_distance,
            out: self.out,
            taxonomy: self.taxonomy,
            label_level: self.label_level,
            split_level: self.split_level,
            materials: self.materials,
            max_returns: self.max_returns,
            flat_surfaces: self.flat_surfaces,
            crs: self.crs,
            creation_date: self.creation_date,
            trace_all_subrays: self.trace_all_subrays,
            trace_rays: self.trace_rays,
            assets: self.assets,
            export_helios: self.export_helios,
            share: self.share.request(),
        }
    }
}

/// `--task K|auto --tasks N --resume`, for `scan` and `dataset`.
#[derive(clap::Args, Debug, Default, Clone)]
pub struct TaskFlags {
    /// Run only this task's share (0-based; item i belongs to task i mod N), or `auto`: from
    /// SLURM_ARRAY_TASK_ID, JOB_COMPLETION_INDEX or AWS_BATCH_JOB_ARRAY_INDEX. Finish with
    /// `bim2scan survey merge OUT` (scans) or `bim2scan dataset merge DIR` (data sets).
    #[arg(long)]
    pub task: Option<String>,
    /// Number of tasks N of --task (auto: from SLURM_ARRAY_TASK_COUNT or
    /// AWS_BATCH_JOB_ARRAY_SIZE when not given).
    #[arg(long)]
    pub tasks: Option<u32>,
    /// Skip what is already done (valid part manifests and file checksums); redo the rest.
    #[arg(long)]
    pub resume: bool,
}

impl TaskFlags {
    /// The share these flags ask for.
    pub fn request(self) -> survey::TaskRequest {
        survey::TaskRequest {
            task: self.task,
            tasks: self.tasks,
            resume: self.resume,
        }
    }
}

/// `bim2scan survey …`: work on a survey's output folder.
#[derive(clap::Subcommand, Debug, Clone)]
pub enum SurveyCommand {
    /// Check that every scan of a run made as tasks (`scan --task K --tasks N`) is present and
    /// whole, then write labels.json, manifest.json and the merged and per-class clouds the
    /// plan asks for (from the scans' spools) as a local run does.
    Merge {
        /// The output folder the tasks wrote.
        out: PathBuf,
    },
}
