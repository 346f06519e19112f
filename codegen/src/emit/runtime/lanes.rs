//! The lane types of the batch bodies: [`Lanes`], one `Real` per state of a batch, and [`Half`],
//! half of them. Their arithmetic is lane-wise and does the IEEE operations of the scalar code
//! lane by lane, so a batch gives the bits of the single-state entry points.

use super::{half_of, map_lanes, set_half_of, zip_lanes, Real, HALF, LANES};

/// One `Real` per state of a batch; arithmetic is lane-wise, so LLVM emits SIMD. On
/// x86-64 one cache line, aligned as one, so that no vector load or store of a batch field
/// splits across two lines (elsewhere the alignment of `Real`: a Cortex-M frame holding
/// a batch would have to be realigned).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
#[cfg_attr(target_arch = "x86_64", repr(align(64)))]
pub struct Lanes(pub [Real; LANES]);

impl Lanes {
    /// The same value in every lane.
    #[inline(always)]
    pub const fn splat(v: Real) -> Lanes {
        Lanes([v; LANES])
    }

    /// Lanes `H HALF .. (H + 1) HALF` (`H` = 0 or 1).
    #[inline(always)]
    pub fn half<const H: usize>(&self) -> Half {
        const { assert!(H < 2, "a batch has two halves") };
        Half(half_of::<H>(&self.0))
    }

    /// Overwrites lanes `H HALF .. (H + 1) HALF` (`H` = 0 or 1) with `v`.
    #[inline(always)]
    pub fn set_half<const H: usize>(&mut self, v: Half) {
        const { assert!(H < 2, "a batch has two halves") };
        set_half_of::<H>(&mut self.0, v.0);
    }
}

impl core::ops::Add for Lanes {
    type Output = Lanes;
    #[inline(always)]
    fn add(self, o: Lanes) -> Lanes {
        Lanes(zip_lanes(self.0, o.0, |a, b| a + b))
    }
}

impl core::ops::Sub for Lanes {
    type Output = Lanes;
    #[inline(always)]
    fn sub(self, o: Lanes) -> Lanes {
        Lanes(zip_lanes(self.0, o.0, |a, b| a - b))
    }
}

impl core::ops::Mul for Lanes {
    type Output = Lanes;
    #[inline(always)]
    fn mul(self, o: Lanes) -> Lanes {
        Lanes(zip_lanes(self.0, o.0, |a, b| a * b))
    }
}

impl core::ops::Div for Lanes {
    type Output = Lanes;
    #[inline(always)]
    fn div(self, o: Lanes) -> Lanes {
        Lanes(zip_lanes(self.0, o.0, |a, b| a / b))
    }
}

impl core::ops::Neg for Lanes {
    type Output = Lanes;
    #[inline(always)]
    fn neg(self) -> Lanes {
        Lanes(map_lanes(self.0, |a| -a))
    }
}

/// Half the lanes of a batch (`HALF` values, one AVX2 register), the unit of the default
/// entry point unless it is built for AVX-512.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Half(pub [Real; HALF]);

impl Half {
    /// The same value in every lane.
    #[inline(always)]
    pub const fn splat(v: Real) -> Half {
        Half([v; HALF])
    }
}

// `Half`'s arithmetic: on two SSE2 registers on x86-64 (the same IEEE operations as lane by lane,
// so the same bits, written as vector operations because LLVM's SLP vectorizer stops following
// long chains of scalar ones: the unfused batch body at n >= 16 stayed mostly scalar), lane by
// lane elsewhere.
#[cfg(target_arch = "x86_64")]
use super::sse2 as half_ops;
#[cfg(not(target_arch = "x86_64"))]
use portable as half_ops;

impl core::ops::Add for Half {
    type Output = Half;
    #[inline(always)]
    fn add(self, o: Half) -> Half {
        half_ops::add(self, o)
    }
}

impl core::ops::Sub for Half {
    type Output = Half;
    #[inline(always)]
    fn sub(self, o: Half) -> Half {
        half_ops::sub(self, o)
    }
}

impl core::ops::Mul for Half {
    type Output = Half;
    #[inline(always)]
    fn mul(self, o: Half) -> Half {
        half_ops::mul(self, o)
    }
}

impl core::ops::Div for Half {
    type Output = Half;
    #[inline(always)]
    fn div(self, o: Half) -> Half {
        half_ops::div(self, o)
    }
}

impl core::ops::Neg for Half {
    type Output = Half;
    #[inline(always)]
    fn neg(self) -> Half {
        half_ops::neg(self)
    }
}

/// `Half`'s arithmetic lane by lane: its form on every target but x86-64, compiled there too as
/// the reference its SSE2 form is tested against.
#[cfg_attr(target_arch = "x86_64", allow(dead_code))]
pub mod portable {
    use super::super::{map_half, zip_half};
    use super::Half;

    /// `a + b`.
    #[inline(always)]
    pub fn add(a: Half, b: Half) -> Half {
        Half(zip_half(a.0, b.0, |a, b| a + b))
    }

    /// `a - b`.
    #[inline(always)]
    pub fn sub(a: Half, b: Half) -> Half {
        Half(zip_half(a.0, b.0, |a, b| a - b))
    }

    /// `a * b`.
    #[inline(always)]
    pub fn mul(a: Half, b: Half) -> Half {
        Half(zip_half(a.0, b.0, |a, b| a * b))
    }

    /// `a / b`.
    #[inline(always)]
    pub fn div(a: Half, b: Half) -> Half {
        Half(zip_half(a.0, b.0, |a, b| a / b))
    }

    /// `-a`.
    #[inline(always)]
    pub fn neg(a: Half) -> Half {
        Half(map_half(a.0, |a| -a))
    }
}
