//! The cross-checks run by `quadcable verify` (and `cargo xtask verify`) and the test suite,
//! against any implementation of the dynamics (a [`Subject`]): compiled generated code, an
//! interpreted trace, a seeded fault. Each check draws on-manifold cases from
//! [`crate::strategies`] with a fixed seed, compares the subject with the reference (or with a
//! physical law) and returns a [`CheckRow`]: the worst and median error, the tolerance and the
//! verdict, and the first failing case as case JSON. One file a part:
//!
//! - [`subject`]: what is checked ([`Subject`]), the natural scales, the case sets;
//! - [`functions`]: one subject for every function, [`Functions`] (generated functions called by
//!   name through slices), which is a [`Subject`], a [`ControlSubject`] and a
//!   [`FlatSubject`];
//! - [`row`]: what a check returns ([`CheckRow`]) and the tally that builds it;
//! - one file a check: [`dynamics`] (forward dynamics, tensions), [`declared`] (`payload_state`
//!   against the reference), [`jacobians`] (Jacobians,
//!   linearization), [`energy`] (conservation along the flow), [`proposition2`], [`f32`](mod@f32)
//!   (single precision at flight and nearly folded states, its Jacobians and linearization
//!   against `f64`), [`control`] (the controller against the laws it must satisfy, a
//!   [`ControlSubject`]), [`flat`] (the flat map against the independent map of
//!   [`crate::flat`], the equations of motion, its time derivatives, a round trip; a
//!   [`FlatSubject`]), [`tracking`] (the tracking controller by the laws of [`control`] with a
//!   moving reference, and its feed-forward), [`plan`] (waypoint plans by their laws, their
//!   feasibility reports against the independent flat map), [`floors`] (the degeneracy floors
//!   of the flat map and both controllers, probed at half and twice);
//! - [`simulator`]: the simulator against an independent trajectory reference;
//! - the checks of a module's entry points against one another, each with its own subject trait:
//!   [`nonzeros`] (`jacobians_nonzeros` against `jacobians`), [`batch`] (every batch path against
//!   the single state), [`c_abi`] (the C ABI against the Rust API), and what they share,
//!   [`consistency`] (bitwise comparison, skipped rows);
//! - [`suite`]: the checks of the dynamics together ([`Suite`]: case sets from several seeds,
//!   and every failing case of a run as case JSON).
//!
//! Every public item is re-exported here.

pub mod batch;
pub mod c_abi;
pub mod consistency;
pub mod control;
pub mod declared;
pub mod dynamics;
pub mod energy;
pub mod f32;
pub mod flat;
pub mod floors;
pub mod functions;
pub mod jacobians;
pub mod nonzeros;
pub mod plan;
pub mod proposition2;
pub mod row;
pub mod simulator;
pub mod subject;
pub mod suite;
pub mod tracking;

pub use batch::{check_batch, BatchPath, BatchSubject, FUSED_BATCH_EPSILONS};
pub use c_abi::{check_c_abi, AbiValues, CAbiSubject};
pub use consistency::{is_skipped, skipped_row};
pub use control::{
    check_control, check_control_cases, check_hover, control_cases, flight_control_cases,
    hover_cases, Bounds, ControlCase, ControlOutput, ControlStatus, ControlSubject,
};
pub use declared::{check_payload_state, PAYLOAD_STATE_TOL};
pub use dynamics::{check_forward_dynamics, DYNAMICS_TOL};
pub use energy::{check_energy, CONSTRAINT_TOL, ENERGY_TOL};
pub use f32::{
    check_f32_flight, check_f32_jacobians, check_f32_linearization, check_f32_near_folded,
    measure_f32, F32Check, Measured, F32_FLIGHT_TOL, F32_JACOBIANS_TOL, F32_LINEARIZE_TOL,
    F32_NEAR_FOLDED_TOL,
};
pub use flat::{
    check_flat_f32, check_flat_heading_scale, check_flat_map, check_flat_rates,
    check_flat_residual, check_flat_round_trip, flat_cases, layout_scales, rescaled, FlatCase,
    Independent, FLAT_F32_TOL, FLAT_RATES_TOL, FLAT_ROUND_TRIP_TOL,
};
pub use floors::{check_flat_floors, check_set_point_floors, check_tracking_floors, floor_cases};
pub use functions::{decode_control, Functions, CALLED, CONTROL_LEN};
pub use jacobians::{
    check_jacobians, check_jacobians_near_folded, check_linearization, NEAR_FOLDED_JACOBIAN_TOL,
};
pub use nonzeros::{check_jacobians_nonzeros, JacobiansFn, JacobiansSubject};
pub use plan::{
    check_plan_continuity, check_plan_derivatives, check_plan_feasibility, check_plan_scaling,
    check_plan_waypoints, plan_cases, plan_jets, PathEval, PlanCase, PLAN_CONTINUITY_TOL,
    PLAN_DERIVATIVES_TOL, PLAN_FEASIBILITY_TOL, PLAN_SCALING_TOL, PLAN_WAYPOINT_TOL,
};
pub use proposition2::{check_proposition2, PROPOSITION2_TOL};
pub use row::{rounding_tolerance, CheckRow};
pub use simulator::{check_hold, check_simulator, check_simulator_clock, Simulator};
pub use subject::{natural_scales, near_folded_cases, sample_cases, FlatSubject, Subject};
pub use suite::{
    costly_cases, run_all, FailingCase, Suite, SuiteRun, MIN_COSTLY_CASES, SUITE_ROWS,
};
pub use tracking::{
    check_f32_tracking, check_feed_forward, check_reference, check_tracking,
    check_tracking_heading_scale, check_tracking_laws, measure_f32_tracking, reference_errors,
    tracking_cases, TrackingCase, F32_TRACKING_TOL, FEED_FORWARD_TOL,
};
