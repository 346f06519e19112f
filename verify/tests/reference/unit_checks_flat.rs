//! The tests of `checks::flat` (`verify/src/checks/flat.rs`), through its public API.

use quadcable_verify::checks::flat::*;
use quadcable_verify::checks::subject::FlatSubject;
use quadcable_verify::flat::{flat_map_len, offsets};
use quadcable_verify::model::{Params, State};

/// The independent map with one output perturbed.
struct Off<F: Fn(&Params, &mut Vec<f64>)> {
    n: usize,
    perturb: F,
}

impl<F: Fn(&Params, &mut Vec<f64>)> FlatSubject for Off<F> {
    fn links(&self) -> usize {
        self.n
    }
    fn flat_map(&self, p: &Params, payload: &[f64], b1d: &[f64]) -> Result<Vec<f64>, String> {
        let mut out = Independent { n: self.n }.flat_map(p, payload, b1d)?;
        (self.perturb)(p, &mut out);
        Ok(out)
    }
    fn track(
        &self,
        p: &Params,
        g: &quadcable_verify::linear::feedback::Gains,
        a: &quadcable_verify::linear::feedback::AttitudeGains,
        r: &[f64],
        s: &State,
    ) -> Result<quadcable_verify::checks::control::ControlOutput, String> {
        Independent { n: self.n }.track(p, g, a, r, s)
    }
}

#[test]
fn the_independent_map_passes_and_perturbations_fail() {
    for n in [1, 3] {
        let cases = flat_cases(n, 16, 3);
        assert_eq!(cases.len(), 16);
        let subject = Independent { n };
        for row in [
            check_flat_map(&subject, &cases),
            check_flat_residual(&subject, &cases),
            check_flat_rates(&subject, &cases),
        ] {
            eprintln!(
                "{} n {n}: {:e} / {:e}",
                row.function, row.max_error, row.tolerance
            );
            assert!(row.passed, "{row:?}");
        }
        // A moment off by 1e-6 of the largest principal moment: residual and rates see it.
        let off = Off {
            n,
            perturb: |p: &Params, out: &mut Vec<f64>| {
                out[offsets::moment(p.links())] += 1e-6 * p.j.symmetric_eigenvalues().max()
            },
        };
        let rates = check_flat_residual(&off, &cases);
        assert!(!rates.passed, "{rates:?}");
        // A tension off by 1e-8: the residual sees it.
        let off = Off {
            n,
            perturb: |p: &Params, out: &mut Vec<f64>| {
                out[offsets::tension(p.links())] *= 1.0 + 1e-8
            },
        };
        assert!(!check_flat_residual(&off, &cases).passed);
        // A reference jet off by 1e-7: the rates see it.
        let off = Off {
            n,
            perturb: |p: &Params, out: &mut Vec<f64>| {
                out[offsets::reference(p.links()) + 7] += 1e-7 * p.g
            },
        };
        assert!(!check_flat_rates(&off, &cases).passed);
    }
}

#[test]
fn the_round_trip_follows_the_trajectory() {
    // A case of few steps (2631 at the first level).
    let cases = flat_cases(1, 1, 25);
    let row = check_flat_round_trip(&Independent { n: 1 }, &cases, 5.0);
    eprintln!("{row:?}");
    assert!(row.passed, "{row:?}");
    // A thrust 1e-9 too large drifts the payload by about 1e-9 g t^2 / 2 / ... beyond 1e-9 m.
    let off = Off {
        n: 1,
        perturb: |_: &Params, out: &mut Vec<f64>| out[offsets::thrust(1)] *= 1.0 + 1e-9,
    };
    let row = check_flat_round_trip(&off, &cases, 5.0);
    eprintln!("{row:?}");
    assert!(!row.passed, "{row:?}");
}

#[test]
fn entry_names_cover_the_layout() {
    let n = 2;
    assert_eq!(entry_name(n, 0), "status");
    assert_eq!(entry_name(n, 1), "x[0]");
    assert_eq!(entry_name(n, offsets::thrust(n)), "f");
    assert_eq!(entry_name(n, offsets::tension(n) + 1), "T_2");
    assert_eq!(entry_name(n, offsets::reference(n) + 13), "ref q_1^(0)[1]");
    assert_eq!(entry_name(n, flat_map_len(n) - 1), "ref b1d^(2)[2]");
}
