//! `cargo xtask sim`: runs a scenario (and its comparison controller), writes the trajectory CSV,
//! the SVG figures and `summary.json`, and formats the summary table or the JSON report.
//!
//! Files are written to a temporary name in the output directory and renamed into place, so a
//! reader never sees a half-written file.

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde_json::{json, Value};

use crate::error::SimError;
use crate::figures;
use crate::plant::{Controller, Implementation};
use crate::run::{run_scenario, RunConfig, Trajectory, DEFAULT_SAMPLE_EVERY, SETTLING_FRACTION};
use crate::scenario::{load, Method, Scenario};

/// Options of `cargo xtask sim`.
#[derive(Clone, Debug, PartialEq)]
pub struct SimOptions {
    /// A committed scenario name or a path to a scenario file.
    pub scenario: String,
    /// Overrides the scenario's `t_final`.
    pub t_final: Option<f64>,
    /// Output directory (default `target/sim/NAME` in the workspace).
    pub out: Option<PathBuf>,
    /// Print one JSON object instead of the table.
    pub json: bool,
    /// Spacing of the reported samples (s).
    pub sample_every: f64,
    /// Overrides the scenario's implementation.
    pub implementation: Option<Implementation>,
    /// Overrides the integration method with fixed-step RKMK4 at this step.
    pub dt: Option<f64>,
    /// Draw a progress bar when stderr is a terminal and the run takes more than a moment.
    pub progress: bool,
}

impl SimOptions {
    /// Options for a scenario with every default.
    pub fn new(scenario: impl Into<String>) -> Self {
        SimOptions {
            scenario: scenario.into(),
            t_final: None,
            out: None,
            json: false,
            sample_every: DEFAULT_SAMPLE_EVERY,
            implementation: None,
            dt: None,
            progress: false,
        }
    }
}

/// What a command produced.
#[derive(Clone, Debug)]
pub struct SimOutput {
    /// Text for standard output (the table, or the JSON object).
    pub stdout: String,
    /// Warnings for standard error.
    pub warnings: Vec<String>,
    /// Files written.
    pub files: Vec<PathBuf>,
    /// The scenario as run (overrides applied).
    pub scenario: Scenario,
    /// The main run.
    pub primary: Trajectory,
    /// The comparison run, if the scenario has one.
    pub comparison: Option<Trajectory>,
}

fn option_err(name: &str, value: f64, reason: &str) -> SimError {
    SimError::Option {
        name: name.into(),
        value: value.to_string(),
        reason: reason.into(),
    }
}

/// The default output directory: `target/sim/NAME` in the workspace.
pub fn default_out_dir(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("target")
        .join("sim")
        .join(name)
}

/// Writes `bytes` to `dir/name` through a temporary file and a rename.
pub fn write_atomic(dir: &Path, name: &str, bytes: &[u8]) -> Result<PathBuf, SimError> {
    let path = dir.join(name);
    let tmp = dir.join(format!(".{name}.tmp.{}", std::process::id()));
    let out = |source| SimError::Output {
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

/// The trajectory as CSV: time, state, command, tensions and the error measures.
pub fn trajectory_csv(tr: &Trajectory) -> String {
    let n = tr.records.first().map_or(0, |r| r.state.q.len());
    let mut head: Vec<String> = vec!["t".into()];
    fn v3(p: &str) -> Vec<String> {
        (1..=3).map(|k| format!("{p}{k}")).collect()
    }
    head.extend(v3("x"));
    head.extend(v3("v"));
    for r in 1..=3 {
        for c in 1..=3 {
            head.push(format!("R{r}{c}"));
        }
    }
    head.extend(v3("Omega"));
    for i in 1..=n {
        head.extend(v3(&format!("q{i}_")));
    }
    for i in 1..=n {
        head.extend(v3(&format!("omega{i}_")));
    }
    head.push("f".into());
    head.extend(v3("M"));
    head.extend(v3("Omega_c"));
    head.extend(v3("Omega_c_dot"));
    head.extend(v3("e_R"));
    head.extend(v3("e_Omega"));
    for i in 1..=n {
        head.push(format!("T{i}"));
    }
    for h in ["position_error", "e_q", "e_omega", "e_R_norm", "energy"] {
        head.push(h.into());
    }
    let mut out = head.join(",");
    out.push('\n');
    for r in &tr.records {
        let s = &r.state;
        let c = &r.command;
        let mut row: Vec<f64> = vec![r.t];
        row.extend(s.x.iter().chain(s.v.iter()));
        for i in 0..3 {
            for j in 0..3 {
                row.push(s.r[(i, j)]);
            }
        }
        row.extend(s.omega_body.iter());
        row.extend(s.q.iter().flat_map(|q| q.iter().copied()));
        row.extend(s.omega.iter().flat_map(|w| w.iter().copied()));
        row.push(c.f);
        row.extend(
            c.moment
                .iter()
                .chain(c.omega_c.iter())
                .chain(c.omega_c_dot.iter()),
        );
        row.extend(c.e_r.iter().chain(c.e_omega.iter()));
        row.extend(r.tension.iter());
        let sm = r.to_sample(&tr.x_d);
        row.extend([sm.position_error, sm.e_q, sm.e_omega, sm.e_r, r.energy]);
        let cells: Vec<String> = row.iter().map(|v| v.to_string()).collect();
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

fn run_json(tr: &Trajectory) -> Value {
    json!({
        "controller": tr.controller.name(),
        "summary": tr.summary,
        "samples": tr.samples,
    })
}

/// The `--json` report: `summary` and `samples` of the main run at the top level, the
/// comparison run (if any) under `comparison`.
pub fn report_json(
    s: &Scenario,
    sample_every: f64,
    primary: &Trajectory,
    cmp: Option<&Trajectory>,
    files: &[PathBuf],
) -> Value {
    let mut v = json!({
        "scenario": s.name,
        "n": s.params.links(),
        "controller": primary.controller.name(),
        "impl": s.implementation.name(),
        "integrator": s.method.describe(),
        "t_final": s.t_final,
        "sample_every": sample_every,
        "settling_band": primary.settling_band,
        "summary": primary.summary,
        "samples": primary.samples,
        "files": files.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
    });
    if let (Some(c), Some(obj)) = (cmp, v.as_object_mut()) {
        let mut cj = run_json(c);
        if let Some(o) = cj.as_object_mut() {
            o.insert("settling_band".into(), json!(c.settling_band));
        }
        obj.insert("comparison".into(), cj);
    }
    v
}

fn fmt_opt(v: Option<f64>, unit: &str) -> String {
    match v {
        Some(t) => format!("{t:.3} {unit}"),
        None => "not settled".into(),
    }
}

fn case_label(c: Controller) -> &'static str {
    match c {
        Controller::Proposed => "proposed (Case II)",
        Controller::Baseline => "baseline (Case I)",
        Controller::ZeroInput => "zero input",
    }
}

/// The summary table.
pub fn summary_table(s: &Scenario, runs: &[&Trajectory], wall: Duration) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "scenario {}: n = {} link(s), {} dynamics and controller, {}, t_final = {} s",
        s.name,
        s.params.links(),
        s.implementation.name(),
        s.method.describe(),
        s.t_final
    );
    for tr in runs {
        let st = &tr.stats;
        let _ = writeln!(
            t,
            "  {}: {} steps ({} rejected), {} evaluations; max | |q_i| - 1 | = {:.1e}, \
             max |q_i . omega_i| = {:.1e}, max ||R^T R - I|| = {:.1e}",
            tr.controller.name(),
            st.steps,
            st.rejected,
            st.evaluations,
            st.manifold.unit,
            st.manifold.tangent,
            st.manifold.rotation
        );
    }
    let _ = writeln!(t, "  wall time {:.2} s", wall.as_secs_f64());
    let _ = writeln!(t);
    let w = 34;
    let mut line = |label: &str, cells: Vec<String>| {
        let _ = write!(t, "{label:<w$}");
        for c in cells {
            let _ = write!(t, "  {c:>22}");
        }
        let _ = writeln!(t);
    };
    let label = |c: Controller| {
        if runs.len() > 1 {
            case_label(c).to_string()
        } else {
            c.name().to_string()
        }
    };
    line("", runs.iter().map(|r| label(r.controller)).collect());
    line(
        "settling band (2% of peak) [m]",
        runs.iter()
            .map(|r| format!("{:.4e}", r.settling_band))
            .collect(),
    );
    line(
        "settling time",
        runs.iter()
            .map(|r| fmt_opt(r.summary.settling_time, "s"))
            .collect(),
    );
    type Figure = fn(&Trajectory) -> f64;
    let rows: [(&str, Figure); 6] = [
        ("final |x - x_d| [m]", |r| r.summary.final_position_error),
        ("final e_q", |r| r.summary.final_e_q),
        ("final e_omega [rad/s]", |r| r.summary.final_e_omega),
        ("final |e_R|", |r| r.summary.final_e_r),
        ("min tension [N]", |r| r.summary.min_tension),
        ("max tension [N]", |r| r.summary.max_tension),
    ];
    for (label, f) in rows {
        line(
            label,
            runs.iter().map(|r| format!("{:.4e}", f(r))).collect(),
        );
    }
    let _ = writeln!(
        t,
        "\nsettling time: the last time |x - x_d| is above {}% of its peak over the run",
        SETTLING_FRACTION * 100.0
    );
    t
}

fn warnings(tr: &Trajectory) -> Vec<String> {
    let mut w = Vec::new();
    if tr.summary.min_tension <= 0.0 {
        w.push(format!(
            "{}: minimum link tension {:.4e} N <= 0 (first at t = {} s): the cable goes slack \
             there and the rigid-link model does not hold",
            tr.controller.name(),
            tr.summary.min_tension,
            tr.stats
                .first_slack
                .map_or("?".into(), |t| format!("{t:.4}"))
        ));
    }
    if tr.stats.degenerate_commands > 0 {
        w.push(format!(
            "{}: the controller fell back at {} step(s) (|A| ~ 0 or b1d parallel to b3c)",
            tr.controller.name(),
            tr.stats.degenerate_commands
        ));
    }
    w
}

struct Progress {
    bar: Option<ProgressBar>,
    start: Instant,
    shown: bool,
    t_final: f64,
    offset: f64,
    total: f64,
}

impl Progress {
    fn new(enabled: bool, total: f64) -> Self {
        let bar = (enabled && std::io::stderr().is_terminal()).then(|| {
            let bar = ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::hidden());
            if let Ok(style) = ProgressStyle::with_template(
                "{msg} [{bar:40.cyan/blue}] {percent:>3}% {elapsed_precise} (eta {eta})",
            ) {
                bar.set_style(style.progress_chars("=> "));
            }
            bar
        });
        Progress {
            bar,
            start: Instant::now(),
            shown: false,
            t_final: 1.0,
            offset: 0.0,
            total,
        }
    }

    fn phase(&mut self, label: &str, offset: f64, t_final: f64) {
        self.offset = offset;
        self.t_final = t_final;
        if let Some(b) = &self.bar {
            b.set_message(label.to_string());
        }
    }

    fn update(&mut self, t: f64) {
        let Some(bar) = &self.bar else { return };
        if !self.shown && self.start.elapsed() > Duration::from_millis(300) {
            bar.set_draw_target(ProgressDrawTarget::stderr());
            self.shown = true;
        }
        let frac = (self.offset + t.min(self.t_final)) / self.total.max(1e-12);
        bar.set_position((1000.0 * frac).round() as u64);
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// Runs `cargo xtask sim` with `opts`: simulate, write the files, format the report.
pub fn run(opts: &SimOptions) -> Result<SimOutput, SimError> {
    if !(opts.sample_every.is_finite() && opts.sample_every > 0.0) {
        return Err(option_err(
            "--sample-every",
            opts.sample_every,
            "must be a positive number of seconds",
        ));
    }
    let mut s = load(&opts.scenario)?;
    if let Some(t) = opts.t_final {
        if !(t.is_finite() && t > 0.0) {
            return Err(option_err(
                "--t-final",
                t,
                "must be a positive number of seconds",
            ));
        }
        s.t_final = t;
    }
    if let Some(dt) = opts.dt {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(option_err(
                "--dt",
                dt,
                "must be a positive number of seconds",
            ));
        }
        s.method = Method::Rkmk4 { dt };
    }
    if let Method::Rkmk4 { dt } = s.method {
        if dt > s.t_final {
            return Err(option_err(
                "dt",
                dt,
                &format!("is longer than t_final = {}", s.t_final),
            ));
        }
    }
    if let Some(i) = opts.implementation {
        s.implementation = i;
    }
    let dir = opts.out.clone().unwrap_or_else(|| default_out_dir(&s.name));
    std::fs::create_dir_all(&dir).map_err(|source| SimError::Output {
        path: dir.clone(),
        source,
    })?;

    let cfg = RunConfig::from_scenario(&s, opts.sample_every);
    let start = Instant::now();
    let runs = 1.0 + f64::from(u8::from(s.compare.is_some()));
    let mut progress = Progress::new(opts.progress, runs * s.t_final);
    progress.phase(s.controller.name(), 0.0, s.t_final);
    let primary = run_scenario(&s, s.controller, &cfg, &mut |t| progress.update(t));
    let primary = match primary {
        Ok(p) => p,
        Err(e) => {
            progress.finish();
            return Err(e);
        }
    };
    let comparison = match s.compare {
        Some(c) => {
            progress.phase(c.name(), s.t_final, s.t_final);
            let r = run_scenario(&s, c, &cfg, &mut |t| progress.update(t));
            progress.finish();
            Some(r?)
        }
        None => {
            progress.finish();
            None
        }
    };
    let wall = start.elapsed();

    let mut files = Vec::new();
    files.push(write_atomic(
        &dir,
        "trajectory.csv",
        trajectory_csv(&primary).as_bytes(),
    )?);
    if let Some(c) = &comparison {
        let name = format!("trajectory-{}.csv", c.controller.name());
        files.push(write_atomic(&dir, &name, trajectory_csv(c).as_bytes())?);
    }
    let svgs: Vec<(&str, String)> = vec![
        ("fig2a-position.svg", figures::position(&primary)?),
        ("fig2b-link-errors.svg", figures::link_errors(&primary)?),
        (
            "fig2c-angular-velocity.svg",
            figures::angular_velocity(&primary)?,
        ),
        ("fig2d-force.svg", figures::force(&primary)?),
        (
            "fig3-snapshots.svg",
            figures::snapshots(&primary, &s.params.li)?,
        ),
        ("tensions.svg", figures::tensions(&primary)?),
    ];
    for (name, svg) in svgs {
        files.push(write_atomic(&dir, name, svg.as_bytes())?);
    }
    if let Some(c) = &comparison {
        let (first, second) = match (c.controller, primary.controller) {
            (Controller::Baseline, _) => (
                (case_label(c.controller), c),
                (case_label(primary.controller), &primary),
            ),
            _ => (
                (case_label(primary.controller), &primary),
                (case_label(c.controller), c),
            ),
        };
        let svg = figures::deflection_comparison(first, second)?;
        files.push(write_atomic(&dir, "fig6-deflection.svg", svg.as_bytes())?);
    }
    let report = report_json(&s, opts.sample_every, &primary, comparison.as_ref(), &files);
    let text = serde_json::to_string_pretty(&report).unwrap_or_else(|_| report.to_string());
    files.push(write_atomic(&dir, "summary.json", text.as_bytes())?);

    let mut warn = warnings(&primary);
    if let Some(c) = &comparison {
        warn.extend(warnings(c));
    }
    let stdout = if opts.json {
        let report = report_json(&s, opts.sample_every, &primary, comparison.as_ref(), &files);
        format!("{report}\n")
    } else {
        let mut runs: Vec<&Trajectory> = vec![&primary];
        runs.extend(comparison.as_ref());
        let mut t = summary_table(&s, &runs, wall);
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
        warnings: warn,
        files,
        scenario: s,
        primary,
        comparison,
    })
}
