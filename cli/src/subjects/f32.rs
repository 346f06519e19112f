//! The committed single-precision module.

use quadcable_verify::checks::f32::check_f32_control;
use quadcable_verify::checks::{
    check_f32_jacobians, check_f32_linearization, check_f32_near_folded, CheckRow, JacobiansFn,
    JacobiansSubject,
};
use quadcable_verify::{Input, Params, State};

use super::generated::jacobians_over_nan;

/// The committed single-precision 5-link module, evaluated from `f64` data.
pub struct GeneratedF32;

type Parts = (
    quadcable_generated::links5_f32::Model,
    quadcable_generated::links5_f32::State,
    quadcable_generated::links5_f32::Input,
);

impl GeneratedF32 {
    fn parts(p: &Params, s: &State, u: &Input) -> Result<Parts, String> {
        crate::generated_parts!(links5_f32, f32, p, s, u)
    }
}

impl quadcable_verify::checks::Subject for GeneratedF32 {
    fn links(&self) -> usize {
        quadcable_generated::links5_f32::LINKS
    }
    fn accel(&self, p: &Params, s: &State, u: &Input) -> Result<Vec<f64>, String> {
        let (model, state, input) = Self::parts(p, s, u)?;
        let a = model.forward_dynamics(&state, &input).to_array();
        Ok(a.iter().map(|&v| v as f64).collect())
    }
    fn jacobians(&self, p: &Params, s: &State, u: &Input) -> Result<(Vec<f64>, Vec<f64>), String> {
        let (model, state, input) = Self::parts(p, s, u)?;
        let mut j = quadcable_generated::links5_f32::Jacobians::ZERO;
        model.jacobians(&state, &input, &mut j);
        let flat = |m: &[f32]| m.iter().map(|&v| v as f64).collect();
        Ok((flat(j.state.as_flattened()), flat(j.input.as_flattened())))
    }
    fn linearize(&self, p: &Params, s: &State, u: &Input) -> Result<(Vec<f64>, Vec<f64>), String> {
        let (model, state, input) = Self::parts(p, s, u)?;
        let mut l = quadcable_generated::links5_f32::Linearization::ZERO;
        model.linearize(&state, &input, &mut l);
        let flat = |m: &[f32]| m.iter().map(|&v| v as f64).collect();
        Ok((flat(l.a.as_flattened()), flat(l.b.as_flattened())))
    }
}

impl JacobiansSubject for GeneratedF32 {
    fn links(&self) -> usize {
        quadcable_generated::links5_f32::LINKS
    }
    fn scalar(&self) -> &'static str {
        "f32"
    }
    fn jacobians_over_nan(
        &self,
        which: JacobiansFn,
        p: &Params,
        s: &State,
        u: &Input,
    ) -> Result<(Vec<f64>, Vec<f64>), String> {
        jacobians_over_nan!(links5_f32, f32, which, p, s, u)
    }
}

/// The rows of the committed single-precision module beside its flight-state forward dynamics
/// (`check_f32_flight`): the forward dynamics at nearly folded states, the Jacobians, the
/// linearization and the controller against the `f64` module `links5` at flight states
/// (`4 * cases` each), then its entry points checked against one another
/// ([`super::entry_point_rows`], `cases`).
pub fn f32_rows(cases: usize, seed: u64) -> Result<Vec<CheckRow>, String> {
    let n = quadcable_generated::links5_f32::LINKS;
    let reference = super::Generated { n };
    let mut rows = vec![
        check_f32_near_folded(&GeneratedF32, 4 * cases, seed),
        check_f32_jacobians(&GeneratedF32, &reference, 4 * cases, seed),
        check_f32_linearization(&GeneratedF32, &reference, 4 * cases, seed),
        check_f32_control(
            &super::GeneratedControlF32,
            &super::GeneratedControl { n },
            4 * cases,
            seed,
        ),
    ];
    rows.extend(super::entry_point_rows(n, "f32", cases, seed)?);
    Ok(rows)
}
