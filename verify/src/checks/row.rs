//! What a check returns: the [`CheckRow`] of the verification table, and the tally that builds
//! it case by case.

use crate::case::json::{Case, CaseJson};
use crate::model::{Input, Params, State};

/// One line of the verification table.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CheckRow {
    /// What was checked (`forward_dynamics`, `tensions`, `jacobians`, ...).
    pub function: String,
    /// Number of links.
    pub n: usize,
    /// Number of cases evaluated.
    pub cases: usize,
    /// Largest error over all cases and outputs (see `metric`).
    pub max_error: f64,
    /// Median over cases of the per-case largest error.
    pub median_error: f64,
    /// The error allowed.
    pub tolerance: f64,
    /// How the error is measured.
    pub metric: &'static str,
    /// `max_error <= tolerance` and every evaluation succeeded.
    pub passed: bool,
    /// The first failure: what went wrong and the case (case JSON), for `cargo xtask eval`.
    pub failure: Option<String>,
}

/// The tolerance of a row that compares two evaluations of the same quantities differing by
/// rounding only (the subject against an independent formulation, or against itself under an
/// exact symmetry), on natural scales, for `n` links: `1e3 (n + 1) eps` (`eps = 2^-52`). The
/// model: an output is a sum over the `n` links and the quadrotor, about ten rounded operations
/// per term on each side (`10 (n + 1)` roundings of at most `eps / 2`, both sides: `10 (n + 1)
/// eps`), times a cancellation factor, the sum of the terms' magnitudes over the natural scale,
/// at most 100 in the drawn cases (gains of at most `30 M00 / s^2` on offsets of centimetres,
/// trajectories within `0.3 g`). Measured errors sit at `1e-16` to `1e-14`.
pub fn rounding_tolerance(n: usize) -> f64 {
    1e3 * (n + 1) as f64 * f64::EPSILON
}

pub(crate) fn case_json(p: &Params, s: &State, u: &Input) -> String {
    let case = Case {
        params: p.clone(),
        state: s.clone(),
        input: *u,
    };
    let json: CaseJson = case.to_json();
    serde_json::to_string(&json).unwrap_or_else(|e| format!("(unprintable case: {e})"))
}

pub(crate) struct Tally {
    per_case: Vec<f64>,
    failure: Option<String>,
    errored: bool,
}

impl Tally {
    pub(crate) fn new() -> Tally {
        Tally {
            per_case: Vec::new(),
            failure: None,
            errored: false,
        }
    }

    pub(crate) fn record(&mut self, err: f64, tol: f64, what: impl FnOnce() -> String) {
        self.per_case.push(err);
        if (err.is_nan() || err > tol) && self.failure.is_none() {
            self.failure = Some(what());
        }
    }

    pub(crate) fn error(&mut self, what: String) {
        self.errored = true;
        if self.failure.is_none() {
            self.failure = Some(what);
        }
    }

    pub(crate) fn row(
        mut self,
        function: &str,
        n: usize,
        tol: f64,
        metric: &'static str,
    ) -> CheckRow {
        self.per_case.sort_by(|a, b| a.total_cmp(b));
        let max = self.per_case.last().copied().unwrap_or(0.0);
        let median = self
            .per_case
            .get(self.per_case.len() / 2)
            .copied()
            .unwrap_or(0.0);
        CheckRow {
            function: function.to_string(),
            n,
            cases: self.per_case.len(),
            max_error: max,
            median_error: median,
            tolerance: tol,
            metric,
            passed: !self.errored && max <= tol && !self.per_case.is_empty(),
            failure: self.failure,
        }
    }
}

/// Worst `|a - b| / max(|b|, scale)` over `rows`, with its row.
pub(crate) fn relative(
    a: &[f64],
    b: &[f64],
    scales: &[f64],
    rows: std::ops::Range<usize>,
) -> (f64, usize) {
    rows.map(|i| ((a[i] - b[i]).abs() / b[i].abs().max(scales[i]), i))
        .fold(
            (0.0, 0),
            |acc, e| if e.0.is_nan() || e.0 > acc.0 { e } else { acc },
        )
}
