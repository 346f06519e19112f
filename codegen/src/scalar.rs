//! The scalar trait the model is written against: `f64` evaluates it, [`Sym`] traces it.

use std::ops::{Add, Div, Mul, Neg, Sub};

use crate::expr::Sym;

/// A field-like scalar with the few functions the model and controller need.
pub trait Scalar:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// A constant.
    fn from_f64(c: f64) -> Self;
    /// `1 / self`.
    fn recip(self) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Sine.
    fn sin(self) -> Self;
    /// Cosine.
    fn cos(self) -> Self;
    /// `if c >= 0 { a } else { b }`, without branching in traced code.
    fn select(c: Self, a: Self, b: Self) -> Self;

    /// Zero.
    fn zero() -> Self {
        Self::from_f64(0.0)
    }
    /// One.
    fn one() -> Self {
        Self::from_f64(1.0)
    }
}

impl Scalar for f64 {
    fn from_f64(c: f64) -> f64 {
        c
    }
    fn recip(self) -> f64 {
        1.0 / self
    }
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    fn sin(self) -> f64 {
        f64::sin(self)
    }
    fn cos(self) -> f64 {
        f64::cos(self)
    }
    fn select(c: f64, a: f64, b: f64) -> f64 {
        if c >= 0.0 {
            a
        } else {
            b
        }
    }
}

impl Scalar for Sym {
    fn from_f64(c: f64) -> Sym {
        Sym::constant(c)
    }
    fn recip(self) -> Sym {
        Sym::recip(self)
    }
    fn sqrt(self) -> Sym {
        Sym::sqrt(self)
    }
    fn sin(self) -> Sym {
        Sym::sin(self)
    }
    fn cos(self) -> Sym {
        Sym::cos(self)
    }
    fn select(c: Sym, a: Sym, b: Sym) -> Sym {
        Sym::select(c, a, b)
    }
}

/// A 3-vector of scalars.
pub type V3<S> = [S; 3];
/// A 3x3 matrix of scalars, as rows.
pub type M3<S> = [[S; 3]; 3];

/// Small vector algebra over any [`Scalar`].
pub mod la {
    use super::{Scalar, M3, V3};

    /// `a + b`.
    pub fn add<S: Scalar>(a: V3<S>, b: V3<S>) -> V3<S> {
        [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
    }
    /// `a - b`.
    pub fn sub<S: Scalar>(a: V3<S>, b: V3<S>) -> V3<S> {
        [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
    }
    /// `s a`.
    pub fn scale<S: Scalar>(s: S, a: V3<S>) -> V3<S> {
        [s * a[0], s * a[1], s * a[2]]
    }
    /// `a . b`.
    pub fn dot<S: Scalar>(a: V3<S>, b: V3<S>) -> S {
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    }
    /// `a x b`.
    pub fn cross<S: Scalar>(a: V3<S>, b: V3<S>) -> V3<S> {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    }
    /// `A v`.
    pub fn mat_vec<S: Scalar>(a: &M3<S>, v: V3<S>) -> V3<S> {
        [dot(a[0], v), dot(a[1], v), dot(a[2], v)]
    }
    /// `A^T v`.
    pub fn mat_t_vec<S: Scalar>(a: &M3<S>, v: V3<S>) -> V3<S> {
        let col = |j: usize| [a[0][j], a[1][j], a[2][j]];
        [dot(col(0), v), dot(col(1), v), dot(col(2), v)]
    }
    /// `A B`.
    pub fn mat_mul<S: Scalar>(a: &M3<S>, b: &M3<S>) -> M3<S> {
        let mut out = [[S::zero(); 3]; 3];
        for (i, row) in out.iter_mut().enumerate() {
            for (j, cell) in row.iter_mut().enumerate() {
                *cell = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
            }
        }
        out
    }
    /// The hat map: `hat(w) v = w x v`.
    pub fn hat<S: Scalar>(w: V3<S>) -> M3<S> {
        let z = S::zero();
        [[z, -w[2], w[1]], [w[2], z, -w[0]], [-w[1], w[0], z]]
    }
    /// Inverse of a symmetric 3x3 matrix by cofactors (the caller checks positivity).
    pub fn inverse<S: Scalar>(a: &M3<S>) -> M3<S> {
        let c = |i: usize, j: usize| {
            let (r0, r1) = ((i + 1) % 3, (i + 2) % 3);
            let (c0, c1) = ((j + 1) % 3, (j + 2) % 3);
            a[r0][c0] * a[r1][c1] - a[r0][c1] * a[r1][c0]
        };
        let cof = [
            [c(0, 0), c(0, 1), c(0, 2)],
            [c(1, 0), c(1, 1), c(1, 2)],
            [c(2, 0), c(2, 1), c(2, 2)],
        ];
        let det = a[0][0] * cof[0][0] + a[0][1] * cof[0][1] + a[0][2] * cof[0][2];
        let inv_det = det.recip();
        let mut out = [[S::zero(); 3]; 3];
        for (i, row) in out.iter_mut().enumerate() {
            for (j, cell) in row.iter_mut().enumerate() {
                *cell = cof[j][i] * inv_det;
            }
        }
        out
    }
}
