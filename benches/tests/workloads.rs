//! Checks of the benchmark workloads (never of timings): the ring is on the manifold and
//! deterministic, the batch packing matches the single-state calls, and the finite-difference
//! baseline computes the same Jacobian as the generated code. Being an integration test, it also
//! makes `cargo test` build the `quadcable-probe` binary, which the CI gate then reuses.

use nalgebra::Matrix3;
use quadcable_bench::{baked5, links1, links5, links8, Ring, RING};

#[test]
fn ring_states_are_on_the_manifold() {
    for n in [1, 5] {
        let ring = Ring::new(n);
        assert_eq!(ring.states.len(), RING);
        assert_eq!(ring.inputs.len(), RING);
        for s in &ring.states {
            let rtr = s.r.transpose() * s.r;
            assert!((rtr - Matrix3::identity()).norm() < 1e-12);
            for (q, w) in s.q.iter().zip(&s.omega) {
                assert!((q.norm() - 1.0).abs() < 1e-12);
                assert!(q.dot(w).abs() < 1e-9 * w.norm().max(1.0));
            }
        }
    }
}

#[test]
fn the_ring_is_deterministic() {
    assert_eq!(Ring::new(3).states, Ring::new(3).states);
}

/// The finite-difference baseline computes the same Jacobian as the generated code (to the
/// accuracy of one central difference), so the benchmark compares equal work.
#[test]
fn finite_differences_match_the_generated_jacobians() {
    let w = links5::Workload::new();
    let mut exact = Box::new(links5::g::Jacobians::ZERO);
    let mut fd = Box::new(links5::g::Jacobians::ZERO);
    for i in (0..RING).step_by(16) {
        let (s, u) = (&w.states[i], &w.inputs[i]);
        w.model.jacobians(s, u, &mut exact);
        links5::fd_jacobians(&w.model, s, u, &mut fd);
        let scale = exact
            .state
            .iter()
            .flatten()
            .fold(1.0f64, |m, v| m.max(v.abs()));
        let pairs = exact
            .state
            .iter()
            .flatten()
            .zip(fd.state.iter().flatten())
            .chain(exact.input.iter().flatten().zip(fd.input.iter().flatten()));
        for (a, b) in pairs {
            assert!(
                (a - b).abs() <= 1e-5 * scale,
                "state {i}: generated {a}, central difference {b} (scale {scale})"
            );
        }
    }
}

/// Whether `a` is `b` to within `1e-11` of the largest entry of `b` (the fused batch entry points
/// round each multiply-add once).
fn close(a: &[f64], b: &[f64]) -> bool {
    let scale = b.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-11 * scale)
}

/// On three batches of the ring, the portable batch entry point of `$m` gives the single-state
/// bits; the fused (AVX2, AVX-512) ones agree with each other bit for bit and with the single
/// state to rounding.
macro_rules! check_batches {
    ($m:ident) => {{
        let w = $m::Workload::new();
        let lanes = $m::g::LANES;
        for j in [0, 1, RING / lanes - 1] {
            let mut portable = $m::g::AccelBatch::ZERO;
            w.forward_dynamics_batch(j, &mut portable);
            let mut fused = Vec::new();
            #[cfg(target_arch = "x86_64")]
            {
                let mut out = $m::g::AccelBatch::ZERO;
                if w.forward_dynamics_batch_avx2(j, &mut out) {
                    fused.push(("avx2", out));
                }
                let mut out = $m::g::AccelBatch::ZERO;
                if w.forward_dynamics_batch_avx512(j, &mut out) {
                    fused.push(("avx512", out));
                }
            }
            if let [(_, a), (_, b)] = &fused[..] {
                assert!(a == b, "n = {}: avx2 and avx512 differ", $m::g::LINKS);
            }
            let n = $m::g::LINKS;
            for (l, a) in portable.to_accels().iter().enumerate() {
                let single = w.forward_dynamics(j * lanes + l).to_array();
                let same = a
                    .to_array()
                    .iter()
                    .zip(single.iter())
                    .all(|(x, y)| x.to_bits() == y.to_bits());
                assert!(same, "n = {n}, portable, batch {j}, lane {l}");
                for (name, out) in &fused {
                    let a = out.to_accels()[l].to_array();
                    assert!(close(&a, &single), "n = {n}, {name}, batch {j}, lane {l}");
                }
            }
        }
    }};
}

#[test]
fn the_batch_workload_matches_the_single_state_one() {
    check_batches!(links1);
    check_batches!(links5);
    check_batches!(links8);
    #[cfg(feature = "large-n")]
    {
        use quadcable_bench::{links16, links32, links50, links64};
        check_batches!(links16);
        check_batches!(links32);
        check_batches!(links50);
        check_batches!(links64);
    }
}

/// The baked module computes what the run-time-parameter module computes (the baked constants
/// are folded at generation time, so agreement is to rounding, not bitwise).
#[test]
fn the_baked_module_matches_the_runtime_one() {
    let (w, b) = (links5::Workload::new(), baked5::Workload::new());
    let mut jw = Box::new(links5::g::Jacobians::ZERO);
    let mut jb = Box::new(baked5::g::Jacobians::ZERO);
    for i in (0..RING).step_by(8) {
        let (x, y) = (
            w.forward_dynamics(i).to_array(),
            b.forward_dynamics(i).to_array(),
        );
        let scale = x.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        for (p, q) in x.iter().zip(&y) {
            assert!((p - q).abs() <= 1e-12 * scale, "state {i}: {p} vs {q}");
        }
        w.model.jacobians(&w.states[i], &w.inputs[i], &mut jw);
        b.model.jacobians(&b.states[i], &b.inputs[i], &mut jb);
        let pairs = jw.state.iter().flatten().zip(jb.state.iter().flatten());
        let scale = jw
            .state
            .iter()
            .flatten()
            .fold(1.0f64, |m, v| m.max(v.abs()));
        for (p, q) in pairs {
            assert!((p - q).abs() <= 1e-12 * scale, "state {i}: {p} vs {q}");
        }
    }
}
