//! Binary little-endian PLY: the writer and the reader side by side.

pub mod reader;
pub mod writer;
