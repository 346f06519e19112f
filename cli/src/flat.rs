//! `quadcable flat FILE [--json]` (and `cargo xtask flat`): the flat map of
//! `docs/trajectory-json.md` at the requested times. Per time: the payload jets of the trajectory
//! (orders `0..=2n+4`) and the heading jets (`0..=2`) in closed form, then the generated
//! `flat_map_slice`, or, for a link count without a compiled module, the traced model
//! interpreted (as `quadcable verify --links N` does).
//!
//! Every time is evaluated before anything is printed: a request with one bad time prints
//! nothing and exits non-zero, naming the time. Between the first and the last requested time
//! the cable is checked taut along the whole interval (`quadcable_sim::slack`), not only at the
//! requested times: a link going slack in between is an error naming the link, the time and the
//! requested times around it.

use std::path::PathBuf;

use quadcable_sim::flat::{flat_point_with, FlatFailure, FlatPoint};
use quadcable_sim::functions::Generated;
use quadcable_sim::slack::{check_taut, SlackError};
use quadcable_verify::case::{read_document, slice_params, Case, Num};
use quadcable_verify::trajectory::{parse_flat_request_with, FlatRequest, TrajectoryError};
use quadcable_verify::Input;
use serde::Serialize;

use crate::progress::Bar;

/// Largest number of `times` in one request: every point is held until all are evaluated
/// (about 10 KB each at n = 64, so 200 MB at the limit; 1.3 KB of JSON output each at n = 5).
pub const MAX_TIMES: usize = 20_000;

const AFTER_HELP: &str = "\
Input: FILE (or `-` for standard input) is one JSON object {\"params\", \"trajectory\",
\"heading\", \"times\"} (docs/trajectory-json.md; params as in docs/case-json.md). Trajectories:
hover, circle, lissajous, rest_to_rest, waypoints (durations from limits are found with the same
flat map, docs/planning.md); headings: a constant vector [3], {\"b1d\": [3]},
{\"kind\": \"yaw_rate\", \"initial\", \"rate\"}, {\"kind\": \"yaw_sine\", \"initial\", \"rate\",
\"amplitude\", \"frequency\", \"phase\"} (a yaw psi0 + r t + a sin(w t + phi)) or
{\"kind\": \"waypoints\"}.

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
    /// Too many times.
    #[error("times: {count} times (limit {MAX_TIMES}): split the request")]
    TooManyTimes {
        /// The number of times given.
        count: usize,
    },
    /// No flat state at one of the times.
    #[error("times[{index}] = {}: {failure}", Num(*t))]
    AtTime {
        /// Index in `times`.
        index: usize,
        /// The time (s).
        t: f64,
        /// Why.
        failure: FlatFailure,
    },
    /// The cable is not taut between two requested times.
    #[error("between times[{}] = {} and times[{}] = {}: {error}", between.0, Num(between.1), between.2, Num(between.3))]
    Between {
        /// The requested times around the failure: `(index, t, index, t)`.
        between: (usize, f64, usize, f64),
        /// What the check found.
        error: SlackError,
    },
    /// The check of the whole interval could not run.
    #[error("times: {0}")]
    Interval(SlackError),
}

/// The flat map at `t` by the functions of the request's link count.
fn flat_at(
    f: &dyn Generated,
    req: &FlatRequest,
    params: &[f64],
    t: f64,
) -> Result<FlatPoint, FlatFailure> {
    flat_point_with(
        f,
        req.params.links(),
        params,
        &req.trajectory,
        &req.heading,
        t,
    )
}

/// The flat map at every time of the request, in order (the first failing time is the error),
/// then the cable checked taut between the first and the last time.
pub fn evaluate(req: &FlatRequest) -> Result<Vec<FlatPoint>, FlatCommandError> {
    evaluate_with(req, &mut |_| {})
}

/// [`evaluate`], telling `progress` the fraction done.
pub fn evaluate_with(
    req: &FlatRequest,
    progress: &mut dyn FnMut(f64),
) -> Result<Vec<FlatPoint>, FlatCommandError> {
    if req.times.len() > MAX_TIMES {
        return Err(FlatCommandError::TooManyTimes {
            count: req.times.len(),
        });
    }
    let n = req.params.links();
    let functions = crate::interpreter::functions(n).map_err(|_| FlatCommandError::Links {
        n,
        max: crate::interpreter::MAX_LINKS,
    })?;
    let f = functions.get().ok_or(FlatCommandError::Links {
        n,
        max: crate::interpreter::MAX_LINKS,
    })?;
    let params = slice_params(&req.params);
    let count = req.times.len() as f64;
    let points = req
        .times
        .iter()
        .enumerate()
        .map(|(index, &t)| {
            progress(0.5 * index as f64 / count);
            flat_at(f, req, &params, t).map_err(|failure| FlatCommandError::AtTime {
                index,
                t,
                failure,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut at = |t: f64| flat_at(f, req, &params, t);
    check_taut(&req.trajectory, &req.times, &mut at, &mut |f| {
        progress(0.5 + 0.5 * f)
    })
    .map_err(|error| match error {
        SlackError::Crossing { t, .. } | SlackError::At { t, .. } => FlatCommandError::Between {
            between: around(&req.times, t),
            error,
        },
        other => FlatCommandError::Interval(other),
    })?;
    Ok(points)
}

/// The requested times on either side of `t`: `(index, time, index, time)`.
fn around(times: &[f64], t: f64) -> (usize, f64, usize, f64) {
    let below = times
        .iter()
        .enumerate()
        .filter(|(_, &s)| s <= t)
        .max_by(|a, b| a.1.total_cmp(b.1));
    let above = times
        .iter()
        .enumerate()
        .filter(|(_, &s)| s >= t)
        .min_by(|a, b| a.1.total_cmp(b.1));
    let (i, a) = below.map_or((0, t), |(i, &s)| (i, s));
    let (j, b) = above.map_or((i, a), |(j, &s)| (j, s));
    (i, a, j, b)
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

/// The whole output of `quadcable flat` for a request text, or the error.
pub fn output(text: &str, json: bool) -> Result<String, FlatCommandError> {
    output_with(text, json, &mut |_| {})
}

/// [`output`], telling `progress` the fraction done.
fn output_with(
    text: &str,
    json: bool,
    progress: &mut dyn FnMut(f64),
) -> Result<String, FlatCommandError> {
    let req = parse_flat_request_with(text, Some(&crate::plan::ALLOCATOR))?;
    let points = evaluate_with(&req, progress)?;
    Ok(if json {
        render_json(&req, &points)
    } else {
        render_table(&req, &points)
    })
}

/// What `quadcable flat` prints for `args` (the file read, every time evaluated, the cable
/// checked along the interval), or the error; `progress` draws a bar.
pub fn execute(args: &FlatArgs, progress: bool) -> Result<String, FlatCommandError> {
    let text = read_document(&args.file).map_err(|e| FlatCommandError::Read {
        what: e.what,
        reason: e.reason,
    })?;
    let mut bar = Bar::new(progress);
    output_with(&text, args.json, &mut |f| bar.update("flat map", f))
}

/// Runs `quadcable flat`: read, validate, evaluate every time, then print.
pub fn run(args: FlatArgs) -> Result<(), Box<dyn std::error::Error>> {
    let out = execute(&args, true)?;
    print!("{out}");
    Ok(())
}
