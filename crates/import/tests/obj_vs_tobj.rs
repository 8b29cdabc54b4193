//! Our OBJ reader against an independent one (tobj) on third-party files.
use std::path::Path;

fn tobj_stats(path: &Path) -> (usize, f64) {
    let (models, _) = tobj::load_obj(
        path,
        &tobj::LoadOptions {
            triangulate: true,
            single_index: false,
            ignore_points: true,
            ignore_lines: true,
        },
    )
    .unwrap();
    let mut tris = 0;
    let mut area = 0.0;
    for m in &models {
        let p = &m.mesh.positions;
        for t in m.mesh.indices.chunks(3) {
            let v = |i: u32| {
                geom::DVec3::new(
                    p[3 * i as usize] as f64,
                    p[3 * i as usize + 1] as f64,
                    p[3 * i as usize + 2] as f64,
                )
            };
            let a = geom::triangle_area(v(t[0]), v(t[1]), v(t[2]));
            if a > 0.0 {
                tris += 1;
                area += a;
            }
        }
    }
    (tris, area)
}

#[test]
fn agrees_with_tobj() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/obj");
    for f in ["fandisk.obj", "sphere.obj", "cube.obj"] {
        let path = dir.join(f);
        let ours = import::load(&path, &import::ImportOptions::default()).unwrap();
        let (t, a) = tobj_stats(&path);
        assert_eq!(ours.triangle_count(), t, "{f}: triangle count");
        let oa: f64 = ours.elements.iter().map(|e| e.mesh.area()).sum();
        // tobj reads f32 positions: allow its rounding.
        assert!((oa - a).abs() / a < 1e-5, "{f}: area {oa} vs tobj {a}");
    }
    let cube = import::load(&dir.join("cube.obj"), &import::ImportOptions::default()).unwrap();
    assert_eq!(cube.elements[0].name, "cube.001.part");
}

#[test]
fn missing_and_unsupported_files() {
    let e = import::load(
        Path::new("/nonexistent/x.obj"),
        &import::ImportOptions::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("/nonexistent/x.obj"));
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/obj");
    let e = import::load(
        &dir.join("PROVENANCE.md"),
        &import::ImportOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(e, import::ImportError::UnsupportedFormat { .. }),
        "{e}"
    );
}
