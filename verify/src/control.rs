//! Reference implementation of the geometric controller (Section IV), independent of the
//! generator: the printed formulas with the sign corrections of docs/paper-notes.md, and the
//! feed-forward `Omega_c`, `Omega_c_dot` obtained numerically, by differentiating `R_c` along a
//! short, accurate integration of the closed-loop reference dynamics.

use nalgebra::{Matrix3, Vector3};

use crate::chart::{hat, log_so3, vee};
use crate::dense;
use crate::linear::feedback::{AttitudeGains, Gains, LinkFeedback};
use crate::model::{Input, Params, State};

/// The flat gains layout of the generated crate:
/// `[k_x, k_v, k_q.., k_omega.., k_R/eps^2, k_Omega/eps]`.
pub fn flat_gains(gains: &Gains, att: &AttitudeGains) -> Vec<f64> {
    let mut v = vec![gains.k_x, gains.k_v];
    v.extend(&gains.k_q);
    v.extend(&gains.k_omega);
    v.extend([att.k_r_over_eps2, att.k_omega_over_eps]);
    v
}

/// Why no command could be formed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// `|A|` is (nearly) zero: no thrust direction.
    #[error("the ideal force A vanishes (|A| = {0:e}): no thrust direction")]
    ThrustDegenerate(f64),
    /// `b1d` is (nearly) parallel to `b3c`, or zero: no heading.
    #[error("b1d is parallel to b3c (|b3c x b1d| = {0:e}): no heading")]
    HeadingDegenerate(f64),
    /// The reference dynamics failed along the feed-forward integration.
    #[error("the reference dynamics failed: {0}")]
    Model(String),
}

/// Reference controller outputs.
#[derive(Clone, Debug, PartialEq)]
pub struct Command {
    /// Thrust `f = -A . R e3`, eq. (fi).
    pub f: f64,
    /// Moment, eq. (Mi).
    pub moment: Vector3<f64>,
    /// Ideal force `A`.
    pub a: Vector3<f64>,
    /// Commanded attitude.
    pub r_c: Matrix3<f64>,
    /// `Omega_c`, by differentiation along the flow.
    pub omega_c: Vector3<f64>,
    /// `Omega_c_dot`, likewise.
    pub omega_c_dot: Vector3<f64>,
    /// Error estimates of `(Omega_c, Omega_c_dot)`: the change from step `h` to `h / 2`.
    pub feed_forward_error: (f64, f64),
    /// Attitude error.
    pub e_r: Vector3<f64>,
    /// Angular velocity error.
    pub e_omega: Vector3<f64>,
}

fn horizontal(v: Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.x, v.y, 0.0)
}

/// The ideal force `A = -M00 g e3 + du`, eq. (A) with the sign of `M00 g e3` corrected.
pub fn ideal_force(
    p: &Params,
    gains: &Gains,
    x_d: &Vector3<f64>,
    s: &State,
    form: LinkFeedback,
) -> Vector3<f64> {
    let m00 = p.m + p.mi.iter().sum::<f64>();
    let e3 = Vector3::z();
    let mut du = -gains.k_x * (s.x - x_d) - gains.k_v * s.v;
    for i in 0..s.q.len() {
        let (q, w) = (s.q[i], s.omega[i]);
        // Rotation axis e3 x q_i (as printed) or horizontal displacement of q_i, and their rates.
        let (axis, axis_rate) = (horizontal(e3.cross(&q)), horizontal(w));
        let (disp, disp_rate) = (horizontal(q), horizontal(w.cross(&q)));
        du += match form {
            LinkFeedback::AsPrinted => -gains.k_q[i] * axis - gains.k_omega[i] * axis_rate,
            LinkFeedback::AsPrintedNegated => gains.k_q[i] * axis + gains.k_omega[i] * axis_rate,
            LinkFeedback::DisplacementOppose => -gains.k_q[i] * disp - gains.k_omega[i] * disp_rate,
            LinkFeedback::DisplacementFollow => gains.k_q[i] * disp + gains.k_omega[i] * disp_rate,
        };
    }
    -m00 * p.g * e3 + du
}

/// Relative floor of the degeneracies of the commanded attitude: `|A| < 1e-6 M00 g` and
/// `|b3c x b1d| < 1e-6 |b1d|` (a zero norm whatever the floor), the flat map's convention.
pub const DEGENERACY: f64 = 1e-6;

/// `R_c = [-hat(b3c)^2 b1d / |.|, hat(b3c) b1d / |.|, b3c]` with `b3c = -A / |A|`, as printed;
/// refused when `|A| < a_min` or `|b3c x b1d| < DEGENERACY |b1d|` (or either is zero).
pub fn commanded_attitude(
    a: &Vector3<f64>,
    b1d: &Vector3<f64>,
    a_min: f64,
) -> Result<Matrix3<f64>, ControlError> {
    if a.norm() < a_min || a.norm() == 0.0 {
        return Err(ControlError::ThrustDegenerate(a.norm()));
    }
    let b3 = -a / a.norm();
    let h = hat(&b3);
    let b2 = h * b1d;
    if b2.norm() < DEGENERACY * b1d.norm() || b2.norm() == 0.0 {
        return Err(ControlError::HeadingDegenerate(b2.norm()));
    }
    let b1 = -(h * h) * b1d;
    Ok(Matrix3::from_columns(&[b1 / b1.norm(), b2 / b2.norm(), b3]))
}

/// The moment of eq. (Mi) with its attitude errors `(M, e_R, e_Omega)`.
pub fn moment(
    j: &Matrix3<f64>,
    att: &AttitudeGains,
    r: &Matrix3<f64>,
    r_c: &Matrix3<f64>,
    w: &Vector3<f64>,
    w_c: &Vector3<f64>,
    w_c_dot: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let e_r = 0.5 * vee(&(r_c.transpose() * r - r.transpose() * r_c));
    let rt_rc = r.transpose() * r_c;
    let e_w = w - rt_rc * w_c;
    let m = -att.k_r_over_eps2 * e_r - att.k_omega_over_eps * e_w + w.cross(&(j * w))
        - j * (hat(w) * rt_rc * w_c - rt_rc * w_c_dot);
    (m, e_r, e_w)
}

/// One RK4 step of the closed-loop reference dynamics on the ambient coordinates, thrust from the
/// controller and zero moment (the moment does not reach `A` or `R_c` to second order).
fn flow_step(
    p: &Params,
    gains: &Gains,
    x_d: &Vector3<f64>,
    form: LinkFeedback,
    s: &State,
    dt: f64,
) -> Result<State, ControlError> {
    let rate = |s: &State| -> Result<State, ControlError> {
        let a = ideal_force(p, gains, x_d, s, form);
        let f = -a.dot(&(s.r * Vector3::z()));
        let u = Input {
            f,
            m: Vector3::zeros(),
        };
        let acc =
            dense::forward_dynamics(p, s, &u).map_err(|e| ControlError::Model(e.to_string()))?;
        Ok(State {
            x: s.v,
            v: acc.xdd,
            r: s.r * hat(&s.omega_body),
            omega_body: Vector3::zeros(),
            q: s.q.iter().zip(&s.omega).map(|(q, w)| w.cross(q)).collect(),
            omega: acc.omega_dot,
        })
    };
    crate::ambient::rk4_step(rate, s, dt)
}

/// Largest step of the feed-forward differentiation; `R_c` moves at up to ~1e3 rad/s^3 in the
/// paper's example, so the step is small and the stencils fourth order.
pub const FEED_FORWARD_STEP: f64 = 2.5e-4;

/// The reference controller. `Omega_c` and `Omega_c_dot` are the first two derivatives of
/// `log(R_c(0)^T R_c(t))` along the closed-loop flow, by fourth-order central differences.
#[allow(clippy::too_many_arguments)]
pub fn control(
    p: &Params,
    gains: &Gains,
    att: &AttitudeGains,
    x_d: &Vector3<f64>,
    b1d: &Vector3<f64>,
    s: &State,
    form: LinkFeedback,
) -> Result<Command, ControlError> {
    let m00 = p.m + p.mi.iter().sum::<f64>();
    let a_min = DEGENERACY * m00 * p.g;
    let a = ideal_force(p, gains, x_d, s, form);
    let r_c = commanded_attitude(&a, b1d, a_min)?;
    let log_at = |t: f64| -> Result<Vector3<f64>, ControlError> {
        let steps = 4;
        let mut x = s.clone();
        for _ in 0..steps {
            x = flow_step(p, gains, x_d, form, &x, t / steps as f64)?;
        }
        let a_t = ideal_force(p, gains, x_d, &x, form);
        let rc_t = commanded_attitude(&a_t, b1d, a_min)?;
        Ok(log_so3(&(r_c.transpose() * rc_t)))
    };
    let d1 = |p1: Vector3<f64>, m1: Vector3<f64>, p2: Vector3<f64>, m2: Vector3<f64>, h: f64| {
        (8.0 * (p1 - m1) - (p2 - m2)) / (12.0 * h)
    };
    let d2 = |p1: Vector3<f64>, m1: Vector3<f64>, p2: Vector3<f64>, m2: Vector3<f64>, h: f64| {
        (16.0 * (p1 + m1) - (p2 + m2)) / (12.0 * h * h)
    };
    // Fourth-order stencils at steps h and h/2; their difference estimates the error. The step
    // shrinks until R_c turns by at most ~0.005 rad over it (fast commands need small steps).
    let derivatives = |h: f64| -> Result<_, ControlError> {
        let (ph, mh) = (log_at(h / 2.0)?, log_at(-h / 2.0)?);
        let (p1, m1, p2, m2) = (log_at(h)?, log_at(-h)?, log_at(2.0 * h)?, log_at(-2.0 * h)?);
        let w = d1(ph, mh, p1, m1, h / 2.0);
        let wd = d2(ph, mh, p1, m1, h / 2.0);
        let err = (
            (d1(p1, m1, p2, m2, h) - w).norm(),
            (d2(p1, m1, p2, m2, h) - wd).norm(),
        );
        Ok((w, wd, err))
    };
    let mut h = FEED_FORWARD_STEP;
    let (mut omega_c, mut omega_c_dot, mut feed_forward_error) = derivatives(h)?;
    for _ in 0..3 {
        let rate = omega_c.norm() + omega_c_dot.norm().sqrt();
        if rate * h <= 5e-3 {
            break;
        }
        h = 5e-3 / rate;
        (omega_c, omega_c_dot, feed_forward_error) = derivatives(h)?;
    }
    let (moment, e_r, e_omega) =
        moment(&p.j, att, &s.r, &r_c, &s.omega_body, &omega_c, &omega_c_dot);
    let f = -a.dot(&(s.r * Vector3::z()));
    Ok(Command {
        f,
        moment,
        a,
        r_c,
        omega_c,
        omega_c_dot,
        feed_forward_error,
        e_r,
        e_omega,
    })
}
