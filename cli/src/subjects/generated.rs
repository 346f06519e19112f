//! The compiled generated modules through their flat entry points.

use quadcable_verify::case::{flat_input, flat_params, flat_state};
use quadcable_verify::{Input, Params, State};

/// A `quadcable_verify::State` as the `State` of the generated module `$m` (an ident under
/// `quadcable_generated`) with scalar type `$real`.
#[macro_export]
macro_rules! generated_state {
    ($m:ident, $real:ty, $s:expr) => {{
        let s: &quadcable_verify::State = $s;
        let v = |v: &nalgebra::Vector3<f64>| [v.x as $real, v.y as $real, v.z as $real];
        quadcable_generated::$m::State {
            x: v(&s.x),
            v: v(&s.v),
            r: core::array::from_fn(|a| core::array::from_fn(|b| s.r[(a, b)] as $real)),
            big_omega: v(&s.omega_body),
            q: core::array::from_fn(|i| v(&s.q[i])),
            omega: core::array::from_fn(|i| v(&s.omega[i])),
        }
    }};
}

/// Forward-dynamics outputs of the generated module for `n = p.links()`, flattened as
/// `[xdd, Omega_dot, omega_dot_i, qdd_i, T_i]`.
pub fn generated_accel(p: &Params, s: &State, u: &Input) -> Result<Vec<f64>, String> {
    let n = p.links();
    let mut out = vec![0.0; quadcable_generated::accel_len(n)];
    quadcable_generated::forward_dynamics_flat(
        n,
        &flat_params(p),
        &flat_state(s),
        &flat_input(u),
        &mut out,
    )
    .map_err(|e| format!("{e:?}"))?;
    Ok(out)
}

/// Generated Jacobians `(d accel / d state-tangent, d accel / d input)`, row-major.
pub fn generated_jacobians(
    p: &Params,
    s: &State,
    u: &Input,
) -> Result<(Vec<f64>, Vec<f64>), String> {
    let n = p.links();
    let rows = quadcable_generated::accel_len(n);
    let mut js = vec![0.0; rows * quadcable_generated::tangent_len(n)];
    let mut ju = vec![0.0; rows * 4];
    quadcable_generated::jacobians_flat(
        n,
        &flat_params(p),
        &flat_state(s),
        &flat_input(u),
        &mut js,
        &mut ju,
    )
    .map_err(|e| format!("{e:?}"))?;
    Ok((js, ju))
}

/// The compiled generated module for `n` links, through the flat entry points.
pub struct Generated {
    /// Number of links.
    pub n: usize,
}

impl quadcable_verify::checks::Subject for Generated {
    fn links(&self) -> usize {
        self.n
    }
    fn accel(&self, p: &Params, s: &State, u: &Input) -> Result<Vec<f64>, String> {
        generated_accel(p, s, u)
    }
    fn jacobians(&self, p: &Params, s: &State, u: &Input) -> Result<(Vec<f64>, Vec<f64>), String> {
        generated_jacobians(p, s, u)
    }
    fn linearize(&self, p: &Params, s: &State, u: &Input) -> Result<(Vec<f64>, Vec<f64>), String> {
        let n = p.links();
        let d = quadcable_generated::tangent_len(n);
        let (mut a, mut b) = (vec![0.0; d * d], vec![0.0; d * 4]);
        quadcable_generated::linearize_flat(
            n,
            &flat_params(p),
            &flat_state(s),
            &flat_input(u),
            &mut a,
            &mut b,
        )
        .map_err(|e| format!("{e:?}"))?;
        Ok((a, b))
    }
}
