//! IFC 4.3 alignments: `IfcLinearPlacement` resolved by our own evaluation of the curve.
//!
//! A linear placement locates an element by distance along an alignment curve: an
//! `IfcCompositeCurve` of `IfcCurveSegment`s (lines, circles, clothoids) in plan, optionally
//! lifted by an `IfcGradientCurve` (the same segments in the distance-height plane). Each
//! segment carries its exact start `Placement` (location and direction of travel); the shape
//! of its `ParentCurve` from `SegmentStart` over `SegmentLength` (negative: travelled against
//! the curve's parameter) is attached there (ISO 10303-42 / IFC 4.3 `IfcCurveSegment`). The
//! kernel's own sampling drifts by metres along long railway alignments, so we evaluate the
//! placement here (closed forms for lines and circles, Gauss–Legendre quadrature for
//! clothoids) and write it as the placement's `CartesianPosition`, which the kernel then
//! uses as is. Anything we do not evaluate (other parent curves, parameter-valued distances,
//! cant) is left to the kernel.
//!
//! Frame at the point: x along the 3D tangent of the gradient curve, y horizontal to the
//! left, z = x × y; lateral offsets go left, vertical offsets up, longitudinal along the
//! plan tangent. An authored `Axis`/`RefDirection` replaces the frame's axes.

use super::ifc_rewrite::{coords, entity, is, real_tuple, ref_at, Rewrites};
use glam::{DVec2, DVec3};
use ifc_lite_core::{AttributeValue, EntityDecoder};
use rustc_hash::FxHashMap;
use std::fmt::Write;

/// Shape of a parent curve, evaluated relative to the segment's start frame.
#[derive(Clone, Copy, Debug)]
enum Parent {
    Line,
    Circle { radius: f64 },
    Clothoid { a: f64 },
}

/// One segment: start point and direction of travel, parent shape, start parameter and
/// signed length (both arc lengths).
#[derive(Clone, Copy, Debug)]
struct Segment {
    origin: DVec2,
    dir: DVec2,
    parent: Parent,
    start: f64,
    length: f64,
}

impl Segment {
    /// Point and unit travel tangent at arc length `u` (0 ..= |length|) from the start.
    fn eval(&self, u: f64) -> (DVec2, DVec2) {
        let sign = self.length.signum();
        let (p, t) = match self.parent {
            Parent::Line => (DVec2::new(u, 0.0), DVec2::X),
            Parent::Circle { radius } => {
                // Counter-clockwise along the parameter; travelled backwards it turns the
                // other way.
                let phi = u / radius;
                let (s, c) = phi.sin_cos();
                (
                    DVec2::new(radius * s, sign * radius * (1.0 - c)),
                    DVec2::new(c, sign * s),
                )
            }
            Parent::Clothoid { a } => {
                let s0 = self.start;
                let s1 = s0 + sign * u;
                let h0 = clothoid_heading(a, s0);
                let d = clothoid_chord(a, s0, s1);
                let h1 = clothoid_heading(a, s1);
                // Rotate into the start travel frame (heading h0, or h0 + pi backwards).
                let back = if sign < 0.0 {
                    std::f64::consts::PI
                } else {
                    0.0
                };
                let r = DVec2::from_angle(-(h0 + back));
                (r.rotate(d), r.rotate(DVec2::from_angle(h1 + back)))
            }
        };
        (
            self.origin + self.dir.rotate(p),
            self.dir.rotate(t).normalize(),
        )
    }
}

/// Heading of the clothoid with constant `a` at arc length `s` from its inflection point:
/// curvature s / a^2, turning left for a > 0 and right for a < 0.
fn clothoid_heading(a: f64, s: f64) -> f64 {
    a.signum() * s * s / (2.0 * a * a)
}

/// Chord of the clothoid from arc length `s0` to `s1`: the integral of (cos h, sin h) ds,
/// by 16-point Gauss–Legendre on pieces short enough for the heading to vary < 0.05 rad.
fn clothoid_chord(a: f64, s0: f64, s1: f64) -> DVec2 {
    const X: [f64; 8] = [
        0.0950125098376374,
        0.2816035507792589,
        0.4580167776572274,
        0.6178762444026438,
        0.755404408355003,
        0.8656312023878318,
        0.9445750230732326,
        0.9894009349916499,
    ];
    const W: [f64; 8] = [
        0.1894506104550685,
        0.1826034150449236,
        0.1691565193950025,
        0.1495959888165767,
        0.1246289712555339,
        0.0951585116824928,
        0.0622535239386479,
        0.0271524594117541,
    ];
    let smax = s0.abs().max(s1.abs());
    // dh/ds = s / a^2, so a piece of length l changes the heading by <= smax l / a^2.
    let pieces = ((s1 - s0).abs() * smax / (a * a) / 0.05)
        .ceil()
        .clamp(1.0, 100_000.0) as usize;
    let h = (s1 - s0) / pieces as f64;
    let mut sum = DVec2::ZERO;
    for k in 0..pieces {
        let mid = s0 + (k as f64 + 0.5) * h;
        for i in 0..8 {
            for x in [-X[i], X[i]] {
                let s = mid + 0.5 * h * x;
                sum += W[i] * DVec2::from_angle(clothoid_heading(a, s));
            }
        }
    }
    sum * (0.5 * h)
}

/// A chain of segments with the cumulative arc length at each segment's start.
#[derive(Debug)]
struct Chain {
    segments: Vec<Segment>,
    starts: Vec<f64>,
}

impl Chain {
    /// Reads the `IfcCurveSegment`s of a composite or gradient curve (attribute 0).
    fn read(dec: &mut EntityDecoder, curve: u32) -> Option<Chain> {
        let c = entity(dec, curve)?;
        let mut segments = vec![];
        for sid in c.get_refs(0)? {
            let s = entity(dec, sid)?;
            if !is(&s, "IfcCurveSegment") {
                return None;
            }
            let pl = entity(dec, ref_at(&s, 1)?)?;
            if !is(&pl, "IfcAxis2Placement2D") {
                return None;
            }
            let o = coords(dec, ref_at(&pl, 0)?)?;
            let dir = match ref_at(&pl, 1) {
                Some(r) => coords(dec, r)?.truncate().try_normalize()?,
                None => DVec2::X,
            };
            let start = length_measure(s.get(2)?)?;
            let length = length_measure(s.get(3)?)?;
            let pc = entity(dec, ref_at(&s, 4)?)?;
            let parent = if is(&pc, "IfcLine") {
                Parent::Line
            } else if is(&pc, "IfcCircle") {
                Parent::Circle {
                    radius: pc.get_float(1).filter(|r| *r > 0.0)?,
                }
            } else if is(&pc, "IfcClothoid") {
                Parent::Clothoid {
                    a: pc.get_float(1).filter(|a| a.is_finite() && *a != 0.0)?,
                }
            } else {
                return None;
            };
            segments.push(Segment {
                origin: o.truncate(),
                dir,
                parent,
                start,
                length,
            });
        }
        if segments.is_empty() {
            return None;
        }
        let mut starts = Vec::with_capacity(segments.len());
        let mut acc = 0.0;
        for s in &segments {
            starts.push(acc);
            acc += s.length.abs();
        }
        Some(Chain { segments, starts })
    }

    /// Point and tangent at arc length `d` along the chain (extrapolating past its ends
    /// along the first and last segments).
    fn at_length(&self, d: f64) -> (DVec2, DVec2) {
        // The last segment starting at or before d: a zero-length segment shares its start
        // with the next one, which is chosen.
        let k = self.starts.partition_point(|&s| s <= d).saturating_sub(1);
        let seg = &self.segments[k];
        seg.eval(d - self.starts[k])
    }

    /// Point and tangent where the chain reaches x = `x` (the distance coordinate of a
    /// gradient curve, whose segments are parametrised by arc length in the d–z plane).
    fn at_x(&self, x: f64) -> (DVec2, DVec2) {
        let k = self
            .segments
            .partition_point(|s| s.origin.x <= x)
            .saturating_sub(1);
        let seg = &self.segments[k];
        let mut u = (x - seg.origin.x) / seg.dir.x.max(1e-9);
        for _ in 0..8 {
            let (p, t) = seg.eval(u);
            let step = (x - p.x) / t.x.max(1e-9);
            u += step;
            if step.abs() < 1e-10 {
                break;
            }
        }
        seg.eval(u)
    }
}

/// An alignment: plan chain and optional gradient chain.
#[derive(Debug)]
struct Alignment {
    plan: Chain,
    gradient: Option<Chain>,
}

fn length_measure(v: &AttributeValue) -> Option<f64> {
    match v {
        AttributeValue::Typed { name, value } if name.eq_ignore_ascii_case("IFCLENGTHMEASURE") => {
            value.as_float()
        }
        AttributeValue::Float(_) | AttributeValue::Integer(_) => v.as_float(),
        _ => None,
    }
    .filter(|x| x.is_finite())
}

/// Resolves `IfcLinearPlacement`s; caches the curves they share.
#[derive(Default)]
pub(crate) struct LinearPlacements {
    curves: FxHashMap<u32, Option<Alignment>>,
}

impl LinearPlacements {
    fn alignment(&mut self, dec: &mut EntityDecoder, curve: u32) -> Option<&Alignment> {
        self.curves
            .entry(curve)
            .or_insert_with(|| {
                let c = entity(dec, curve)?;
                if is(&c, "IfcGradientCurve") {
                    Some(Alignment {
                        plan: Chain::read(dec, ref_at(&c, 2)?)?,
                        gradient: Some(Chain::read(dec, curve)?),
                    })
                } else if is(&c, "IfcCompositeCurve") {
                    Some(Alignment {
                        plan: Chain::read(dec, curve)?,
                        gradient: None,
                    })
                } else {
                    None
                }
            })
            .as_ref()
    }

    /// Writes the evaluated frame into the `IfcLinearPlacement` `id` as its
    /// `CartesianPosition`. Returns whether it did.
    pub(crate) fn rewrite(&mut self, dec: &mut EntityDecoder, id: u32, rw: &mut Rewrites) -> bool {
        let Some((relto, rel, origin, x, z)) = self.frame(dec, id) else {
            return false;
        };
        let (a, p, zd, xd) = (rw.fresh(), rw.fresh(), rw.fresh(), rw.fresh());
        let mut s = String::new();
        let relto = relto.map_or("$".to_string(), |r| format!("#{r}"));
        let _ = write!(s, "#{id}=IFCLINEARPLACEMENT({relto},#{rel},#{a});\n#{a}=IFCAXIS2PLACEMENT3D(#{p},#{zd},#{xd});\n");
        let triple = |s: &mut String, head: &str, v: DVec3| {
            s.push_str(head);
            s.push('(');
            real_tuple(s, v);
            s.push_str(");\n");
        };
        triple(&mut s, &format!("#{p}=IFCCARTESIANPOINT"), origin);
        triple(&mut s, &format!("#{zd}=IFCDIRECTION"), z);
        triple(&mut s, &format!("#{xd}=IFCDIRECTION"), x);
        rw.replace(id, s);
        true
    }

    /// (PlacementRelTo, RelativePlacement, origin, x axis, z axis) of a linear placement.
    #[allow(clippy::type_complexity)]
    fn frame(
        &mut self,
        dec: &mut EntityDecoder,
        id: u32,
    ) -> Option<(Option<u32>, u32, DVec3, DVec3, DVec3)> {
        let lp = entity(dec, id)?;
        if !is(&lp, "IfcLinearPlacement") || lp.get(2).is_some_and(|a| !a.is_null()) {
            return None;
        }
        let relto = ref_at(&lp, 0);
        let rel_id = ref_at(&lp, 1)?;
        let rel = entity(dec, rel_id)?;
        if !is(&rel, "IfcAxis2PlacementLinear") {
            return None;
        }
        let loc = entity(dec, ref_at(&rel, 0)?)?;
        if !is(&loc, "IfcPointByDistanceExpression") {
            return None;
        }
        let along = length_measure(loc.get(0)?)?;
        let off = |i: usize| loc.get(i).and_then(AttributeValue::as_float).unwrap_or(0.0);
        let (lateral, vertical, longitudinal) = (off(1), off(2), off(3));
        // Authored axes; a zero one makes the placement the kernel's.
        let mut axis_at = |i: usize| match ref_at(&rel, i) {
            Some(r) => coords(dec, r)?.try_normalize().map(Some),
            None => Some(None),
        };
        let axis = axis_at(1)?;
        let refdir = axis_at(2)?;
        let al = self.alignment(dec, ref_at(&loc, 4)?)?;
        let d = along + longitudinal;
        let (p, t) = al.plan.at_length(d);
        let (z, slope) = match &al.gradient {
            Some(g) => {
                let (q, tg) = g.at_x(d);
                (q.y, tg.y / tg.x)
            }
            None => (0.0, 0.0),
        };
        let left = DVec3::new(-t.y, t.x, 0.0);
        let origin = DVec3::new(p.x, p.y, z) + left * lateral + DVec3::Z * vertical;
        let tangent = DVec3::new(t.x, t.y, slope).normalize();
        let (x, zaxis) = match (axis, refdir) {
            // The curve's frame, or an authored x axis kept exact (its slope tilts z).
            (None, r) => {
                let x = r.unwrap_or(tangent);
                let y = DVec3::Z.cross(x).try_normalize()?;
                (x, x.cross(y))
            }
            (Some(za), r) => {
                let xr = r.unwrap_or(tangent);
                let x = (xr - za * xr.dot(za)).try_normalize()?;
                (x, za)
            }
        };
        (origin.is_finite() && x.is_finite() && zaxis.is_finite())
            .then_some((relto, rel_id, origin, x, zaxis))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clothoid_chord_matches_the_fresnel_series() {
        // x(L) = L - L^5 / (40 A^4) + L^9 / (3456 A^8) - ..., y(L) = L^3 / (6 A^2) - ...
        let (a, l) = (155.708959279805_f64, 84.185_f64);
        let c = clothoid_chord(a, 0.0, l);
        let x = l - l.powi(5) / (40.0 * a.powi(4)) + l.powi(9) / (3456.0 * a.powi(8))
            - l.powi(13) / (599040.0 * a.powi(12));
        let y = l.powi(3) / (6.0 * a.powi(2)) - l.powi(7) / (336.0 * a.powi(6))
            + l.powi(11) / (42240.0 * a.powi(10))
            - l.powi(15) / (9676800.0 * a.powi(14));
        assert!(
            (c.x - x).abs() < 1e-9 && (c.y - y).abs() < 1e-9,
            "{c:?} vs {x} {y}"
        );
        // Negative constant mirrors; the reversed interval negates.
        let m = clothoid_chord(-a, 0.0, l);
        assert!((m.x - x).abs() < 1e-9 && (m.y + y).abs() < 1e-9);
        let r = clothoid_chord(a, l, 0.0);
        assert!((r + c).length() < 1e-12);
    }

    #[test]
    fn circle_segments_turn_with_the_sign_of_their_length() {
        let seg = |length: f64| Segment {
            origin: DVec2::new(10.0, 5.0),
            dir: DVec2::Y,
            parent: Parent::Circle { radius: 100.0 },
            start: 3.0,
            length,
        };
        // A quarter turn heading +y, counter-clockwise: ends at (-100, 100) from the start.
        let q = std::f64::consts::FRAC_PI_2 * 100.0;
        let (p, t) = seg(q).eval(q);
        assert!(
            p.abs_diff_eq(DVec2::new(10.0 - 100.0, 105.0), 1e-9),
            "{p:?}"
        );
        assert!(t.abs_diff_eq(-DVec2::X, 1e-12));
        let (p, t) = seg(-q).eval(q);
        assert!(p.abs_diff_eq(DVec2::new(110.0, 105.0), 1e-9), "{p:?}");
        assert!(t.abs_diff_eq(DVec2::X, 1e-12));
    }

    #[test]
    fn clothoid_segment_ends_with_the_curvature_of_the_next_circle() {
        // A spiral from the tangent (s = 0) to s = L: its end heading is L^2 / (2 A^2) and the
        // chord rotates into the placement frame; travelled backwards from s = L down to 0
        // it starts on the circle and ends straight, mirrored.
        let (a, l) = (200.0_f64, 80.0_f64);
        let seg = Segment {
            origin: DVec2::ZERO,
            dir: DVec2::X,
            parent: Parent::Clothoid { a },
            start: 0.0,
            length: l,
        };
        let (p, t) = seg.eval(l);
        let h = l * l / (2.0 * a * a);
        assert!((t.to_angle() - h).abs() < 1e-12);
        assert!(p.abs_diff_eq(clothoid_chord(a, 0.0, l), 1e-12));
        let back = Segment {
            start: l,
            length: -l,
            ..seg
        };
        let (_, t) = back.eval(l);
        // Heading change along the reversed spiral is again h, turning the other way.
        assert!((t.to_angle() + h).abs() < 1e-12, "{}", t.to_angle());
    }
}
