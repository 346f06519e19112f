//! Forward dynamics by an independent O(n) formulation: Newton's law on the quadrotor and on each
//! point mass, with an unknown axial force `T_i` in each massless rigid rod.
//!
//! Forces: on the quadrotor `-f R e3 + m g e3 + T_1 q_1`; on `m_i`
//! `m_i g e3 - T_i q_i + T_{i+1} q_{i+1}` (`T_{n+1} = 0`). The rod constraints
//! `q_i . (a_i - a_{i-1}) = -l_i |omega_i|^2` (second derivative of `|x_i - x_{i-1}|^2 = l_i^2`)
//! give a symmetric positive definite tridiagonal system in `T`, solved by the Thomas algorithm.
//! The derivation is in `docs/paper-notes.md`. This is the formulation the generator emits; it
//! shares no code with [`crate::dense`].

use nalgebra::Vector3;

use crate::case::validation::{check_finite_accel, check_structure, ModelError};
use crate::model::{Accel, Input, Params, State};

/// Solves the symmetric tridiagonal system with diagonal `d`, off-diagonal `e` (`e[i]` couples
/// unknowns `i` and `i+1`) and right-hand side `r` by the Thomas algorithm (no pivoting, stable
/// for SPD matrices). Returns `None` when a pivot is not positive and finite (not SPD).
pub fn thomas_symmetric(d: &[f64], e: &[f64], r: &[f64]) -> Option<Vec<f64>> {
    let n = d.len();
    if n == 0 || r.len() != n || e.len() + 1 != n {
        return None;
    }
    // Forward elimination: c[i] = e[i] / piv_i, y[i] = (r[i] - e[i-1] y[i-1]) / piv_i.
    let mut c = vec![0.0; n];
    let mut y = vec![0.0; n];
    let mut prev_c = 0.0;
    let mut prev_y = 0.0;
    for i in 0..n {
        let coupling = if i > 0 { e[i - 1] } else { 0.0 };
        let piv = d[i] - coupling * prev_c;
        if !piv.is_finite() || piv <= 0.0 {
            return None;
        }
        let ci = if i + 1 < n { e[i] / piv } else { 0.0 };
        let yi = (r[i] - coupling * prev_y) / piv;
        c[i] = ci;
        y[i] = yi;
        prev_c = ci;
        prev_y = yi;
    }
    // Back substitution.
    let mut x = y;
    for i in (0..n.saturating_sub(1)).rev() {
        x[i] -= c[i] * x[i + 1];
    }
    Some(x)
}

/// Link tensions `T_1..T_n` from the rod constraints: with `mu_0 = 1/m`, `mu_i = 1/m_i`,
/// `c_i = q_i . q_{i+1}`:
/// `(mu_{i-1} + mu_i) |q_i|^2 T_i - mu_{i-1} c_{i-1} T_{i-1} - mu_i c_i T_{i+1}`
/// `= l_i |omega_i x q_i|^2 + [i = 1] mu_0 f (q_1 . R e3)`.
///
/// On the manifold `|q_i|^2 = 1` and `|omega_i x q_i| = |omega_i|`; keeping the two factors makes
/// the system exact for slightly-off inputs, which matters in zig-zag cables
/// (docs/paper-notes.md). Assumes consistent lengths ([`check_structure`]); panics otherwise.
pub fn tensions(p: &Params, s: &State, u: &Input) -> Result<Vec<f64>, ModelError> {
    let n = p.mi.len();
    let mu = |i: usize| if i == 0 { 1.0 / p.m } else { 1.0 / p.mi[i - 1] };
    // 0-based link k is the paper's link i = k + 1.
    let d: Vec<f64> = (0..n)
        .map(|k| (mu(k) + mu(k + 1)) * s.q[k].norm_squared())
        .collect();
    let e: Vec<f64> = (0..n.saturating_sub(1))
        .map(|k| -mu(k + 1) * s.q[k].dot(&s.q[k + 1]))
        .collect();
    let thrust_dir = s.r * Vector3::z();
    let r: Vec<f64> = (0..n)
        .map(|k| {
            let centripetal = p.li[k] * s.omega[k].cross(&s.q[k]).norm_squared();
            if k == 0 {
                centripetal + mu(0) * u.f * s.q[0].dot(&thrust_dir)
            } else {
                centripetal
            }
        })
        .collect();
    thomas_symmetric(&d, &e, &r).ok_or_else(|| ModelError::Singular {
        what: "tension tridiagonal".into(),
    })
}

/// Forward dynamics by Newton-Euler with rod tensions: `a_0 = g e3 + (-f R e3 + T_1 q_1)/m`,
/// `a_i = g e3 + (-T_i q_i + T_{i+1} q_{i+1})/m_i`, `qdd_i = (a_i - a_{i-1})/l_i` (the `g e3`
/// terms cancel and are left out of the difference), `omega_dot_i = q_i x qdd_i`, and eq. (Wdot).
pub fn forward_dynamics(p: &Params, s: &State, u: &Input) -> Result<Accel, ModelError> {
    check_structure(p, s, u)?;
    let n = p.mi.len();
    let t = tensions(p, s, u)?;
    let ge3 = p.g * Vector3::z();
    // Non-gravitational specific forces b_i = a_i - g e3, i = 0..n.
    let mut b = Vec::with_capacity(n + 1);
    b.push((-u.f * (s.r * Vector3::z()) + t[0] * s.q[0]) / p.m);
    for k in 0..n {
        let outer = if k + 1 < n {
            t[k + 1] * s.q[k + 1]
        } else {
            Vector3::zeros()
        };
        b.push((outer - t[k] * s.q[k]) / p.mi[k]);
    }
    let qdd: Vec<Vector3<f64>> = (0..n).map(|k| (b[k + 1] - b[k]) / p.li[k]).collect();
    let omega_dot: Vec<Vector3<f64>> = (0..n).map(|k| s.q[k].cross(&qdd[k])).collect();

    // eq. (Wdot), by Cholesky (J is SPD).
    let w = s.omega_body;
    let chol =
        p.j.cholesky()
            .ok_or_else(|| ModelError::Singular { what: "J".into() })?;
    let omega_dot_body = chol.solve(&(u.m - w.cross(&(p.j * w))));

    let accel = Accel {
        xdd: ge3 + b[0],
        omega_dot_body,
        omega_dot,
        qdd,
        tension: t,
    };
    check_finite_accel(&accel)?;
    Ok(accel)
}
