//! A check that cannot catch a wrong answer is not a check: the generator is asked for
//! deliberately wrong variants, and the verification suite must reject every one of them, while
//! accepting the correct trace evaluated the same way.

use quadcable_cli::subjects::Interpreted;
use quadcable_codegen::Fault;
use quadcable_verify::checks::run_all;

const CASES: usize = 32;
const SEED: u64 = 20261214;

#[test]
fn the_correct_trace_passes_every_check() {
    for n in [1, 3] {
        let rows = run_all(&Interpreted::new(n), CASES, SEED);
        for r in &rows {
            assert!(r.passed, "n = {n}: {} failed: {:?}", r.function, r.failure);
        }
    }
}

#[test]
fn every_seeded_fault_is_detected() {
    let n = 3;
    let mut detected = Vec::new();
    for fault in Fault::ALL {
        let rows = run_all(&Interpreted::with_fault(n, fault), CASES, SEED);
        let failing: Vec<&str> = rows
            .iter()
            .filter(|r| !r.passed)
            .map(|r| r.function.as_str())
            .collect();
        eprintln!("{fault:?}: rejected by {failing:?}");

        if !failing.is_empty() {
            detected.push(fault);
        }
    }
    eprintln!("detection rate: {}/{}", detected.len(), Fault::ALL.len());
    assert_eq!(detected.len(), Fault::ALL.len(), "undetected faults");
}
