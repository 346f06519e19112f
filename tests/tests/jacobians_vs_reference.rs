//! The generated Jacobians match Richardson-extrapolated central differences of the reference
//! model taken through the tangent-coordinate chart (`verify::chart::retract`), within the
//! difference's own error estimate.

use std::cell::Cell;

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use quadcable_generated::{tangent_len, AVAILABLE_LINKS};
use quadcable_tests::{generated_jacobians, natural_scales, reference_accel};
use quadcable_verify::numdiff::{self, NumJacobian, Options};
use quadcable_verify::strategies;

/// Entry check: `|generated - numeric| <= 8 err + 1e-9 (|numeric| + row scale)`.
fn compare(
    what: &str,
    n: usize,
    gen: &[f64],
    num: &NumJacobian,
    scales: &[f64],
) -> Result<f64, TestCaseError> {
    let cols = num.value.ncols();
    let mut worst = 0.0f64;
    for r in 0..num.value.nrows() {
        for c in 0..cols {
            let (g, v, e) = (gen[r * cols + c], num.value[(r, c)], num.error[(r, c)]);
            let allowed = 8.0 * e + 1e-9 * (v.abs() + scales[r]);
            worst = worst.max((g - v).abs() / allowed);
            prop_assert!(
                (g - v).abs() <= allowed,
                "n = {n}, {what}[{r}][{c}]: generated {g} vs numeric {v} (estimate {e:e})"
            );
        }
    }
    Ok(worst)
}

#[test]
fn generated_jacobians_match_chart_differences_of_the_reference() {
    for &n in AVAILABLE_LINKS {
        let mut runner = TestRunner::new(Config {
            cases: 24,
            failure_persistence: None,
            ..Config::default()
        });
        let worst = Cell::new(0.0f64);
        let result = runner.run(&strategies::case(n..=n), |(p, s, u)| {
            let scales = natural_scales(&p);
            let opts = Options {
                output_floor: scales.clone(),
                ..Options::default()
            };
            let f = |s: &_, u: &_| reference_accel(&p, s, u);
            let num_s = numdiff::jacobian_state(f, &s, &u, &opts)
                .map_err(|e| TestCaseError::fail(e.to_string()))?;
            let num_u = numdiff::jacobian_input(f, &s, &u, &opts)
                .map_err(|e| TestCaseError::fail(e.to_string()))?;
            let (js, ju) = generated_jacobians(&p, &s, &u).map_err(TestCaseError::fail)?;
            assert_eq!(js.len(), num_s.value.len());
            assert_eq!(num_s.value.ncols(), tangent_len(n));
            let a = compare("d/dstate", n, &js, &num_s, &scales)?;
            let b = compare("d/dinput", n, &ju, &num_u, &scales)?;
            worst.set(worst.get().max(a).max(b));
            Ok(())
        });
        if let Err(e) = result {
            panic!("{e}");
        }
        eprintln!("n = {n}: worst |difference| / allowed = {:.3}", worst.get());
    }
}
