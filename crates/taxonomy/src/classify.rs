//! Rule matching and the per-element result.

use crate::{shape_guess, Label, ShapeGuess, Taxonomy};
use serde::{Deserialize, Serialize};

/// One labelled object of the scene (an entry of `labels.json`'s `instances`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Instance {
    /// Instance id (1-based; written per point).
    pub id: u32,
    /// Class id at the level written to LAS `classification`.
    pub label: u16,
    /// Element name.
    pub name: String,
    /// Source file.
    pub source: String,
    /// Id in the source file (IFC GlobalId, OBJ group …).
    pub source_id: String,
    /// IFC GlobalId (empty for mesh formats).
    pub guid: String,
    /// IFC entity class (empty for mesh formats).
    pub ifc_class: String,
    /// Type object (`IfcPipeSegmentType: name`), if any.
    #[serde(rename = "type")]
    pub type_: String,
    /// Systems it belongs to.
    pub systems: Vec<String>,
    /// L1 class id.
    pub class_l1: u16,
    /// L2 class id.
    pub class_l2: u16,
    /// L3 class id.
    pub class_l3: u16,
    /// The rule that decided (or `geometry:...`).
    pub rule: String,
    /// Confidence of the decision (1 for rules).
    pub confidence: f64,
}

/// A geometry-fallback decision (listed, never silent).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Decision {
    /// Element index.
    pub element: usize,
    /// Element name.
    pub name: String,
    /// Guess.
    pub guess: ShapeGuess,
    /// Resulting L2 class name.
    pub class: String,
}

/// A class as listed in `labels.json`'s `classes`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ClassOut {
    /// Level.
    pub level: u8,
    /// Id (unique per level).
    pub id: u16,
    /// Name.
    pub name: String,
    /// Parent class id (level − 1), if any.
    pub parent: Option<u16>,
    /// Colour.
    pub color: String,
}

/// Classes and instances of a model.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Labelling {
    /// The level written to LAS `classification` (1–3).
    pub level: u8,
    /// Classes of that level.
    pub labels: Vec<Label>,
    /// All classes of all levels.
    pub classes: Vec<ClassOut>,
    /// One per element, in element order.
    pub instances: Vec<Instance>,
    /// Geometry-fallback decisions.
    pub decisions: Vec<Decision>,
}

impl Labelling {
    /// The text each element's surface material is matched against (`sim::MaterialTable`'s
    /// rules): its material names, name, object type, IFC class, label source and taxonomy
    /// class names, joined by ` | `.
    pub fn material_descriptions(&self, model: &geom::Model, tax: &Taxonomy) -> Vec<String> {
        model
            .elements
            .iter()
            .enumerate()
            .map(|(i, e)| {
                let mut parts: Vec<String> = e.materials.clone();
                parts.push(e.name.clone());
                for k in ["object_type", "ifc_class"] {
                    if let Some(v) = e.attributes.get(k) {
                        parts.push(v.clone());
                    }
                }
                parts.push(e.label_source.clone());
                for (l, id) in self.element_classes(i).iter().enumerate() {
                    if let Some(n) = tax.class_name(l as u8 + 1, *id) {
                        parts.push(n.to_string());
                    }
                }
                parts.join(" | ")
            })
            .collect()
    }

    /// Reads a `labels.json` written by a survey (the same type is its writer's).
    pub fn read(path: &std::path::Path) -> Result<Labelling, crate::TaxonomyError> {
        let text = std::fs::read_to_string(path).map_err(|e| crate::TaxonomyError::Io {
            path: path.display().to_string(),
            source: e,
        })?;
        serde_json::from_str(&text).map_err(|e| crate::TaxonomyError::Invalid {
            path: path.display().to_string(),
            line: e.line(),
            message: format!("not a bim2scan labels.json: {e}"),
        })
    }

    /// Class id (at the chosen level) of element `i`.
    pub fn element_label(&self, i: usize) -> u16 {
        self.instances[i].label
    }
    /// Instance id of element `i`.
    pub fn element_instance(&self, i: usize) -> u32 {
        self.instances[i].id
    }
    /// (L1, L2, L3) ids of element `i`.
    pub fn element_classes(&self, i: usize) -> [u16; 3] {
        let x = &self.instances[i];
        [x.class_l1, x.class_l2, x.class_l3]
    }
    /// Name of a class id at the chosen level.
    pub fn label_name(&self, id: u16) -> Option<&str> {
        self.labels
            .iter()
            .find(|l| l.id == id)
            .map(|l| l.name.as_str())
    }
    /// Name of a class at a level.
    pub fn class_name(&self, level: u8, id: u16) -> Option<&str> {
        self.classes
            .iter()
            .find(|c| c.level == level && c.id == id)
            .map(|c| c.name.as_str())
    }
}

struct Facts {
    entity: String,
    type_entity: String,
    predefined: Vec<String>,
    names: Vec<String>,
    systems: Vec<String>,
    materials: Vec<String>,
    profile: String,
    diameter: Option<f64>,
}

fn parse_len(s: &str) -> Option<f64> {
    let t: String = s
        .trim()
        .trim_start_matches(|c: char| !c.is_ascii_digit() && c != '.')
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.' || *c == 'e' || *c == 'E' || *c == '-')
        .collect();
    let v: f64 = t.parse().ok()?;
    if !(v.is_finite() && v > 0.0) {
        return None;
    }
    // Values above 5 are millimetres (DN numbers, mm-unit psets).
    Some(if v > 5.0 { v / 1000.0 } else { v })
}

fn facts(e: &geom::Element) -> Facts {
    let a = &e.attributes;
    let g = |k: &str| a.get(k).cloned().unwrap_or_default();
    let mut predefined = vec![];
    for k in ["predefined_type", "type_predefined_type"] {
        if let Some(p) = a.get(k) {
            let p = p.to_ascii_uppercase();
            if p != "NOTDEFINED" && p != "USERDEFINED" && !p.is_empty() {
                predefined.push(p);
            }
        }
    }
    if let Some(o) = a.get("object_type") {
        predefined.push(o.to_ascii_uppercase());
    }
    let mut names: Vec<String> = [
        e.name.clone(),
        g("object_type"),
        g("type_name"),
        g("tag"),
        e.label_source.clone(),
    ]
    .into_iter()
    .filter(|s| !s.is_empty())
    .collect();
    names.dedup();
    let diameter = a
        .get("nominal_diameter")
        .and_then(|s| parse_len(s))
        .or_else(|| {
            a.get("profile_radius")
                .and_then(|s| s.parse::<f64>().ok())
                .map(|r| 2.0 * r)
        })
        .or_else(|| a.get("diameter_m").and_then(|s| s.parse::<f64>().ok()));
    Facts {
        entity: g("ifc_class").to_ascii_uppercase(),
        type_entity: g("type_class").to_ascii_uppercase(),
        predefined,
        names,
        systems: a
            .get("systems")
            .map(|s| s.split(';').map(str::to_string).collect())
            .unwrap_or_default(),
        materials: e.materials.clone(),
        profile: format!("{} {}", g("profile_type"), g("profile_name"))
            .trim()
            .to_string(),
        diameter,
    }
}

impl crate::Rule {
    fn is_refinement_only(&self) -> bool {
        self.entity.is_none()
            && self.type_entity.is_none()
            && self.name.is_none()
            && self.system.is_none()
            && self.material.is_none()
            && self.predefined.is_none()
    }

    fn matches(&self, f: &Facts) -> bool {
        if let Some(v) = &self.entity {
            if !v.contains(&f.entity) {
                return false;
            }
        }
        if let Some(v) = &self.type_entity {
            if !v.contains(&f.type_entity) {
                return false;
            }
        }
        if let Some(v) = &self.predefined {
            if !f.predefined.iter().any(|p| v.contains(p)) {
                return false;
            }
        }
        if let Some(r) = &self.name {
            if !f.names.iter().any(|n| r.is_match(n)) {
                return false;
            }
        }
        if let Some(r) = &self.system {
            if !f.systems.iter().any(|n| r.is_match(n)) {
                return false;
            }
        }
        if let Some(r) = &self.material {
            if !f.materials.iter().any(|n| r.is_match(n)) {
                return false;
            }
        }
        if let Some(r) = &self.profile {
            if f.profile.is_empty() || !r.is_match(&f.profile) {
                return false;
            }
        }
        if self.diameter_min_m.is_some() || self.diameter_max_m.is_some() {
            let Some(d) = f.diameter else { return false };
            if self.diameter_min_m.is_some_and(|m| d < m)
                || self.diameter_max_m.is_some_and(|m| d >= m)
            {
                return false;
            }
        }
        true
    }
}

impl Taxonomy {
    /// Classifies every element of a model; LAS classification gets level 2.
    pub fn classify(&self, model: &geom::Model) -> Labelling {
        self.classify_level(model, 2)
    }

    /// Explains which rule decides element `i` (for `classify --explain`).
    pub fn explain(&self, e: &geom::Element) -> Vec<String> {
        let f = facts(e);
        let mut out = vec![format!(
            "facts: entity={} type={} predefined={:?} names={:?} systems={:?} materials={:?} profile='{}' diameter={:?}",
            f.entity, f.type_entity, f.predefined, f.names, f.systems, f.materials, f.profile, f.diameter
        )];
        for r in &self.rules {
            if !r.is_refinement_only() && r.matches(&f) {
                out.push(format!(
                    "matched rule '{}' -> {}",
                    r.id,
                    self.levels[(r.target.0 - 1) as usize][r.target.1].name
                ));
                return out;
            }
        }
        out.push("no rule matched: geometry fallback".into());
        out
    }

    /// Classifies every element; `level` (1–3) is written to LAS classification.
    pub fn classify_level(&self, model: &geom::Model, level: u8) -> Labelling {
        let level = level.clamp(1, 3);
        let mut instances = Vec::with_capacity(model.elements.len());
        let mut decisions = vec![];
        let find = |name: &str| {
            (0..3).find_map(|lv| {
                self.levels[lv]
                    .iter()
                    .position(|c| c.name == name)
                    .map(|i| (lv as u8 + 1, i))
            })
        };
        for (ei, e) in model.elements.iter().enumerate() {
            let mut f = facts(e);
            let mut hit: Option<(u8, usize, String, f64)> = self
                .rules
                .iter()
                .find(|r| !r.is_refinement_only() && r.matches(&f))
                .map(|r| (r.target.0, r.target.1, r.id.clone(), 1.0));
            if hit.is_none() {
                let g = shape_guess(&e.mesh);
                let (want, conf) = match &g {
                    ShapeGuess::Cylinder {
                        radius, confidence, ..
                    } => {
                        if f.diameter.is_none() {
                            f.diameter = Some(2.0 * radius);
                        }
                        ("pipe", *confidence)
                    }
                    ShapeGuess::Prism {
                        vertical: true,
                        confidence,
                        ..
                    } => ("column", *confidence),
                    ShapeGuess::Prism {
                        vertical: false,
                        confidence,
                        ..
                    } => ("beam", *confidence),
                    ShapeGuess::Compact { confidence } => ("equipment_other", *confidence),
                };
                let target = find(want)
                    .or_else(|| find("unclassified"))
                    .unwrap_or((1, self.levels[0].len() - 1));
                decisions.push(Decision {
                    element: ei,
                    name: e.name.clone(),
                    guess: g.clone(),
                    class: self.levels[(target.0 - 1) as usize][target.1].name.clone(),
                });
                hit = Some((target.0, target.1, format!("geometry:{want}"), conf));
            }
            let (lv, idx, rule, conf) = hit.expect("set above");
            let chain = self.chain(lv, idx, |child_level, parent| {
                let ci = (child_level - 1) as usize;
                self.rules
                    .iter()
                    .find(|r| {
                        r.target.0 == child_level
                            && self.is_child(ci, r.target.1, parent)
                            && r.matches(&f)
                    })
                    .map(|r| r.target.1)
            });
            let ids = [
                self.levels[0][chain[0]].id,
                self.levels[1][chain[1]].id,
                self.levels[2][chain[2]].id,
            ];
            let a = &e.attributes;
            let type_ = match (a.get("type_class"), a.get("type_name")) {
                (Some(c), Some(n)) => format!("{c}: {n}"),
                (Some(c), None) => c.clone(),
                (None, Some(n)) => n.clone(),
                _ => String::new(),
            };
            instances.push(Instance {
                id: ei as u32 + 1,
                label: ids[(level - 1) as usize],
                name: e.name.clone(),
                source: e.source.clone(),
                source_id: e.source_id.clone(),
                guid: a.get("guid").cloned().unwrap_or_default(),
                ifc_class: a.get("ifc_class").cloned().unwrap_or_default(),
                type_,
                systems: f.systems.clone(),
                class_l1: ids[0],
                class_l2: ids[1],
                class_l3: ids[2],
                rule,
                confidence: conf,
            });
        }
        let labels = self.levels[(level - 1) as usize]
            .iter()
            .map(|c| Label {
                id: c.id,
                name: c.name.clone(),
            })
            .collect();
        let mut classes = vec![];
        for lv in 0..3 {
            for (k, c) in self.levels[lv].iter().enumerate() {
                let parent = if lv == 0 {
                    None
                } else {
                    self.parent_idx[lv][k].map(|p| self.levels[lv - 1][p].id)
                };
                classes.push(ClassOut {
                    level: lv as u8 + 1,
                    id: c.id,
                    name: c.name.clone(),
                    parent,
                    color: c.color.clone(),
                });
            }
        }
        Labelling {
            level,
            labels,
            classes,
            instances,
            decisions,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use geom::Element;

    fn el(class: &str, attrs: &[(&str, &str)], name: &str) -> Element {
        let mut e = Element {
            name: name.into(),
            ..Default::default()
        };
        if !class.is_empty() {
            e.attributes.insert("ifc_class".into(), class.into());
        }
        for (k, v) in attrs {
            e.attributes.insert(k.to_string(), v.to_string());
        }
        e.mesh.push_box(geom::DVec3::ZERO, geom::DVec3::ONE);
        e
    }

    fn names(t: &Taxonomy, i: &Instance) -> (String, String, String) {
        (
            t.class_name(1, i.class_l1).unwrap().into(),
            t.class_name(2, i.class_l2).unwrap().into(),
            t.class_name(3, i.class_l3).unwrap().into(),
        )
    }

    #[test]
    fn labels_json_reads_back_as_written() {
        let t = Taxonomy::default_taxonomy();
        let m = geom::Model {
            elements: vec![
                el(
                    "IfcPipeSegment",
                    &[("guid", "2O2Fr$t4X7Zf8NOew3FLOH")],
                    "Pipe 100",
                ),
                el("IfcWall", &[], "Wall"),
            ],
            ..Default::default()
        };
        let l = t.classify_level(&m, 3);
        let dir = std::env::temp_dir().join(format!("labels-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("labels.json");
        std::fs::write(&path, serde_json::to_string_pretty(&l).unwrap()).unwrap();
        assert_eq!(Labelling::read(&path).unwrap(), l);
        std::fs::write(&path, "{\"level\": 2}").unwrap();
        let e = Labelling::read(&path).unwrap_err().to_string();
        assert!(
            e.contains("labels.json") && e.contains("missing field"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn default_taxonomy_maps_ifc_semantics() {
        let t = Taxonomy::default_taxonomy();
        let m = geom::Model {
            elements: vec![
                el("IfcPipeFitting", &[("predefined_type", "BEND")], "Elbow 90"),
                el(
                    "IfcFlowSegment",
                    &[
                        ("type_class", "IfcPipeSegmentType"),
                        ("nominal_diameter", "150"),
                    ],
                    "seg",
                ),
                el(
                    "IfcFlowFitting",
                    &[
                        ("type_class", "IfcDuctFittingType"),
                        ("type_predefined_type", "BEND"),
                    ],
                    "x",
                ),
                el(
                    "IfcBeam",
                    &[
                        ("profile_type", "IfcIShapeProfileDef"),
                        ("profile_name", "HEA200"),
                    ],
                    "B1",
                ),
                el("IfcBuildingElementProxy", &[], "Absperrventil DN50"),
                el(
                    "IfcFlowController",
                    &[
                        ("type_class", "IfcValveType"),
                        ("type_predefined_type", "CHECK"),
                    ],
                    "v",
                ),
                el(
                    "IfcCableCarrierSegment",
                    &[("predefined_type", "CABLELADDERSEGMENT")],
                    "l",
                ),
                el("IfcFlowSegment", &[("systems", "Supply Air 1")], "s"),
                el("", &[], "Rohrleitung 1"),
                el(
                    "IfcPipeFitting",
                    &[
                        ("predefined_type", "USERDEFINED"),
                        ("object_type", "Flange"),
                    ],
                    "f",
                ),
            ],
            ..Default::default()
        };
        let l = t.classify(&m);
        let got: Vec<_> = l.instances.iter().map(|i| names(&t, i)).collect();
        let want = [
            ("piping", "pipe_fitting", "elbow"),
            ("piping", "pipe", "pipe_medium_bore"),
            ("hvac", "duct_fitting", "duct_bend"),
            ("structure", "beam", "beam_i_section"),
            ("piping", "valve", "valve_other"),
            ("piping", "valve", "valve_check"),
            (
                "electrical_instrumentation",
                "cable_carrier",
                "cable_ladder",
            ),
            ("hvac", "duct", "duct_other"),
            ("piping", "pipe", "pipe_unknown_bore"),
            ("piping", "pipe_fitting", "flange"),
        ];
        for (g, w) in got.iter().zip(want) {
            assert_eq!((g.0.as_str(), g.1.as_str(), g.2.as_str()), w);
        }
        assert!(l.decisions.is_empty());
    }

    #[test]
    fn geometry_fallback_is_listed() {
        let t = Taxonomy::default_taxonomy();
        let mut e = Element {
            name: "obj_17".into(),
            ..Default::default()
        };
        e.mesh
            .push_cylinder(geom::DVec3::ZERO, geom::DVec3::new(5.0, 0.0, 0.0), 0.05, 24);
        let m = geom::Model {
            elements: vec![e],
            ..Default::default()
        };
        let l = t.classify(&m);
        assert_eq!(l.decisions.len(), 1);
        assert_eq!(
            names(&t, &l.instances[0]),
            ("piping".into(), "pipe".into(), "pipe_medium_bore".into())
        );
        assert!(l.instances[0].rule.starts_with("geometry:"));
    }

    #[test]
    fn custom_taxonomy_and_errors() {
        let text = "[[class]]\nlevel = 1\nid = 1\nname = \"a\"\n[[class]]\nlevel = 2\nid = 1\nname = \"b\"\nparent = \"a\"\n[[class]]\nlevel = 3\nid = 7\nname = \"c\"\nparent = \"b\"\n[[rule]]\nname = \"(?i)x\"\nclass = \"b\"\n";
        let t = Taxonomy::from_toml(text, "t.toml").unwrap();
        let m = geom::Model {
            elements: vec![el("", &[], "x1")],
            ..Default::default()
        };
        let l = t.classify(&m);
        assert_eq!(l.instances[0].class_l3, 7);
        let bad = text.replace("parent = \"b\"", "parent = \"zzz\"");
        let e = Taxonomy::from_toml(&bad, "t.toml").unwrap_err().to_string();
        assert!(
            e.contains("t.toml:10") && e.contains("unknown parent"),
            "{e}"
        );
        let bad = format!("{text}[[class]]\nlevel = 3\nid = 7\nname = \"d\"\nparent = \"b\"\n");
        assert!(Taxonomy::from_toml(&bad, "t.toml")
            .unwrap_err()
            .to_string()
            .contains("duplicate id 7"));
        let bad = text.replace("(?i)x", "(unclosed");
        let e = Taxonomy::from_toml(&bad, "t.toml").unwrap_err().to_string();
        assert!(e.contains("regex") && e.contains("t.toml:1"), "{e}");
        let e = Taxonomy::from_toml("[[class]\n", "t.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.toml:1"), "{e}");
    }
}
