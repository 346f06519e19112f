//! The `quadcable` command line as a library: one module per command (argument types and `run`),
//! and the subjects that put the generated code and the generator's interpreter behind the
//! checks of `quadcable-verify` (also used by the integration tests in `tests/`).

pub mod eval;
#[cfg(feature = "faults")]
pub mod faults;
pub mod figures;
pub mod flat;
pub mod gains;
pub mod interpreter;
pub mod plan;
pub mod plan_figures;
pub mod progress;
pub mod sim;
pub mod subjects;
pub mod verify;

/// The exit code of a command that failed with `err`: [`sim::EXIT_COMPRESSION`] for a run
/// stopped where its cable went into compression, else 1 (clap exits with 2 on a usage error).
pub fn exit_code(err: &(dyn std::error::Error + 'static)) -> u8 {
    if err.downcast_ref::<sim::Compressed>().is_some() {
        sim::EXIT_COMPRESSION
    } else {
        1
    }
}
