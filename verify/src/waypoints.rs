//! The `waypoints` trajectory kind of `docs/trajectory-json.md`: its path-aware reader, the
//! planned trajectory (`quadcable-plan`: a minimum-snap path through the waypoints, `C^(2n+4)`),
//! the heading through the waypoints' yaws, and the caller's [`Allocator`] that finds durations
//! from limits (it owns a flat map; this crate's readers do not).
//!
//! Reading checks the syntax (types, unknown fields, finite numbers, counts against
//! [`quadcable_plan::MAX_WAYPOINTS`] before the points are read); the plan crate's
//! [`Problem::validate`] checks the rest (one timing, increasing times, no repeated waypoint
//! without time between, limits that agree) before any work, and names the field.

use std::sync::Arc;

use quadcable_plan::{
    Limits, Plan, PlanError, Problem, Timing, Waypoint, DEFAULT_COST_DERIVATIVE, MAX_WAYPOINTS,
};
use serde::ser::Serializer;
use serde::{Deserialize, Serialize};
use serde_json::{json, Map, Value};

use crate::flat::flat_order;
use crate::model::Params;

/// A refused waypoints object: `field = value: reason`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{field} = {value}: {reason}")]
pub struct WaypointsError {
    /// Path of the field (`trajectory.points[2].velocity[1]`).
    pub field: String,
    /// The value as text.
    pub value: String,
    /// Why.
    pub reason: String,
}

fn err(field: String, value: impl Into<String>, reason: impl Into<String>) -> WaypointsError {
    WaypointsError {
        field,
        value: value.into(),
        reason: reason.into(),
    }
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

/// A plan error, its field prefixed by the waypoints object's path.
fn from_plan(path: &str, e: PlanError) -> WaypointsError {
    err(join(path, &e.field), e.value, e.reason)
}

fn text(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 80 {
        format!("{}...", s.chars().take(80).collect::<String>())
    } else {
        s
    }
}

/// The default smoothness of a plan for `n` links, `2n + 4`: the flat map reads the payload's
/// derivatives up to that order, so state and inputs are continuous. A fixed-step integrator
/// flying the plan wants `2n + 8` (the closed loop's vector field then `C^4` at the knots;
/// `docs/planning.md`: `waypoints-n5` at 1 ms steps, 8.8e-6 m at `C^14`, 2.7e-12 m at `C^18`),
/// at the price of a worse conditioned solve (`n = 8`: pivot ratios past `1e18` at uneven
/// durations).
pub const fn default_smoothness(n: usize) -> usize {
    2 * n + 4
}

/// The largest link count a plan serves, that of the generator.
pub const MAX_PLAN_LINKS: usize = crate::linear::prop2::MAX_LINKS;

/// The fields of a waypoints object.
const FIELDS: &[&str] = &[
    "kind",
    "points",
    "times",
    "durations",
    "duration",
    "start",
    "limits",
    "smoothness",
    "cost_derivative",
];
/// The fields of a waypoint object.
const POINT_FIELDS: &[&str] = &["position", "time", "velocity", "acceleration", "yaw"];
/// The fields of a limits object.
const LIMIT_FIELDS: &[&str] = &[
    "thrust",
    "tension_min",
    "tilt_max",
    "omega_max",
    "heading_min",
];

/// An object's fields, unknown ones refused.
fn object<'a>(
    v: &'a Value,
    path: &str,
    known: &[&str],
) -> Result<&'a Map<String, Value>, WaypointsError> {
    let map = v
        .as_object()
        .ok_or_else(|| err(path.to_string(), text(v), "expected an object"))?;
    for (key, value) in map {
        if !known.contains(&key.as_str()) {
            return Err(err(
                join(path, key),
                text(value),
                format!("unknown field (known: {})", known.join(", ")),
            ));
        }
    }
    Ok(map)
}

fn number(v: &Value, field: &str) -> Result<f64, WaypointsError> {
    match v {
        Value::Number(n) => match n.as_f64() {
            Some(x) if x.is_finite() => Ok(x),
            _ => Err(err(field.to_string(), text(v), "not a finite number")),
        },
        _ => Err(err(field.to_string(), text(v), "expected a number")),
    }
}

fn numbers(v: &Value, field: &str, len: Option<usize>) -> Result<Vec<f64>, WaypointsError> {
    let a = v
        .as_array()
        .filter(|a| len.is_none_or(|l| a.len() == l))
        .ok_or_else(|| {
            err(
                field.to_string(),
                text(v),
                match len {
                    Some(l) => format!("expected an array of {l} numbers"),
                    None => "expected an array of numbers".into(),
                },
            )
        })?;
    if a.len() > MAX_WAYPOINTS + 1 {
        return Err(err(
            field.to_string(),
            format!("{} numbers", a.len()),
            format!("more than one per waypoint (at most {MAX_WAYPOINTS})"),
        ));
    }
    a.iter()
        .enumerate()
        .map(|(k, x)| number(x, &format!("{field}[{k}]")))
        .collect()
}

fn vec3(v: &Value, field: &str) -> Result<[f64; 3], WaypointsError> {
    let a = numbers(v, field, Some(3))?;
    Ok([a[0], a[1], a[2]])
}

fn count(v: &Value, field: &str) -> Result<usize, WaypointsError> {
    v.as_u64()
        .and_then(|k| usize::try_from(k).ok())
        .ok_or_else(|| {
            err(
                field.to_string(),
                text(v),
                "expected a non-negative integer",
            )
        })
}

fn point(v: &Value, field: &str) -> Result<Waypoint, WaypointsError> {
    if v.is_array() {
        return Ok(Waypoint {
            position: vec3(v, field)?,
            ..Waypoint::default()
        });
    }
    let map = object(v, field, POINT_FIELDS)?;
    let f = |key: &str| join(field, key);
    let get3 = |key: &str| map.get(key).map(|x| vec3(x, &f(key))).transpose();
    let get = |key: &str| map.get(key).map(|x| number(x, &f(key))).transpose();
    Ok(Waypoint {
        position: vec3(
            map.get("position")
                .ok_or_else(|| err(f("position"), "(missing)", "missing field"))?,
            &f("position"),
        )?,
        time: get("time")?,
        velocity: get3("velocity")?,
        acceleration: get3("acceleration")?,
        yaw: get("yaw")?,
    })
}

fn limits(v: &Value, field: &str) -> Result<Limits, WaypointsError> {
    let map = object(v, field, LIMIT_FIELDS)?;
    let f = |key: &str| join(field, key);
    let get = |key: &str| map.get(key).map(|x| number(x, &f(key))).transpose();
    Ok(Limits {
        thrust: map
            .get("thrust")
            .map(|x| numbers(x, &f("thrust"), Some(2)).map(|a| [a[0], a[1]]))
            .transpose()?,
        tension_min: get("tension_min")?,
        tilt_max: get("tilt_max")?,
        omega_max: get("omega_max")?,
        heading_min: get("heading_min")?,
    })
}

/// A read and validated waypoints object, not yet planned.
#[derive(Clone, Debug, PartialEq)]
pub struct Spec {
    /// The problem (smoothness resolved for the link count).
    pub problem: Problem,
    /// Whether `smoothness` was given (else [`default_smoothness`]).
    pub smoothness_given: bool,
}

/// Whether `v` has `"kind": "waypoints"`: a waypoints trajectory, or the heading through the
/// waypoints' yaws.
pub fn is_waypoints(v: &Value) -> bool {
    v.get("kind").and_then(Value::as_str) == Some("waypoints")
}

/// Reads a waypoints object for `n` links (`path` names it in errors): syntax here, the rest by
/// [`Problem::validate`].
pub fn read(v: &Value, path: &str, n: usize) -> Result<Spec, WaypointsError> {
    let map = object(v, path, FIELDS)?;
    let f = |key: &str| join(path, key);
    let points_value = map
        .get("points")
        .ok_or_else(|| err(f("points"), "(missing)", "missing field"))?;
    let list = points_value.as_array().ok_or_else(|| {
        err(
            f("points"),
            text(points_value),
            "expected an array of waypoints ([x, y, z] or {\"position\", ...})",
        )
    })?;
    if list.len() > MAX_WAYPOINTS {
        return Err(err(
            f("points"),
            format!("{} waypoints", list.len()),
            format!("more than the limit of {MAX_WAYPOINTS} waypoints"),
        ));
    }
    let waypoints = list
        .iter()
        .enumerate()
        .map(|(k, p)| point(p, &format!("{}[{k}]", f("points"))))
        .collect::<Result<Vec<_>, _>>()?;
    // Exactly one timing.
    let point_times = waypoints.iter().any(|w| w.time.is_some());
    let given: Vec<&str> = ["times", "durations", "duration", "limits"]
        .into_iter()
        .filter(|k| map.contains_key(*k))
        .collect();
    if given.len() + usize::from(point_times) > 1 {
        let first = given.first().copied().unwrap_or("points[..].time");
        let second = given.get(1).copied().unwrap_or("points[..].time");
        return Err(err(
            f(second),
            text(map.get(second).unwrap_or(&Value::Null)),
            format!("give one timing: {first} is given too"),
        ));
    }
    let start = match map.get("start") {
        Some(s) if map.contains_key("times") || point_times => {
            return Err(err(
                f("start"),
                text(s),
                "applies to durations, duration and limits (times are absolute)",
            ))
        }
        Some(s) => number(s, &f("start"))?,
        None => 0.0,
    };
    let timing = match given.first().copied() {
        Some("times") => Timing::Times(numbers(&map["times"], &f("times"), None)?),
        Some("durations") => Timing::Durations {
            start,
            durations: numbers(&map["durations"], &f("durations"), None)?,
        },
        Some("duration") => Timing::Duration {
            start,
            total: number(&map["duration"], &f("duration"))?,
        },
        Some(_) => Timing::Limits {
            start,
            limits: limits(&map["limits"], &f("limits"))?,
        },
        None if point_times => Timing::PointTimes,
        None => {
            return Err(err(
                f("times"),
                "(missing)",
                "give the timing: times, durations, duration, limits, or a time at the \
                 waypoints",
            ))
        }
    };
    if n > MAX_PLAN_LINKS {
        return Err(err(
            f("smoothness"),
            format!("2n + 4 = {}", default_smoothness(n)),
            format!("for n = {n} links: plans serve 1..={MAX_PLAN_LINKS} links"),
        ));
    }
    let smoothness = match map.get("smoothness") {
        Some(s) => {
            let k = count(s, &f("smoothness"))?;
            if k < flat_order(n) {
                return Err(err(
                    f("smoothness"),
                    k.to_string(),
                    format!(
                        "below the minimum 2n + 4 = {} for n = {n} links (the flat map needs \
                         payload derivatives up to order 2n + 4 continuous)",
                        flat_order(n)
                    ),
                ));
            }
            k
        }
        None => default_smoothness(n),
    };
    let cost_derivative = match map.get("cost_derivative") {
        Some(r) => count(r, &f("cost_derivative"))?,
        None => DEFAULT_COST_DERIVATIVE,
    };
    let problem = Problem {
        waypoints,
        timing,
        smoothness,
        cost_derivative,
    };
    problem.validate().map_err(|e| from_plan(path, e))?;
    Ok(Spec {
        problem,
        smoothness_given: map.contains_key("smoothness"),
    })
}

/// Finds durations from limits: implemented by the callers that own a flat map (`quadcable
/// flat`, `plan` and `sim`).
pub trait Allocator {
    /// A feasible plan of `problem` (timed by limits) for the model `params`; `heading` gives
    /// `[b1d, b1d', b1d'']` at a time when the waypoints carry no yaws.
    fn allocate(
        &self,
        params: &Params,
        problem: &Problem,
        heading: Option<&dyn Fn(f64) -> [[f64; 3]; 3]>,
    ) -> Result<Plan, PlanError>;
}

/// A planned waypoints trajectory: the problem (timed explicitly) and its plan.
#[derive(Clone, Debug)]
pub struct Waypoints {
    problem: Arc<Problem>,
    plan: Arc<Plan>,
    smoothness_given: bool,
}

impl PartialEq for Waypoints {
    /// The same problem and plan (whether the smoothness was written does not matter: the
    /// serialized form always writes it).
    fn eq(&self, other: &Waypoints) -> bool {
        self.problem == other.problem && self.plan == other.plan
    }
}

impl Waypoints {
    /// Plans an explicitly timed spec.
    pub fn plan(spec: Spec, path: &str) -> Result<Waypoints, WaypointsError> {
        let plan = Plan::new(&spec.problem).map_err(|e| from_plan(path, e))?;
        Ok(Waypoints::planned(spec, plan))
    }

    /// A spec and its plan (found from limits, say): the problem is re-timed at the plan's
    /// knots, so that it serializes to what reproduces the plan.
    pub fn planned(spec: Spec, plan: Plan) -> Waypoints {
        let mut problem = spec.problem;
        problem.timing = Timing::Times(plan.knots().to_vec());
        for w in &mut problem.waypoints {
            w.time = None;
        }
        Waypoints {
            problem: Arc::new(problem),
            plan: Arc::new(plan),
            smoothness_given: spec.smoothness_given,
        }
    }

    /// The problem, timed by its knot times.
    pub fn problem(&self) -> &Problem {
        &self.problem
    }

    /// The plan.
    pub fn plan_ref(&self) -> &Plan {
        &self.plan
    }

    /// `x_n(t)` and its derivatives of orders `0..=order`.
    pub fn derivatives(&self, t: f64, order: usize) -> Vec<[f64; 3]> {
        self.plan.payload_jets(t, order)
    }

    /// The heading through the waypoints' yaws, when they carry yaws.
    pub fn heading(&self) -> Option<YawHeading> {
        self.plan.yaw.as_ref().map(|_| YawHeading {
            plan: Arc::clone(&self.plan),
        })
    }

    /// The fastest rate of the plan (1/s): its degree over its shortest segment.
    pub fn rate(&self) -> f64 {
        let shortest = self
            .plan
            .durations()
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        self.plan.payload.degree() as f64 / shortest
    }

    /// Refuses a smoothness below `2n + 4` for `n` links.
    pub fn validate(&self, n: usize, path: &str) -> Result<(), WaypointsError> {
        if self.problem.smoothness < flat_order(n) {
            return Err(err(
                join(path, "smoothness"),
                self.problem.smoothness.to_string(),
                format!(
                    "below the minimum 2n + 4 = {} for n = {n} links",
                    flat_order(n)
                ),
            ));
        }
        Ok(())
    }

    /// [`Waypoints::validate`], then the plan for `n` links: re-planned at the default
    /// smoothness [`default_smoothness`] when none was given.
    pub fn resolved(&self, n: usize, path: &str) -> Result<Waypoints, WaypointsError> {
        if self.smoothness_given || self.problem.smoothness == default_smoothness(n) {
            self.validate(n, path)?;
            return Ok(self.clone());
        }
        let mut problem = (*self.problem).clone();
        problem.smoothness = default_smoothness(n);
        Waypoints::plan(
            Spec {
                problem,
                smoothness_given: false,
            },
            path,
        )
    }

    /// The explicit form: `points` (bare positions, or objects where a waypoint has more),
    /// `times`, `smoothness`, `cost_derivative`.
    pub fn to_json(&self) -> Value {
        let p = &self.problem;
        let points: Vec<Value> = p
            .waypoints
            .iter()
            .map(|w| {
                if w.velocity.is_none() && w.acceleration.is_none() && w.yaw.is_none() {
                    json!(w.position)
                } else {
                    let mut m = Map::new();
                    m.insert("position".into(), json!(w.position));
                    for (key, v) in [("velocity", w.velocity), ("acceleration", w.acceleration)] {
                        if let Some(v) = v {
                            m.insert(key.into(), json!(v));
                        }
                    }
                    if let Some(y) = w.yaw {
                        m.insert("yaw".into(), json!(y));
                    }
                    Value::Object(m)
                }
            })
            .collect();
        json!({
            "points": points,
            "times": self.plan.knots(),
            "smoothness": p.smoothness,
            "cost_derivative": p.cost_derivative,
        })
    }
}

impl Serialize for Waypoints {
    /// The explicit form ([`Waypoints::to_json`]), without `kind` (the enum adds it).
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.to_json().serialize(s)
    }
}

impl<'de> Deserialize<'de> for Waypoints {
    /// Through [`read`] and [`Waypoints::plan`] (explicit timing; the smoothness, when absent,
    /// that of one link).
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = Value::deserialize(d)?;
        let spec = read(&v, "trajectory", 1).map_err(serde::de::Error::custom)?;
        Waypoints::plan(spec, "trajectory").map_err(serde::de::Error::custom)
    }
}

/// The heading through the waypoints' yaws: `b1d = [cos psi, sin psi, 0]`, `psi(t)` the
/// plan's `C^2` minimum-jerk yaw path.
#[derive(Clone, Debug, PartialEq)]
pub struct YawHeading {
    plan: Arc<Plan>,
}

impl YawHeading {
    /// `b1d(t)` and its derivatives of orders `0..=order`.
    pub fn derivatives(&self, t: f64, order: usize) -> Vec<[f64; 3]> {
        self.plan
            .heading_derivatives(t, order)
            .unwrap_or_else(|| vec![[0.0; 3]; order + 1])
    }
}

/// Refuses a heading of its own for waypoints with yaws (`own`), and the heading
/// `{"kind": "waypoints"}` for waypoints without.
pub fn check_heading(
    spec: &Spec,
    path: &str,
    heading_path: &str,
    own: bool,
) -> Result<(), WaypointsError> {
    match (spec.problem.waypoints[0].yaw.is_some(), own) {
        (true, true) => Err(err(
            heading_path.to_string(),
            "(a heading of its own)",
            format!("{path}.points carry yaws: the heading is then {{\"kind\": \"waypoints\"}}"),
        )),
        (false, false) => Err(err(
            join(heading_path, "kind"),
            "\"waypoints\"",
            format!("needs a yaw at every waypoint of {path}.points"),
        )),
        _ => Ok(()),
    }
}

/// Plans a spec read with its heading: explicitly timed, or from limits by the allocator.
/// `own_heading` is the document's heading when it is not the waypoints' yaws (`None`: the
/// heading is `{"kind": "waypoints"}`).
pub fn resolve(
    spec: Spec,
    path: &str,
    heading_path: &str,
    own_heading: Option<&dyn Fn(f64) -> [[f64; 3]; 3]>,
    params: &Params,
    allocator: Option<&dyn Allocator>,
) -> Result<(Waypoints, Option<YawHeading>), WaypointsError> {
    check_heading(&spec, path, heading_path, own_heading.is_some())?;
    let w = match &spec.problem.timing {
        Timing::Limits { .. } => {
            let allocator = allocator.ok_or_else(|| {
                err(
                    join(path, "limits"),
                    "(limits)",
                    "durations from limits need the model's flat map: quadcable plan, flat \
                     and sim find them",
                )
            })?;
            let plan = allocator
                .allocate(params, &spec.problem, own_heading)
                .map_err(|e| from_plan(path, e))?;
            Waypoints::planned(spec, plan)
        }
        _ => Waypoints::plan(spec, path)?,
    };
    let heading = w.heading();
    Ok((w, heading))
}
