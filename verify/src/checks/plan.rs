//! Waypoint plans (`quadcable-plan`) checked by the laws they must satisfy, and their
//! feasibility reports against the independent flat map of [`crate::flat`]:
//!
//! - `plan: waypoints`: the plan is at every waypoint at its time (m), from both sides of each
//!   knot;
//! - `plan: continuity`: every derivative of orders `1..=K` agrees from both sides of every knot,
//!   relative to the largest value of that derivative along the plan (its natural scale);
//! - `plan: derivatives`: inside segments, Richardson central differences in time
//!   ([`numdiff::try_jacobian_vec`]) of the derivatives of orders `0..K` equal those of orders
//!   `1..=K`;
//! - `plan: feasibility report`: the report (computed with the subject's flat map) against the
//!   independent one: each reported worst value is the independent value at its time, and no time
//!   of a grid four times denser than the report's base grid is worse (a report whose grid is not
//!   resolved is infeasible, and its worst values, lower bounds, are checked at their times);
//! - `plan: time scaling`: the tension and thrust of the plan run `k` times slower (the
//!   subject's flat map at its jets) against the independent flat map at the plan's jets times
//!   `k^-j`.
//!
//! Cases ([`plan_cases`]): random parameters of [`crate::strategies::params_n`], 2 to 6
//! waypoints from a random start in a 4 m box, steps of 0.3 to 2 m in random directions,
//! durations the rest-to-rest time of a move at `0.05 g` (`2 sqrt(d / 0.05 g)`) times 1 to 2, no
//! shorter than the cable's pendulum period `2 pi sqrt(L / g)`; a constant heading, a yaw rate or
//! a yaw at every waypoint (within 1 rad of the first); the default smoothness `2n + 4`, minimum
//! snap. A case whose independent flat map has no state at some time of the dense grid is
//! skipped.

use nalgebra::Vector3;
use proptest::prelude::*;
use quadcable_plan::feasibility::SAMPLES_PER_DEGREE;
use quadcable_plan::{
    heading_from_yaw, Plan, Problem, Quantity, Report, Timing, Waypoint, DEFAULT_COST_DERIVATIVE,
};

use super::flat::{heading as heading_strategy, request_json};
use super::row::{CheckRow, Tally};
use super::subject::{draw, FlatSubject};
use crate::flat::{self, flat_order, offsets};
use crate::model::Params;
use crate::numdiff::{self, Options};
use crate::strategies;
use crate::trajectory::{Heading, Trajectory};
use crate::waypoints::{default_smoothness, Spec, Waypoints};

/// `plan: waypoints` (m): each side of a knot is rounded once from double-double, a few ulps
/// of the position.
pub const PLAN_WAYPOINT_TOL: f64 = 1e-12;
/// `plan: continuity`, relative to the order's natural scale: both sides are rounded once from
/// double-double (2 ulps of the scale) and the scale is sampled; 4500 ulps of room, far below
/// the 1e-9.
pub const PLAN_CONTINUITY_TOL: f64 = 1e-12;
/// `plan: derivatives`: the ratio `|gen - num| / (8 est + 1e-9 (|num| + scale))` (`est` the
/// difference's own error estimate), as `flat_rates`.
pub const PLAN_DERIVATIVES_TOL: f64 = 1.0;
/// `plan: feasibility report`, relative to the quantity's natural scale (the bound).
pub const PLAN_FEASIBILITY_TOL: f64 = 1e-9;
/// `plan: time scaling`, relative to the natural scales of tension and thrust: the subject's and
/// the independent flat maps agree within `flat_map`'s tolerance, and the jets differ only by the
/// rounding of `k^-j`.
pub const PLAN_SCALING_TOL: f64 = 1e-9;

/// One plan case: a model, a planned waypoints trajectory, its heading.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanCase {
    /// Model parameters.
    pub params: Params,
    /// The planned trajectory.
    pub waypoints: Waypoints,
    /// Its heading.
    pub heading: Heading,
}

/// Evaluates a plan's payload jets (orders `0..=order`) at local time `tau` of segment `s`:
/// the subject of the path rows ([`plan_jets`] is the plan's own).
pub type PathEval<'a> = dyn Fn(&Plan, usize, f64, usize) -> Vec<[f64; 3]> + 'a;

/// The plan's own evaluation, [`Plan::payload_jets_in`].
pub fn plan_jets(plan: &Plan, s: usize, tau: f64, order: usize) -> Vec<[f64; 3]> {
    plan.payload_jets_in(s, tau, order)
}

impl PlanCase {
    /// Number of links.
    pub fn links(&self) -> usize {
        self.params.links()
    }

    /// The plan.
    pub fn plan(&self) -> &Plan {
        self.waypoints.plan_ref()
    }

    /// `[b1d, b1d', b1d'']` at local time `tau` of segment `s` of `plan` (the case's plan or
    /// one scaled from it): the plan's yaws, or the case's own heading at that time.
    pub fn heading_at(&self, plan: &Plan, s: usize, tau: f64) -> [[f64; 3]; 3] {
        match plan.heading_in(s, tau) {
            Some(h) => h,
            None => {
                let k = plan.knots();
                self.heading.jets(k[s] + tau * (k[s + 1] - k[s]))
            }
        }
    }

    /// The independent flat map for `plan` at `(s, tau)`.
    pub fn independent(&self, plan: &Plan, s: usize, tau: f64) -> Result<flat::Flat, String> {
        let jets = plan.payload_jets_in(s, tau, flat_order(self.links()));
        self.independent_at(&jets, &self.heading_at(plan, s, tau))
    }

    /// The independent flat map at given jets.
    pub fn independent_at(
        &self,
        jets: &[[f64; 3]],
        heading: &[[f64; 3]; 3],
    ) -> Result<flat::Flat, String> {
        let v = |a: &[f64; 3]| Vector3::new(a[0], a[1], a[2]);
        let jet: Vec<Vector3<f64>> = jets.iter().map(v).collect();
        flat::flat_map(
            &self.params,
            &jet,
            &[v(&heading[0]), v(&heading[1]), v(&heading[2])],
        )
        .map_err(|e| e.to_string())
    }

    /// The case as a flat request (`quadcable flat` reads it), the knot times in `times`.
    pub fn json(&self) -> String {
        request_json(
            &self.params,
            Trajectory::Waypoints(self.waypoints.clone()),
            self.heading.clone(),
            self.plan().knots().to_vec(),
        )
    }
}

/// A heading for a plan: the flat rows' constant or yaw-rate headings, or (`None`) a yaw at
/// every waypoint.
fn plan_heading() -> impl Strategy<Value = Option<Heading>> {
    prop_oneof![
        2 => heading_strategy().prop_map(Some),
        1 => Just(None),
    ]
}

/// Deterministic plan cases for `n` links (module documentation), from the stream of
/// `(seed, n)`.
pub fn plan_cases(n: usize, count: usize, seed: u64) -> Vec<PlanCase> {
    let step = (
        strategies::unit_vector(),
        0.3..=2.0f64,
        1.0..=2.0f64,
        -1.0..=1.0f64,
    );
    let strategy = (
        strategies::params_n(n),
        (-2.0..=2.0f64, -2.0..=2.0f64, -2.0..=2.0f64),
        prop::collection::vec(step, 1..=5),
        plan_heading(),
        -1.0..=1.0f64,
    );
    draw(strategy, n, 4 * count, seed, 7)
        .into_iter()
        .filter_map(|(params, start, steps, heading, yaw0)| {
            let g = params.g.max(1.0);
            let period = 2.0 * std::f64::consts::PI * (params.li.iter().sum::<f64>() / g).sqrt();
            let mut p = [start.0, start.1, start.2];
            let mut points = vec![Waypoint {
                position: p,
                yaw: heading.is_none().then_some(yaw0),
                ..Waypoint::default()
            }];
            let mut times = vec![0.0];
            for (u, d, slow, yaw) in &steps {
                p = [p[0] + d * u.x, p[1] + d * u.y, p[2] + d * u.z];
                points.push(Waypoint {
                    position: p,
                    yaw: heading.is_none().then_some(yaw0 + yaw),
                    ..Waypoint::default()
                });
                let t = (2.0 * (d / (0.05 * g)).sqrt() * slow).max(period);
                times.push(times[times.len() - 1] + t);
            }
            let spec = Spec {
                problem: Problem {
                    waypoints: points,
                    timing: Timing::Times(times),
                    smoothness: default_smoothness(n),
                    cost_derivative: DEFAULT_COST_DERIVATIVE,
                },
                smoothness_given: false,
            };
            let waypoints = Waypoints::plan(spec, "trajectory").ok()?;
            let heading = match heading {
                Some(h) => h,
                None => Heading::Waypoints(waypoints.heading()?),
            };
            let case = PlanCase {
                params,
                waypoints,
                heading,
            };
            dense(&case, 1).ok().map(|_| case)
        })
        .take(count)
        .collect()
}

/// The natural scale of a quantity: `g sum m_i` for tensions, `M00 g` for the thrust, 1 for
/// the tilt (rad), `|Omega|` (rad/s) and the heading.
fn quantity_scale(p: &Params, q: Quantity) -> f64 {
    let g = p.g.max(1.0);
    match q {
        Quantity::Tension(_) => g * p.mi.iter().sum::<f64>(),
        Quantity::ThrustMin | Quantity::ThrustMax => (p.m + p.mi.iter().sum::<f64>()) * g,
        _ => 1.0,
    }
}

fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// The quantities of the report from the independent flat map, the tensions signed by the
/// orientation `orient` (`-1` once a link's direction has reversed).
fn quantities(f: &flat::Flat, b1d: &[f64; 3], orient: &[f64], n: usize) -> Vec<f64> {
    let r = &f.state.r;
    let b3 = [r[(0, 2)], r[(1, 2)], r[(2, 2)]];
    let cross = [
        b3[1] * b1d[2] - b3[2] * b1d[1],
        b3[2] * b1d[0] - b3[0] * b1d[2],
        b3[0] * b1d[1] - b3[1] * b1d[0],
    ];
    let mut v: Vec<f64> = (0..n).map(|i| orient[i] * f.tension[i]).collect();
    v.extend([
        f.input.f,
        f.input.f,
        b3[2].clamp(-1.0, 1.0).acos(),
        f.state.omega_body.norm(),
        norm(cross) / norm(*b1d),
    ]);
    v
}

/// The worst of every quantity ([`Quantity::all`] order) over a grid of `refine` times the
/// report's samples per segment, from the independent flat map; an error at the first time
/// without a state.
fn dense(case: &PlanCase, refine: usize) -> Result<Vec<f64>, String> {
    let n = case.links();
    let plan = case.plan();
    let per = SAMPLES_PER_DEGREE * plan.payload.degree() * refine;
    let all = Quantity::all(n);
    let mut worst: Vec<f64> = all
        .iter()
        .map(|q| {
            if q.lower_is_worse() {
                f64::INFINITY
            } else {
                f64::NEG_INFINITY
            }
        })
        .collect();
    let mut orient = vec![1.0; n];
    let mut last: Option<Vec<Vector3<f64>>> = None;
    for s in 0..plan.payload.segments() {
        for i in 0..=per {
            let tau = i as f64 / per as f64;
            let f = case
                .independent(plan, s, tau)
                .map_err(|e| format!("segment {s}, tau {tau}: {e}"))?;
            match &last {
                None => {
                    for (o, q) in orient.iter_mut().zip(&f.state.q) {
                        *o = if q.z >= 0.0 { 1.0 } else { -1.0 };
                    }
                }
                Some(prev) => {
                    for ((o, q), p) in orient.iter_mut().zip(&f.state.q).zip(prev) {
                        if q.dot(p) < 0.0 {
                            *o = -*o;
                        }
                    }
                }
            }
            last = Some(f.state.q.clone());
            let b1d = case.heading_at(plan, s, tau)[0];
            for ((w, q), v) in worst
                .iter_mut()
                .zip(&all)
                .zip(quantities(&f, &b1d, &orient, n))
            {
                *w = if q.lower_is_worse() {
                    w.min(v)
                } else {
                    w.max(v)
                };
            }
        }
    }
    Ok(worst)
}

/// The natural scale of every order `0..=order` along the plan: the largest `|x^(j)|` over the
/// report's sample grid (at least `1e-300`).
fn order_scales(eval: &PathEval, plan: &Plan, order: usize) -> Vec<f64> {
    let per = SAMPLES_PER_DEGREE * plan.payload.degree();
    let mut scale = vec![1e-300f64; order + 1];
    for s in 0..plan.payload.segments() {
        for i in 0..=per {
            let d = eval(plan, s, i as f64 / per as f64, order);
            for (j, v) in d.iter().enumerate() {
                scale[j] = scale[j].max(v.iter().fold(0.0f64, |a, x| a.max(x.abs())));
            }
        }
    }
    scale
}

/// `plan: waypoints`: `|x(t_k) - p_k|` (m) from both sides of every knot.
pub fn check_plan_waypoints(eval: &PathEval, cases: &[PlanCase]) -> CheckRow {
    let n = cases.first().map_or(0, PlanCase::links);
    let mut tally = Tally::new();
    for c in cases {
        let plan = c.plan();
        let points = &c.waypoints.problem().waypoints;
        let m = plan.payload.segments();
        let mut worst = (0.0f64, 0);
        for (k, w) in points.iter().enumerate() {
            let sides: Vec<(usize, f64)> = [(k.wrapping_sub(1), 1.0), (k, 0.0)]
                .into_iter()
                .filter(|&(s, _)| s < m)
                .collect();
            for (s, tau) in sides {
                let x = eval(plan, s, tau, 0)[0];
                let e = (0..3).fold(0.0f64, |a, i| a.max((x[i] - w.position[i]).abs()));
                if e.is_nan() || e > worst.0 {
                    worst = (e, k);
                }
            }
        }
        tally.record(worst.0, PLAN_WAYPOINT_TOL, || {
            format!(
                "waypoint {} missed by {:e} m; case {}",
                worst.1,
                worst.0,
                c.json()
            )
        });
    }
    tally.row(
        "plan: waypoints",
        n,
        PLAN_WAYPOINT_TOL,
        "|x(t_k) - p_k| (m), both sides of each knot",
    )
}

/// `plan: continuity`: the jump of every order `1..=K` at every interior knot over the order's
/// natural scale.
pub fn check_plan_continuity(eval: &PathEval, cases: &[PlanCase]) -> CheckRow {
    let n = cases.first().map_or(0, PlanCase::links);
    let mut tally = Tally::new();
    for c in cases {
        let plan = c.plan();
        let k = plan.smoothness;
        let scale = order_scales(eval, plan, k);
        let mut worst = (0.0f64, 0, 0);
        for knot in 1..plan.payload.segments() {
            let left = eval(plan, knot - 1, 1.0, k);
            let right = eval(plan, knot, 0.0, k);
            for j in 1..=k {
                for a in 0..3 {
                    let e = (left[j][a] - right[j][a]).abs() / scale[j];
                    if e.is_nan() || e > worst.0 {
                        worst = (e, knot, j);
                    }
                }
            }
        }
        tally.record(worst.0, PLAN_CONTINUITY_TOL, || {
            format!(
                "order {} jumps by {:e} of its scale at knot {}; case {}",
                worst.2,
                worst.0,
                worst.1,
                c.json()
            )
        });
    }
    tally.row(
        "plan: continuity",
        n,
        PLAN_CONTINUITY_TOL,
        "max_j |x^(j)(t_k-) - x^(j)(t_k+)| / max_t |x^(j)|, j = 1..K",
    )
}

/// `plan: derivatives`: at a time inside each segment (local time 0.3 to 0.7), Richardson
/// differences of the orders `0..K` against the orders `1..=K`; the step is `2^-4` of the
/// segment over its degree (rounded down to a power of two).
pub fn check_plan_derivatives(eval: &PathEval, cases: &[PlanCase]) -> CheckRow {
    let n = cases.first().map_or(0, PlanCase::links);
    let mut tally = Tally::new();
    for c in cases {
        let plan = c.plan();
        let k = plan.smoothness;
        let scale = order_scales(eval, plan, k);
        for (s, t_s) in plan.durations().iter().enumerate() {
            let tau = 0.3 + 0.4 * ((s as f64 * 0.618_034) % 1.0);
            let t0 = plan.knots()[s];
            let h = 2f64.powi((0.0625 * t_s / plan.payload.degree() as f64).log2().floor() as i32);
            let at = |t: f64| eval(plan, s, (t - t0) / t_s, k);
            let f = |t: &[f64]| -> Result<Vec<f64>, crate::chart::ChartError> {
                Ok(at(t[0])[..k].iter().flatten().copied().collect())
            };
            let opts = Options {
                output_floor: (0..k).flat_map(|j| [scale[j] * 1e-3; 3]).collect(),
                ..Options::default()
            };
            let t = t0 + tau * t_s;
            let num = match numdiff::try_jacobian_vec(f, &[t], &[h], &opts) {
                Ok(j) => j,
                Err(e) => {
                    tally.error(format!("{e}; case {}", c.json()));
                    continue;
                }
            };
            let gen = at(t);
            let mut worst = (0.0f64, 0);
            for j in 1..=k {
                for (a, g) in gen[j].iter().enumerate() {
                    let row = 3 * (j - 1) + a;
                    let (v, est) = (num.value[(row, 0)], num.error[(row, 0)]);
                    let x = (g - v).abs() / (8.0 * est + 1e-9 * (v.abs() + scale[j]));
                    if x.is_nan() || x > worst.0 {
                        worst = (x, j);
                    }
                }
            }
            tally.record(worst.0, PLAN_DERIVATIVES_TOL, || {
                format!(
                    "order {} at segment {s}, t = {t}: {:?} against the difference of order {} \
                     (h = {h:e} s); case {}",
                    worst.1,
                    gen[worst.1],
                    worst.1 - 1,
                    c.json()
                )
            });
        }
    }
    tally.row(
        "plan: derivatives",
        n,
        PLAN_DERIVATIVES_TOL,
        "|x^(j) - d/dt x^(j-1) (Richardson)| / (8 est + 1e-9 (|num| + scale))",
    )
}

/// `plan: feasibility report`: for each case and its report (same order), every reported worst
/// against the independent flat map at its time, and (a resolved report) the independent worst
/// over a grid four times denser than the base grid not beyond it, relative to the quantity's
/// natural scale (or the value, past it).
pub fn check_plan_feasibility(cases: &[PlanCase], reports: &[Report]) -> CheckRow {
    let n = cases.first().map_or(0, PlanCase::links);
    let mut tally = Tally::new();
    for (c, r) in cases.iter().zip(reports) {
        if let Some(f) = &r.failure {
            tally.error(format!(
                "the report has no state at t = {} s ({}); case {}",
                f.t,
                f.what,
                c.json()
            ));
            continue;
        }
        let grid = match dense(c, 4) {
            Ok(g) => g,
            Err(e) => {
                tally.error(format!("independent: {e}; case {}", c.json()));
                continue;
            }
        };
        let plan = c.plan();
        let mut worst = (0.0f64, String::new());
        for (w, g) in r.worst.iter().zip(&grid) {
            let q = w.quantity;
            let scale = quantity_scale(&c.params, q);
            // At the reported time: the tension signed as the report's (its orientation is
            // the sign of the reported value).
            let at = match c.independent(plan, w.segment, w.tau) {
                Ok(f) => {
                    let n = c.links();
                    let b1d = c.heading_at(plan, w.segment, w.tau)[0];
                    let sign = if w.value < 0.0 { -1.0 } else { 1.0 };
                    let orient = vec![sign; n];
                    let all = Quantity::all(n);
                    let i = all.iter().position(|x| *x == q).unwrap_or(0);
                    quantities(&f, &b1d, &orient, n)[i]
                }
                Err(e) => {
                    tally.error(format!(
                        "independent at t = {} s: {e}; case {}",
                        w.t,
                        c.json()
                    ));
                    continue;
                }
            };
            // Both flat maps round relative to the value: far past the natural scale (a cable
            // whipping through a near-slack link) the value is the scale.
            let here = (w.value - at).abs() / scale.max(at.abs());
            // A report that could not resolve its grid is infeasible (`Report::feasible`), its
            // worst values lower bounds: checked at their times only.
            let beyond = if !r.resolved {
                0.0
            } else if q.lower_is_worse() {
                w.value - g
            } else {
                g - w.value
            }
            .max(0.0)
                / scale;
            for (e, what) in [
                (
                    here,
                    format!(
                        "{} = {:e} at t = {} s, independent {at:e}",
                        q.name(),
                        w.value,
                        w.t
                    ),
                ),
                (
                    beyond,
                    format!(
                        "{}: reported worst {:e}, the denser grid {g:e}",
                        q.name(),
                        w.value
                    ),
                ),
            ] {
                if e.is_nan() || e > worst.0 {
                    worst = (e, what);
                }
            }
        }
        tally.record(worst.0, PLAN_FEASIBILITY_TOL, || {
            format!("{}; case {}", worst.1, c.json())
        });
    }
    tally.row(
        "plan: feasibility report",
        n,
        PLAN_FEASIBILITY_TOL,
        "|worst - independent(t)|, (independent 4x grid beyond worst) / scale",
    )
}

/// `plan: time scaling`: for `k` in `[1, 4]` and a time in each segment, the subject's flat
/// map at the jets of `scale(plan, k)` against the independent flat map at the plan's jets
/// times `k^-j` (the heading's derivatives likewise), tensions over `g sum m_i` and the thrust
/// over `M00 g`.
pub fn check_plan_scaling(
    subject: &dyn FlatSubject,
    scale: &dyn Fn(&Plan, f64) -> Plan,
    cases: &[PlanCase],
) -> CheckRow {
    let n = subject.links();
    let mut tally = Tally::new();
    for (ci, c) in cases.iter().enumerate() {
        let plan = c.plan();
        let k = 1.0 + 3.0 * ((ci as f64 * 0.618_034 + 0.3) % 1.0);
        let slow = scale(plan, k);
        let order = flat_order(n);
        let mut worst = (0.0f64, String::new());
        for s in 0..plan.payload.segments() {
            let tau = 0.1 + 0.8 * ((s as f64 * 0.414_214 + 0.2) % 1.0);
            let jets: Vec<f64> = slow
                .payload_jets_in(s, tau, order)
                .into_iter()
                .flatten()
                .collect();
            let h = c.heading_at(&slow, s, tau);
            let b1d: Vec<f64> = h.iter().flatten().copied().collect();
            let out = match subject.flat_map(&c.params, &jets, &b1d) {
                Ok(o) if o[0] == 0.0 => o,
                Ok(o) => {
                    tally.error(format!(
                        "subject status {} at segment {s}; case {}",
                        o[0],
                        c.json()
                    ));
                    continue;
                }
                Err(e) => {
                    tally.error(format!("subject: {e}; case {}", c.json()));
                    continue;
                }
            };
            let mut f = 1.0;
            let base: Vec<[f64; 3]> = plan
                .payload_jets_in(s, tau, order)
                .into_iter()
                .map(|d| {
                    let v = d.map(|x| x * f);
                    f /= k;
                    v
                })
                .collect();
            let heading = match plan.yaw.as_ref() {
                Some(y) => {
                    let mut d = [0.0; 3];
                    y.segment_derivatives(s, tau, 2, &mut d);
                    heading_from_yaw([d[0], d[1] / k, d[2] / (k * k)])
                }
                None => h,
            };
            let ind = match c.independent_at(&base, &heading) {
                Ok(f) => f,
                Err(e) => {
                    tally.error(format!("independent: {e}; case {}", c.json()));
                    continue;
                }
            };
            let ts = quantity_scale(&c.params, Quantity::Tension(1));
            let fs = quantity_scale(&c.params, Quantity::ThrustMax);
            let mut push = |e: f64, what: String| {
                if e.is_nan() || e > worst.0 {
                    worst = (e, what);
                }
            };
            push(
                (out[offsets::thrust(n)] - ind.input.f).abs() / fs,
                format!(
                    "thrust at segment {s}, k = {k}: {} against {}",
                    out[offsets::thrust(n)],
                    ind.input.f
                ),
            );
            for i in 0..n {
                let t = out[offsets::tension(n) + i];
                push(
                    (t - ind.tension[i]).abs() / ts,
                    format!(
                        "T_{} at segment {s}, k = {k}: {t} against {}",
                        i + 1,
                        ind.tension[i]
                    ),
                );
            }
        }
        tally.record(worst.0, PLAN_SCALING_TOL, || {
            format!("{}; case {}", worst.1, c.json())
        });
    }
    tally.row(
        "plan: time scaling",
        n,
        PLAN_SCALING_TOL,
        "|T_i, f of the slowed plan - independent at k^-j jets| / scale",
    )
}
