//! Labelling: a 3-level class taxonomy, rules that map model elements to classes, a geometry
//! fallback for elements no rule matches, and instances.
//!
//! The default taxonomy (`data/default.toml`, see its header for the file format) has L1 crafts
//! (structure, piping, HVAC, electrical & instrumentation, equipment, other), L2 element types and
//! L3 shapes/subtypes. Rules are tried in file order, first match wins. Every element becomes one
//! instance (ids from 1; 0 means none), so a point's instance leads back to its element.
//!
//! ```
//! let tax = taxonomy::Taxonomy::default_taxonomy();
//! let mut m = geom::Model::default();
//! let mut e = geom::Element { name: "Pipe 1".into(), ..Default::default() };
//! e.attributes.insert("ifc_class".into(), "IfcPipeSegment".into());
//! e.attributes.insert("nominal_diameter".into(), "0.1".into());
//! m.elements.push(e);
//! let l = tax.classify(&m);
//! let c = &l.instances[0];
//! assert_eq!(tax.class_name(1, c.class_l1), Some("piping"));
//! assert_eq!(tax.class_name(3, c.class_l3), Some("pipe_medium_bore"));
//! ```
#![deny(missing_docs)]

pub mod asbuilt;
mod classify;
mod file;
mod shape;

pub use classify::{Decision, Instance, Labelling};
pub use file::{Class, Rule, Taxonomy, TaxonomyError};

/// The built-in taxonomy file's text.
pub fn file_default_toml() -> &'static str {
    file::DEFAULT_TOML
}
pub use shape::{shape_guess, ShapeGuess};

/// A class as written to `labels.json`'s `labels` (the level chosen for LAS classification).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct Label {
    /// Class id.
    pub id: u16,
    /// Class name.
    pub name: String,
}
