//! The rows of the functions the project declares through `quadcable_codegen::declare`
//! (`quadcable_codegen::declared`: `payload_state`, `step` and their Jacobians): the checks of
//! `quadcable_codegen::check` on a compiled module (emitted = trace bit for bit, finite, the
//! Jacobian against Richardson differences on the chart), `payload_state` against the reference
//! model, and `step` against the simulator's own RKMK4 step.

use quadcable_codegen::check::{self, Call, Config};
use quadcable_codegen::{Options, ScalarType};
use quadcable_sim::integrator::{lie_velocity, rkmk_step, RK4};
use quadcable_sim::lie::LieState;
use quadcable_verify::case::{slice_input, slice_params, slice_state};
use quadcable_verify::checks::{check_payload_state, sample_cases, CheckRow, Functions};
use quadcable_verify::{dense, Input, Params, State};

/// `step` against the simulator's step: the largest `|gen - sim| / max(|sim|, 1)` over the
/// components of the state. Both are the RKMK4 step of the same field in exact arithmetic
/// (docs/generator.md); they differ by the reference's forward dynamics against the generated
/// (within `DYNAMICS_TOL = 1e-11` relative, times `dt <= 0.02`) and by rounding over some
/// hundred operations (`1e-14`).
pub const STEP_TOL: f64 = 1e-11;

/// The steps the `step` row draws, uniform in `step`'s declared domain.
fn steps(cases: usize, seed: u64) -> Vec<f64> {
    let (lo, hi) = (1e-3, 2e-2);
    let mut z = seed ^ 0x5DEE_CE66;
    (0..cases)
        .map(|_| {
            z = z
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            lo + (hi - lo) * ((z >> 11) as f64 / (1u64 << 53) as f64)
        })
        .collect()
}

/// The project's declared functions and their Jacobians, by name.
pub fn declared_names() -> Vec<String> {
    let mut names = Vec::new();
    for d in quadcable_codegen::declared::builtin() {
        names.push(d.name().to_string());
        names.extend(d.jacobian_name());
    }
    names
}

/// The rows of the library's checks as the table's rows (`step_jacobian: jacobian`, ...).
fn library_rows(report: check::Report) -> Vec<CheckRow> {
    report
        .rows
        .into_iter()
        .map(|r| CheckRow {
            function: format!("{}: {}", r.function, r.check),
            n: r.n,
            cases: r.cases,
            max_error: r.worst,
            median_error: r.median,
            tolerance: r.tolerance,
            metric: match r.check {
                "emitted = trace" => "ulps from the trace's bits",
                "finite" => "non-finite outputs",
                _ => "|jac - Richardson| / max(1, row scale)",
            },
            passed: r.passed,
            failure: r.failure,
        })
        .collect()
}

/// The checks of the declared functions of the module of `opts` compiled as `call`.
pub fn library(opts: &Options, call: &Call, cases: usize, seed: u64) -> Vec<CheckRow> {
    let names = declared_names();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    match check::check_functions(opts, &names, call, &Config::new(cases, seed)) {
        Ok(report) => library_rows(report),
        Err(e) => vec![failed_row("declared functions", opts.links, e.to_string())],
    }
}

/// The checks of the declared functions on a seeded fault's trace, interpreted (`faults`).
#[cfg(feature = "faults")]
pub fn library_with_fault(
    n: usize,
    fault: quadcable_codegen::Fault,
    cases: usize,
    seed: u64,
) -> Vec<CheckRow> {
    let opts = Options::new(n);
    let subject = super::Interpreted::with_fault(n, fault);
    let call = |name: &str, inputs: &[&[f64]], outputs: &mut [&mut [f64]]| {
        subject.call(name, inputs, outputs)
    };
    let names = declared_names();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let config = Config::new(cases, seed);
    match check::check_functions_with_fault(&opts, &names, &call, &config, fault) {
        Ok(report) => library_rows(report),
        Err(e) => vec![failed_row("declared functions", n, e.to_string())],
    }
}

fn failed_row(function: &str, n: usize, why: String) -> CheckRow {
    CheckRow {
        function: function.to_string(),
        n,
        cases: 0,
        max_error: f64::NAN,
        median_error: f64::NAN,
        tolerance: 0.0,
        metric: "",
        passed: false,
        failure: Some(why),
    }
}

/// `step` of `subject` against the simulator's RKMK4 step under the reference dynamics, at
/// `cases` with the steps of `steps`.
pub fn check_step(
    subject: &dyn Functions,
    cases: &[(Params, State, Input)],
    seed: u64,
) -> CheckRow {
    let n = subject.links();
    let mut errors = Vec::new();
    let mut failure = None;
    for ((p, s, u), dt) in cases.iter().zip(steps(cases.len(), seed)) {
        let mut field = |y: &LieState| -> Result<(Vec<f64>, ()), String> {
            let a = dense::forward_dynamics(p, &y.to_state(), u).map_err(|e| e.to_string())?;
            Ok((lie_velocity(y, &a), ()))
        };
        let y0 = LieState::from_state(s);
        let reference = field(&y0).and_then(|(k1, ())| rkmk_step(&RK4, &y0, dt, k1, &mut field));
        let want = match reference {
            Ok(step) => slice_state(&step.y.to_state()),
            Err(e) => {
                errors.push(f64::NAN);
                failure.get_or_insert(format!("the simulator failed: {e}"));
                continue;
            }
        };
        let mut got = vec![f64::NAN; want.len()];
        let (fp, fs, fu) = (slice_params(p), slice_state(s), slice_input(u));
        if let Err(e) = subject.call("step", &[&fp, &fs, &fu, &[dt]], &mut [&mut got]) {
            errors.push(f64::NAN);
            failure.get_or_insert(format!("step failed: {e}"));
            continue;
        }
        let (err, k) = got
            .iter()
            .zip(&want)
            .map(|(g, w)| (g - w).abs() / w.abs().max(1.0))
            .enumerate()
            .fold(
                (0.0f64, 0),
                |a, (k, e)| if e.is_nan() || e > a.0 { (e, k) } else { a },
            );
        if (err.is_nan() || err > STEP_TOL) && failure.is_none() {
            failure = Some(format!(
                "dt = {dt}: state[{k}] = {} against the simulator's {}",
                got[k], want[k]
            ));
        }
        errors.push(err);
    }
    let mut sorted = errors.clone();
    sorted.sort_by(f64::total_cmp);
    let passed = !errors.is_empty() && errors.iter().all(|e| *e <= STEP_TOL);
    CheckRow {
        function: "step".to_string(),
        n,
        cases: errors.len(),
        max_error: sorted.last().copied().unwrap_or(f64::NAN),
        median_error: sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN),
        tolerance: STEP_TOL,
        metric: "|gen - simulator| / max(|simulator|, 1)",
        passed,
        failure: if passed { None } else { failure },
    }
}

/// Every row of the declared functions for the compiled `f64` module of `n` links.
pub fn declared_rows(n: usize, cases: usize, seed: u64) -> Vec<CheckRow> {
    let subject = super::Generated { n };
    let call = |name: &str, inputs: &[&[f64]], outputs: &mut [&mut [f64]]| {
        subject.call(name, inputs, outputs)
    };
    let sample = sample_cases(n, cases.max(1), seed);
    let mut rows = vec![
        check_payload_state(&subject, &sample),
        check_step(&subject, &sample, seed),
    ];
    rows.extend(library(&Options::new(n), &call, (cases / 4).max(4), seed));
    rows
}

/// The rows of the declared functions for the committed `f32` module: the library's checks
/// (bit for bit against the trace evaluated in `f32`).
pub fn declared_rows_f32(cases: usize, seed: u64) -> Vec<CheckRow> {
    let subject = super::GeneratedF32;
    let call = |name: &str, inputs: &[&[f64]], outputs: &mut [&mut [f64]]| {
        subject.call(name, inputs, outputs)
    };
    let opts = Options {
        scalar: ScalarType::F32,
        ..Options::new(quadcable_generated::links5_f32::LINKS)
    };
    // Its Jacobians' values are the f64 trace's, checked by the f64 rows; the f32 code is
    // checked bit for bit against the trace evaluated in f32.
    library(&opts, &call, (cases / 4).max(4), seed)
        .into_iter()
        .filter(|r| !r.function.ends_with(": jacobian"))
        .map(|r| CheckRow {
            function: format!("{} (f32)", r.function),
            ..r
        })
        .collect()
}

/// The rows of the declared functions for a traced module (interpreted: the emitted-code rows
/// are the trace against itself; the others are not).
pub fn declared_rows_traced(
    subject: &super::Interpreted,
    cases: usize,
    seed: u64,
) -> Vec<CheckRow> {
    let n = subject.links();
    let call = |name: &str, inputs: &[&[f64]], outputs: &mut [&mut [f64]]| {
        subject.call(name, inputs, outputs)
    };
    let sample = sample_cases(n, cases.max(1), seed);
    let mut rows = vec![
        check_payload_state(subject, &sample),
        check_step(subject, &sample, seed),
    ];
    rows.extend(library(&Options::new(n), &call, 4, seed));
    rows
}
