//! Writer → reader round trips, per format: what `create_sink` writes, `read_cloud` reads back
//! (positions to the coordinate resolution, the three class levels, the instance), for class
//! ids that fit LAS's u8 extra bytes and for ids that need u16, and for grids whose line and
//! sample indices need u32.
use geom::DVec3;
use io::{create_sink, read_cloud, Format, ScanPoint, SinkHeader};

/// Every registered format: a new format is tested as soon as it is registered.
fn formats() -> Vec<Format> {
    io::FORMATS.iter().map(|f| f.format).collect()
}

fn points(n: usize, wide: bool, seed: u64) -> Vec<ScanPoint> {
    let mut r = geom::Rng::new(seed);
    (0..n)
        .map(|i| {
            let c = |k: u16| {
                if wide {
                    200 + (i as u16 * 37 + k) % 3000
                } else {
                    (i as u16 * 7 + k) % 250
                }
            };
            ScanPoint {
                position: DVec3::new(
                    100.0 + r.uniform() * 40.0,
                    -20.0 + r.uniform() * 30.0,
                    r.uniform() * 8.0,
                ),
                intensity: (i * 13 % 65536) as u16,
                gps_time: i as f64 * 1e-6,
                label: c(1),
                classes: [c(0), c(1), c(2)],
                instance: (i as u32).wrapping_mul(2_654_435_761) >> 4,
                range: 1.0 + r.uniform() as f32 * 50.0,
                incidence_deg: r.uniform() as f32 * 89.0,
                elevation_deg: r.uniform() as f32 * 180.0 - 90.0,
                scan: 3,
                line: if wide {
                    70_000 + i as u32
                } else {
                    i as u32 % 4096
                },
                sample: if wide {
                    66_000 + i as u32
                } else {
                    i as u32 % 8192
                },
                return_number: 1,
                returns: 1,
            }
        })
        .collect()
}

fn round_trip(format: Format, wide: bool) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(format!("cloud.{}", format.extension()));
    let pts = points(5_000, wide, 17);
    let header = SinkHeader {
        offset: DVec3::new(120.0, -5.0, 2.0),
        scale: 1e-5,
        source_id: 3,
        pose: Some((DVec3::new(120.0, -5.0, 1.5), 30.0)),
        index_limit: if wide { 200_000 } else { 8192 },
        class_limit: if wide { [4000; 3] } else { [256; 3] },
        ..Default::default()
    };
    let mut sink = create_sink(format, &path, &header).unwrap();
    // Two batches, as the simulator sends them.
    sink.write(&pts[..1234]).unwrap();
    sink.write(&pts[1234..]).unwrap();
    assert_eq!(sink.finish().unwrap().points, pts.len() as u64);
    let c = read_cloud(&path).unwrap();
    assert_eq!(c.len(), pts.len(), "{format:?}");
    assert!(c.has_taxonomy, "{format:?}: labels read back");
    // LAS/LAZ: 10 µm integers; the others store f64 (E57 in the scanner frame) or text with
    // enough digits; the reader keeps f32 offsets from a rounded origin (< 0.1 mm here).
    let tol = match format {
        Format::Las | Format::Laz => 0.5e-5 + 1e-5,
        _ => 1e-4,
    };
    for (i, p) in pts.iter().enumerate() {
        let d = (c.world(i) - p.position).abs().max_element();
        assert!(
            d <= tol,
            "{format:?} point {i}: {:?} vs {:?}",
            c.world(i),
            p.position
        );
        assert_eq!(c.classes[i], p.classes, "{format:?} point {i}");
        assert_eq!(c.instance[i], p.instance, "{format:?} point {i}");
    }
}

#[test]
fn every_format_reads_back_what_it_wrote() {
    for format in formats() {
        round_trip(format, false);
    }
}

#[test]
fn wide_classes_and_indices_read_back() {
    for format in formats() {
        round_trip(format, true);
    }
}
