//! Expected L1/L2 classes for the element classes of real MEP and steel IFC files.
use std::path::Path;

const EXPECT: &[(&str, &str, &str, &str)] = &[
    (
        "bim2sim-test-resources/B01_2_HeatExchanger_Pipes.ifc",
        "IfcPipeSegment",
        "piping",
        "pipe",
    ),
    (
        "bim2sim-test-resources/B01_2_HeatExchanger_Pipes.ifc",
        "IfcPipeFitting",
        "piping",
        "pipe_fitting",
    ),
    (
        "ifcopenshell-files/1269--Project_IfcDuctFitting.ifc",
        "IfcDuctSegment",
        "hvac",
        "duct",
    ),
    (
        "ifcopenshell-files/1269--Project_IfcDuctFitting.ifc",
        "IfcDuctFitting",
        "hvac",
        "duct_fitting",
    ),
    // IFC2x3 generic flow classes, resolved through their type objects.
    (
        "moult-bcf-test-cases/MEP.ifc",
        "IfcFlowSegment",
        "hvac",
        "duct",
    ),
    (
        "moult-bcf-test-cases/MEP.ifc",
        "IfcFlowFitting",
        "hvac",
        "duct_fitting",
    ),
    (
        "crossstyle-mep2bim/demo2.ifc",
        "IfcFlowTerminal",
        "hvac",
        "air_terminal_damper",
    ),
    (
        "ifcopenshell-files/435--cableCarrier--abort--augmented.ifc",
        "IfcCableCarrierSegment",
        "electrical_instrumentation",
        "cable_carrier",
    ),
    (
        "ifcopenshell-files/geometrygym_great_court_roof.ifc",
        "IfcBeam",
        "structure",
        "beam",
    ),
    (
        "specklesystems-speckle-server/steelplates.ifc",
        "IfcBeam",
        "structure",
        "beam",
    ),
    (
        "specklesystems-speckle-server/steelplates.ifc",
        "IfcColumn",
        "structure",
        "column",
    ),
    (
        "specklesystems-speckle-server/steelplates.ifc",
        "IfcPlate",
        "structure",
        "plate",
    ),
    (
        "moult-bcf-test-cases/Estructura.ifc",
        "IfcColumn",
        "structure",
        "column",
    ),
    (
        "thatopen-engine_web-ifc/duplex.ifc",
        "IfcWallStandardCase",
        "structure",
        "wall",
    ),
    (
        "thatopen-engine_web-ifc/duplex.ifc",
        "IfcDoor",
        "structure",
        "door_window",
    ),
    (
        "thatopen-engine_web-ifc/duplex.ifc",
        "IfcStairFlight",
        "structure",
        "stair_ladder",
    ),
    (
        "thatopen-engine_web-ifc/duplex.ifc",
        "IfcRailing",
        "structure",
        "railing",
    ),
    (
        "thatopen-engine_web-ifc/duplex.ifc",
        "IfcFurnishingElement",
        "other",
        "furnishing",
    ),
];

#[test]
#[ignore = "needs ../shared/data (run by .ci/run with --include-ignored)"]
fn shared_ifc_elements_get_expected_classes() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    assert!(root.exists(), "../shared/data not found");
    let tax = taxonomy::Taxonomy::default_taxonomy();
    let mut checked = 0;
    let mut files: Vec<&str> = EXPECT.iter().map(|e| e.0).collect();
    files.dedup();
    for f in files {
        let m = import::load_allow_empty(&root.join(f), &import::ImportOptions::default()).unwrap();
        let l = tax.classify(&m);
        for (file, class, l1, l2) in EXPECT.iter().filter(|e| e.0 == f) {
            let mut n = 0;
            for (e, i) in m.elements.iter().zip(&l.instances) {
                if e.attributes.get("ifc_class").map(String::as_str) == Some(*class) {
                    n += 1;
                    assert_eq!(
                        (
                            tax.class_name(1, i.class_l1).unwrap(),
                            tax.class_name(2, i.class_l2).unwrap()
                        ),
                        (*l1, *l2),
                        "{file}: {class} {} (rule {})",
                        i.guid,
                        i.rule
                    );
                }
            }
            if *class != "IfcCableCarrierSegment" {
                assert!(n > 0, "{file}: no {class} elements");
            }
            checked += n;
        }
        assert!(
            l.decisions.is_empty() || f.contains("duplex"),
            "{f}: unmatched elements {:?}",
            l.decisions.iter().map(|d| &d.name).collect::<Vec<_>>()
        );
    }
    assert!(checked > 5000);
}
