//! `Half`'s arithmetic on x86-64: each `Half` on two SSE2 registers, with the IEEE operations of the
//! lane-by-lane form (`lanes::portable`), so with its bits. SSE2 is part of the x86-64 baseline:
//! every x86-64 CPU has these instructions.

use core::mem::transmute;

use super::arch::{add128, div128, mul128, sub128, M128};
use super::{Half, Real, HALF};

/// The two SSE2 registers of a [`Half`].
type Regs = [M128; 2];

/// `f` on the low registers of `a` and `b`, and on their high registers.
#[inline(always)]
fn on_two_registers(a: Half, b: Half, f: impl Fn(M128, M128) -> M128) -> Half {
    // SAFETY: the transmutes are between types of one size with no invalid bit patterns.
    let ([a0, a1], [b0, b1]) = unsafe {
        (
            transmute::<[Real; HALF], Regs>(a.0),
            transmute::<[Real; HALF], Regs>(b.0),
        )
    };
    let r: Regs = [f(a0, b0), f(a1, b1)];
    // SAFETY: as above.
    Half(unsafe { transmute::<Regs, [Real; HALF]>(r) })
}

/// `a + b`.
#[inline(always)]
pub fn add(a: Half, b: Half) -> Half {
    // SAFETY: SSE2 is part of the x86-64 baseline.
    on_two_registers(a, b, |a, b| unsafe { add128(a, b) })
}

/// `a - b`.
#[inline(always)]
pub fn sub(a: Half, b: Half) -> Half {
    // SAFETY: SSE2 is part of the x86-64 baseline.
    on_two_registers(a, b, |a, b| unsafe { sub128(a, b) })
}

/// `a * b`.
#[inline(always)]
pub fn mul(a: Half, b: Half) -> Half {
    // SAFETY: SSE2 is part of the x86-64 baseline.
    on_two_registers(a, b, |a, b| unsafe { mul128(a, b) })
}

/// `a / b`.
#[inline(always)]
pub fn div(a: Half, b: Half) -> Half {
    // SAFETY: SSE2 is part of the x86-64 baseline.
    on_two_registers(a, b, |a, b| unsafe { div128(a, b) })
}

/// `-a` (a sign flip, as on scalars).
#[inline(always)]
pub fn neg(a: Half) -> Half {
    Half(a.0.map(|v| -v))
}
