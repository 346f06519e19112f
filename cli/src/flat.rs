//! `quadcable flat FILE [--json]` (and `cargo xtask flat`): the flat map of
//! `docs/trajectory-json.md` at the requested times. Per time: the payload jets of the trajectory
//! (orders `0..=2n+4`) and the heading jets (`0..=2`) in closed form, then the generated
//! `flat_map_flat`, or, for a link count without a compiled module, the traced model
//! interpreted (as `quadcable verify --links N` does).
//!
//! Every time is evaluated before anything is printed: a request with one bad time prints
//! nothing and exits non-zero, naming the time.

use std::io::Read;
use std::path::PathBuf;

use quadcable_codegen::system::Traced;
use quadcable_sim::flat::{decode, flat_point, heading_jets, payload_jets, FlatFailure, FlatPoint};
use quadcable_verify::case::{flat_params, Case};
use quadcable_verify::trajectory::{parse_flat_request_with, FlatRequest, TrajectoryError};
use quadcable_verify::Input;
use serde::Serialize;

const AFTER_HELP: &str = "\
Input: FILE (or `-` for standard input) is one JSON object {\"params\", \"trajectory\",
\"heading\", \"times\"} (docs/trajectory-json.md; params as in docs/case-json.md). Trajectories:
hover, circle, lissajous, rest_to_rest, waypoints (durations from limits are found with the same
flat map, docs/planning.md); headings: a constant vector [3], {\"b1d\": [3]},
{\"kind\": \"yaw_rate\", \"initial\", \"rate\"} or {\"kind\": \"waypoints\"}.

Output: with --json one JSON object per line and time, in order: {\"t\", \"state\": {x, v, R,
Omega, q, omega}, \"input\": {f, M}, \"tension\": [T_1..T_n]} (state as in case-json.md);
without, a table. Link counts with a generated module use it; others (up to 64) are traced and
interpreted, which is slower.

Errors (malformed JSON, a bad field, a slack link or a heading along b3 at a time) name the
field or the time, print nothing else and exit non-zero.";

/// Arguments of `quadcable flat`.
#[derive(clap::Args, Debug)]
#[command(after_long_help = AFTER_HELP)]
pub struct FlatArgs {
    /// One JSON object per time (JSON lines) instead of the table.
    #[arg(long)]
    pub json: bool,

    /// Request file `{params, trajectory, heading, times}`, or `-` for standard input.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
}

/// Why `quadcable flat` printed nothing.
#[derive(Debug, thiserror::Error)]
pub enum FlatCommandError {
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
    /// More links than the generator traces.
    #[error("params.mi: n = {n} links is out of range (1..={max})")]
    Links {
        /// The link count of the request.
        n: usize,
        /// The largest traced link count.
        max: usize,
    },
    /// No flat state at one of the times.
    #[error("times[{index}] = {t}: {failure}")]
    AtTime {
        /// Index in `times`.
        index: usize,
        /// The time (s).
        t: f64,
        /// Why.
        failure: FlatFailure,
    },
}

/// Who evaluates the flat map.
enum Evaluator {
    /// The committed generated module.
    Compiled,
    /// The traced model, interpreted.
    Traced(Box<Traced>),
}

impl Evaluator {
    fn for_links(n: usize) -> Result<Self, FlatCommandError> {
        if quadcable_generated::AVAILABLE_LINKS.contains(&n) {
            Ok(Evaluator::Compiled)
        } else if (1..=quadcable_codegen::MAX_LINKS).contains(&n) {
            Ok(Evaluator::Traced(Box::new(
                quadcable_codegen::system::trace(n, None),
            )))
        } else {
            Err(FlatCommandError::Links {
                n,
                max: quadcable_codegen::MAX_LINKS,
            })
        }
    }

    fn at(&self, req: &FlatRequest, params: &[f64], t: f64) -> Result<FlatPoint, FlatFailure> {
        let n = req.params.links();
        match self {
            Evaluator::Compiled => flat_point(n, params, &req.trajectory, &req.heading, t),
            Evaluator::Traced(traced) => {
                let payload = payload_jets(&req.trajectory, t, n)?;
                let b1d = heading_jets(&req.heading, t);
                let out =
                    quadcable_codegen::interp::evaluate_flat_map(traced, params, &payload, &b1d)
                        .map_err(|e| FlatFailure::Evaluator(format!("interpreter: {e}")))?;
                decode(n, &out)
            }
        }
    }
}

/// The flat map at every time of the request, in order; the first failing time is the error.
pub fn evaluate(req: &FlatRequest) -> Result<Vec<FlatPoint>, FlatCommandError> {
    let evaluator = Evaluator::for_links(req.params.links())?;
    let params = flat_params(&req.params);
    req.times
        .iter()
        .enumerate()
        .map(|(index, &t)| {
            evaluator
                .at(req, &params, t)
                .map_err(|failure| FlatCommandError::AtTime { index, t, failure })
        })
        .collect()
}

/// One line of `--json`.
#[derive(Serialize)]
struct PointJson {
    t: f64,
    state: quadcable_verify::case::StateJson,
    input: quadcable_verify::case::InputJson,
    tension: Vec<f64>,
}

/// The `--json` output: one compact object per line and time.
pub fn render_json(req: &FlatRequest, points: &[FlatPoint]) -> String {
    let mut out = String::new();
    for (&t, p) in req.times.iter().zip(points) {
        let json = Case {
            params: req.params.clone(),
            state: p.state.clone(),
            input: Input {
                f: p.input.f,
                m: p.input.m,
            },
        }
        .to_json();
        let line = PointJson {
            t,
            state: json.state,
            input: json.input,
            tension: p.tension.clone(),
        };
        // Plain numbers and arrays: serialization cannot fail.
        out.push_str(&serde_json::to_string(&line).unwrap_or_default());
        out.push('\n');
    }
    out
}

/// The table: per time the quadrotor's position and velocity, the inputs and the tensions.
pub fn render_table(req: &FlatRequest, points: &[FlatPoint]) -> String {
    let n = req.params.links();
    let mut out = format!(
        "flat map, n = {n} links, {} time{}; trajectory {}\n",
        points.len(),
        if points.len() == 1 { "" } else { "s" },
        req.trajectory
    );
    let tensions: Vec<String> = (1..=n)
        .map(|i| format!("{:>9}", format!("T_{i} [N]")))
        .collect();
    out.push_str(&format!(
        "{:>10} {:>11} {:>11} {:>11} {:>11} {:>11} {:>11} {:>10} {:>11} {:>11} {:>11} {}\n",
        "t [s]",
        "x [m]",
        "y [m]",
        "z [m]",
        "v_x [m/s]",
        "v_y [m/s]",
        "v_z [m/s]",
        "f [N]",
        "M_1 [N m]",
        "M_2 [N m]",
        "M_3 [N m]",
        tensions.join(" ")
    ));
    for (&t, p) in req.times.iter().zip(points) {
        let (x, v, m) = (p.state.x, p.state.v, p.input.m);
        let ts: Vec<String> = p.tension.iter().map(|x| format!("{x:>9.5}")).collect();
        out.push_str(&format!(
            "{t:>10.4} {:>11.6} {:>11.6} {:>11.6} {:>11.6} {:>11.6} {:>11.6} {:>10.6} {:>11.3e} \
             {:>11.3e} {:>11.3e} {}\n",
            x[0],
            x[1],
            x[2],
            v[0],
            v[1],
            v[2],
            p.input.f,
            m[0],
            m[1],
            m[2],
            ts.join(" ")
        ));
    }
    out
}

/// The text of `file`, or of standard input for `-`; else what could not be read and why.
pub(crate) fn read_file_or_stdin(file: &std::path::Path) -> Result<String, (String, String)> {
    let mut text = String::new();
    if file.as_os_str() == "-" {
        std::io::stdin()
            .read_to_string(&mut text)
            .map_err(|e| ("standard input".to_string(), e.to_string()))?;
        Ok(text)
    } else {
        std::fs::read_to_string(file).map_err(|e| (file.display().to_string(), e.to_string()))
    }
}

fn read_input(file: &std::path::Path) -> Result<String, FlatCommandError> {
    read_file_or_stdin(file).map_err(|(what, reason)| FlatCommandError::Read { what, reason })
}

/// The whole output of `quadcable flat` for a request text, or the error.
pub fn output(text: &str, json: bool) -> Result<String, FlatCommandError> {
    let req = parse_flat_request_with(text, Some(&crate::plan::ALLOCATOR))?;
    let points = evaluate(&req)?;
    Ok(if json {
        render_json(&req, &points)
    } else {
        render_table(&req, &points)
    })
}

/// Runs `quadcable flat`: read, validate, evaluate every time, then print.
pub fn run(args: FlatArgs) -> Result<(), Box<dyn std::error::Error>> {
    let text = read_input(&args.file)?;
    let out = output(&text, args.json)?;
    print!("{out}");
    Ok(())
}
