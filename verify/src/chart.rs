//! The tangent-coordinate chart of the configuration manifold `R^3 x SO(3) x (TS^2)^n` with the
//! quadrotor velocities: exp/log maps and the retraction used by every Jacobian in the project.
//!
//! # Contract with the generator
//! The generator emits Jacobians in exactly these coordinates; a change here is a change of the
//! emitted code's meaning.
//!
//! **State tangent**, dimension [`tangent_dim`]`(n) = 12 + 4n`, in this order:
//!
//! | index            | coordinate   | perturbation                                   |
//! |------------------|--------------|------------------------------------------------|
//! | `0..3`           | `dx`         | `x -> x + dx`                                  |
//! | `3..6`           | `dv`         | `v -> v + dv`                                  |
//! | `6..9`           | `eta`        | `R -> R exp(hat(eta))` (body-frame, right)     |
//! | `9..12`          | `dOmega`     | `Omega -> Omega + dOmega`                      |
//! | `12 + 2i ..+2`   | `xi_i`       | `q_i -> exp(hat(xi3_i)) q_i`                   |
//! | `12 + 2n + 2i..+2` | `domega_i` | `omega_i -> exp(hat(xi3_i)) (omega_i + w3_i)`  |
//!
//! with `i` the 0-based link index, `(b1, b2) = tangent_basis(q_i)` evaluated at the *base*
//! point, `xi3_i = b1 xi_i[0] + b2 xi_i[1]` and `w3_i = b1 domega_i[0] + b2 domega_i[1]`. Both
//! `xi3_i` and `w3_i` are perpendicular to `q_i`, so the retraction keeps `|q_i| = 1` and
//! `q_i . omega_i = 0`; the coordinates are intrinsic (they do not depend on how a formula extends
//! off the manifold).
//!
//! **Link basis** ([`tangent_basis`]): the orthonormal basis `(b1, b2)` of the plane perpendicular
//! to `q` with `b1 x b2 = q`, piecewise:
//! - `q3 >= 0`: the minimal rotation from `e3` to `q` applied to `(e1, e2)`:
//!   `b1 = (1 - q1^2/(1+q3), -q1 q2/(1+q3), -q1)`, `b2 = (-q1 q2/(1+q3), 1 - q2^2/(1+q3), -q2)`;
//!   it is `(e1, e2)` at `q = e3` (the hanging equilibrium).
//! - `q3 < 0`: the minimal rotation from `-e3` to `q` applied to `(e1, -e2)`:
//!   `b1 = (1 - q1^2/(1-q3), -q1 q2/(1-q3), q1)`, `b2 = (q1 q2/(1-q3), -1 + q2^2/(1-q3), -q2)`;
//!   it is `(e1, -e2)` at `q = -e3`.
//!
//! The basis is smooth on each half-sphere and jumps across `q3 = 0`; that is harmless because a
//! Jacobian only uses the basis at its base point.
//!
//! **Input tangent**, dimension [`INPUT_DIM`] `= 4`: `[df, dM]`, additive (`f -> f + df`,
//! `M -> M + dM`).

use nalgebra::{Matrix3, Vector3};
use thiserror::Error;

use crate::model::{Input, State};

/// Dimension of the input tangent space `[df, dM]`.
pub const INPUT_DIM: usize = 4;
/// Offset of `dx` in the state tangent vector.
pub const IDX_X: usize = 0;
/// Offset of `dv` in the state tangent vector.
pub const IDX_V: usize = 3;
/// Offset of `eta` (attitude, `R exp(hat(eta))`) in the state tangent vector.
pub const IDX_ETA: usize = 6;
/// Offset of `dOmega` in the state tangent vector.
pub const IDX_OMEGA: usize = 9;

/// Links whose directions differ by less than this angle from antipodal have no defined link log.
const ANTIPODAL_SIN: f64 = 1e-9;

/// Errors of the chart (malformed tangent vectors or states, points outside the log's domain) and
/// of the numerical linearization built on it ([`crate::numdiff`]).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ChartError {
    /// A state tangent vector does not have `12 + 4n` entries.
    #[error(
        "state tangent vector has {got} entries, expected {expected} (12 + 4n for n = {links})"
    )]
    DeltaLength {
        /// Required length.
        expected: usize,
        /// Given length.
        got: usize,
        /// Number of links of the base state.
        links: usize,
    },
    /// An input tangent vector does not have 4 entries.
    #[error("input tangent vector has {got} entries, expected 4 ([df, dM])")]
    InputDeltaLength {
        /// Given length.
        got: usize,
    },
    /// A state has different numbers of link directions and link angular velocities.
    #[error("state has {q} link directions but {omega} link angular velocities")]
    LinkShape {
        /// `q.len()`.
        q: usize,
        /// `omega.len()`.
        omega: usize,
    },
    /// Two states compared by [`local`] have different numbers of links.
    #[error("states have {a} and {b} links")]
    LinkCountMismatch {
        /// Links of the base state.
        a: usize,
        /// Links of the other state.
        b: usize,
    },
    /// Link `link`'s directions are (nearly) antipodal, where the link log is undefined.
    #[error("link {link}: directions are antipodal (angle {angle} rad), the log map is undefined")]
    Antipodal {
        /// 0-based link index.
        link: usize,
        /// Angle between the two directions.
        angle: f64,
    },
    /// A numerical-differentiation step vector does not match the point's dimension.
    #[error("{got} steps given for a point of dimension {expected}")]
    StepLength {
        /// Dimension of the point.
        expected: usize,
        /// Number of steps given.
        got: usize,
    },
    /// A step is not a positive finite number.
    #[error("step {index} is {value}, expected a positive finite number")]
    BadStep {
        /// Coordinate index.
        index: usize,
        /// The offending step.
        value: f64,
    },
    /// A differentiated function returned outputs of varying length.
    #[error("function returned {got} outputs at a perturbed point, {expected} at the first one")]
    OutputLength {
        /// Length at the first evaluation.
        expected: usize,
        /// Length at a later evaluation.
        got: usize,
    },
    /// A differentiated function returned a non-finite value.
    #[error("function output {output} is not finite (perturbed coordinate: {coordinate:?}, None = base point)")]
    NonFinite {
        /// The coordinate being perturbed, `None` at the base point.
        coordinate: Option<usize>,
        /// The output row.
        output: usize,
    },
    /// `Options::output_floor` is neither empty nor one entry per output.
    #[error("output_floor has {got} entries for {expected} outputs")]
    FloorLength {
        /// Number of outputs of the function.
        expected: usize,
        /// Length of `output_floor`.
        got: usize,
    },
}

/// Dimension `12 + 4n` of the state tangent space for `n` links.
pub const fn tangent_dim(n: usize) -> usize {
    12 + 4 * n
}

/// Index of `xi_i[0]` (link `i`, 0-based) in the state tangent vector of an `n`-link state.
pub const fn idx_xi(_n: usize, i: usize) -> usize {
    12 + 2 * i
}

/// Index of `domega_i[0]` (link `i`, 0-based) in the state tangent vector of an `n`-link state.
pub const fn idx_domega(n: usize, i: usize) -> usize {
    12 + 2 * n + 2 * i
}

/// The skew matrix `hat(w)` with `hat(w) v = w x v`.
pub fn hat(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

/// The inverse of [`hat`]: the vector of the skew-symmetric part of `m`.
pub fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(
        0.5 * (m[(2, 1)] - m[(1, 2)]),
        0.5 * (m[(0, 2)] - m[(2, 0)]),
        0.5 * (m[(1, 0)] - m[(0, 1)]),
    )
}

/// The rotation `exp(hat(w))` (Rodrigues), accurate to rounding for every `|w|`, tiny included.
pub fn exp_so3(w: &Vector3<f64>) -> Matrix3<f64> {
    let t2 = w.norm_squared();
    let t = t2.sqrt();
    // a = sin t / t, b = (1 - cos t) / t^2 = (sin(t/2) / (t/2))^2 / 2, both cancellation-free.
    let (a, b) = if t < 1e-4 {
        (
            1.0 - t2 / 6.0 * (1.0 - t2 / 20.0),
            0.5 - t2 / 24.0 * (1.0 - t2 / 30.0),
        )
    } else {
        let sh = (0.5 * t).sin() / (0.5 * t);
        (t.sin() / t, 0.5 * sh * sh)
    };
    let k = hat(w);
    Matrix3::identity() + k * a + k * k * b
}

/// The rotation vector `w` with `exp(hat(w)) = r`, `|w| <= pi`; robust near 0 and near pi.
///
/// Goes through the unit quaternion (Shepperd's branch choice), then `|w| = 2 atan2(|v|, w0)`.
/// At exactly `pi` either of the two equivalent vectors may be returned.
pub fn log_so3(r: &Matrix3<f64>) -> Vector3<f64> {
    let (w0, v) = quat_from_matrix(r);
    let s = v.norm();
    // factor = angle / s = 2 atan2(s, w0) / s, with w0 >= 0.
    let factor = if s < 1e-8 {
        // atan2(s, c)/s = (1/c)(1 - s^2/(3c^2) + ...); w0 is ~1 here.
        2.0 / w0 * (1.0 - s * s / (3.0 * w0 * w0))
    } else {
        2.0 * s.atan2(w0) / s
    };
    v * factor
}

/// Unit quaternion `(w, v)` with `w >= 0` of a rotation matrix, by Shepperd's method.
fn quat_from_matrix(r: &Matrix3<f64>) -> (f64, Vector3<f64>) {
    let tr = r.trace();
    let (r00, r11, r22) = (r[(0, 0)], r[(1, 1)], r[(2, 2)]);
    let (w, x, y, z);
    if tr >= r00 && tr >= r11 && tr >= r22 {
        let t = 0.5 * (1.0 + tr).max(0.0).sqrt();
        let d = 0.25 / t;
        w = t;
        x = (r[(2, 1)] - r[(1, 2)]) * d;
        y = (r[(0, 2)] - r[(2, 0)]) * d;
        z = (r[(1, 0)] - r[(0, 1)]) * d;
    } else if r00 >= r11 && r00 >= r22 {
        let t = 0.5 * (1.0 + r00 - r11 - r22).max(0.0).sqrt();
        let d = 0.25 / t;
        x = t;
        w = (r[(2, 1)] - r[(1, 2)]) * d;
        y = (r[(0, 1)] + r[(1, 0)]) * d;
        z = (r[(0, 2)] + r[(2, 0)]) * d;
    } else if r11 >= r22 {
        let t = 0.5 * (1.0 - r00 + r11 - r22).max(0.0).sqrt();
        let d = 0.25 / t;
        y = t;
        w = (r[(0, 2)] - r[(2, 0)]) * d;
        x = (r[(0, 1)] + r[(1, 0)]) * d;
        z = (r[(1, 2)] + r[(2, 1)]) * d;
    } else {
        let t = 0.5 * (1.0 - r00 - r11 + r22).max(0.0).sqrt();
        let d = 0.25 / t;
        z = t;
        w = (r[(1, 0)] - r[(0, 1)]) * d;
        x = (r[(0, 2)] + r[(2, 0)]) * d;
        y = (r[(1, 2)] + r[(2, 1)]) * d;
    }
    let n = (w * w + x * x + y * y + z * z).sqrt();
    let sign = if w < 0.0 { -1.0 } else { 1.0 } / n;
    (w * sign, Vector3::new(x, y, z) * sign)
}

/// The unit vector `exp(hat(xi)) q`: for `xi` perpendicular to `q`, the exponential map of `S^2`
/// at `q` (the point at geodesic distance `|xi|` along the direction `xi x q`).
pub fn exp_s2(xi: &Vector3<f64>, q: &Vector3<f64>) -> Vector3<f64> {
    exp_so3(xi) * q
}

/// The documented orthonormal basis `(b1, b2)` of the plane perpendicular to the unit vector `q`,
/// with `b1 x b2 = q`; `(e1, e2)` at `q = e3` and `(e1, -e2)` at `q = -e3` (see the module doc).
pub fn tangent_basis(q: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let (q1, q2, q3) = (q.x, q.y, q.z);
    if q3 >= 0.0 {
        let c = 1.0 / (1.0 + q3);
        (
            Vector3::new(1.0 - q1 * q1 * c, -q1 * q2 * c, -q1),
            Vector3::new(-q1 * q2 * c, 1.0 - q2 * q2 * c, -q2),
        )
    } else {
        let c = 1.0 / (1.0 - q3);
        (
            Vector3::new(1.0 - q1 * q1 * c, -q1 * q2 * c, q1),
            Vector3::new(q1 * q2 * c, -1.0 + q2 * q2 * c, -q2),
        )
    }
}

/// The 3-vector `b1 c[0] + b2 c[1]` of the plane perpendicular to `q` with coordinates `c` in the
/// [`tangent_basis`] of `q`.
pub fn embed_tangent(q: &Vector3<f64>, c: [f64; 2]) -> Vector3<f64> {
    let (b1, b2) = tangent_basis(q);
    b1 * c[0] + b2 * c[1]
}

/// The coordinates `[b1 . v, b2 . v]` of `v` in the [`tangent_basis`] of `q` (the component of `v`
/// along `q` is dropped).
pub fn project_tangent(q: &Vector3<f64>, v: &Vector3<f64>) -> [f64; 2] {
    let (b1, b2) = tangent_basis(q);
    [b1.dot(v), b2.dot(v)]
}

fn check_shape(s: &State) -> Result<usize, ChartError> {
    if s.q.len() != s.omega.len() {
        return Err(ChartError::LinkShape {
            q: s.q.len(),
            omega: s.omega.len(),
        });
    }
    Ok(s.q.len())
}

fn vec3(d: &[f64], k: usize) -> Vector3<f64> {
    Vector3::new(d[k], d[k + 1], d[k + 2])
}

/// The state reached from `s` along the tangent vector `delta` (layout in the module doc).
///
/// Errors if `delta.len() != 12 + 4n` or if `s` has mismatched link vectors.
pub fn retract(s: &State, delta: &[f64]) -> Result<State, ChartError> {
    let n = check_shape(s)?;
    if delta.len() != tangent_dim(n) {
        return Err(ChartError::DeltaLength {
            expected: tangent_dim(n),
            got: delta.len(),
            links: n,
        });
    }
    let mut q = Vec::with_capacity(n);
    let mut omega = Vec::with_capacity(n);
    for i in 0..n {
        let (b1, b2) = tangent_basis(&s.q[i]);
        let a = idx_xi(n, i);
        let b = idx_domega(n, i);
        let xi3 = b1 * delta[a] + b2 * delta[a + 1];
        let w3 = b1 * delta[b] + b2 * delta[b + 1];
        let rot = exp_so3(&xi3);
        q.push(rot * s.q[i]);
        omega.push(rot * (s.omega[i] + w3));
    }
    Ok(State {
        x: s.x + vec3(delta, IDX_X),
        v: s.v + vec3(delta, IDX_V),
        r: s.r * exp_so3(&vec3(delta, IDX_ETA)),
        omega_body: s.omega_body + vec3(delta, IDX_OMEGA),
        q,
        omega,
    })
}

/// The tangent vector `delta` with `retract(s0, delta) = s1`: the inverse of [`retract`].
///
/// Defined for attitude differences up to `pi` and link directions that are not antipodal
/// (`ChartError::Antipodal` otherwise). For an off-manifold `s1` the normal components of the
/// link velocities are dropped.
pub fn local(s0: &State, s1: &State) -> Result<Vec<f64>, ChartError> {
    let n = check_shape(s0)?;
    let n1 = check_shape(s1)?;
    if n != n1 {
        return Err(ChartError::LinkCountMismatch { a: n, b: n1 });
    }
    let mut d = vec![0.0; tangent_dim(n)];
    let put = |d: &mut [f64], k: usize, w: &Vector3<f64>| d[k..k + 3].copy_from_slice(w.as_slice());
    put(&mut d, IDX_X, &(s1.x - s0.x));
    put(&mut d, IDX_V, &(s1.v - s0.v));
    put(&mut d, IDX_ETA, &log_so3(&(s0.r.transpose() * s1.r)));
    put(&mut d, IDX_OMEGA, &(s1.omega_body - s0.omega_body));
    for i in 0..n {
        let (q0, q1) = (&s0.q[i], &s1.q[i]);
        let sv = q0.cross(q1);
        let s = sv.norm();
        let c = q0.dot(q1);
        let xi3 = if s < ANTIPODAL_SIN * c.abs().max(1.0) {
            if c < 0.0 {
                return Err(ChartError::Antipodal {
                    link: i,
                    angle: s.atan2(c),
                });
            }
            sv / c
        } else {
            sv * (s.atan2(c) / s)
        };
        let rot = exp_so3(&xi3);
        let w3 = rot.transpose() * s1.omega[i] - s0.omega[i];
        let (b1, b2) = tangent_basis(q0);
        let a = idx_xi(n, i);
        let b = idx_domega(n, i);
        d[a] = b1.dot(&xi3);
        d[a + 1] = b2.dot(&xi3);
        d[b] = b1.dot(&w3);
        d[b + 1] = b2.dot(&w3);
    }
    Ok(d)
}

/// The input `u + du` for the additive input tangent `du = [df, dM]`; errors unless `du` has 4
/// entries.
pub fn retract_input(u: &Input, du: &[f64]) -> Result<Input, ChartError> {
    if du.len() != INPUT_DIM {
        return Err(ChartError::InputDeltaLength { got: du.len() });
    }
    Ok(Input {
        f: u.f + du[0],
        m: u.m + vec3(du, 1),
    })
}

/// The input tangent `[f1 - f0, M1 - M0]`: the inverse of [`retract_input`].
pub fn local_input(u0: &Input, u1: &Input) -> [f64; INPUT_DIM] {
    let dm = u1.m - u0.m;
    [u1.f - u0.f, dm.x, dm.y, dm.z]
}
