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
        BeamPattern { rays }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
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
