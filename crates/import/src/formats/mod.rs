//! Built-in readers, one module per format.
#[cfg(feature = "fbx")]
pub mod fbx;
pub mod ifc;
pub mod mesh;
pub mod obj;
