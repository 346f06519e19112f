//! Scenario files and the report of `quadcable sim` (`quadcable_sim::report`): malformed
//! scenarios name the field, bad options name the option, the JSON report and the CSV have the
//! documented shape, the comparison report shows both cases. (That the files are written whole
//! and an unwritable output directory is a clear error is tested in `cli/src/sim.rs`.)

use std::time::Duration;

use quadcable_sim::plant::{Controller, Implementation};
use quadcable_sim::report::{
    prepare, report_json, run, summary_table, trajectory_csv, Runs, SimOptions,
};
use quadcable_sim::scenario::{load, parse_scenario, Method, COMMITTED, PAPER_SNAPSHOT_TIMES};
use quadcable_sim::SimError;
use serde_json::Value;

fn paper() -> Value {
    serde_json::from_str(COMMITTED[0].1).expect("committed JSON")
}

fn refused(v: &Value) -> (String, String) {
    match parse_scenario(&v.to_string(), "test") {
        Ok(_) => panic!("accepted: {v}"),
        Err(e) => (e.field.clone(), e.to_string()),
    }
}

#[test]
fn committed_scenarios_parse() {
    let p = load("paper-n5").expect("paper-n5");
    assert_eq!(p.params.links(), 5);
    assert_eq!(p.controller, Controller::Proposed);
    assert_eq!(p.method, Method::Rkmk4 { dt: 1e-3 });
    assert_eq!(p.t_final, 20.0);
    assert_eq!(p.snapshot_times, PAPER_SNAPSHOT_TIMES.to_vec());
    assert_eq!(p.attitude.k_r_over_eps2, 0.65);
    assert_eq!(p.gains.k_q, vec![11.01, 6.67, 1.97, 0.41, 0.069]);
    for (i, q) in p.initial.q.iter().enumerate() {
        let th = 0.15 * (i + 1) as f64;
        assert!((q - nalgebra::Vector3::new(th.sin(), 0.0, th.cos())).norm() < 1e-15);
    }
    let e = load("experiment-n1.json").expect("experiment-n1");
    assert_eq!(e.params.links(), 1);
    assert_eq!(
        (e.params.m, e.params.mi[0], e.params.li[0]),
        (0.755, 0.036, 0.5)
    );
    assert_eq!(e.compare, Some(Controller::Baseline));
    assert!(matches!(e.method, Method::Rkmk45 { .. }));
    assert!(matches!(load("no-such-scenario"), Err(e) if e.reason.contains("paper-n5")));
}

#[test]
fn malformed_scenarios_name_the_field() {
    type Edit = fn(&mut Value);
    let cases: Vec<(&str, Edit)> = vec![
        ("gains.k_x", |v| {
            v["gains"].as_object_mut().map(|g| g.remove("k_x"));
        }),
        ("gains.k_q", |v| {
            v["gains"]["k_q"] = serde_json::json!([1.0, 2.0])
        }),
        ("gains.k_omega[1]", |v| {
            v["gains"]["k_omega"][1] = serde_json::json!("fast")
        }),
        ("gains.k_R_over_eps2", |v| {
            v["gains"]["k_R_over_eps2"] = serde_json::json!(-1.0)
        }),
        ("state.q[2]", |v| {
            v["state"]["q"][2] = serde_json::json!([0.0, 0.0, 2.0])
        }),
        ("state.omega[0]", |v| {
            v["state"]["omega"][0] = serde_json::json!([0.0, 0.0, 1.0])
        }),
        ("state.R", |v| {
            v["state"]["R"][0][0] = serde_json::json!(2.0)
        }),
        ("params.mi[1]", |v| {
            v["params"]["mi"][1] = serde_json::json!(-0.1)
        }),
        ("state", |v| {
            v.as_object_mut().map(|o| o.remove("state"));
        }),
        ("x_d", |v| v["x_d"] = serde_json::json!([0.0, 0.0])),
        ("b1d", |v| v["b1d"] = serde_json::json!([0.0, 0.0, 1.0])),
        ("t_final", |v| v["t_final"] = serde_json::json!(0.0)),
        ("t_final", |v| {
            v.as_object_mut().map(|o| o.remove("t_final"));
        }),
        ("dt", |v| v["dt"] = serde_json::json!(-0.001)),
        ("dt", |v| v["dt"] = serde_json::json!(100.0)),
        ("controller", |v| v["controller"] = serde_json::json!("pid")),
        ("compare_controller", |v| {
            v["compare_controller"] = serde_json::json!("proposed")
        }),
        ("impl", |v| v["impl"] = serde_json::json!("fast")),
        ("integrator", |v| {
            v["integrator"] = serde_json::json!("euler")
        }),
        ("rtol", |v| v["rtol"] = serde_json::json!(1e-6)),
        ("snapshot_times[1]", |v| {
            v["snapshot_times"] = serde_json::json!([0.0, -1.0])
        }),
        ("t_finale", |v| v["t_finale"] = serde_json::json!(3.0)),
    ];
    for (field, edit) in cases {
        let mut v = paper();
        edit(&mut v);
        let (got, msg) = refused(&v);
        assert_eq!(got, field, "{msg}");
        assert!(msg.contains(field), "{msg}");
    }
    let e = parse_scenario("{\"params\": ", "broken.json").expect_err("malformed JSON");
    assert!(e.reason.contains("malformed JSON"), "{e}");
    assert!(e.to_string().contains("broken.json"), "{e}");
    let e = parse_scenario("[1, 2]", "array").expect_err("not an object");
    assert_eq!(e.field, "(document)");
}

/// `prepare`, then `run` without observer.
fn simulate(opts: &SimOptions) -> Result<Runs, SimError> {
    let s = prepare(opts)?;
    run(&s, opts.sample_every, &mut |_| {})
}

#[test]
fn a_link_count_without_a_generated_module_is_a_clear_error() {
    let mut v = paper();
    v["params"]["mi"] = serde_json::json!([0.1, 0.1, 0.1, 0.1]);
    v["params"]["li"] = serde_json::json!([0.1, 0.1, 0.1, 0.1]);
    for key in ["q", "omega"] {
        let arr = v["state"][key]
            .as_array()
            .map(|a| a[..4].to_vec())
            .unwrap_or_default();
        v["state"][key] = Value::Array(arr);
    }
    for key in ["k_q", "k_omega"] {
        let arr = v["gains"][key]
            .as_array()
            .map(|a| a[..4].to_vec())
            .unwrap_or_default();
        v["gains"][key] = Value::Array(arr);
    }
    v["t_final"] = serde_json::json!(0.01);
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("n4.json");
    std::fs::write(&path, v.to_string()).expect("write");
    let mut opts = SimOptions::new(path.to_string_lossy());
    let err = simulate(&opts).expect_err("no n = 4 module");
    let msg = err.to_string();
    assert!(
        msg.contains("n = 4") && msg.contains("--impl reference"),
        "{msg}"
    );
    // The reference serves any n.
    opts.implementation = Some(Implementation::Reference);
    let runs = simulate(&opts).expect("reference run");
    assert_eq!(runs.primary.t_end(), Some(0.01));
}

#[test]
fn json_report_and_csv_have_the_documented_shape() {
    let mut opts = SimOptions::new("paper-n5");
    opts.t_final = Some(1.05);
    opts.sample_every = 0.25;
    let s = prepare(&opts).expect("options");
    let mut seen = Vec::new();
    let runs = run(&s, opts.sample_every, &mut |p| seen.push(p)).expect("run");
    // The observer sees every accepted step, up to the end.
    assert_eq!(seen.len(), runs.primary.stats.steps);
    assert!(seen.windows(2).all(|w| w[0].done <= w[1].done));
    assert_eq!(
        seen.last().map(|p| (p.fraction(), p.controller)),
        Some((1.0, Controller::Proposed))
    );
    let files = vec![std::path::PathBuf::from("out/trajectory.csv")];
    let v = report_json(&s, opts.sample_every, &runs, &files);
    // What `--json` prints is this value on one line.
    let v: Value = serde_json::from_str(&format!("{v}")).expect("one JSON object");
    assert_eq!(v["files"], serde_json::json!(["out/trajectory.csv"]));
    assert_eq!(v["scenario"], "paper-n5");
    assert_eq!(v["n"], 5);
    assert!(v.get("comparison").is_none());
    let summary = v["summary"].as_object().expect("summary");
    for key in [
        "final_position_error",
        "final_e_q",
        "final_e_omega",
        "final_e_R",
        "min_tension",
        "max_tension",
        "settling_time",
    ] {
        assert!(summary.contains_key(key), "summary lacks {key}");
    }
    let samples = v["samples"].as_array().expect("samples");
    let times: Vec<f64> = samples.iter().filter_map(|s| s["t"].as_f64()).collect();
    assert_eq!(times, vec![0.0, 0.25, 0.5, 0.75, 1.0, 1.05]);
    for s in samples {
        for key in [
            "t",
            "position_error",
            "e_q",
            "e_omega",
            "e_R",
            "tension_min",
            "tension_max",
            "f",
        ] {
            assert!(s[key].is_number(), "sample lacks {key}: {s}");
        }
    }
    assert!(
        (samples[0]["position_error"].as_f64().unwrap_or(0.0) - 0.94339811320566).abs() < 1e-12
    );
    // The last sample is the summary's final state.
    assert_eq!(samples[5]["e_q"], summary["final_e_q"]);
    let csv = trajectory_csv(&runs.primary);
    let header = csv.lines().next().unwrap_or_default();
    assert!(
        header.starts_with("t,x1,x2,x3,v1") && header.contains("T5") && header.ends_with("energy")
    );
    assert_eq!(
        csv.lines().count(),
        1 + 106,
        "records every 0.01 s (the snapshot times are on the grid)"
    );
    let columns = header.split(',').count();
    assert!(csv.lines().all(|l| l.split(',').count() == columns));
}

#[test]
fn experiment_report_compares_the_two_cases() {
    let mut opts = SimOptions::new("experiment-n1");
    opts.t_final = Some(2.0);
    let s = prepare(&opts).expect("options");
    let mut controllers = Vec::new();
    let runs = run(&s, opts.sample_every, &mut |p| {
        if controllers.last() != Some(&p.controller) {
            controllers.push(p.controller);
        }
    })
    .expect("run");
    // The comparison run follows the primary one; progress counts both.
    assert_eq!(
        controllers,
        vec![Controller::Proposed, Controller::Baseline]
    );
    let table = summary_table(&s, &runs, Duration::from_millis(10));
    assert!(table.contains("baseline (Case I)") && table.contains("proposed (Case II)"));
    assert!(table.contains("settling time") && table.contains("wall time 0.01 s"));
    // Fig. 6 shows Case I above Case II.
    let pair = runs.comparison_pair().expect("a comparison");
    assert_eq!(
        pair.map(|(label, tr)| (label, tr.controller)),
        [
            ("baseline (Case I)", Controller::Baseline),
            ("proposed (Case II)", Controller::Proposed)
        ]
    );
    let v = report_json(&s, opts.sample_every, &runs, &[]);
    assert_eq!(v["comparison"]["controller"], "baseline");
    assert!(v["comparison"]["samples"]
        .as_array()
        .is_some_and(|a| a.len() == 21));
    assert!(v["comparison"]["settling_band"].is_number());
}

#[test]
fn bad_options_are_clear_errors() {
    let mut opts = SimOptions::new("paper-n5");
    opts.t_final = Some(0.01);
    assert!(prepare(&opts).is_ok());
    opts.sample_every = 0.0;
    assert!(prepare(&opts)
        .map(|_| ())
        .expect_err("bad")
        .to_string()
        .contains("--sample-every"));
    opts.sample_every = 0.1;
    opts.t_final = Some(-1.0);
    assert!(prepare(&opts)
        .map(|_| ())
        .expect_err("bad")
        .to_string()
        .contains("--t-final"));
    opts.t_final = Some(1e-4);
    assert!(prepare(&opts)
        .map(|_| ())
        .expect_err("bad")
        .to_string()
        .contains("dt"));
    opts.t_final = Some(0.01);
    opts.dt = Some(f64::NAN);
    assert!(prepare(&opts)
        .map(|_| ())
        .expect_err("bad")
        .to_string()
        .contains("--dt"));
    opts.dt = Some(0.002);
    opts.implementation = Some(Implementation::Reference);
    let s = prepare(&opts).expect("overrides");
    assert_eq!(
        (s.method, s.implementation, s.t_final),
        (Method::Rkmk4 { dt: 0.002 }, Implementation::Reference, 0.01)
    );
}

/// The error of `prepare` for `opts` over the paper's scenario edited by `edit` (written to a
/// file in `dir`).
fn refused_run(dir: &std::path::Path, edit: impl FnOnce(&mut Value), opts: SimOptions) -> String {
    let mut v = paper();
    edit(&mut v);
    let path = dir.join("edited.json");
    std::fs::write(&path, v.to_string()).expect("write");
    let opts = SimOptions {
        scenario: path.to_string_lossy().into_owned(),
        ..opts
    };
    prepare(&opts).map(|_| ()).expect_err("refused").to_string()
}

/// Every size and count a scenario or an option controls is bounded before the run: steps,
/// recorded points, hold periods, snapshots, the adaptive tolerance; the message names the
/// field or the flag that set it.
#[test]
fn the_work_of_a_run_is_bounded_before_it_starts() {
    let dir = tempfile::tempdir().expect("tempdir");
    let base = SimOptions::new("unused");
    for (field, edit, expected) in [
        (
            "dt",
            Box::new(|v: &mut Value| v["dt"] = serde_json::json!(1e-300))
                as Box<dyn Fn(&mut Value)>,
            "dt = 1e-300: t_final / dt = 2e301 steps, more than the limit of 1e7",
        ),
        (
            "dt",
            Box::new(|v: &mut Value| v["dt"] = serde_json::json!(1e-9)),
            "t_final / dt = 2e10 steps",
        ),
        (
            "record_every",
            Box::new(|v: &mut Value| v["record_every"] = serde_json::json!(1e-6)),
            "record_every = 1e-6: t_final / record_every = 2e7 recorded points, more than the \
             limit of 100000",
        ),
        (
            "control_period",
            Box::new(|v: &mut Value| {
                v["dt"] = serde_json::json!(1e-3);
                v["control_period"] = serde_json::json!(5e-4);
            }),
            "control_period = 0.0005: is shorter than the step dt = 0.001",
        ),
        (
            "rtol",
            Box::new(|v: &mut Value| {
                v.as_object_mut().map(|o| o.remove("dt"));
                v["rtol"] = serde_json::json!(1e-300);
            }),
            "rtol = 1e-300: below 1e-14",
        ),
        (
            "snapshot_times",
            Box::new(|v: &mut Value| v["snapshot_times"] = serde_json::json!(vec![0.0; 101])),
            "snapshot_times = (101 times): at most 100 snapshots",
        ),
    ] {
        let msg = refused_run(dir.path(), edit, base.clone());
        assert!(msg.contains(expected), "{field}: {msg}");
    }
    // The flags are named when they set the value, and checked with the file's settings.
    let mut opts = SimOptions::new("lissajous-n5-hold");
    opts.dt = Some(0.004);
    let msg = prepare(&opts).map(|_| ()).expect_err("hold").to_string();
    assert!(
        msg.contains("control_period = 0.002: is shorter than the step --dt = 0.004"),
        "{msg}"
    );
    let mut opts = SimOptions::new("paper-n5");
    opts.dt = Some(1e-300);
    let msg = prepare(&opts).map(|_| ()).expect_err("dt").to_string();
    assert!(msg.starts_with("--dt = 1e-300: t_final / --dt"), "{msg}");
    opts.dt = None;
    opts.t_final = Some(1e9);
    let msg = prepare(&opts).map(|_| ()).expect_err("t_final").to_string();
    assert!(msg.contains("--t-final / dt = 1e12 steps"), "{msg}");
    opts.t_final = Some(20.0);
    opts.sample_every = 1e-4;
    let msg = prepare(&opts).map(|_| ()).expect_err("samples").to_string();
    assert!(
        msg.starts_with("--sample-every = 0.0001: --t-final / --sample-every = 200000 samples"),
        "{msg}"
    );
}

/// A cable cannot push: a run whose tension goes negative stops there with its records and a
/// summary marked invalid; a scenario of rigid rods (`allow_compression`) runs to the end.
#[test]
fn a_run_into_compression_stops_and_is_marked_invalid() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut v = paper();
    // A set point 5 m below: the controller pushes the quadrotor down faster than the links
    // fall, so the first link is compressed.
    v["x_d"] = serde_json::json!([0.0, 0.0, 5.0]);
    v["t_final"] = serde_json::json!(0.5);
    let path = dir.path().join("dive.json");
    std::fs::write(&path, v.to_string()).expect("write");
    let opts = SimOptions::new(path.to_string_lossy());
    let runs = simulate(&opts).expect("a run");
    let tr = &runs.primary;
    let c = tr.stopped.expect("stopped");
    assert!(c.tension < 0.0 && c.link >= 1, "{c:?}");
    assert_eq!(tr.t_end(), Some(c.t));
    assert!(c.t < 0.5);
    assert!(!tr.summary.valid);
    assert_eq!(runs.stopped().map(|(_, c)| c), Some(c));
    let report = report_json(&prepare(&opts).expect("s"), 0.1, &runs, &[]);
    assert_eq!(report["valid"], false);
    assert_eq!(report["summary"]["valid"], false);
    assert_eq!(report["summary"]["compression"]["link"], c.link);
    // The tension was checked at every evaluation, not only at the records.
    assert!(tr.summary.min_tension <= c.tension);
    v["allow_compression"] = serde_json::json!(true);
    std::fs::write(&path, v.to_string()).expect("write");
    let rods = simulate(&opts).expect("rigid rods");
    assert_eq!(rods.primary.t_end(), Some(0.5));
    assert!(rods.primary.summary.valid && rods.primary.summary.min_tension < 0.0);
    assert!(rods
        .warnings()
        .iter()
        .any(|w| w.contains("allow_compression")));
    // Committed scenarios never go into compression.
    for name in ["paper-n5", "experiment-n1"] {
        let mut opts = SimOptions::new(name);
        opts.t_final = Some(1.0);
        assert!(simulate(&opts).expect("run").stopped().is_none(), "{name}");
    }
}
