//! Chord tolerance on circular extrusions: the largest distance between the mesh and the
//! cylinder it tessellates, measured on the imported mesh against the radius in the file.
use std::path::Path;

/// A vertical vessel of radius `r` mm (file in millimetres), 4 m high, hollow with 20 mm
/// walls when `hollow`, at (1, 2, 0) m.
fn vessel(r: f64, hollow: bool) -> String {
    let profile = if hollow {
        format!("IFCCIRCLEHOLLOWPROFILEDEF(.AREA.,$,#21,{r:.1},20.)")
    } else {
        format!("IFCCIRCLEPROFILEDEF(.AREA.,$,#21,{r:.1})")
    };
    format!(
        "ISO-10303-21;
HEADER;
FILE_DESCRIPTION(('ViewDefinition [CoordinationView]'),'2;1');
FILE_NAME('v.ifc','2026-12-14T00:00:00',(),(),'hand','hand',$);
FILE_SCHEMA(('IFC4'));
ENDSEC;
DATA;
#1=IFCPROJECT('0YvctVUKr0kugbFTf53O9L',$,'p',$,$,$,$,(#3),#2);
#2=IFCUNITASSIGNMENT((#4));
#3=IFCGEOMETRICREPRESENTATIONCONTEXT($,'Model',3,1.E-5,#6,$);
#4=IFCSIUNIT(*,.LENGTHUNIT.,.MILLI.,.METRE.);
#5=IFCCARTESIANPOINT((1000.,2000.,0.));
#6=IFCAXIS2PLACEMENT3D(#5,$,$);
#7=IFCLOCALPLACEMENT($,#6);
#10=IFCCARTESIANPOINT((0.,0.,0.));
#11=IFCAXIS2PLACEMENT3D(#10,$,$);
#20=IFCCARTESIANPOINT((0.,0.));
#21=IFCAXIS2PLACEMENT2D(#20,$);
#22={profile};
#23=IFCDIRECTION((0.,0.,1.));
#24=IFCEXTRUDEDAREASOLID(#22,#11,#23,4000.);
#25=IFCSHAPEREPRESENTATION(#3,'Body','SweptSolid',(#24));
#26=IFCPRODUCTDEFINITIONSHAPE($,$,(#25));
#27=IFCTANK('1YvctVUKr0kugbFTf53O9L',$,'vessel',$,$,#7,#26,$,$);
ENDSEC;
END-ISO-10303-21;
"
    )
}

/// Largest chord error (m) of the outer wall: radius minus the distance from the axis to
/// the midpoint of each wall edge between neighbouring vertices on the bottom circle.
fn chord_error(text: &str, tolerance: Option<f64>) -> (f64, usize, bool) {
    let opts = import::ImportOptions {
        chord_tolerance: tolerance,
        ..Default::default()
    };
    let m = import::formats::ifc::read_bytes(text.as_bytes(), Path::new("v.ifc"), &opts).unwrap();
    assert_eq!(m.elements.len(), 1, "{:?}", m.failures);
    let e = &m.elements[0];
    let axis = geom::DVec3::new(1.0, 2.0, 0.0);
    let radial = |p: geom::DVec3| ((p.x - axis.x).powi(2) + (p.y - axis.y).powi(2)).sqrt();
    let r = e
        .mesh
        .positions
        .iter()
        .map(|&p| radial(p))
        .fold(0.0, f64::max);
    // Outer bottom ring, sorted by angle.
    let mut ring: Vec<f64> = e
        .mesh
        .positions
        .iter()
        .filter(|p| p.z.abs() < 1e-5 && (radial(**p) - r).abs() < 1e-5)
        .map(|p| (p.y - axis.y).atan2(p.x - axis.x))
        .collect();
    ring.sort_by(f64::total_cmp);
    ring.dedup_by(|a, b| (*a - *b).abs() < 1e-6);
    let n = ring.len();
    let widest = (0..n)
        .map(|i| {
            let next = if i + 1 < n {
                ring[i + 1]
            } else {
                ring[0] + std::f64::consts::TAU
            };
            next - ring[i]
        })
        .fold(0.0, f64::max);
    (r * (1.0 - (widest / 2.0).cos()), n, e.curved)
}

#[test]
fn circular_extrusions_meet_the_chord_tolerance() {
    for hollow in [false, true] {
        // A 3 m vessel: the kernel's 36 segments would be 11 mm off; refined to 5 mm by default.
        let text = vessel(3000.0, hollow);
        let (err, n, curved) = chord_error(&text, None);
        assert!(curved, "a circular extrusion stays curved (smooth normals)");
        assert!(
            err <= import::DEFAULT_CHORD_TOLERANCE + 1e-6 && n > 36,
            "{err} {n}"
        );
        for tol in [0.001, 0.0005, 0.05] {
            let (err, n2, _) = chord_error(&text, Some(tol));
            assert!(err <= tol + 1e-6, "{hollow} {tol}: {err}");
            // Not finer than needed: one segment fewer would exceed the tolerance.
            let coarser = 3.0 * (1.0 - (std::f64::consts::PI / (n2 - 1) as f64).cos());
            assert!(n2 == 8 || coarser > tol, "{tol}: {n2} segments, {coarser}");
        }
        // A 100 mm pipe keeps the kernel's density by default (its chords are 0.4 mm off).
        let (err, n, _) = chord_error(&vessel(100.0, hollow), None);
        assert_eq!(n, 36);
        assert!(err < 0.0004);
    }
}

#[test]
fn damaged_circular_extrusions_never_panic() {
    let text = vessel(3000.0, true);
    let data = text.find("DATA;").unwrap();
    for tol in [None, Some(1e-4)] {
        let opts = import::ImportOptions {
            chord_tolerance: tol,
            ..Default::default()
        };
        for (i, c) in text.char_indices().skip(data) {
            if !(c.is_ascii_digit() || c == '-' || c == '#' || c == '.') {
                continue;
            }
            for r in ["0", "-", "$"] {
                let mut m = text.clone();
                m.replace_range(i..i + 1, r);
                let ok = std::panic::catch_unwind(|| {
                    let _ =
                        import::formats::ifc::read_bytes(m.as_bytes(), Path::new("v.ifc"), &opts);
                })
                .is_ok();
                assert!(ok, "panicked with {r:?} at byte {i}");
            }
        }
    }
}
