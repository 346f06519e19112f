//! Tracking scenarios (trajectory-json.md): the tracking controller started on the trajectory
//! stays on it, the set-point chase does not, the zero-order hold steps onto its boundaries and
//! holds the command, the report carries the payload errors (and the set-point scenarios' report
//! does not), and malformed tracking scenarios name the field. Runs are short (CI budget).

use quadcable_sim::integrator::state_distance;
use quadcable_sim::plant::{ClosedLoop, Controller, Implementation};
use quadcable_sim::report::{prepare, report_json, run, trajectory_csv, SimOptions};
use quadcable_sim::run::{run_scenario, RunConfig};
use quadcable_sim::scenario::{load, parse_scenario, COMMITTED};
use serde_json::{json, Value};

fn committed(name: &str) -> Value {
    let text = COMMITTED
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .expect("committed scenario");
    serde_json::from_str(text).expect("committed JSON")
}

fn short(name: &str, t_final: f64) -> quadcable_sim::report::Runs {
    let mut opts = SimOptions::new(name);
    opts.t_final = Some(t_final);
    let s = prepare(&opts).expect("scenario");
    run(&s, 0.1, &mut |_| {}).expect("run")
}

#[test]
fn tracking_stays_on_the_trajectory_and_the_chase_does_not() {
    let s = load("lissajous-n5").unwrap();
    assert_eq!(s.controller, Controller::Tracking);
    assert_eq!(s.compare, Some(Controller::Proposed));
    let runs = short("lissajous-n5", 1.0);
    let track = &runs.primary.summary;
    let chase = &runs.comparison.as_ref().unwrap().summary;
    let (t_max, c_max) = (
        track.max_payload_error.unwrap(),
        chase.max_payload_error.unwrap(),
    );
    assert!(t_max < 1e-9, "tracking: {t_max:e}");
    assert!(c_max > 1e-2, "chase: {c_max:e}");
    assert!(track.min_tension > 0.0);
    // Started on the trajectory: the initial state is the flat state, payload error zero.
    assert!(runs.primary.records[0].payload_error.unwrap() < 1e-14);
    // On the trajectory the run has settled from the start (its error peaks at rounding, below
    // the 1e-6 m floor of the band), and e_q, e_omega measure against the flat state: rounding,
    // where the chase lags the moving cable.
    assert_eq!(track.settling_time, Some(0.0));
    assert_eq!(runs.primary.settling_band, 1e-6);
    assert!(
        track.final_e_q < 1e-9 && track.final_e_omega < 1e-8,
        "{} {}",
        track.final_e_q,
        track.final_e_omega
    );
    assert!(chase.final_e_q > 1e-3, "{}", chase.final_e_q);
    let flat = runs.primary.records[5]
        .link_ref
        .as_ref()
        .expect("the flat links");
    let hanging: f64 = flat
        .q
        .iter()
        .map(|q| (q - nalgebra::Vector3::z()).norm())
        .sum();
    assert!(
        hanging > 1e-3,
        "the flat cable is not vertical: {hanging:e}"
    );
    let r3 = short("rest-to-rest-n3", 2.0);
    assert!(r3.primary.summary.max_payload_error.unwrap() < 1e-9);
}

/// The reference closed loop of a tracking scenario (dense eq. (ELwm), the independent flat map
/// and the reference tracking controller `verify::tracking`, numerical second derivatives)
/// against the generated one, from the offset start of `lissajous-n5-offset` (the feedback at
/// work) and on `lissajous-n3-yaw` (a heading with yaw acceleration), over the first 0.1 s.
#[test]
fn reference_and_generated_tracking_loops_agree() {
    for name in ["lissajous-n5-offset", "lissajous-n3-yaw"] {
        let mut s = load(name).expect("scenario");
        let mut cfg = RunConfig::from_scenario(&s, 0.01);
        cfg.t_final = 0.1;
        cfg.record_every = 0.01;
        let generated =
            run_scenario(&s, Controller::Tracking, &cfg, &mut |_| {}).expect("generated");
        s.implementation = Implementation::Reference;
        let reference =
            run_scenario(&s, Controller::Tracking, &cfg, &mut |_| {}).expect("reference");
        assert_eq!(generated.records.len(), reference.records.len());
        let mut worst: f64 = 0.0;
        for (a, b) in generated.records.iter().zip(&reference.records) {
            worst = worst.max(state_distance(&a.state, &b.state));
            worst = worst.max((a.command.f - b.command.f).abs());
            worst = worst.max((a.command.moment - b.command.moment).amax());
        }
        eprintln!("{name}: reference vs generated, 0.1 s: max difference {worst:.3e}");
        assert!(worst < 1e-8, "{name}: {worst:e}");
    }
}

/// The closed loop `run_scenario` builds for a scenario's primary controller.
fn closed_loop(s: &quadcable_sim::scenario::Scenario) -> ClosedLoop {
    ClosedLoop::new(
        &s.params,
        &s.gains,
        &s.attitude,
        s.x_d,
        s.b1d,
        s.implementation,
        s.controller,
    )
    .and_then(|cl| match &s.tracking {
        Some(tr) => cl.with_tracking(tr.clone()),
        None => Ok(cl),
    })
    .expect("closed loop")
    .with_control_period(s.control_period)
}

fn with_hold(period: f64, t_final: f64, record_every: f64) -> quadcable_sim::scenario::Scenario {
    let mut v = committed("lissajous-n5");
    v["control_period"] = json!(period);
    v["t_final"] = json!(t_final);
    v["record_every"] = json!(record_every);
    v.as_object_mut().unwrap().remove("compare_controller");
    parse_scenario(&v.to_string(), "hold").unwrap()
}

#[test]
fn the_hold_steps_onto_its_boundaries_and_holds_the_command() {
    let s = with_hold(0.004, 0.2, 0.002);
    assert_eq!(s.control_period, Some(0.004));
    let runs = run(&s, 0.1, &mut |_| {}).unwrap();
    let tr = &runs.primary;
    // 50 periods in 0.2 s: the command at 0, 0.004, ..., 0.2 (the last one at t_final).
    assert_eq!(tr.stats.holds, 51);
    // Records every 2 ms: the one in the middle of a period has the command of its start, and
    // the one at a boundary k T a fresh command at (k T, state(k T)), bit for bit.
    let cl = closed_loop(&s);
    let mut boundaries = 0;
    for pair in tr.records.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        let k = (a.t / 0.004 + 1e-9).floor();
        let at_boundary = (a.t / 0.004 - k).abs() < 1e-6;
        if at_boundary {
            let fresh = cl.control_at(a.t, &a.state).expect("command");
            assert_eq!(a.command.f.to_bits(), fresh.f.to_bits(), "t = {}", a.t);
            assert_eq!(a.command.moment, fresh.moment, "t = {}", a.t);
            boundaries += 1;
        }
        let same_period = (b.t / 0.004 - 1e-9).floor() == k && at_boundary;
        if same_period && b.t < 0.2 - 1e-9 {
            assert_eq!(a.command.f, b.command.f, "t = {} and {}", a.t, b.t);
            assert_eq!(a.command.moment, b.command.moment);
        }
    }
    assert_eq!(boundaries, 50);
}

/// The hold's error model: holding `(f, M)` over `T` perturbs the input by `O(T)` (the command's
/// rate times the time since the boundary), which the loop turns into a payload error first
/// order in `T`: halving `T` halves it (started on the trajectory, over 2 s).
#[test]
fn the_hold_error_is_first_order_in_the_period() {
    let errors: Vec<f64> = [0.008, 0.004, 0.002]
        .iter()
        .map(|&period| {
            let runs = run(&with_hold(period, 2.0, 0.01), 0.1, &mut |_| {}).unwrap();
            runs.primary
                .summary
                .max_payload_error
                .expect("a tracking run")
        })
        .collect();
    let ratios: Vec<f64> = errors.windows(2).map(|e| e[0] / e[1]).collect();
    eprintln!("hold 8, 4, 2 ms: max payload errors {errors:?}, ratios {ratios:.3?}");
    assert!(ratios.iter().all(|r| (r - 2.0).abs() < 0.3), "{ratios:?}");
}

/// Started on the trajectory, the adaptive RKMK-DP5(4) (its stages at `t0 + c_i h`, the FSAL
/// stage at the step's end) keeps the payload on the trajectory within `1e-9 m`, as RKMK4 does.
#[test]
fn dopri5_keeps_the_tracking_loop_on_the_trajectory() {
    let mut v = committed("lissajous-n5");
    v.as_object_mut().unwrap().remove("dt");
    v.as_object_mut().unwrap().remove("compare_controller");
    v["t_final"] = json!(2.0);
    let s = parse_scenario(&v.to_string(), "dopri5").unwrap();
    assert!(matches!(
        s.method,
        quadcable_sim::scenario::Method::Rkmk45 { .. }
    ));
    let runs = run(&s, 0.1, &mut |_| {}).unwrap();
    let err = runs.primary.summary.max_payload_error.unwrap();
    eprintln!(
        "RKMK-DP5(4) on the trajectory, 2 s: max payload error {err:.2e} m, {} steps",
        runs.primary.stats.steps
    );
    assert!(err <= 1e-9, "{err:e}");
}

#[test]
fn the_report_carries_the_payload_errors_only_for_tracking() {
    let runs = short("lissajous-n5", 0.2);
    let s = load("lissajous-n5").unwrap();
    let v = report_json(&s, 0.1, &runs, &[]);
    for key in [
        "final_payload_error",
        "max_payload_error",
        "payload_error_rms",
    ] {
        assert!(v["summary"][key].is_number(), "{key}: {}", v["summary"]);
        assert!(v["comparison"]["summary"][key].is_number(), "{key}");
    }
    assert!(v["samples"][0]["payload_error"].is_number());
    let csv = trajectory_csv(&runs.primary);
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .ends_with(",x_n_ref3,payload_error"));
    let paper = short("paper-n5", 0.1);
    let p = report_json(&load("paper-n5").unwrap(), 0.1, &paper, &[]);
    assert!(p["summary"].get("max_payload_error").is_none());
    assert!(p["samples"][0].get("payload_error").is_none());
    assert!(trajectory_csv(&paper.primary)
        .lines()
        .next()
        .unwrap()
        .ends_with(",e_R_norm,energy"));
}

#[test]
fn malformed_tracking_scenarios_name_the_field() {
    type Edit = fn(&mut Value);
    let cases: Vec<(&str, Edit)> = vec![
        ("x_d", |v| v["x_d"] = json!([0, 0, 0])),
        (
            "trajectory.radius",
            |v| {
                v["trajectory"] =
                    json!({"kind": "circle", "center": [0, 0, 0], "radius": 0, "period": 2})
            },
        ),
        ("trajectory.smoothness", |v| {
            v["trajectory"] = json!({"kind": "rest_to_rest", "from": [0, 0, 0], "to": [1, 0, 0],
                                     "duration": 2, "smoothness": 13})
        }),
        ("heading", |v| v["heading"] = json!([0, 0, 1])),
        ("heading", |v| {
            v.as_object_mut().unwrap().remove("heading");
        }),
        ("control_period", |v| v["control_period"] = json!(-0.002)),
        ("control_period", |v| v["control_period"] = json!(0.0005)),
        ("impl", |v| v["impl"] = json!("interpreted")),
        ("state", |v| v["state"] = json!("somewhere")),
    ];
    for (field, edit) in cases {
        let mut v = committed("lissajous-n5");
        edit(&mut v);
        let e = parse_scenario(&v.to_string(), "test").expect_err(field);
        assert_eq!(e.field, field, "{e}");
    }
    // The tracking controller and "on_trajectory" need a trajectory.
    let mut p = committed("paper-n5");
    p["controller"] = json!("tracking");
    assert_eq!(
        parse_scenario(&p.to_string(), "t").unwrap_err().field,
        "controller"
    );
    let mut p = committed("paper-n5");
    p["state"] = json!("on_trajectory");
    assert_eq!(
        parse_scenario(&p.to_string(), "t").unwrap_err().field,
        "state"
    );
}

/// Issue 23's flight: six waypoints planned from limits at n = 5, flown on the trajectory with
/// continuous control (payload error within 1e-6 m over the whole flight) and with a 200 Hz
/// hold, every tension positive throughout.
#[test]
fn the_waypoint_plan_is_flown() {
    let s = load("waypoints-n5").expect("scenario");
    let plan_end = match &s.tracking.as_ref().expect("tracking").trajectory {
        quadcable_verify::trajectory::Trajectory::Waypoints(w) => w.plan_ref().payload.span().1,
        other => panic!("{other:?}"),
    };
    assert!(plan_end < s.t_final, "the flight ends at rest: {plan_end}");
    assert_eq!(
        s.tracking
            .as_ref()
            .unwrap()
            .trajectory
            .derivatives(plan_end, 1)[1],
        [0.0; 3]
    );
    for (name, bound) in [("waypoints-n5", 1e-6), ("waypoints-n5-hold", 1e-3)] {
        let s = prepare(&SimOptions::new(name)).expect("scenario");
        let runs = run(&s, 0.1, &mut |_| {}).expect("run");
        let sum = &runs.primary.summary;
        let err = sum.max_payload_error.expect("tracking");
        eprintln!(
            "{name}: max payload error {err:.3e} m (bound {bound:e}), tensions {:.4}..{:.4} N",
            sum.min_tension, sum.max_tension
        );
        assert!(err <= bound, "{name}: {err:e}");
        assert!(sum.min_tension > 0.0, "{name}: {}", sum.min_tension);
    }
}

/// A tracking scenario whose payload path pulls the cable slack between `t = 0` and `t_final`
/// (vertical amplitude times frequency squared above `g`) is refused before it runs, naming
/// the link and the time; the same path within `g` runs.
#[test]
fn a_path_that_goes_slack_is_refused_before_the_run() {
    let mut v = committed("lissajous-n5");
    v["trajectory"] = json!({"kind": "lissajous", "center": [0, 0, -1], "amplitude": [0, 0, 0.5],
                             "frequency": [0, 0, 5], "phase": [0, 0, 0]});
    v["t_final"] = json!(2.0);
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("dip.json");
    std::fs::write(&path, v.to_string()).expect("write");
    let opts = SimOptions::new(path.to_string_lossy());
    let e = prepare(&opts).expect_err("slack in between");
    let msg = e.to_string();
    assert!(
        msg.contains("trajectory = (over [0, 2] s)") && msg.contains("link 5 goes slack at t ="),
        "{msg}"
    );
    // 0.5 * 25 = 12.5 > g; with 0.3 * 25 = 7.5 < g the cable stays taut.
    v["trajectory"]["amplitude"] = json!([0, 0, 0.3]);
    std::fs::write(&path, v.to_string()).expect("write");
    prepare(&opts).expect("taut");
}
