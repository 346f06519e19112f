//! The tests of `gains` (`cli/src/gains.rs`), through its public API.

use clap::Parser;
use quadcable_cli::gains::*;
use quadcable_verify::linear::{AttitudeGains, Gains};
use serde_json::json;
use std::path::{Path, PathBuf};

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    args: GainsArgs,
}

fn args(v: &[&str]) -> GainsArgs {
    let mut all = vec!["gains"];
    all.extend_from_slice(v);
    Cli::try_parse_from(all).expect("valid arguments").args
}

fn tmp(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("quadcable-gains-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join(name);
    std::fs::write(&path, text).expect("write temp file");
    path
}

fn err(a: &GainsArgs) -> String {
    match analyse(a) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn parses_flags() {
    let a = args(&[
        "--links", "5", "--json", "--gains", "g.json", "--lqr", "w.json", "--params", "p.json",
    ]);
    assert_eq!(a.links, 5);
    assert!(a.json);
    assert_eq!(a.gains.as_deref(), Some(Path::new("g.json")));
    assert_eq!(a.lqr.as_deref(), Some(Path::new("w.json")));
    assert_eq!(a.params.as_deref(), Some(Path::new("p.json")));
    assert!(
        Cli::try_parse_from(["gains"]).is_err(),
        "--links is required"
    );
    assert!(Cli::try_parse_from(["gains", "--links", "-1"]).is_err());
    assert!(Cli::try_parse_from(["gains", "--links", "five"]).is_err());
}

// The analysis itself is tested in `quadcable_verify::gains`; here the defaults, the order of
// the inputs and the rendering.
#[test]
fn default_n5_renders_the_paper_example() {
    let r = analyse(&args(&["--links", "5"])).expect("analysis");
    let g = r.analysis.gains.as_ref().expect("default gains for n = 5");
    assert_eq!(g.gains, Gains::paper_n5());
    assert_eq!(g.attitude, Some(AttitudeGains::paper()));
    assert!(g.full.is_some());
    let source = "data/paper-example-n5.json (the paper's printed gains)";
    assert_eq!(r.gains_source.as_deref(), Some(source));
    let text = render_text(&r);
    assert!(text.contains("adopted link feedback"));
    assert!(text.contains(&format!("Gains ({source}):")));
    assert!(text.contains("Full linearization with the attitude loop"));
    let v = report_json(&r);
    assert_eq!(v["gains_source"], json!(source));
    assert_eq!(
        v["closed_loop"]["displacement_follow"]["stable"],
        json!(true)
    );
    assert_eq!(v["closed_loop"]["as_printed"]["stable"], json!(false));
    assert_eq!(v["controllability"]["controllable"], json!(true));
}

#[test]
fn data_file_is_the_default() {
    let text = PAPER_EXAMPLE_N5;
    let p = params_from_text(text, "data").expect("params");
    assert_eq!(p, quadcable_verify::linear::paper_params(5));
    let (g, a) = gains_from_text(text, "data", 5).expect("gains");
    assert_eq!(g, Gains::paper_n5());
    assert_eq!(a, Some(AttitudeGains::paper()));
    weights_from_text(text, "data", 5).expect("weights");
}

#[test]
fn params_forms() {
    let bare = r#"{"m": 0.5, "J": [[0.01,0,0],[0,0.01,0],[0,0,0.02]], "g": 9.81, "mi": [0.2], "li": [0.5]}"#;
    let p = params_from_text(bare, "bare").expect("bare params object");
    assert_eq!(p.mi, vec![0.2]);
    let case = format!(
        r#"{{"params": {bare}, "state": {{"x": [0,0,0], "v": [0,0,0], "R": [[1,0,0],[0,1,0],[0,0,1]], "Omega": [0,0,0], "q": [[0,0,1]], "omega": [[0,0,0]]}}, "input": {{"f": 1, "M": [0,0,0]}}}}"#
    );
    assert_eq!(params_from_text(&case, "case").expect("case"), p);
    assert_eq!(
        params_from_text(&format!("[{case}]"), "array").expect("array of one"),
        p
    );
    assert!(params_from_text(&format!("[{case}, {case}]"), "two").is_err());
}

#[test]
fn bad_input_is_a_clear_error() {
    assert!(err(&args(&["--links", "0"])).contains("--links = 0"));
    assert!(err(&args(&["--links", "65"])).contains("1..=64"));

    let bad_mass = tmp(
        "bad-mass.json",
        r#"{"params": {"m": 0.5, "J": [[0.01,0,0],[0,0.01,0],[0,0,0.02]], "g": 9.81, "mi": [0.1, -0.1], "li": [0.1, 0.1]}}"#,
    );
    let e = err(&args(&[
        "--links",
        "2",
        "--params",
        bad_mass.to_str().unwrap_or_default(),
    ]));
    assert!(e.contains("params.mi[1]") && e.contains("positive"), "{e}");

    let zero_m = tmp(
        "zero-m.json",
        r#"{"m": 0, "J": [[0.01,0,0],[0,0.01,0],[0,0,0.02]], "g": 9.81, "mi": [0.1], "li": [0.1]}"#,
    );
    let e = err(&args(&[
        "--links",
        "1",
        "--params",
        zero_m.to_str().unwrap_or_default(),
    ]));
    assert!(e.contains("params.m ") || e.contains("params.m="), "{e}");

    let malformed = tmp("malformed.json", "{\"k_x\": 1,");
    let e = err(&args(&[
        "--links",
        "5",
        "--gains",
        malformed.to_str().unwrap_or_default(),
    ]));
    assert!(e.contains("malformed JSON"), "{e}");

    let short = tmp(
        "short.json",
        r#"{"k_x": 1, "k_v": 1, "k_q": [1, 2], "k_omega": [1, 2, 3]}"#,
    );
    let e = err(&args(&[
        "--links",
        "3",
        "--gains",
        short.to_str().unwrap_or_default(),
    ]));
    assert!(e.contains("k_q") && e.contains("n = 3"), "{e}");

    let missing = tmp(
        "missing.json",
        r#"{"gains": {"k_x": 1, "k_q": [1], "k_omega": [1]}}"#,
    );
    let e = err(&args(&[
        "--links",
        "1",
        "--gains",
        missing.to_str().unwrap_or_default(),
    ]));
    assert!(e.contains("gains.k_v") && e.contains("missing"), "{e}");

    let mismatch = err(&args(&[
        "--links",
        "4",
        "--params",
        tmp("p5.json", PAPER_EXAMPLE_N5)
            .to_str()
            .unwrap_or_default(),
    ]));
    assert!(mismatch.contains("--links = 4"), "{mismatch}");

    let weights = tmp("w.json", r#"{"Q_diag": [1, 2], "R_diag": [1, 1, 1]}"#);
    let e = err(&args(&[
        "--links",
        "1",
        "--lqr",
        weights.to_str().unwrap_or_default(),
    ]));
    assert!(e.contains("Q_diag") && e.contains("10 entries"), "{e}");

    let neg_r = tmp(
        "neg-r.json",
        r#"{"q_x": 1, "q_v": 1, "q_q": 1, "q_omega": 1, "r": 0}"#,
    );
    let e = err(&args(&[
        "--links",
        "1",
        "--lqr",
        neg_r.to_str().unwrap_or_default(),
    ]));
    assert!(e.contains("r[0]") && e.contains("> 0"), "{e}");

    let no_file = err(&args(&[
        "--links",
        "1",
        "--gains",
        "/nonexistent/gains.json",
    ]));
    assert!(no_file.contains("cannot read"), "{no_file}");
}

#[test]
fn lqr_from_scalar_weights() {
    let w = tmp(
        "w1.json",
        r#"{"lqr": {"q_x": 1, "q_v": 1, "q_q": [1], "q_omega": 1, "r": [1, 1, 1]}}"#,
    );
    let r = analyse(&args(&[
        "--links",
        "1",
        "--lqr",
        w.to_str().unwrap_or_default(),
        "--json",
    ]))
    .expect("lqr");
    assert!(r.analysis.lqr.is_some());
    assert!(r.analysis.gains.is_none());
    let v = report_json(&r);
    assert_eq!(v["lqr"]["K"].as_array().map(Vec::len), Some(3));
    assert_eq!(v["lqr"]["source"], json!(w.display().to_string()));
    assert_eq!(v["lqr"]["Q_diag"], json!(vec![1.0; 10]));
    assert!(v.get("gains").is_none());
    assert!(render_text(&r).contains(&format!("LQR (weights from {}):", w.display())));
}
