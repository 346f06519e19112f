//! The one definition of a physically valid parameter set `(m, J, g, m_i, l_i)`.
//!
//! Three places refuse bad parameters: the generator's `--bake`, the emitted `Model::new` and the
//! reference model in `verify/`. They accept and refuse the same inputs because all three apply
//! [`check`]: the generator and the reference call it, and the emitter writes the same
//! operations, in the same order, with [`INERTIA_SYMMETRY_TOL`] as a literal (the emitted code
//! depends on `libm` only). This is an input guard, not physics: sharing it shares no model.
//!
//! The rules, in the order they are applied (the first failure is reported):
//! 1. every number finite ([`ParamsFault::NonFinite`]);
//! 2. `m > 0`, then each `m_i > 0`, then each `l_i > 0`;
//! 3. `g >= 0` (gravity is `+g e3`, `e3` pointing down; `g = 0` is free fall);
//! 4. `J` symmetric: `max |J_ab - J_ba| <= INERTIA_SYMMETRY_TOL * max |J_ab|`;
//! 5. `J` positive definite: the leading principal minors of its symmetric part
//!    `S = (J + J^T) / 2` are positive (Sylvester's criterion, exact for symmetric matrices).

#![no_std]

/// Relative tolerance of the symmetry of `J`: `max |J_ab - J_ba| <= tol * max |J_ab|`.
pub const INERTIA_SYMMETRY_TOL: f64 = 1e-9;

/// Why a parameter set is not physical. Link indices are 0-based.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamsFault {
    /// `mi` and `li` have different lengths, or none.
    LinkCount,
    /// A parameter is NaN or infinite.
    NonFinite,
    /// The quadrotor mass `m` is not positive.
    QuadrotorMass,
    /// The mass of link `i` is not positive.
    LinkMass(usize),
    /// The length of link `i` is not positive.
    LinkLength(usize),
    /// `g` is negative.
    Gravity,
    /// `J` is not symmetric to [`INERTIA_SYMMETRY_TOL`].
    InertiaAsymmetric,
    /// The symmetric part of `J` is not positive definite.
    InertiaIndefinite,
}

impl core::fmt::Display for ParamsFault {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ParamsFault::LinkCount => f.write_str("mi and li must have the same, non-zero length"),
            ParamsFault::NonFinite => f.write_str("a parameter is NaN or infinite"),
            ParamsFault::QuadrotorMass => f.write_str("m must be positive"),
            ParamsFault::LinkMass(i) => write!(f, "mi[{i}] must be positive"),
            ParamsFault::LinkLength(i) => write!(f, "li[{i}] must be positive"),
            ParamsFault::Gravity => f.write_str("g must be >= 0 (gravity is +g e3, e3 down)"),
            ParamsFault::InertiaAsymmetric => write!(
                f,
                "J is not symmetric: max |J_ab - J_ba| > {INERTIA_SYMMETRY_TOL:e} max |J_ab|"
            ),
            ParamsFault::InertiaIndefinite => f.write_str("J is not positive definite"),
        }
    }
}

/// `max |J_ab - J_ba|` over the three off-diagonal pairs.
pub fn inertia_asymmetry(j: &[[f64; 3]; 3]) -> f64 {
    let d01 = (j[0][1] - j[1][0]).abs();
    let d02 = (j[0][2] - j[2][0]).abs();
    let d12 = (j[1][2] - j[2][1]).abs();
    d01.max(d02).max(d12)
}

/// `max |J_ab|`, the scale of the symmetry tolerance.
pub fn inertia_scale(j: &[[f64; 3]; 3]) -> f64 {
    let mut s = 0.0_f64;
    for row in j {
        for v in row {
            s = s.max(v.abs());
        }
    }
    s
}

/// The leading principal minors `[S00, S00 S11 - S01^2, det S]` of `S = (J + J^T) / 2`.
pub fn inertia_minors(j: &[[f64; 3]; 3]) -> [f64; 3] {
    let s01 = 0.5 * (j[0][1] + j[1][0]);
    let s02 = 0.5 * (j[0][2] + j[2][0]);
    let s12 = 0.5 * (j[1][2] + j[2][1]);
    let (s00, s11, s22) = (j[0][0], j[1][1], j[2][2]);
    let minor2 = s00 * s11 - s01 * s01;
    let det = s00 * (s11 * s22 - s12 * s12) - s01 * (s01 * s22 - s12 * s02)
        + s02 * (s01 * s12 - s11 * s02);
    [s00, minor2, det]
}

/// Rules 4 and 5 alone: `J` symmetric and positive definite (`J` assumed finite).
pub fn check_inertia(j: &[[f64; 3]; 3]) -> Result<(), ParamsFault> {
    if inertia_asymmetry(j) > INERTIA_SYMMETRY_TOL * inertia_scale(j) {
        return Err(ParamsFault::InertiaAsymmetric);
    }
    let [a, b, c] = inertia_minors(j);
    // `!(x > 0)` rather than `x <= 0`: a NaN minor is refused too.
    if !(a > 0.0 && b > 0.0 && c > 0.0) {
        return Err(ParamsFault::InertiaIndefinite);
    }
    Ok(())
}

/// Applies the five rules of the crate documentation; the first failure is returned.
pub fn check(m: f64, j: &[[f64; 3]; 3], g: f64, mi: &[f64], li: &[f64]) -> Result<(), ParamsFault> {
    if mi.is_empty() || mi.len() != li.len() {
        return Err(ParamsFault::LinkCount);
    }
    let finite = m.is_finite()
        && g.is_finite()
        && j.iter().flatten().all(|v| v.is_finite())
        && mi.iter().chain(li).all(|v| v.is_finite());
    if !finite {
        return Err(ParamsFault::NonFinite);
    }
    if m <= 0.0 {
        return Err(ParamsFault::QuadrotorMass);
    }
    if let Some(i) = mi.iter().position(|&v| v <= 0.0) {
        return Err(ParamsFault::LinkMass(i));
    }
    if let Some(i) = li.iter().position(|&v| v <= 0.0) {
        return Err(ParamsFault::LinkLength(i));
    }
    if g < 0.0 {
        return Err(ParamsFault::Gravity);
    }
    check_inertia(j)
}

#[cfg(test)]
mod tests {
    use super::*;

    const J: [[f64; 3]; 3] = [[0.557, 0.0, 0.0], [0.0, 0.557, 0.0], [0.0, 0.0, 1.05]];

    #[test]
    fn accepts_the_paper_and_refuses_each_rule() {
        let (mi, li) = ([0.1; 2], [0.2; 2]);
        assert_eq!(check(0.5, &J, 9.81, &mi, &li), Ok(()));
        assert_eq!(check(0.5, &J, 0.0, &mi, &li), Ok(()));
        assert_eq!(
            check(0.5, &J, 9.81, &mi, &li[..1]),
            Err(ParamsFault::LinkCount)
        );
        assert_eq!(check(0.5, &J, 9.81, &[], &[]), Err(ParamsFault::LinkCount));
        assert_eq!(
            check(f64::NAN, &J, 9.81, &mi, &li),
            Err(ParamsFault::NonFinite)
        );
        assert_eq!(
            check(0.0, &J, 9.81, &mi, &li),
            Err(ParamsFault::QuadrotorMass)
        );
        assert_eq!(
            check(0.5, &J, 9.81, &[0.1, -1.0], &li),
            Err(ParamsFault::LinkMass(1))
        );
        assert_eq!(
            check(0.5, &J, 9.81, &mi, &[0.2, 0.0]),
            Err(ParamsFault::LinkLength(1))
        );
        assert_eq!(check(0.5, &J, -1.0, &mi, &li), Err(ParamsFault::Gravity));
        let mut asym = J;
        asym[0][1] = 1e-6;
        assert_eq!(
            check(0.5, &asym, 9.81, &mi, &li),
            Err(ParamsFault::InertiaAsymmetric)
        );
        let mut indefinite = J;
        indefinite[2][2] = -1.0;
        assert_eq!(
            check(0.5, &indefinite, 9.81, &mi, &li),
            Err(ParamsFault::InertiaIndefinite)
        );
    }

    #[test]
    fn symmetry_tolerance_is_relative_to_the_largest_entry() {
        let mut j = J;
        j[0][1] = 0.9 * INERTIA_SYMMETRY_TOL * 1.05;
        assert_eq!(check_inertia(&j), Ok(()));
        j[0][1] = 1.1 * INERTIA_SYMMETRY_TOL * 1.05;
        assert_eq!(check_inertia(&j), Err(ParamsFault::InertiaAsymmetric));
    }

    #[test]
    fn minors_are_sylvesters_criterion() {
        // Positive diagonal, indefinite: the 2x2 minor is negative.
        let j = [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert_eq!(inertia_minors(&j), [1.0, -3.0, -3.0]);
        assert_eq!(check_inertia(&j), Err(ParamsFault::InertiaIndefinite));
        let [a, b, c] = inertia_minors(&J);
        assert_eq!([a, b, c], [0.557, 0.557 * 0.557, 0.557 * 0.557 * 1.05]);
    }
}
