//! `quadcable eval` (and `cargo xtask eval`): evaluates the forward dynamics of cases in the case-JSON format
//! (`docs/case-json.md`) with the reference model or the generated code, and prints
//! the results as JSON.
//!
//! All cases are read and validated, and all are evaluated, before anything is printed: a file
//! with one bad case prints no results at all and exits non-zero.

use std::path::PathBuf;

use quadcable_sim::functions::Functions;
use quadcable_verify::case::{
    accel_from_slice, parse_case_document, read_document, slice_input, slice_out_len, slice_params,
    slice_state, Case, Extras, ModelError, ResultJson,
};
use quadcable_verify::{dense, newton_euler, Accel};
use serde_json::Value;

const AFTER_HELP: &str = "\
Input: FILE holds one case object or a non-empty array of cases (case-JSON format); `-` reads
standard input. Output: a single result object for a single case, a JSON array of results (same
order) for an array. Each result has \"xdd\", \"Omega_dot\", \"omega_dot\", \"qdd\", \"tension\";
the reference also adds \"energy\" {kinetic, potential, total}, \"momentum\" and
\"payload_position\".

Every case is validated (finite numbers, 1 <= n <= 64, matching lengths, positive masses and
lengths, g >= 0, J symmetric positive definite, R in SO(3), |q_i| = 1 and q_i . omega_i = 0
within 1e-9) and evaluated before anything is printed; the first bad case is reported with its
index, field and value, and the exit code is non-zero. A result that overflows (a finite but
huge state) is an error naming the quantity, never a null. `--impl generated` runs the compiled
module of n, or for a link count without one the traced model, interpreted (slower).";

/// Which implementation evaluates the cases.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Impl {
    /// The coordinate-free reference model of `quadcable-verify` (dense eq. (ELwm) solve).
    Reference,
    /// The generated, link-count-specialised code of `quadcable-generated`.
    Generated,
}

/// Formulation used by the reference implementation (a hidden cross-check switch).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Formulation {
    /// Dense solve of eq. (ELwm) (the reference).
    Dense,
    /// Newton-Euler with rod tensions (tridiagonal, O(n)).
    NewtonEuler,
}

const AFTER_SHORT_HELP: &str = "\
FILE holds one case or an array of cases; the output is one result object, or an array of
results in the same order. See --help for the fields and the validation rules.";

/// Arguments of `quadcable eval`.
#[derive(clap::Args, Debug)]
#[command(after_help = AFTER_SHORT_HELP, after_long_help = AFTER_HELP)]
pub struct EvalArgs {
    /// Implementation to evaluate with.
    #[arg(long = "impl", value_name = "IMPL", value_enum, default_value_t = Impl::Reference)]
    pub implementation: Impl,

    /// Formulation of the reference implementation.
    #[arg(long, value_enum, default_value_t = Formulation::Dense, hide = true)]
    pub formulation: Formulation,

    /// Case file (case-JSON: one case or an array of cases), or `-` for standard input.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
}

fn eval_reference(case: &Case, formulation: Formulation) -> Result<Accel, String> {
    let (p, s, u) = (&case.params, &case.state, &case.input);
    let result = match formulation {
        Formulation::Dense => dense::forward_dynamics(p, s, u),
        Formulation::NewtonEuler => newton_euler::forward_dynamics(p, s, u),
    };
    result.map_err(|e| e.to_string())
}

fn eval_generated(case: &Case, functions: &Functions) -> Result<Accel, String> {
    let n = case.links();
    let f = functions
        .get()
        .ok_or_else(|| format!("no evaluator of the generated code for n = {n} links"))?;
    let mut out = vec![0.0; slice_out_len(n)];
    f.forward_dynamics(
        &slice_params(&case.params),
        &slice_state(&case.state),
        &slice_input(&case.input),
        &mut out,
    )
    .map_err(|e| format!("the generated code refused the case: {e}"))?;
    accel_from_slice(n, &out)
        .ok_or_else(|| format!("the generated output has the wrong length for n = {n}"))
}

/// The path of the first number of a result that is not finite (serialized as `null`).
fn non_finite(v: &Value, path: &str) -> Option<String> {
    match v {
        Value::Null => Some(path.to_string()),
        Value::Array(items) => items
            .iter()
            .enumerate()
            .find_map(|(k, x)| non_finite(x, &format!("{path}[{k}]"))),
        Value::Object(map) => map.iter().find_map(|(key, x)| {
            let p = if path.is_empty() {
                key.clone()
            } else {
                format!("{path}.{key}")
            };
            non_finite(x, &p)
        }),
        _ => None,
    }
}

/// The printed results of a case file, or the first case's error (nothing of the others).
pub fn output(
    text: &str,
    implementation: Impl,
    formulation: Formulation,
) -> Result<String, Box<dyn std::error::Error>> {
    let doc = parse_case_document(text)?;
    let cases = doc.cases();
    // The functions of every link count of the file, compiled or interpreted.
    let mut functions: Vec<Functions> = Vec::new();
    if implementation == Impl::Generated {
        for c in cases {
            if !functions.iter().any(|f| f.links() == c.links()) {
                functions.push(crate::interpreter::functions(c.links())?);
            }
        }
    }

    let mut results = Vec::with_capacity(cases.len());
    for (k, case) in cases.iter().enumerate() {
        let (accel, extras) = match implementation {
            Impl::Reference => (
                eval_reference(case, formulation),
                Some(Extras::compute(&case.params, &case.state)),
            ),
            Impl::Generated => {
                let f = functions.iter().find(|f| f.links() == case.links());
                (
                    f.map_or(Err("no generated functions".into()), |f| {
                        eval_generated(case, f)
                    }),
                    None,
                )
            }
        };
        let accel = accel.map_err(|e| format!("case {k}: {e}"))?;
        let result = ResultJson::new(&accel, extras.as_ref());
        if let Some(field) = non_finite(&serde_json::to_value(&result)?, "") {
            return Err(format!("case {k}: {}", ModelError::NonFiniteResult { field }).into());
        }
        results.push(result);
    }

    let json = if doc.is_array() {
        serde_json::to_string_pretty(&results)?
    } else {
        serde_json::to_string_pretty(results.first().ok_or("no cases")?)?
    };
    Ok(format!("{json}\n"))
}

/// What `quadcable eval` prints for `args` (the file read, every case evaluated), or the error.
pub fn execute(args: &EvalArgs) -> Result<String, Box<dyn std::error::Error>> {
    let text = read_document(&args.file)?;
    output(&text, args.implementation, args.formulation)
}

/// Runs `quadcable eval`: parse and validate every case, evaluate every case, then print.
pub fn run(args: EvalArgs) -> Result<(), Box<dyn std::error::Error>> {
    print!("{}", execute(&args)?);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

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
            serde_json::from_str(&output(&four, Impl::Reference, Formulation::Dense).unwrap())
                .unwrap();
        let interpreted: Value =
            serde_json::from_str(&output(&four, Impl::Generated, Formulation::Dense).unwrap())
                .unwrap();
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
}
