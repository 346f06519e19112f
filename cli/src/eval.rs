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
