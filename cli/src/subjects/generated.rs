//! The compiled generated modules through their flat entry points.

use quadcable_verify::case::{flat_input, flat_params, flat_state};
use quadcable_verify::checks::{
    check_batch, check_c_abi, check_jacobians_nonzeros, sample_cases, CheckRow, JacobiansFn,
    JacobiansSubject,
};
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

/// `(Model, State, Input)` of the generated module `$m` (an ident under `quadcable_generated`)
/// with scalar type `$real` for `quadcable_verify` values (each number converted with `as`), or
/// an error `String` when the link counts differ or the module refuses the parameters.
#[macro_export]
macro_rules! generated_parts {
    ($m:ident, $real:ty, $p:expr, $s:expr, $u:expr) => {{
        use quadcable_generated::$m as module;
        let (p, s, u): (
            &quadcable_verify::Params,
            &quadcable_verify::State,
            &quadcable_verify::Input,
        ) = ($p, $s, $u);
        if p.links() != module::LINKS || s.links() != module::LINKS {
            Err(format!(
                "{} has {} links, the case {}",
                stringify!($m),
                module::LINKS,
                p.links()
            ))
        } else {
            let params = module::Params {
                m: p.m as $real,
                j: core::array::from_fn(|a| core::array::from_fn(|b| p.j[(a, b)] as $real)),
                g: p.g as $real,
                mi: core::array::from_fn(|i| p.mi[i] as $real),
                li: core::array::from_fn(|i| p.li[i] as $real),
            };
            module::Model::new(&params)
                .map(|model| {
                    let input = module::Input {
                        f: u.f as $real,
                        moment: [u.m.x as $real, u.m.y as $real, u.m.z as $real],
                    };
                    (model, $crate::generated_state!($m, $real, s), input)
                })
                .map_err(|e| format!("{e:?}"))
        }
    }};
}

/// `which` of the Jacobian entry points of the module `$m` (scalar `$real`) into a buffer of NaN,
/// flattened to `f64`: the body of [`JacobiansSubject::jacobians_over_nan`].
macro_rules! jacobians_over_nan {
    ($m:ident, $real:ty, $which:expr, $p:expr, $s:expr, $u:expr) => {{
        use quadcable_generated::$m as module;
        let (model, state, input) = $crate::generated_parts!($m, $real, $p, $s, $u)?;
        let nan = <$real>::NAN;
        let mut j = module::Jacobians {
            state: [[nan; module::STATE_DIM]; module::ACCEL_DIM],
            input: [[nan; module::INPUT_DIM]; module::ACCEL_DIM],
        };
        match $which {
            JacobiansFn::Full => model.jacobians(&state, &input, &mut j),
            JacobiansFn::Nonzeros => model.jacobians_nonzeros(&state, &input, &mut j),
        }
        let wide = |v: &[$real]| -> Vec<f64> { v.iter().map(|&x| f64::from(x)).collect() };
        Ok((wide(j.state.as_flattened()), wide(j.input.as_flattened())))
    }};
}
pub(crate) use jacobians_over_nan;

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

/// Generated linearized error dynamics `(A, B)`, row-major.
pub fn generated_linearization(
    p: &Params,
    s: &State,
    u: &Input,
) -> Result<(Vec<f64>, Vec<f64>), String> {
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
        generated_linearization(p, s, u)
    }
}

impl JacobiansSubject for Generated {
    fn links(&self) -> usize {
        self.n
    }
    fn scalar(&self) -> &'static str {
        "f64"
    }
    fn jacobians_over_nan(
        &self,
        which: JacobiansFn,
        p: &Params,
        s: &State,
        u: &Input,
    ) -> Result<(Vec<f64>, Vec<f64>), String> {
        macro_rules! call {
            ($m:ident) => {
                jacobians_over_nan!($m, f64, which, p, s, u)
            };
        }
        with_f64_module!(
            self.n,
            call,
            Err(format!("no compiled module for {} links", self.n))
        )
    }
}

/// The rows of a compiled module's entry points checked against one another, for `scalar`
/// (`"f64"`, or `"f32"` with [`super::GeneratedF32`]) and `n` links: `jacobians_nonzeros`
/// against `jacobians`, every batch path against the single state, the C ABI against the Rust
/// API, on [`sample_cases`]`(n, cases, seed)`.
pub fn entry_point_rows(
    n: usize,
    scalar: &str,
    cases: usize,
    seed: u64,
) -> Result<Vec<CheckRow>, String> {
    let sample = sample_cases(n, cases.max(1), seed);
    let missing = || format!("no committed {scalar} module with {n} links");
    let mut rows = vec![match scalar {
        "f64" => check_jacobians_nonzeros(&Generated { n }, &sample),
        "f32" if n == quadcable_generated::links5_f32::LINKS => {
            check_jacobians_nonzeros(&super::GeneratedF32, &sample)
        }
        _ => return Err(missing()),
    }];
    let batch = super::GeneratedBatch::find(n, scalar).ok_or_else(missing)?;
    rows.extend(check_batch(&batch, &sample));
    let abi = super::GeneratedCApi::find(n, scalar).ok_or_else(missing)?;
    rows.push(check_c_abi(&abi, &sample));
    Ok(rows)
}
