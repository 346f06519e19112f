//! `quadcable eval` (and `cargo xtask eval`): evaluates the forward dynamics of cases in the case-JSON format
//! (`docs/case-json.md`) with the reference model or the generated code, and prints
//! the results as JSON.
//!
//! All cases are read and validated, and all are evaluated, before anything is printed: a file
//! with one bad case prints no results at all and exits non-zero.

use std::io::Read;
use std::path::PathBuf;

use quadcable_verify::case::{
    accel_from_flat, check_finite_accel, flat_input, flat_out_len, flat_params, flat_state,
    parse_case_document, Case, Extras, ResultJson,
};
use quadcable_verify::{dense, newton_euler, Accel};

const AFTER_HELP: &str = "\
Input: FILE holds one case object or a non-empty array of cases (case-JSON format); `-` reads
standard input. Output: a single result object for a single case, a JSON array of results (same
order) for an array. Each result has \"xdd\", \"Omega_dot\", \"omega_dot\", \"qdd\", \"tension\";
the reference also adds \"energy\" {kinetic, potential, total}, \"momentum\" and
\"payload_position\".

Every case is validated (finite numbers, n >= 1, matching lengths, positive masses and lengths,
g >= 0, J symmetric positive definite, R in SO(3), |q_i| = 1 and q_i . omega_i = 0 within 1e-9)
and evaluated before anything is printed; the first bad case is reported with its index, field
and value, and the exit code is non-zero. The reference handles any n >= 1 (1..=64 is the
contract); `--impl generated` handles the link counts that have a generated module
(`cargo xtask gen --links N` creates one).";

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

fn read_input(file: &PathBuf) -> Result<String, Box<dyn std::error::Error>> {
    if file.as_os_str() == "-" {
        let mut text = String::new();
        std::io::stdin()
            .read_to_string(&mut text)
            .map_err(|e| format!("cannot read standard input: {e}"))?;
        Ok(text)
    } else {
        std::fs::read_to_string(file)
            .map_err(|e| format!("cannot read {}: {e}", file.display()).into())
    }
}

fn eval_reference(case: &Case, formulation: Formulation) -> Result<Accel, String> {
    let (p, s, u) = (&case.params, &case.state, &case.input);
    let result = match formulation {
        Formulation::Dense => dense::forward_dynamics(p, s, u),
        Formulation::NewtonEuler => newton_euler::forward_dynamics(p, s, u),
    };
    result.map_err(|e| e.to_string())
}

/// Link counts with a compiled generated module.
fn generated_links() -> &'static [usize] {
    quadcable_generated::AVAILABLE_LINKS
}

fn available_text() -> String {
    let avail = generated_links();
    if avail.is_empty() {
        "none".to_string()
    } else {
        avail
            .iter()
            .map(usize::to_string)
            .collect::<Vec<_>>()
            .join(", ")
    }
}

fn eval_generated(case: &Case) -> Result<Accel, String> {
    let n = case.links();
    let params = flat_params(&case.params);
    let state = flat_state(&case.state);
    let input = flat_input(&case.input);
    let mut out = vec![0.0; flat_out_len(n)];
    quadcable_generated::forward_dynamics_flat(n, &params, &state, &input, &mut out)
        .map_err(|e| format!("generated code refused the case: {e:?}"))?;
    let accel = accel_from_flat(n, &out)
        .ok_or_else(|| format!("generated output has the wrong length for n = {n}"))?;
    check_finite_accel(&accel).map_err(|e| e.to_string())?;
    Ok(accel)
}

/// Runs `quadcable eval`: parse and validate every case, evaluate every case, then print.
pub fn run(args: EvalArgs) -> Result<(), Box<dyn std::error::Error>> {
    let text = read_input(&args.file)?;
    let doc = parse_case_document(&text)?;
    let cases = doc.cases();

    if args.implementation == Impl::Generated {
        let avail = generated_links();
        if let Some((k, c)) = cases
            .iter()
            .enumerate()
            .find(|(_, c)| !avail.contains(&c.links()))
        {
            let n = c.links();
            return Err(format!(
                "case {k}: no generated module for n = {n} links (available: {}); \
                 create one with `cargo xtask gen --links {n}`",
                available_text()
            )
            .into());
        }
    }

    let mut results = Vec::with_capacity(cases.len());
    for (k, case) in cases.iter().enumerate() {
        let (accel, extras) = match args.implementation {
            Impl::Reference => (
                eval_reference(case, args.formulation),
                Some(Extras::compute(&case.params, &case.state)),
            ),
            Impl::Generated => (eval_generated(case), None),
        };
        let accel = accel.map_err(|e| format!("case {k}: {e}"))?;
        results.push(ResultJson::new(&accel, extras.as_ref()));
    }

    let json = if doc.is_array() {
        serde_json::to_string_pretty(&results)?
    } else {
        serde_json::to_string_pretty(results.first().ok_or("no cases")?)?
    };
    println!("{json}");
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
        run_on(&four, Impl::Reference).unwrap();
        let err = run_on(&four, Impl::Generated).unwrap_err();
        assert!(
            err.contains("n = 4") && err.contains("available: 1, 2, 3, 5, 8"),
            "{err}"
        );
    }
}
