//! The subjects of the checks of `quadcable_verify::checks`: the compiled generated modules
//! through their flat entry points, the committed `f32` module, and a freshly traced module run by
//! the generator's interpreter (link counts without a compiled module, seeded faults).

use quadcable_verify::case::{flat_input, flat_params, flat_state};
pub use quadcable_verify::checks::natural_scales;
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

/// The committed single-precision 5-link module, evaluated from `f64` data.
pub struct GeneratedF32;

impl GeneratedF32 {
    fn parts(
        p: &Params,
        s: &State,
        u: &Input,
    ) -> Result<
        (
            quadcable_generated::links5_f32::Model,
            quadcable_generated::links5_f32::State,
            quadcable_generated::links5_f32::Input,
        ),
        String,
    > {
        use quadcable_generated::links5_f32 as m;
        if p.links() != m::LINKS {
            return Err(format!(
                "the f32 module has {} links, not {}",
                m::LINKS,
                p.links()
            ));
        }
        let v3 = |v: &nalgebra::Vector3<f64>| [v.x as f32, v.y as f32, v.z as f32];
        let arr5 = |v: &[f64]| core::array::from_fn(|i| v[i] as f32);
        let params = m::Params {
            m: p.m as f32,
            j: core::array::from_fn(|a| core::array::from_fn(|b| p.j[(a, b)] as f32)),
            g: p.g as f32,
            mi: arr5(&p.mi),
            li: arr5(&p.li),
        };
        let model = m::Model::new(&params).map_err(|e| format!("{e:?}"))?;
        let state = generated_state!(links5_f32, f32, s);
        let input = m::Input {
            f: u.f as f32,
            moment: v3(&u.m),
        };
        Ok((model, state, input))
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
