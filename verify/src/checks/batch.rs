//! The batch entry points against the single-state forward dynamics of the same module, lane by
//! lane: the portable one bit for bit (the same operations in the same order), the AVX2 and
//! AVX-512 ones, which fuse multiply-adds, to rounding, and bit for bit like each other when the
//! CPU has both. A path the CPU lacks gets a skipped row ([`super::consistency::skipped_row`]).

use super::consistency::{bit_differences, row_name, skipped_row};
use super::row::{case_json, relative, CheckRow, Tally};
use super::subject::natural_scales;
use crate::model::{Input, Params, State};

/// A batch entry point of a module.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BatchPath {
    /// `BatchModel::forward_dynamics_batch`, for every target.
    Portable,
    /// `BatchModel::forward_dynamics_batch_avx2` (x86-64 with AVX2 and FMA).
    Avx2,
    /// `BatchModel::forward_dynamics_batch_avx512` (x86-64 with AVX-512F).
    Avx512,
}

impl BatchPath {
    /// Every path, in the order of the rows.
    pub const ALL: [BatchPath; 3] = [BatchPath::Portable, BatchPath::Avx2, BatchPath::Avx512];

    /// The entry point's name.
    pub fn function(self) -> &'static str {
        match self {
            BatchPath::Portable => "forward_dynamics_batch",
            BatchPath::Avx2 => "forward_dynamics_batch_avx2",
            BatchPath::Avx512 => "forward_dynamics_batch_avx512",
        }
    }
}

/// A compiled module's batch entry points and its single-state forward dynamics.
pub trait BatchSubject {
    /// Number of links.
    fn links(&self) -> usize;
    /// The module's scalar type, `"f64"` or `"f32"`.
    fn scalar(&self) -> &'static str;
    /// The unit roundoff scale of that type (`f64::EPSILON`, `f32::EPSILON`).
    fn epsilon(&self) -> f64;
    /// States per batch call (`LANES`).
    fn lanes(&self) -> usize;
    /// `None` when `path` can run here, else why not, shown as the row's metric
    /// (`"skipped: CPU lacks avx512f"`).
    fn unavailable(&self, path: BatchPath) -> Option<&'static str>;
    /// The module's single-state forward dynamics (`Model::forward_dynamics`), flattened as
    /// `[xdd, Omega_dot, omega_dot_i, qdd_i, T_i]`.
    fn single(&self, p: &Params, s: &State, u: &Input) -> Result<Vec<f64>, String>;
    /// `path` on `lanes()` states and inputs with the parameters `p`, into an output whose every
    /// field was NaN before the call: one flattened output per lane.
    fn batch(
        &self,
        path: BatchPath,
        p: &Params,
        states: &[State],
        inputs: &[Input],
    ) -> Result<Vec<Vec<f64>>, String>;
}

/// The fused paths' allowed error against the single state, in units of the scalar's epsilon
/// (relative on natural scales): `f64` `2e5 * 2.2e-16 = 4.4e-11`, `f32` `2e5 * 1.2e-7 = 2.4e-2`.
///
/// Fusing rounds each multiply-add once instead of twice, a difference of an ulp per operation,
/// which cancellation amplifies in the nearly folded states of [`super::sample_cases`] (a link
/// folding back on the one before: `qdd_i` is a difference of large accelerations). Measured with
/// the AVX2 path over 131072 states of every committed module (seed 11): median 1 to 21 epsilons,
/// 99th percentile 50 to 2500, 99.99th 220 to 1.4e4, worst 410 (`links1`) to 3.5e4 (`links8`,
/// 7.7e-12); `f32` (`links5_f32`) like `f64` in epsilons (worst 2.1e4, 2.5e-3). The worst over
/// 32768 states with seed 5 was 5.1e4 (`links8`). The bound is 4 times that: a wrong operation in
/// the fused body (a sign, a term, an operand) is an error of order 1, 10 orders of magnitude
/// above it in `f64`. `tests/tests/suite/batch.rs` prints the worst and the median of every
/// module over 2048 states.
pub const FUSED_BATCH_EPSILONS: f64 = 2e5;

/// The states of the batch calls: `cases` taken `lanes` at a time (the last batch completed from
/// the start), each batch with the parameters of its first case.
fn batches(
    cases: &[(Params, State, Input)],
    lanes: usize,
) -> Vec<(Params, Vec<State>, Vec<Input>)> {
    let count = cases.len().div_ceil(lanes.max(1));
    (0..count)
        .map(|b| {
            let lane = |l: usize| &cases[(b * lanes + l) % cases.len()];
            let p = lane(0).0.clone();
            let states = (0..lanes).map(|l| lane(l).1.clone()).collect();
            let inputs = (0..lanes).map(|l| lane(l).2).collect();
            (p, states, inputs)
        })
        .collect()
}

/// The rows of every batch path of `subject` on `cases` (taken `lanes()` at a time, each batch
/// with the parameters of its first case): the portable path bit for bit against the single
/// state (per state, the number of output entries whose bits differ; tolerance 0); each fused path
/// relative on natural scales within [`FUSED_BATCH_EPSILONS`] epsilons, and the AVX-512 path bit
/// for bit against the AVX2 path when both run. A path the CPU lacks gets a skipped row.
pub fn check_batch(subject: &dyn BatchSubject, cases: &[(Params, State, Input)]) -> Vec<CheckRow> {
    let n = subject.links();
    let scalar = subject.scalar();
    let fused_tol = FUSED_BATCH_EPSILONS * subject.epsilon();
    let runs: Vec<BatchPath> = BatchPath::ALL
        .into_iter()
        .filter(|&path| subject.unavailable(path).is_none())
        .collect();
    let mut tallies: Vec<Tally> = BatchPath::ALL.iter().map(|_| Tally::new()).collect();
    for (p, states, inputs) in batches(cases, subject.lanes()) {
        let scales = natural_scales(&p);
        let single: Vec<Result<Vec<f64>, String>> = states
            .iter()
            .zip(&inputs)
            .map(|(s, u)| subject.single(&p, s, u))
            .collect();
        let mut avx2: Option<Vec<Vec<f64>>> = None;
        for &path in &runs {
            let k = BatchPath::ALL.iter().position(|&q| q == path).unwrap_or(0);
            let tally = &mut tallies[k];
            let out = match subject.batch(path, &p, &states, &inputs) {
                Ok(out) if out.len() == states.len() => out,
                Ok(out) => {
                    tally.error(format!(
                        "{} lanes returned, {} expected",
                        out.len(),
                        states.len()
                    ));
                    continue;
                }
                Err(e) => {
                    tally.error(format!(
                        "subject failed: {e}; case {}",
                        case_json(&p, &states[0], &inputs[0])
                    ));
                    continue;
                }
            };
            for (l, (got, want)) in out.iter().zip(&single).enumerate() {
                let case = || case_json(&p, &states[l], &inputs[l]);
                let want = match want {
                    Ok(w) if w.len() == got.len() => w,
                    Ok(_) => {
                        tally.error(format!("lane {l}: single and batch differ in length"));
                        continue;
                    }
                    Err(e) => {
                        tally.error(format!("single state failed: {e}; case {}", case()));
                        continue;
                    }
                };
                if path == BatchPath::Portable {
                    let diff = bit_differences(got, want);
                    tally.record(diff.len() as f64, 0.0, || {
                        let r = diff[0];
                        format!(
                            "lane {l}: {} output entries differ in bits, first row {r}: {:e} vs single {:e}; case {}",
                            diff.len(),
                            got[r],
                            want[r],
                            case()
                        )
                    });
                    continue;
                }
                let (err, r) = relative(got, want, &scales, 0..got.len());
                tally.record(err, fused_tol, || {
                    format!(
                        "lane {l}, row {r}: {:e} vs single {:e}; case {}",
                        got[r],
                        want[r],
                        case()
                    )
                });
                if path == BatchPath::Avx512 {
                    if let Some(a) = avx2.as_ref().and_then(|a| a.get(l)) {
                        let diff = bit_differences(got, a);
                        if let Some(&r) = diff.first() {
                            tally.error(format!(
                                "lane {l}: {} entries differ in bits from forward_dynamics_batch_avx2, first row {r}: {:e} vs {:e}; case {}",
                                diff.len(),
                                got[r],
                                a[r],
                                case()
                            ));
                        }
                    }
                }
            }
            if path == BatchPath::Avx2 {
                avx2 = Some(out);
            }
        }
    }
    BatchPath::ALL
        .into_iter()
        .zip(tallies)
        .map(|(path, tally)| {
            let function = row_name(path.function(), scalar);
            let tol = if path == BatchPath::Portable {
                0.0
            } else {
                fused_tol
            };
            match subject.unavailable(path) {
                Some(reason) => skipped_row(function, n, tol, reason),
                None if path == BatchPath::Portable => tally.row(
                    &function,
                    n,
                    tol,
                    "entries per state not bit-equal to forward_dynamics",
                ),
                None => tally.row(
                    &function,
                    n,
                    tol,
                    "|batch - single| / max(|single|, natural scale); avx512 = avx2 in bits",
                ),
            }
        })
        .collect()
}
