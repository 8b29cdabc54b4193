//! Evaluation of point clouds: surface density, distance to model, coverage, class split, pipe
//! cross-sections; side-by-side comparison with a real scan; PNG plots, `metrics.json`,
//! `report.md` and a self-contained `report.html`.
//!
//! Density counts the points within a sphere of radius r around each point, the point itself
//! included (as CloudCompare does), divided by πr² (points per m²). Distances to the model are
//! exact point-to-triangle distances through the scene's BVH; signed distances are positive on
//! the side the triangle's winding faces (outside of closed solids).
#![deny(missing_docs)]

pub mod cloud;
pub mod grid;
pub mod metrics;
pub mod plot;

use cloud::Cloud;
use geom::{DVec3, Rng};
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

/// Per-point (unsigned, signed) distance to the model, searched up to `max_d`.
pub fn distance_to_model(c: &Cloud, scene: &scene::Scene, max_d: f64) -> Vec<(f64, f64)> {
    (0..c.len())
        .into_par_iter()
        .map(|i| {
            scene
                .nearest(c.world(i), max_d)
                .map(|h| (h.distance, h.signed))
                .unwrap_or((f64::NAN, f64::NAN))
        })
        .collect()
}

/// Coverage of each element: (sampled area, covered area) from uniform surface samples.
pub fn coverage(
    model: &geom::Model,
    clouds: &[&Cloud],
    d: f64,
    max_samples: usize,
    seed: u64,
) -> Vec<(f64, f64)> {
    // One shared frame: the first cloud's origin.
    let Some(first) = clouds.first() else {
        return vec![(0.0, 0.0); model.elements.len()];
    };
    let origin = first.origin;
    let mut pts: Vec<[f32; 3]> = Vec::with_capacity(clouds.iter().map(|c| c.len()).sum());
    for c in clouds {
        let off = c.origin - origin;
        pts.extend(c.xyz.iter().map(|p| {
            [
                p[0] + off.x as f32,
                p[1] + off.y as f32,
                p[2] + off.z as f32,
            ]
        }));
    }
    let g = grid::Grid::new(&pts, d.max(0.005) as f32);
    let total_area: f64 = model.elements.iter().map(|e| e.mesh.area()).sum();
    let per_m2 = (max_samples as f64 / total_area.max(1e-9)).min(2500.0);
    model
        .elements
        .par_iter()
        .enumerate()
        .map(|(ei, e)| {
            let mut rng = Rng::new(geom::mix64(seed ^ ei as u64));
            let (mut sampled, mut covered) = (0.0, 0.0);
            for t in 0..e.mesh.triangle_count() {
                let [a, b, cc] = e.mesh.triangle(t);
                let area = geom::triangle_area(a, b, cc);
                let expect = area * per_m2;
                let n = expect.floor() as usize + usize::from(rng.uniform() < expect.fract());
                for _ in 0..n {
                    let (mut u, mut v) = (rng.uniform(), rng.uniform());
                    if u + v > 1.0 {
                        u = 1.0 - u;
                        v = 1.0 - v;
                    }
                    let p = a + (b - a) * u + (cc - a) * v - origin;
                    sampled += 1.0;
                    let mut hit = false;
                    g.for_each_within([p.x as f32, p.y as f32, p.z as f32], d as f32, |_, _| {
                        hit = true
                    });
                    if hit {
                        covered += 1.0;
                    }
                }
            }
            let w = if sampled > 0.0 {
                e.mesh.area() / sampled
            } else {
                0.0
            };
            (sampled * w, covered * w)
        })
        .collect()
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
    /// Coverage distance (m).
    pub coverage_distance: f64,
    /// Output directory.
    pub out: PathBuf,
    /// `labels.json` of the scans (class names, colours, instances).
    pub labels: Option<PathBuf>,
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
    let mut cloud_json = vec![];
    let mut md_rows = vec![];
    let mut all_pipes: Vec<metrics::PipeSection> = vec![];
    for (ci, c) in clouds.iter().enumerate() {
        let tag = format!("cloud{ci}");
        let m = cloud_metrics(c, scene.as_ref(), req, &info, &tag, &mut images);
        md_rows.push(m.clone());
        cloud_json.push(m);
    }
    // Coverage over all clouds together.
    let mut coverage_json = None;
    if let (Some(model), false) = (&req.model, clouds.is_empty()) {
        let refs: Vec<&Cloud> = clouds.iter().collect();
        let cov = coverage(model, &refs, req.coverage_distance, 2_000_000, 7);
        let (sa, ca): (f64, f64) = cov.iter().fold((0.0, 0.0), |a, c| (a.0 + c.0, a.1 + c.1));
        let mut least: Vec<(usize, f64, f64)> = cov
            .iter()
            .enumerate()
            .filter(|(_, c)| c.0 > 0.5)
            .map(|(i, c)| (i, c.1 / c.0, c.0))
            .collect();
        least.sort_by(|a, b| a.1.total_cmp(&b.1).then(b.2.total_cmp(&a.2)));
        let least_json: Vec<metrics::ElementCoverage> = least
            .iter()
            .take(20)
            .map(|&(i, s, a)| {
                let e = &model.elements[i];
                metrics::ElementCoverage {
                    element: i,
                    instance: i + 1,
                    name: e.name.clone(),
                    guid: e.attributes.get("guid").cloned(),
                    ifc_class: e.attributes.get("ifc_class").cloned(),
                    area_m2: a,
                    share: s,
                }
            })
            .collect();
        // Per class (levels 1 and 2), when labels.json maps instances (element index + 1) to classes.
        let mut per_class: BTreeMap<(u8, u16), (f64, f64)> = BTreeMap::new();
        for (i, c) in cov.iter().enumerate() {
            if let Some(cl) = info.instance_classes.get(&(i as u32 + 1)) {
                for (lv, id) in [(1u8, cl[0]), (2u8, cl[1])] {
                    let e = per_class.entry((lv, id)).or_default();
                    e.0 += c.0;
                    e.1 += c.1;
                }
            }
        }
        let per_class_json: Vec<metrics::ClassCoverage> = per_class
            .iter()
            .map(|(&(lv, id), &(a, c))| metrics::ClassCoverage {
                level: lv,
                id,
                name: info.name(lv, id),
                area_m2: a,
                share: if a > 0.0 { c / a } else { 0.0 },
            })
            .collect();
        let share = if sa > 0.0 { ca / sa } else { 0.0 };
        coverage_json = Some(metrics::Coverage {
            distance: req.coverage_distance,
            share,
            area_m2: sa,
            covered_m2: ca,
            per_class: per_class_json,
            least_covered: least_json,
        });
        for cj in &mut cloud_json {
            cj.coverage = Some(metrics::CloudCoverage {
                distance: req.coverage_distance,
                share,
                scope: "all clouds together".into(),
            });
        }
        // Pipe sections: the largest pipe elements.
        all_pipes = pipe_sections(
            model,
            &clouds,
            scene.as_ref().expect("scene with model"),
            &req.out,
            &mut images,
            3,
        );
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
        reference_json = Some(metrics::Reference {
            metrics: rm,
            cloud_to_reference: ab,
            reference_to_cloud: ba,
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
    };
    metrics.write(&req.out.join("metrics.json"))?;
    write_reports(&req.out, &metrics, &images)?;
    Ok(req.out.join("report.html"))
}

fn c2c(a: &Cloud, b: &Cloud) -> Stats {
    let off = a.origin - b.origin;
    let g = grid::Grid::new(&b.xyz, 0.1);
    let mut d: Vec<f64> = a
        .xyz
        .par_iter()
        .map(|p| {
            g.nearest(
                [
                    p[0] + off.x as f32,
                    p[1] + off.y as f32,
                    p[2] + off.z as f32,
                ],
                2.0,
            )
            .map(|x| x as f64)
            .unwrap_or(f64::NAN)
        })
        .filter(|x| x.is_finite())
        .collect();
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
    let _ = plot::histogram(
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
    let _ = plot::map(
        &req.out.join(format!("{tag}_density_map.png")),
        "density (points/m², top view)",
        &xy,
        &dens,
        ds.p25 * 0.5,
        ds.p75 * 1.5,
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
    let _ = plot::bars(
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
    let _ = plot::histogram(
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
    let dd: Vec<f64> = d.iter().map(|x| x.0).collect();
    let _ = plot::map(
        &req.out.join(format!("{tag}_distance_map.png")),
        "distance to model (m, top view)",
        xy,
        &dd,
        0.0,
        (st.p75 * 3.0).max(1e-6),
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

fn pipe_sections(
    model: &geom::Model,
    clouds: &[Cloud],
    scene: &scene::Scene,
    out: &Path,
    images: &mut Vec<(String, String)>,
    n: usize,
) -> Vec<metrics::PipeSection> {
    let is_pipe = |e: &geom::Element| {
        e.attributes
            .get("ifc_class")
            .is_some_and(|c| c == "IfcPipeSegment" || c == "IfcFlowSegment")
            || e.label_source.to_ascii_lowercase().contains("pipe")
    };
    let mut pipes: Vec<(usize, f64)> = model
        .elements
        .iter()
        .enumerate()
        .filter(|(_, e)| is_pipe(e))
        .map(|(i, e)| (i, e.mesh.area()))
        .collect();
    pipes.sort_by(|a, b| b.1.total_cmp(&a.1));
    // Pick the most-scanned among the largest candidates.
    let mut counts: Vec<(usize, usize)> = pipes
        .iter()
        .take(40)
        .map(|&(i, _)| {
            (
                i,
                clouds
                    .iter()
                    .map(|c| c.instance.iter().filter(|&&x| x as usize == i + 1).count())
                    .sum(),
            )
        })
        .collect();
    counts.sort_by_key(|c| std::cmp::Reverse(c.1));
    let mut res = vec![];
    for &(ei, npts) in counts.iter().take(n) {
        if npts < 20 {
            continue;
        }
        let e = &model.elements[ei];
        let (c, axis) = pca_axis(&e.mesh.positions);
        let (u, v) = geom::orthonormal_basis(axis);
        let radius = e
            .mesh
            .positions
            .iter()
            .map(|p| {
                let d = *p - c;
                (d - axis * d.dot(axis)).length()
            })
            .fold(0.0, f64::max);
        let mut pts2 = vec![];
        let mut circ = vec![];
        let mut mesh_d = vec![];
        for cl in clouds {
            for i in 0..cl.len() {
                if cl.instance[i] as usize != ei + 1 {
                    continue;
                }
                let w = cl.world(i);
                let d = w - c;
                let q = d - axis * d.dot(axis);
                pts2.push((q.dot(u), q.dot(v)));
                circ.push(q.length() - radius);
                if let Some(h) = scene.nearest(w, 1.0) {
                    mesh_d.push(h.signed);
                }
            }
        }
        let tag = format!("pipe{}", res.len());
        let _ = plot::section(
            &out.join(format!("{tag}_section.png")),
            &format!("{} — cross-section", e.name),
            &pts2,
            radius,
        );
        images.push((
            format!("{tag}_section.png"),
            format!(
                "pipe {}: points projected on the cross-section (red: ideal circle)",
                e.name
            ),
        ));
        let _ = plot::histogram(
            &out.join(format!("{tag}_residuals.png")),
            &format!("{}: radial residual vs ideal circle", e.name),
            "m",
            &circ,
            50,
        );
        images.push((
            format!("{tag}_residuals.png"),
            format!("pipe {}: residuals against the ideal circle", e.name),
        ));
        let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt();
        let mut cs = circ.clone();
        let mut ms = mesh_d.clone();
        res.push(metrics::PipeSection {
            element: ei,
            instance: ei + 1,
            name: e.name.clone(),
            guid: e.attributes.get("guid").cloned(),
            radius,
            points: pts2.len(),
            residual_circle: metrics::Residual {
                rms: rms(&circ),
                stats: stats(&mut cs),
            },
            residual_mesh: metrics::Residual {
                rms: rms(&mesh_d),
                stats: stats(&mut ms),
            },
        });
    }
    res
}

/// The run a report is about, from the `manifest.json` beside the first cloud: scanner,
/// resolution, pulses, realism, seed, positions, version and the inputs' checksums.
fn metadata_block(m: &metrics::Metrics) -> String {
    let Some(first) = m.clouds.first() else {
        return String::new();
    };
    let dir = Path::new(&first.path).parent().unwrap_or(Path::new("."));
    let Ok(text) = std::fs::read(dir.join("manifest.json")) else {
        return String::new();
    };
    let Ok(v) = serde_json::from_slice::<serde_json::Value>(&text) else {
        return String::new();
    };
    let s = |p: &str| {
        v.pointer(p).map_or("-".to_string(), |x| {
            x.to_string().trim_matches('"').to_string()
        })
    };
    let mut out = format!(
        "**Run**: bim2scan {}, scanner {} ({}), {} pulses per scan, realism {}, ideal {}, seed {}, {} positions.\n\n",
        s("/version"),
        s("/scanner/spec/name"),
        s("/scanner/timing"),
        s("/scanner/derived/pulses"),
        s("/realism/mode"),
        s("/ideal"),
        s("/seed"),
        v["positions"].as_array().map_or(0, |a| a.len()),
    );
    for i in v["inputs"].as_array().into_iter().flatten() {
        out += &format!(
            "- input `{}`: {} bytes, SHA-256 `{}`\n",
            i["path"].as_str().unwrap_or(""),
            i["bytes"],
            i["sha256"].as_str().unwrap_or("")
        );
    }
    out + "\n"
}

/// Per-class distance tables (L1, L2) and the elements farthest from the model.
fn distance_tables(path: &str, d: &metrics::Distance) -> String {
    let mm = |x: f64| format!("{:.3}", x * 1e3);
    let mut md = format!("\n## Distance to the model by class: {path}\n\n| level | class | points | median (mm) | p75 (mm) | p95 (mm) |\n|---|---|---|---|---|---|\n");
    for c in d.per_class_l1.iter().chain(&d.per_class_l2) {
        md += &format!(
            "| L{} | {} | {} | {} | {} | {} |\n",
            c.level,
            c.name,
            c.stats.n,
            mm(c.stats.median),
            mm(c.stats.p75),
            mm(c.stats.p95)
        );
    }
    if !d.worst_elements.is_empty() {
        md += "\n### Elements farthest from the model\n\n| element | GlobalId | instance | class | points | median (mm) | p95 (mm) |\n|---|---|---|---|---|---|---|\n";
        for e in &d.worst_elements {
            md += &format!(
                "| {} | {} | {} | {} | {} | {} | {} |\n",
                e.name,
                e.guid,
                e.instance,
                e.class_l2,
                e.points,
                mm(e.median),
                mm(e.p95)
            );
        }
    }
    md
}

fn write_reports(
    out: &Path,
    m: &metrics::Metrics,
    images: &[(String, String)],
) -> Result<(), EvalError> {
    use base64::Engine;
    let mut md = String::from("# bim2scan evaluation report\n\n");
    // Units: densities in points/m² (whole numbers), distances in millimetres (3 decimals).
    let mm = |v: Option<f64>| v.map_or("-".into(), |x| format!("{:.3}", x * 1e3));
    let dens = |x: f64| format!("{x:.0}");
    md.push_str(&metadata_block(m));
    md.push_str("| cloud | points | density median (pts/m²) | density p25 | density p75 | distance median (mm) | distance p75 (mm) | distance max (mm) | coverage |\n|---|---|---|---|---|---|---|---|---|\n");
    let mut rows: Vec<&metrics::CloudMetrics> = m.clouds.iter().collect();
    if let Some(r) = &m.reference {
        rows.push(&r.metrics);
    }
    for c in rows {
        let d = c.distance_to_model.as_ref();
        md.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            c.path,
            c.points,
            dens(c.density.median),
            dens(c.density.p25),
            dens(c.density.p75),
            mm(d.map(|d| d.median)),
            mm(d.map(|d| d.p75)),
            mm(d.map(|d| d.max)),
            c.coverage
                .as_ref()
                .map_or("-".into(), |x| format!("{:.1} %", 100.0 * x.share))
        ));
    }
    for c in &m.clouds {
        if let Some(d) = &c.distance_to_model {
            md.push_str(&distance_tables(&c.path, d));
        }
    }
    if let Some(r) = &m.reference {
        md.push_str(&format!(
            "\nCloud-to-cloud distance: synthetic → real median {} mm, real → synthetic median {} mm.\n",
            mm(Some(r.cloud_to_reference.median)),
            mm(Some(r.reference_to_cloud.median))
        ));
    }
    if let Some(c) = &m.coverage {
        md.push_str(&format!("\n## Coverage\n\n{:.1} % of the model's surface has a point within {} m.\n\nLeast covered elements:\n\n| element | class | area m² | covered |\n|---|---|---|---|\n", 100.0 * c.share, c.distance));
        for e in c.least_covered.iter().take(10) {
            md.push_str(&format!(
                "| {} | {} | {:.2} | {:.1} % |\n",
                e.name,
                e.ifc_class.as_deref().unwrap_or(""),
                e.area_m2,
                100.0 * e.share
            ));
        }
    }
    if !m.pipe_sections.is_empty() {
        md.push_str("\n## Pipe cross-sections\n\n| pipe | radius (mm) | points | RMS vs circle (mm) | RMS vs mesh (mm) |\n|---|---|---|---|---|\n");
        for x in &m.pipe_sections {
            md.push_str(&format!(
                "| {} | {} | {} | {} | {} |\n",
                x.name,
                mm(Some(x.radius)),
                x.points,
                mm(Some(x.residual_circle.rms)),
                mm(Some(x.residual_mesh.rms))
            ));
        }
    }
    md.push_str(
        "\n## Class split\n\n| cloud | level | class | points | share |\n|---|---|---|---|---|\n",
    );
    for c in &m.clouds {
        for s in c.class_split.iter().filter(|s| s.level == 1) {
            md.push_str(&format!(
                "| {} | 1 | {} | {} | {:.1} % |\n",
                c.path,
                s.name,
                s.points,
                100.0 * s.share
            ));
        }
    }
    md.push_str("\n## Plots\n\n");
    let mut html = String::from("<!doctype html><html><head><meta charset=\"utf-8\"><title>bim2scan evaluation</title><style>body{font-family:sans-serif;max-width:1100px;margin:2em auto}table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:3px 8px}img{max-width:100%;border:1px solid #eee}</style></head><body>\n");
    for (file, caption) in images {
        let p = out.join(file);
        if !p.exists() {
            continue;
        }
        md.push_str(&format!("![{caption}]({file})\n\n"));
    }
    io::write_atomic(&out.join("report.md"), md.as_bytes())?;
    // HTML: the markdown tables converted line by line, images embedded.
    let mut in_table = false;
    for line in md.lines() {
        if line.starts_with("|---") {
            continue;
        }
        if line.starts_with('|') {
            if !in_table {
                html.push_str("<table>");
                in_table = true;
            }
            html.push_str("<tr>");
            for cell in line.trim_matches('|').split('|') {
                html.push_str(&format!("<td>{}</td>", esc(cell.trim())));
            }
            html.push_str("</tr>\n");
            continue;
        }
        if in_table {
            html.push_str("</table>\n");
            in_table = false;
        }
        if let Some(h) = line.strip_prefix("# ") {
            html.push_str(&format!("<h1>{}</h1>\n", esc(h)));
        } else if let Some(h) = line.strip_prefix("## ") {
            html.push_str(&format!("<h2>{}</h2>\n", esc(h)));
        } else if line.starts_with("![") {
            let cap = &line[2..line.find("](").unwrap_or(2)];
            let file = &line[line.find("](").map(|i| i + 2).unwrap_or(0)..line.len() - 1];
            if let Ok(b) = std::fs::read(out.join(file)) {
                html.push_str(&format!("<figure><img alt=\"{}\" src=\"data:image/png;base64,{}\"><figcaption>{}</figcaption></figure>\n", esc(cap), base64::engine::general_purpose::STANDARD.encode(b), esc(cap)));
            }
        } else if !line.is_empty() {
            html.push_str(&format!("<p>{}</p>\n", esc(line)));
        }
    }
    if in_table {
        html.push_str("</table>\n");
    }
    html.push_str("</body></html>\n");
    io::write_atomic(&out.join("report.html"), html.as_bytes())?;
    Ok(())
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests;
