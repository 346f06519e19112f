//! A freshly traced module run by the generator's interpreter.

use quadcable_verify::case::{flat_input, flat_params, flat_state};
use quadcable_verify::{Input, Params, State};

/// A freshly traced module evaluated by the graph interpreter: link counts without a compiled
/// module, and seeded faults.
pub struct Interpreted {
    traced: quadcable_codegen::system::Traced,
}

impl Interpreted {
    /// Traces the model for `n` links.
    pub fn new(n: usize) -> Interpreted {
        Interpreted {
            traced: quadcable_codegen::system::trace(n, None),
        }
    }

    /// Traces `n` links with a seeded fault (the `faults` feature).
    #[cfg(feature = "faults")]
    pub fn with_fault(n: usize, fault: quadcable_codegen::Fault) -> Interpreted {
        Interpreted {
            traced: quadcable_codegen::system::trace_with_fault(n, None, fault),
        }
    }

    fn eval(
        &self,
        p: &Params,
        s: &State,
        u: &Input,
    ) -> Result<quadcable_codegen::interp::Evaluation, String> {
        quadcable_codegen::interp::evaluate(
            &self.traced,
            &flat_params(p),
            &flat_state(s),
            &flat_input(u),
        )
        .map_err(|e| e.to_string())
    }
}

impl quadcable_verify::checks::Subject for Interpreted {
    fn links(&self) -> usize {
        self.traced.n
    }
    fn accel(&self, p: &Params, s: &State, u: &Input) -> Result<Vec<f64>, String> {
        Ok(self.eval(p, s, u)?.accel)
    }
    fn jacobians(&self, p: &Params, s: &State, u: &Input) -> Result<(Vec<f64>, Vec<f64>), String> {
        let e = self.eval(p, s, u)?;
        Ok((e.jac_state, e.jac_input))
    }
    fn linearize(&self, p: &Params, s: &State, u: &Input) -> Result<(Vec<f64>, Vec<f64>), String> {
        let e = self.eval(p, s, u)?;
        Ok((e.a, e.b))
    }
}

impl quadcable_verify::checks::ControlSubject for Interpreted {
    fn links(&self) -> usize {
        self.traced.n
    }

    fn control(
        &self,
        p: &Params,
        gains: &quadcable_verify::linear::Gains,
        att: &quadcable_verify::linear::AttitudeGains,
        x_d: &nalgebra::Vector3<f64>,
        b1d: &nalgebra::Vector3<f64>,
        s: &State,
    ) -> Result<quadcable_verify::checks::ControlOutput, String> {
        let target = [x_d.x, x_d.y, x_d.z, b1d.x, b1d.y, b1d.z];
        let out = quadcable_codegen::interp::evaluate_control(
            &self.traced,
            &flat_params(p),
            &flat_state(s),
            &quadcable_verify::control::flat_gains(gains, att),
            &target,
        )
        .map_err(|e| e.to_string())?;
        let out: [f64; quadcable_generated::CONTROL_LEN] = out
            .try_into()
            .map_err(|v: Vec<f64>| format!("{} controller outputs", v.len()))?;
        Ok(super::control::decode(&out))
    }
}

impl quadcable_verify::checks::FlatSubject for Interpreted {
    fn links(&self) -> usize {
        self.traced.n
    }
    fn flat_map(&self, p: &Params, payload: &[f64], b1d: &[f64]) -> Result<Vec<f64>, String> {
        quadcable_codegen::interp::evaluate_flat_map(&self.traced, &flat_params(p), payload, b1d)
            .map_err(|e| e.to_string())
    }
    fn track(
        &self,
        p: &Params,
        gains: &quadcable_verify::linear::Gains,
        att: &quadcable_verify::linear::AttitudeGains,
        reference: &[f64],
        s: &State,
    ) -> Result<quadcable_verify::checks::ControlOutput, String> {
        let out = quadcable_codegen::interp::evaluate_track(
            &self.traced,
            &flat_params(p),
            &flat_state(s),
            &quadcable_verify::control::flat_gains(gains, att),
            reference,
        )
        .map_err(|e| e.to_string())?;
        let out: [f64; quadcable_generated::CONTROL_LEN] = out
            .try_into()
            .map_err(|v: Vec<f64>| format!("{} tracking outputs", v.len()))?;
        Ok(super::control::decode(&out))
    }
}
