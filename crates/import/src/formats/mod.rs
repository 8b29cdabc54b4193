//! Built-in readers, one module per format.
#[cfg(feature = "fbx")]
pub mod fbx;
pub mod ifc;
mod ifc_alignment;
mod ifc_analytic;
mod ifc_brep;
mod ifc_compat;
mod ifc_representations;
mod ifc_rewrite;
mod ifc_sweep;
pub mod labelled;
pub mod mesh;
pub mod obj;
