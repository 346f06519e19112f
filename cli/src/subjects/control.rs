//! The compiled controllers as subjects of `quadcable_verify::checks::check_control`: every `f64`
//! module through `control_flat`, and the committed `f32` module through its `Model::control`.

use nalgebra::{Matrix3, Vector3};
use quadcable_verify::case::{flat_params, flat_state};
use quadcable_verify::checks::{
    check_control, CheckRow, ControlOutput, ControlStatus, ControlSubject,
};
use quadcable_verify::control::flat_gains;
use quadcable_verify::linear::{AttitudeGains, Gains};
use quadcable_verify::{Params, State};

/// The compiled `f64` controller for `n` links, through `quadcable_generated::control_flat`.
pub struct GeneratedControl {
    /// Number of links.
    pub n: usize,
}

fn status(code: f64) -> ControlStatus {
    if code >= 1.5 {
        ControlStatus::HeadingDegenerate
    } else if code >= 0.5 {
        ControlStatus::ThrustDegenerate
    } else {
        ControlStatus::Ok
    }
}

/// The flat output `[f, M(3), status, A(3), A_dot(3), A_ddot(3), R_c (9, rows), Omega_c(3),
/// Omega_c_dot(3), e_R(3), e_Omega(3)]` as a [`ControlOutput`] (the layout of `control_flat` and
/// of the interpreter's `evaluate_control`).
pub(super) fn decode(out: &[f64; quadcable_generated::CONTROL_LEN]) -> ControlOutput {
    let v = |k: usize| Vector3::new(out[k], out[k + 1], out[k + 2]);
    ControlOutput {
        f: out[0],
        moment: v(1),
        status: status(out[4]),
        a: v(5),
        a_dot: v(8),
        a_ddot: v(11),
        r_c: Matrix3::from_fn(|r, c| out[14 + 3 * r + c]),
        omega_c: v(23),
        omega_c_dot: v(26),
        e_r: v(29),
        e_omega: v(32),
    }
}

impl ControlSubject for GeneratedControl {
    fn links(&self) -> usize {
        self.n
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
        let mut out = [0.0; quadcable_generated::CONTROL_LEN];
        let target = [x_d.x, x_d.y, x_d.z, b1d.x, b1d.y, b1d.z];
        quadcable_generated::control_flat(
            self.n,
            &flat_params(p),
            &flat_state(s),
            &flat_gains(gains, att),
            &target,
            &mut out,
        )
        .map_err(|e| format!("{e:?}"))?;
        Ok(decode(&out))
    }
}

/// The committed single-precision 5-link controller, evaluated from `f64` data.
pub struct GeneratedControlF32;

impl ControlSubject for GeneratedControlF32 {
    fn links(&self) -> usize {
        quadcable_generated::links5_f32::LINKS
    }
    fn unit_roundoff(&self) -> f64 {
        f64::from(f32::EPSILON) / 2.0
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
        use quadcable_generated::links5_f32 as m;
        let (model, gains) = f32_model(p, gains, att)?;
        let state = crate::generated_state!(links5_f32, f32, s);
        let v3 = |v: &Vector3<f64>| [v.x as f32, v.y as f32, v.z as f32];
        let target = m::Target {
            x_d: v3(x_d),
            b1d: v3(b1d),
        };
        Ok(f32_output(&model.control(&gains, &target, &state)))
    }
}

/// The `f32` module's model from `f64` parameters (rounded to nearest).
pub(crate) fn f32_params_model(
    p: &Params,
) -> Result<quadcable_generated::links5_f32::Model, String> {
    use quadcable_generated::links5_f32 as m;
    if p.links() != m::LINKS {
        return Err(format!("the f32 module has {} links", m::LINKS));
    }
    let arr = |v: &[f64]| core::array::from_fn(|i| v[i] as f32);
    let params = m::Params {
        m: p.m as f32,
        j: core::array::from_fn(|a| core::array::from_fn(|b| p.j[(a, b)] as f32)),
        g: p.g as f32,
        mi: arr(&p.mi),
        li: arr(&p.li),
    };
    m::Model::new(&params).map_err(|e| format!("{e:?}"))
}

/// The `f32` module's model and gains from `f64` data (rounded to nearest).
pub(crate) fn f32_model(
    p: &Params,
    gains: &Gains,
    att: &AttitudeGains,
) -> Result<
    (
        quadcable_generated::links5_f32::Model,
        quadcable_generated::links5_f32::Gains,
    ),
    String,
> {
    use quadcable_generated::links5_f32 as m;
    if gains.k_q.len() != m::LINKS || gains.k_omega.len() != m::LINKS {
        return Err(format!("the f32 module has {} links", m::LINKS));
    }
    let model = f32_params_model(p)?;
    let arr = |v: &[f64]| core::array::from_fn(|i| v[i] as f32);
    let gains = m::Gains {
        k_x: gains.k_x as f32,
        k_v: gains.k_v as f32,
        k_q: arr(&gains.k_q),
        k_omega: arr(&gains.k_omega),
        k_r: att.k_r_over_eps2 as f32,
        k_big_omega: att.k_omega_over_eps as f32,
    };
    Ok((model, gains))
}

/// The `f32` module's controller output widened to the checks' [`ControlOutput`].
pub(crate) fn f32_output(c: &quadcable_generated::links5_f32::Control) -> ControlOutput {
    use quadcable_generated::links5_f32 as m;
    let w = |v: [f32; 3]| Vector3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]));
    ControlOutput {
        f: f64::from(c.f),
        moment: w(c.moment),
        status: match c.status {
            m::ControlStatus::Ok => ControlStatus::Ok,
            m::ControlStatus::ThrustDegenerate => ControlStatus::ThrustDegenerate,
            m::ControlStatus::HeadingDegenerate => ControlStatus::HeadingDegenerate,
        },
        a: w(c.a),
        a_dot: w(c.a_dot),
        a_ddot: w(c.a_ddot),
        r_c: Matrix3::from_fn(|r, k| f64::from(c.r_c[r][k])),
        omega_c: w(c.big_omega_c),
        omega_c_dot: w(c.big_omega_c_dot),
        e_r: w(c.e_r),
        e_omega: w(c.e_big_omega),
    }
}

/// Cases of the control check for `cases` cases of the dynamics: a quarter, at least 16.
pub fn control_case_count(cases: usize) -> usize {
    (cases / 4).max(16)
}

/// The control rows of `quadcable verify` for the compiled `f64` module of `n` links.
pub fn control_rows(n: usize, cases: usize, seed: u64) -> Vec<CheckRow> {
    check_control(&GeneratedControl { n }, control_case_count(cases), seed)
}

/// The control rows for the committed `f32` module (single-precision bounds).
pub fn control_rows_f32(cases: usize, seed: u64) -> Vec<CheckRow> {
    check_control(&GeneratedControlF32, control_case_count(cases), seed)
}
