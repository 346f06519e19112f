//! The `quadcable` command line as a library: one module per command (argument types and `run`),
//! and the subjects that put the generated code and the generator's interpreter behind the
//! checks of `quadcable-verify` (also used by the integration tests in `tests/`).

pub mod eval;
#[cfg(feature = "faults")]
pub mod faults;
pub mod figures;
pub mod flat;
pub mod gains;
pub mod plan;
pub mod plan_figures;
pub mod progress;
pub mod sim;
pub mod subjects;
pub mod verify;
