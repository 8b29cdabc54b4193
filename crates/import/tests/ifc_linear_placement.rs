//! Linear placements on a hand-written IFC 4.3 alignment, against closed-form positions.
use std::path::Path;

/// A 1 m cube (extruded square, centred in plan, from z = 0 up) placed by distance along a
/// plan alignment: a 100 m line heading +x from (10, 20), then a circular arc of radius 200
/// turning left (or right, travelled against its parameter, for `negative`), with a gradient
/// curve rising at 2 % from height 5.
fn model(along: f64, lateral: f64, negative: bool, gradient: bool) -> String {
    let arc_len = if negative {
        -314.159265358979
    } else {
        314.159265358979
    };
    let basis = if gradient { "#40" } else { "#30" };
    format!(
        "ISO-10303-21;
HEADER;
FILE_DESCRIPTION(('ViewDefinition [Alignment-basedReferenceView]'),'2;1');
FILE_NAME('a.ifc','2026-12-14T00:00:00',(),(),'hand','hand',$);
FILE_SCHEMA(('IFC4X3_ADD2'));
ENDSEC;
DATA;
#1=IFCPROJECT('0YvctVUKr0kugbFTf53O9L',$,'p',$,$,$,$,(#3),#2);
#2=IFCUNITASSIGNMENT((#4));
#3=IFCGEOMETRICREPRESENTATIONCONTEXT($,'Model',3,1.E-5,#6,$);
#4=IFCSIUNIT(*,.LENGTHUNIT.,$,.METRE.);
#5=IFCCARTESIANPOINT((0.,0.,0.));
#6=IFCAXIS2PLACEMENT3D(#5,$,$);
#7=IFCLOCALPLACEMENT($,#6);
#10=IFCCARTESIANPOINT((0.,0.));
#11=IFCDIRECTION((1.,0.));
#12=IFCVECTOR(#11,1.);
#13=IFCLINE(#10,#12);
#14=IFCCARTESIANPOINT((10.,20.));
#15=IFCAXIS2PLACEMENT2D(#14,#11);
#16=IFCCURVESEGMENT(.CONTINUOUS.,#15,IFCLENGTHMEASURE(0.),IFCLENGTHMEASURE(100.),#13);
#17=IFCCIRCLE(#18,200.);
#18=IFCAXIS2PLACEMENT2D(#10,$);
#19=IFCCARTESIANPOINT((110.,20.));
#20=IFCAXIS2PLACEMENT2D(#19,#11);
#21=IFCCURVESEGMENT(.CONTSAMEGRADIENT.,#20,IFCLENGTHMEASURE(0.),IFCLENGTHMEASURE({arc_len}),#17);
#30=IFCCOMPOSITECURVE((#16,#21),.F.);
#31=IFCDIRECTION((0.999800019996001,0.0199960007998400));
#32=IFCCARTESIANPOINT((0.,5.));
#33=IFCAXIS2PLACEMENT2D(#32,#31);
#34=IFCCURVESEGMENT(.CONTINUOUS.,#33,IFCLENGTHMEASURE(0.),IFCLENGTHMEASURE(1000.),#13);
#40=IFCGRADIENTCURVE((#34),.F.,#30,$);
#50=IFCPOINTBYDISTANCEEXPRESSION(IFCLENGTHMEASURE({along}),{lateral},0.,0.,{basis});
#51=IFCAXIS2PLACEMENTLINEAR(#50,$,$);
#52=IFCLINEARPLACEMENT(#7,#51,$);
#60=IFCCARTESIANPOINT((-0.5,-0.5));
#61=IFCCARTESIANPOINT((0.5,-0.5));
#62=IFCCARTESIANPOINT((0.5,0.5));
#63=IFCCARTESIANPOINT((-0.5,0.5));
#64=IFCPOLYLINE((#60,#61,#62,#63,#60));
#65=IFCARBITRARYCLOSEDPROFILEDEF(.AREA.,$,#64);
#66=IFCDIRECTION((0.,0.,1.));
#67=IFCEXTRUDEDAREASOLID(#65,#6,#66,1.);
#68=IFCSHAPEREPRESENTATION(#3,'Body','SweptSolid',(#67));
#69=IFCPRODUCTDEFINITIONSHAPE($,$,(#68));
#70=IFCBUILDINGELEMENTPROXY('1YvctVUKr0kugbFTf53O9L',$,'cube',$,$,#52,#69,$,$);
ENDSEC;
END-ISO-10303-21;
"
    )
}

fn centre(text: &str) -> [f64; 3] {
    let m = import::formats::ifc::read_bytes(
        text.as_bytes(),
        Path::new("alignment.ifc"),
        &import::ImportOptions::default(),
    )
    .unwrap();
    assert_eq!(m.elements.len(), 1, "{:?}", m.failures);
    let b = m.elements[0].mesh.bounds();
    [
        0.5 * (b.min.x + b.max.x),
        0.5 * (b.min.y + b.max.y),
        b.min.z,
    ]
}

#[test]
fn cube_lands_where_the_closed_form_puts_it() {
    let r = 200.0_f64;
    for (along, lateral, negative) in [
        (50.0, 0.0, false),
        (50.0, 3.0, false),
        (100.0 + r * std::f64::consts::FRAC_PI_4, 2.0, false),
        (100.0 + r * std::f64::consts::FRAC_PI_4, 2.0, true),
        (100.0 + r * std::f64::consts::FRAC_PI_2, -1.5, false),
    ] {
        let (p, heading) = if along <= 100.0 {
            ([10.0 + along, 20.0], 0.0_f64)
        } else {
            let phi = (along - 100.0) / r;
            let s = if negative { -1.0 } else { 1.0 };
            (
                [110.0 + r * phi.sin(), 20.0 + s * r * (1.0 - phi.cos())],
                s * phi,
            )
        };
        // Lateral offsets go to the left of travel.
        let want = [
            p[0] - lateral * heading.sin(),
            p[1] + lateral * heading.cos(),
        ];
        let c = centre(&model(along, lateral, negative, false));
        // The cube turns with the alignment; its plan centre is the placement point.
        assert!(
            (c[0] - want[0]).abs() < 1e-4 && (c[1] - want[1]).abs() < 1e-4 && c[2].abs() < 1e-4,
            "along {along} lateral {lateral} negative {negative}: {c:?} vs {want:?}"
        );
        // On the gradient curve the base rises 2 % per metre of plan distance from 5 m; the
        // cube tilts with the slope, so its lowest corner is half a side times the slope lower.
        let c = centre(&model(along, lateral, negative, true));
        let z = 5.0 + 0.02 * along;
        assert!(
            (c[2] - (z - 0.5 * 0.0199960007998400)).abs() < 2e-3,
            "gradient at {along}: base {} vs {z}",
            c[2]
        );
    }
}

#[test]
fn damaged_alignments_never_panic() {
    // Every truncation and single-character damage of the alignment's numbers and references
    // (zero or negative radii, lengths, missing segments) is a warning or a skipped element.
    let text = model(250.0, 1.0, true, true);
    let bytes = text.as_bytes();
    let opts = import::ImportOptions::default();
    let read = |b: &[u8]| {
        std::panic::catch_unwind(|| {
            let _ = import::formats::ifc::read_bytes(b, Path::new("a.ifc"), &opts);
        })
        .is_ok()
    };
    for cut in (0..bytes.len()).step_by(5) {
        assert!(read(&bytes[..cut]), "panicked on the first {cut} bytes");
    }
    let data = text.find("DATA;").unwrap();
    for (i, c) in text.char_indices().skip(data) {
        if !(c.is_ascii_digit() || c == '-' || c == '#') {
            continue;
        }
        for r in ["0", "-", "$", "9"] {
            let mut m = text.clone();
            m.replace_range(i..i + 1, r);
            assert!(read(m.as_bytes()), "panicked with {r:?} at byte {i}");
        }
    }
}
