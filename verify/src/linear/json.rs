//! Readers of the JSON inputs of the analysis (gains, LQR weights): field-named errors.

use serde_json::{Map, Value};

use super::error::invalid;
use crate::case::validation::ValidationError;

pub(crate) fn value_text(v: &Value) -> String {
    crate::case::text::value_text(v)
}

pub(crate) fn json_number(v: &Value, path: &str) -> Result<f64, ValidationError> {
    match v.as_f64() {
        Some(x) if x.is_finite() && v.is_number() => Ok(x),
        _ => Err(invalid(path, value_text(v), "expected a finite number")),
    }
}

pub(crate) fn json_numbers(v: &Value, path: &str) -> Result<Vec<f64>, ValidationError> {
    let a = v
        .as_array()
        .ok_or_else(|| invalid(path, value_text(v), "expected an array of numbers"))?;
    a.iter()
        .enumerate()
        .map(|(i, x)| json_number(x, &format!("{path}[{i}]")))
        .collect()
}

pub(crate) fn json_field<'a>(
    map: &'a Map<String, Value>,
    path: &str,
    key: &str,
) -> Result<&'a Value, ValidationError> {
    map.get(key).ok_or_else(|| {
        invalid(
            if path.is_empty() {
                key.to_string()
            } else {
                format!("{path}.{key}")
            },
            "(missing)",
            "missing field",
        )
    })
}
