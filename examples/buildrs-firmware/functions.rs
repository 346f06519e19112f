//! The functions this firmware declares for the generator, shared by `build.rs` (which emits
//! them) and the crate's tests (which check the emitted code against them).

use quadcable_codegen::declare::{Declaration, Input, JacobianForm, Shape};
use quadcable_codegen::scalar::la;
use quadcable_codegen::{model, BakedParams, Options, ScalarType};

/// The two variants of the same 3-link cable, by the file they are written to: `runtime` takes
/// parameters at run time (`Model::new`), `baked` folds this aircraft's parameters into constants
/// and uses `f32` for a single-precision FPU. Both also emit [`hook_load`].
pub fn variants() -> [(&'static str, Options); 2] {
    let runtime = Options::new(3).declare(hook_load());
    let baked = Options {
        scalar: ScalarType::F32,
        baked: Some(BakedParams {
            m: 0.755,
            j: [[0.0082, 0.0, 0.0], [0.0, 0.0082, 0.0], [0.0, 0.0, 0.0148]],
            g: 9.81,
            mi: vec![0.012, 0.012, 0.012],
            li: vec![0.5 / 3.0; 3],
        }),
        ..runtime.clone()
    };
    [("runtime.rs", runtime), ("baked.rs", baked)]
}

/// `hook_load`: what a load cell at the hook and a camera looking down at the payload see, the
/// top link's tension `T_1` and the payload's offset `x_n - x` from the quadrotor, with its tangent
/// Jacobian for the estimator's measurement update.
pub fn hook_load() -> Declaration {
    Declaration::new(
        "hook_load",
        "The top link's tension and the payload's offset from the quadrotor at state `s` under\n\
         input `u` (a hook load cell and a downward camera's measurement).",
    )
    .input(Input::State)
    .input(Input::Input)
    .output("tension", Shape::Real, "Tension `T_1` of the top link (N).")
    .output(
        "offset",
        Shape::Vector(3),
        "Payload offset `x_n - x = sum_i l_i q_i` (m, inertial).",
    )
    .jacobian(JacobianForm::Columns)
    .body(|c| {
        let (p, s, u) = (c.params(), c.state()?, c.input()?);
        let accel = model::forward_dynamics(p, s, u);
        let payload = model::mass_positions(p, s).last().copied().unwrap_or(s.x);
        c.values()
            .set("tension", [accel.tension[0]])?
            .set("offset", la::sub(payload, s.x))
    })
}
