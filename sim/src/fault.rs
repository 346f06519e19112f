//! Seeded integrator faults (cargo feature `faults`, which only the checks enable): deliberate
//! errors of the integrator's geometry, so that the independent trajectory reference can show it
//! rejects them. Without the feature this module does not exist and the integrator has no branch.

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
}

impl IntegratorFault {
    /// Every seeded integrator fault (not [`IntegratorFault::None`]).
    pub const ALL: [IntegratorFault; 1] = [IntegratorFault::LeftAttitudeUpdate];

    /// A short name, as the detection table prints it.
    pub const fn name(self) -> &'static str {
        match self {
            IntegratorFault::None => "none",
            IntegratorFault::LeftAttitudeUpdate => "integrator_attitude_frame",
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
