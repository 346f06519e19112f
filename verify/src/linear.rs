//! The linearized simplified model of Proposition 2, the link-feedback forms of eq. (delu), the
//! PBH controllability test and closed-loop spectra (`docs/paper-notes.md, "Controller"`).
//!
//! Coordinates are the paper's: `delta q_i = xi_i x e3` with `xi_i . e3 = 0`, the link coordinates
//! are `C^T xi_i` (`C = [e1, e2]`), and `delta u = u + M00 g e3` is the deviation of the force on
//! the quadrotor from its hover value `u0 = -M00 g e3` (`e3` points down). The first-order state is
//! `[dx (3), C^T xi_1..n (2n), dx_dot (3), C^T xi_dot_1..n (2n)]`, dimension `6 + 4n`.
//!
//! Derivation (from eq. (xddot) and the Euler-Lagrange equation
//! `q_i x (M_i0 x_dd + sum_j M_ij q_j_dd) = S_i g l_i q_i x e3`, `S_i = sum_{a>=i} m_a`, linearized
//! at `q_i = e3` with `e3 x (xi x e3) = xi` and `(xi x e3) x e3 = -xi`):
//! `M00 dx_dd - sum_i M_0i hat(e3) C xq_i_dd = du` and
//! `M_i0 C^T hat(e3) dx_dd + sum_j M_ij xq_j_dd + S_i g l_i xq_i = 0`: the printed
//! `M_xq = [-M_0i hat(e3) C]`, `M_qq = [M_ij I2]`, `G_qq = diag(S_i g l_i I2)`.

use faer::linalg::solvers::DenseSolveCore;
use faer::{c64, Mat, Side};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::case::validation::{validate, ValidationError};
use crate::dense::InertiaValues;
use crate::model::{Input, Params, State};

/// Largest link count the analysis accepts (the CLI contract is `1..=64`).
pub const MAX_LINKS: usize = 64;

/// Default relative tolerance of the PBH rank test: `sigma_min <= tol * sigma_max` is rank deficient.
pub const PBH_REL_TOL: f64 = 1e-9;

// ---------------------------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------------------------

/// Failure of the linear analysis.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LinearError {
    /// A refused input: parameters, gains or weights (field path, value, reason).
    #[error("invalid input: {0}")]
    Invalid(#[from] ValidationError),
    /// Matrices of incompatible shapes were passed.
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    /// A factorization or eigen/singular value computation failed or produced non-finite numbers.
    #[error("numerical failure in {what}: {reason}")]
    Numerical {
        /// Which computation.
        what: String,
        /// What went wrong.
        reason: String,
    },
}

pub(crate) fn invalid(
    field: impl Into<String>,
    value: impl Into<String>,
    reason: impl Into<String>,
) -> ValidationError {
    ValidationError {
        field: field.into(),
        value: value.into(),
        reason: reason.into(),
    }
}

pub(crate) fn numerical(what: &str, reason: impl Into<String>) -> LinearError {
    LinearError::Numerical {
        what: what.into(),
        reason: reason.into(),
    }
}

// ---------------------------------------------------------------------------------------------
// Parameters
// ---------------------------------------------------------------------------------------------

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

/// Validates parameters for the analysis: [`crate::case::validation::validate`] at the hanging equilibrium
/// (finite numbers, `m, m_i, l_i > 0`, `g >= 0`, `J` SPD, matching lengths) and `1 <= n <= 64`.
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

// ---------------------------------------------------------------------------------------------
// Proposition 2
// ---------------------------------------------------------------------------------------------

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
        let llt = self
            .mass
            .llt(Side::Lower)
            .map_err(|e| numerical("Cholesky of M", format!("{e:?}")))?;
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

/// Refuses a matrix with a non-finite entry, naming it.
pub(crate) fn finite(m: &Mat<f64>, what: &str) -> Result<(), LinearError> {
    for c in 0..m.ncols() {
        for r in 0..m.nrows() {
            if !m[(r, c)].is_finite() {
                return Err(numerical(what, format!("non-finite entry at ({r}, {c})")));
            }
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Gains and the link-feedback forms
// ---------------------------------------------------------------------------------------------

/// Gains of eq. (delu): `k_x`, `k_v` on the quadrotor, `k_q[i]`, `k_omega[i]` per link.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    /// Position gain `k_x`.
    pub k_x: f64,
    /// Velocity gain `k_v` (the paper's `k_xdot`).
    pub k_v: f64,
    /// Link direction gains `k_q_i`, one per link.
    pub k_q: Vec<f64>,
    /// Link angular-velocity gains `k_omega_i`, one per link.
    pub k_omega: Vec<f64>,
}

/// Attitude-loop gains of eq. (Mi) as the paper prints them: `k_R / eps^2` and `k_Omega / eps`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AttitudeGains {
    /// `k_R / eps^2`.
    #[serde(rename = "k_R_over_eps2")]
    pub k_r_over_eps2: f64,
    /// `k_Omega / eps`.
    #[serde(rename = "k_Omega_over_eps")]
    pub k_omega_over_eps: f64,
}

impl Gains {
    /// The paper's printed gains for its `n = 5` example (Section V).
    pub fn paper_n5() -> Self {
        Self {
            k_x: 12.8,
            k_v: 4.22,
            k_q: vec![11.01, 6.67, 1.97, 0.41, 0.069],
            k_omega: vec![0.93, 0.24, 0.032, 0.030, 0.025],
        }
    }

    /// Checks finiteness and that `k_q`, `k_omega` have `n` entries (field paths under `prefix`).
    pub fn check(&self, n: usize, prefix: &str) -> Result<(), ValidationError> {
        let path = |k: &str| {
            if prefix.is_empty() {
                k.to_string()
            } else {
                format!("{prefix}.{k}")
            }
        };
        for (name, x) in [("k_x", self.k_x), ("k_v", self.k_v)] {
            if !x.is_finite() {
                return Err(invalid(path(name), x.to_string(), "not a finite number"));
            }
        }
        for (name, v) in [("k_q", &self.k_q), ("k_omega", &self.k_omega)] {
            if v.len() != n {
                return Err(invalid(
                    path(name),
                    format!("({} entries)", v.len()),
                    format!("has {} entries but the model has n = {n} links", v.len()),
                ));
            }
            for (i, x) in v.iter().enumerate() {
                if !x.is_finite() {
                    return Err(invalid(
                        format!("{}[{i}]", path(name)),
                        x.to_string(),
                        "not a finite number",
                    ));
                }
            }
        }
        Ok(())
    }
}

impl AttitudeGains {
    /// The paper's printed attitude gains: `k_R/eps^2 = 0.65`, `k_Omega/eps = 0.11`.
    pub fn paper() -> Self {
        Self {
            k_r_over_eps2: 0.65,
            k_omega_over_eps: 0.11,
        }
    }

    /// Checks that both gains are finite and positive (field paths under `prefix`).
    pub fn check(&self, prefix: &str) -> Result<(), ValidationError> {
        let path = |k: &str| {
            if prefix.is_empty() {
                k.to_string()
            } else {
                format!("{prefix}.{k}")
            }
        };
        for (name, x) in [
            ("k_R_over_eps2", self.k_r_over_eps2),
            ("k_Omega_over_eps", self.k_omega_over_eps),
        ] {
            if !(x.is_finite() && x > 0.0) {
                return Err(invalid(
                    path(name),
                    x.to_string(),
                    "must be a finite positive number",
                ));
            }
        }
        Ok(())
    }
}

/// How the link term of eq. (delu) acts, in terms of `xi_i = C xq_i` (the rotation axis of the
/// link's tilt) and the horizontal displacement `d_i = C^T (q_i - e3) = C^T (xi_i x e3)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LinkFeedback {
    /// As printed: `du = -k_q I_{3x2} C^T xi_i - k_w I_{3x2} C^T xi_i_dot`, a push along the
    /// rotation axis `xi_i = e3 x q_i`, 90 degrees from the link's displacement.
    AsPrinted,
    /// The printed law with the opposite sign: a push along `-xi_i`.
    AsPrintedNegated,
    /// `du = -k_q d_i - k_w d_i_dot`: a push against the link's horizontal displacement.
    DisplacementOppose,
    /// `du = +k_q d_i + k_w d_i_dot`: a push toward the displacement (the quadrotor moves to get
    /// back over the payload). The form this project adopts (`docs/paper-notes.md, "Controller"`).
    DisplacementFollow,
}

impl LinkFeedback {
    /// All candidate forms, the printed one first.
    pub const ALL: [LinkFeedback; 4] = [
        LinkFeedback::AsPrinted,
        LinkFeedback::AsPrintedNegated,
        LinkFeedback::DisplacementOppose,
        LinkFeedback::DisplacementFollow,
    ];

    /// The form the project adopts: stable with the paper's gains and supported by the derivation.
    pub const ADOPTED: LinkFeedback = LinkFeedback::DisplacementFollow;

    /// Short snake-case name (as in JSON output).
    pub fn name(self) -> &'static str {
        match self {
            LinkFeedback::AsPrinted => "as_printed",
            LinkFeedback::AsPrintedNegated => "as_printed_negated",
            LinkFeedback::DisplacementOppose => "displacement_oppose",
            LinkFeedback::DisplacementFollow => "displacement_follow",
        }
    }

    /// The `3 x 2` block `S` with `du = -k_q S xq_i - k_w S xq_i_dot` (rows: force components).
    ///
    /// `d_i = D xq_i` with `D = -C^T hat(e3) C = [[0, 1], [-1, 0]]`, so the displacement forms
    /// use `S = -/+ C D`.
    pub fn block(self) -> [[f64; 2]; 3] {
        match self {
            LinkFeedback::AsPrinted => [[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]],
            LinkFeedback::AsPrintedNegated => [[-1.0, 0.0], [0.0, -1.0], [0.0, 0.0]],
            LinkFeedback::DisplacementOppose => [[0.0, 1.0], [-1.0, 0.0], [0.0, 0.0]],
            LinkFeedback::DisplacementFollow => [[0.0, -1.0], [1.0, 0.0], [0.0, 0.0]],
        }
    }
}

/// The feedback matrix `K` (`3 x (6+4n)`) with `du = -K z`, `z = [dx, xq, dx_dot, xq_dot]`:
/// `K = [k_x I3, k_q_i S, k_v I3, k_w_i S]` for the form's block `S` ([`LinkFeedback::block`]).
pub fn gain_matrix(n: usize, gains: &Gains, form: LinkFeedback) -> Result<Mat<f64>, LinearError> {
    gains.check(n, "gains")?;
    let d = 3 + 2 * n;
    let s = form.block();
    let mut k = Mat::<f64>::zeros(3, 2 * d);
    for r in 0..3 {
        k[(r, r)] = gains.k_x;
        k[(r, d + r)] = gains.k_v;
        for i in 0..n {
            for c in 0..2 {
                k[(r, 3 + 2 * i + c)] = gains.k_q[i] * s[r][c];
                k[(r, d + 3 + 2 * i + c)] = gains.k_omega[i] * s[r][c];
            }
        }
    }
    Ok(k)
}

/// `A - B K`, checking shapes.
pub fn closed_loop(ss: &StateSpace, k: &Mat<f64>) -> Result<Mat<f64>, LinearError> {
    let nx = ss.a.nrows();
    if ss.a.ncols() != nx || ss.b.nrows() != nx || k.nrows() != ss.b.ncols() || k.ncols() != nx {
        return Err(LinearError::Dimension(format!(
            "A is {}x{}, B is {}x{}, K is {}x{}",
            ss.a.nrows(),
            ss.a.ncols(),
            ss.b.nrows(),
            ss.b.ncols(),
            k.nrows(),
            k.ncols()
        )));
    }
    Ok(&ss.a - &ss.b * k)
}

/// Closed loop of the simplified model (Section III) for the given gains and link-feedback form.
pub fn reduced_closed_loop(
    model: &Prop2,
    gains: &Gains,
    form: LinkFeedback,
) -> Result<Mat<f64>, LinearError> {
    let ss = model.state_space()?;
    let k = gain_matrix(model.n, gains, form)?;
    closed_loop(&ss, &k)
}

/// How the attitude command's derivatives enter the moment of eq. (Mi) in the full linearization.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AttitudeFeedforward {
    /// `Omega_c`, `Omega_c_dot` exact (from the closed-loop flow), as eq. (Mi) requires.
    Exact,
    /// `Omega_c = Omega_c_dot = 0` in eq. (Mi): attitude PD toward `R_c` only.
    None,
}

/// The full linearization at hover (translational model, attitude, and the controller of
/// Section IV with the corrected signs `A = -M00 g e3 + du_c`, `f = -A . R e3`), state
/// `[x, x_dot, eta, Omega]` (`R = I + hat(eta)`), dimension `12 + 4n`.
///
/// To first order: `du = -df e3 + M00 g hat(e3) eta` with `df = -e3 . du_c`;
/// `R_c = I + hat(eta_c)` with `eta_c = -hat(e3) du_c / (M00 g)` (from `b3c = -A/|A|` and a fixed
/// `b1d = e1`); `e_R = eta - eta_c`, `e_Omega = Omega - Omega_c`, `Omega_c = eta_c_dot`; and
/// `J Omega_dot = -k_R/eps^2 e_R - k_Omega/eps e_Omega + J Omega_c_dot`.
pub fn full_closed_loop(
    model: &Prop2,
    gains: &Gains,
    form: LinkFeedback,
    att: &AttitudeGains,
    feedforward: AttitudeFeedforward,
) -> Result<Mat<f64>, LinearError> {
    att.check("gains")?;
    let n = model.n;
    let d = model.dim();
    let nz = 2 * d + 6;
    let (ix, iv, ie, iw) = (0, d, 2 * d, 2 * d + 3);
    let minv = model.mass_inverse()?;
    let k = gain_matrix(n, gains, form)?;
    let m00g = model.m00 * model.g;
    // Linear maps are nz-column matrices acting on z.
    // du_c = -K [x; x_dot]  (3 x nz)
    let mut du_c = Mat::<f64>::zeros(3, nz);
    for r in 0..3 {
        for c in 0..2 * d {
            du_c[(r, c)] = -k[(r, c)];
        }
    }
    let e3_hat = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let to_mat = |m: &Matrix3<f64>| Mat::<f64>::from_fn(3, 3, |r, c| m[(r, c)]);
    let e3e3 = to_mat(&Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0));
    let hat3 = to_mat(&e3_hat);
    // eta_c = L du_c, L = -hat(e3) / (M00 g).
    let l = to_mat(&(-e3_hat / m00g));
    // Selection maps.
    let sel = |start: usize, len: usize| {
        let mut s = Mat::<f64>::zeros(len, nz);
        for r in 0..len {
            s[(r, start + r)] = 1.0;
        }
        s
    };
    let (sx, sv, se, sw) = (sel(ix, d), sel(iv, d), sel(ie, 3), sel(iw, 3));
    let b0 = &model.input;
    let g = &model.stiffness;
    // du = E3 du_c + M00 g hat(e3) eta
    let du = &e3e3 * &du_c + (&hat3 * &se) * m00g;
    // x_ddot = M^-1 (B du - G x)
    let acc = &minv * &(b0 * &du - g * &sx);
    // Time derivatives along the flow (linear): x_dot -> sv, x_ddot -> acc, eta_dot -> sw.
    // du_c_dot = -K [x_dot; x_ddot]
    let kp = k.as_ref().subcols(0, d).to_owned();
    let kd = k.as_ref().subcols(d, d).to_owned();
    let du_c_dot = -(&kp * &sv) - &kd * &acc;
    let du_dot = &e3e3 * &du_c_dot + (&hat3 * &sw) * m00g;
    let jerk = &minv * &(b0 * &du_dot - g * &sv);
    let du_c_ddot = -(&kp * &acc) - &kd * &jerk;
    let eta_c = &l * &du_c;
    let (omega_c, omega_c_dot) = match feedforward {
        AttitudeFeedforward::Exact => (&l * &du_c_dot, &l * &du_c_ddot),
        AttitudeFeedforward::None => (Mat::<f64>::zeros(3, nz), Mat::<f64>::zeros(3, nz)),
    };
    let e_r = &se - &eta_c;
    let e_w = &sw - &omega_c;
    let jinv = model
        .j
        .try_inverse()
        .ok_or_else(|| numerical("J^-1", "J is singular"))?;
    let jinv = to_mat(&jinv);
    let omega_dot =
        &jinv * &(e_r * (-att.k_r_over_eps2) - e_w * att.k_omega_over_eps) + omega_c_dot;
    let mut a = Mat::<f64>::zeros(nz, nz);
    for c in 0..nz {
        for r in 0..d {
            a[(ix + r, c)] = sv[(r, c)];
            a[(iv + r, c)] = acc[(r, c)];
        }
        for r in 0..3 {
            a[(ie + r, c)] = sw[(r, c)];
            a[(iw + r, c)] = omega_dot[(r, c)];
        }
    }
    finite(&a, "full closed loop")?;
    Ok(a)
}

// ---------------------------------------------------------------------------------------------
// Spectra
// ---------------------------------------------------------------------------------------------

/// A complex eigenvalue.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Eigenvalue {
    /// Real part.
    pub re: f64,
    /// Imaginary part.
    pub im: f64,
}

impl Eigenvalue {
    /// Modulus `|lambda|`.
    pub fn abs(self) -> f64 {
        self.re.hypot(self.im)
    }

    fn c(self) -> c64 {
        c64::new(self.re, self.im)
    }
}

impl std::fmt::Display for Eigenvalue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.im == 0.0 {
            write!(f, "{:.6}", self.re)
        } else {
            let sign = if self.im < 0.0 { '-' } else { '+' };
            write!(f, "{:.6} {sign} {:.6}i", self.re, self.im.abs())
        }
    }
}

/// One mode: a real eigenvalue or the upper member of a complex-conjugate pair.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mode {
    /// The eigenvalue (`im >= 0`).
    pub eigenvalue: Eigenvalue,
    /// `true` for a complex pair (`im > 0`).
    pub complex_pair: bool,
    /// Damping ratio `-Re / |lambda|` (`1` or `-1` for a real eigenvalue, NaN-free: `1` at 0).
    pub damping_ratio: f64,
    /// Natural frequency `|lambda|` (rad/s).
    pub natural_frequency: f64,
    /// Time constant `1 / |Re|` (s); infinite when `Re = 0`.
    pub time_constant: f64,
}

/// The spectrum of a real square matrix with the summary the gain analysis reports.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spectrum {
    /// All eigenvalues, by decreasing real part, then decreasing imaginary part.
    pub eigenvalues: Vec<Eigenvalue>,
    /// Largest real part; the matrix is Hurwitz iff this is negative.
    pub max_real: f64,
    /// The slowest mode (largest real part; the upper member if it is a pair).
    pub slowest: Mode,
    /// One entry per real eigenvalue and per complex pair, in the order of `eigenvalues`.
    pub modes: Vec<Mode>,
}

impl Spectrum {
    /// Eigenvalues of `a` with faer's eigendecomposition of a general real matrix.
    pub fn of(a: &Mat<f64>) -> Result<Self, LinearError> {
        if a.nrows() != a.ncols() || a.nrows() == 0 {
            return Err(LinearError::Dimension(format!(
                "spectrum of a {}x{} matrix",
                a.nrows(),
                a.ncols()
            )));
        }
        finite(a, "eigenvalues")?;
        let ev = a
            .eigenvalues()
            .map_err(|e| numerical("eigenvalues", format!("{e:?}")))?;
        let mut eigenvalues: Vec<Eigenvalue> = ev
            .iter()
            .map(|z| Eigenvalue { re: z.re, im: z.im })
            .collect();
        if eigenvalues
            .iter()
            .any(|z| !z.re.is_finite() || !z.im.is_finite())
        {
            return Err(numerical("eigenvalues", "non-finite eigenvalue"));
        }
        eigenvalues.sort_by(|x, y| y.re.total_cmp(&x.re).then(y.im.total_cmp(&x.im)));
        let modes: Vec<Mode> = eigenvalues
            .iter()
            .filter(|z| z.im >= 0.0)
            .map(|&z| mode(z))
            .collect();
        let max_real = eigenvalues[0].re;
        let slowest = modes
            .iter()
            .copied()
            .max_by(|x, y| x.eigenvalue.re.total_cmp(&y.eigenvalue.re))
            .unwrap_or_else(|| mode(eigenvalues[0]));
        Ok(Self {
            eigenvalues,
            max_real,
            slowest,
            modes,
        })
    }

    /// Whether every eigenvalue has a negative real part.
    pub fn is_stable(&self) -> bool {
        self.max_real < 0.0
    }

    /// The complex pairs (upper members) with their damping ratios.
    pub fn pairs(&self) -> impl Iterator<Item = &Mode> {
        self.modes.iter().filter(|m| m.complex_pair)
    }

    /// Smallest damping ratio over the complex pairs (`None` if there are none).
    pub fn min_damping_ratio(&self) -> Option<f64> {
        self.pairs().map(|m| m.damping_ratio).min_by(f64::total_cmp)
    }
}

fn mode(z: Eigenvalue) -> Mode {
    let abs = z.abs();
    let complex_pair = z.im > 0.0;
    let damping_ratio = if abs == 0.0 { 1.0 } else { -z.re / abs };
    Mode {
        eigenvalue: z,
        complex_pair,
        damping_ratio,
        natural_frequency: abs,
        time_constant: if z.re == 0.0 {
            f64::INFINITY
        } else {
            1.0 / z.re.abs()
        },
    }
}

// ---------------------------------------------------------------------------------------------
// Controllability (PBH)
// ---------------------------------------------------------------------------------------------

/// The PBH rank test at one eigenvalue: singular values of `[A - lambda I, B]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PbhTest {
    /// The eigenvalue of `A` tested (the representative of a cluster, `im >= 0`).
    pub eigenvalue: Eigenvalue,
    /// Smallest singular value of `[A - lambda I, B]` (the `nx`-th).
    pub sigma_min: f64,
    /// Largest singular value.
    pub sigma_max: f64,
}

impl PbhTest {
    /// `sigma_min / sigma_max`, the relative distance to rank deficiency.
    pub fn margin(&self) -> f64 {
        if self.sigma_max == 0.0 {
            0.0
        } else {
            self.sigma_min / self.sigma_max
        }
    }
}

/// Result of [`pbh`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "verdict", rename_all = "snake_case")]
pub enum Controllability {
    /// Full rank at every eigenvalue; `weakest` has the smallest margin.
    Controllable {
        /// The test with the smallest relative margin.
        weakest: PbhTest,
        /// The relative tolerance used.
        tol: f64,
    },
    /// Rank deficient at `eigenvalue` (the first such, by decreasing real part); `all` lists
    /// every rank-deficient test.
    Uncontrollable {
        /// An uncontrollable eigenvalue.
        eigenvalue: Eigenvalue,
        /// Every rank-deficient test.
        all: Vec<PbhTest>,
        /// The relative tolerance used.
        tol: f64,
    },
}

impl Controllability {
    /// Whether the pair is controllable.
    pub fn is_controllable(&self) -> bool {
        matches!(self, Controllability::Controllable { .. })
    }
}

/// PBH test: `(A, B)` is controllable iff `rank [A - lambda I, B] = nx` for every eigenvalue
/// `lambda` of `A`, decided by an SVD with `sigma_nx <= rel_tol * sigma_1` meaning deficient.
///
/// Only eigenvalues with `im >= 0` are tested (the rank at a conjugate is the same for real
/// `A, B`), and eigenvalues closer than `1e-8 (1 + |lambda|)` are tested once.
pub fn pbh(a: &Mat<f64>, b: &Mat<f64>, rel_tol: f64) -> Result<Controllability, LinearError> {
    let nx = a.nrows();
    if a.ncols() != nx || b.nrows() != nx || b.ncols() == 0 || nx == 0 {
        return Err(LinearError::Dimension(format!(
            "PBH with A {}x{} and B {}x{}",
            a.nrows(),
            a.ncols(),
            b.nrows(),
            b.ncols()
        )));
    }
    if !(rel_tol.is_finite() && rel_tol > 0.0) {
        return Err(invalid(
            "rel_tol",
            rel_tol.to_string(),
            "must be a finite positive number",
        )
        .into());
    }
    finite(b, "PBH input matrix")?;
    let spec = Spectrum::of(a)?;
    let mut reps: Vec<Eigenvalue> = Vec::new();
    for z in spec.eigenvalues.iter().filter(|z| z.im >= 0.0) {
        let close = reps
            .iter()
            .any(|r| (r.c() - z.c()).norm() <= 1e-8 * (1.0 + z.abs()));
        if !close {
            reps.push(*z);
        }
    }
    let m = b.ncols();
    let mut tests = Vec::with_capacity(reps.len());
    for z in reps {
        let lam = z.c();
        let mat = Mat::<c64>::from_fn(nx, nx + m, |r, c| {
            if c < nx {
                let v = c64::new(a[(r, c)], 0.0);
                if r == c {
                    v - lam
                } else {
                    v
                }
            } else {
                c64::new(b[(r, c - nx)], 0.0)
            }
        });
        let sv = mat
            .singular_values()
            .map_err(|e| numerical("PBH singular values", format!("{e:?}")))?;
        let sigma_max = sv.first().copied().unwrap_or(0.0);
        let sigma_min = sv.get(nx - 1).copied().unwrap_or(0.0);
        tests.push(PbhTest {
            eigenvalue: z,
            sigma_min,
            sigma_max,
        });
    }
    let deficient: Vec<PbhTest> = tests
        .iter()
        .copied()
        .filter(|t| t.margin() <= rel_tol)
        .collect();
    if let Some(first) = deficient.first() {
        return Ok(Controllability::Uncontrollable {
            eigenvalue: first.eigenvalue,
            all: deficient,
            tol: rel_tol,
        });
    }
    let weakest = tests
        .iter()
        .copied()
        .min_by(|x, y| x.margin().total_cmp(&y.margin()))
        .ok_or_else(|| numerical("PBH", "no eigenvalues"))?;
    Ok(Controllability::Controllable {
        weakest,
        tol: rel_tol,
    })
}

// ---------------------------------------------------------------------------------------------
// JSON readers (gains)
// ---------------------------------------------------------------------------------------------

fn value_text(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 80 {
        format!("{}...", s.chars().take(80).collect::<String>())
    } else {
        s
    }
}

pub(crate) fn json_number(v: &Value, path: &str) -> Result<f64, ValidationError> {
    match v.as_f64() {
        Some(x) if x.is_finite() && v.is_number() => Ok(x),
        _ => Err(invalid(path, value_text(v), "expected a finite number")),
    }
}

pub(crate) fn json_numbers(v: &Value, path: &str) -> Result<Vec<f64>, ValidationError> {
    let a = v
        .as_array()
        .ok_or_else(|| invalid(path, value_text(v), "expected an array of numbers"))?;
    a.iter()
        .enumerate()
        .map(|(i, x)| json_number(x, &format!("{path}[{i}]")))
        .collect()
}

pub(crate) fn json_field<'a>(
    map: &'a Map<String, Value>,
    path: &str,
    key: &str,
) -> Result<&'a Value, ValidationError> {
    map.get(key).ok_or_else(|| {
        invalid(
            if path.is_empty() {
                key.to_string()
            } else {
                format!("{path}.{key}")
            },
            "(missing)",
            "missing field",
        )
    })
}

/// Reads gains from JSON: an object `{k_x, k_v, k_q: [n], k_omega: [n]}` with optional
/// `k_R_over_eps2`, `k_Omega_over_eps` (both or neither), either at the top level or under
/// `"gains"`. Errors name the field (`gains.k_q[2]`, ...).
pub fn gains_from_json(
    v: &Value,
    n: usize,
) -> Result<(Gains, Option<AttitudeGains>), ValidationError> {
    let top = v.as_object().ok_or_else(|| {
        invalid(
            "(document)",
            value_text(v),
            "expected a JSON object with the gains",
        )
    })?;
    let (obj, path) = match top.get("gains") {
        Some(g) => (
            g.as_object()
                .ok_or_else(|| invalid("gains", value_text(g), "expected an object"))?,
            "gains",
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
    let gains = Gains {
        k_x: json_number(json_field(obj, path, "k_x")?, &p("k_x"))?,
        k_v: json_number(json_field(obj, path, "k_v")?, &p("k_v"))?,
        k_q: json_numbers(json_field(obj, path, "k_q")?, &p("k_q"))?,
        k_omega: json_numbers(json_field(obj, path, "k_omega")?, &p("k_omega"))?,
    };
    gains.check(n, path)?;
    let att = match (obj.get("k_R_over_eps2"), obj.get("k_Omega_over_eps")) {
        (None, None) => None,
        (Some(r), Some(w)) => {
            let att = AttitudeGains {
                k_r_over_eps2: json_number(r, &p("k_R_over_eps2"))?,
                k_omega_over_eps: json_number(w, &p("k_Omega_over_eps"))?,
            };
            att.check(path)?;
            Some(att)
        }
        (Some(_), None) => {
            return Err(invalid(
                p("k_Omega_over_eps"),
                "(missing)",
                "given k_R_over_eps2 without it",
            ))
        }
        (None, Some(_)) => {
            return Err(invalid(
                p("k_R_over_eps2"),
                "(missing)",
                "given k_Omega_over_eps without it",
            ))
        }
    };
    Ok((gains, att))
}
