//! Durations from limits: an initial split by distance ([`Problem::initial_durations`]), then
//! one time scale `k` for every segment, the smallest that makes the plan feasible.
//!
//! A plan run `k` times slower has every derivative of order `j` multiplied by `k^-j`; as `k`
//! grows it tends to the hover at its waypoints, so feasibility is monotone enough in `k` to
//! bisect: first the hover itself is checked (a limit the hover violates, or only meets with
//! equality, no duration can meet: a typed error naming it), then `k` is doubled or halved from
//! 1 until the verdict changes, then bisected in `log k` until the bracket is within
//! [`SCALE_TOLERANCE`]. When the waypoints give nonzero velocities or accelerations the plan is
//! re-solved at each `k` (those stay fixed); otherwise the scaled plan is exact and no solve is
//! repeated.

use crate::error::{num, ErrorKind, PlanError};
use crate::feasibility::{
    report, report_with, FlatOracle, Margins, Options, Quantity, Report, Sample, SampleCache,
};
use crate::plan::{heading_from_yaw, Plan};
use crate::problem::{Problem, Timing};

/// The bisection stops when `k_feasible / k_infeasible <= 1 + SCALE_TOLERANCE`.
pub const SCALE_TOLERANCE: f64 = 1e-3;
/// Doubling or halving stops after this many steps (`k` in `2^-40..2^40`).
pub const MAX_SCALE_STEPS: i32 = 40;

/// Durations found from limits.
#[derive(Clone, Debug, PartialEq)]
pub struct Allocation {
    /// The feasible plan at the smallest scale found.
    pub plan: Plan,
    /// Its feasibility report.
    pub report: Report,
    /// The limits with their defaults.
    pub margins: Margins,
    /// The scale `k` of the initial durations.
    pub scale: f64,
    /// The largest infeasible scale tried (`scale / lower <= 1 + SCALE_TOLERANCE`).
    pub lower: f64,
    /// The initial durations (distance rule).
    pub initial: Vec<f64>,
    /// The flat map at hover at the first waypoint.
    pub hover: Sample,
    /// Feasibility reports computed.
    pub trials: usize,
}

/// The hover at the first waypoint (payload at rest there, the heading of the plan's first yaw
/// or the oracle's own at the start time).
pub fn hover(problem: &Problem, oracle: &dyn FlatOracle) -> Result<Sample, PlanError> {
    let n = oracle.links();
    let mut jets = vec![[0.0; 3]; 2 * n + 5];
    jets[0] = problem.waypoints[0].position;
    let heading = problem.waypoints[0]
        .yaw
        .map(|y| heading_from_yaw([y, 0.0, 0.0]));
    oracle
        .sample(problem.start(), &jets, heading.as_ref())
        .map_err(|e| {
            PlanError::new(
                ErrorKind::Oracle,
                "points[0]",
                "(hover)",
                format!("the flat map has no hover state at the first waypoint: {e}"),
            )
        })
}

/// Refuses margins the hover does not meet strictly: no duration can meet them.
pub fn check_hover(margins: &Margins, hover: &Sample) -> Result<(), PlanError> {
    let orient = vec![1.0; hover.tension.len()];
    for q in Quantity::all(hover.tension.len()) {
        let Some(limit) = margins.limit(q) else {
            continue;
        };
        let v = q.value(hover, &orient);
        let strict = if q.lower_is_worse() {
            v > limit
        } else {
            v < limit
        };
        if !strict {
            let what = match q {
                Quantity::Tension(i) => format!("link {i} hangs with tension {} N", num(v)),
                Quantity::ThrustMin | Quantity::ThrustMax => {
                    format!("the thrust is the weight, {} N", num(v))
                }
                Quantity::Tilt => format!("the tilt is {}", num(v)),
                Quantity::Omega => format!("|Omega| is {} rad/s (the heading's own rate)", num(v)),
                Quantity::Heading => format!("|b3 x b1d| / |b1d| is {}", num(v)),
            };
            return Err(PlanError::new(
                ErrorKind::Unreachable,
                q.limit_field(),
                num(limit),
                format!(
                    "no duration can meet it: at hover, which a plan tends to as it slows, \
                     {what}"
                ),
            ));
        }
    }
    Ok(())
}

/// Finds the smallest time scale of the initial durations that makes the plan feasible
/// (module documentation). The problem must be timed by [`Timing::Limits`].
pub fn allocate(problem: &Problem, oracle: &dyn FlatOracle) -> Result<Allocation, PlanError> {
    problem.validate()?;
    let (start, limits) = match &problem.timing {
        Timing::Limits { start, limits } => (*start, limits),
        _ => {
            return Err(PlanError::new(
                ErrorKind::Timing,
                "limits",
                "(missing)",
                "the plan is timed explicitly: nothing to allocate",
            ))
        }
    };
    let hover = hover(problem, oracle)?;
    let margins = Margins::resolve(limits, &hover);
    check_hover(&margins, &hover)?;
    let initial = problem.initial_durations();
    let times_at = |k: f64| {
        let mut t = vec![start];
        for d in &initial {
            let last = t[t.len() - 1];
            t.push(last + k * d);
        }
        t
    };
    let base = Plan::with_times(problem, &times_at(1.0))?;
    let exact = problem.at_rest();
    let cache = exact.then(|| SampleCache::new(&base, oracle.links()));
    let mut trials = 0;
    let mut check = |k: f64| -> Result<(Plan, Report), PlanError> {
        let plan = if exact {
            base.scaled(k)
        } else {
            Plan::with_times(problem, &times_at(k))?
        };
        let opts = Options {
            cache: cache.as_ref().map(|c| (c, k)),
            refine_all: false,
        };
        let r = report_with(&plan, oracle, &margins, &opts);
        trials += 1;
        Ok((plan, r))
    };
    let first = check(1.0)?;
    let (mut lo, mut hi) = if first.1.feasible() {
        let mut hi = (1.0, first);
        let mut k = 0.5;
        loop {
            let c = check(k)?;
            if !c.1.feasible() {
                break (k, hi);
            }
            hi = (k, c);
            if k < 2f64.powi(-MAX_SCALE_STEPS) {
                return Err(PlanError::new(
                    ErrorKind::Infeasible,
                    "limits",
                    "(limits)",
                    format!(
                        "no limit binds: every scale down to 2^-{MAX_SCALE_STEPS} of the \
                         initial durations is feasible (give a duration instead)"
                    ),
                ));
            }
            k /= 2.0;
        }
    } else {
        let mut k = 2.0;
        loop {
            let c = check(k)?;
            if c.1.feasible() {
                break (k / 2.0, (k, c));
            }
            if k > 2f64.powi(MAX_SCALE_STEPS) {
                return Err(never_feasible(&c.1, k));
            }
            k *= 2.0;
        }
    };
    while hi.0 / lo > 1.0 + SCALE_TOLERANCE {
        let mid = (lo * hi.0).sqrt();
        let c = check(mid)?;
        if c.1.feasible() {
            hi = (mid, c);
        } else {
            lo = mid;
        }
    }
    // The plan at the scale found, solved at its own times (what its trajectory JSON
    // reproduces), and its full report.
    let mut scale = hi.0;
    let mut plan = Plan::with_times(problem, &times_at(scale))?;
    let mut report = report(&plan, oracle, &margins);
    // The search refined only the quantities near their bounds: should the full report find
    // one past its bound after all, slow down by the tolerance until it does not.
    let mut steps = 0;
    while !report.feasible() {
        steps += 1;
        if steps > 100 {
            return Err(never_feasible(&report, scale));
        }
        lo = scale;
        scale *= 1.0 + SCALE_TOLERANCE;
        plan = Plan::with_times(problem, &times_at(scale))?;
        report = crate::feasibility::report(&plan, oracle, &margins);
        trials += 1;
    }
    Ok(Allocation {
        plan,
        report,
        margins,
        scale,
        lower: lo,
        initial,
        hover,
        trials,
    })
}

/// The error when no scale up to `k` is feasible: the failure or the binding limit there.
fn never_feasible(r: &Report, k: f64) -> PlanError {
    if let Some(f) = &r.failure {
        return PlanError::new(
            ErrorKind::Infeasible,
            "limits",
            "(limits)",
            format!(
                "the flat map has no state at t = {} s (segment {}: {}) at every scale up to \
                 {} times the initial durations",
                num(f.t),
                f.segment,
                f.what,
                num(k)
            ),
        );
    }
    match r.worst.iter().find(|w| !w.satisfied) {
        Some(w) => PlanError::new(
            ErrorKind::Infeasible,
            w.quantity.limit_field(),
            w.limit.map_or("(none)".into(), num),
            format!(
                "not met at any scale up to {} times the initial durations (worst {} = {} at \
                 t = {} s)",
                num(k),
                w.quantity.name(),
                num(w.value),
                num(w.t)
            ),
        ),
        None if !r.resolved => PlanError::new(
            ErrorKind::Infeasible,
            "limits",
            "(limits)",
            format!(
                "the feasibility grid does not resolve the flat map's quantities at any scale up \
                 to {} times the initial durations ({} samples per segment): the path moves \
                 the cable faster than it can be checked",
                num(k),
                r.samples_per_segment
            ),
        ),
        None => PlanError::new(
            ErrorKind::Infeasible,
            "limits",
            "(limits)",
            "not feasible at any scale tried",
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::feasibility::{Degeneracy, Sample};
    use crate::problem::{Limits, Waypoint, DEFAULT_COST_DERIVATIVE};

    const G: f64 = 9.81;

    /// A stand-in flat map (not a model of the cable): a payload of 0.1 kg under a rigid
    /// quadrotor of 0.5 kg, both accelerating with the payload, so that the tension is
    /// `0.1 |g e3 - a|`, the thrust `0.6 |g e3 - a|`, `b3` and the link along `g e3 - a`, and
    /// `Omega = b3 x b3'`. Smooth in the jets, which is all the report needs.
    struct Rigid;

    fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
    }

    fn norm(a: [f64; 3]) -> f64 {
        (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
    }

    impl FlatOracle for Rigid {
        fn links(&self) -> usize {
            1
        }
        fn sample(
            &self,
            _t: f64,
            payload: &[[f64; 3]],
            heading: Option<&[[f64; 3]; 3]>,
        ) -> Result<Sample, Degeneracy> {
            let w = sub([0.0, 0.0, G], payload[2]);
            let wd = [-payload[3][0], -payload[3][1], -payload[3][2]];
            let s = norm(w);
            if s < 1e-9 {
                return Err(Degeneracy::Slack { link: 1 });
            }
            let u = w.map(|x| x / s);
            let ud: Vec<f64> = (0..3)
                .map(|i| (wd[i] - u[i] * (u[0] * wd[0] + u[1] * wd[1] + u[2] * wd[2])) / s)
                .collect();
            let omega = [
                u[1] * ud[2] - u[2] * ud[1],
                u[2] * ud[0] - u[0] * ud[2],
                u[0] * ud[1] - u[1] * ud[0],
            ];
            Ok(Sample {
                tension: vec![0.1 * s],
                direction: vec![u],
                thrust: 0.6 * s,
                b3: u,
                omega,
                b1d: heading.map_or([1.0, 0.0, 0.0], |h| h[0]),
            })
        }
    }

    fn problem(limits: Limits) -> Problem {
        let points = [
            [0.0, 0.0, 0.0],
            [1.0, 0.5, -0.3],
            [2.0, -0.5, 0.2],
            [3.0, 0.0, 0.0],
        ];
        Problem {
            waypoints: points
                .iter()
                .map(|&p| Waypoint {
                    position: p,
                    ..Waypoint::default()
                })
                .collect(),
            timing: Timing::Limits { start: 0.0, limits },
            smoothness: 6,
            cost_derivative: DEFAULT_COST_DERIVATIVE,
        }
    }

    /// The worst value of `q` over a grid `refine` times denser than the report's.
    fn dense(plan: &Plan, q: Quantity, refine: usize) -> f64 {
        let per = crate::feasibility::SAMPLES_PER_DEGREE * plan.payload.degree() * refine;
        let mut worst = if q.lower_is_worse() {
            f64::INFINITY
        } else {
            f64::NEG_INFINITY
        };
        for s in 0..plan.payload.segments() {
            for i in 0..=per {
                let tau = i as f64 / per as f64;
                let jets = plan.payload_jets_in(s, tau, 6);
                let sample = Rigid.sample(0.0, &jets, None).expect("state");
                let v = q.value(&sample, &[1.0]);
                worst = if q.lower_is_worse() {
                    worst.min(v)
                } else {
                    worst.max(v)
                };
            }
        }
        worst
    }

    #[test]
    fn the_report_finds_the_worst_of_every_quantity() {
        let p = problem(Limits::default());
        let times = [0.0, 0.9, 1.7, 2.8];
        let plan = Plan::with_times(&p, &times).expect("planned");
        let hover = hover(&p, &Rigid).expect("hover");
        let margins = Margins::resolve(&Limits::default(), &hover);
        let r = report(&plan, &Rigid, &margins);
        for q in [
            Quantity::Tension(1),
            Quantity::ThrustMax,
            Quantity::Tilt,
            Quantity::Omega,
        ] {
            let w = r.worst.iter().find(|w| w.quantity == q).expect("entry");
            let d = dense(&plan, q, 16);
            // Refined: at least as bad as any sample of a grid 16 times denser.
            let worse = if q.lower_is_worse() {
                d - w.value
            } else {
                w.value - d
            };
            assert!(
                worse >= -1e-12 * d.abs(),
                "{}: report {} dense {d}",
                q.name(),
                w.value
            );
            // The reported time is where the value is.
            let at = plan.payload_jets(w.t, 6);
            let v = q.value(&Rigid.sample(w.t, &at, None).expect("state"), &[1.0]);
            assert!(
                (v - w.value).abs() < 1e-9 * v.abs().max(1e-9),
                "{}",
                q.name()
            );
        }
        assert!(r.feasible(), "{r:?}");
    }

    /// [`Rigid`] with `omega_z` raised by `bump(t)`: a feature of the flat map narrower than the
    /// base grid, which a report must resolve (or say it cannot).
    struct Bumped<F: Fn(f64) -> f64>(F);

    impl<F: Fn(f64) -> f64> FlatOracle for Bumped<F> {
        fn links(&self) -> usize {
            1
        }
        fn sample(
            &self,
            t: f64,
            payload: &[[f64; 3]],
            heading: Option<&[[f64; 3]; 3]>,
        ) -> Result<Sample, Degeneracy> {
            let mut s = Rigid.sample(t, payload, heading)?;
            s.omega[2] += (self.0)(t);
            Ok(s)
        }
    }

    /// A peak of `|Omega|` of width a third of the base spacing, centred between two base samples,
    /// is found by the refined grid and the golden-section search; an oscillation faster than
    /// a spacing of 1/16 of the base one resolves leaves the report unresolved, and so
    /// infeasible.
    #[test]
    fn the_report_refines_its_grid_until_it_resolves_the_quantities() {
        let p = problem(Limits::default());
        let times = [0.0, 0.9, 1.7, 2.8];
        let plan = Plan::with_times(&p, &times).expect("planned");
        let hover = hover(&p, &Rigid).expect("hover");
        let margins = Margins::resolve(&Limits::default(), &hover);
        let base = crate::feasibility::SAMPLES_PER_DEGREE * plan.payload.degree();
        let h = 0.9 / base as f64;
        let centre = ((0.3 / h).round() + 0.5) * h;
        let height = 50.0;
        let peak = Bumped(|t: f64| height * (-((t - centre) / (h / 3.0)).powi(2)).exp());
        let r = report(&plan, &peak, &margins);
        let w = r
            .worst
            .iter()
            .find(|w| w.quantity == Quantity::Omega)
            .expect("omega");
        let at = plan.payload_jets(centre, 6);
        let want = peak.sample(centre, &at, None).expect("state");
        let want = norm(want.omega);
        assert!(r.resolved && r.samples_per_segment > base + 1, "{r:?}");
        assert!(
            (w.value - want).abs() < 1e-6 * want,
            "{} against {want}",
            w.value
        );
        // The base grid alone misses it by far.
        let base_only = Options {
            cache: None,
            refine_all: false,
        };
        let coarse = report_with(&plan, &peak, &margins, &base_only);
        let c = coarse
            .worst
            .iter()
            .find(|w| w.quantity == Quantity::Omega)
            .expect("omega");
        assert!(c.value < 0.5 * want, "{}", c.value);

        let fast = Bumped(|t: f64| {
            5.0 * (1.0 + (2.0 * std::f64::consts::PI * t / (h / (9.0 + std::f64::consts::E))).sin())
        });
        let r = report(&plan, &fast, &margins);
        assert!(!r.resolved && !r.feasible(), "{r:?}");
        assert!(r.evaluations > 2 * base, "{}", r.evaluations);
    }

    #[test]
    fn a_link_through_zero_tension_is_negative() {
        // Down by 2 m in 0.6 s: the payload falls faster than g in the middle.
        let mut p = problem(Limits::default());
        p.waypoints = vec![
            Waypoint {
                position: [0.0, 0.0, 0.0],
                ..Waypoint::default()
            },
            Waypoint {
                position: [0.0, 0.0, 2.0],
                ..Waypoint::default()
            },
        ];
        let plan = Plan::with_times(&p, &[0.0, 0.6]).expect("planned");
        let hover = hover(&p, &Rigid).expect("hover");
        let r = report(&plan, &Rigid, &Margins::resolve(&Limits::default(), &hover));
        let t = r
            .worst
            .iter()
            .find(|w| w.quantity == Quantity::Tension(1))
            .expect("tension");
        assert!(t.value < 0.0 && !r.feasible(), "{t:?}");
    }

    fn binding(limits: Limits, q: Quantity, field: &str) {
        let p = problem(limits);
        let a = allocate(&p, &Rigid).expect("allocated");
        assert!(a.report.feasible());
        assert!(a.scale / a.lower <= 1.0 + SCALE_TOLERANCE);
        let w = a.report.binding().expect("a binding limit");
        assert_eq!(w.quantity, q, "{:?}", a.report);
        assert_eq!(q.limit_field(), field);
        // 1 % faster is infeasible, checked on a grid 8 times denser than the report's.
        let faster = a.plan.scaled(1.0 / 1.01);
        let d = dense(&faster, q, 8);
        assert!(!a.margins.meets(q, d), "{} at 1 % faster: {d}", q.name());
        let limit = w.limit.expect("bound");
        assert!((w.value - limit).abs() < 0.01 * limit, "{w:?}");
    }

    #[test]
    fn scaling_finds_the_smallest_feasible_scale() {
        binding(
            Limits {
                thrust: Some([0.0, 7.0]),
                ..Limits::default()
            },
            Quantity::ThrustMax,
            "limits.thrust[1]",
        );
        binding(
            Limits {
                tension_min: Some(0.8),
                ..Limits::default()
            },
            Quantity::Tension(1),
            "limits.tension_min",
        );
    }

    #[test]
    fn limits_no_duration_meets_are_named() {
        for (limits, field) in [
            (
                Limits {
                    thrust: Some([0.0, 5.0]),
                    ..Limits::default()
                },
                "limits.thrust[1]",
            ),
            (
                Limits {
                    thrust: Some([6.0, 9.0]),
                    ..Limits::default()
                },
                "limits.thrust[0]",
            ),
            (
                Limits {
                    tension_min: Some(0.99),
                    ..Limits::default()
                },
                "limits.tension_min",
            ),
        ] {
            let e = allocate(&problem(limits), &Rigid).expect_err("unreachable");
            assert_eq!(
                (e.kind, e.field.as_str()),
                (ErrorKind::Unreachable, field),
                "{e}"
            );
        }
    }
}
