//! The Bernstein basis on `[0, 1]`: binomials, the evaluation of every derivative of a
//! polynomial at once (one de Casteljau triangle), and the segment cost matrix of the
//! minimum-derivative problem, in double-double.
//!
//! A polynomial of degree `N` is `p(tau) = sum_i b_i B_{i,N}(tau)`, `B_{i,N} = C(N, i) tau^i
//! (1 - tau)^(N - i)`. Its derivative of order `j` at `tau` is `N!/(N - j)! Delta^j` of the
//! `j + 1` points that de Casteljau's algorithm leaves after `N - j` steps; at the ends,
//! `p^(j)(0) = N!/(N - j)! (Delta^j b)_0` and `p^(j)(1) = N!/(N - j)! (nabla^j b)_N`.

use crate::dd::Dd;

/// `C(n, k)` as `f64`: `C(n, i + 1) = C(n, i) (n - i) / (i + 1)`, exact while `C(n, i) (n - i)`
/// stays below `2^53`; beyond, the product's rounding (a few ulps).
pub fn binomial(n: usize, k: usize) -> f64 {
    if k > n {
        return 0.0;
    }
    let k = k.min(n - k);
    let mut c = 1.0f64;
    for i in 0..k {
        c = c * (n - i) as f64 / (i + 1) as f64;
    }
    c
}

/// Rows `0..=n` of Pascal's triangle, `rows[j][l] = C(j, l)`.
pub fn pascal(n: usize) -> Vec<Vec<f64>> {
    (0..=n)
        .map(|j| (0..=j).map(|l| binomial(j, l)).collect())
        .collect()
}

/// `N!/(N - j)!`, the falling factorial, for `j = 0..=order` (`0` beyond `N`).
pub fn falling(degree: usize, order: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(order + 1);
    let mut f = 1.0f64;
    for j in 0..=order {
        if j > degree {
            out.push(0.0);
            continue;
        }
        out.push(f);
        f *= (degree - j) as f64;
    }
    out
}

/// The largest degree the scratch space of [`tau_derivatives`] holds.
pub const SCRATCH: usize = 320;

/// `d^j p / d tau^j` at `tau` for `j = 0..=order` into `out[j]`, where `p` has the Bernstein
/// coefficients `b` (degree `b.len() - 1 <= SCRATCH - 1`, in double-double), `pascal` holds rows
/// `0..=order` of Pascal's triangle and `falling` the falling factorials of the degree. Orders
/// above the degree are zero. The triangle and the differences run in double-double: the
/// difference of order `j` cancels by up to `2^j`, which `f64` coefficients could not afford at
/// the orders `n = 8` reads (`2^20`).
pub fn tau_derivatives(b: &[Dd], tau: f64, pascal: &[Vec<f64>], falling: &[f64], out: &mut [f64]) {
    let degree = b.len() - 1;
    let order = out.len() - 1;
    let mut w = [Dd::ZERO; SCRATCH];
    w[..b.len()].copy_from_slice(b);
    out.iter_mut().for_each(|o| *o = 0.0);
    // After `s` steps there are `degree + 1 - s` points: the derivative of order `degree - s`.
    for s in 0..=degree {
        let count = degree + 1 - s;
        let j = count - 1;
        if j <= order {
            // Delta^j w_0 = sum_l (-1)^(j - l) C(j, l) w_l.
            let mut acc = Dd::ZERO;
            for (l, &c) in pascal[j].iter().enumerate() {
                let term = Dd::new(c) * w[l];
                if (j - l).is_multiple_of(2) {
                    acc += term;
                } else {
                    acc -= term;
                }
            }
            out[j] = (acc * Dd::new(falling[j])).to_f64();
        }
        if count == 1 {
            break;
        }
        for i in 0..count - 1 {
            w[i] = w[i].lerp(w[i + 1], tau);
        }
    }
}

/// `C(n, k)` in double-double (exact while below `2^106`).
fn binomial_dd(n: usize, k: usize) -> Dd {
    let k = k.min(n - k);
    let mut c = Dd::ONE;
    for i in 0..k {
        c = c * Dd::new((n - i) as f64) / Dd::new((i + 1) as f64);
    }
    c
}

/// The cost matrix of one segment of smoothness `K` (degree `N = 2K + 1`) for the cost
/// derivative `r` (`1 <= r <= K + 1`), `(2K + 2) x (2K + 2)`, row-major: `int_0^1 (p^(r))^2
/// dtau = (N!/(N - r)!)^2 y^T Q y` for the end data `y = [y^L_0..y^L_K, y^R_0..y^R_K]`,
/// `y^L_j = p^(j)(0) / (N!/(N - j)!)` and `y^R_j = p^(j)(1) / (N!/(N - j)!)`.
///
/// `Q = M^T G M`: `M = D P` maps the end data to the `N - r + 1` Bernstein coefficients of
/// `Delta^r b` (`P`: Newton's forward formula at `tau = 0`, `b_i = sum_{j <= i} C(i, j) y^L_j`,
/// and the backward one at `tau = 1`, `b_(N-i) = sum_{j <= i} (-1)^j C(i, j) y^R_j`; `D`: the
/// forward difference of order `r`), `G_il = C(L, i) C(L, l) / ((2L + 1) C(2L, i + l))` the Gram
/// matrix of the degree-`L` Bernstein basis, `L = N - r`. Every product and sum is carried in
/// double-double, and so is the result.
pub fn cost_matrix(k: usize, r: usize) -> Vec<Dd> {
    let n = 2 * k + 1;
    let dim = 2 * k + 2;
    let deg = n - r;
    // P: (N + 1) x dim.
    let mut p = vec![Dd::ZERO; (n + 1) * dim];
    for i in 0..=k {
        for j in 0..=i {
            p[i * dim + j] = binomial_dd(i, j);
            let sign = if j % 2 == 0 { 1.0 } else { -1.0 };
            p[(n - i) * dim + (k + 1 + j)] = binomial_dd(i, j) * Dd::new(sign);
        }
    }
    // M = D P: (L + 1) x dim, M_i = sum_l (-1)^(r - l) C(r, l) P_(i + l).
    let mut m = vec![Dd::ZERO; (deg + 1) * dim];
    for i in 0..=deg {
        for l in 0..=r {
            let sign = if (r - l).is_multiple_of(2) { 1.0 } else { -1.0 };
            let c = binomial_dd(r, l) * Dd::new(sign);
            for col in 0..dim {
                let v = p[(i + l) * dim + col];
                if v != Dd::ZERO {
                    m[i * dim + col] += c * v;
                }
            }
        }
    }
    // G: (L + 1) x (L + 1).
    let denom = Dd::new((2 * deg + 1) as f64);
    let mut g = vec![Dd::ZERO; (deg + 1) * (deg + 1)];
    for i in 0..=deg {
        for l in 0..=deg {
            g[i * (deg + 1) + l] =
                binomial_dd(deg, i) * binomial_dd(deg, l) / (binomial_dd(2 * deg, i + l) * denom);
        }
    }
    // GM, then Q = M^T (GM).
    let mut gm = vec![Dd::ZERO; (deg + 1) * dim];
    for i in 0..=deg {
        for l in 0..=deg {
            let gil = g[i * (deg + 1) + l];
            for col in 0..dim {
                gm[i * dim + col] += gil * m[l * dim + col];
            }
        }
    }
    let mut q = vec![Dd::ZERO; dim * dim];
    for a in 0..dim {
        for b in a..dim {
            let mut acc = Dd::ZERO;
            for i in 0..=deg {
                acc += m[i * dim + a] * gm[i * dim + b];
            }
            q[a * dim + b] = acc;
            q[b * dim + a] = acc;
        }
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `p(tau)` summed in the power basis (exact for the small degrees used here).
    fn power_sum(b: &[f64], tau: f64) -> f64 {
        let n = b.len() - 1;
        b.iter()
            .enumerate()
            .map(|(i, &c)| {
                c * binomial(n, i) * tau.powi(i as i32) * (1.0 - tau).powi((n - i) as i32)
            })
            .sum()
    }

    #[test]
    fn binomials_and_falling_factorials() {
        assert_eq!(binomial(10, 3), 120.0);
        assert_eq!(binomial(40, 20), 137846528820.0);
        assert_eq!(binomial(3, 5), 0.0);
        assert_eq!(
            falling(5, 7),
            vec![1.0, 5.0, 20.0, 60.0, 120.0, 120.0, 0.0, 0.0]
        );
        assert_eq!(binomial_dd(60, 30).to_f64(), 118264581564861424.0);
    }

    /// Every derivative from the triangle against central differences of the power-basis sum.
    #[test]
    fn triangle_derivatives_are_the_derivatives() {
        let b = [0.3, -1.2, 0.8, 2.0, -0.5, 1.1];
        let bd: Vec<Dd> = b.iter().map(|&x| Dd::new(x)).collect();
        let order = 5;
        let pas = pascal(order);
        let fal = falling(5, order);
        let mut d = vec![0.0; order + 1];
        for &tau in &[0.0, 0.21, 0.5, 0.93, 1.0] {
            tau_derivatives(&bd, tau, &pas, &fal, &mut d);
            assert!((d[0] - power_sum(&b, tau)).abs() < 1e-14);
            let h = 1e-5;
            let mut p = vec![0.0; order + 1];
            let mut m = vec![0.0; order + 1];
            tau_derivatives(&bd, tau + h, &pas, &fal, &mut p);
            tau_derivatives(&bd, tau - h, &pas, &fal, &mut m);
            for j in 1..=order {
                let fd = (p[j - 1] - m[j - 1]) / (2.0 * h);
                assert!(
                    (fd - d[j]).abs() < 1e-6 * (1.0 + d[j].abs()),
                    "tau {tau} order {j}: {fd} vs {}",
                    d[j]
                );
            }
        }
    }

    /// `y^T Q y (N!/(N-r)!)^2` is `int (p^(r))^2` for a polynomial given by its end data,
    /// against the integral summed by Gauss-Legendre-free means: the degree-K derivative
    /// integrated by Simpson's rule on a fine grid.
    #[test]
    fn cost_matrix_is_the_integral() {
        let k = 3;
        let n = 2 * k + 1;
        let r = k + 1;
        let b: Vec<Dd> = [0.1, 0.7, -0.4, 1.3, 0.2, -0.9, 0.6, 1.5]
            .iter()
            .map(|&x| Dd::new(x))
            .collect();
        let pas = pascal(n);
        let fal = falling(n, n);
        let mut d0 = vec![0.0; n + 1];
        let mut d1 = vec![0.0; n + 1];
        tau_derivatives(&b, 0.0, &pas, &fal, &mut d0);
        tau_derivatives(&b, 1.0, &pas, &fal, &mut d1);
        let mut y = vec![0.0; 2 * k + 2];
        for j in 0..=k {
            y[j] = d0[j] / fal[j];
            y[k + 1 + j] = d1[j] / fal[j];
        }
        let q = cost_matrix(k, r);
        let dim = 2 * k + 2;
        let mut quad = 0.0;
        for a in 0..dim {
            for c in 0..dim {
                quad += y[a] * q[a * dim + c].to_f64() * y[c];
            }
        }
        let ours = quad * fal[r] * fal[r];
        let steps = 2000;
        let mut simpson = 0.0;
        let mut d = vec![0.0; n + 1];
        for s in 0..=steps {
            let tau = s as f64 / steps as f64;
            tau_derivatives(&b, tau, &pas, &fal, &mut d);
            let w = if s == 0 || s == steps {
                1.0
            } else if s % 2 == 1 {
                4.0
            } else {
                2.0
            };
            simpson += w * d[r] * d[r];
        }
        simpson /= 3.0 * steps as f64;
        assert!(
            (ours - simpson).abs() < 1e-9 * simpson,
            "{ours} vs {simpson}"
        );
    }
}
