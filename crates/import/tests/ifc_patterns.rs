//! Geometry patterns of real exporters (issue 17), each in a small hand-written IFC with a
//! closed-form answer.
use std::path::Path;

fn ifc(body: &str) -> String {
    format!(
        "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION((''),'2;1');\nFILE_NAME('t.ifc','2026-01-01T00:00:00',(''),(''),'','','');\nFILE_SCHEMA(('IFC4'));\nENDSEC;\nDATA;\n\
#1=IFCPROJECT('0YvctVUKr0kugbFTf53O9L',$,'p',$,$,$,$,(#3),#2);\n\
#2=IFCUNITASSIGNMENT((#4));\n\
#3=IFCGEOMETRICREPRESENTATIONCONTEXT($,'Model',3,1.E-5,#6,$);\n\
#4=IFCSIUNIT(*,.LENGTHUNIT.,$,.METRE.);\n\
#5=IFCCARTESIANPOINT((0.,0.,0.));\n\
#6=IFCAXIS2PLACEMENT3D(#5,$,$);\n\
#7=IFCLOCALPLACEMENT($,#6);\n\
#8=IFCDIRECTION((0.,0.,1.));\n\
#9=IFCCARTESIANPOINT((0.,0.));\n\
#10=IFCAXIS2PLACEMENT2D(#9,$);\n\
{body}ENDSEC;\nEND-ISO-10303-21;\n"
    )
}

fn load(text: &str) -> import::Model {
    import::formats::ifc::read_bytes(
        text.as_bytes(),
        Path::new("pattern.ifc"),
        &Default::default(),
    )
    .unwrap()
}

/// A 1 × 2 × 3 m box as a representation map, and a mapped item placing it.
const BOX_MAP: &str = "#20=IFCRECTANGLEPROFILEDEF(.AREA.,$,#10,1.,2.);\n\
#21=IFCEXTRUDEDAREASOLID(#20,#6,#8,3.);\n\
#22=IFCSHAPEREPRESENTATION(#3,'Body','SweptSolid',(#21));\n\
#23=IFCREPRESENTATIONMAP(#6,#22);\n\
#24=IFCCARTESIANTRANSFORMATIONOPERATOR3D($,$,#5,1.,$);\n\
#25=IFCMAPPEDITEM(#23,#24);\n";

#[test]
fn a_body_representation_listed_twice_is_meshed_once() {
    // IfcProductDefinitionShape with two 'Body' MappedRepresentations of the same mapped item
    // (a heating-system export): one box, area 2·(1·2 + 1·3 + 2·3) = 22 m², 12 triangles.
    let m = load(&ifc(&format!(
        "{BOX_MAP}#26=IFCSHAPEREPRESENTATION(#3,'Body','MappedRepresentation',(#25));\n\
#27=IFCSHAPEREPRESENTATION(#3,'Body','MappedRepresentation',(#25));\n\
#28=IFCPRODUCTDEFINITIONSHAPE($,$,(#26,#27));\n\
#29=IFCPIPEFITTING('1YvctVUKr0kugbFTf53O9L',$,'fitting',$,$,#7,#28,$,$);\n"
    )));
    assert_eq!(m.elements.len(), 1);
    let e = &m.elements[0];
    assert!(
        (e.mesh.area() - 22.0).abs() < 1e-6,
        "area {}",
        e.mesh.area()
    );
    assert_eq!(e.mesh.triangle_count(), 12);
    assert_eq!(
        e.attributes.get("representation").map(String::as_str),
        Some("#26 Body MappedRepresentation")
    );
}

#[test]
fn the_same_mapped_item_twice_in_one_representation_counts_once() {
    let m = load(&ifc(&format!(
        "{BOX_MAP}#26=IFCSHAPEREPRESENTATION(#3,'Body','MappedRepresentation',(#25,#25));\n\
#28=IFCPRODUCTDEFINITIONSHAPE($,$,(#26));\n\
#29=IFCVALVE('1YvctVUKr0kugbFTf53O9L',$,'valve',$,$,#7,#28,$,$);\n"
    )));
    assert!(
        (m.elements[0].mesh.area() - 22.0).abs() < 1e-6,
        "area {}",
        m.elements[0].mesh.area()
    );
}

#[test]
fn a_body_that_gives_no_geometry_is_reported_with_its_reason() {
    // A plate whose mapped item's source representation holds only a curve: no mesh, but a
    // failure naming the element and what its representation holds, and a warning.
    let m = load(&ifc("#30=IFCCARTESIANPOINT((0.,0.,0.));\n\
#31=IFCCARTESIANPOINT((1.,0.,0.));\n\
#32=IFCPOLYLINE((#30,#31));\n\
#33=IFCSHAPEREPRESENTATION(#3,'Body','Curve3D',(#32));\n\
#34=IFCREPRESENTATIONMAP(#6,#33);\n\
#35=IFCCARTESIANTRANSFORMATIONOPERATOR3D($,$,#5,1.,$);\n\
#36=IFCMAPPEDITEM(#34,#35);\n\
#37=IFCSHAPEREPRESENTATION(#3,'Body','MappedRepresentation',(#36));\n\
#38=IFCPRODUCTDEFINITIONSHAPE($,$,(#37));\n\
#39=IFCPLATE('2YvctVUKr0kugbFTf53O9L',$,'plate',$,$,#7,#38,$,$);\n\
#40=IFCWALL('3YvctVUKr0kugbFTf53O9L',$,'no representation',$,$,#7,$,$,$);\n"));
    assert!(m.elements.is_empty());
    let f = m
        .failures
        .iter()
        .find(|f| f.guid == "2YvctVUKr0kugbFTf53O9L")
        .expect("the plate is reported");
    assert!(
        f.reason.contains("IfcMappedItem of #33") && f.reason.contains("IfcPolyline"),
        "{}",
        f.reason
    );
    assert!(
        m.warnings
            .iter()
            .any(|w| w.contains("2YvctVUKr0kugbFTf53O9L")),
        "{:?}",
        m.warnings
    );
}
