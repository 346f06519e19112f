//! A check that cannot catch a wrong answer is not a check: the generator is asked for
//! deliberately wrong variants (six O(1) faults and four subtle ones: a term off by 1e-6 of
//! itself, a chart factor off by 1e-4, a feed-forward term that vanishes at hover) and the simulator for an integrator that applies
//! the attitude increment in the wrong frame; each must
//! be rejected by the check that owns it (`Fault::owner`), not merely by some row, while the
//! correct trace evaluated the same way passes every check.

use quadcable_cli::faults::{detection, Seeded, FAULT_LINKS};
use quadcable_cli::subjects::Interpreted;
use quadcable_verify::checks::run_all;

const CASES: usize = 32;
const SEED: u64 = 20261214;

#[test]
fn the_correct_trace_passes_every_check() {
    for n in [1, FAULT_LINKS] {
        let rows = run_all(&Interpreted::new(n), CASES, SEED);
        for r in &rows {
            assert!(r.passed, "n = {n}: {} failed: {:?}", r.function, r.failure);
        }
    }
}

/// Each fault is evaluated on its own (a trace, then the checks up to its owner's row), on every
/// core; `quadcable verify --faults` prints every row that rejects each.
#[test]
fn every_seeded_fault_is_rejected_by_its_owner() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let faults = Seeded::all();
    let next = AtomicUsize::new(0);
    let workers = std::thread::available_parallelism().map_or(1, |k| k.get());
    let mut found: Vec<(usize, _)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers.min(faults.len()))
            .map(|_| {
                scope.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let k = next.fetch_add(1, Ordering::Relaxed);
                        let Some(&fault) = faults.get(k) else {
                            return done;
                        };
                        done.push((k, detection(fault, &fault.owner_rows(CASES, SEED))));
                    }
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("a fault's rows panicked"))
            .collect()
    });
    found.sort_by_key(|(k, _)| *k);
    assert_eq!(found.len(), faults.len());
    let mut escaped = Vec::new();
    for (_, d) in found {
        eprintln!(
            "{:<32} owner {:<22} margin {:?}, rejected by {:?}",
            d.fault, d.owner, d.margin, d.caught_by
        );
        if !d.caught_by_owner {
            escaped.push(d.fault);
        }
    }
    assert!(
        escaped.is_empty(),
        "escaped their owning check: {escaped:?}"
    );
}

/// The seeded fault of the `f32` emission (`wrong_f32_constant`) is rejected because of its
/// constant: the same module as the generator emits it, baked with the same parameters and run
/// through the same rows, passes every one.
#[test]
fn the_baked_f32_module_without_the_wrong_constant_passes() {
    use quadcable_cli::faults::f32_constant::{baked_rows, BakedF32, WRONG_CONSTANT};
    let (exact, wrong, count) = WRONG_CONSTANT;
    assert!(count >= 2 && exact != wrong, "{WRONG_CONSTANT:?}");
    for r in baked_rows(&BakedF32::Correct, CASES, SEED) {
        eprintln!(
            "baked f32 {:<24} max {:.2e} / tol {:.0e}",
            r.function, r.max_error, r.tolerance
        );
        assert!(r.passed, "{} failed: {:?}", r.function, r.failure);
    }
}
