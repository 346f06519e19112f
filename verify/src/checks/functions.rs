//! One subject for every function: [`Functions`], any implementation that calls the generated
//! functions by name through slices (the generated crate's slice API, a module's
//! `FUNCTIONS` table, the generator's interpreter), is a [`Subject`], a [`ControlSubject`] and a
//! [`FlatSubject`]: the slice layouts of [`crate::case`] and [`crate::flat`] are read and written
//! here once, for every implementation.

use nalgebra::{Matrix3, Vector3};

use super::control::{ControlOutput, ControlStatus, ControlSubject};
use super::subject::{FlatSubject, Subject};
use crate::case::slice::{slice_input, slice_params, slice_state};
use crate::linear::feedback::{AttitudeGains, Gains};
use crate::model::{Input, Params, State};

/// Generated functions called by name through slices, in the layouts of the generated
/// crate's slice API: the inputs in its order (the parameters first), the outputs in theirs.
pub trait Functions {
    /// Number of links it is specialized for.
    fn links(&self) -> usize;
    /// Unit roundoff of its arithmetic (`f64::EPSILON / 2` or `f32::EPSILON / 2`).
    fn unit_roundoff(&self) -> f64 {
        f64::EPSILON / 2.0
    }
    /// Calls `function`; a status that is not ok (a degenerate flat map) is not an error: the
    /// outputs are written and the status code is in them.
    fn call(
        &self,
        function: &str,
        inputs: &[&[f64]],
        outputs: &mut [&mut [f64]],
    ) -> Result<(), String>;
}

/// The functions the checks call by name (a test compares them with the generator's
/// declarations).
pub const CALLED: &[&str] = &[
    "forward_dynamics",
    "jacobians",
    "linearize",
    "control",
    "flat_map",
    "track",
    "payload_state",
];

/// `f` called with `inputs` into fresh outputs of the lengths `lens`.
fn call_into<F: Functions + ?Sized>(
    f: &F,
    function: &str,
    inputs: &[&[f64]],
    lens: &[usize],
) -> Result<Vec<Vec<f64>>, String> {
    let mut outs: Vec<Vec<f64>> = lens.iter().map(|&l| vec![f64::NAN; l]).collect();
    let mut refs: Vec<&mut [f64]> = outs.iter_mut().map(Vec::as_mut_slice).collect();
    f.call(function, inputs, &mut refs)?;
    Ok(outs)
}

/// The outputs `[f, M(3), status, A(3), A_dot(3), A_ddot(3), R_c (9, rows), Omega_c(3),
/// Omega_c_dot(3), e_R(3), e_Omega(3)]` of the controllers as a [`ControlOutput`].
pub fn decode_control(out: &[f64]) -> Result<ControlOutput, String> {
    if out.len() != CONTROL_LEN {
        return Err(format!(
            "{} controller outputs, expected {CONTROL_LEN}",
            out.len()
        ));
    }
    let v = |k: usize| Vector3::new(out[k], out[k + 1], out[k + 2]);
    let status = if out[4] >= 1.5 {
        ControlStatus::HeadingDegenerate
    } else if out[4] >= 0.5 {
        ControlStatus::ThrustDegenerate
    } else {
        ControlStatus::Ok
    };
    Ok(ControlOutput {
        f: out[0],
        moment: v(1),
        status,
        a: v(5),
        a_dot: v(8),
        a_ddot: v(11),
        r_c: Matrix3::from_fn(|r, c| out[14 + 3 * r + c]),
        omega_c: v(23),
        omega_c_dot: v(26),
        e_r: v(29),
        e_omega: v(32),
    })
}

/// Length of the controllers' output.
pub const CONTROL_LEN: usize = 35;

impl<T: Functions> Subject for T {
    fn links(&self) -> usize {
        Functions::links(self)
    }
    fn accel(&self, p: &Params, s: &State, u: &Input) -> Result<Vec<f64>, String> {
        let n = p.links();
        let (fp, fs, fu) = (slice_params(p), slice_state(s), slice_input(u));
        let mut out = call_into(self, "forward_dynamics", &[&fp, &fs, &fu], &[6 + 7 * n])?;
        Ok(out.remove(0))
    }
    fn jacobians(&self, p: &Params, s: &State, u: &Input) -> Result<(Vec<f64>, Vec<f64>), String> {
        let n = p.links();
        let (rows, cols) = (6 + 7 * n, 12 + 4 * n);
        let (fp, fs, fu) = (slice_params(p), slice_state(s), slice_input(u));
        let mut out = call_into(
            self,
            "jacobians",
            &[&fp, &fs, &fu],
            &[rows * cols, rows * 4],
        )?;
        let input = out.remove(1);
        Ok((out.remove(0), input))
    }
    fn linearize(&self, p: &Params, s: &State, u: &Input) -> Result<(Vec<f64>, Vec<f64>), String> {
        let d = 12 + 4 * p.links();
        let (fp, fs, fu) = (slice_params(p), slice_state(s), slice_input(u));
        let mut out = call_into(self, "linearize", &[&fp, &fs, &fu], &[d * d, d * 4])?;
        let b = out.remove(1);
        Ok((out.remove(0), b))
    }
}

impl<T: Functions> ControlSubject for T {
    fn links(&self) -> usize {
        Functions::links(self)
    }
    fn unit_roundoff(&self) -> f64 {
        Functions::unit_roundoff(self)
    }
    fn control(
        &self,
        p: &Params,
        gains: &Gains,
        att: &AttitudeGains,
        x_d: &Vector3<f64>,
        b1d: &Vector3<f64>,
        s: &State,
    ) -> Result<ControlOutput, String> {
        let target = [x_d.x, x_d.y, x_d.z, b1d.x, b1d.y, b1d.z];
        let (fp, fs, fg) = (
            slice_params(p),
            slice_state(s),
            crate::control::flat_gains(gains, att),
        );
        let out = call_into(self, "control", &[&fp, &fs, &fg, &target], &[CONTROL_LEN])?;
        decode_control(&out[0])
    }
}

impl<T: Functions> FlatSubject for T {
    fn links(&self) -> usize {
        Functions::links(self)
    }
    fn unit_roundoff(&self) -> f64 {
        Functions::unit_roundoff(self)
    }
    fn flat_map(&self, p: &Params, payload: &[f64], b1d: &[f64]) -> Result<Vec<f64>, String> {
        let len = crate::flat::flat_map_len(p.links());
        let mut out = call_into(self, "flat_map", &[&slice_params(p), payload, b1d], &[len])?;
        Ok(out.remove(0))
    }
    fn track(
        &self,
        p: &Params,
        gains: &Gains,
        att: &AttitudeGains,
        reference: &[f64],
        s: &State,
    ) -> Result<ControlOutput, String> {
        let (fp, fs, fg) = (
            slice_params(p),
            slice_state(s),
            crate::control::flat_gains(gains, att),
        );
        let out = call_into(self, "track", &[&fp, &fs, &fg, reference], &[CONTROL_LEN])?;
        decode_control(&out[0])
    }
}
