//! The subjects of the checks of `quadcable_verify::checks`. Every function is checked through
//! one generic subject, `quadcable_verify::checks::Functions` (functions called by name through
//! slices), of which there are three: the compiled `f64` modules through the slice API
//! ([`Generated`]), the committed `f32` module through its `FUNCTIONS` table ([`GeneratedF32`]),
//! and a freshly traced module run by the generator's interpreter ([`Interpreted`]: link counts
//! without a compiled module, seeded faults); `control` and `flat` make the rows of the
//! controllers, the flat maps and the tracking controllers, `plan` the waypoint plans' rows with
//! the flat maps' feasibility reports, `declared` those of the functions declared through
//! `quadcable_codegen::declare`. The entry points of each module are
//! checked against one another with subjects of their own: the batch paths (`batch`), the C ABI
//! (`capi`, wrappers emitted by `build.rs`), `jacobians_nonzeros` (on `Generated` and
//! `GeneratedF32`).

// The macros `with_f64_module!` and `for_each_module!` over the committed modules, written by
// build.rs from generated/src/lib.rs (before the modules that use them).
include!(concat!(env!("OUT_DIR"), "/committed_modules.rs"));

pub mod batch;
mod capi;
mod control;
mod declared;
mod f32;
mod flat;
mod generated;
mod interpreted;
mod plan;
mod simulator;

pub use batch::GeneratedBatch;
pub use capi::GeneratedCApi;
pub use control::{control_case_count, control_rows, control_rows_f32};
#[cfg(feature = "faults")]
pub use declared::library_with_fault;
pub use declared::{
    check_step, declared_names, declared_rows, declared_rows_f32, declared_rows_traced, STEP_TOL,
};
pub use f32::{f32_rows, GeneratedF32};
pub use flat::{
    compiled_flat_rows, flat_case_set, flat_rows, flat_rows_f32, round_trip_cases, tracking_rows,
    ROUND_TRIP_HORIZON,
};
pub use generated::{entry_point_rows, Generated};
pub use interpreted::Interpreted;
pub use plan::{plan_case_count, plan_rows, subject_report};
pub use quadcable_verify::checks::natural_scales;
pub use simulator::{
    simulator_rows, simulator_rows_of, tracking_starts, SimSubject, HOLD_CHECK_PERIOD,
    SIMULATOR_ROWS, SIM_CHECK_DT, SIM_CHECK_T,
};
