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
