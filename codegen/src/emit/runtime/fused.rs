//! Fused multiply-adds on `Lanes` for the batch body of the entry points compiled with FMA
//! (x86-64): on two 256-bit registers (AVX2 and FMA) or on one 512-bit register (AVX-512F), each
//! rounded once. And `realign_frame`, which both entry points call.

use core::mem::transmute;

use super::arch::{fmadd256, fmadd512, fmsub256, fmsub512, fnmadd256, fnmadd512, M256, M512};
use super::{Lanes, Real, LANES};

/// Fused multiply-adds on [`Lanes`], for the batch body of the entry points compiled with FMA.
pub trait Fused {
    /// `a * b + c`, rounded once.
    ///
    /// # Safety
    /// The CPU must support the implementation's instructions.
    unsafe fn mul_add(a: Lanes, b: Lanes, c: Lanes) -> Lanes;

    /// `a * b - c`, rounded once.
    ///
    /// # Safety
    /// The CPU must support the implementation's instructions.
    #[allow(
        dead_code,
        reason = "a batch body calls it where a difference's left operand is a single-use product"
    )]
    unsafe fn mul_sub(a: Lanes, b: Lanes, c: Lanes) -> Lanes;

    /// `c - a * b`, rounded once.
    ///
    /// # Safety
    /// The CPU must support the implementation's instructions.
    unsafe fn neg_mul_add(a: Lanes, b: Lanes, c: Lanes) -> Lanes;
}

/// [`Fused`] on two 256-bit registers per [`Lanes`] (AVX2 and FMA).
pub struct Fma256;

/// The two 256-bit registers of a [`Lanes`].
type Regs256 = [M256; 2];

/// `f` on the low registers of `a`, `b` and `c`, and on their high registers.
#[inline(always)]
fn on_two_registers(a: Lanes, b: Lanes, c: Lanes, f: impl Fn(M256, M256, M256) -> M256) -> Lanes {
    // SAFETY: the transmutes are between types of one size with no invalid bit patterns.
    let ([a0, a1], [b0, b1], [c0, c1]) = unsafe {
        (
            transmute::<[Real; LANES], Regs256>(a.0),
            transmute::<[Real; LANES], Regs256>(b.0),
            transmute::<[Real; LANES], Regs256>(c.0),
        )
    };
    let r: Regs256 = [f(a0, b0, c0), f(a1, b1, c1)];
    // SAFETY: as above.
    Lanes(unsafe { transmute::<Regs256, [Real; LANES]>(r) })
}

impl Fused for Fma256 {
    /// Sound where the CPU has FMA.
    #[inline(always)]
    unsafe fn mul_add(a: Lanes, b: Lanes, c: Lanes) -> Lanes {
        // SAFETY: the caller guarantees FMA.
        on_two_registers(a, b, c, |a, b, c| unsafe { fmadd256(a, b, c) })
    }

    /// Sound where the CPU has FMA.
    #[inline(always)]
    unsafe fn mul_sub(a: Lanes, b: Lanes, c: Lanes) -> Lanes {
        // SAFETY: the caller guarantees FMA.
        on_two_registers(a, b, c, |a, b, c| unsafe { fmsub256(a, b, c) })
    }

    /// Sound where the CPU has FMA.
    #[inline(always)]
    unsafe fn neg_mul_add(a: Lanes, b: Lanes, c: Lanes) -> Lanes {
        // SAFETY: the caller guarantees FMA.
        on_two_registers(a, b, c, |a, b, c| unsafe { fnmadd256(a, b, c) })
    }
}

/// [`Fused`] on one 512-bit register per [`Lanes`] (AVX-512F).
pub struct Fma512;

/// `f` on the register of each of `a`, `b` and `c`.
#[inline(always)]
fn on_one_register(a: Lanes, b: Lanes, c: Lanes, f: impl Fn(M512, M512, M512) -> M512) -> Lanes {
    // SAFETY: the transmutes are between types of one size with no invalid bit patterns.
    let [a, b, c] = [a, b, c].map(|v| unsafe { transmute::<[Real; LANES], M512>(v.0) });
    // SAFETY: as above.
    Lanes(unsafe { transmute::<M512, [Real; LANES]>(f(a, b, c)) })
}

impl Fused for Fma512 {
    /// Sound where the CPU has AVX-512F.
    #[inline(always)]
    unsafe fn mul_add(a: Lanes, b: Lanes, c: Lanes) -> Lanes {
        // SAFETY: the caller guarantees AVX-512F.
        on_one_register(a, b, c, |a, b, c| unsafe { fmadd512(a, b, c) })
    }

    /// Sound where the CPU has AVX-512F.
    #[inline(always)]
    unsafe fn mul_sub(a: Lanes, b: Lanes, c: Lanes) -> Lanes {
        // SAFETY: the caller guarantees AVX-512F.
        on_one_register(a, b, c, |a, b, c| unsafe { fmsub512(a, b, c) })
    }

    /// Sound where the CPU has AVX-512F.
    #[inline(always)]
    unsafe fn neg_mul_add(a: Lanes, b: Lanes, c: Lanes) -> Lanes {
        // SAFETY: the caller guarantees AVX-512F.
        on_one_register(a, b, c, |a, b, c| unsafe { fnmadd512(a, b, c) })
    }
}

/// Makes the entry point it is inlined into realign its stack frame to 64 bytes, so that its
/// spilled vector registers never straddle a cache line: unaligned, the AVX2 batch took 76 to
/// 139 ns per call depending on the process (docs/performance.md).
#[inline(always)]
pub fn realign_frame() {
    #[repr(align(64))]
    #[allow(dead_code, reason = "only its alignment matters")]
    struct Line([u8; 64]);
    core::hint::black_box(&mut Line([0; 64]));
}
