//! The tests of `checks::jacobians` (`verify/src/checks/jacobians.rs`), through its public API.

use quadcable_verify::case::slice::slice_out;
use quadcable_verify::checks::jacobians::*;
use quadcable_verify::checks::subject::{natural_scales, Subject};
use quadcable_verify::checks::subject::{near_folded_cases, sample_cases};
use quadcable_verify::dense;
use quadcable_verify::hp;
use quadcable_verify::model::{Input, Params, State};

/// A row-major copy of `m`.
fn row_major(m: &nalgebra::DMatrix<f64>) -> Vec<f64> {
    (0..m.nrows())
        .flat_map(|r| (0..m.ncols()).map(move |c| m[(r, c)]))
        .collect()
}

/// The entry of the state Jacobian `gen` (`|entry| >= 1e-2` of its row scale) where
/// [`check_jacobians`] leaves the most room relative to the entry, if an error of `rel` of
/// the entry fits in that room.
fn loosest_entry(
    p: &Params,
    s: &State,
    u: &Input,
    gen: &[f64],
    rel: f64,
) -> Option<(usize, usize)> {
    let (num, _) = dense_differences(p, s, u).ok()?;
    let scales = natural_scales(p);
    let cols = num.value.ncols();
    let mut best: Option<(f64, usize, usize)> = None;
    for r in 0..num.value.nrows() {
        for c in 0..cols {
            let g = gen[r * cols + c];
            if g.abs() < 1e-2 * scales[r] {
                continue;
            }
            let room = allowed(&num, r, c, scales[r], 1e-9) - (g - num.value[(r, c)]).abs();
            if best.is_none_or(|b| room / g.abs() > b.0) {
                best = Some((room / g.abs(), r, c));
            }
        }
    }
    best.filter(|b| b.0 >= rel).map(|b| (b.1, b.2))
}

/// Jacobians of the double-double reference rounded to f64; with `bump`, at each case where
/// it fits in [`check_jacobians`]'s room, the loosest entry ([`loosest_entry`]) scaled by
/// `1 + bump`.
struct Reference {
    n: usize,
    bump: Option<f64>,
}

impl Subject for Reference {
    fn links(&self) -> usize {
        self.n
    }
    fn accel(&self, p: &Params, s: &State, u: &Input) -> Result<Vec<f64>, String> {
        dense::forward_dynamics(p, s, u)
            .map(|a| slice_out(&a))
            .map_err(|e| e.to_string())
    }
    fn jacobians(&self, p: &Params, s: &State, u: &Input) -> Result<(Vec<f64>, Vec<f64>), String> {
        let (js, ju) = hp::jacobians(p, s, u).map_err(|e| e.to_string())?;
        let (mut gs, gu) = (row_major(&js.value), row_major(&ju.value));
        if let Some(rel) = self.bump {
            if let Some((r, c)) = loosest_entry(p, s, u, &gs, rel) {
                gs[r * js.value.ncols() + c] *= 1.0 + rel;
            }
        }
        Ok((gs, gu))
    }
    fn linearize(&self, _: &Params, _: &State, _: &Input) -> Result<(Vec<f64>, Vec<f64>), String> {
        Err("no linearization in this test".to_string())
    }
}

/// The double-double Jacobians pass the f64 row (an independent formulation, the dense
/// eq. (ELwm), through the f64 chart) at generic and near-folded states: same chart, same
/// layout, within the f64 differences' own estimate.
#[test]
fn the_double_double_reference_passes_the_dense_row() {
    for n in [1, 2, 3, 5] {
        let exact = Reference { n, bump: None };
        for cases in [sample_cases(n, 8, 3), near_folded_cases(n, 8, 3)] {
            let row = check_jacobians(&exact, &cases);
            assert!(row.passed, "n = {n}: {row:?}");
            // And it is its own reference to the last bit.
            let own = check_jacobians_near_folded(&exact, &cases);
            assert!(own.passed && own.max_error == 0.0, "n = {n}: {own:?}");
        }
    }
}

/// An error of 1e-6 of one Jacobian entry, put where the f64 row's estimate leaves the most
/// room at nearly folded states, passes that row and is rejected by the near-folded row.
#[test]
fn a_1e_6_error_hidden_in_the_old_slack_is_rejected_near_folds() {
    let n = 8;
    let cases = near_folded_cases(n, 16, 1);
    let hidden = Reference {
        n,
        bump: Some(1e-6),
    };
    let bumped = cases
        .iter()
        .filter(|(p, s, u)| {
            let (js, _) = hp::jacobians(p, s, u).expect("double-double Jacobians");
            loosest_entry(p, s, u, &row_major(&js.value), 1e-6).is_some()
        })
        .count();
    let old = check_jacobians(&hidden, &cases);
    let new = check_jacobians_near_folded(&hidden, &cases);
    eprintln!(
        "{bumped} of {} cases carry the error; old row {:.3e} (tol 1), near-folded row {:.3e} \
         (tol {NEAR_FOLDED_JACOBIAN_TOL:e})",
        cases.len(),
        old.max_error,
        new.max_error
    );
    assert!(bumped >= 4, "only {bumped} cases leave room for the error");
    assert!(old.passed, "{old:?}");
    assert!(!new.passed, "{new:?}");
    assert!(new.max_error >= 10.0 * NEAR_FOLDED_JACOBIAN_TOL, "{new:?}");
}
