//! ASCII XYZ: the writer and the reader side by side.

pub mod reader;
pub mod writer;
