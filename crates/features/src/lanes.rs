//! Two f64 lanes in one SIMD register (SSE2, the x86-64 baseline; plain pairs elsewhere, with
//! the same results bit for bit), for kernels that run two query points at once: each lane
//! adds its terms in the same order as a scalar loop would.
//!
//! On x86-64 the methods carry `#[target_feature(enable = "sse2")]`, so the kernels using them
//! must too ([`kernel`] marks them), and calling a kernel needs `unsafe` with the reason that
//! SSE2 is part of every x86-64 CPU.

/// Marks a kernel function that uses [`F2`].
macro_rules! kernel {
    ($(#[$m:meta])* fn $($rest:tt)*) => {
        $(#[$m])*
        #[cfg_attr(target_arch = "x86_64", target_feature(enable = "sse2"))]
        fn $($rest)*
    };
}
pub(crate) use kernel;

#[cfg(target_arch = "x86_64")]
mod imp {
    use std::arch::x86_64::*;

    /// Two f64 lanes.
    #[derive(Clone, Copy)]
    pub struct F2(__m128d);

    impl F2 {
        #[inline]
        #[target_feature(enable = "sse2")]
        pub fn new(a: f64, b: f64) -> F2 {
            F2(_mm_set_pd(b, a))
        }
        #[inline]
        #[target_feature(enable = "sse2")]
        pub fn splat(v: f64) -> F2 {
            F2(_mm_set1_pd(v))
        }
        #[inline]
        #[target_feature(enable = "sse2")]
        pub fn add(self, o: F2) -> F2 {
            F2(_mm_add_pd(self.0, o.0))
        }
        #[inline]
        #[target_feature(enable = "sse2")]
        pub fn sub(self, o: F2) -> F2 {
            F2(_mm_sub_pd(self.0, o.0))
        }
        #[inline]
        #[target_feature(enable = "sse2")]
        pub fn mul(self, o: F2) -> F2 {
            F2(_mm_mul_pd(self.0, o.0))
        }
        /// 1.0 in each lane where `self` ≤ `limit`, else 0.0.
        #[inline]
        #[target_feature(enable = "sse2")]
        pub fn le_as_one(self, limit: F2) -> F2 {
            F2(_mm_and_pd(_mm_cmple_pd(self.0, limit.0), _mm_set1_pd(1.0)))
        }
        #[inline]
        #[target_feature(enable = "sse2")]
        pub fn to_array(self) -> [f64; 2] {
            [
                _mm_cvtsd_f64(self.0),
                _mm_cvtsd_f64(_mm_unpackhi_pd(self.0, self.0)),
            ]
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod imp {
    /// Two f64 lanes.
    #[derive(Clone, Copy)]
    pub struct F2([f64; 2]);

    impl F2 {
        #[inline(always)]
        pub fn new(a: f64, b: f64) -> F2 {
            F2([a, b])
        }
        #[inline(always)]
        pub fn splat(v: f64) -> F2 {
            F2([v, v])
        }
        #[inline(always)]
        pub fn add(self, o: F2) -> F2 {
            F2([self.0[0] + o.0[0], self.0[1] + o.0[1]])
        }
        #[inline(always)]
        pub fn sub(self, o: F2) -> F2 {
            F2([self.0[0] - o.0[0], self.0[1] - o.0[1]])
        }
        #[inline(always)]
        pub fn mul(self, o: F2) -> F2 {
            F2([self.0[0] * o.0[0], self.0[1] * o.0[1]])
        }
        /// 1.0 in each lane where `self` ≤ `limit`, else 0.0.
        #[inline(always)]
        pub fn le_as_one(self, limit: F2) -> F2 {
            F2([0, 1].map(|l| if self.0[l] <= limit.0[l] { 1.0 } else { 0.0 }))
        }
        #[inline(always)]
        pub fn to_array(self) -> [f64; 2] {
            self.0
        }
    }
}

pub use imp::F2;
