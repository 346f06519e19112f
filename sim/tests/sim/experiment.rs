//! The paper's Section VI in simulation (`experiment-n1`): from the same disturbed hover, the
//! proposed controller (Case II) damps the link deflection faster than the payload-blind
//! geometric SE(3) controller with the total mass (Case I), and each run decays at the rate of
//! the slowest eigenvalue of its own closed loop.

use quadcable_sim::linear::numerical_spectrum;
use quadcable_sim::plant::{ClosedLoop, Controller};
use quadcable_sim::run::{
    deflection_deg, envelope_decay_rate, run_scenario, RunConfig, Trajectory,
};
use quadcable_sim::scenario::load;

fn deflection(tr: &Trajectory) -> (Vec<f64>, Vec<f64>) {
    tr.records
        .iter()
        .map(|r| (r.t, deflection_deg(&r.state.q[0])))
        .unzip()
}

/// The last time the deflection is above `deg`.
fn last_above(t: &[f64], d: &[f64], deg: f64) -> f64 {
    d.iter().rposition(|&v| v > deg).map_or(0.0, |k| t[k])
}

#[test]
fn case_ii_damps_the_link_deflection_faster_than_case_i() {
    let s = load("experiment-n1").expect("scenario");
    assert_eq!(s.controller, Controller::Proposed);
    assert_eq!(s.compare, Some(Controller::Baseline));
    let cfg = RunConfig::from_scenario(&s, 0.1);
    let case2 = run_scenario(&s, Controller::Proposed, &cfg, &mut |_| {}).expect("case II");
    let case1 = run_scenario(&s, Controller::Baseline, &cfg, &mut |_| {}).expect("case I");
    let (t1, d1) = deflection(&case1);
    let (t2, d2) = deflection(&case2);
    assert!((d1[0] - 20.0).abs() < 1e-9 && (d2[0] - 20.0).abs() < 1e-9);

    let spectrum = |c: Controller| {
        let cl = ClosedLoop::new(
            &s.params,
            &s.gains,
            &s.attitude,
            s.x_d,
            s.b1d,
            s.implementation,
            c,
        )
        .expect("closed loop");
        numerical_spectrum(&cl, &s.b1d).expect("spectrum")
    };
    let (sp1, sp2) = (
        spectrum(Controller::Baseline),
        spectrum(Controller::Proposed),
    );
    eprintln!(
        "slowest eigenvalues: Case I {}, Case II {}",
        sp1.slowest.eigenvalue, sp2.slowest.eigenvalue
    );
    // Case I: the pendulum mode is barely damped; its envelope decays at the predicted rate.
    let lam1 = sp1.slowest.eigenvalue;
    let period = 2.0 * std::f64::consts::PI / lam1.im;
    let rate1 = envelope_decay_rate(&t1, &d1, 2.0, period).expect("rate");
    // Case II: every mode is damped within ~1 s; the envelope over 1 s windows while the
    // deflection is above 1e-9 degrees (below, rounding).
    let keep = d2
        .iter()
        .rposition(|&v| v > 1e-9)
        .map_or(d2.len(), |k| k + 1);
    let rate2 = envelope_decay_rate(&t2[..keep], &d2[..keep], 0.5, 1.0).expect("rate");
    let (s1, s2) = (last_above(&t1, &d1, 2.0), last_above(&t2, &d2, 2.0));
    eprintln!(
        "deflection envelope decay: Case I {rate1:.4} 1/s (eigenvalue {:.4}), Case II {rate2:.3} 1/s; \
         last time above 2 deg (10%): Case I {s1:.2} s, Case II {s2:.2} s; at t = 10 s: {:.3e} vs {:.3e} deg",
        -lam1.re,
        d1[t1.iter().position(|&t| t >= 10.0).unwrap_or(0)],
        d2[t2.iter().position(|&t| t >= 10.0).unwrap_or(0)]
    );
    assert!(
        (rate1 + lam1.re).abs() < 0.05 * lam1.re.abs(),
        "{rate1} vs {}",
        -lam1.re
    );
    assert!(rate2 > 5.0 * rate1, "{rate2} vs {rate1}");
    // No mode of Case II is slower than its slowest eigenvalue.
    assert!(
        rate2 > 0.9 * -sp2.slowest.eigenvalue.re,
        "{rate2} vs {}",
        sp2.slowest.eigenvalue
    );
    assert!(sp2.slowest.eigenvalue.re < 5.0 * lam1.re);
    assert!(s2 < 3.0 && s1 > 15.0, "{s2} vs {s1}");
    assert!(case1.summary.min_tension > 0.0 && case2.summary.min_tension > 0.0);
}
