//! Synthetic scan-like points, for benchmarks and tests of the writers: neighbours are
//! neighbours, as in a real scan (what the LAZ predictors expect).

use crate::ScanPoint;
use geom::{DVec3, Rng};

/// A station in the middle of a 30 × 20 × 8 m hall, one panorama line after the other
/// (`lines` × `samples`), ranges to the walls with 1 mm noise; classes and instances per wall.
pub fn hall_scan(lines: u32, samples: u32, seed: u64) -> Vec<ScanPoint> {
    let mut rng = Rng::new(seed);
    let half = DVec3::new(15.0, 10.0, 4.0);
    (0..lines * samples)
        .map(|i| {
            let (line, sample) = (i / samples, i % samples);
            let head = line as f64 / lines as f64 * std::f64::consts::PI;
            let mirror = (sample as f64 / samples as f64 - 0.5) * std::f64::consts::TAU;
            let d = geom::direction_from_angles(head, mirror);
            // Nearest wall of the box around the station (at its centre, 1.5 m above the floor).
            let o = DVec3::new(0.0, 0.0, 1.5 - half.z);
            let (mut t, mut wall) = (f64::INFINITY, 0usize);
            for k in 0..3 {
                if d[k] != 0.0 {
                    let tk = ((half[k] * d[k].signum()) - o[k]) / d[k];
                    if tk < t {
                        (t, wall) = (tk, 2 * k + (d[k] > 0.0) as usize);
                    }
                }
            }
            let r = t + rng.normal() * 1e-3;
            let cos_inc = d[wall / 2].abs();
            ScanPoint {
                position: o + d * r,
                intensity: (cos_inc * 40_000.0 / (1.0 + 0.01 * r * r)) as u16
                    + (rng.uniform() * 500.0) as u16,
                gps_time: i as f64 / 122_000.0,
                label: wall as u16 + 1,
                classes: [1, wall as u16 + 1, 100 + wall as u16],
                instance: wall as u32 + 1,
                range: r as f32,
                incidence_deg: cos_inc.acos().to_degrees() as f32,
                elevation_deg: (mirror.sin().asin().to_degrees()) as f32,
                scan: 0,
                line,
                sample,
                return_number: 1,
                returns: 1,
            }
        })
        .collect()
}

/// One format's round trip ([`round_trip`]).
#[derive(Clone, Copy, Debug)]
pub struct RoundTrip {
    /// Seconds to write the points.
    pub write_s: f64,
    /// Seconds to read them back (`None` for the formats `read_cloud` does not read).
    pub read_s: Option<f64>,
    /// File size.
    pub bytes: u64,
}

/// Writes `n` points of a synthetic scan (1024 × 4096, cycled; batches of 64 Ki as the simulator
/// hands them over) as `format` into `dir`, reads them back and removes the file: the speed of
/// each format's writer and reader (`bim2scan bench --formats`).
pub fn round_trip(
    format: crate::Format,
    n: u64,
    dir: &std::path::Path,
) -> Result<RoundTrip, crate::IoError> {
    let (lines, samples) = (1024u32, 4096u32);
    let chunk = hall_scan(lines, samples, 7);
    let path = dir.join(format!("bench.{}", format.extension()));
    let t = std::time::Instant::now();
    let header = crate::SinkHeader {
        offset: DVec3::ZERO,
        scale: 1e-5,
        source_id: 0,
        pose: Some((DVec3::ZERO, 0.0)),
        index_limit: samples,
        class_limit: [256, 256, 1 << 16], // as the default taxonomy
        ..Default::default()
    };
    let mut sink = crate::create_sink(format, &path, &header)?;
    let (mut left, mut at) = (n, 0usize);
    while left > 0 {
        let k = (left.min(65_536) as usize).min(chunk.len() - at);
        sink.write(&chunk[at..at + k])?;
        left -= k as u64;
        at = (at + k) % chunk.len();
    }
    sink.finish()?;
    let write_s = t.elapsed().as_secs_f64();
    let read_err = |e: std::io::Error| crate::IoError::Read {
        path: path.clone(),
        source: e,
    };
    let bytes = std::fs::metadata(&path).map_err(read_err)?.len();
    let read_s = if matches!(format, crate::Format::Xyz | crate::Format::Csv) {
        None
    } else {
        let t = std::time::Instant::now();
        let c = crate::read_cloud(&path).map_err(|e| read_err(std::io::Error::other(e)))?;
        if c.len() as u64 != n {
            let e = format!("read {} of {n} points", c.len());
            return Err(read_err(std::io::Error::other(e)));
        }
        Some(t.elapsed().as_secs_f64())
    };
    std::fs::remove_file(&path).map_err(|e| crate::IoError::Write {
        path: path.clone(),
        source: e,
    })?;
    Ok(RoundTrip {
        write_s,
        read_s,
        bytes,
    })
}
