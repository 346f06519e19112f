//! Seeded integrator faults (cargo feature `faults`, which only the checks enable): deliberate
//! errors of the integrator's geometry and of its clock (the stage times, the hold's sampling),
//! so that the independent trajectory reference and the hold check can show they reject them.
//! Without the feature this module does not exist and the integrator has no branch.

use std::cell::Cell;

/// A deliberate error of the integrator.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum IntegratorFault {
    /// The correct integrator.
    #[default]
    None,
    /// A frame error of the attitude update: `exp(hat(theta)) R` (a spatial increment) instead
    /// of the body-frame `R exp(hat(theta))` that `R_dot = R hat(Omega)` needs.
    LeftAttitudeUpdate,
    /// A stage-time error: every stage of a step evaluates the field at the step's start `t0`
    /// instead of `t0 + c_i h` (right for an autonomous field; first order in time otherwise).
    StageTimeAtStart,
    /// A hold sampling error: the command held over `[k T, (k + 1) T)` is evaluated at the state
    /// at `k T` but with the time of the previous boundary, `(k - 1) T` (a reference one period
    /// late).
    HoldSampleLate,
}

impl IntegratorFault {
    /// Every seeded integrator fault (not [`IntegratorFault::None`]).
    pub const ALL: [IntegratorFault; 3] = [
        IntegratorFault::LeftAttitudeUpdate,
        IntegratorFault::StageTimeAtStart,
        IntegratorFault::HoldSampleLate,
    ];

    /// A short name, as the detection table prints it.
    pub const fn name(self) -> &'static str {
        match self {
            IntegratorFault::None => "none",
            IntegratorFault::LeftAttitudeUpdate => "integrator_attitude_frame",
            IntegratorFault::StageTimeAtStart => "integrator_stage_time",
            IntegratorFault::HoldSampleLate => "hold_sample_time",
        }
    }

    /// The row of `quadcable verify` (its `function` column) that owns this fault.
    pub const fn owner(self) -> &'static str {
        match self {
            IntegratorFault::None => "",
            IntegratorFault::LeftAttitudeUpdate => "simulator (closed loop)",
            IntegratorFault::StageTimeAtStart => "simulator (tracking)",
            IntegratorFault::HoldSampleLate => "simulator (hold)",
        }
    }
}

thread_local! {
    static ACTIVE: Cell<IntegratorFault> = const { Cell::new(IntegratorFault::None) };
}

/// Runs `body` with `fault` active in this thread's integrator, then restores the previous one.
pub fn with_fault<R>(fault: IntegratorFault, body: impl FnOnce() -> R) -> R {
    let before = ACTIVE.with(|a| a.replace(fault));
    let out = body();
    ACTIVE.with(|a| a.set(before));
    out
}

/// The fault active in this thread.
pub(crate) fn active() -> IntegratorFault {
    ACTIVE.with(Cell::get)
}
