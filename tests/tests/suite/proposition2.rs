//! At the hanging equilibrium the generated linearization reduces to the paper's Proposition 2
//! (`M x_dd + G x = B du`, built from the printed block matrices by `verify::linear::Prop2`), for
//! every committed module, at the paper's example and at random parameters.

use proptest::strategy::{Strategy, ValueTree};
use proptest::test_runner::TestRunner;
use quadcable_cli::subjects::Generated;
use quadcable_generated::AVAILABLE_LINKS;
use quadcable_verify::checks::check_proposition2;
use quadcable_verify::{linear, strategies};

#[test]
fn every_committed_module_reduces_to_proposition_2() {
    let mut runner = TestRunner::deterministic();
    for &n in AVAILABLE_LINKS {
        let mut params = vec![linear::paper_params(n)];
        for _ in 0..32 {
            let tree = strategies::params_n(n)
                .new_tree(&mut runner)
                .expect("strategy");
            params.push(tree.current());
        }
        let row = check_proposition2(&Generated { n }, &params);
        eprintln!("n = {n}: max {:.3e}", row.max_error);
        assert!(row.passed, "n = {n}: {:?}", row.failure);
    }
}
