//! The integration tests of the generated code, in one test binary (one link of the generated
//! crate instead of one per file): each module checks one emitted function or property against
//! the reference model, the generator's interpreter or a law it must satisfy; `fuzz` and
//! `flat_command` check the command line on hostile and edge inputs, `contract` the documents
//! and manifests against what they describe.

mod batch;
mod contract;
mod control_laws;
mod controller;
mod controller_vs_reference;
mod entry_points;
mod f32_accuracy;
mod flat_command;
mod flat_map;
mod floors;
mod fuzz;
mod generated_vs_reference;
mod jacobians;
mod params_validation;
mod plan;
mod proposition2;
mod rolled_step;
mod seeded_faults;
mod sim_reference;
mod tracking;

/// The 3-link module with `jacobians`, `linearize`, `flat_map`, `step` and `step_jacobian` rolled
/// (tests/build.rs), as the modules above 20, 18, 22 and 33 links have them.
#[allow(dead_code, clippy::all)]
mod links3_rolled {
    include!(concat!(env!("OUT_DIR"), "/links3_rolled.rs"));
}

/// The rolled 3-link module beside the committed unrolled `links3`: one aircraft for both, and
/// a state of the second as the first's.
mod rolled_pair {
    use crate::links3_rolled as r;
    use quadcable_generated::links3 as u;

    /// The parameters both are checked at.
    pub fn params() -> u::Params {
        u::Params {
            m: 0.5,
            j: [[0.00557, 0.0, 0.0], [0.0, 0.00557, 0.0], [0.0, 0.0, 0.0105]],
            g: 9.81,
            mi: [0.1, 0.11, 0.12],
            li: [0.1, 0.12, 0.14],
        }
    }

    /// The rolled and the unrolled model of `p`.
    pub fn models(p: &u::Params) -> (r::Model, u::Model) {
        let (m, j, g, mi, li) = (p.m, p.j, p.g, p.mi, p.li);
        let rolled = r::Model::new(&r::Params { m, j, g, mi, li }).expect("valid");
        (rolled, u::Model::new(p).expect("valid"))
    }

    /// A random state of the strategy `runner` draws from, for the unrolled and the rolled
    /// module.
    pub fn draw(runner: &mut proptest::test_runner::TestRunner) -> (u::State, r::State) {
        use proptest::strategy::{Strategy, ValueTree};
        let s = quadcable_verify::strategies::state(3)
            .new_tree(runner)
            .expect("strategy")
            .current();
        let us = quadcable_cli::generated_state!(links3, f64, &s);
        let rs = state(&us);
        (us, rs)
    }

    /// `s` as a state of the rolled module.
    pub fn state(s: &u::State) -> r::State {
        r::State {
            x: s.x,
            v: s.v,
            r: s.r,
            omega_body: s.omega_body,
            q: s.q,
            omega: s.omega,
        }
    }
}
