//! Procedural process-plant generator: writes an IFC4 file (spatial structure, steel pipe racks,
//! pipe runs with fittings, valves and supports, equipment, ducts, cable trays, instruments,
//! distribution systems, nominal diameters) and scan positions in the aisles.
//!
//! Deterministic by seed; sizes are set by [`PlantParams`] (named sizes via [`PlantParams::for_size`]).
//!
//! ```
//! let p = plantgen::PlantParams::for_size(plantgen::Size::Small, 1);
//! let plant = plantgen::generate(&p);
//! assert!(plant.ifc.starts_with("ISO-10303-21;"));
//! assert!(!plant.positions.is_empty());
//! ```
#![deny(missing_docs)]

mod ifc;

use geom::{DVec3, Rng};
use ifc::{any_perp, r, refs, s, Writer};

/// The seed of a generated plant unless asked otherwise.
pub const DEFAULT_SEED: u64 = 1;

/// Named plant sizes (triangles after tessellation, roughly).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Size {
    /// ≈ 20 k triangles (tests; the default).
    #[default]
    Small,
    /// ≈ 200 k triangles.
    Medium,
    /// ≈ 1.4 M triangles (the reference case).
    Large,
    /// `large` with 28 scan positions.
    Paper,
}

impl std::str::FromStr for Size {
    type Err = String;
    fn from_str(v: &str) -> Result<Self, String> {
        match v.to_ascii_lowercase().as_str() {
            "small" => Ok(Size::Small),
            "medium" => Ok(Size::Medium),
            "large" => Ok(Size::Large),
            "paper" => Ok(Size::Paper),
            _ => Err(format!(
                "size must be small, medium, large or paper, got '{v}'"
            )),
        }
    }
}

/// How much plants of one size differ from seed to seed.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Variety {
    /// Every plant of a size has the size's fixed inventory and footprint (the plants of
    /// earlier versions, byte for byte).
    #[default]
    Low,
    /// Counts drawn around the size's (see [`PlantParams::drawn`]), the plant turned up to
    /// ±15° and moved up to 10 m.
    Medium,
    /// Wider counts, any heading, moved up to 50 m.
    High,
}
geom::named!(Variety { Low = "low", Medium = "medium", High = "high" });

impl std::str::FromStr for Variety {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        <Variety as geom::named::Named>::from_name(s).ok_or_else(|| {
            format!(
                "variety must be {}, got '{s}'",
                <Variety as geom::named::Named>::choices()
            )
        })
    }
}

impl Variety {
    /// Whether it is [`Variety::Low`] (serde: left out of requests, as before varieties).
    pub fn is_low(&self) -> bool {
        *self == Variety::Low
    }
}

/// Generator knobs.
#[derive(Clone, Debug, PartialEq)]
pub struct PlantParams {
    /// Seed.
    pub seed: u64,
    /// Heading of the whole plant about the vertical through the origin (degrees).
    pub heading_deg: f64,
    /// Shift of the whole plant (m, x and y), after the heading.
    pub offset_m: [f64; 2],
    /// Parallel pipe racks.
    pub racks: u32,
    /// 6 m bays per rack.
    pub bays: u32,
    /// Pipe tiers per rack.
    pub tiers: u32,
    /// Pipes per tier.
    pub pipes_per_tier: u32,
    /// Equipment items per rack side.
    pub equipment_per_side: u32,
    /// Rack sides with equipment (1 or 2).
    pub sides: u32,
    /// Scan positions to propose.
    pub positions: u32,
}

impl PlantParams {
    /// Parameters of a named size.
    pub fn for_size(size: Size, seed: u64) -> PlantParams {
        let (racks, bays, tiers, ppt, eq, pos) = match size {
            Size::Small => (1, 2, 1, 2, 1, 4),
            Size::Medium => (1, 10, 2, 7, 4, 8),
            Size::Large => (3, 18, 3, 10, 9, 16),
            Size::Paper => (3, 18, 3, 10, 9, 28),
        };
        let sides = if size == Size::Small { 1 } else { 2 };
        PlantParams {
            seed,
            heading_deg: 0.0,
            offset_m: [0.0, 0.0],
            racks,
            bays,
            tiers,
            pipes_per_tier: ppt,
            equipment_per_side: eq,
            sides,
            positions: pos,
        }
    }
}

impl PlantParams {
    /// Parameters of a named size at a `variety`: `Low` is [`PlantParams::for_size`]; the
    /// others draw, from their own random stream of `seed` (uniform, integers inclusive),
    ///
    /// | size | racks | bays | tiers | pipes per tier | equipment per side | sides |
    /// |---|---|---|---|---|---|---|
    /// | small, medium variety | 1 | 2–3 | 1–2 | 2–4 | 1–2 | 1–2 |
    /// | small, high | 1 | 1–4 | 1–2 | 1–5 | 0–3 | 1–2 |
    /// | medium, medium | 1–2 | 7–13 | 1–3 | 5–9 | 3–5 | 2 |
    /// | medium, high | 1–3 | 5–16 | 1–3 | 3–11 | 2–7 | 1–2 |
    /// | large/paper, medium | 2–4 | 14–22 | 2–4 | 8–12 | 7–11 | 2 |
    /// | large/paper, high | 2–4 | 10–26 | 2–4 | 6–14 | 5–13 | 1–2 |
    ///
    /// and the heading (±15° medium, 0–360° high) and shift (±10 m, ±50 m) of the whole
    /// plant. Scan positions scale with the racks × bays against the size's (at least 2).
    pub fn drawn(size: Size, seed: u64, variety: Variety) -> PlantParams {
        let base = PlantParams::for_size(size, seed);
        if variety == Variety::Low {
            return base;
        }
        let high = variety == Variety::High;
        let mut rng = Rng::new(seed ^ 0x7661_7269_6574_7900);
        let mut pick = |lo: u32, hi: u32| {
            lo + ((hi - lo + 1) as f64 * rng.uniform())
                .floor()
                .min((hi - lo) as f64) as u32
        };
        type Ranges = [(u32, u32); 6];
        let ranges: Ranges = match (size, high) {
            (Size::Small, false) => [(1, 1), (2, 3), (1, 2), (2, 4), (1, 2), (1, 2)],
            (Size::Small, true) => [(1, 1), (1, 4), (1, 2), (1, 5), (0, 3), (1, 2)],
            (Size::Medium, false) => [(1, 2), (7, 13), (1, 3), (5, 9), (3, 5), (2, 2)],
            (Size::Medium, true) => [(1, 3), (5, 16), (1, 3), (3, 11), (2, 7), (1, 2)],
            (_, false) => [(2, 4), (14, 22), (2, 4), (8, 12), (7, 11), (2, 2)],
            (_, true) => [(2, 4), (10, 26), (2, 4), (6, 14), (5, 13), (1, 2)],
        };
        let v: Vec<u32> = ranges.iter().map(|&(lo, hi)| pick(lo, hi)).collect();
        let scale = (v[0] * v[1]) as f64 / (base.racks * base.bays) as f64;
        let positions = ((base.positions as f64 * scale).round() as u32).max(2);
        let (turn, shift) = if high { (180.0, 50.0) } else { (15.0, 10.0) };
        let mut u = |a: f64| (2.0 * rng.uniform() - 1.0) * a;
        let heading_deg = if high { 180.0 + u(turn) } else { u(turn) };
        PlantParams {
            seed,
            heading_deg,
            offset_m: [u(shift), u(shift)],
            racks: v[0],
            bays: v[1],
            tiers: v[2],
            pipes_per_tier: v[3],
            equipment_per_side: v[4],
            sides: v[5],
            positions,
        }
    }
}

/// A scan position proposal.
#[derive(Clone, Debug, PartialEq)]
pub struct Position {
    /// Name.
    pub name: String,
    /// Scanner centre.
    pub xyz: DVec3,
}

/// A generated plant.
#[derive(Clone, Debug)]
pub struct Plant {
    /// IFC4 STEP text.
    pub ifc: String,
    /// Scan positions on walkable ground, clear of equipment.
    pub positions: Vec<Position>,
    /// Number of products by IFC class.
    pub counts: std::collections::BTreeMap<String, usize>,
}

const DN: &[(u32, f64)] = &[
    (25, 0.0337),
    (40, 0.0483),
    (50, 0.0603),
    (80, 0.0889),
    (100, 0.1143),
    (150, 0.1683),
    (200, 0.2191),
    (250, 0.273),
    (300, 0.3239),
    (400, 0.4064),
    (500, 0.508),
    (600, 0.610),
];

struct Gen {
    w: Writer,
    rng: Rng,
    site_pl: u32,
    products: Vec<u32>,
    counts: std::collections::BTreeMap<String, usize>,
    psets: Vec<(u32, Vec<(String, String)>)>,
    systems: Vec<(String, String, Vec<u32>)>,
    obstacles: Vec<(DVec3, DVec3)>,
}

impl Gen {
    #[allow(clippy::too_many_arguments)]
    fn product(
        &mut self,
        entity: &str,
        name: &str,
        object_type: &str,
        items: &[u32],
        kind: &str,
        tail: &str,
        bbox: Option<(DVec3, DVec3)>,
    ) -> u32 {
        let shape = self.w.body(items, kind);
        let pl = self.w.world_placement(self.site_pl);
        let g = self.w.guid();
        let ot = if object_type.is_empty() {
            "$".to_string()
        } else {
            s(object_type)
        };
        let id = self.w.add(format!(
            "{}({g},$,{},$,{ot},#{pl},#{shape},${tail})",
            entity.to_ascii_uppercase(),
            s(name)
        ));
        self.products.push(id);
        *self.counts.entry(entity.to_string()).or_default() += 1;
        if let Some(b) = bbox {
            self.obstacles.push(b);
        }
        id
    }
    fn pipe_items(&mut self, a: DVec3, b: DVec3, od: f64, dn: u32) -> u32 {
        let prof = self
            .w
            .circle_hollow(od / 2.0, (od * 0.06).max(0.003), 0.0, &format!("DN{dn}"));
        self.w.extrude(prof, a, b, any_perp(b - a))
    }
    fn pipe(&mut self, a: DVec3, b: DVec3, od: f64, dn: u32, name: &str) -> u32 {
        let it = self.pipe_items(a, b, od, dn);
        let id = self.product(
            "IfcPipeSegment",
            name,
            "",
            &[it],
            "SweptSolid",
            ",.RIGIDSEGMENT.",
            Some(bb(a, b, od / 2.0)),
        );
        self.psets.push((
            id,
            vec![
                ("NominalDiameter".into(), r(dn as f64 / 1000.0)),
                ("OuterDiameter".into(), r(od)),
            ],
        ));
        id
    }
    fn flange(&mut self, at: DVec3, d: DVec3, od: f64, dn: u32, name: &str) -> u32 {
        let d = d.normalize();
        let prof = self.w.circle_hollow(
            od / 2.0 + 0.04 + od * 0.25,
            od / 2.0 + 0.02 + od * 0.25 - od * 0.45,
            0.0,
            &format!("Flange DN{dn}"),
        );
        let t = 0.02 + od * 0.1;
        let it = self
            .w
            .extrude(prof, at - d * (t / 2.0), at + d * (t / 2.0), any_perp(d));
        let id = self.product(
            "IfcPipeFitting",
            name,
            "FLANGE",
            &[it],
            "SweptSolid",
            ",.USERDEFINED.",
            None,
        );
        self.psets
            .push((id, vec![("NominalDiameter".into(), r(dn as f64 / 1000.0))]));
        id
    }
    /// A 90° elbow at corner `c` between directions d1 (in) and d2 (out).
    fn elbow(
        &mut self,
        c: DVec3,
        d1: DVec3,
        d2: DVec3,
        od: f64,
        dn: u32,
        name: &str,
    ) -> (DVec3, DVec3, u32) {
        let rb = 1.5 * od.max(0.05);
        let o = c - d1 * rb + d2 * rb;
        let prof = self
            .w
            .circle_hollow(od / 2.0, (od * 0.06).max(0.003), rb, &format!("DN{dn}"));
        let it = self
            .w
            .revolve(prof, o, -d1, -d2, std::f64::consts::FRAC_PI_2);
        let id = self.product(
            "IfcPipeFitting",
            name,
            "",
            &[it],
            "SweptSolid",
            ",.BEND.",
            None,
        );
        self.psets
            .push((id, vec![("NominalDiameter".into(), r(dn as f64 / 1000.0))]));
        (c - d1 * rb, c + d2 * rb, id)
    }
    fn valve(&mut self, at: DVec3, d: DVec3, od: f64, dn: u32, name: &str, kind: &str) -> u32 {
        let d = d.normalize();
        let len = (od * 2.2).max(0.15);
        let body_p = self.w.circle(od * 0.75);
        let body = self.w.extrude(
            body_p,
            at - d * (len / 2.0),
            at + d * (len / 2.0),
            any_perp(d),
        );
        let up = if d.z.abs() > 0.9 { DVec3::X } else { DVec3::Z };
        let stem_p = self.w.circle(0.015 + od * 0.05);
        let stem_top = at + up * (od * 1.6 + 0.15);
        let stem = self.w.extrude(stem_p, at, stem_top, any_perp(up));
        let wheel_p = self
            .w
            .circle_hollow(od * 0.9 + 0.05, 0.02, 0.0, "handwheel");
        let wheel = self
            .w
            .extrude(wheel_p, stem_top, stem_top + up * 0.03, any_perp(up));
        let id = self.product(
            "IfcValve",
            name,
            "",
            &[body, stem, wheel],
            "SweptSolid",
            &format!(",.{kind}."),
            None,
        );
        self.psets
            .push((id, vec![("NominalDiameter".into(), r(dn as f64 / 1000.0))]));
        id
    }
    #[allow(clippy::too_many_arguments)]
    fn i_member(
        &mut self,
        entity: &str,
        a: DVec3,
        b: DVec3,
        prof: (&str, f64, f64, f64, f64),
        name: &str,
        pdt: &str,
        up: DVec3,
    ) -> u32 {
        let p = self.w.i_shape(prof.0, prof.1, prof.2, prof.3, prof.4);
        // Profile X axis = flange direction: perpendicular to `up` and the member.
        let d = (b - a).normalize();
        let x = d.cross(up);
        let x = if x.length() < 1e-6 {
            any_perp(d)
        } else {
            x.normalize()
        };
        let it = self.w.extrude(p, a, b, x);
        self.product(
            entity,
            name,
            "",
            &[it],
            "SweptSolid",
            &format!(",.{pdt}."),
            Some(bb(a, b, prof.1.max(prof.2) / 2.0)),
        )
    }
    fn boxel(
        &mut self,
        entity: &str,
        mn: DVec3,
        mx: DVec3,
        name: &str,
        object_type: &str,
        pdt: &str,
    ) -> u32 {
        let c = (mn + mx) * 0.5;
        let p = self.w.rect(mx.x - mn.x, mx.y - mn.y);
        let it = self.w.extrude(
            p,
            DVec3::new(c.x, c.y, mn.z),
            DVec3::new(c.x, c.y, mx.z),
            DVec3::X,
        );
        self.product(
            entity,
            name,
            object_type,
            &[it],
            "SweptSolid",
            &format!(",.{pdt}."),
            Some((mn, mx)),
        )
    }
}

fn bb(a: DVec3, b: DVec3, r: f64) -> (DVec3, DVec3) {
    (a.min(b) - DVec3::splat(r), a.max(b) + DVec3::splat(r))
}

/// Bay length of the racks (m).
const BAY: f64 = 6.0;
/// Distance between the centre lines of neighbouring racks (m).
const RACK_PITCH: f64 = 34.0;
/// An I profile: name, height, width, web and flange thickness (m).
type IProfile = (&'static str, f64, f64, f64, f64);
/// Rack columns.
const COLUMN: IProfile = ("HEB300", 0.3, 0.3, 0.011, 0.019);
/// Tier beams.
const BEAM: IProfile = ("IPE300", 0.3, 0.15, 0.0071, 0.0107);
/// Stringers.
const SMALL: IProfile = ("IPE160", 0.16, 0.082, 0.005, 0.0074);
/// Distribution systems (name, IFC predefined type) the pipe runs cycle through.
const SYSTEM_KINDS: [(&str, &str); 6] = [
    ("Cooling water", "CHILLEDWATER"),
    ("Process", "CHEMICAL"),
    ("Steam", "HEATING"),
    ("Fuel gas", "GAS"),
    ("Instrument air", "COMPRESSEDAIR"),
    ("Hydrocarbon", "OIL"),
];

/// Height of the beams of tier `t` (m).
fn tier_z(t: u32) -> f64 {
    4.5 + t as f64 * 2.2
}

/// One pipe rack: its index, centre line (y), top tier height and length.
#[derive(Clone, Copy)]
struct Rack {
    rk: u32,
    yc: f64,
    top: f64,
    rack_len: f64,
}

/// An equipment item beside a rack: position, side, tag and the size of its connection.
struct Item {
    x: f64,
    ye: f64,
    side: f64,
    tag: String,
    dn: u32,
    od: f64,
}

/// The spatial structure's entity ids.
struct Spatial {
    project: u32,
    site: u32,
    building: u32,
    storey: u32,
    storey_placement: u32,
}

/// IFC project, units, site, building and storey; the site placed by the plant's heading and
/// shift (identity for today's plants, written as before).
fn spatial_structure(w: &mut Writer, p: &PlantParams) -> Spatial {
    let len_u = w.add("IFCSIUNIT(*,.LENGTHUNIT.,$,.METRE.)".into());
    let ang_u = w.add("IFCSIUNIT(*,.PLANEANGLEUNIT.,$,.RADIAN.)".into());
    let area_u = w.add("IFCSIUNIT(*,.AREAUNIT.,$,.SQUARE_METRE.)".into());
    let units = w.add(format!("IFCUNITASSIGNMENT((#{len_u},#{ang_u},#{area_u}))"));
    let g = w.guid();
    let project = w.add(format!(
        "IFCPROJECT({g},$,'Generated process plant',$,$,$,$,(#{}),#{units})",
        w.ctx
    ));
    let a = if p.heading_deg == 0.0 && p.offset_m == [0.0, 0.0] {
        w.add(format!("IFCAXIS2PLACEMENT3D(#{},$,$)", w.origin))
    } else {
        let h = p.heading_deg.to_radians();
        w.a2p(
            DVec3::new(p.offset_m[0], p.offset_m[1], 0.0),
            DVec3::Z,
            DVec3::new(h.cos(), h.sin(), 0.0),
        )
    };
    let site_pl = w.placement(0, a);
    let g = w.guid();
    let site = w.add(format!(
        "IFCSITE({g},$,'Plant site',$,$,#{site_pl},$,$,.ELEMENT.,$,$,0.,$,$)"
    ));
    let a = w.add(format!("IFCAXIS2PLACEMENT3D(#{},$,$)", w.origin));
    let bpl = w.placement(site_pl, a);
    let g = w.guid();
    let building = w.add(format!(
        "IFCBUILDING({g},$,'Process unit',$,$,#{bpl},$,$,.ELEMENT.,$,$,$)"
    ));
    let a = w.add(format!("IFCAXIS2PLACEMENT3D(#{},$,$)", w.origin));
    let spl = w.placement(bpl, a);
    let g = w.guid();
    let storey = w.add(format!(
        "IFCBUILDINGSTOREY({g},$,'Grade',$,$,#{spl},$,$,.ELEMENT.,0.)"
    ));
    Spatial {
        project,
        site,
        building,
        storey,
        storey_placement: spl,
    }
}

/// The ground slab under the racks (not an obstacle for scan positions).
fn ground_slab(gen: &mut Gen, p: &PlantParams, rack_len: f64) {
    let rack_pitch = RACK_PITCH;
    gen.boxel(
        "IfcSlab",
        DVec3::new(-12.0, -20.0, -0.3),
        DVec3::new(
            rack_len + 12.0,
            (p.racks.max(1) - 1) as f64 * rack_pitch + 20.0,
            0.0,
        ),
        "Ground slab",
        "",
        "BASESLAB",
    );
    gen.obstacles.pop();
}

/// Columns, tier beams, stringers and bracing of a rack.
fn rack_steel(gen: &mut Gen, p: &PlantParams, rack: Rack) {
    let Rack { rk, yc, top, .. } = rack;
    let bay = BAY;
    let (col, beam, small) = (COLUMN, BEAM, SMALL);
    for i in 0..=p.bays {
        let x = i as f64 * bay;
        for sy in [-3.0, 3.0] {
            gen.i_member(
                "IfcColumn",
                DVec3::new(x, yc + sy, 0.0),
                DVec3::new(x, yc + sy, top + 0.15),
                col,
                &format!("Rack {rk} column {i}{}", if sy < 0.0 { "A" } else { "B" }),
                "COLUMN",
                DVec3::X,
            );
        }
        for t in 0..p.tiers {
            let z = tier_z(t);
            gen.i_member(
                "IfcBeam",
                DVec3::new(x, yc - 3.0 + 0.15, z),
                DVec3::new(x, yc + 3.0 - 0.15, z),
                beam,
                &format!("Rack {rk} tier {t} beam {i}"),
                "BEAM",
                DVec3::Z,
            );
        }
    }
    for i in 0..p.bays {
        let x = i as f64 * bay;
        for sy in [-3.0, 3.0] {
            let z = tier_z(p.tiers - 1);
            gen.i_member(
                "IfcBeam",
                DVec3::new(x + 0.15, yc + sy, z),
                DVec3::new(x + bay - 0.15, yc + sy, z),
                small,
                &format!("Rack {rk} stringer {i}"),
                "BEAM",
                DVec3::Z,
            );
            if i % 3 == 0 {
                let prof = gen.w.rect_hollow(0.1, 0.1, 0.006, 0.0, "SHS100x6");
                let a = DVec3::new(x + 0.2, yc + sy, 0.3);
                let b = DVec3::new(x + bay - 0.2, yc + sy, tier_z(0) - 0.3);
                let it = gen.w.extrude(prof, a, b, DVec3::Y);
                gen.product(
                    "IfcMember",
                    &format!("Rack {rk} bracing {i}"),
                    "",
                    &[it],
                    "SweptSolid",
                    ",.BRACE.",
                    Some(bb(a, b, 0.05)),
                );
            }
        }
    }
}

/// Pipe runs on every tier: segments with flanges, a turn down at the far end, shoes.
fn rack_pipes(gen: &mut Gen, p: &PlantParams, rack: Rack) {
    let Rack {
        rk, yc, rack_len, ..
    } = rack;
    let bay = BAY;
    let system_kinds = SYSTEM_KINDS;
    for t in 0..p.tiers {
        let z0 = tier_z(t) + 0.15;
        let mut y = yc - 2.7;
        for k in 0..p.pipes_per_tier {
            let (dn, od) = DN[(gen.rng.uniform() * DN.len() as f64) as usize % DN.len()];
            let (dn, od) = if y + od > yc + 2.6 {
                DN[(k as usize) % 5]
            } else {
                (dn, od)
            };
            let y_p = y + od / 2.0;
            if y_p + od / 2.0 > yc + 2.8 {
                break;
            }
            y = y_p + od / 2.0 + 0.12 + 0.05 * gen.rng.uniform();
            let z = z0 + 0.05 + od / 2.0;
            let sys = (rk * 7 + t * 3 + k) as usize % system_kinds.len();
            let tag = format!(
                "{}-{}{}{:02}",
                ["CW", "P", "ST", "FG", "IA", "HC"][sys],
                rk + 1,
                t + 1,
                k + 1
            );
            let mut ids = vec![];
            // Segments of one bay-pair with flanges at the joints.
            let seg = 2.0 * bay;
            let x_start = -1.0;
            let x_end = rack_len + 1.0;
            let mut x = x_start;
            while x < x_end - 1e-6 {
                let xe = (x + seg).min(x_end);
                ids.push(gen.pipe(
                    DVec3::new(x, y_p, z),
                    DVec3::new(xe, y_p, z),
                    od,
                    dn,
                    &format!("Pipe {tag} DN{dn}"),
                ));
                if xe < x_end - 1e-6 {
                    ids.push(gen.flange(
                        DVec3::new(xe, y_p, z),
                        DVec3::X,
                        od,
                        dn,
                        &format!("Flange {tag}"),
                    ));
                }
                x = xe;
            }
            // Turn down at the far end.
            let c = DVec3::new(x_end + 0.3 + od, y_p, z);
            let pre = gen.pipe(
                DVec3::new(x_end, y_p, z),
                DVec3::new(c.x - 1.5 * od.max(0.05), y_p, z),
                od,
                dn,
                &format!("Pipe {tag} DN{dn}"),
            );
            ids.push(pre);
            let (_, e, el) = gen.elbow(c, DVec3::X, -DVec3::Z, od, dn, &format!("Elbow {tag}"));
            ids.push(el);
            ids.push(gen.pipe(
                e,
                DVec3::new(c.x, y_p, 0.4),
                od,
                dn,
                &format!("Pipe {tag} DN{dn}"),
            ));
            // Shoes on every tier beam.
            for i in 0..=p.bays {
                let xs = i as f64 * bay;
                let sh = gen.boxel(
                    "IfcDiscreteAccessory",
                    DVec3::new(xs - 0.1, y_p - od * 0.3 - 0.02, z0),
                    DVec3::new(xs + 0.1, y_p + od * 0.3 + 0.02, z0 + 0.05),
                    &format!("Pipe shoe {tag}"),
                    "SHOE",
                    "SHOE",
                );
                ids.push(sh);
            }
            gen.systems.push((
                format!("{} {tag}", system_kinds[sys].0),
                system_kinds[sys].1.to_string(),
                ids,
            ));
        }
    }
}

/// The ventilation duct along the rack top and the cable tray.
fn rack_services(gen: &mut Gen, p: &PlantParams, rack: Rack) {
    let Rack {
        rk,
        yc,
        top,
        rack_len,
    } = rack;
    let bay = BAY;
    let zd = top + 1.2;
    let mut duct_ids = vec![];
    for i in 0..p.bays {
        let x = i as f64 * bay;
        let prof = gen.w.rect_hollow(0.8, 0.5, 0.002, 0.0, "Duct 800x500");
        let a = DVec3::new(x, yc - 1.0, zd);
        let b = DVec3::new(x + bay, yc - 1.0, zd);
        let it = gen.w.extrude(prof, a, b, DVec3::Z);
        duct_ids.push(gen.product(
            "IfcDuctSegment",
            &format!("Duct D{} {i}", rk + 1),
            "",
            &[it],
            "SweptSolid",
            ",.RIGIDSEGMENT.",
            Some(bb(a, b, 0.4)),
        ));
    }
    {
        let rb = 0.8;
        let o = DVec3::new(rack_len, yc - 1.0, zd) + DVec3::NEG_Z * rb;
        let prof = gen.w.rect_hollow(0.8, 0.5, 0.002, rb, "Duct 800x500");
        let it = gen
            .w
            .revolve(prof, o, -DVec3::X, DVec3::Z, std::f64::consts::FRAC_PI_2);
        duct_ids.push(gen.product(
            "IfcDuctFitting",
            &format!("Duct bend D{}", rk + 1),
            "",
            &[it],
            "SweptSolid",
            ",.BEND.",
            None,
        ));
    }
    gen.systems.push((
        format!("Ventilation D{}", rk + 1),
        "VENTILATION".into(),
        duct_ids,
    ));
    let mut tray_ids = vec![];
    for i in 0..p.bays {
        let x = i as f64 * bay;
        let prof = gen.w.poly_profile(
            &[
                (-0.3, 0.0),
                (0.3, 0.0),
                (0.3, 0.1),
                (0.29, 0.1),
                (0.29, 0.005),
                (-0.29, 0.005),
                (-0.29, 0.1),
                (-0.3, 0.1),
            ],
            "Tray 600x100",
        );
        let a = DVec3::new(x, yc + 2.4, top + 0.15);
        let b = DVec3::new(x + bay, yc + 2.4, top + 0.15);
        let it = gen.w.extrude(prof, a, b, DVec3::Y);
        tray_ids.push(gen.product(
            "IfcCableCarrierSegment",
            &format!("Cable tray T{} {i}", rk + 1),
            "",
            &[it],
            "SweptSolid",
            ",.CABLETRAYSEGMENT.",
            Some(bb(a, b, 0.3)),
        ));
    }
    gen.systems.push((
        format!("Power distribution T{}", rk + 1),
        "ELECTRICAL".into(),
        tray_ids,
    ));
}

/// Equipment on one or both sides of a rack, each connected to the lowest tier.
fn rack_equipment(gen: &mut Gen, p: &PlantParams, rack: Rack) {
    for side in [-1.0f64, 1.0]
        .into_iter()
        .take(p.sides.clamp(1, 2) as usize)
    {
        for e in 0..p.equipment_per_side {
            equipment(gen, p, rack, side, e);
        }
    }
}

/// One equipment item (vessel, pump or heat exchanger by position) and its connection.
fn equipment(gen: &mut Gen, p: &PlantParams, rack: Rack, side: f64, e: u32) {
    let Rack {
        rk, yc, rack_len, ..
    } = rack;
    let bay = BAY;
    let x = 3.0
        + e as f64 * (rack_len - 6.0).max(1.0) / (p.equipment_per_side.max(2) - 1).max(1) as f64;
    let x = (x / bay).floor() * bay + bay / 2.0;
    let ye = yc + side * 10.0;
    let kind = (e + rk + if side > 0.0 { 1 } else { 0 }) % 3;
    let tag = format!(
        "{}{}{:02}",
        ["V", "P", "E"][kind as usize],
        rk + 1,
        e + if side > 0.0 { 50 } else { 0 }
    );
    let (dn, od) = DN[3 + (e as usize % 4)];
    let item = Item {
        x,
        ye,
        side,
        tag,
        dn,
        od,
    };
    let (nozzle, ndir) = match kind {
        0 => vessel(gen, &item),
        1 => pump(gen, &item),
        _ => heat_exchanger(gen, &item),
    };
    connect(gen, rack, e, &item, nozzle, ndir);
}

/// Meridian outline of a vertical vessel of radius `rad` and overall height `h` with a
/// torispherical head (DIN 28013 "Korbbogen": crown radius 0.8·D, knuckle radius 0.154·D),
/// as points and the indices where three-point arcs start (knuckle, crown).
pub fn torispherical_outline(rad: f64, h: f64) -> (Vec<(f64, f64)>, Vec<usize>) {
    let d = 2.0 * rad;
    let (crown, knuckle) = (0.8 * d, 0.154 * d);
    // Crown centre on the axis, knuckle centre inside the shell; tangent where the line
    // through both centres meets the arcs. The head's height above the shell:
    let kc_x = rad - knuckle;
    let rise = ((crown - knuckle).powi(2) - kc_x * kc_x).sqrt();
    let head = crown - rise;
    let top = h - head; // top of the cylindrical shell
    let kc = (kc_x, top);
    let cc = (0.0, top - rise);
    let theta = rise.atan2(kc_x); // direction from the crown centre to the knuckle centre
    let at = |c: (f64, f64), r: f64, a: f64| (c.0 + r * a.cos(), c.1 + r * a.sin());
    let half_pi = std::f64::consts::FRAC_PI_2;
    let pts = vec![
        (0.0, 0.0),
        (rad, 0.0),
        (rad, top),
        at(kc, knuckle, theta / 2.0),
        at(kc, knuckle, theta),
        at(cc, crown, (theta + half_pi) / 2.0),
        (0.0, h),
    ];
    (pts, vec![2, 4])
}

/// A vertical vessel; returns its nozzle and the nozzle's direction.
fn vessel(gen: &mut Gen, it: &Item) -> (DVec3, DVec3) {
    let Item {
        x,
        ye,
        side,
        ref tag,
        ..
    } = *it;
    // Vertical vessel: revolved outline with a torispherical head, on a skirt.
    let rad = 1.0 + 0.6 * gen.rng.uniform();
    let h = 5.0 + 4.0 * gen.rng.uniform();
    let (pts, arcs) = torispherical_outline(rad, h);
    let prof = gen.w.poly_curve_profile(&pts, &arcs, "vessel outline");
    let it = gen.w.revolve(
        prof,
        DVec3::new(x, ye, 0.0),
        DVec3::X,
        DVec3::Y,
        std::f64::consts::TAU,
    );
    let id = gen.product(
        "IfcTank",
        &format!("Vessel {tag}"),
        "",
        &[it],
        "SweptSolid",
        ",.PRESSUREVESSEL.",
        Some((
            DVec3::new(x - rad, ye - rad, 0.0),
            DVec3::new(x + rad, ye + rad, h),
        )),
    );
    let _ = id;
    // Ladder up the side facing away from the rack.
    let lx = x + rad + 0.25;
    let mut items = vec![];
    for dy in [-0.22, 0.22] {
        let pr = gen.w.circle(0.025);
        items.push(gen.w.extrude(
            pr,
            DVec3::new(lx, ye + dy, 0.0),
            DVec3::new(lx, ye + dy, h),
            DVec3::X,
        ));
    }
    let mut z = 0.3;
    while z < h {
        let pr = gen.w.circle(0.012);
        items.push(gen.w.extrude(
            pr,
            DVec3::new(lx, ye - 0.22, z),
            DVec3::new(lx, ye + 0.22, z),
            DVec3::X,
        ));
        z += 0.3;
    }
    gen.product(
        "IfcMember",
        &format!("Ladder {tag}"),
        "LADDER",
        &items,
        "SweptSolid",
        ",.USERDEFINED.",
        Some((
            DVec3::new(lx - 0.05, ye - 0.3, 0.0),
            DVec3::new(lx + 0.05, ye + 0.3, h),
        )),
    );
    // Top platform (grating) with a handrail.
    let ph = h + 0.05;
    gen.boxel(
        "IfcPlate",
        DVec3::new(x - rad - 0.6, ye - 1.0, ph - 0.05),
        DVec3::new(x + rad + 0.6, ye + 1.0, ph),
        &format!("Grating platform {tag}"),
        "GRATING",
        "USERDEFINED",
    );
    let mut rails = vec![];
    for (a, b) in [
        (
            DVec3::new(x - rad - 0.6, ye - 1.0, ph + 1.0),
            DVec3::new(x + rad + 0.6, ye - 1.0, ph + 1.0),
        ),
        (
            DVec3::new(x - rad - 0.6, ye + 1.0, ph + 1.0),
            DVec3::new(x + rad + 0.6, ye + 1.0, ph + 1.0),
        ),
    ] {
        let pr = gen.w.circle(0.024);
        rails.push(gen.w.extrude(pr, a, b, DVec3::Z));
        for k in 0..=4 {
            let px = a.lerp(b, k as f64 / 4.0);
            let pr = gen.w.circle(0.02);
            rails.push(gen.w.extrude(pr, DVec3::new(px.x, px.y, ph), px, DVec3::X));
        }
    }
    gen.product(
        "IfcRailing",
        &format!("Handrail {tag}"),
        "",
        &rails,
        "SweptSolid",
        ",.HANDRAIL.",
        None,
    );
    (
        DVec3::new(x, ye - side * rad, 1.2),
        DVec3::new(0.0, -side, 0.0),
    )
}

/// A pump on its baseplate with its motor; returns its nozzle and direction.
fn pump(gen: &mut Gen, it: &Item) -> (DVec3, DVec3) {
    let Item {
        x,
        ye,
        side,
        ref tag,
        ..
    } = *it;
    // Pump with baseplate and motor.
    gen.boxel(
        "IfcSlab",
        DVec3::new(x - 0.6, ye - 1.4, 0.0),
        DVec3::new(x + 0.6, ye + 1.4, 0.25),
        &format!("Pump foundation {tag}"),
        "",
        "BASESLAB",
    );
    let cas = gen.w.circle(0.35);
    let c1 = gen.w.extrude(
        cas,
        DVec3::new(x, ye - side * 0.9, 0.7),
        DVec3::new(x, ye - side * 0.3, 0.7),
        DVec3::Z,
    );
    let bp = gen.w.rect(1.0, 2.4);
    let base = gen.w.extrude(
        bp,
        DVec3::new(x, ye, 0.25),
        DVec3::new(x, ye, 0.35),
        DVec3::X,
    );
    gen.product(
        "IfcPump",
        &format!("Pump {tag}"),
        "",
        &[c1, base],
        "SweptSolid",
        ",.ENDSUCTION.",
        Some((
            DVec3::new(x - 0.6, ye - 1.4, 0.0),
            DVec3::new(x + 0.6, ye + 1.4, 1.1),
        )),
    );
    let mp = gen.w.circle(0.3);
    let m = gen.w.extrude(
        mp,
        DVec3::new(x, ye - side * 0.2, 0.7),
        DVec3::new(x, ye + side * 1.1, 0.7),
        DVec3::Z,
    );
    gen.product(
        "IfcElectricMotor",
        &format!("Motor {tag}"),
        "",
        &[m],
        "SweptSolid",
        ",.INDUCTION.",
        None,
    );
    (DVec3::new(x, ye - side * 0.6, 1.05), DVec3::Z)
}

/// A shell-and-tube heat exchanger on two saddles; returns its nozzle and direction.
fn heat_exchanger(gen: &mut Gen, it: &Item) -> (DVec3, DVec3) {
    let Item { x, ye, ref tag, .. } = *it;
    // Shell-and-tube heat exchanger on two saddles.
    let rad = 0.5 + 0.3 * gen.rng.uniform();
    let l = 5.0;
    let sp = gen.w.circle(rad);
    let zc = rad + 0.6;
    let sh = gen.w.extrude(
        sp,
        DVec3::new(x - l / 2.0, ye, zc),
        DVec3::new(x + l / 2.0, ye, zc),
        DVec3::Z,
    );
    let hp = gen.w.circle(rad + 0.08);
    let h1 = gen.w.extrude(
        hp,
        DVec3::new(x - l / 2.0 - 0.1, ye, zc),
        DVec3::new(x - l / 2.0 + 0.1, ye, zc),
        DVec3::Z,
    );
    gen.product(
        "IfcHeatExchanger",
        &format!("Heat exchanger {tag}"),
        "",
        &[sh, h1],
        "SweptSolid",
        ",.SHELLANDTUBE.",
        Some((
            DVec3::new(x - l / 2.0 - 0.1, ye - rad, 0.0),
            DVec3::new(x + l / 2.0, ye + rad, zc + rad),
        )),
    );
    for sx in [-1.6, 1.6] {
        gen.boxel(
            "IfcMember",
            DVec3::new(x + sx - 0.15, ye - rad * 0.9, 0.0),
            DVec3::new(x + sx + 0.15, ye + rad * 0.9, zc - rad * 0.6),
            &format!("Saddle {tag}"),
            "",
            "POST",
        );
    }
    (DVec3::new(x + 1.0, ye, zc + rad), DVec3::Z)
}

/// The connection of an item to the rack: nozzle flange, riser with valve and gauge, elbow,
/// run to the rack, elbow up; one distribution system.
fn connect(gen: &mut Gen, rack: Rack, e: u32, it: &Item, nozzle: DVec3, ndir: DVec3) {
    let Rack { rk, yc, .. } = rack;
    let Item {
        side,
        ref tag,
        dn,
        od,
        ..
    } = *it;
    let system_kinds = SYSTEM_KINDS;
    let mut ids = vec![];
    let z_run = tier_z(0) - 1.0 - od;
    let start = nozzle + ndir * 0.15;
    ids.push(gen.flange(start, ndir, od, dn, &format!("Nozzle flange {tag}")));
    let riser_base = if ndir.z.abs() > 0.5 {
        start
    } else {
        // Horizontal nozzle: short stub, elbow up.
        let c = start + ndir * (0.5 + 1.5 * od);
        ids.push(gen.pipe(
            start,
            c - ndir * 1.5 * od.max(0.05),
            od,
            dn,
            &format!("Pipe {tag}-N DN{dn}"),
        ));
        let (_, e, el) = gen.elbow(c, ndir, DVec3::Z, od, dn, &format!("Elbow {tag}-N"));
        ids.push(el);
        e
    };
    let top_c = DVec3::new(riser_base.x, riser_base.y, z_run);
    let rb = 1.5 * od.max(0.05);
    let vz = riser_base.z + 0.6 + od;
    ids.push(gen.pipe(
        riser_base,
        DVec3::new(top_c.x, top_c.y, vz - (od * 2.2).max(0.15) / 2.0),
        od,
        dn,
        &format!("Pipe {tag}-R DN{dn}"),
    ));
    ids.push(gen.valve(
        DVec3::new(top_c.x, top_c.y, vz),
        DVec3::Z,
        od,
        dn,
        &format!("Valve {tag}"),
        if e & 1 == 0 { "ISOLATING" } else { "CHECK" },
    ));
    ids.push(gen.pipe(
        DVec3::new(top_c.x, top_c.y, vz + (od * 2.2).max(0.15) / 2.0),
        top_c - DVec3::Z * rb,
        od,
        dn,
        &format!("Pipe {tag}-R DN{dn}"),
    ));
    let toward = DVec3::new(0.0, -side, 0.0);
    let (_, e1, el) = gen.elbow(top_c, DVec3::Z, toward, od, dn, &format!("Elbow {tag}-T"));
    ids.push(el);
    let c2 = DVec3::new(top_c.x, yc + side * 1.0, z_run);
    ids.push(gen.pipe(
        e1,
        c2 - toward * rb,
        od,
        dn,
        &format!("Pipe {tag}-H DN{dn}"),
    ));
    let gp = gen.w.circle(0.05);
    let gpos = e1 + toward * 1.0;
    let g1 = gen.w.extrude(
        gp,
        gpos + DVec3::Z * od / 2.0,
        gpos + DVec3::Z * (od / 2.0 + 0.12),
        DVec3::X,
    );
    let gd = gen.w.circle(0.08);
    let g2 = gen.w.extrude(
        gd,
        gpos + DVec3::new(0.0, -0.02, od / 2.0 + 0.2),
        gpos + DVec3::new(0.0, 0.03, od / 2.0 + 0.2),
        DVec3::Z,
    );
    ids.push(gen.product(
        "IfcFlowInstrument",
        &format!("Pressure gauge PI-{tag}"),
        "",
        &[g1, g2],
        "SweptSolid",
        ",.PRESSUREGAUGE.",
        None,
    ));
    let (_, e2, el) = gen.elbow(c2, toward, DVec3::Z, od, dn, &format!("Elbow {tag}-U"));
    ids.push(el);
    ids.push(gen.pipe(
        e2,
        DVec3::new(c2.x, c2.y, tier_z(0) - 0.2),
        od,
        dn,
        &format!("Pipe {tag}-U DN{dn}"),
    ));
    let sys = (e as usize + rk as usize) % system_kinds.len();
    gen.systems.push((
        format!("{} {tag}", system_kinds[sys].0),
        system_kinds[sys].1.to_string(),
        ids,
    ));
}

/// The stair and landing at the start of a rack.
fn rack_stair(gen: &mut Gen, rack: Rack) {
    let Rack { rk, yc, .. } = rack;
    let lz = tier_z(0) - 0.6;
    gen.boxel(
        "IfcPlate",
        DVec3::new(-4.0, yc - 3.0, lz - 0.05),
        DVec3::new(-1.0, yc - 1.0, lz),
        &format!("Grating landing R{}", rk + 1),
        "GRATING",
        "USERDEFINED",
    );
    let n = (lz / 0.19).round().max(2.0) as usize;
    let (rise, run) = (lz / n as f64, 0.25);
    let mut steps = vec![];
    for k in 0..n {
        let p0 = gen.w.rect(run, 1.0);
        let xk = -4.0 - (n - k) as f64 * run + run / 2.0;
        steps.push(gen.w.extrude(
            p0,
            DVec3::new(xk, yc - 2.0, k as f64 * rise),
            DVec3::new(xk, yc - 2.0, k as f64 * rise + 0.04),
            DVec3::X,
        ));
    }
    let fl = gen.product(
        "IfcStairFlight",
        &format!("Stair flight R{}", rk + 1),
        "",
        &steps,
        "SweptSolid",
        &format!(",{n},{n},{},{},.STRAIGHT.", r(rise), r(run)),
        Some((
            DVec3::new(-4.0 - n as f64 * run, yc - 2.5, 0.0),
            DVec3::new(-4.0, yc - 1.5, lz),
        )),
    );
    let _ = fl;
}

/// Aggregation, containment, distribution systems and property sets.
fn relations(gen: &mut Gen, sp: &Spatial) {
    let Spatial {
        project,
        site,
        building,
        storey,
        ..
    } = *sp;
    let w = &mut gen.w;
    let g = w.guid();
    w.add(format!("IFCRELAGGREGATES({g},$,$,$,#{project},(#{site}))"));
    let g = w.guid();
    w.add(format!("IFCRELAGGREGATES({g},$,$,$,#{site},(#{building}))"));
    let g = w.guid();
    w.add(format!(
        "IFCRELAGGREGATES({g},$,$,$,#{building},(#{storey}))"
    ));
    let g = w.guid();
    w.add(format!(
        "IFCRELCONTAINEDINSPATIALSTRUCTURE({g},$,$,$,{},#{storey})",
        refs(&gen.products)
    ));
    for (name, kind, ids) in &gen.systems {
        let g = w.guid();
        let sid = w.add(format!(
            "IFCDISTRIBUTIONSYSTEM({g},$,{},$,$,$,.{kind}.)",
            s(name)
        ));
        let g = w.guid();
        w.add(format!(
            "IFCRELASSIGNSTOGROUP({g},$,$,$,{},$,#{sid})",
            refs(ids)
        ));
    }
    for (id, props) in &gen.psets {
        let mut pids = vec![];
        for (n, v) in props {
            pids.push(w.add(format!(
                "IFCPROPERTYSINGLEVALUE({},$,IFCPOSITIVELENGTHMEASURE({v}),$)",
                s(n)
            )));
        }
        let g = w.guid();
        let ps = w.add(format!(
            "IFCPROPERTYSET({g},$,'Pset_PipeSegmentTypeCommon',$,{})",
            refs(&pids)
        ));
        let g = w.guid();
        w.add(format!(
            "IFCRELDEFINESBYPROPERTIES({g},$,$,$,(#{id}),#{ps})"
        ));
    }
}

/// Scan positions: aisles between rack and equipment, mid-way, clear of obstacles.
fn scan_positions(p: &PlantParams, gen: &Gen, rack_len: f64) -> Vec<Position> {
    let (bay, rack_pitch) = (BAY, RACK_PITCH);
    let mut positions = vec![];
    let per_rack = (p.positions as usize).div_ceil(p.racks.max(1) as usize);
    'outer: for rk in 0..p.racks {
        let yc = rk as f64 * rack_pitch;
        for k in 0..per_rack {
            if positions.len() >= p.positions as usize {
                break 'outer;
            }
            let side = if k % 2 == 0 { -1.0 } else { 1.0 };
            let slots = per_rack.div_ceil(2).max(1);
            let xi = k / 2;
            let x = (xi as f64 + 0.5) * rack_len / slots as f64;
            let x = (x / bay).floor() * bay + 1.5;
            let mut cand = DVec3::new(x, yc + side * 5.5, 1.5);
            for _ in 0..20 {
                let blocked = gen.obstacles.iter().any(|(mn, mx)| {
                    cand.x > mn.x - 0.6
                        && cand.x < mx.x + 0.6
                        && cand.y > mn.y - 0.6
                        && cand.y < mx.y + 0.6
                        && mn.z < 2.0
                        && mx.z > 0.3
                });
                if !blocked {
                    break;
                }
                cand.x += 0.7;
            }
            positions.push(Position {
                name: format!("R{}-{}", rk + 1, k + 1),
                xyz: cand,
            });
        }
    }
    positions
}

/// Generates a plant.
pub fn generate(p: &PlantParams) -> Plant {
    let mut w = Writer::new(p.seed);
    let sp = spatial_structure(&mut w, p);
    let mut gen = Gen {
        w,
        rng: Rng::new(p.seed),
        site_pl: sp.storey_placement,
        products: vec![],
        counts: Default::default(),
        psets: vec![],
        systems: vec![],
        obstacles: vec![],
    };
    let rack_len = p.bays as f64 * BAY;
    ground_slab(&mut gen, p, rack_len);
    for rk in 0..p.racks {
        let rack = Rack {
            rk,
            yc: rk as f64 * RACK_PITCH,
            top: tier_z(p.tiers - 1),
            rack_len,
        };
        rack_steel(&mut gen, p, rack);
        rack_pipes(&mut gen, p, rack);
        rack_services(&mut gen, p, rack);
        rack_equipment(&mut gen, p, rack);
        rack_stair(&mut gen, rack);
    }
    relations(&mut gen, &sp);
    let (sin, cos) = p.heading_deg.to_radians().sin_cos();
    let moved = p.heading_deg != 0.0 || p.offset_m != [0.0, 0.0];
    let positions = scan_positions(p, &gen, rack_len)
        .into_iter()
        .map(|mut q| {
            if !moved {
                return q;
            }
            let (x, y) = (q.xyz.x, q.xyz.y);
            q.xyz.x = cos * x - sin * y + p.offset_m[0];
            q.xyz.y = sin * x + cos * y + p.offset_m[1];
            q
        })
        .collect();
    Plant {
        ifc: gen.w.finish("plant.ifc"),
        positions,
        counts: gen.counts,
    }
}

/// The survey TOML for a plant file.
pub fn survey_toml(plant: &Plant, ifc_file: &str, resolution: &str, seed: u64) -> String {
    let mut t = format!(
        "# Survey of a generated plant (bim2scan generate plant).\nseed = {seed}\nformat = \"las\"\nout = \"scans\"\n\n[scanner]\npreset = \"faro-focus-s150\"\nresolution = \"{resolution}\"\n\n[[model]]\npath = \"{ifc_file}\"\n"
    );
    for p in &plant.positions {
        t.push_str(&format!(
            "\n[[position]]\nname = \"{}\"\nxyz = [{:.3}, {:.3}, {:.3}]\n",
            p.name, p.xyz.x, p.xyz.y, p.xyz.z
        ));
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn deterministic_and_seed_dependent() {
        let a = generate(&PlantParams::for_size(Size::Small, 1));
        let b = generate(&PlantParams::for_size(Size::Small, 1));
        let c = generate(&PlantParams::for_size(Size::Small, 2));
        assert_eq!(a.ifc, b.ifc);
        assert_ne!(a.ifc, c.ifc);
        assert_eq!(a.positions.len(), 4);
        assert_eq!(
            generate(&PlantParams::for_size(Size::Paper, 1))
                .positions
                .len(),
            28
        );
    }
}
