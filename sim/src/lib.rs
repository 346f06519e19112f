//! Structure-preserving closed-loop simulation of a quadrotor carrying a payload on a cable of
//! `n` rigid links (Goodarzi, Lee, Lee), reproducing the paper's Sections V and VI.
//!
//! - [`lie`], [`integrator`]: Runge–Kutta–Munthe-Kaas methods on the lifted state space
//!   `R^6 x SO(3) x R^3 x (SO(3) x R^2)^n`, which keep `R` orthonormal, `|q_i| = 1` and
//!   `q_i . omega_i = 0` to rounding by construction (fixed-step order 4, adaptive 5(4)).
//! - [`command`]: the controller's output; [`baseline`]: the payload-blind SE(3) controller of
//!   the experiment's Case I; [`plant`]: the closed loop through the generated flat entry points
//!   or the reference model (plant -> baseline -> command: no import circle).
//! - [`scenario`]: scenario files; [`run`]: the driver, samples and summary;
//!   [`linear`]: the closed-loop spectrum at hover; [`report`], [`figures`]: `cargo xtask sim`.
//!
//! `docs/simulation.md` documents the method, the scenarios and the measured figures.

#![deny(missing_docs)]

pub mod baseline;
pub mod command;
mod error;
pub mod figures;
pub mod integrator;
pub mod lie;
pub mod linear;
pub mod plant;
pub mod report;
pub mod run;
pub mod scenario;

pub use error::SimError;
