//! The tests of `checks::nonzeros` (`verify/src/checks/nonzeros.rs`), through its public API.

use quadcable_verify::checks::nonzeros::*;

#[test]
fn entry_faults() {
    let nan = f64::NAN;
    assert!(entry_fault(nan, 0.0).is_none());
    assert!(entry_fault(nan, -0.0).is_none());
    assert!(entry_fault(1.5, 1.5).is_none());
    assert!(entry_fault(nan, 1e-300).is_some());
    assert!(entry_fault(0.0, -0.0).is_some());
    assert!(entry_fault(1.5, nan).is_some());
    assert!(entry_fault(nan, nan).is_some());
    assert!(entry_fault(1.5, f64::from_bits(1.5f64.to_bits() + 1)).is_some());
}
