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

/// `IfcSurfaceCurveSweptAreaSolid` of a centred `xdim × ydim` rectangle along `directrix` (its
/// records, ending with `#60`) on reference surface `#61`, as an IfcMember.
fn swept_member(directrix: &str, surface: &str, xdim: f64, ydim: f64) -> import::Model {
    load(&ifc(&format!(
        "{directrix}{surface}\
#62=IFCRECTANGLEPROFILEDEF(.AREA.,$,#10,{xdim:?},{ydim:?});\n\
#63=IFCSURFACECURVESWEPTAREASOLID(#62,#6,#60,$,$,#61);\n\
#64=IFCSHAPEREPRESENTATION(#3,'Body','AdvancedSweptSolid',(#63));\n\
#65=IFCPRODUCTDEFINITIONSHAPE($,$,(#64));\n\
#66=IFCMEMBER('4YvctVUKr0kugbFTf53O9L',$,'member',$,$,#7,#65,$,$);\n"
    )))
}

/// A quarter circle of radius 5 about the origin in the xy plane, from (5, 0) to (0, 5).
const QUARTER_CIRCLE: &str = "#50=IFCCARTESIANPOINT((5.,0.,0.));\n\
#51=IFCCARTESIANPOINT((0.,5.,0.));\n\
#52=IFCAXIS2PLACEMENT3D(#5,$,$);\n\
#53=IFCCIRCLE(#52,5.);\n\
#60=IFCTRIMMEDCURVE(#53,(#50),(#51),.T.,.CARTESIAN.);\n";

/// Area and bounds of a solid annular sector: radii r ± w/2, height h, angle θ.
fn annular_sector_area(r: f64, w: f64, h: f64, theta: f64) -> f64 {
    2.0 * theta * r * w + 2.0 * theta * r * h + 2.0 * w * h
}

fn assert_close(got: f64, want: f64, rel: f64, what: &str) {
    assert!((got / want - 1.0).abs() < rel, "{what}: {got} vs {want}");
}

fn assert_bounds(e: &geom::Element, min: [f64; 3], max: [f64; 3]) {
    let b = e.mesh.bounds();
    for k in 0..3 {
        assert!(
            (b.min[k] - min[k]).abs() < 0.01 && (b.max[k] - max[k]).abs() < 0.01,
            "{b:?}"
        );
    }
}

#[test]
fn a_sweep_along_an_arc_on_a_plane_is_an_annular_sector() {
    // Profile x along the plane's normal (z, 0.4 m), y radial (0.2 m).
    let m = swept_member(QUARTER_CIRCLE, "#61=IFCPLANE(#6);\n", 0.4, 0.2);
    let e = &m.elements[0];
    let want = annular_sector_area(5.0, 0.2, 0.4, std::f64::consts::FRAC_PI_2);
    assert_close(e.mesh.area(), want, 0.005, "area");
    assert_bounds(e, [0.0, 0.0, -0.2], [5.1, 5.1, 0.2]);
}

#[test]
fn a_sweep_on_a_cylindrical_surface_turns_the_profile_with_its_normal() {
    // The same arc on the cylinder r = 5 about z: the profile's x is radial (0.2 m), its y
    // vertical (0.4 m): the same annular sector.
    let m = swept_member(
        QUARTER_CIRCLE,
        "#61=IFCCYLINDRICALSURFACE(#6,5.);\n",
        0.2,
        0.4,
    );
    let e = &m.elements[0];
    let want = annular_sector_area(5.0, 0.2, 0.4, std::f64::consts::FRAC_PI_2);
    assert_close(e.mesh.area(), want, 0.005, "area");
    assert_bounds(e, [0.0, 0.0, -0.2], [5.1, 5.1, 0.2]);
}

#[test]
fn a_sweep_along_a_composite_of_a_line_and_an_arc() {
    // 3 m straight along x, then a quarter circle of radius 2 to (5, 2): a 0.2 m square bar.
    let directrix = "#40=IFCCARTESIANPOINT((0.,0.,0.));\n\
#41=IFCCARTESIANPOINT((3.,0.,0.));\n\
#42=IFCPOLYLINE((#40,#41));\n\
#43=IFCCOMPOSITECURVESEGMENT(.CONTINUOUS.,.T.,#42);\n\
#44=IFCCARTESIANPOINT((3.,2.,0.));\n\
#45=IFCAXIS2PLACEMENT3D(#44,$,$);\n\
#46=IFCCIRCLE(#45,2.);\n\
#47=IFCCARTESIANPOINT((5.,2.,0.));\n\
#48=IFCTRIMMEDCURVE(#46,(#41),(#47),.T.,.CARTESIAN.);\n\
#49=IFCCOMPOSITECURVESEGMENT(.CONTINUOUS.,.T.,#48);\n\
#60=IFCCOMPOSITECURVE((#43,#49),.F.);\n";
    let m = swept_member(directrix, "#61=IFCPLANE(#6);\n", 0.2, 0.2);
    let e = &m.elements[0];
    let straight = 4.0 * 0.2 * 3.0;
    let arc = annular_sector_area(2.0, 0.2, 0.2, std::f64::consts::FRAC_PI_2) - 2.0 * 0.04;
    assert_close(e.mesh.area(), straight + arc + 2.0 * 0.04, 0.005, "area");
    assert_bounds(e, [0.0, -0.1, -0.1], [5.1, 2.0, 0.1]);
}

#[test]
fn a_sweep_along_an_arc_on_a_vertical_plane_has_its_profile_across_the_plane() {
    // The quarter circle in the xz plane (an arch), on the plane y = 0: the profile's x is
    // the plane's normal y (0.4 m), its y radial in the plane (0.2 m).
    let directrix = "#50=IFCCARTESIANPOINT((5.,0.,0.));\n\
#51=IFCCARTESIANPOINT((0.,0.,5.));\n\
#54=IFCDIRECTION((0.,-1.,0.));\n\
#55=IFCDIRECTION((1.,0.,0.));\n\
#52=IFCAXIS2PLACEMENT3D(#5,#54,#55);\n\
#53=IFCCIRCLE(#52,5.);\n\
#60=IFCTRIMMEDCURVE(#53,(#50),(#51),.T.,.CARTESIAN.);\n";
    let m = swept_member(directrix, "#61=IFCPLANE(#52);\n", 0.4, 0.2);
    let e = &m.elements[0];
    let want = annular_sector_area(5.0, 0.2, 0.4, std::f64::consts::FRAC_PI_2);
    assert_close(e.mesh.area(), want, 0.005, "area");
    assert_bounds(e, [0.0, -0.2, 0.0], [5.1, 0.2, 5.1]);
}

#[test]
fn a_sweep_along_a_b_spline_follows_the_curve() {
    // A clamped quadratic B-spline with control points (0,0), (2,0), (2,2): a 0.1 m square bar
    // whose length is the curve's (checked by the area of the four sides, caps aside).
    let directrix = "#40=IFCCARTESIANPOINT((0.,0.,0.));\n\
#41=IFCCARTESIANPOINT((2.,0.,0.));\n\
#42=IFCCARTESIANPOINT((2.,2.,0.));\n\
#60=IFCBSPLINECURVEWITHKNOTS(2,(#40,#41,#42),.UNSPECIFIED.,.F.,.F.,(3,3),(0.,1.),.UNSPECIFIED.);\n";
    let m = swept_member(directrix, "#61=IFCPLANE(#6);\n", 0.1, 0.1);
    let e = m
        .elements
        .first()
        .unwrap_or_else(|| panic!("{:?} {:?}", m.failures, m.warnings));
    // The curve is P(u) = (4u − 2u², 2u²): length ∫ |P'| du, |P'| = √((4 − 4u)² + (4u)²).
    let n = 100_000;
    let len: f64 = (0..n)
        .map(|i| {
            let u = (i as f64 + 0.5) / n as f64;
            ((4.0 - 4.0 * u).powi(2) + (4.0 * u).powi(2)).sqrt() / n as f64
        })
        .sum();
    assert_close(e.mesh.area(), 4.0 * 0.1 * len + 2.0 * 0.01, 0.01, "area");
    assert_bounds(e, [0.0, -0.05, -0.05], [2.05, 2.0, 0.05]);
}

/// An `IfcFacetedBrep` box `[x0,x1]×[y0,y1]×[z0,z1]` with instance ids from `id` (the brep
/// itself is `#id`).
fn brep_box(id: u32, min: [f64; 3], max: [f64; 3]) -> String {
    let mut s = String::new();
    let p = |i: u32| id + 1 + i;
    let (lo, hi) = (geom::DVec3::from_array(min), geom::DVec3::from_array(max));
    for i in 0..8u32 {
        let c = geom::box_corner(lo, hi, i);
        s += &format!(
            "#{}=IFCCARTESIANPOINT(({:?},{:?},{:?}));\n",
            p(i),
            c.x,
            c.y,
            c.z
        );
    }
    let mut face_ids = vec![];
    for (k, f) in geom::BOX_FACES.iter().enumerate() {
        let base = id + 20 + 3 * k as u32;
        s += &format!(
            "#{base}=IFCPOLYLOOP((#{},#{},#{},#{}));\n#{}=IFCFACEOUTERBOUND(#{base},.T.);\n#{}=IFCFACE((#{}));\n",
            p(f[0]), p(f[1]), p(f[2]), p(f[3]), base + 1, base + 2, base + 1
        );
        face_ids.push(format!("#{}", base + 2));
    }
    s += &format!(
        "#{}=IFCCLOSEDSHELL(({}));\n#{id}=IFCFACETEDBREP(#{});\n",
        id + 40,
        face_ids.join(","),
        id + 40
    );
    s
}

#[test]
fn a_difference_whose_subtrahend_shares_the_bottom_face_stays_closed() {
    // Box [0,2]×[0,1]×[0,1] minus a box [1.5,2.5]×[−0.5,1.5]×[0,0.5] sharing its bottom plane
    // (an ArchiCAD part): an L-section prism, area 2·1.75 + 6·1 = 9.5 m², closed.
    let m = load(&ifc(&format!(
        "#20=IFCRECTANGLEPROFILEDEF(.AREA.,$,#10,2.,1.);\n\
#11=IFCCARTESIANPOINT((1.,0.5,0.));\n\
#12=IFCAXIS2PLACEMENT3D(#11,$,$);\n\
#21=IFCEXTRUDEDAREASOLID(#20,#12,#8,1.);\n\
{}#90=IFCBOOLEANRESULT(.DIFFERENCE.,#21,#100);\n\
#91=IFCSHAPEREPRESENTATION(#3,'Body','CSG',(#90));\n\
#92=IFCPRODUCTDEFINITIONSHAPE($,$,(#91));\n\
#93=IFCBUILDINGELEMENTPROXY('5YvctVUKr0kugbFTf53O9L',$,'part',$,$,#7,#92,$,$);\n",
        brep_box(100, [1.5, -0.5, 0.0], [2.5, 1.5, 0.5])
    )));
    let e = m
        .elements
        .first()
        .unwrap_or_else(|| panic!("{:?}", m.failures));
    assert_close(e.mesh.area(), 9.5, 1e-6, "area");
    assert_bounds(e, [0.0, 0.0, 0.0], [2.0, 1.0, 1.0]);
    assert_eq!(open_edges(&e.mesh), 0, "open mesh");
}

/// Edges (vertices welded at 1 µm) used by other than exactly two triangles, counting
/// T-junctions as open: 0 for a closed, conforming mesh.
fn open_edges(m: &geom::Mesh) -> usize {
    use std::collections::HashMap;
    let key = |i: u32| {
        let p = m.positions[i as usize];
        (
            (p.x * 1e6).round() as i64,
            (p.y * 1e6).round() as i64,
            (p.z * 1e6).round() as i64,
        )
    };
    let mut edges: HashMap<_, i32> = HashMap::new();
    for t in &m.indices {
        for k in 0..3 {
            let (a, b) = (key(t[k]), key(t[(k + 1) % 3]));
            if a != b {
                *edges
                    .entry(if a < b { (a, b) } else { (b, a) })
                    .or_default() += 1;
            }
        }
    }
    edges.values().filter(|&&n| n != 2).count()
}

/// Box [0,4]×[0,1]×[0,1] minus, in a chain, [3,5]×[−1,2]×[0,0.5] (shares the bottom),
/// [2.5,3.5]×[0,1]×[0,0.5] (shares the bottom and both sides, overlaps the first) and
/// [0,0.5]×[0,1]×[0,1] (shares five planes), the shared planes of the subtrahends moved by
/// `eps`.
fn chain_of_differences(eps: f64) -> import::Model {
    load(&ifc(&format!(
        "#20=IFCRECTANGLEPROFILEDEF(.AREA.,$,#10,4.,1.);\n\
#11=IFCCARTESIANPOINT((2.,0.5,0.));\n\
#12=IFCAXIS2PLACEMENT3D(#11,$,$);\n\
#21=IFCEXTRUDEDAREASOLID(#20,#12,#8,1.);\n\
{}{}{}#90=IFCBOOLEANRESULT(.DIFFERENCE.,#21,#100);\n\
#94=IFCBOOLEANRESULT(.DIFFERENCE.,#90,#200);\n\
#95=IFCBOOLEANRESULT(.DIFFERENCE.,#94,#300);\n\
#91=IFCSHAPEREPRESENTATION(#3,'Body','CSG',(#95));\n\
#92=IFCPRODUCTDEFINITIONSHAPE($,$,(#91));\n\
#93=IFCBUILDINGELEMENTPROXY('6YvctVUKr0kugbFTf53O9L',$,'part',$,$,#7,#92,$,$);\n",
        brep_box(100, [3.0, -1.0, eps], [5.0, 2.0, 0.5]),
        brep_box(200, [2.5, eps, -eps], [3.5, 1.0 - eps, 0.5]),
        brep_box(300, [-eps, eps, eps], [0.5, 1.0 + eps, 1.0 - eps]),
    )))
}

#[test]
fn a_chain_of_differences_with_coplanar_overlapping_subtrahends_stays_closed() {
    // The result: [0.5,4]×[0,1]×[0,1] with a notch [2.5,4]×[0,1]×[0,0.5]: L-section 2.75 m²,
    // perimeter 9 m, area 2·2.75 + 9 = 14.5 m², closed. With the shared planes off by ±0.1 µm
    // (exporters round millimetres) the same solid within the model's precision.
    for (eps, tol) in [(0.0, 1e-6), (1e-7, 1e-4), (-1e-7, 1e-4)] {
        let m = chain_of_differences(eps);
        let e = m
            .elements
            .first()
            .unwrap_or_else(|| panic!("{:?}", m.failures));
        assert_close(e.mesh.area(), 14.5, tol, "area");
        assert_bounds(e, [0.5, 0.0, 0.0], [4.0, 1.0, 1.0]);
        assert_eq!(open_edges(&e.mesh), 0, "open mesh (eps {eps})");
    }
}

#[test]
fn renga_stars_for_plain_attributes_are_read() {
    // Renga writes `*` (derived) for attributes that are not derived (Name, Description …).
    let m = load(&ifc(&format!(
        "{BOX_MAP}#26=IFCSHAPEREPRESENTATION(#3,'Body','MappedRepresentation',(#25));\n\
#28=IFCPRODUCTDEFINITIONSHAPE(*,*,(#26));\n\
#29=IFCCOLUMN('7YvctVUKr0kugbFTf53O9L',*,*,*,*,#7,#28,*,*);\n"
    )));
    assert_eq!(m.elements.len(), 1, "{:?}", m.failures);
    assert!((m.elements[0].mesh.area() - 22.0).abs() < 1e-6);
}

#[test]
fn a_keyhole_face_keeps_its_hole() {
    // One IfcPolyLoop around a 2 × 2 square that runs in along a slit to a 1 × 1 hole, around
    // it and back out (IfcShellBasedSurfaceModel): area 4 − 1 = 3 m² (IfcOpenShell fills the
    // hole: 4 m²).
    let pts = [
        (0.0, 0.0),
        (2.0, 0.0),
        (2.0, 2.0),
        (0.0, 2.0),
        (0.0, 1.0), // outer, to the slit
        (0.5, 1.0),
        (0.5, 1.5),
        (1.5, 1.5),
        (1.5, 0.5),
        (0.5, 0.5),
        (0.5, 1.0), // hole, clockwise
        (0.0, 1.0), // back out
    ];
    let mut body = String::new();
    let mut refs = vec![];
    for (i, (x, y)) in pts.iter().enumerate() {
        body += &format!("#{}=IFCCARTESIANPOINT(({x:?},{y:?},0.));\n", 100 + i);
        refs.push(format!("#{}", 100 + i));
    }
    body += &format!(
        "#90=IFCPOLYLOOP(({}));\n#91=IFCFACEOUTERBOUND(#90,.T.);\n#92=IFCFACE((#91));\n\
#93=IFCOPENSHELL((#92));\n#94=IFCSHELLBASEDSURFACEMODEL((#93));\n\
#95=IFCSHAPEREPRESENTATION(#3,'Body','SurfaceModel',(#94));\n\
#96=IFCPRODUCTDEFINITIONSHAPE($,$,(#95));\n\
#97=IFCPLATE('8YvctVUKr0kugbFTf53O9L',$,'keyhole',$,$,#7,#96,$,$);\n",
        refs.join(",")
    );
    let m = load(&ifc(&body));
    let e = m
        .elements
        .first()
        .unwrap_or_else(|| panic!("{:?}", m.failures));
    // A surface model's face may be meshed one- or two-sided.
    let a = e.mesh.area();
    assert!((a - 3.0).abs() < 1e-6 || (a - 6.0).abs() < 1e-6, "area {a}");
}

/// An IfcAdvancedBrep of the faces `faces` (ids), with the records `body`, as a proxy, read
/// at a 0.2 mm chord tolerance.
fn advanced_brep(body: &str, faces: &str) -> import::Model {
    let text = ifc(&format!(
        "{body}#190=IFCCLOSEDSHELL(({faces}));\n\
#191=IFCADVANCEDBREP(#190);\n\
#192=IFCSHAPEREPRESENTATION(#3,'Body','AdvancedBrep',(#191));\n\
#193=IFCPRODUCTDEFINITIONSHAPE($,$,(#192));\n\
#194=IFCSANITARYTERMINAL('9YvctVUKr0kugbFTf53O9L',$,'basin',$,$,#7,#193,$,$,$);\n"
    ));
    let opts = import::ImportOptions {
        chord_tolerance: Some(0.0002),
        ..Default::default()
    };
    import::formats::ifc::read_bytes(text.as_bytes(), Path::new("pattern.ifc"), &opts).unwrap()
}

/// A vertex at `(x, y, z)` as `#id` (its point `#id+1`).
fn vertex(id: u32, p: [f64; 3]) -> String {
    format!(
        "#{id}=IFCVERTEXPOINT(#{});\n#{}=IFCCARTESIANPOINT(({:?},{:?},{:?}));\n",
        id + 1,
        id + 1,
        p[0],
        p[1],
        p[2]
    )
}

/// A straight edge `#id` from vertex `a` to `b` (points `pa`, `pb`) on an IfcPolyline.
fn line_edge(id: u32, a: u32, b: u32) -> String {
    format!(
        "#{}=IFCPOLYLINE((#{},#{}));\n#{id}=IFCEDGECURVE(#{a},#{b},#{},.T.);\n",
        id + 1,
        a + 1,
        b + 1,
        id + 1
    )
}

/// `IfcCartesianPoint`s `#first`, `#first+1`, … at `p`.
fn points(first: u32, p: &[[f64; 3]]) -> String {
    p.iter()
        .enumerate()
        .map(|(i, p)| {
            format!(
                "#{}=IFCCARTESIANPOINT(({:?},{:?},{:?}));\n",
                first + i as u32,
                p[0],
                p[1],
                p[2]
            )
        })
        .collect()
}

/// A face's outer bound `#125` (loop `#124`) of four straight edges between `corners`
/// (vertices `#100`…`#107`, edges `#110`…`#117`, oriented edges `#120`…`#123`).
fn straight_outer_bound(corners: [[f64; 3]; 4]) -> String {
    let mut body = String::new();
    for (i, p) in corners.iter().enumerate() {
        body += &vertex(100 + 2 * i as u32, *p);
    }
    for i in 0..4u32 {
        body += &line_edge(110 + 2 * i, 100 + 2 * i, 100 + 2 * ((i + 1) % 4));
        body += &format!("#{}=IFCORIENTEDEDGE(*,*,#{},.T.);\n", 120 + i, 110 + 2 * i);
    }
    body += "#124=IFCEDGELOOP((#120,#121,#122,#123));\n#125=IFCFACEOUTERBOUND(#124,.T.);\n";
    body
}

fn single_face(m: &import::Model) -> &geom::Element {
    m.elements
        .first()
        .unwrap_or_else(|| panic!("{:?} {:?}", m.failures, m.warnings))
}

#[test]
fn a_b_spline_face_is_trimmed_by_its_bounds() {
    // z = x − x²/2 over [0, 2]², a quadratic Bézier in u times a line in v, trimmed to the
    // part over [0.5, 1.5]² by four straight edges between points on it. Area ∫∫ √(1 + z'²)
    // = ∫ from −0.5 to 0.5 of √(1 + t²) dt = 0.5 √1.25 + asinh 0.5; z from 0.375 to 0.5. The
    // whole surface (what the kernel meshes) is 2 × 2.96 m², z from 0.
    let z = |x: f64| x - x * x / 2.0;
    let corners = [(0.5, 0.5), (1.5, 0.5), (1.5, 1.5), (0.5, 1.5)].map(|(x, y)| [x, y, z(x)]);
    let mut body = straight_outer_bound(corners);
    let cp = [
        [0.0, 0.0, 0.0],
        [0.0, 2.0, 0.0],
        [1.0, 0.0, 1.0],
        [1.0, 2.0, 1.0],
        [2.0, 0.0, 0.0],
        [2.0, 2.0, 0.0],
    ];
    body += &points(130, &cp);
    body += "#140=IFCBSPLINESURFACEWITHKNOTS(2,1,((#130,#131),(#132,#133),(#134,#135)),.UNSPECIFIED.,.F.,.F.,.F.,(3,3),(2,2),(0.,1.),(0.,1.),.UNSPECIFIED.);\n\
#141=IFCADVANCEDFACE((#125),#140,.T.);\n";
    let m = advanced_brep(&body, "#141");
    let e = single_face(&m);
    let want = 0.5 * 1.25f64.sqrt() + 0.5f64.asinh();
    assert_close(e.mesh.area(), want, 1e-3, "area");
    assert_bounds(e, [0.5, 0.5, 0.375], [1.5, 1.5, 0.5]);
    assert!(
        m.warnings.iter().any(|w| w.contains("IfcAdvancedBrep")),
        "{:?}",
        m.warnings
    );
}

#[test]
fn a_b_spline_face_keeps_its_hole() {
    // The flat bilinear patch [0, 2]² with a circular inner bound of radius 0.5: 4 − π/4.
    let corners = [(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)].map(|(x, y)| [x, y, 0.0]);
    let mut body = straight_outer_bound(corners);
    body += &vertex(150, [1.5, 1.0, 0.0]);
    body += "#152=IFCCARTESIANPOINT((1.,1.,0.));\n#153=IFCAXIS2PLACEMENT3D(#152,$,$);\n\
#154=IFCCIRCLE(#153,0.5);\n#155=IFCEDGECURVE(#150,#150,#154,.T.);\n\
#156=IFCORIENTEDEDGE(*,*,#155,.F.);\n#157=IFCEDGELOOP((#156));\n#158=IFCFACEBOUND(#157,.T.);\n";
    for (i, p) in [[0.0, 0.0], [0.0, 2.0], [2.0, 0.0], [2.0, 2.0]]
        .iter()
        .enumerate()
    {
        body += &format!(
            "#{}=IFCCARTESIANPOINT(({:?},{:?},0.));\n",
            130 + i,
            p[0],
            p[1]
        );
    }
    body += "#140=IFCBSPLINESURFACEWITHKNOTS(1,1,((#130,#131),(#132,#133)),.UNSPECIFIED.,.F.,.F.,.F.,(2,2),(2,2),(0.,1.),(0.,1.),.UNSPECIFIED.);\n\
#141=IFCADVANCEDFACE((#125,#158),#140,.T.);\n";
    let m = advanced_brep(&body, "#141");
    let e = single_face(&m);
    let want = 4.0 - std::f64::consts::PI / 4.0;
    assert_close(e.mesh.area(), want, 1e-3, "area");
    assert_bounds(e, [0.0, 0.0, 0.0], [2.0, 2.0, 0.0]);
}

/// A surface of revolution about z of the line x = 1 from z = 0 to z = 4 (a cylinder of
/// radius 1), records `#140..#146`; circles of radius 1 about z at heights 0, 2 (`#150`,
/// `#152`) and 0.5, 1.5 (`#154`, `#156`).
const CYLINDER: &str = "#140=IFCCARTESIANPOINT((1.,0.,0.));\n#141=IFCCARTESIANPOINT((1.,0.,4.));\n\
#142=IFCPOLYLINE((#140,#141));\n#143=IFCARBITRARYOPENPROFILEDEF(.CURVE.,$,#142);\n\
#144=IFCAXIS1PLACEMENT(#5,#8);\n#145=IFCSURFACEOFREVOLUTION(#143,$,#144);\n\
#150=IFCAXIS2PLACEMENT3D(#5,$,$);\n#151=IFCCIRCLE(#150,1.);\n\
#160=IFCCARTESIANPOINT((0.,0.,2.));\n#161=IFCAXIS2PLACEMENT3D(#160,$,$);\n#152=IFCCIRCLE(#161,1.);\n\
#162=IFCCARTESIANPOINT((0.,0.,0.5));\n#163=IFCAXIS2PLACEMENT3D(#162,$,$);\n#154=IFCCIRCLE(#163,1.);\n\
#164=IFCCARTESIANPOINT((0.,0.,1.5));\n#165=IFCAXIS2PLACEMENT3D(#164,$,$);\n#156=IFCCIRCLE(#165,1.);\n";

#[test]
fn a_surface_of_revolution_is_trimmed_in_angle_and_along_its_profile() {
    // Half the cylinder's lower half: θ from 0 to π, z from 0 to 2: area π R h = 2π (the
    // kernel revolves the whole profile, z to 4).
    let mut body = String::from(CYLINDER);
    for (i, p) in [
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [-1.0, 0.0, 2.0],
        [1.0, 0.0, 2.0],
    ]
    .iter()
    .enumerate()
    {
        body += &vertex(100 + 2 * i as u32, *p);
    }
    body += "#110=IFCEDGECURVE(#100,#102,#151,.T.);\n";
    body += &line_edge(112, 102, 104);
    body += "#114=IFCEDGECURVE(#106,#104,#152,.T.);\n";
    body += &line_edge(116, 106, 100);
    body += "#120=IFCORIENTEDEDGE(*,*,#110,.T.);\n#121=IFCORIENTEDEDGE(*,*,#112,.T.);\n\
#122=IFCORIENTEDEDGE(*,*,#114,.F.);\n#123=IFCORIENTEDEDGE(*,*,#116,.T.);\n\
#124=IFCEDGELOOP((#120,#121,#122,#123));\n#125=IFCFACEOUTERBOUND(#124,.T.);\n\
#126=IFCADVANCEDFACE((#125),#145,.T.);\n";
    let m = advanced_brep(&body, "#126");
    let e = single_face(&m);
    assert_close(e.mesh.area(), 2.0 * std::f64::consts::PI, 2e-3, "area");
    assert_bounds(e, [-1.0, 0.0, 0.0], [1.0, 1.0, 2.0]);
}

#[test]
fn a_revolution_between_two_full_circles_is_the_band_between_them() {
    // Bounds: whole circles at z = 0.5 and 1.5 (one edge each, start = end): the band of
    // area 2π R h = 2π, z from 0.5 to 1.5.
    let mut body = String::from(CYLINDER);
    body += &vertex(100, [1.0, 0.0, 0.5]);
    body += &vertex(102, [1.0, 0.0, 1.5]);
    body += "#110=IFCEDGECURVE(#100,#100,#154,.T.);\n#111=IFCORIENTEDEDGE(*,*,#110,.T.);\n\
#112=IFCEDGELOOP((#111));\n#113=IFCFACEOUTERBOUND(#112,.T.);\n\
#114=IFCEDGECURVE(#102,#102,#156,.T.);\n#115=IFCORIENTEDEDGE(*,*,#114,.F.);\n\
#116=IFCEDGELOOP((#115));\n#117=IFCFACEBOUND(#116,.T.);\n\
#126=IFCADVANCEDFACE((#113,#117),#145,.T.);\n";
    let m = advanced_brep(&body, "#126");
    let e = single_face(&m);
    assert_close(e.mesh.area(), 2.0 * std::f64::consts::PI, 2e-3, "area");
    assert_bounds(e, [-1.0, -1.0, 0.5], [1.0, 1.0, 1.5]);
}

#[test]
fn a_rational_b_spline_quarter_cylinder_is_trimmed_between_two_arcs() {
    // The exact quarter cylinder x² + y² = 1, x, y ≥ 0 (weights 1, √½, 1), z from 0 to 2,
    // trimmed to z in [0.5, 1.5] by two arcs and two lines: area π/2 · 1 = π/2.
    let mut body = String::new();
    let corners = [
        [1.0, 0.0, 0.5],
        [0.0, 1.0, 0.5],
        [0.0, 1.0, 1.5],
        [1.0, 0.0, 1.5],
    ];
    for (i, p) in corners.iter().enumerate() {
        body += &vertex(100 + 2 * i as u32, *p);
    }
    body += "#160=IFCCARTESIANPOINT((0.,0.,0.5));\n#161=IFCAXIS2PLACEMENT3D(#160,$,$);\n#162=IFCCIRCLE(#161,1.);\n\
#163=IFCCARTESIANPOINT((0.,0.,1.5));\n#164=IFCAXIS2PLACEMENT3D(#163,$,$);\n#165=IFCCIRCLE(#164,1.);\n\
#110=IFCEDGECURVE(#100,#102,#162,.T.);\n#114=IFCEDGECURVE(#106,#104,#165,.T.);\n";
    body += &line_edge(112, 102, 104);
    body += &line_edge(116, 106, 100);
    body += "#120=IFCORIENTEDEDGE(*,*,#110,.T.);\n#121=IFCORIENTEDEDGE(*,*,#112,.T.);\n\
#122=IFCORIENTEDEDGE(*,*,#114,.F.);\n#123=IFCORIENTEDEDGE(*,*,#116,.T.);\n\
#124=IFCEDGELOOP((#120,#121,#122,#123));\n#125=IFCFACEOUTERBOUND(#124,.T.);\n";
    let cp = [
        [1.0, 0.0, 0.0],
        [1.0, 0.0, 2.0],
        [1.0, 1.0, 0.0],
        [1.0, 1.0, 2.0],
        [0.0, 1.0, 0.0],
        [0.0, 1.0, 2.0],
    ];
    body += &points(130, &cp);
    let w = 0.5f64.sqrt();
    body += &format!(
        "#140=IFCRATIONALBSPLINESURFACEWITHKNOTS(2,1,((#130,#131),(#132,#133),(#134,#135)),.UNSPECIFIED.,.F.,.F.,.F.,(3,3),(2,2),(0.,1.),(0.,1.),.UNSPECIFIED.,((1.,1.),({w:?},{w:?}),(1.,1.)));\n\
#141=IFCADVANCEDFACE((#125),#140,.T.);\n"
    );
    let m = advanced_brep(&body, "#141");
    let e = single_face(&m);
    // Every vertex on the cylinder.
    for p in &e.mesh.positions {
        let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
        assert!((r - 1.0).abs() < 1e-4, "{p:?}");
    }
    assert_close(e.mesh.area(), std::f64::consts::FRAC_PI_2, 1e-3, "area");
    assert_bounds(e, [0.0, 0.0, 0.5], [1.0, 1.0, 1.5]);
}

#[test]
fn a_heavily_voided_beam_has_every_opening_cut() {
    // A 4 × 0.2 × 0.4 m beam with eight 0.2 × 0.1 m holes through its web (IfcOpeningElement,
    // IfcRelVoidsElement): each removes 2 × 0.02 m² of the sides and adds 0.6 × 0.2 m² of
    // walls, so the area is 4.96 + 8 × 0.08 = 5.6 m² (IfcOpenShell left such openings uncut).
    let mut body = String::from(
        "#20=IFCRECTANGLEPROFILEDEF(.AREA.,$,#10,4.,0.2);\n\
#11=IFCCARTESIANPOINT((2.,0.1,0.));\n#12=IFCAXIS2PLACEMENT3D(#11,$,$);\n\
#21=IFCEXTRUDEDAREASOLID(#20,#12,#8,0.4);\n\
#22=IFCSHAPEREPRESENTATION(#3,'Body','SweptSolid',(#21));\n\
#23=IFCPRODUCTDEFINITIONSHAPE($,$,(#22));\n\
#24=IFCBEAM('3ZvctVUKr0kugbFTf53O9L',$,'beam',$,$,#7,#23,$,$);\n\
#30=IFCRECTANGLEPROFILEDEF(.AREA.,$,#10,0.2,0.1);\n\
#31=IFCDIRECTION((0.,1.,0.));\n#32=IFCDIRECTION((1.,0.,0.));\n",
    );
    for k in 0..8u32 {
        let x = 0.25 + 0.5 * k as f64;
        let id = 100 + 10 * k;
        let (opening, rel) = (
            format!("{k}ZvctVUKr0kugbFTf53O9M"),
            format!("{k}ZvctVUKr0kugbFTf53O9N"),
        );
        body += &format!(
            "#{id}=IFCCARTESIANPOINT(({x:?},-0.05,0.2));\n\
#{}=IFCAXIS2PLACEMENT3D(#{id},#31,#32);\n\
#{}=IFCEXTRUDEDAREASOLID(#30,#{},#8,0.3);\n\
#{}=IFCSHAPEREPRESENTATION(#3,'Body','SweptSolid',(#{}));\n\
#{}=IFCPRODUCTDEFINITIONSHAPE($,$,(#{}));\n\
#{}=IFCOPENINGELEMENT('{}',$,'hole',$,$,#7,#{},$,$);\n\
#{}=IFCRELVOIDSELEMENT('{}',$,$,$,#24,#{});\n",
            id + 1,
            id + 2,
            id + 1,
            id + 3,
            id + 2,
            id + 4,
            id + 3,
            id + 5,
            opening,
            id + 4,
            id + 6,
            rel,
            id + 5
        );
    }
    let m = load(&ifc(&body));
    let e = single_face(&m);
    // The kernel works in f32.
    assert_close(e.mesh.area(), 5.6, 1e-4, "area");
    assert_bounds(e, [0.0, 0.0, 0.0], [4.0, 0.2, 0.4]);
    assert_eq!(open_edges(&e.mesh), 0, "open mesh");
}

#[test]
fn a_twisted_b_spline_patch_is_meshed_within_the_chord_tolerance() {
    // z = x y over [0, 1]², the bilinear patch of (0,0,0), (0,1,0), (1,0,0), (1,1,1): straight
    // iso-lines, curved across. Its area ∫∫ √(1 + x² + y²) by a fine midpoint rule; every
    // triangle's centroid within the 0.2 mm tolerance (and the rounding of a chord) of it.
    let mut body = straight_outer_bound([
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 1.0],
        [0.0, 1.0, 0.0],
    ]);
    body += &points(
        130,
        &[
            [0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 1.0],
        ],
    );
    body += "#140=IFCBSPLINESURFACEWITHKNOTS(1,1,((#130,#131),(#132,#133)),.UNSPECIFIED.,.F.,.F.,.F.,(2,2),(2,2),(0.,1.),(0.,1.),.UNSPECIFIED.);\n\
#141=IFCADVANCEDFACE((#125),#140,.T.);\n";
    let m = advanced_brep(&body, "#141");
    let e = single_face(&m);
    let n = 2000;
    let want: f64 = (0..n)
        .flat_map(|i| {
            (0..n).map(move |j| ((i as f64 + 0.5) / n as f64, (j as f64 + 0.5) / n as f64))
        })
        .map(|(x, y)| (1.0 + x * x + y * y).sqrt())
        .sum::<f64>()
        / (n * n) as f64;
    assert_close(e.mesh.area(), want, 1e-3, "area");
    for t in &e.mesh.indices {
        let c = t
            .iter()
            .fold(geom::DVec3::ZERO, |s, &i| s + e.mesh.positions[i as usize])
            / 3.0;
        assert!((c.z - c.x * c.y).abs() < 5e-4, "centroid {c:?} off z = xy");
    }
}
