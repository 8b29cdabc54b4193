//! Labelling: turns the elements of a [`import::Model`] into classes (labels) and instances.
//!
//! The foundation labeller ([`label_by_source`]) gives every distinct label source (OBJ material
//! or group name) its own class. Every element becomes one instance; instance ids start at 1
//! (0 means "no instance") and follow element order, so a point's instance leads back to its
//! element's source file and id.
//!
//! ```
//! let mut m = import::Model::default();
//! m.elements.push(import::Element { label_source: "steel".into(), ..Default::default() });
//! let l = taxonomy::label_by_source(&m);
//! assert_eq!(l.labels[0].name, "steel");
//! assert_eq!(l.element_label(0), l.labels[0].id);
//! ```
#![deny(missing_docs)]

use serde::Serialize;
use std::collections::BTreeMap;

/// A class points can carry.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Label {
    /// Class id (written to LAS `classification`; 0 is reserved for "unlabelled").
    pub id: u16,
    /// Class name.
    pub name: String,
}

/// One labelled object of the scene.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Instance {
    /// Instance id (1-based; written per point).
    pub id: u32,
    /// Its class id.
    pub label: u16,
    /// Element name.
    pub name: String,
    /// Source file.
    pub source: String,
    /// Id in the source file (IFC GlobalId, OBJ group …).
    pub source_id: String,
}

/// Classes and instances of a model, indexed by element.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Labelling {
    /// Classes, sorted by id.
    pub labels: Vec<Label>,
    /// Instances, one per element, in element order.
    pub instances: Vec<Instance>,
}

impl Labelling {
    /// Class id of element `i`.
    pub fn element_label(&self, i: usize) -> u16 {
        self.instances[i].label
    }
    /// Instance id of element `i`.
    pub fn element_instance(&self, i: usize) -> u32 {
        self.instances[i].id
    }
    /// Name of class `id`, if any.
    pub fn label_name(&self, id: u16) -> Option<&str> {
        self.labels.iter().find(|l| l.id == id).map(|l| l.name.as_str())
    }
}

/// Labels every element by its label source: one class per distinct string, ids from 1 in
/// sorted name order (stable when elements are reordered).
pub fn label_by_source(model: &import::Model) -> Labelling {
    let mut names: BTreeMap<&str, u16> = BTreeMap::new();
    for e in &model.elements {
        names.insert(e.label_source.as_str(), 0);
    }
    for (i, v) in names.values_mut().enumerate() {
        *v = (i + 1).min(u16::MAX as usize) as u16;
    }
    let labels = names.iter().map(|(n, &id)| Label { id, name: n.to_string() }).collect();
    let instances = model
        .elements
        .iter()
        .enumerate()
        .map(|(i, e)| Instance {
            id: i as u32 + 1,
            label: names[e.label_source.as_str()],
            name: e.name.clone(),
            source: e.source.clone(),
            source_id: e.source_id.clone(),
        })
        .collect();
    Labelling { labels, instances }
}
