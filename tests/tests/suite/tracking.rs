//! The generated tracking controllers by the laws of `quadcable_verify::checks::tracking`: on the
//! trajectory they return the flat inputs, at a hover reference the set-point controller's
//! command, and along the closed-loop flow with a moving reference the attitude law, `Omega_c`,
//! `Omega_c_dot` and the derivatives of `A` hold; perturbed controllers and the seeded fault
//! `tracking_time_seed_dropped` are rejected by the rows that own them.

use quadcable_cli::faults::{detection, Seeded, FAULT_LINKS};
use quadcable_cli::subjects::{Generated, GeneratedF32, Interpreted};
use quadcable_codegen::Fault;
use quadcable_generated::AVAILABLE_LINKS;
use quadcable_verify::checks::{
    check_f32_tracking, check_reference, check_tracking, rounding_tolerance, CheckRow,
    ControlOutput, FlatSubject, TrackingCase, FEED_FORWARD_TOL,
};
use quadcable_verify::linear::{AttitudeGains, Gains};
use quadcable_verify::{Params, State};

const SEED: u64 = 20261218;
const CASES: usize = 16;

fn row<'a>(rows: &'a [CheckRow], name: &str) -> &'a CheckRow {
    rows.iter()
        .find(|r| r.function == name)
        .unwrap_or_else(|| panic!("no row {name}"))
}

#[test]
fn every_committed_tracking_controller_obeys_the_laws() {
    for &n in AVAILABLE_LINKS {
        let rows = check_tracking(&Generated { n }, &Generated { n }, CASES, SEED);
        assert_eq!(rows.len(), 8);
        for r in &rows {
            eprintln!(
                "n = {} {:<26} cases {:>3} max {:.2e} / tol {:.0e} = {:.1e}",
                r.n,
                r.function,
                r.cases,
                r.max_error,
                r.tolerance,
                r.max_error / r.tolerance
            );
            assert!(
                r.passed && r.cases >= CASES,
                "n = {n}: {} failed: {:?}",
                r.function,
                r.failure
            );
            assert!(
                r.max_error <= r.tolerance / 10.0,
                "n = {n}: {} at {}",
                r.function,
                r.max_error
            );
        }
    }
}

/// A tracking controller with one deliberate error.
struct Perturbed<S> {
    inner: S,
    perturb: fn(&Params, &State, &mut ControlOutput),
}

impl<S: FlatSubject> FlatSubject for Perturbed<S> {
    fn links(&self) -> usize {
        self.inner.links()
    }
    fn unit_roundoff(&self) -> f64 {
        self.inner.unit_roundoff()
    }
    fn flat_map(&self, p: &Params, payload: &[f64], b1d: &[f64]) -> Result<Vec<f64>, String> {
        self.inner.flat_map(p, payload, b1d)
    }
    fn track(
        &self,
        p: &Params,
        gains: &Gains,
        att: &AttitudeGains,
        reference: &[f64],
        s: &State,
    ) -> Result<ControlOutput, String> {
        let mut out = self.inner.track(p, gains, att, reference, s)?;
        (self.perturb)(p, s, &mut out);
        Ok(out)
    }
}

#[test]
fn perturbed_tracking_controllers_are_rejected_by_their_rows() {
    let n = 3;
    type Perturb = fn(&Params, &State, &mut ControlOutput);
    let perturbations: &[(&str, &str, Perturb)] = &[
        ("f 1e-6 too large", "tracking: feed-forward", |_, _, o| {
            o.f *= 1.0 + 1e-6
        }),
        (
            "M formed with Omega_c_dot 1e-3 too large",
            "tracking: attitude law",
            |p, s, o| o.moment += 1e-3 * p.j * s.r.transpose() * o.r_c * o.omega_c_dot,
        ),
        (
            "Omega_c 1e-3 too large",
            "tracking: Omega_c(_dot)",
            |_, _, o| o.omega_c *= 1.0 + 1e-3,
        ),
        (
            "A_ddot 1e-3 too large",
            "tracking: A_dot, A_ddot",
            |_, _, o| o.a_ddot *= 1.0 + 1e-3,
        ),
        // Just above the rounding tolerance of n = 3 (9.3e-13 of M00 g): 1.5 of it.
        (
            "f 1.4e-12 M00 g too large",
            "tracking: reference",
            |p, _, o| o.f += 1.5 * rounding_tolerance(3) * (p.m + p.mi.iter().sum::<f64>()) * p.g,
        ),
        (
            "b3c turned by 1.4e-12 rad",
            "tracking: reference",
            |_, _, o| {
                o.r_c *= quadcable_verify::chart::exp_so3(
                    &(1.5 * rounding_tolerance(3) * nalgebra::Vector3::x()),
                )
            },
        ),
        // Just above the algebra bound (1e-12 on M00 g): twice it.
        (
            "f 2e-12 M00 g too large",
            "tracking: f, R_c, errors",
            |p, _, o| o.f += 2e-12 * (p.m + p.mi.iter().sum::<f64>()) * p.g,
        ),
        // Just above the feed-forward bound (FEED_FORWARD_TOL on M00 g): twice it.
        (
            "f 2 FEED_FORWARD_TOL M00 g too large",
            "tracking: feed-forward",
            |p, _, o| o.f += 2.0 * FEED_FORWARD_TOL * (p.m + p.mi.iter().sum::<f64>()) * p.g,
        ),
        (
            "A_dot 1e-9 M00 g/s too large",
            "tracking: reference rates",
            |p, _, o| o.a_dot.x += 1e-9 * (p.m + p.mi.iter().sum::<f64>()) * p.g,
        ),
        (
            "Omega_c_dot 1e-6 too large",
            "tracking: reference rates",
            |_, _, o| o.omega_c_dot *= 1.0 + 1e-6,
        ),
    ];
    let mut escaped = Vec::new();
    for &(what, owner, perturb) in perturbations {
        let subject = Perturbed {
            inner: Generated { n },
            perturb,
        };
        let rows = check_tracking(&subject, &Generated { n }, CASES, SEED);
        let r = row(&rows, owner);
        let margin = r.max_error / r.tolerance;
        eprintln!("{what:<44} owner {owner:<26} margin {margin:.1e}");
        if r.passed || margin.is_nan() || margin <= 1.0 {
            escaped.push(format!("{what} ({owner}, margin {margin:e})"));
        }
    }
    assert!(escaped.is_empty(), "not rejected: {escaped:?}");
}

#[test]
fn the_dropped_time_seed_is_rejected_by_the_attitude_law() {
    let fault = Fault::TrackingTimeSeedDropped;
    let subject = Interpreted::with_fault(FAULT_LINKS, fault);
    let rows = check_tracking(&subject, &subject, CASES, SEED);
    let d = detection(Seeded::Generator(fault), &rows);
    eprintln!(
        "{} owner {} margin {:?}, rejected by {:?}",
        d.fault, d.owner, d.margin, d.caught_by
    );
    assert!(d.caught_by_owner, "{rows:?}");
    // Rejected by a measured error beyond the tolerance, not an unresolved derivative.
    assert!(
        d.margin.is_some_and(|m| m.is_finite() && m > 10.0),
        "{:?}",
        d.margin
    );
    // The correct trace passes.
    let correct = Interpreted::new(FAULT_LINKS);
    for r in check_tracking(&correct, &correct, CASES, SEED) {
        assert!(r.passed, "{}: {:?}", r.function, r.failure);
    }
}

/// The last link's direction gain with the wrong sign in the tracking force vanishes on the
/// trajectory and at hover, where the feed-forward rows look, and changes no law (`A` is any
/// smooth force for them): the reference rows reject it.
#[test]
fn a_flipped_link_gain_is_rejected_by_the_reference_rows() {
    let fault = Fault::TrackingLinkGainSign;
    let subject = Interpreted::with_fault(FAULT_LINKS, fault);
    let cases = quadcable_verify::checks::tracking_cases(FAULT_LINKS, CASES, SEED);
    let rows = check_reference(&subject, &cases);
    let d = detection(Seeded::Generator(fault), &rows);
    eprintln!(
        "{} owner {} margin {:?}, rejected by {:?}",
        d.fault, d.owner, d.margin, d.caught_by
    );
    assert!(d.caught_by_owner && d.margin.is_some_and(|m| m.is_finite() && m > 1e6));
    for r in check_reference(&Interpreted::new(FAULT_LINKS), &cases) {
        assert!(r.passed, "{}: {:?}", r.function, r.failure);
    }
}

/// The cases are what the module documentation promises: off the trajectory by offsets drawn
/// in the documented cubes (5 cm in `x`, 0.1 m/s in `v`, 0.2 rad in attitude, 0.5 rad/s in
/// `Omega`), which the draws fill (the largest offset over the cases beyond half the cube's
/// half-width in every component), at least 16.
#[test]
fn the_cases_start_off_the_trajectory() {
    let cases: Vec<TrackingCase> = quadcable_verify::checks::tracking_cases(3, CASES, SEED);
    assert_eq!(cases.len(), CASES);
    let rot =
        |r: &nalgebra::Matrix3<f64>| nalgebra::Rotation3::from_matrix_unchecked(*r).scaled_axis();
    // (offset of x, v, attitude, Omega) per case, and the cube half-widths.
    let half = [0.05, 0.1, 0.2 / 3f64.sqrt(), 0.5];
    let mut widest = [0.0f64; 4];
    for c in &cases {
        let flat = c.flat.independent(c.flat.t).expect("flat");
        let s = &c.control.state;
        let offsets = [
            s.x - flat.state.x,
            s.v - flat.state.v,
            rot(&(flat.state.r.transpose() * s.r)),
            s.omega_body - flat.state.omega_body,
        ];
        for (k, o) in offsets.iter().enumerate() {
            let m = o.amax();
            assert!(m <= half[k] * (1.0 + 1e-9), "offset {k}: {o:?}");
            widest[k] = widest[k].max(m);
        }
    }
    for k in 0..4 {
        assert!(
            widest[k] > 0.5 * half[k],
            "offset {k}: at most {}",
            widest[k]
        );
    }
}

/// The single-precision tracking controller stays within its bound of the `f64` one, and a
/// thrust `1e-3` of itself too large is rejected by the same row.
#[test]
fn the_f32_tracking_controller_is_bounded_and_a_1e3_error_is_rejected() {
    let n = 5;
    let r = check_f32_tracking(&GeneratedF32, &Generated { n }, 4 * CASES, SEED);
    eprintln!(
        "f32 tracking: max {:.2e} / tol {:.0e}",
        r.max_error, r.tolerance
    );
    assert!(r.passed && r.cases >= 4 * CASES, "{:?}", r.failure);
    let perturbed = Perturbed {
        inner: GeneratedF32,
        perturb: |_, _, o| o.f *= 1.0 + 1e-3,
    };
    let r = check_f32_tracking(&perturbed, &Generated { n }, 4 * CASES, SEED);
    let margin = r.max_error / r.tolerance;
    eprintln!("f32 tracking, f 1e-3 too large: margin {margin:.1e}");
    assert!(!r.passed && margin > 1.5, "margin {margin:e}");
}
