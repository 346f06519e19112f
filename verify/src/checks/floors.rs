//! The degeneracy floors probed on both sides: cases at half and at twice each floor of the flat
//! map (a link's tension, the thrust, the heading) and of both controllers (the ideal force, the
//! heading), each checking the status the floor implies and that every output is finite. The
//! floors are relative (docs/generator.md): link `i` slack when `|F_i| < 1e-6 (sum_{j>=i} m_j)
//! g`, the thrust when `|W| < 1e-6 M00 g` (the controllers: `|A|`), the heading when
//! `|b3 x b1d| < 1e-6 |b1d|`, a zero norm whatever the floor; so the heading cases come at
//! three scales of `b1d` (`1e-3`, 1, `1e3`), where an absolute floor would answer differently.
//!
//! The cases, for the flat map (`56 + 19n` layout, status in `[0]`):
//! - **every link and the thrust at once**: the payload falling at `(1 - r 1e-6) g e3` (no other
//!   derivative): `F_i = r 1e-6 (sum_{j>=i} m_j) g e3`, `W = r 1e-6 M00 g e3`; at `r = 1/2`
//!   every link is slack and the outermost is reported (status `3 + n - 1`), at `r = 2` the jet is
//!   regular (status 0);
//! - **one check alone**: the payload at rest but for its jerk `s u` (`u` horizontal). The
//!   centripetal acceleration of the masses above it (`l |q'|^2`, `|q'| ~ s / g`) pulls them down
//!   until the first check of the chain fails (`n = 1`: the thrust; longer chains: a link);
//!   the jerk that puts that check at `r` of its floor is found by bisection on the independent
//!   map's norms, and the subject must report that check at `r = 1/2`, nothing at `r = 2`;
//! - **the heading**: hovering, `b1d = c (r 1e-6 e1 + sqrt(1 - r^2 1e-12) e3)`, `c` in `1e-3, 1,
//!   1e3`: `|b3 x b1d| = r 1e-6 |b1d|`.
//!
//! For the controllers at a hanging state at rest: the ideal force `A = -M00 g e3 - k_x (x -
//! x_d)` with `x - x_d = -(1 - r 1e-6) M00 g / k_x e3`, so `|A| = r 1e-6 M00 g`; the heading as
//! above with `x = x_d`. The tracking controller gets the same about the hover reference of `x_d`.

use nalgebra::Vector3;

use super::control::{control_cases, ControlOutput, ControlStatus, ControlSubject};
use super::row::{CheckRow, Tally};
use super::subject::FlatSubject;
use crate::flat::{
    flat_map, flat_map_len, flat_order, hover_reference, reference_layout, SliceError,
};
use crate::linear::feedback::{AttitudeGains, Gains};
use crate::linear::prop2::hanging_state;
use crate::model::Params;

/// The floor ratios probed: half and twice.
pub const RATIOS: [f64; 2] = [0.5, 2.0];

/// The relative floor of every degeneracy (codegen's `MIN_*`, `verify::flat::DEGENERACY`).
pub const FLOOR: f64 = crate::flat::DEGENERACY;

/// Heading scales of the heading cases.
const HEADING_SCALES: [f64; 3] = [1e-3, 1.0, 1e3];

/// A flat-map case at a floor: what it probes, the payload and heading slices, the status
/// expected.
struct FlatFloorCase {
    what: String,
    payload: Vec<f64>,
    b1d: Vec<f64>,
    status: f64,
}

fn flat_slice(jet: &[Vector3<f64>]) -> Vec<f64> {
    jet.iter().flat_map(|v| v.iter().copied()).collect()
}

const AHEAD: [f64; 9] = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];

/// The margin `|norm| / floor` of check `k` (a link `0..n`, the thrust `n`) along the jerk family
/// at jerk `s`: the independent map's tension or thrust while regular, its reported norm once
/// that check fails.
fn jerk_margin(p: &Params, s: f64, k: usize) -> Result<f64, String> {
    let n = p.links();
    let m00 = p.m + p.mi.iter().sum::<f64>();
    let tail = |i: usize| p.mi[i..].iter().sum::<f64>();
    let floor = if k == n {
        FLOOR * m00 * p.g
    } else {
        FLOOR * tail(k) * p.g
    };
    let b1d = [Vector3::x(), Vector3::zeros(), Vector3::zeros()];
    match flat_map(p, &jerk_jet(p, s), &b1d) {
        Ok(f) if k == n => Ok(f.input.f / floor),
        Ok(f) => Ok(f.tension[k] / floor),
        Err(SliceError::Slack { link, force }) if link == k => Ok(force / floor),
        Err(SliceError::ThrustDegenerate(w)) if k == n => Ok(w / floor),
        Err(e) => Err(format!("independent flat map at jerk {s:e}: {e}")),
    }
}

/// The checks (links `0..n`, the thrust `n`) whose direction has turned over at jerk `s`: by
/// symmetry every order-0 force of the jerk family is vertical, so a norm through zero shows as
/// `q_i . e3 < 0` (`b3 . e3 < 0` for the thrust); a degenerate jet (a norm at its floor) counts as
/// turned over.
fn turned(p: &Params, s: f64) -> Vec<usize> {
    let n = p.links();
    let b1d = [Vector3::x(), Vector3::zeros(), Vector3::zeros()];
    match flat_map(p, &jerk_jet(p, s), &b1d) {
        Ok(f) => {
            let mut k: Vec<usize> = (0..n).filter(|&i| f.state.q[i].z < 0.0).collect();
            if (f.state.r * Vector3::z()).z < 0.0 {
                k.push(n);
            }
            k
        }
        Err(SliceError::Slack { link, .. }) => vec![link],
        Err(SliceError::ThrustDegenerate(_)) => vec![n],
        Err(_) => (0..=n).collect(),
    }
}

/// The payload at rest at `(0, 0, 1)` but for its jerk `s (0.6, 0.8, 0)`.
fn jerk_jet(p: &Params, s: f64) -> Vec<Vector3<f64>> {
    let mut jet = vec![Vector3::zeros(); flat_order(p.links()) + 1];
    jet[0] = Vector3::new(0.0, 0.0, 1.0);
    jet[3] = s * Vector3::new(0.6, 0.8, 0.0);
    jet
}

/// The first check of the jerk family to fail, and the jerk that puts it at `r` of its floor.
/// The jerk where a norm first reaches its floor by bisection on [`turned`]; below it that
/// check's margin falls monotonically (the order-0 force is vertical and shrinks), so the jerks
/// at margins 2 and 4 come by bisection on [`jerk_margin`], and below the floor (inside a window
/// of `1e-6` of the jerk, where the norm is a linear function of it) the jerk at `r < 1` by
/// linear extrapolation from those two, confirmed by the independent map (within 10 % of `r`).
fn jerk_at(p: &Params, r: f64) -> Result<(usize, f64), String> {
    let mut hi = 1.0;
    while turned(p, hi).is_empty() {
        hi *= 2.0;
        if hi > 1e9 {
            return Err("no check fails along the jerk family".into());
        }
    }
    let mut lo = 0.0;
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if turned(p, mid).is_empty() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let k = match turned(p, hi).as_slice() {
        [k] => *k,
        other => {
            return Err(format!(
                "checks {other:?} fail together along the jerk family"
            ))
        }
    };
    let at = |target: f64| -> Result<f64, String> {
        let (mut a, mut b) = (0.0, lo);
        for _ in 0..200 {
            let mid = 0.5 * (a + b);
            if jerk_margin(p, mid, k)? > target {
                a = mid;
            } else {
                b = mid;
            }
        }
        Ok(0.5 * (a + b))
    };
    if r >= 1.0 {
        return Ok((k, at(r)?));
    }
    let (s2, s4) = (at(2.0)?, at(4.0)?);
    let s = s2 + (s2 - s4) * (2.0 - r) / 2.0;
    let m = jerk_margin(p, s, k)?;
    if (m / r - 1.0).abs() > 0.1 {
        return Err(format!(
            "the jerk family does not reach {r} of check {k}'s floor linearly (margin {m})"
        ));
    }
    Ok((k, s))
}

fn flat_floor_cases(p: &Params) -> Vec<Result<FlatFloorCase, String>> {
    let n = p.links();
    let mut out = Vec::new();
    for r in RATIOS {
        let mut jet = vec![Vector3::zeros(); flat_order(n) + 1];
        jet[2] = (1.0 - r * FLOOR) * p.g * Vector3::z();
        out.push(Ok(FlatFloorCase {
            what: format!("payload falling at (1 - {r} 1e-6) g: every link and the thrust at {r} of their floors"),
            payload: flat_slice(&jet),
            b1d: AHEAD.to_vec(),
            status: if r < 1.0 { 3.0 + (n - 1) as f64 } else { 0.0 },
        }));
        out.push(jerk_at(p, r).map(|(k, s)| {
            let what = if k == n {
                "the thrust".to_string()
            } else {
                format!("link {k} (0-based)")
            };
            FlatFloorCase {
                what: format!("payload jerk {s:e} m/s^3: {what} alone at {r} of its floor"),
                payload: flat_slice(&jerk_jet(p, s)),
                b1d: AHEAD.to_vec(),
                status: match (r < 1.0, k == n) {
                    (false, _) => 0.0,
                    (true, true) => 1.0,
                    (true, false) => 3.0 + k as f64,
                },
            }
        }));
        for c in HEADING_SCALES {
            let mut jet = vec![Vector3::zeros(); flat_order(n) + 1];
            jet[0] = Vector3::new(0.0, 0.0, 1.0);
            let sine = r * FLOOR;
            let b = c * Vector3::new(sine, 0.0, (1.0 - sine * sine).sqrt());
            out.push(Ok(FlatFloorCase {
                what: format!("hovering, |b1d| = {c:e}: the heading at {r} of its floor"),
                payload: flat_slice(&jet),
                b1d: vec![b.x, b.y, b.z, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                status: if r < 1.0 { 2.0 } else { 0.0 },
            }));
        }
    }
    out
}

/// `flat_map: floors`: the subject at the cases of the module documentation for the parameters
/// `params`; a case's error is 1 when its status is wrong or an output is not finite, else 0
/// (tolerance 0).
pub fn check_flat_floors(subject: &dyn FlatSubject, params: &[Params]) -> CheckRow {
    let n = subject.links();
    let mut tally = Tally::new();
    for p in params {
        for case in flat_floor_cases(p) {
            let c = match case {
                Ok(c) => c,
                Err(e) => {
                    tally.error(e);
                    continue;
                }
            };
            match subject.flat_map(p, &c.payload, &c.b1d) {
                Ok(out) => {
                    let finite = out.iter().all(|v| v.is_finite());
                    let ok = out.len() == flat_map_len(n) && out[0] == c.status && finite;
                    tally.record(if ok { 0.0 } else { 1.0 }, 0.0, || {
                        format!(
                            "{}: status {:?} (expected {}), {} outputs, all finite: {finite}; \
                             payload jet {:?}, b1d {:?}",
                            c.what,
                            out.first(),
                            c.status,
                            out.len(),
                            c.payload,
                            c.b1d
                        )
                    });
                }
                Err(e) => tally.error(format!("{}: {e}", c.what)),
            }
        }
    }
    tally.row(
        "flat_map: floors",
        n,
        0.0,
        "cases at 1/2 and 2x of each floor (links, thrust, heading): wrong status or non-finite",
    )
}

/// A controller case at a floor: the target, the state's offset from it, the status expected.
struct ControlFloorCase {
    what: String,
    x_d: Vector3<f64>,
    b1d: Vector3<f64>,
    offset: Vector3<f64>,
    status: ControlStatus,
}

fn control_floor_cases(p: &Params, gains: &Gains) -> Vec<ControlFloorCase> {
    let m00g = (p.m + p.mi.iter().sum::<f64>()) * p.g;
    let x_d = Vector3::new(0.3, -0.2, 1.0);
    let mut out = Vec::new();
    for r in RATIOS {
        out.push(ControlFloorCase {
            what: format!("|A| = {r} 1e-6 M00 g"),
            x_d,
            b1d: Vector3::x(),
            offset: -(1.0 - r * FLOOR) * m00g / gains.k_x * Vector3::z(),
            status: if r < 1.0 {
                ControlStatus::ThrustDegenerate
            } else {
                ControlStatus::Ok
            },
        });
        for c in HEADING_SCALES {
            let sine = r * FLOOR;
            out.push(ControlFloorCase {
                what: format!("|b1d| = {c:e}, |b3c x b1d| = {r} 1e-6 |b1d|"),
                x_d,
                b1d: c * Vector3::new(sine, 0.0, (1.0 - sine * sine).sqrt()),
                offset: Vector3::zeros(),
                status: if r < 1.0 {
                    ControlStatus::HeadingDegenerate
                } else {
                    ControlStatus::Ok
                },
            });
        }
    }
    out
}

fn finite(o: &ControlOutput) -> bool {
    let v = [
        o.moment,
        o.a,
        o.a_dot,
        o.a_ddot,
        o.omega_c,
        o.omega_c_dot,
        o.e_r,
        o.e_omega,
    ];
    o.f.is_finite()
        && o.r_c.iter().all(|x| x.is_finite())
        && v.iter().all(|x| x.iter().all(|y| y.is_finite()))
}

/// A controller as the floor rows call it: `(params, gains, attitude gains, x_d, b1d, state)`.
type Evaluate<'a> = dyn Fn(
        &Params,
        &Gains,
        &AttitudeGains,
        &Vector3<f64>,
        &Vector3<f64>,
        &crate::model::State,
    ) -> Result<ControlOutput, String>
    + 'a;

/// `control: floors` (the set-point controller, `control`) or `tracking: floors` (the tracking
/// controller about the hover reference of each set point, `track`) at the cases of the module
/// documentation for each `(params, gains, attitude gains)`; a case's error is 1 when its status
/// is wrong or an output is not finite, else 0 (tolerance 0).
pub fn check_control_floors(
    name: &str,
    n: usize,
    evaluate: &Evaluate,
    cases: &[(Params, Gains, AttitudeGains)],
) -> CheckRow {
    let mut tally = Tally::new();
    for (p, gains, att) in cases {
        for c in control_floor_cases(p, gains) {
            let mut s = hanging_state(n);
            s.x = c.x_d + c.offset;
            match evaluate(p, gains, att, &c.x_d, &c.b1d, &s) {
                Ok(out) => {
                    let ok = out.status == c.status && finite(&out);
                    tally.record(if ok { 0.0 } else { 1.0 }, 0.0, || {
                        format!(
                            "{}: status {:?} (expected {:?}), all finite: {}",
                            c.what,
                            out.status,
                            c.status,
                            finite(&out)
                        )
                    });
                }
                Err(e) => tally.error(format!("{}: {e}", c.what)),
            }
        }
    }
    tally.row(
        name,
        n,
        0.0,
        "cases at 1/2 and 2x of each floor (|A|, heading at |b1d| 1e-3, 1, 1e3): wrong status or non-finite",
    )
}

/// `control: floors` for a set-point controller.
pub fn check_set_point_floors(
    subject: &dyn ControlSubject,
    cases: &[(Params, Gains, AttitudeGains)],
) -> CheckRow {
    check_control_floors(
        "control: floors",
        subject.links(),
        &|p, g, a, x_d, b1d, s| subject.control(p, g, a, x_d, b1d, s),
        cases,
    )
}

/// `tracking: floors` for a tracking controller, about the hover reference of each set point.
pub fn check_tracking_floors(
    subject: &dyn FlatSubject,
    cases: &[(Params, Gains, AttitudeGains)],
) -> CheckRow {
    check_control_floors(
        "tracking: floors",
        subject.links(),
        &|p, g, a, x_d, b1d, s| {
            subject.track(p, g, a, &reference_layout(&hover_reference(p, x_d, b1d)), s)
        },
        cases,
    )
}

/// The parameters and gains of the floor cases for `n` links: those of
/// [`control_cases`]`(n, 4, seed)` (random ones and the paper's example).
pub fn floor_cases(n: usize, seed: u64) -> Vec<(Params, Gains, AttitudeGains)> {
    control_cases(n, 4, seed)
        .into_iter()
        .map(|c| (c.params, c.gains, c.att))
        .collect()
}
