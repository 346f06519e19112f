//! The tests of `checks::floors` (`verify/src/checks/floors.rs`), through its public API.

use nalgebra::Vector3;
use quadcable_verify::checks::control::ControlOutput;
use quadcable_verify::checks::flat::Independent;
use quadcable_verify::checks::floors::*;
use quadcable_verify::checks::subject::FlatSubject;
use quadcable_verify::linear::feedback::{AttitudeGains, Gains};
use quadcable_verify::model::Params;

/// The independent map has the floors of the contract; a subject whose heading floor is
/// absolute (`|b3 x b1d| < 1e-6`, the controllers' before) is rejected at the scales 1e-3 and
/// 1e3 of `b1d`.
#[test]
fn the_independent_map_passes_and_an_absolute_heading_floor_fails() {
    for n in [1, 2, 3, 5] {
        let params: Vec<Params> = floor_cases(n, 7).into_iter().map(|c| c.0).collect();
        let row = check_flat_floors(&Independent { n }, &params);
        assert!(row.passed && row.cases == 10 * params.len(), "{row:?}");
    }
    struct Absolute;
    impl FlatSubject for Absolute {
        fn links(&self) -> usize {
            2
        }
        fn flat_map(&self, p: &Params, payload: &[f64], b1d: &[f64]) -> Result<Vec<f64>, String> {
            let mut out = Independent { n: 2 }.flat_map(p, payload, b1d)?;
            let b = Vector3::new(b1d[0], b1d[1], b1d[2]);
            let b3 = Vector3::z();
            // Hovering cases only: b3 = e3.
            if payload[6..].iter().all(|v| *v == 0.0) {
                let ok = b3.cross(&b).norm() >= FLOOR;
                out[0] = if ok { 0.0 } else { 2.0 };
            }
            Ok(out)
        }
        fn track(
            &self,
            _: &Params,
            _: &Gains,
            _: &AttitudeGains,
            _: &[f64],
            _: &quadcable_verify::model::State,
        ) -> Result<ControlOutput, String> {
            Err("none".into())
        }
    }
    let params: Vec<Params> = floor_cases(2, 7).into_iter().map(|c| c.0).collect();
    let row = check_flat_floors(&Absolute, &params);
    assert!(!row.passed && row.max_error == 1.0, "{row:?}");
}
