//! Classical RK4 on the ambient coordinates `(x, v, R, Omega, q_i, omega_i)`: the short, accurate
//! integrations that the checks and the reference controller's feed-forward differentiation use
//! (the structure-preserving integrator for long runs is the simulator's).

use crate::model::State;

/// `s + h d`, component-wise on the ambient coordinates.
pub fn axpy(s: &State, h: f64, d: &State) -> State {
    State {
        x: s.x + d.x * h,
        v: s.v + d.v * h,
        r: s.r + d.r * h,
        omega_body: s.omega_body + d.omega_body * h,
        q: s.q.iter().zip(&d.q).map(|(a, b)| a + b * h).collect(),
        omega: s
            .omega
            .iter()
            .zip(&d.omega)
            .map(|(a, b)| a + b * h)
            .collect(),
    }
}

/// One classical RK4 step of `s' = rate(s)`.
pub fn rk4_step<E>(
    rate: impl Fn(&State) -> Result<State, E>,
    s: &State,
    dt: f64,
) -> Result<State, E> {
    rk4_step_at(|_, x| rate(x), 0.0, s, dt)
}

/// One classical RK4 step of the time-dependent `s' = rate(t, s)` from time `t` (an input or
/// a reference that moves with time: the tracking checks, the flat round trip).
pub fn rk4_step_at<E>(
    rate: impl Fn(f64, &State) -> Result<State, E>,
    t: f64,
    s: &State,
    dt: f64,
) -> Result<State, E> {
    let k1 = rate(t, s)?;
    let k2 = rate(t + dt / 2.0, &axpy(s, dt / 2.0, &k1))?;
    let k3 = rate(t + dt / 2.0, &axpy(s, dt / 2.0, &k2))?;
    let k4 = rate(t + dt, &axpy(s, dt, &k3))?;
    let mut out = axpy(s, dt / 6.0, &k1);
    out = axpy(&out, dt / 3.0, &k2);
    out = axpy(&out, dt / 3.0, &k3);
    Ok(axpy(&out, dt / 6.0, &k4))
}
