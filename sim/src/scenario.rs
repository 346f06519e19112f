//! Scenario files: a case-JSON `params` and `state` (the initial state), controller gains, the set
//! point or a payload trajectory and heading (`docs/trajectory-json.md`), the duration and the
//! integration settings (`docs/simulation.md` lists every field).
//!
//! `params` and `state` are read and validated by `quadcable_verify::case` (so the field paths and
//! tolerances are those of case-JSON); everything else is read here, path by path. A malformed
//! scenario is refused with a [`ScenarioError`] naming the field.

use nalgebra::Vector3;
use quadcable_verify::case::{
    malformed_json, parse_cases, read_document, slice_params, validate, value_text, Num,
};
use quadcable_verify::linear::{gains_from_json, AttitudeGains, Gains};
use quadcable_verify::trajectory::{parse_trajectory_and_heading, TrajectoryError};
use quadcable_verify::{Params, State};
use serde_json::{json, Map, Value};

use crate::flat::flat_point_with;
use crate::functions::{resolve as resolve_functions, Functions, Provider};
use crate::plant::{Controller, Implementation, Tracking};

/// The snapshot times of the paper's Fig. 3 (s).
pub const PAPER_SNAPSHOT_TIMES: [f64; 15] = [
    0.0, 0.2, 0.35, 0.40, 0.42, 0.45, 0.5, 0.6, 0.7, 0.8, 0.9, 1.3, 1.5, 2.0, 10.0,
];

/// Default spacing of the recorded trajectory (CSV rows, figure points), s.
pub const DEFAULT_RECORD_EVERY: f64 = 0.01;
/// Default relative tolerance of the adaptive integrator.
pub const DEFAULT_RTOL: f64 = 1e-9;
/// Default absolute tolerance of the adaptive integrator.
pub const DEFAULT_ATOL: f64 = 1e-12;

/// Largest number of integration steps of one run (`t_final / dt`, the hold periods, or the
/// adaptive integrator's accepted and rejected steps): about five minutes of `paper-n5` on one
/// core (some 35 000 steps/s compiled), whose committed run takes 20 000.
pub const MAX_STEPS: f64 = 1e7;
/// Largest number of recorded points of one run (`t_final / record_every`, and the reported
/// samples): every point is kept in memory (about 1 KB at n = 5, 8 KB at n = 64) and written as
/// one CSV row.
pub const MAX_RECORDS: usize = 100_000;
/// Smallest relative tolerance of the adaptive integrator: below about 100 ulps the error
/// estimate is rounding.
pub const MIN_RTOL: f64 = 1e-14;
/// Largest number of snapshot times (one panel of the strip each).
pub const MAX_SNAPSHOTS: usize = 100;

/// The committed scenarios, by name (`scenarios/NAME.json`, embedded at build time).
pub const COMMITTED: &[(&str, &str)] = &[
    ("paper-n5", include_str!("../../scenarios/paper-n5.json")),
    (
        "experiment-n1",
        include_str!("../../scenarios/experiment-n1.json"),
    ),
    (
        "lissajous-n5",
        include_str!("../../scenarios/lissajous-n5.json"),
    ),
    (
        "lissajous-n5-offset",
        include_str!("../../scenarios/lissajous-n5-offset.json"),
    ),
    (
        "lissajous-n5-hold",
        include_str!("../../scenarios/lissajous-n5-hold.json"),
    ),
    (
        "lissajous-n5-setpoint",
        include_str!("../../scenarios/lissajous-n5-setpoint.json"),
    ),
    (
        "rest-to-rest-n3",
        include_str!("../../scenarios/rest-to-rest-n3.json"),
    ),
    (
        "waypoints-n5",
        include_str!("../../scenarios/waypoints-n5.json"),
    ),
    (
        "waypoints-n5-hold",
        include_str!("../../scenarios/waypoints-n5-hold.json"),
    ),
    (
        "lissajous-n3-yaw",
        include_str!("../../scenarios/lissajous-n3-yaw.json"),
    ),
];

/// The integration method of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    /// Fixed-step RKMK with the classical RK4 tableau.
    Rkmk4 {
        /// Step (s); each interval between outputs is split into equal steps no longer than it.
        dt: f64,
    },
    /// Adaptive RKMK with the Dormand–Prince 5(4) pair.
    Rkmk45 {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
    },
}

impl Method {
    /// A short description (`RKMK4, dt = 0.001 s`).
    pub fn describe(&self) -> String {
        match self {
            Method::Rkmk4 { dt } => format!("RKMK4 (fixed step, dt = {} s)", Num(*dt)),
            Method::Rkmk45 { rtol, atol } => {
                format!(
                    "RKMK-DP5(4) (adaptive, rtol = {}, atol = {})",
                    Num(*rtol),
                    Num(*atol)
                )
            }
        }
    }
}

/// A parsed, validated scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Name (the committed name, or the file stem).
    pub name: String,
    /// Free-text description, if given.
    pub description: Option<String>,
    /// Model parameters.
    pub params: Params,
    /// Initial state.
    pub initial: State,
    /// Controller gains of eq. (delu) (`k_x`, `k_v`, `k_q`, `k_omega`).
    pub gains: Gains,
    /// Attitude gains of eq. (Mi) (`k_R / eps^2`, `k_Omega / eps`).
    pub attitude: AttitudeGains,
    /// Desired position `x_d`.
    pub x_d: Vector3<f64>,
    /// Desired heading `b1d`, normalised.
    pub b1d: Vector3<f64>,
    /// Duration (s).
    pub t_final: f64,
    /// The controller of the run.
    pub controller: Controller,
    /// A second controller run from the same start for comparison (the experiment's Case I).
    pub compare: Option<Controller>,
    /// Which implementation evaluates dynamics and controller.
    pub implementation: Implementation,
    /// Integration method.
    pub method: Method,
    /// Spacing of the recorded trajectory (s).
    pub record_every: f64,
    /// Times of the snapshot strip (s), within `[0, t_final]`.
    pub snapshot_times: Vec<f64>,
    /// The payload trajectory and heading of a tracking scenario.
    pub tracking: Option<Tracking>,
    /// Zero-order hold of `(f, M)` (s), any controller.
    pub control_period: Option<f64>,
    /// Who evaluates the generated functions for the scenario's link count.
    pub functions: Functions,
    /// Whether a link may carry compression (a rigid rod): without it the run of a cable stops
    /// where a tension goes negative.
    pub allow_compression: bool,
}

/// A refused scenario: where it came from, the field, its value and why.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("scenario {source_name}: {field} = {value}: {reason}")]
pub struct ScenarioError {
    /// The scenario's name or path.
    pub source_name: String,
    /// Field path, e.g. `gains.k_q[2]` or `state.q[1]`.
    pub field: String,
    /// The offending value as text.
    pub value: String,
    /// Why it is refused.
    pub reason: String,
}

const KNOWN_FIELDS: &[&str] = &[
    "name",
    "description",
    "notes",
    "params",
    "state",
    "gains",
    "x_d",
    "b1d",
    "t_final",
    "controller",
    "compare_controller",
    "impl",
    "dt",
    "integrator",
    "rtol",
    "atol",
    "record_every",
    "snapshot_times",
    "trajectory",
    "heading",
    "control_period",
    "allow_compression",
];

struct Reader<'a> {
    source: &'a str,
}

impl Reader<'_> {
    fn err(
        &self,
        field: &str,
        value: impl Into<String>,
        reason: impl Into<String>,
    ) -> ScenarioError {
        ScenarioError {
            source_name: self.source.to_string(),
            field: field.to_string(),
            value: value.into(),
            reason: reason.into(),
        }
    }

    fn text(v: &Value) -> String {
        value_text(v)
    }

    fn number(&self, v: &Value, field: &str) -> Result<f64, ScenarioError> {
        match v.as_f64() {
            Some(x) if v.is_number() && x.is_finite() => Ok(x),
            _ => Err(self.err(field, Self::text(v), "expected a finite number")),
        }
    }

    fn positive(&self, v: &Value, field: &str) -> Result<f64, ScenarioError> {
        let x = self.number(v, field)?;
        if x > 0.0 {
            Ok(x)
        } else {
            Err(self.err(field, Self::text(v), "must be positive"))
        }
    }

    fn vec3(&self, v: &Value, field: &str) -> Result<Vector3<f64>, ScenarioError> {
        let a = v
            .as_array()
            .filter(|a| a.len() == 3)
            .ok_or_else(|| self.err(field, Self::text(v), "expected an array of 3 numbers"))?;
        let mut out = Vector3::zeros();
        for (k, x) in a.iter().enumerate() {
            out[k] = self.number(x, &format!("{field}[{k}]"))?;
        }
        Ok(out)
    }

    fn string<'v>(&self, v: &'v Value, field: &str) -> Result<&'v str, ScenarioError> {
        v.as_str()
            .ok_or_else(|| self.err(field, Self::text(v), "expected a string"))
    }

    fn get<'v>(&self, map: &'v Map<String, Value>, key: &str) -> Result<&'v Value, ScenarioError> {
        map.get(key)
            .ok_or_else(|| self.err(key, "(missing)", "missing field"))
    }
}

/// Parses and validates a scenario from JSON text; `source` names it in errors and is the
/// default name. The generated functions are the compiled module's.
pub fn parse_scenario(text: &str, source: &str) -> Result<Scenario, ScenarioError> {
    parse_scenario_with(text, source, None)
}

/// [`parse_scenario`], with `provider` making the generated functions (named by its `&str`)
/// for a link count without a compiled module.
pub fn parse_scenario_with(
    text: &str,
    source: &str,
    provider: Option<(&'static str, Provider)>,
) -> Result<Scenario, ScenarioError> {
    let rd = Reader { source };
    let value: Value = serde_json::from_str(text).map_err(|e| {
        let (at, reason) = malformed_json(text, &e);
        rd.err("(document)", at, reason)
    })?;
    let top = value
        .as_object()
        .ok_or_else(|| rd.err("(document)", Reader::text(&value), "expected a JSON object"))?;
    for key in top.keys() {
        if !KNOWN_FIELDS.contains(&key.as_str()) && !key.starts_with('_') {
            return Err(rd.err(
                key,
                Reader::text(&top[key]),
                format!("unknown field (known: {})", KNOWN_FIELDS.join(", ")),
            ));
        }
    }

    // A tracking scenario: the trajectory and the heading replace x_d and b1d.
    let tracking_fields = top.contains_key("trajectory") || top.contains_key("heading");
    if tracking_fields {
        for key in ["trajectory", "heading"] {
            rd.get(top, key)?;
        }
        for key in ["x_d", "b1d"] {
            if let Some(v) = top.get(key) {
                return Err(rd.err(
                    key,
                    Reader::text(v),
                    "a tracking scenario (trajectory, heading) has no fixed set point",
                ));
            }
        }
    }
    // The initial state: given, or on a tracking scenario's trajectory ("on_trajectory" or
    // omitted), filled in below from the flat map at t = 0.
    let on_trajectory = match top.get("state") {
        None if tracking_fields => true,
        Some(Value::String(v)) if v == "on_trajectory" && tracking_fields => true,
        Some(v @ Value::String(_)) => {
            return Err(rd.err(
                "state",
                Reader::text(v),
                if tracking_fields {
                    "expected a case-JSON state or \"on_trajectory\""
                } else {
                    "\"on_trajectory\" needs a trajectory (and a heading)"
                },
            ))
        }
        _ => false,
    };
    let hanging = |n: usize| {
        json!({
            "x": [0.0, 0.0, 0.0], "v": [0.0, 0.0, 0.0],
            "R": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "Omega": [0.0, 0.0, 0.0],
            "q": vec![[0.0, 0.0, 1.0]; n], "omega": vec![[0.0, 0.0, 0.0]; n],
        })
    };
    let params_value = rd.get(top, "params")?;
    let state_value = if on_trajectory {
        let n = params_value
            .get("mi")
            .and_then(Value::as_array)
            .map_or(1, |a| a.len().max(1));
        hanging(n)
    } else {
        rd.get(top, "state")?.clone()
    };
    // params and state through the case-JSON reader (validation included).
    let case = json!({
        "params": params_value,
        "state": state_value,
        "input": { "f": 0.0, "M": [0.0, 0.0, 0.0] },
    });
    let mut case = parse_cases(&case.to_string())
        .map_err(|e| rd.err(&e.field, e.value, e.reason))?
        .into_iter()
        .next()
        .ok_or_else(|| rd.err("(document)", "", "no case"))?;
    let n = case.params.links();
    let functions = resolve_functions(n, provider)
        .map_err(|e| rd.err("params.mi", format!("({n} entries)"), e))?;
    let tracking = if tracking_fields {
        let traj_err = |e: TrajectoryError| rd.err(e.field(), e.value(), e.reason());
        let (trajectory, heading) = parse_trajectory_and_heading(
            rd.get(top, "trajectory")?,
            rd.get(top, "heading")?,
            &case.params,
            Some(&crate::waypoints::GENERATED),
        )
        .map_err(traj_err)?;
        Some(Tracking {
            trajectory,
            heading,
        })
    } else {
        None
    };
    if let (true, Some(tr)) = (on_trajectory, &tracking) {
        let point = match functions.get() {
            Some(f) => flat_point_with(
                f,
                n,
                &slice_params(&case.params),
                &tr.trajectory,
                &tr.heading,
                0.0,
            ),
            None => Err(crate::flat::FlatFailure::Evaluator(format!(
                "no evaluator of the flat map for n = {n} links"
            ))),
        }
        .map_err(|e| {
            rd.err(
                "state",
                "\"on_trajectory\"",
                format!("no flat state at t = 0: {e}"),
            )
        })?;
        validate(&case.params, &point.state, &case.input)
            .map_err(|e| rd.err(&e.field, e.value, e.reason))?;
        case.state = point.state;
    }

    let name = match top.get("name") {
        Some(v) => rd.string(v, "name")?.to_string(),
        None => source.to_string(),
    };
    let description = match top.get("description") {
        Some(v) => Some(rd.string(v, "description")?.to_string()),
        None => None,
    };

    let controller = match top.get("controller") {
        Some(v) => read_controller(&rd, v, "controller")?,
        None if tracking.is_some() => Controller::Tracking,
        None => Controller::Proposed,
    };
    for (key, c) in [
        ("controller", Some(controller)),
        ("compare_controller", None),
    ] {
        let c = match c {
            Some(c) => c,
            None => match top.get(key) {
                Some(v) => read_controller(&rd, v, key)?,
                None => continue,
            },
        };
        if c == Controller::Tracking && tracking.is_none() {
            return Err(rd.err(
                key,
                "\"tracking\"",
                "the tracking controller needs a \"trajectory\" and a \"heading\"",
            ));
        }
    }
    let compare = match top.get("compare_controller") {
        Some(v) => {
            let c = read_controller(&rd, v, "compare_controller")?;
            if c == controller {
                return Err(rd.err(
                    "compare_controller",
                    Reader::text(v),
                    "is the same as `controller`",
                ));
            }
            Some(c)
        }
        None => None,
    };
    let needs_gains =
        controller != Controller::ZeroInput || compare.is_some_and(|c| c != Controller::ZeroInput);
    let (gains, attitude) = match top.get("gains") {
        Some(v) => read_gains(&rd, v, n)?,
        None if !needs_gains => (
            Gains {
                k_x: 0.0,
                k_v: 0.0,
                k_q: vec![0.0; n],
                k_omega: vec![0.0; n],
            },
            AttitudeGains {
                k_r_over_eps2: 0.0,
                k_omega_over_eps: 0.0,
            },
        ),
        None => return Err(rd.err("gains", "(missing)", "missing field")),
    };

    // A tracking scenario's x_d, b1d are those of t = 0 (the chased point x_n(0) - L e3).
    let start = tracking.as_ref().map(|tr| {
        let length: f64 = case.params.li.iter().sum();
        (tr.payload(0.0) - length * Vector3::z(), tr.b1d(0.0))
    });
    let x_d = match (top.get("x_d"), start) {
        (_, Some((x, _))) => x,
        (Some(v), None) => rd.vec3(v, "x_d")?,
        (None, None) if !needs_gains => Vector3::zeros(),
        (None, None) => return Err(rd.err("x_d", "(missing)", "missing field")),
    };
    let b1d = match top.get("b1d") {
        _ if start.is_some() => start.map_or(Vector3::x(), |(_, b)| b),
        Some(v) => {
            let b = rd.vec3(v, "b1d")?;
            let norm = b.norm();
            if norm == 0.0 {
                return Err(rd.err("b1d", Reader::text(v), "must not be zero"));
            }
            let b = b / norm;
            if b.cross(&Vector3::z()).norm() < 1e-3 {
                return Err(rd.err(
                    "b1d",
                    Reader::text(v),
                    "is (nearly) vertical: no heading at hover, where b3c = e3",
                ));
            }
            b
        }
        None if !needs_gains => Vector3::x(),
        None => return Err(rd.err("b1d", "(missing)", "missing field")),
    };
    let t_final = rd.positive(rd.get(top, "t_final")?, "t_final")?;

    let implementation = match top.get("impl") {
        Some(v) => {
            let s = rd.string(v, "impl")?;
            Implementation::from_name(s).ok_or_else(|| {
                rd.err(
                    "impl",
                    Reader::text(v),
                    "expected \"generated\" or \"reference\"",
                )
            })?
        }
        None => Implementation::Generated,
    };

    let dt = match top.get("dt") {
        Some(v) => Some(rd.positive(v, "dt")?),
        None => None,
    };
    let integrator = match top.get("integrator") {
        Some(v) => Some(rd.string(v, "integrator")?),
        None => None,
    };
    let tol = |key: &str, default: f64| -> Result<f64, ScenarioError> {
        match top.get(key) {
            Some(v) => rd.positive(v, key),
            None => Ok(default),
        }
    };
    let method = match (integrator, dt) {
        (None, Some(dt)) | (Some("rkmk4"), Some(dt)) => {
            for key in ["rtol", "atol"] {
                if top.contains_key(key) {
                    return Err(rd.err(
                        key,
                        Reader::text(&top[key]),
                        "applies only to the adaptive integrator (\"integrator\": \"rkmk45\", no dt)",
                    ));
                }
            }
            Method::Rkmk4 { dt }
        }
        (Some("rkmk4"), None) => {
            return Err(rd.err(
                "dt",
                "(missing)",
                "the fixed-step integrator rkmk4 needs dt",
            ))
        }
        (None, None) | (Some("rkmk45"), None) => Method::Rkmk45 {
            rtol: tol("rtol", DEFAULT_RTOL)?,
            atol: tol("atol", DEFAULT_ATOL)?,
        },
        (Some("rkmk45"), Some(_)) => {
            return Err(rd.err(
                "dt",
                Reader::text(&top["dt"]),
                "the adaptive integrator rkmk45 chooses its own steps: remove dt or use rkmk4",
            ))
        }
        (Some(other), _) => {
            return Err(rd.err(
                "integrator",
                format!("\"{other}\""),
                "expected \"rkmk4\" (fixed step) or \"rkmk45\" (adaptive)",
            ))
        }
    };
    let control_period = match top.get("control_period") {
        Some(v) => Some(rd.positive(v, "control_period")?),
        None => None,
    };

    let record_every = match top.get("record_every") {
        Some(v) => rd.positive(v, "record_every")?,
        None => DEFAULT_RECORD_EVERY,
    };
    let snapshot_times = match top.get("snapshot_times") {
        Some(v) => {
            let a = v.as_array().ok_or_else(|| {
                rd.err(
                    "snapshot_times",
                    Reader::text(v),
                    "expected an array of numbers",
                )
            })?;
            if a.len() > MAX_SNAPSHOTS {
                return Err(rd.err(
                    "snapshot_times",
                    format!("({} times)", a.len()),
                    format!("at most {MAX_SNAPSHOTS} snapshots (one panel each in the strip)"),
                ));
            }
            let mut out = Vec::with_capacity(a.len());
            for (k, x) in a.iter().enumerate() {
                let field = format!("snapshot_times[{k}]");
                let t = rd.number(x, &field)?;
                if t < 0.0 {
                    return Err(rd.err(&field, Reader::text(x), "must be >= 0"));
                }
                out.push(t);
            }
            out
        }
        None => PAPER_SNAPSHOT_TIMES.to_vec(),
    };
    let allow_compression = match top.get("allow_compression") {
        Some(Value::Bool(b)) => *b,
        Some(v) => {
            return Err(rd.err(
                "allow_compression",
                Reader::text(v),
                "expected true or false",
            ))
        }
        None => false,
    };

    let s = Scenario {
        name,
        description,
        params: case.params,
        initial: case.state,
        gains,
        attitude,
        x_d,
        b1d,
        t_final,
        controller,
        compare,
        implementation,
        method,
        record_every,
        snapshot_times,
        tracking,
        control_period,
        functions,
        allow_compression,
    };
    check_settings(&s, &Names::FILE)
        .map_err(|(field, value, reason)| rd.err(field, value, reason))?;
    Ok(s)
}

/// The names of the settings in messages: the scenario's fields, or the command line's flags
/// that overrode them.
#[derive(Clone, Copy, Debug)]
pub struct Names {
    /// `t_final` or `--t-final`.
    pub t_final: &'static str,
    /// `dt` or `--dt`.
    pub dt: &'static str,
}

impl Names {
    /// The fields of the scenario file.
    pub const FILE: Names = Names {
        t_final: "t_final",
        dt: "dt",
    };
}

/// Checks the settings that depend on one another, and the limits of the work a run does
/// (`docs/limits.md`), before anything runs: `(field, value, reason)` of the
/// first one refused, the fields named by `names`.
pub fn check_settings(s: &Scenario, names: &Names) -> Result<(), (&'static str, String, String)> {
    let tf = s.t_final;
    if let Method::Rkmk4 { dt } = s.method {
        if dt > tf {
            return Err((
                names.dt,
                Num(dt).to_string(),
                format!("is longer than {} = {}", names.t_final, Num(tf)),
            ));
        }
        let steps = tf / dt;
        if steps > MAX_STEPS {
            return Err((
                names.dt,
                Num(dt).to_string(),
                format!(
                    "{} / {} = {} steps, more than the limit of {} steps per run: a longer \
                     step or a shorter run",
                    names.t_final,
                    names.dt,
                    Num(steps.ceil()),
                    Num(MAX_STEPS)
                ),
            ));
        }
        if let Some(p) = s.control_period {
            if p < dt * (1.0 - 1e-12) {
                return Err((
                    "control_period",
                    Num(p).to_string(),
                    format!(
                        "is shorter than the step {} = {}: hold at least one step",
                        names.dt,
                        Num(dt)
                    ),
                ));
            }
        }
    }
    if let Method::Rkmk45 { rtol, .. } = s.method {
        if rtol < MIN_RTOL {
            return Err((
                "rtol",
                Num(rtol).to_string(),
                format!(
                    "below {}: the error estimate cannot resolve less than rounding",
                    Num(MIN_RTOL)
                ),
            ));
        }
    }
    if let Some(p) = s.control_period {
        if tf / p > MAX_STEPS {
            return Err((
                "control_period",
                Num(p).to_string(),
                format!(
                    "{} / control_period = {} hold periods, more than the limit of {} steps per \
                     run (each period is at least one step)",
                    names.t_final,
                    Num((tf / p).ceil()),
                    Num(MAX_STEPS)
                ),
            ));
        }
    }
    if tf / s.record_every > MAX_RECORDS as f64 {
        return Err((
            "record_every",
            Num(s.record_every).to_string(),
            format!(
                "{} / record_every = {} recorded points, more than the limit of {MAX_RECORDS}",
                names.t_final,
                Num((tf / s.record_every).ceil())
            ),
        ));
    }
    Ok(())
}

fn read_controller(rd: &Reader, v: &Value, field: &str) -> Result<Controller, ScenarioError> {
    let s = rd.string(v, field)?;
    Controller::from_name(s).ok_or_else(|| {
        rd.err(
            field,
            Reader::text(v),
            "expected \"proposed\", \"baseline\", \"zero_input\" or \"tracking\"",
        )
    })
}

/// The gains by the one gains reader (`gains_from_json`, as `quadcable gains --gains` reads
/// them), the attitude gains required.
fn read_gains(rd: &Reader, v: &Value, n: usize) -> Result<(Gains, AttitudeGains), ScenarioError> {
    if !v.is_object() {
        return Err(rd.err("gains", Reader::text(v), "expected an object"));
    }
    let (gains, attitude) = gains_from_json(&json!({ "gains": v }), n)
        .map_err(|e| rd.err(&e.field, e.value, e.reason))?;
    let attitude = attitude.ok_or_else(|| {
        rd.err(
            "gains.k_R_over_eps2",
            "(missing)",
            "missing field (a simulation needs the attitude gains k_R_over_eps2, \
             k_Omega_over_eps)",
        )
    })?;
    Ok((gains, attitude))
}

/// Where a scenario argument was found.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Source {
    /// A committed scenario, by name.
    Committed(&'static str),
    /// A file.
    File(std::path::PathBuf),
}

/// Finds a scenario: `-` (standard input), an existing file path, else a committed name (with
/// or without `.json`). Returns the text and its source.
pub fn resolve(arg: &str) -> Result<(String, Source), ScenarioError> {
    let path = std::path::Path::new(arg);
    if arg == "-" || path.is_file() {
        return read_document(path)
            .map(|t| (t, Source::File(path.to_path_buf())))
            .map_err(|e| ScenarioError {
                source_name: arg.to_string(),
                field: "(file)".into(),
                value: e.what,
                reason: format!("cannot read: {}", e.reason),
            });
    }
    let stem = arg.strip_suffix(".json").unwrap_or(arg);
    let stem = stem.strip_prefix("scenarios/").unwrap_or(stem);
    for (name, text) in COMMITTED {
        if *name == stem {
            return Ok((text.to_string(), Source::Committed(name)));
        }
    }
    let names: Vec<&str> = COMMITTED.iter().map(|(n, _)| *n).collect();
    Err(ScenarioError {
        source_name: arg.to_string(),
        field: "(scenario)".into(),
        value: arg.to_string(),
        reason: format!(
            "neither a file nor a committed scenario (committed: {})",
            names.join(", ")
        ),
    })
}

/// Loads a scenario by committed name or path ([`resolve`], then [`parse_scenario`]); a file's
/// default name is its stem.
pub fn load(arg: &str) -> Result<Scenario, ScenarioError> {
    load_with(arg, None)
}

/// [`load`] with a provider of the generated functions ([`parse_scenario_with`]).
pub fn load_with(
    arg: &str,
    provider: Option<(&'static str, Provider)>,
) -> Result<Scenario, ScenarioError> {
    let (text, source) = resolve(arg)?;
    match source {
        Source::Committed(name) => parse_scenario_with(&text, name, provider),
        Source::File(path) => {
            let mut s = parse_scenario_with(&text, arg, provider)?;
            if s.name == arg && arg == "-" {
                s.name = "stdin".into();
            } else if s.name == arg {
                if let Some(stem) = path.file_stem().and_then(|s| s.to_str()) {
                    s.name = stem.to_string();
                }
            }
            Ok(s)
        }
    }
}
