//! The tests of `progress` (`cli/src/progress.rs`), through its public API.

use quadcable_cli::progress::*;

#[test]
fn fractions_map_onto_the_bar_and_are_clamped() {
    assert_eq!(position(0.0), 0);
    assert_eq!(position(0.5), 500);
    assert_eq!(position(0.12345), 123);
    assert_eq!(position(1.0), STEPS);
    assert_eq!(position(1.7), STEPS);
    assert_eq!(position(-0.2), 0);
    assert_eq!(position(f64::NAN), 0);
}

#[test]
fn a_disabled_bar_draws_nothing() {
    let mut bar = Bar::new(false);
    assert!(!bar.is_active());
    bar.update("proposed", 0.5);
    assert!(bar.label().is_empty() && !bar.shown());
}
