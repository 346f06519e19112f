//! The runtime's RKMK4 on `f64`, with the square root, sine and cosine of `runtime/f64.rs` (the
//! lane types and SIMD wrappers, which the step does not read, left out).

/// The scalar type.
pub type Real = f64;

/// Square root, as the emitted code calls it.
fn sqrt(x: Real) -> Real {
    libm::sqrt(x)
}

/// Sine, as the emitted code calls it.
fn sin(x: Real) -> Real {
    libm::sin(x)
}

/// Cosine, as the emitted code calls it.
fn cos(x: Real) -> Real {
    libm::cos(x)
}

#[allow(clippy::duplicate_mod, reason = "the runtime on each scalar type")]
#[allow(
    dead_code,
    reason = "the emitted modules' items, which the test does not call"
)]
#[path = "../../src/emit/runtime/rkmk.rs"]
pub mod rkmk;
