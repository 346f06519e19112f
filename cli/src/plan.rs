//! `quadcable plan FILE [--json] [--out DIR]` (and `cargo xtask plan`): a payload path through
//! waypoints (`docs/planning.md`). Reads `{params, trajectory: {"kind": "waypoints", ...},
//! heading}`, plans it (durations from limits when it gives limits), checks its feasibility
//! along the whole path with the flat map (generated for committed link counts, the traced model
//! interpreted for the others), prints the durations, the cost and the feasibility table, and
//! writes the trajectory JSON that `flat` and `sim` take, the report and the figures.
//!
//! Everything is computed before anything is written; each file is written whole (a temporary
//! name, then a rename).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use quadcable_plan::{report, FlatOracle, Limits, Margins, PlanError, Report, Sample, Timing};
use quadcable_sim::waypoints::{Evaluate, LayoutAllocator, LayoutOracle};
use quadcable_verify::case::Case;
use quadcable_verify::trajectory::{
    parse_document, parse_own_heading, parse_params, Heading, Trajectory, TrajectoryError,
};
use quadcable_verify::waypoints::{self, Spec, Waypoints, WaypointsError};
use quadcable_verify::Params;
use serde_json::{json, Value};

use crate::figures::FigureError;
use crate::sim::{write_atomic, SimCommandError};

const AFTER_HELP: &str = "\
Input: FILE (or `-` for standard input) is one JSON object {\"params\", \"trajectory\",
\"heading\"}: params as in docs/case-json.md, a trajectory of kind \"waypoints\"
(docs/trajectory-json.md: \"points\" [[x, y, z] or {\"position\", \"velocity\",
\"acceleration\", \"yaw\", \"time\"}], and one timing: \"times\", \"durations\", \"duration\",
\"limits\" {\"thrust\": [f_min, f_max], \"tension_min\", \"tilt_max\", \"omega_max\",
\"heading_min\"} or a time at the waypoints; optional \"start\", \"smoothness\" (default 2n + 4),
\"cost_derivative\" (default 4: minimum snap)), and a heading (a vector, {\"kind\": \"yaw_rate\",
...}, or {\"kind\": \"waypoints\"} for a yaw at every waypoint).

With limits, the durations are the distance rule scaled by the smallest factor that meets them
(within 0.1 %); otherwise the plan is checked against the default margins (tension 5 % of the
tip link's hover tension, |b3 x b1d| >= 0.1). Feasibility: every segment at 4N + 1 local times
(N the degree), the worst of each quantity refined by golden-section search.

Output: the table (or with --json one JSON object: n, smoothness, degree, cost_derivative,
times, durations, cost, allocation, feasibility, failure, files). Writes to DIR (default
target/plan/STEM of the workspace when run by cargo, else quadcable-plan/STEM in the current
folder, STEM the input file's name): trajectory.json (a quadcable flat request: params, the
planned trajectory with its times, heading, times every 0.1 s; its trajectory and heading go
into a scenario for quadcable sim), report.json (the --json object), plan-path.svg (top and side
views, waypoints marked), plan-tensions.svg (every link, the margin), plan-thrust.svg (with its
bounds), plan-attitude.svg (tilt and |Omega|, with their limits).

Errors name the field; an infeasible plan (explicitly timed) is written and reported, and exits
non-zero.";

/// Arguments of `quadcable plan`.
#[derive(clap::Args, Debug)]
#[command(after_long_help = AFTER_HELP)]
pub struct PlanArgs {
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Output directory (default target/plan/STEM of the workspace when run by cargo, else
    /// quadcable-plan/STEM in the current folder).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// The plan request `{params, trajectory, heading}`, or `-` for standard input.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
}

/// Why `quadcable plan` failed.
#[derive(Debug, thiserror::Error)]
pub enum PlanCommandError {
    /// The input could not be read.
    #[error("cannot read {what}: {reason}")]
    Read {
        /// The file or standard input.
        what: String,
        /// The I/O error.
        reason: String,
    },
    /// The request was refused (names the field).
    #[error("{0}")]
    Request(#[from] TrajectoryError),
    /// The waypoints were refused (names the field).
    #[error("{0}")]
    Waypoints(#[from] WaypointsError),
    /// More links than the generator traces.
    #[error("params.mi: n = {n} links is out of range (1..={max})")]
    Links {
        /// The link count of the request.
        n: usize,
        /// The largest traced link count.
        max: usize,
    },
    /// A file could not be written.
    #[error(transparent)]
    Output(#[from] SimCommandError),
    /// A figure could not be drawn.
    #[error(transparent)]
    Figure(#[from] FigureError),
    /// The explicitly timed plan breaks a limit (everything was written).
    #[error("the plan is not feasible: {0}")]
    Infeasible(String),
}

/// The flat map for `n` links in its layout: the generated module, or the traced model
/// interpreted (1..=64 links, `crate::interpreter`).
pub fn evaluator<'a>(n: usize) -> Option<Box<Evaluate<'a>>> {
    let functions = crate::interpreter::functions(n).ok()?;
    functions.get()?;
    Some(Box::new(move |p: &[f64], x: &[f64], b: &[f64; 9]| {
        let f = functions.get().ok_or("no flat map")?;
        let mut out = vec![0.0; quadcable_generated::flat_map_len(n)];
        f.flat_map(p, x, b, &mut out)?;
        Ok(out)
    }))
}

/// The allocator of durations from limits with [`evaluator`] (also `quadcable flat`'s).
pub const ALLOCATOR: LayoutAllocator<'static> = LayoutAllocator {
    evaluator: &evaluator,
};

/// A planned request: the model, the trajectory, its heading, the feasibility.
pub struct Planned {
    /// Model parameters.
    pub params: Params,
    /// The planned waypoints trajectory.
    pub waypoints: Waypoints,
    /// Its heading.
    pub heading: Heading,
    /// The limits checked, defaults resolved.
    pub margins: Margins,
    /// The feasibility report.
    pub report: Report,
    /// With limits: the scale found, the largest infeasible one tried, the initial durations
    /// and the reports computed.
    pub allocation: Option<(f64, f64, Vec<f64>, usize)>,
}

fn read_input(file: &Path) -> Result<String, PlanCommandError> {
    quadcable_verify::case::read_document(file).map_err(|e| PlanCommandError::Read {
        what: e.what,
        reason: e.reason,
    })
}

fn missing(field: &str) -> TrajectoryError {
    TrajectoryError::Missing {
        field: field.into(),
    }
}

/// Plans a request text (module documentation).
pub fn plan_request(text: &str) -> Result<Planned, PlanCommandError> {
    let value = parse_document(text)?;
    let top = value
        .as_object()
        .ok_or_else(|| TrajectoryError::WrongType {
            field: "(document)".into(),
            value: value.to_string().chars().take(80).collect(),
            expected: "a JSON object".into(),
        })?;
    let params = parse_params(top.get("params").ok_or_else(|| missing("params"))?)?;
    let n = params.links();
    if !(1..=quadcable_codegen::MAX_LINKS).contains(&n) {
        return Err(PlanCommandError::Links {
            n,
            max: quadcable_codegen::MAX_LINKS,
        });
    }
    let traj = top.get("trajectory").ok_or_else(|| missing("trajectory"))?;
    if !waypoints::is_waypoints(traj) {
        return Err(TrajectoryError::WrongType {
            field: "trajectory.kind".into(),
            value: traj
                .get("kind")
                .map_or("(missing)".into(), |k| k.to_string()),
            expected: "\"waypoints\" (quadcable plan plans paths through waypoints)".into(),
        }
        .into());
    }
    let spec: Spec = waypoints::read(traj, "trajectory", n)?;
    let heading_value = top.get("heading").ok_or_else(|| missing("heading"))?;
    let own = parse_own_heading(heading_value)?;
    let jets = |t: f64| own.as_ref().map_or([[0.0; 3]; 3], |h| h.jets(t));
    let jets_ref: &dyn Fn(f64) -> [[f64; 3]; 3] = &jets;
    let own_jets = own.as_ref().map(|_| jets_ref);
    let evaluate = evaluator(n).ok_or(PlanCommandError::Links {
        n,
        max: quadcable_codegen::MAX_LINKS,
    })?;
    let oracle = LayoutOracle::new(&params, own_jets, evaluate.as_ref());
    let prefixed = |e: PlanError| WaypointsError {
        field: format!("trajectory.{}", e.field),
        value: e.value,
        reason: e.reason,
    };
    let (waypoints, margins, report, allocation) = match &spec.problem.timing {
        Timing::Limits { .. } => {
            waypoints::check_heading(&spec, "trajectory", "heading", own.is_some())?;
            let a = ALLOCATOR
                .allocation(&params, &spec.problem, own_jets)
                .map_err(prefixed)?;
            let extra = (a.scale, a.lower, a.initial.clone(), a.trials);
            let w = Waypoints::planned(spec, a.plan);
            (w, a.margins, a.report, Some(extra))
        }
        _ => {
            let (w, _) =
                waypoints::resolve(spec, "trajectory", "heading", own_jets, &params, None)?;
            let hover = quadcable_plan::hover(w.problem(), &oracle).map_err(prefixed)?;
            let margins = Margins::resolve(&Limits::default(), &hover);
            let r = report(w.plan_ref(), &oracle, &margins);
            (w, margins, r, None)
        }
    };
    let heading = match own {
        Some(h) => h,
        None => Heading::Waypoints(waypoints.heading().ok_or_else(|| WaypointsError {
            field: "heading.kind".into(),
            value: "\"waypoints\"".into(),
            reason: "needs a yaw at every waypoint".into(),
        })?),
    };
    Ok(Planned {
        params,
        waypoints,
        heading,
        margins,
        report,
        allocation,
    })
}

/// The flat map along the plan at `count + 1` equally spaced times, for the figures.
fn series(p: &Planned, count: usize) -> Vec<(f64, Option<Sample>)> {
    let n = p.params.links();
    let plan = p.waypoints.plan_ref();
    let (t0, t1) = plan.payload.span();
    let own = |t: f64| p.heading.jets(t);
    let Some(evaluate) = evaluator(n) else {
        return Vec::new();
    };
    let oracle = LayoutOracle::new(&p.params, Some(&own), evaluate.as_ref());
    (0..=count)
        .map(|i| {
            let t = t0 + (t1 - t0) * i as f64 / count as f64;
            let jets = plan.payload_jets(t, 2 * n + 4);
            let h = plan.heading(t);
            (t, oracle.sample(t, &jets, h.as_ref()).ok())
        })
        .collect()
}

/// The trajectory JSON `quadcable flat` reads: params, the planned trajectory, the heading and
/// times every 0.1 s over the plan.
pub fn trajectory_json(p: &Planned) -> Value {
    let n = p.params.links();
    let params = Case {
        params: p.params.clone(),
        state: quadcable_verify::linear::hanging_state(n),
        input: quadcable_verify::Input {
            f: 0.0,
            m: nalgebra::Vector3::zeros(),
        },
    }
    .to_json()
    .params;
    let (t0, t1) = p.waypoints.plan_ref().payload.span();
    let steps = ((t1 - t0) / 0.1).ceil().max(1.0) as usize;
    let times: Vec<f64> = (0..=steps).map(|i| (t0 + 0.1 * i as f64).min(t1)).collect();
    json!({
        "params": params,
        "trajectory": Trajectory::Waypoints(p.waypoints.clone()),
        "heading": p.heading,
        "times": times,
    })
}

/// The `--json` report.
pub fn report_json(p: &Planned, files: &[PathBuf]) -> Value {
    let plan = p.waypoints.plan_ref();
    let finite = |x: f64| if x.is_finite() { json!(x) } else { Value::Null };
    json!({
        "n": p.params.links(),
        "smoothness": plan.smoothness,
        "degree": plan.payload.degree(),
        "cost_derivative": plan.cost_derivative,
        "times": plan.knots(),
        "durations": plan.durations(),
        "cost": finite(plan.cost),
        "allocation": p.allocation.as_ref().map(|(scale, lower, initial, trials)| json!({
            "scale": scale, "lower": lower, "initial": initial, "trials": trials,
        })),
        "feasible": p.report.feasible(),
        "feasibility": p.report.worst.iter().map(|w| json!({
            "quantity": w.quantity.name(),
            "value": finite(w.value),
            "limit": w.limit,
            "satisfied": w.satisfied,
            "t": w.t,
            "segment": w.segment,
        })).collect::<Vec<_>>(),
        "failure": p.report.failure.as_ref().map(|f| json!({
            "t": f.t, "segment": f.segment, "reason": f.what.to_string(),
        })),
        "samples_per_segment": p.report.samples_per_segment,
        "resolved": p.report.resolved,
        "files": files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>(),
    })
}

/// The table.
pub fn table(p: &Planned) -> String {
    let plan = p.waypoints.plan_ref();
    let mut out = String::new();
    let n = p.params.links();
    let _ = writeln!(
        out,
        "plan: n = {n} links, {} waypoints, smoothness C^{} (degree {}), minimum of int |x^({})|^2",
        plan.knots().len(),
        plan.smoothness,
        plan.payload.degree(),
        plan.cost_derivative
    );
    if let Some((scale, lower, _, trials)) = &p.allocation {
        let _ = writeln!(
            out,
            "durations from limits: scale {scale:.6} of the distance rule (infeasible at \
             {lower:.6}; {trials} reports)"
        );
    }
    let (t0, t1) = plan.payload.span();
    let _ = writeln!(out, "t = {t0:.4} .. {t1:.4} s, cost {:.6e}", plan.cost);
    let _ = writeln!(
        out,
        "{:>8} {:>12} {:>12}",
        "segment", "start [s]", "duration [s]"
    );
    for (s, d) in plan.durations().iter().enumerate() {
        let _ = writeln!(out, "{s:>8} {:>12.6} {d:>12.6}", plan.knots()[s]);
    }
    let _ = writeln!(
        out,
        "feasibility ({} samples per segment, refined):",
        p.report.samples_per_segment
    );
    let _ = writeln!(
        out,
        "{:<12} {:>13} {:>13} {:>11} {:>8}  verdict",
        "quantity", "worst", "limit", "t [s]", "segment"
    );
    for w in &p.report.worst {
        let _ = writeln!(
            out,
            "{:<12} {:>13.6e} {:>13} {:>11.5} {:>8}  {}",
            w.quantity.name(),
            w.value,
            w.limit.map_or("-".into(), |l| format!("{l:.6e}")),
            w.t,
            w.segment,
            if w.satisfied { "ok" } else { "VIOLATED" }
        );
    }
    if let Some(f) = &p.report.failure {
        let _ = writeln!(
            out,
            "no flat state at t = {:.6} s (segment {}): {}",
            f.t, f.segment, f.what
        );
    }
    if !p.report.resolved {
        let _ = writeln!(
            out,
            "not resolved: a quantity varies faster than {} samples per segment resolve, so the \
             worst values are lower bounds and the plan is infeasible (docs/planning.md)",
            p.report.samples_per_segment
        );
    }
    out
}

/// The default output directory of input `stem`: `target/plan/STEM` of the workspace when
/// cargo runs this binary, else `quadcable-plan/STEM` in the current folder.
pub fn default_out_dir(stem: &str) -> PathBuf {
    let ours = std::env::var_os("CARGO_PKG_NAME").is_some_and(|p| p == env!("CARGO_PKG_NAME"));
    match std::env::var_os("CARGO_MANIFEST_DIR") {
        Some(dir) if ours => match Path::new(&dir).parent() {
            Some(root) => root.join("target").join("plan").join(stem),
            None => Path::new("quadcable-plan").join(stem),
        },
        _ => Path::new("quadcable-plan").join(stem),
    }
}

/// The stem of the input for the default folder: the file name without extension, one path
/// component of letters, digits, `-`, `_` and `.` (others become `_`); `stdin` for `-`.
pub fn stem(file: &Path) -> String {
    if file.as_os_str() == "-" {
        return "stdin".into();
    }
    let raw = file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let clean: String = raw
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if clean.is_empty() || clean.chars().all(|c| c == '.') {
        "plan".into()
    } else {
        clean
    }
}

/// What `quadcable plan` produced.
pub struct PlanOutput {
    /// The planned request.
    pub planned: Planned,
    /// Text for standard output.
    pub stdout: String,
    /// Files written, in order.
    pub files: Vec<PathBuf>,
}

/// Plans, draws, writes (module documentation).
pub fn execute(text: &str, dir: &Path, json_out: bool) -> Result<PlanOutput, PlanCommandError> {
    let planned = plan_request(text)?;
    let samples = series(&planned, 600);
    let figures = crate::plan_figures::all(&planned, &samples)?;
    let trajectory = serde_json::to_string_pretty(&trajectory_json(&planned))
        .unwrap_or_else(|_| trajectory_json(&planned).to_string());
    std::fs::create_dir_all(dir).map_err(|source| SimCommandError::Output {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut files = vec![write_atomic(dir, "trajectory.json", trajectory.as_bytes())?];
    for (name, svg) in &figures {
        files.push(write_atomic(dir, name, svg.as_bytes())?);
    }
    let mut listed = files.clone();
    listed.push(dir.join("report.json"));
    let report = report_json(&planned, &listed);
    let text = serde_json::to_string_pretty(&report).unwrap_or_else(|_| report.to_string());
    files.push(write_atomic(dir, "report.json", text.as_bytes())?);
    let stdout = if json_out {
        format!("{report}\n")
    } else {
        let mut t = table(&planned);
        let _ = writeln!(t, "files in {}:", dir.display());
        for f in &files {
            if let Some(name) = f.file_name() {
                let _ = writeln!(t, "  {}", name.to_string_lossy());
            }
        }
        t
    };
    Ok(PlanOutput {
        planned,
        stdout,
        files,
    })
}

/// Runs `quadcable plan`.
pub fn run(args: PlanArgs) -> Result<(), Box<dyn std::error::Error>> {
    let text = read_input(&args.file)?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| default_out_dir(&stem(&args.file)));
    let out = execute(&text, &dir, args.json)?;
    print!("{}", out.stdout);
    if !out.planned.report.feasible() {
        let r = &out.planned.report;
        let why = match (&r.failure, r.worst.iter().find(|w| !w.satisfied)) {
            (Some(f), _) => format!("no flat state at t = {} s: {}", f.t, f.what),
            (None, Some(w)) => format!(
                "{} = {:e} at t = {} s, limit {}",
                w.quantity.name(),
                w.value,
                w.t,
                w.limit.map_or("-".into(), |l| format!("{l:e}"))
            ),
            (None, None) => "(no quantity)".into(),
        };
        return Err(PlanCommandError::Infeasible(why).into());
    }
    Ok(())
}
