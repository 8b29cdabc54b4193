//! Built-in readers, one module per format.
#[cfg(feature = "fbx")]
pub mod fbx;
pub mod ifc;
mod ifc_compat;
pub mod mesh;
pub mod obj;
