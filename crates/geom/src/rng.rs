/// SplitMix64 finaliser: a fast, well-mixing 64-bit hash.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A small deterministic random number generator (xoshiro256++), seeded per pulse.
///
/// `Rng::for_pulse(seed, station, pulse)` gives an independent stream for every pulse, so
/// results never depend on how pulses are distributed over threads. The algorithm is
/// implemented here (not taken from a crate) so that outputs stay byte-identical across
/// dependency upgrades.
#[derive(Clone, Debug)]
pub struct Rng {
    s: [u64; 4],
}

impl Rng {
    /// A generator from a 64-bit seed.
    pub fn new(seed: u64) -> Self {
        let mut z = seed;
        let mut s = [0u64; 4];
        for v in &mut s {
            z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
            *v = mix64(z);
        }
        Rng { s }
    }
    /// The stream of one pulse of one station.
    pub fn for_pulse(seed: u64, station: u32, pulse: u64) -> Self {
        Rng::new(mix64(
            seed ^ mix64(((station as u64) << 40) ^ pulse ^ 0xA076_1D64_78BD_642F),
        ))
    }
    /// Next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = (s[0].wrapping_add(s[3])).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }
    /// Uniform in [0, 1).
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Uniform in (0, 1): never 0, so its logarithm is finite.
    #[inline]
    fn open_uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
    }
    /// Standard normal deviate: the ziggurat method of Marsaglia & Tsang in Doornik's
    /// formulation (128 layers; one 64-bit draw and a table look-up for 98.8 % of the
    /// deviates, no transcendental function).
    #[inline]
    pub fn normal(&mut self) -> f64 {
        let z = zig_tables();
        loop {
            let b = self.next_u64();
            // 53 high bits: u in (-1, 1); the 7 lowest (unused by u): the layer.
            let u = 2.0 * ((b >> 11) as f64 * (1.0 / (1u64 << 53) as f64)) - 1.0;
            let i = (b & 0x7F) as usize;
            if u.abs() < z.r[i] {
                return u * z.x[i];
            }
            if i == 0 {
                // The base layer's part beyond R: the tail (Marsaglia 1964).
                loop {
                    let x = self.open_uniform().ln() / ZIG_R;
                    let y = self.open_uniform().ln();
                    if -2.0 * y >= x * x {
                        return if u < 0.0 { x - ZIG_R } else { ZIG_R - x };
                    }
                }
            }
            // A wedge: accept under the density.
            let x = u * z.x[i];
            let f0 = (-0.5 * (z.x[i] * z.x[i] - x * x)).exp();
            let f1 = (-0.5 * (z.x[i + 1] * z.x[i + 1] - x * x)).exp();
            if f1 + self.uniform() * (f0 - f1) < 1.0 {
                return x;
            }
        }
    }
}

/// Start of the normal ziggurat's tail (128 layers).
const ZIG_R: f64 = 3.442_619_855_899;
/// Area of each of its layers.
const ZIG_V: f64 = 9.912_563_035_262_17e-3;

/// Layer edges `x` and ratios `r[i] = x[i+1] / x[i]` of the normal ziggurat.
struct Zig {
    x: [f64; 129],
    r: [f64; 128],
}

fn zig_tables() -> &'static Zig {
    static T: std::sync::OnceLock<Zig> = std::sync::OnceLock::new();
    T.get_or_init(|| {
        let mut x = [0.0f64; 129];
        let mut f = (-0.5 * ZIG_R * ZIG_R).exp();
        x[0] = ZIG_V / f; // the base layer as a rectangle of area V
        x[1] = ZIG_R;
        for i in 2..128 {
            x[i] = (-2.0 * (ZIG_V / x[i - 1] + f).ln()).sqrt();
            f = (-0.5 * x[i] * x[i]).exp();
        }
        x[128] = 0.0;
        let mut r = [0.0f64; 128];
        for i in 0..128 {
            r[i] = x[i + 1] / x[i];
        }
        Zig { x, r }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn normal_moments() {
        let mut r = Rng::new(7);
        let n = 200_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let x = r.normal();
            s += x;
            s2 += x * x;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "{mean}");
        assert!((var - 1.0).abs() < 0.02, "{var}");
    }
    /// The ziggurat's deviates follow Φ: two-sided tail shares at 0.5…4 σ (the last two in
    /// the tail layer beyond R = 3.44) against erfc, within 5 binomial standard errors.
    #[test]
    fn normal_follows_the_gaussian_tails() {
        let mut r = Rng::new(11);
        let n = 4_000_000usize;
        // P(|X| > k) = erfc(k/√2), tabulated.
        let want = [
            (0.5, 0.617_075_077_5),
            (1.0, 0.317_310_507_9),
            (2.0, 0.045_500_263_9),
            (3.0, 0.002_699_796_1),
            (3.5, 0.000_465_258_4),
            (4.0, 0.000_063_342_5),
        ];
        let mut above = [0usize; 6];
        let mut neg = 0usize;
        for _ in 0..n {
            let x = r.normal();
            neg += (x < 0.0) as usize;
            for (c, (k, _)) in above.iter_mut().zip(want) {
                *c += (x.abs() > k) as usize;
            }
        }
        for (c, (k, p)) in above.iter().zip(want) {
            let se = (p * (1.0 - p) / n as f64).sqrt();
            let got = *c as f64 / n as f64;
            assert!((got - p).abs() < 5.0 * se, "P(|X|>{k}) = {got}, want {p}");
        }
        let half = neg as f64 / n as f64;
        assert!(
            (half - 0.5).abs() < 5.0 * (0.25 / n as f64).sqrt(),
            "{half}"
        );
    }
    #[test]
    fn streams_differ() {
        let a = Rng::for_pulse(1, 0, 5).next_u64();
        assert_ne!(a, Rng::for_pulse(1, 0, 6).next_u64());
        assert_ne!(a, Rng::for_pulse(1, 1, 5).next_u64());
        assert_ne!(a, Rng::for_pulse(2, 0, 5).next_u64());
        assert_eq!(a, Rng::for_pulse(1, 0, 5).next_u64());
    }
}
