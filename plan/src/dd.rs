//! Double-double arithmetic: an unevaluated sum `hi + lo`, `|lo| <= ulp(hi) / 2`, about 106
//! bits. The minimum-derivative system in derivative unknowns has a condition number that grows
//! like `4^K` (the Pascal maps between a knot's derivatives and the Bernstein coefficients of its
//! two segments), beyond what `f64` resolves from `K = 14` on; it is formed and solved in this
//! arithmetic and only the Bernstein coefficients are rounded to `f64`.

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};

/// `hi + lo`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Dd {
    hi: f64,
    lo: f64,
}

impl Dd {
    /// Zero.
    pub const ZERO: Dd = Dd { hi: 0.0, lo: 0.0 };
    /// One.
    pub const ONE: Dd = Dd { hi: 1.0, lo: 0.0 };

    /// `x` exactly.
    pub fn new(x: f64) -> Dd {
        Dd { hi: x, lo: 0.0 }
    }

    /// The nearest `f64`.
    pub fn to_f64(self) -> f64 {
        self.hi + self.lo
    }

    /// The leading part (for comparisons and magnitudes).
    pub fn hi(self) -> f64 {
        self.hi
    }

    fn two_sum(a: f64, b: f64) -> Dd {
        let s = a + b;
        let v = s - a;
        Dd {
            hi: s,
            lo: (a - (s - v)) + (b - v),
        }
    }

    fn quick(a: f64, b: f64) -> Dd {
        let s = a + b;
        Dd {
            hi: s,
            lo: b - (s - a),
        }
    }

    /// `self * 2^e`, exact.
    pub fn ldexp(self, e: i32) -> Dd {
        let f = 2f64.powi(e);
        Dd {
            hi: self.hi * f,
            lo: self.lo * f,
        }
    }

    /// `self + t (o - self)` for an `f64` weight `t` in `[0, 1]`, with the low parts added in
    /// `f64` (their error, `eps` of the low parts, is `eps^2` of the operands, the absolute
    /// accuracy the derivatives' differences need): about half the work of the exact operations,
    /// for de Casteljau's triangle.
    pub fn lerp(self, o: Dd, t: f64) -> Dd {
        let d = Dd::two_sum(o.hi, -self.hi);
        let d_lo = d.lo + (o.lo - self.lo);
        let p = t * d.hi;
        let p_lo = t.mul_add(d.hi, -p) + t * d_lo;
        let s = Dd::two_sum(self.hi, p);
        Dd::quick(s.hi, s.lo + (self.lo + p_lo))
    }

    /// The square root (one Newton step on the `f64` root).
    pub fn sqrt(self) -> Dd {
        if self.hi <= 0.0 {
            return Dd::ZERO;
        }
        let x = self.hi.sqrt();
        let r = self - Dd::new(x) * Dd::new(x);
        Dd::quick(x, r.hi / (2.0 * x))
    }

    /// `self^e` by repeated squaring (`e >= 0`).
    pub fn powi(self, e: u32) -> Dd {
        let mut out = Dd::ONE;
        let mut base = self;
        let mut e = e;
        while e > 0 {
            if e & 1 == 1 {
                out = out * base;
            }
            base = base * base;
            e >>= 1;
        }
        out
    }
}

impl Add for Dd {
    type Output = Dd;
    fn add(self, o: Dd) -> Dd {
        let s = Dd::two_sum(self.hi, o.hi);
        let t = Dd::two_sum(self.lo, o.lo);
        let r = Dd::quick(s.hi, s.lo + t.hi);
        Dd::quick(r.hi, r.lo + t.lo)
    }
}

impl Neg for Dd {
    type Output = Dd;
    fn neg(self) -> Dd {
        Dd {
            hi: -self.hi,
            lo: -self.lo,
        }
    }
}

impl Sub for Dd {
    type Output = Dd;
    fn sub(self, o: Dd) -> Dd {
        self + (-o)
    }
}

impl Mul for Dd {
    type Output = Dd;
    fn mul(self, o: Dd) -> Dd {
        let p = self.hi * o.hi;
        let e = self.hi.mul_add(o.hi, -p);
        Dd::quick(p, e + (self.hi * o.lo + self.lo * o.hi))
    }
}

impl Div for Dd {
    type Output = Dd;
    fn div(self, o: Dd) -> Dd {
        let q1 = self.hi / o.hi;
        let r = self - o * Dd::new(q1);
        let q2 = r.hi / o.hi;
        let r = r - o * Dd::new(q2);
        let q3 = r.hi / o.hi;
        Dd::quick(q1, q2) + Dd::new(q3)
    }
}

impl AddAssign for Dd {
    fn add_assign(&mut self, o: Dd) {
        *self = *self + o;
    }
}

impl SubAssign for Dd {
    fn sub_assign(&mut self, o: Dd) {
        *self = *self - o;
    }
}

/// A dense row-major matrix of double-doubles.
#[derive(Clone, Debug, PartialEq)]
pub struct DdMat {
    rows: usize,
    cols: usize,
    data: Vec<Dd>,
}

impl DdMat {
    /// Zeros.
    pub fn zeros(rows: usize, cols: usize) -> DdMat {
        DdMat {
            rows,
            cols,
            data: vec![Dd::ZERO; rows * cols],
        }
    }

    /// Rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Entry `(i, j)`.
    pub fn at(&self, i: usize, j: usize) -> Dd {
        self.data[i * self.cols + j]
    }

    /// Mutable entry `(i, j)`.
    pub fn at_mut(&mut self, i: usize, j: usize) -> &mut Dd {
        &mut self.data[i * self.cols + j]
    }

    /// `self^T other`.
    pub fn tr_mul(&self, other: &DdMat) -> DdMat {
        let mut out = DdMat::zeros(self.cols, other.cols);
        for k in 0..self.rows {
            for i in 0..self.cols {
                let a = self.at(k, i);
                if a.hi == 0.0 {
                    continue;
                }
                for j in 0..other.cols {
                    *out.at_mut(i, j) += a * other.at(k, j);
                }
            }
        }
        out
    }

    /// `self other`.
    pub fn mul(&self, other: &DdMat) -> DdMat {
        let mut out = DdMat::zeros(self.rows, other.cols);
        for i in 0..self.rows {
            for k in 0..self.cols {
                let a = self.at(i, k);
                if a.hi == 0.0 {
                    continue;
                }
                for j in 0..other.cols {
                    *out.at_mut(i, j) += a * other.at(k, j);
                }
            }
        }
        out
    }

    /// `self -= other`.
    pub fn sub_assign(&mut self, other: &DdMat) {
        for (a, b) in self.data.iter_mut().zip(&other.data) {
            *a -= *b;
        }
    }
}

/// The Cholesky factor `L` (lower, row-major) of a symmetric positive definite matrix; `None`
/// when a pivot is not positive.
pub fn cholesky(a: &DdMat) -> Option<DdMat> {
    let n = a.rows;
    let mut l = DdMat::zeros(n, n);
    for j in 0..n {
        let mut d = a.at(j, j);
        for k in 0..j {
            let v = l.at(j, k);
            d -= v * v;
        }
        if d.hi.is_nan() || d.hi <= 0.0 {
            return None;
        }
        let djj = d.sqrt();
        *l.at_mut(j, j) = djj;
        for i in j + 1..n {
            let mut s = a.at(i, j);
            for k in 0..j {
                s -= l.at(i, k) * l.at(j, k);
            }
            *l.at_mut(i, j) = s / djj;
        }
    }
    Some(l)
}

/// Solves `L L^T x = b` for every column of `b`.
pub fn cholesky_solve(l: &DdMat, b: &DdMat) -> DdMat {
    let n = l.rows;
    let mut x = b.clone();
    for c in 0..b.cols {
        for i in 0..n {
            let mut s = x.at(i, c);
            for k in 0..i {
                s -= l.at(i, k) * x.at(k, c);
            }
            *x.at_mut(i, c) = s / l.at(i, i);
        }
        for i in (0..n).rev() {
            let mut s = x.at(i, c);
            for k in i + 1..n {
                s -= l.at(k, i) * x.at(k, c);
            }
            *x.at_mut(i, c) = s / l.at(i, i);
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arithmetic_carries_106_bits() {
        let third = Dd::ONE / Dd::new(3.0);
        let back = third * Dd::new(3.0) - Dd::ONE;
        assert!(back.to_f64().abs() < 1e-31, "{back:?}");
        let two = Dd::new(2.0).sqrt();
        assert!((two * two - Dd::new(2.0)).to_f64().abs() < 1e-31);
        // lerp is the convex combination to double-double accuracy.
        let (a, b) = (Dd::ONE / Dd::new(3.0), Dd::new(2.0) / Dd::new(7.0));
        let l = a.lerp(b, 0.3) - (a * (Dd::ONE - Dd::new(0.3)) + b * Dd::new(0.3));
        assert!(l.to_f64().abs() < 1e-31, "{l:?}");
        // 1 + 2^-70 survives in the low part.
        let tiny = Dd::new(1.0) + Dd::new(2f64.powi(-70));
        assert_eq!((tiny - Dd::ONE).to_f64(), 2f64.powi(-70));
        assert_eq!(Dd::new(3.0).powi(5).to_f64(), 243.0);
    }

    /// The Hilbert matrix of order 12 (condition number 1.7e16) solved to 1e-14.
    #[test]
    fn cholesky_solves_a_hilbert_matrix() {
        let n = 12;
        let mut a = DdMat::zeros(n, n);
        for i in 0..n {
            for j in 0..n {
                *a.at_mut(i, j) = Dd::ONE / Dd::new((i + j + 1) as f64);
            }
        }
        let mut b = DdMat::zeros(n, 1);
        for i in 0..n {
            for j in 0..n {
                *b.at_mut(i, 0) += a.at(i, j);
            }
        }
        let l = cholesky(&a).expect("positive definite");
        let x = cholesky_solve(&l, &b);
        for i in 0..n {
            assert!(
                (x.at(i, 0).to_f64() - 1.0).abs() < 1e-14,
                "{i}: {:?}",
                x.at(i, 0)
            );
        }
    }
}
