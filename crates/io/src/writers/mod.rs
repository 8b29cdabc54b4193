//! Point writers, one module per format.
pub mod e57;
pub mod las;
pub mod ply;
pub mod xyz;
