//! The tests of `gains` (`verify/src/gains.rs`), through its public API.

use quadcable_verify::gains::*;
use quadcable_verify::linear::error::LinearError;
use quadcable_verify::linear::feedback::{AttitudeGains, Gains, LinkFeedback};
use quadcable_verify::linear::prop2::paper_params;
use quadcable_verify::lqr::Weights;

#[test]
fn paper_example_n5_adopted_form_is_stable_printed_is_not() {
    let a = GainsAnalysis::new(paper_params(5))
        .expect("model")
        .with_gains(Gains::paper_n5(), Some(AttitudeGains::paper()))
        .expect("closed loops");
    assert_eq!(a.links(), 5);
    assert!(a.controllability.is_controllable());
    assert!(
        a.open_loop.max_real.abs() < 1e-9,
        "the hanging chain is undamped"
    );
    let g = a.gains.as_ref().expect("gains");
    assert_eq!(g.forms.len(), LinkFeedback::ALL.len());
    let spectrum = |form| &g.form(form).expect("every form").spectrum;
    assert!(spectrum(LinkFeedback::ADOPTED).is_stable());
    assert!(!spectrum(LinkFeedback::AsPrinted).is_stable());
    let full = g
        .full
        .as_ref()
        .expect("attitude gains give the full linearization");
    assert_eq!(full.exact.eigenvalues.len(), 12 + 4 * 5);
    assert!(full.exact.is_stable());
    assert!(!full.no_feedforward.is_stable());
    assert!(a.lqr.is_none());
}

#[test]
fn without_attitude_gains_there_is_no_full_linearization() {
    let g = GainsAnalysis::new(paper_params(5))
        .and_then(|a| {
            a.with_gains(Gains::paper_n5(), None)
                .map_err(GainsError::Numerical)
        })
        .expect("closed loops")
        .gains
        .expect("gains");
    assert!(g.full.is_none() && g.attitude.is_none());
}

#[test]
fn lqr_from_scalar_weights() {
    let w = Weights::diagonal(&[1.0; 10], &[1.0; 3]);
    let a = GainsAnalysis::new(paper_params(1))
        .expect("model")
        .with_lqr(&w)
        .expect("lqr");
    let l = a.lqr.as_ref().expect("lqr report");
    assert!(l.solution.spectrum.is_stable());
    assert!(l.solution.residual < 1e-12);
    assert!(l.adopted_fit.fits);
    assert_eq!((l.q_diag.len(), l.r_diag.clone()), (10, vec![1.0; 3]));
    assert!(a.gains.is_none());
}

#[test]
fn refused_parameters_and_inputs_are_errors_of_their_step() {
    let mut p = paper_params(2);
    p.mi[1] = -0.1;
    match GainsAnalysis::new(p) {
        Err(GainsError::Params(LinearError::Invalid(e))) => assert_eq!(e.field, "params.mi[1]"),
        other => panic!("expected a parameter error, got {other:?}"),
    }
    let a = GainsAnalysis::new(paper_params(3)).expect("model");
    let short = Gains {
        k_q: vec![1.0; 2],
        ..Gains::paper_n5()
    };
    let e = a
        .clone()
        .with_gains(short, None)
        .expect_err("k_q too short");
    assert!(e.to_string().contains("n = 3"), "{e}");
    let e = a
        .with_lqr(&Weights::diagonal(&[1.0; 10], &[1.0; 3]))
        .expect_err("Q of n = 1 for n = 3");
    assert!(matches!(e, LinearError::Dimension(_)), "{e}");
}
