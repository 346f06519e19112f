//! `Model::jacobians` (every entry written) and `Model::jacobians_nonzeros` (the structural
//! nonzeros only, into a buffer that starts zeroed or holds an earlier result) agree bit for bit,
//! in every committed module.

use proptest::strategy::{Strategy, ValueTree};
use proptest::test_runner::TestRunner;
use quadcable_verify::strategies;

macro_rules! full_and_nonzeros_agree {
    ($name:ident, $m:ident, $real:ty) => {
        #[test]
        fn $name() {
            use quadcable_generated::$m as m;
            let mut runner = TestRunner::deterministic();
            let n = m::LINKS;
            let p = m::Params {
                m: 0.5,
                j: [[0.00557, 0.0, 0.0], [0.0, 0.00557, 0.0], [0.0, 0.0, 0.0105]],
                g: 9.81,
                mi: core::array::from_fn(|i| 0.1 + 0.01 * i as $real),
                li: core::array::from_fn(|i| 0.1 + 0.02 * i as $real),
            };
            let model = m::Model::new(&p).expect("valid");
            let mut reused = Box::new(m::Jacobians::ZERO);
            for k in 0..32 {
                let s = strategies::state(n)
                    .new_tree(&mut runner)
                    .expect("strategy")
                    .current();
                let state = quadcable_cli::generated_state!($m, $real, &s);
                let input = m::Input {
                    f: 5.0 + k as $real,
                    moment: [0.01, -0.02 * k as $real, 0.003],
                };
                // Every entry NaN first: an entry `jacobians` forgets to write fails.
                let mut full = Box::new(m::Jacobians {
                    state: [[<$real>::NAN; m::STATE_DIM]; m::ACCEL_DIM],
                    input: [[<$real>::NAN; m::INPUT_DIM]; m::ACCEL_DIM],
                });
                model.jacobians(&state, &input, &mut full);
                model.jacobians_nonzeros(&state, &input, &mut reused);
                let bits = |j: &m::Jacobians| -> Vec<_> {
                    j.state
                        .as_flattened()
                        .iter()
                        .chain(j.input.as_flattened())
                        .map(|x| x.to_bits())
                        .collect()
                };
                assert_eq!(bits(&full), bits(&reused), "{}, state {k}", stringify!($m));
            }
        }
    };
}

full_and_nonzeros_agree!(links1_full_and_nonzeros_agree, links1, f64);
full_and_nonzeros_agree!(links2_full_and_nonzeros_agree, links2, f64);
full_and_nonzeros_agree!(links3_full_and_nonzeros_agree, links3, f64);
full_and_nonzeros_agree!(links5_full_and_nonzeros_agree, links5, f64);
full_and_nonzeros_agree!(links8_full_and_nonzeros_agree, links8, f64);
full_and_nonzeros_agree!(links5_f32_full_and_nonzeros_agree, links5_f32, f32);
