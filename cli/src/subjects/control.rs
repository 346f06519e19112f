//! The rows of the controller checks (`quadcable_verify::checks::check_control`): every `f64`
//! module and the committed `f32` one, each the generic subject of its functions
//! ([`super::Generated`], [`super::GeneratedF32`]).

use quadcable_verify::checks::{check_control, CheckRow};

/// Cases of the control check for `cases` cases of the dynamics: a quarter, at least 16.
pub fn control_case_count(cases: usize) -> usize {
    (cases / 4).max(16)
}

/// The control rows of `quadcable verify` for the compiled `f64` module of `n` links.
pub fn control_rows(n: usize, cases: usize, seed: u64) -> Vec<CheckRow> {
    check_control(&super::Generated { n }, control_case_count(cases), seed)
}

/// The control rows for the committed `f32` module (single-precision bounds).
pub fn control_rows_f32(cases: usize, seed: u64) -> Vec<CheckRow> {
    check_control(&super::GeneratedF32, control_case_count(cases), seed)
}
