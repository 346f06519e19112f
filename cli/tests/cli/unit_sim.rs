//! The tests of `sim` (`cli/src/sim.rs`), through its public API.

use quadcable_cli::sim::*;
use quadcable_sim::plant::Controller;
use quadcable_sim::report::{self};
use serde_json::Value;
use std::ffi::OsStr;
use std::path::{Path, PathBuf};

/// A scratch folder under the system's temporary folder, removed when dropped.
struct Scratch(PathBuf);

impl Scratch {
    fn new(tag: &str) -> Self {
        let dir =
            std::env::temp_dir().join(format!("quadcable-cli-sim-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("scratch folder");
        Scratch(dir)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("dir")
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .collect();
    names.sort();
    names
}

#[test]
fn every_file_is_written_whole_and_the_json_is_the_summary() {
    let scratch = Scratch::new("json");
    let mut cmd = SimCommand::new("paper-n5", Some(scratch.0.clone()));
    cmd.options.t_final = Some(1.05);
    cmd.options.sample_every = 0.25;
    cmd.json = true;
    let out = execute(&cmd).expect("run");
    let order = [
        "trajectory.csv",
        "fig2a-position.svg",
        "fig2b-link-errors.svg",
        "fig2c-angular-velocity.svg",
        "fig2d-force.svg",
        "fig3-snapshots.svg",
        "tensions.svg",
        "summary.json",
    ];
    let written: Vec<PathBuf> = order.iter().map(|f| scratch.0.join(f)).collect();
    assert_eq!(out.files, written);
    // Every file is there, whole; no temporary file is left behind.
    let mut expected: Vec<String> = order.iter().map(|f| f.to_string()).collect();
    expected.sort();
    assert_eq!(names(&scratch.0), expected);
    for f in &out.files {
        assert!(std::fs::metadata(f).expect("file").len() > 0, "{f:?}");
    }
    let csv = std::fs::read_to_string(&written[0]).expect("csv");
    assert_eq!(csv, report::trajectory_csv(&out.runs.primary));
    // stdout is one JSON line; summary.json the same report, pretty, without itself in
    // `files`.
    assert!(out.stdout.ends_with("}\n") && out.stdout.lines().count() == 1);
    let printed: Value = serde_json::from_str(&out.stdout).expect("one JSON object");
    let mut saved: Value =
        serde_json::from_str(&std::fs::read_to_string(&written[7]).expect("summary.json"))
            .expect("json");
    let listed = |v: &Value| -> Vec<String> {
        v["files"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|f| f.as_str().map(String::from))
                    .collect()
            })
            .unwrap_or_default()
    };
    let all: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
    assert_eq!(listed(&printed), all);
    assert_eq!(listed(&saved), all[..7].to_vec());
    saved["files"] = printed["files"].clone();
    assert_eq!(saved, printed);
    assert_eq!(printed["samples"].as_array().map(Vec::len), Some(6));
    assert!(out.warnings.is_empty(), "{:?}", out.warnings);
}

#[test]
fn the_comparison_writes_its_trajectory_and_fig6() {
    let scratch = Scratch::new("experiment");
    let mut cmd = SimCommand::new("experiment-n1", Some(scratch.0.clone()));
    cmd.options.t_final = Some(2.0);
    let out = execute(&cmd).expect("run");
    assert!(out.stdout.contains("baseline (Case I)") && out.stdout.contains("proposed (Case II)"));
    assert!(out.stdout.contains("settling time"));
    assert!(scratch.0.join("fig6-deflection.svg").is_file());
    assert!(scratch.0.join("trajectory-baseline.csv").is_file());
    assert_eq!(
        out.runs.comparison.as_ref().map(|c| c.controller),
        Some(Controller::Baseline)
    );
    let v: Value = serde_json::from_str(
        &std::fs::read_to_string(scratch.0.join("summary.json")).expect("summary.json"),
    )
    .expect("json");
    assert_eq!(v["comparison"]["controller"], "baseline");
    assert!(v["comparison"]["samples"]
        .as_array()
        .is_some_and(|a| a.len() == 21));
    // The table ends with the folder and every file written, in order.
    let listing = format!("files in {}:", scratch.0.display());
    let tail: Vec<&str> = out
        .stdout
        .lines()
        .skip_while(|l| *l != listing)
        .skip(1)
        .map(str::trim)
        .collect();
    let files: Vec<String> = out
        .files
        .iter()
        .filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect();
    assert_eq!(tail, files);
    assert_eq!(files.len(), 10);
}

#[test]
fn an_unwritable_output_directory_is_a_clear_error() {
    let scratch = Scratch::new("unwritable");
    let file = scratch.0.join("a-file");
    std::fs::write(&file, "x").expect("write");
    let mut cmd = SimCommand::new("paper-n5", Some(file.join("sub")));
    cmd.options.t_final = Some(0.01);
    match execute(&cmd) {
        Err(SimCommandError::Output { path, .. }) => assert_eq!(path, file.join("sub")),
        other => panic!("expected an output error, got {other:?}"),
    }
    let msg = execute(&cmd)
        .map(|_| ())
        .expect_err("unwritable")
        .to_string();
    assert!(
        msg.starts_with("cannot write") && msg.contains("a-file"),
        "{msg}"
    );
    // A bad option is refused before anything is written.
    let fresh = scratch.0.join("fresh");
    let mut cmd = SimCommand::new("paper-n5", Some(fresh.clone()));
    cmd.options.sample_every = 0.0;
    let msg = execute(&cmd).map(|_| ()).expect_err("bad").to_string();
    assert!(msg.contains("--sample-every"), "{msg}");
    assert!(!fresh.exists());
}

/// Every entry of `dir`, hidden ones included, sorted.
fn entries(dir: &Path) -> Vec<String> {
    names(dir)
}

#[test]
fn a_folder_holds_one_complete_run_or_none() {
    let scratch = Scratch::new("swap");
    let out = scratch.0.join("run");
    let mut cmd = SimCommand::new("paper-n5", Some(out.clone()));
    cmd.options.t_final = Some(0.02);
    execute(&cmd).expect("first run");
    assert!(out.join("fig2a-position.svg").is_file());
    // A second run of another scenario replaces the first: no file of it is left.
    let mut second = SimCommand::new("experiment-n1", Some(out.clone()));
    second.options.t_final = Some(0.02);
    let done = execute(&second).expect("second run");
    let mut expected: Vec<String> = done
        .files
        .iter()
        .filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect();
    expected.sort();
    assert_eq!(entries(&out), expected);
    assert!(expected.contains(&"trajectory-baseline.csv".to_string()));
    let summary = std::fs::read_to_string(out.join("summary.json")).expect("summary");
    assert!(summary.contains("experiment-n1"), "{summary}");
    // Nothing is left beside it: no temporary folder, no old run.
    assert_eq!(entries(&scratch.0), vec!["run".to_string()]);

    // A run that fails after it started leaves the previous run as it was.
    let before = std::fs::read(out.join("summary.json")).expect("summary");
    let mut failing = SimCommand::new("paper-n5", Some(out.clone()));
    failing.options.t_final = Some(0.02);
    failing.options.sample_every = 1e-9;
    assert!(execute(&failing).is_err());
    assert_eq!(
        std::fs::read(out.join("summary.json")).expect("summary"),
        before
    );
    assert_eq!(entries(&scratch.0), vec!["run".to_string()]);

    // An interrupted run's folder (its process gone) is removed by the next run; a folder
    // holding anything a run does not write is refused before the run, untouched.
    let stale = scratch.0.join(".run.partial-2147483600-0");
    std::fs::create_dir(&stale).expect("stale");
    std::fs::write(stale.join("trajectory.csv"), "t\n").expect("stale file");
    execute(&cmd).expect("third run");
    assert_eq!(entries(&scratch.0), vec!["run".to_string()]);
    std::fs::write(out.join("notes.txt"), "mine").expect("a user's file");
    let msg = execute(&cmd).map(|_| ()).expect_err("refused").to_string();
    assert!(
        msg.contains("notes.txt") && msg.contains("--out") && msg.contains("run"),
        "{msg}"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).expect("kept"),
        "mine"
    );
}

#[test]
fn a_scenario_name_never_leaves_the_default_folder() {
    let scratch = Scratch::new("names");
    let file = scratch.0.join("escape.json");
    let mut v: Value =
        serde_json::from_str(quadcable_sim::scenario::COMMITTED[0].1).expect("paper-n5");
    let parent = scratch.0.join("default");
    for (name, folder) in [
        ("..", "scenario"),
        ("../../x", "x"),
        ("/tmp/abs", "tmp-abs"),
        ("", "scenario"),
        ("a/b", "a-b"),
    ] {
        v["name"] = Value::from(name);
        v["t_final"] = Value::from(0.01);
        std::fs::write(&file, v.to_string()).expect("scenario");
        let mut cmd = SimCommand::new(file.to_string_lossy(), None);
        cmd.default_parent = parent.clone();
        let out = execute(&cmd).expect("run");
        for f in &out.files {
            assert_eq!(f.parent(), Some(parent.join(folder).as_path()), "{name:?}");
        }
        assert_eq!(entries(&parent), vec![folder.to_string()], "{name:?}");
        std::fs::remove_dir_all(parent.join(folder)).expect("clean");
    }
    assert_eq!(
        entries(&scratch.0),
        vec!["default".to_string(), "escape.json".to_string()]
    );
}

/// The help and the docs name every committed scenario (the help from the same list the
/// binary embeds, the docs checked against it).
#[test]
fn every_committed_scenario_is_listed() {
    use clap::{CommandFactory, Parser};
    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: SimArgs,
    }
    let mut cmd = Cli::command();
    let short = cmd.render_help().to_string();
    let long = cmd.render_long_help().to_string();
    let readme = include_str!("../../../README.md");
    let doc = include_str!("../../../docs/simulation.md");
    for (name, _) in quadcable_sim::scenario::COMMITTED {
        for (what, text) in [
            ("-h", &short),
            ("--help", &long),
            ("README.md", &readme.to_string()),
            ("docs/simulation.md", &doc.to_string()),
        ] {
            assert!(
                text.contains(&format!("`{name}`")) || text.contains(name),
                "{what}: {name}"
            );
        }
    }
    assert!(long.contains("exits with code 3") && long.contains("allow_compression"));
}

/// A run whose cable goes into compression is written whole, marked invalid, and its
/// command exits with code 3.
#[test]
fn a_run_into_compression_is_written_and_exits_with_3() {
    let scratch = Scratch::new("compression");
    let file = scratch.0.join("dive.json");
    let mut v: Value =
        serde_json::from_str(quadcable_sim::scenario::COMMITTED[0].1).expect("paper-n5");
    v["x_d"] = serde_json::json!([0.0, 0.0, 5.0]);
    v["t_final"] = Value::from(0.2);
    std::fs::write(&file, v.to_string()).expect("scenario");
    let out = scratch.0.join("out");
    let cmd = SimCommand::new(file.to_string_lossy(), Some(out.clone()));
    let done = execute(&cmd).expect("written");
    let (controller, c) = done.runs.stopped().expect("stopped");
    assert!(done.stdout.contains("STOPPED at t ="), "{}", done.stdout);
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("file"))
            .expect("json");
    assert_eq!(summary["valid"], false);
    assert_eq!(summary["summary"]["compression"]["link"], c.link);
    assert!(out.join("fig2a-position.svg").is_file());
    let err = Compressed(report::compression_text(controller, &c));
    assert_eq!(quadcable_cli::exit_code(&err), EXIT_COMPRESSION);
    assert_eq!(EXIT_COMPRESSION, 3);
    assert!(err.to_string().contains("allow_compression"), "{err}");
    let other: Box<dyn std::error::Error> = "any other error".into();
    assert_eq!(quadcable_cli::exit_code(other.as_ref()), 1);
}

#[test]
fn the_default_output_is_the_workspace_under_cargo_else_the_current_folder() {
    let manifest = Path::new("/src/quadcable/cli");
    let ours = OsStr::new(env!("CARGO_PKG_NAME"));
    assert_eq!(
        default_out_parent_with(Some(ours), Some(manifest.as_os_str())),
        Path::new("/src/quadcable/target/sim")
    );
    let local = Path::new("quadcable-sim");
    // An installed binary: no cargo around it.
    assert_eq!(default_out_parent_with(None, None), local);
    // Run by cargo for another package (a build script, another crate's tests).
    assert_eq!(
        default_out_parent_with(Some(OsStr::new("other")), Some(manifest.as_os_str())),
        local
    );
    assert_eq!(default_out_parent_with(Some(ours), None), local);
    // The scenario's name is one sanitized component under the default folder.
    let mut cmd = SimCommand::new("paper-n5", None);
    cmd.default_parent = local.to_path_buf();
    assert_eq!(cmd.out_dir("../../etc"), local.join("etc"));
    assert_eq!(cmd.out_dir(".."), local.join("scenario"));
    cmd.out = Some(PathBuf::from("elsewhere"));
    assert_eq!(cmd.out_dir("../../etc"), Path::new("elsewhere"));
}
