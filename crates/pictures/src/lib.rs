//! Pictures of scans, for reports and for looking at a run without a point-cloud tool:
//! [`panorama`] colours each scan's grid (one pixel per pulse) by class, intensity and range, as
//! scanner software shows a scan; [`render`] draws labelled points and labelled models in
//! perspective (z-buffer splats, eye-dome lighting) from an automatic or given viewpoint.
#![deny(missing_docs)]

pub mod chart;
pub mod panorama;
pub mod render;

use std::collections::BTreeMap;
use std::path::Path;

/// An sRGB colour.
pub type Rgb = [u8; 3];

/// The colour of pixels without a return (or without anything drawn).
pub const NO_RETURN: Rgb = [0, 0, 0];

/// An RGB picture.
#[derive(Clone, Debug, PartialEq)]
pub struct Picture {
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// Row-major pixels, row 0 at the top.
    pub pixels: Vec<Rgb>,
}

impl Picture {
    /// A picture filled with `fill`.
    pub fn new(width: u32, height: u32, fill: Rgb) -> Picture {
        Picture {
            width,
            height,
            pixels: vec![fill; width as usize * height as usize],
        }
    }
    /// The pixel at column `x`, row `y`.
    pub fn at(&self, x: u32, y: u32) -> Rgb {
        self.pixels[y as usize * self.width as usize + x as usize]
    }
    /// PNG bytes.
    pub fn png(&self) -> Vec<u8> {
        let raw: Vec<u8> = self.pixels.iter().flatten().copied().collect();
        let img = image::RgbImage::from_raw(self.width, self.height, raw)
            .expect("the buffer has width × height pixels");
        let mut out = std::io::Cursor::new(Vec::new());
        img.write_to(&mut out, image::ImageFormat::Png)
            .expect("encoding a PNG into memory does not fail");
        out.into_inner()
    }
    /// Writes it as PNG (atomically).
    pub fn write_png(&self, path: &Path) -> Result<(), io::IoError> {
        io::write_atomic(path, &self.png())
    }
}

/// Class colours per (level, id), from a labelling's taxonomy colours. No class is drawn in
/// [`NO_RETURN`]'s black (a black class colour is lifted to (1, 1, 1)).
#[derive(Clone, Debug, Default)]
pub struct ClassColours {
    map: BTreeMap<(u8, u16), Rgb>,
}

impl ClassColours {
    /// The colours of every class of `l`.
    pub fn of(l: &taxonomy::Labelling) -> ClassColours {
        ClassColours {
            map: l
                .classes
                .iter()
                .map(|c| ((c.level, c.id), parse_hex(&c.color)))
                .collect(),
        }
    }
    /// The colour of class `id` at `level` (grey when unknown).
    pub fn get(&self, level: u8, id: u16) -> Rgb {
        self.map
            .get(&(level, id))
            .copied()
            .unwrap_or([128, 128, 128])
    }
}

/// `#rrggbb` as a colour (grey when malformed), never pure black.
pub fn parse_hex(s: &str) -> Rgb {
    let byte = |k: usize| s.get(k..k + 2).and_then(|h| u8::from_str_radix(h, 16).ok());
    match (s.len(), byte(1), byte(3), byte(5)) {
        (7, Some(r), Some(g), Some(b)) if [r, g, b] != NO_RETURN => [r, g, b],
        (7, Some(_), Some(_), Some(_)) => [1, 1, 1],
        _ => [128, 128, 128],
    }
}

/// A colour ramp for continuous values in [0, 1] (blue → cyan → green → yellow → red), never
/// black.
pub fn ramp(t: f64) -> Rgb {
    const STOPS: [[f64; 3]; 5] = [
        [0.0, 0.0, 255.0],
        [0.0, 200.0, 255.0],
        [0.0, 200.0, 0.0],
        [255.0, 220.0, 0.0],
        [255.0, 0.0, 0.0],
    ];
    let x = t.clamp(0.0, 1.0) * 4.0;
    let k = (x.floor() as usize).min(3);
    let f = x - k as f64;
    [0, 1, 2].map(|j| (STOPS[k][j] + (STOPS[k + 1][j] - STOPS[k][j]) * f).round() as u8)
}
