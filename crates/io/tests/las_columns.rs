//! `read_points` gives back every field the LAS, LAZ and PLY writers wrote.
use geom::DVec3;

#[test]
fn every_field_round_trips_through_las_laz_and_ply() {
    let pts: Vec<io::ScanPoint> = (0..70_000u32)
        .map(|i| io::ScanPoint {
            position: DVec3::new(i as f64 * 0.001, 2.0 - i as f64 * 1e-4, 1.5)
                + DVec3::new(500.0, 20.0, 0.0),
            intensity: (i * 7 % 65_536) as u16,
            gps_time: i as f64 * 1e-6,
            label: (i % 30) as u16,
            classes: [
                (i % 6) as u16 + 1,
                (i % 36) as u16 + 1,
                (i % 300) as u16 + 1,
            ],
            instance: i / 3,
            range: 1.0 + i as f32 * 1e-3,
            incidence_deg: (i % 90) as f32,
            elevation_deg: 0.0,
            scan: 3,
            line: i / 100,
            sample: i % 100,
            return_number: 1 + (i % 2) as u8,
            returns: 2,
        })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    for f in [io::Format::Las, io::Format::Laz, io::Format::Ply] {
        let p = dir.path().join(format!("t.{}", f.extension()));
        let header = io::SinkHeader {
            offset: DVec3::new(500.0, 0.0, 0.0),
            scale: 1e-5,
            source_id: 3,
            index_limit: 1 << 20,
            class_limit: [7, 37, 301],
            ..Default::default()
        };
        let mut s = io::create_sink(f, &p, &header).unwrap();
        s.write(&pts).unwrap();
        s.finish().unwrap();
        let c = io::read_points(&p).unwrap();
        assert_eq!(c.len(), pts.len());
        if f != io::Format::Ply {
            // The columns a LAS file gives back, made without the file.
            let mut stored = io::PointColumns::default();
            for q in &pts {
                io::las::writer::push_as_stored(&mut stored, q, header.offset, header.scale);
            }
            assert!(stored == c, "{f:?}: push_as_stored differs from the file");
        }
        for (i, q) in pts.iter().enumerate() {
            for k in 0..3 {
                assert!(
                    (c.xyz[3 * i + k] - q.position[k]).abs() <= 0.5e-5 + 1e-9,
                    "{f:?} {i}"
                );
            }
            assert_eq!(c.intensity[i], q.intensity);
            assert_eq!(c.gps_time[i], q.gps_time);
            assert_eq!([c.class_l1[i], c.class_l2[i], c.class_l3[i]], q.classes);
            assert_eq!(c.instance[i], q.instance);
            assert!(
                (c.range[i] - q.range).abs() < 1e-3,
                "{} {}",
                c.range[i],
                q.range
            );
            assert!((c.incidence[i] - q.incidence_deg).abs() < 0.01);
            assert_eq!((c.line[i], c.sample[i]), (q.line, q.sample));
            assert_eq!(c.return_number[i], q.return_number);
            assert_eq!(c.scan_id[i], 3);
        }
    }
}

/// E57 keeps the scanner frame and the pose: positions, intensity, row/column, time stamps,
/// labels and the scan come back; the range is the distance from the scan's origin.
#[test]
fn e57_fields_round_trip_with_the_range_from_the_pose() {
    let origin = DVec3::new(10.0, -4.0, 1.6);
    let pts: Vec<io::ScanPoint> = (0..20_000u32)
        .map(|i| {
            let (az, el) = (i as f64 * 0.003, (i % 50) as f64 * 0.01 - 0.2);
            let range = 2.0 + (i % 700) as f64 * 0.01;
            let dir = DVec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
            io::ScanPoint {
                position: origin + dir * range,
                intensity: (i * 13 % 65_536) as u16,
                gps_time: 1e9 + i as f64 * 1e-6,
                classes: [
                    (i % 6) as u16 + 1,
                    (i % 36) as u16 + 1,
                    (i % 300) as u16 + 1,
                ],
                instance: i / 3,
                range: range as f32,
                scan: 4,
                line: i / 100,
                sample: i % 100,
                return_number: 1,
                returns: 1,
                ..Default::default()
            }
        })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("t.e57");
    let header = io::SinkHeader {
        pose: Some((origin, 30.0)),
        source_id: 4,
        ..Default::default()
    };
    let mut s = io::create_sink(io::Format::E57, &p, &header).unwrap();
    s.write(&pts).unwrap();
    s.finish().unwrap();
    let c = io::read_points(&p).unwrap();
    assert_eq!(c.len(), pts.len());
    for (i, q) in pts.iter().enumerate() {
        for k in 0..3 {
            assert!((c.xyz[3 * i + k] - q.position[k]).abs() < 1e-9, "{i}");
        }
        assert_eq!(c.intensity[i], q.intensity);
        assert_eq!(c.gps_time[i], q.gps_time);
        assert_eq!([c.class_l1[i], c.class_l2[i], c.class_l3[i]], q.classes);
        assert_eq!(c.instance[i], q.instance);
        assert!(
            (c.range[i] - q.range).abs() < 1e-5,
            "{} {}",
            c.range[i],
            q.range
        );
        assert_eq!((c.line[i], c.sample[i]), (q.line, q.sample));
        assert_eq!(c.scan_id[i], 4);
    }
}
