//! Tangent-space Jacobians and the linearization against numerical derivatives of the reference
//! through the chart.

use super::row::{case_json, CheckRow, Tally};
use super::subject::{natural_scales, Subject};
use crate::case::flat::flat_out;
use crate::chart::ChartError;
use crate::dense;
use crate::model::{Accel, Input, Params, State};
use crate::numdiff::{self, NumJacobian, Options};

/// Largest `|gen - num| / (8 err + rel (|num| + row scale))` over the matrix, with its entry.
fn normalized(gen: &[f64], num: &NumJacobian, scales: &[f64], rel: f64) -> (f64, usize, usize) {
    let cols = num.value.ncols();
    let mut worst = (0.0, 0, 0);
    for r in 0..num.value.nrows() {
        for c in 0..cols {
            let (g, v, e) = (gen[r * cols + c], num.value[(r, c)], num.error[(r, c)]);
            let allowed = 8.0 * e + rel * (v.abs() + scales[r]);
            let x = (g - v).abs() / allowed;
            if x.is_nan() || x > worst.0 {
                worst = (x, r, c);
            }
        }
    }
    worst
}

/// Tangent-space Jacobians against Richardson central differences of the reference through the
/// chart; the error is normalized by the difference's own error estimate (tolerance 1).
pub fn check_jacobians(subject: &dyn Subject, cases: &[(Params, State, Input)]) -> CheckRow {
    let n = subject.links();
    let mut tally = Tally::new();
    for (p, s, u) in cases {
        let scales = natural_scales(p);
        let opts = Options {
            output_floor: scales.clone(),
            ..Options::default()
        };
        let f = |s: &State, u: &Input| -> Result<Vec<f64>, ChartError> {
            dense::forward_dynamics(p, s, u)
                .map(|a| flat_out(&a))
                .map_err(|_| ChartError::NonFinite {
                    coordinate: None,
                    output: 0,
                })
        };
        let num = numdiff::try_jacobian_state(f, s, u, &opts)
            .and_then(|js| Ok((js, numdiff::try_jacobian_input(f, s, u, &opts)?)));
        let (num_s, num_u) = match num {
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
