//! The tests of `interpreter` (`cli/src/interpreter.rs`), through its public API.

use quadcable_cli::interpreter::*;
use quadcable_sim::functions::Functions;
use quadcable_sim::report::{prepare, prepare_with, run, SimOptions};
use serde_json::{json, Value};

/// Tracking through the interpreter: at n = 5 the run of the compiled module (both evaluate
/// the same traced expressions), and at n = 4, which has no module, a run started on its
/// trajectory that stays on it.
#[test]
fn tracking_runs_through_the_interpreter() {
    let opts = SimOptions {
        t_final: Some(0.02),
        ..SimOptions::new("lissajous-n5")
    };
    let mut s = prepare(&opts).expect("scenario");
    assert_eq!(s.functions.how(), "compiled");
    let compiled = run(&s, 0.01, &mut |_| {}).expect("compiled run");
    s.functions = Functions::given(5, "interpreted", traced(5).expect("traced"));
    let interpreted = run(&s, 0.01, &mut |_| {}).expect("interpreted run");
    let last = |r: &quadcable_sim::report::Runs| r.primary.records.last().cloned().unwrap();
    let (a, b) = (last(&compiled), last(&interpreted));
    let dx = (a.state.x - b.state.x).norm();
    let dv = (a.state.v - b.state.v).norm();
    assert!(dx <= 1e-12 && dv <= 1e-12, "{dx:e} {dv:e}");

    let mut v: Value =
        serde_json::from_str(quadcable_sim::scenario::COMMITTED[2].1).expect("lissajous-n5");
    assert_eq!(v["name"], "lissajous-n5");
    for (part, key) in [
        ("params", "mi"),
        ("params", "li"),
        ("gains", "k_q"),
        ("gains", "k_omega"),
    ] {
        let first4: Vec<Value> = v[part][key].as_array().unwrap()[..4].to_vec();
        v[part][key] = json!(first4);
    }
    v["name"] = json!("lissajous-n4");
    let file = std::env::temp_dir().join(format!(
        "quadcable-interpreter-{}-n4.json",
        std::process::id()
    ));
    std::fs::write(&file, v.to_string()).expect("scenario file");
    let opts = SimOptions {
        t_final: Some(0.02),
        ..SimOptions::new(file.to_string_lossy())
    };
    let s = prepare_with(&opts, provider());
    // Without the interpreter there is no flat map for n = 4: refused, naming the count.
    let refused = prepare(&opts).map(|_| ()).map_err(|e| e.to_string());
    let _ = std::fs::remove_file(&file);
    let refused = refused.expect_err("no module for n = 4");
    assert!(refused.contains("n = 4 links"), "{refused}");
    let s = s.expect("n = 4 through the interpreter");
    assert_eq!((s.params.links(), s.functions.how()), (4, "interpreted"));
    let runs = run(&s, 0.01, &mut |_| {}).expect("interpreted run");
    let err = runs.primary.summary.max_payload_error.expect("tracking");
    assert!(err < 1e-9, "{err:e}");
}
