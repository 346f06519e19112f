//! Reference implementation of the geometric controller (Section IV), independent of the
//! generator: the printed formulas with the sign corrections of docs/paper-notes.md, and the
//! feed-forward `Omega_c`, `Omega_c_dot` obtained numerically, by differentiating `R_c` along a
//! short, accurate integration of the closed-loop reference dynamics.

use nalgebra::{Matrix3, Vector3};

use crate::chart::{hat, log_so3, vee};
use crate::dense;
use crate::model::{Input, Params, State};

/// Controller gains (the paper's `k_x`, `k_v`, `k_q_i`, `k_omega_i`, `k_R/eps^2`, `k_Omega/eps`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Gains {
    /// Position gain.
    pub k_x: f64,
    /// Velocity gain.
    pub k_v: f64,
    /// Link direction gains, one per link.
    pub k_q: Vec<f64>,
    /// Link rate gains, one per link.
    pub k_omega: Vec<f64>,
    /// Attitude gain `k_R / eps^2`.
    #[serde(rename = "k_R_over_eps2")]
    pub k_r: f64,
    /// Body-rate gain `k_Omega / eps`.
    #[serde(rename = "k_Omega_over_eps")]
    pub k_big_omega: f64,
}

impl Gains {
    /// The gains of the paper's numerical example (Section V, `n = 5`).
    pub fn paper_example() -> Gains {
        Gains {
            k_x: 12.8,
            k_v: 4.22,
            k_q: vec![11.01, 6.67, 1.97, 0.41, 0.069],
            k_omega: vec![0.93, 0.24, 0.032, 0.030, 0.025],
            k_r: 0.65,
            k_big_omega: 0.11,
        }
    }

    /// The flat layout of the generated crate: `[k_x, k_v, k_q.., k_omega.., k_R/eps^2, k_Omega/eps]`.
    pub fn flat(&self) -> Vec<f64> {
        let mut v = vec![self.k_x, self.k_v];
        v.extend(&self.k_q);
        v.extend(&self.k_omega);
        v.extend([self.k_r, self.k_big_omega]);
        v
    }
}

/// How the link feedback of eq. (delu) pushes (docs/paper-notes.md derives the choice).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LinkFeedback {
    /// As printed: `-k_q I_3x2 C^T (e3 x q_i) - k_omega I_3x2 C^T omega_i`.
    AsPrinted,
    /// Along the horizontal deflection: `+k_q C C^T q_i + k_omega C C^T q_i_dot` (adopted).
    #[default]
    Deflection,
}

/// Why no command could be formed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// `|A|` is (nearly) zero: no thrust direction.
    #[error("the ideal force A vanishes (|A| = {0:e}): no thrust direction")]
    ThrustDegenerate(f64),
    /// `b1d` is (nearly) parallel to `b3c`: no heading.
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
        du += match form {
            LinkFeedback::AsPrinted => {
                -gains.k_q[i] * horizontal(e3.cross(&q)) - gains.k_omega[i] * horizontal(w)
            }
            LinkFeedback::Deflection => {
                gains.k_q[i] * horizontal(q) + gains.k_omega[i] * horizontal(w.cross(&q))
            }
        };
    }
    -m00 * p.g * e3 + du
}

/// `R_c = [-hat(b3c)^2 b1d / |.|, hat(b3c) b1d / |.|, b3c]` with `b3c = -A / |A|`, as printed.
pub fn commanded_attitude(
    a: &Vector3<f64>,
    b1d: &Vector3<f64>,
    a_min: f64,
) -> Result<Matrix3<f64>, ControlError> {
    if a.norm() <= a_min {
        return Err(ControlError::ThrustDegenerate(a.norm()));
    }
    let b3 = -a / a.norm();
    let h = hat(&b3);
    let b2 = h * b1d;
    if b2.norm() <= 1e-6 {
        return Err(ControlError::HeadingDegenerate(b2.norm()));
    }
    let b1 = -(h * h) * b1d;
    Ok(Matrix3::from_columns(&[b1 / b1.norm(), b2 / b2.norm(), b3]))
}

/// The moment of eq. (Mi) with its attitude errors `(M, e_R, e_Omega)`.
pub fn moment(
    j: &Matrix3<f64>,
    gains: &Gains,
    r: &Matrix3<f64>,
    r_c: &Matrix3<f64>,
    w: &Vector3<f64>,
    w_c: &Vector3<f64>,
    w_c_dot: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let e_r = 0.5 * vee(&(r_c.transpose() * r - r.transpose() * r_c));
    let rt_rc = r.transpose() * r_c;
    let e_w = w - rt_rc * w_c;
    let m = -gains.k_r * e_r - gains.k_big_omega * e_w + w.cross(&(j * w))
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
    let add = |s: &State, h: f64, d: &State| State {
        x: s.x + d.x * h,
        v: s.v + d.v * h,
        r: s.r + d.r * h,
        omega_body: s.omega_body,
        q: s.q.iter().zip(&d.q).map(|(a, b)| a + b * h).collect(),
        omega: s
            .omega
            .iter()
            .zip(&d.omega)
            .map(|(a, b)| a + b * h)
            .collect(),
    };
    let k1 = rate(s)?;
    let k2 = rate(&add(s, dt / 2.0, &k1))?;
    let k3 = rate(&add(s, dt / 2.0, &k2))?;
    let k4 = rate(&add(s, dt, &k3))?;
    let mut out = add(s, dt / 6.0, &k1);
    out = add(&out, dt / 3.0, &k2);
    out = add(&out, dt / 3.0, &k3);
    Ok(add(&out, dt / 6.0, &k4))
}

/// Step of the feed-forward differentiation; `R_c` moves at up to ~1e3 rad/s^3 in the paper's
/// example, so the step is small and the stencils fourth order.
pub const FEED_FORWARD_STEP: f64 = 2.5e-4;

/// The reference controller. `Omega_c` and `Omega_c_dot` are the first two derivatives of
/// `log(R_c(0)^T R_c(t))` along the closed-loop flow, by fourth-order central differences.
pub fn control(
    p: &Params,
    gains: &Gains,
    x_d: &Vector3<f64>,
    b1d: &Vector3<f64>,
    s: &State,
    form: LinkFeedback,
) -> Result<Command, ControlError> {
    let m00 = p.m + p.mi.iter().sum::<f64>();
    let a_min = 1e-6 * m00 * p.g;
    let a = ideal_force(p, gains, x_d, s, form);
    let r_c = commanded_attitude(&a, b1d, a_min)?;
    let h = FEED_FORWARD_STEP;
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
    let (p1, m1, p2, m2) = (log_at(h)?, log_at(-h)?, log_at(2.0 * h)?, log_at(-2.0 * h)?);
    let omega_c = (8.0 * (p1 - m1) - (p2 - m2)) / (12.0 * h);
    let omega_c_dot = (16.0 * (p1 + m1) - (p2 + m2)) / (12.0 * h * h);
    let (moment, e_r, e_omega) = moment(
        &p.j,
        gains,
        &s.r,
        &r_c,
        &s.omega_body,
        &omega_c,
        &omega_c_dot,
    );
    let f = -a.dot(&(s.r * Vector3::z()));
    Ok(Command {
        f,
        moment,
        a,
        r_c,
        omega_c,
        omega_c_dot,
        e_r,
        e_omega,
    })
}
