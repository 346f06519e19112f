//! The integration tests of `quadcable-sim`, in one test binary (one link instead of four):
//!
//! - [`convergence`]: the offset starts of the tracking scenarios converge within the bound of
//!   the closed-loop linearization, and wrong gains do not;
//! - [`integrator`]: the RKMK integrators keep the manifold, their drift and their orders;
//! - [`paper`]: Section V (`paper-n5`): convergence at the slowest eigenvalue, the error of the
//!   samples, reference against generated;
//! - [`experiment`]: Section VI (`experiment-n1`): Case II against Case I;
//! - [`scenarios`]: scenario files, the options and the report of `quadcable sim`;
//! - [`tracking`]: tracking scenarios (trajectory-json.md): tracking against the set-point chase,
//!   the zero-order hold, the payload errors of the report, malformed tracking scenarios.
//!
//! The files and figures the command writes are tested with the code that writes them, in the
//! `quadcable` command line (`cli/src/sim.rs`, `cli/src/figures.rs`).

mod convergence;
mod experiment;
mod integrator;
mod paper;
mod scenarios;
mod tracking;
