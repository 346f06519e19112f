//! Forward dynamics and tensions against the reference dense solve of eq. (ELwm).

use super::row::{case_json, relative, CheckRow, Tally};
use super::subject::{natural_scales, Subject};
use crate::case::slice::slice_out;
use crate::dense;
use crate::model::{Input, Params, State};

/// Relative error of the forward dynamics allowed against the reference.
pub const DYNAMICS_TOL: f64 = 1e-11;

/// Forward dynamics (accelerations) and tensions against the reference dense solve.
pub fn check_forward_dynamics(
    subject: &dyn Subject,
    cases: &[(Params, State, Input)],
) -> Vec<CheckRow> {
    let n = subject.links();
    let (mut acc, mut ten) = (Tally::new(), Tally::new());
    for (p, s, u) in cases {
        let reference = match dense::forward_dynamics(p, s, u) {
            Ok(a) => slice_out(&a),
            Err(e) => {
                acc.error(format!(
                    "reference failed: {e}; case {}",
                    case_json(p, s, u)
                ));
                continue;
            }
        };
        let got = match subject.accel(p, s, u) {
            Ok(v) if v.len() == reference.len() => v,
            Ok(v) => {
                acc.error(format!("{} outputs, expected {}", v.len(), reference.len()));
                continue;
            }
            Err(e) => {
                acc.error(format!("subject failed: {e}; case {}", case_json(p, s, u)));
                continue;
            }
        };
        let scales = natural_scales(p);
        let split = 6 + 6 * n;
        let (ea, ra) = relative(&got, &reference, &scales, 0..split);
        let (et, rt) = relative(&got, &reference, &scales, split..split + n);
        let describe = |row: usize| {
            format!(
                "output row {row}: {} vs reference {}; case {}",
                got[row],
                reference[row],
                case_json(p, s, u)
            )
        };
        acc.record(ea, DYNAMICS_TOL, || describe(ra));
        ten.record(et, DYNAMICS_TOL, || describe(rt));
    }
    let metric = "|gen - ref| / max(|ref|, natural scale)";
    vec![
        acc.row("forward_dynamics", n, DYNAMICS_TOL, metric),
        ten.row("tensions", n, DYNAMICS_TOL, metric),
    ]
}
