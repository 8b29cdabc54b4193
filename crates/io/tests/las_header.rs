//! Our LAS/LAZ headers checked field by field against the LAS 1.4 R15 specification's rules
//! (ASPRS, 2019), read from the bytes, not through our reader.

use geom::DVec3;
use io::meta::{CreationDate, Crs, FileMeta};
use io::{create_sink, Format, ScanPoint, SinkHeader};
use std::sync::Arc;

fn u16_at(b: &[u8], o: usize) -> u16 {
    u16::from_le_bytes(b[o..o + 2].try_into().unwrap())
}
fn u32_at(b: &[u8], o: usize) -> u32 {
    u32::from_le_bytes(b[o..o + 4].try_into().unwrap())
}
fn u64_at(b: &[u8], o: usize) -> u64 {
    u64::from_le_bytes(b[o..o + 8].try_into().unwrap())
}
fn f64_at(b: &[u8], o: usize) -> f64 {
    f64::from_le_bytes(b[o..o + 8].try_into().unwrap())
}

struct Vlr {
    user_id: String,
    record_id: u16,
    payload: Vec<u8>,
}

fn cstr(b: &[u8]) -> String {
    String::from_utf8_lossy(b.split(|&c| c == 0).next().unwrap()).to_string()
}

/// Checks the rules of the spec's §2.4 (public header block) and §2.5 (VLRs); returns the VLRs.
fn check_header(b: &[u8], points: u64, compressed: bool) -> Vec<Vlr> {
    assert_eq!(&b[0..4], b"LASF", "file signature");
    assert_eq!((b[24], b[25]), (1, 4), "version 1.4");
    let header_size = u16_at(b, 94);
    assert_eq!(header_size, 375, "a 1.4 header is 375 bytes");
    let global = u16_at(b, 6);
    let format = b[104];
    assert_eq!(format & 0x3F, 6, "point data record format 6");
    assert_eq!(
        format & 0x80 != 0,
        compressed,
        "LASzip marks the format with bit 7"
    );
    // §2.4: "The WKT bit must be set for point data record formats 6-10".
    assert!(global & (1 << 4) != 0, "global encoding bit 4 (WKT) is set");
    assert_eq!(
        global & (1 << 3),
        0,
        "no GeoTIFF/WKT mix-up: bit 3 is reserved"
    );
    let day = u16_at(b, 90);
    let year = u16_at(b, 92);
    assert!((1..=366).contains(&day), "creation day of year {day}");
    assert!((1990..=2100).contains(&year), "creation year {year}");
    let offset_to_points = u32_at(b, 96) as usize;
    let n_vlrs = u32_at(b, 100) as usize;
    let record_len = u16_at(b, 105) as usize;
    assert!(record_len >= 30, "format 6 records are at least 30 bytes");
    // Legacy counts are 0 for formats 6-10.
    assert_eq!(u32_at(b, 107), 0, "legacy point count");
    assert!(
        b[111..131].iter().all(|&x| x == 0),
        "legacy points by return"
    );
    let scale = [f64_at(b, 131), f64_at(b, 139), f64_at(b, 147)];
    assert!(scale.iter().all(|s| *s > 0.0));
    let (max, min) = (
        [f64_at(b, 179), f64_at(b, 195), f64_at(b, 211)],
        [f64_at(b, 187), f64_at(b, 203), f64_at(b, 219)],
    );
    if points > 0 {
        assert!((0..3).all(|k| min[k] <= max[k]), "bounds {min:?} {max:?}");
    }
    assert_eq!(u64_at(b, 247), points, "number of point records");
    let by_return: u64 = (0..15).map(|k| u64_at(b, 255 + 8 * k)).sum();
    assert_eq!(by_return, points, "points by return add up");
    // VLRs fill the space up to the point data exactly.
    let mut at = header_size as usize;
    let mut vlrs = vec![];
    for _ in 0..n_vlrs {
        let len = u16_at(b, at + 20) as usize;
        vlrs.push(Vlr {
            user_id: cstr(&b[at + 2..at + 18]),
            record_id: u16_at(b, at + 18),
            payload: b[at + 54..at + 54 + len].to_vec(),
        });
        at += 54 + len;
    }
    assert_eq!(at, offset_to_points, "offset to point data = header + VLRs");
    // §2.5: with the WKT bit set, the CRS is a WKT VLR and no GeoTIFF keys are written.
    let wkt: Vec<&Vlr> = vlrs
        .iter()
        .filter(|v| v.user_id == "LASF_Projection" && v.record_id == 2112)
        .collect();
    assert_eq!(wkt.len(), 1, "one OGC WKT CRS VLR");
    assert!(!vlrs
        .iter()
        .any(|v| v.user_id == "LASF_Projection" && v.record_id == 34735));
    assert_eq!(wkt[0].payload.last(), Some(&0), "WKT is NUL-terminated");
    // The extra bytes declared make up the record's length.
    let eb: usize = vlrs
        .iter()
        .filter(|v| v.user_id == "LASF_Spec" && v.record_id == 4)
        .flat_map(|v| v.payload.chunks_exact(192))
        .map(|d| {
            let ty = d[2];
            let size = [0, 1, 1, 2, 2, 4, 4, 8, 8, 4, 8];
            if ty == 0 {
                d[3] as usize
            } else {
                size[ty as usize]
            }
        })
        .sum();
    assert_eq!(
        record_len,
        30 + eb,
        "record length = format 6 base + declared extra bytes"
    );
    vlrs
}

fn points(n: usize) -> Vec<ScanPoint> {
    (0..n)
        .map(|i| ScanPoint {
            position: DVec3::new(
                500_000.0 + i as f64 * 0.01,
                5_400_000.0,
                30.0 + (i % 7) as f64,
            ),
            intensity: 1000 + i as u16,
            return_number: 1,
            returns: 1,
            line: (i / 10) as u32,
            sample: (i % 10) as u32,
            instance: 1 + (i % 3) as u32,
            classes: [1, 2, 3],
            ..Default::default()
        })
        .collect()
}

#[test]
fn las_and_laz_headers_follow_the_specification() {
    let dir = tempfile::tempdir().unwrap();
    let meta = FileMeta {
        crs: Crs::parse("EPSG:25832").unwrap(),
        created: CreationDate::parse("2026-12-17").unwrap(),
        ..Default::default()
    };
    for (format, compressed) in [(Format::Las, false), (Format::Laz, true)] {
        for n in [0usize, 1, 2500] {
            let path = dir.path().join(format!("c{n}.{}", format.extension()));
            let header = SinkHeader {
                offset: DVec3::new(500_000.0, 5_400_000.0, 0.0),
                meta: Arc::new(meta.clone()),
                ..Default::default()
            };
            let mut s = create_sink(format, &path, &header).unwrap();
            s.write(&points(n)).unwrap();
            s.finish().unwrap();
            let b = std::fs::read(&path).unwrap();
            let vlrs = check_header(&b, n as u64, compressed);
            let wkt = vlrs.iter().find(|v| v.record_id == 2112).unwrap();
            let text = String::from_utf8_lossy(&wkt.payload[..wkt.payload.len() - 1]);
            assert!(text.contains("AUTHORITY[\"EPSG\",\"25832\"]]"), "{text}");
            assert_eq!((u16_at(&b, 90), u16_at(&b, 92)), (351, 2026));
        }
    }
}

#[test]
fn default_crs_is_a_local_engineering_crs_and_the_date_is_fixed() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("c.las");
    let mut s = create_sink(Format::Las, &path, &SinkHeader::default()).unwrap();
    s.write(&points(10)).unwrap();
    s.finish().unwrap();
    let b = std::fs::read(&path).unwrap();
    let vlrs = check_header(&b, 10, false);
    let wkt = vlrs.iter().find(|v| v.record_id == 2112).unwrap();
    assert!(String::from_utf8_lossy(&wkt.payload).starts_with("LOCAL_CS["));
    assert_eq!((u16_at(&b, 90), u16_at(&b, 92)), (1, 2000));
}
