//! The generated forward dynamics match the reference dense solve to 1e-11 (natural scales) for
//! every committed module, on on-manifold states over two decades of parameter ratios, large
//! rates, nearly folded cables and exact equilibria.

use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::{Config, TestRunner};
use quadcable_generated::AVAILABLE_LINKS;
use quadcable_tests::{generated_accel, max_relative_error, natural_scales, reference_accel};
use quadcable_verify::strategies;
use std::cell::Cell;

const TOL: f64 = 1e-11;

#[test]
fn generated_dynamics_match_the_reference() {
    let mut worst = Vec::new();
    for &n in AVAILABLE_LINKS {
        let mut runner = TestRunner::new(Config {
            cases: 256,
            failure_persistence: None,
            ..Config::default()
        });
        let max_err = Cell::new(0.0f64);
        let result = runner.run(&strategies::case(n..=n), |(p, s, u)| {
            let gen = generated_accel(&p, &s, &u).map_err(TestCaseError::fail)?;
            let reference = reference_accel(&p, &s, &u);
            let (err, row) = max_relative_error(&gen, &reference, &natural_scales(&p));
            max_err.set(max_err.get().max(err));
            prop_assert!(
                err <= TOL,
                "n = {n}: relative error {err:e} in output row {row}: generated {} vs reference {}",
                gen[row],
                reference[row]
            );
            Ok(())
        });
        if let Err(e) = result {
            panic!("{e}");
        }
        worst.push((n, max_err.get()));
    }
    eprintln!("max relative error per n: {worst:?}");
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
        let a = generated_accel(&p, &s, &u).expect("committed module");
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
        quadcable_generated::forward_dynamics_flat(4, &[0.0; 19], &[0.0; 42], &[0.0; 4], &mut out);
    assert_eq!(e, Err(quadcable_generated::FlatError::UnsupportedLinks(4)));
    let e =
        quadcable_generated::forward_dynamics_flat(1, &[0.0; 3], &[0.0; 24], &[0.0; 4], &mut out);
    assert!(matches!(
        e,
        Err(quadcable_generated::FlatError::BadLength("params", 13, 3))
    ));
}
