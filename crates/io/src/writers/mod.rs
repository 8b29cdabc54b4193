//! Point writers, one module per format.
pub mod las;
pub mod ply;
pub mod xyz;
