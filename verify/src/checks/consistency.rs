//! What the checks of a module's entry points against one another share
//! ([`super::nonzeros`]: `jacobians_nonzeros` against `jacobians`; [`super::batch`]: the batch
//! against the single state; [`super::c_abi`]: the C ABI against the Rust API): the comparison bit
//! for bit, the names of their rows, and the row of a check that cannot run on this machine.
//!
//! A skipped row is `passed` (nothing was found wrong) with no case, its `metric` says why
//! (`"skipped: CPU lacks avx512f"`), and `failure` is `None`. [`is_skipped`] tells it from a pass:
//! a row built by a tally never passes without a case, so the encoding is unambiguous, and the
//! table and the verdict count skipped rows apart.

use super::row::CheckRow;

/// The name of a row: `function` for an `f64` module, `function (f32)` for an `f32` one.
pub fn row_name(function: &str, scalar: &str) -> String {
    if scalar == "f64" {
        function.to_string()
    } else {
        format!("{function} ({scalar})")
    }
}

/// The indices where `got` and `want` differ in bits (a NaN equals only the same NaN), over the
/// shorter of the two, plus the excess of the longer one.
pub fn bit_differences(got: &[f64], want: &[f64]) -> Vec<usize> {
    let mut out: Vec<usize> = got
        .iter()
        .zip(want)
        .enumerate()
        .filter(|(_, (a, b))| a.to_bits() != b.to_bits())
        .map(|(i, _)| i)
        .collect();
    out.extend(got.len().min(want.len())..got.len().max(want.len()));
    out
}

/// The row of a check that cannot run here (say, an AVX-512 entry point on a CPU without
/// AVX-512F): no case, `metric` the reason (`"skipped: CPU lacks avx512f"`).
pub fn skipped_row(function: String, n: usize, tolerance: f64, reason: &'static str) -> CheckRow {
    CheckRow {
        function,
        n,
        cases: 0,
        max_error: 0.0,
        median_error: 0.0,
        tolerance,
        metric: reason,
        passed: true,
        failure: None,
    }
}

/// Whether `row` is the row of a check that did not run ([`skipped_row`]): neither a pass nor a
/// failure.
pub fn is_skipped(row: &CheckRow) -> bool {
    row.passed && row.cases == 0
}
