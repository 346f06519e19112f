//! The committed single-precision module.

use quadcable_verify::checks::f32::check_f32_control;
use quadcable_verify::checks::{
    check_f32_jacobians, check_f32_linearization, check_f32_near_folded, CheckRow, Functions,
    JacobiansFn, JacobiansSubject,
};
use quadcable_verify::{Input, Params, State};

use super::generated::jacobians_over_nan;

/// The committed single-precision 5-link module through its `FUNCTIONS` table, evaluated from
/// `f64` data (rounded to nearest) and widened back: a
/// [`quadcable_verify::checks::Functions`], so a subject of every check of the functions.
#[derive(Clone, Copy, Debug)]
pub struct GeneratedF32;

impl Functions for GeneratedF32 {
    fn links(&self) -> usize {
        quadcable_generated::links5_f32::LINKS
    }
    fn unit_roundoff(&self) -> f64 {
        f64::from(f32::EPSILON) / 2.0
    }
    fn call(
        &self,
        function: &str,
        inputs: &[&[f64]],
        outputs: &mut [&mut [f64]],
    ) -> Result<(), String> {
        use quadcable_generated::links5_f32 as m;
        let f = m::FUNCTIONS
            .iter()
            .find(|f| f.name == function)
            .ok_or_else(|| format!("links5_f32 has no function `{function}`"))?;
        let ins: Vec<Vec<f32>> = inputs
            .iter()
            .map(|s| s.iter().map(|&x| x as f32).collect())
            .collect();
        let ins: Vec<&[f32]> = ins.iter().map(Vec::as_slice).collect();
        let mut outs: Vec<Vec<f32>> = outputs.iter().map(|o| vec![0.0; o.len()]).collect();
        let mut refs: Vec<&mut [f32]> = outs.iter_mut().map(Vec::as_mut_slice).collect();
        match (f.call)(&ins, &mut refs) {
            Ok(()) | Err(m::CallError::Status(_)) => {}
            Err(e) => return Err(format!("{function}: {e:?}")),
        }
        for (dst, src) in outputs.iter_mut().zip(&outs) {
            for (d, s) in dst.iter_mut().zip(src) {
                *d = f64::from(*s);
            }
        }
        Ok(())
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
        check_f32_control(&GeneratedF32, &super::Generated { n }, 4 * cases, seed),
    ];
    rows.extend(super::entry_point_rows(n, "f32", cases, seed)?);
    Ok(rows)
}
