//! [`Pair`], the value type of the paired Jacobian columns of the `f64` modules: one SSE2 register
//! on x86-64 (every x86-64 CPU has SSE2), two `f64` lane by lane elsewhere. Bit-identical to the
//! scalar code either way: the same IEEE operations, and negation flips the sign bit as `-x` does.

use super::Real;

#[cfg(not(target_arch = "x86_64"))]
use portable as repr;
#[cfg(target_arch = "x86_64")]
use sse2 as repr;

/// Two neighbouring Jacobian columns computed at once.
#[derive(Clone, Copy)]
pub struct Pair(repr::Repr);

impl Pair {
    /// `(a, b)`: `a` for the first column, `b` for the second.
    #[inline(always)]
    pub fn new(a: Real, b: Real) -> Pair {
        Pair(repr::new(a, b))
    }

    /// The same value in both lanes.
    #[inline(always)]
    pub fn splat(v: Real) -> Pair {
        Pair(repr::splat(v))
    }

    /// Writes the lanes to `row[c]` and `row[c + 1]`.
    #[inline(always)]
    pub fn store<const N: usize>(self, row: &mut [Real; N], c: usize) {
        let [a, b] = repr::lanes(self.0);
        row[c] = a;
        row[c + 1] = b;
    }
}

impl core::ops::Add for Pair {
    type Output = Pair;
    #[inline(always)]
    fn add(self, o: Pair) -> Pair {
        Pair(repr::add(self.0, o.0))
    }
}

impl core::ops::Sub for Pair {
    type Output = Pair;
    #[inline(always)]
    fn sub(self, o: Pair) -> Pair {
        Pair(repr::sub(self.0, o.0))
    }
}

impl core::ops::Mul for Pair {
    type Output = Pair;
    #[inline(always)]
    fn mul(self, o: Pair) -> Pair {
        Pair(repr::mul(self.0, o.0))
    }
}

impl core::ops::Div for Pair {
    type Output = Pair;
    #[inline(always)]
    fn div(self, o: Pair) -> Pair {
        Pair(repr::div(self.0, o.0))
    }
}

impl core::ops::Neg for Pair {
    type Output = Pair;
    #[inline(always)]
    fn neg(self) -> Pair {
        Pair(repr::neg(self.0))
    }
}

/// A pair in one SSE2 register. Safety of the `unsafe` blocks: they call SSE2 intrinsics, part of
/// the x86-64 baseline, and `lanes` writes two `f64` into `[f64; 2]`.
#[cfg(target_arch = "x86_64")]
pub mod sse2 {
    use core::arch::x86_64::{
        __m128d, _mm_add_pd, _mm_div_pd, _mm_mul_pd, _mm_set1_pd, _mm_set_pd, _mm_storeu_pd,
        _mm_sub_pd, _mm_xor_pd,
    };

    use super::Real;

    /// The register.
    pub type Repr = __m128d;

    /// `(a, b)`.
    #[inline(always)]
    pub fn new(a: Real, b: Real) -> Repr {
        // SAFETY: SSE2 is part of the x86-64 baseline.
        unsafe { _mm_set_pd(b, a) }
    }

    /// `(v, v)`.
    #[inline(always)]
    pub fn splat(v: Real) -> Repr {
        // SAFETY: SSE2 is part of the x86-64 baseline.
        unsafe { _mm_set1_pd(v) }
    }

    /// The two lanes, first column first.
    #[inline(always)]
    pub fn lanes(p: Repr) -> [Real; 2] {
        let mut v = [0.0; 2];
        // SAFETY: SSE2 is part of the x86-64 baseline; `v` has room for two `f64`.
        unsafe { _mm_storeu_pd(v.as_mut_ptr(), p) };
        v
    }

    /// `a + b`.
    #[inline(always)]
    pub fn add(a: Repr, b: Repr) -> Repr {
        // SAFETY: SSE2 is part of the x86-64 baseline.
        unsafe { _mm_add_pd(a, b) }
    }

    /// `a - b`.
    #[inline(always)]
    pub fn sub(a: Repr, b: Repr) -> Repr {
        // SAFETY: SSE2 is part of the x86-64 baseline.
        unsafe { _mm_sub_pd(a, b) }
    }

    /// `a * b`.
    #[inline(always)]
    pub fn mul(a: Repr, b: Repr) -> Repr {
        // SAFETY: SSE2 is part of the x86-64 baseline.
        unsafe { _mm_mul_pd(a, b) }
    }

    /// `a / b`.
    #[inline(always)]
    pub fn div(a: Repr, b: Repr) -> Repr {
        // SAFETY: SSE2 is part of the x86-64 baseline.
        unsafe { _mm_div_pd(a, b) }
    }

    /// `-a`: the sign bits flipped.
    #[inline(always)]
    pub fn neg(a: Repr) -> Repr {
        // SAFETY: SSE2 is part of the x86-64 baseline.
        unsafe { _mm_xor_pd(a, _mm_set1_pd(-0.0)) }
    }
}

/// A pair as two `f64`, lane by lane: the form on every target but x86-64, compiled there too as
/// the reference its SSE2 form is tested against.
#[cfg_attr(target_arch = "x86_64", allow(dead_code))]
pub mod portable {
    use super::Real;

    /// The lanes.
    pub type Repr = [Real; 2];

    /// `(a, b)`.
    #[inline(always)]
    pub fn new(a: Real, b: Real) -> Repr {
        [a, b]
    }

    /// `(v, v)`.
    #[inline(always)]
    pub fn splat(v: Real) -> Repr {
        [v; 2]
    }

    /// The two lanes, first column first.
    #[inline(always)]
    pub fn lanes(p: Repr) -> [Real; 2] {
        p
    }

    /// `a + b`.
    #[inline(always)]
    pub fn add(a: Repr, b: Repr) -> Repr {
        [a[0] + b[0], a[1] + b[1]]
    }

    /// `a - b`.
    #[inline(always)]
    pub fn sub(a: Repr, b: Repr) -> Repr {
        [a[0] - b[0], a[1] - b[1]]
    }

    /// `a * b`.
    #[inline(always)]
    pub fn mul(a: Repr, b: Repr) -> Repr {
        [a[0] * b[0], a[1] * b[1]]
    }

    /// `a / b`.
    #[inline(always)]
    pub fn div(a: Repr, b: Repr) -> Repr {
        [a[0] / b[0], a[1] / b[1]]
    }

    /// `-a`.
    #[inline(always)]
    pub fn neg(a: Repr) -> Repr {
        [-a[0], -a[1]]
    }
}
