//! The rolled Jacobians and linearization (`budget::Rolling`): the same matrices as the unrolled
//! ones, within the rounding of two different derivative formulations (the unrolled form
//! differentiates the tension solve implicitly, the rolled one through the elimination), and
//! what the generator emits for them.

use quadcable_codegen::budget::{
    Rolling, UNROLLED_JACOBIANS_MAX_LINKS, UNROLLED_LINEARIZE_MAX_LINKS,
};
use quadcable_codegen::interp::evaluate_function;
use quadcable_codegen::spec::Delivery;
use quadcable_codegen::{generate, system, GenError, Options};

mod common;
use common::{params, state};

/// The matrix `name` (`jacobians` or `linearize`) the interpreter evaluates from the trace of
/// `rolling` at `n` links.
fn matrix(name: &str, n: usize, rolling: Rolling) -> Vec<f64> {
    let opts = Options {
        rolling,
        ..Options::new(n).only(&["forward_dynamics", name])
    };
    let t = system::trace_options(&opts).expect("traces");
    let (p, s, u) = (params(n), state(n, 0), [6.0, 0.01, -0.02, 0.003]);
    let out = evaluate_function(&t, name, &[&p, &s, &u]).expect("evaluates");
    out.concat()
}

/// Error model: each entry is a sum of products along two formulations of the same derivative;
/// their difference is rounding, bounded by `1e3 (n + 1) eps` times the matrix's scale.
#[test]
fn rolled_and_unrolled_matrices_agree_to_rounding() {
    for (name, n) in [1, 2, 5, 8]
        .map(|n| ("jacobians", n))
        .into_iter()
        .chain([1, 2, 5, 8].map(|n| ("linearize", n)))
    {
        let (rolled, unrolled) = (
            matrix(name, n, Rolling::Always),
            matrix(name, n, Rolling::Never),
        );
        assert_eq!(rolled.len(), unrolled.len());
        let scale = unrolled.iter().fold(1.0f64, |m, x| m.max(x.abs()));
        let tol = 1e3 * (n + 1) as f64 * f64::EPSILON * scale;
        let worst = rolled
            .iter()
            .zip(&unrolled)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst <= tol, "{name}, n = {n}: {worst:e} > {tol:e}");
        // A perturbation of one entry by twice the tolerance is seen.
        let mut bad = rolled.clone();
        bad[rolled.len() / 2] += 2.0 * tol;
        let seen = bad.iter().zip(&unrolled).any(|(a, b)| (a - b).abs() > tol);
        assert!(seen, "{name}, n = {n}");
    }
}

/// The delivery of function `name` in the default module of `n` links under `rolling`.
fn delivery(name: &str, n: usize, rolling: Rolling) -> Delivery {
    let opts = Options {
        rolling,
        ..Options::new(n)
    };
    let catalog = opts.catalog().expect("catalog");
    let f = catalog.function(name).expect("a built-in function");
    f.delivery.clone()
}

/// At 64 links the forward dynamics with `name` is within budget rolled (the default), and
/// refused unrolled, naming `name` with its `lines`.
fn rolled_fits_at_64_and_unrolled_is_refused(name: &str, lines: &str) -> String {
    let only = ["forward_dynamics", name];
    let module = generate(&Options::new(64).only(&only)).expect("within budget");
    assert!(module.source.contains(&format!("pub fn {name}(")));
    let unrolled = Options {
        rolling: Rolling::Never,
        ..Options::new(64).only(&only)
    };
    match generate(&unrolled) {
        Err(GenError::OverBudget { over, .. }) => {
            let text = GenError::OverBudget { links: 64, over }.to_string();
            assert!(text.contains(&format!("{name} has {lines}")), "{text}");
        }
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("the unrolled n = 64 `{name}` is over the budget"),
    }
    module.source
}

/// By default `jacobians` is unrolled up to the threshold and rolled above it; the rolled
/// form has no `jacobians_nonzeros`, and at 64 links it is within the build budget while the
/// unrolled one is refused by name.
#[test]
fn jacobians_roll_above_the_threshold() {
    let at = UNROLLED_JACOBIANS_MAX_LINKS;
    let delivery = |n, rolling| delivery("jacobians", n, rolling);
    assert!(matches!(delivery(at, Rolling::Auto), Delivery::Nonzeros(_)));
    assert_eq!(delivery(at + 1, Rolling::Auto), Delivery::Directional);
    assert_eq!(delivery(1, Rolling::Always), Delivery::Directional);
    assert!(matches!(
        delivery(64, Rolling::Never),
        Delivery::Nonzeros(_)
    ));
    let source = rolled_fits_at_64_and_unrolled_is_refused("jacobians", "149,");
    assert!(!source.contains("pub fn jacobians_nonzeros("));
}

/// `linearize` is unrolled up to its threshold and rolled above it; rolled, it is within the
/// build budget at 64 links, and unrolled it is refused by name.
#[test]
fn linearize_rolls_above_its_threshold() {
    let at = UNROLLED_LINEARIZE_MAX_LINKS;
    let delivery = |n, rolling| delivery("linearize", n, rolling);
    assert_eq!(delivery(at, Rolling::Auto), Delivery::Buffer);
    assert_eq!(delivery(at + 1, Rolling::Auto), Delivery::Directional);
    assert_eq!(delivery(1, Rolling::Always), Delivery::Directional);
    rolled_fits_at_64_and_unrolled_is_refused("linearize", "155,");
}
