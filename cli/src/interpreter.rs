//! The generated functions of a link count without a compiled module: the model traced afresh
//! and evaluated by the generator's interpreter (`quadcable_codegen::interp`), behind the
//! interface of `quadcable_sim::functions`, for `quadcable sim` and `quadcable flat`.

use std::sync::Arc;

use quadcable_codegen::interp;
use quadcable_codegen::system::Traced;
use quadcable_sim::functions::{resolve, Functions, Generated, Provider};

/// The largest link count the generator traces.
pub const MAX_LINKS: usize = quadcable_codegen::MAX_LINKS;

/// A traced model evaluated by the interpreter.
struct Interpreted(Traced);

fn copy(got: Result<Vec<f64>, interp::InterpError>, out: &mut [f64]) -> Result<(), String> {
    let got = got.map_err(|e| e.to_string())?;
    if got.len() != out.len() {
        return Err(format!(
            "the interpreter gave {} values, expected {}",
            got.len(),
            out.len()
        ));
    }
    out.copy_from_slice(&got);
    Ok(())
}

impl Generated for Interpreted {
    fn forward_dynamics(
        &self,
        params: &[f64],
        state: &[f64],
        input: &[f64],
        out: &mut [f64],
    ) -> Result<(), String> {
        copy(interp::evaluate_accel(&self.0, params, state, input), out)
    }
    fn control(
        &self,
        params: &[f64],
        state: &[f64],
        gains: &[f64],
        target: &[f64],
        out: &mut [f64],
    ) -> Result<(), String> {
        copy(
            interp::evaluate_control(&self.0, params, state, gains, target),
            out,
        )
    }
    fn track(
        &self,
        params: &[f64],
        state: &[f64],
        gains: &[f64],
        reference: &[f64],
        out: &mut [f64],
    ) -> Result<(), String> {
        copy(
            interp::evaluate_track(&self.0, params, state, gains, reference),
            out,
        )
    }
    fn flat_map(
        &self,
        params: &[f64],
        payload: &[f64],
        b1d: &[f64],
        out: &mut [f64],
    ) -> Result<(), String> {
        copy(
            interp::evaluate_flat_map(&self.0, params, payload, b1d),
            out,
        )
    }
}

/// Traces the model of `n` links (1 to [`MAX_LINKS`]) for the interpreter.
pub fn traced(n: usize) -> Result<Arc<dyn Generated>, String> {
    if (1..=MAX_LINKS).contains(&n) {
        Ok(Arc::new(Interpreted(quadcable_codegen::system::trace(
            n, None,
        ))))
    } else {
        Err(format!(
            "n = {n} links is out of range (1..={MAX_LINKS}): the generator traces at most \
             {MAX_LINKS} links"
        ))
    }
}

/// The provider of `quadcable_sim`'s `*_with` functions: a traced model, interpreted.
pub fn provider() -> Option<(&'static str, Provider<'static>)> {
    Some(("interpreted", &traced))
}

/// The generated functions of `n` links: compiled when a module exists, else interpreted.
pub fn functions(n: usize) -> Result<Functions, String> {
    resolve(n, provider())
}
