//! The crate's error type. Writing files and drawing figures are the command line's, and so are
//! their errors.

use quadcable_verify::case::Num;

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
    #[error("at t = {} s: {source}", Num(*t))]
    Eval {
        /// Simulation time of the failing evaluation.
        t: f64,
        /// What failed.
        source: EvalError,
    },
    /// The state stopped being finite (the run diverged).
    #[error("the state is no longer finite at t = {} s: the run diverged", Num(*t))]
    NonFinite {
        /// Time of the first non-finite state.
        t: f64,
    },
    /// A quantity of the report overflows `f64` (a state too large to be represented).
    #[error(
        "at t = {} s: {quantity} is not finite: the state's numbers are too large for it \
         (largest velocity component {}): no valid result",
        Num(*t),
        Num(*speed)
    )]
    NonFiniteResult {
        /// Time.
        t: f64,
        /// The quantity, by its name in the report.
        quantity: &'static str,
        /// The largest component of `v` and `Omega`.
        speed: f64,
    },
    /// The adaptive integrator could not meet its tolerance.
    #[error(
        "step size underflow at t = {} s (h = {} s): tolerances cannot be met",
        Num(*t),
        Num(*h)
    )]
    StepSize {
        /// Time.
        t: f64,
        /// The rejected step.
        h: f64,
    },
    /// The adaptive integrator needed more steps than a run may take.
    #[error(
        "at t = {} s: {steps} steps, the limit of a run (the adaptive integrator cannot meet \
         rtol, atol with fewer: loosen them or use a fixed step dt)",
        Num(*t)
    )]
    TooManySteps {
        /// Time reached.
        t: f64,
        /// Steps taken, rejected ones included.
        steps: usize,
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
