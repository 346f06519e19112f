//! The tracking controller checked by what it must do, with the machinery of
//! [`super::control`]: along the closed-loop flow of the reference dynamics under the subject's
//! `(f, M)`, with the reference moving in time (the independent flat map of [`crate::flat`] of
//! the case's trajectory at `t0 + t`), the attitude law `J e_Omega_dot + k_R e_R +
//! k_Omega e_Omega = 0`, `Omega_c = vee(R_c^T R_c')` and `Omega_c_dot` by numerical time
//! derivatives, `A_dot`, `A_ddot` against the derivatives of `A` (total: along the flow and in
//! time), and the algebra of `f` and `R_c` (rows `tracking: ...`, the tolerances of
//! [`Bounds`]). Beside them, `tracking: feed-forward`: on the trajectory (the state the flat
//! state) the controller returns the flat inputs, its `A` and derivatives are the reference's,
//! `R_c = R`, `Omega_c = Omega`, `Omega_c_dot = Omega_dot` and the errors vanish; at a hover
//! reference it equals the set-point controller.
//!
//! Cases ([`tracking_cases`]): the flat cases of [`super::flat::flat_cases`], random gains
//! (those of the control check), and a state off the trajectory: the flat state at `t0` with its
//! position moved by up to 5 cm per axis, its velocity by 0.1 m/s, its attitude turned by up to
//! 0.2 rad, `Omega` moved by 0.5 rad/s, each link turned by up to 0.1 rad and its rate moved by
//! 0.3 rad/s (kept where the command is defined: `|A| >= 0.2 M00 g`, `b1d` at least 20 degrees
//! from `b3c`).

use nalgebra::Vector3;
use proptest::prelude::*;

use super::control::{
    control_cases, gains_for, law_rows, total_mass, Bounds, ControlCase, ControlOutput,
    ControlStatus, ControlSubject, MIN_FORCE, MIN_HEADING_ANGLE,
};
use super::dynamics::DYNAMICS_TOL;
use super::flat::{flat_cases, rescaled, FlatCase};
use super::row::{case_json, rounding_tolerance, CheckRow, Tally};
use super::subject::{draw, FlatSubject};
use crate::chart::exp_so3;
use crate::flat::{hover_reference, reference_layout, Flat};
use crate::model::{Params, State};

/// `tracking: feed-forward`, relative to `max(|expected|, natural scale)` (rounding only: the
/// same quantities by different operations).
pub const FEED_FORWARD_TOL: f64 = 1e-9;

/// One case of the tracking check: a flat case and a control case whose state is off the
/// trajectory at the flat case's time (its `x_d`, `b1d` the reference's at that time).
#[derive(Clone, Debug, PartialEq)]
pub struct TrackingCase {
    /// The trajectory, the heading, the parameters and the time `t0`.
    pub flat: FlatCase,
    /// Gains, attitude gains and the state at `t0`.
    pub control: ControlCase,
}

type Offsets = (
    Vector3<f64>,
    Vector3<f64>,
    Vector3<f64>,
    Vector3<f64>,
    Vec<(Vector3<f64>, Vector3<f64>)>,
);

fn cube(r: f64) -> impl Strategy<Value = Vector3<f64>> {
    (-r..=r, -r..=r, -r..=r).prop_map(|(a, b, c)| Vector3::new(a, b, c))
}

fn offsets(n: usize) -> impl Strategy<Value = Offsets> {
    (
        cube(0.05),
        cube(0.1),
        cube(0.2 / 3f64.sqrt()),
        cube(0.5),
        proptest::collection::vec((cube(0.1 / 3f64.sqrt()), cube(0.3)), n),
    )
}

/// The flat state moved by `o` (module documentation), on the manifold.
fn moved(flat: &Flat, o: &Offsets) -> State {
    let s = &flat.state;
    let (dx, dv, dr, dw, links) = o;
    let q: Vec<Vector3<f64>> =
        s.q.iter()
            .zip(links)
            .map(|(q, (turn, _))| (exp_so3(turn) * q).normalize())
            .collect();
    let omega = s
        .omega
        .iter()
        .zip(links)
        .zip(&q)
        .map(|((w, (_, dw)), q)| {
            let w = w + dw;
            w - q * q.dot(&w)
        })
        .collect();
    State {
        x: s.x + dx,
        v: s.v + dv,
        r: s.r * exp_so3(dr),
        omega_body: s.omega_body + dw,
        q,
        omega,
    }
}

/// Deterministic tracking cases for `n` links (module documentation).
pub fn tracking_cases(n: usize, count: usize, seed: u64) -> Vec<TrackingCase> {
    let flats = flat_cases(n, 4 * count, seed ^ 0x7472_6163_6b00);
    let mut out = Vec::with_capacity(count);
    for (k, fc) in flats.into_iter().enumerate() {
        if out.len() == count {
            break;
        }
        let Ok(flat) = fc.independent(fc.t) else {
            continue;
        };
        let strategy = (gains_for(&fc.params), offsets(n));
        let Some(((gains, att), o)) = draw(strategy, n, 1, seed.wrapping_add(k as u64), 3).pop()
        else {
            continue;
        };
        let state = moved(&flat, &o);
        let a = crate::tracking::tracking_force(&gains, &flat.reference, &state);
        let b1d = flat.reference.b1d[0];
        let b3c = -a / a.norm();
        if a.norm() < MIN_FORCE * total_mass(&fc.params) * fc.params.g
            || b3c.cross(&b1d.normalize()).norm() < MIN_HEADING_ANGLE.sin()
        {
            continue;
        }
        let control = ControlCase {
            params: fc.params.clone(),
            gains,
            att,
            x_d: flat.reference.x[0],
            b1d,
            state,
        };
        out.push(TrackingCase { flat: fc, control });
    }
    out
}

/// The subject's command at `t` (from the case's `t0`) and state `s`, the reference from the
/// independent flat map at `t0 + t`; refused unless its status is `Ok`.
fn command(
    subject: &dyn FlatSubject,
    c: &TrackingCase,
    t: f64,
    s: &State,
) -> Result<ControlOutput, String> {
    let f = &c.flat;
    let flat = f
        .independent(f.t + t)
        .map_err(|e| format!("independent flat map at t0 + {t} s: {e}"))?;
    let (p, k) = (&c.control.params, &c.control);
    let out = subject.track(p, &k.gains, &k.att, &reference_layout(&flat.reference), s)?;
    if out.status != ControlStatus::Ok {
        return Err(format!("the subject reports {:?}", out.status));
    }
    Ok(out)
}

/// Relative distance of two vectors on a scale.
fn rel(a: &Vector3<f64>, b: &Vector3<f64>, scale: f64) -> f64 {
    (a - b).norm() / b.norm().max(scale)
}

fn worst(parts: Vec<(f64, &'static str)>) -> (f64, &'static str) {
    parts.into_iter().fold(
        (0.0, ""),
        |a, e| if e.0.is_nan() || e.0 > a.0 { e } else { a },
    )
}

/// Every output of `got` against `want` on natural scales: `M00 g` for `f` and `A` and its
/// derivatives, the largest principal moment of `J` for `M`, 1 for the rest.
fn distance(p: &Params, got: &ControlOutput, want: &ControlOutput) -> (f64, &'static str) {
    let fs = total_mass(p) * p.g.max(1.0);
    let jn = p.j.symmetric_eigenvalues().max();
    worst(vec![
        ((got.f - want.f).abs() / want.f.abs().max(fs), "f"),
        (rel(&got.moment, &want.moment, jn), "M"),
        (rel(&got.a, &want.a, fs), "A"),
        (rel(&got.a_dot, &want.a_dot, fs), "A_dot"),
        (rel(&got.a_ddot, &want.a_ddot, fs), "A_ddot"),
        ((got.r_c - want.r_c).norm(), "R_c"),
        (rel(&got.omega_c, &want.omega_c, 1.0), "Omega_c"),
        (rel(&got.omega_c_dot, &want.omega_c_dot, 1.0), "Omega_c_dot"),
        (rel(&got.e_r, &want.e_r, 1.0), "e_R"),
        (rel(&got.e_omega, &want.e_omega, 1.0), "e_Omega"),
    ])
}

/// What the controller must return on the trajectory: the flat inputs and reference, no error.
fn on_trajectory(flat: &Flat) -> ControlOutput {
    let r = &flat.reference;
    ControlOutput {
        f: flat.input.f,
        moment: flat.input.m,
        a: r.a[0],
        a_dot: r.a[1],
        a_ddot: r.a[2],
        r_c: flat.state.r,
        omega_c: flat.state.omega_body,
        omega_c_dot: flat.omega_dot,
        e_r: Vector3::zeros(),
        e_omega: Vector3::zeros(),
        status: ControlStatus::Ok,
    }
}

/// `tracking: feed-forward`: on the trajectory of each case (the independent flat state and
/// reference at `t0`) the subject returns `on_trajectory`; at a hover reference
/// ([`hover_reference`] of each set point and heading of [`control_cases`]`(n, cases, seed)`) it
/// equals `control`'s command.
pub fn check_feed_forward(
    subject: &dyn FlatSubject,
    control: &dyn ControlSubject,
    cases: &[TrackingCase],
    hover: &[ControlCase],
) -> CheckRow {
    let n = subject.links();
    let mut tally = Tally::new();
    for c in cases {
        let (f, k) = (&c.flat, &c.control);
        let flat = match f.independent(f.t) {
            Ok(v) => v,
            Err(e) => {
                tally.error(format!("independent flat map: {e}; case {}", f.json()));
                continue;
            }
        };
        let reference = reference_layout(&flat.reference);
        match subject.track(&k.params, &k.gains, &k.att, &reference, &flat.state) {
            Ok(out) => {
                let (err, what) = distance(&k.params, &out, &on_trajectory(&flat));
                let err = if out.status == ControlStatus::Ok {
                    err
                } else {
                    f64::INFINITY
                };
                tally.record(err, FEED_FORWARD_TOL, || {
                    format!(
                        "on the trajectory: {what} off by {err:e} (status {:?}); gains {:?}, {:?}; \
                         case {}",
                        out.status,
                        k.gains,
                        k.att,
                        f.json()
                    )
                });
            }
            Err(e) => tally.error(format!("{e}; case {}", f.json())),
        }
    }
    for c in hover {
        let reference = reference_layout(&hover_reference(&c.params, &c.x_d, &c.b1d));
        let got = subject.track(&c.params, &c.gains, &c.att, &reference, &c.state);
        let want = control.control(&c.params, &c.gains, &c.att, &c.x_d, &c.b1d, &c.state);
        match (got, want) {
            (Ok(got), Ok(want)) => {
                let (err, what) = distance(&c.params, &got, &want);
                let err = if got.status == want.status {
                    err
                } else {
                    f64::INFINITY
                };
                tally.record(err, FEED_FORWARD_TOL, || {
                    format!(
                        "at a hover reference: {what} off by {err:e} from control (status {:?} \
                         against {:?}); gains {:?}, {:?}, x_d {:?}, b1d {:?}; case {}",
                        got.status,
                        want.status,
                        c.gains,
                        c.att,
                        c.x_d.as_slice(),
                        c.b1d.as_slice(),
                        case_json(
                            &c.params,
                            &c.state,
                            &crate::model::Input {
                                f: want.f,
                                m: want.moment
                            }
                        )
                    )
                });
            }
            (Err(e), _) => tally.error(format!("track at a hover reference: {e}")),
            (_, Err(e)) => tally.error(format!("control: {e}")),
        }
    }
    tally.row(
        "tracking: feed-forward",
        n,
        FEED_FORWARD_TOL,
        "on the trajectory = flat inputs, reference A, R, Omega, Omega_dot; at hover = control",
    )
}

/// The per-output errors of the subject against the reference tracking controller
/// ([`crate::tracking::track`]) at one case, each `|subject - reference| / max(|reference|,
/// natural scale)` with the reference's error estimate on the same scale (zero for the outputs
/// in closed form): `(name, error, estimate)`.
pub fn reference_errors(
    subject: &dyn FlatSubject,
    c: &TrackingCase,
) -> Result<Vec<(&'static str, f64, f64)>, String> {
    let f = &c.flat;
    let flat = f
        .independent(f.t)
        .map_err(|e| format!("independent flat map: {e}"))?;
    let k = &c.control;
    let p = &k.params;
    let got = subject.track(
        p,
        &k.gains,
        &k.att,
        &reference_layout(&flat.reference),
        &k.state,
    )?;
    if got.status != ControlStatus::Ok {
        return Err(format!("the subject reports {:?}", got.status));
    }
    let want = crate::tracking::track(p, &k.gains, &k.att, &flat.reference, &k.state)
        .map_err(|e| format!("reference tracking controller: {e}"))?;
    let fs = total_mass(p) * p.g.max(1.0);
    let jn = p.j.symmetric_eigenvalues().max();
    let scaled = |a: &Vector3<f64>, b: &Vector3<f64>, e: &Vector3<f64>, scale: f64| {
        let s = b.norm().max(scale);
        ((a - b).norm() / s, e.norm() / s)
    };
    let z = Vector3::zeros();
    let (ddot, ddot_est) = scaled(&got.a_ddot, &want.a_ddot, &want.estimate.0, fs);
    let (wcd, wcd_est) = scaled(&got.omega_c_dot, &want.omega_c_dot, &want.estimate.1, 1.0);
    // The moment carries Omega_c_dot's estimate through J R^T R_c.
    let m_est = jn * want.estimate.1.norm();
    let (m, _) = scaled(&got.moment, &want.moment, &z, jn);
    let m_scale = want.moment.norm().max(jn);
    Ok(vec![
        ("f", (got.f - want.f).abs() / want.f.abs().max(fs), 0.0),
        ("A", scaled(&got.a, &want.a, &z, fs).0, 0.0),
        ("R_c", (got.r_c - want.r_c).norm(), 0.0),
        ("e_R", scaled(&got.e_r, &want.e_r, &z, 1.0).0, 0.0),
        ("A_dot", scaled(&got.a_dot, &want.a_dot, &z, fs).0, 0.0),
        (
            "Omega_c",
            scaled(&got.omega_c, &want.omega_c, &z, 1.0).0,
            0.0,
        ),
        (
            "e_Omega",
            scaled(&got.e_omega, &want.e_omega, &z, 1.0).0,
            0.0,
        ),
        ("A_ddot", ddot, ddot_est),
        ("Omega_c_dot", wcd, wcd_est),
        ("M", m, m_est / m_scale),
    ])
}

/// `tracking: reference rates`: the allowance of the outputs in closed form that go through the
/// dynamics (`A_dot`, `Omega_c`, `e_Omega`) beside rounding: the subject's forward dynamics and
/// the reference's agree within [`DYNAMICS_TOL`] on natural scales (row `forward_dynamics`), and
/// `A_dot` carries them as `k_v x_dd + sum_i k_omega_i P q_i''`, so its relative error is at most
/// `DYNAMICS_TOL (k_v + sum_i k_omega_i / l_i) / M00`, and `Omega_c` (through `A_dot / |A|`) that
/// times `M00 g / |A|`.
fn dynamics_allowance(c: &TrackingCase, a: &Vector3<f64>) -> f64 {
    let (p, g) = (&c.control.params, &c.control.gains);
    let m00 = total_mass(p);
    let links: f64 = g.k_omega.iter().zip(&p.li).map(|(k, l)| k / l).sum();
    let gain = (g.k_v + links) / m00;
    DYNAMICS_TOL * gain * (m00 * p.g.max(1.0) / a.norm()).max(1.0)
}

/// `tracking: reference` and `tracking: reference rates`: the subject against the reference
/// tracking controller [`crate::tracking::track`] (written from the documented law, not from
/// codegen) at the states off the trajectory of `cases`, about the independent flat map's moving
/// reference, with the gains drawn per link. The first row compares what is algebra of the
/// state and the reference (`f`, `A`, `R_c` and so `b3c`, `e_R`) within
/// [`rounding_tolerance`]; the second the outputs that go through the dynamics or are
/// differentiated (`A_dot`, `Omega_c`, `e_Omega` in closed form, `A_ddot`, `Omega_c_dot`
/// numerically, and `M`), each within `8 est + rounding + dynamics` (`est` the reference's
/// estimate of its numerical derivative, `dynamics_allowance`); the metric is the ratio,
/// tolerance 1.
pub fn check_reference(subject: &dyn FlatSubject, cases: &[TrackingCase]) -> Vec<CheckRow> {
    let n = subject.links();
    let rounding = rounding_tolerance(n);
    let (mut algebra, mut rates) = (Tally::new(), Tally::new());
    for c in cases {
        let describe = |what: &str| {
            format!(
                "{what}; gains {:?}, {:?}; t0 = {} s of {:?}, heading {:?}; case (input zero) {}",
                c.control.gains,
                c.control.att,
                c.flat.t,
                c.flat.trajectory,
                c.flat.heading,
                case_json(
                    &c.control.params,
                    &c.control.state,
                    &crate::model::Input {
                        f: 0.0,
                        m: Vector3::zeros()
                    }
                )
            )
        };
        let errors = match reference_errors(subject, c) {
            Ok(v) => v,
            Err(e) => {
                algebra.error(describe(&e));
                rates.error(describe(&e));
                continue;
            }
        };
        let a = c
            .flat
            .independent(c.flat.t)
            .map(|f| {
                crate::tracking::tracking_force(&c.control.gains, &f.reference, &c.control.state)
            })
            .unwrap_or_else(|_| Vector3::zeros());
        let dynamics = dynamics_allowance(c, &a);
        let (mut first, mut second) = ((0.0, ""), (0.0, ""));
        for (name, err, est) in errors {
            let in_closed_form = matches!(name, "f" | "A" | "R_c" | "e_R");
            let target = if in_closed_form {
                &mut first
            } else {
                &mut second
            };
            let x = if in_closed_form {
                err
            } else {
                err / (8.0 * est + rounding + dynamics)
            };
            if x.is_nan() || x > target.0 {
                *target = (x, name);
            }
        }
        algebra.record(first.0, rounding, || {
            describe(&format!("{}: relative error {:e}", first.1, first.0))
        });
        rates.record(second.0, 1.0, || {
            describe(&format!("{}: {:e} of its allowance", second.1, second.0))
        });
    }
    vec![
        algebra.row(
            "tracking: reference",
            n,
            rounding,
            "|subject - reference law| / max(|ref|, scale): f, A, R_c (b3c), e_R, off the trajectory",
        ),
        rates.row(
            "tracking: reference rates",
            n,
            1.0,
            "|subject - ref| / (8 est + rounding + dynamics): A_dot, Omega_c, e_Omega, A_ddot, Omega_c_dot, M",
        ),
    ]
}

/// `tracking: heading scale`: scaling the heading jet of the reference by a positive `c(t)`
/// changes nothing. The subject at each case's state about the independent flat map's reference
/// of the case and of [`rescaled`] (the same jets but `b1d`'s): every output within
/// [`rounding_tolerance`] on the natural scales of `distance`, and the same status.
pub fn check_tracking_heading_scale(subject: &dyn FlatSubject, cases: &[TrackingCase]) -> CheckRow {
    let n = subject.links();
    let tol = rounding_tolerance(n);
    let mut tally = Tally::new();
    for c in cases {
        let (f, k) = (&c.flat, &c.control);
        let other = rescaled(f);
        let reference = |fc: &FlatCase| {
            fc.independent(f.t)
                .map(|flat| reference_layout(&flat.reference))
                .map_err(|e| format!("independent flat map: {e}"))
        };
        let outputs = reference(f).and_then(|a| {
            let b = reference(&other)?;
            let got = subject.track(&k.params, &k.gains, &k.att, &a, &k.state)?;
            let want = subject.track(&k.params, &k.gains, &k.att, &b, &k.state)?;
            Ok((got, want))
        });
        match outputs {
            Ok((got, want)) => {
                let (err, what) = if got.status == want.status {
                    distance(&k.params, &got, &want)
                } else {
                    (f64::INFINITY, "status")
                };
                tally.record(err, tol, || {
                    format!(
                        "{what}: relative {err:e} between the heading scaled by {:?} and by {:?}; \
                         case {}",
                        f.heading_scale,
                        other.heading_scale,
                        f.json()
                    )
                });
            }
            Err(e) => tally.error(format!("{e}; case {}", f.json())),
        }
    }
    tally.row(
        "tracking: heading scale",
        n,
        tol,
        "|track(c(t) b1d) - track(b1d)| / max(|out|, natural scale), every output",
    )
}

/// The rows of the tracking check on `cases` tracking cases and as many hover cases drawn with
/// `seed`: `tracking: feed-forward`, `tracking: reference`, `tracking: reference rates`,
/// `tracking: heading scale`, then the law rows `tracking: attitude law`,
/// `tracking: Omega_c(_dot)`, `tracking: A_dot, A_ddot`, `tracking: f, R_c, errors`.
pub fn check_tracking(
    subject: &dyn FlatSubject,
    control: &dyn ControlSubject,
    cases: usize,
    seed: u64,
) -> Vec<CheckRow> {
    let n = subject.links();
    let drawn = tracking_cases(n, cases, seed);
    let hover = control_cases(n, cases, seed ^ 0x0068_6f76_6572);
    let mut rows = vec![check_feed_forward(subject, control, &drawn, &hover)];
    rows.extend(check_reference(subject, &drawn));
    rows.push(check_tracking_heading_scale(subject, &drawn));
    rows.extend(check_tracking_laws(subject, &drawn));
    rows
}

/// The four law rows `tracking: ...` on given cases.
pub fn check_tracking_laws(subject: &dyn FlatSubject, cases: &[TrackingCase]) -> Vec<CheckRow> {
    let bounds = Bounds::for_roundoff(subject.unit_roundoff());
    let controls: Vec<ControlCase> = cases.iter().map(|c| c.control.clone()).collect();
    law_rows(
        "tracking",
        subject.links(),
        &bounds,
        &controls,
        &|k, t, s| command(subject, &cases[k], t, s),
    )
}

/// `tracking (f32 vs f64)`: the largest error of `distance` over the tracking cases. Over
/// 20000 cases (seeds 1 to 4, `links5_f32` against `links5`, headings with yaw acceleration and
/// scaled jets among them): median 1.9e-6, 99th percentile 2.4e-5, 99.99th 2.0e-4, maximum
/// 2.7e-4; the bound is 2.2 times the largest seen, and an error of `1e-3` of an output is
/// rejected at 1.7 times the bound.
pub const F32_TRACKING_TOL: f64 = 6e-4;

/// The single-precision tracking controller `subject` against
/// `reference`, the `f64` one of the same link count, at the states of [`tracking_cases`]
/// about the independent flat map's reference; every output on its natural scale
/// (`distance`). Returns the row and every case's error.
pub fn measure_f32_tracking(
    subject: &dyn FlatSubject,
    reference: &dyn FlatSubject,
    cases: usize,
    seed: u64,
) -> (CheckRow, Vec<f64>) {
    let n = subject.links();
    let mut tally = Tally::new();
    let mut errors = Vec::with_capacity(cases);
    if reference.links() != n {
        tally.error(format!(
            "the reference has {} links, the subject {n}",
            reference.links()
        ));
    }
    for c in tracking_cases(n, cases, seed) {
        let got = command(subject, &c, 0.0, &c.control.state);
        let want = command(reference, &c, 0.0, &c.control.state);
        let (got, want) = match (got, want) {
            (Ok(g), Ok(w)) => (g, w),
            (Err(e), _) => {
                tally.error(format!("f32 subject: {e}"));
                continue;
            }
            (_, Err(e)) => {
                tally.error(format!("f64 reference: {e}"));
                continue;
            }
        };
        let p = &c.control.params;
        let (err, name) = distance(p, &got, &want);
        errors.push(err);
        tally.record(err, F32_TRACKING_TOL, || {
            format!(
                "{name}: f32 against f64 at t0 = {} s of {:?}; case (input: the f64 command) {}",
                c.flat.t,
                c.flat.trajectory,
                case_json(
                    p,
                    &c.control.state,
                    &crate::model::Input {
                        f: want.f,
                        m: want.moment,
                    }
                )
            )
        });
    }
    let row = tally.row(
        "tracking (f32 vs f64)",
        n,
        F32_TRACKING_TOL,
        "|f32 - f64| / max(|f64|, natural scale) per output, states off the trajectory",
    );
    (row, errors)
}

/// [`measure_f32_tracking`]'s row.
pub fn check_f32_tracking(
    subject: &dyn FlatSubject,
    reference: &dyn FlatSubject,
    cases: usize,
    seed: u64,
) -> CheckRow {
    measure_f32_tracking(subject, reference, cases, seed).0
}
