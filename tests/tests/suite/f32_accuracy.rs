//! Single precision: the measured error distribution of the committed `f32` module against the
//! `f64` reference, bounded at flight states and (more loosely) at nearly folded states, its
//! Jacobians and linearization against the `f64` module's, and where it breaks down (documented
//! in docs/generator.md). Each test prints the distribution its bound was chosen from.

use quadcable_cli::subjects::{Generated, GeneratedF32};
use quadcable_verify::checks::{
    check_f32_flight, measure_f32, natural_scales, sample_cases, F32Check, Measured, Subject,
    F32_FLIGHT_TOL, F32_JACOBIANS_TOL, F32_LINEARIZE_TOL, F32_NEAR_FOLDED_TOL,
};
use quadcable_verify::{case::slice_out, dense, Input, Params, State};

#[test]
fn f32_forward_dynamics_are_accurate_at_flight_states() {
    let m = measure_f32(F32Check::Flight, &GeneratedF32, MEASURED, 7);
    report("f32 at flight states", &m);
    assert_eq!(m.row, check_f32_flight(&GeneratedF32, MEASURED, 7));
    assert!(m.row.passed, "{:?}", m.row.failure);
    assert_eq!(m.row.tolerance, F32_FLIGHT_TOL);
}

/// Outside the flight envelope (generic attitudes, 30 rad/s link rates, nearly folded cables) the
/// error grows: measured here so that the documentation states it, not asserted tight.
#[test]
fn f32_error_outside_the_envelope_is_measured() {
    let mut errs: Vec<f64> = sample_cases(5, 400, 11)
        .iter()
        .map(|(p, s, u)| {
            let reference = slice_out(&dense::forward_dynamics(p, s, u).expect("valid case"));
            let got = GeneratedF32.accel(p, s, u).expect("f32 module");
            let scales = natural_scales(p);
            got.iter()
                .zip(&reference)
                .zip(&scales)
                .map(|((g, r), s)| (g - r).abs() / r.abs().max(*s))
                .fold(0.0, f64::max)
        })
        .collect();
    errs.sort_by(f64::total_cmp);
    let (median, p99, max) = (
        errs[errs.len() / 2],
        errs[errs.len() * 99 / 100],
        errs[errs.len() - 1],
    );
    eprintln!("f32 on generic and nearly folded states: median {median:.3e}, p99 {p99:.3e}, max {max:.3e}");
    // Still far from garbage: single precision keeps a few digits even there.
    assert!(median < 1e-4, "median {median}");
}

fn report(what: &str, m: &Measured) {
    eprintln!(
        "{what}: max {:.3e}, p99 {:.3e}, median {:.3e} over {} cases (bound {:e})",
        m.quantile(1.0),
        m.quantile(0.99),
        m.quantile(0.5),
        m.errors.len(),
        m.row.tolerance
    );
}

/// Nearly folded states: the row of `quadcable verify` with its own, wider bound.
#[test]
fn f32_forward_dynamics_are_bounded_at_near_folded_states() {
    let m = measure_f32(F32Check::NearFolded, &GeneratedF32, MEASURED, 7);
    report("f32 at near-folded states", &m);
    assert_eq!(m.errors.len(), MEASURED);
    assert!(m.row.passed, "{:?}", m.row.failure);
    assert_eq!(m.row.tolerance, F32_NEAR_FOLDED_TOL);
}

/// The f32 Jacobians and linearization against the f64 module's at flight states.
#[test]
fn f32_jacobians_and_linearization_are_close_to_f64_at_flight_states() {
    let reference = Generated { n: 5 };
    for (what, check, tol) in [
        (
            "f32 Jacobians",
            F32Check::Jacobians(&reference),
            F32_JACOBIANS_TOL,
        ),
        (
            "f32 linearization",
            F32Check::Linearize(&reference),
            F32_LINEARIZE_TOL,
        ),
    ] {
        let m = measure_f32(check, &GeneratedF32, MEASURED, 7);
        report(what, &m);
        assert_eq!(m.errors.len(), MEASURED);
        assert!(m.row.passed, "{what}: {:?}", m.row.failure);
        assert_eq!(m.row.tolerance, tol);
    }
}

/// Cases measured by the tests above.
const MEASURED: usize = 2000;

/// The f32 module with one output entry moved by `factor` times the tolerance of the row that
/// reads it, on the row's own scale: a wrong answer just outside each bound.
struct OffByTolerance {
    factor: f64,
}

impl OffByTolerance {
    fn nudge(v: &mut [f64], k: usize, scale: f64, tol: f64, factor: f64) {
        v[k] += factor * tol * v[k].abs().max(scale);
    }
}

impl Subject for OffByTolerance {
    fn links(&self) -> usize {
        5
    }
    fn accel(&self, p: &Params, s: &State, u: &Input) -> Result<Vec<f64>, String> {
        let mut a = GeneratedF32.accel(p, s, u)?;
        // The last tension, the output the fold makes hardest.
        let k = a.len() - 1;
        let scale = natural_scales(p)[k];
        Self::nudge(&mut a, k, scale, F32_NEAR_FOLDED_TOL, self.factor);
        Ok(a)
    }
    fn jacobians(&self, p: &Params, s: &State, u: &Input) -> Result<(Vec<f64>, Vec<f64>), String> {
        let (mut js, ju) = GeneratedF32.jacobians(p, s, u)?;
        // d(xdd_x) / d(eta_y), of the size of the thrust acceleration; row 0 scaled like the
        // row check (its largest entry, at least the natural scale).
        let k = 7;
        let scale = js[..32]
            .iter()
            .fold(natural_scales(p)[0], |m, v| m.max(v.abs()));
        Self::nudge(&mut js, k, scale, F32_JACOBIANS_TOL, self.factor);
        Ok((js, ju))
    }
    fn linearize(&self, p: &Params, s: &State, u: &Input) -> Result<(Vec<f64>, Vec<f64>), String> {
        let (mut a, b) = GeneratedF32.linearize(p, s, u)?;
        // d(dv_x/dt) / d(eta_y); row 3 of A, scaled like the row check (row max, at least 1).
        let cols = 32;
        let k = 3 * cols + 7;
        let scale = a[3 * cols..4 * cols]
            .iter()
            .fold(1.0f64, |m, v| m.max(v.abs()));
        Self::nudge(&mut a, k, scale, F32_LINEARIZE_TOL, self.factor);
        Ok((a, b))
    }
}

#[test]
fn the_new_f32_rows_reject_an_error_just_outside_their_bounds() {
    let reference = Generated { n: 5 };
    let wrong = OffByTolerance { factor: 2.0 };
    for check in [
        F32Check::NearFolded,
        F32Check::Jacobians(&reference),
        F32Check::Linearize(&reference),
    ] {
        let m = measure_f32(check, &wrong, 64, 3);
        assert!(
            !m.row.passed,
            "{} accepted an error of twice its bound",
            m.row.function
        );
        assert!(m
            .row
            .failure
            .as_deref()
            .is_some_and(|f| f.contains("\"params\"")));
    }
}
