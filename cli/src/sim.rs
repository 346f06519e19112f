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
pub fn default_out_parent_with(package: Option<&OsStr>, manifest_dir: Option<&OsStr>) -> PathBuf {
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
