//! `step`: one discrete-time step of size `dt` under held `(f, M)`, the simulator's RKMK4
//! written without link frames, and its tangent Jacobian (the state-transition matrix): what an
//! EKF prediction or an MPC needs.
//!
//! The simulator (`quadcable-sim`, `integrator::rkmk_step` with the `RK4` tableau) writes the
//! solution over one step as `Y0 exp(theta)` on a lifted group: `R` with its body rate, and per
//! link a frame `Q_i` with `Q_i e3 = q_i` and the two body components `w_i` of `omega_i`. Here
//! each link's algebra element is written in inertial coordinates at `Q_i0`, `theta_i = Q_i0
//! theta_i^body` and `phi_i = Q_i0 [dw_i; 0]` (perpendicular to `q_i0`): the stage state is
//! `q_i = exp(hat(theta_i)) q_i0`, `omega_i = exp(hat(theta_i)) (omega_i0 + phi_i)`, and the
//! algebra velocities are `dexp^-1_{-theta_i}(omega_i0 + phi_i)` (the frame's, as
//! `exp(-hat(theta_i)) omega_i = omega_i0 + phi_i`) and `(I - q_i0 q_i0^T) exp(-hat(theta_i))
//! omega_dot_i` (the rates'). Cross products commute with rotations, so this is the simulator's
//! step whatever frame it lifts `q_i` to, in exact arithmetic; `quadcable verify` compares the
//! two (`step` against the simulator, docs/verification.md). `R`, `x`, `v`, `Omega` are as in
//! the simulator.
//!
//! The trigonometric factors come from one sine and one cosine of `|theta| / 2` with `|theta|^2`
//! raised by `1e-30` (no branch; exact to rounding, because each factor multiplies a term of
//! order `|theta|` or `|theta|^2`): `dt |Omega|` and `dt |omega_i|` must stay below `pi`.

use crate::declare::{Ctx, Declaration, DeclarationError, Input, JacobianForm, Shape, Values};
use crate::model::{self, Input as Thrust, Params, State};
use crate::scalar::{la, Scalar, M3, V3};

/// The factors of a rotation vector `w` (`t = |w|`): `a = sin t / t`, `b = (1 - cos t) / t^2`
/// of `exp`, `c = (1 - (t/2) cot(t/2)) / t^2` of `dexp^-1`.
fn factors<S: Scalar>(w: V3<S>) -> [S; 3] {
    let t2 = la::dot(w, w) + S::from_f64(1e-30);
    let half = S::from_f64(0.5) * t2.sqrt();
    let (sh, ch) = (half.sin(), half.cos());
    let rh = half.recip();
    // sin t / t = sh ch / half, (1 - cos t) / t^2 = (sh / half)^2 / 2, 1 / t^2 = rh^2 / 4.
    let sinc = sh * rh;
    let a = sinc * ch;
    let b = S::from_f64(0.5) * sinc * sinc;
    let c = (S::one() - half * ch * sh.recip()) * (S::from_f64(0.25) * rh * rh);
    [a, b, c]
}

/// `exp(hat(w)) v = v + a w x v + b w x (w x v)` (Rodrigues), or `exp(-hat(w)) v` with `-a`.
fn rotate<S: Scalar>(w: V3<S>, a: S, b: S, v: V3<S>) -> V3<S> {
    let wv = la::cross(w, v);
    la::add(v, la::add(la::scale(a, wv), la::scale(b, la::cross(w, wv))))
}

/// `dexp^-1_{-w}(v) = v + w x v / 2 + c w x (w x v)`.
fn dexpinv<S: Scalar>(w: V3<S>, c: S, v: V3<S>) -> V3<S> {
    let wv = la::cross(w, v);
    la::add(
        la::add(v, la::scale(S::from_f64(0.5), wv)),
        la::scale(c, la::cross(w, wv)),
    )
}

/// The algebra element of one step: `[dx, dv, theta_R, dOmega, (theta_i, phi_i)_i]`,
/// `12 + 6 n` numbers.
fn v3<S: Scalar>(th: &[S], k: usize) -> V3<S> {
    [th[k], th[k + 1], th[k + 2]]
}

/// The stage state `y0 exp(theta)` and the factors of its rotation vectors.
fn stage<S: Scalar>(y0: &State<S>, th: &[S]) -> (State<S>, Vec<[S; 3]>) {
    let n = y0.q.len();
    let mut f = vec![factors(v3(th, 6))];
    f.extend((0..n).map(|i| factors(v3(th, 12 + 6 * i))));
    // R exp(hat(theta_R)), row by row: r exp(hat(w)) = r + a (r x w) + b ((r x w) x w).
    let (w, [a, b, _]) = (v3(th, 6), f[0]);
    let rotated: M3<S> = y0.r.map(|row| {
        let rw = la::cross(row, w);
        la::add(
            row,
            la::add(la::scale(a, rw), la::scale(b, la::cross(rw, w))),
        )
    });
    let y = State {
        x: la::add(y0.x, v3(th, 0)),
        v: la::add(y0.v, v3(th, 3)),
        r: rotated,
        omega_body: la::add(y0.omega_body, v3(th, 9)),
        q: (0..n)
            .map(|i| {
                let [a, b, _] = f[1 + i];
                rotate(v3(th, 12 + 6 * i), a, b, y0.q[i])
            })
            .collect(),
        omega: (0..n)
            .map(|i| {
                let [a, b, _] = f[1 + i];
                let w = la::add(y0.omega[i], v3(th, 15 + 6 * i));
                rotate(v3(th, 12 + 6 * i), a, b, w)
            })
            .collect(),
    };
    (y, f)
}

/// The algebra velocity at `y0 exp(theta)`, `dexp^-1` applied (the simulator's `lie_velocity`
/// and `dexpinv_all`).
fn velocity<S: Scalar>(p: &Params<S>, y0: &State<S>, u: &Thrust<S>, th: &[S]) -> Vec<S> {
    let n = y0.q.len();
    let (y, f) = stage(y0, th);
    let acc = model::forward_dynamics(p, &y, u);
    let mut k = Vec::with_capacity(12 + 6 * n);
    k.extend(y.v);
    k.extend(acc.xdd);
    k.extend(dexpinv(v3(th, 6), f[0][2], y.omega_body));
    k.extend(acc.omega_dot_body);
    for i in 0..n {
        let (w, [a, b, c]) = (v3(th, 12 + 6 * i), f[1 + i]);
        k.extend(dexpinv(w, c, la::add(y0.omega[i], v3(th, 15 + 6 * i))));
        let back = rotate(w, -a, b, acc.omega_dot[i]);
        let q0 = y0.q[i];
        k.extend(la::sub(back, la::scale(la::dot(q0, back), q0)));
    }
    k
}

/// One classical RK4 step in the algebra: `theta = h (k1 + 2 k2 + 2 k3 + k4) / 6` with
/// `k_j` the velocity at `y0 exp(h a_j k_(j-1))`, `a = (0, 1/2, 1/2, 1)`.
pub(crate) fn rkmk4<S: Scalar>(p: &Params<S>, y0: &State<S>, u: &Thrust<S>, h: S) -> State<S> {
    let dim = 12 + 6 * y0.q.len();
    let scaled = |c: S, k: &[S]| -> Vec<S> { k.iter().map(|&x| c * x).collect() };
    let half = S::from_f64(0.5) * h;
    let k1 = velocity(p, y0, u, &vec![S::zero(); dim]);
    let k2 = velocity(p, y0, u, &scaled(half, &k1));
    let k3 = velocity(p, y0, u, &scaled(half, &k2));
    let k4 = velocity(p, y0, u, &scaled(h, &k3));
    let sixth = h * S::from_f64(1.0 / 6.0);
    let th: Vec<S> = (0..dim)
        .map(|j| sixth * ((k1[j] + k4[j]) + S::from_f64(2.0) * (k2[j] + k3[j])))
        .collect();
    stage(y0, &th).0
}

fn body<S: Scalar>(c: &Ctx<S>) -> Result<Values<S>, DeclarationError> {
    let next = rkmk4(c.params(), c.state()?, c.input()?, c.real("dt")?);
    c.values().set_state("state", &next)
}

/// The declaration of `Model::step` and its Jacobian.
pub fn declaration() -> Declaration {
    Declaration::new(
        "step",
        "One step of size `dt` under the held input `u` from state `s`: the simulator's\n\
         RKMK4 (fourth order, on the manifold: `R` stays a rotation, `|q_i| = 1` and\n\
         `q_i . omega_i = 0` to rounding), written without link frames (docs/generator.md).",
    )
    .input(Input::State)
    .input(Input::Input)
    .input(Input::real(
        "dt",
        "The step (s), positive, with `dt |Omega|` and `dt |omega_i|` below `pi`.",
        (1e-3, 2e-2),
    ))
    .output("state", Shape::State, "The state at `t + dt`.")
    .jacobian(JacobianForm::Directional)
    .body(body)
}
