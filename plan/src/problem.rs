//! What a plan is asked for: the waypoints (a position, optionally a time, a velocity, an
//! acceleration and a yaw), how the plan is timed, the limits, the smoothness; the documented
//! size limits, and the validation that names the refused field before any work starts.

use crate::error::{num, num3, ErrorKind, PlanError};
use crate::solve::KnotData;

/// Most waypoints a plan takes (99 segments): the solve is `O(m K^3)`, the feasibility sampling
/// `O(m N^2)` per trial scale.
pub const MAX_WAYPOINTS: usize = 100;
/// Smallest smoothness (a velocity and an acceleration at a waypoint need orders 1 and 2).
pub const MIN_SMOOTHNESS: usize = 2;
/// Largest smoothness, `2 * 64 + 8` (degree 273): `n = 64` links with four orders to spare.
pub const MAX_SMOOTHNESS: usize = 136;
/// Smoothness of the yaw channel: `C^6`, four orders above what the flat map reads of the
/// heading (`b1d''`), so that the heading never limits the closed loop's smoothness
/// (`docs/planning.md`).
pub const YAW_SMOOTHNESS: usize = 6;
/// Cost derivative of the yaw channel: minimum jerk, the smoothest `C^2` path.
pub const YAW_COST_DERIVATIVE: usize = 3;
/// Default cost derivative: minimum snap (`docs/planning.md`: the natural spline `r = K + 1`
/// oscillates through many waypoints; snap keeps the velocities and accelerations of the
/// waypoints' scale).
pub const DEFAULT_COST_DERIVATIVE: usize = 4;
/// Smallest cost derivative.
pub const MIN_COST_DERIVATIVE: usize = 2;

/// One waypoint of the payload.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Waypoint {
    /// Position (m).
    pub position: [f64; 3],
    /// Time at the waypoint (s), when the waypoints carry the timing.
    pub time: Option<f64>,
    /// Velocity at the waypoint (m/s); zero at the first and last when not given.
    pub velocity: Option<[f64; 3]>,
    /// Acceleration at the waypoint (m/s^2); zero at the first and last when not given.
    pub acceleration: Option<[f64; 3]>,
    /// Heading angle about `e3` (rad), at every waypoint or at none.
    pub yaw: Option<f64>,
}

/// Feasibility limits along the plan (`docs/trajectory-json.md`, `limits`).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Limits {
    /// `[f_min, f_max]` (N).
    pub thrust: Option<[f64; 2]>,
    /// Smallest tension of every link (N); default [`DEFAULT_TENSION_FRACTION`] of the
    /// smallest hover tension.
    pub tension_min: Option<f64>,
    /// Largest tilt of `b3` from `e3` (rad).
    pub tilt_max: Option<f64>,
    /// Largest `|Omega|` (rad/s).
    pub omega_max: Option<f64>,
    /// Smallest `|b3 x b1d| / |b1d|` (the heading defined); default [`DEFAULT_HEADING_MIN`].
    pub heading_min: Option<f64>,
}

/// Default tension margin: this fraction of the smallest link tension at hover (the tip link's,
/// `m_n g`).
pub const DEFAULT_TENSION_FRACTION: f64 = 0.05;
/// Default smallest `|b3 x b1d| / |b1d|`.
pub const DEFAULT_HEADING_MIN: f64 = 0.1;

/// How the plan is timed: exactly one way.
#[derive(Clone, Debug, PartialEq)]
pub enum Timing {
    /// The time of every waypoint, `t_0 < ... < t_m`.
    Times(Vec<f64>),
    /// The times the waypoints carry (`Waypoint::time`): the first and the last at least;
    /// untimed ones in between by the distance rule inside their timed interval.
    PointTimes,
    /// Segment durations from `start`.
    Durations {
        /// Time of the first waypoint (s).
        start: f64,
        /// `T_1..T_m` (s).
        durations: Vec<f64>,
    },
    /// A total duration, split by the distance rule.
    Duration {
        /// Time of the first waypoint (s).
        start: f64,
        /// Total (s).
        total: f64,
    },
    /// Durations found from the limits (an initial split by the distance rule, then one time
    /// scale).
    Limits {
        /// Time of the first waypoint (s).
        start: f64,
        /// The limits.
        limits: Limits,
    },
}

/// A waypoint problem: waypoints, timing, smoothness `K` (the path is `C^K`, of degree
/// `2K + 1`), cost derivative `r` (the path minimizes `int |x^(r)|^2`).
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    /// The waypoints, in order.
    pub waypoints: Vec<Waypoint>,
    /// How the plan is timed.
    pub timing: Timing,
    /// Smoothness `K`.
    pub smoothness: usize,
    /// Cost derivative `r`, `MIN_COST_DERIVATIVE..=K + 1` ([`DEFAULT_COST_DERIVATIVE`]).
    pub cost_derivative: usize,
}

fn finite(field: &str, x: f64) -> Result<(), PlanError> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(PlanError::new(
            ErrorKind::NonFinite,
            field,
            num(x),
            "not a finite number",
        ))
    }
}

fn finite3(field: &str, a: &[f64; 3]) -> Result<(), PlanError> {
    for (k, &x) in a.iter().enumerate() {
        finite(&format!("{field}[{k}]"), x)?;
    }
    Ok(())
}

fn positive(field: &str, x: f64) -> Result<(), PlanError> {
    finite(field, x)?;
    if x > 0.0 {
        Ok(())
    } else {
        Err(PlanError::new(
            ErrorKind::Order,
            field,
            num(x),
            "must be positive",
        ))
    }
}

fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

impl Limits {
    /// Refuses limits that contradict each other or the physics.
    pub fn validate(&self) -> Result<(), PlanError> {
        let bad = |field: &str, x: f64, reason: &str| {
            Err(PlanError::new(
                ErrorKind::Contradiction,
                format!("limits.{field}"),
                num(x),
                reason,
            ))
        };
        if let Some([lo, hi]) = self.thrust {
            finite("limits.thrust[0]", lo)?;
            finite("limits.thrust[1]", hi)?;
            if lo < 0.0 {
                return bad(
                    "thrust[0]",
                    lo,
                    "f_min must be >= 0 (rotors push, never pull)",
                );
            }
            if hi <= lo {
                return bad(
                    "thrust[1]",
                    hi,
                    &format!("f_max must be above f_min = {}", num(lo)),
                );
            }
        }
        if let Some(t) = self.tension_min {
            finite("limits.tension_min", t)?;
            if t <= 0.0 {
                return bad(
                    "tension_min",
                    t,
                    "must be positive: a cable carries no compression",
                );
            }
        }
        if let Some(a) = self.tilt_max {
            finite("limits.tilt_max", a)?;
            if !(a > 0.0 && a <= std::f64::consts::PI) {
                return bad("tilt_max", a, "must be in (0, pi] rad");
            }
        }
        if let Some(w) = self.omega_max {
            finite("limits.omega_max", w)?;
            if w <= 0.0 {
                return bad("omega_max", w, "must be positive");
            }
        }
        if let Some(h) = self.heading_min {
            finite("limits.heading_min", h)?;
            if !(h > 0.0 && h < 1.0) {
                return bad(
                    "heading_min",
                    h,
                    "must be in (0, 1) (the sine of the angle between b3 and b1d)",
                );
            }
        }
        Ok(())
    }
}

impl Problem {
    /// Number of segments.
    pub fn segments(&self) -> usize {
        self.waypoints.len().saturating_sub(1)
    }

    /// Every check that needs no flat map: counts and sizes against their limits, finite
    /// numbers, one timing, increasing times, no repeated waypoint without time between, a yaw at
    /// every waypoint or none, consistent limits.
    pub fn validate(&self) -> Result<(), PlanError> {
        let count = self.waypoints.len();
        if count < 2 {
            return Err(PlanError::new(
                ErrorKind::Limit,
                "points",
                format!("{count} waypoint{}", if count == 1 { "" } else { "s" }),
                "fewer than two waypoints: a path needs a start and an end",
            ));
        }
        if count > MAX_WAYPOINTS {
            return Err(PlanError::new(
                ErrorKind::Limit,
                "points",
                format!("{count} waypoints"),
                format!("more than the limit of {MAX_WAYPOINTS} waypoints"),
            ));
        }
        if !(MIN_SMOOTHNESS..=MAX_SMOOTHNESS).contains(&self.smoothness) {
            return Err(PlanError::new(
                ErrorKind::Limit,
                "smoothness",
                self.smoothness.to_string(),
                format!("outside {MIN_SMOOTHNESS}..={MAX_SMOOTHNESS}"),
            ));
        }
        if !(MIN_COST_DERIVATIVE..=self.smoothness + 1).contains(&self.cost_derivative) {
            return Err(PlanError::new(
                ErrorKind::Limit,
                "cost_derivative",
                self.cost_derivative.to_string(),
                format!(
                    "outside {MIN_COST_DERIVATIVE}..=smoothness + 1 = {}",
                    self.smoothness + 1
                ),
            ));
        }
        let has_yaw = self.waypoints[0].yaw.is_some();
        for (k, w) in self.waypoints.iter().enumerate() {
            let f = |name: &str| format!("points[{k}].{name}");
            finite3(&f("position"), &w.position)?;
            if let Some(v) = &w.velocity {
                finite3(&f("velocity"), v)?;
            }
            if let Some(a) = &w.acceleration {
                finite3(&f("acceleration"), a)?;
            }
            if let Some(t) = w.time {
                finite(&f("time"), t)?;
                if self.timing != Timing::PointTimes {
                    return Err(PlanError::new(
                        ErrorKind::Timing,
                        f("time"),
                        num(t),
                        "the plan is already timed (times, durations, duration or limits): \
                         give one timing",
                    ));
                }
            }
            match (w.yaw, has_yaw) {
                (Some(y), true) => finite(&f("yaw"), y)?,
                (None, false) => {}
                (Some(y), false) => {
                    return Err(PlanError::new(
                        ErrorKind::Timing,
                        f("yaw"),
                        num(y),
                        "points[0] has no yaw: give a yaw at every waypoint or at none",
                    ))
                }
                (None, true) => {
                    return Err(PlanError::new(
                        ErrorKind::Timing,
                        f("yaw"),
                        "(missing)",
                        "points[0] has a yaw: give a yaw at every waypoint or at none",
                    ))
                }
            }
        }
        match &self.timing {
            Timing::Times(times) => {
                if times.len() != count {
                    return Err(PlanError::new(
                        ErrorKind::Timing,
                        "times",
                        format!("{} times", times.len()),
                        format!("expected one time per waypoint ({count})"),
                    ));
                }
                increasing("times", times)?;
            }
            Timing::PointTimes => {
                for k in [0, count - 1] {
                    if self.waypoints[k].time.is_none() {
                        return Err(PlanError::new(
                            ErrorKind::Timing,
                            format!("points[{k}].time"),
                            "(missing)",
                            "waypoints that carry times need one at the first and the last",
                        ));
                    }
                }
                for w in self.timed().windows(2) {
                    let ((_, a), (k, b)) = (w[0], w[1]);
                    if b <= a {
                        return Err(PlanError::new(
                            ErrorKind::Order,
                            format!("points[{k}].time"),
                            num(b),
                            format!("not after the previous waypoint's time {}", num(a)),
                        ));
                    }
                    // Untimed waypoints in between are placed by distance.
                    if k > w[0].0 + 1 {
                        self.distances_nonzero(w[0].0, k)?;
                    }
                }
            }
            Timing::Durations { start, durations } => {
                finite("start", *start)?;
                if durations.len() != count - 1 {
                    return Err(PlanError::new(
                        ErrorKind::Timing,
                        "durations",
                        format!("{} durations", durations.len()),
                        format!("expected one per segment ({})", count - 1),
                    ));
                }
                for (k, &d) in durations.iter().enumerate() {
                    positive(&format!("durations[{k}]"), d)?;
                }
                let end = start + durations.iter().sum::<f64>();
                finite("durations", end)?;
            }
            Timing::Duration { start, total } => {
                finite("start", *start)?;
                positive("duration", *total)?;
                finite("duration", start + total)?;
                if count > 2 {
                    self.distances_nonzero(0, count - 1)?;
                }
            }
            Timing::Limits { start, limits } => {
                finite("start", *start)?;
                limits.validate()?;
                self.distances_nonzero(0, count - 1)?;
            }
        }
        Ok(())
    }

    /// The waypoints that carry a time: `(index, time)`.
    fn timed(&self) -> Vec<(usize, f64)> {
        self.waypoints
            .iter()
            .enumerate()
            .filter_map(|(k, w)| w.time.map(|t| (k, t)))
            .collect()
    }

    /// Refuses consecutive waypoints at the same place between `from` and `to` (indices), whose
    /// duration the distance rule would make zero.
    fn distances_nonzero(&self, from: usize, to: usize) -> Result<(), PlanError> {
        for k in from + 1..=to {
            let (a, b) = (&self.waypoints[k - 1].position, &self.waypoints[k].position);
            if distance(a, b) == 0.0 {
                return Err(PlanError::new(
                    ErrorKind::Repeated,
                    format!("points[{k}]"),
                    num3(b),
                    format!(
                        "repeats points[{}] with no time between them (give times or \
                         durations to stop there)",
                        k - 1
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The distance rule: durations proportional to `sqrt(d_s)`, `d_s` the distance of the
    /// segment (the rest-to-rest time of a move under a bounded acceleration grows as the
    /// square root of its length), for the segments `from..to`, scaled to `total`.
    fn split(&self, from: usize, to: usize, total: f64) -> Vec<f64> {
        if to == from + 1 {
            return vec![total];
        }
        let roots: Vec<f64> = (from..to)
            .map(|s| distance(&self.waypoints[s].position, &self.waypoints[s + 1].position).sqrt())
            .collect();
        let sum: f64 = roots.iter().sum();
        roots.iter().map(|r| total * r / sum).collect()
    }

    /// The initial durations of [`Timing::Limits`]: `T_s = 2 sqrt(d_s / (1 m/s^2))`, the
    /// distance rule at a unit acceleration; the time scale found from the limits sets the
    /// absolute value.
    pub fn initial_durations(&self) -> Vec<f64> {
        let total: f64 = (0..self.segments())
            .map(|s| {
                2.0 * distance(&self.waypoints[s].position, &self.waypoints[s + 1].position).sqrt()
            })
            .sum();
        self.split(0, self.segments(), total)
    }

    /// Time of the first waypoint.
    pub fn start(&self) -> f64 {
        match &self.timing {
            Timing::Times(t) => t[0],
            Timing::PointTimes => self.waypoints[0].time.unwrap_or(0.0),
            Timing::Durations { start, .. }
            | Timing::Duration { start, .. }
            | Timing::Limits { start, .. } => *start,
        }
    }

    /// The knot times of an explicitly timed problem (validated), `None` for
    /// [`Timing::Limits`].
    pub fn knot_times(&self) -> Option<Vec<f64>> {
        let from_durations = |start: f64, d: &[f64]| {
            let mut t = vec![start];
            for x in d {
                let last = t[t.len() - 1];
                t.push(last + x);
            }
            t
        };
        match &self.timing {
            Timing::Times(t) => Some(t.clone()),
            Timing::Durations { start, durations } => Some(from_durations(*start, durations)),
            Timing::Duration { start, total } => Some(from_durations(
                *start,
                &self.split(0, self.segments(), *total),
            )),
            Timing::PointTimes => {
                let mut times = vec![0.0; self.waypoints.len()];
                for w in self.timed().windows(2) {
                    let ((a, ta), (b, tb)) = (w[0], w[1]);
                    let part = from_durations(ta, &self.split(a, b, tb - ta));
                    times[a..=b].copy_from_slice(&part);
                    times[b] = tb;
                }
                Some(times)
            }
            Timing::Limits { .. } => None,
        }
    }

    /// Whether every given velocity and acceleration is zero: then the plan for durations
    /// `k T` is the plan for `T` run `k` times slower (the time-scaling law).
    pub fn at_rest(&self) -> bool {
        self.waypoints.iter().all(|w| {
            w.velocity.is_none_or(|v| v == [0.0; 3]) && w.acceleration.is_none_or(|a| a == [0.0; 3])
        })
    }

    /// The knot data of the payload (3 channels, smoothness `K`).
    pub(crate) fn payload_data(&self) -> KnotData {
        let positions: Vec<f64> = self.waypoints.iter().flat_map(|w| w.position).collect();
        let mut data = KnotData::rest_to_rest(self.smoothness, self.cost_derivative, 3, &positions);
        for (k, w) in self.waypoints.iter().enumerate() {
            if let Some(v) = &w.velocity {
                data.fix(k, 1, v);
            }
            if let Some(a) = &w.acceleration {
                data.fix(k, 2, a);
            }
        }
        data
    }

    /// The knot data of the yaw channel (`C^2`, at rest at the ends), when the waypoints carry
    /// yaws.
    pub(crate) fn yaw_data(&self) -> Option<KnotData> {
        let yaws: Option<Vec<f64>> = self.waypoints.iter().map(|w| w.yaw).collect();
        yaws.map(|y| KnotData::rest_to_rest(YAW_SMOOTHNESS, YAW_COST_DERIVATIVE, 1, &y))
    }
}

/// Strictly increasing finite times.
fn increasing(field: &str, times: &[f64]) -> Result<(), PlanError> {
    for (k, &t) in times.iter().enumerate() {
        finite(&format!("{field}[{k}]"), t)?;
        if k > 0 && t <= times[k - 1] {
            return Err(PlanError::new(
                ErrorKind::Order,
                format!("{field}[{k}]"),
                num(t),
                format!(
                    "not after {field}[{}] = {}: times must increase",
                    k - 1,
                    num(times[k - 1])
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(p: [f64; 3]) -> Waypoint {
        Waypoint {
            position: p,
            ..Waypoint::default()
        }
    }

    fn base() -> Problem {
        Problem {
            waypoints: vec![
                at([0.0, 0.0, 0.0]),
                at([1.0, 0.0, 0.0]),
                at([1.0, 1.0, 0.0]),
            ],
            timing: Timing::Times(vec![0.0, 1.0, 2.0]),
            smoothness: 6,
            cost_derivative: DEFAULT_COST_DERIVATIVE,
        }
    }

    #[test]
    fn bad_problems_name_the_field() {
        type Edit = fn(&mut Problem);
        let cases: &[(Edit, &str, ErrorKind)] = &[
            (|p| p.waypoints.truncate(1), "points", ErrorKind::Limit),
            (
                |p| p.waypoints = vec![at([0.0; 3]); MAX_WAYPOINTS + 1],
                "points",
                ErrorKind::Limit,
            ),
            (|p| p.smoothness = 1, "smoothness", ErrorKind::Limit),
            (|p| p.smoothness = 137, "smoothness", ErrorKind::Limit),
            (
                |p| p.cost_derivative = 8,
                "cost_derivative",
                ErrorKind::Limit,
            ),
            (
                |p| p.waypoints[1].position[2] = f64::NAN,
                "points[1].position[2]",
                ErrorKind::NonFinite,
            ),
            (
                |p| p.timing = Timing::Times(vec![0.0, 1.0, 1.0]),
                "times[2]",
                ErrorKind::Order,
            ),
            (
                |p| p.timing = Timing::Times(vec![0.0, 1.0]),
                "times",
                ErrorKind::Timing,
            ),
            (
                |p| p.waypoints[1].time = Some(0.5),
                "points[1].time",
                ErrorKind::Timing,
            ),
            (
                |p| p.waypoints[2].yaw = Some(1.0),
                "points[2].yaw",
                ErrorKind::Timing,
            ),
            (
                |p| {
                    p.waypoints[1].position = [0.0; 3];
                    p.timing = Timing::Duration {
                        start: 0.0,
                        total: 3.0,
                    };
                },
                "points[1]",
                ErrorKind::Repeated,
            ),
            (
                |p| {
                    p.timing = Timing::Durations {
                        start: 0.0,
                        durations: vec![1.0, -1.0],
                    }
                },
                "durations[1]",
                ErrorKind::Order,
            ),
            (
                |p| {
                    p.timing = Timing::Limits {
                        start: 0.0,
                        limits: Limits {
                            thrust: Some([5.0, 4.0]),
                            ..Limits::default()
                        },
                    }
                },
                "limits.thrust[1]",
                ErrorKind::Contradiction,
            ),
            (
                |p| {
                    p.timing = Timing::Limits {
                        start: 0.0,
                        limits: Limits {
                            tension_min: Some(0.0),
                            ..Limits::default()
                        },
                    }
                },
                "limits.tension_min",
                ErrorKind::Contradiction,
            ),
            (
                |p| {
                    p.waypoints[2].time = Some(2.0);
                    p.timing = Timing::PointTimes;
                },
                "points[0].time",
                ErrorKind::Timing,
            ),
        ];
        assert!(base().validate().is_ok());
        for (k, (edit, field, kind)) in cases.iter().enumerate() {
            let mut p = base();
            edit(&mut p);
            let e = p.validate().expect_err("refused");
            assert_eq!((e.field.as_str(), e.kind), (*field, *kind), "case {k}: {e}");
        }
    }

    #[test]
    fn every_timing_gives_increasing_knots() {
        let mut p = base();
        // A stop: the same place twice with time between is allowed.
        p.waypoints[2].position = [1.0, 0.0, 0.0];
        p.timing = Timing::Durations {
            start: 1.0,
            durations: vec![2.0, 0.5],
        };
        p.validate().expect("valid");
        assert_eq!(p.knot_times(), Some(vec![1.0, 3.0, 3.5]));
        let mut p = base();
        p.timing = Timing::Duration {
            start: 0.0,
            total: 4.0,
        };
        let t = p.knot_times().expect("timed");
        // Equal distances: equal halves.
        assert!((t[1] - 2.0).abs() < 1e-15 && t[2] == 4.0, "{t:?}");
        let mut p = base();
        p.waypoints.push(at([1.0, 5.0, 0.0]));
        p.waypoints[0].time = Some(0.0);
        p.waypoints[3].time = Some(10.0);
        p.timing = Timing::PointTimes;
        p.validate().expect("valid");
        let t = p.knot_times().expect("timed");
        // sqrt(1) : sqrt(1) : sqrt(4) over 10 s.
        assert!(
            (t[1] - 2.5).abs() < 1e-12 && (t[2] - 5.0).abs() < 1e-12,
            "{t:?}"
        );
    }
}
