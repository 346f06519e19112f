//! The dynamics and its tangent-space Jacobians in double-double arithmetic (about 32
//! significant digits): the ground truth against which the accuracy of f64 code is measured
//! where f64 differences are too noisy to tell, in nearly folded cables above all.
//!
//! - [`forward_dynamics`]: the Newton–Euler tension formulation written again in double-double
//!   (Thomas on the tridiagonal tension system; eq. (Wdot) by the adjugate of `J`). Inputs are
//!   read exactly from f64 and the state is first projected onto the manifold in double-double
//!   (`q_i / |q_i|`, then `omega_i` without its component along `q_i`); only the outputs are
//!   rounded.
//! - [`jacobians`]: `d accel / d state-tangent` and `d accel / d input` at that projected point
//!   by central differences through the chart of [`crate::chart`] (retraction, tangent basis and
//!   `exp` of `SO(3)` evaluated in double-double too), Richardson-extrapolated over the steps
//!   `h`, `h/2`, `h/4` with `h =` [`HP_STEP`] times the coordinate's magnitude (at least 1).
//!   Truncation is `O(h^6)` and the rounding of one evaluation is ~`1e-32` of the outputs'
//!   magnitude, so the difference error is some twenty orders of magnitude below f64 rounding;
//!   the returned estimate (as in [`crate::numdiff`]: the last Richardson correction plus the
//!   measured noise divided by the step) says how far below.

use std::ops::{Add, Div, Mul, Neg, Sub};

use nalgebra::{DMatrix, Vector3};
use qd::Quad;

use crate::chart::{idx_domega, idx_xi, tangent_dim, ChartError, INPUT_DIM};
use crate::model::{Accel, Input, Params, State};
use crate::numdiff::NumJacobian;

/// Base step of [`jacobians`]: `2^-20` (times `max(1, |value|)` for additive coordinates,
/// rounded down to a power of two, so every perturbed argument is exact in double-double).
pub const HP_STEP: f64 = 1.0 / 1_048_576.0;

/// Relative rounding of one double-double operation, `2^-104` (a bound, with margin, on the
/// unit roundoff `2^-106`).
const DD_EPS: f64 = 4.930_380_657_631_324e-32;

/// A double-double number with the accurate (not "sloppy") addition.
#[derive(Clone, Copy, Debug)]
pub struct Dd(Quad);

impl Dd {
    /// The f64 `x`, exactly.
    pub fn from(x: f64) -> Self {
        Dd(Quad::from_f64(x))
    }
    /// Rounded to the nearest f64 (up to the last bit of the low word).
    pub fn f64(self) -> f64 {
        self.0 .0 + self.0 .1
    }
    /// The square root.
    pub fn sqrt(self) -> Self {
        Dd(self.0.sqrt())
    }
    /// The absolute value.
    pub fn abs(self) -> Self {
        Dd(self.0.abs())
    }
}

impl Add for Dd {
    type Output = Dd;
    fn add(self, o: Dd) -> Dd {
        Dd(self.0.add_accurate(o.0))
    }
}
impl Sub for Dd {
    type Output = Dd;
    fn sub(self, o: Dd) -> Dd {
        Dd(self.0.sub_accurate(o.0))
    }
}
impl Mul for Dd {
    type Output = Dd;
    fn mul(self, o: Dd) -> Dd {
        Dd(self.0 * o.0)
    }
}
impl Div for Dd {
    type Output = Dd;
    fn div(self, o: Dd) -> Dd {
        Dd(self.0 / o.0)
    }
}
impl Neg for Dd {
    type Output = Dd;
    fn neg(self) -> Dd {
        Dd(-self.0)
    }
}

const ZERO: Dd = Dd(Quad::ZERO);
const ONE: Dd = Dd(Quad::ONE);

#[derive(Clone, Copy, Debug)]
struct V3([Dd; 3]);

impl V3 {
    fn from(v: &Vector3<f64>) -> Self {
        V3([Dd::from(v[0]), Dd::from(v[1]), Dd::from(v[2])])
    }
    fn zero() -> Self {
        V3([ZERO; 3])
    }
    fn dot(&self, o: &V3) -> Dd {
        self.0[0] * o.0[0] + self.0[1] * o.0[1] + self.0[2] * o.0[2]
    }
    fn cross(&self, o: &V3) -> V3 {
        let (a, b) = (&self.0, &o.0);
        V3([
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ])
    }
    fn scale(&self, s: Dd) -> V3 {
        V3([self.0[0] * s, self.0[1] * s, self.0[2] * s])
    }
    fn add(&self, o: &V3) -> V3 {
        V3([self.0[0] + o.0[0], self.0[1] + o.0[1], self.0[2] + o.0[2]])
    }
    fn sub(&self, o: &V3) -> V3 {
        V3([self.0[0] - o.0[0], self.0[1] - o.0[1], self.0[2] - o.0[2]])
    }
}

/// A 3x3 matrix, row-major.
#[derive(Clone, Copy, Debug)]
struct M3([[Dd; 3]; 3]);

impl M3 {
    fn from(m: &nalgebra::Matrix3<f64>) -> Self {
        M3(std::array::from_fn(|r| {
            std::array::from_fn(|c| Dd::from(m[(r, c)]))
        }))
    }
    fn apply(&self, v: &V3) -> V3 {
        V3(std::array::from_fn(|r| {
            self.0[r][0] * v.0[0] + self.0[r][1] * v.0[1] + self.0[r][2] * v.0[2]
        }))
    }
    fn mul(&self, o: &M3) -> M3 {
        M3(std::array::from_fn(|r| {
            std::array::from_fn(|c| {
                self.0[r][0] * o.0[0][c] + self.0[r][1] * o.0[1][c] + self.0[r][2] * o.0[2][c]
            })
        }))
    }
    fn column(&self, c: usize) -> V3 {
        V3([self.0[0][c], self.0[1][c], self.0[2][c]])
    }
    /// The inverse by the adjugate (for the symmetric positive definite `J`).
    fn inverse(&self) -> M3 {
        let a = &self.0;
        let cof = |r0: usize, r1: usize, c0: usize, c1: usize| {
            a[r0][c0] * a[r1][c1] - a[r0][c1] * a[r1][c0]
        };
        // adj[r][c] = cofactor of a[c][r].
        let adj = [
            [cof(1, 2, 1, 2), -cof(0, 2, 1, 2), cof(0, 1, 1, 2)],
            [-cof(1, 2, 0, 2), cof(0, 2, 0, 2), -cof(0, 1, 0, 2)],
            [cof(1, 2, 0, 1), -cof(0, 2, 0, 1), cof(0, 1, 0, 1)],
        ];
        let det = a[0][0] * adj[0][0] + a[0][1] * adj[1][0] + a[0][2] * adj[2][0];
        M3(std::array::from_fn(|r| {
            std::array::from_fn(|c| adj[r][c] / det)
        }))
    }
}

/// `exp(hat(w))` by Rodrigues with the series of `sin t / t` and `(1 - cos t) / t^2`, summed to
/// double-double accuracy (meant for the small `|w|` of a difference step).
fn exp_so3(w: &V3) -> M3 {
    let t2 = w.dot(w);
    // a = sum (-t2)^k / (2k+1)!, b = sum (-t2)^k / (2k+2)!.
    let (mut a, mut b) = (ONE, Dd::from(0.5));
    let (mut ta, mut tb) = (ONE, Dd::from(0.5));
    for k in 1..60 {
        let k = k as f64;
        ta = -(ta * t2) / Dd::from((2.0 * k) * (2.0 * k + 1.0));
        tb = -(tb * t2) / Dd::from((2.0 * k + 1.0) * (2.0 * k + 2.0));
        a = a + ta;
        b = b + tb;
        if ta.abs().f64() < 1e-40 * a.abs().f64() && tb.abs().f64() < 1e-40 * b.abs().f64() {
            break;
        }
    }
    let [x, y, z] = w.0;
    let k = M3([[ZERO, -z, y], [z, ZERO, -x], [-y, x, ZERO]]);
    let k2 = k.mul(&k);
    M3(std::array::from_fn(|r| {
        std::array::from_fn(|c| {
            let id = if r == c { ONE } else { ZERO };
            id + k.0[r][c] * a + k2.0[r][c] * b
        })
    }))
}

/// [`crate::chart::tangent_basis`] in double-double.
fn tangent_basis(q: &V3) -> (V3, V3) {
    let [q1, q2, q3] = q.0;
    if q3.f64() >= 0.0 {
        let c = ONE / (ONE + q3);
        (
            V3([ONE - q1 * q1 * c, -(q1 * q2 * c), -q1]),
            V3([-(q1 * q2 * c), ONE - q2 * q2 * c, -q2]),
        )
    } else {
        let c = ONE / (ONE - q3);
        (
            V3([ONE - q1 * q1 * c, -(q1 * q2 * c), q1]),
            V3([q1 * q2 * c, q2 * q2 * c - ONE, -q2]),
        )
    }
}

/// The parameters as the double-double dynamics uses them.
struct ParamsDd {
    /// Inverse masses `1/m, 1/m_1, ..., 1/m_n`.
    mu: Vec<Dd>,
    li: Vec<Dd>,
    g: Dd,
    j: M3,
    jinv: M3,
}

impl ParamsDd {
    fn new(p: &Params) -> Self {
        let j = M3::from(&p.j);
        ParamsDd {
            mu: std::iter::once(ONE / Dd::from(p.m))
                .chain(p.mi.iter().map(|&m| ONE / Dd::from(m)))
                .collect(),
            li: p.li.iter().map(|&l| Dd::from(l)).collect(),
            g: Dd::from(p.g),
            j,
            jinv: j.inverse(),
        }
    }
}

#[derive(Clone, Debug)]
struct StateDd {
    x: V3,
    v: V3,
    r: M3,
    omega_body: V3,
    q: Vec<V3>,
    omega: Vec<V3>,
}

impl StateDd {
    /// `s` read exactly, then projected onto the manifold (`q_i / |q_i|`, `omega_i` minus its
    /// component along `q_i`).
    fn projected(s: &State) -> Self {
        let mut q: Vec<V3> = s.q.iter().map(V3::from).collect();
        let mut omega: Vec<V3> = s.omega.iter().map(V3::from).collect();
        for (qi, wi) in q.iter_mut().zip(omega.iter_mut()) {
            *qi = qi.scale(ONE / qi.dot(qi).sqrt());
            *wi = wi.sub(&qi.scale(qi.dot(wi)));
        }
        StateDd {
            x: V3::from(&s.x),
            v: V3::from(&s.v),
            r: M3::from(&s.r),
            omega_body: V3::from(&s.omega_body),
            q,
            omega,
        }
    }

    /// [`crate::chart::retract`] in double-double, with the link bases `basis` of `self`.
    fn retract(&self, basis: &[(V3, V3)], delta: &[Dd]) -> StateDd {
        let n = self.q.len();
        let v3 = |k: usize| V3([delta[k], delta[k + 1], delta[k + 2]]);
        let mut q = Vec::with_capacity(n);
        let mut omega = Vec::with_capacity(n);
        for (i, (b1, b2)) in basis.iter().enumerate() {
            let (a, b) = (idx_xi(n, i), idx_domega(n, i));
            let xi3 = b1.scale(delta[a]).add(&b2.scale(delta[a + 1]));
            let w3 = b1.scale(delta[b]).add(&b2.scale(delta[b + 1]));
            let rot = exp_so3(&xi3);
            q.push(rot.apply(&self.q[i]));
            omega.push(rot.apply(&self.omega[i].add(&w3)));
        }
        StateDd {
            x: self.x.add(&v3(0)),
            v: self.v.add(&v3(3)),
            r: self.r.mul(&exp_so3(&v3(6))),
            omega_body: self.omega_body.add(&v3(9)),
            q,
            omega,
        }
    }
}

/// The forward dynamics in the flat output layout `[xdd, Omega_dot, omega_dot_i, qdd_i, T_i]`.
fn accel_flat(p: &ParamsDd, s: &StateDd, f: Dd, m: &V3) -> Vec<Dd> {
    let n = s.q.len();
    let (mu, q, w) = (&p.mu, &s.q, &s.omega);
    let re3 = s.r.column(2);
    let d: Vec<Dd> = (0..n).map(|k| mu[k] + mu[k + 1]).collect();
    let e: Vec<Dd> = (0..n.saturating_sub(1))
        .map(|k| -(mu[k + 1] * q[k].dot(&q[k + 1])))
        .collect();
    let r: Vec<Dd> = (0..n)
        .map(|k| {
            let c = p.li[k] * w[k].dot(&w[k]);
            if k == 0 {
                c + mu[0] * f * q[0].dot(&re3)
            } else {
                c
            }
        })
        .collect();
    // Thomas on the symmetric tridiagonal tension system.
    let mut c = vec![ZERO; n];
    let mut y = vec![ZERO; n];
    for i in 0..n {
        let (pc, py, cp) = if i > 0 {
            (c[i - 1], y[i - 1], e[i - 1])
        } else {
            (ZERO, ZERO, ZERO)
        };
        let piv = d[i] - cp * pc;
        if i + 1 < n {
            c[i] = e[i] / piv;
        }
        y[i] = (r[i] - cp * py) / piv;
    }
    let mut t = y;
    for i in (0..n.saturating_sub(1)).rev() {
        t[i] = t[i] - c[i] * t[i + 1];
    }
    // Non-gravitational specific forces of the quadrotor and the link masses.
    let mut b = Vec::with_capacity(n + 1);
    b.push(re3.scale(-f).add(&q[0].scale(t[0])).scale(mu[0]));
    for k in 0..n {
        let outer = if k + 1 < n {
            q[k + 1].scale(t[k + 1])
        } else {
            V3::zero()
        };
        b.push(outer.sub(&q[k].scale(t[k])).scale(mu[k + 1]));
    }
    let qdd: Vec<V3> = (0..n)
        .map(|k| b[k + 1].sub(&b[k]).scale(ONE / p.li[k]))
        .collect();
    let wb = &s.omega_body;
    let omega_dot_body = p.jinv.apply(&m.sub(&wb.cross(&p.j.apply(wb))));
    let mut out = Vec::with_capacity(6 + 7 * n);
    out.extend(V3([ZERO, ZERO, p.g]).add(&b[0]).0);
    out.extend(omega_dot_body.0);
    for k in 0..n {
        out.extend(q[k].cross(&qdd[k]).0);
    }
    for a in &qdd {
        out.extend(a.0);
    }
    out.extend(t);
    out
}

/// The forward dynamics in double-double at `s` projected onto the manifold (module doc),
/// rounded to f64 at the end.
pub fn forward_dynamics(p: &Params, s: &State, u: &Input) -> Accel {
    let n = s.q.len();
    let flat = accel_flat(
        &ParamsDd::new(p),
        &StateDd::projected(s),
        Dd::from(u.f),
        &V3::from(&u.m),
    );
    let v = |k: usize| Vector3::new(flat[k].f64(), flat[k + 1].f64(), flat[k + 2].f64());
    Accel {
        xdd: v(0),
        omega_dot_body: v(3),
        omega_dot: (0..n).map(|i| v(6 + 3 * i)).collect(),
        qdd: (0..n).map(|i| v(6 + 3 * n + 3 * i)).collect(),
        tension: flat[6 + 6 * n..].iter().map(|t| t.f64()).collect(),
    }
}

/// The largest power of two not above the positive finite `x`.
fn pow2_floor(x: f64) -> f64 {
    let p = 2f64.powi(x.log2().floor() as i32);
    if p > x {
        p * 0.5
    } else {
        p
    }
}

/// Richardson-extrapolated central differences in double-double of `f` over `dim` coordinates
/// (steps `steps`), as [`crate::numdiff`] does in f64: value `O(h^6)`, error estimate the last
/// correction plus the measured noise (degree-5 annihilating combination) divided by the step.
fn differences(
    f: impl Fn(usize, Dd) -> Vec<Dd>,
    f0: &[Dd],
    steps: &[f64],
) -> Result<NumJacobian, ChartError> {
    let (rows, dim) = (f0.len(), steps.len());
    let mut value = DMatrix::zeros(rows, dim);
    let mut error = DMatrix::zeros(rows, dim);
    let mut lower = DMatrix::zeros(rows, dim);
    let mut mag = vec![0.0f64; rows];
    let mut noise = vec![0.0f64; rows];
    for (i, v) in f0.iter().enumerate() {
        mag[i] = v.f64().abs();
    }
    for (k, &h) in steps.iter().enumerate() {
        let mut d: [Vec<Dd>; 3] = Default::default();
        let mut sums: [Vec<Dd>; 3] = Default::default();
        for level in 0..3 {
            let hl = h / [1.0, 2.0, 4.0][level];
            let (fp, fm) = (f(k, Dd::from(hl)), f(k, Dd::from(-hl)));
            if let Some(output) = fp.iter().chain(&fm).position(|v| !v.f64().is_finite()) {
                return Err(ChartError::NonFinite {
                    coordinate: Some(k),
                    output: output % rows,
                });
            }
            let width = Dd::from(2.0 * hl);
            d[level] = fp.iter().zip(&fm).map(|(a, b)| (*a - *b) / width).collect();
            sums[level] = fp.iter().zip(&fm).map(|(a, b)| *a + *b).collect();
            for i in 0..rows {
                mag[i] = mag[i].max(fp[i].f64().abs()).max(fm[i].f64().abs());
            }
        }
        let (three, fifteen) = (Dd::from(3.0), Dd::from(15.0));
        for i in 0..rows {
            let r1a = (Dd::from(4.0) * d[1][i] - d[0][i]) / three;
            let r1b = (Dd::from(4.0) * d[2][i] - d[1][i]) / three;
            let r2 = (Dd::from(16.0) * r1b - r1a) / fifteen;
            value[(i, k)] = r2.f64();
            lower[(i, k)] = (r2 - r1b).f64().abs();
            let comb = sums[0][i] - Dd::from(20.0) * sums[1][i] + Dd::from(64.0) * sums[2][i]
                - Dd::from(90.0) * f0[i];
            noise[i] = noise[i].max(comb.f64().abs() / 130.744_024_720_061_3);
        }
    }
    for (k, &h) in steps.iter().enumerate() {
        for i in 0..rows {
            let per_eval = (DD_EPS * mag[i]).max(noise[i]);
            error[(i, k)] = lower[(i, k)] + 297.0 / 45.0 * per_eval / h;
        }
    }
    Ok(NumJacobian { value, error })
}

/// `(d accel / d state-tangent, d accel / d input)` in the flat output layout (rows) and the
/// chart's coordinates (columns), by double-double central differences through the chart at `s`
/// projected onto the manifold (module doc), each with its error estimate.
///
/// Errors with [`ChartError::LinkShape`] on mismatched link vectors,
/// [`ChartError::LinkCountMismatch`] when the parameters have another number of links, and
/// [`ChartError::NonFinite`] if an evaluation is not finite (a singular tension system).
pub fn jacobians(
    p: &Params,
    s: &State,
    u: &Input,
) -> Result<(NumJacobian, NumJacobian), ChartError> {
    if s.q.len() != s.omega.len() {
        return Err(ChartError::LinkShape {
            q: s.q.len(),
            omega: s.omega.len(),
        });
    }
    if p.mi.len() != s.q.len() || p.li.len() != s.q.len() {
        return Err(ChartError::LinkCountMismatch {
            a: p.mi.len().min(p.li.len()),
            b: s.q.len(),
        });
    }
    let n = s.q.len();
    let dim = tangent_dim(n);
    let pd = ParamsDd::new(p);
    let base = StateDd::projected(s);
    let basis: Vec<(V3, V3)> = base.q.iter().map(tangent_basis).collect();
    let (f, m) = (Dd::from(u.f), V3::from(&u.m));
    let f0 = accel_flat(&pd, &base, f, &m);
    if let Some(output) = f0.iter().position(|v| !v.f64().is_finite()) {
        return Err(ChartError::NonFinite {
            coordinate: None,
            output,
        });
    }
    let additive = |x: f64| pow2_floor(HP_STEP * x.abs().max(1.0));
    let mut state_steps = vec![HP_STEP; dim];
    for j in 0..3 {
        state_steps[j] = additive(s.x[j]);
        state_steps[3 + j] = additive(s.v[j]);
        state_steps[9 + j] = additive(s.omega_body[j]);
    }
    for i in 0..n {
        let b = idx_domega(n, i);
        state_steps[b..b + 2].fill(additive(s.omega[i].norm()));
    }
    let state = differences(
        |k, h| {
            let mut delta = vec![ZERO; dim];
            delta[k] = h;
            accel_flat(&pd, &base.retract(&basis, &delta), f, &m)
        },
        &f0,
        &state_steps,
    )?;
    let input_steps: Vec<f64> = [u.f, u.m.x, u.m.y, u.m.z]
        .into_iter()
        .map(additive)
        .collect();
    debug_assert_eq!(input_steps.len(), INPUT_DIM);
    let input = differences(
        |k, h| {
            let mut du = [ZERO; INPUT_DIM];
            du[k] = h;
            let m1 = m.add(&V3([du[1], du[2], du[3]]));
            accel_flat(&pd, &base, f + du[0], &m1)
        },
        &f0,
        &input_steps,
    )?;
    Ok((state, input))
}
