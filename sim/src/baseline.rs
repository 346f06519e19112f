//! The payload-blind baseline of the experiment's Case I: the geometric tracking controller on
//! SE(3) of the paper's ref. \[LeeLeoPICDC10\] for a single rigid body of the **total** mass
//! `M00 = m + sum m_i`, fed the quadrotor's own position and velocity. It knows nothing of the
//! cable.
//!
//! With `e3` down (the paper's convention) and a fixed set point `x_d`:
//! `A = -k_x e_x - k_v e_v - M00 g e3`, `b3c = -A / |A|`, `f = -A . R e3`, `R_c` from `b3c` and
//! `b1d` as in Section IV, and the moment of eq. (Mi) with the exact `Omega_c`, `Omega_c_dot` of
//! the controller's **own** model `M00 x_dd = M00 g e3 - f R e3` (as in FDCL's implementations):
//!
//! - `e_a = g e3 - (f / M00) R e3` (model acceleration), `A_dot = -k_x e_v - k_v e_a`;
//! - `f_dot = -(A_dot . R e3 + A . R hat(Omega) e3)`,
//!   `e_j = -(f_dot R e3 + f R hat(Omega) e3) / M00` (model jerk), `A_ddot = -k_x e_a - k_v e_j`;
//! - `b3c`, `b2c = b3c x b1d / |.|`, `b1c = b2c x b3c` and their first two derivatives by the
//!   unit-vector rule, `Omega_c = vee(R_c^T R_c_dot)`, `Omega_c_dot = vee(R_c^T R_c_ddot)`
//!   (the skew part: `R_c^T R_c_ddot = hat(Omega_c_dot) + hat(Omega_c)^2`).
//!
//! The singular cases fall back exactly as the generated controller does: when `|A|` is below
//! `1e-6 M00 g` or `|b3c x b1d|` below `1e-6`, `R_c = R` and `Omega_c = Omega_c_dot = 0`.

use nalgebra::{Matrix3, Vector3};
use quadcable_verify::chart::vee;
use quadcable_verify::control::moment;
use quadcable_verify::linear::{AttitudeGains, Gains};
use quadcable_verify::{Params, State};

use crate::command::{Command, CommandStatus};

/// Ratio `|A| / (M00 g)` below which the thrust direction is undefined (as in the generated code).
pub const MIN_THRUST_RATIO: f64 = 1e-6;
/// `|b3c x b1d| / |b1d|` below which the heading is undefined (as in the generated code).
pub const MIN_HEADING_SINE: f64 = 1e-6;

/// A unit vector `a / |a|` and its first two time derivatives from those of `a`.
fn unit_derivatives(
    a: &Vector3<f64>,
    a_dot: &Vector3<f64>,
    a_ddot: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let n = a.norm();
    let u = a / n;
    let n_dot = u.dot(a_dot);
    let u_dot = (a_dot - u * n_dot) / n;
    let n_ddot = u_dot.dot(a_dot) + u.dot(a_ddot);
    let u_ddot = (a_ddot - 2.0 * u_dot * n_dot - u * n_ddot) / n;
    (u, u_dot, u_ddot)
}

/// The baseline command at state `s` (`b1d` unit; `gains.k_q`, `gains.k_omega` are ignored).
pub fn control(
    p: &Params,
    gains: &Gains,
    att: &AttitudeGains,
    x_d: &Vector3<f64>,
    b1d: &Vector3<f64>,
    s: &State,
) -> Command {
    let m00 = p.m + p.mi.iter().sum::<f64>();
    let g = p.g;
    let e3 = Vector3::z();
    let e_x = s.x - x_d;
    let e_v = s.v;
    let a = -gains.k_x * e_x - gains.k_v * e_v - m00 * g * e3;
    let b3 = s.r * e3;
    let f = -a.dot(&b3);
    let b3_dot = s.r * s.omega_body.cross(&e3);
    let e_a = g * e3 - (f / m00) * b3;
    let a_dot = -gains.k_x * e_v - gains.k_v * e_a;
    let f_dot = -(a_dot.dot(&b3) + a.dot(&b3_dot));
    let e_j = -(f_dot * b3 + f * b3_dot) / m00;
    let a_ddot = -gains.k_x * e_a - gains.k_v * e_j;

    let fallback = |status: CommandStatus| {
        let zero = Vector3::zeros();
        let (m, e_r, e_omega) = moment(&p.j, att, &s.r, &s.r, &s.omega_body, &zero, &zero);
        Command {
            f,
            moment: m,
            a,
            r_c: s.r,
            omega_c: zero,
            omega_c_dot: zero,
            e_r,
            e_omega,
            status,
        }
    };
    if a.norm() < MIN_THRUST_RATIO * m00 * g || a.norm() == 0.0 {
        return fallback(CommandStatus::ThrustDegenerate);
    }
    let (u, u_dot, u_ddot) = unit_derivatives(&a, &a_dot, &a_ddot);
    let (b3c, b3c_dot, b3c_ddot) = (-u, -u_dot, -u_ddot);
    let c = b3c.cross(b1d);
    if c.norm() < MIN_HEADING_SINE * b1d.norm() || c.norm() == 0.0 {
        return fallback(CommandStatus::HeadingDegenerate);
    }
    let (b2c, b2c_dot, b2c_ddot) = unit_derivatives(&c, &b3c_dot.cross(b1d), &b3c_ddot.cross(b1d));
    let b1c = b2c.cross(&b3c);
    let b1c_dot = b2c_dot.cross(&b3c) + b2c.cross(&b3c_dot);
    let b1c_ddot = b2c_ddot.cross(&b3c) + 2.0 * b2c_dot.cross(&b3c_dot) + b2c.cross(&b3c_ddot);
    let r_c = Matrix3::from_columns(&[b1c, b2c, b3c]);
    let r_c_dot = Matrix3::from_columns(&[b1c_dot, b2c_dot, b3c_dot]);
    let r_c_ddot = Matrix3::from_columns(&[b1c_ddot, b2c_ddot, b3c_ddot]);
    let omega_c = vee(&(r_c.transpose() * r_c_dot));
    let omega_c_dot = vee(&(r_c.transpose() * r_c_ddot));
    let (m, e_r, e_omega) = moment(&p.j, att, &s.r, &r_c, &s.omega_body, &omega_c, &omega_c_dot);
    Command {
        f,
        moment: m,
        a,
        r_c,
        omega_c,
        omega_c_dot,
        e_r,
        e_omega,
        status: CommandStatus::Ok,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use quadcable_verify::chart::{exp_so3, hat, log_so3};

    fn params() -> Params {
        Params {
            m: 0.755,
            j: Matrix3::from_diagonal(&Vector3::new(0.0084, 0.0084, 0.0159)),
            g: 9.81,
            mi: vec![0.036],
            li: vec![0.5],
        }
    }

    fn gains() -> Gains {
        Gains {
            k_x: 10.0,
            k_v: 7.6,
            k_q: vec![0.0],
            k_omega: vec![0.0],
        }
    }

    const ATT: AttitudeGains = AttitudeGains {
        k_r_over_eps2: 0.98,
        k_omega_over_eps: 0.166,
    };

    /// Along the flow of the baseline's own rigid-body model, `Omega_c` and `Omega_c_dot` are the
    /// derivatives of `log(R_c(0)^T R_c(t))` (fourth-order central differences).
    #[test]
    fn feed_forward_is_exact_for_its_own_model() {
        let p = params();
        let g = gains();
        let x_d = Vector3::zeros();
        let b1d = Vector3::x();
        let m00 = p.m + p.mi[0];
        let j_inv = p.j.try_inverse().unwrap_or_else(Matrix3::identity);
        let mut s = State {
            x: Vector3::new(0.3, -0.2, 0.1),
            v: Vector3::new(0.2, 0.4, -0.1),
            r: exp_so3(&Vector3::new(0.1, -0.2, 0.3)),
            omega_body: Vector3::new(0.3, 0.1, -0.2),
            q: vec![Vector3::z()],
            omega: vec![Vector3::zeros()],
        };
        // Rigid-body model flow under the baseline's own command (RK4, ambient, small steps).
        let flow = |s0: &State, t: f64| -> State {
            let steps = 64;
            let h = t / steps as f64;
            let mut s = s0.clone();
            let rate = |s: &State| {
                let c = control(&p, &g, &ATT, &x_d, &b1d, s);
                let xdd = p.g * Vector3::z() - c.f / m00 * (s.r * Vector3::z());
                let wd = j_inv * (c.moment - s.omega_body.cross(&(p.j * s.omega_body)));
                (s.v, xdd, s.r * hat(&s.omega_body), wd)
            };
            let add = |s: &State,
                       k: &(Vector3<f64>, Vector3<f64>, Matrix3<f64>, Vector3<f64>),
                       h: f64| {
                let mut o = s.clone();
                o.x += k.0 * h;
                o.v += k.1 * h;
                o.r += k.2 * h;
                o.omega_body += k.3 * h;
                o
            };
            for _ in 0..steps {
                let k1 = rate(&s);
                let k2 = rate(&add(&s, &k1, h / 2.0));
                let k3 = rate(&add(&s, &k2, h / 2.0));
                let k4 = rate(&add(&s, &k3, h));
                let mut o = add(&s, &k1, h / 6.0);
                o = add(&o, &k2, h / 3.0);
                o = add(&o, &k3, h / 3.0);
                s = add(&o, &k4, h / 6.0);
            }
            s
        };
        s = flow(&s, 0.05);
        let c0 = control(&p, &g, &ATT, &x_d, &b1d, &s);
        let h = 1e-3;
        let at = |t: f64| {
            log_so3(&(c0.r_c.transpose() * control(&p, &g, &ATT, &x_d, &b1d, &flow(&s, t)).r_c))
        };
        let (p1, m1, p2, m2) = (at(h), at(-h), at(2.0 * h), at(-2.0 * h));
        let d1 = (8.0 * (p1 - m1) - (p2 - m2)) / (12.0 * h);
        let d2 = (16.0 * (p1 + m1) - (p2 + m2)) / (12.0 * h * h);
        assert!((d1 - c0.omega_c).norm() < 1e-7, "{d1} vs {}", c0.omega_c);
        assert!(
            (d2 - c0.omega_c_dot).norm() < 1e-5,
            "{d2} vs {}",
            c0.omega_c_dot
        );
        assert_eq!(c0.status, CommandStatus::Ok);
    }

    #[test]
    fn hover_needs_the_total_weight() {
        let p = params();
        let s = State {
            x: Vector3::zeros(),
            v: Vector3::zeros(),
            r: Matrix3::identity(),
            omega_body: Vector3::zeros(),
            q: vec![Vector3::z()],
            omega: vec![Vector3::zeros()],
        };
        let c = control(&p, &gains(), &ATT, &Vector3::zeros(), &Vector3::x(), &s);
        assert!((c.f - 0.791 * 9.81).abs() < 1e-12);
        assert!(c.moment.norm() < 1e-12 && c.omega_c.norm() < 1e-12);
    }
}
