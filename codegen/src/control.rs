//! The paper's geometric controller (Section IV), written once over [`Scalar`], with the sign
//! corrections derived in docs/paper-notes.md: at hover the force on the quadrotor is
//! `u = -f R e3 = -M00 g e3`, so `du = u + M00 g e3` and the ideal force is `A = -M00 g e3 + du`.
//!
//! The parts that need time derivatives along the closed-loop flow (`A_dot`, `A_ddot`,
//! `Omega_c`, `Omega_c_dot`) are not here: [`crate::system`] obtains them exactly as Lie
//! derivatives of the traced expressions.

use crate::model::{Params, State};
use crate::scalar::{la, Scalar, M3, V3};

/// Controller gains (the paper's `k_x`, `k_v`, `k_q_i`, `k_omega_i`, `k_R / eps^2`, `k_Omega / eps`).
#[derive(Clone, Debug)]
pub struct Gains<S> {
    /// Position gain `k_x`.
    pub k_x: S,
    /// Velocity gain `k_v`.
    pub k_v: S,
    /// Link direction gains `k_q_i`.
    pub k_q: Vec<S>,
    /// Link rate gains `k_omega_i`.
    pub k_omega: Vec<S>,
    /// Attitude gain `k_R / eps^2`.
    pub k_r: S,
    /// Body-rate gain `k_Omega / eps`.
    pub k_omega_body: S,
}

/// The set point: desired position `x_d` and desired heading `b1d`.
#[derive(Clone, Debug)]
pub struct Target<S> {
    /// Desired quadrotor position.
    pub x_d: V3<S>,
    /// Desired direction of the first body axis (projected onto the plane normal to `b3c`).
    pub b1d: V3<S>,
}

/// How the link feedback of eq. (delu) acts (docs/paper-notes.md explains the choice).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum LinkFeedback {
    /// As printed: `k_q C^T (e3 x q_i)` embedded by `I_3x2`, which pushes along the link's
    /// rotation axis, 90 degrees away from its deflection; with rate term `k_omega C^T omega_i`.
    AsPrinted,
    /// Along the link's horizontal deflection: `+k_q (I - e3 e3^T) q_i` and
    /// `+k_omega (I - e3 e3^T) (omega_i x q_i)`, moving the quadrotor toward the swinging mass.
    #[default]
    Deflection,
}

/// Smallest `|A|` (the controllers) or `|W| = f` (the flat map), relative to `(m + sum m_i) g`,
/// for which `b3` is defined.
pub const MIN_THRUST_RATIO: f64 = 1e-6;
/// Smallest `|b3 x b1d|`, relative to `|b1d|`, for which `b2` is defined: the one heading floor
/// of the flat map and both controllers, so that scaling `b1d` changes no verdict.
pub const MIN_HEADING_SINE: f64 = 1e-6;

/// `c >= 0` exactly when `u > 0` and `u >= floor2`: the check of a norm `sqrt(u)` against
/// `sqrt(floor2)` that also refuses zero (the floor is zero when `g = 0` or `b1d = 0`).
pub fn norm_check<S: Scalar>(u: S, floor2: S) -> S {
    S::select(-u, S::from_f64(-1.0), u - floor2)
}

/// The thrust check of `|A|^2` (or `|W|^2`): `c >= 0` exactly when
/// `|A| >= MIN_THRUST_RATIO m00 g` and `A != 0`.
pub fn thrust_check<S: Scalar>(a2: S, m00: S, g: S) -> S {
    let floor = S::from_f64(MIN_THRUST_RATIO) * m00 * g;
    norm_check(a2, floor * floor)
}

/// The heading check of `s2 = |b3 x b1d|^2`: `c >= 0` exactly when
/// `|b3 x b1d| >= MIN_HEADING_SINE |b1d|` and `b3 x b1d != 0`.
pub fn heading_check<S: Scalar>(s2: S, b1d: V3<S>) -> S {
    let sine2 = S::from_f64(MIN_HEADING_SINE * MIN_HEADING_SINE);
    norm_check(s2, sine2 * la::dot(b1d, b1d))
}

/// Horizontal part `(v1, v2, 0)` of a vector.
fn horizontal<S: Scalar>(v: V3<S>) -> V3<S> {
    [v[0], v[1], S::zero()]
}

/// The ideal force `A` on the quadrotor, eq. (A) with the corrected sign of `M00 g e3`.
pub fn ideal_force<S: Scalar>(
    p: &Params<S>,
    gains: &Gains<S>,
    target: &Target<S>,
    s: &State<S>,
    form: LinkFeedback,
) -> V3<S> {
    let (x, v, q, omega) = (s.x, s.v, &s.q, &s.omega);
    let m00 = p.mi.iter().fold(p.m, |acc, &mi| acc + mi);
    let ex = la::sub(x, target.x_d);
    let mut a = la::sub(
        [S::zero(), S::zero(), -(m00 * p.g)],
        la::add(la::scale(gains.k_x, ex), la::scale(gains.k_v, v)),
    );
    let e3 = [S::zero(), S::zero(), S::one()];
    for i in 0..q.len() {
        let (dir, rate) = match form {
            LinkFeedback::AsPrinted => (
                la::scale(-gains.k_q[i], horizontal(la::cross(e3, q[i]))),
                la::scale(-gains.k_omega[i], horizontal(omega[i])),
            ),
            LinkFeedback::Deflection => (
                la::scale(gains.k_q[i], horizontal(q[i])),
                la::scale(gains.k_omega[i], horizontal(la::cross(omega[i], q[i]))),
            ),
        };
        a = la::add(a, la::add(dir, rate));
    }
    a
}

/// `b3c = -A / |A|` and `R_c = [b1c, b2c, b3c]` from the desired heading `b1d` (eq. b3c and the
/// `R_c` formula), with the squared norms that go to zero in the singular cases.
pub fn commanded_attitude<S: Scalar>(a: V3<S>, b1d: V3<S>) -> (M3<S>, S, S) {
    let a2 = la::dot(a, a);
    let b3 = la::scale(-(a2.sqrt().recip()), a);
    let b3xb1 = la::cross(b3, b1d);
    let s2 = la::dot(b3xb1, b3xb1);
    let b2 = la::scale(s2.sqrt().recip(), b3xb1);
    // -hat(b3)^2 b1d / |.| = b2 x b3 for unit, orthogonal b2, b3.
    let b1 = la::cross(b2, b3);
    let rc = [
        [b1[0], b2[0], b3[0]],
        [b1[1], b2[1], b3[1]],
        [b1[2], b2[2], b3[2]],
    ];
    (rc, a2, s2)
}

/// `vee` of the skew part of a matrix: `vee((m - m^T) / 2)`.
pub fn vee<S: Scalar>(m: &M3<S>) -> V3<S> {
    let half = S::from_f64(0.5);
    [
        half * (m[2][1] - m[1][2]),
        half * (m[0][2] - m[2][0]),
        half * (m[1][0] - m[0][1]),
    ]
}

/// `R^T`.
pub fn transpose<S: Scalar>(m: &M3<S>) -> M3<S> {
    [0, 1, 2].map(|i| [0, 1, 2].map(|j| m[j][i]))
}

/// Attitude errors `e_R = vee(R_c^T R - R^T R_c) / 2` and `e_Omega = Omega - R^T R_c Omega_c`.
pub fn attitude_errors<S: Scalar>(r: &M3<S>, rc: &M3<S>, w: V3<S>, wc: V3<S>) -> (V3<S>, V3<S>) {
    let rct_r = la::mat_mul(&transpose(rc), r);
    let rt_rc = transpose(&rct_r);
    // vee takes the skew part, so vee(R_c^T R) = vee(R_c^T R - R^T R_c) / 2.
    let e_r = vee(&rct_r);
    let e_w = la::sub(w, la::mat_vec(&rt_rc, wc));
    (e_r, e_w)
}

/// The moment of eq. (Mi):
/// `M = -kR e_R - kW e_W + W x J W - J (hat(W) R^T R_c W_c - R^T R_c W_c_dot)`.
#[allow(clippy::too_many_arguments)]
pub fn moment<S: Scalar>(
    j: &M3<S>,
    gains: &Gains<S>,
    r: &M3<S>,
    rc: &M3<S>,
    w: V3<S>,
    wc: V3<S>,
    wc_dot: V3<S>,
) -> (V3<S>, V3<S>, V3<S>) {
    let (e_r, e_w) = attitude_errors(r, rc, w, wc);
    let rt_rc = la::mat_mul(&transpose(r), rc);
    let wc_body = la::mat_vec(&rt_rc, wc);
    let wc_dot_body = la::mat_vec(&rt_rc, wc_dot);
    let feed = la::sub(la::cross(w, wc_body), wc_dot_body);
    let gyro = la::cross(w, la::mat_vec(j, w));
    let m = la::sub(
        la::sub(
            gyro,
            la::add(
                la::scale(gains.k_r, e_r),
                la::scale(gains.k_omega_body, e_w),
            ),
        ),
        la::mat_vec(j, feed),
    );
    (m, e_r, e_w)
}

/// What the tracking controller follows (the flat map's reference): quadrotor position
/// derivatives `0..3`, link directions with derivatives `0..3`, the ideal force `A = -f R e3`
/// with derivatives `0..2` and the heading with derivatives `0..2` (raw derivatives).
#[derive(Clone, Debug)]
pub struct Reference<S> {
    /// `x_0, x_0', x_0'', x_0'''`.
    pub x: [V3<S>; 4],
    /// Per link, `q_i, q_i', q_i'', q_i'''`.
    pub q: Vec<[V3<S>; 4]>,
    /// `A, A', A''`.
    pub a: [V3<S>; 3],
    /// `b1d, b1d', b1d''`.
    pub b1d: [V3<S>; 3],
}

impl<S: Scalar> Reference<S> {
    /// The set point as a constant reference: hovering at `x_d` with every link hanging
    /// (`q_i = e3`), `A = -M00 g e3`, heading `b1d`; every derivative zero.
    pub fn hover(p: &Params<S>, target: &Target<S>) -> Reference<S> {
        let (zero, one) = (S::zero(), S::one());
        let z = [zero; 3];
        let m00 = p.mi.iter().fold(p.m, |acc, &mi| acc + mi);
        Reference {
            x: [target.x_d, z, z, z],
            q: vec![[[zero, zero, one], z, z, z]; p.mi.len()],
            a: [[zero, zero, -(m00 * p.g)], z, z],
            b1d: [target.b1d, z, z],
        }
    }

    /// `[x jets 0..3, q_i jets 0..3 (link-major), A jets 0..2, b1d jets 0..2]`, `30 + 12 n`.
    pub fn flatten(&self) -> Vec<S> {
        let mut out: Vec<S> = self.x.iter().flatten().copied().collect();
        out.extend(self.q.iter().flatten().flatten());
        out.extend(self.a.iter().flatten());
        out.extend(self.b1d.iter().flatten());
        out
    }
}

/// The ideal force of the tracking controller: eq. (A) about the reference,
/// `A = A_ref - k_x e_x - k_v e_v + sum_i [k_q_i P (q_i - q_i,ref) + k_omega_i P (omega_i x q_i
/// - q_i,ref')]` with `P = I - e3 e3^T`. At [`Reference::hover`] it is [`ideal_force`] with
/// [`LinkFeedback::Deflection`], operation for operation.
pub fn tracking_force<S: Scalar>(
    gains: &Gains<S>,
    reference: &Reference<S>,
    s: &State<S>,
) -> V3<S> {
    let ex = la::sub(s.x, reference.x[0]);
    let ev = la::sub(s.v, reference.x[1]);
    let mut a = la::sub(
        reference.a[0],
        la::add(la::scale(gains.k_x, ex), la::scale(gains.k_v, ev)),
    );
    for i in 0..s.q.len() {
        let (q, r) = (s.q[i], &reference.q[i]);
        let dir = la::scale(gains.k_q[i], horizontal(la::sub(q, r[0])));
        let qdot = la::cross(s.omega[i], q);
        let rate = la::scale(gains.k_omega[i], horizontal(la::sub(qdot, r[1])));
        a = la::add(a, la::add(dir, rate));
    }
    a
}
