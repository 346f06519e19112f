//! The Lie-group state of the integrator and its algebra: the configuration
//! `R^3 x R^3 x SO(3) x R^3 x (TS^2)^n` lifted to `R^6 x SO(3) x R^3 x (SO(3) x R^2)^n`.
//!
//! Each link `(q_i, omega_i)` is carried by a frame `Q_i` in `SO(3)` with `Q_i e3 = q_i` and by
//! the two body-frame components `w_i` of its angular velocity: `omega_i = Q_i [w_i; 0]`. The
//! frame turns with the link's own angular velocity, `Q_i_dot = Q_i hat([w_i; 0])`, so
//! `q_i_dot = omega_i x q_i` holds and the frame never spins about `q_i` (its rate has no third
//! component). Then `|q_i| = 1` and `q_i . omega_i = (Q_i e3) . (Q_i [w_i; 0]) = 0` hold to
//! rounding for every state the integrator can reach, because each update is `Q_i exp(hat(theta))`
//! with an exact rotation and `w_i` has no third component to drift.
//!
//! The rate of `w_i` is `w_i_dot = P Q_i^T omega_dot_i` (`P` keeps the first two components): with
//! `omega_i = Q_i w~_i`, `omega_dot_i = Q_i hat(w~_i) w~_i + Q_i w~_i_dot = Q_i w~_i_dot`, and the
//! dropped third component is `q_i . omega_dot_i = 0` for the exact dynamics.

use nalgebra::{Matrix3, Vector2, Vector3};
use quadcable_verify::chart::{exp_so3, tangent_basis};
use quadcable_verify::State;

/// A point of the lifted state space (the integrator's group).
#[derive(Clone, Debug, PartialEq)]
pub struct LieState {
    /// Quadrotor position `x`.
    pub x: Vector3<f64>,
    /// Quadrotor velocity `v`.
    pub v: Vector3<f64>,
    /// Attitude `R`, body to inertial.
    pub r: Matrix3<f64>,
    /// Body angular velocity `Omega`.
    pub omega_body: Vector3<f64>,
    /// Link frames `Q_i` with `Q_i e3 = q_i`.
    pub frames: Vec<Matrix3<f64>>,
    /// Link angular velocities in the link frames: `omega_i = Q_i [w_i; 0]`.
    pub w: Vec<Vector2<f64>>,
}

/// Dimension of the algebra (and of the velocity vectors) for `n` links: `12 + 5 n`.
pub const fn algebra_dim(n: usize) -> usize {
    12 + 5 * n
}

/// Offset of link `i`'s frame rotation vector in an algebra vector.
pub const fn idx_frame(i: usize) -> usize {
    12 + 3 * i
}

/// Offset of link `i`'s two rate components in an algebra vector of an `n`-link state.
pub const fn idx_rate(n: usize, i: usize) -> usize {
    12 + 3 * n + 2 * i
}

fn v3(d: &[f64], k: usize) -> Vector3<f64> {
    Vector3::new(d[k], d[k + 1], d[k + 2])
}

impl LieState {
    /// Number of links.
    pub fn links(&self) -> usize {
        self.frames.len()
    }

    /// Lifts an ambient state: `q_i` is normalised, `omega_i` projected on the plane normal to
    /// `q_i`, and `Q_i = [b1, b2, q_i]` with the documented tangent basis (`b1 x b2 = q_i`).
    /// `R` is used as given (callers validate it; see [`LieState::orthonormalized`]).
    pub fn from_state(s: &State) -> LieState {
        let mut frames = Vec::with_capacity(s.q.len());
        let mut w = Vec::with_capacity(s.q.len());
        for (q, om) in s.q.iter().zip(&s.omega) {
            let q = q / q.norm();
            let (b1, b2) = tangent_basis(&q);
            frames.push(Matrix3::from_columns(&[b1, b2, q]));
            w.push(Vector2::new(b1.dot(om), b2.dot(om)));
        }
        LieState {
            x: s.x,
            v: s.v,
            r: s.r,
            omega_body: s.omega_body,
            frames,
            w,
        }
    }

    /// The same state with `R` replaced by its nearest rotation (polar factor). Used once, on the
    /// initial state read from a file (validated to `1e-9`), so that the run starts on `SO(3)`
    /// to rounding.
    pub fn orthonormalized(mut self) -> LieState {
        self.r = nearest_rotation(&self.r);
        self
    }

    /// The ambient state `(x, v, R, Omega, q_i = Q_i e3, omega_i = Q_i [w_i; 0])`.
    pub fn to_state(&self) -> State {
        State {
            x: self.x,
            v: self.v,
            r: self.r,
            omega_body: self.omega_body,
            q: self
                .frames
                .iter()
                .map(|f| f.column(2).into_owned())
                .collect(),
            omega: self
                .frames
                .iter()
                .zip(&self.w)
                .map(|(f, w)| f.column(0) * w[0] + f.column(1) * w[1])
                .collect(),
        }
    }

    /// The group action of an algebra vector `theta` (layout of [`algebra_dim`]): vector parts
    /// are translated, `R exp(hat(theta_R))`, `Q_i exp(hat(theta_i))`.
    pub fn exp_act(&self, theta: &[f64]) -> LieState {
        let n = self.links();
        LieState {
            x: self.x + v3(theta, 0),
            v: self.v + v3(theta, 3),
            r: attitude_update(&self.r, &exp_so3(&v3(theta, 6))),
            omega_body: self.omega_body + v3(theta, 9),
            frames: (0..n)
                .map(|i| self.frames[i] * exp_so3(&v3(theta, idx_frame(i))))
                .collect(),
            w: (0..n)
                .map(|i| {
                    let k = idx_rate(n, i);
                    self.w[i] + Vector2::new(theta[k], theta[k + 1])
                })
                .collect(),
        }
    }

    /// Whether every number is finite.
    pub fn is_finite(&self) -> bool {
        self.x.iter().all(|v| v.is_finite())
            && self.v.iter().all(|v| v.is_finite())
            && self.r.iter().all(|v| v.is_finite())
            && self.omega_body.iter().all(|v| v.is_finite())
            && self.frames.iter().flatten().all(|v| v.is_finite())
            && self.w.iter().flatten().all(|v| v.is_finite())
    }
}

/// The nearest rotation to `m` in the Frobenius norm, `U V^T` of its SVD (with the sign fixed
/// so that the determinant is `+1`).
pub fn nearest_rotation(m: &Matrix3<f64>) -> Matrix3<f64> {
    let svd = m.svd(true, true);
    match (svd.u, svd.v_t) {
        (Some(u), Some(vt)) => {
            let mut r = u * vt;
            if r.determinant() < 0.0 {
                let mut u2 = u;
                u2.column_mut(2).neg_mut();
                r = u2 * vt;
            }
            r
        }
        _ => *m,
    }
}

/// `(1 - (t/2) cot(t/2)) / t^2` for `t = |theta|`, the coefficient of `ad^2` in `dexp^-1` on
/// `so(3)`; its series `1/12 + t^2/720 + t^4/30240` below `t = 1e-2`.
fn dexpinv_coefficient(t2: f64) -> f64 {
    if t2 < 1e-4 {
        1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
    } else {
        let t = t2.sqrt();
        let h = 0.5 * t;
        (1.0 - h * h.cos() / h.sin()) / t2
    }
}

/// `dexp^-1_{-theta}(a) = a + 1/2 theta x a + c(|theta|) theta x (theta x a)`, exact on `so(3)`:
/// the rate of `theta` for which `Y0 exp(hat(theta(t)))` has body velocity `a`.
pub fn dexpinv_left(theta: &Vector3<f64>, a: &Vector3<f64>) -> Vector3<f64> {
    let ta = theta.cross(a);
    a + 0.5 * ta + dexpinv_coefficient(theta.norm_squared()) * theta.cross(&ta)
}

/// Applies [`dexpinv_left`] to every rotational block of a velocity vector `k` given the algebra
/// point `theta` (vector blocks are left unchanged).
pub fn dexpinv_all(n: usize, theta: &[f64], k: &mut [f64]) {
    let mut blocks = Vec::with_capacity(n + 1);
    blocks.push(6);
    blocks.extend((0..n).map(idx_frame));
    for b in blocks {
        let th = v3(theta, b);
        if th.norm_squared() == 0.0 {
            continue;
        }
        let out = dexpinv_left(&th, &v3(k, b));
        k[b..b + 3].copy_from_slice(out.as_slice());
    }
}

/// The body-frame attitude update `R exp(hat(theta))` (or a seeded fault's).
fn attitude_update(r: &Matrix3<f64>, exp: &Matrix3<f64>) -> Matrix3<f64> {
    #[cfg(feature = "faults")]
    if crate::fault::active() == crate::fault::IntegratorFault::LeftAttitudeUpdate {
        return exp * r;
    }
    r * exp
}

#[cfg(test)]
mod tests {
    use super::*;
    use quadcable_verify::chart::hat;

    #[test]
    fn dexpinv_inverts_the_derivative_of_exp() {
        // d/dt exp(theta(t)) with theta_dot = dexpinv(theta, a) must equal exp(theta) hat(a).
        let theta = Vector3::new(0.7, -0.4, 1.1);
        let a = Vector3::new(-0.3, 0.9, 0.2);
        let td = dexpinv_left(&theta, &a);
        let h = 1e-6;
        let d = (exp_so3(&(theta + td * h)) - exp_so3(&(theta - td * h))) / (2.0 * h);
        let want = exp_so3(&theta) * hat(&a);
        assert!((d - want).norm() < 1e-8, "{}", (d - want).norm());
        // The series branch agrees with the closed form at the switch.
        let t2: f64 = 1e-4;
        let t = t2.sqrt();
        let closed = (1.0 - 0.5 * t * (0.5 * t).cos() / (0.5 * t).sin()) / t2;
        assert!((closed - dexpinv_coefficient(t2 * 0.999_999)).abs() < 1e-9);
    }
}
