//! The tests of `checks::consistency` (`verify/src/checks/consistency.rs`), through its public API.

use quadcable_verify::checks::consistency::*;

#[test]
fn bit_differences_see_signed_zeros_nans_and_lengths() {
    let nan = f64::NAN;
    assert!(bit_differences(&[1.0, nan, 0.0], &[1.0, nan, 0.0]).is_empty());
    assert_eq!(bit_differences(&[0.0, 1.0], &[-0.0, 1.0]), vec![0]);
    assert_eq!(
        bit_differences(&[1.0, 2.0], &[1.0, f64::from_bits(2.0f64.to_bits() + 1)]),
        vec![1]
    );
    assert_eq!(bit_differences(&[1.0], &[1.0, 2.0, 3.0]), vec![1, 2]);
}

#[test]
fn a_skipped_row_is_not_a_tallied_row() {
    let row = skipped_row("f".into(), 5, 1e-11, "skipped: CPU lacks avx512f");
    assert!(is_skipped(&row));
    let mut failed = row.clone();
    failed.passed = false;
    assert!(!is_skipped(&failed));
    let mut ran = row;
    ran.cases = 1;
    assert!(!is_skipped(&ran));
}
