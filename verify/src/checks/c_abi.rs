//! The C ABI of a module (the `extern "C"` wrappers of `cargo xtask gen --c-header`) against the
//! module's Rust API on the same inputs, bit for bit: the wrappers only move values between flat
//! arrays and the module's types, so any difference is a layout or a copying mistake.

use super::consistency::{bit_differences, row_name};
use super::row::{case_json, CheckRow, Tally};
use crate::model::{Input, Params, State};

/// One function's outputs through the C ABI and through the Rust API.
#[derive(Clone, Debug, PartialEq)]
pub struct AbiValues {
    /// The C function (`quadcable_links5_jacobians`, ...).
    pub function: String,
    /// What the C function wrote into arrays that were NaN before the call, in its slice layout.
    pub c_abi: Vec<f64>,
    /// What the Rust API returned for the same values, in the same layout.
    pub rust: Vec<f64>,
}

/// A module's C ABI beside its Rust API.
pub trait CAbiSubject {
    /// Number of links.
    fn links(&self) -> usize;
    /// The module's scalar type, `"f64"` or `"f32"`.
    fn scalar(&self) -> &'static str;
    /// Calls every `extern "C"` function of the module on the flat arrays of `(p, s, u)` (the
    /// layouts of [`crate::case::slice`], converted to the module's scalar) and the Rust API on
    /// the same values; an error when a C function returns anything but `QUADCABLE_OK`.
    fn call(&self, p: &Params, s: &State, u: &Input) -> Result<Vec<AbiValues>, String>;
}

/// The C ABI against the Rust API on `cases`: per case the number of output entries, over every
/// function, whose bits differ (tolerance 0), and every C function must return `QUADCABLE_OK`.
pub fn check_c_abi(subject: &dyn CAbiSubject, cases: &[(Params, State, Input)]) -> CheckRow {
    let mut tally = Tally::new();
    for (p, s, u) in cases {
        let values = match subject.call(p, s, u) {
            Ok(v) if !v.is_empty() => v,
            Ok(_) => {
                tally.error("the subject called no C function".to_string());
                continue;
            }
            Err(e) => {
                tally.error(format!("{e}; case {}", case_json(p, s, u)));
                continue;
            }
        };
        let mut bad = 0;
        let mut first = None;
        for v in &values {
            let diff = bit_differences(&v.c_abi, &v.rust);
            if let Some(&i) = diff.first() {
                first.get_or_insert_with(|| {
                    let show =
                        |x: &[f64]| x.get(i).map_or("missing".to_string(), |x| format!("{x:e}"));
                    format!(
                        "{}[{i}]: C {} vs Rust {}",
                        v.function,
                        show(&v.c_abi),
                        show(&v.rust)
                    )
                });
            }
            bad += diff.len();
        }
        tally.record(bad as f64, 0.0, || {
            format!(
                "{bad} entries differ in bits, first {}; case {}",
                first.unwrap_or_default(),
                case_json(p, s, u)
            )
        });
    }
    tally.row(
        &row_name("c_abi", subject.scalar()),
        subject.links(),
        0.0,
        "entries of every C function's outputs != Rust API in bits",
    )
}
