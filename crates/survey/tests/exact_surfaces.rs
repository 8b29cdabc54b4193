//! Curved IFC surfaces are scanned exactly: in ideal mode every point of a pipe, an elbow, a
//! vessel with a spherical head and a swept disk lies on the closed-form surface the file
//! defines (within 0.05 mm), none on a facet.
//!
//! The fixture is written here (millimetre units, rotated nested placements, a mapped item
//! with a transformation operator), and the expected surfaces are computed here from the
//! same numbers with plain matrix algebra, independently of the importer.

use geom::{DMat4, DVec3};
use std::f64::consts::{FRAC_PI_2, PI};
use std::sync::atomic::AtomicBool;

/// A right-handed placement matrix from location, z and x (IfcAxis2Placement3D).
fn a2p(o: DVec3, z: DVec3, x: DVec3) -> DMat4 {
    let z = z.normalize();
    let x = (x - z * x.dot(z)).normalize();
    let y = z.cross(x);
    DMat4::from_cols(x.extend(0.0), y.extend(0.0), z.extend(0.0), o.extend(1.0))
}

fn fmt(v: DVec3) -> String {
    format!("({:.6},{:.6},{:.6})", v.x, v.y, v.z)
}

struct Fixture {
    ifc: String,
    /// World transforms (metres) of each product's item frame, in product order.
    frames: Vec<DMat4>,
}

/// Site placement: rotated 30° about z, moved; the pipe's placement is nested under it.
const SITE_O: DVec3 = DVec3::new(1000.0, 2000.0, 500.0);
fn site_x() -> DVec3 {
    DVec3::new((PI / 6.0).cos(), (PI / 6.0).sin(), 0.0)
}

fn fixture() -> Fixture {
    let mm = 1e-3;
    let site = a2p(SITE_O, DVec3::Z, site_x());
    // Pipe placement relative to the site: z turned to the site's y.
    let pipe_rel = a2p(DVec3::new(-3000.0, 4000.0, 1000.0), DVec3::Y, DVec3::X);
    // The mapped pipe's target operator: rotation about z by 90°, moved.
    let target = a2p(DVec3::new(500.0, 0.0, 200.0), DVec3::Z, DVec3::Y);
    let vessel_pos = a2p(DVec3::new(4000.0, 0.0, 0.0), DVec3::NEG_Y, DVec3::X);
    let elbow_pos = a2p(DVec3::new(-2000.0, -3000.0, 1500.0), DVec3::Z, DVec3::X);
    let s = DMat4::from_scale(DVec3::splat(mm));
    let frames = vec![
        s * site * pipe_rel * target,
        s * site * elbow_pos,
        s * site * vessel_pos,
        s * site,
    ];
    let (sx, so) = (site_x(), SITE_O);
    let ifc = format!(
        "ISO-10303-21;
HEADER;FILE_DESCRIPTION((''),'2;1');FILE_NAME('exact.ifc','',(''),(''),'','','');FILE_SCHEMA(('IFC4'));ENDSEC;
DATA;
#1=IFCPROJECT('0YvctVUKr0kugbFTf53O9L',$,'P',$,$,$,$,(#5),#4);
#2=IFCSIUNIT(*,.LENGTHUNIT.,.MILLI.,.METRE.);
#3=IFCSIUNIT(*,.PLANEANGLEUNIT.,$,.RADIAN.);
#4=IFCUNITASSIGNMENT((#2,#3));
#5=IFCGEOMETRICREPRESENTATIONCONTEXT($,'Model',3,1.E-05,#7,$);
#6=IFCCARTESIANPOINT((0.,0.,0.));
#7=IFCAXIS2PLACEMENT3D(#6,$,$);
#10=IFCLOCALPLACEMENT($,#11);
#11=IFCAXIS2PLACEMENT3D(#12,#13,#14);
#12=IFCCARTESIANPOINT({});
#13=IFCDIRECTION((0.,0.,1.));
#14=IFCDIRECTION({});
#20=IFCLOCALPLACEMENT(#10,#21);
#21=IFCAXIS2PLACEMENT3D(#22,#23,#24);
#22=IFCCARTESIANPOINT((-3000.,4000.,1000.));
#23=IFCDIRECTION((0.,1.,0.));
#24=IFCDIRECTION((1.,0.,0.));
#30=IFCCIRCLEHOLLOWPROFILEDEF(.AREA.,'DN600',$,300.,20.);
#31=IFCEXTRUDEDAREASOLID(#30,#7,#13,3000.);
#32=IFCSHAPEREPRESENTATION(#5,'Body','SweptSolid',(#31));
#33=IFCREPRESENTATIONMAP(#7,#32);
#34=IFCCARTESIANPOINT((500.,0.,200.));
#35=IFCDIRECTION((0.,1.,0.));
#36=IFCDIRECTION((-1.,0.,0.));
#37=IFCCARTESIANTRANSFORMATIONOPERATOR3D(#35,#36,#34,$,#13);
#38=IFCMAPPEDITEM(#33,#37);
#39=IFCSHAPEREPRESENTATION(#5,'Body','MappedRepresentation',(#38));
#40=IFCPRODUCTDEFINITIONSHAPE($,$,(#39));
#41=IFCPIPESEGMENT('1YvctVUKr0kugbFTf53O9L',$,'Pipe',$,$,#20,#40,$,.RIGIDSEGMENT.);
#50=IFCCARTESIANPOINT((900.,0.));
#51=IFCAXIS2PLACEMENT2D(#50,$);
#52=IFCCIRCLEHOLLOWPROFILEDEF(.AREA.,'DN600',#51,300.,20.);
#53=IFCCARTESIANPOINT((-2000.,-3000.,1500.));
#54=IFCAXIS2PLACEMENT3D(#53,#13,#55);
#55=IFCDIRECTION((1.,0.,0.));
#56=IFCDIRECTION((0.,1.,0.));
#57=IFCAXIS1PLACEMENT(#6,#56);
#58=IFCREVOLVEDAREASOLID(#52,#54,#57,{});
#59=IFCSHAPEREPRESENTATION(#5,'Body','SweptSolid',(#58));
#60=IFCPRODUCTDEFINITIONSHAPE($,$,(#59));
#61=IFCPIPEFITTING('2YvctVUKr0kugbFTf53O9L',$,'Elbow',$,$,#10,#60,$,.BEND.);
#70=IFCCARTESIANPOINTLIST2D(((0.,0.),(1500.,0.),(1500.,4000.),(1060.660172,5060.660172),(0.,5500.)));
#71=IFCINDEXEDPOLYCURVE(#70,(IFCLINEINDEX((1,2,3)),IFCARCINDEX((3,4,5)),IFCLINEINDEX((5,1))),.F.);
#72=IFCARBITRARYCLOSEDPROFILEDEF(.AREA.,'vessel outline',#71);
#73=IFCCARTESIANPOINT((4000.,0.,0.));
#74=IFCDIRECTION((0.,-1.,0.));
#75=IFCAXIS2PLACEMENT3D(#73,#74,#55);
#76=IFCREVOLVEDAREASOLID(#72,#75,#57,{});
#77=IFCSHAPEREPRESENTATION(#5,'Body','SweptSolid',(#76));
#78=IFCPRODUCTDEFINITIONSHAPE($,$,(#77));
#79=IFCTANK('3YvctVUKr0kugbFTf53O9L',$,'Vessel',$,$,#10,#78,$,.PRESSUREVESSEL.);
#80=IFCCARTESIANPOINT((-1000.,3000.,200.));
#81=IFCCARTESIANPOINT((1000.,3000.,200.));
#82=IFCPOLYLINE((#80,#81));
#83=IFCSWEPTDISKSOLID(#82,100.,$,$,$);
#84=IFCSHAPEREPRESENTATION(#5,'Body','AdvancedSweptSolid',(#83));
#85=IFCPRODUCTDEFINITIONSHAPE($,$,(#84));
#86=IFCPIPESEGMENT('4YvctVUKr0kugbFTf53O9L',$,'Rod',$,$,#10,#85,$,.RIGIDSEGMENT.);
ENDSEC;
END-ISO-10303-21;
",
        fmt(so),
        fmt(sx),
        FRAC_PI_2,
        2.0 * PI,
    );
    let _ = target;
    Fixture { ifc, frames }
}

/// Distance in a meridian plane from `(rho, h)` to the segment `a`–`b`.
fn to_segment(q: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let t = (((q[0] - a[0]) * dx + (q[1] - a[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
    ((q[0] - a[0] - t * dx).powi(2) + (q[1] - a[1] - t * dy).powi(2)).sqrt()
}

/// Distance from `p` (world) to the closed-form boundary of product `k`, in its item frame.
fn closed_form_distance(k: usize, frame: &DMat4, p: DVec3) -> f64 {
    let l = frame.inverse().transform_point3(p); // item frame, millimetres
    let d_mm = match k {
        0 => {
            // Hollow cylinder about z, R 300 / 280, z in [0, 3000]: the boundary of the
            // rectangle [280, 300] × [0, 3000] in the meridian plane.
            let q = [l.truncate().length(), l.z];
            [
                ([280.0, 0.0], [300.0, 0.0]),
                ([300.0, 0.0], [300.0, 3000.0]),
                ([300.0, 3000.0], [280.0, 3000.0]),
                ([280.0, 3000.0], [280.0, 0.0]),
            ]
            .iter()
            .map(|(a, b)| to_segment(q, *a, *b))
            .fold(f64::INFINITY, f64::min)
        }
        1 => {
            // Elbow: the hollow circle at x = 900 of the xy plane revolved about the y axis
            // by 90°: tube walls of radius 300 / 280 about the circle of radius 900.
            let rho = (l.x * l.x + l.z * l.z).sqrt();
            let tube = ((rho - 900.0).powi(2) + l.y * l.y).sqrt();
            let walls = (tube - 300.0).abs().min((tube - 280.0).abs());
            // End faces: the profile plane z = 0 and the plane x = 0 after 90°.
            let ends = if (279.99..=300.01).contains(&tube) {
                l.z.abs().min(l.x.abs())
            } else {
                f64::INFINITY
            };
            walls.min(ends)
        }
        2 => {
            // Vessel about the frame's y axis: the cylinder R 1500 for h in [0, 4000], a
            // hemisphere centred at h = 4000 above, the bottom disk at h = 0.
            let (rho, h) = ((l.x * l.x + l.z * l.z).sqrt(), l.y);
            let shell = to_segment([rho, h], [1500.0, 0.0], [1500.0, 4000.0]);
            let bottom = to_segment([rho, h], [0.0, 0.0], [1500.0, 0.0]);
            let head = if h >= 4000.0 {
                ((rho * rho + (h - 4000.0).powi(2)).sqrt() - 1500.0).abs()
            } else {
                f64::INFINITY
            };
            shell.min(head).min(bottom)
        }
        _ => {
            // Rod: radius 100 about the line y = 3000, z = 200, x in [-1000, 1000].
            let q = l - DVec3::new(0.0, 3000.0, 200.0);
            let m = [(q.y * q.y + q.z * q.z).sqrt(), q.x];
            [
                ([0.0, -1000.0], [100.0, -1000.0]),
                ([100.0, -1000.0], [100.0, 1000.0]),
                ([100.0, 1000.0], [0.0, 1000.0]),
            ]
            .iter()
            .map(|(a, b)| to_segment(m, *a, *b))
            .fold(f64::INFINITY, f64::min)
        }
    };
    d_mm * 1e-3
}

#[test]
fn ideal_points_lie_on_the_closed_form_surfaces() {
    let fx = fixture();
    let dir = std::env::temp_dir().join(format!("bim2scan-exact-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("exact.ifc");
    std::fs::write(&path, &fx.ifc).unwrap();
    let model = import::load(&path, &import::ImportOptions::default()).unwrap();
    let names: Vec<&str> = model.elements.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(names, ["Pipe", "Elbow", "Vessel", "Rod"]);
    for e in &model.elements {
        assert!(!e.surfaces.is_empty(), "{} has no exact surfaces", e.name);
    }
    let n = model.elements.len();
    let b = model.bounds();
    let c = b.center();
    let positions = [DVec3::new(-9.0, -7.0, 0.0), DVec3::new(8.0, 6.0, 3.0)]
        .map(|off| DVec3::new(c.x, c.y, b.min.z + 1.5) + off);
    let (pts, hits) = ideal_scan(&model, &positions, "1/20");
    let mut worst = vec![0.0f64; n];
    let mut counts = vec![0usize; n];
    for &(k, p) in &pts {
        let d = closed_form_distance(k, &fx.frames[k], p);
        worst[k] = worst[k].max(d);
        counts[k] += 1;
    }
    for k in 0..n {
        assert!(counts[k] > 200, "{}: only {} points", names[k], counts[k]);
        assert!(
            worst[k] < 5e-5,
            "{}: a point lies {:.3} mm off the closed-form surface",
            names[k],
            worst[k] * 1e3
        );
    }
    assert_eq!(hits.smooth, 0, "{hits:?}");
    assert_eq!(hits.facet, 0, "{hits:?}");
    std::fs::remove_dir_all(&dir).ok();
}

/// A generated plant scanned in ideal mode: every hit on a curved element is on its exact
/// surface, and the vessels' points lie on the torispherical outline plantgen draws (axis,
/// radius and height taken from the tessellation's vertices, which lie on the surface).
#[test]
fn generated_plant_vessels_are_exact() {
    let plant = plantgen::generate(&plantgen::PlantParams::for_size(plantgen::Size::Small, 11));
    let dir = std::env::temp_dir().join(format!("bim2scan-exact-plant-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("plant.ifc");
    std::fs::write(&path, &plant.ifc).unwrap();
    let model = import::load(&path, &import::ImportOptions::default()).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    for e in &model.elements {
        assert!(
            !e.curved || !e.surfaces.is_empty(),
            "{}: no exact surfaces",
            e.name
        );
    }
    // Vessel parameters from the tessellation.
    let vessels: Vec<Option<(DVec3, f64, f64)>> = model
        .elements
        .iter()
        .map(|e| {
            (e.attributes.get("ifc_class").map(String::as_str) == Some("IfcTank")).then(|| {
                let b = e.mesh.bounds();
                let axis = DVec3::new(b.center().x, b.center().y, b.min.z);
                let rad = e
                    .mesh
                    .positions
                    .iter()
                    .map(|p| (p.truncate() - axis.truncate()).length())
                    .fold(0.0, f64::max);
                (axis, rad, b.max.z - b.min.z)
            })
        })
        .collect();
    assert!(vessels.iter().any(Option::is_some), "the plant has vessels");
    let positions: Vec<DVec3> = plant.positions.iter().take(2).map(|p| p.xyz).collect();
    let (pts, hits) = ideal_scan(&model, &positions, "1/32");
    let mut vessel_points = 0;
    for &(k, p) in &pts {
        let Some((axis, rad, h)) = vessels[k] else {
            continue;
        };
        let (outline, arcs) = plantgen::torispherical_outline(rad, h);
        let l = p - axis;
        let q = [l.truncate().length(), l.z];
        let d = outline_distance(q, &outline, &arcs);
        assert!(
            d < 5e-5,
            "a vessel point lies {:.3} mm off its outline",
            d * 1e3
        );
        vessel_points += 1;
    }
    assert!(vessel_points > 1000, "{vessel_points} vessel points");
    assert!(hits.exact > 10_000, "{hits:?}");
    assert_eq!((hits.smooth, hits.facet), (0, 0), "{hits:?}");
}

/// Distance in the meridian plane from `q` to a closed outline of segments and three-point
/// arcs (the layout of [`plantgen::torispherical_outline`]).
fn outline_distance(q: [f64; 2], pts: &[(f64, f64)], arcs: &[usize]) -> f64 {
    let p = |i: usize| [pts[i % pts.len()].0, pts[i % pts.len()].1];
    let mut best = f64::INFINITY;
    let mut k = 0;
    while k < pts.len() {
        if arcs.contains(&k) {
            let (a, m, b) = (p(k), p(k + 1), p(k + 2));
            let (c, r) = circle_through(a, m, b);
            // The arc's angular range from a to b through m.
            let ang = |v: [f64; 2]| (v[1] - c[1]).atan2(v[0] - c[0]);
            let (aa, am, ab) = (ang(a), ang(m), ang(b));
            let within = |x: f64| {
                let t = |y: f64| (y - aa).rem_euclid(std::f64::consts::TAU);
                let ccw = t(am) < t(ab);
                if ccw {
                    t(x) <= t(ab)
                } else {
                    t(x) >= t(ab) || t(x) == 0.0
                }
            };
            let d = if within(ang(q)) {
                (((q[0] - c[0]).powi(2) + (q[1] - c[1]).powi(2)).sqrt() - r).abs()
            } else {
                f64::INFINITY
            };
            best = best.min(d);
            k += 2;
        } else {
            best = best.min(to_segment(q, p(k), p(k + 1)));
            k += 1;
        }
    }
    best
}

fn circle_through(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> ([f64; 2], f64) {
    let d = 2.0 * (a[0] * (b[1] - c[1]) + b[0] * (c[1] - a[1]) + c[0] * (a[1] - b[1]));
    let sq = |p: [f64; 2]| p[0] * p[0] + p[1] * p[1];
    let ux = (sq(a) * (b[1] - c[1]) + sq(b) * (c[1] - a[1]) + sq(c) * (a[1] - b[1])) / d;
    let uy = (sq(a) * (c[0] - b[0]) + sq(b) * (a[0] - c[0]) + sq(c) * (b[0] - a[0])) / d;
    let r = ((a[0] - ux).powi(2) + (a[1] - uy).powi(2)).sqrt();
    ([ux, uy], r)
}

/// Scans `model` in ideal mode from `positions` and returns (instance, world point) pairs and
/// the hit tally.
fn ideal_scan(
    model: &geom::Model,
    positions: &[DVec3],
    resolution: &str,
) -> (Vec<(usize, DVec3)>, sim::SurfaceHits) {
    let scene = scene::Scene::build(model);
    let spec = scanner::preset("faro-focus-s150").unwrap();
    let grid =
        scanner::ScanGrid::resolve(&spec, &scanner::Timing::Resolution(resolution.into()), None)
            .unwrap();
    let mut cfg = sim::ScanConfig::new(spec, grid, 5);
    cfg.ideal = true;
    let n = model.elements.len();
    let labels = sim::ElementLabels {
        label: vec![1; n],
        instance: (0..n as u32).collect(),
        classes: vec![[1, 1, 1]; n],
    };
    let mut out = vec![];
    let mut hits = sim::SurfaceHits::default();
    for (i, &position) in positions.iter().enumerate() {
        let st = sim::Station {
            index: i as u32,
            name: format!("s{i}"),
            position,
            heading_deg: 0.0,
        };
        let cancel = AtomicBool::new(false);
        let stats = sim::scan_station(
            &scene,
            &labels,
            &cfg,
            &st,
            0.0,
            &mut io::filters::FnSink(|p: &[io::ScanPoint]| {
                out.extend(p.iter().map(|p| (p.instance as usize, p.position)));
                Ok(())
            }),
            &|_| {},
            &cancel,
        )
        .unwrap();
        hits += stats.surface_hits;
    }
    (out, hits)
}

/// Distance from `(x, y)` to the outline of an I-shape profile centred at the origin (half
/// width `b`, half depth `d`, web thickness `tw`, flange thickness `tf`, fillet radius `r`).
fn i_shape_distance(x: f64, y: f64, b: f64, d: f64, tw: f64, tf: f64, r: f64) -> f64 {
    // By symmetry, the first quadrant.
    let (x, y) = (x.abs(), y.abs());
    let w = tw / 2.0;
    let inner = d - tf;
    let segments = [
        ([0.0, d], [b, d]),
        ([b, d], [b, inner]),
        ([b, inner], [w + r, inner]),
        ([w, inner - r], [w, 0.0]),
    ];
    let mut best = segments
        .iter()
        .map(|(a, e)| to_segment([x, y], *a, *e))
        .fold(f64::INFINITY, f64::min);
    let c = [w + r, inner - r];
    if x <= c[0] && y >= c[1] {
        best = best.min((((x - c[0]).powi(2) + (y - c[1]).powi(2)).sqrt() - r).abs());
    }
    best
}

/// The buildingSMART sample of a revolved IPE600 (IfcRevolvedAreaSolid of an
/// IfcIShapeProfileDef about an axis 7.25 m away, 1.522 rad): every ideal point lies on the
/// revolved I outline (fillets included) or on its two end faces.
#[test]
#[ignore = "needs ../shared/data (buildingSMART IFC4.3 sample models)"]
fn revolved_ipe600_from_the_shared_samples_is_exact() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/buildingsmart-ifc4.3.x-sample-models/beam-revolved-solid.ifc");
    let model = import::load(&path, &import::ImportOptions::default()).unwrap();
    assert_eq!(model.elements.len(), 1);
    assert!(
        !model.elements[0].surfaces.is_empty(),
        "the beam has exact surfaces"
    );
    // The beam's placement: z along (0.69, 0.72, 0), x along (-0.72, 0.69, 0).
    let z = DVec3::new(0.68965517, 0.72413793, 0.0).normalize();
    let x = DVec3::new(-0.72413793, 0.68965517, 0.0).normalize();
    let frame = a2p(DVec3::ZERO, z, x).inverse();
    let b = model.bounds();
    let c = b.center();
    let positions = [
        c + DVec3::new(6.0, -5.0, 1.0),
        c + DVec3::new(-5.0, 6.0, -2.0),
        c + DVec3::new(0.5, 0.5, 0.3),
    ];
    let (pts, hits) = ideal_scan(&model, &positions, "1/10");
    assert!(pts.len() > 5000, "{} points", pts.len());
    let angle = 1.52202550844946f64;
    for (_, p) in &pts {
        let l = frame.transform_point3(*p);
        // Revolution about the line x = 7.25, z = 0 along y.
        let (u, v) = (l.x - 7.25, l.z);
        let rho = (u * u + v * v).sqrt();
        let (px, py) = (7.25 - rho, l.y);
        let outline = i_shape_distance(px, py, 0.11, 0.3, 0.012, 0.019, 0.024);
        // End faces: the profile plane (v = 0) and the plane at the end angle.
        let n_end = DVec3::new(-angle.sin(), 0.0, -angle.cos());
        let ends = v.abs().min(DVec3::new(u, 0.0, v).dot(n_end).abs());
        let d = outline.min(ends);
        assert!(
            d < 5e-5,
            "a point lies {:.3} mm off the revolved IPE600",
            d * 1e3
        );
    }
    assert_eq!((hits.smooth, hits.facet), (0, 0), "{hits:?}");
}
