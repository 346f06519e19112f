//! The compiled controllers against the laws of `quadcable_verify::checks::check_control` (the
//! attitude law of eq. (Mi) along the reference closed-loop flow, the feed-forward and `A`
//! derivatives against numerical derivatives, the algebra of `f` and `R_c`, hover), and the
//! check shown to bite: controllers perturbed by small, realistic errors are rejected by the
//! row that owns each error.

use nalgebra::{Matrix3, Vector3};
use quadcable_cli::subjects::{Generated, GeneratedF32};
use quadcable_generated::AVAILABLE_LINKS;
use quadcable_verify::checks::{check_control, CheckRow, ControlOutput, ControlSubject};
use quadcable_verify::linear::{AttitudeGains, Gains};
use quadcable_verify::{Params, State};

const SEED: u64 = 20260117;
const CASES: usize = 16;

const LAW: &str = "control: attitude law";
const FEED_FORWARD: &str = "control: Omega_c(_dot)";
const FORCE: &str = "control: A_dot, A_ddot";
const ALGEBRA: &str = "control: f, R_c, errors";
const HOVER: &str = "control: hover";
const LAW_F32: &str = "control: attitude law (f32)";
const FEED_FORWARD_F32: &str = "control: Omega_c (f32)";
const FORCE_F32: &str = "control: A_dot (f32)";
const ALGEBRA_F32: &str = "control: f, R_c, errors (f32)";

fn row<'a>(rows: &'a [CheckRow], name: &str) -> &'a CheckRow {
    rows.iter()
        .find(|r| r.function == name)
        .unwrap_or_else(|| panic!("no row {name}"))
}

#[test]
fn every_compiled_controller_obeys_the_laws() {
    let mut subjects: Vec<Box<dyn ControlSubject>> = AVAILABLE_LINKS
        .iter()
        .map(|&n| Box::new(Generated { n }) as Box<dyn ControlSubject>)
        .collect();
    subjects.push(Box::new(GeneratedF32));
    for subject in &subjects {
        let rows = check_control(subject.as_ref(), 2 * CASES, SEED);
        assert_eq!(rows.len(), 5);
        for r in &rows {
            eprintln!(
                "n = {} {:<24} cases {:>3} max {:.2e} / tol {:.0e} = {:.1e}",
                r.n,
                r.function,
                r.cases,
                r.max_error,
                r.tolerance,
                r.max_error / r.tolerance
            );
            assert!(
                r.passed && r.cases == 2 * CASES,
                "n = {}: {} failed: {:?}",
                r.n,
                r.function,
                r.failure
            );
        }
    }
}

/// What a perturbation does to the command at `s`.
type Perturb = fn(&Params, &AttitudeGains, &State, &mut ControlOutput);

/// A compiled controller with one deliberate error.
struct Perturbed<'a> {
    inner: &'a dyn ControlSubject,
    perturb: Perturb,
}

impl ControlSubject for Perturbed<'_> {
    fn links(&self) -> usize {
        self.inner.links()
    }
    fn unit_roundoff(&self) -> f64 {
        self.inner.unit_roundoff()
    }
    fn control(
        &self,
        p: &Params,
        gains: &Gains,
        att: &AttitudeGains,
        x_d: &Vector3<f64>,
        b1d: &Vector3<f64>,
        s: &State,
    ) -> Result<ControlOutput, String> {
        let mut out = self.inner.control(p, gains, att, x_d, b1d, s)?;
        (self.perturb)(p, att, s, &mut out);
        Ok(out)
    }
}

/// `R^T R_c`.
fn rt_rc(s: &State, out: &ControlOutput) -> Matrix3<f64> {
    s.r.transpose() * out.r_c
}

/// The perturbations, each with the row that must reject it.
const PERTURBATIONS: &[(&str, &str, Perturb)] = &[
    (
        "Omega_c_dot reported 1e-3 too large",
        FEED_FORWARD,
        |_, _, _, o| o.omega_c_dot *= 1.0 + 1e-3,
    ),
    (
        "M formed with Omega_c_dot 1e-3 too large",
        LAW,
        |p, _, s, o| o.moment += 1e-3 * p.j * rt_rc(s, o) * o.omega_c_dot,
    ),
    ("M without Omega x J Omega", LAW, |p, _, s, o| {
        o.moment -= s.omega_body.cross(&(p.j * s.omega_body))
    }),
    (
        "M with -J R^T R_c Omega_c_dot (wrong sign)",
        LAW,
        |p, _, s, o| o.moment -= 2.0 * p.j * rt_rc(s, o) * o.omega_c_dot,
    ),
    (
        "M without J hat(Omega) R^T R_c Omega_c",
        LAW,
        |p, _, s, o| o.moment += p.j * s.omega_body.cross(&(rt_rc(s, o) * o.omega_c)),
    ),
    ("M with k_R 1e-3 too large", LAW, |_, att, _, o| {
        o.moment -= 1e-3 * att.k_r_over_eps2 * o.e_r
    }),
    ("Omega_c 1e-3 too large", FEED_FORWARD, |_, _, _, o| {
        o.omega_c *= 1.0 + 1e-3
    }),
    ("A_dot 1e-3 too large", FORCE, |_, _, _, o| {
        o.a_dot *= 1.0 + 1e-3
    }),
    ("A_ddot 1e-3 too large", FORCE, |_, _, _, o| {
        o.a_ddot *= 1.0 + 1e-3
    }),
    ("f 1e-6 too large", ALGEBRA, |_, _, _, o| o.f *= 1.0 + 1e-6),
    ("b1c turned by 1e-6 rad about b3c", ALGEBRA, |_, _, _, o| {
        let (c, s) = (1e-6f64.cos(), 1e-6f64.sin());
        o.r_c *= Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
    }),
    (
        "e_R reported with the opposite sign",
        ALGEBRA,
        |_, _, _, o| o.e_r = -o.e_r,
    ),
    (
        "thrust for the quadrotor's mass only",
        HOVER,
        |p, _, _, o| o.f *= p.m / (p.m + p.mi.iter().sum::<f64>()),
    ),
];

/// The error of the owning row over its tolerance for each perturbation of `inner`.
fn margins(
    inner: &dyn ControlSubject,
    perturbations: &[(&'static str, &'static str, Perturb)],
) -> Vec<(&'static str, &'static str, f64, bool)> {
    perturbations
        .iter()
        .map(|&(what, owner, perturb)| {
            let rows = check_control(&Perturbed { inner, perturb }, CASES, SEED);
            let r = row(&rows, owner);
            eprintln!(
                "n = {} {what:<44} owner {owner:<24} max {:.2e} / tol {:.0e} = {:.1e}{}",
                r.n,
                r.max_error,
                r.tolerance,
                r.max_error / r.tolerance,
                if r.passed { " PASSED" } else { "" }
            );
            (what, owner, r.max_error / r.tolerance, r.passed)
        })
        .collect()
}

#[test]
fn each_perturbed_controller_is_rejected_by_its_row() {
    let mut escaped = Vec::new();
    for n in [1, 5] {
        for (what, owner, margin, passed) in margins(&Generated { n }, PERTURBATIONS) {
            // Rejected by a measured error beyond the tolerance, not merely by an unresolved
            // numerical derivative.
            if passed || margin.is_nan() || margin <= 1.0 {
                escaped.push(format!("n = {n}: {what} ({owner}, margin {margin:e})"));
            }
        }
    }
    assert!(escaped.is_empty(), "not rejected: {escaped:#?}");
}

#[test]
fn the_f32_rows_reject_errors_above_their_bounds() {
    let perturbations: &[(&str, &str, Perturb)] = &[
        ("M without Omega x J Omega", LAW_F32, |p, _, s, o| {
            o.moment -= s.omega_body.cross(&(p.j * s.omega_body))
        }),
        (
            "M formed with Omega_c_dot 1e-1 too large",
            LAW_F32,
            |p, _, s, o| o.moment += 1e-1 * p.j * rt_rc(s, o) * o.omega_c_dot,
        ),
        ("Omega_c 1e-2 too large", FEED_FORWARD_F32, |_, _, _, o| {
            o.omega_c *= 1.0 + 1e-2
        }),
        ("A_dot 1e-2 too large", FORCE_F32, |_, _, _, o| {
            o.a_dot *= 1.0 + 1e-2
        }),
        ("f 1e-4 too large", ALGEBRA_F32, |_, _, _, o| {
            o.f *= 1.0 + 1e-4
        }),
    ];
    let escaped: Vec<_> = margins(&GeneratedF32, perturbations)
        .into_iter()
        .filter(|&(_, _, margin, passed)| passed || margin.is_nan() || margin <= 1.0)
        .collect();
    assert!(escaped.is_empty(), "not rejected: {escaped:?}");
}

/// The single-precision controller against the `f64` one (`control (f32 vs f64)`, the `f64`
/// controller checked by the laws above): the committed module passes with room to spare, and an
/// error of `1e-3` in one term (of an output, or of a term of the moment) is rejected, which the
/// law rows of the `f32` module, limited by the noise of numerical derivatives of `f32` outputs,
/// cannot do. (Not every term: `Omega x J Omega` is at most `4 rad^2/s^2 |J|` at flight states,
/// and `1e-3` of it stays below the rounding of `M`, 0.1 of the bound.)
#[test]
fn the_f32_controller_against_f64_rejects_an_error_of_1e_3_in_one_term() {
    use quadcable_verify::checks::f32::{check_f32_control, measure_f32_control, F32_CONTROL_TOL};
    let reference = Generated { n: 5 };
    let m = measure_f32_control(&GeneratedF32, &reference, 20 * CASES, SEED);
    eprintln!(
        "f32 controller vs f64: max {:.3e}, p99 {:.3e}, median {:.3e} over {} cases (bound {:e})",
        m.quantile(1.0),
        m.quantile(0.99),
        m.quantile(0.5),
        m.errors.len(),
        F32_CONTROL_TOL
    );
    assert!(m.row.passed, "{:?}", m.row.failure);
    assert!(
        m.row.max_error < F32_CONTROL_TOL / 2.0,
        "{}",
        m.row.max_error
    );
    let perturbations: &[(&str, Perturb)] = &[
        ("Omega_c_dot 1e-3 too large", |_, _, _, o| {
            o.omega_c_dot *= 1.0 + 1e-3
        }),
        ("M formed with Omega_c_dot 1e-3 too large", |p, _, s, o| {
            o.moment += 1e-3 * p.j * rt_rc(s, o) * o.omega_c_dot
        }),
        ("M with k_R 1e-3 too large", |_, att, _, o| {
            o.moment -= 1e-3 * att.k_r_over_eps2 * o.e_r
        }),
        ("Omega_c 1e-3 too large", |_, _, _, o| {
            o.omega_c *= 1.0 + 1e-3
        }),
        ("A_dot 1e-3 too large", |_, _, _, o| o.a_dot *= 1.0 + 1e-3),
        ("A_ddot 1e-3 too large", |_, _, _, o| o.a_ddot *= 1.0 + 1e-3),
        ("f 1e-3 too large", |_, _, _, o| o.f *= 1.0 + 1e-3),
    ];
    let mut escaped = Vec::new();
    for &(what, perturb) in perturbations {
        let inner = &GeneratedF32;
        let r = check_f32_control(&Perturbed { inner, perturb }, &reference, CASES, SEED);
        let margin = r.max_error / r.tolerance;
        eprintln!("f32 {what:<44} control (f32 vs f64) margin {margin:.1e}");
        if r.passed || margin.is_nan() || margin <= 1.0 {
            escaped.push(format!("{what} (margin {margin:e})"));
        }
    }
    assert!(escaped.is_empty(), "not rejected: {escaped:#?}");
}
