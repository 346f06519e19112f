//! Temporary hand-written shell: replaced by `cargo xtask gen`.
#![no_std]

/// Link counts that have a generated module.
pub const AVAILABLE_LINKS: &[usize] = &[];

/// Errors of the flat, link-count-dispatching entry points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FlatError {
    /// No generated module exists for this number of links.
    UnsupportedLinks(usize),
    /// A slice has the wrong length: (which argument, expected, got).
    BadLength(&'static str, usize, usize),
    /// The parameters are not physical (non-positive mass or length, J not SPD).
    InvalidParams,
}

/// Forward dynamics through flat slices, dispatched on `n` (layouts documented in the generated file).
pub fn forward_dynamics_flat(
    n: usize,
    _params: &[f64],
    _state: &[f64],
    _input: &[f64],
    _out: &mut [f64],
) -> Result<(), FlatError> {
    Err(FlatError::UnsupportedLinks(n))
}
