//! `payload_state`: the payload's position, velocity and acceleration, what an estimator that
//! sees the payload needs.

use crate::declare::{Ctx, Declaration, DeclarationError, Input, JacobianForm, Shape, Values};
use crate::model;
use crate::scalar::Scalar;

/// `x_n`, `v_n` and `a_n` of the last point mass, from the state and (for the acceleration) the
/// forward dynamics under the input.
fn body<S: Scalar>(c: &Ctx<S>) -> Result<Values<S>, DeclarationError> {
    let (p, s, u) = (c.params(), c.state()?, c.input()?);
    let accel = model::forward_dynamics(p, s, u);
    let last = |v: Vec<[S; 3]>| v.last().copied().unwrap_or(s.x);
    c.values()
        .set("x", last(model::mass_positions(p, s)))?
        .set("v", last(model::mass_velocities(p, s)))?
        .set("a", last(model::mass_accelerations(p, &accel)))
}

/// The declaration of `Model::payload_state` and its Jacobian.
pub fn declaration() -> Declaration {
    Declaration::new(
        "payload_state",
        "The payload's position, velocity and acceleration at state `s` under input `u`\n\
         (the last point mass: `x_n = x + sum_i l_i q_i`, its first and second time\n\
         derivatives along the forward dynamics).",
    )
    .input(Input::State)
    .input(Input::Input)
    .output(
        "x",
        Shape::Vector(3),
        "Payload position `x_n` (inertial, `e3` down).",
    )
    .output(
        "v",
        Shape::Vector(3),
        "Payload velocity `v_n = v + sum_i l_i omega_i x q_i`.",
    )
    .output(
        "a",
        Shape::Vector(3),
        "Payload acceleration `a_n = x_ddot + sum_i l_i q_ddot_i`.",
    )
    .jacobian(JacobianForm::Directional)
    .body(body)
}
