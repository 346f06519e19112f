//! Why a plan is refused: the field (as `docs/trajectory-json.md` names it, relative to the
//! waypoints object: `points[3]`, `times[2]`, `limits.thrust[1]`), its value and the reason.

/// What kind of refusal (for callers that react to it; the message says the rest).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// A count or size outside its documented limit.
    Limit,
    /// A number that is not finite.
    NonFinite,
    /// Times that do not increase, or a zero or negative duration.
    Order,
    /// Two consecutive waypoints at the same place with no time between them.
    Repeated,
    /// Two ways of timing the plan at once, or none.
    Timing,
    /// Limits that contradict each other or the physics (negative, reversed).
    Contradiction,
    /// A limit that no duration can meet (the hover the plan tends to violates it).
    Unreachable,
    /// No scale up to the largest tried makes the plan feasible.
    Infeasible,
    /// The linear solve failed.
    Solve,
    /// The caller's flat map refused to evaluate.
    Oracle,
}

/// A refused plan: `field = value: reason`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field} = {value}: {reason}")]
pub struct PlanError {
    /// The refused field, relative to the waypoints object.
    pub field: String,
    /// Its value as text.
    pub value: String,
    /// Why.
    pub reason: String,
    /// The kind of refusal.
    pub kind: ErrorKind,
}

impl PlanError {
    pub(crate) fn new(
        kind: ErrorKind,
        field: impl Into<String>,
        value: impl Into<String>,
        reason: impl Into<String>,
    ) -> PlanError {
        PlanError {
            field: field.into(),
            value: value.into(),
            reason: reason.into(),
            kind,
        }
    }
}

/// A number for a message: as written when short, else 6 significant digits (no 300-digit
/// decimals).
pub(crate) fn num(x: f64) -> String {
    let s = x.to_string();
    if s.len() <= 12 {
        s
    } else {
        format!("{x:.5e}")
    }
}

/// A vector for a message.
pub(crate) fn num3(a: &[f64; 3]) -> String {
    format!("[{}, {}, {}]", num(a[0]), num(a[1]), num(a[2]))
}
