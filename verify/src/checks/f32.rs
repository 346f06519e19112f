//! Single precision against the reference at flight states.

use proptest::strategy::{Strategy, ValueTree};
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

use super::row::{case_json, relative, CheckRow, Tally};
use super::subject::{natural_scales, Subject};
use crate::case::flat::flat_out;
use crate::dense;
use crate::strategies;

/// Relative error (natural scales) allowed for single-precision forward dynamics at flight states.
pub const F32_FLIGHT_TOL: f64 = 5e-5;

/// Error distribution of a single-precision subject's forward dynamics against the reference at
/// flight states ([`strategies::flight_case`]): one row with max and median, tolerance
/// [`F32_FLIGHT_TOL`], and the 99th percentile in the metric text.
pub fn check_f32_flight(subject: &dyn Subject, cases: usize, seed: u64) -> CheckRow {
    let n = subject.links();
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let mut runner = TestRunner::new_with_rng(
        Config::default(),
        TestRng::from_seed(RngAlgorithm::ChaCha, &bytes),
    );
    let strategy = strategies::flight_case(n);
    let mut tally = Tally::new();
    for _ in 0..cases {
        let Ok(tree) = strategy.new_tree(&mut runner) else {
            break;
        };
        let (p, s, u) = tree.current();
        let reference = match dense::forward_dynamics(&p, &s, &u) {
            Ok(a) => flat_out(&a),
            Err(e) => {
                tally.error(format!("reference failed: {e}"));
                continue;
            }
        };
        match subject.accel(&p, &s, &u) {
            Ok(got) if got.len() == reference.len() => {
                let scales = natural_scales(&p);
                let (err, row) = relative(&got, &reference, &scales, 0..got.len());
                tally.record(err, F32_FLIGHT_TOL, || {
                    format!(
                        "row {row}: {} vs {}; case {}",
                        got[row],
                        reference[row],
                        case_json(&p, &s, &u)
                    )
                });
            }
            Ok(_) => tally.error("wrong number of outputs".to_string()),
            Err(e) => tally.error(e),
        }
    }
    tally.row(
        "forward_dynamics (f32)",
        n,
        F32_FLIGHT_TOL,
        "|gen - ref| / max(|ref|, natural scale), flight states",
    )
}
