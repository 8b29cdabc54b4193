//! Evaluation of point clouds: surface density, distance to model, coverage, class split, pipe
//! cross-sections; side-by-side comparison with a real scan; PNG plots, `metrics.json`,
//! `report.md` and a self-contained `report.html`.
//!
//! Density counts the points within a sphere of radius r around each point, the point itself
//! included (as CloudCompare does), divided by πr² (points per m²). Distances to the model are
//! exact point-to-triangle distances through the scene's BVH; signed distances are positive on
//! the side the triangle's winding faces (outside of closed solids).
#![deny(missing_docs)]

pub mod bench;
pub mod cloud;
pub mod coverage;
pub mod figures;
pub mod grid;
pub mod metrics;
mod pipes;
mod report;

use cloud::Cloud;
use geom::DVec3;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub use cloud::{read_cloud, CloudError};

/// Summary statistics of a distribution.
#[derive(Clone, Debug, Default, Serialize, serde::Deserialize, PartialEq)]
pub struct Stats {
    /// Count.
    pub n: usize,
    /// Median.
    pub median: f64,
    /// 25th percentile.
    pub p25: f64,
    /// 75th percentile.
    pub p75: f64,
    /// 95th percentile.
    #[serde(default)]
    pub p95: f64,
    /// Mean.
    pub mean: f64,
    /// Maximum.
    pub max: f64,
}

/// Statistics of `v` (sorted in place).
pub fn stats(v: &mut [f64]) -> Stats {
    if v.is_empty() {
        return Stats::default();
    }
    v.par_sort_unstable_by(|a, b| a.total_cmp(b));
    let q = |f: f64| {
        let pos = f * (v.len() - 1) as f64;
        let (i, t) = (pos.floor() as usize, pos.fract());
        v[i] * (1.0 - t) + v[(i + 1).min(v.len() - 1)] * t
    };
    Stats {
        n: v.len(),
        median: q(0.5),
        p25: q(0.25),
        p75: q(0.75),
        p95: q(0.95),
        mean: v.iter().sum::<f64>() / v.len() as f64,
        max: v[v.len() - 1],
    }
}

/// Per-point surface density (points per m²) at radius `r`.
pub fn density(c: &Cloud, r: f64) -> Vec<f64> {
    let area = std::f64::consts::PI * r * r;
    grid::count_all_within(&c.xyz, r as f32)
        .into_iter()
        .map(|n| n as f64 / area)
        .collect()
}

/// Per-point (unsigned, signed) distance to the model, searched up to `max_d`: to the exact
/// curved surface where the nearest facet lies on one, else to the facet.
pub fn distance_to_model(c: &Cloud, scene: &scene::Scene, max_d: f64) -> Vec<(f64, f64)> {
    scene.distances_exact(c.len(), |i| c.world(i), max_d)
}

/// The density radius unless asked otherwise (m).
pub const DEFAULT_DENSITY_RADIUS_M: f64 = 0.05;

/// The realism fingerprint of `cloud` against the real scan `reference`: both calibrated on
/// their grids by the same functions (`calib`). The synthetic cloud's scan position is the
/// survey's first (from its run record) when its file records no pose.
fn fingerprint(
    cloud: &std::path::Path,
    reference: &std::path::Path,
    run: Option<&metrics::Run>,
) -> Result<calib::fingerprint::Fingerprint, String> {
    let position = run.and_then(|r| r.positions.first()).map(|p| p.position);
    let s = calib::calibrate_first(cloud, position).map_err(|e| e.to_string())?;
    let r = calib::calibrate_first(reference, None).map_err(|e| e.to_string())?;
    Ok(calib::fingerprint::compare(&s, &r))
}

/// The fingerprint's curves, synthetic and real on one axis, one picture each.
fn fingerprint_plots(
    f: &calib::fingerprint::Fingerprint,
    out: &std::path::Path,
    images: &mut Vec<(String, String)>,
) {
    for c in &f.curves {
        let series = [
            pictures::chart::Series {
                name: "synthetic",
                colour: "#1f77b4",
                points: &c.synthetic,
            },
            pictures::chart::Series {
                name: "real",
                colour: "#d62728",
                points: &c.real,
            },
        ];
        let name = c.file_name();
        let title = format!("Realism: {}", c.quantity);
        if pictures::chart::lines(&out.join(&name), &title, &c.x_label, &c.y_label, &series).is_ok()
        {
            images.push((name, title));
        }
    }
}

/// What to evaluate.
pub struct EvalRequest {
    /// Cloud files.
    pub clouds: Vec<PathBuf>,
    /// The model (for distance, coverage and pipe sections).
    pub model: Option<geom::Model>,
    /// A real scan to compare with.
    pub reference: Option<PathBuf>,
    /// Density radius (m).
    pub radius: f64,
    /// Coverage distance (m); `None`: from the point spacing
    /// ([`coverage::distance_from_density`] of the densest cloud's median density).
    pub coverage_distance: Option<f64>,
    /// The survey that produced the clouds (its positions are drawn on the maps and cast
    /// from for the scannable surface).
    pub run: Option<metrics::Run>,
    /// Output directory.
    pub out: PathBuf,
    /// `labels.json` of the scans (class names, colours, instances).
    pub labels: Option<PathBuf>,
    /// The viewpoint of the perspective render (default: automatic).
    pub view: Option<figures::View>,
}

/// Errors of an evaluation.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A cloud could not be read.
    #[error(transparent)]
    Cloud(#[from] CloudError),
    /// Output could not be written.
    #[error(transparent)]
    Io(#[from] io::IoError),
    /// Features could not be computed.
    #[error(transparent)]
    Features(#[from] features::FeatureError),
    /// Something else.
    #[error("{0}")]
    Other(String),
}

struct ClassInfo {
    names: BTreeMap<(u8, u16), (String, String)>,
    /// (L1, L2) class ids of each instance id.
    instance_classes: BTreeMap<u32, [u16; 2]>,
    /// Name and GlobalId (or source id) of each instance id.
    instance_names: BTreeMap<u32, (String, String)>,
}

impl ClassInfo {
    fn load(p: Option<&Path>) -> ClassInfo {
        let mut names = BTreeMap::new();
        let mut instance_classes = BTreeMap::new();
        let mut instance_names = BTreeMap::new();
        // An unreadable labels.json leaves the classes unnamed (the report says "class N").
        if let Some(l) = p.and_then(|p| taxonomy::Labelling::read(p).ok()) {
            for c in l.classes {
                names.insert((c.level, c.id), (c.name, c.color));
            }
            for i in l.instances {
                instance_classes.insert(i.id, [i.class_l1, i.class_l2]);
                let id = if i.guid.is_empty() {
                    i.source_id.clone()
                } else {
                    i.guid.clone()
                };
                instance_names.insert(i.id, (i.name.clone(), id));
            }
        }
        ClassInfo {
            names,
            instance_classes,
            instance_names,
        }
    }
    fn name(&self, level: u8, id: u16) -> String {
        self.names
            .get(&(level, id))
            .map(|x| x.0.clone())
            .unwrap_or_else(|| {
                if id == 0 {
                    "unlabelled".into()
                } else {
                    format!("class {id}")
                }
            })
    }
    /// (name, colour) of each class of `level` that a point of `clouds` has.
    fn entries(&self, level: u8, clouds: &[Cloud]) -> Vec<(String, String)> {
        let k = level as usize - 1;
        let present: std::collections::BTreeSet<u16> = clouds
            .iter()
            .flat_map(|c| c.classes.iter().map(move |x| x[k]))
            .collect();
        present
            .into_iter()
            .map(|id| (self.name(level, id), self.color(level, id)))
            .collect()
    }
    fn color(&self, level: u8, id: u16) -> String {
        self.names
            .get(&(level, id))
            .map(|x| x.1.clone())
            .unwrap_or_else(|| "#808080".into())
    }
}

fn class_split(c: &Cloud, info: &ClassInfo) -> Vec<metrics::ClassShare> {
    let mut out = vec![];
    for level in 1..=3u8 {
        let mut m: BTreeMap<u16, u64> = BTreeMap::new();
        for cl in &c.classes {
            *m.entry(cl[(level - 1) as usize]).or_default() += 1;
        }
        for (id, n) in m {
            out.push(metrics::ClassShare {
                level,
                id,
                name: info.name(level, id),
                points: n,
                share: n as f64 / c.len().max(1) as f64,
            });
        }
    }
    out
}

fn pca_axis(pts: &[DVec3]) -> (DVec3, DVec3) {
    let n = pts.len().max(1) as f64;
    let c = pts.iter().fold(DVec3::ZERO, |a, p| a + *p) / n;
    // Power iteration on the covariance.
    let mut v = DVec3::new(0.57, 0.58, 0.59);
    for _ in 0..60 {
        let mut w = DVec3::ZERO;
        for p in pts {
            let d = *p - c;
            w += d * d.dot(v);
        }
        if w.length() < 1e-18 {
            break;
        }
        v = w.normalize();
    }
    (c, v)
}

/// Runs the evaluation and writes `metrics.json`, plots and reports into `req.out`. Returns the report path.
pub fn evaluate(req: &EvalRequest) -> Result<PathBuf, EvalError> {
    std::fs::create_dir_all(&req.out).map_err(|e| io::IoError::Write {
        path: req.out.clone(),
        source: e,
    })?;
    let info = ClassInfo::load(req.labels.as_deref());
    let scene = req.model.as_ref().map(scene::Scene::build);
    let mut clouds = vec![];
    for p in &req.clouds {
        let c = read_cloud(p)?;
        if c.is_empty() {
            return Err(EvalError::Other(format!(
                "{} has no points: there is nothing to measure (a scan from inside a solid or \
                 facing away from the model?)",
                p.display()
            )));
        }
        clouds.push(c);
    }
    let mut images: Vec<(String, String)> = vec![];
    figures::panoramas(req, &clouds, &info, &mut images);
    figures::perspective(req, &clouds, &info, &mut images);
    let mut cloud_json = vec![];
    let mut md_rows = vec![];
    let mut all_pipes: Vec<metrics::PipeSection> = vec![];
    let mut coverage_json = None;
    for (ci, c) in clouds.iter().enumerate() {
        let tag = format!("cloud{ci}");
        let m = cloud_metrics(c, scene.as_ref(), req, &info, &tag, &mut images);
        md_rows.push(m.clone());
        cloud_json.push(m);
    }
    if let (Some(model), Some(scene)) = (&req.model, &scene) {
        let refs: Vec<&Cloud> = clouds.iter().collect();
        let cov = survey_coverage(model, scene, &refs, &cloud_json, req, &info);
        for cj in &mut cloud_json {
            cj.coverage = Some(metrics::CloudCoverage {
                distance: cov.distance,
                share: cov.share,
                scope: "all clouds together".into(),
            });
        }
        coverage_json = Some(cov);
        // Pipe sections: the largest pipe elements.
        all_pipes = pipes::pipe_sections(model, &clouds, scene, &req.out, &mut images, 3);
    }
    // Reference comparison.
    let mut reference_json = None;
    if let Some(rp) = &req.reference {
        let rc = read_cloud(rp)?;
        let rm = cloud_metrics(&rc, scene.as_ref(), req, &info, "reference", &mut images);
        let (ab, ba) = if let Some(c0) = clouds.first() {
            (c2c(c0, &rc), c2c(&rc, c0))
        } else {
            (Stats::default(), Stats::default())
        };
        let (fingerprint, fingerprint_note) = match req.clouds.first() {
            Some(c0) => match fingerprint(c0, rp, req.run.as_ref()) {
                Ok(f) => (Some(f), None),
                Err(e) => (None, Some(e)),
            },
            None => (None, None),
        };
        if let Some(f) = &fingerprint {
            fingerprint_plots(f, &req.out, &mut images);
        }
        reference_json = Some(metrics::Reference {
            metrics: rm,
            cloud_to_reference: ab,
            reference_to_cloud: ba,
            fingerprint,
            fingerprint_note,
        });
    }
    let metrics = metrics::Metrics {
        tool: "bim2scan eval".into(),
        version: env!("CARGO_PKG_VERSION").into(),
        radius: req.radius,
        clouds: cloud_json,
        coverage: coverage_json,
        pipe_sections: all_pipes,
        reference: reference_json,
        run: req.run.clone(),
    };
    metrics.write(&req.out.join("metrics.json"))?;
    report::write_reports(&req.out, &metrics, &images)?;
    Ok(req.out.join("report.html"))
}

/// Coverage of the model by every cloud, at the requested distance or the one the densest
/// cloud's spacing suggests, with the scannable surface when the positions are known.
fn survey_coverage(
    model: &geom::Model,
    scene: &scene::Scene,
    clouds: &[&Cloud],
    metrics: &[metrics::CloudMetrics],
    req: &EvalRequest,
    info: &ClassInfo,
) -> metrics::Coverage {
    let settings = match req.coverage_distance {
        Some(d) => coverage::CoverageSettings {
            distance: d,
            source: "given",
        },
        None => coverage::CoverageSettings {
            distance: coverage::distance_from_density(
                metrics.iter().map(|m| m.density.median).fold(0.0, f64::max),
            ),
            source: "from the point spacing",
        },
    };
    let positions: Vec<DVec3> = req
        .run
        .iter()
        .flat_map(|r| r.positions.iter().map(|p| DVec3::from_array(p.position)))
        .collect();
    let sight = coverage::Sight {
        scene,
        positions: &positions,
    };
    let sight = (!positions.is_empty()).then_some(&sight);
    coverage::coverage_metrics(model, clouds, sight, &settings, info)
}

/// Cloud-to-cloud distance statistics: each point of `a` to its nearest point of `b`, within
/// 2 m (a k-d tree, kiddo: the distance is the same f32 sum of squares a grid search gives,
/// without the grid's cost for far neighbours).
fn c2c(a: &Cloud, b: &Cloud) -> Stats {
    use kiddo::immutable::float::kdtree::ImmutableKdTree;
    use kiddo::SquaredEuclidean;
    const MAX: f32 = 2.0;
    let mut d: Vec<f64> = Vec::new();
    if !b.xyz.is_empty() {
        let off = a.origin - b.origin;
        let tree: ImmutableKdTree<f32, u64, 3, 32> = ImmutableKdTree::new_from_slice(&b.xyz);
        d = a
            .xyz
            .par_iter()
            .filter_map(|p| {
                let q = [
                    p[0] + off.x as f32,
                    p[1] + off.y as f32,
                    p[2] + off.z as f32,
                ];
                let n = tree.nearest_one::<SquaredEuclidean>(&q);
                let dist = n.distance.sqrt();
                (dist <= MAX).then_some(dist as f64)
            })
            .collect();
    }
    stats(&mut d)
}

fn cloud_metrics(
    c: &Cloud,
    scene: Option<&scene::Scene>,
    req: &EvalRequest,
    info: &ClassInfo,
    tag: &str,
    images: &mut Vec<(String, String)>,
) -> metrics::CloudMetrics {
    let t0 = std::time::Instant::now();
    let dens = density(c, req.radius);
    eprintln!(
        "{}: density of {} points in {:.2} s",
        c.path,
        c.len(),
        t0.elapsed().as_secs_f64()
    );
    let mut dv = dens.clone();
    let ds = stats(&mut dv);
    let _ = pictures::chart::histogram(
        &req.out.join(format!("{tag}_density_hist.png")),
        &format!("Surface density, r = {} m", req.radius),
        "points per m²",
        &dens,
        60,
    );
    images.push((
        format!("{tag}_density_hist.png"),
        format!("{}: density histogram", c.path),
    ));
    let xy: Vec<(f64, f64)> = (0..c.len())
        .map(|i| (c.xyz[i][0] as f64, c.xyz[i][1] as f64))
        .collect();
    let markers = position_markers(c, req);
    let _ = pictures::chart::map(
        &req.out.join(format!("{tag}_density_map.png")),
        &xy,
        &dens,
        &pictures::chart::MapStyle {
            title: "density, top view (p1–p99; +: scanner positions)",
            unit: "points/m²",
            range: None,
            log: true,
            markers: &markers,
        },
    );
    images.push((
        format!("{tag}_density_map.png"),
        format!("{}: density map", c.path),
    ));
    // Per L1 class density.
    let mut per_class: BTreeMap<u16, Vec<f64>> = BTreeMap::new();
    for (i, d) in dens.iter().enumerate() {
        per_class.entry(c.classes[i][0]).or_default().push(*d);
    }
    let dens_class = per_class_l1_stats(per_class, info);
    let mut out = metrics::CloudMetrics {
        path: c.path.clone(),
        points: c.len(),
        density: metrics::Density {
            radius: req.radius,
            median: ds.median,
            p25: ds.p25,
            p75: ds.p75,
            mean: ds.mean,
            max: ds.max,
            per_class_l1: dens_class,
        },
        class_split: class_split(c, info),
        distance_to_model: None,
        coverage: None,
    };
    // Class split bars (L1).
    let mut l1: BTreeMap<u16, u64> = BTreeMap::new();
    for cl in &c.classes {
        *l1.entry(cl[0]).or_default() += 1;
    }
    let items: Vec<(String, f64, String)> = l1
        .iter()
        .map(|(&k, &n)| {
            (
                info.name(1, k),
                100.0 * n as f64 / c.len().max(1) as f64,
                info.color(1, k),
            )
        })
        .collect();
    let _ = pictures::chart::bars(
        &req.out.join(format!("{tag}_class_split.png")),
        "Class split (L1)",
        "% of points",
        &items,
    );
    images.push((
        format!("{tag}_class_split.png"),
        format!("{}: class split", c.path),
    ));
    out.distance_to_model = scene.map(|s| distance_metrics(c, s, req, info, tag, &xy, images));
    out
}

/// The survey's scanner positions in the frame of `c`'s points (x, y, name).
fn position_markers(c: &Cloud, req: &EvalRequest) -> Vec<(f64, f64, String)> {
    req.run
        .iter()
        .flat_map(|r| &r.positions)
        .map(|p| {
            (
                p.position[0] - c.origin.x,
                p.position[1] - c.origin.y,
                p.name.clone(),
            )
        })
        .collect()
}

/// Statistics of values grouped by L1 class id, in class id order.
fn per_class_l1_stats(
    per_class: BTreeMap<u16, Vec<f64>>,
    info: &ClassInfo,
) -> Vec<metrics::ClassStats> {
    per_class_stats(1, per_class, info)
}

/// Statistics of values grouped by class id of `level`, in class id order.
fn per_class_stats(
    level: u8,
    per_class: BTreeMap<u16, Vec<f64>>,
    info: &ClassInfo,
) -> Vec<metrics::ClassStats> {
    per_class
        .into_iter()
        .map(|(k, mut v)| metrics::ClassStats {
            level,
            id: k,
            name: info.name(level, k),
            stats: stats(&mut v),
        })
        .collect()
}

/// Distances of a cloud's points to the model: statistics (unsigned, signed, per L1 class), a
/// histogram and a top-down map.
fn distance_metrics(
    c: &Cloud,
    s: &scene::Scene,
    req: &EvalRequest,
    info: &ClassInfo,
    tag: &str,
    xy: &[(f64, f64)],
    images: &mut Vec<(String, String)>,
) -> metrics::Distance {
    let t0 = std::time::Instant::now();
    let d = distance_to_model(c, s, 5.0);
    eprintln!(
        "{}: distance to model of {} points in {:.2} s",
        c.path,
        c.len(),
        t0.elapsed().as_secs_f64()
    );
    let mut un: Vec<f64> = d.iter().map(|x| x.0).filter(|x| x.is_finite()).collect();
    let mut sg: Vec<f64> = d.iter().map(|x| x.1).filter(|x| x.is_finite()).collect();
    let unv = un.clone();
    let st = stats(&mut un);
    let ss = stats(&mut sg);
    let mut per_class: BTreeMap<u16, Vec<f64>> = BTreeMap::new();
    let mut per_l2: BTreeMap<u16, Vec<f64>> = BTreeMap::new();
    let mut per_instance: BTreeMap<u32, Vec<f64>> = BTreeMap::new();
    for (i, x) in d.iter().enumerate() {
        if x.0.is_finite() {
            per_class.entry(c.classes[i][0]).or_default().push(x.0);
            per_l2.entry(c.classes[i][1]).or_default().push(x.0);
            per_instance.entry(c.instance[i]).or_default().push(x.0);
        }
    }
    let pc = per_class_l1_stats(per_class, info);
    let per_class_l2 = per_class_stats(2, per_l2, info);
    let worst_elements = worst_elements(per_instance, info);
    let m = metrics::Distance {
        median: st.median,
        p25: st.p25,
        p75: st.p75,
        mean: st.mean,
        max: st.max,
        n: st.n,
        signed: ss.clone(),
        per_class_l1: pc,
        per_class_l2,
        worst_elements,
        beyond_5m: d.len() - st.n,
    };
    let logd: Vec<f64> = unv.iter().map(|x| x.max(1e-9).log10()).collect();
    let _ = pictures::chart::histogram(
        &req.out.join(format!("{tag}_distance_hist.png")),
        "Distance to model",
        "log10(distance / m)",
        &logd,
        60,
    );
    images.push((
        format!("{tag}_distance_hist.png"),
        format!("{}: distance to model histogram", c.path),
    ));
    let dd: Vec<f64> = d.iter().map(|x| x.0 * 1e3).collect();
    let markers = position_markers(c, req);
    let range = pictures::chart::robust_range(&dd).map(|(_, hi)| (0.0, hi.max(1e-3)));
    let _ = pictures::chart::map(
        &req.out.join(format!("{tag}_distance_map.png")),
        xy,
        &dd,
        &pictures::chart::MapStyle {
            title: "distance to model, top view (0–p99; +: scanner positions)",
            unit: "mm",
            range,
            log: false,
            markers: &markers,
        },
    );
    images.push((
        format!("{tag}_distance_map.png"),
        format!("{}: distance map", c.path),
    ));
    m
}

/// The ten elements (of at least 20 points) whose points lie farthest from the model, by
/// median distance: where the ground truth and the cloud disagree.
fn worst_elements(
    per_instance: BTreeMap<u32, Vec<f64>>,
    info: &ClassInfo,
) -> Vec<metrics::ElementDistance> {
    let mut v: Vec<metrics::ElementDistance> = per_instance
        .into_iter()
        .filter(|(id, d)| *id > 0 && d.len() >= 20)
        .map(|(id, mut d)| {
            let st = stats(&mut d);
            let (name, guid) = info
                .instance_names
                .get(&id)
                .cloned()
                .unwrap_or_else(|| (format!("instance {id}"), String::new()));
            let class = info
                .instance_classes
                .get(&id)
                .map(|k| info.name(2, k[1]))
                .unwrap_or_default();
            metrics::ElementDistance {
                instance: id,
                name,
                guid,
                class_l2: class,
                points: st.n,
                median: st.median,
                p95: st.p95,
            }
        })
        .collect();
    v.sort_by(|a, b| {
        b.median
            .total_cmp(&a.median)
            .then(a.instance.cmp(&b.instance))
    });
    v.truncate(10);
    v
}

#[cfg(test)]
mod tests;
