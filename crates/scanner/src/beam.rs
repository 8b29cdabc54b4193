//! The beam model: a Gaussian footprint sampled by sub-rays.

/// One sub-ray of the beam, in units of the 1/e beam radius.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SubRay {
    /// Offset across the beam, first axis.
    pub x: f64,
    /// Offset across the beam, second axis.
    pub y: f64,
    /// Energy weight (weights of a pattern sum to 1).
    pub weight: f64,
}

/// Sub-ray pattern: the central ray plus a sunflower (Vogel) spiral over a disc of 1.5 radii,
/// each weighted by the Gaussian profile exp(−r²) over its equal-area cell.
#[derive(Clone, Debug)]
pub struct BeamPattern {
    /// The sub-rays; index 0 is the central ray.
    pub rays: Vec<SubRay>,
    /// Indices of the sub-rays on the convex hull of the offsets (counter-clockwise). Every
    /// other sub-ray's hit on a plane lies inside the polygon of the hull rays' hits (the rays
    /// form a projective family), so when all hull rays hit one triangle, so do the others.
    pub hull: Vec<usize>,
}

impl BeamPattern {
    /// A pattern of `n ≥ 1` sub-rays.
    pub fn new(n: u32) -> Self {
        let n = n.max(1) as usize;
        let mut rays = vec![SubRay {
            x: 0.0,
            y: 0.0,
            weight: 1.0,
        }];
        if n > 1 {
            let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
            let m = (n - 1) as f64;
            for i in 1..n {
                let r = 1.5 * ((i as f64 - 0.5) / m).sqrt();
                let a = i as f64 * golden;
                rays.push(SubRay {
                    x: r * a.cos(),
                    y: r * a.sin(),
                    weight: (-r * r).exp(),
                });
            }
            // The central ray stands for the innermost cell.
            rays[0].weight = 1.0;
        }
        let sum: f64 = rays.iter().map(|r| r.weight).sum();
        for r in &mut rays {
            r.weight /= sum;
        }
        let hull = convex_hull(&rays);
        BeamPattern { rays, hull }
    }
}

/// Andrew's monotone chain over the offsets; collinear points are left out.
fn convex_hull(rays: &[SubRay]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..rays.len()).collect();
    if idx.len() <= 2 {
        return idx;
    }
    idx.sort_by(|&a, &b| {
        rays[a]
            .x
            .total_cmp(&rays[b].x)
            .then(rays[a].y.total_cmp(&rays[b].y))
    });
    let cross = |o: usize, a: usize, b: usize| {
        (rays[a].x - rays[o].x) * (rays[b].y - rays[o].y)
            - (rays[a].y - rays[o].y) * (rays[b].x - rays[o].x)
    };
    let mut h: Vec<usize> = Vec::with_capacity(2 * idx.len());
    for &p in idx.iter().chain(idx.iter().rev().skip(1)) {
        while h.len() >= 2 && cross(h[h.len() - 2], h[h.len() - 1], p) <= 0.0 {
            h.pop();
        }
        h.push(p);
    }
    h.pop();
    // The chain visits the lower then the upper hull; drop duplicates from the turn.
    let mut seen = std::collections::BTreeSet::new();
    h.retain(|i| seen.insert(*i));
    h
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn hull_contains_every_sub_ray() {
        for n in [1u32, 2, 3, 7, 19, 37] {
            let p = BeamPattern::new(n);
            assert!(!p.hull.is_empty());
            if n >= 7 {
                assert!(p.hull.len() < p.rays.len(), "{n}: hull {:?}", p.hull);
                assert!(!p.hull.contains(&0), "the central ray is inside");
            }
            let h = &p.hull;
            for (k, r) in p.rays.iter().enumerate() {
                if h.len() < 3 {
                    break;
                }
                for w in 0..h.len() {
                    let (a, b) = (&p.rays[h[w]], &p.rays[h[(w + 1) % h.len()]]);
                    let c = (b.x - a.x) * (r.y - a.y) - (b.y - a.y) * (r.x - a.x);
                    assert!(c >= -1e-12, "{n}: sub-ray {k} outside hull edge {w}");
                }
            }
        }
    }
    #[test]
    fn weights_sum_to_one_and_center_first() {
        for n in [1, 7, 19, 37] {
            let p = BeamPattern::new(n);
            assert_eq!(p.rays.len(), n as usize);
            assert_eq!((p.rays[0].x, p.rays[0].y), (0.0, 0.0));
            assert!((p.rays.iter().map(|r| r.weight).sum::<f64>() - 1.0).abs() < 1e-12);
            assert!(p
                .rays
                .iter()
                .all(|r| (r.x * r.x + r.y * r.y).sqrt() <= 1.5 + 1e-12));
        }
    }
}
