//! Gains of eq. (delu) and eq. (Mi), the candidate link-feedback forms, the feedback matrix and
//! the closed loops: of the simplified model, and the full linearization with the attitude loop.

use faer::Mat;
use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::error::{finite, invalid, numerical, LinearError};
use super::json::{json_field, json_number, json_numbers, value_text};
use super::prop2::{Prop2, StateSpace};
use crate::case::validation::ValidationError;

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
                return Err(invalid(
                    path(name),
                    crate::case::text::Num(x).to_string(),
                    "not a finite number",
                ));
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
                        crate::case::text::Num(*x).to_string(),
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
                    crate::case::text::Num(x).to_string(),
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

/// Reads gains from JSON: an object `{k_x, k_v, k_q: [n], k_omega: [n]}` with optional
/// `k_R_over_eps2`, `k_Omega_over_eps` (both or neither), either at the top level or under
/// `"gains"`; `k_x`, `k_v` and the attitude gains positive, the link gains any finite numbers.
/// Errors name the field (`gains.k_q[2]`, ...).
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
    // The position and velocity gains are positive, as `quadcable sim` requires of them.
    let positive = |key: &str| -> Result<f64, ValidationError> {
        let v = json_field(obj, path, key)?;
        let x = json_number(v, &p(key))?;
        if x > 0.0 {
            Ok(x)
        } else {
            Err(invalid(p(key), value_text(v), "must be positive"))
        }
    };
    let gains = Gains {
        k_x: positive("k_x")?,
        k_v: positive("k_v")?,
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
