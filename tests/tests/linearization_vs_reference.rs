//! The generated linearization `(A, B)` matches the numerical linearization of the reference's
//! vector field pulled back through the tangent chart (`verify::numdiff::linearization`), at
//! generic states (not only equilibria): this checks the kinematic rows (`eta`, `xi`, `domega`
//! transport terms) as well as the accelerations.

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use quadcable_generated::{linearize_flat, tangent_len, AVAILABLE_LINKS};
use quadcable_verify::case::{flat_input, flat_params, flat_state, ModelError};
use quadcable_verify::chart::ChartError;
use quadcable_verify::numdiff::{self, NumJacobian, Options};
use quadcable_verify::{dense, strategies};

#[derive(Debug)]
enum Failure {
    Chart(ChartError),
    Model(ModelError),
}
impl From<ChartError> for Failure {
    fn from(e: ChartError) -> Self {
        Failure::Chart(e)
    }
}

fn compare(what: &str, n: usize, gen: &[f64], num: &NumJacobian) -> Result<(), TestCaseError> {
    let cols = num.value.ncols();
    for r in 0..num.value.nrows() {
        let row_scale = (0..cols)
            .map(|c| num.value[(r, c)].abs())
            .fold(1.0, f64::max);
        for c in 0..cols {
            let (g, v, e) = (gen[r * cols + c], num.value[(r, c)], num.error[(r, c)]);
            let allowed = 8.0 * e + 1e-7 * row_scale;
            prop_assert!(
                (g - v).abs() <= allowed,
                "n = {n}, {what}[{r}][{c}]: generated {g} vs numeric {v} (estimate {e:e})"
            );
        }
    }
    Ok(())
}

#[test]
fn generated_linearization_matches_the_reference_vector_field() {
    for &n in AVAILABLE_LINKS.iter().filter(|&&n| n <= 5) {
        let mut runner = TestRunner::new(Config {
            cases: 8,
            failure_persistence: None,
            ..Config::default()
        });
        let result = runner.run(&strategies::case(n..=n), |(p, s, u)| {
            let model = |s: &_, u: &_| dense::forward_dynamics(&p, s, u).map_err(Failure::Model);
            let (a, b) = numdiff::linearization(model, &s, &u, &Options::default())
                .map_err(|e| TestCaseError::fail(format!("{e:?}")))?;
            let d = tangent_len(n);
            let (mut ga, mut gb) = (vec![0.0; d * d], vec![0.0; d * 4]);
            linearize_flat(
                n,
                &flat_params(&p),
                &flat_state(&s),
                &flat_input(&u),
                &mut ga,
                &mut gb,
            )
            .map_err(|e| TestCaseError::fail(format!("{e:?}")))?;
            compare("A", n, &ga, &a)?;
            compare("B", n, &gb, &b)?;
            Ok(())
        });
        if let Err(e) = result {
            panic!("{e}");
        }
    }
}
