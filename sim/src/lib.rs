//! Structure-preserving closed-loop simulation of a quadrotor carrying a payload on a cable of
//! `n` rigid links (Goodarzi, Lee, Lee), reproducing the paper's Sections V and VI.
//!
//! - [`lie`], [`integrator`]: Runge–Kutta–Munthe-Kaas methods on the lifted state space
//!   `R^6 x SO(3) x R^3 x (SO(3) x R^2)^n`, which keep `R` orthonormal, `|q_i| = 1` and
//!   `q_i . omega_i = 0` to rounding by construction (fixed-step order 4, adaptive 5(4)).
//! - [`command`]: the controller's output; [`baseline`]: the payload-blind SE(3) controller of
//!   the experiment's Case I; [`plant`]: the closed loop through the generated slice entry points
//!   or the reference model.
//! - [`functions`]: who evaluates the generated functions of a link count (the compiled
//!   modules, or an evaluator the caller hands in).
//! - [`flat`]: the flat map of trajectory-json.md at one time (jets from the trajectory, the
//!   generated `flat_map_slice`, the decoded state, inputs and tracking reference); [`slack`]:
//!   the check that every link stays taut along a whole interval of the trajectory.
//! - [`waypoints`]: the flat map as the feasibility oracle of waypoint plans and the allocator of
//!   their durations from limits.
//! - [`scenario`]: scenario files (the committed ones embedded); [`run`]: the driver, samples,
//!   summary and the measures the figures plot; [`linear`]: the closed-loop spectrum at hover;
//!   [`report`]: the runs of `quadcable sim` with a progress observer, the CSV, the JSON report
//!   and the summary table.
//!
//! The library computes and formats; it writes no file and draws neither figures nor progress
//! bars (the `quadcable` command line does, from [`run::Trajectory`] and [`report::Progress`]).
//!
//! The module graph has no cycle; each module imports only those listed after it:
//!
//! ```text
//! report     -> run, scenario, slack, plant, flat, functions, error
//! linear     -> plant
//! run        -> integrator, lie, plant, command, scenario, error, fault (feature "faults")
//! error      -> plant, scenario
//! scenario   -> plant, flat, functions, waypoints
//! slack      -> flat
//! waypoints  -> flat
//! plant      -> baseline, command, flat, functions
//! baseline   -> command
//! flat       -> functions
//! integrator -> lie, fault (feature "faults")
//! lie        -> fault (feature "faults")
//! command, functions, fault: none
//! ```
//!
//! `docs/simulation.md` documents the method, the scenarios and the measured figures.

#![deny(missing_docs)]

pub mod baseline;
pub mod command;
mod error;
#[cfg(feature = "faults")]
pub mod fault;
pub mod flat;
pub mod functions;
pub mod integrator;
pub mod lie;
pub mod linear;
pub mod plant;
pub mod report;
pub mod run;
pub mod scenario;
pub mod slack;
pub mod waypoints;

pub use error::SimError;
