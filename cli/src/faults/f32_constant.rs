//! The seeded fault of the single-precision emission, `wrong_f32_constant`: the one-link `f32`
//! module baked with the paper's parameters, with the constant `1/J_11` (the factor of eq.
//! (Wdot) that turns the roll and pitch moments into angular accelerations) rounded to four
//! significant digits wherever it occurs, as a careless port would type it. The interpreter
//! evaluates traces in `f64` and cannot show a fault of the `f32` text, so `build.rs` emits the
//! module (and the same module as generated, to show the rows pass on it) and it is compiled here.

use quadcable_verify::checks::f32::{measure_f32_at, F32Check};
use quadcable_verify::checks::{CheckRow, Subject};
use quadcable_verify::{Input, Params, State};

use crate::subjects::Generated;

// `correct`, `wrong_constant`, the baked parameters `M`, `J`, `G`, `MI`, `LI` and
// `WRONG_CONSTANT`, written by build.rs.
include!(concat!(env!("OUT_DIR"), "/f32_constant_modules.rs"));

/// A seeded fault of the `f32` emission (compiled by `build.rs`, not traced).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum F32Fault {
    /// `1/J_11` written with four significant digits (179.53322 as 179.5, 1.9e-4 of itself).
    WrongConstant,
}

impl F32Fault {
    /// Every seeded fault of the `f32` emission.
    pub const ALL: [F32Fault; 1] = [F32Fault::WrongConstant];

    /// Its name in the detection table.
    pub const fn name(self) -> &'static str {
        match self {
            F32Fault::WrongConstant => "wrong_f32_constant",
        }
    }

    /// The row that must reject it: the `f32` forward dynamics at flight states (the baked
    /// parameters). The `f32` Jacobian rows allow 2e-4 of the row scale, above the fault's size.
    pub const fn owner(self) -> &'static str {
        match self {
            F32Fault::WrongConstant => "forward_dynamics (f32)",
        }
    }

    /// The rows of the faulty module.
    pub fn rows(self, cases: usize, seed: u64) -> Vec<CheckRow> {
        match self {
            F32Fault::WrongConstant => baked_rows(&BakedF32::WrongConstant, cases, seed),
        }
    }
}

/// The parameters both baked modules are folded with, as `quadcable_verify` parameters.
pub fn baked_params() -> Params {
    Params {
        m: M,
        j: nalgebra::Matrix3::from_fn(|a, b| J[a][b]),
        g: G,
        mi: MI.to_vec(),
        li: LI.to_vec(),
    }
}

/// The rows the `f32` checks run on a baked one-link module, every case at [`baked_params`]:
/// forward dynamics at flight states against the reference (`4 * cases`, as `quadcable verify`
/// runs the committed `f32` module), Jacobians and linearization against the `f64` module
/// `links1` (`cases` each).
pub fn baked_rows(subject: &BakedF32, cases: usize, seed: u64) -> Vec<CheckRow> {
    let p = baked_params();
    let reference = Generated { n: 1 };
    vec![
        measure_f32_at(F32Check::Flight, subject, &p, 4 * cases, seed).row,
        measure_f32_at(F32Check::Jacobians(&reference), subject, &p, cases, seed).row,
        measure_f32_at(F32Check::Linearize(&reference), subject, &p, cases, seed).row,
    ]
}

/// One of the two baked one-link `f32` modules.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BakedF32 {
    /// As the generator emits it.
    Correct,
    /// With `1/J_11` rounded ([`F32Fault::WrongConstant`]).
    WrongConstant,
}

/// Evaluates `$body` with `model`, `state`, `input` of the module `$m` for `(p, s, u)`, or an
/// error when the case is not at the baked parameters or has another link count.
macro_rules! with_module {
    ($m:ident, $p:expr, $s:expr, $u:expr, |$model:ident, $state:ident, $input:ident| $body:expr) => {{
        let (p, s, u): (&Params, &State, &Input) = ($p, $s, $u);
        if *p != baked_params() || s.links() != $m::LINKS {
            return Err(format!(
                "{} is baked with the paper's one-link parameters; the case has {} link(s) \
                 and other parameters",
                stringify!($m),
                p.links()
            ));
        }
        let v = |v: &nalgebra::Vector3<f64>| [v.x as f32, v.y as f32, v.z as f32];
        let $state = $m::State {
            x: v(&s.x),
            v: v(&s.v),
            r: core::array::from_fn(|a| core::array::from_fn(|b| s.r[(a, b)] as f32)),
            omega_body: v(&s.omega_body),
            q: core::array::from_fn(|i| v(&s.q[i])),
            omega: core::array::from_fn(|i| v(&s.omega[i])),
        };
        let $input = $m::Input {
            f: u.f as f32,
            moment: v(&u.m),
        };
        let $model = $m::Model::new();
        Ok($body)
    }};
}

/// `m` as `f64`.
fn wide(m: &[f32]) -> Vec<f64> {
    m.iter().map(|&v| f64::from(v)).collect()
}

impl Subject for BakedF32 {
    fn links(&self) -> usize {
        1
    }
    fn accel(&self, p: &Params, s: &State, u: &Input) -> Result<Vec<f64>, String> {
        macro_rules! accel {
            ($m:ident) => {
                with_module!($m, p, s, u, |model, state, input| wide(
                    &model.forward_dynamics(&state, &input).to_array()
                ))
            };
        }
        match self {
            BakedF32::Correct => accel!(correct),
            BakedF32::WrongConstant => accel!(wrong_constant),
        }
    }
    fn jacobians(&self, p: &Params, s: &State, u: &Input) -> Result<(Vec<f64>, Vec<f64>), String> {
        macro_rules! jacobians {
            ($m:ident) => {
                with_module!($m, p, s, u, |model, state, input| {
                    let mut j = $m::Jacobians::ZERO;
                    model.jacobians(&state, &input, &mut j);
                    (wide(j.state.as_flattened()), wide(j.input.as_flattened()))
                })
            };
        }
        match self {
            BakedF32::Correct => jacobians!(correct),
            BakedF32::WrongConstant => jacobians!(wrong_constant),
        }
    }
    fn linearize(&self, p: &Params, s: &State, u: &Input) -> Result<(Vec<f64>, Vec<f64>), String> {
        macro_rules! linearize {
            ($m:ident) => {
                with_module!($m, p, s, u, |model, state, input| {
                    let mut l = $m::Linearization::ZERO;
                    model.linearize(&state, &input, &mut l);
                    (wide(l.a.as_flattened()), wide(l.b.as_flattened()))
                })
            };
        }
        match self {
            BakedF32::Correct => linearize!(correct),
            BakedF32::WrongConstant => linearize!(wrong_constant),
        }
    }
}
