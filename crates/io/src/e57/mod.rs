//! E57 (one Data3D per scan, the `bim2scan` label extension): writer and reader side by side.

pub mod reader;
pub mod writer;
