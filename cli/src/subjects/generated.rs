//! The compiled generated modules through the slice API.

use quadcable_generated::SliceError;
use quadcable_verify::checks::{
    check_batch, check_c_abi, check_jacobians_nonzeros, sample_cases, CheckRow, Functions,
    JacobiansFn, JacobiansSubject,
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
            omega_body: v(&s.omega_body),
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

/// The compiled `f64` module for `n` links, through the generated crate's slice API
/// (`quadcable_generated::FUNCTIONS`): a [`quadcable_verify::checks::Functions`], so a subject of
/// every check of the functions.
#[derive(Clone, Copy, Debug)]
pub struct Generated {
    /// Number of links.
    pub n: usize,
}

impl Functions for Generated {
    fn links(&self) -> usize {
        self.n
    }
    fn call(
        &self,
        function: &str,
        inputs: &[&[f64]],
        outputs: &mut [&mut [f64]],
    ) -> Result<(), String> {
        let f = quadcable_generated::FUNCTIONS
            .iter()
            .find(|f| f.name == function)
            .ok_or_else(|| format!("the slice API has no function `{function}`"))?;
        match (f.call)(self.n, inputs, outputs) {
            Ok(())
            | Err(
                SliceError::Slack(_) | SliceError::ThrustDegenerate | SliceError::HeadingDegenerate,
            ) => Ok(()),
            Err(e) => Err(format!("{function}: {e:?}")),
        }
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
