//! Coordinate-free reference model of a quadrotor with a payload on a flexible cable
//! (Goodarzi, Lee, Lee), and the numerical tools that check the generated code against it.
//!
//! Nothing here depends on the generator (`quadcable-codegen`): a check that shares code with its
//! subject proves nothing. The parameter rule is `quadcable-params`'s, shared with the generator
//! on purpose (an input guard, not model code).
//!
//! # Layout
//!
//! - the model: [`model`] (types), [`dense`] (eq. (ELwm), the reference), [`newton_euler`] (the
//!   tension formulation), [`energy`], [`ambient`] (the flow in ambient coordinates), [`control`]
//!   (the reference controller), [`tracking`] (the reference tracking controller);
//! - the case-JSON format: [`case`] (`text`, `document`, `validation`, `json`, `results`,
//!   `flat`);
//! - payload trajectories and headings (`trajectory-json.md`): [`trajectory`], and the
//!   waypoints kind planned through `quadcable-plan`: [`waypoints`];
//! - tangent coordinates and numerical derivatives: [`chart`], [`numdiff`];
//! - the linear analysis: [`linear`] (`prop2`, `feedback`, `spectra`, `pbh`, `json`, `error`),
//!   [`lqr`], and [`gains`], the analysis of `quadcable gains` as plain data;
//! - with the cargo feature `strategies`: `strategies` (proptest strategies), `hp` (the dynamics
//!   and its Jacobians in double-double, ground truth of the near-folded checks) and `checks` (the
//!   cross-checks, which draw their cases from the strategies).
//!
//! # Module graph
//!
//! `a -> b c` says that the code of `a` uses `b` and `c`. A node is a file; `case`, `linear` and `checks`
//! are folders whose `mod.rs` only declares the files and re-exports their items (`case::validate`
//! is `case::validation::validate`); inside this crate code names the defining file, so the graph
//! below is the whole truth. It has no circle, neither between files nor between the top-level
//! modules. Unit-test modules are not counted. The test `module_graph` of `tests/reference`
//! compares this list with the `crate::` and `super::` paths of the sources (an indented line
//! continues the one above).
//!
//! ```text
//! model            ->
//! ambient          -> model
//! chart            -> model
//! case::text       ->
//! case::document   ->
//! case::validation -> case::text model
//! case::json       -> case::text case::validation model
//! case::results    -> model
//! case::slice      -> model
//! waypoints        -> flat linear::prop2 model
//! trajectory       -> case::json case::text case::validation model waypoints
//! dense            -> case::validation model
//! newton_euler     -> case::validation model
//! energy           -> case::results dense model
//! flat             -> case::slice chart model
//! numdiff          -> chart model
//! linear::error    -> case::validation
//! linear::json     -> case::text case::validation linear::error
//! linear::spectra  -> linear::error
//! linear::pbh      -> linear::error linear::spectra
//! linear::prop2    -> case::json case::validation dense linear::error model
//! linear::feedback -> case::text case::validation linear::error linear::json linear::prop2
//! lqr              -> case::text case::validation linear::error linear::feedback linear::json
//!                     linear::prop2 linear::spectra
//! control          -> ambient chart dense linear::feedback model
//! tracking         -> ambient chart control dense flat linear::feedback model numdiff
//! gains            -> linear::error linear::feedback linear::pbh linear::prop2 linear::spectra
//!                     lqr model
//! strategies       -> chart linear::prop2 model
//! hp               -> chart model numdiff
//! checks::subject  -> checks::control linear::feedback model strategies
//! checks::row      -> case::json model
//! checks::control  -> ambient chart checks::row control dense linear::feedback linear::prop2 model
//!                     strategies
//! checks::functions -> case::slice checks::control checks::subject control flat linear::feedback
//!                     model
//! checks::dynamics -> case::slice checks::row checks::subject dense model
//! checks::declared -> case::slice checks::dynamics checks::functions checks::row dense energy model
//! checks::jacobians -> case::slice chart checks::row checks::subject dense hp model numdiff
//! checks::energy   -> ambient chart checks::row checks::subject energy model
//! checks::f32      -> case::slice checks::control checks::row checks::subject dense model strategies
//! checks::consistency -> checks::row
//! checks::nonzeros -> checks::consistency checks::row model
//! checks::batch    -> checks::consistency checks::row checks::subject model
//! checks::c_abi    -> checks::consistency checks::row model
//! checks::proposition2 -> chart checks::row checks::subject linear::prop2 model strategies
//! checks::simulator -> ambient chart checks::row dense model
//! checks::flat     -> ambient case::json chart checks::control checks::row checks::subject dense
//!                     flat linear::feedback linear::prop2 model numdiff strategies trajectory
//! checks::floors   -> checks::control checks::row checks::subject flat linear::feedback
//!                     linear::prop2 model
//! checks::tracking -> chart checks::control checks::dynamics checks::flat checks::row
//!                     checks::subject flat model tracking
//! checks::plan     -> chart checks::flat checks::row checks::subject flat model numdiff
//!                     strategies trajectory waypoints
//! checks::suite    -> case::json checks::dynamics checks::energy checks::jacobians
//!                     checks::proposition2 checks::row checks::subject linear::prop2 model
//!                     strategies
//! ```

pub mod ambient;
pub mod case;
pub mod chart;
#[cfg(feature = "strategies")]
pub mod checks;
pub mod control;
pub mod dense;
pub mod energy;
pub mod flat;
pub mod gains;
#[cfg(feature = "strategies")]
pub mod hp;
pub mod linear;
pub mod lqr;
pub mod model;
pub mod newton_euler;
pub mod numdiff;
#[cfg(feature = "strategies")]
pub mod strategies;
pub mod tracking;
pub mod trajectory;
pub mod waypoints;

pub use model::{Accel, Input, Params, State};
