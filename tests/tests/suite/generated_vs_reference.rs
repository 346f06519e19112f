//! The generated forward dynamics match the reference dense solve to 1e-11 (natural scales) for
//! every committed module, on on-manifold states over two decades of parameter ratios, large
//! rates, nearly folded cables and exact equilibria. Property tests: a failure shrinks to a
//! readable case.

use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::{Config, TestRunner};
use quadcable_cli::subjects::Generated;
use quadcable_generated::AVAILABLE_LINKS;
use quadcable_verify::checks::{check_forward_dynamics, natural_scales, Subject};
use quadcable_verify::strategies;

/// Runs `check` on `cases` proptest cases per committed module, shrinking failures.
fn for_each_module(
    cases: u32,
    check: impl Fn(
        &Generated,
        (
            quadcable_verify::Params,
            quadcable_verify::State,
            quadcable_verify::Input,
        ),
    ) -> Result<(), TestCaseError>,
) {
    for &n in AVAILABLE_LINKS {
        let mut runner = TestRunner::new(Config {
            cases,
            failure_persistence: None,
            ..Config::default()
        });
        let subject = Generated { n };
        if let Err(e) = runner.run(&strategies::case(n..=n), |case| check(&subject, case)) {
            panic!("n = {n}: {e}");
        }
    }
}

#[test]
fn generated_dynamics_match_the_reference() {
    for_each_module(256, |subject, case| {
        for row in check_forward_dynamics(subject, &[case]) {
            prop_assert!(
                row.passed,
                "{}: {:e}: {:?}",
                row.function,
                row.max_error,
                row.failure
            );
        }
        Ok(())
    });
}

#[test]
fn hanging_equilibrium_is_exact_in_the_generated_code() {
    let mut runner = TestRunner::deterministic();
    for &n in AVAILABLE_LINKS {
        let p = strategies::params_n(n)
            .new_tree(&mut runner)
            .expect("strategy")
            .current();
        let (s, u) = strategies::hanging_equilibrium(&p);
        let a = Generated { n }.accel(&p, &s, &u).expect("committed module");
        let scales = natural_scales(&p);
        for (row, v) in a.iter().take(6 + 6 * n).enumerate() {
            assert!(v.abs() <= 1e-13 * scales[row], "n = {n}: row {row} = {v}");
        }
        for i in 0..n {
            let below: f64 = p.mi[i..].iter().sum();
            let t = a[6 + 6 * n + i];
            assert!(
                (t - p.g * below).abs() <= 1e-13 * p.g * below,
                "n = {n}: T_{i} = {t}"
            );
        }
    }
}

#[test]
fn unsupported_link_count_is_a_typed_error() {
    let mut out = vec![0.0; 6 + 7 * 4];
    let e =
        quadcable_generated::forward_dynamics_slice(4, &[0.0; 19], &[0.0; 42], &[0.0; 4], &mut out);
    assert_eq!(e, Err(quadcable_generated::SliceError::UnsupportedLinks(4)));
    let e =
        quadcable_generated::forward_dynamics_slice(1, &[0.0; 3], &[0.0; 24], &[0.0; 4], &mut out);
    assert!(matches!(
        e,
        Err(quadcable_generated::SliceError::BadLength("params", 13, 3))
    ));
}

/// The same checks run on the Jacobians: Richardson central differences of the reference through
/// the tangent chart, within their own error estimate.
#[test]
fn generated_jacobians_match_chart_differences_of_the_reference() {
    for_each_module(24, |subject, case| {
        let row = quadcable_verify::checks::check_jacobians(subject, &[case]);
        prop_assert!(row.passed, "{:e}: {:?}", row.max_error, row.failure);
        Ok(())
    });
}

/// And on the linearization `(A, B)` at generic states: the numerical linearization of the
/// reference's vector field pulled back through the chart (kinematic rows included).
#[test]
fn generated_linearization_matches_the_reference_vector_field() {
    for_each_module(6, |subject, case| {
        let row = quadcable_verify::checks::check_linearization(subject, &[case]);
        prop_assert!(row.passed, "{:e}: {:?}", row.max_error, row.failure);
        Ok(())
    });
}
