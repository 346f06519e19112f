//! The minimum-derivative problem through given knots, solved in closed form (the reduction of
//! Richter, Bry and Roy: the unknowns are the free derivatives at the knots).
//!
//! With smoothness `K`, every segment is a polynomial of degree `N = 2K + 1`, fixed by its end
//! derivatives of orders `0..=K` at both knots; neighbouring segments share them, so the path
//! is `C^K` by construction. The cost is `J = sum_s int_{t_s}^{t_{s+1}} |x^(K+1)(t)|^2 dt`.
//! Positions are fixed at every knot; the first and last knots have every derivative of orders
//! `1..=K` fixed (zero: at rest, unless given); at interior knots the given derivatives are fixed
//! and the others are the unknowns. `J` is quadratic in them with a block-tridiagonal Hessian
//! (blocks: the knots), solved by block Cholesky.
//!
//! Scaling, which is what keeps degree `N = 41` (`n = 8`) well conditioned:
//! - each segment in its own time `tau = (t - t_s) / T_s` and in the Bernstein basis;
//! - the unknowns are the derivatives in Bernstein units, `y_{k,j} = x^(j)(t_k) h_k^j / (N!/(N -
//!   j)!)` with the knot's time scale `h_k` (the geometric mean of its segments' durations), so
//!   that a segment's coefficients are `b_i = sum_{j <= i} C(i, j) (T_s / h_k)^j y_{k,j}`;
//! - the segment cost matrix of [`crate::bernstein::cost_matrix`], correctly rounded;
//! - positions enter only through the differences `p_{s+1} - p_s` (the cost is invariant under
//!   translation), and the Hessian is equilibrated by powers of two (exactly) before it is
//!   factored;
//! - the system is formed and solved in double-double ([`crate::dd`]): its condition number
//!   grows like `4^K` (measured in `docs/planning.md`), and only the Bernstein coefficients are
//!   kept in double-double too ([`crate::piecewise`]).

use crate::bernstein::{binomial, cost_matrix, falling};
use crate::dd::{cholesky, cholesky_solve, Dd, DdMat};
use crate::piecewise::Piecewise;

/// Why the closed-form solve failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// The reduced Hessian is not positive definite in double-double: its condition number
    /// (growing with the smoothness and with uneven durations) is past `1e30`.
    #[error(
        "the minimum-derivative system is too ill-conditioned to solve (a pivot not positive at \
         knot {knot}) for degree {degree} with segments of {shortest:e} to {longest:e} s: lower \
         the smoothness or even out the durations"
    )]
    Singular {
        /// The knot whose block failed.
        knot: usize,
        /// Shortest segment (s).
        shortest: f64,
        /// Longest segment (s).
        longest: f64,
        /// Polynomial degree.
        degree: usize,
    },
}

/// What is given at each knot: positions always; orders `1..=K` fixed or free.
#[derive(Clone, Debug, PartialEq)]
pub struct KnotData {
    /// Smoothness `K`.
    pub k: usize,
    /// Cost derivative `r` (`1 <= r <= K + 1`).
    pub r: usize,
    /// Number of channels.
    pub dims: usize,
    /// `(m + 1) x (K + 1) x dims` values: `x^(j)` of channel `a` at knot `i` in
    /// `values[(i * (K + 1) + j) * dims + a]`; read only where fixed (order 0 always).
    pub values: Vec<f64>,
    /// `(m + 1) x (K + 1)` flags: `fixed[i * (K + 1) + j]` (order 0 is always fixed).
    pub fixed: Vec<bool>,
}

impl KnotData {
    /// Positions at every knot, at rest (every derivative zero) at the first and last, free
    /// derivatives at the interior knots. `positions` is `(m + 1) x dims`.
    pub fn rest_to_rest(k: usize, r: usize, dims: usize, positions: &[f64]) -> KnotData {
        let knots = positions.len() / dims;
        let mut values = vec![0.0; knots * (k + 1) * dims];
        let mut fixed = vec![false; knots * (k + 1)];
        for i in 0..knots {
            values[i * (k + 1) * dims..i * (k + 1) * dims + dims]
                .copy_from_slice(&positions[i * dims..(i + 1) * dims]);
            fixed[i * (k + 1)] = true;
            if i == 0 || i + 1 == knots {
                fixed[i * (k + 1)..(i + 1) * (k + 1)].fill(true);
            }
        }
        KnotData {
            k,
            r,
            dims,
            values,
            fixed,
        }
    }

    /// Fixes `x^(order)` at knot `knot` to `value` (`dims` numbers).
    pub fn fix(&mut self, knot: usize, order: usize, value: &[f64]) {
        let (k1, dims) = (self.k + 1, self.dims);
        self.fixed[knot * k1 + order] = true;
        self.values[(knot * k1 + order) * dims..(knot * k1 + order + 1) * dims]
            .copy_from_slice(value);
    }

    fn knots(&self) -> usize {
        self.fixed.len() / (self.k + 1)
    }

    fn is_fixed(&self, knot: usize, order: usize) -> bool {
        self.fixed[knot * (self.k + 1) + order]
    }

    fn value(&self, knot: usize, order: usize, a: usize) -> f64 {
        self.values[(knot * (self.k + 1) + order) * self.dims + a]
    }
}

/// A solved plan and how well the linear system was solved.
#[derive(Clone, Debug, PartialEq)]
pub struct Solved {
    /// The path.
    pub path: Piecewise,
    /// `J = sum_s int |x^(K+1)|^2 dt` summed over the channels, in the channels' units squared
    /// per `s^(2K+1)` (infinite when it overflows `f64`).
    pub cost: f64,
    /// The relative backward error of the equilibrated solve, `|H z - r|_inf / (|H|_inf |z|_inf
    /// + |r|_inf)`, in double-double (0 when nothing is free).
    pub backward_error: f64,
    /// The largest over the smallest squared pivot of the block Cholesky factorization of the
    /// equilibrated Hessian: a lower bound of its condition number (1 when nothing is free).
    pub pivot_ratio: f64,
}

/// Per-problem scalings: knot time scales, Bernstein units, segment weights and the cost
/// matrix, in double-double.
struct Scaling {
    durations: Vec<f64>,
    /// `(T_s / h_k)^j` for the left (`[s][0]`) and right (`[s][1]`) knot of each segment.
    ratios: Vec<[Vec<Dd>; 2]>,
    /// `h_k^j / (N!/(N - j)!)` per knot and order.
    unit: Vec<Vec<Dd>>,
    /// `(T_min / T_s)^(2r - 1)`.
    weight: Vec<Dd>,
    q: Vec<Dd>,
    k: usize,
    r: usize,
}

impl Scaling {
    fn new(knots: &[f64], k: usize, r: usize) -> Scaling {
        let m = knots.len() - 1;
        let durations: Vec<f64> = knots.windows(2).map(|w| w[1] - w[0]).collect();
        let h: Vec<f64> = (0..=m)
            .map(|i| match (i, i == m) {
                (0, _) => durations[0],
                (_, true) => durations[m - 1],
                _ => (durations[i - 1] * durations[i]).sqrt(),
            })
            .collect();
        let n = 2 * k + 1;
        let fal = falling(n, k);
        let powers = |x: Dd| {
            let mut p = Dd::ONE;
            (0..=k)
                .map(|_| {
                    let v = p;
                    p = p * x;
                    v
                })
                .collect::<Vec<Dd>>()
        };
        let unit = h
            .iter()
            .map(|&hk| {
                powers(Dd::new(hk))
                    .into_iter()
                    .zip(&fal)
                    .map(|(p, &f)| p / Dd::new(f))
                    .collect()
            })
            .collect();
        let ratios = (0..m)
            .map(|s| {
                let t = Dd::new(durations[s]);
                [powers(t / Dd::new(h[s])), powers(t / Dd::new(h[s + 1]))]
            })
            .collect();
        let t_min = durations.iter().copied().fold(f64::INFINITY, f64::min);
        let weight = durations
            .iter()
            .map(|&t| (Dd::new(t_min) / Dd::new(t)).powi(2 * r as u32 - 1))
            .collect();
        Scaling {
            durations,
            ratios,
            unit,
            weight,
            q: cost_matrix(k, r),
            k,
            r,
        }
    }

    /// The scaled segment cost matrix `w_s S Q S`, `S = diag((T_s/h_s)^j, (T_s/h_{s+1})^j)`.
    fn segment(&self, s: usize) -> Vec<Dd> {
        let dim = 2 * self.k + 2;
        let sig: Vec<Dd> = self.ratios[s][0]
            .iter()
            .chain(&self.ratios[s][1])
            .copied()
            .collect();
        let w = self.weight[s];
        let mut out = self.q.clone();
        for a in 0..dim {
            let wa = w * sig[a];
            for b in 0..dim {
                out[a * dim + b] = out[a * dim + b] * wa * sig[b];
            }
        }
        out
    }

    fn singular(&self, knot: usize) -> SolveError {
        SolveError::Singular {
            knot,
            shortest: self.durations.iter().copied().fold(f64::INFINITY, f64::min),
            longest: self.durations.iter().copied().fold(0.0, f64::max),
            degree: 2 * self.k + 1,
        }
    }
}

/// Index of order `j` at the left (`side = 0`) or right (`1`) end of a segment in its cost
/// matrix.
fn local(k: usize, side: usize, j: usize) -> usize {
    side * (k + 1) + j
}

/// The reduced system: one block per knot (empty at the ends and where nothing is free).
struct System {
    /// Free orders of each knot.
    free: Vec<Vec<usize>>,
    /// Diagonal blocks `H_kk`.
    diag: Vec<DdMat>,
    /// Off-diagonal blocks `H_{k,k+1}`.
    off: Vec<DdMat>,
    /// Right-hand sides, `f_k x dims`.
    rhs: Vec<DdMat>,
}

impl System {
    /// Assembles `H z = r` from the segment cost matrices: `r` collects the fixed orders and
    /// the positions (through `p_{s+1} - p_s`, the column of the right position being minus the
    /// left one).
    fn assemble(sc: &Scaling, data: &KnotData, m: usize) -> System {
        let k = sc.k;
        let dims = data.dims;
        let dim = 2 * k + 2;
        let free: Vec<Vec<usize>> = (0..=m)
            .map(|i| {
                (1..=k)
                    .filter(|&j| !(i == 0 || i == m || data.is_fixed(i, j)))
                    .collect()
            })
            .collect();
        let mut diag: Vec<DdMat> = free
            .iter()
            .map(|f| DdMat::zeros(f.len(), f.len()))
            .collect();
        let mut off: Vec<DdMat> = (0..m)
            .map(|s| DdMat::zeros(free[s].len(), free[s + 1].len()))
            .collect();
        let mut rhs: Vec<DdMat> = free.iter().map(|f| DdMat::zeros(f.len(), dims)).collect();
        for (s, off_s) in off.iter_mut().enumerate() {
            let q = sc.segment(s);
            let ends = [s, s + 1];
            for (side_a, &ka) in ends.iter().enumerate() {
                for (ia, &ja) in free[ka].iter().enumerate() {
                    let la = local(k, side_a, ja);
                    for (side_b, &kb) in ends.iter().enumerate() {
                        for (ib, &jb) in free[kb].iter().enumerate() {
                            let v = q[la * dim + local(k, side_b, jb)];
                            if side_b == side_a {
                                *diag[ka].at_mut(ia, ib) += v;
                            } else if side_a == 0 {
                                *off_s.at_mut(ia, ib) += v;
                            }
                        }
                        for jb in 1..=k {
                            if free[kb].contains(&jb) {
                                continue;
                            }
                            let v = q[la * dim + local(k, side_b, jb)];
                            for a in 0..dims {
                                let y = Dd::new(data.value(kb, jb, a)) * sc.unit[kb][jb];
                                *rhs[ka].at_mut(ia, a) -= v * y;
                            }
                        }
                    }
                    let v = q[la * dim + local(k, 1, 0)];
                    for a in 0..dims {
                        let dp = Dd::new(data.value(s + 1, 0, a)) - Dd::new(data.value(s, 0, a));
                        *rhs[ka].at_mut(ia, a) -= v * dp;
                    }
                }
            }
        }
        System {
            free,
            diag,
            off,
            rhs,
        }
    }
}

/// Solves the minimum-derivative problem over the knots `t_0 < ... < t_m` (at least two) for the
/// given data (its `k` is the smoothness, `dims` the channels).
pub fn minimum_derivative(knot_times: &[f64], data: &KnotData) -> Result<Solved, SolveError> {
    let k = data.k;
    let dims = data.dims;
    let m = knot_times.len() - 1;
    debug_assert_eq!(data.knots(), m + 1);
    let sc = Scaling::new(knot_times, k, data.r);
    let sys = System::assemble(&sc, data, m);
    let (z, backward_error, pivot_ratio) = solve_blocks(&sys, &sc, dims)?;

    // Every knot's y in Bernstein units (orders >= 1; positions are the offsets).
    let y = |knot: usize, j: usize, a: usize| -> Dd {
        match sys.free[knot].iter().position(|&f| f == j) {
            Some(i) => z[knot].at(i, a),
            None => Dd::new(data.value(knot, j, a)) * sc.unit[knot][j],
        }
    };
    let n = 2 * k + 1;
    let dim = 2 * k + 2;
    let mut offsets = Vec::with_capacity(m * dims);
    let mut coeffs = Vec::with_capacity(m * dims * (n + 1));
    let mut quads = Vec::with_capacity(m);
    for s in 0..m {
        let [rl, rr] = &sc.ratios[s];
        let mut quad = Dd::ZERO;
        for a in 0..dims {
            let p0 = data.value(s, 0, a);
            offsets.push(p0);
            // The segment's end data in its own time: yl_j = (T_s/h_s)^j y_{s,j}, yr likewise;
            // positions relative to p0.
            let mut v = vec![Dd::ZERO; dim];
            for j in 1..=k {
                v[j] = rl[j] * y(s, j, a);
                v[k + 1 + j] = rr[j] * y(s + 1, j, a);
            }
            v[k + 1] = Dd::new(data.value(s + 1, 0, a)) - Dd::new(p0);
            let mut b = vec![Dd::ZERO; n + 1];
            for i in 0..=k {
                let (mut left, mut right) = (Dd::ZERO, Dd::ZERO);
                for j in 0..=i {
                    let c = Dd::new(binomial(i, j));
                    left += c * v[j];
                    let term = c * v[k + 1 + j];
                    if j % 2 == 0 {
                        right += term;
                    } else {
                        right -= term;
                    }
                }
                b[i] = left;
                b[n - i] = right;
            }
            coeffs.extend_from_slice(&b);
            for (ia, &va) in v.iter().enumerate() {
                for (ib, &vb) in v.iter().enumerate() {
                    quad += va * sc.q[ia * dim + ib] * vb;
                }
            }
        }
        quads.push(quad.to_f64());
    }
    Ok(Solved {
        path: Piecewise::new(knot_times.to_vec(), n, dims, offsets, coeffs),
        cost: total_cost(&sc, &quads),
        backward_error,
        pivot_ratio,
    })
}

/// `J = (N!/(N - r)!)^2 sum_s T_s^(1 - 2r) y_s^T Q y_s`, in logarithms until the end.
fn total_cost(sc: &Scaling, quads: &[f64]) -> f64 {
    let n = 2 * sc.k + 1;
    let r = sc.r;
    let ln_fal: f64 = (0..r).map(|j| ((n - j) as f64).ln()).sum();
    let terms: Vec<f64> = quads
        .iter()
        .zip(&sc.durations)
        .map(|(&q, &t)| q.max(0.0).ln() + (1.0 - 2.0 * r as f64) * t.ln())
        .collect();
    let top = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if top == f64::NEG_INFINITY {
        return 0.0;
    }
    let sum: f64 = terms.iter().map(|&e| (e - top).exp()).sum();
    (2.0 * ln_fal + top + sum.ln()).exp()
}

/// `2^-round(log2(x) / 2)`: an exact equilibration factor for a diagonal entry `x > 0`.
fn half_power(x: Dd) -> i32 {
    if x.hi() > 0.0 {
        -(x.hi().log2() / 2.0).round() as i32
    } else {
        0
    }
}

/// Block Cholesky of the equilibrated block-tridiagonal system in double-double; returns the
/// unknowns per knot (`f_k x dims`), the backward error and the pivot ratio.
fn solve_blocks(
    sys: &System,
    sc: &Scaling,
    dims: usize,
) -> Result<(Vec<DdMat>, f64, f64), SolveError> {
    let count = sys.free.len();
    let e: Vec<Vec<i32>> = sys
        .diag
        .iter()
        .map(|h| (0..h.rows()).map(|i| half_power(h.at(i, i))).collect())
        .collect();
    let scale = |h: &DdMat, el: &[i32], er: &[i32]| {
        let mut out = h.clone();
        for (i, &ei) in el.iter().enumerate().take(h.rows()) {
            for (j, &ej) in er.iter().enumerate().take(h.cols()) {
                *out.at_mut(i, j) = h.at(i, j).ldexp(ei + ej);
            }
        }
        out
    };
    let diag: Vec<DdMat> = (0..count)
        .map(|i| scale(&sys.diag[i], &e[i], &e[i]))
        .collect();
    let off: Vec<DdMat> = (0..count - 1)
        .map(|i| scale(&sys.off[i], &e[i], &e[i + 1]))
        .collect();
    let rhs: Vec<DdMat> = (0..count)
        .map(|i| scale(&sys.rhs[i], &e[i], &vec![0; dims]))
        .collect();

    // Forward: S_k = D_k - B_{k-1}^T X_{k-1}, X_{k-1} = S_{k-1}^-1 B_{k-1}; v_k likewise.
    let mut factors: Vec<DdMat> = Vec::with_capacity(count);
    let mut xs: Vec<DdMat> = Vec::with_capacity(count);
    let mut v: Vec<DdMat> = Vec::with_capacity(count);
    let (mut pmax, mut pmin) = (0.0f64, f64::INFINITY);
    for i in 0..count {
        let mut s = diag[i].clone();
        let mut vi = rhs[i].clone();
        if i > 0 {
            s.sub_assign(&off[i - 1].tr_mul(&xs[i - 1]));
            vi.sub_assign(&xs[i - 1].tr_mul(&v[i - 1]));
        }
        let l = cholesky(&s).ok_or_else(|| sc.singular(i))?;
        for j in 0..l.rows() {
            let p = l.at(j, j).hi() * l.at(j, j).hi();
            pmax = pmax.max(p);
            pmin = pmin.min(p);
        }
        if i + 1 < count {
            xs.push(cholesky_solve(&l, &off[i]));
        }
        factors.push(l);
        v.push(vi);
    }
    // Backward: z_k = S_k^-1 v_k - X_k z_{k+1}.
    let mut z: Vec<DdMat> = vec![DdMat::zeros(0, dims); count];
    for i in (0..count).rev() {
        let mut zi = cholesky_solve(&factors[i], &v[i]);
        if i + 1 < count {
            zi.sub_assign(&xs[i].mul(&z[i + 1]));
        }
        z[i] = zi;
    }
    // Backward error of the equilibrated system.
    let (mut res, mut hn, mut zn, mut rn) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for i in 0..count {
        let mut hz = diag[i].mul(&z[i]);
        let mut row_norm: Vec<f64> = (0..diag[i].rows())
            .map(|r| {
                (0..diag[i].cols())
                    .map(|c| diag[i].at(r, c).hi().abs())
                    .sum()
            })
            .collect();
        if i > 0 {
            let t = off[i - 1].tr_mul(&z[i - 1]);
            for (r, norm) in row_norm.iter_mut().enumerate() {
                for c in 0..dims {
                    *hz.at_mut(r, c) += t.at(r, c);
                }
                *norm += (0..off[i - 1].rows())
                    .map(|c| off[i - 1].at(c, r).hi().abs())
                    .sum::<f64>();
            }
        }
        if i + 1 < count {
            let t = off[i].mul(&z[i + 1]);
            for (r, norm) in row_norm.iter_mut().enumerate() {
                for c in 0..dims {
                    *hz.at_mut(r, c) += t.at(r, c);
                }
                *norm += (0..off[i].cols())
                    .map(|c| off[i].at(r, c).hi().abs())
                    .sum::<f64>();
            }
        }
        for (r, &norm) in row_norm.iter().enumerate() {
            hn = hn.max(norm);
            for c in 0..dims {
                res = res.max((hz.at(r, c) - rhs[i].at(r, c)).to_f64().abs());
                zn = zn.max(z[i].at(r, c).hi().abs());
                rn = rn.max(rhs[i].at(r, c).hi().abs());
            }
        }
    }
    let backward = if hn * zn + rn > 0.0 {
        res / (hn * zn + rn)
    } else {
        0.0
    };
    let pivot_ratio = if pmin.is_finite() { pmax / pmin } else { 1.0 };
    // Undo the equilibration.
    let z = z
        .iter()
        .enumerate()
        .map(|(i, zi)| scale(zi, &e[i], &vec![0; dims]))
        .collect();
    Ok((z, backward, pivot_ratio))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Nodes and weights of Gauss-Legendre quadrature on `[0, 1]` with `q` points (exact for
    /// degree `2q - 1`): Newton on `P_q` from Chebyshev guesses.
    fn gauss_legendre(q: usize) -> Vec<(f64, f64)> {
        (0..q)
            .map(|i| {
                let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (q as f64 + 0.5)).cos();
                let mut dp = 1.0;
                for _ in 0..100 {
                    let (mut p0, mut p1) = (1.0, x);
                    for l in 2..=q {
                        let p2 = ((2 * l - 1) as f64 * x * p1 - (l - 1) as f64 * p0) / l as f64;
                        p0 = p1;
                        p1 = p2;
                    }
                    dp = q as f64 * (x * p1 - p0) / (x * x - 1.0);
                    let dx = p1 / dp;
                    x -= dx;
                    if dx.abs() < 1e-16 {
                        break;
                    }
                }
                ((1.0 - x) / 2.0, 1.0 / ((1.0 - x * x) * dp * dp))
            })
            .collect()
    }

    /// `int |x^(r)|^2 dt` by Gauss-Legendre on each segment from evaluated derivatives (not from
    /// the cost matrix).
    fn quadrature_cost(p: &Piecewise, r: usize) -> f64 {
        let nodes = gauss_legendre(p.degree() + 1);
        let mut d = vec![0.0; (r + 1) * p.dims()];
        let mut total = 0.0;
        for (s, t) in p.durations().iter().enumerate() {
            for &(x, w) in &nodes {
                p.segment_derivatives(s, x, r, &mut d);
                let sq: f64 = d[r * p.dims()..].iter().map(|v| v * v).sum();
                total += w * t * sq;
            }
        }
        total
    }

    fn positions(count: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        (0..3 * count)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((s >> 11) as f64 / (1u64 << 53) as f64) * 4.0 - 2.0
            })
            .collect()
    }

    /// Two waypoints: every derivative of orders `1..=K` fixed at both ends, so the plan is the
    /// transfer `from + (to - from) s(tau)` of trajectory-json.md,
    /// `s(tau) = sum_j C(K + j, j) tau^(K+1) (1 - tau)^j`, whatever the cost.
    #[test]
    fn two_waypoints_are_the_rest_to_rest_transfer() {
        for (k, r) in [(6, 4), (10, 11), (14, 3), (20, 4)] {
            let pos = [0.3, -1.0, 2.0, 1.3, 0.5, -0.5];
            let s = minimum_derivative(&[1.0, 3.5], &KnotData::rest_to_rest(k, r, 3, &pos))
                .expect("solved");
            for i in 0..=20 {
                let tau = i as f64 / 20.0;
                let mut binom = 1.0;
                let mut st = 0.0;
                for j in 0..=k {
                    if j > 0 {
                        binom *= (k + j) as f64 / j as f64;
                    }
                    st += binom * tau.powi(k as i32 + 1) * (1.0 - tau).powi(j as i32);
                }
                let x = s.path.derivatives_vec(1.0 + 2.5 * tau, 0);
                for a in 0..3 {
                    let want = pos[a] + (pos[3 + a] - pos[a]) * st;
                    assert!((x[a] - want).abs() < 1e-13, "K {k} r {r} tau {tau}: {x:?}");
                }
            }
        }
    }

    /// Waypoints met, every order `0..=K` continuous at the knots (relative to its largest
    /// value along the plan), at n = 5 (`K = 14`) with uneven durations.
    #[test]
    fn waypoints_and_continuity_hold_to_rounding() {
        let k = 14;
        let count = 7;
        let pos = positions(count, 7);
        let times = [0.0, 0.6, 2.1, 2.5, 4.0, 4.4, 6.3];
        let s = minimum_derivative(&times, &KnotData::rest_to_rest(k, 4, 3, &pos)).expect("solved");
        let p = &s.path;
        let mut scale = vec![0.0f64; k + 1];
        let mut d = vec![0.0; 3 * (k + 1)];
        for seg in 0..p.segments() {
            for i in 0..=32 {
                p.segment_derivatives(seg, i as f64 / 32.0, k, &mut d);
                for j in 0..=k {
                    for a in 0..3 {
                        scale[j] = scale[j].max(d[3 * j + a].abs());
                    }
                }
            }
        }
        let (mut l, mut r) = (vec![0.0; 3 * (k + 1)], vec![0.0; 3 * (k + 1)]);
        for knot in 0..count {
            let x = p.derivatives_vec(times[knot], 0);
            for a in 0..3 {
                assert!((x[a] - pos[3 * knot + a]).abs() <= 1e-15, "waypoint {knot}");
            }
            if knot == 0 || knot + 1 == count {
                continue;
            }
            p.segment_derivatives(knot - 1, 1.0, k, &mut l);
            p.segment_derivatives(knot, 0.0, k, &mut r);
            for j in 0..=k {
                for a in 0..3 {
                    let e = (l[3 * j + a] - r[3 * j + a]).abs() / scale[j];
                    assert!(e < 1e-14, "knot {knot} order {j}: {e:e}");
                }
            }
        }
        assert!(s.backward_error < 1e-28, "{}", s.backward_error);
    }

    /// The solve is the minimum: fixing every interior derivative at the solution's values
    /// plus or minus `delta` (nothing left free) moves the cost, integrated independently,
    /// symmetrically (no first-order term) and up (a minimum).
    #[test]
    fn the_solution_is_stationary_and_a_minimum() {
        let k = 8;
        let r = 4;
        let count = 4;
        let pos = positions(count, 3);
        let times = [0.0, 1.0, 1.7, 3.0];
        let data = KnotData::rest_to_rest(k, r, 3, &pos);
        let best = minimum_derivative(&times, &data).expect("solved");
        let j0 = quadrature_cost(&best.path, r);
        assert!((j0 - best.cost).abs() < 1e-10 * j0, "{j0} vs {}", best.cost);
        let mut d = vec![0.0; 3 * (k + 1)];
        for knot in 1..count - 1 {
            best.path.segment_derivatives(knot, 0.0, k, &mut d);
            for order in [1, 3, 6, k] {
                let delta = 1e-3 * d[3 * order].abs().max(1e-6);
                let cost_at = |sign: f64| {
                    let mut fixed = data.clone();
                    for kn in 1..count - 1 {
                        let mut e = vec![0.0; 3 * (k + 1)];
                        best.path.segment_derivatives(kn, 0.0, k, &mut e);
                        for j in 1..=k {
                            let mut v = [e[3 * j], e[3 * j + 1], e[3 * j + 2]];
                            if kn == knot && j == order {
                                v[0] += sign * delta;
                            }
                            fixed.fix(kn, j, &v);
                        }
                    }
                    quadrature_cost(&minimum_derivative(&times, &fixed).expect("built").path, r)
                };
                let (up, down) = (cost_at(1.0), cost_at(-1.0));
                let curvature = up + down - 2.0 * j0;
                assert!(
                    curvature > 0.0,
                    "knot {knot} order {order}: {up} {down} {j0}"
                );
                assert!(
                    (up - down).abs() < 1e-4 * curvature,
                    "knot {knot} order {order}: first-order term {} against {curvature}",
                    up - down
                );
            }
        }
    }

    /// Velocities and accelerations fixed at an interior knot are met.
    #[test]
    fn fixed_derivatives_are_met() {
        let k = 10;
        let pos = positions(3, 11);
        let mut data = KnotData::rest_to_rest(k, 4, 3, &pos);
        data.fix(1, 1, &[0.5, -0.25, 0.125]);
        data.fix(1, 2, &[-1.0, 2.0, 0.0]);
        let s = minimum_derivative(&[0.0, 1.5, 2.5], &data).expect("solved");
        let d = s.path.derivatives_vec(1.5, 2);
        for (got, want) in d[3..].iter().zip([0.5, -0.25, 0.125, -1.0, 2.0, 0.0]) {
            assert!((got - want).abs() < 1e-13, "{d:?}");
        }
    }
}
