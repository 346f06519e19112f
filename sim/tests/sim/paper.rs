//! The paper's Section V (`paper-n5`): convergence, the decay rate against the slowest
//! closed-loop eigenvalue, the integration error of the reported samples, and the agreement of
//! the generated closed loop with the reference one.

use quadcable_sim::integrator::state_distance;
use quadcable_sim::linear::{model_spectrum, numerical_spectrum};
use quadcable_sim::plant::{ClosedLoop, Controller, Implementation};
use quadcable_sim::run::{e_q, envelope_decay_rate, run_scenario, RunConfig, Sample, Trajectory};
use quadcable_sim::scenario::{load, Method};

fn run(name: &str, edit: impl FnOnce(&mut RunConfig)) -> Trajectory {
    let s = load(name).expect("committed scenario");
    let mut cfg = RunConfig::from_scenario(&s, 0.1);
    edit(&mut cfg);
    run_scenario(&s, s.controller, &cfg, &mut |_| {}).expect("run")
}

#[test]
fn paper_n5_converges_at_the_rate_of_the_slowest_closed_loop_eigenvalue() {
    let s = load("paper-n5").expect("scenario");
    let tr = run("paper-n5", |_| {});
    let sm = &tr.summary;
    eprintln!("paper-n5 summary: {sm:?}");
    assert!(sm.final_position_error < 1e-4, "{sm:?}");
    assert!(sm.final_e_q < 1e-4, "{sm:?}");
    assert!(sm.min_tension > 0.0, "slack cable: {sm:?}");
    let settling = sm.settling_time.expect("settles");
    assert!(settling > 1.0 && settling < 15.0, "{settling}");

    // The slowest eigenvalue, two ways: verify::linear's full linearization (what
    // `cargo xtask gains` prints) and A + B K from the generated linearize and controller.
    let model = model_spectrum(&s.params, &s.gains, &s.attitude).expect("model spectrum");
    let cl = ClosedLoop::new(
        &s.params,
        &s.gains,
        &s.attitude,
        s.x_d,
        s.b1d,
        Implementation::Generated,
        Controller::Proposed,
    )
    .expect("closed loop");
    let numerical = numerical_spectrum(&cl, &s.b1d).expect("numerical spectrum");
    let (lm, ln) = (model.slowest.eigenvalue, numerical.slowest.eigenvalue);
    eprintln!("slowest eigenvalue: model {lm}, generated + finite differences {ln}");
    assert!((lm.re - ln.re).abs() < 1e-6 && (lm.im - ln.im).abs() < 1e-6);
    assert!((lm.re + 0.5052).abs() < 1e-4, "{lm}");

    // Measured: the envelope of |x - x_d| and of e_q over one period of the slowest mode.
    let t: Vec<f64> = tr.records.iter().map(|r| r.t).collect();
    let pos: Vec<f64> = tr
        .records
        .iter()
        .map(|r| (r.state.x - s.x_d).norm())
        .collect();
    let eq: Vec<f64> = tr.records.iter().map(|r| e_q(&r.state)).collect();
    let period = 2.0 * std::f64::consts::PI / lm.im;
    for (what, v) in [("|x - x_d|", &pos), ("e_q", &eq)] {
        let rate = envelope_decay_rate(&t, v, 6.0, period).expect("rate");
        eprintln!(
            "decay rate of {what} over [6, 20] s: {rate:.4} 1/s (eigenvalue: {:.4})",
            -lm.re
        );
        assert!(
            (rate + lm.re).abs() < 0.02 * lm.re.abs(),
            "{what}: {rate} vs {}",
            -lm.re
        );
    }
}

/// The largest change of each reported quantity between two runs' samples.
fn sample_differences(a: &[Sample], b: &[Sample]) -> Vec<(&'static str, f64)> {
    assert_eq!(a.len(), b.len());
    type Field = fn(&Sample) -> f64;
    let fields: [(&str, Field); 7] = [
        ("position_error", |s| s.position_error),
        ("e_q", |s| s.e_q),
        ("e_omega", |s| s.e_omega),
        ("e_R", |s| s.e_r),
        ("tension_min", |s| s.tension_min),
        ("tension_max", |s| s.tension_max),
        ("f", |s| s.f),
    ];
    fields
        .iter()
        .map(|(name, f)| {
            let d = a
                .iter()
                .zip(b)
                .map(|(x, y)| {
                    assert!((x.t - y.t).abs() < 1e-12);
                    (f(x) - f(y)).abs()
                })
                .fold(0.0, f64::max);
            (*name, d)
        })
        .collect()
}

fn max_sample_difference(a: &[Sample], b: &[Sample]) -> f64 {
    sample_differences(a, b)
        .iter()
        .map(|p| p.1)
        .fold(0.0, f64::max)
}

/// Halving the step changes no reported sample by more than the bound; with order 4 the error
/// of the run at `dt` is `16/15` of that change (Richardson).
#[test]
fn step_halving_bounds_the_error_of_the_reported_samples() {
    let base = run("paper-n5", |_| {});
    let half = run("paper-n5", |c| c.method = Method::Rkmk4 { dt: 5e-4 });
    let quarter_check = run("paper-n5", |c| {
        c.method = Method::Rkmk4 { dt: 2e-3 };
    });
    let d1 = max_sample_difference(&base.samples, &half.samples);
    eprintln!(
        "per quantity (1 ms vs 0.5 ms): {:?}",
        sample_differences(&base.samples, &half.samples)
    );
    let d2 = max_sample_difference(&quarter_check.samples, &base.samples);
    let bound = d1 * 16.0 / 15.0;
    eprintln!(
        "paper-n5 samples: |S(2 ms) - S(1 ms)| = {d2:.3e}, |S(1 ms) - S(0.5 ms)| = {d1:.3e}, \
         ratio {:.1}; error bound of the committed dt = 1 ms: {bound:.3e}",
        d2 / d1
    );
    // Units: m, rad/s, N; the largest is e_omega (the sum of the link rates) in the transient.
    assert!(bound < 1e-6, "{bound}");
    // Fourth order: the change shrinks ~16 times per halving (beyond 10 allows for rounding).
    assert!(d2 / d1 > 10.0, "{d2} / {d1}");

    // The adaptive run of the experiment: tightening the tolerances 100 times changes the
    // samples by less than 1e-7.
    let s = load("experiment-n1").expect("scenario");
    let cfg = RunConfig::from_scenario(&s, 0.1);
    let mut tight = cfg.clone();
    tight.method = Method::Rkmk45 {
        rtol: 1e-11,
        atol: 1e-14,
    };
    for c in [Controller::Proposed, Controller::Baseline] {
        let a = run_scenario(&s, c, &cfg, &mut |_| {}).expect("run");
        let b = run_scenario(&s, c, &tight, &mut |_| {}).expect("run");
        let d = max_sample_difference(&a.samples, &b.samples);
        eprintln!("experiment-n1 {}: rtol 1e-9 vs 1e-11: {d:.3e}", c.name());
        assert!(d < 1e-7, "{d}");
    }
}

/// The reference closed loop (dense eq. (ELwm), reference controller with numerical
/// feed-forward) against the generated one over the first 0.1 s of `paper-n5`.
#[test]
fn reference_and_generated_trajectories_agree() {
    let mut s = load("paper-n5").expect("scenario");
    let mut cfg = RunConfig::from_scenario(&s, 0.01);
    cfg.t_final = 0.1;
    cfg.record_every = 0.01;
    let generated = run_scenario(&s, Controller::Proposed, &cfg, &mut |_| {}).expect("generated");
    s.implementation = Implementation::Reference;
    let reference = run_scenario(&s, Controller::Proposed, &cfg, &mut |_| {}).expect("reference");
    let mut worst: f64 = 0.0;
    for (a, b) in generated.records.iter().zip(&reference.records) {
        worst = worst.max(state_distance(&a.state, &b.state));
        worst = worst.max((a.command.f - b.command.f).abs());
        for k in 0..3 {
            worst = worst.max((a.command.moment[k] - b.command.moment[k]).abs());
        }
    }
    eprintln!("reference vs generated, 0.1 s: max difference {worst:.3e}");
    assert_eq!(generated.records.len(), reference.records.len());
    assert!(worst < 1e-8, "{worst}");
}
