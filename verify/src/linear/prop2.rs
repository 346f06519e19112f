//! The linearized simplified model of Proposition 2 (`M x_dd + G x = B du`), its first-order
//! state space, the paper's example parameters and the hanging equilibrium.

use faer::linalg::solvers::DenseSolveCore;
use faer::{Mat, Side};
use nalgebra::{Matrix3, Vector3};

use super::error::{finite, invalid, numerical, LinearError};
use crate::case::validation::{validate, ValidationError};
use crate::dense::InertiaValues;
use crate::model::{Input, Params, State};

/// The largest link count of the analysis: the case format's ([`crate::case::json::MAX_LINKS`]).
pub use crate::case::json::MAX_LINKS;

/// The paper's numerical example (Section V) with `n` identical links of `m_i = 0.1`, `l_i = 0.1`:
/// `m = 0.5`, `J = diag(0.557, 0.557, 1.05) 1e-2`, `g = 9.81`.
pub fn paper_params(n: usize) -> Params {
    Params {
        m: 0.5,
        j: Matrix3::from_diagonal(&Vector3::new(0.557e-2, 0.557e-2, 1.05e-2)),
        g: 9.81,
        mi: vec![0.1; n],
        li: vec![0.1; n],
    }
}

/// The hanging equilibrium `x = 0, R = I, q_i = e3`, at rest, for `n` links.
pub fn hanging_state(n: usize) -> State {
    State {
        x: Vector3::zeros(),
        v: Vector3::zeros(),
        r: Matrix3::identity(),
        omega_body: Vector3::zeros(),
        q: vec![Vector3::z(); n],
        omega: vec![Vector3::zeros(); n],
    }
}

/// Validates parameters for the analysis: [`validate`] at the hanging equilibrium (finite
/// numbers, `m, m_i, l_i > 0`, `g >= 0`, `J` SPD, matching lengths) and `1 <= n <= 64`.
pub fn check_params(p: &Params) -> Result<(), ValidationError> {
    let n = p.mi.len();
    if n > MAX_LINKS {
        return Err(invalid(
            "params.mi",
            format!("({n} entries)"),
            format!("n = {n} links: at most {MAX_LINKS} are supported"),
        ));
    }
    let hover = Input {
        f: 0.0,
        m: Vector3::zeros(),
    };
    validate(p, &hanging_state(n), &hover)
}

/// The linearized simplified model `M x_dd + G x = B du` of Proposition 2, `x = [dx, C^T xi_i]`.
#[derive(Clone, Debug)]
pub struct Prop2 {
    /// Number of links `n`.
    pub n: usize,
    /// `M00 = m + sum m_i`.
    pub m00: f64,
    /// Gravity `g`.
    pub g: f64,
    /// Quadrotor inertia `J` (for the attitude extension).
    pub j: Matrix3<f64>,
    /// `M`, `(3+2n)` square, symmetric positive definite.
    pub mass: Mat<f64>,
    /// `G = diag(0_3, S_i g l_i I2)`.
    pub stiffness: Mat<f64>,
    /// `B = [I3; 0]`, `(3+2n) x 3`.
    pub input: Mat<f64>,
}

/// A first-order linear system `z_dot = A z + B u`.
#[derive(Clone, Debug)]
pub struct StateSpace {
    /// `A`, square.
    pub a: Mat<f64>,
    /// `B`, as many rows as `A`.
    pub b: Mat<f64>,
}

impl Prop2 {
    /// Builds `M`, `G`, `B` from validated parameters ([`check_params`]) and eq. (Mij).
    pub fn new(p: &Params) -> Result<Self, LinearError> {
        check_params(p)?;
        let n = p.mi.len();
        let iv = InertiaValues::new(p);
        let dim = 3 + 2 * n;
        let mut mass = Mat::<f64>::zeros(dim, dim);
        let mut stiffness = Mat::<f64>::zeros(dim, dim);
        let mut input = Mat::<f64>::zeros(dim, 3);
        // hat(e3) C = [[0,-1],[1,0],[0,0]].
        let e3_hat_c = [[0.0, -1.0], [1.0, 0.0], [0.0, 0.0]];
        for k in 0..3 {
            mass[(k, k)] = iv.m00;
            input[(k, k)] = 1.0;
        }
        for i in 0..n {
            let c0 = 3 + 2 * i;
            for (r, row) in e3_hat_c.iter().enumerate() {
                for (c, &h) in row.iter().enumerate() {
                    let v = -iv.m0(i) * h;
                    mass[(r, c0 + c)] = v;
                    mass[(c0 + c, r)] = v;
                }
            }
            // Exactly symmetric: M_ij computed once for j >= i (the product order of eq. (Mij)
            // would otherwise round differently for (i, j) and (j, i)).
            for j in i..n {
                let mij = iv.mij(i, j);
                for c in 0..2 {
                    mass[(c0 + c, 3 + 2 * j + c)] = mij;
                    mass[(3 + 2 * j + c, c0 + c)] = mij;
                }
            }
            for c in 0..2 {
                stiffness[(c0 + c, c0 + c)] = iv.tail[i] * p.g * p.li[i];
            }
        }
        Ok(Self {
            n,
            m00: iv.m00,
            g: p.g,
            j: p.j,
            mass,
            stiffness,
            input,
        })
    }

    /// Configuration dimension `3 + 2n`.
    pub fn dim(&self) -> usize {
        3 + 2 * self.n
    }

    /// `M^{-1}` by Cholesky (fails only if `M` is not positive definite to working precision).
    pub fn mass_inverse(&self) -> Result<Mat<f64>, LinearError> {
        let llt = self.mass.llt(Side::Lower).map_err(|_| {
            numerical(
                "Cholesky of M",
                "the mass matrix is not positive definite to working precision (masses and \
                     lengths spanning too many orders of magnitude)",
            )
        })?;
        let inv = llt.inverse();
        finite(&inv, "M^-1")?;
        Ok(inv)
    }

    /// The first-order system `z_dot = A z + B du`, `z = [x, x_dot]`:
    /// `A = [[0, I], [-M^-1 G, 0]]`, `B = [0; M^-1 B]`.
    pub fn state_space(&self) -> Result<StateSpace, LinearError> {
        let d = self.dim();
        let minv = self.mass_inverse()?;
        let mg = &minv * &self.stiffness;
        let mb = &minv * &self.input;
        let mut a = Mat::<f64>::zeros(2 * d, 2 * d);
        let mut b = Mat::<f64>::zeros(2 * d, 3);
        for r in 0..d {
            a[(r, d + r)] = 1.0;
            for c in 0..d {
                a[(d + r, c)] = -mg[(r, c)];
            }
            for c in 0..3 {
                b[(d + r, c)] = mb[(r, c)];
            }
        }
        Ok(StateSpace { a, b })
    }
}
