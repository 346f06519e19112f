//! The runtime of the `f64` modules: batches of 8 lanes (one AVX-512 register, two AVX2 ones),
//! halves of 4, and `Pair`s of two Jacobian columns.
//!
//! The files mounted here are written once for both scalar types: they name `Real`, the lane
//! counts, the lane-by-lane helpers and the x86-64 intrinsics through this file (`f32.rs` is its
//! twin on `f32`).

/// The scalar type.
pub type Real = f64;
/// Number of states the batch entry points evaluate at once.
pub const LANES: usize = 8;
/// Number of states in a [`Half`] of a batch.
pub const HALF: usize = 4;

/// Square root, as the emitted code calls it.
#[inline(always)]
fn sqrt(x: Real) -> Real {
    libm::sqrt(x)
}

// The flat map's loops over links and jet orders (the modules above
// `budget::UNROLLED_FLAT_MAP_MAX_LINKS` links).
#[allow(clippy::duplicate_mod, reason = "mounted once per scalar type")]
#[allow(dead_code, reason = "used by the modules with a rolled flat map only")]
#[path = "flat_jets.rs"]
pub mod flat_jets;

/// Sine, as the rolled step calls it.
#[inline(always)]
fn sin(x: Real) -> Real {
    libm::sin(x)
}

/// Cosine, as the rolled step calls it.
#[inline(always)]
fn cos(x: Real) -> Real {
    libm::cos(x)
}

// The step's loops over links (the modules above `budget::UNROLLED_STEP_MAX_LINKS` links).
#[allow(clippy::duplicate_mod, reason = "mounted once per scalar type")]
#[allow(dead_code, reason = "used by the modules with a rolled step only")]
#[path = "rkmk.rs"]
pub mod rkmk;

#[allow(clippy::duplicate_mod, reason = "mounted once per scalar type")]
#[path = "lanes.rs"]
pub mod lanes;
pub use lanes::{Half, Lanes};

#[cfg(target_arch = "x86_64")]
#[allow(clippy::duplicate_mod, reason = "mounted once per scalar type")]
#[path = "sse2.rs"]
mod sse2;

#[cfg(target_arch = "x86_64")]
#[allow(clippy::duplicate_mod, reason = "mounted once per scalar type")]
#[path = "fused.rs"]
mod fused;
#[cfg(target_arch = "x86_64")]
pub use fused::{realign_frame, Fma256, Fma512, Fused};

#[path = "pair.rs"]
pub mod pair;
pub use pair::Pair;

/// The x86-64 registers and intrinsics on [`Real`], named by what they do.
#[cfg(target_arch = "x86_64")]
mod arch {
    pub use core::arch::x86_64::{
        __m128d as M128, __m256d as M256, __m512d as M512, _mm256_fmadd_pd as fmadd256,
        _mm256_fmsub_pd as fmsub256, _mm256_fnmadd_pd as fnmadd256, _mm512_fmadd_pd as fmadd512,
        _mm512_fmsub_pd as fmsub512, _mm512_fnmadd_pd as fnmadd512, _mm_add_pd as add128,
        _mm_div_pd as div128, _mm_mul_pd as mul128, _mm_sub_pd as sub128,
    };
}

// The lane-by-lane helpers, with literal indices: no loop for LLVM to rotate and unroll (a batch
// body has thousands of operations), independent scalar operations for its vectorizer, and no
// index that could need a bounds check.

/// `[f(a[0], b[0]), .., f(a[LANES - 1], b[LANES - 1])]`.
#[inline(always)]
fn zip_lanes(a: [Real; LANES], b: [Real; LANES], f: impl Fn(Real, Real) -> Real) -> [Real; LANES] {
    [
        f(a[0], b[0]),
        f(a[1], b[1]),
        f(a[2], b[2]),
        f(a[3], b[3]),
        f(a[4], b[4]),
        f(a[5], b[5]),
        f(a[6], b[6]),
        f(a[7], b[7]),
    ]
}

/// `[f(a[0]), .., f(a[LANES - 1])]`.
#[inline(always)]
fn map_lanes(a: [Real; LANES], f: impl Fn(Real) -> Real) -> [Real; LANES] {
    [
        f(a[0]),
        f(a[1]),
        f(a[2]),
        f(a[3]),
        f(a[4]),
        f(a[5]),
        f(a[6]),
        f(a[7]),
    ]
}

/// `[f(a[0], b[0]), .., f(a[HALF - 1], b[HALF - 1])]` (`Half` lane by lane: all targets but
/// x86-64, and the tests of the SSE2 form there).
#[cfg_attr(target_arch = "x86_64", allow(dead_code))]
#[inline(always)]
fn zip_half(a: [Real; HALF], b: [Real; HALF], f: impl Fn(Real, Real) -> Real) -> [Real; HALF] {
    [f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2]), f(a[3], b[3])]
}

/// `[f(a[0]), .., f(a[HALF - 1])]` (as [`zip_half`]).
#[cfg_attr(target_arch = "x86_64", allow(dead_code))]
#[inline(always)]
fn map_half(a: [Real; HALF], f: impl Fn(Real) -> Real) -> [Real; HALF] {
    [f(a[0]), f(a[1]), f(a[2]), f(a[3])]
}

/// Lanes `H HALF .. (H + 1) HALF` of `a` (`H` = 0 or 1).
#[inline(always)]
fn half_of<const H: usize>(a: &[Real; LANES]) -> [Real; HALF] {
    if H == 0 {
        [a[0], a[1], a[2], a[3]]
    } else {
        [a[4], a[5], a[6], a[7]]
    }
}

/// Overwrites lanes `H HALF .. (H + 1) HALF` of `a` (`H` = 0 or 1) with `v`.
#[inline(always)]
fn set_half_of<const H: usize>(a: &mut [Real; LANES], v: [Real; HALF]) {
    if H == 0 {
        a[0] = v[0];
        a[1] = v[1];
        a[2] = v[2];
        a[3] = v[3];
    } else {
        a[4] = v[0];
        a[5] = v[1];
        a[6] = v[2];
        a[7] = v[3];
    }
}
