//! The tests of `eval` (`cli/src/eval.rs`), through its public API.

use quadcable_cli::eval::*;
use serde_json::Value;

const CASE: &str = r#"{
  "params": {"m": 0.5, "J": [[0.00557,0,0],[0,0.00557,0],[0,0,0.0105]], "g": 9.81,
             "mi": [0.1, 0.1], "li": [0.1, 0.1]},
  "state": {"x": [0.6, -0.7, 0.2], "v": [0, 0, 0], "R": [[1,0,0],[0,1,0],[0,0,1]],
            "Omega": [0, 0, 0], "q": [[0,0,1],[0,0,1]], "omega": [[0,0,0],[0,0,0]]},
  "input": {"f": 6.867, "M": [0, 0, 0]}
}"#;

fn run_on(text: &str, implementation: Impl) -> Result<(), String> {
    // A fresh name per call: the tests run in parallel.
    static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let path = std::env::temp_dir().join(format!(
        "quadcable-eval-{}-{k}-{:?}.json",
        std::process::id(),
        implementation
    ));
    std::fs::write(&path, text).map_err(|e| e.to_string())?;
    let result = run(EvalArgs {
        implementation,
        formulation: Formulation::Dense,
        file: path.clone(),
    })
    .map_err(|e| e.to_string());
    let _ = std::fs::remove_file(&path);
    result
}

#[test]
fn the_format_example_evaluates_with_both_implementations() {
    run_on(CASE, Impl::Reference).unwrap();
    run_on(CASE, Impl::Generated).unwrap();
    run_on(&format!("[{CASE}, {CASE}]"), Impl::Reference).unwrap();
}

#[test]
fn an_overflowing_result_is_an_error_naming_it() {
    let fast = CASE.replace("\"v\": [0, 0, 0]", "\"v\": [1e300, 0, 0]");
    let err = output(&fast, Impl::Reference, Formulation::Dense)
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with("case 0: energy.kinetic is not finite"),
        "{err}"
    );
    let spin = CASE.replace("\"Omega\": [0, 0, 0]", "\"Omega\": [1e308, 0, 1e308]");
    for implementation in [Impl::Reference, Impl::Generated] {
        let err = output(&spin, implementation, Formulation::Dense)
            .unwrap_err()
            .to_string();
        assert!(err.contains("is not finite"), "{err}");
    }
}

#[test]
fn bad_input_is_a_typed_error_naming_the_field() {
    let err = run_on("{ not json", Impl::Reference).unwrap_err();
    assert!(err.to_lowercase().contains("json"), "{err}");
    let err = run_on("[]", Impl::Reference).unwrap_err();
    assert!(err.contains("empty"), "{err}");
    let bad_q = CASE.replace("\"q\": [[0,0,1],[0,0,1]]", "\"q\": [[0,0,1],[0,0,2]]");
    let err = run_on(&bad_q, Impl::Reference).unwrap_err();
    assert!(err.contains("state.q[1]"), "{err}");
    let bad_m = CASE.replace("\"m\": 0.5", "\"m\": -0.5");
    let err = run_on(&bad_m, Impl::Reference).unwrap_err();
    assert!(err.contains("params.m"), "{err}");
    let no_links = CASE
        .replace("\"mi\": [0.1, 0.1]", "\"mi\": []")
        .replace("\"li\": [0.1, 0.1]", "\"li\": []")
        .replace("\"q\": [[0,0,1],[0,0,1]]", "\"q\": []")
        .replace("\"omega\": [[0,0,0],[0,0,0]]", "\"omega\": []");
    assert!(run_on(&no_links, Impl::Reference).is_err());
}

#[test]
fn a_link_count_without_a_module_names_the_available_ones() {
    let four = CASE
        .replace("\"mi\": [0.1, 0.1]", "\"mi\": [0.1, 0.1, 0.1, 0.1]")
        .replace("\"li\": [0.1, 0.1]", "\"li\": [0.1, 0.1, 0.1, 0.1]")
        .replace(
            "\"q\": [[0,0,1],[0,0,1]]",
            "\"q\": [[0,0,1],[0,0,1],[0,0,1],[0,0,1]]",
        )
        .replace(
            "\"omega\": [[0,0,0],[0,0,0]]",
            "\"omega\": [[0,0,0],[0,0,0],[0,0,0],[0,0,0]]",
        );
    // No compiled module for n = 4: the traced model, interpreted, gives the reference's
    // accelerations (the dense solve's rounding, well below 1e-9 of g here).
    let reference: Value =
        serde_json::from_str(&output(&four, Impl::Reference, Formulation::Dense).unwrap()).unwrap();
    let interpreted: Value =
        serde_json::from_str(&output(&four, Impl::Generated, Formulation::Dense).unwrap()).unwrap();
    for key in ["xdd", "Omega_dot", "tension"] {
        let a = reference[key].as_array().unwrap();
        let b = interpreted[key].as_array().unwrap();
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(b) {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() < 1e-9 * 9.81, "{key}: {x} vs {y}");
        }
    }
    let mut many: Value = serde_json::from_str(&four).unwrap();
    for (part, key, x) in [
        ("params", "mi", serde_json::json!(0.1)),
        ("params", "li", serde_json::json!(0.1)),
        ("state", "q", serde_json::json!([0, 0, 1])),
        ("state", "omega", serde_json::json!([0, 0, 0])),
    ] {
        many[part][key] = Value::Array(vec![x; 65]);
    }
    let err = output(&many.to_string(), Impl::Reference, Formulation::Dense).unwrap_err();
    assert_eq!(
        err.to_string(),
        "case 0: params.mi = (65 entries): n = 65 links is out of range (1..=64)"
    );
}
