//! The page: `assets/viewer.html` with the vendored three.js bundle, the viewer script
//! (`assets/viewer.js`), the typed [`PageMeta`] as JSON and the point and triangle columns as
//! base64 little-endian typed arrays (`<script id="b-NAME">`). Written atomically.

use crate::model::ViewModel;
use crate::points::Kept;
use crate::ViewError;
use base64::Engine;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The page template.
const TEMPLATE: &str = include_str!("../assets/viewer.html");
/// The viewer script.
const APP: &str = include_str!("../assets/viewer.js");
/// three.js r187 and its OrbitControls as one classic script (see `assets/vendor/README.md`).
pub const THREE: &str = include_str!("../assets/vendor/three-0.187.0.bundle.min.js");
/// The three.js version vendored.
pub const THREE_VERSION: &str = "0.187.0";

/// A class as the page lists it.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PageClass {
    /// Level (1–3).
    pub level: u8,
    /// Id at that level.
    pub id: u16,
    /// Name.
    pub name: String,
    /// Colour (`#rrggbb`).
    pub color: String,
}

/// An instance as picking shows it.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PageInstance {
    /// Instance id.
    pub id: u32,
    /// Element name.
    pub name: String,
    /// IFC entity class.
    pub ifc_class: String,
    /// IFC GlobalId (or the source's id).
    pub guid: String,
}

/// World bounds.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PageBounds {
    /// Minimum corner.
    pub min: [f64; 3],
    /// Maximum corner.
    pub max: [f64; 3],
}

/// What the viewer script reads from `<script id="meta">`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PageMeta {
    /// bim2scan's version.
    pub generator: String,
    /// three.js's version.
    pub three: String,
    /// Points in the page.
    pub points: usize,
    /// Points in the clouds.
    pub total_points: u64,
    /// Seed of the decimation.
    pub seed: u64,
    /// The clouds.
    pub files: Vec<String>,
    /// World origin of the page's coordinates (f32, relative to it).
    pub origin: [f64; 3],
    /// Bounds of the points (world).
    pub bounds: PageBounds,
    /// Classes of every level.
    pub classes: Vec<PageClass>,
    /// The instances of the points and the model.
    pub instances: Vec<PageInstance>,
    /// Scan names by scan id.
    pub scans: BTreeMap<u16, String>,
    /// Model triangles in the page.
    pub triangles: usize,
    /// True when the points carry distances to the model.
    pub has_distance: bool,
}

/// Everything a page shows.
pub struct PageInputs<'a> {
    /// The points.
    pub kept: &'a Kept,
    /// Class names, colours and instances of the clouds, if known.
    pub labels: Option<&'a taxonomy::Labelling>,
    /// The model, if given.
    pub model: Option<&'a ViewModel>,
    /// Distances of the points to the model.
    pub distances: Option<&'a [f32]>,
    /// Seed of the decimation.
    pub seed: u64,
    /// The page title.
    pub title: &'a str,
}

/// The labels.json given, else the first beside a cloud, else none.
pub fn find_labels(
    given: Option<&Path>,
    clouds: &[PathBuf],
) -> Result<Option<taxonomy::Labelling>, ViewError> {
    let path = given.map(Path::to_owned).or_else(|| {
        clouds
            .iter()
            .filter_map(|c| c.parent().map(|d| d.join("labels.json")))
            .find(|p| p.exists())
    });
    Ok(match path {
        Some(p) => Some(taxonomy::Labelling::read(&p)?),
        None => None,
    })
}

/// A short title: the first cloud's name and how many more.
pub fn title(clouds: &[PathBuf]) -> String {
    let first = clouds
        .first()
        .map(|c| c.display().to_string())
        .unwrap_or_default();
    match clouds.len() {
        0 | 1 => first,
        n => format!("{first} and {} more", n - 1),
    }
}

/// Writes the page to `out`; returns its size.
pub fn write(out: &Path, inp: &PageInputs) -> Result<u64, ViewError> {
    let meta = page_meta(inp);
    let html = render(&meta, &blobs(inp, meta.origin), inp.title);
    io::write_atomic(out, html.as_bytes())?;
    Ok(html.len() as u64)
}

/// The typed description of the page.
fn page_meta(inp: &PageInputs) -> PageMeta {
    let b = inp.kept.bounds();
    let origin = b.center().round().to_array();
    let labelling = inp.labels.or(inp.model.map(|m| &m.labelling));
    let classes = labelling
        .map(|l| {
            l.classes
                .iter()
                .map(|c| PageClass {
                    level: c.level,
                    id: c.id,
                    name: c.name.clone(),
                    color: c.color.clone(),
                })
                .collect()
        })
        .unwrap_or_default();
    PageMeta {
        generator: format!("bim2scan {}", env!("CARGO_PKG_VERSION")),
        three: THREE_VERSION.into(),
        points: inp.kept.len(),
        total_points: inp.kept.total,
        seed: inp.seed,
        files: inp
            .kept
            .files
            .iter()
            .map(|f| f.display().to_string())
            .collect(),
        origin,
        bounds: PageBounds {
            min: b.min.to_array(),
            max: b.max.to_array(),
        },
        classes,
        instances: instances(inp),
        scans: inp
            .kept
            .points
            .iter()
            .map(|p| p.scan)
            .collect::<BTreeSet<_>>()
            .into_iter()
            .map(|s| (s, format!("scan {s}")))
            .collect(),
        triangles: inp.model.map_or(0, |m| m.triangles()),
        has_distance: inp.distances.is_some(),
    }
}

/// The instances the points name (from the clouds' labels), or the model's.
fn instances(inp: &PageInputs) -> Vec<PageInstance> {
    let used: BTreeSet<u32> = inp.kept.points.iter().map(|p| p.instance).collect();
    let Some(l) = inp.labels.or(inp.model.map(|m| &m.labelling)) else {
        return vec![];
    };
    l.instances
        .iter()
        .filter(|i| used.contains(&i.id))
        .map(|i| PageInstance {
            id: i.id,
            name: i.name.clone(),
            ifc_class: i.ifc_class.clone(),
            guid: if i.guid.is_empty() {
                i.source_id.clone()
            } else {
                i.guid.clone()
            },
        })
        .collect()
}

/// The typed arrays of the page, by name.
fn blobs(inp: &PageInputs, origin: [f64; 3]) -> Vec<(&'static str, Vec<u8>)> {
    let o = geom::DVec3::from_array(origin);
    let pts = &inp.kept.points;
    let mut out = vec![
        (
            "pos",
            le(pts
                .iter()
                .flat_map(|p| (p.position - o).as_vec3().to_array())),
        ),
        ("cls", le(pts.iter().flat_map(|p| p.classes))),
        ("inst", le(pts.iter().map(|p| p.instance))),
        ("intensity", le(pts.iter().map(|p| p.intensity))),
        ("scan", le(pts.iter().map(|p| p.scan))),
        ("range", le(pts.iter().map(|p| p.range))),
    ];
    if let Some(d) = inp.distances {
        out.push(("distance", le(d.iter().copied())));
    }
    if let Some(m) = inp.model {
        let tris: Vec<_> = m.labelled_triangles().collect();
        out.push((
            "mpos",
            le(tris
                .iter()
                .flat_map(|(t, _)| t.iter().flat_map(|v| (*v - o).as_vec3().to_array()))),
        ));
        out.push(("mcls", le(tris.iter().flat_map(|(_, c)| *c))));
    }
    out
}

/// Little-endian bytes of numbers.
fn le<T: LeBytes>(values: impl Iterator<Item = T>) -> Vec<u8> {
    let mut out = Vec::new();
    for v in values {
        v.put(&mut out);
    }
    out
}

/// A number written little-endian into a typed-array blob.
trait LeBytes {
    fn put(self, out: &mut Vec<u8>);
}
impl LeBytes for f32 {
    fn put(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}
impl LeBytes for u16 {
    fn put(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}
impl LeBytes for u32 {
    fn put(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}

/// The template filled in (each placeholder once, in order, so inserted text is never scanned).
fn render(meta: &PageMeta, blobs: &[(&str, Vec<u8>)], title: &str) -> String {
    // `</` cannot appear inside a JSON string in a <script>: `<\/` is the same JSON string.
    let json = serde_json::to_string(meta)
        .expect("the page meta serializes")
        .replace("</", "<\\/");
    let mut blob_tags = String::new();
    for (name, bytes) in blobs {
        blob_tags += &format!(
            "<script id=\"b-{name}\" type=\"application/octet-stream\">{}</script>\n",
            base64::engine::general_purpose::STANDARD.encode(bytes)
        );
    }
    let fills = [
        ("@TITLE@", escape_html(title)),
        ("@META@", json),
        ("@BLOBS@", blob_tags),
        ("@THREE@", THREE.to_string()),
        ("@APP@", APP.to_string()),
    ];
    let mut out = String::with_capacity(TEMPLATE.len() + THREE.len() + blobs.len() * 64);
    let mut rest = TEMPLATE;
    for (mark, text) in fills {
        let (head, tail) = rest
            .split_once(mark)
            .expect("the template has every placeholder once, in order");
        out += head;
        out += &text;
        rest = tail;
    }
    out + rest
}

/// Text safe inside HTML.
fn escape_html(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Reads the [`PageMeta`] back from a page (for tests and tools).
pub fn read_meta(html: &str) -> Option<PageMeta> {
    let start = html.find("<script id=\"meta\" type=\"application/json\">")?;
    let body = &html[start..];
    let body = &body[body.find('>')? + 1..];
    let end = body.find("</script>")?;
    serde_json::from_str(&body[..end]).ok()
}
