//! The functions declared through the generator's declaration API (`payload_state`, `step`)
//! against the independent reference where one exists here: `payload_state` against the
//! positions and velocities of [`crate::energy`] and the accelerations of the dense solve of
//! eq. (ELwm) ([`crate::dense`]). (`step` is checked against the simulator's own step by the
//! rows of `quadcable verify`, which can reach the simulator; the checks of every declared
//! function, its Jacobian against Richardson differences included, are the generator's library
//! call.)

use nalgebra::Vector3;

use super::dynamics::DYNAMICS_TOL;
use super::functions::Functions;
use super::row::{case_json, CheckRow, Tally};
use crate::case::slice::{slice_input, slice_params, slice_state};
use crate::dense;
use crate::energy::{positions, velocities};
use crate::model::{Input, Params, State};

/// `payload_state`: `[x_n, v_n, a_n]` against the reference, relative to `max(|ref|, scale)` with
/// the natural scales 1 m, 1 m/s and `g`: the reference accelerations are within
/// [`DYNAMICS_TOL`] of the subject's forward dynamics, and `a_n` sums `n + 1` of them.
pub const PAYLOAD_STATE_TOL: f64 = DYNAMICS_TOL;

/// `payload_state` against the reference on `cases`.
pub fn check_payload_state(subject: &dyn Functions, cases: &[(Params, State, Input)]) -> CheckRow {
    let n = subject.links();
    let mut tally = Tally::new();
    for (p, s, u) in cases {
        let reference = match dense::forward_dynamics(p, s, u) {
            Ok(a) => a,
            Err(e) => {
                tally.error(format!(
                    "reference failed: {e}; case {}",
                    case_json(p, s, u)
                ));
                continue;
            }
        };
        let last = |v: Vec<Vector3<f64>>| v.last().copied().unwrap_or_else(Vector3::zeros);
        let acc =
            p.li.iter()
                .zip(&reference.qdd)
                .fold(reference.xdd, |a, (l, qdd)| a + *l * qdd);
        let (x, v) = (last(positions(p, s)), last(velocities(p, s)));
        let want: Vec<f64> = x
            .iter()
            .chain(v.iter())
            .chain(acc.iter())
            .copied()
            .collect();
        let mut got = vec![f64::NAN; 9];
        let (fp, fs, fu) = (slice_params(p), slice_state(s), slice_input(u));
        if let Err(e) = subject.call("payload_state", &[&fp, &fs, &fu], &mut [&mut got]) {
            tally.error(format!("subject failed: {e}; case {}", case_json(p, s, u)));
            continue;
        }
        let scale = |k: usize| if k < 6 { 1.0 } else { p.g.max(1.0) };
        let (err, row) = (0..9)
            .map(|k| ((got[k] - want[k]).abs() / want[k].abs().max(scale(k)), k))
            .fold(
                (0.0, 0),
                |a, e| if e.0.is_nan() || e.0 > a.0 { e } else { a },
            );
        tally.record(err, PAYLOAD_STATE_TOL, || {
            format!(
                "output {row}: {} vs reference {}; case {}",
                got[row],
                want[row],
                case_json(p, s, u)
            )
        });
    }
    tally.row(
        "payload_state",
        n,
        PAYLOAD_STATE_TOL,
        "|gen - ref| / max(|ref|, natural scale)",
    )
}
