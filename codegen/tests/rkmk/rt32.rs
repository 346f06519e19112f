//! The runtime's RKMK4 on `f32`, with the square root, sine and cosine of `runtime/f32.rs` (the
//! lane types and SIMD wrappers, which the step does not read, left out).

/// The scalar type.
pub type Real = f32;

/// Square root, as the emitted code calls it.
fn sqrt(x: Real) -> Real {
    libm::sqrtf(x)
}

/// Sine, as the emitted code calls it.
fn sin(x: Real) -> Real {
    libm::sinf(x)
}

/// Cosine, as the emitted code calls it.
fn cos(x: Real) -> Real {
    libm::cosf(x)
}

#[allow(clippy::duplicate_mod, reason = "the runtime on each scalar type")]
#[allow(
    dead_code,
    reason = "the emitted modules' items, which the test does not call"
)]
#[path = "../../src/emit/runtime/rkmk.rs"]
pub mod rkmk;
