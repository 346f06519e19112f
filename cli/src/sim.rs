//! `quadcable sim` (and `cargo xtask sim`): closed-loop simulation of a scenario with the
//! structure-preserving integrator of `quadcable-sim`. The library runs the scenario and formats
//! the CSV, the JSON report and the table; this module writes the files (into a fresh folder
//! beside the output folder, swapped into place when complete: [`folder`]), the figures
//! ([`crate::figures`]) and the progress bar ([`crate::progress`]).

use std::ffi::OsStr;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use quadcable_sim::plant::Implementation;
use quadcable_sim::report::{self, Runs, SimOptions};
use quadcable_sim::scenario::Scenario;
use quadcable_sim::SimError;

use crate::figures::{self, FigureError};
use crate::progress::Bar;

pub mod folder;

/// The committed scenarios (`quadcable_sim::scenario::COMMITTED`), comma-separated.
fn committed_names() -> String {
    let names: Vec<&str> = quadcable_sim::scenario::COMMITTED
        .iter()
        .map(|(name, _)| *name)
        .collect();
    names.join(", ")
}

/// The short help's list of the committed scenarios.
fn committed_list() -> String {
    format!(
        "Committed scenarios: {}. See --help for the file format, the files and the exit codes.",
        committed_names()
    )
}

/// The long help of `quadcable sim`, with the committed scenarios listed from
/// `quadcable_sim::scenario::COMMITTED`.
fn after_help() -> String {
    format!(
        "\
SCENARIO is a committed scenario ({}; paper-n5 is Section V, experiment-n1 Section VI in
simulation, the others track payload trajectories; waypoints-n5, waypoints-n5-hold fly a path
planned through waypoints, docs/planning.md), a path to a scenario file, or - for standard input.
A scenario file holds case-JSON \"params\" and \"state\" (the initial state), \"gains\"
{{k_x, k_v, k_q[], k_omega[], k_R_over_eps2, k_Omega_over_eps}}, \"x_d\", \"b1d\", \"t_final\",
optional \"controller\" (\"proposed\" | \"baseline\" | \"zero_input\"), \"compare_controller\",
\"impl\" (\"generated\" | \"reference\"), \"dt\" (fixed-step RKMK4; without it the adaptive
RKMK-DP5(4) with \"rtol\", \"atol\"), \"record_every\", \"snapshot_times\", \"allow_compression\"
(docs/simulation.md). Tracking scenarios: \"trajectory\" and \"heading\"
(docs/trajectory-json.md) in place of x_d and b1d, controller \"tracking\" by default (set-point
controllers chase x_n(t) - L e3), \"state\" optional or \"on_trajectory\" (the flat state at
t = 0); \"control_period\" holds (f, M) (any controller). A link count without a compiled module
(up to 64) is traced and interpreted, which is slower. The summary adds final_payload_error,
max_payload_error, payload_error_rms, each sample payload_error.

Writes to DIR (default: target/sim/NAME of the workspace when run by cargo, as cargo xtask sim
does; else quadcable-sim/NAME in the current folder; NAME is the scenario's name made into one
plain folder name). The files go into a fresh hidden folder beside DIR, which replaces DIR when
every file is written; an existing DIR is replaced only if it holds nothing but the files of a
run. Files: trajectory.csv (and trajectory-<controller>.csv for the comparison),
fig2a-position.svg, fig2b-link-errors.svg, fig2c-angular-velocity.svg, fig2d-force.svg (the
paper's Fig. 2), fig3-snapshots.svg (Fig. 3), tensions.svg, fig6-deflection.svg (with a
comparison: Fig. 6) and summary.json; a tracking scenario (trajectory, heading) writes
payload-path.svg (top and side views against the reference) and payload-error.svg (log scale,
every run) instead of fig6. Every sample time is also a row of the CSV. Prints the summary table,
or with --json one JSON object {{valid, summary: {{final_position_error, final_e_q, final_e_omega,
final_e_R, min_tension, max_tension, settling_time, valid, compression?}}, samples: [{{t,
position_error, e_q, e_omega, e_R, tension_min, tension_max, f}}, ...], comparison?}}. Settling
time: the last time |x - x_d| is above 2% of its peak over the run, or 1e-6 m if larger (null
if still above at t_final).

A cable cannot push: a run whose link tension goes negative stops there, its files still
written and its summary marked \"valid\": false, and the command exits with code 3 (unless the
scenario says \"allow_compression\": true, rigid rods). A tracking scenario's cable is checked
taut along all of [0, t_final] before it runs. Limits (docs/simulation.md): at most 1e7 steps and
100000 recorded points per run. Exit code 0 on success, 1 on any error (nothing is written), 2 on
a usage error, 3 for a run stopped in compression.",
        committed_names()
    )
}

/// Which implementation runs the dynamics and the proposed controller.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ImplArg {
    /// The generated code through its slice entry points (what firmware runs).
    Generated,
    /// The reference model and reference controllers, the tracking one fed by the independent
    /// flat map (slow; for cross-checks).
    Reference,
}

/// Arguments of `quadcable sim`.
#[derive(clap::Args, Debug)]
#[command(after_help = committed_list(), after_long_help = after_help())]
pub struct SimArgs {
    /// A committed scenario name (listed by --help), a path to a scenario file (relative to the
    /// current folder), or `-` for standard input.
    #[arg(value_name = "SCENARIO")]
    pub scenario: String,
    /// Duration in seconds (overrides the scenario's t_final).
    #[arg(long, value_name = "T")]
    pub t_final: Option<f64>,
    /// Output directory for the CSV and SVG files (default target/sim/NAME of the workspace when
    /// run by cargo, else quadcable-sim/NAME in the current folder); replaced as a whole.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print one JSON object (summary and samples) instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Spacing of the reported samples in seconds (t = 0 and t_final always included).
    #[arg(long, value_name = "DT", default_value_t = 0.1)]
    pub sample_every: f64,
    /// Implementation (overrides the scenario's "impl").
    #[arg(long = "impl", value_name = "IMPL", value_enum)]
    pub implementation: Option<ImplArg>,
    /// Fixed-step RKMK4 with this step in seconds (overrides the scenario's integrator).
    #[arg(long, value_name = "DT")]
    pub dt: Option<f64>,
}

/// Everything that can stop `quadcable sim`.
#[derive(Debug, thiserror::Error)]
pub enum SimCommandError {
    /// The scenario, an option or the simulation failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// An output file or directory could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Output {
        /// The path.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A figure could not be drawn.
    #[error(transparent)]
    Figure(#[from] FigureError),
}

/// What `quadcable sim` does: the scenario and its overrides, where the files go, what it prints.
#[derive(Clone, Debug, PartialEq)]
pub struct SimCommand {
    /// The scenario and the overrides of its settings.
    pub options: SimOptions,
    /// Output directory (`--out DIR`); `None`: the scenario's folder in `default_parent`.
    pub out: Option<PathBuf>,
    /// The folder of the default output directories ([`default_out_parent`]).
    pub default_parent: PathBuf,
    /// Print one JSON object instead of the table.
    pub json: bool,
    /// Draw a progress bar when standard error is a terminal and the run takes a moment.
    pub progress: bool,
}

impl SimCommand {
    /// The command for a scenario with every default, writing to `out`, without progress bar.
    pub fn new(scenario: impl Into<String>, out: Option<PathBuf>) -> Self {
        SimCommand {
            options: SimOptions::new(scenario),
            out,
            default_parent: default_out_parent(),
            json: false,
            progress: false,
        }
    }

    /// The output folder of scenario `name`: `--out DIR`, else `default_parent` joined with
    /// the scenario's sanitized name ([`folder::folder_name`]).
    pub fn out_dir(&self, name: &str) -> PathBuf {
        self.out
            .clone()
            .unwrap_or_else(|| self.default_parent.join(folder::folder_name(name)))
    }
}

/// What the command produced.
#[derive(Debug)]
pub struct SimOutput {
    /// Text for standard output (the table, or the JSON object).
    pub stdout: String,
    /// Warnings for standard error.
    pub warnings: Vec<String>,
    /// Files written, in order.
    pub files: Vec<PathBuf>,
    /// The scenario as run (overrides applied).
    pub scenario: Scenario,
    /// The runs.
    pub runs: Runs,
}

/// The folder, under the current one, of the default output directories when not run by cargo.
pub const DEFAULT_OUT_FOLDER: &str = "quadcable-sim";

/// The folder of the default output directories: `target/sim` of the workspace when cargo runs
/// this binary (`cargo xtask sim`, `cargo run`, the CLI's tests: cargo sets `CARGO_PKG_NAME` and
/// `CARGO_MANIFEST_DIR` for the run), else `quadcable-sim` in the current folder (an installed
/// `quadcable`, run from anywhere).
pub fn default_out_parent() -> PathBuf {
    default_out_parent_with(
        std::env::var_os("CARGO_PKG_NAME").as_deref(),
        std::env::var_os("CARGO_MANIFEST_DIR").as_deref(),
    )
}

/// [`default_out_parent`] with the environment given: the package cargo runs and its folder.
fn default_out_parent_with(package: Option<&OsStr>, manifest_dir: Option<&OsStr>) -> PathBuf {
    let workspace = match (package, manifest_dir) {
        (Some(p), Some(dir)) if p == env!("CARGO_PKG_NAME") => Path::new(dir).parent(),
        _ => None,
    };
    match workspace {
        Some(root) => root.join("target").join("sim"),
        None => PathBuf::from(DEFAULT_OUT_FOLDER),
    }
}

/// Writes `bytes` to `dir/name` through a temporary file and a rename (`quadcable plan`'s
/// files; a run of `sim` writes into its staging folder instead).
pub fn write_atomic(dir: &Path, name: &str, bytes: &[u8]) -> Result<PathBuf, SimCommandError> {
    let path = dir.join(name);
    let tmp = dir.join(format!(".{name}.tmp.{}", std::process::id()));
    let out = |source| SimCommandError::Output {
        path: path.clone(),
        source,
    };
    if let Err(e) = std::fs::write(&tmp, bytes) {
        let _ = std::fs::remove_file(&tmp);
        return Err(out(e));
    }
    std::fs::rename(&tmp, &path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        out(e)
    })?;
    Ok(path)
}

fn folder_error(e: folder::FolderError) -> SimCommandError {
    SimCommandError::Output {
        path: e.path,
        source: e.source,
    }
}

/// Runs `quadcable sim`: simulate, write the files into a fresh folder beside the output
/// folder, swap it into place, format the report.
pub fn execute(cmd: &SimCommand) -> Result<SimOutput, SimCommandError> {
    let opts = &cmd.options;
    let s = report::prepare_with(opts, crate::interpreter::provider())?;
    let staging = folder::Staging::new(&cmd.out_dir(&s.name)).map_err(folder_error)?;

    let start = Instant::now();
    let runs = {
        let mut bar = Bar::new(cmd.progress);
        report::run(&s, opts.sample_every, &mut |p| {
            bar.update(p.controller.name(), p.fraction())
        })?
    };
    let wall = start.elapsed();

    let write = |name: &str, bytes: &[u8]| staging.write(name, bytes).map_err(folder_error);
    let mut files = Vec::new();
    let primary = &runs.primary;
    files.push(write(
        "trajectory.csv",
        report::trajectory_csv(primary).as_bytes(),
    )?);
    if let Some(c) = &runs.comparison {
        let name = format!("trajectory-{}.csv", c.controller.name());
        files.push(write(&name, report::trajectory_csv(c).as_bytes())?);
    }
    let svgs: Vec<(&str, String)> = vec![
        ("fig2a-position.svg", figures::position(primary)?),
        ("fig2b-link-errors.svg", figures::link_errors(primary)?),
        (
            "fig2c-angular-velocity.svg",
            figures::angular_velocity(primary)?,
        ),
        ("fig2d-force.svg", figures::force(primary)?),
        (
            "fig3-snapshots.svg",
            figures::snapshots(primary, &s.params.li)?,
        ),
        ("tensions.svg", figures::tensions(primary)?),
    ];
    for (name, svg) in svgs {
        files.push(write(name, svg.as_bytes())?);
    }
    if s.tracking.is_some() {
        let label = |c: quadcable_sim::plant::Controller| match c {
            quadcable_sim::plant::Controller::Tracking => "tracking".to_string(),
            other => format!("{} (chasing x_n(t) - L e3)", other.name()),
        };
        let labelled: Vec<(String, &quadcable_sim::run::Trajectory)> = runs
            .all()
            .into_iter()
            .map(|tr| (label(tr.controller), tr))
            .collect();
        let refs: Vec<(&str, &quadcable_sim::run::Trajectory)> =
            labelled.iter().map(|(l, tr)| (l.as_str(), *tr)).collect();
        let svg = figures::payload_path(&refs)?;
        files.push(write("payload-path.svg", svg.as_bytes())?);
        let svg = figures::payload_error(&refs)?;
        files.push(write("payload-error.svg", svg.as_bytes())?);
    } else if let Some([first, second]) = runs.comparison_pair() {
        let svg = figures::deflection_comparison(first, second)?;
        files.push(write("fig6-deflection.svg", svg.as_bytes())?);
    }
    let summary = report::report_json(&s, opts.sample_every, &runs, &files);
    let text = serde_json::to_string_pretty(&summary).unwrap_or_else(|_| summary.to_string());
    files.push(write("summary.json", text.as_bytes())?);
    staging.publish().map_err(folder_error)?;

    let dir = cmd.out_dir(&s.name);
    let warnings = runs.warnings();
    let stdout = if cmd.json {
        let report = report::report_json(&s, opts.sample_every, &runs, &files);
        format!("{report}\n")
    } else {
        let mut t = report::summary_table(&s, &runs, wall);
        let _ = writeln!(t, "files in {}:", dir.display());
        for f in &files {
            if let Some(name) = f.file_name() {
                let _ = writeln!(t, "  {}", name.to_string_lossy());
            }
        }
        t
    };
    Ok(SimOutput {
        stdout,
        warnings,
        files,
        scenario: s,
        runs,
    })
}

/// The exit code of a run that stopped because a link of the cable went into compression
/// (its files are written, its summary marked invalid); 1 is any error, 2 a usage error.
pub const EXIT_COMPRESSION: u8 = 3;

/// A run stopped where a link of the cable went into compression: not an error of the input,
/// but no valid result either (exit code [`EXIT_COMPRESSION`]).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Compressed(pub String);

/// Runs the command: prints the table or the JSON on stdout, warnings on stderr; a run that
/// went into compression is the error [`Compressed`], after everything is written.
pub fn run(args: SimArgs) -> Result<(), Box<dyn std::error::Error>> {
    let cmd = SimCommand {
        options: SimOptions {
            scenario: args.scenario,
            t_final: args.t_final,
            sample_every: args.sample_every,
            implementation: args.implementation.map(|i| match i {
                ImplArg::Generated => Implementation::Generated,
                ImplArg::Reference => Implementation::Reference,
            }),
            dt: args.dt,
        },
        out: args.out,
        default_parent: default_out_parent(),
        json: args.json,
        progress: true,
    };
    let out = execute(&cmd)?;
    for w in &out.warnings {
        eprintln!("warning: {w}");
    }
    print!("{}", out.stdout);
    match out.runs.stopped() {
        Some((controller, c)) => Err(Box::new(Compressed(report::compression_text(
            controller, &c,
        )))),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use quadcable_sim::plant::Controller;
    use serde_json::Value;

    /// A scratch folder under the system's temporary folder, removed when dropped.
    struct Scratch(PathBuf);

    impl Scratch {
        fn new(tag: &str) -> Self {
            let dir = std::env::temp_dir()
                .join(format!("quadcable-cli-sim-{}-{tag}", std::process::id()));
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
        assert!(
            out.stdout.contains("baseline (Case I)") && out.stdout.contains("proposed (Case II)")
        );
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
        let readme = include_str!("../../README.md");
        let doc = include_str!("../../docs/simulation.md");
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
        assert_eq!(crate::exit_code(&err), EXIT_COMPRESSION);
        assert_eq!(EXIT_COMPRESSION, 3);
        assert!(err.to_string().contains("allow_compression"), "{err}");
        let other: Box<dyn std::error::Error> = "any other error".into();
        assert_eq!(crate::exit_code(other.as_ref()), 1);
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
}
