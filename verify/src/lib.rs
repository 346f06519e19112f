//! Coordinate-free reference model of a quadrotor with a payload on a flexible cable
//! (Goodarzi, Lee, Lee), and the numerical tools that check the generated code against it.
//!
//! Nothing here depends on the generator (`quadcable-codegen`): a check that shares code with its
//! subject proves nothing.

pub mod ambient;
pub mod case;
pub mod chart;
#[cfg(feature = "strategies")]
pub mod checks;
pub mod control;
pub mod dense;
pub mod energy;
pub mod gains;
pub mod linear;
pub mod lqr;
pub mod model;
pub mod newton_euler;
pub mod numdiff;
#[cfg(feature = "strategies")]
pub mod strategies;

pub use model::{Accel, Input, Params, State};
