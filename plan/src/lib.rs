//! Payload paths through waypoints for a quadrotor carrying a cable of `n` links
//! (`docs/planning.md`): piecewise polynomials in scaled Bernstein form, the minimum-derivative
//! problem through the waypoints solved in closed form, the feasibility of a plan along its
//! whole path from a flat map the caller supplies, and durations found from limits by one time
//! scale.
//!
//! This crate knows no model: the flat map comes in through [`FlatOracle`]. It depends on
//! thiserror only (the solves are in its own double-double arithmetic, [`dd`]).
//!
//! # Module graph
//!
//! ```text
//! error       ->
//! dd          ->
//! bernstein   -> dd
//! piecewise   -> bernstein
//! solve       -> bernstein dd piecewise
//! problem     -> error solve
//! plan        -> error piecewise problem solve
//! feasibility -> plan problem
//! timing      -> error feasibility plan problem
//! ```

pub mod bernstein;
pub mod dd;
pub mod error;
pub mod feasibility;
pub mod piecewise;
pub mod plan;
pub mod problem;
pub mod solve;
pub mod timing;

pub use error::{ErrorKind, PlanError};
pub use feasibility::{
    report, report_with, Degeneracy, Failure, FlatOracle, Margins, Options, Quantity, Report,
    Sample, SampleCache, Worst,
};
pub use piecewise::Piecewise;
pub use plan::{heading_from_yaw, heading_jets, Plan};
pub use problem::{
    Limits, Problem, Timing, Waypoint, DEFAULT_COST_DERIVATIVE, MAX_SMOOTHNESS, MAX_WAYPOINTS,
    MIN_COST_DERIVATIVE, MIN_SMOOTHNESS,
};
pub use solve::{minimum_derivative, KnotData, SolveError, Solved};
pub use timing::{allocate, check_hover, hover, Allocation};
