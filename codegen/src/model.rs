//! The model, written once over [`Scalar`]: evaluated with `f64`, traced with [`crate::Sym`].
//!
//! Forward dynamics by the O(n) tension formulation: Newton's law on each point mass with an axial
//! force `T_i` in each massless rigid rod. The rod constraints `q_i . (a_i - a_{i-1}) = -l_i |w_i|^2`
//! give a symmetric positive-definite tridiagonal system in the tensions (see docs/paper-notes.md),
//! solved by an unrolled twisted factorization (from both ends) with one reciprocal per pivot.

use crate::fault::Fault;
use crate::scalar::{la, Scalar, M3, V3};

/// Physical parameters (see `docs/case-json.md`).
#[derive(Clone, Debug)]
pub struct Params<S> {
    /// Quadrotor mass `m`.
    pub m: S,
    /// Quadrotor inertia `J` (body frame), rows.
    pub j: M3<S>,
    /// Gravity acceleration along `+e3`.
    pub g: S,
    /// Link point masses `m_i`.
    pub mi: Vec<S>,
    /// Link lengths `l_i`.
    pub li: Vec<S>,
}

/// State on `R^3 x SO(3) x (TS^2)^n` with the quadrotor velocities.
#[derive(Clone, Debug)]
pub struct State<S> {
    /// Position `x`.
    pub x: V3<S>,
    /// Velocity `v`.
    pub v: V3<S>,
    /// Attitude `R` (body to inertial), rows.
    pub r: M3<S>,
    /// Body angular velocity `Omega`.
    pub omega_body: V3<S>,
    /// Link directions `q_i`.
    pub q: Vec<V3<S>>,
    /// Link angular velocities `omega_i` (inertial, perpendicular to `q_i`).
    pub omega: Vec<V3<S>>,
}

/// Thrust magnitude `f` and body moment `M`.
#[derive(Clone, Copy, Debug)]
pub struct Input<S> {
    /// Thrust magnitude; the force is `-f R e3`.
    pub f: S,
    /// Body moment.
    pub moment: V3<S>,
}

/// Outputs of the forward dynamics.
#[derive(Clone, Debug)]
pub struct Accel<S> {
    /// `x_ddot`.
    pub xdd: V3<S>,
    /// `Omega_dot`, eq. (Wdot).
    pub omega_dot_body: V3<S>,
    /// `omega_dot_i = q_i x q_ddot_i`.
    pub omega_dot: Vec<V3<S>>,
    /// `q_ddot_i`.
    pub qdd: Vec<V3<S>>,
    /// Link tensions `T_i` (positive when pulling).
    pub tension: Vec<S>,
}

impl<S: Scalar> Accel<S> {
    /// The outputs as one vector: `[xdd, Omega_dot, omega_dot_1..n, qdd_1..n, T_1..n]`.
    pub fn flatten(&self) -> Vec<S> {
        let mut out = Vec::with_capacity(6 + 7 * self.tension.len());
        out.extend(self.xdd);
        out.extend(self.omega_dot_body);
        self.omega_dot.iter().for_each(|w| out.extend(*w));
        self.qdd.iter().for_each(|a| out.extend(*a));
        out.extend(self.tension.iter().copied());
        out
    }
}

/// Forward dynamics: accelerations and link tensions.
pub fn forward_dynamics<S: Scalar>(p: &Params<S>, s: &State<S>, u: &Input<S>) -> Accel<S> {
    forward_dynamics_with(p, s, u, Fault::None)
}

/// [`forward_dynamics`] with an optional seeded fault.
pub(crate) fn forward_dynamics_with<S: Scalar>(
    p: &Params<S>,
    s: &State<S>,
    u: &Input<S>,
    fault: Fault,
) -> Accel<S> {
    let k = tension_system(p, s, u, fault);
    let tension = thomas(&k.diag, &k.off, &k.rhs);
    accelerations(p, s, u, tension, fault)
}

/// The tension system `K T = r`: symmetric tridiagonal, positive definite
/// (docs/paper-notes.md, the Newton–Euler formulation).
#[derive(Clone, Debug)]
pub struct TensionSystem<S> {
    /// Diagonal of `K`: `1/m_(i-1) + 1/m_i` (`m_(-1)` is the quadrotor).
    pub diag: Vec<S>,
    /// Off-diagonal of `K`: `-(q_i . q_(i+1)) / m_i`.
    pub off: Vec<S>,
    /// Right side `r`: centripetal terms and the thrust's pull on the first link.
    pub rhs: Vec<S>,
}

/// Assembles the tension system at `s` under `u`.
pub(crate) fn tension_system<S: Scalar>(
    p: &Params<S>,
    s: &State<S>,
    u: &Input<S>,
    fault: Fault,
) -> TensionSystem<S> {
    let n = p.mi.len();
    let inv_m = p.m.recip();
    let inv_mi: Vec<S> = p.mi.iter().map(|m| m.recip()).collect();
    // Inverse mass of the body at the inboard end of link i: the quadrotor for i = 0.
    let inv_prev = |i: usize| if i == 0 { inv_m } else { inv_mi[i - 1] };

    // Tension system K T = r (symmetric tridiagonal, SPD), see docs/paper-notes.md.
    let re3 = [s.r[0][2], s.r[1][2], s.r[2][2]];
    let mut diag: Vec<S> = (0..n).map(|i| inv_prev(i) + inv_mi[i]).collect();
    if fault == Fault::WrongMass {
        let other = if n > 1 { p.mi[n - 2] } else { p.m };
        diag[n - 1] = inv_prev(n - 1) + (other + p.mi[n - 1]).recip();
    }
    let off: Vec<S> = (0..n.saturating_sub(1))
        .map(|i| -(inv_mi[i] * la::dot(s.q[i], s.q[i + 1])))
        .collect();
    let mut rhs: Vec<S> = (0..n)
        .map(|i| p.li[i] * la::dot(s.omega[i], s.omega[i]))
        .collect();
    if fault == Fault::FlippedSign {
        rhs[n - 1] = -rhs[n - 1];
    }
    if fault == Fault::CentripetalScaled {
        rhs[0] = rhs[0] * S::from_f64(1.0 + 1e-6);
    }
    rhs[0] = rhs[0] + inv_m * u.f * la::dot(s.q[0], re3);
    TensionSystem { diag, off, rhs }
}

/// `K x` for the symmetric tridiagonal `K` with diagonal `diag` and off-diagonal `off`.
pub fn tension_matvec<S: Scalar>(diag: &[S], off: &[S], x: &[S]) -> Vec<S> {
    let n = diag.len();
    (0..n)
        .map(|i| {
            let mut y = diag[i] * x[i];
            if i > 0 {
                y = y + off[i - 1] * x[i - 1];
            }
            if i + 1 < n {
                y = y + off[i] * x[i + 1];
            }
            y
        })
        .collect()
}

/// The accelerations given the link tensions: Newton on each point mass, then
/// `q_ddot_i = (a_i - a_(i-1)) / l_i` and `omega_dot_i = q_i x q_ddot_i`.
pub(crate) fn accelerations<S: Scalar>(
    p: &Params<S>,
    s: &State<S>,
    u: &Input<S>,
    tension: Vec<S>,
    fault: Fault,
) -> Accel<S> {
    let n = p.mi.len();
    let inv_m = p.m.recip();
    let inv_mi: Vec<S> = p.mi.iter().map(|m| m.recip()).collect();
    let inv_li: Vec<S> = p.li.iter().map(|l| l.recip()).collect();
    let re3 = [s.r[0][2], s.r[1][2], s.r[2][2]];

    // Accelerations without gravity, which is common to every mass and cancels in q_ddot.
    let t_next = |i: usize| if i + 1 < n { tension[i + 1] } else { S::zero() };
    let q_next = |i: usize| {
        if i + 1 < n {
            s.q[i + 1]
        } else {
            [S::zero(); 3]
        }
    };
    let thrust = la::scale(-u.f, re3);
    let pull_dir = if fault == Fault::SwappedLinkIndex {
        s.q[n - 1]
    } else {
        s.q[0]
    };
    let a_quad = la::scale(inv_m, la::add(thrust, la::scale(tension[0], pull_dir)));
    let a_link: Vec<V3<S>> = (0..n)
        .map(|i| {
            let pull = la::sub(
                la::scale(t_next(i), q_next(i)),
                la::scale(tension[i], s.q[i]),
            );
            la::scale(inv_mi[i], pull)
        })
        .collect();
    let qdd: Vec<V3<S>> = (0..n)
        .map(|i| {
            let inboard = if i == 0 { a_quad } else { a_link[i - 1] };
            la::scale(inv_li[i], la::sub(a_link[i], inboard))
        })
        .collect();
    let omega_dot = (0..n).map(|i| la::cross(s.q[i], qdd[i])).collect();
    let xdd = [a_quad[0], a_quad[1], a_quad[2] + p.g];

    Accel {
        xdd,
        omega_dot_body: attitude_dynamics(&p.j, s.omega_body, u.moment, gyroscopic(fault)),
        omega_dot,
        qdd,
        tension,
    }
}

/// The factor of the gyroscopic moment: 1, or a seeded fault's.
fn gyroscopic(fault: Fault) -> Option<f64> {
    match fault {
        Fault::DroppedTerm => None,
        Fault::GyroscopicScaled => Some(1.0 + 1e-6),
        _ => Some(1.0),
    }
}

/// `Omega_dot = J^-1 (M - c Omega x J Omega)`, eq. (Wdot); `gyroscopic` is `c = 1` but for a
/// seeded fault (`None` drops the term).
fn attitude_dynamics<S: Scalar>(
    j: &M3<S>,
    omega: V3<S>,
    moment: V3<S>,
    gyroscopic: Option<f64>,
) -> V3<S> {
    let rhs = match gyroscopic {
        None => moment,
        Some(c) => {
            let w_jw = la::cross(omega, la::mat_vec(j, omega));
            let w_jw = if c == 1.0 {
                w_jw
            } else {
                la::scale(S::from_f64(c), w_jw)
            };
            la::sub(moment, w_jw)
        }
    };
    la::mat_vec(&la::inverse(j), rhs)
}

/// Solves the tridiagonal system with diagonal `d`, symmetric off-diagonal `e` and right side `r`
/// by a twisted factorization: eliminate from both ends toward the middle row `p = n / 2`, solve
/// there, substitute outward. The dependent chain of reciprocals (the latency floor of the whole
/// evaluation) is half as long as in the one-sided Thomas sweep; no pivoting is needed because
/// the system is positive definite. One reciprocal per pivot, shared by its products.
pub fn thomas<S: Scalar>(d: &[S], e: &[S], r: &[S]) -> Vec<S> {
    let n = d.len();
    let p = n / 2;
    // Top-down: pivots dt[k] and reduced right sides rt[k] for k < p.
    let mut inv_t: Vec<S> = Vec::with_capacity(p);
    let mut rt: Vec<S> = Vec::with_capacity(p);
    for k in 0..p {
        let (dk, rk) = if k == 0 {
            (d[0], r[0])
        } else {
            let w = e[k - 1] * inv_t[k - 1];
            (d[k] - w * e[k - 1], r[k] - w * rt[k - 1])
        };
        inv_t.push(dk.recip());
        rt.push(rk);
    }
    // Bottom-up: pivots db[k] and reduced right sides rb[k] for k > p (stored at k - p - 1).
    let below = n - p - 1;
    let mut inv_b: Vec<S> = vec![S::zero(); below];
    let mut rb: Vec<S> = vec![S::zero(); below];
    for k in (p + 1..n).rev() {
        let j = k - p - 1;
        let (dk, rk) = if k == n - 1 {
            (d[k], r[k])
        } else {
            let w = e[k] * inv_b[j + 1];
            (d[k] - w * e[k], r[k] - w * rb[j + 1])
        };
        inv_b[j] = dk.recip();
        rb[j] = rk;
    }
    // The middle row meets both eliminations.
    let mut gamma = d[p];
    let mut rho = r[p];
    if p > 0 {
        let w = e[p - 1] * inv_t[p - 1];
        gamma = gamma - w * e[p - 1];
        rho = rho - w * rt[p - 1];
    }
    if p + 1 < n {
        let w = e[p] * inv_b[0];
        gamma = gamma - w * e[p];
        rho = rho - w * rb[0];
    }
    let mut x = vec![S::zero(); n];
    x[p] = rho * gamma.recip();
    for k in (0..p).rev() {
        x[k] = rt[k] * inv_t[k] - (e[k] * inv_t[k]) * x[k + 1];
    }
    for k in p + 1..n {
        let j = k - p - 1;
        x[k] = rb[j] * inv_b[j] - (e[k - 1] * inv_b[j]) * x[k - 1];
    }
    x
}

/// The documented orthonormal basis `(b1, b2)` of the plane perpendicular to a unit `q`, with
/// `b1 x b2 = q`; it is `[e1, e2]` at `q = e3` (minimal rotation from `e3`) and, for `q3 < 0`,
/// the minimal rotation from `-e3` applied to `[e1, -e2]`.
pub fn tangent_basis<S: Scalar>(q: V3<S>) -> (V3<S>, V3<S>) {
    let one = S::one();
    let up = (one + q[2]).recip();
    let dn = (one - q[2]).recip();
    let (q1, q2) = (q[0], q[1]);
    let north = (
        [one - q1 * q1 * up, -(q1 * q2 * up), -q1],
        [-(q1 * q2 * up), one - q2 * q2 * up, -q2],
    );
    let south = (
        [one - q1 * q1 * dn, -(q1 * q2 * dn), q1],
        [q1 * q2 * dn, q2 * q2 * dn - one, -q2],
    );
    let pick = |a: V3<S>, b: V3<S>| {
        [
            S::select(q[2], a[0], b[0]),
            S::select(q[2], a[1], b[1]),
            S::select(q[2], a[2], b[2]),
        ]
    };
    (pick(north.0, south.0), pick(north.1, south.1))
}

/// Positions of the point masses, quadrotor first: `[x, x_1, .., x_n]`,
/// `x_i = x + sum_{a<=i} l_a q_a` (eq. (posvec)).
pub fn mass_positions<S: Scalar>(p: &Params<S>, s: &State<S>) -> Vec<V3<S>> {
    let mut out = vec![s.x];
    for (l, q) in p.li.iter().zip(&s.q) {
        let last = out[out.len() - 1];
        out.push(la::add(last, la::scale(*l, *q)));
    }
    out
}

/// Velocities of the point masses, quadrotor first: `v_i = v + sum_{a<=i} l_a omega_a x q_a`.
pub fn mass_velocities<S: Scalar>(p: &Params<S>, s: &State<S>) -> Vec<V3<S>> {
    let mut out = vec![s.v];
    for ((l, q), w) in p.li.iter().zip(&s.q).zip(&s.omega) {
        let last = out[out.len() - 1];
        out.push(la::add(last, la::scale(*l, la::cross(*w, *q))));
    }
    out
}

/// Accelerations of the point masses, quadrotor first: `a_i = xdd + sum_{a<=i} l_a qdd_a`, from
/// the forward dynamics `a`.
pub fn mass_accelerations<S: Scalar>(p: &Params<S>, a: &Accel<S>) -> Vec<V3<S>> {
    let mut out = vec![a.xdd];
    for (l, qdd) in p.li.iter().zip(&a.qdd) {
        let last = out[out.len() - 1];
        out.push(la::add(last, la::scale(*l, *qdd)));
    }
    out
}

/// Kinetic energy: `m |v|^2 / 2 + Omega . J Omega / 2 + sum_i m_i |v_i|^2 / 2` (eq. (KE) as a
/// sum over the point masses).
pub fn kinetic_energy<S: Scalar>(p: &Params<S>, s: &State<S>) -> S {
    let half = S::from_f64(0.5);
    let v = mass_velocities(p, s);
    let rot = la::dot(s.omega_body, la::mat_vec(&p.j, s.omega_body));
    let mut e = p.m * la::dot(v[0], v[0]) + rot;
    for (m, vi) in p.mi.iter().zip(&v[1..]) {
        e = e + *m * la::dot(*vi, *vi);
    }
    half * e
}

/// Potential energy with `e3` down: `-g (m x . e3 + sum_i m_i x_i . e3)` (eq. (PE)).
pub fn potential_energy<S: Scalar>(p: &Params<S>, s: &State<S>) -> S {
    let x = mass_positions(p, s);
    let mut h = p.m * x[0][2];
    for (m, xi) in p.mi.iter().zip(&x[1..]) {
        h = h + *m * xi[2];
    }
    -(p.g * h)
}

/// Dimension of the state tangent space: `12 + 4 n`.
pub const fn tangent_dim(n: usize) -> usize {
    12 + 4 * n
}

/// Number of forward-dynamics outputs: `6 + 7 n`.
pub const fn accel_dim(n: usize) -> usize {
    6 + 7 * n
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hanging(n: usize) -> (Params<f64>, State<f64>, Input<f64>) {
        let mi: Vec<f64> = (0..n).map(|i| 0.1 + 0.05 * i as f64).collect();
        let p = Params {
            m: 0.5,
            j: [[0.00557, 0.0, 0.0], [0.0, 0.00557, 0.0], [0.0, 0.0, 0.0105]],
            g: 9.81,
            li: vec![0.1; n],
            mi: mi.clone(),
        };
        let s = State {
            x: [0.0; 3],
            v: [0.0; 3],
            r: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            omega_body: [0.0; 3],
            q: vec![[0.0, 0.0, 1.0]; n],
            omega: vec![[0.0; 3]; n],
        };
        let m00 = 0.5 + mi.iter().sum::<f64>();
        let u = Input {
            f: m00 * 9.81,
            moment: [0.0; 3],
        };
        (p, s, u)
    }

    #[test]
    fn hanging_equilibrium_is_at_rest_with_weight_tensions() {
        for n in [1, 2, 5] {
            let (p, s, u) = hanging(n);
            let a = forward_dynamics(&p, &s, &u);
            for v in a.flatten().iter().take(6 + 6 * n) {
                assert!(v.abs() < 1e-12, "acceleration {v}");
            }
            for i in 0..n {
                let below: f64 = p.mi[i..].iter().sum();
                assert!((a.tension[i] - p.g * below).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn twisted_solve_solves_tridiagonal_systems() {
        for n in 1usize..=9 {
            let d: Vec<f64> = (0..n).map(|i| 3.0 + i as f64 * 0.25).collect();
            let e: Vec<f64> = (0..n.saturating_sub(1))
                .map(|i| -0.9 + 0.3 * i as f64)
                .collect();
            let r: Vec<f64> = (0..n).map(|i| (i as f64 * 1.7).sin()).collect();
            let x = thomas(&d, &e, &r);
            for i in 0..n {
                let mut lhs = d[i] * x[i];
                if i > 0 {
                    lhs += e[i - 1] * x[i - 1];
                }
                if i + 1 < n {
                    lhs += e[i] * x[i + 1];
                }
                assert!((lhs - r[i]).abs() < 1e-14, "n = {n}, row {i}");
            }
        }
    }

    #[test]
    fn basis_is_orthonormal_and_right_handed() {
        for q in [
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
            [0.6, 0.0, 0.8],
            [0.36, 0.48, -0.8],
        ] {
            let (b1, b2) = tangent_basis(q);
            assert!((la::dot(b1, b1) - 1.0).abs() < 1e-14);
            assert!((la::dot(b2, b2) - 1.0).abs() < 1e-14);
            assert!(la::dot(b1, b2).abs() < 1e-14);
            let c = la::cross(b1, b2);
            assert!(la::sub(c, q).iter().all(|x| x.abs() < 1e-14));
        }
    }
}
