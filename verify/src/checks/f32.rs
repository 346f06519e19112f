//! Single precision: the forward dynamics against the reference at flight states and at nearly
//! folded states (separate bounds), and the Jacobians and the linearization against an `f64`
//! module's at flight states. Flight rows also run at fixed parameters ([`measure_f32_at`]), for
//! modules with their parameters baked in. The single-precision controller is compared with the
//! `f64` controller of the same link count ([`check_f32_control`]), itself checked by its laws.

use proptest::strategy::{Strategy, ValueTree};
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

use nalgebra::Vector3;

use super::control::{flight_control_cases, ControlOutput, ControlStatus, ControlSubject};
use super::row::{case_json, relative, CheckRow, Tally};
use super::subject::{natural_scales, near_folded_cases, Subject};
use crate::case::slice::slice_out;
use crate::dense;
use crate::model::{Input, Params, State};
use crate::strategies;

/// Relative error (natural scales) allowed for single-precision forward dynamics at flight states
/// ([`strategies::flight_case`]). Measured by `tests/tests/suite/f32_accuracy.rs` (seed 7): over
/// 2000 cases median 4.4e-7, maximum 1.6e-5; over 100000 cases median 4.3e-7, 99th percentile
/// 5.4e-6, 99.99th 2.4e-5, maximum 3.7e-5.
pub const F32_FLIGHT_TOL: f64 = 5e-5;

/// Relative error (natural scales) allowed for single-precision forward dynamics at nearly folded
/// states ([`strategies::near_folded_state`]: each link within 1e-3 to 0.1 rad of folding back on
/// the one before, [`near_folded_cases`]). The link accelerations are differences of large,
/// nearly opposite terms there, and `f32` keeps about three digits: over 100000 cases (seed 7)
/// the error had median 1.3e-5, 99th percentile 2.8e-4 and maximum 2.0e-3; 100000 cases of
/// another stream of the same strategy reached 1.7e-3 at the 99.99th percentile and 3.5e-3 at
/// most. The bound is 2.9 times the largest seen.
pub const F32_NEAR_FOLDED_TOL: f64 = 1e-2;

/// Relative error allowed for the single-precision Jacobians against the `f64` module's at flight
/// states: `|f32 - f64| / max(largest |f64| of the row, natural scale of the output)` over the
/// state and the input Jacobian (each row of each matrix on its own). An entry is a sum of terms
/// of the size of the row's largest entries, so that is the scale its rounding error has
/// (relative to the entry itself, small entries of large rows lose up to 4e-3; relative to the
/// natural scale alone one case of 100000 reached 5.6e-4). Over 100000 cases (seed 7): median
/// 5.1e-7, 99th percentile 4.3e-6, 99.99th 2.3e-5, maximum 3.7e-5; the bound is 5.4 times that.
pub const F32_JACOBIANS_TOL: f64 = 2e-4;

/// Relative error allowed for the single-precision linearization against the `f64` module's at
/// flight states: `|f32 - f64| / max(largest |f64| of the row, 1)` over `A` and `B` (the scale of
/// `check_linearization`). Over 100000 cases (seed 7): median 4.8e-7, 99th percentile 3.8e-6,
/// 99.99th 2.2e-5, maximum 4.4e-5; the bound is 4.5 times that.
pub const F32_LINEARIZE_TOL: f64 = 2e-4;

/// A deterministic runner for `seed`.
fn runner(seed: u64) -> TestRunner {
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    TestRunner::new_with_rng(
        Config::default(),
        TestRng::from_seed(RngAlgorithm::ChaCha, &bytes),
    )
}

/// `cases` draws of `strategy` with `seed`.
fn draw<S>(strategy: S, cases: usize, seed: u64) -> Vec<(Params, State, Input)>
where
    S: Strategy<Value = (Params, State, Input)>,
{
    let mut runner = runner(seed);
    (0..cases)
        .map_while(|_| strategy.new_tree(&mut runner).ok().map(|t| t.current()))
        .collect()
}

/// Flight cases at the fixed parameters `p`: [`strategies::flight_state`] with inputs from
/// [`strategies::input_for`] (a module with baked parameters accepts no other).
fn flight_cases_at(p: &Params, cases: usize, seed: u64) -> Vec<(Params, State, Input)> {
    let p = p.clone();
    let strategy = (
        strategies::flight_state(p.links()),
        strategies::input_for(&p),
    )
        .prop_map(move |(s, u)| (p.clone(), s, u));
    draw(strategy, cases, seed)
}

/// A row of this file with the error of every case (in case order), for measuring the
/// distribution the tolerances are chosen from.
#[derive(Clone, Debug)]
pub struct Measured {
    /// The row `quadcable verify` prints.
    pub row: CheckRow,
    /// The error of each case that was evaluated (the row's metric).
    pub errors: Vec<f64>,
}

impl Measured {
    /// The `q`-quantile (`0 <= q <= 1`) of the errors, the smallest error that at least a
    /// fraction `q` of the cases do not exceed (NaN first: sorted by total order); 0 without case.
    pub fn quantile(&self, q: f64) -> f64 {
        let mut e = self.errors.clone();
        e.sort_by(f64::total_cmp);
        let k = ((q * e.len() as f64).ceil() as usize).clamp(1, e.len().max(1)) - 1;
        e.get(k).copied().unwrap_or(0.0)
    }
}

/// What a single-precision row compares.
#[derive(Clone, Copy)]
pub enum F32Check<'a> {
    /// Forward dynamics against the reference at flight states ([`F32_FLIGHT_TOL`]).
    Flight,
    /// Forward dynamics against the reference at nearly folded states ([`F32_NEAR_FOLDED_TOL`]).
    NearFolded,
    /// Jacobians against an `f64` module's at flight states ([`F32_JACOBIANS_TOL`]).
    Jacobians(&'a dyn Subject),
    /// The linearization against an `f64` module's at flight states ([`F32_LINEARIZE_TOL`]).
    Linearize(&'a dyn Subject),
}

/// Runs `check` on `cases` cases drawn with `seed`: the row and every case's error.
pub fn measure_f32(check: F32Check, subject: &dyn Subject, cases: usize, seed: u64) -> Measured {
    measure(check, subject, None, cases, seed)
}

/// [`measure_f32`] with every case at the parameters `p` (for a module with `p` baked in): the
/// same rows, names and tolerances; the near-folded row keeps its random parameters.
pub fn measure_f32_at(
    check: F32Check,
    subject: &dyn Subject,
    p: &Params,
    cases: usize,
    seed: u64,
) -> Measured {
    measure(check, subject, Some(p), cases, seed)
}

/// Flight cases for `n` links: random parameters, or all at `fixed`.
fn flight(
    n: usize,
    fixed: Option<&Params>,
    cases: usize,
    seed: u64,
) -> Vec<(Params, State, Input)> {
    match fixed {
        Some(p) => flight_cases_at(p, cases, seed),
        None => draw(strategies::flight_case(n), cases, seed),
    }
}

/// [`measure_f32`] with the flight cases drawn at `fixed` parameters, if given.
fn measure(
    check: F32Check,
    subject: &dyn Subject,
    fixed: Option<&Params>,
    cases: usize,
    seed: u64,
) -> Measured {
    let n = subject.links();
    match check {
        F32Check::Flight => forward_row(
            subject,
            &flight(n, fixed, cases, seed),
            "forward_dynamics (f32)",
            F32_FLIGHT_TOL,
            "|gen - ref| / max(|ref|, natural scale), flight states",
        ),
        F32Check::NearFolded => forward_row(
            subject,
            &near_folded_cases(n, cases, seed),
            "forward_dynamics (f32, near-folded)",
            F32_NEAR_FOLDED_TOL,
            "|gen - ref| / max(|ref|, natural scale), near-folded states",
        ),
        F32Check::Jacobians(reference) => derivative_row(
            subject,
            reference,
            Derivative::Jacobians,
            &flight(n, fixed, cases, seed),
        ),
        F32Check::Linearize(reference) => derivative_row(
            subject,
            reference,
            Derivative::Linearize,
            &flight(n, fixed, cases, seed),
        ),
    }
}

/// The forward dynamics of `subject` against the reference on `cases`.
fn forward_row(
    subject: &dyn Subject,
    cases: &[(Params, State, Input)],
    function: &str,
    tol: f64,
    metric: &'static str,
) -> Measured {
    let mut tally = Tally::new();
    let mut errors = Vec::with_capacity(cases.len());
    for (p, s, u) in cases {
        let reference = match dense::forward_dynamics(p, s, u) {
            Ok(a) => slice_out(&a),
            Err(e) => {
                tally.error(format!("reference failed: {e}"));
                continue;
            }
        };
        match subject.accel(p, s, u) {
            Ok(got) if got.len() == reference.len() => {
                let scales = natural_scales(p);
                let (err, row) = relative(&got, &reference, &scales, 0..got.len());
                errors.push(err);
                tally.record(err, tol, || {
                    format!(
                        "row {row}: {} vs {}; case {}",
                        got[row],
                        reference[row],
                        case_json(p, s, u)
                    )
                });
            }
            Ok(_) => tally.error("wrong number of outputs".to_string()),
            Err(e) => tally.error(e),
        }
    }
    Measured {
        row: tally.row(function, subject.links(), tol, metric),
        errors,
    }
}

/// Error distribution of a single-precision subject's forward dynamics against the reference at
/// flight states ([`strategies::flight_case`]): one row with max and median, tolerance
/// [`F32_FLIGHT_TOL`].
pub fn check_f32_flight(subject: &dyn Subject, cases: usize, seed: u64) -> CheckRow {
    measure_f32(F32Check::Flight, subject, cases, seed).row
}

/// The same at nearly folded states ([`strategies::near_folded_state`]), tolerance
/// [`F32_NEAR_FOLDED_TOL`].
pub fn check_f32_near_folded(subject: &dyn Subject, cases: usize, seed: u64) -> CheckRow {
    measure_f32(F32Check::NearFolded, subject, cases, seed).row
}

/// Worst `|got - want| / max(|want|, scales[row])` over a row-major matrix with `cols` columns,
/// with its entry.
fn worst_entry(got: &[f64], want: &[f64], cols: usize, scales: &[f64]) -> (f64, usize) {
    got.iter()
        .zip(want)
        .enumerate()
        .map(|(i, (g, w))| ((g - w).abs() / w.abs().max(scales[i / cols]), i))
        .fold(
            (0.0, 0),
            |acc, e| if e.0.is_nan() || e.0 > acc.0 { e } else { acc },
        )
}

/// Which derivative two subjects are compared on.
#[derive(Clone, Copy)]
enum Derivative {
    Jacobians,
    Linearize,
}

/// `subject` (single precision) against `reference` (an `f64` module) on `what` at the flight
/// states `cases`.
fn derivative_row(
    subject: &dyn Subject,
    reference: &dyn Subject,
    what: Derivative,
    cases: &[(Params, State, Input)],
) -> Measured {
    let n = subject.links();
    let mut tally = Tally::new();
    let mut errors = Vec::new();
    let tol = match what {
        Derivative::Jacobians => F32_JACOBIANS_TOL,
        Derivative::Linearize => F32_LINEARIZE_TOL,
    };
    if reference.links() != n {
        tally.error(format!(
            "the reference has {} links, the subject {n}",
            reference.links()
        ));
    }
    for (p, s, u) in cases {
        let call = |m: &dyn Subject| match what {
            Derivative::Jacobians => m.jacobians(p, s, u),
            Derivative::Linearize => m.linearize(p, s, u),
        };
        let ((gs, gi), (ws, wi)) = match (call(subject), call(reference)) {
            (Ok(g), Ok(w))
                if g.0.len() == w.0.len() && g.1.len() == w.1.len() && !w.1.is_empty() =>
            {
                (g, w)
            }
            (Ok(_), Ok(_)) => {
                tally.error("subject and reference differ in size".to_string());
                continue;
            }
            (Err(e), _) => {
                tally.error(format!("subject failed: {e}"));
                continue;
            }
            (_, Err(e)) => {
                tally.error(format!("reference failed: {e}"));
                continue;
            }
        };
        let rows = wi.len() / 4;
        let cols = ws.len() / rows;
        // The largest |f64 entry| of each row, at least the row's floor: the natural scale of
        // the output for the Jacobians, 1 for the linearization (as in `check_linearization`).
        let floors = match what {
            Derivative::Jacobians => natural_scales(p),
            Derivative::Linearize => vec![1.0; rows],
        };
        let row_max = |m: &[f64], c: usize| -> Vec<f64> {
            m.chunks(c)
                .zip(&floors)
                .map(|(r, &floor)| r.iter().fold(floor, |a, v| a.max(v.abs())))
                .collect()
        };
        let (scales_s, scales_i) = (row_max(&ws, cols), row_max(&wi, 4));
        let a = worst_entry(&gs, &ws, cols, &scales_s);
        let b = worst_entry(&gi, &wi, 4, &scales_i);
        let (err, name, i, c, g, w) = if a.0.is_nan() || a.0 >= b.0 {
            (a.0, "state", a.1, cols, gs[a.1], ws[a.1])
        } else {
            (b.0, "input", b.1, 4, gi[b.1], wi[b.1])
        };
        errors.push(err);
        tally.record(err, tol, || {
            format!(
                "{name}[{}][{}]: f32 {g:e} vs f64 {w:e}; case {}",
                i / c,
                i % c,
                case_json(p, s, u)
            )
        });
    }
    let row = match what {
        Derivative::Jacobians => tally.row(
            "jacobians (f32)",
            n,
            tol,
            "|f32 - f64| / max(row max |f64|, natural scale), flight states",
        ),
        Derivative::Linearize => tally.row(
            "linearize (f32)",
            n,
            tol,
            "|f32 - f64| / max(row max |f64|, 1), flight states",
        ),
    };
    Measured { row, errors }
}

/// The Jacobians of a single-precision subject against those of `reference`, an `f64` module with
/// the same link count (itself checked against numerical derivatives of the reference by
/// [`super::jacobians::check_jacobians`]), at flight states; tolerance [`F32_JACOBIANS_TOL`].
pub fn check_f32_jacobians(
    subject: &dyn Subject,
    reference: &dyn Subject,
    cases: usize,
    seed: u64,
) -> CheckRow {
    measure_f32(F32Check::Jacobians(reference), subject, cases, seed).row
}

/// The linearization of a single-precision subject against that of `reference` (an `f64` module)
/// at flight states; tolerance [`F32_LINEARIZE_TOL`].
pub fn check_f32_linearization(
    subject: &dyn Subject,
    reference: &dyn Subject,
    cases: usize,
    seed: u64,
) -> CheckRow {
    measure_f32(F32Check::Linearize(reference), subject, cases, seed).row
}

/// Relative error allowed for the single-precision controller against the `f64` controller of
/// the same link count at flight control cases ([`flight_control_cases`]): per output `f`, `M`,
/// `A`, `A_dot`, `A_ddot`, `R_c`, `Omega_c`, `Omega_c_dot`, `e_R`, `e_Omega`, the largest
/// `|f32 - f64|` of its components over `max(|f64|, natural scale)` ([`control_scales`]). Over
/// 200000 cases (seeds 7 and 8, `links5_f32` against `links5`): median 5.8e-7, 99th percentile
/// 6.1e-6, 99.99th 4.2e-5, maximum 1.03e-4 (`A_ddot`, whose components are differences of large
/// link terms; `M` reached 9.8e-5, `Omega_c_dot` 9.0e-5); the bound is 1.9 times the largest
/// seen. An error of `1e-3` of an output is rejected at 5 times the bound.
pub const F32_CONTROL_TOL: f64 = 2e-4;

/// The natural scale of each output of a controller, in the order of [`control_outputs`]: the
/// weight `M00 g` for `f` and `A` (per second, per second squared for its derivatives), the
/// largest principal inertia times `1 rad/s^2` for `M`, 1 for `R_c` and `e_R`, `1 rad/s` for
/// `Omega_c` and `e_Omega`, `1 rad/s^2` for `Omega_c_dot`.
pub fn control_scales(p: &Params) -> [f64; 10] {
    let weight = (p.m + p.mi.iter().sum::<f64>()) * p.g.max(1.0);
    let inertia = p.j.symmetric_eigenvalues().max();
    [
        weight, inertia, weight, weight, weight, 1.0, 1.0, 1.0, 1.0, 1.0,
    ]
}

/// The outputs of a command with their names, in the order of [`control_scales`].
pub fn control_outputs(o: &ControlOutput) -> [(&'static str, Vec<f64>); 10] {
    let v = |v: &Vector3<f64>| v.as_slice().to_vec();
    [
        ("f", vec![o.f]),
        ("M", v(&o.moment)),
        ("A", v(&o.a)),
        ("A_dot", v(&o.a_dot)),
        ("A_ddot", v(&o.a_ddot)),
        ("R_c", o.r_c.transpose().as_slice().to_vec()),
        ("Omega_c", v(&o.omega_c)),
        ("Omega_c_dot", v(&o.omega_c_dot)),
        ("e_R", v(&o.e_r)),
        ("e_Omega", v(&o.e_omega)),
    ]
}

/// Worst output of `got` against `want`: `(error, output name, component)` with the error of an
/// output its largest `|got - want|` over `max(largest |want|, scale)`; NaN wins.
fn worst_output(
    got: &ControlOutput,
    want: &ControlOutput,
    p: &Params,
) -> (f64, &'static str, usize) {
    let scales = control_scales(p);
    control_outputs(got)
        .into_iter()
        .zip(control_outputs(want))
        .zip(scales)
        .map(|(((name, g), (_, w)), scale)| {
            let scale = w.iter().fold(scale, |a, x| a.max(x.abs()));
            let (k, err) = g
                .iter()
                .zip(&w)
                .map(|(a, b)| (a - b).abs() / scale)
                .enumerate()
                .fold(
                    (0, 0.0),
                    |acc, (k, e)| {
                        if e.is_nan() || e > acc.1 {
                            (k, e)
                        } else {
                            acc
                        }
                    },
                );
            (err, name, k)
        })
        .fold((0.0, "f", 0), |acc, e| {
            if e.0.is_nan() || e.0 > acc.0 {
                e
            } else {
                acc
            }
        })
}

/// The single-precision controller `subject` against `reference`, the `f64` controller of the
/// same link count, on `cases` flight control cases drawn with `seed`: the row and every case's
/// error. A status other than `Ok` on either side is an error of the row (the cases keep `|A|`
/// and the heading away from degeneracy).
pub fn measure_f32_control(
    subject: &dyn ControlSubject,
    reference: &dyn ControlSubject,
    cases: usize,
    seed: u64,
) -> Measured {
    let n = subject.links();
    let mut tally = Tally::new();
    let mut errors = Vec::with_capacity(cases);
    if reference.links() != n {
        tally.error(format!(
            "the reference has {} links, the subject {n}",
            reference.links()
        ));
    }
    for c in flight_control_cases(n, cases, seed) {
        let call = |m: &dyn ControlSubject| {
            m.control(&c.params, &c.gains, &c.att, &c.x_d, &c.b1d, &c.state)
        };
        let (got, want) = match (call(subject), call(reference)) {
            (Ok(g), Ok(w)) if g.status == ControlStatus::Ok && w.status == ControlStatus::Ok => {
                (g, w)
            }
            (Ok(g), Ok(w)) => {
                tally.error(format!(
                    "status {:?} (f32) and {:?} (f64) at a flight case",
                    g.status, w.status
                ));
                continue;
            }
            (Err(e), _) => {
                tally.error(format!("subject failed: {e}"));
                continue;
            }
            (_, Err(e)) => {
                tally.error(format!("reference failed: {e}"));
                continue;
            }
        };
        let (err, name, k) = worst_output(&got, &want, &c.params);
        errors.push(err);
        tally.record(err, F32_CONTROL_TOL, || {
            let input = Input {
                f: want.f,
                m: want.moment,
            };
            format!(
                "{name}[{k}]: f32 {:e} vs f64 {:e}; x_d {:?}, b1d {:?}, gains {:?} {:?}; case (input: \
                 the f64 command) {}",
                control_outputs(&got)
                    .into_iter()
                    .find(|o| o.0 == name)
                    .map_or(f64::NAN, |o| o.1[k]),
                control_outputs(&want)
                    .into_iter()
                    .find(|o| o.0 == name)
                    .map_or(f64::NAN, |o| o.1[k]),
                c.x_d.as_slice(),
                c.b1d.as_slice(),
                c.gains,
                c.att,
                case_json(&c.params, &c.state, &input)
            )
        });
    }
    Measured {
        row: tally.row(
            "control (f32 vs f64)",
            n,
            F32_CONTROL_TOL,
            "|f32 - f64| / max(|f64|, natural scale) per output, flight control cases",
        ),
        errors,
    }
}

/// [`measure_f32_control`]'s row; tolerance [`F32_CONTROL_TOL`].
pub fn check_f32_control(
    subject: &dyn ControlSubject,
    reference: &dyn ControlSubject,
    cases: usize,
    seed: u64,
) -> CheckRow {
    measure_f32_control(subject, reference, cases, seed).row
}
