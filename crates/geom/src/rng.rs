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
    /// Standard normal deviate (Box–Muller).
    #[inline]
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform(); // (0, 1]
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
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
    #[test]
    fn streams_differ() {
        let a = Rng::for_pulse(1, 0, 5).next_u64();
        assert_ne!(a, Rng::for_pulse(1, 0, 6).next_u64());
        assert_ne!(a, Rng::for_pulse(1, 1, 5).next_u64());
        assert_ne!(a, Rng::for_pulse(2, 0, 5).next_u64());
        assert_eq!(a, Rng::for_pulse(1, 0, 5).next_u64());
    }
}
