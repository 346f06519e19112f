//! `Model::jacobians` (every entry written) and `Model::jacobians_nonzeros` (the structural
//! nonzeros only, into a buffer that starts zeroed or holds an earlier result) agree bit for bit,
//! in every committed module; the rolled `jacobians` of the modules above 20 links, compiled at
//! three links, against its trace and the unrolled one.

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

/// The rolled Jacobians and linearization, compiled: every entry written, bit for bit what the
/// interpreter of their trace computes column by column, and the committed unrolled `links3` to
/// rounding (`1e3 (n + 1) eps` of the matrix's scale: the two forms differentiate the tension
/// solve differently), over random states.
#[test]
fn rolled_matrices_match_their_trace_and_the_unrolled_ones() {
    use crate::links3_rolled as r;
    use quadcable_codegen::budget::Rolling;
    use quadcable_generated::links3 as u;
    let mut runner = TestRunner::deterministic();
    let opts = quadcable_codegen::Options {
        rolling: Rolling::Always,
        ..quadcable_codegen::Options::new(3).only(&[
            "forward_dynamics",
            "jacobians",
            "linearize",
            "flat_map",
        ])
    };
    let traced = quadcable_codegen::system::trace_options(&opts).expect("traces");
    let p = crate::rolled_pair::params();
    let (rolled, unrolled) = crate::rolled_pair::models(&p);
    let (m, j, g, mi, li) = (p.m, p.j, p.g, p.mi, p.li);
    let flat_params: Vec<f64> = [m]
        .into_iter()
        .chain(j.into_iter().flatten())
        .chain([g])
        .chain(mi)
        .chain(li)
        .collect();
    let tol_factor = 1e3 * 4.0 * f64::EPSILON;
    let mut worst_ratio = [0.0f64; 2];
    for k in 0..32 {
        let (us, rs) = crate::rolled_pair::draw(&mut runner);
        let input = (5.0 + k as f64, [0.01, -0.02 * k as f64, 0.003]);
        let ri = r::Input {
            f: input.0,
            moment: input.1,
        };
        let ui = u::Input {
            f: input.0,
            moment: input.1,
        };
        let mut got_jac = Box::new(r::Jacobians {
            state: [[f64::NAN; r::STATE_DIM]; r::ACCEL_DIM],
            input: [[f64::NAN; r::INPUT_DIM]; r::ACCEL_DIM],
        });
        rolled.jacobians(&rs, &ri, &mut got_jac);
        let mut want_jac = Box::new(u::Jacobians::ZERO);
        unrolled.jacobians(&us, &ui, &mut want_jac);
        let mut got_lin = Box::new(r::Linearization {
            a: [[f64::NAN; r::STATE_DIM]; r::STATE_DIM],
            b: [[f64::NAN; r::INPUT_DIM]; r::STATE_DIM],
        });
        rolled.linearize(&rs, &ri, &mut got_lin);
        let mut want_lin = Box::new(u::Linearization::ZERO);
        unrolled.linearize(&us, &ui, &mut want_lin);
        let flat_state: Vec<f64> =
            us.x.iter()
                .chain(&us.v)
                .chain(us.r.iter().flatten())
                .chain(&us.omega_body)
                .chain(us.q.iter().flatten())
                .chain(us.omega.iter().flatten())
                .copied()
                .collect();
        let flat_input = [input.0, input.1[0], input.1[1], input.1[2]];
        let pairs = [
            (
                "jacobians",
                [got_jac.state.as_flattened(), got_jac.input.as_flattened()].concat(),
                [want_jac.state.as_flattened(), want_jac.input.as_flattened()].concat(),
            ),
            (
                "linearize",
                [got_lin.a.as_flattened(), got_lin.b.as_flattened()].concat(),
                [want_lin.a.as_flattened(), want_lin.b.as_flattened()].concat(),
            ),
        ];
        for (w, (name, got, want)) in pairs.iter().enumerate() {
            assert!(
                got.iter().all(|x| x.is_finite()),
                "{name}, state {k}: an entry not written"
            );
            let interpreted = quadcable_codegen::interp::evaluate_function(
                &traced,
                name,
                &[&flat_params, &flat_state, &flat_input],
            )
            .expect("evaluates")
            .concat();
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(
                bits(got),
                bits(&interpreted),
                "{name}, state {k}: compiled vs its trace"
            );
            let scale = want.iter().fold(1.0f64, |a, x| a.max(x.abs()));
            let diff = got
                .iter()
                .zip(want)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            worst_ratio[w] = worst_ratio[w].max(diff / (tol_factor * scale));
        }
    }
    assert!(
        worst_ratio.iter().all(|&w| w <= 1.0),
        "rolled vs unrolled (jacobians, linearize): {worst_ratio:?} of the tolerance"
    );
}
