//! The tests of `case::text` (`verify/src/case/text.rs`), through its public API.

use quadcable_verify::case::text::*;
use serde_json::Value;

#[test]
fn numbers_have_at_most_six_significant_digits() {
    for (x, text) in [
        (0.0, "0"),
        (-0.0, "0"),
        (1.0, "1"),
        (20.0, "20"),
        (0.5, "0.5"),
        (-0.001, "-0.001"),
        (0.9424777960769379, "0.942478"),
        (123456.0, "123456"),
        (1234567.0, "1.23457e6"),
        (1e300, "1e300"),
        (-1.5e-300, "-1.5e-300"),
        (1e-5, "1e-5"),
        (1.5e-5, "1.5e-5"),
        (0.00012345678, "0.000123457"),
        (999999.5, "1e6"),
        (f64::MAX, "1.79769e308"),
        (5e-324, "4.94066e-324"),
        (f64::NAN, "NaN"),
        (f64::NEG_INFINITY, "-inf"),
    ] {
        assert_eq!(Num(x).to_string(), text, "{x:e}");
    }
}

#[test]
fn values_are_short() {
    let v: Value =
        serde_json::from_str(r#"{"a": [0.30000000000000004, 1e300, 7], "b": "x"}"#).expect("json");
    assert_eq!(value_text(&v), r#"{"a": [0.3, 1e300, 7], "b": "x"}"#);
    let long = Value::Array(vec![Value::from(1.25); 1000]);
    let text = value_text(&long);
    assert!(text.ends_with("...") && text.chars().count() == MAX_VALUE_TEXT + 3);
}

#[test]
fn nan_and_infinity_get_the_remedy() {
    for text in [
        r#"{"m": NaN}"#,
        "{\n  \"m\": [1, Infinity]\n}",
        r#"{"m": -Infinity}"#,
    ] {
        let e = serde_json::from_str::<Value>(text).expect_err("not JSON");
        let (_, reason) = malformed_json(text, &e);
        assert!(
            reason.contains("allow_nan=False") && reason.starts_with("malformed JSON"),
            "{text}: {reason}"
        );
    }
    let text = r#"{"m": 1,}"#;
    let e = serde_json::from_str::<Value>(text).expect_err("not JSON");
    let (value, reason) = malformed_json(text, &e);
    assert_eq!(value, "line 1, column 9");
    assert!(!reason.contains("allow_nan"), "{reason}");
}
