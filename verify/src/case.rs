//! The case-JSON exchange format (`shared/formats/case-json.md`): serde types, path-aware parsing
//! into the model types, input validation with typed errors, the result type, and the flat slice
//! layouts of the generated entry points.
//!
//! Parsing never panics: malformed JSON, wrong types, missing fields, numbers that overflow `f64`
//! and cases off the configuration manifold all come back as a [`CaseError`] naming the case
//! index, the field (a path such as `state.q[2]`), the offending value and the reason.

use std::fmt;

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::energy;
use crate::model::{Accel, Input, Params, State};

/// Tolerance on `| |q_i| - 1 |` accepted by [`validate`].
pub const UNIT_TOL: f64 = 1e-9;
/// Tolerance on `|q_i . omega_i| / max(1, |omega_i|)` accepted by [`validate`].
pub const TANGENT_TOL: f64 = 1e-9;
/// Tolerance on `||R^T R - I||_F` accepted by [`validate`].
pub const ROTATION_TOL: f64 = 1e-9;
/// Relative tolerance on the asymmetry of `J`, `max |J_ij - J_ji| / max |J_ij|`, accepted by [`validate`].
pub const SYMMETRY_TOL: f64 = 1e-9;

// ---------------------------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------------------------

/// A refused input: the field (case-JSON path, e.g. `state.q[2]`), its value as text, and why.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{field} = {value}: {reason}")]
pub struct ValidationError {
    /// Path of the field in the case-JSON vocabulary, e.g. `params.J[0][1]` or `state.q[2]`.
    pub field: String,
    /// The offending value, as text.
    pub value: String,
    /// Why the value is refused.
    pub reason: String,
}

impl ValidationError {
    fn new(field: impl Into<String>, value: impl Into<String>, reason: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            value: value.into(),
            reason: reason.into(),
        }
    }
}

/// Failure of a forward-dynamics evaluation (either formulation).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// The input is structurally unusable (no links, mismatched lengths, non-finite numbers,
    /// non-positive masses or lengths).
    #[error("invalid input: {0}")]
    Invalid(#[from] ValidationError),
    /// A linear system of the formulation is singular to working precision.
    #[error("singular system: {what}")]
    Singular {
        /// Which system (e.g. `J`, `ELwm matrix`, `tension tridiagonal`).
        what: String,
    },
    /// The computation produced a non-finite output (overflow).
    #[error("non-finite result in {field}")]
    NonFiniteResult {
        /// Output field (result-JSON name, e.g. `qdd[3]`).
        field: String,
    },
}

/// A refused case file: case index (`None` for document-level problems such as malformed JSON
/// or an empty array), field path, value as text and reason.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub struct CaseError {
    /// Index of the case in the file (0 for a single-object file); `None` for the whole document.
    pub index: Option<usize>,
    /// Path of the field, e.g. `state.q[2]`; `(document)` for document-level problems.
    pub field: String,
    /// The offending value as text (truncated when long).
    pub value: String,
    /// Why it is refused.
    pub reason: String,
}

impl fmt::Display for CaseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.index {
            Some(i) => write!(
                f,
                "case {i}: {} = {}: {}",
                self.field, self.value, self.reason
            ),
            None => write!(f, "{}: {}: {}", self.field, self.value, self.reason),
        }
    }
}

impl CaseError {
    fn at(index: usize, e: ValidationError) -> Self {
        Self {
            index: Some(index),
            field: e.field,
            value: e.value,
            reason: e.reason,
        }
    }

    fn document(value: impl Into<String>, reason: impl Into<String>) -> Self {
        Self {
            index: None,
            field: "(document)".into(),
            value: value.into(),
            reason: reason.into(),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Validation
// ---------------------------------------------------------------------------------------------

fn fmt_vec(v: &Vector3<f64>) -> String {
    format!("[{}, {}, {}]", v[0], v[1], v[2])
}

fn fmt_mat(m: &Matrix3<f64>) -> String {
    let row = |i: usize| format!("[{}, {}, {}]", m[(i, 0)], m[(i, 1)], m[(i, 2)]);
    format!("[{}, {}, {}]", row(0), row(1), row(2))
}

fn finite_scalar(field: &str, x: f64) -> Result<(), ValidationError> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(ValidationError::new(
            field,
            x.to_string(),
            "not a finite number",
        ))
    }
}

fn finite_vec(field: &str, v: &Vector3<f64>) -> Result<(), ValidationError> {
    for k in 0..3 {
        if !v[k].is_finite() {
            return Err(ValidationError::new(
                format!("{field}[{k}]"),
                v[k].to_string(),
                "not a finite number",
            ));
        }
    }
    Ok(())
}

fn finite_mat(field: &str, m: &Matrix3<f64>) -> Result<(), ValidationError> {
    for r in 0..3 {
        for c in 0..3 {
            if !m[(r, c)].is_finite() {
                return Err(ValidationError::new(
                    format!("{field}[{r}][{c}]"),
                    m[(r, c)].to_string(),
                    "not a finite number",
                ));
            }
        }
    }
    Ok(())
}

fn positive(field: &str, x: f64) -> Result<(), ValidationError> {
    if x > 0.0 {
        Ok(())
    } else {
        Err(ValidationError::new(
            field,
            x.to_string(),
            "must be positive",
        ))
    }
}

/// Structural checks every forward-dynamics call makes: `n >= 1`, matching lengths of `mi`, `li`,
/// `q`, `omega`, all numbers finite, `m, m_i, l_i > 0`.
///
/// It does not check the manifold constraints (`|q_i| = 1`, `q_i . omega_i = 0`, `R` in SO(3)) or
/// `J` SPD: integrators evaluate the dynamics slightly off the manifold (see [`validate`]).
pub fn check_structure(p: &Params, s: &State, u: &Input) -> Result<(), ValidationError> {
    let n = p.mi.len();
    if n == 0 {
        return Err(ValidationError::new(
            "params.mi",
            "[]",
            "n = 0: at least one link is required",
        ));
    }
    let lens = [
        ("params.li", p.li.len()),
        ("state.q", s.q.len()),
        ("state.omega", s.omega.len()),
    ];
    for (field, len) in lens {
        if len != n {
            return Err(ValidationError::new(
                field,
                format!("({len} entries)"),
                format!("has {len} entries but params.mi has {n} (n = {n})"),
            ));
        }
    }
    finite_scalar("params.m", p.m)?;
    finite_mat("params.J", &p.j)?;
    finite_scalar("params.g", p.g)?;
    for (i, &x) in p.mi.iter().enumerate() {
        finite_scalar(&format!("params.mi[{i}]"), x)?;
    }
    for (i, &x) in p.li.iter().enumerate() {
        finite_scalar(&format!("params.li[{i}]"), x)?;
    }
    finite_vec("state.x", &s.x)?;
    finite_vec("state.v", &s.v)?;
    finite_mat("state.R", &s.r)?;
    finite_vec("state.Omega", &s.omega_body)?;
    for (i, q) in s.q.iter().enumerate() {
        finite_vec(&format!("state.q[{i}]"), q)?;
    }
    for (i, w) in s.omega.iter().enumerate() {
        finite_vec(&format!("state.omega[{i}]"), w)?;
    }
    finite_scalar("input.f", u.f)?;
    finite_vec("input.M", &u.m)?;
    positive("params.m", p.m)?;
    for (i, &x) in p.mi.iter().enumerate() {
        positive(&format!("params.mi[{i}]"), x)?;
    }
    for (i, &x) in p.li.iter().enumerate() {
        positive(&format!("params.li[{i}]"), x)?;
    }
    Ok(())
}

/// Full validation of a case, as the format requires: [`check_structure`], plus `g >= 0`,
/// `J` symmetric (relative [`SYMMETRY_TOL`]) and positive definite, `R` in SO(3)
/// (`||R^T R - I||_F <= ROTATION_TOL`, `det R > 0`), `| |q_i| - 1 | <= UNIT_TOL` and
/// `|q_i . omega_i| <= TANGENT_TOL * max(1, |omega_i|)`.
///
/// Decisions: any `n >= 1` is accepted (the CLI contract is `1..=64`, the model has no upper
/// limit); `g = 0` is accepted (no gravity), negative `g` is refused (`e3` points down by
/// convention); any finite thrust `f` is accepted, negative included (the paper has `f` in R).
pub fn validate(p: &Params, s: &State, u: &Input) -> Result<(), ValidationError> {
    check_structure(p, s, u)?;
    if p.g < 0.0 {
        return Err(ValidationError::new(
            "params.g",
            p.g.to_string(),
            "must be >= 0 (gravity is +g e3, e3 pointing down)",
        ));
    }
    // J symmetric positive definite.
    let jmax = p.j.amax();
    let asym = (p.j - p.j.transpose()).amax();
    if asym > SYMMETRY_TOL * jmax {
        return Err(ValidationError::new(
            "params.J",
            fmt_mat(&p.j),
            format!("not symmetric: max |J_ij - J_ji| = {asym:e} > {SYMMETRY_TOL:e} * max |J_ij|"),
        ));
    }
    let sym = (p.j + p.j.transpose()) * 0.5;
    let eig = SymmetricEigen::new(sym).eigenvalues;
    let lmin = eig.min();
    if lmin.is_nan() || lmin <= 0.0 {
        return Err(ValidationError::new(
            "params.J",
            fmt_mat(&p.j),
            format!("not positive definite: smallest eigenvalue {lmin:e}"),
        ));
    }
    // R in SO(3).
    let orth = (s.r.transpose() * s.r - Matrix3::identity()).norm();
    if orth > ROTATION_TOL {
        return Err(ValidationError::new(
            "state.R",
            fmt_mat(&s.r),
            format!("not orthogonal: ||R^T R - I||_F = {orth:e} > {ROTATION_TOL:e}"),
        ));
    }
    let det = s.r.determinant();
    if det.is_nan() || det <= 0.0 {
        return Err(ValidationError::new(
            "state.R",
            fmt_mat(&s.r),
            format!("not a rotation: det R = {det} (a reflection)"),
        ));
    }
    for (i, (q, w)) in s.q.iter().zip(&s.omega).enumerate() {
        let nq = q.norm();
        if (nq - 1.0).abs() > UNIT_TOL {
            return Err(ValidationError::new(
                format!("state.q[{i}]"),
                fmt_vec(q),
                format!("|q_i| = {nq} is not 1 (tolerance {UNIT_TOL:e})"),
            ));
        }
        let dot = q.dot(w);
        let scale = w.norm().max(1.0);
        if dot.abs() > TANGENT_TOL * scale {
            return Err(ValidationError::new(
                format!("state.omega[{i}]"),
                fmt_vec(w),
                format!(
                    "not perpendicular to q_i: q_i . omega_i = {dot:e} \
                     (tolerance {TANGENT_TOL:e} * max(1, |omega_i|))"
                ),
            ));
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Serde types of the format
// ---------------------------------------------------------------------------------------------

/// `params` of a case, as in the JSON (matrices are arrays of rows).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParamsJson {
    /// Quadrotor mass `m`.
    pub m: f64,
    /// Inertia `J`, rows.
    #[serde(rename = "J")]
    pub j: [[f64; 3]; 3],
    /// Gravity `g`.
    pub g: f64,
    /// Point masses `m_i`.
    pub mi: Vec<f64>,
    /// Link lengths `l_i`.
    pub li: Vec<f64>,
}

/// `state` of a case, as in the JSON.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StateJson {
    /// Position `x`.
    pub x: [f64; 3],
    /// Velocity `v`.
    pub v: [f64; 3],
    /// Attitude `R`, rows.
    #[serde(rename = "R")]
    pub r: [[f64; 3]; 3],
    /// Body angular velocity `Omega`.
    #[serde(rename = "Omega")]
    pub omega_body: [f64; 3],
    /// Link directions `q_i`.
    pub q: Vec<[f64; 3]>,
    /// Link angular velocities `omega_i`.
    pub omega: Vec<[f64; 3]>,
}

/// `input` of a case, as in the JSON.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InputJson {
    /// Thrust magnitude `f`.
    pub f: f64,
    /// Body moment `M`.
    #[serde(rename = "M")]
    pub m: [f64; 3],
}

/// One case as in the JSON. Deserialising it directly with serde works but gives no field paths;
/// [`parse_cases`] is the path-aware, validating reader.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseJson {
    /// Parameters.
    pub params: ParamsJson,
    /// State.
    pub state: StateJson,
    /// Input.
    pub input: InputJson,
}

/// A validated case in model types.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// Parameters.
    pub params: Params,
    /// State.
    pub state: State,
    /// Input.
    pub input: Input,
}

/// A parsed case file: one object, or an array of cases (the shape the results repeat).
#[derive(Clone, Debug, PartialEq)]
pub enum CaseDocument {
    /// The file held a single case object.
    Single(Box<Case>),
    /// The file held a non-empty array of cases.
    Many(Vec<Case>),
}

impl CaseDocument {
    /// The cases, in file order.
    pub fn cases(&self) -> &[Case] {
        match self {
            CaseDocument::Single(c) => std::slice::from_ref(c),
            CaseDocument::Many(v) => v,
        }
    }

    /// Whether the file held an array (results are then printed as an array).
    pub fn is_array(&self) -> bool {
        matches!(self, CaseDocument::Many(_))
    }

    /// The cases, by value.
    pub fn into_cases(self) -> Vec<Case> {
        match self {
            CaseDocument::Single(c) => vec![*c],
            CaseDocument::Many(v) => v,
        }
    }
}

fn v3(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn m3(a: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|r, c| a[r][c])
}

fn a3(v: &Vector3<f64>) -> [f64; 3] {
    [v[0], v[1], v[2]]
}

fn am3(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|r| [m[(r, 0)], m[(r, 1)], m[(r, 2)]])
}

impl CaseJson {
    /// Converts to model types without validating (see [`validate`]).
    pub fn to_model(&self) -> Case {
        Case {
            params: Params {
                m: self.params.m,
                j: m3(&self.params.j),
                g: self.params.g,
                mi: self.params.mi.clone(),
                li: self.params.li.clone(),
            },
            state: State {
                x: v3(&self.state.x),
                v: v3(&self.state.v),
                r: m3(&self.state.r),
                omega_body: v3(&self.state.omega_body),
                q: self.state.q.iter().map(v3).collect(),
                omega: self.state.omega.iter().map(v3).collect(),
            },
            input: Input {
                f: self.input.f,
                m: v3(&self.input.m),
            },
        }
    }
}

impl Case {
    /// The JSON form of this case (for writing case files).
    pub fn to_json(&self) -> CaseJson {
        CaseJson {
            params: ParamsJson {
                m: self.params.m,
                j: am3(&self.params.j),
                g: self.params.g,
                mi: self.params.mi.clone(),
                li: self.params.li.clone(),
            },
            state: StateJson {
                x: a3(&self.state.x),
                v: a3(&self.state.v),
                r: am3(&self.state.r),
                omega_body: a3(&self.state.omega_body),
                q: self.state.q.iter().map(a3).collect(),
                omega: self.state.omega.iter().map(a3).collect(),
            },
            input: InputJson {
                f: self.input.f,
                m: a3(&self.input.m),
            },
        }
    }

    /// Number of links `n`.
    pub fn links(&self) -> usize {
        self.params.mi.len()
    }
}

// ---------------------------------------------------------------------------------------------
// Path-aware reader
// ---------------------------------------------------------------------------------------------

const MAX_VALUE_TEXT: usize = 80;

fn value_text(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() > MAX_VALUE_TEXT {
        let head: String = s.chars().take(MAX_VALUE_TEXT).collect();
        format!("{head}...")
    } else {
        s
    }
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

type Read<T> = Result<T, ValidationError>;

fn wrong(path: &str, v: &Value, expected: &str) -> ValidationError {
    ValidationError::new(
        path,
        value_text(v),
        format!("expected {expected}, got {}", kind(v)),
    )
}

fn object<'a>(v: &'a Value, path: &str) -> Read<&'a Map<String, Value>> {
    v.as_object().ok_or_else(|| wrong(path, v, "an object"))
}

fn field<'a>(map: &'a Map<String, Value>, path: &str, key: &str) -> Read<&'a Value> {
    map.get(key)
        .ok_or_else(|| ValidationError::new(join(path, key), "(missing)", "missing field"))
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

fn number(v: &Value, path: &str) -> Read<f64> {
    let x = match v {
        Value::Number(n) => n.as_f64().ok_or_else(|| wrong(path, v, "a number"))?,
        _ => return Err(wrong(path, v, "a number")),
    };
    if x.is_finite() {
        Ok(x)
    } else {
        Err(ValidationError::new(
            path,
            value_text(v),
            "not a finite number (overflows f64)",
        ))
    }
}

fn array<'a>(v: &'a Value, path: &str) -> Read<&'a Vec<Value>> {
    v.as_array().ok_or_else(|| wrong(path, v, "an array"))
}

fn vec3(v: &Value, path: &str) -> Read<[f64; 3]> {
    let a = array(v, path)?;
    if a.len() != 3 {
        return Err(ValidationError::new(
            path,
            value_text(v),
            format!("expected 3 numbers, got {}", a.len()),
        ));
    }
    let mut out = [0.0; 3];
    for (k, x) in a.iter().enumerate() {
        out[k] = number(x, &format!("{path}[{k}]"))?;
    }
    Ok(out)
}

fn mat3(v: &Value, path: &str) -> Read<[[f64; 3]; 3]> {
    let a = array(v, path)?;
    if a.len() != 3 {
        return Err(ValidationError::new(
            path,
            value_text(v),
            format!("expected 3 rows of 3 numbers, got {} rows", a.len()),
        ));
    }
    let mut out = [[0.0; 3]; 3];
    for (r, row) in a.iter().enumerate() {
        out[r] = vec3(row, &format!("{path}[{r}]"))?;
    }
    Ok(out)
}

fn numbers(v: &Value, path: &str) -> Read<Vec<f64>> {
    array(v, path)?
        .iter()
        .enumerate()
        .map(|(k, x)| number(x, &format!("{path}[{k}]")))
        .collect()
}

fn vec3s(v: &Value, path: &str) -> Read<Vec<[f64; 3]>> {
    array(v, path)?
        .iter()
        .enumerate()
        .map(|(k, x)| vec3(x, &format!("{path}[{k}]")))
        .collect()
}

fn read_case(v: &Value) -> Read<CaseJson> {
    let top = object(v, "(case)")?;
    let p = object(field(top, "", "params")?, "params")?;
    let s = object(field(top, "", "state")?, "state")?;
    let i = object(field(top, "", "input")?, "input")?;
    let params = ParamsJson {
        m: number(field(p, "params", "m")?, "params.m")?,
        j: mat3(field(p, "params", "J")?, "params.J")?,
        g: number(field(p, "params", "g")?, "params.g")?,
        mi: numbers(field(p, "params", "mi")?, "params.mi")?,
        li: numbers(field(p, "params", "li")?, "params.li")?,
    };
    let state = StateJson {
        x: vec3(field(s, "state", "x")?, "state.x")?,
        v: vec3(field(s, "state", "v")?, "state.v")?,
        r: mat3(field(s, "state", "R")?, "state.R")?,
        omega_body: vec3(field(s, "state", "Omega")?, "state.Omega")?,
        q: vec3s(field(s, "state", "q")?, "state.q")?,
        omega: vec3s(field(s, "state", "omega")?, "state.omega")?,
    };
    let input = InputJson {
        f: number(field(i, "input", "f")?, "input.f")?,
        m: vec3(field(i, "input", "M")?, "input.M")?,
    };
    Ok(CaseJson {
        params,
        state,
        input,
    })
}

fn case_from_value(index: usize, v: &Value) -> Result<Case, CaseError> {
    let json = read_case(v).map_err(|e| CaseError::at(index, e))?;
    let case = json.to_model();
    validate(&case.params, &case.state, &case.input).map_err(|e| CaseError::at(index, e))?;
    Ok(case)
}

/// Parses and validates a case file (one case object or a non-empty array of cases), keeping the
/// shape. Every case is validated before anything is returned.
pub fn parse_case_document(text: &str) -> Result<CaseDocument, CaseError> {
    let value: Value = serde_json::from_str(text).map_err(|e| {
        let at = format!(" at line {} column {}", e.line(), e.column());
        let msg = e.to_string();
        let msg = msg.strip_suffix(&at).unwrap_or(&msg);
        CaseError::document(
            format!("line {}, column {}", e.line(), e.column()),
            format!("malformed JSON: {msg}"),
        )
    })?;
    match &value {
        Value::Array(items) => {
            if items.is_empty() {
                return Err(CaseError::document("[]", "empty array: no cases"));
            }
            let cases = items
                .iter()
                .enumerate()
                .map(|(i, v)| case_from_value(i, v))
                .collect::<Result<Vec<_>, _>>()?;
            Ok(CaseDocument::Many(cases))
        }
        Value::Object(_) => Ok(CaseDocument::Single(Box::new(case_from_value(0, &value)?))),
        other => Err(CaseError::document(
            value_text(other),
            format!(
                "expected a case object or an array of cases, got {}",
                kind(other)
            ),
        )),
    }
}

/// Parses and validates a case file into its cases (a single object gives one case).
pub fn parse_cases(text: &str) -> Result<Vec<Case>, CaseError> {
    parse_case_document(text).map(CaseDocument::into_cases)
}

// ---------------------------------------------------------------------------------------------
// Results
// ---------------------------------------------------------------------------------------------

/// Energies of a state, eqs. (KE), (PE).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnergyJson {
    /// Kinetic energy `T`, eq. (KE).
    pub kinetic: f64,
    /// Potential energy `V`, eq. (PE).
    pub potential: f64,
    /// `T + V`.
    pub total: f64,
}

/// Extra outputs that depend on the state only: energies, linear momentum, payload position.
#[derive(Clone, Debug, PartialEq)]
pub struct Extras {
    /// Energies.
    pub energy: EnergyJson,
    /// Linear momentum `p = M00 v + sum M0i qdot_i`.
    pub momentum: Vector3<f64>,
    /// Payload position `x_n = x + sum l_i q_i`.
    pub payload_position: Vector3<f64>,
}

impl Extras {
    /// Computes the extras of a state with [`crate::energy`].
    pub fn compute(p: &Params, s: &State) -> Self {
        let e = energy::energy(p, s);
        Self {
            energy: EnergyJson {
                kinetic: e.kinetic,
                potential: e.potential,
                total: e.total,
            },
            momentum: energy::linear_momentum(p, s),
            payload_position: energy::payload_position(p, s),
        }
    }
}

/// One evaluation result as in the format: required fields, then optional extras.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResultJson {
    /// Quadrotor acceleration.
    pub xdd: [f64; 3],
    /// Body angular acceleration, eq. (Wdot).
    #[serde(rename = "Omega_dot")]
    pub omega_dot_body: [f64; 3],
    /// Link angular accelerations.
    pub omega_dot: Vec<[f64; 3]>,
    /// Second derivatives of the link directions.
    pub qdd: Vec<[f64; 3]>,
    /// Link tensions.
    pub tension: Vec<f64>,
    /// Energies (extra).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub energy: Option<EnergyJson>,
    /// Linear momentum (extra).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub momentum: Option<[f64; 3]>,
    /// Payload position (extra).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub payload_position: Option<[f64; 3]>,
}

impl ResultJson {
    /// Builds the result of one case from accelerations and optional extras.
    pub fn new(accel: &Accel, extras: Option<&Extras>) -> Self {
        Self {
            xdd: a3(&accel.xdd),
            omega_dot_body: a3(&accel.omega_dot_body),
            omega_dot: accel.omega_dot.iter().map(a3).collect(),
            qdd: accel.qdd.iter().map(a3).collect(),
            tension: accel.tension.clone(),
            energy: extras.map(|e| e.energy),
            momentum: extras.map(|e| a3(&e.momentum)),
            payload_position: extras.map(|e| a3(&e.payload_position)),
        }
    }
}

/// The result of one case as a JSON value (`{"xdd","Omega_dot","omega_dot","qdd","tension"}` plus
/// extras when given).
pub fn result_json(accel: &Accel, extras: Option<&Extras>) -> Value {
    // Serialising plain arrays of finite-or-not f64 cannot fail; non-finite numbers become null.
    serde_json::to_value(ResultJson::new(accel, extras)).unwrap_or(Value::Null)
}

// ---------------------------------------------------------------------------------------------
// Flat layouts of the generated entry points
// ---------------------------------------------------------------------------------------------

/// Length of the flat parameter slice, `11 + 2n`.
pub const fn flat_params_len(n: usize) -> usize {
    11 + 2 * n
}
/// Length of the flat state slice, `18 + 6n`.
pub const fn flat_state_len(n: usize) -> usize {
    18 + 6 * n
}
/// Length of the flat input slice, 4.
pub const FLAT_INPUT_LEN: usize = 4;
/// Length of the flat output slice, `6 + 7n`.
pub const fn flat_out_len(n: usize) -> usize {
    6 + 7 * n
}

/// Flat parameters `[m, J row-major (9), g, m_1..m_n, l_1..l_n]`.
pub fn flat_params(p: &Params) -> Vec<f64> {
    let mut out = Vec::with_capacity(flat_params_len(p.mi.len()));
    out.push(p.m);
    for r in 0..3 {
        for c in 0..3 {
            out.push(p.j[(r, c)]);
        }
    }
    out.push(p.g);
    out.extend_from_slice(&p.mi);
    out.extend_from_slice(&p.li);
    out
}

/// Flat state `[x, v, R row-major, Omega, q_1..q_n, omega_1..omega_n]`.
pub fn flat_state(s: &State) -> Vec<f64> {
    let mut out = Vec::with_capacity(flat_state_len(s.q.len()));
    out.extend_from_slice(s.x.as_slice());
    out.extend_from_slice(s.v.as_slice());
    for r in 0..3 {
        for c in 0..3 {
            out.push(s.r[(r, c)]);
        }
    }
    out.extend_from_slice(s.omega_body.as_slice());
    for q in &s.q {
        out.extend_from_slice(q.as_slice());
    }
    for w in &s.omega {
        out.extend_from_slice(w.as_slice());
    }
    out
}

/// Flat input `[f, M]`.
pub fn flat_input(u: &Input) -> [f64; FLAT_INPUT_LEN] {
    [u.f, u.m[0], u.m[1], u.m[2]]
}

/// Reads the flat output `[xdd, Omega_dot, omega_dot_1..n, qdd_1..n, T_1..T_n]`; `None` when
/// `out` does not have length `6 + 7n`.
pub fn accel_from_flat(n: usize, out: &[f64]) -> Option<Accel> {
    if out.len() != flat_out_len(n) {
        return None;
    }
    let v = |k: usize| Vector3::new(out[k], out[k + 1], out[k + 2]);
    Some(Accel {
        xdd: v(0),
        omega_dot_body: v(3),
        omega_dot: (0..n).map(|i| v(6 + 3 * i)).collect(),
        qdd: (0..n).map(|i| v(6 + 3 * n + 3 * i)).collect(),
        tension: out[6 + 6 * n..].to_vec(),
    })
}

/// Writes accelerations into the flat output layout (the inverse of [`accel_from_flat`]).
pub fn flat_out(a: &Accel) -> Vec<f64> {
    let n = a.tension.len();
    let mut out = Vec::with_capacity(flat_out_len(n));
    out.extend_from_slice(a.xdd.as_slice());
    out.extend_from_slice(a.omega_dot_body.as_slice());
    for w in &a.omega_dot {
        out.extend_from_slice(w.as_slice());
    }
    for q in &a.qdd {
        out.extend_from_slice(q.as_slice());
    }
    out.extend_from_slice(&a.tension);
    out
}

/// Checks that every output is finite, naming the first one that is not.
pub fn check_finite_accel(a: &Accel) -> Result<(), ModelError> {
    let bad = |field: String| Err(ModelError::NonFiniteResult { field });
    if a.xdd.iter().any(|x| !x.is_finite()) {
        return bad("xdd".into());
    }
    if a.omega_dot_body.iter().any(|x| !x.is_finite()) {
        return bad("Omega_dot".into());
    }
    for (i, w) in a.omega_dot.iter().enumerate() {
        if w.iter().any(|x| !x.is_finite()) {
            return bad(format!("omega_dot[{i}]"));
        }
    }
    for (i, q) in a.qdd.iter().enumerate() {
        if q.iter().any(|x| !x.is_finite()) {
            return bad(format!("qdd[{i}]"));
        }
    }
    for (i, t) in a.tension.iter().enumerate() {
        if !t.is_finite() {
            return bad(format!("tension[{i}]"));
        }
    }
    Ok(())
}
