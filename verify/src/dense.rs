//! Forward dynamics by the paper's coordinate-free matrix form, eq. (ELwm), assembled as one dense
//! `(3+3n) x (3+3n)` system in `[xdd, omega_dot_1..omega_dot_n]` and solved with faer's LU with
//! partial pivoting. This is the reference the generated code is checked against.
//!
//! The solution is that of eq. (ELwm) at the nearest point of the manifold (`q_i / |q_i|`,
//! `omega_i` without its `q_i` component; see [`solve_elwm`]), which is smooth nearby and keeps
//! `|q_i|` and `q_i . omega_i` invariant, so integrators may call this slightly off the manifold;
//! callers that read user input check it with [`crate::case::validation::validate`]. Accuracy:
//! `xdd` and `omega_dot_i` are correctly rounded in all tests (docs/paper-notes.md).

use faer::linalg::solvers::Solve;
use faer::Mat;
use nalgebra::{Matrix3, Vector3};

use crate::case::validation::{check_finite_accel, check_structure, ModelError};
use crate::model::{Accel, Input, Params, State};

/// The inertia values of eq. (Mij): `M00 = m + sum m_i`, `M0i = S_i l_i`, `Mij = S_max(i,j) l_i l_j`
/// with the tail sums `S_i = sum_{a>=i} m_a`.
#[derive(Clone, Debug, PartialEq)]
pub struct InertiaValues {
    /// `M00 = m + sum_i m_i`.
    pub m00: f64,
    /// Tail sums `S_i = sum_{a>=i} m_a`, index `i-1`.
    pub tail: Vec<f64>,
    /// Link lengths `l_i`, index `i-1`.
    pub l: Vec<f64>,
}

impl InertiaValues {
    /// Computes `M00` and the tail sums from the parameters (0-based link indices below).
    pub fn new(p: &Params) -> Self {
        let n = p.mi.len();
        let mut tail = vec![0.0; n];
        let mut acc = 0.0;
        for i in (0..n).rev() {
            acc += p.mi[i];
            tail[i] = acc;
        }
        Self {
            m00: p.m + acc,
            tail,
            l: p.li.clone(),
        }
    }

    /// `M_{0i} = M_{i0} = (sum_{a>=i} m_a) l_i` for the 0-based link index `i`, eq. (Mij).
    pub fn m0(&self, i: usize) -> f64 {
        self.tail[i] * self.l[i]
    }

    /// `M_ij = (sum_{a>=max(i,j)} m_a) l_i l_j` for 0-based link indices, eq. (Mij).
    pub fn mij(&self, i: usize, j: usize) -> f64 {
        self.tail[i.max(j)] * self.l[i] * self.l[j]
    }
}

fn put3(a: &mut Mat<f64>, r0: usize, c0: usize, b: &Matrix3<f64>) {
    for r in 0..3 {
        for c in 0..3 {
            a[(r0 + r, c0 + c)] = b[(r, c)];
        }
    }
}

/// The literal matrix and right-hand side of eq. (ELwm), unknowns `[xdd, omega_dot_1..n]`:
/// row 0: `M00 xdd - sum_j M0j hat(q_j) wdot_j = sum_j M0j |w_j|^2 q_j - f R e3 + M00 g e3`;
/// row i: `M_i0 hat(q_i) xdd + M_ii wdot_i - sum_{j!=i} M_ij hat(q_i) hat(q_j) wdot_j
///         = sum_{j!=i} M_ij |w_j|^2 hat(q_i) q_j + (sum_{a>=i} m_a) g l_i hat(q_i) e3`.
///
/// # Panics
/// If the lengths of `p.li`, `s.q`, `s.omega` differ from `p.mi` (see [`check_structure`]).
pub fn elwm_system(p: &Params, s: &State, u: &Input) -> (Mat<f64>, Vec<f64>) {
    let n = p.mi.len();
    let dim = 3 + 3 * n;
    let iv = InertiaValues::new(p);
    let e3 = Vector3::z();
    let hats: Vec<Matrix3<f64>> = s.q.iter().map(|q| q.cross_matrix()).collect();
    let w2: Vec<f64> = s.omega.iter().map(|w| w.norm_squared()).collect();
    let mut a = Mat::<f64>::zeros(dim, dim);
    let mut b = vec![0.0; dim];

    // Row 0, eq. (ELwm) first block row.
    put3(&mut a, 0, 0, &(Matrix3::identity() * iv.m00));
    let mut b0 = -u.f * (s.r * e3) + iv.m00 * p.g * e3;
    for j in 0..n {
        put3(&mut a, 0, 3 + 3 * j, &(-iv.m0(j) * hats[j]));
        b0 += iv.m0(j) * w2[j] * s.q[j];
    }
    b[..3].copy_from_slice(b0.as_slice());

    // Rows i = 1..n.
    for i in 0..n {
        let r0 = 3 + 3 * i;
        put3(&mut a, r0, 0, &(iv.m0(i) * hats[i]));
        let mut bi = iv.tail[i] * p.g * iv.l[i] * (hats[i] * e3);
        for j in 0..n {
            if j == i {
                put3(&mut a, r0, r0, &(Matrix3::identity() * iv.mij(i, i)));
            } else {
                put3(&mut a, r0, 3 + 3 * j, &(-iv.mij(i, j) * hats[i] * hats[j]));
                bi += iv.mij(i, j) * w2[j] * (hats[i] * s.q[j]);
            }
        }
        b[r0..r0 + 3].copy_from_slice(bi.as_slice());
    }
    (a, b)
}

/// Arithmetic of the ELwm residual: `f64`, or double-double for the refinement.
pub trait Real:
    Copy + std::ops::Add<Output = Self> + std::ops::Sub<Output = Self> + std::ops::Mul<Output = Self>
{
    /// Exact conversion from `f64`.
    fn of(x: f64) -> Self;
    /// Rounding to `f64`.
    fn to_f64(self) -> f64;
    /// `1 / sqrt(self)` (used to normalise `q_i`).
    fn rsqrt(self) -> Self;
}

impl Real for f64 {
    fn of(x: f64) -> Self {
        x
    }
    fn to_f64(self) -> f64 {
        self
    }
    fn rsqrt(self) -> Self {
        1.0 / self.sqrt()
    }
}

/// Double-double number `hi + lo` (about 32 significant digits), enough to evaluate the ELwm
/// residual without the rounding errors of the f64 assembly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DoubleDouble {
    hi: f64,
    lo: f64,
}

fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

fn quick_two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    (s, b - (s - a))
}

impl std::ops::Add for DoubleDouble {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        let (s1, s2) = two_sum(self.hi, o.hi);
        let (t1, t2) = two_sum(self.lo, o.lo);
        let (s1, s2) = quick_two_sum(s1, s2 + t1);
        let (hi, lo) = quick_two_sum(s1, s2 + t2);
        Self { hi, lo }
    }
}

impl std::ops::Sub for DoubleDouble {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        self + Self {
            hi: -o.hi,
            lo: -o.lo,
        }
    }
}

impl std::ops::Mul for DoubleDouble {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        let p = self.hi * o.hi;
        let e = self.hi.mul_add(o.hi, -p);
        let e = e + (self.hi * o.lo + self.lo * o.hi);
        let (hi, lo) = quick_two_sum(p, e);
        Self { hi, lo }
    }
}

impl Real for DoubleDouble {
    fn of(x: f64) -> Self {
        Self { hi: x, lo: 0.0 }
    }
    fn to_f64(self) -> f64 {
        self.hi + self.lo
    }
    fn rsqrt(self) -> Self {
        // Two Newton steps y <- y (3 - a y^2) / 2 from the f64 estimate (quadratic convergence).
        let mut y = Self::of(1.0 / self.hi.sqrt());
        for _ in 0..2 {
            let ay2 = self * y * y;
            y = y * (Self::of(1.5) - Self::of(0.5) * ay2);
        }
        y
    }
}

type V<T> = [T; 3];

fn vof<T: Real>(v: &Vector3<f64>) -> V<T> {
    [T::of(v[0]), T::of(v[1]), T::of(v[2])]
}

fn cross<T: Real>(a: &V<T>, b: &V<T>) -> V<T> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot<T: Real>(a: &V<T>, b: &V<T>) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn axpy<T: Real>(acc: &mut V<T>, s: T, x: &V<T>) {
    for k in 0..3 {
        acc[k] = acc[k] + s * x[k];
    }
}

/// Residual `b - A z` of eq. (ELwm) at `z = [xdd, omega_dot_1..n]`, evaluated in the arithmetic `T`
/// directly from the inputs (no assembled matrix), at the nearest point of the manifold
/// (`q_i / |q_i|`, `omega_i` without its component along `q_i`, computed in `T`), term by term
/// as printed:
/// row 0: `sum_j M0j |w_j|^2 q_j - f R e3 + M00 g e3 - M00 xdd + sum_j M0j q_j x wdot_j`;
/// row i: `sum_{j!=i} M_ij |w_j|^2 q_i x q_j + S_i g l_i q_i x e3 - M_i0 q_i x xdd - M_ii wdot_i
///         + sum_{j!=i} M_ij q_i x (q_j x wdot_j)`.
///
/// # Panics
/// If `z.len() != 3 + 3n` or the lengths of `p` and `s` disagree (see [`check_structure`]).
pub fn elwm_residual<T: Real>(p: &Params, s: &State, u: &Input, z: &[f64]) -> Vec<f64> {
    let n = p.mi.len();
    let zero = T::of(0.0);
    let mut tail = vec![zero; n];
    let mut acc = zero;
    for i in (0..n).rev() {
        acc = acc + T::of(p.mi[i]);
        tail[i] = acc;
    }
    let m00 = T::of(p.m) + acc;
    let l: Vec<T> = p.li.iter().map(|&x| T::of(x)).collect();
    let m0 = |i: usize| tail[i] * l[i];
    let mij = |i: usize, j: usize| tail[i.max(j)] * l[i] * l[j];
    // Project onto the manifold in T: the ELwm matrix is ill-conditioned in directions that
    // leave the manifold (docs/paper-notes.md), so even |q_i| - 1 ~ 1e-16 would matter.
    let q: Vec<V<T>> =
        s.q.iter()
            .map(|qi| {
                let qt = vof::<T>(qi);
                let inv = dot(&qt, &qt).rsqrt();
                [qt[0] * inv, qt[1] * inv, qt[2] * inv]
            })
            .collect();
    let w2: Vec<T> = s
        .omega
        .iter()
        .zip(&q)
        .map(|(wi, qi)| {
            let wt = vof::<T>(wi);
            let along = dot(qi, &wt);
            let mut wp = wt;
            axpy(&mut wp, zero - along, qi);
            dot(&wp, &wp)
        })
        .collect();
    let xdd: V<T> = [T::of(z[0]), T::of(z[1]), T::of(z[2])];
    let wd: Vec<V<T>> = (0..n)
        .map(|j| {
            [
                T::of(z[3 + 3 * j]),
                T::of(z[4 + 3 * j]),
                T::of(z[5 + 3 * j]),
            ]
        })
        .collect();
    // q_j x wdot_j = hat(q_j) wdot_j.
    let qw: Vec<V<T>> = (0..n).map(|j| cross(&q[j], &wd[j])).collect();
    let g = T::of(p.g);
    let re3: V<T> = [T::of(s.r[(0, 2)]), T::of(s.r[(1, 2)]), T::of(s.r[(2, 2)])];
    let e3: V<T> = [zero, zero, T::of(1.0)];
    let mut out = vec![0.0; 3 + 3 * n];

    let mut r0 = [zero; 3];
    axpy(&mut r0, T::of(-u.f), &re3);
    axpy(&mut r0, m00 * g, &e3);
    axpy(&mut r0, T::of(-1.0) * m00, &xdd);
    for j in 0..n {
        axpy(&mut r0, m0(j) * w2[j], &q[j]);
        axpy(&mut r0, m0(j), &qw[j]);
    }
    for k in 0..3 {
        out[k] = r0[k].to_f64();
    }
    for i in 0..n {
        let mut ri = [zero; 3];
        axpy(&mut ri, tail[i] * g * l[i], &cross(&q[i], &e3));
        axpy(&mut ri, T::of(-1.0) * m0(i), &cross(&q[i], &xdd));
        axpy(&mut ri, T::of(-1.0) * mij(i, i), &wd[i]);
        for j in 0..n {
            if j != i {
                axpy(&mut ri, mij(i, j) * w2[j], &cross(&q[i], &q[j]));
                axpy(&mut ri, mij(i, j), &cross(&q[i], &qw[j]));
            }
        }
        for k in 0..3 {
            out[3 + 3 * i + k] = ri[k].to_f64();
        }
    }
    out
}

/// Largest number of refinement steps of [`solve_elwm`].
pub const MAX_REFINEMENT_STEPS: usize = 4;

/// Solves eq. (ELwm) for `[xdd, omega_dot_1..n]` with faer's LU with partial pivoting, refined
/// with residuals evaluated in double-double ([`elwm_residual`]).
///
/// The f64 matrix is equilibrated first (block row `i` and block column `i` divided by `l_i`, so
/// every entry is a mass and the unknowns `l_i omega_dot_i` are accelerations). Even so the
/// joint-space matrix of a long chain with two decades of mass and length ratios has a condition
/// number of about 1e3 (n = 12) to 1e5 (n = 64), and (ELwm) is ill-conditioned in directions
/// leaving the manifold, so a plain f64 solve lost up to six digits in the tests. The refinement
/// `z += A^{-1} (b - A z)`, with the residual of the exact system at the nearest manifold point,
/// recovers them (2-3 steps).
pub fn solve_elwm(p: &Params, s: &State, u: &Input) -> Result<Vec<f64>, ModelError> {
    let n = p.mi.len();
    let dim = 3 + 3 * n;
    let (mut a, _) = elwm_system(p, s, u);
    // scale[k] = 1 for the xdd block, 1/l_i for block i.
    let scale: Vec<f64> = (0..dim)
        .map(|k| if k < 3 { 1.0 } else { 1.0 / p.li[(k - 3) / 3] })
        .collect();
    for r in 0..dim {
        for c in 0..dim {
            a[(r, c)] *= scale[r] * scale[c];
        }
    }
    let lu = a.partial_piv_lu();
    // The matrix is nonsingular for every valid input (docs/paper-notes.md); an exactly zero or
    // non-finite pivot means the input was not valid (e.g. far off the manifold).
    for k in 0..dim {
        let d = lu.U()[(k, k)];
        if !d.is_finite() || d == 0.0 {
            return Err(ModelError::Singular {
                what: "ELwm matrix".into(),
            });
        }
    }
    // Solves A dz = r through the equilibrated factorisation: dz = D (D A D)^{-1} D r.
    let correction = |r: &[f64]| -> Vec<f64> {
        let rhs = Mat::<f64>::from_fn(dim, 1, |k, _| r[k] * scale[k]);
        let y = lu.solve(&rhs);
        (0..dim).map(|k| y[(k, 0)] * scale[k]).collect()
    };
    let mut z = vec![0.0; dim];
    let mut r = elwm_residual::<DoubleDouble>(p, s, u, &z);
    for _ in 0..=MAX_REFINEMENT_STEPS {
        let dz = correction(&r);
        let mut changed = false;
        for k in 0..dim {
            let new = z[k] + dz[k];
            changed |= new != z[k];
            z[k] = new;
        }
        if !changed || z.iter().any(|x| !x.is_finite()) {
            break;
        }
        r = elwm_residual::<DoubleDouble>(p, s, u, &z);
    }
    Ok(z)
}

/// Body angular acceleration by eq. (Wdot): `Omega_dot = J^{-1} (M - Omega x J Omega)`.
pub fn omega_dot_body(p: &Params, s: &State, u: &Input) -> Result<Vector3<f64>, ModelError> {
    let w = s.omega_body;
    let rhs = u.m - w.cross(&(p.j * w));
    p.j.lu()
        .solve(&rhs)
        .ok_or_else(|| ModelError::Singular { what: "J".into() })
}

/// Link tensions from Newton's law on the point masses, from the outboard end inward:
/// `T_{n+1} = 0`, `T_i = q_i . (T_{i+1} q_{i+1} + m_i (g e3 - a_i))` with
/// `a_i = xdd + sum_{a<=i} l_a qdd_a` the acceleration of `m_i`.
///
/// # Panics
/// If `s.q` or `qdd` is shorter than `p.mi`.
pub fn tensions(p: &Params, s: &State, xdd: &Vector3<f64>, qdd: &[Vector3<f64>]) -> Vec<f64> {
    let n = p.mi.len();
    let ge3 = p.g * Vector3::z();
    let mut acc = Vec::with_capacity(n);
    let mut a = *xdd;
    for (l, qdd_i) in p.li.iter().zip(qdd) {
        a += *l * qdd_i;
        acc.push(a);
    }
    let mut t = vec![0.0; n];
    let mut outer = Vector3::zeros(); // T_{i+1} q_{i+1}
    for i in (0..n).rev() {
        t[i] = s.q[i].dot(&(outer + p.mi[i] * (ge3 - acc[i])));
        outer = t[i] * s.q[i];
    }
    t
}

/// Forward dynamics by eq. (ELwm) (dense solve), eq. (Wdot), `qdd_i = -hat(q_i) wdot_i - |w_i|^2 q_i`
/// and the tensions of [`tensions`].
pub fn forward_dynamics(p: &Params, s: &State, u: &Input) -> Result<Accel, ModelError> {
    check_structure(p, s, u)?;
    let n = p.mi.len();
    let z = solve_elwm(p, s, u)?;
    let xdd = Vector3::new(z[0], z[1], z[2]);
    let omega_dot: Vec<Vector3<f64>> = (0..n)
        .map(|i| Vector3::new(z[3 + 3 * i], z[4 + 3 * i], z[5 + 3 * i]))
        .collect();
    let qdd: Vec<Vector3<f64>> = (0..n)
        .map(|i| -s.q[i].cross(&omega_dot[i]) - s.omega[i].norm_squared() * s.q[i])
        .collect();
    let tension = tensions(p, s, &xdd, &qdd);
    let accel = Accel {
        xdd,
        omega_dot_body: omega_dot_body(p, s, u)?,
        omega_dot,
        qdd,
        tension,
    };
    check_finite_accel(&accel)?;
    Ok(accel)
}
