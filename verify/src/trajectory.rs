//! Payload trajectories and headings of `docs/trajectory-json.md`: the serde types, the
//! path-aware validating reader ([`parse_trajectory`], [`parse_heading`], [`parse_flat_request`])
//! and the closed-form derivatives of every order ([`Trajectory::derivatives`],
//! [`Heading::derivatives`]).
//!
//! Nothing here is numeric differentiation: sines and cosines are differentiated by advancing
//! their phase by `k pi / 2`, and the rest-to-rest polynomial by exact Bernstein differences
//! evaluated with de Casteljau's algorithm (stable convex combinations, no monomial expansion).

use std::fmt;

use serde::ser::{SerializeMap, Serializer};
use serde::{Deserialize, Serialize};
use serde_json::{json, Map, Value};

use crate::case::json::parse_cases;
use crate::case::text::{malformed_json, value_text, Num};
use crate::case::validation::ValidationError;
use crate::model::Params;
use crate::waypoints::{self, Allocator, Waypoints, WaypointsError, YawHeading};

/// The smallest smoothness `K` of a rest-to-rest transfer for `n` links, `2n + 4` (also the
/// default): every payload derivative the flat map reads is then continuous.
pub const fn min_smoothness(n: usize) -> usize {
    2 * n + 4
}

/// The largest smoothness `K` of a rest-to-rest transfer: `2 * 64 + 4`, the minimum for the
/// largest link count. Each evaluation of the transfer's derivatives costs `O(K^2)` per order
/// (`docs/limits.md`).
pub const MAX_SMOOTHNESS: usize = 132;

/// A heading is refused when `|b1d x e3| < HEADING_TOL |b1d|` (vertical: no heading at hover,
/// where `b3 = e3`); the flat map's own degeneracy threshold (`|b3 x b1d| < 1e-6 |b1d|`).
pub const HEADING_TOL: f64 = 1e-6;

// ---------------------------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------------------------

/// Why a trajectory, heading or flat request is refused. Every variant names the field (a path
/// such as `trajectory.radius` or `times[3]`) and the offending value as text.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum TrajectoryError {
    /// The document is not JSON.
    #[error("(document): line {line}, column {column}: malformed JSON: {message}")]
    Json {
        /// Line of the error.
        line: usize,
        /// Column of the error.
        column: usize,
        /// serde_json's message.
        message: String,
    },
    /// A required field is absent.
    #[error("{field} = (missing): missing field")]
    Missing {
        /// Path of the field.
        field: String,
    },
    /// A field of the wrong JSON type or shape.
    #[error("{field} = {value}: expected {expected}")]
    WrongType {
        /// Path of the field.
        field: String,
        /// The value as text.
        value: String,
        /// What was expected.
        expected: String,
    },
    /// A field the object does not have (a misspelt optional field would silently default).
    #[error("{field} = {value}: unknown field (known: {known})")]
    UnknownField {
        /// Path of the field.
        field: String,
        /// The value as text.
        value: String,
        /// The fields of this object.
        known: String,
    },
    /// An unknown `kind` of trajectory or heading.
    #[error("{field} = {value}: unknown kind (known: {known})")]
    UnknownKind {
        /// Path of the field.
        field: String,
        /// The value as text.
        value: String,
        /// The known kinds.
        known: String,
    },
    /// A number that is not finite (or overflows `f64`).
    #[error("{field} = {value}: not a finite number")]
    NonFinite {
        /// Path of the field.
        field: String,
        /// The value as text.
        value: String,
    },
    /// A radius, period or duration that is zero or negative.
    #[error("{field} = {value}: must be positive")]
    NotPositive {
        /// Path of the field.
        field: String,
        /// The value as text.
        value: String,
    },
    /// A rest-to-rest smoothness below `2n + 4`.
    #[error(
        "{field} = {value}: below the minimum 2n + 4 = {minimum} for n = {links} links (the flat \
         map needs payload derivatives up to order 2n + 4 continuous)"
    )]
    Smoothness {
        /// Path of the field.
        field: String,
        /// The value given.
        value: usize,
        /// `2n + 4`.
        minimum: usize,
        /// `n`.
        links: usize,
    },
    /// A zero heading vector.
    #[error("{field} = {value}: must not be zero")]
    HeadingZero {
        /// Path of the field.
        field: String,
        /// The value as text.
        value: String,
    },
    /// A vertical heading vector (parallel to `e3`).
    #[error("{field} = {value}: is vertical (parallel to e3): no heading at hover, where b3 = e3")]
    HeadingVertical {
        /// Path of the field.
        field: String,
        /// The value as text.
        value: String,
    },
    /// An empty list of times.
    #[error("{field} = []: no times")]
    NoTimes {
        /// Path of the field.
        field: String,
    },
    /// `params` refused by the case-JSON reader.
    #[error("{0}")]
    Params(ValidationError),
    /// A waypoints trajectory (or its heading) refused (`waypoints.rs`).
    #[error("{0}")]
    Waypoints(WaypointsError),
}

impl TrajectoryError {
    /// The path of the refused field (`(document)` for malformed JSON).
    pub fn field(&self) -> &str {
        match self {
            TrajectoryError::Json { .. } => "(document)",
            TrajectoryError::Missing { field }
            | TrajectoryError::WrongType { field, .. }
            | TrajectoryError::UnknownField { field, .. }
            | TrajectoryError::UnknownKind { field, .. }
            | TrajectoryError::NonFinite { field, .. }
            | TrajectoryError::NotPositive { field, .. }
            | TrajectoryError::Smoothness { field, .. }
            | TrajectoryError::HeadingZero { field, .. }
            | TrajectoryError::HeadingVertical { field, .. }
            | TrajectoryError::NoTimes { field } => field,
            TrajectoryError::Params(e) => &e.field,
            TrajectoryError::Waypoints(e) => &e.field,
        }
    }

    /// The refused value as text (`(missing)` for an absent field).
    pub fn value(&self) -> String {
        match self {
            TrajectoryError::Json { line, column, .. } => format!("line {line}, column {column}"),
            TrajectoryError::Missing { .. } => "(missing)".into(),
            TrajectoryError::NoTimes { .. } => "[]".into(),
            TrajectoryError::Smoothness { value, .. } => value.to_string(),
            TrajectoryError::WrongType { value, .. }
            | TrajectoryError::UnknownField { value, .. }
            | TrajectoryError::UnknownKind { value, .. }
            | TrajectoryError::NonFinite { value, .. }
            | TrajectoryError::NotPositive { value, .. }
            | TrajectoryError::HeadingZero { value, .. }
            | TrajectoryError::HeadingVertical { value, .. } => value.clone(),
            TrajectoryError::Params(e) => e.value.clone(),
            TrajectoryError::Waypoints(e) => e.value.clone(),
        }
    }

    /// Why it is refused: the message after `field = value: `.
    pub fn reason(&self) -> String {
        let full = self.to_string();
        let prefix = match self {
            TrajectoryError::Json { .. } => format!("(document): {}: ", self.value()),
            _ => format!("{} = {}: ", self.field(), self.value()),
        };
        full.strip_prefix(&prefix).unwrap_or(&full).to_string()
    }
}

// ---------------------------------------------------------------------------------------------
// Types
// ---------------------------------------------------------------------------------------------

/// A payload trajectory `x_n(t)` (`"trajectory"` of trajectory-json.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Trajectory {
    /// `x_n(t) = position`.
    Hover {
        /// The fixed payload position.
        position: [f64; 3],
    },
    /// `center + radius [cos(w t + phase), sin(w t + phase), 0]`, `w = 2 pi / period`.
    Circle {
        /// Centre.
        center: [f64; 3],
        /// Radius (m), positive.
        radius: f64,
        /// Period (s), positive.
        period: f64,
        /// Phase at `t = 0` (rad), default 0.
        #[serde(default)]
        phase: f64,
    },
    /// `center_k + amplitude_k sin(frequency_k t + phase_k)` per axis `k`.
    Lissajous {
        /// Centre.
        center: [f64; 3],
        /// Amplitude per axis (m).
        amplitude: [f64; 3],
        /// Angular frequency per axis (rad/s).
        frequency: [f64; 3],
        /// Phase per axis (rad).
        phase: [f64; 3],
    },
    /// `from + (to - from) s((t - start) / duration)`, held before `start` and after the end.
    RestToRest {
        /// Start position.
        from: [f64; 3],
        /// End position.
        to: [f64; 3],
        /// Duration of the transfer (s), positive.
        duration: f64,
        /// Start time (s), default 0.
        #[serde(default)]
        start: f64,
        /// Order `K` of the polynomial; `None` until resolved for a link count
        /// ([`Trajectory::resolved`], [`parse_trajectory`] fill `2n + 4`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        smoothness: Option<usize>,
    },
    /// A minimum-snap path through waypoints (`waypoints.rs`), planned.
    Waypoints(Waypoints),
}

/// The desired heading `b1d(t)` (`"heading"` of trajectory-json.md).
#[derive(Clone, Debug, PartialEq)]
pub enum Heading {
    /// A constant direction, normalized by the reader.
    Constant([f64; 3]),
    /// `b1d(t) = [cos(initial + rate t), sin(initial + rate t), 0]`.
    YawRate {
        /// Yaw at `t = 0` (rad).
        initial: f64,
        /// Yaw rate (rad/s).
        rate: f64,
    },
    /// Through the yaws of a waypoints trajectory (`{"kind": "waypoints"}`).
    Waypoints(YawHeading),
    /// `b1d(t) = [cos psi, sin psi, 0]` with `psi(t) = initial + rate t + amplitude
    /// sin(frequency t + phase)`: a yaw that accelerates (`psi'' = -amplitude frequency^2
    /// sin(frequency t + phase)`), smooth to every order.
    YawSine {
        /// `psi(0) - amplitude sin(phase)` (rad).
        initial: f64,
        /// Mean yaw rate (rad/s).
        rate: f64,
        /// Amplitude of the yaw oscillation (rad).
        amplitude: f64,
        /// Its angular frequency (rad/s).
        frequency: f64,
        /// Its phase (rad).
        phase: f64,
    },
}

impl Serialize for Heading {
    /// A constant heading as its bare vector, a yaw rate as `{"kind": "yaw_rate", ...}`, a yaw
    /// oscillation as `{"kind": "yaw_sine", ...}`.
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Heading::Constant(b) => b.serialize(s),
            Heading::YawRate { initial, rate } => {
                let mut m = s.serialize_map(Some(3))?;
                m.serialize_entry("kind", "yaw_rate")?;
                m.serialize_entry("initial", initial)?;
                m.serialize_entry("rate", rate)?;
                m.end()
            }
            Heading::Waypoints(_) => {
                let mut m = s.serialize_map(Some(1))?;
                m.serialize_entry("kind", "waypoints")?;
                m.end()
            }
            Heading::YawSine {
                initial,
                rate,
                amplitude,
                frequency,
                phase,
            } => {
                let mut m = s.serialize_map(Some(6))?;
                m.serialize_entry("kind", "yaw_sine")?;
                m.serialize_entry("initial", initial)?;
                m.serialize_entry("rate", rate)?;
                m.serialize_entry("amplitude", amplitude)?;
                m.serialize_entry("frequency", frequency)?;
                m.serialize_entry("phase", phase)?;
                m.end()
            }
        }
    }
}

impl<'de> Deserialize<'de> for Heading {
    /// Through [`parse_heading`] (every form, normalized and validated).
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = Value::deserialize(d)?;
        parse_heading(&v, "heading").map_err(serde::de::Error::custom)
    }
}

/// A `quadcable flat` request as in the JSON: `{params, trajectory, heading, times}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FlatRequestJson {
    /// Parameters as in case-json.md.
    pub params: crate::case::json::ParamsJson,
    /// Payload trajectory.
    pub trajectory: Trajectory,
    /// Heading.
    pub heading: Heading,
    /// Evaluation times (s), in output order.
    pub times: Vec<f64>,
}

/// A validated flat request in model types.
#[derive(Clone, Debug, PartialEq)]
pub struct FlatRequest {
    /// Parameters, validated by the case-JSON rule.
    pub params: Params,
    /// Trajectory, validated for `n` and resolved (`smoothness` filled).
    pub trajectory: Trajectory,
    /// Heading, normalized.
    pub heading: Heading,
    /// Evaluation times, finite, in the file's order.
    pub times: Vec<f64>,
}

// ---------------------------------------------------------------------------------------------
// Derivatives
// ---------------------------------------------------------------------------------------------

/// `(cos(theta + k pi/2), sin(theta + k pi/2))` from `(cos theta, sin theta)`, exactly.
fn quarter_turns(c: f64, s: f64, k: usize) -> (f64, f64) {
    match k % 4 {
        0 => (c, s),
        1 => (-s, c),
        2 => (-c, -s),
        _ => (s, -c),
    }
}

/// `d^m/dtau^m` of the transfer polynomial `s` of order `k` (degree `N = 2K + 1`, Bernstein
/// coefficients `b_i = [i > K]`) at `tau` in `[0, 1]`: `N!/(N-m)! sum_i (Delta^m b)_i
/// B_{i,N-m}(tau)`, the sum by de Casteljau.
pub fn transfer_derivative(k: usize, m: usize, tau: f64) -> f64 {
    let degree = 2 * k + 1;
    if m > degree {
        return 0.0;
    }
    // Forward differences of the step sequence (integers, exact while below 2^53).
    let mut c: Vec<f64> = (0..=degree)
        .map(|i| if i > k { 1.0 } else { 0.0 })
        .collect();
    for _ in 0..m {
        for i in 0..c.len() - 1 {
            c[i] = c[i + 1] - c[i];
        }
        c.pop();
    }
    // de Casteljau on the degree N - m polynomial.
    let u = 1.0 - tau;
    let len = c.len();
    for r in 1..len {
        for i in 0..len - r {
            c[i] = u * c[i] + tau * c[i + 1];
        }
    }
    let falling: f64 = (0..m).map(|j| (degree - j) as f64).product();
    falling * c[0]
}

impl Trajectory {
    /// `x_n(t)` and its derivatives of orders `0..=order` (raw derivatives, not Taylor
    /// coefficients), in closed form. A rest-to-rest transfer not yet resolved for a link count
    /// uses `K = 6`, the default for one link.
    pub fn derivatives(&self, t: f64, order: usize) -> Vec<[f64; 3]> {
        let mut out = vec![[0.0; 3]; order + 1];
        match self {
            Trajectory::Hover { position } => out[0] = *position,
            Trajectory::Circle {
                center,
                radius,
                period,
                phase,
            } => {
                let w = 2.0 * std::f64::consts::PI / period;
                let (s, c) = (w * t + phase).sin_cos();
                let mut scale = *radius;
                for (k, d) in out.iter_mut().enumerate() {
                    let (ck, sk) = quarter_turns(c, s, k);
                    *d = [scale * ck, scale * sk, 0.0];
                    scale *= w;
                }
                for a in 0..3 {
                    out[0][a] += center[a];
                }
            }
            Trajectory::Lissajous {
                center,
                amplitude,
                frequency,
                phase,
            } => {
                for a in 0..3 {
                    let (s, c) = (frequency[a] * t + phase[a]).sin_cos();
                    let mut scale = amplitude[a];
                    for (k, d) in out.iter_mut().enumerate() {
                        // d^k sin(theta) = sin(theta + k pi/2).
                        d[a] = scale * quarter_turns(c, s, k).1;
                        scale *= frequency[a];
                    }
                    out[0][a] += center[a];
                }
            }
            Trajectory::RestToRest {
                from,
                to,
                duration,
                start,
                smoothness,
            } => {
                let k = smoothness.unwrap_or(min_smoothness(1));
                let tau = (t - start) / duration;
                if tau <= 0.0 {
                    out[0] = *from;
                } else if tau >= 1.0 {
                    out[0] = *to;
                } else {
                    let mut scale = 1.0;
                    for (m, d) in out.iter_mut().enumerate() {
                        let sm = transfer_derivative(k, m, tau) * scale;
                        for a in 0..3 {
                            d[a] = (to[a] - from[a]) * sm;
                        }
                        if m == 0 {
                            for a in 0..3 {
                                d[a] += from[a];
                            }
                        }
                        scale /= duration;
                    }
                }
            }
            Trajectory::Waypoints(w) => out = w.derivatives(t, order),
        }
        out
    }

    /// Checks the trajectory for a model of `n` links: every number finite, radius, period and
    /// duration positive, smoothness at least `2n + 4`. `path` prefixes the field names.
    pub fn validate(&self, n: usize, path: &str) -> Result<(), TrajectoryError> {
        let f = |name: &str| join(path, name);
        match self {
            Trajectory::Hover { position } => finite3(&f("position"), position),
            Trajectory::Circle {
                center,
                radius,
                period,
                phase,
            } => {
                finite3(&f("center"), center)?;
                positive(&f("radius"), *radius)?;
                positive(&f("period"), *period)?;
                finite(&f("phase"), *phase)
            }
            Trajectory::Lissajous {
                center,
                amplitude,
                frequency,
                phase,
            } => {
                finite3(&f("center"), center)?;
                finite3(&f("amplitude"), amplitude)?;
                finite3(&f("frequency"), frequency)?;
                finite3(&f("phase"), phase)
            }
            Trajectory::RestToRest {
                from,
                to,
                duration,
                start,
                smoothness,
            } => {
                finite3(&f("from"), from)?;
                finite3(&f("to"), to)?;
                positive(&f("duration"), *duration)?;
                finite(&f("start"), *start)?;
                match smoothness {
                    Some(k) if *k < min_smoothness(n) => Err(TrajectoryError::Smoothness {
                        field: f("smoothness"),
                        value: *k,
                        minimum: min_smoothness(n),
                        links: n,
                    }),
                    Some(k) if *k > MAX_SMOOTHNESS => Err(TrajectoryError::WrongType {
                        field: f("smoothness"),
                        value: k.to_string(),
                        expected: format!(
                            "an integer from 2n + 4 = {} to {MAX_SMOOTHNESS} (the cost of the \
                             transfer's derivatives grows as the square of it)",
                            min_smoothness(n)
                        ),
                    }),
                    _ => Ok(()),
                }
            }
            Trajectory::Waypoints(w) => w.validate(n, path).map_err(TrajectoryError::Waypoints),
        }
    }

    /// [`Trajectory::validate`], then a copy with the default smoothness `2n + 4` filled in
    /// (a waypoints plan without a given smoothness is planned again for `n`).
    pub fn resolved(&self, n: usize, path: &str) -> Result<Trajectory, TrajectoryError> {
        if let Trajectory::Waypoints(w) = self {
            return w
                .resolved(n, path)
                .map(Trajectory::Waypoints)
                .map_err(TrajectoryError::Waypoints);
        }
        self.validate(n, path)?;
        let mut out = self.clone();
        if let Trajectory::RestToRest { smoothness, .. } = &mut out {
            smoothness.get_or_insert(min_smoothness(n));
        }
        Ok(out)
    }
}

impl Heading {
    /// `b1d(t)` and its derivatives of orders `0..=order`, in closed form.
    pub fn derivatives(&self, t: f64, order: usize) -> Vec<[f64; 3]> {
        let mut out = vec![[0.0; 3]; order + 1];
        match self {
            Heading::Constant(b) => out[0] = *b,
            Heading::YawRate { initial, rate } => {
                let (s, c) = (initial + rate * t).sin_cos();
                let mut scale = 1.0;
                for (k, d) in out.iter_mut().enumerate() {
                    let (ck, sk) = quarter_turns(c, s, k);
                    *d = [scale * ck, scale * sk, 0.0];
                    scale *= rate;
                }
            }
            Heading::Waypoints(y) => out = y.derivatives(t, order),
            Heading::YawSine {
                initial,
                rate,
                amplitude,
                frequency,
                phase,
            } => {
                // psi^(j), j = 0..=order: d^j sin(theta) = sin(theta + j pi/2).
                let (s, c) = (frequency * t + phase).sin_cos();
                let mut scale = *amplitude;
                let psi: Vec<f64> = (0..=order)
                    .map(|j| {
                        let v = scale * quarter_turns(c, s, j).1;
                        scale *= frequency;
                        v + match j {
                            0 => initial + rate * t,
                            1 => *rate,
                            _ => 0.0,
                        }
                    })
                    .collect();
                // z = exp(i psi): z^(m+1) = sum_{j=0..m} C(m, j) (i psi^(j+1)) z^(m-j).
                let (sp, cp) = psi[0].sin_cos();
                let mut z: Vec<(f64, f64)> = vec![(cp, sp)];
                let mut binom = vec![1.0f64];
                for m in 0..order {
                    let next = (0..=m).fold((0.0, 0.0), |acc, j| {
                        let w = binom[j] * psi[j + 1];
                        let (re, im) = z[m - j];
                        (acc.0 - w * im, acc.1 + w * re)
                    });
                    z.push(next);
                    // Row m + 1 of Pascal's triangle.
                    binom = (0..=m + 1)
                        .map(|j| {
                            if j == 0 || j == m + 1 {
                                1.0
                            } else {
                                binom[j - 1] + binom[j]
                            }
                        })
                        .collect();
                }
                for (d, (re, im)) in out.iter_mut().zip(z) {
                    *d = [re, im, 0.0];
                }
            }
        }
        out
    }

    /// `[b1d, b1d', b1d'']` at `t`: what the flat map reads.
    pub fn jets(&self, t: f64) -> [[f64; 3]; 3] {
        let d = self.derivatives(t, 2);
        [d[0], d[1], d[2]]
    }

    /// A constant heading: normalized, refused when zero, non-finite or vertical.
    pub fn constant(b: [f64; 3], path: &str) -> Result<Heading, TrajectoryError> {
        finite3(path, &b)?;
        let norm = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
        if norm == 0.0 {
            return Err(TrajectoryError::HeadingZero {
                field: path.to_string(),
                value: fmt3(&b),
            });
        }
        let u = b.map(|x| x / norm);
        if (u[0] * u[0] + u[1] * u[1]).sqrt() < HEADING_TOL {
            return Err(TrajectoryError::HeadingVertical {
                field: path.to_string(),
                value: fmt3(&b),
            });
        }
        Ok(Heading::Constant(u))
    }
}

// ---------------------------------------------------------------------------------------------
// Path-aware reader
// ---------------------------------------------------------------------------------------------

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

fn text(v: &Value) -> String {
    value_text(v)
}

fn fmt3(a: &[f64; 3]) -> String {
    format!("[{}, {}, {}]", Num(a[0]), Num(a[1]), Num(a[2]))
}

fn finite(field: &str, x: f64) -> Result<(), TrajectoryError> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(TrajectoryError::NonFinite {
            field: field.to_string(),
            value: Num(x).to_string(),
        })
    }
}

fn finite3(field: &str, a: &[f64; 3]) -> Result<(), TrajectoryError> {
    for (k, x) in a.iter().enumerate() {
        finite(&format!("{field}[{k}]"), *x)?;
    }
    Ok(())
}

fn positive(field: &str, x: f64) -> Result<(), TrajectoryError> {
    finite(field, x)?;
    if x > 0.0 {
        Ok(())
    } else {
        Err(TrajectoryError::NotPositive {
            field: field.to_string(),
            value: Num(x).to_string(),
        })
    }
}

fn wrong(field: &str, v: &Value, expected: &str) -> TrajectoryError {
    TrajectoryError::WrongType {
        field: field.to_string(),
        value: text(v),
        expected: expected.to_string(),
    }
}

fn number(v: &Value, field: &str) -> Result<f64, TrajectoryError> {
    match v {
        Value::Number(n) => match n.as_f64() {
            Some(x) if x.is_finite() => Ok(x),
            _ => Err(TrajectoryError::NonFinite {
                field: field.to_string(),
                value: text(v),
            }),
        },
        _ => Err(wrong(field, v, "a number")),
    }
}

fn vec3(v: &Value, field: &str) -> Result<[f64; 3], TrajectoryError> {
    let a = v
        .as_array()
        .filter(|a| a.len() == 3)
        .ok_or_else(|| wrong(field, v, "an array of 3 numbers"))?;
    let mut out = [0.0; 3];
    for (k, x) in a.iter().enumerate() {
        out[k] = number(x, &format!("{field}[{k}]"))?;
    }
    Ok(out)
}

struct Obj<'a> {
    map: &'a Map<String, Value>,
    path: &'a str,
}

impl<'a> Obj<'a> {
    fn new(v: &'a Value, path: &'a str, known: &[&str]) -> Result<Self, TrajectoryError> {
        let map = v.as_object().ok_or_else(|| wrong(path, v, "an object"))?;
        for (key, value) in map {
            if !known.contains(&key.as_str()) {
                return Err(TrajectoryError::UnknownField {
                    field: join(path, key),
                    value: text(value),
                    known: known.join(", "),
                });
            }
        }
        Ok(Self { map, path })
    }

    fn get(&self, key: &str) -> Result<&'a Value, TrajectoryError> {
        self.map.get(key).ok_or_else(|| TrajectoryError::Missing {
            field: join(self.path, key),
        })
    }

    fn number(&self, key: &str) -> Result<f64, TrajectoryError> {
        number(self.get(key)?, &join(self.path, key))
    }

    fn number_or(&self, key: &str, default: f64) -> Result<f64, TrajectoryError> {
        match self.map.get(key) {
            Some(v) => number(v, &join(self.path, key)),
            None => Ok(default),
        }
    }

    fn vec3(&self, key: &str) -> Result<[f64; 3], TrajectoryError> {
        vec3(self.get(key)?, &join(self.path, key))
    }
}

const KINDS: &str = "hover, circle, lissajous, rest_to_rest, waypoints";

/// Reads and validates a trajectory object for a model of `n` links; `path` names it in errors
/// (`"trajectory"`). Unknown fields are refused (a misspelt `phase` would silently be 0); the
/// result is resolved (`smoothness` filled with `2n + 4` when absent).
pub fn parse_trajectory(v: &Value, path: &str, n: usize) -> Result<Trajectory, TrajectoryError> {
    let kind_path = join(path, "kind");
    let kind_value = v
        .as_object()
        .ok_or_else(|| wrong(path, v, "an object"))?
        .get("kind")
        .ok_or_else(|| TrajectoryError::Missing {
            field: kind_path.clone(),
        })?;
    let kind = kind_value
        .as_str()
        .ok_or_else(|| wrong(&kind_path, kind_value, "a string"))?;
    let known: &[&str] = match kind {
        "hover" => &["kind", "position"],
        "circle" => &["kind", "center", "radius", "period", "phase"],
        "lissajous" => &["kind", "center", "amplitude", "frequency", "phase"],
        "rest_to_rest" => &["kind", "from", "to", "duration", "start", "smoothness"],
        "waypoints" => {
            return waypoints::read(v, path, n)
                .and_then(|spec| Waypoints::plan(spec, path))
                .map(Trajectory::Waypoints)
                .map_err(TrajectoryError::Waypoints)
        }
        _ => {
            return Err(TrajectoryError::UnknownKind {
                field: kind_path,
                value: text(kind_value),
                known: KINDS.into(),
            })
        }
    };
    let o = Obj::new(v, path, known)?;
    let trajectory = match kind {
        "hover" => Trajectory::Hover {
            position: o.vec3("position")?,
        },
        "circle" => Trajectory::Circle {
            center: o.vec3("center")?,
            radius: o.number("radius")?,
            period: o.number("period")?,
            phase: o.number_or("phase", 0.0)?,
        },
        "lissajous" => Trajectory::Lissajous {
            center: o.vec3("center")?,
            amplitude: o.vec3("amplitude")?,
            frequency: o.vec3("frequency")?,
            phase: o.vec3("phase")?,
        },
        _ => {
            let smoothness = match o.map.get("smoothness") {
                Some(s) => {
                    let field = join(path, "smoothness");
                    let k = s
                        .as_u64()
                        .ok_or_else(|| wrong(&field, s, "a non-negative integer"))?;
                    Some(usize::try_from(k).map_err(|_| wrong(&field, s, "a smaller integer"))?)
                }
                None => None,
            };
            Trajectory::RestToRest {
                from: o.vec3("from")?,
                to: o.vec3("to")?,
                duration: o.number("duration")?,
                start: o.number_or("start", 0.0)?,
                smoothness,
            }
        }
    };
    trajectory.resolved(n, path)
}

/// Reads a heading: a bare vector `[3]`, `{"b1d": [3]}`, `{"kind": "yaw_rate", "initial",
/// "rate"}` or `{"kind": "yaw_sine", "initial", "rate" (default 0), "amplitude", "frequency",
/// "phase" (default 0)}`; a constant is normalized and refused when zero or vertical.
pub fn parse_heading(v: &Value, path: &str) -> Result<Heading, TrajectoryError> {
    match v {
        Value::Array(_) => Heading::constant(vec3(v, path)?, path),
        Value::Object(map) => match map.get("kind") {
            None if !map.contains_key("b1d") => Err(wrong(
                path,
                v,
                "{\"b1d\": [3]} or {\"kind\": \"yaw_rate\", \"initial\", \"rate\"} (this \
                 object has neither \"b1d\" nor \"kind\")",
            )),
            None => {
                let o = Obj::new(v, path, &["b1d"])?;
                let field = join(path, "b1d");
                Heading::constant(o.vec3("b1d")?, &field)
            }
            Some(Value::String(k)) if k == "yaw_rate" => {
                let o = Obj::new(v, path, &["kind", "initial", "rate"])?;
                Ok(Heading::YawRate {
                    initial: o.number("initial")?,
                    rate: o.number("rate")?,
                })
            }
            Some(Value::String(k)) if k == "waypoints" => {
                Err(TrajectoryError::Waypoints(WaypointsError {
                    field: join(path, "kind"),
                    value: "\"waypoints\"".into(),
                    reason: "takes the yaws of a waypoints trajectory (read with it: \
                             parse_trajectory_and_heading)"
                        .into(),
                }))
            }
            Some(Value::String(k)) if k == "yaw_sine" => {
                let o = Obj::new(
                    v,
                    path,
                    &["kind", "initial", "rate", "amplitude", "frequency", "phase"],
                )?;
                Ok(Heading::YawSine {
                    initial: o.number("initial")?,
                    rate: o.number_or("rate", 0.0)?,
                    amplitude: o.number("amplitude")?,
                    frequency: o.number("frequency")?,
                    phase: o.number_or("phase", 0.0)?,
                })
            }
            Some(Value::String(_)) => Err(TrajectoryError::UnknownKind {
                field: join(path, "kind"),
                value: text(&map["kind"]),
                known: "yaw_rate, yaw_sine, waypoints (or a constant: [b1d] or {\"b1d\": [..]})"
                    .into(),
            }),
            Some(other) => Err(wrong(&join(path, "kind"), other, "a string")),
        },
        _ => Err(wrong(
            path,
            v,
            "a vector [3], {\"b1d\": [3]}, {\"kind\": \"yaw_rate\", ..} or {\"kind\": \"yaw_sine\", ..}",
        )),
    }
}

/// Reads `params` (case-json.md) through the case-JSON reader, which validates it; only the
/// parameters are read (the state given to the reader is a hanging cable at rest).
pub fn parse_params(v: &Value) -> Result<Params, TrajectoryError> {
    let n = v
        .get("mi")
        .and_then(Value::as_array)
        .map_or(1, |a| a.len().max(1));
    let case = json!({
        "params": v,
        "state": {
            "x": [0.0, 0.0, 0.0], "v": [0.0, 0.0, 0.0],
            "R": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "Omega": [0.0, 0.0, 0.0],
            "q": vec![[0.0, 0.0, 1.0]; n], "omega": vec![[0.0, 0.0, 0.0]; n],
        },
        "input": {"f": 0.0, "M": [0.0, 0.0, 0.0]},
    });
    let cases = parse_cases(&case.to_string()).map_err(|e| {
        TrajectoryError::Params(ValidationError {
            field: e.field,
            value: e.value,
            reason: e.reason,
        })
    })?;
    cases
        .into_iter()
        .next()
        .map(|c| c.params)
        .ok_or_else(|| TrajectoryError::Missing {
            field: "params".into(),
        })
}

/// Reads a trajectory and its heading together, for a model `params`: a waypoints trajectory
/// is planned (durations from limits by `allocator`, which owns a flat map; without one,
/// limits are refused) and `{"kind": "waypoints"}` takes its yaws; other kinds are
/// [`parse_trajectory`] and [`parse_heading`].
pub fn parse_trajectory_and_heading(
    trajectory: &Value,
    heading: &Value,
    params: &Params,
    allocator: Option<&dyn Allocator>,
) -> Result<(Trajectory, Heading), TrajectoryError> {
    let n = params.links();
    if !waypoints::is_waypoints(trajectory) {
        return Ok((
            parse_trajectory(trajectory, "trajectory", n)?,
            parse_heading(heading, "heading")?,
        ));
    }
    let spec = waypoints::read(trajectory, "trajectory", n).map_err(TrajectoryError::Waypoints)?;
    let own = parse_own_heading(heading)?;
    let jets = |t: f64| own.as_ref().map_or([[0.0; 3]; 3], |h| h.jets(t));
    let jets_ref: &dyn Fn(f64) -> [[f64; 3]; 3] = &jets;
    let (w, yaw) = waypoints::resolve(
        spec,
        "trajectory",
        "heading",
        own.as_ref().map(|_| jets_ref),
        params,
        allocator,
    )
    .map_err(TrajectoryError::Waypoints)?;
    // `resolve` refuses `{"kind": "waypoints"}` without yaws.
    let heading = match own {
        Some(h) => h,
        None => Heading::Waypoints(yaw.ok_or_else(|| TrajectoryError::Missing {
            field: "trajectory.points[0].yaw".into(),
        })?),
    };
    Ok((Trajectory::Waypoints(w), heading))
}

/// The heading of a document with a waypoints trajectory: `None` for `{"kind": "waypoints"}`
/// (the waypoints' yaws), else [`parse_heading`].
pub fn parse_own_heading(heading: &Value) -> Result<Option<Heading>, TrajectoryError> {
    if waypoints::is_waypoints(heading) {
        Ok(None)
    } else {
        parse_heading(heading, "heading").map(Some)
    }
}

/// A request document: JSON text, or the line and column where it is not JSON.
pub fn parse_document(text_in: &str) -> Result<Value, TrajectoryError> {
    serde_json::from_str(text_in).map_err(|e| {
        let (_, reason) = malformed_json(text_in, &e);
        TrajectoryError::Json {
            line: e.line(),
            column: e.column(),
            message: reason
                .strip_prefix("malformed JSON: ")
                .unwrap_or(&reason)
                .to_string(),
        }
    })
}

/// Reads and validates a flat request `{params, trajectory, heading, times}`. Other top-level
/// fields are ignored, as in case-json.md; inside `trajectory` and `heading` they are refused.
/// A waypoints trajectory timed by limits is refused ([`parse_flat_request_with`] takes the
/// allocator that finds its durations).
pub fn parse_flat_request(text_in: &str) -> Result<FlatRequest, TrajectoryError> {
    parse_flat_request_with(text_in, None)
}

/// [`parse_flat_request`] with the allocator of durations from limits.
pub fn parse_flat_request_with(
    text_in: &str,
    allocator: Option<&dyn Allocator>,
) -> Result<FlatRequest, TrajectoryError> {
    let value = parse_document(text_in)?;
    let top = value
        .as_object()
        .ok_or_else(|| wrong("(document)", &value, "a JSON object"))?;
    let get = |key: &str| {
        top.get(key).ok_or_else(|| TrajectoryError::Missing {
            field: key.to_string(),
        })
    };
    let params_value = get("params")?;
    if !params_value.is_object() {
        return Err(wrong("params", params_value, "an object"));
    }
    let params = parse_params(params_value)?;
    let (trajectory, heading) =
        parse_trajectory_and_heading(get("trajectory")?, get("heading")?, &params, allocator)?;
    let times_value = get("times")?;
    let list = times_value
        .as_array()
        .ok_or_else(|| wrong("times", times_value, "an array of numbers"))?;
    if list.is_empty() {
        return Err(TrajectoryError::NoTimes {
            field: "times".into(),
        });
    }
    let times = list
        .iter()
        .enumerate()
        .map(|(k, t)| number(t, &format!("times[{k}]")))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(FlatRequest {
        params,
        trajectory,
        heading,
        times,
    })
}

impl fmt::Display for Trajectory {
    /// One line, e.g. `lissajous (center [0, 0, 0], ...)`: the JSON of the object.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match serde_json::to_string(self) {
            Ok(s) => f.write_str(&s),
            Err(_) => f.write_str("(trajectory)"),
        }
    }
}
