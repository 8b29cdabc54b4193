//! Built-in readers, one module per format.
pub mod ifc;
pub mod mesh;
pub mod obj;
