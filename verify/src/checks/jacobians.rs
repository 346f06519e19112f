//! Tangent-space Jacobians and the linearization against numerical derivatives of the reference
//! through the chart.

use super::row::{case_json, CheckRow, Tally};
use super::subject::{natural_scales, Subject};
use crate::case::slice::slice_out;
use crate::chart::ChartError;
use crate::dense;
use crate::hp;
use crate::model::{Accel, Input, Params, State};
use crate::numdiff::{self, NumJacobian, Options};

/// The difference `|gen - num|` [`check_jacobians`] allows at entry `(r, c)`:
/// `8 est + rel (|num| + row scale)`.
pub fn allowed(num: &NumJacobian, r: usize, c: usize, scale: f64, rel: f64) -> f64 {
    8.0 * num.error[(r, c)] + rel * (num.value[(r, c)].abs() + scale)
}

/// Largest `|gen - num| / (8 err + rel (|num| + row scale))` over the matrix, with its entry.
fn normalized(gen: &[f64], num: &NumJacobian, scales: &[f64], rel: f64) -> (f64, usize, usize) {
    let cols = num.value.ncols();
    let mut worst = (0.0, 0, 0);
    for r in 0..num.value.nrows() {
        for c in 0..cols {
            let (g, v) = (gen[r * cols + c], num.value[(r, c)]);
            let x = (g - v).abs() / allowed(num, r, c, scales[r], rel);
            if x.is_nan() || x > worst.0 {
                worst = (x, r, c);
            }
        }
    }
    worst
}

/// Richardson central differences of the dense reference through the chart, with their error
/// estimates (output floors at the natural scales): the reference of [`check_jacobians`].
pub fn dense_differences(
    p: &Params,
    s: &State,
    u: &Input,
) -> Result<(NumJacobian, NumJacobian), ChartError> {
    let opts = Options {
        output_floor: natural_scales(p),
        ..Options::default()
    };
    let f = |s: &State, u: &Input| -> Result<Vec<f64>, ChartError> {
        dense::forward_dynamics(p, s, u)
            .map(|a| slice_out(&a))
            .map_err(|_| ChartError::NonFinite {
                coordinate: None,
                output: 0,
            })
    };
    Ok((
        numdiff::try_jacobian_state(f, s, u, &opts)?,
        numdiff::try_jacobian_input(f, s, u, &opts)?,
    ))
}

/// Tangent-space Jacobians against Richardson central differences of the reference through the
/// chart; the error is normalized by the difference's own error estimate (tolerance 1).
pub fn check_jacobians(subject: &dyn Subject, cases: &[(Params, State, Input)]) -> CheckRow {
    let n = subject.links();
    let mut tally = Tally::new();
    for (p, s, u) in cases {
        let scales = natural_scales(p);
        let (num_s, num_u) = match dense_differences(p, s, u) {
            Ok(v) => v,
            Err(e) => {
                tally.error(format!("numerical Jacobian failed: {e}"));
                continue;
            }
        };
        let (js, ju) = match subject.jacobians(p, s, u) {
            Ok(v) if v.0.len() == num_s.value.len() && v.1.len() == num_u.value.len() => v,
            Ok(_) => {
                tally.error("Jacobians of the wrong size".to_string());
                continue;
            }
            Err(e) => {
                tally.error(format!("subject failed: {e}"));
                continue;
            }
        };
        let a = normalized(&js, &num_s, &scales, 1e-9);
        let b = normalized(&ju, &num_u, &scales, 1e-9);
        let (x, what, r, c, g, v) = if a.0 >= b.0 {
            let cols = num_s.value.ncols();
            (
                a.0,
                "state",
                a.1,
                a.2,
                js[a.1 * cols + a.2],
                num_s.value[(a.1, a.2)],
            )
        } else {
            (
                b.0,
                "input",
                b.1,
                b.2,
                ju[b.1 * 4 + b.2],
                num_u.value[(b.1, b.2)],
            )
        };
        tally.record(x, 1.0, || {
            format!(
                "d/d{what}[{r}][{c}]: {g} vs numeric {v}; case {}",
                case_json(p, s, u)
            )
        });
    }
    tally.row(
        "jacobians",
        n,
        1.0,
        "|gen - num| / (8 est + 1e-9 (|num| + scale))",
    )
}

/// Error of the Jacobians allowed against the double-double reference ([`crate::hp`]) at nearly
/// folded states, relative to `max(|ref|, natural scale of the row)`.
pub const NEAR_FOLDED_JACOBIAN_TOL: f64 = 1e-9;

/// The double-double difference must be converged far below the tolerance: its own error
/// estimate, on the same scale, may be at most this fraction of [`NEAR_FOLDED_JACOBIAN_TOL`].
const HP_ESTIMATE_FRACTION: f64 = 1e-3;

/// Largest `|gen - ref| / max(|ref|, row scale)` over the matrix with its entry, and the largest
/// error estimate of the reference on the same scale.
fn natural(gen: &[f64], reference: &NumJacobian, scales: &[f64]) -> (f64, usize, usize, f64) {
    let cols = reference.value.ncols();
    let mut worst = (0.0, 0, 0, 0.0f64);
    for r in 0..reference.value.nrows() {
        for c in 0..cols {
            let v = reference.value[(r, c)];
            let scale = v.abs().max(scales[r]);
            let x = (gen[r * cols + c] - v).abs() / scale;
            if x.is_nan() || x > worst.0 {
                (worst.0, worst.1, worst.2) = (x, r, c);
            }
            worst.3 = worst.3.max(reference.error[(r, c)] / scale);
        }
    }
    worst
}

/// Tangent-space Jacobians against the double-double reference ([`crate::hp::jacobians`]:
/// central differences of the double-double Newton–Euler dynamics through the chart, at the
/// state projected onto the manifold), error relative to `max(|ref|, natural scale of the row)`,
/// tolerance [`NEAR_FOLDED_JACOBIAN_TOL`]. Meant for nearly folded states
/// ([`super::subject::near_folded_cases`]), where the f64 differences of [`check_jacobians`] are
/// noisy and their error estimate leaves the most slack; a case whose reference is not converged
/// (estimate above a thousandth of the tolerance) is an error, not a pass.
pub fn check_jacobians_near_folded(
    subject: &dyn Subject,
    cases: &[(Params, State, Input)],
) -> CheckRow {
    let n = subject.links();
    let mut tally = Tally::new();
    for (p, s, u) in cases {
        let (ref_s, ref_u) = match hp::jacobians(p, s, u) {
            Ok(v) => v,
            Err(e) => {
                tally.error(format!(
                    "double-double Jacobian failed: {e}; case {}",
                    case_json(p, s, u)
                ));
                continue;
            }
        };
        let (js, ju) = match subject.jacobians(p, s, u) {
            Ok(v) if v.0.len() == ref_s.value.len() && v.1.len() == ref_u.value.len() => v,
            Ok(_) => {
                tally.error("Jacobians of the wrong size".to_string());
                continue;
            }
            Err(e) => {
                tally.error(format!("subject failed: {e}; case {}", case_json(p, s, u)));
                continue;
            }
        };
        let scales = natural_scales(p);
        let a = natural(&js, &ref_s, &scales);
        let b = natural(&ju, &ref_u, &scales);
        let estimate = a.3.max(b.3);
        if estimate.is_nan() || estimate > HP_ESTIMATE_FRACTION * NEAR_FOLDED_JACOBIAN_TOL {
            tally.error(format!(
                "double-double reference not converged (estimate {estimate:e}); case {}",
                case_json(p, s, u)
            ));
            continue;
        }
        let (x, what, r, c, g, v) = if a.0 >= b.0 {
            let cols = ref_s.value.ncols();
            (
                a.0,
                "state",
                a.1,
                a.2,
                js[a.1 * cols + a.2],
                ref_s.value[(a.1, a.2)],
            )
        } else {
            (
                b.0,
                "input",
                b.1,
                b.2,
                ju[b.1 * 4 + b.2],
                ref_u.value[(b.1, b.2)],
            )
        };
        tally.record(x, NEAR_FOLDED_JACOBIAN_TOL, || {
            format!(
                "d/d{what}[{r}][{c}]: {g} vs double-double {v}; case {}",
                case_json(p, s, u)
            )
        });
    }
    tally.row(
        "jacobians (near-folded)",
        n,
        NEAR_FOLDED_JACOBIAN_TOL,
        "|gen - dd| / max(|dd|, row scale), near-folded states",
    )
}

/// The linearization `(A, B)` against the numerical linearization of the reference's vector
/// field pulled back through the chart (normalized like [`check_jacobians`]).
pub fn check_linearization(subject: &dyn Subject, cases: &[(Params, State, Input)]) -> CheckRow {
    let n = subject.links();
    let mut tally = Tally::new();
    for (p, s, u) in cases {
        let model = |s: &State, u: &Input| -> Result<Accel, ChartError> {
            dense::forward_dynamics(p, s, u).map_err(|_| ChartError::NonFinite {
                coordinate: None,
                output: 0,
            })
        };
        let (num_a, num_b) = match numdiff::linearization(model, s, u, &Options::default()) {
            Ok(v) => v,
            Err(e) => {
                tally.error(format!("numerical linearization failed: {e}"));
                continue;
            }
        };
        let (ga, gb) = match subject.linearize(p, s, u) {
            Ok(v) if v.0.len() == num_a.value.len() && v.1.len() == num_b.value.len() => v,
            Ok(_) => {
                tally.error("linearization of the wrong size".to_string());
                continue;
            }
            Err(e) => {
                tally.error(format!("subject failed: {e}"));
                continue;
            }
        };
        let row_scales = |m: &NumJacobian| -> Vec<f64> {
            (0..m.value.nrows())
                .map(|r| m.value.row(r).iter().fold(1.0f64, |a, v| a.max(v.abs())))
                .collect()
        };
        let a = normalized(&ga, &num_a, &row_scales(&num_a), 1e-7);
        let b = normalized(&gb, &num_b, &row_scales(&num_b), 1e-7);
        let worst = a.0.max(b.0);
        tally.record(worst, 1.0, || {
            let (m, e) = if a.0 >= b.0 { ("A", a) } else { ("B", b) };
            format!("{m}[{}][{}]; case {}", e.1, e.2, case_json(p, s, u))
        });
    }
    tally.row(
        "linearize",
        n,
        1.0,
        "|gen - num| / (8 est + 1e-7 (|num| + row max))",
    )
}
