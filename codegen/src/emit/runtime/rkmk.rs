//! One step of the simulator's RKMK4 as loops over links, for the modules whose unrolled `step`
//! and `step_jacobian` pass the build budget (quadcable-codegen's
//! `budget::UNROLLED_STEP_MAX_LINKS`).
//!
//! The step is that of quadcable-codegen's `declared/step.rs` (docs/generator.md, "Tangent
//! coordinates" and "Large n"): the same operations in the same order, written once over
//! [`Num`] so that it computes the step on [`Real`] and its derivative along one direction on
//! [`Dual`], whose rules are those of the generator's forward-mode derivative (`diff.rs`). The
//! forward dynamics are the module's, passed in as a closure. Every array has the size of its
//! const generic and every slice index is checked (`get`): no panic path.

use super::{cos, sin, sqrt, Real};
use core::ops::{Add, Mul, Neg, Sub};

type V3<T> = [T; 3];

/// The arithmetic the step is written in: [`Real`], or [`Dual`] for its derivative.
pub trait Num:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Neg<Output = Self>
{
    /// A constant (no derivative).
    fn constant(x: Real) -> Self;
    /// `1 / x`.
    fn recip(self) -> Self;
    /// `sqrt(x)`.
    fn sqrt(self) -> Self;
    /// `sin(x)`.
    fn sin(self) -> Self;
    /// `cos(x)`.
    fn cos(self) -> Self;
}

impl Num for Real {
    #[inline(always)]
    fn constant(x: Real) -> Self {
        x
    }
    #[inline(always)]
    fn recip(self) -> Self {
        1.0 / self
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        sqrt(self)
    }
    #[inline(always)]
    fn sin(self) -> Self {
        sin(self)
    }
    #[inline(always)]
    fn cos(self) -> Self {
        cos(self)
    }
}

/// A value `v` and its derivative `d` along one direction.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Dual {
    /// The value.
    pub v: Real,
    /// Its derivative.
    pub d: Real,
}

impl Add for Dual {
    type Output = Dual;
    #[inline(always)]
    fn add(self, b: Dual) -> Dual {
        Dual {
            v: self.v + b.v,
            d: self.d + b.d,
        }
    }
}

impl Sub for Dual {
    type Output = Dual;
    #[inline(always)]
    fn sub(self, b: Dual) -> Dual {
        Dual {
            v: self.v - b.v,
            d: self.d - b.d,
        }
    }
}

impl Mul for Dual {
    type Output = Dual;
    /// `d(a b) = da b + a db`.
    #[inline(always)]
    fn mul(self, b: Dual) -> Dual {
        Dual {
            v: self.v * b.v,
            d: self.d * b.v + self.v * b.d,
        }
    }
}

impl Neg for Dual {
    type Output = Dual;
    #[inline(always)]
    fn neg(self) -> Dual {
        Dual {
            v: -self.v,
            d: -self.d,
        }
    }
}

impl Num for Dual {
    #[inline(always)]
    fn constant(x: Real) -> Self {
        Dual { v: x, d: 0.0 }
    }
    /// `d(1/a) = -((1/a)^2 da)`.
    #[inline(always)]
    fn recip(self) -> Self {
        let r = 1.0 / self.v;
        Dual {
            v: r,
            d: -((r * r) * self.d),
        }
    }
    /// `d sqrt(a) = (0.5 (1 / sqrt(a))) da`.
    #[inline(always)]
    fn sqrt(self) -> Self {
        let s = sqrt(self.v);
        Dual {
            v: s,
            d: (0.5 * (1.0 / s)) * self.d,
        }
    }
    #[inline(always)]
    fn sin(self) -> Self {
        Dual {
            v: sin(self.v),
            d: cos(self.v) * self.d,
        }
    }
    #[inline(always)]
    fn cos(self) -> Self {
        Dual {
            v: cos(self.v),
            d: -(sin(self.v) * self.d),
        }
    }
}

/// A state of the chain, its fields named as the module's `State` (the emitted forward
/// dynamics' tangent reads it by those names).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chain<T, const N: usize> {
    /// Quadrotor position `x`.
    pub x: V3<T>,
    /// Quadrotor velocity `v`.
    pub v: V3<T>,
    /// Attitude `R`, rows.
    pub r: [V3<T>; 3],
    /// Body angular velocity `Omega`.
    pub omega_body: V3<T>,
    /// Link directions `q_i`.
    pub q: [V3<T>; N],
    /// Link angular velocities `omega_i`.
    pub omega: [V3<T>; N],
}

impl<const N: usize> Chain<Dual, N> {
    /// The values and the derivatives, each as a state.
    pub fn split(&self) -> (Chain<Real, N>, Chain<Real, N>) {
        let v = |a: &V3<Dual>| a.map(|x| x.v);
        let d = |a: &V3<Dual>| a.map(|x| x.d);
        (
            Chain {
                x: v(&self.x),
                v: v(&self.v),
                r: self.r.map(|row| v(&row)),
                omega_body: v(&self.omega_body),
                q: self.q.map(|a| v(&a)),
                omega: self.omega.map(|a| v(&a)),
            },
            Chain {
                x: d(&self.x),
                v: d(&self.v),
                r: self.r.map(|row| d(&row)),
                omega_body: d(&self.omega_body),
                q: self.q.map(|a| d(&a)),
                omega: self.omega.map(|a| d(&a)),
            },
        )
    }
}

/// What the step reads of the forward dynamics: `x_ddot`, `Omega_dot`, `omega_dot_i`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rates<T, const N: usize> {
    /// `x_ddot`.
    pub xdd: V3<T>,
    /// `Omega_dot`.
    pub omega_dot_body: V3<T>,
    /// `omega_dot_i`.
    pub omega_dot: [V3<T>; N],
}

impl<const N: usize> Rates<Real, N> {
    /// All zeros (the starting value the forward dynamics' tangent fills in).
    pub const ZERO: Self = Rates {
        xdd: [0.0; 3],
        omega_dot_body: [0.0; 3],
        omega_dot: [[0.0; 3]; N],
    };

    /// These values with the derivatives `d`.
    pub fn with(&self, d: &Rates<Real, N>) -> Rates<Dual, N> {
        let mut omega_dot = [[Dual::default(); 3]; N];
        for (o, (a, b)) in omega_dot
            .iter_mut()
            .zip(self.omega_dot.iter().zip(&d.omega_dot))
        {
            *o = join(*a, *b);
        }
        Rates {
            xdd: join(self.xdd, d.xdd),
            omega_dot_body: join(self.omega_dot_body, d.omega_dot_body),
            omega_dot,
        }
    }
}

/// An element of the step's algebra: `[dx, dv, theta_R, dOmega, (theta_i, phi_i)_i]`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Algebra<T, const N: usize> {
    dx: V3<T>,
    dv: V3<T>,
    theta_r: V3<T>,
    d_omega: V3<T>,
    theta: [V3<T>; N],
    phi: [V3<T>; N],
}

impl<T: Num, const N: usize> Algebra<T, N> {
    fn zero() -> Self {
        let z = [T::constant(0.0); 3];
        Algebra {
            dx: z,
            dv: z,
            theta_r: z,
            d_omega: z,
            theta: [z; N],
            phi: [z; N],
        }
    }

    /// `c x`, entry by entry.
    fn scaled(&self, c: T) -> Self {
        let s = |a: V3<T>| a.map(|x| c * x);
        Algebra {
            dx: s(self.dx),
            dv: s(self.dv),
            theta_r: s(self.theta_r),
            d_omega: s(self.d_omega),
            theta: self.theta.map(s),
            phi: self.phi.map(s),
        }
    }
}

/// `[f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2])]`, with literal indices (no bounds check).
#[inline(always)]
fn zip3<A: Copy, B: Copy, C>(a: [A; 3], b: [B; 3], f: impl Fn(A, B) -> C) -> [C; 3] {
    [f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2])]
}

/// The value `v` with the derivative `d`, entry by entry.
#[inline(always)]
fn join(v: V3<Real>, d: V3<Real>) -> V3<Dual> {
    zip3(v, d, |v, d| Dual { v, d })
}

#[inline(always)]
fn add<T: Num>(a: V3<T>, b: V3<T>) -> V3<T> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline(always)]
fn sub<T: Num>(a: V3<T>, b: V3<T>) -> V3<T> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline(always)]
fn scale<T: Num>(s: T, a: V3<T>) -> V3<T> {
    [s * a[0], s * a[1], s * a[2]]
}

#[inline(always)]
fn dot<T: Num>(a: V3<T>, b: V3<T>) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn cross<T: Num>(a: V3<T>, b: V3<T>) -> V3<T> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `a = sin t / t`, `b = (1 - cos t) / t^2` of `exp`, `c = (1 - (t/2) cot(t/2)) / t^2` of
/// `dexp^-1`, for `t = |w|` (`|w|^2` raised by `1e-30`: no branch).
fn factors<T: Num>(w: V3<T>) -> [T; 3] {
    let t2 = dot(w, w) + T::constant(1e-30);
    let half = T::constant(0.5) * t2.sqrt();
    let (sh, ch) = (half.sin(), half.cos());
    let rh = half.recip();
    let sinc = sh * rh;
    let a = sinc * ch;
    let b = T::constant(0.5) * sinc * sinc;
    let c = (T::constant(1.0) - half * ch * sh.recip()) * (T::constant(0.25) * rh * rh);
    [a, b, c]
}

/// `exp(hat(w)) v = v + a w x v + b w x (w x v)` (Rodrigues).
#[inline(always)]
fn rotate<T: Num>(w: V3<T>, a: T, b: T, v: V3<T>) -> V3<T> {
    let wv = cross(w, v);
    add(v, add(scale(a, wv), scale(b, cross(w, wv))))
}

/// `dexp^-1_{-w}(v) = v + w x v / 2 + c w x (w x v)`.
#[inline(always)]
fn dexpinv<T: Num>(w: V3<T>, c: T, v: V3<T>) -> V3<T> {
    let wv = cross(w, v);
    add(add(v, scale(T::constant(0.5), wv)), scale(c, cross(w, wv)))
}

/// The stage state `y0 exp(theta)`, with the factors of `theta_R` and of each `theta_i`.
fn stage<T: Num, const N: usize>(
    y0: &Chain<T, N>,
    th: &Algebra<T, N>,
) -> (Chain<T, N>, [T; 3], [[T; 3]; N]) {
    let fr = factors(th.theta_r);
    let fl = th.theta.map(factors);
    // R exp(hat(theta_R)), row by row: r exp(hat(w)) = r + a (r x w) + b ((r x w) x w).
    let (w, [a, b, _]) = (th.theta_r, fr);
    let r = y0.r.map(|row| {
        let rw = cross(row, w);
        add(row, add(scale(a, rw), scale(b, cross(rw, w))))
    });
    let mut q = y0.q;
    let mut omega = y0.omega;
    for i in 0..N {
        if let (Some(q), Some(omega), Some(&q0), Some(&w0), Some(&t), Some(&p), Some(&[a, b, _])) = (
            q.get_mut(i),
            omega.get_mut(i),
            y0.q.get(i),
            y0.omega.get(i),
            th.theta.get(i),
            th.phi.get(i),
            fl.get(i),
        ) {
            *q = rotate(t, a, b, q0);
            *omega = rotate(t, a, b, add(w0, p));
        }
    }
    let y = Chain {
        x: add(y0.x, th.dx),
        v: add(y0.v, th.dv),
        r,
        omega_body: add(y0.omega_body, th.d_omega),
        q,
        omega,
    };
    (y, fr, fl)
}

/// The algebra velocity at `y0 exp(theta)`, `dexp^-1` applied.
fn velocity<T: Num, const N: usize>(
    y0: &Chain<T, N>,
    th: &Algebra<T, N>,
    fd: &mut impl FnMut(&Chain<T, N>) -> Rates<T, N>,
) -> Algebra<T, N> {
    let (y, fr, fl) = stage(y0, th);
    let acc = fd(&y);
    let mut k = Algebra {
        dx: y.v,
        dv: acc.xdd,
        theta_r: dexpinv(th.theta_r, fr[2], y.omega_body),
        d_omega: acc.omega_dot_body,
        theta: th.theta,
        phi: th.phi,
    };
    for i in 0..N {
        if let (
            Some(kt),
            Some(kp),
            Some(&t),
            Some(&p),
            Some(&[a, b, c]),
            Some(&w0),
            Some(&q0),
            Some(&od),
        ) = (
            k.theta.get_mut(i),
            k.phi.get_mut(i),
            th.theta.get(i),
            th.phi.get(i),
            fl.get(i),
            y0.omega.get(i),
            y0.q.get(i),
            acc.omega_dot.get(i),
        ) {
            *kt = dexpinv(t, c, add(w0, p));
            let back = rotate(t, -a, b, od);
            *kp = sub(back, scale(dot(q0, back), q0));
        }
    }
    k
}

/// One classical RK4 step of size `h` in the algebra, `theta = h (k1 + 2 k2 + 2 k3 + k4) / 6`
/// with `k_j` the velocity at `y0 exp(h a_j k_(j-1))`, `a = (0, 1/2, 1/2, 1)`: the state at
/// `y0 exp(theta)`. `fd` is the forward dynamics at a state.
#[allow(
    clippy::excessive_precision,
    reason = "the decimal of 1/6 the unrolled step writes, rounded to `Real` as it is"
)]
pub fn rkmk4<T: Num, const N: usize>(
    y0: &Chain<T, N>,
    h: T,
    mut fd: impl FnMut(&Chain<T, N>) -> Rates<T, N>,
) -> Chain<T, N> {
    let half = T::constant(0.5) * h;
    let k1 = velocity(y0, &Algebra::zero(), &mut fd);
    let k2 = velocity(y0, &k1.scaled(half), &mut fd);
    let k3 = velocity(y0, &k2.scaled(half), &mut fd);
    let k4 = velocity(y0, &k3.scaled(h), &mut fd);
    let sixth = h * T::constant(0.16666666666666666);
    let two = T::constant(2.0);
    let sum = |a: V3<T>, b: V3<T>, c: V3<T>, d: V3<T>| {
        zip3(
            zip3(a, d, |a, d| a + d),
            zip3(b, c, |b, c| b + c),
            |ad, bc| sixth * (ad + two * bc),
        )
    };
    let mut th = Algebra {
        dx: sum(k1.dx, k2.dx, k3.dx, k4.dx),
        dv: sum(k1.dv, k2.dv, k3.dv, k4.dv),
        theta_r: sum(k1.theta_r, k2.theta_r, k3.theta_r, k4.theta_r),
        d_omega: sum(k1.d_omega, k2.d_omega, k3.d_omega, k4.d_omega),
        theta: k1.theta,
        phi: k1.phi,
    };
    for i in 0..N {
        let pick = |a: &[V3<T>; N]| a.get(i).copied();
        let (t, p) = (th.theta.get_mut(i), th.phi.get_mut(i));
        if let (Some(t), Some(a), Some(b), Some(c), Some(d)) = (
            t,
            pick(&k1.theta),
            pick(&k2.theta),
            pick(&k3.theta),
            pick(&k4.theta),
        ) {
            *t = sum(a, b, c, d);
        }
        if let (Some(p), Some(a), Some(b), Some(c), Some(d)) = (
            p,
            pick(&k1.phi),
            pick(&k2.phi),
            pick(&k3.phi),
            pick(&k4.phi),
        ) {
            *p = sum(a, b, c, d);
        }
    }
    stage(y0, &th).0
}

/// The documented orthonormal basis `(b1, b2)` of the plane perpendicular to a unit `q`
/// (quadcable-codegen's `model::tangent_basis`, `q_3 >= 0` on the north branch).
fn tangent_basis(q: V3<Real>) -> (V3<Real>, V3<Real>) {
    let up = 1.0 / (1.0 + q[2]);
    let dn = 1.0 / (1.0 - q[2]);
    let (q1, q2) = (q[0], q[1]);
    if q[2] >= 0.0 {
        (
            [1.0 - q1 * q1 * up, -(q1 * q2 * up), -q1],
            [-(q1 * q2 * up), 1.0 - q2 * q2 * up, -q2],
        )
    } else {
        (
            [1.0 - q1 * q1 * dn, -(q1 * q2 * dn), q1],
            [q1 * q2 * dn, q2 * q2 * dn - 1.0, -q2],
        )
    }
}

/// `R hat(w)`, the products in the order of quadcable-codegen's `la::mat_mul`.
fn r_hat(r: &[V3<Real>; 3], w: V3<Real>) -> [V3<Real>; 3] {
    let h = [[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]];
    r.map(|row| {
        let (a, b, c) = (h[0], h[1], h[2]);
        [
            row[0] * a[0] + row[1] * b[0] + row[2] * c[0],
            row[0] * a[1] + row[1] * b[1] + row[2] * c[1],
            row[0] * a[2] + row[1] * b[2] + row[2] * c[2],
        ]
    })
}

/// `d[k]`, or zero past its end.
#[inline(always)]
fn at(d: &[Real], k: usize) -> Real {
    d.get(k).copied().unwrap_or(0.0)
}

/// The state `y` moving along the tangent direction `d` (state tangent coordinates
/// `[dx, dv, eta, dOmega, xi_i, domega_i]` of docs/generator.md, "Tangent coordinates"):
/// `dR = R hat(eta)`, `dq_i = xi x q_i`, `domega_i = xi x omega_i + w` with
/// `xi = b1 xi_i[0] + b2 xi_i[1]`, `w = b1 domega_i[0] + b2 domega_i[1]`.
pub fn seeded<const N: usize>(y: &Chain<Real, N>, d: &[Real]) -> Chain<Dual, N> {
    let v3 = |k: usize| [at(d, k), at(d, k + 1), at(d, k + 2)];
    let dr = r_hat(&y.r, v3(6));
    let mut q = [[Dual::default(); 3]; N];
    let mut omega = [[Dual::default(); 3]; N];
    for i in 0..N {
        if let (Some(qd), Some(od), Some(&q0), Some(&w0)) =
            (q.get_mut(i), omega.get_mut(i), y.q.get(i), y.omega.get(i))
        {
            let (b1, b2) = tangent_basis(q0);
            let xi = add(scale(at(d, 12 + 2 * i), b1), scale(at(d, 13 + 2 * i), b2));
            let w = add(
                scale(at(d, 12 + 2 * N + 2 * i), b1),
                scale(at(d, 13 + 2 * N + 2 * i), b2),
            );
            *qd = join(q0, cross(xi, q0));
            *od = join(w0, add(cross(xi, w0), w));
        }
    }
    Chain {
        x: join(y.x, v3(0)),
        v: join(y.v, v3(3)),
        r: zip3(y.r, dr, join),
        omega_body: join(y.omega_body, v3(9)),
        q,
        omega,
    }
}

/// The tangent coordinates at the state `y.v` of its derivative `y.d` into `rows`
/// (`12 + 4 N` of them): `eta = vee(R^T dR)`, `xi = q x dq`, `w = domega - xi x omega` in the
/// basis of `q`.
pub fn tangent_rows<const N: usize>(y: &Chain<Dual, N>, rows: &mut [Real]) {
    let (v, d) = y.split();
    let mut put = |k: usize, x: Real| {
        if let Some(slot) = rows.get_mut(k) {
            *slot = x;
        }
    };
    for (k, ((x, v), w)) in d.x.into_iter().zip(d.v).zip(d.omega_body).enumerate() {
        put(k, x);
        put(3 + k, v);
        put(9 + k, w);
    }
    let (r, dr) = (v.r, d.r);
    // R^T dR, written out: `m[i][j] = sum_k R[k][i] dR[k][j]`.
    let m = [
        [
            r[0][0] * dr[0][0] + r[1][0] * dr[1][0] + r[2][0] * dr[2][0],
            r[0][0] * dr[0][1] + r[1][0] * dr[1][1] + r[2][0] * dr[2][1],
            r[0][0] * dr[0][2] + r[1][0] * dr[1][2] + r[2][0] * dr[2][2],
        ],
        [
            r[0][1] * dr[0][0] + r[1][1] * dr[1][0] + r[2][1] * dr[2][0],
            r[0][1] * dr[0][1] + r[1][1] * dr[1][1] + r[2][1] * dr[2][1],
            r[0][1] * dr[0][2] + r[1][1] * dr[1][2] + r[2][1] * dr[2][2],
        ],
        [
            r[0][2] * dr[0][0] + r[1][2] * dr[1][0] + r[2][2] * dr[2][0],
            r[0][2] * dr[0][1] + r[1][2] * dr[1][1] + r[2][2] * dr[2][1],
            r[0][2] * dr[0][2] + r[1][2] * dr[1][2] + r[2][2] * dr[2][2],
        ],
    ];
    put(6, 0.5 * (m[2][1] - m[1][2]));
    put(7, 0.5 * (m[0][2] - m[2][0]));
    put(8, 0.5 * (m[1][0] - m[0][1]));
    for i in 0..N {
        if let (Some(&q), Some(&dq), Some(&w), Some(&dw)) =
            (v.q.get(i), d.q.get(i), v.omega.get(i), d.omega.get(i))
        {
            let (b1, b2) = tangent_basis(q);
            let xi = cross(q, dq);
            put(12 + 2 * i, dot(b1, xi));
            put(13 + 2 * i, dot(b2, xi));
            let rate = sub(dw, cross(xi, w));
            put(12 + 2 * N + 2 * i, dot(b1, rate));
            put(13 + 2 * N + 2 * i, dot(b2, rate));
        }
    }
}
