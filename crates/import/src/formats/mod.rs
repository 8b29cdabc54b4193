//! Built-in readers, one module per format.
pub mod obj;
pub mod ifc;
pub mod mesh;
