//! `quadcable-c-vectors OUT CASE-FILE...`: the reference vectors of the C ABI test (`tests/c`),
//! run by `cargo xtask firmware --c-vectors OUT --cases CASE-FILE...`. Per case: the inputs, the
//! natural scales of the outputs, the reference forward dynamics and the generated Rust outputs.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use quadcable_cli::subjects::{natural_scales, Generated};
use quadcable_verify::case::{parse_case_document, slice_input, slice_params, slice_state};
use quadcable_verify::checks::Subject;
use quadcable_verify::dense;

type Error = Box<dyn std::error::Error>;

fn main() -> ExitCode {
    let mut args = std::env::args_os().skip(1).map(PathBuf::from);
    let Some(out) = args.next() else {
        eprintln!("usage: quadcable-c-vectors OUT CASE-FILE...");
        return ExitCode::FAILURE;
    };
    let cases: Vec<PathBuf> = args.collect();
    match c_vectors(&cases, &out) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::FAILURE
        }
    }
}

fn c_vectors(cases: &[PathBuf], out: &Path) -> Result<(), Error> {
    if cases.is_empty() {
        return Err("--c-vectors needs at least one --cases FILE".into());
    }
    let line = |text: &mut String, key: &str, values: &[f64]| {
        let _ = write!(text, "{key} {}", values.len());
        for v in values {
            // `{:e}` prints the shortest string that reads back to the same f64.
            let _ = write!(text, " {v:e}");
        }
        text.push('\n');
    };
    let mut text = String::from(
        "# quadcable C ABI test vectors: `cargo xtask firmware --c-vectors`. Per case: the\n\
         # inputs, the natural scales of the outputs, the reference forward dynamics (dense\n\
         # eq. (ELwm) solve of quadcable-verify) and the generated Rust outputs (flat, f64).\n",
    );
    let mut count = 0usize;
    for file in cases {
        let json = std::fs::read_to_string(file)
            .map_err(|e| format!("cannot read {}: {e}", file.display()))?;
        let doc = parse_case_document(&json).map_err(|e| format!("{}: {e}", file.display()))?;
        for (k, case) in doc.cases().iter().enumerate() {
            let (p, s, u) = (&case.params, &case.state, &case.input);
            let n = p.links();
            let where_ = || format!("{} case {k} (n = {n})", file.display());
            if !quadcable_generated::AVAILABLE_LINKS.contains(&n) {
                return Err(format!("{}: no generated f64 module", where_()).into());
            }
            let reference = dense::forward_dynamics(p, s, u)
                .map_err(|e| format!("{}: reference failed: {e}", where_()))?;
            let module = Generated { n };
            let generated = module
                .accel(p, s, u)
                .map_err(|e| format!("{}: generated code refused it: {e}", where_()))?;
            let (js, ju) = module
                .jacobians(p, s, u)
                .map_err(|e| format!("{}: generated Jacobians failed: {e}", where_()))?;
            let (a, b) = module
                .linearize(p, s, u)
                .map_err(|e| format!("{}: generated linearization failed: {e}", where_()))?;
            let _ = writeln!(text, "case {count} {n} {}:{k}", file.display());
            line(&mut text, "params", &slice_params(p));
            line(&mut text, "state", &slice_state(s));
            line(&mut text, "input", &slice_input(u));
            line(&mut text, "scales", &natural_scales(p));
            line(
                &mut text,
                "accel_ref",
                &quadcable_verify::case::slice_out(&reference),
            );
            line(&mut text, "accel_gen", &generated);
            line(&mut text, "jac_state_gen", &js);
            line(&mut text, "jac_input_gen", &ju);
            line(&mut text, "a_gen", &a);
            line(&mut text, "b_gen", &b);
            text.push_str("end\n");
            count += 1;
        }
    }
    std::fs::write(out, text).map_err(|e| format!("cannot write {}: {e}", out.display()))?;
    println!("{} ({count} cases)", out.display());
    Ok(())
}
