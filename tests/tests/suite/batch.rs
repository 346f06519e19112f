//! The batch (structure-of-arrays) entry points compute lane by lane what the single-state
//! function computes: the portable one bit for bit (the same operations in the same order), the
//! AVX2 and AVX-512 ones with fused multiply-adds, bit for bit like each other and to rounding
//! like the single state. The rows of `quadcable verify` that check this accept every committed
//! module and reject a lane one ulp off, a fused result outside the bound, an AVX-512 result that
//! differs from the AVX2 one in a bit, and show a path the CPU lacks as skipped.

use std::cell::Cell;

use proptest::strategy::{Strategy, ValueTree};
use proptest::test_runner::TestRunner;
use quadcable_cli::subjects::batch::{self, links5 as helpers};
use quadcable_cli::subjects::GeneratedBatch;
use quadcable_generated::links5 as m;
use quadcable_verify::checks::{
    check_batch, is_skipped, natural_scales, sample_cases, BatchPath, BatchSubject, CheckRow,
    FUSED_BATCH_EPSILONS,
};
use quadcable_verify::{strategies, Input, Params, State};

fn to_state(s: &quadcable_verify::State) -> m::State {
    quadcable_cli::generated_state!(links5, f64, s)
}

/// Whether `a` is `b` to within `1e-11` of the largest entry of `b`.
fn close(a: &[f64], b: &[f64]) -> bool {
    let scale = b.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-11 * scale)
}

#[test]
fn batch_lanes_equal_single_state_results() {
    let mut runner = TestRunner::deterministic();
    let p = m::Params {
        m: 0.5,
        j: [[0.00557, 0.0, 0.0], [0.0, 0.00557, 0.0], [0.0, 0.0, 0.0105]],
        g: 9.81,
        mi: [0.1; 5],
        li: [0.1; 5],
    };
    let model = m::Model::new(&p).expect("valid");
    let batch_model = model.batch();
    let mut rounded_apart = false;
    for _ in 0..64 {
        let states: [m::State; m::LANES] = core::array::from_fn(|_| {
            to_state(
                &strategies::state(5)
                    .new_tree(&mut runner)
                    .expect("strategy")
                    .current(),
            )
        });
        let inputs: [m::Input; m::LANES] = core::array::from_fn(|l| m::Input {
            f: 5.0 + l as f64,
            moment: [0.01 * l as f64, -0.02, 0.003],
        });
        let (sb, ib) = (
            m::StateBatch::from_states(&states),
            m::InputBatch::from_inputs(&inputs),
        );
        // Every output field starts NaN (`helpers::unwritten`), so a field the batch forgets to
        // write fails the bitwise comparison.
        let portable =
            helpers::run(BatchPath::Portable, &batch_model, &sb, &ib).expect("portable path");
        let fused: Vec<(&str, [m::Accel; m::LANES])> = [BatchPath::Avx2, BatchPath::Avx512]
            .into_iter()
            .filter_map(|path| {
                helpers::run(path, &batch_model, &sb, &ib).map(|out| (path.function(), out))
            })
            .collect();
        let bits = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
        for l in 0..m::LANES {
            let single = model.forward_dynamics(&states[l], &inputs[l]).to_array();
            assert!(bits(&single, &portable[l].to_array()), "portable lane {l}");
            for (name, batch) in &fused {
                let b = batch[l].to_array();
                assert!(close(&b, &single), "{name} lane {l}");
                rounded_apart |= !bits(&b, &single);
            }
            if let [(_, a), (_, b)] = &fused[..] {
                assert!(
                    bits(&a[l].to_array(), &b[l].to_array()),
                    "avx2, avx512 lane {l}"
                );
            }
        }
    }
    // The fused entry points really fuse: somewhere over 512 states a last bit differs.
    if batch::unavailable(BatchPath::Avx2).is_none() {
        assert!(
            rounded_apart,
            "the AVX2 batch gave the unfused bits everywhere"
        );
    }
}

#[test]
fn a_path_is_unavailable_exactly_when_the_cpu_lacks_its_features() {
    assert_eq!(batch::unavailable(BatchPath::Portable), None);
    #[cfg(target_arch = "x86_64")]
    {
        let avx2 = std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma");
        assert_eq!(batch::unavailable(BatchPath::Avx2).is_none(), avx2);
        let avx512 = std::is_x86_feature_detected!("avx512f");
        assert_eq!(batch::unavailable(BatchPath::Avx512).is_none(), avx512);
        if !avx512 {
            assert_eq!(
                batch::unavailable(BatchPath::Avx512),
                Some("skipped: CPU lacks avx512f")
            );
        }
    }
}

/// The rows of every committed module on many cases: each path the CPU has passes, the others
/// are skipped rows; prints the fused paths' worst error in epsilons (the measurement behind
/// `FUSED_BATCH_EPSILONS`).
#[test]
fn batch_rows_accept_every_committed_module() {
    for module in GeneratedBatch::all() {
        let cases = sample_cases(module.links(), 2048, 5);
        for (path, row) in BatchPath::ALL.into_iter().zip(check_batch(module, &cases)) {
            match batch::unavailable(path) {
                Some(reason) => {
                    assert!(is_skipped(&row), "{}: {row:?}", module.name());
                    assert_eq!(row.metric, reason);
                }
                None => {
                    assert!(
                        row.passed && row.cases == cases.len(),
                        "{} {}: {:?}",
                        module.name(),
                        row.function,
                        row.failure
                    );
                    eprintln!(
                        "{} {}: max {:.3e} ({:.1} epsilons), median {:.3e} over {} states",
                        module.name(),
                        row.function,
                        row.max_error,
                        row.max_error / module.epsilon(),
                        row.median_error,
                        row.cases
                    );
                }
            }
        }
    }
}

/// The `links5` batch subject with every path available, served from the portable path (bit for
/// bit the single state) and then made wrong on purpose: `avx2_off` relative (natural scale)
/// added to one entry of one lane of the AVX2 result, `avx512_ulps` ulps added to the same entry
/// of the AVX-512 result (which starts as the AVX2 one), `portable_ulps` to the portable one.
struct Wrong {
    portable_ulps: u64,
    avx2_off: f64,
    avx512_ulps: u64,
    /// Reported unavailable (its row must be skipped, and the path never called).
    missing: Option<BatchPath>,
    called_missing: Cell<bool>,
}

const LANE: usize = 3;
const ENTRY: usize = 40;

impl Wrong {
    fn new() -> Wrong {
        Wrong {
            portable_ulps: 0,
            avx2_off: 0.0,
            avx512_ulps: 0,
            missing: None,
            called_missing: Cell::new(false),
        }
    }
    fn inner() -> GeneratedBatch {
        GeneratedBatch::find(5, "f64").expect("links5")
    }
}

fn ulps(x: f64, k: u64) -> f64 {
    f64::from_bits(x.to_bits() + k)
}

impl BatchSubject for Wrong {
    fn links(&self) -> usize {
        5
    }
    fn scalar(&self) -> &'static str {
        "f64"
    }
    fn epsilon(&self) -> f64 {
        f64::EPSILON
    }
    fn lanes(&self) -> usize {
        m::LANES
    }
    fn unavailable(&self, path: BatchPath) -> Option<&'static str> {
        (self.missing == Some(path)).then_some("skipped: CPU lacks avx512f")
    }
    fn single(&self, p: &Params, s: &State, u: &Input) -> Result<Vec<f64>, String> {
        Self::inner().single(p, s, u)
    }
    fn batch(
        &self,
        path: BatchPath,
        p: &Params,
        states: &[State],
        inputs: &[Input],
    ) -> Result<Vec<Vec<f64>>, String> {
        if self.missing == Some(path) {
            self.called_missing.set(true);
        }
        let mut out = Self::inner().batch(BatchPath::Portable, p, states, inputs)?;
        let scale = natural_scales(p)[ENTRY];
        let v = &mut out[LANE][ENTRY];
        match path {
            BatchPath::Portable => *v = ulps(*v, self.portable_ulps),
            BatchPath::Avx2 => *v += self.avx2_off * v.abs().max(scale),
            BatchPath::Avx512 => {
                *v += self.avx2_off * v.abs().max(scale);
                *v = ulps(*v, self.avx512_ulps);
            }
        }
        Ok(out)
    }
}

fn rows(subject: &Wrong) -> Vec<CheckRow> {
    check_batch(subject, &sample_cases(5, 64, 9))
}

#[test]
fn a_faithful_wrapper_passes_every_row() {
    for row in rows(&Wrong::new()) {
        assert!(row.passed && row.cases == 64, "{row:?}");
    }
}

#[test]
fn the_portable_row_rejects_one_lane_one_ulp_off() {
    let r = rows(&Wrong {
        portable_ulps: 1,
        ..Wrong::new()
    });
    assert!(!r[0].passed);
    assert_eq!(r[0].max_error, 1.0, "one entry of one lane");
    let failure = r[0].failure.as_deref().expect("a failure");
    assert!(failure.contains(&format!("lane {LANE}")), "{failure}");
    assert!(failure.contains(&format!("row {ENTRY}")), "{failure}");
    assert!(r[1].passed && r[2].passed);
}

#[test]
fn the_fused_rows_reject_an_error_just_outside_their_bound() {
    let tol = FUSED_BATCH_EPSILONS * f64::EPSILON;
    let r = rows(&Wrong {
        avx2_off: 1.5 * tol,
        ..Wrong::new()
    });
    assert!(r[0].passed);
    for row in &r[1..] {
        assert!(!row.passed, "{} accepted 1.5 times its bound", row.function);
        assert!(row.max_error > tol && row.max_error < 2.0 * tol);
    }
    // Half the bound passes: the bound is where it says.
    let r = rows(&Wrong {
        avx2_off: 0.5 * tol,
        ..Wrong::new()
    });
    assert!(r.iter().all(|row| row.passed), "{r:?}");
}

#[test]
fn the_avx512_row_rejects_a_bit_apart_from_avx2() {
    let r = rows(&Wrong {
        avx512_ulps: 1,
        ..Wrong::new()
    });
    assert!(r[0].passed && r[1].passed);
    assert!(!r[2].passed);
    let failure = r[2].failure.as_deref().expect("a failure");
    assert!(
        failure.contains("differ in bits from forward_dynamics_batch_avx2"),
        "{failure}"
    );
}

#[test]
fn a_path_the_cpu_lacks_is_a_skipped_row_and_is_not_called() {
    let wrong = Wrong {
        missing: Some(BatchPath::Avx512),
        ..Wrong::new()
    };
    let r = rows(&wrong);
    assert!(!wrong.called_missing.get());
    assert!(is_skipped(&r[2]));
    assert_eq!(
        (r[2].cases, r[2].metric, r[2].failure.as_deref()),
        (0, "skipped: CPU lacks avx512f", None)
    );
    assert_eq!(r[2].function, "forward_dynamics_batch_avx512");
    assert!(r[0].passed && r[1].passed && !is_skipped(&r[0]) && !is_skipped(&r[1]));
}

#[test]
fn halves_read_and_write_their_own_lanes() {
    let lanes = m::Lanes(core::array::from_fn(|l| l as f64));
    assert_eq!(m::LANES, 2 * m::HALF);
    assert_eq!(lanes.half::<0>().0[..], lanes.0[..m::HALF]);
    assert_eq!(lanes.half::<1>().0[..], lanes.0[m::HALF..]);
    let mut swapped = lanes;
    swapped.set_half::<0>(lanes.half::<1>());
    swapped.set_half::<1>(lanes.half::<0>());
    assert_eq!(swapped.0[..m::HALF], lanes.0[m::HALF..]);
    assert_eq!(swapped.0[m::HALF..], lanes.0[..m::HALF]);
}

#[test]
fn packing_round_trips() {
    let mut runner = TestRunner::deterministic();
    let states: [m::State; m::LANES] = core::array::from_fn(|_| {
        to_state(
            &strategies::state(5)
                .new_tree(&mut runner)
                .expect("strategy")
                .current(),
        )
    });
    let inputs: [m::Input; m::LANES] = core::array::from_fn(|l| m::Input {
        f: l as f64,
        moment: [1.0 + l as f64, 2.0, 3.0],
    });
    assert_eq!(m::StateBatch::from_states(&states).to_states(), states);
    assert_eq!(m::InputBatch::from_inputs(&inputs).to_inputs(), inputs);
    // Distinct values in every lane and field.
    let accels: [m::Accel; m::LANES] = core::array::from_fn(|l| {
        let v = |k: usize| (100 * l + k) as f64;
        let v3 = |k: usize| [v(k), v(k + 1), v(k + 2)];
        m::Accel {
            xdd: v3(0),
            omega_dot_body: v3(3),
            omega_dot: core::array::from_fn(|i| v3(6 + 3 * i)),
            qdd: core::array::from_fn(|i| v3(6 + 3 * m::LINKS + 3 * i)),
            tension: core::array::from_fn(|i| v(6 + 6 * m::LINKS + i)),
        }
    });
    assert_eq!(m::AccelBatch::from_accels(&accels).to_accels(), accels);
}
