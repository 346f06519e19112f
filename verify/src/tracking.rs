//! Reference implementation of the payload-tracking controller, written from its documented law
//! (docs/paper-notes.md, "Which tracking controller, and why"; docs/generator.md, "The tracking
//! controller"), independent of the generator:
//!
//! - eq. (A) about the flat map's reference, `A = A_d - k_x e_x - k_v e_v + sum_i [k_q_i P (q_i -
//!   q_id) + k_omega_i P (omega_i x q_i - q_id')]`, `P = I - e3 e3^T`, `f = -A . R e3`;
//! - `R_c` from `b3c = -A / |A|` and the heading ([`crate::control::commanded_attitude`]);
//! - the first derivatives in closed form: `A_dot` from the reference dynamics
//!   ([`dense::forward_dynamics`], eq. (ELwm)) under the thrust `f` and the reference's own rates,
//!   `Omega_c = vee(R_c^T R_c')` from `A`, `A_dot`, `b1d`, `b1d'` by differentiating the
//!   normalizations;
//! - the second derivatives `A_ddot`, `Omega_c_dot` by Richardson central differences
//!   ([`numdiff::try_jacobian_vec`]) of `(A_dot, Omega_c)` along the closed-loop flow (ambient RK4
//!   of the reference dynamics under `f`, zero moment: the moment reaches neither) with the
//!   reference advanced by its Taylor polynomial, which carries every derivative they need;
//! - eq. (Mi) ([`crate::control::moment`]).
//!
//! The numerical derivatives come with their error estimates; nothing here is transcribed from
//! `quadcable-codegen`, whose derivatives are exact Lie derivatives of traced expressions.

use nalgebra::{Matrix3, Vector3};

use crate::chart::{vee, ChartError};
use crate::control::{commanded_attitude, moment, ControlError, DEGENERACY};
use crate::dense;
use crate::flat::Reference;
use crate::linear::feedback::{AttitudeGains, Gains};
use crate::model::{Input, Params, State};
use crate::numdiff::{self, Options};

/// The reference controller's outputs (those of the generated `Control`), with the error
/// estimates of its two numerical derivatives.
#[derive(Clone, Debug, PartialEq)]
pub struct TrackCommand {
    /// Thrust `f = -A . R e3`.
    pub f: f64,
    /// Moment, eq. (Mi).
    pub moment: Vector3<f64>,
    /// Ideal force `A`, eq. (A) about the reference.
    pub a: Vector3<f64>,
    /// `A_dot`, in closed form.
    pub a_dot: Vector3<f64>,
    /// `A_ddot`, numerical.
    pub a_ddot: Vector3<f64>,
    /// Commanded attitude `R_c`.
    pub r_c: Matrix3<f64>,
    /// `Omega_c = vee(R_c^T R_c')`, in closed form.
    pub omega_c: Vector3<f64>,
    /// `Omega_c_dot`, numerical.
    pub omega_c_dot: Vector3<f64>,
    /// Attitude error.
    pub e_r: Vector3<f64>,
    /// Angular velocity error.
    pub e_omega: Vector3<f64>,
    /// Estimated absolute errors of `A_ddot` and `Omega_c_dot`, per component.
    pub estimate: (Vector3<f64>, Vector3<f64>),
}

fn horizontal(v: Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.x, v.y, 0.0)
}

/// The ideal force of eq. (A) about the reference `r` at state `s`.
pub fn tracking_force(gains: &Gains, r: &Reference, s: &State) -> Vector3<f64> {
    let mut a = r.a[0] - gains.k_x * (s.x - r.x[0]) - gains.k_v * (s.v - r.x[1]);
    for (i, (q, w)) in s.q.iter().zip(&s.omega).enumerate() {
        let qr = &r.q[i];
        a += gains.k_q[i] * horizontal(q - qr[0])
            + gains.k_omega[i] * horizontal(w.cross(q) - qr[1]);
    }
    a
}

/// The reference advanced by `tau` along its Taylor polynomial: `x^(k)(tau) = sum_j x^(k+j)
/// tau^j / j!` over the derivatives it carries (`x_0`, `q_i` to order 3, `A` and `b1d` to 2).
pub fn advanced(r: &Reference, tau: f64) -> Reference {
    fn shift<const N: usize>(jet: &[Vector3<f64>; N], tau: f64) -> [Vector3<f64>; N] {
        std::array::from_fn(|k| {
            let (mut sum, mut c) = (Vector3::zeros(), 1.0);
            for (j, d) in jet[k..].iter().enumerate() {
                sum += d * c;
                c *= tau / (j + 1) as f64;
            }
            sum
        })
    }
    Reference {
        x: shift(&r.x, tau),
        q: r.q.iter().map(|q| shift(q, tau)).collect(),
        a: shift(&r.a, tau),
        b1d: shift(&r.b1d, tau),
    }
}

/// The unit vector `v / |v|` and its derivative from `v` and `v'`.
fn unit_rate(v: &Vector3<f64>, v_dot: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let u = v / v.norm();
    (u, (v_dot - u * u.dot(v_dot)) / v.norm())
}

/// What the first-order part gives at one state: `A`, `A_dot`, `f`, `R_c`, `Omega_c`.
struct First {
    a: Vector3<f64>,
    a_dot: Vector3<f64>,
    f: f64,
    r_c: Matrix3<f64>,
    omega_c: Vector3<f64>,
}

/// `A`, `f`, `A_dot` (the reference dynamics under `f` and zero moment, and the reference's
/// rates), `R_c` and `Omega_c` (the derivative of `R_c = [b2 x b3, b2, b3]`, `b3 = -A / |A|`,
/// `b2 = b3 x b1d / |b3 x b1d|`).
fn first(p: &Params, gains: &Gains, r: &Reference, s: &State) -> Result<First, ControlError> {
    let a = tracking_force(gains, r, s);
    let f = -a.dot(&(s.r * Vector3::z()));
    let u = Input {
        f,
        m: Vector3::zeros(),
    };
    let acc = dense::forward_dynamics(p, s, &u).map_err(|e| ControlError::Model(e.to_string()))?;
    let mut a_dot = r.a[1] - gains.k_x * (s.v - r.x[1]) - gains.k_v * (acc.xdd - r.x[2]);
    for (i, (q, w)) in s.q.iter().zip(&s.omega).enumerate() {
        let qr = &r.q[i];
        let q_dot = w.cross(q);
        a_dot += gains.k_q[i] * horizontal(q_dot - qr[1])
            + gains.k_omega[i] * horizontal(acc.qdd[i] - qr[2]);
    }
    let m00 = p.m + p.mi.iter().sum::<f64>();
    let r_c = commanded_attitude(&a, &r.b1d[0], DEGENERACY * m00 * p.g)?;
    let (u, u_dot) = unit_rate(&a, &a_dot);
    let (b3, b3_dot) = (-u, -u_dot);
    let c = b3.cross(&r.b1d[0]);
    let c_dot = b3_dot.cross(&r.b1d[0]) + b3.cross(&r.b1d[1]);
    let (b2, b2_dot) = unit_rate(&c, &c_dot);
    let b1_dot = b2_dot.cross(&b3) + b2.cross(&b3_dot);
    let r_c_dot = Matrix3::from_columns(&[b1_dot, b2_dot, b3_dot]);
    // R_c^T R_c' is skew to rounding; vee takes its skew part.
    let omega_c = vee(&(r_c.transpose() * r_c_dot));
    Ok(First {
        a,
        a_dot,
        f,
        r_c,
        omega_c,
    })
}

/// The state and the reference after `tau` along the closed-loop flow: two RK4 steps of the
/// reference dynamics under `f = -A . R e3` (zero moment, so `Omega` stays), the reference
/// advanced by [`advanced`].
fn flowed(
    p: &Params,
    gains: &Gains,
    r: &Reference,
    s: &State,
    tau: f64,
) -> Result<(State, Reference), ControlError> {
    let rate = |t: f64, x: &State| -> Result<State, ControlError> {
        let a = tracking_force(gains, &advanced(r, t), x);
        let u = Input {
            f: -a.dot(&(x.r * Vector3::z())),
            m: Vector3::zeros(),
        };
        let acc =
            dense::forward_dynamics(p, x, &u).map_err(|e| ControlError::Model(e.to_string()))?;
        Ok(State {
            x: x.v,
            v: acc.xdd,
            r: x.r * crate::chart::hat(&x.omega_body),
            omega_body: Vector3::zeros(),
            q: x.q.iter().zip(&x.omega).map(|(q, w)| w.cross(q)).collect(),
            omega: acc.omega_dot,
        })
    };
    const STEPS: usize = 2;
    let h = tau / STEPS as f64;
    let mut x = s.clone();
    for k in 0..STEPS {
        x = crate::ambient::rk4_step_at(rate, k as f64 * h, &x, h)?;
    }
    Ok((x, advanced(r, tau)))
}

/// Errors of the numerical second derivatives.
#[derive(Debug)]
enum DiffError {
    Control(ControlError),
    Chart(ChartError),
}

impl From<ChartError> for DiffError {
    fn from(e: ChartError) -> Self {
        DiffError::Chart(e)
    }
}

/// The fastest rate (1/s, at least 1) of the state and the command at `s`: body and link rates,
/// `Omega_c`, `|A_dot| / |A|`, square roots of the link accelerations and of the reference's
/// highest derivatives, the heading's turn, and the cable's own oscillation under its present
/// tensions, `sqrt(|T_i| (1/m_{i-1} + 1/m_i) / l_i)` (`m_0 = m`), which the flow's higher
/// derivatives carry.
fn rate(p: &Params, r: &Reference, s: &State, one: &First) -> Result<f64, ControlError> {
    let u = Input {
        f: one.f,
        m: Vector3::zeros(),
    };
    let acc = dense::forward_dynamics(p, s, &u).map_err(|e| ControlError::Model(e.to_string()))?;
    let an = one.a.norm();
    let mut rate = 1.0f64
        .max(s.omega_body.norm())
        .max(one.omega_c.norm())
        .max(one.a_dot.norm() / an)
        .max((r.a[2].norm() / an).sqrt())
        .max(r.b1d[1].norm() / r.b1d[0].norm())
        .max((r.b1d[2].norm() / r.b1d[0].norm()).sqrt());
    for (w, wd) in s.omega.iter().zip(&acc.omega_dot) {
        rate = rate.max(w.norm()).max(wd.norm().sqrt());
    }
    for (i, t) in acc.tension.iter().enumerate() {
        let inner = if i == 0 { p.m } else { p.mi[i - 1] };
        rate = rate.max((t.abs() * (1.0 / inner + 1.0 / p.mi[i]) / p.li[i]).sqrt());
    }
    for q in &r.q {
        rate = rate.max(q[1].norm()).max(q[3].norm().cbrt());
    }
    Ok(rate)
}

/// The tracking controller at state `s` about the reference `r` (module documentation).
/// Degenerate commands (`|A| < 1e-6 M00 g`, `|b3c x b1d| < 1e-6 |b1d|`, or either zero) are
/// errors, as is a failure of the reference dynamics.
pub fn track(
    p: &Params,
    gains: &Gains,
    att: &AttitudeGains,
    r: &Reference,
    s: &State,
) -> Result<TrackCommand, ControlError> {
    let one = first(p, gains, r, s)?;
    // A step of a thirty-second of the fastest motion, a power of two (Richardson over h, h/2,
    // h/4 leaves an O((h rate)^6) truncation).
    let h = 2f64.powi((0.03125 / rate(p, r, s, &one)?).log2().floor() as i32);
    let g = |tau: &[f64]| -> Result<Vec<f64>, DiffError> {
        let (x, rr) = flowed(p, gains, r, s, tau[0]).map_err(DiffError::Control)?;
        let at = first(p, gains, &rr, &x).map_err(DiffError::Control)?;
        Ok(at.a_dot.iter().chain(at.omega_c.iter()).copied().collect())
    };
    let m00g = (p.m + p.mi.iter().sum::<f64>()) * p.g.max(1.0);
    let opts = Options {
        output_floor: vec![m00g, m00g, m00g, 1.0, 1.0, 1.0],
        ..Options::default()
    };
    let d = numdiff::try_jacobian_vec(g, &[0.0], &[h], &opts).map_err(|e| match e {
        DiffError::Control(c) => c,
        DiffError::Chart(c) => ControlError::Model(c.to_string()),
    })?;
    let col = |m: &nalgebra::DMatrix<f64>, k: usize| {
        Vector3::new(m[(k, 0)], m[(k + 1, 0)], m[(k + 2, 0)])
    };
    let (a_ddot, omega_c_dot) = (col(&d.value, 0), col(&d.value, 3));
    let (m, e_r, e_omega) = moment(
        &p.j,
        att,
        &s.r,
        &one.r_c,
        &s.omega_body,
        &one.omega_c,
        &omega_c_dot,
    );
    Ok(TrackCommand {
        f: one.f,
        moment: m,
        a: one.a,
        a_dot: one.a_dot,
        a_ddot,
        r_c: one.r_c,
        omega_c: one.omega_c,
        omega_c_dot,
        e_r,
        e_omega,
        estimate: (col(&d.error, 0), col(&d.error, 3)),
    })
}
