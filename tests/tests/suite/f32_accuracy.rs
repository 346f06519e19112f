//! Single precision: the measured error distribution of the committed `f32` module against the
//! `f64` reference, bounded at flight states, and where it breaks down (documented in
//! docs/generator.md).

use quadcable_cli::subjects::GeneratedF32;
use quadcable_verify::checks::{check_f32_flight, sample_cases, Subject, F32_FLIGHT_TOL};
use quadcable_verify::{case::flat_out, dense};

#[test]
fn f32_forward_dynamics_are_accurate_at_flight_states() {
    let row = check_f32_flight(&GeneratedF32, 2000, 7);
    eprintln!(
        "f32 at flight states: max {:.3e}, median {:.3e} over {} cases (bound {F32_FLIGHT_TOL:e})",
        row.max_error, row.median_error, row.cases
    );
    assert!(row.passed, "{:?}", row.failure);
}

/// Outside the flight envelope (generic attitudes, 30 rad/s link rates, nearly folded cables) the
/// error grows: measured here so that the documentation states it, not asserted tight.
#[test]
fn f32_error_outside_the_envelope_is_measured() {
    let mut errs: Vec<f64> = sample_cases(5, 400, 11)
        .iter()
        .map(|(p, s, u)| {
            let reference = flat_out(&dense::forward_dynamics(p, s, u).expect("valid case"));
            let got = GeneratedF32.accel(p, s, u).expect("f32 module");
            let scales = quadcable_verify::checks::natural_scales(p);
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
