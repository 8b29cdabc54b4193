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
