//! A small IFC4 STEP writer: entity lines with ids, and geometry helpers.

use geom::{DVec3, Rng};
use std::fmt::Write as _;

/// Accumulates entity lines.
pub struct Writer {
    lines: Vec<String>,
    rng: Rng,
    /// Geometric representation context.
    pub ctx: u32,
    /// Shared (0,0,0).
    pub origin: u32,
    /// Shared +Z direction.
    pub z_dir: u32,
}

/// A real in STEP syntax.
pub fn r(v: f64) -> String {
    let v = if v.abs() < 1e-12 { 0.0 } else { v };
    // Fixed six decimals, trailing zeros dropped; a bare "1." stays a valid STEP real.
    format!("{v:.6}").trim_end_matches('0').to_string()
}

/// A STEP string.
pub fn s(v: &str) -> String {
    let mut o = String::from("'");
    for c in v.chars() {
        match c {
            '\'' => o.push_str("''"),
            '\\' => o.push_str("\\\\"),
            c if c.is_ascii() => o.push(c),
            c => {
                let _ = write!(o, "\\X2\\{:04X}\\X0\\", c as u32);
            }
        }
    }
    o.push('\'');
    o
}

/// A list of refs.
pub fn refs(v: &[u32]) -> String {
    format!(
        "({})",
        v.iter()
            .map(|i| format!("#{i}"))
            .collect::<Vec<_>>()
            .join(",")
    )
}

const B64: &[u8] = b"0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz_$";

impl Writer {
    /// A writer with the geometric context set up.
    pub fn new(seed: u64) -> Writer {
        let mut w = Writer {
            lines: vec![],
            rng: Rng::new(seed ^ 0x1FC),
            ctx: 0,
            origin: 0,
            z_dir: 0,
        };
        w.origin = w.add("IFCCARTESIANPOINT((0.,0.,0.))".into());
        w.z_dir = w.add("IFCDIRECTION((0.,0.,1.))".into());
        let x = w.add("IFCDIRECTION((1.,0.,0.))".into());
        let wcs = w.add(format!(
            "IFCAXIS2PLACEMENT3D(#{},#{},#{})",
            w.origin, w.z_dir, x
        ));
        w.ctx = w.add(format!(
            "IFCGEOMETRICREPRESENTATIONCONTEXT($,'Model',3,1.E-05,#{wcs},$)"
        ));
        w
    }
    /// Adds an entity; returns its id.
    pub fn add(&mut self, body: String) -> u32 {
        self.lines.push(body);
        self.lines.len() as u32
    }
    /// A new GlobalId.
    pub fn guid(&mut self) -> String {
        let mut g = String::with_capacity(24);
        g.push('\'');
        g.push(B64[(self.rng.next_u64() % 4) as usize] as char);
        for _ in 0..21 {
            g.push(B64[(self.rng.next_u64() % 64) as usize] as char);
        }
        g.push('\'');
        g
    }
    /// Point.
    pub fn pt(&mut self, p: DVec3) -> u32 {
        self.add(format!(
            "IFCCARTESIANPOINT(({},{},{}))",
            r(p.x),
            r(p.y),
            r(p.z)
        ))
    }
    /// 2D point.
    pub fn pt2(&mut self, x: f64, y: f64) -> u32 {
        self.add(format!("IFCCARTESIANPOINT(({},{}))", r(x), r(y)))
    }
    /// Direction.
    pub fn dir(&mut self, d: DVec3) -> u32 {
        self.add(format!("IFCDIRECTION(({},{},{}))", r(d.x), r(d.y), r(d.z)))
    }
    /// Axis2Placement3D with origin, Z axis and X axis (made orthogonal).
    pub fn a2p(&mut self, o: DVec3, z: DVec3, x: DVec3) -> u32 {
        let z = z.normalize();
        let x = (x - z * x.dot(z)).normalize();
        let p = self.pt(o);
        let zd = self.dir(z);
        let xd = self.dir(x);
        self.add(format!("IFCAXIS2PLACEMENT3D(#{p},#{zd},#{xd})"))
    }
    /// Local placement relative to `rel` (0 = absolute).
    pub fn placement(&mut self, rel: u32, a2p: u32) -> u32 {
        let rel = if rel == 0 {
            "$".to_string()
        } else {
            format!("#{rel}")
        };
        self.add(format!("IFCLOCALPLACEMENT({rel},#{a2p})"))
    }
    /// The world placement of an element: identity.
    pub fn world_placement(&mut self, site: u32) -> u32 {
        let a = self.add(format!("IFCAXIS2PLACEMENT3D(#{},$,$)", self.origin));
        self.placement(site, a)
    }
    /// A body shape from solid items.
    pub fn body(&mut self, items: &[u32], kind: &str) -> u32 {
        let rep = self.add(format!(
            "IFCSHAPEREPRESENTATION(#{},'Body','{}',{})",
            self.ctx,
            kind,
            refs(items)
        ));
        self.add(format!("IFCPRODUCTDEFINITIONSHAPE($,$,(#{rep}))"))
    }
    /// Profile placement at (x, y).
    pub fn a2p2(&mut self, x: f64, y: f64) -> u32 {
        let p = self.pt2(x, y);
        self.add(format!("IFCAXIS2PLACEMENT2D(#{p},$)"))
    }
    /// Extrusion of `profile` from `a` to `b` (world), the profile's X axis along `xaxis`.
    pub fn extrude(&mut self, profile: u32, a: DVec3, b: DVec3, xaxis: DVec3) -> u32 {
        let d = b - a;
        let len = d.length();
        let x = if (xaxis - d.normalize() * xaxis.dot(d.normalize())).length() < 1e-6 {
            any_perp(d)
        } else {
            xaxis
        };
        let pos = self.a2p(a, d, x);
        self.add(format!(
            "IFCEXTRUDEDAREASOLID(#{profile},#{pos},#{},{})",
            self.z_dir,
            r(len)
        ))
    }
    /// Circle profile.
    pub fn circle(&mut self, radius: f64) -> u32 {
        let p = self.a2p2(0.0, 0.0);
        self.add(format!("IFCCIRCLEPROFILEDEF(.AREA.,$,#{p},{})", r(radius)))
    }
    /// Hollow circle profile (pipe section), optionally off-centre at (x, 0).
    pub fn circle_hollow(&mut self, radius: f64, wall: f64, x: f64, name: &str) -> u32 {
        let p = self.a2p2(x, 0.0);
        self.add(format!(
            "IFCCIRCLEHOLLOWPROFILEDEF(.AREA.,{},#{p},{},{})",
            s(name),
            r(radius),
            r(wall.min(radius * 0.5))
        ))
    }
    /// Rectangle profile.
    pub fn rect(&mut self, xd: f64, yd: f64) -> u32 {
        let p = self.a2p2(0.0, 0.0);
        self.add(format!(
            "IFCRECTANGLEPROFILEDEF(.AREA.,$,#{p},{},{})",
            r(xd),
            r(yd)
        ))
    }
    /// Rectangular hollow profile, optionally off-centre at (x, 0).
    pub fn rect_hollow(&mut self, xd: f64, yd: f64, wall: f64, x: f64, name: &str) -> u32 {
        let p = self.a2p2(x, 0.0);
        self.add(format!(
            "IFCRECTANGLEHOLLOWPROFILEDEF(.AREA.,{},#{p},{},{},{},$,$)",
            s(name),
            r(xd),
            r(yd),
            r(wall)
        ))
    }
    /// I-shape profile.
    pub fn i_shape(&mut self, name: &str, h: f64, b: f64, tw: f64, tf: f64) -> u32 {
        let p = self.a2p2(0.0, 0.0);
        self.add(format!(
            "IFCISHAPEPROFILEDEF(.AREA.,{},#{p},{},{},{},{},$,$,$)",
            s(name),
            r(b),
            r(h),
            r(tw),
            r(tf)
        ))
    }
    /// Closed polyline profile (2D points).
    pub fn poly_profile(&mut self, pts: &[(f64, f64)], name: &str) -> u32 {
        let mut ids: Vec<u32> = pts.iter().map(|&(x, y)| self.pt2(x, y)).collect();
        ids.push(ids[0]);
        let pl = self.add(format!("IFCPOLYLINE({})", refs(&ids)));
        self.add(format!(
            "IFCARBITRARYCLOSEDPROFILEDEF(.AREA.,{},#{pl})",
            s(name)
        ))
    }
    /// Closed profile of lines and three-point arcs (an `IfcIndexedPolyCurve`): `pts` in
    /// order, `arcs[k]` true when points k, k+1, k+2 form an arc (then k+1 is its middle point
    /// and the next segment starts at k+2); the curve closes back to the first point.
    pub fn poly_curve_profile(&mut self, pts: &[(f64, f64)], arcs: &[usize], name: &str) -> u32 {
        let coords: Vec<String> = pts
            .iter()
            .map(|&(x, y)| format!("({},{})", r(x), r(y)))
            .collect();
        let list = self.add(format!("IFCCARTESIANPOINTLIST2D(({}))", coords.join(",")));
        let mut segs = vec![];
        let mut k = 0;
        let n = pts.len();
        while k < n {
            let next = |i: usize| if i >= n { 1 } else { i + 1 };
            if arcs.contains(&k) {
                segs.push(format!(
                    "IFCARCINDEX(({},{},{}))",
                    k + 1,
                    next(k + 1),
                    next(k + 2)
                ));
                k += 2;
            } else {
                segs.push(format!("IFCLINEINDEX(({},{}))", k + 1, next(k + 1)));
                k += 1;
            }
        }
        let curve = self.add(format!(
            "IFCINDEXEDPOLYCURVE(#{list},({}),.F.)",
            segs.join(",")
        ));
        self.add(format!(
            "IFCARBITRARYCLOSEDPROFILEDEF(.AREA.,{},#{curve})",
            s(name)
        ))
    }
    /// Revolution of `profile` (in the XY plane of the frame `o, z, x`) about the frame's Y axis by `angle`.
    pub fn revolve(&mut self, profile: u32, o: DVec3, z: DVec3, x: DVec3, angle: f64) -> u32 {
        let pos = self.a2p(o, z, x);
        let yd = self.dir(DVec3::Y);
        let ax = self.add(format!("IFCAXIS1PLACEMENT(#{},#{yd})", self.origin));
        self.add(format!(
            "IFCREVOLVEDAREASOLID(#{profile},#{pos},#{ax},{})",
            r(angle)
        ))
    }
    /// The finished STEP text.
    pub fn finish(&self, name: &str) -> String {
        let mut out = String::with_capacity(self.lines.len() * 80);
        out.push_str("ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('ViewDefinition [DesignTransferView]'),'2;1');\n");
        let _ = writeln!(out, "FILE_NAME({},'2026-01-01T00:00:00',('bim2scan'),('bim2scan'),'bim2scan plantgen','bim2scan {}','');", s(name), env!("CARGO_PKG_VERSION"));
        out.push_str("FILE_SCHEMA(('IFC4'));\nENDSEC;\nDATA;\n");
        for (i, l) in self.lines.iter().enumerate() {
            let _ = writeln!(out, "#{}={};", i + 1, l);
        }
        out.push_str("ENDSEC;\nEND-ISO-10303-21;\n");
        out
    }
}

/// A unit vector perpendicular to `d`.
pub fn any_perp(d: DVec3) -> DVec3 {
    let d = d.normalize();
    let a = if d.z.abs() < 0.9 { DVec3::Z } else { DVec3::X };
    d.cross(a).normalize()
}
