//! Energies, linear momentum and mass positions of the model (Section II-A), with the printed
//! typos fixed (`||x_dot||^2` in eq. (TL); see `docs/paper-notes.md`).
//!
//! Each quantity is given in the paper's form (eqs. (KE), (PE) with the inertia values of eq.
//! (Mij)) and, for cross-checking, as a plain sum over the point masses. The functions assume
//! consistent lengths of `mi`, `li`, `q`, `omega` (as
//! [`crate::case::validation::check_structure`] ensures) and may panic otherwise.

use nalgebra::Vector3;

use crate::case::results::{EnergyJson, Extras};
use crate::dense::InertiaValues;
use crate::model::{Accel, Input, Params, State};

/// Kinetic, potential and total energy of a state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Energy {
    /// Kinetic energy `T`, eq. (KE).
    pub kinetic: f64,
    /// Potential energy `V`, eq. (PE).
    pub potential: f64,
    /// `T + V`, conserved when `f = 0` and `M = 0`.
    pub total: f64,
}

/// Link direction rates `qdot_i = omega_i x q_i`, eq. (qidot).
pub fn q_dots(s: &State) -> Vec<Vector3<f64>> {
    s.q.iter().zip(&s.omega).map(|(q, w)| w.cross(q)).collect()
}

/// Positions of all masses, quadrotor first: `[x, x_1, .., x_n]` with
/// `x_i = x + sum_{a<=i} l_a q_a`, eq. (posvec).
pub fn positions(p: &Params, s: &State) -> Vec<Vector3<f64>> {
    let mut out = Vec::with_capacity(s.q.len() + 1);
    let mut x = s.x;
    out.push(x);
    for (l, q) in p.li.iter().zip(&s.q) {
        x += *l * q;
        out.push(x);
    }
    out
}

/// Velocities of all masses, quadrotor first: `[v, v + l_1 qdot_1, ..]`.
pub fn velocities(p: &Params, s: &State) -> Vec<Vector3<f64>> {
    let mut out = Vec::with_capacity(s.q.len() + 1);
    let mut v = s.v;
    out.push(v);
    for (l, qd) in p.li.iter().zip(q_dots(s)) {
        v += *l * qd;
        out.push(v);
    }
    out
}

/// Payload position `x_n = x + sum_i l_i q_i`.
pub fn payload_position(p: &Params, s: &State) -> Vector3<f64> {
    positions(p, s).last().copied().unwrap_or(s.x)
}

/// Kinetic energy by eq. (KE): `1/2 M00 |v|^2 + v . sum M0i qdot_i + 1/2 sum_ij Mij qdot_i . qdot_j
/// + 1/2 Omega . J Omega`.
pub fn kinetic_energy(p: &Params, s: &State) -> f64 {
    let iv = InertiaValues::new(p);
    let qd = q_dots(s);
    let n = qd.len();
    let mut t = 0.5 * iv.m00 * s.v.norm_squared();
    for (i, qd_i) in qd.iter().enumerate() {
        t += iv.m0(i) * s.v.dot(qd_i);
    }
    for i in 0..n {
        for j in 0..n {
            t += 0.5 * iv.mij(i, j) * qd[i].dot(&qd[j]);
        }
    }
    t + 0.5 * s.omega_body.dot(&(p.j * s.omega_body))
}

/// Kinetic energy as the sum over the bodies, eqs. (TQ) and the first line of (TL):
/// `1/2 m |v|^2 + 1/2 Omega . J Omega + 1/2 sum m_i |v_i|^2`.
pub fn kinetic_energy_point_masses(p: &Params, s: &State) -> f64 {
    let vel = velocities(p, s);
    let mut t = 0.5 * p.m * s.v.norm_squared() + 0.5 * s.omega_body.dot(&(p.j * s.omega_body));
    for (mi, v) in p.mi.iter().zip(vel.iter().skip(1)) {
        t += 0.5 * mi * v.norm_squared();
    }
    t
}

/// Potential energy by eq. (PE), second line: `-sum_i (sum_{a>=i} m_a) g l_i e3 . q_i - M00 g e3 . x`.
pub fn potential_energy(p: &Params, s: &State) -> f64 {
    let iv = InertiaValues::new(p);
    let mut v = -iv.m00 * p.g * s.x[2];
    for (i, q) in s.q.iter().enumerate() {
        v -= iv.tail[i] * p.g * p.li[i] * q[2];
    }
    v
}

/// Potential energy by eq. (PE), first line: `-m g x . e3 - sum_i m_i g x_i . e3`.
pub fn potential_energy_point_masses(p: &Params, s: &State) -> f64 {
    let pos = positions(p, s);
    let mut v = -p.m * p.g * s.x[2];
    for (mi, x) in p.mi.iter().zip(pos.iter().skip(1)) {
        v -= mi * p.g * x[2];
    }
    v
}

/// Kinetic, potential and total energy, eqs. (KE) and (PE).
pub fn energy(p: &Params, s: &State) -> Energy {
    let kinetic = kinetic_energy(p, s);
    let potential = potential_energy(p, s);
    Energy {
        kinetic,
        potential,
        total: kinetic + potential,
    }
}

/// Total energy `T + V`.
pub fn total_energy(p: &Params, s: &State) -> f64 {
    energy(p, s).total
}

/// Linear momentum `p = M00 v + sum_i M0i qdot_i = m v + sum_i m_i v_i` (`D_xdot L` of Appendix A).
pub fn linear_momentum(p: &Params, s: &State) -> Vector3<f64> {
    let iv = InertiaValues::new(p);
    let mut out = iv.m00 * s.v;
    for (i, qd) in q_dots(s).iter().enumerate() {
        out += iv.m0(i) * qd;
    }
    out
}

/// The rate the momentum must have by eq. (xddot): `dp/dt = -f R e3 + M00 g e3`.
pub fn momentum_rate(p: &Params, s: &State, u: &Input) -> Vector3<f64> {
    let iv = InertiaValues::new(p);
    -u.f * (s.r * Vector3::z()) + iv.m00 * p.g * Vector3::z()
}

/// The momentum rate implied by accelerations: `dp/dt = M00 xdd + sum_i M0i qdd_i`.
pub fn momentum_rate_from_accel(p: &Params, a: &Accel) -> Vector3<f64> {
    let iv = InertiaValues::new(p);
    let mut out = iv.m00 * a.xdd;
    for (i, qdd) in a.qdd.iter().enumerate() {
        out += iv.m0(i) * qdd;
    }
    out
}

// The result format's extras are computed here, so the format (`case`) does not depend on the
// model code.
impl Extras {
    /// Computes the extras of a state (this module's [`energy`], [`linear_momentum`] and
    /// [`payload_position`]).
    pub fn compute(p: &Params, s: &State) -> Self {
        let e = energy(p, s);
        Self {
            energy: EnergyJson {
                kinetic: e.kinetic,
                potential: e.potential,
                total: e.total,
            },
            momentum: linear_momentum(p, s),
            payload_position: payload_position(p, s),
        }
    }
}
