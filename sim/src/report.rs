//! The report of `quadcable sim`: the options a run takes, the runs of a scenario (its
//! controller and its comparison controller) with a progress observer, and the text the command
//! prints and writes: the trajectory CSV, the JSON report (`--json`, `summary.json`), the summary
//! table and the warnings.
//!
//! Nothing here writes a file, draws a figure or a progress bar: the command line does that with
//! these data (`cli/src/sim.rs`, `cli/src/figures.rs`, `cli/src/progress.rs`).

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Duration;

use serde_json::{json, Value};

use quadcable_verify::case::{slice_params, Num};

use crate::error::SimError;
use crate::flat::flat_point_with;
use crate::functions::Provider;
use crate::plant::{Controller, Implementation};
use crate::run::{
    run_scenario, Compression, RunConfig, Trajectory, DEFAULT_SAMPLE_EVERY, SETTLING_FRACTION,
};
use crate::scenario::{
    check_settings, load_with, Method, Names, Scenario, ScenarioError, MAX_RECORDS,
};
use crate::slack::check_taut;

/// What `quadcable sim` runs: the scenario and the overrides of its settings.
#[derive(Clone, Debug, PartialEq)]
pub struct SimOptions {
    /// A committed scenario name or a path to a scenario file (relative to the current folder).
    pub scenario: String,
    /// Overrides the scenario's `t_final`.
    pub t_final: Option<f64>,
    /// Spacing of the reported samples (s).
    pub sample_every: f64,
    /// Overrides the scenario's implementation.
    pub implementation: Option<Implementation>,
    /// Overrides the integration method with fixed-step RKMK4 at this step.
    pub dt: Option<f64>,
}

impl SimOptions {
    /// Options for a scenario with every default.
    pub fn new(scenario: impl Into<String>) -> Self {
        SimOptions {
            scenario: scenario.into(),
            t_final: None,
            sample_every: DEFAULT_SAMPLE_EVERY,
            implementation: None,
            dt: None,
        }
    }
}

fn option_err(name: &str, value: f64, reason: &str) -> SimError {
    SimError::Option {
        name: name.into(),
        value: Num(value).to_string(),
        reason: reason.into(),
    }
}

/// Loads the scenario of `opts` and applies the overrides, refusing a bad option with an error
/// that names it; a tracking scenario's cable is checked taut along `[0, t_final]`
/// ([`crate::slack`]) before it runs.
pub fn prepare(opts: &SimOptions) -> Result<Scenario, SimError> {
    prepare_with(opts, None)
}

/// [`prepare`] with a provider of the generated functions for a link count without a compiled
/// module ([`crate::scenario::parse_scenario_with`]).
pub fn prepare_with(
    opts: &SimOptions,
    provider: Option<(&'static str, Provider)>,
) -> Result<Scenario, SimError> {
    if !(opts.sample_every.is_finite() && opts.sample_every > 0.0) {
        return Err(option_err(
            "--sample-every",
            opts.sample_every,
            "must be a positive number of seconds",
        ));
    }
    let mut s = load_with(&opts.scenario, provider)?;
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
    let names = Names {
        t_final: if opts.t_final.is_some() {
            "--t-final"
        } else {
            "t_final"
        },
        dt: if opts.dt.is_some() { "--dt" } else { "dt" },
    };
    check_settings(&s, &names).map_err(|(name, value, reason)| SimError::Option {
        name: name.into(),
        value,
        reason,
    })?;
    if s.t_final / opts.sample_every > MAX_RECORDS as f64 {
        return Err(SimError::Option {
            name: "--sample-every".into(),
            value: Num(opts.sample_every).to_string(),
            reason: format!(
                "{} / --sample-every = {} samples, more than the limit of {MAX_RECORDS} \
                 recorded points (every sample is also a row of the CSV)",
                names.t_final,
                Num((s.t_final / opts.sample_every).ceil())
            ),
        });
    }
    if let Some(i) = opts.implementation {
        s.implementation = i;
    }
    check_cable(&s)?;
    Ok(s)
}

/// A tracking scenario's cable taut along `[0, t_final]` (with the generated flat map; a
/// scenario nobody evaluates the flat map of fails when it runs).
fn check_cable(s: &Scenario) -> Result<(), SimError> {
    let (Some(tr), Some(f)) = (&s.tracking, s.functions.get()) else {
        return Ok(());
    };
    let n = s.params.links();
    let params = slice_params(&s.params);
    let mut at = |t: f64| flat_point_with(f, n, &params, &tr.trajectory, &tr.heading, t);
    check_taut(&tr.trajectory, &[0.0, s.t_final], &mut at, &mut |_| {}).map_err(|e| {
        SimError::Scenario(ScenarioError {
            source_name: s.name.clone(),
            field: "trajectory".into(),
            value: format!("(over [0, {}] s)", Num(s.t_final)),
            reason: e.to_string(),
        })
    })?;
    Ok(())
}

/// How far the runs of a scenario have got; passed to the observer of [`run`] after every
/// accepted step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// The controller of the run in progress.
    pub controller: Controller,
    /// Simulated time done, over all runs of the scenario (s).
    pub done: f64,
    /// Simulated time of all runs together (s).
    pub total: f64,
}

impl Progress {
    /// The fraction done, `0` to `1`.
    pub fn fraction(&self) -> f64 {
        self.done / self.total.max(1e-12)
    }
}

/// The runs of a scenario: its controller and, if it has one, its comparison controller from the
/// same start.
#[derive(Clone, Debug, PartialEq)]
pub struct Runs {
    /// The run of the scenario's `controller`.
    pub primary: Trajectory,
    /// The run of its `compare_controller`.
    pub comparison: Option<Trajectory>,
}

impl Runs {
    /// The runs, the primary first.
    pub fn all(&self) -> Vec<&Trajectory> {
        let mut runs = vec![&self.primary];
        runs.extend(self.comparison.as_ref());
        runs
    }

    /// The two runs of Fig. 6 with their labels, Case I (the baseline) first; `None` without a
    /// comparison.
    pub fn comparison_pair(&self) -> Option<[(&'static str, &Trajectory); 2]> {
        let c = self.comparison.as_ref()?;
        let p = &self.primary;
        let (a, b) = match c.controller {
            Controller::Baseline => (c, p),
            _ => (p, c),
        };
        Some([(case_label(a.controller), a), (case_label(b.controller), b)])
    }

    /// The warnings of every run (slack cable, controller fall-backs).
    pub fn warnings(&self) -> Vec<String> {
        self.all().into_iter().flat_map(warnings).collect()
    }

    /// The first run that stopped because a link of the cable went into compression.
    pub fn stopped(&self) -> Option<(Controller, Compression)> {
        self.all()
            .into_iter()
            .find_map(|tr| tr.stopped.map(|c| (tr.controller, c)))
    }
}

/// Runs the scenario's controller and then its comparison controller (if any), each over
/// `[0, s.t_final]` with samples every `sample_every` s. `progress` is called after every
/// accepted step of either run.
pub fn run(
    s: &Scenario,
    sample_every: f64,
    progress: &mut dyn FnMut(Progress),
) -> Result<Runs, SimError> {
    let cfg = RunConfig::from_scenario(s, sample_every);
    let runs = 1.0 + f64::from(u8::from(s.compare.is_some()));
    let total = runs * s.t_final;
    let mut phase = |controller: Controller, offset: f64| {
        let t_final = s.t_final;
        let mut observe = |t: f64| {
            progress(Progress {
                controller,
                done: offset + t.min(t_final),
                total,
            })
        };
        run_scenario(s, controller, &cfg, &mut observe)
    };
    let primary = phase(s.controller, 0.0)?;
    let comparison = match s.compare {
        Some(c) => Some(phase(c, s.t_final)?),
        None => None,
    };
    Ok(Runs {
        primary,
        comparison,
    })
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
    // A tracking run adds the moving set point, the payload and its reference.
    let tracking = tr.records.first().is_some_and(|r| r.payload_ref.is_some());
    if tracking {
        head.extend(v3("x_d"));
        head.extend(v3("x_n"));
        head.extend(v3("x_n_ref"));
        head.push("payload_error".into());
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
        let sm = r.to_sample();
        row.extend([sm.position_error, sm.e_q, sm.e_omega, sm.e_r, r.energy]);
        if let (true, Some(x_ref)) = (tracking, r.payload_ref) {
            row.extend(r.x_d.iter());
            row.extend(r.payload.iter());
            row.extend(x_ref.iter());
            row.push(r.payload_error.unwrap_or(f64::NAN));
        }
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
/// comparison run (if any) under `comparison`, and the files written.
pub fn report_json(s: &Scenario, sample_every: f64, runs: &Runs, files: &[PathBuf]) -> Value {
    let primary = &runs.primary;
    let cmp = runs.comparison.as_ref();
    let mut v = json!({
        "scenario": s.name,
        "n": s.params.links(),
        "controller": primary.controller.name(),
        "impl": s.implementation.name(),
        "functions": implementation_text(s),
        "integrator": s.method.describe(),
        "t_final": s.t_final,
        "sample_every": sample_every,
        "settling_band": primary.settling_band,
        "valid": runs.stopped().is_none(),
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

/// The label of a controller in a comparison (the paper's cases).
pub fn case_label(c: Controller) -> &'static str {
    match c {
        Controller::Proposed => "proposed (Case II)",
        Controller::Baseline => "baseline (Case I)",
        Controller::ZeroInput => "zero input",
        Controller::Tracking => "tracking (flat feed-forward)",
    }
}

/// The label of a run of a tracking scenario: the set-point controllers chase `x_n(t) - L e3`.
fn tracking_label(c: Controller) -> String {
    match c {
        Controller::Tracking => "tracking".into(),
        other => format!("{} (chasing)", other.name()),
    }
}

/// The implementation as the table and the report name it: `generated (compiled)`,
/// `generated (interpreted)`, `reference`.
fn implementation_text(s: &Scenario) -> String {
    match s.implementation {
        Implementation::Generated => format!("generated ({})", s.functions.how()),
        other => other.name().to_string(),
    }
}

/// The summary table; `wall` is the wall time of the runs.
pub fn summary_table(s: &Scenario, runs: &Runs, wall: Duration) -> String {
    let runs = runs.all();
    let mut t = String::new();
    let _ = writeln!(
        t,
        "scenario {}: n = {} link(s), {} dynamics and controller, {}, t_final = {} s",
        s.name,
        s.params.links(),
        implementation_text(s),
        s.method.describe(),
        Num(s.t_final)
    );
    for tr in &runs {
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
        if let Some(c) = &tr.stopped {
            let _ = writeln!(
                t,
                "  {}: STOPPED at t = {} s, link {} in compression (T_{} = {} N): invalid",
                tr.controller.name(),
                Num(c.t),
                c.link,
                c.link,
                Num(c.tension)
            );
        }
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
        if s.tracking.is_some() {
            tracking_label(c)
        } else if runs.len() > 1 {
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
    if s.tracking.is_some() {
        type Payload = fn(&Trajectory) -> Option<f64>;
        let rows: [(&str, Payload); 3] = [
            ("final payload error [m]", |r| r.summary.final_payload_error),
            ("max payload error [m]", |r| r.summary.max_payload_error),
            ("payload error RMS, 2nd half [m]", |r| {
                r.summary.payload_error_rms
            }),
        ];
        for (label, f) in rows {
            line(
                label,
                runs.iter()
                    .map(|r| f(r).map_or("-".into(), |v| format!("{v:.4e}")))
                    .collect(),
            );
        }
        if let Some(p) = s.control_period {
            let _ = writeln!(t, "\n(f, M) held over {p} s periods (zero-order hold)");
        }
    }
    let _ = writeln!(
        t,
        "\nsettling time: the last time |x - x_d| is above {}% of its peak over the run",
        SETTLING_FRACTION * 100.0
    );
    t
}

/// What stopped a run, in words.
pub fn compression_text(controller: Controller, c: &Compression) -> String {
    format!(
        "{}: link {} went into compression (T_{} = {} N) at t = {} s: a cable cannot push, \
         so the run stopped there and is marked invalid (\"valid\": false); a scenario of \
         rigid rods says \"allow_compression\": true",
        controller.name(),
        c.link,
        c.link,
        Num(c.tension),
        Num(c.t)
    )
}

fn warnings(tr: &Trajectory) -> Vec<String> {
    let mut w = Vec::new();
    if tr.summary.min_tension <= 0.0 && tr.stopped.is_none() {
        w.push(format!(
            "{}: minimum link tension {} N <= 0 (first at t = {} s): a cable would go slack \
             there (the links are rigid rods: \"allow_compression\": true)",
            tr.controller.name(),
            Num(tr.summary.min_tension),
            tr.stats
                .first_slack
                .map_or("?".into(), |t| Num(t).to_string())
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
