//! The crate's error type. Writing files and drawing figures are the command line's, and so are
//! their errors.

use crate::plant::EvalError;
use crate::scenario::ScenarioError;

/// Everything that can stop a simulation.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The scenario was refused (names the field).
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The closed loop could not be set up (e.g. no generated module for `n`).
    #[error("{0}")]
    Setup(EvalError),
    /// The closed loop failed during the run.
    #[error("at t = {t} s: {source}")]
    Eval {
        /// Simulation time of the failing evaluation.
        t: f64,
        /// What failed.
        source: EvalError,
    },
    /// The state stopped being finite (the run diverged).
    #[error("the state is no longer finite at t = {t} s: the run diverged")]
    NonFinite {
        /// Time of the first non-finite state.
        t: f64,
    },
    /// The adaptive integrator could not meet its tolerance.
    #[error("step size underflow at t = {t} s (h = {h:e} s): tolerances cannot be met")]
    StepSize {
        /// Time.
        t: f64,
        /// The rejected step.
        h: f64,
    },
    /// A command-line option was refused.
    #[error("{name} = {value}: {reason}")]
    Option {
        /// The option, e.g. `--t-final`.
        name: String,
        /// Its value as text.
        value: String,
        /// Why.
        reason: String,
    },
}
