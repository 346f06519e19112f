//! The subjects of the checks of `quadcable_verify::checks`: the compiled generated modules
//! through their flat entry points, the committed `f32` module, and a freshly traced module run by
//! the generator's interpreter (link counts without a compiled module, seeded faults); the
//! compiled controllers for the control check (`control`); the entry points of each module
//! checked against one another: the batch paths (`batch`), the C ABI (`capi`, wrappers emitted by
//! `build.rs`), `jacobians_nonzeros` (on `Generated` and `GeneratedF32`); the flat maps and
//! tracking controllers (`flat`, and the interpreter's); the waypoint plans' rows with the flat
//! maps' feasibility reports (`plan`).

// The macros `with_f64_module!` and `for_each_module!` over the committed modules, written by
// build.rs from generated/src/lib.rs (before the modules that use them).
include!(concat!(env!("OUT_DIR"), "/committed_modules.rs"));

pub mod batch;
mod capi;
mod control;
mod f32;
mod flat;
mod generated;
mod interpreted;
mod plan;
mod simulator;

pub use batch::GeneratedBatch;
pub use capi::GeneratedCApi;
pub use control::{
    control_case_count, control_rows, control_rows_f32, GeneratedControl, GeneratedControlF32,
};
pub use f32::{f32_rows, GeneratedF32};
pub use flat::{
    compiled_flat_rows, flat_case_set, flat_rows, flat_rows_f32, round_trip_cases, tracking_rows,
    GeneratedFlat, GeneratedFlatF32, ROUND_TRIP_HORIZON,
};
pub use generated::{
    entry_point_rows, generated_accel, generated_jacobians, generated_linearization, Generated,
};
pub use interpreted::Interpreted;
pub use plan::{plan_case_count, plan_rows, subject_report};
pub use quadcable_verify::checks::natural_scales;
pub use simulator::{
    simulator_rows, simulator_rows_of, tracking_starts, SimSubject, HOLD_CHECK_PERIOD,
    SIMULATOR_ROWS, SIM_CHECK_DT, SIM_CHECK_T,
};
