//! How messages show numbers and values: every number with at most six significant digits
//! ([`Num`]), a JSON value cut to a readable length ([`value_text`]), and the description of
//! malformed JSON ([`malformed_json`]), which says what to do about `NaN` and `Infinity`.

use std::fmt;

use serde_json::Value;

/// A number as messages print it: at most six significant digits, `1e300` rather than three
/// hundred digits, `0.942478` rather than `0.9424777960769379`; integers below `1e6` as such.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Num(pub f64);

impl From<f64> for Num {
    fn from(x: f64) -> Self {
        Num(x)
    }
}

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        if x.is_nan() {
            return f.write_str("NaN");
        }
        if x.is_infinite() {
            return f.write_str(if x > 0.0 { "inf" } else { "-inf" });
        }
        if x == 0.0 {
            return f.write_str("0");
        }
        // Round to six significant digits first, then choose the form from the exponent.
        let sci = format!("{x:.5e}");
        let (mantissa, exp) = sci.split_once('e').unwrap_or((&sci, "0"));
        let exp: i32 = exp.parse().unwrap_or(0);
        let trim = |s: &str| -> String {
            if s.contains('.') {
                s.trim_end_matches('0').trim_end_matches('.').to_string()
            } else {
                s.to_string()
            }
        };
        if (-4..6).contains(&exp) {
            let decimals = usize::try_from(5 - exp).unwrap_or(0);
            f.write_str(&trim(&format!("{x:.decimals$}")))
        } else {
            write!(f, "{}e{exp}", trim(mantissa))
        }
    }
}

/// Longest value text in a message (characters), before `...`.
pub const MAX_VALUE_TEXT: usize = 80;

fn render(v: &Value, out: &mut String) {
    match v {
        Value::Number(n) => match (n.as_i64(), n.as_f64()) {
            (Some(i), _) if i.unsigned_abs() < 1_000_000 => out.push_str(&i.to_string()),
            (_, Some(x)) => out.push_str(&Num(x).to_string()),
            _ => out.push_str(&n.to_string()),
        },
        Value::Array(items) => {
            out.push('[');
            for (k, item) in items.iter().enumerate() {
                if k > 0 {
                    out.push_str(", ");
                }
                render(item, out);
                if out.len() > 4 * MAX_VALUE_TEXT {
                    break;
                }
            }
            out.push(']');
        }
        Value::Object(map) => {
            out.push('{');
            for (k, (key, item)) in map.iter().enumerate() {
                if k > 0 {
                    out.push_str(", ");
                }
                out.push_str(&Value::String(key.clone()).to_string());
                out.push_str(": ");
                render(item, out);
                if out.len() > 4 * MAX_VALUE_TEXT {
                    break;
                }
            }
            out.push('}');
        }
        other => out.push_str(&other.to_string()),
    }
}

/// A JSON value as a message shows it: numbers as [`Num`], cut after [`MAX_VALUE_TEXT`]
/// characters.
pub fn value_text(v: &Value) -> String {
    let mut s = String::new();
    render(v, &mut s);
    if s.chars().count() > MAX_VALUE_TEXT {
        let head: String = s.chars().take(MAX_VALUE_TEXT).collect();
        format!("{head}...")
    } else {
        s
    }
}

/// Where malformed JSON was found and why: `(value, reason)` for a message
/// `(document) = line L, column C: malformed JSON: ...`. A `NaN` or `Infinity` token (which
/// Python's `json.dump` writes by default) gets the remedy: JSON has no such numbers.
pub fn malformed_json(text: &str, e: &serde_json::Error) -> (String, String) {
    let at = format!(" at line {} column {}", e.line(), e.column());
    let msg = e.to_string();
    let msg = msg.strip_suffix(&at).unwrap_or(&msg);
    let mut reason = format!("malformed JSON: {msg}");
    if msg.starts_with("number out of range") {
        reason.push_str(" (beyond what f64 holds, about 1.8e308)");
    }
    if let Some(token) = non_finite_token(text, e.line(), e.column()) {
        reason.push_str(&format!(
            " (`{token}` is not JSON: JSON numbers are finite; write a finite number, e.g. from \
             Python with json.dump(..., allow_nan=False), which refuses NaN and infinities)"
        ));
    }
    (format!("line {}, column {}", e.line(), e.column()), reason)
}

/// The `NaN` or `Infinity` token at or just before a 1-based line and column, if any.
fn non_finite_token(text: &str, line: usize, column: usize) -> Option<&'static str> {
    let row = text.lines().nth(line.checked_sub(1)?)?;
    // serde_json points at the offending character or just after it.
    let start = column.saturating_sub(2).min(row.len());
    let near = row.get(start.saturating_sub(1)..).unwrap_or(row);
    ["-Infinity", "Infinity", "NaN", "-NaN", "inf", "nan"]
        .into_iter()
        .find(|t| near.trim_start_matches([' ', ':', ',', '[']).starts_with(t))
}
