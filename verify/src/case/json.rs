//! The case-JSON exchange format (`docs/case-json.md`): serde types, the path-aware reader that
//! parses and validates a case file into model types, and the refusal of a file ([`CaseError`]).
//!
//! Parsing never panics: malformed JSON, wrong types, missing fields, numbers that overflow `f64`
//! and cases off the configuration manifold all come back as a [`CaseError`] naming the case
//! index, the field (a path such as `state.q[2]`), the offending value and the reason.

use std::fmt;

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use super::text::{malformed_json, value_text};
use super::validation::{validate, ValidationError};
use crate::model::{Input, Params, State};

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

/// The largest number of links a case may have: the limit of the generator, of the gains
/// analysis and of every command (`docs/limits.md`).
pub const MAX_LINKS: usize = 64;

fn case_from_value(index: usize, v: &Value) -> Result<Case, CaseError> {
    let json = read_case(v).map_err(|e| CaseError::at(index, e))?;
    let n = json.params.mi.len();
    if n > MAX_LINKS {
        return Err(CaseError::at(
            index,
            ValidationError::new(
                "params.mi",
                format!("({n} entries)"),
                format!("n = {n} links is out of range (1..={MAX_LINKS})"),
            ),
        ));
    }
    let case = json.to_model();
    validate(&case.params, &case.state, &case.input).map_err(|e| CaseError::at(index, e))?;
    Ok(case)
}

/// Parses and validates a case file (one case object or a non-empty array of cases), keeping the
/// shape. Every case is validated before anything is returned.
pub fn parse_case_document(text: &str) -> Result<CaseDocument, CaseError> {
    let value: Value = serde_json::from_str(text).map_err(|e| {
        let (at, reason) = malformed_json(text, &e);
        CaseError::document(at, reason)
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
