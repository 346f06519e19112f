//! Validation of cases: the typed errors ([`ValidationError`], [`ModelError`]), the structural
//! checks every forward-dynamics evaluation makes ([`check_structure`]), the full validation of a
//! case as the format requires ([`validate`]), and the finiteness check of results.

use nalgebra::{Matrix3, Vector3};
use quadcable_params::ParamsFault;

use super::text::Num;
use crate::model::{Accel, Input, Params, State};

/// Tolerance on `| |q_i| - 1 |` accepted by [`validate`].
pub const UNIT_TOL: f64 = 1e-9;
/// Tolerance on `|q_i . omega_i| / max(1, |omega_i|)` accepted by [`validate`].
pub const TANGENT_TOL: f64 = 1e-9;
/// Tolerance on `||R^T R - I||_F` accepted by [`validate`].
pub const ROTATION_TOL: f64 = 1e-9;
/// Relative tolerance on the asymmetry of `J`, `max |J_ij - J_ji| / max |J_ij|`, accepted by
/// [`validate`]: the one tolerance of `quadcable_params`, which decides.
pub use quadcable_params::INERTIA_SYMMETRY_TOL as SYMMETRY_TOL;

// ---------------------------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------------------------

/// A refused input: the field (case-JSON path, e.g. `state.q[2]`), its value as text, and why.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{field} = {value}: {reason}")]
pub struct ValidationError {
    /// Path of the field in the case-JSON vocabulary, e.g. `params.J[0][1]` or `state.q[2]`.
    pub field: String,
    /// The offending value, as text.
    pub value: String,
    /// Why the value is refused.
    pub reason: String,
}

impl ValidationError {
    pub(crate) fn new(
        field: impl Into<String>,
        value: impl Into<String>,
        reason: impl Into<String>,
    ) -> Self {
        Self {
            field: field.into(),
            value: value.into(),
            reason: reason.into(),
        }
    }
}

/// Failure of a forward-dynamics evaluation (either formulation).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// The input is structurally unusable (no links, mismatched lengths, non-finite numbers,
    /// non-positive masses or lengths).
    #[error("invalid input: {0}")]
    Invalid(#[from] ValidationError),
    /// A linear system of the formulation is singular to working precision.
    #[error("singular system: {what}")]
    Singular {
        /// Which system (e.g. `J`, `ELwm matrix`, `tension tridiagonal`).
        what: String,
    },
    /// The computation produced a non-finite output (overflow).
    #[error(
        "{field} is not finite: the state's numbers are too large for it to be represented in \
         f64 (an overflow, not a result)"
    )]
    NonFiniteResult {
        /// Output field (result-JSON name, e.g. `qdd[3]`).
        field: String,
    },
}

// ---------------------------------------------------------------------------------------------
// Validation
// ---------------------------------------------------------------------------------------------

fn fmt_vec(v: &Vector3<f64>) -> String {
    format!("[{}, {}, {}]", Num(v[0]), Num(v[1]), Num(v[2]))
}

fn fmt_mat(m: &Matrix3<f64>) -> String {
    let row = |i: usize| {
        format!(
            "[{}, {}, {}]",
            Num(m[(i, 0)]),
            Num(m[(i, 1)]),
            Num(m[(i, 2)])
        )
    };
    format!("[{}, {}, {}]", row(0), row(1), row(2))
}

fn finite_scalar(field: &str, x: f64) -> Result<(), ValidationError> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(ValidationError::new(
            field,
            Num(x).to_string(),
            "not a finite number",
        ))
    }
}

fn finite_vec(field: &str, v: &Vector3<f64>) -> Result<(), ValidationError> {
    for k in 0..3 {
        if !v[k].is_finite() {
            return Err(ValidationError::new(
                format!("{field}[{k}]"),
                Num(v[k]).to_string(),
                "not a finite number",
            ));
        }
    }
    Ok(())
}

fn finite_mat(field: &str, m: &Matrix3<f64>) -> Result<(), ValidationError> {
    for r in 0..3 {
        for c in 0..3 {
            if !m[(r, c)].is_finite() {
                return Err(ValidationError::new(
                    format!("{field}[{r}][{c}]"),
                    Num(m[(r, c)]).to_string(),
                    "not a finite number",
                ));
            }
        }
    }
    Ok(())
}

/// `J` as an array of rows, the layout of `quadcable_params`.
fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|r| [m[(r, 0)], m[(r, 1)], m[(r, 2)]])
}

/// The refusal of `quadcable_params` as a field-named error with the offending value.
fn params_error(p: &Params, fault: ParamsFault) -> ValidationError {
    let positive =
        |field: String, x: f64| ValidationError::new(field, Num(x).to_string(), "must be positive");
    match fault {
        ParamsFault::LinkCount => ValidationError::new(
            "params.li",
            format!("({} entries)", p.li.len()),
            format!("{fault} (params.mi has {})", p.mi.len()),
        ),
        ParamsFault::NonFinite => {
            ValidationError::new("params", "(a parameter)", fault.to_string())
        }
        ParamsFault::QuadrotorMass => positive("params.m".into(), p.m),
        ParamsFault::LinkMass(i) => positive(format!("params.mi[{i}]"), p.mi[i]),
        ParamsFault::LinkLength(i) => positive(format!("params.li[{i}]"), p.li[i]),
        ParamsFault::Gravity => ValidationError::new(
            "params.g",
            Num(p.g).to_string(),
            "must be >= 0 (gravity is +g e3, e3 pointing down)",
        ),
        ParamsFault::InertiaAsymmetric => {
            let asym = quadcable_params::inertia_asymmetry(&rows(&p.j));
            ValidationError::new(
                "params.J",
                fmt_mat(&p.j),
                format!(
                    "not symmetric: max |J_ij - J_ji| = {} > {} * max |J_ij|",
                    Num(asym),
                    Num(SYMMETRY_TOL)
                ),
            )
        }
        ParamsFault::InertiaIndefinite => {
            let [a, b, c] = quadcable_params::inertia_minors(&rows(&p.j));
            ValidationError::new(
                "params.J",
                fmt_mat(&p.j),
                format!(
                    "not positive definite: the leading principal minors of (J + J^T) / 2 are \
                     [{}, {}, {}] (Sylvester's criterion: all must be positive)",
                    Num(a),
                    Num(b),
                    Num(c)
                ),
            )
        }
    }
}

/// Structural checks every forward-dynamics call makes: `n >= 1`, matching lengths of `mi`, `li`,
/// `q`, `omega`, all numbers finite, `m, m_i, l_i > 0` (decided by `quadcable_params::check`).
///
/// It does not check the manifold constraints (`|q_i| = 1`, `q_i . omega_i = 0`, `R` in SO(3)) or
/// `J` SPD: integrators evaluate the dynamics slightly off the manifold (see [`validate`]).
pub fn check_structure(p: &Params, s: &State, u: &Input) -> Result<(), ValidationError> {
    let n = p.mi.len();
    if n == 0 {
        return Err(ValidationError::new(
            "params.mi",
            "[]",
            "n = 0: at least one link is required",
        ));
    }
    let lens = [
        ("params.li", p.li.len()),
        ("state.q", s.q.len()),
        ("state.omega", s.omega.len()),
    ];
    for (field, len) in lens {
        if len != n {
            return Err(ValidationError::new(
                field,
                format!("({len} entries)"),
                format!("has {len} entries but params.mi has {n} (n = {n})"),
            ));
        }
    }
    finite_scalar("params.m", p.m)?;
    finite_mat("params.J", &p.j)?;
    finite_scalar("params.g", p.g)?;
    for (i, &x) in p.mi.iter().enumerate() {
        finite_scalar(&format!("params.mi[{i}]"), x)?;
    }
    for (i, &x) in p.li.iter().enumerate() {
        finite_scalar(&format!("params.li[{i}]"), x)?;
    }
    finite_vec("state.x", &s.x)?;
    finite_vec("state.v", &s.v)?;
    finite_mat("state.R", &s.r)?;
    finite_vec("state.Omega", &s.omega_body)?;
    for (i, q) in s.q.iter().enumerate() {
        finite_vec(&format!("state.q[{i}]"), q)?;
    }
    for (i, w) in s.omega.iter().enumerate() {
        finite_vec(&format!("state.omega[{i}]"), w)?;
    }
    finite_scalar("input.f", u.f)?;
    finite_vec("input.M", &u.m)?;
    // Positivity of m, m_i, l_i, decided by the shared rule. Its first rules (lengths,
    // finiteness) hold here; `g` and `J` are left to `validate`: integrators evaluate the
    // dynamics for any finite `g` and `J`.
    match quadcable_params::check(p.m, &rows(&p.j), p.g, &p.mi, &p.li) {
        Ok(())
        | Err(
            ParamsFault::Gravity | ParamsFault::InertiaAsymmetric | ParamsFault::InertiaIndefinite,
        ) => Ok(()),
        Err(fault) => Err(params_error(p, fault)),
    }
}

/// Full validation of a case, as the format requires: [`check_structure`], plus `g >= 0`,
/// `J` symmetric (relative [`SYMMETRY_TOL`]) and positive definite (the leading principal minors
/// of `(J + J^T) / 2` positive), all three decided by `quadcable_params::check`, the rule the
/// generator's `--bake` and the emitted `Model::new` apply too; then `R` in SO(3)
/// (`||R^T R - I||_F <= ROTATION_TOL`, `det R > 0`), `| |q_i| - 1 | <= UNIT_TOL` and
/// `|q_i . omega_i| <= TANGENT_TOL * max(1, |omega_i|)`.
///
/// Decisions: any `n >= 1` is accepted (the CLI contract is `1..=64`, the model has no upper
/// limit); `g = 0` is accepted (no gravity), negative `g` is refused (`e3` points down by
/// convention); any finite thrust `f` is accepted, negative included (the paper has `f` in R).
pub fn validate(p: &Params, s: &State, u: &Input) -> Result<(), ValidationError> {
    check_structure(p, s, u)?;
    // The parameters: positivity, g >= 0, J symmetric and positive definite, by the shared rule.
    quadcable_params::check(p.m, &rows(&p.j), p.g, &p.mi, &p.li)
        .map_err(|fault| params_error(p, fault))?;
    // R in SO(3).
    let orth = (s.r.transpose() * s.r - Matrix3::identity()).norm();
    if orth > ROTATION_TOL {
        return Err(ValidationError::new(
            "state.R",
            fmt_mat(&s.r),
            format!(
                "not orthogonal: ||R^T R - I||_F = {} > {}",
                Num(orth),
                Num(ROTATION_TOL)
            ),
        ));
    }
    let det = s.r.determinant();
    if det.is_nan() || det <= 0.0 {
        return Err(ValidationError::new(
            "state.R",
            fmt_mat(&s.r),
            format!("not a rotation: det R = {} (a reflection)", Num(det)),
        ));
    }
    for (i, (q, w)) in s.q.iter().zip(&s.omega).enumerate() {
        let nq = q.norm();
        if (nq - 1.0).abs() > UNIT_TOL {
            return Err(ValidationError::new(
                format!("state.q[{i}]"),
                fmt_vec(q),
                format!("|q_i| = {} is not 1 (tolerance {})", Num(nq), Num(UNIT_TOL)),
            ));
        }
        let dot = q.dot(w);
        let scale = w.norm().max(1.0);
        if dot.abs() > TANGENT_TOL * scale {
            return Err(ValidationError::new(
                format!("state.omega[{i}]"),
                fmt_vec(w),
                format!(
                    "not perpendicular to q_i: q_i . omega_i = {} (tolerance {} * max(1, \
                     |omega_i|))",
                    Num(dot),
                    Num(TANGENT_TOL)
                ),
            ));
        }
    }
    Ok(())
}

/// Checks that every output is finite, naming the first one that is not.
pub fn check_finite_accel(a: &Accel) -> Result<(), ModelError> {
    let bad = |field: String| Err(ModelError::NonFiniteResult { field });
    if a.xdd.iter().any(|x| !x.is_finite()) {
        return bad("xdd".into());
    }
    if a.omega_dot_body.iter().any(|x| !x.is_finite()) {
        return bad("Omega_dot".into());
    }
    for (i, w) in a.omega_dot.iter().enumerate() {
        if w.iter().any(|x| !x.is_finite()) {
            return bad(format!("omega_dot[{i}]"));
        }
    }
    for (i, q) in a.qdd.iter().enumerate() {
        if q.iter().any(|x| !x.is_finite()) {
            return bad(format!("qdd[{i}]"));
        }
    }
    for (i, t) in a.tension.iter().enumerate() {
        if !t.is_finite() {
            return bad(format!("tension[{i}]"));
        }
    }
    Ok(())
}
