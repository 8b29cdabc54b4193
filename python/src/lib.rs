//! `bim2scan._native`: the Python bindings. Every function calls the Rust library (a survey
//! through `survey::run`, clouds through `io`'s readers, evaluation through `eval::evaluate`);
//! nothing is re-implemented here. Arrays are handed to numpy without copies (numpy takes the
//! Rust buffers), the GIL is released while scanning and Ctrl-C cancels the survey.

use numpy::{PyArray1, PyArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

create_exception!(
    _native,
    Bim2ScanError,
    PyException,
    "An error of bim2scan (bad input, unreadable file …), with the library's message."
);

fn err(e: impl std::fmt::Display) -> PyErr {
    Bim2ScanError::new_err(e.to_string())
}

/// The survey progress seen from Python: nothing printed, cancelled by Ctrl-C.
#[derive(Default)]
struct Cancel(AtomicBool);

impl survey::Progress for Cancel {
    fn cancel_flag(&self) -> &AtomicBool {
        &self.0
    }
}

/// One scan's points and labels, as numpy arrays (one row per point).
#[pyclass(module = "bim2scan", get_all)]
struct Scan {
    /// float64 N×3, world coordinates (m).
    xyz: PyObject,
    /// uint16 N.
    intensity: PyObject,
    /// uint16 N, taxonomy level 1.
    class_l1: PyObject,
    /// uint16 N, level 2.
    class_l2: PyObject,
    /// uint16 N, level 3.
    class_l3: PyObject,
    /// uint32 N, instance id (labels.json `instances`; 0 = none).
    instance: PyObject,
    /// float32 N, measured range (m).
    range: PyObject,
    /// float32 N, incidence angle (degrees).
    incidence: PyObject,
    /// uint32 N, mirror line of the pulse.
    line: PyObject,
    /// uint32 N, sample within the line.
    sample: PyObject,
    /// uint8 N, return number (1-based).
    return_number: PyObject,
    /// uint16 N, scan index.
    scan_id: PyObject,
    /// float64 N, GPS time (s).
    gps_time: PyObject,
    /// float64 4×4, scanner pose (world from scanner), identity when unknown.
    pose: PyObject,
    /// labels.json as dicts (classes, instances), None when unknown.
    labels: PyObject,
    /// The file the scan was read from.
    path: String,
}

#[pymethods]
impl Scan {
    fn __len__(&self, py: Python<'_>) -> PyResult<usize> {
        self.intensity.bind(py).len()
    }
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!("Scan({} points, {})", self.__len__(py)?, self.path))
    }
}

fn array<T: numpy::Element>(py: Python<'_>, v: Vec<T>) -> PyObject {
    PyArray1::from_vec(py, v).into_any().unbind()
}

/// Reads `path` (LAS/LAZ/PLY/E57) into a [`Scan`]; `labels` is labels.json's text, `pose` the pose.
fn scan_of(py: Python<'_>, path: &Path, labels: Option<String>, pose: [f64; 16]) -> PyResult<Scan> {
    let c = py.allow_threads(|| io::read_points(path)).map_err(err)?;
    scan_from(py, c, path, labels, pose)
}

/// A [`Scan`] of columns (handed to numpy without copies).
fn scan_from(
    py: Python<'_>,
    c: io::PointColumns,
    path: &Path,
    labels: Option<String>,
    pose: [f64; 16],
) -> PyResult<Scan> {
    let n = c.len();
    let xyz = PyArray1::from_vec(py, c.xyz)
        .reshape([n, 3])?
        .into_any()
        .unbind();
    let pose = PyArray1::from_vec(py, pose.to_vec())
        .reshape([4, 4])?
        .call_method0("transpose")?
        .call_method0("copy")?
        .unbind();
    let labels = match labels {
        Some(t) => py.import("json")?.call_method1("loads", (t,))?.unbind(),
        None => py.None(),
    };
    Ok(Scan {
        xyz,
        intensity: array(py, c.intensity),
        class_l1: array(py, c.class_l1),
        class_l2: array(py, c.class_l2),
        class_l3: array(py, c.class_l3),
        instance: array(py, c.instance),
        range: array(py, c.range),
        incidence: array(py, c.incidence),
        line: array(py, c.line),
        sample: array(py, c.sample),
        return_number: array(py, c.return_number),
        scan_id: array(py, c.scan_id),
        gps_time: array(py, c.gps_time),
        pose,
        labels,
        path: path.display().to_string(),
    })
}

/// Column-major 4×4 of a scanner at `position` turned by `heading_deg` about z.
fn pose_matrix(position: [f64; 3], heading_deg: f64) -> [f64; 16] {
    let m = glam::DMat4::from_translation(glam::DVec3::from_array(position))
        * glam::DMat4::from_rotation_z(heading_deg.to_radians());
    m.to_cols_array()
}

/// The scans' columns as their LAS files store them, by station index.
type Tapped = std::sync::Arc<std::sync::Mutex<BTreeMap<u32, io::PointColumns>>>;

/// Runs `plan` with the GIL released, in a worker thread, checking for Ctrl-C meanwhile;
/// returns the summary and every scan's columns, collected from the survey's scan taps while
/// it writes the (LAS) files: no read-back.
fn run_plan(
    py: Python<'_>,
    plan: survey::Plan,
    threads: Option<usize>,
) -> PyResult<(survey::Summary, BTreeMap<u32, io::PointColumns>)> {
    run_cancellable(py, threads, move |p| {
        let mut taps = Taps {
            inner: p,
            scans: Tapped::default(),
        };
        let summary = survey::run(&plan, &mut taps).map_err(|e| e.to_string())?;
        let scans = std::mem::take(&mut *taps.scans.lock().expect("taps lock"));
        Ok((summary, scans))
    })
}

/// A progress that taps every scan into columns.
struct Taps<'a> {
    inner: &'a mut dyn survey::Progress,
    scans: Tapped,
}

impl survey::Progress for Taps<'_> {
    fn cancel_flag(&self) -> &AtomicBool {
        self.inner.cancel_flag()
    }
    fn scan_tap(
        &self,
        station: &sim::Station,
        header: &io::SinkHeader,
    ) -> Option<Box<dyn io::PointSink>> {
        Some(Box::new(ColumnTap {
            index: station.index,
            offset: header.offset,
            scale: header.scale,
            columns: io::PointColumns::default(),
            into: self.scans.clone(),
        }))
    }
}

/// One scan's points as the LAS file stores them.
struct ColumnTap {
    index: u32,
    offset: glam::DVec3,
    scale: f64,
    columns: io::PointColumns,
    into: Tapped,
}

impl io::PointSink for ColumnTap {
    fn write(&mut self, points: &[io::ScanPoint]) -> Result<(), io::IoError> {
        for p in points {
            io::las::writer::push_as_stored(&mut self.columns, p, self.offset, self.scale);
        }
        Ok(())
    }
    fn finish(self: Box<Self>) -> Result<io::SinkSummary, io::IoError> {
        let n = self.columns.len() as u64;
        self.into
            .lock()
            .expect("taps lock")
            .insert(self.index, self.columns);
        Ok(io::SinkSummary {
            points: n,
            ..Default::default()
        })
    }
}

/// Runs `work` with the GIL released in a worker thread (in a pool of `threads` if given),
/// checking for Ctrl-C meanwhile: a signal sets the cancel flag `work` reports through and
/// waits for it to stop.
fn run_cancellable<T: Send + 'static>(
    py: Python<'_>,
    threads: Option<usize>,
    work: impl FnOnce(&mut dyn survey::Progress) -> Result<T, String> + Send + 'static,
) -> PyResult<T> {
    let cancel = std::sync::Arc::new(Cancel::default());
    let worker = {
        let cancel = cancel.clone();
        std::thread::spawn(move || -> Result<T, String> {
            let run = || work(&mut CancelRef(&cancel));
            match threads {
                Some(t) => rayon::ThreadPoolBuilder::new()
                    .num_threads(t.max(1))
                    .build()
                    .map_err(|e| e.to_string())?
                    .install(run),
                None => run(),
            }
        })
    };
    loop {
        if worker.is_finished() {
            break;
        }
        py.allow_threads(|| std::thread::sleep(std::time::Duration::from_millis(20)));
        if let Err(e) = py.check_signals() {
            cancel.0.store(true, Ordering::SeqCst);
            let _ = py.allow_threads(|| worker.join());
            return Err(e);
        }
    }
    let result = py
        .allow_threads(|| worker.join())
        .map_err(|_| err("the worker thread panicked"))?;
    result.map_err(err)
}

/// A borrowed [`Cancel`] as a `Progress`.
struct CancelRef<'a>(&'a Cancel);

impl survey::Progress for CancelRef<'_> {
    fn cancel_flag(&self) -> &AtomicBool {
        &self.0 .0
    }
}

/// Where a run writes: `out`, or a temporary folder removed after reading.
fn out_dir(out: Option<PathBuf>) -> PyResult<(PathBuf, Option<tempfile::TempDir>)> {
    match out {
        Some(o) => Ok((o, None)),
        None => {
            let t = tempfile::Builder::new()
                .prefix("bim2scan-")
                .tempdir()
                .map_err(err)?;
            Ok((t.path().to_owned(), Some(t)))
        }
    }
}

/// Every scan of a finished survey in `out`, from the columns tapped while it ran.
fn scans_of(
    py: Python<'_>,
    s: &survey::Summary,
    mut tapped: BTreeMap<u32, io::PointColumns>,
    out: &Path,
) -> PyResult<Vec<Scan>> {
    let labels = std::fs::read_to_string(out.join("labels.json")).ok();
    let manifest = survey::manifest::Manifest::read(&out.join("manifest.json")).map_err(err)?;
    s.scans
        .iter()
        .enumerate()
        .map(|(i, x)| {
            let pose = manifest
                .scans
                .get(i)
                .map_or(pose_matrix([0.0; 3], 0.0), |e| {
                    pose_matrix(e.position, e.heading_deg)
                });
            match tapped.remove(&(i as u32)) {
                Some(c) => scan_from(py, c, &x.file, labels.clone(), pose),
                None => scan_of(py, &x.file, labels.clone(), pose),
            }
        })
        .collect()
}

/// A position as `"x,y,z[,heading]"`: a string as given, or a sequence of 3 or 4 numbers.
fn position_text(p: &Bound<'_, PyAny>) -> PyResult<String> {
    if let Ok(s) = p.extract::<String>() {
        return Ok(s);
    }
    let v: Vec<f64> = p.extract().map_err(|_| {
        err(format!(
            "a position is \"x,y,z[,heading]\" or (x, y, z[, heading]), got {p}"
        ))
    })?;
    if !(3..=4).contains(&v.len()) {
        return Err(err(format!(
            "a position has 3 or 4 numbers (x, y, z[, heading]), got {}",
            v.len()
        )));
    }
    Ok(v.iter()
        .map(|x| format!("{x:?}"))
        .collect::<Vec<_>>()
        .join(","))
}

/// Scans `models` from `positions` and returns one `Scan` per position. Unset options take
/// the survey library's defaults, as `bim2scan scan` does (the default scanner at its own
/// default resolution, seed 0, realism scanner).
#[pyfunction]
#[pyo3(signature = (models, positions, scanner=None, resolution=None, seed=None, realism=None, taxonomy=None, subrays=None, threads=None, out=None))]
#[allow(clippy::too_many_arguments)]
fn scan(
    py: Python<'_>,
    models: Vec<PathBuf>,
    positions: Vec<Bound<'_, PyAny>>,
    scanner: Option<String>,
    resolution: Option<String>,
    seed: Option<u64>,
    realism: Option<&str>,
    taxonomy: Option<PathBuf>,
    subrays: Option<u32>,
    threads: Option<usize>,
    out: Option<PathBuf>,
) -> PyResult<Vec<Scan>> {
    if models.is_empty() || positions.is_empty() {
        return Err(err("scan needs at least one model and one position"));
    }
    let (dir, _keep) = out_dir(out)?;
    let o = survey::Overrides {
        models,
        scanner,
        resolution,
        seed,
        realism: realism.map(str::parse).transpose().map_err(err)?,
        taxonomy,
        subrays,
        positions: positions
            .iter()
            .map(position_text)
            .collect::<PyResult<_>>()?,
        format: Some(io::Format::Las),
        out: Some(dir.clone()),
        ..Default::default()
    };
    let plan = survey::Plan::resolve(None, &o).map_err(err)?;
    let (summary, tapped) = run_plan(py, plan, threads)?;
    scans_of(py, &summary, tapped, &dir)
}

/// Runs a survey file (TOML or HELIOS++ XML) or a survey given as a dict (the TOML's
/// structure); returns its scans.
#[pyfunction]
#[pyo3(signature = (survey, out=None, threads=None))]
fn run_survey(
    py: Python<'_>,
    survey: &Bound<'_, PyAny>,
    out: Option<PathBuf>,
    threads: Option<usize>,
) -> PyResult<Vec<Scan>> {
    let (dir, _keep) = out_dir(out)?;
    let o = survey::Overrides {
        format: Some(io::Format::Las),
        out: Some(dir.clone()),
        ..Default::default()
    };
    let plan = if survey.is_instance_of::<PyDict>() {
        let text: String = py
            .import("json")?
            .call_method1("dumps", (survey,))?
            .extract()?;
        let sf: survey::SurveyFile =
            serde_json::from_str(&text).map_err(|e| err(format!("not a survey: {e}")))?;
        survey::Plan::merge(&sf, &o)
    } else {
        let p: PathBuf = survey.extract()?;
        survey::Plan::resolve(Some(&p), &o)
    }
    .map_err(err)?;
    let (summary, tapped) = run_plan(py, plan, threads)?;
    scans_of(py, &summary, tapped, &dir)
}

/// Reads a LAS/LAZ/PLY/E57 cloud bim2scan wrote, every field (labels from the labels.json beside it).
#[pyfunction]
fn read(py: Python<'_>, path: PathBuf) -> PyResult<Scan> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    if !matches!(ext.as_deref(), Some("las" | "laz" | "ply" | "e57")) {
        return Err(err(format!(
            "{}: bim2scan.read reads LAS, LAZ, PLY and E57 (every field they store); write scans as las, laz, ply or e57",
            path.display()
        )));
    }
    if !path.exists() {
        return Err(err(format!("{}: no such file", path.display())));
    }
    let labels = path
        .parent()
        .and_then(|d| std::fs::read_to_string(d.join("labels.json")).ok());
    scan_of(py, &path, labels, pose_matrix([0.0; 3], 0.0))
}

/// Writes a generated plant: `out` (IFC4) and `<stem>.survey.toml` beside it. Returns both
/// paths.
#[pyfunction]
#[pyo3(signature = (size=None, seed=None, out=None, resolution=None, variety=None))]
fn generate_plant(
    size: Option<&str>,
    seed: Option<u64>,
    out: Option<PathBuf>,
    resolution: Option<&str>,
    variety: Option<&str>,
) -> PyResult<(PathBuf, PathBuf)> {
    let variety: plantgen::Variety = variety
        .map(str::parse)
        .transpose()
        .map_err(err)?
        .unwrap_or_default();
    let out = out.unwrap_or_else(|| PathBuf::from("plant.ifc"));
    let size: plantgen::Size = match size {
        Some(s) => s.parse().map_err(err)?,
        None => plantgen::Size::default(),
    };
    let seed = seed.unwrap_or(plantgen::DEFAULT_SEED);
    let resolution = resolution.unwrap_or(survey::GENERATED_SURVEY_RESOLUTION);
    let plant = plantgen::generate(&plantgen::PlantParams::drawn(size, seed, variety));
    let survey = survey::write_generated_plant(&out, &plant, resolution, seed).map_err(err)?;
    Ok((out, survey))
}

/// Evaluates clouds against a model; returns metrics.json as a dict (the report goes to `out`).
#[pyfunction]
#[pyo3(signature = (clouds, model=None, out=None, radius=None))]
fn evaluate(
    py: Python<'_>,
    clouds: Vec<PathBuf>,
    model: Option<PathBuf>,
    out: Option<PathBuf>,
    radius: Option<f64>,
) -> PyResult<PyObject> {
    let radius = radius.unwrap_or(eval::DEFAULT_DENSITY_RADIUS_M);
    let (dir, _keep) = out_dir(out)?;
    let first = clouds
        .first()
        .ok_or_else(|| err("evaluate needs at least one cloud"))?
        .clone();
    let model = match model {
        Some(m) => Some(import::load(&m, &import::ImportOptions::default()).map_err(err)?),
        None => None,
    };
    let labels = first
        .parent()
        .map(|d| d.join("labels.json"))
        .filter(|p| p.exists());
    let run = survey::manifest::Manifest::run_beside(&first);
    let req = eval::EvalRequest {
        clouds,
        model,
        reference: None,
        radius,
        coverage_distance: None,
        out: dir.clone(),
        labels,
        run,
        view: None,
    };
    py.allow_threads(|| eval::evaluate(&req)).map_err(err)?;
    let text = std::fs::read_to_string(dir.join("metrics.json")).map_err(err)?;
    Ok(py.import("json")?.call_method1("loads", (text,))?.unbind())
}

/// Makes a data set (`bim2scan dataset`): generated plants (or `models`) × their surveys in
/// the `layout` under `out`; returns dataset.json as a dict.
#[pyfunction]
#[pyo3(signature = (out, layout=None, plants=None, size=None, seed=None, models=None, positions=None, scanner=None, resolution=None, realism=None, scene=None, subsample_voxel=None, split=None, level=None, taxonomy=None, threads=None, split_seed=None, variety=None))]
#[allow(clippy::too_many_arguments)]
fn make_dataset(
    py: Python<'_>,
    out: PathBuf,
    layout: Option<&str>,
    plants: Option<u32>,
    size: Option<&str>,
    seed: Option<u64>,
    models: Option<Vec<PathBuf>>,
    positions: Option<u32>,
    scanner: Option<String>,
    resolution: Option<String>,
    realism: Option<&str>,
    scene: Option<&str>,
    subsample_voxel: Option<f64>,
    split: Option<(f64, f64, f64)>,
    level: Option<u8>,
    taxonomy: Option<PathBuf>,
    threads: Option<usize>,
    split_seed: Option<u64>,
    variety: Option<&str>,
) -> PyResult<PyObject> {
    // Every unset option is the data set library's default (`dataset::Request::default`).
    let d = dataset::Request::default();
    let seed = seed.unwrap_or(dataset::DEFAULT_SEED);
    let req = dataset::Request {
        layout: layout
            .map(str::parse)
            .transpose()
            .map_err(err)?
            .unwrap_or(d.layout),
        inputs: match models {
            Some(paths) => dataset::Inputs::Files {
                paths,
                positions: positions.unwrap_or(dataset::DEFAULT_MODEL_POSITIONS),
            },
            None => dataset::Inputs::Generated {
                count: plants.unwrap_or(dataset::DEFAULT_PLANTS),
                size: size.unwrap_or(dataset::DEFAULT_SIZE).to_ascii_lowercase(),
                seed,
                positions,
                variety: variety
                    .map(str::parse)
                    .transpose()
                    .map_err(err)?
                    .unwrap_or_default(),
            },
        },
        scanner,
        resolution: resolution.or(d.resolution),
        realism: realism
            .map(str::parse)
            .transpose()
            .map_err(err)?
            .unwrap_or(d.realism),
        scene: scene
            .map(str::parse)
            .transpose()
            .map_err(err)?
            .unwrap_or(d.scene),
        subsample_voxel,
        split: match split {
            Some((train, val, test)) => dataset::SplitFractions { train, val, test },
            None => d.split,
        },
        level: level.unwrap_or(d.level),
        taxonomy,
        split_seed: split_seed.unwrap_or(seed),
    };
    let dir = out.clone();
    run_cancellable(py, threads, move |p| {
        dataset::make(&req, &dir, p).map_err(|e| e.to_string())
    })?;
    let text = std::fs::read_to_string(out.join("dataset.json")).map_err(err)?;
    Ok(py.import("json")?.call_method1("loads", (text,))?.unbind())
}

/// Per-point geometric features of `xyz` (N × 3, float64): the eigenvalue features at each
/// radius, height above the local ground and, when given, intensity and range as channels.
#[pyfunction]
#[pyo3(signature = (xyz, radii = None, ground_cell = None, pyramid = None, intensity = None, range = None))]
#[pyo3(name = "features")]
fn point_features<'py>(
    py: Python<'py>,
    xyz: numpy::PyReadonlyArray2<'py, f64>,
    radii: Option<Vec<f64>>,
    ground_cell: Option<f64>,
    pyramid: Option<f64>,
    intensity: Option<numpy::PyReadonlyArray1<'py, f32>>,
    range: Option<numpy::PyReadonlyArray1<'py, f32>>,
) -> PyResult<Bound<'py, PyDict>> {
    let a = xyz.as_array();
    if a.ncols() != 3 {
        return Err(err(format!("xyz must be N × 3, got {:?}", a.shape())));
    }
    let points: Vec<[f64; 3]> = a.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect();
    let d = ::features::FeatureOptions::default();
    let opts = ::features::FeatureOptions {
        radii: radii.unwrap_or(d.radii),
        ground_cell: ground_cell.unwrap_or(d.ground_cell),
        pyramid: pyramid.unwrap_or(d.pyramid),
    };
    let f = py
        .allow_threads(|| ::features::compute(&points, &opts))
        .map_err(err)?;
    let out = PyDict::new(py);
    for (name, column) in f.names.into_iter().zip(f.columns) {
        out.set_item(name, array(py, column))?;
    }
    for (name, channel) in [("intensity", intensity), ("range", range)] {
        if let Some(c) = channel {
            let v = c.as_array().to_vec();
            if v.len() != points.len() {
                return Err(err(format!(
                    "{name} has {} values for {} points",
                    v.len(),
                    points.len()
                )));
            }
            out.set_item(name, array(py, v))?;
        }
    }
    Ok(out)
}

/// Calibrates a scanner from real scans (`bim2scan calibrate`): the estimates of every scan
/// (calibration.json's structure: keys name each quantity and its unit) as a dict, with the
/// scanner file `scan` accepts as text under `scanner_toml`.
#[pyfunction]
#[pyo3(signature = (scans, position=None, base=None))]
fn calibrate(
    py: Python<'_>,
    scans: Vec<PathBuf>,
    position: Option<(f64, f64, f64)>,
    base: Option<String>,
) -> PyResult<PyObject> {
    let req = calib::CalibrationRequest {
        scans,
        position: position.map(|(x, y, z)| [x, y, z]),
        base,
    };
    let (cal, toml) = py
        .allow_threads(|| {
            let cal = calib::calibrate(&req)?;
            let toml = calib::scanner_file::write(&cal, "calibrated")?;
            Ok::<_, calib::CalibError>((cal, toml))
        })
        .map_err(err)?;
    let mut value = serde_json::to_value(&cal).map_err(err)?;
    value["scanner_toml"] = serde_json::Value::String(toml);
    let text = serde_json::to_string(&value).map_err(err)?;
    Ok(py.import("json")?.call_method1("loads", (text,))?.unbind())
}

/// The realism fingerprint of a synthetic scan against a real one (as `eval --reference`):
/// the calibration's statistics of both, side by side with their ratio, as a dict.
#[pyfunction]
#[pyo3(signature = (synthetic, real, position=None, real_position=None))]
fn fingerprint(
    py: Python<'_>,
    synthetic: PathBuf,
    real: PathBuf,
    position: Option<(f64, f64, f64)>,
    real_position: Option<(f64, f64, f64)>,
) -> PyResult<PyObject> {
    let p = |q: Option<(f64, f64, f64)>| q.map(|(x, y, z)| [x, y, z]);
    let f = py
        .allow_threads(|| {
            let s = calib::calibrate_first(&synthetic, p(position))?;
            let r = calib::calibrate_first(&real, p(real_position))?;
            Ok::<_, calib::CalibError>(calib::fingerprint::compare(&s, &r))
        })
        .map_err(err)?;
    let text = serde_json::to_string(&f).map_err(err)?;
    Ok(py.import("json")?.call_method1("loads", (text,))?.unbind())
}

/// Draws a confusion matrix PNG (rows: true class, columns: predicted; `counts` n × n).
#[pyfunction]
fn plot_confusion(
    path: PathBuf,
    title: &str,
    names: Vec<String>,
    counts: Vec<Vec<u64>>,
) -> PyResult<()> {
    pictures::chart::confusion(&path, title, &names, &counts).map_err(err)
}

/// The native module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("Bim2ScanError", m.py().get_type::<Bim2ScanError>())?;
    m.add_class::<Scan>()?;
    m.add_function(wrap_pyfunction!(scan, m)?)?;
    m.add_function(wrap_pyfunction!(run_survey, m)?)?;
    m.add_function(wrap_pyfunction!(read, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(fingerprint, m)?)?;
    m.add_function(wrap_pyfunction!(generate_plant, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(make_dataset, m)?)?;
    m.add_function(wrap_pyfunction!(point_features, m)?)?;
    m.add_function(wrap_pyfunction!(plot_confusion, m)?)?;
    Ok(())
}
