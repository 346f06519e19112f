//! LQR synthesis: the continuous algebraic Riccati equation
//! `A^T P + P A - P B R^-1 B^T P + Q = 0` solved with faer, and the gain `K = R^-1 B^T P`
//! expressed in the paper's structure (`k_x, k_v, k_q_i, k_omega_i`) where it fits.
//!
//! Method: the matrix sign function of the Hamiltonian `H = [[A, -B R^-1 B^T], [-Q, -A^T]]`
//! (Newton iteration `Z <- (c Z + (c Z)^-1) / 2` with determinant scaling `c = |det Z|^(-1/2N)`);
//! the stabilizing solution spans `ker(sign(H) + I) = range [I; P]`, so
//! `[W12; W22 + I] P = -[W11 + I; W21]` (least squares, QR). The result is then polished by
//! Newton-Kleinman steps `(A - B K)^T P + P (A - B K) + Q + K^T R K = 0`, each a Lyapunov
//! equation solved by the sign function of its (block triangular) Hamiltonian
//! ([`lyapunov`]). [`care_newton_kleinman`] runs Newton-Kleinman alone from a stabilizing gain.
//! faer 0.24 exposes a real Schur form but no eigenvalue reordering, hence no ordered-Schur method.

use faer::linalg::solvers::{DenseSolveCore, SolveLstsq};
use faer::{Mat, Side};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::case::text::{value_text, Num};
use crate::case::validation::ValidationError;
use crate::linear::error::{finite, invalid, numerical, LinearError};
use crate::linear::feedback::{gain_matrix, Gains, LinkFeedback};
use crate::linear::json::{json_field, json_number, json_numbers};
use crate::linear::prop2::{Prop2, StateSpace};
use crate::linear::spectra::Spectrum;

/// Largest number of sign-function iterations.
pub const MAX_SIGN_ITERATIONS: usize = 100;
/// Largest number of Newton-Kleinman steps of [`care_newton_kleinman`].
pub const MAX_NEWTON_STEPS: usize = 50;
/// Default relative tolerance of [`fit_structure`].
pub const STRUCTURE_TOL: f64 = 1e-8;

// ---------------------------------------------------------------------------------------------
// Small helpers
// ---------------------------------------------------------------------------------------------

fn symmetrize(m: &Mat<f64>) -> Mat<f64> {
    Mat::from_fn(m.nrows(), m.ncols(), |r, c| 0.5 * (m[(r, c)] + m[(c, r)]))
}

fn transpose(m: &Mat<f64>) -> Mat<f64> {
    m.transpose().to_owned()
}

/// LU inverse of a square matrix and `ln |det|`; fails on a zero or non-finite pivot.
fn inverse_logdet(z: &Mat<f64>, what: &str, hint: &str) -> Result<(Mat<f64>, f64), LinearError> {
    let lu = z.partial_piv_lu();
    let u = lu.U();
    let mut logdet = 0.0;
    for k in 0..z.nrows() {
        let d = u[(k, k)];
        if !d.is_finite() || d == 0.0 {
            return Err(numerical(
                what,
                format!("singular iterate: an eigenvalue on the imaginary axis ({hint})"),
            ));
        }
        logdet += d.abs().ln();
    }
    let inv = lu.inverse();
    finite(&inv, what)?;
    Ok((inv, logdet))
}

fn rel_change(new: &Mat<f64>, old: &Mat<f64>) -> f64 {
    let scale = new.norm_l2().max(f64::MIN_POSITIVE);
    (new - old).norm_l2() / scale
}

// ---------------------------------------------------------------------------------------------
// Validation of Q, R
// ---------------------------------------------------------------------------------------------

fn check_shapes(a: &Mat<f64>, b: &Mat<f64>, q: &Mat<f64>, r: &Mat<f64>) -> Result<(), LinearError> {
    let n = a.nrows();
    let m = b.ncols();
    if a.ncols() != n
        || b.nrows() != n
        || q.nrows() != n
        || q.ncols() != n
        || r.nrows() != m
        || r.ncols() != m
        || n == 0
        || m == 0
    {
        return Err(LinearError::Dimension(format!(
            "CARE with A {}x{}, B {}x{}, Q {}x{}, R {}x{}",
            a.nrows(),
            a.ncols(),
            b.nrows(),
            b.ncols(),
            q.nrows(),
            q.ncols(),
            r.nrows(),
            r.ncols()
        )));
    }
    for (m, what) in [(a, "A"), (b, "B"), (q, "Q"), (r, "R")] {
        finite(m, what)?;
    }
    let asym =
        |m: &Mat<f64>| (m - transpose(m)).norm_max() <= 1e-12 * m.norm_max().max(f64::MIN_POSITIVE);
    if !asym(q) {
        return Err(invalid("Q", "(matrix)", "not symmetric").into());
    }
    if !asym(r) {
        return Err(invalid("R", "(matrix)", "not symmetric").into());
    }
    let qe = q
        .self_adjoint_eigenvalues(Side::Lower)
        .map_err(|_| numerical("eigenvalues of Q", crate::linear::error::NO_CONVERGENCE))?;
    let qmax = qe.iter().fold(0.0f64, |a, &x| a.max(x.abs()));
    if qe.iter().any(|&x| x < -1e-12 * qmax) {
        return Err(invalid("Q", "(matrix)", "not positive semidefinite").into());
    }
    if r.llt(Side::Lower).is_err() {
        return Err(invalid("R", "(matrix)", "not positive definite").into());
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Lyapunov
// ---------------------------------------------------------------------------------------------

/// Solves `A^T X + X A + Q = 0` for a Hurwitz `A` by the sign function of
/// `[[A, 0], [-Q, -A^T]]`: `E <- (c E + E^-1 / c) / 2`, `Y <- (c Y + E^-T Y E^-1 / c) / 2`
/// from `E = A`, `Y = Q`; then `E -> -I` and `Y -> 2 X`.
pub fn lyapunov(a: &Mat<f64>, q: &Mat<f64>) -> Result<Mat<f64>, LinearError> {
    let n = a.nrows();
    if a.ncols() != n || q.nrows() != n || q.ncols() != n || n == 0 {
        return Err(LinearError::Dimension(format!(
            "Lyapunov with A {}x{}, Q {}x{}",
            a.nrows(),
            a.ncols(),
            q.nrows(),
            q.ncols()
        )));
    }
    finite(a, "A")?;
    finite(q, "Q")?;
    let mut e = a.clone();
    let mut y = q.clone();
    let mut scale = true;
    for _ in 0..MAX_SIGN_ITERATIONS {
        let (einv, logdet) = inverse_logdet(&e, "Lyapunov sign iteration", "A is not Hurwitz")?;
        let c = if scale {
            (-logdet / n as f64).exp()
        } else {
            1.0
        };
        let e_new = (&e * c + &einv * (1.0 / c)) * 0.5;
        let y_new = (&y * c + (transpose(&einv) * &y * &einv) * (1.0 / c)) * 0.5;
        let change = rel_change(&e_new, &e);
        e = e_new;
        y = symmetrize(&y_new);
        if change < 1e-2 {
            scale = false;
        }
        if change <= 1e-14 * (n as f64) {
            break;
        }
    }
    let id = Mat::<f64>::identity(n, n);
    let err = (&e + &id).norm_max();
    if !err.is_finite() || err > 1e-6 {
        return Err(numerical(
            "Lyapunov equation",
            format!(
                "A is not Hurwitz or the sign iteration did not converge (|sign(A) + I| = {})",
                Num(err)
            ),
        ));
    }
    let x = &y * 0.5;
    finite(&x, "Lyapunov solution")?;
    Ok(x)
}

// ---------------------------------------------------------------------------------------------
// Riccati
// ---------------------------------------------------------------------------------------------

/// The stabilizing solution of the CARE and what it gives.
#[derive(Clone, Debug)]
pub struct CareSolution {
    /// `P`, symmetric positive semidefinite.
    pub p: Mat<f64>,
    /// `K = R^-1 B^T P` (`u = -K z`).
    pub k: Mat<f64>,
    /// Relative residual, see [`riccati_residual`].
    pub residual: f64,
    /// Sign-function iterations on the Hamiltonian (0 for [`care_newton_kleinman`]).
    pub sign_iterations: usize,
    /// Newton-Kleinman steps taken (accepted polishing steps for [`care`]).
    pub newton_steps: usize,
    /// Spectrum of `A - B K`.
    pub spectrum: Spectrum,
}

/// `|A^T P + P A - P B R^-1 B^T P + Q|_F / (|Q|_F + 2 |A^T P|_F + |P B R^-1 B^T P|_F)`.
pub fn riccati_residual(
    a: &Mat<f64>,
    b: &Mat<f64>,
    q: &Mat<f64>,
    r: &Mat<f64>,
    p: &Mat<f64>,
) -> Result<f64, LinearError> {
    check_shapes(a, b, q, r)?;
    let s = s_matrix(b, r)?;
    let atp = transpose(a) * p;
    let psp = p * &s * p;
    let res = &atp + transpose(&atp) - &psp + q;
    let den = q.norm_l2() + 2.0 * atp.norm_l2() + psp.norm_l2();
    Ok(if den == 0.0 {
        res.norm_l2()
    } else {
        res.norm_l2() / den
    })
}

/// `R^-1 B^T` by Cholesky.
fn rinv_bt(b: &Mat<f64>, r: &Mat<f64>) -> Result<Mat<f64>, LinearError> {
    let llt = r
        .llt(Side::Lower)
        .map_err(|_| LinearError::from(invalid("R", "(matrix)", "not positive definite")))?;
    use faer::linalg::solvers::Solve;
    Ok(llt.solve(transpose(b)))
}

fn s_matrix(b: &Mat<f64>, r: &Mat<f64>) -> Result<Mat<f64>, LinearError> {
    Ok(b * rinv_bt(b, r)?)
}

fn finish(
    a: &Mat<f64>,
    b: &Mat<f64>,
    q: &Mat<f64>,
    r: &Mat<f64>,
    p: Mat<f64>,
    sign_iterations: usize,
    newton_steps: usize,
) -> Result<CareSolution, LinearError> {
    let k = rinv_bt(b, r)? * &p;
    let spectrum = Spectrum::of(&(a - b * &k))?;
    let residual = riccati_residual(a, b, q, r, &p)?;
    Ok(CareSolution {
        p,
        k,
        residual,
        sign_iterations,
        newton_steps,
        spectrum,
    })
}

/// One Newton-Kleinman step from gain `k`: solves `(A - B K)^T P + P (A - B K) + Q + K^T R K = 0`.
fn newton_step(
    a: &Mat<f64>,
    b: &Mat<f64>,
    q: &Mat<f64>,
    r: &Mat<f64>,
    k: &Mat<f64>,
) -> Result<Mat<f64>, LinearError> {
    let ak = a - b * k;
    let qk = q + transpose(k) * r * k;
    Ok(symmetrize(&lyapunov(&ak, &symmetrize(&qk))?))
}

/// Solves the CARE by the sign function of the Hamiltonian, then polishes with Newton-Kleinman
/// steps while the residual decreases. Requires `(A, B)` stabilizable and `(Q, A)` detectable
/// (no Hamiltonian eigenvalue on the imaginary axis); otherwise an error, never a wrong `P`.
pub fn care(
    a: &Mat<f64>,
    b: &Mat<f64>,
    q: &Mat<f64>,
    r: &Mat<f64>,
) -> Result<CareSolution, LinearError> {
    check_shapes(a, b, q, r)?;
    let n = a.nrows();
    let s = symmetrize(&s_matrix(b, r)?);
    // H = [[A, -S], [-Q, -A^T]]
    let mut z = Mat::<f64>::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, true) => a[(i, j)],
        (true, false) => -s[(i, j - n)],
        (false, true) => -q[(i - n, j)],
        (false, false) => -a[(j - n, i - n)],
    });
    let mut scale = true;
    let mut iterations = 0;
    let mut converged = false;
    for _ in 0..MAX_SIGN_ITERATIONS {
        iterations += 1;
        let (zinv, logdet) = inverse_logdet(
            &z,
            "Hamiltonian sign iteration",
            "(A, B) not stabilizable or (Q, A) not detectable",
        )?;
        let c = if scale {
            (-logdet / (2 * n) as f64).exp()
        } else {
            1.0
        };
        let z_new = (&z * c + &zinv * (1.0 / c)) * 0.5;
        let change = rel_change(&z_new, &z);
        z = z_new;
        if change < 1e-2 {
            scale = false;
        }
        if change <= 1e-13 * (n as f64).sqrt() {
            converged = true;
            break;
        }
    }
    // Sign iterates converge quadratically; a stagnating change near rounding level is accepted
    // if sign(H)^2 = I holds.
    let w = z;
    let id2 = Mat::<f64>::identity(2 * n, 2 * n);
    let inv_err = (&w * &w - &id2).norm_max();
    let involutory = inv_err.is_finite() && inv_err < 1e-6;
    if !(converged || involutory) {
        return Err(numerical(
            "Hamiltonian sign iteration",
            format!(
                "no convergence in {MAX_SIGN_ITERATIONS} iterations (|W^2 - I| = {}): (A, B) not \
                 stabilizable or (Q, A) not detectable?",
                Num(inv_err)
            ),
        ));
    }
    let lhs = Mat::<f64>::from_fn(2 * n, n, |i, j| {
        if i < n {
            w[(i, n + j)]
        } else {
            w[(i, n + j)] + if i - n == j { 1.0 } else { 0.0 }
        }
    });
    let rhs = Mat::<f64>::from_fn(2 * n, n, |i, j| {
        if i < n {
            -(w[(i, j)] + if i == j { 1.0 } else { 0.0 })
        } else {
            -w[(i, j)]
        }
    });
    let p = lhs.qr().solve_lstsq(&rhs);
    finite(&p, "CARE solution")?;
    let mut p = symmetrize(&p);
    let mut residual = riccati_residual(a, b, q, r, &p)?;
    // Polish.
    let rbt = rinv_bt(b, r)?;
    let mut steps = 0;
    for _ in 0..5 {
        let k = &rbt * &p;
        let candidate = match newton_step(a, b, q, r, &k) {
            Ok(x) => x,
            Err(_) => break,
        };
        let res = riccati_residual(a, b, q, r, &candidate)?;
        if res < residual {
            p = candidate;
            residual = res;
            steps += 1;
        } else {
            break;
        }
    }
    let sol = finish(a, b, q, r, p, iterations, steps)?;
    if !sol.spectrum.is_stable() {
        return Err(numerical(
            "CARE",
            format!(
                "the computed gain does not stabilize (max Re = {}): (A, B) not stabilizable?",
                Num(sol.spectrum.max_real)
            ),
        ));
    }
    Ok(sol)
}

/// Newton-Kleinman iteration from a stabilizing gain `k0` (`A - B k0` Hurwitz): each step a
/// Lyapunov equation ([`lyapunov`]); stops when `P` changes by less than `1e-13` relative.
pub fn care_newton_kleinman(
    a: &Mat<f64>,
    b: &Mat<f64>,
    q: &Mat<f64>,
    r: &Mat<f64>,
    k0: &Mat<f64>,
) -> Result<CareSolution, LinearError> {
    check_shapes(a, b, q, r)?;
    if k0.nrows() != b.ncols() || k0.ncols() != a.nrows() {
        return Err(LinearError::Dimension(format!(
            "initial gain is {}x{}, expected {}x{}",
            k0.nrows(),
            k0.ncols(),
            b.ncols(),
            a.nrows()
        )));
    }
    finite(k0, "initial gain")?;
    let start = Spectrum::of(&(a - b * k0))?;
    if !start.is_stable() {
        return Err(numerical(
            "Newton-Kleinman",
            format!(
                "the initial gain does not stabilize (max Re = {})",
                Num(start.max_real)
            ),
        ));
    }
    let rbt = rinv_bt(b, r)?;
    let mut p = newton_step(a, b, q, r, k0)?;
    let mut steps = 1;
    for _ in 1..MAX_NEWTON_STEPS {
        let k = &rbt * &p;
        let next = newton_step(a, b, q, r, &k)?;
        let change = rel_change(&next, &p);
        p = next;
        steps += 1;
        if change <= 1e-13 {
            break;
        }
    }
    finish(a, b, q, r, p, 0, steps)
}

// ---------------------------------------------------------------------------------------------
// Weights
// ---------------------------------------------------------------------------------------------

/// LQR weights on the paper's state `[dx, xq, dx_dot, xq_dot]` and input `du`.
#[derive(Clone, Debug)]
pub struct Weights {
    /// `Q`, `(6+4n)` square, symmetric positive semidefinite.
    pub q: Mat<f64>,
    /// `R`, `3 x 3`, symmetric positive definite.
    pub r: Mat<f64>,
}

impl Weights {
    /// Diagonal weights from `Q_diag` (`6+4n` entries, `>= 0`) and `R_diag` (3 entries, `> 0`).
    pub fn diagonal(q_diag: &[f64], r_diag: &[f64]) -> Self {
        let nq = q_diag.len();
        let nr = r_diag.len();
        Self {
            q: Mat::from_fn(nq, nq, |i, j| if i == j { q_diag[i] } else { 0.0 }),
            r: Mat::from_fn(nr, nr, |i, j| if i == j { r_diag[i] } else { 0.0 }),
        }
    }

    /// Identity weights `Q = I`, `R = I` for `n` links.
    pub fn identity(n: usize) -> Self {
        Self::diagonal(&vec![1.0; 6 + 4 * n], &[1.0; 3])
    }

    /// Reads weights for `n` links from JSON, at the top level or under `"lqr"`, in one of two forms:
    /// `{"Q_diag": [6+4n], "R_diag": [3]}`, or the scalar form
    /// `{"q_x": a, "q_v": b, "q_q": c | [n], "q_omega": d | [n], "r": e | [3]}` (`q_x`, `q_v` weigh
    /// all three components, `q_q[i]`, `q_omega[i]` both coordinates of link `i`).
    pub fn from_json(v: &Value, n: usize) -> Result<Self, ValidationError> {
        let top = v.as_object().ok_or_else(|| {
            invalid(
                "(document)",
                value_text(v),
                "expected a JSON object with the LQR weights",
            )
        })?;
        let (obj, path): (&Map<String, Value>, &str) = match top.get("lqr") {
            Some(x) => (
                x.as_object()
                    .ok_or_else(|| invalid("lqr", value_text(x), "expected an object"))?,
                "lqr",
            ),
            None => (top, ""),
        };
        let p = |k: &str| {
            if path.is_empty() {
                k.to_string()
            } else {
                format!("{path}.{k}")
            }
        };
        let dim = 6 + 4 * n;
        let (q_diag, r_diag) = if obj.contains_key("Q_diag") || obj.contains_key("R_diag") {
            let q = json_numbers(json_field(obj, path, "Q_diag")?, &p("Q_diag"))?;
            let r = json_numbers(json_field(obj, path, "R_diag")?, &p("R_diag"))?;
            if q.len() != dim {
                return Err(invalid(
                    p("Q_diag"),
                    format!("({} entries)", q.len()),
                    format!("expected 6 + 4n = {dim} entries for n = {n} links (state [dx, C^T xi_i, dx_dot, C^T xi_dot_i])"),
                ));
            }
            if r.len() != 3 {
                return Err(invalid(
                    p("R_diag"),
                    format!("({} entries)", r.len()),
                    "expected 3 entries",
                ));
            }
            (q, r)
        } else {
            let scalar_or_vec = |key: &str, len: usize| -> Result<Vec<f64>, ValidationError> {
                let x = json_field(obj, path, key)?;
                if x.is_array() {
                    let v = json_numbers(x, &p(key))?;
                    if v.len() != len {
                        return Err(invalid(
                            p(key),
                            format!("({} entries)", v.len()),
                            format!("expected a number or {len} entries"),
                        ));
                    }
                    Ok(v)
                } else {
                    Ok(vec![json_number(x, &p(key))?; len])
                }
            };
            let qx = json_number(json_field(obj, path, "q_x")?, &p("q_x"))?;
            let qv = json_number(json_field(obj, path, "q_v")?, &p("q_v"))?;
            let qq = scalar_or_vec("q_q", n)?;
            let qw = scalar_or_vec("q_omega", n)?;
            let r = scalar_or_vec("r", 3)?;
            let mut q = Vec::with_capacity(dim);
            q.extend([qx; 3]);
            q.extend(qq.iter().flat_map(|&x| [x, x]));
            q.extend([qv; 3]);
            q.extend(qw.iter().flat_map(|&x| [x, x]));
            (q, r)
        };
        let qname = if obj.contains_key("Q_diag") {
            "Q_diag"
        } else {
            "q"
        };
        for (i, &x) in q_diag.iter().enumerate() {
            if x < 0.0 {
                return Err(invalid(
                    format!("{}[{i}]", p(qname)),
                    Num(x).to_string(),
                    "state weights must be >= 0",
                ));
            }
        }
        let rname = if obj.contains_key("R_diag") {
            "R_diag"
        } else {
            "r"
        };
        for (i, &x) in r_diag.iter().enumerate() {
            if x <= 0.0 {
                return Err(invalid(
                    format!("{}[{i}]", p(rname)),
                    Num(x).to_string(),
                    "input weights must be > 0",
                ));
            }
        }
        Ok(Self::diagonal(&q_diag, &r_diag))
    }
}

// ---------------------------------------------------------------------------------------------
// The paper's structure
// ---------------------------------------------------------------------------------------------

/// A gain matrix projected on the paper's structure `K = [k_x I3, k_q_i S, k_v I3, k_w_i S]` of a
/// link-feedback form (with the vertical position and velocity gains allowed to differ).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StructureFit {
    /// The form whose block `S` was fitted.
    pub form: LinkFeedback,
    /// The fitted scalars; `k_x`, `k_v` are the horizontal ones.
    pub gains: Gains,
    /// Vertical position gain `K[2][2]`.
    pub k_x_vertical: f64,
    /// Vertical velocity gain `K[2][5+2n]`.
    pub k_v_vertical: f64,
    /// `|K - K_fit|_F / |K|_F`.
    pub residual: f64,
    /// `residual <= tol`: `K` has the form's structure.
    pub fits: bool,
    /// `fits` and the vertical gains equal the horizontal ones (relative `tol`): exactly the
    /// paper's `k_x I3`, `k_v I3`.
    pub paper_structure: bool,
}

/// Fits `K` (`3 x (6+4n)`) to the structure of `form` by orthogonal projection, block by block.
pub fn fit_structure(
    k: &Mat<f64>,
    n: usize,
    form: LinkFeedback,
    tol: f64,
) -> Result<StructureFit, LinearError> {
    let d = 3 + 2 * n;
    if k.nrows() != 3 || k.ncols() != 2 * d {
        return Err(LinearError::Dimension(format!(
            "gain is {}x{}, expected 3x{} for n = {n}",
            k.nrows(),
            k.ncols(),
            2 * d
        )));
    }
    finite(k, "gain")?;
    let s = form.block();
    let proj = |c0: usize| -> f64 {
        let mut num = 0.0;
        let mut den = 0.0;
        for (r, row) in s.iter().enumerate() {
            for (c, &sv) in row.iter().enumerate() {
                num += k[(r, c0 + c)] * sv;
                den += sv * sv;
            }
        }
        num / den
    };
    let gains = Gains {
        k_x: 0.5 * (k[(0, 0)] + k[(1, 1)]),
        k_v: 0.5 * (k[(0, d)] + k[(1, d + 1)]),
        k_q: (0..n).map(|i| proj(3 + 2 * i)).collect(),
        k_omega: (0..n).map(|i| proj(d + 3 + 2 * i)).collect(),
    };
    let (kz, kvz) = (k[(2, 2)], k[(2, d + 2)]);
    let mut fit = gain_matrix(n, &gains, form)?;
    fit[(2, 2)] = kz;
    fit[(2, d + 2)] = kvz;
    let scale = k.norm_l2();
    let residual = if scale == 0.0 {
        0.0
    } else {
        (k - &fit).norm_l2() / scale
    };
    let fits = residual <= tol;
    let close = |x: f64, y: f64| (x - y).abs() <= tol * x.abs().max(y.abs()).max(f64::MIN_POSITIVE);
    let paper_structure = fits && close(kz, gains.k_x) && close(kvz, gains.k_v);
    Ok(StructureFit {
        form,
        gains,
        k_x_vertical: kz,
        k_v_vertical: kvz,
        residual,
        fits,
        paper_structure,
    })
}

/// LQR on the Proposition 2 model: the solution, and its fit to the adopted and the printed forms.
#[derive(Clone, Debug)]
pub struct LqrResult {
    /// The state-space model used.
    pub system: StateSpace,
    /// The CARE solution (gain, residual, spectrum).
    pub solution: CareSolution,
    /// Fit of `K` to the adopted form ([`LinkFeedback::ADOPTED`]).
    pub adopted_fit: StructureFit,
    /// Fit of `K` to the printed form ([`LinkFeedback::AsPrinted`]).
    pub printed_fit: StructureFit,
}

/// Solves the LQR problem for the linearized model of Proposition 2 with the given weights.
pub fn lqr(model: &Prop2, w: &Weights) -> Result<LqrResult, LinearError> {
    let system = model.state_space()?;
    let solution = care(&system.a, &system.b, &w.q, &w.r)?;
    let adopted_fit = fit_structure(&solution.k, model.n, LinkFeedback::ADOPTED, STRUCTURE_TOL)?;
    let printed_fit = fit_structure(&solution.k, model.n, LinkFeedback::AsPrinted, STRUCTURE_TOL)?;
    Ok(LqrResult {
        system,
        solution,
        adopted_fit,
        printed_fit,
    })
}
