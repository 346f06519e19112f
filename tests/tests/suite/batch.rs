//! The batch (structure-of-arrays) entry points compute lane by lane what the single-state
//! function computes: the portable one bit for bit (the same operations in the same order), the
//! AVX2 and AVX-512 ones with fused multiply-adds, bit for bit like each other and to rounding
//! like the single state.

use proptest::strategy::{Strategy, ValueTree};
use proptest::test_runner::TestRunner;
use quadcable_generated::links5 as m;
use quadcable_verify::strategies;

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
    // Every field NaN, so a field the batch forgets to write fails the bitwise comparison.
    let nan = m::Lanes::splat(f64::NAN);
    let unwritten = m::AccelBatch {
        xdd: [nan; 3],
        big_omega_dot: [nan; 3],
        omega_dot: [[nan; 3]; m::LINKS],
        qdd: [[nan; 3]; m::LINKS],
        tension: [nan; m::LINKS],
    };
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
        let mut portable = unwritten;
        batch_model.forward_dynamics_batch(&sb, &ib, &mut portable);
        let mut fused = Vec::new();
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            let mut avx2 = unwritten;
            // SAFETY: the CPU has AVX2 and FMA.
            unsafe { batch_model.forward_dynamics_batch_avx2(&sb, &ib, &mut avx2) };
            fused.push(("avx2", avx2.to_accels()));
        }
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx512f") {
            let mut avx512 = unwritten;
            // SAFETY: the CPU has AVX-512F.
            unsafe { batch_model.forward_dynamics_batch_avx512(&sb, &ib, &mut avx512) };
            fused.push(("avx512", avx512.to_accels()));
        }
        let bits = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
        let portable = portable.to_accels();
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
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
        assert!(
            rounded_apart,
            "the AVX2 batch gave the unfused bits everywhere"
        );
    }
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
            big_omega_dot: v3(3),
            omega_dot: core::array::from_fn(|i| v3(6 + 3 * i)),
            qdd: core::array::from_fn(|i| v3(6 + 3 * m::LINKS + 3 * i)),
            tension: core::array::from_fn(|i| v(6 + 6 * m::LINKS + i)),
        }
    });
    assert_eq!(m::AccelBatch::from_accels(&accels).to_accels(), accels);
}
