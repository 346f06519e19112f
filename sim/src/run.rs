//! The simulation driver: integrates a closed loop from an initial state, records the
//! trajectory on a time grid, and reduces it to the samples and the summary of `quadcable sim`;
//! the measures the figures plot (`e_q`, `e_omega`, the link deflection).

use std::cell::Cell;

use nalgebra::Vector3;
use quadcable_verify::case::Num;
use quadcable_verify::energy::total_energy;
use quadcable_verify::State;
use serde::Serialize;

use crate::command::{Command, CommandStatus};
use crate::error::SimError;
use crate::integrator::{
    error_norm, lie_velocity, rkmk_step_at, step_factor, ManifoldError, DOPRI5, RK4,
};
use crate::lie::LieState;
use crate::plant::{ClosedLoop, Controller, Evaluation, FlatLinks};
use crate::scenario::{Method, Scenario, MAX_RECORDS, MAX_STEPS};

/// Default spacing of the reported samples (s).
pub const DEFAULT_SAMPLE_EVERY: f64 = 0.1;
/// The settling band: a fraction of the peak position error ...
pub const SETTLING_FRACTION: f64 = 0.02;
/// ... but never below a micrometre: an error that small has settled whatever its peak (a run
/// that starts on its trajectory peaks at rounding, 1e-13 m).
pub const SETTLING_FLOOR: f64 = 1e-6;

/// Times and integration settings of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunConfig {
    /// Duration (s).
    pub t_final: f64,
    /// Integration method.
    pub method: Method,
    /// Spacing of the reported samples (s).
    pub sample_every: f64,
    /// Spacing of the recorded trajectory (s).
    pub record_every: f64,
    /// Extra recorded times for the snapshot strip (s).
    pub snapshot_times: Vec<f64>,
}

impl RunConfig {
    /// The settings of a scenario with the given sample spacing.
    pub fn from_scenario(s: &Scenario, sample_every: f64) -> Self {
        RunConfig {
            t_final: s.t_final,
            method: s.method,
            sample_every,
            record_every: s.record_every,
            snapshot_times: s.snapshot_times.clone(),
        }
    }
}

/// One recorded point of the trajectory.
#[derive(Clone, Debug, PartialEq)]
pub struct Record {
    /// Time (s).
    pub t: f64,
    /// The state.
    pub state: State,
    /// The controller's command at this state.
    pub command: Command,
    /// Link tensions `T_i`.
    pub tension: Vec<f64>,
    /// Total energy `T + V` (eqs. (KE), (PE)).
    pub energy: f64,
    /// Whether this time is one of the reported samples.
    pub sample: bool,
    /// Whether this time is a snapshot time.
    pub snapshot: bool,
    /// Where the controller wants the quadrotor at this time (`x_d`, or the flat `x_0(t)` of a
    /// tracking run).
    pub x_d: Vector3<f64>,
    /// The payload position `x_n = x + sum_i l_i q_i`.
    pub payload: Vector3<f64>,
    /// The payload reference `x_n(t)` of a tracking scenario.
    pub payload_ref: Option<Vector3<f64>>,
    /// `|x_n - x_n(t)|` (m), with a payload reference.
    pub payload_error: Option<f64>,
    /// The flat state's link directions `q_i(t)` and angular velocities `omega_i(t)` of a
    /// tracking scenario: what `e_q`, `e_omega` measure against.
    pub link_ref: Option<FlatLinks>,
}

/// A reported sample (`--json`'s `samples`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// `|x - x_d|` (m).
    pub position_error: f64,
    /// `e_q = sum_i |q_i - e3|`; with a payload trajectory `sum_i |q_i - q_i(t)|`.
    pub e_q: f64,
    /// `e_omega = sum_i |omega_i|` (rad/s); with a payload trajectory
    /// `sum_i |omega_i - omega_i(t)|`.
    pub e_omega: f64,
    /// `|e_R|`.
    #[serde(rename = "e_R")]
    pub e_r: f64,
    /// Smallest link tension (N).
    pub tension_min: f64,
    /// Largest link tension (N).
    pub tension_max: f64,
    /// Thrust `f` (N).
    pub f: f64,
    /// `|x_n - x_n(t)|`, the payload's distance from its reference (m); tracking scenarios only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub payload_error: Option<f64>,
}

/// The summary of a run (`--json`'s `summary`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// `|x - x_d|` at `t_final` (m).
    pub final_position_error: f64,
    /// `e_q` at `t_final`.
    pub final_e_q: f64,
    /// `e_omega` at `t_final` (rad/s).
    pub final_e_omega: f64,
    /// `|e_R|` at `t_final`.
    #[serde(rename = "final_e_R")]
    pub final_e_r: f64,
    /// Smallest tension over the run, every step included (N).
    pub min_tension: f64,
    /// Largest tension over the run (N).
    pub max_tension: f64,
    /// Last time `|x - x_d|` is above [`SETTLING_FRACTION`] of its peak over the run (s);
    /// `None` when it is still above at `t_final`.
    pub settling_time: Option<f64>,
    /// `|x_n - x_n(t)|` at `t_final` (m); tracking scenarios only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub final_payload_error: Option<f64>,
    /// The largest `|x_n - x_n(t)|` over every accepted step (m); tracking scenarios only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_payload_error: Option<f64>,
    /// The RMS of `|x_n - x_n(t)|` over the second half of the run (trapezoid rule on the
    /// records), m; tracking scenarios only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub payload_error_rms: Option<f64>,
    /// Whether the run is valid to its end: `false` when a link of a cable went into
    /// compression and the run stopped there.
    pub valid: bool,
    /// Where a link of a cable went into compression (the run stopped there).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub compression: Option<Compression>,
}

/// A link of a cable carrying a negative tension: a rigid rod could push, a cable cannot, so
/// the run stops there (unless the scenario allows compression).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Compression {
    /// The end of the step at which it was found (s).
    pub t: f64,
    /// The link, 1-based.
    pub link: usize,
    /// Its tension (N), negative: the smallest over the step's evaluations.
    pub tension: f64,
}

/// Integration statistics and the structure check of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunStats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps (adaptive only).
    pub rejected: usize,
    /// Closed-loop evaluations.
    pub evaluations: usize,
    /// Smallest accepted step (s).
    pub min_step: f64,
    /// Largest accepted step (s).
    pub max_step: f64,
    /// Largest deviation from the manifold over the recorded states.
    pub manifold: ManifoldError,
    /// Accepted states at which the controller fell back (degenerate `A` or heading).
    pub degenerate_commands: usize,
    /// Time of the first slack link (`T_i <= 0`), if any.
    pub first_slack: Option<f64>,
    /// Hold periods of `(f, M)` (zero without a hold).
    pub holds: usize,
}

/// A simulated trajectory with its reductions.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    /// The controller that ran.
    pub controller: Controller,
    /// The desired position.
    pub x_d: Vector3<f64>,
    /// Recorded points, `t = 0` first, `t_final` last.
    pub records: Vec<Record>,
    /// The reported samples.
    pub samples: Vec<Sample>,
    /// The summary.
    pub summary: Summary,
    /// Statistics.
    pub stats: RunStats,
    /// The settling band (m): [`SETTLING_FRACTION`] of the peak `|x - x_d|`.
    pub settling_band: f64,
    /// Where the run stopped early because a link of a cable went into compression.
    pub stopped: Option<Compression>,
}

impl Trajectory {
    /// The records at the snapshot times (Fig. 3), in time order.
    pub fn snapshots(&self) -> impl Iterator<Item = &Record> {
        self.records.iter().filter(|r| r.snapshot)
    }

    /// The last recorded time (s).
    pub fn t_end(&self) -> Option<f64> {
        self.records.last().map(|r| r.t)
    }
}

/// An output time and what it is for.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Event {
    t: f64,
    sample: bool,
    snapshot: bool,
}

fn grid(step: f64, t_final: f64) -> impl Iterator<Item = f64> {
    let count = (t_final / step * (1.0 + 1e-12)).floor() as usize;
    (0..=count).map(move |k| k as f64 * step)
}

fn events(cfg: &RunConfig) -> Vec<Event> {
    let tf = cfg.t_final;
    let mut ev: Vec<Event> = Vec::new();
    ev.extend(grid(cfg.record_every, tf).map(|t| Event {
        t,
        sample: false,
        snapshot: false,
    }));
    ev.extend(grid(cfg.sample_every, tf).map(|t| Event {
        t,
        sample: true,
        snapshot: false,
    }));
    ev.extend(
        cfg.snapshot_times
            .iter()
            .filter(|&&t| t <= tf * (1.0 + 1e-12))
            .map(|&t| Event {
                t,
                sample: false,
                snapshot: true,
            }),
    );
    ev.push(Event {
        t: tf,
        sample: true,
        snapshot: false,
    });
    ev.sort_by(|a, b| a.t.total_cmp(&b.t));
    let mut out: Vec<Event> = Vec::with_capacity(ev.len());
    for e in ev {
        match out.last_mut() {
            Some(last) if (e.t - last.t).abs() <= 1e-9 * e.t.abs().max(1.0) => {
                last.sample |= e.sample;
                last.snapshot |= e.snapshot;
                if (e.t - tf).abs() <= 1e-9 * tf.max(1.0) {
                    last.t = tf;
                }
            }
            _ => out.push(e),
        }
    }
    if let Some(last) = out.last_mut() {
        last.t = tf;
    }
    out
}

/// `sum_i |q_i - e3|`.
pub fn e_q(s: &State) -> f64 {
    s.q.iter().map(|q| (q - Vector3::z()).norm()).sum()
}

/// The payload position `x_n = x + sum_i l_i q_i`.
pub fn payload_position(li: &[f64], s: &State) -> Vector3<f64> {
    s.q.iter().zip(li).fold(s.x, |acc, (q, l)| acc + *l * q)
}

/// `sum_i |omega_i|`.
pub fn e_omega(s: &State) -> f64 {
    s.omega.iter().map(|w| w.norm()).sum()
}

/// The deflection angle of a link from the vertical, `acos(q_i . e3)` in degrees, computed as
/// `atan2(|q_i x e3|, q_i . e3)` (accurate for small angles too).
pub fn deflection_deg(q: &Vector3<f64>) -> f64 {
    let e3 = Vector3::z();
    q.cross(&e3).norm().atan2(q.dot(&e3)).to_degrees()
}

fn min_max(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        })
}

impl Record {
    /// `e_q`: `sum_i |q_i - e3|`, or `sum_i |q_i - q_i(t)|` against the flat state of a
    /// payload trajectory.
    pub fn e_q(&self) -> f64 {
        match &self.link_ref {
            Some(r) => self
                .state
                .q
                .iter()
                .zip(&r.q)
                .map(|(a, b)| (a - b).norm())
                .sum(),
            None => e_q(&self.state),
        }
    }

    /// `e_omega`: `sum_i |omega_i|`, or `sum_i |omega_i - omega_i(t)|` against the flat state
    /// of a payload trajectory.
    pub fn e_omega(&self) -> f64 {
        match &self.link_ref {
            Some(r) => self
                .state
                .omega
                .iter()
                .zip(&r.omega)
                .map(|(a, b)| (a - b).norm())
                .sum(),
            None => e_omega(&self.state),
        }
    }

    /// The first quantity of the record that is not finite (a state too large for `f64`:
    /// a norm or the energy overflows), by its name in the report.
    pub fn non_finite(&self) -> Option<&'static str> {
        let s = self.to_sample();
        let c = &self.command;
        [
            ("energy", self.energy),
            ("position_error", s.position_error),
            ("e_q", s.e_q),
            ("e_omega", s.e_omega),
            ("e_R", s.e_r),
            ("tension", s.tension_min + s.tension_max),
            ("f", s.f),
            ("M", c.moment.sum()),
            ("Omega_c", c.omega_c.sum() + c.omega_c_dot.sum()),
            ("payload_error", s.payload_error.unwrap_or(0.0)),
            ("x_d", self.x_d.sum()),
        ]
        .into_iter()
        .find(|(_, x)| !x.is_finite())
        .map(|(name, _)| name)
    }

    /// The sample of this record.
    pub fn to_sample(&self) -> Sample {
        let (lo, hi) = min_max(&self.tension);
        Sample {
            t: self.t,
            position_error: (self.state.x - self.x_d).norm(),
            e_q: self.e_q(),
            e_omega: self.e_omega(),
            e_r: self.command.e_r.norm(),
            tension_min: lo,
            tension_max: hi,
            f: self.command.f,
            payload_error: self.payload_error,
        }
    }
}

/// The RMS of a sampled signal over `t >= t_from`, by the trapezoid rule (`None` with fewer
/// than two points there).
pub fn rms_from(times: &[f64], values: &[f64], t_from: f64) -> Option<f64> {
    let pts: Vec<(f64, f64)> = times
        .iter()
        .zip(values)
        .filter(|(t, _)| **t >= t_from - 1e-12)
        .map(|(t, v)| (*t, *v))
        .collect();
    let span = pts.last()?.0 - pts.first()?.0;
    if pts.len() < 2 || span <= 0.0 {
        return None;
    }
    let integral: f64 = pts
        .windows(2)
        .map(|w| 0.5 * (w[0].1 * w[0].1 + w[1].1 * w[1].1) * (w[1].0 - w[0].0))
        .sum();
    Some((integral / span).sqrt())
}

/// Settling time of a sampled signal: the last time it is above `band`, linearly interpolated
/// to the crossing; `Some(0)` if never above, `None` if still above at the end.
pub fn settling_time(times: &[f64], values: &[f64], band: f64) -> Option<f64> {
    let last = values.iter().rposition(|&v| v > band);
    match last {
        None => Some(0.0),
        Some(k) if k + 1 >= values.len() => None,
        Some(k) => {
            let (v0, v1) = (values[k], values[k + 1]);
            let frac = if v0 > v1 {
                (v0 - band) / (v0 - v1)
            } else {
                0.0
            };
            Some(times[k] + frac * (times[k + 1] - times[k]))
        }
    }
}

/// Decay rate (1/s) of the envelope of an oscillating, decaying signal: the signal's maximum in
/// consecutive windows of length `window` from `t_from` on, then the least-squares slope of
/// `ln(max)` against the time of each maximum. `None` with fewer than two windows.
pub fn envelope_decay_rate(times: &[f64], values: &[f64], t_from: f64, window: f64) -> Option<f64> {
    let t_end = *times.last()?;
    let mut pts: Vec<(f64, f64)> = Vec::new();
    let mut start = t_from;
    while start + window <= t_end + 1e-9 {
        let best = times
            .iter()
            .zip(values)
            .filter(|(t, _)| **t >= start && **t < start + window)
            .max_by(|a, b| a.1.total_cmp(b.1));
        if let Some((&t, &v)) = best {
            if v > 0.0 {
                pts.push((t, v.ln()));
            }
        }
        start += window;
    }
    if pts.len() < 2 {
        return None;
    }
    let m = pts.len() as f64;
    let (st, sy) = pts.iter().fold((0.0, 0.0), |(a, b), p| (a + p.0, b + p.1));
    let (mt, my) = (st / m, sy / m);
    let (num, den) = pts.iter().fold((0.0, 0.0), |(a, b), p| {
        (a + (p.0 - mt) * (p.1 - my), b + (p.0 - mt) * (p.0 - mt))
    });
    Some(-num / den)
}

/// Integrates `cl` from `initial` over `[0, cfg.t_final]`. `progress` is called with the time
/// after each accepted step. With the closed loop's control period `T` the command is computed at each hold
/// boundary `k T` and held until the next one; the integrator steps exactly onto every boundary.
pub fn simulate(
    cl: &ClosedLoop,
    initial: &State,
    cfg: &RunConfig,
    progress: &mut dyn FnMut(f64),
) -> Result<Trajectory, SimError> {
    let params = cl.params().clone();
    let x_d = cl.x_d();
    let finest = cfg.record_every.min(cfg.sample_every);
    if !(finest > 0.0 && cfg.t_final > 0.0 && cfg.t_final.is_finite())
        || cfg.t_final / finest > MAX_RECORDS as f64
    {
        return Err(SimError::Option {
            name: "t_final / min(record_every, sample_every)".into(),
            value: format!("{} / {}", Num(cfg.t_final), Num(finest)),
            reason: format!(
                "must be positive and at most {MAX_RECORDS} recorded points: shorten the run or \
                 raise record_every (scenario) or --sample-every"
            ),
        });
    }
    if let Method::Rkmk4 { dt } = cfg.method {
        if !(dt > 0.0 && cfg.t_final / dt <= MAX_STEPS) {
            return Err(SimError::Option {
                name: "dt".into(),
                value: Num(dt).to_string(),
                reason: format!(
                    "must be positive, with at most {} steps per run",
                    Num(MAX_STEPS)
                ),
            });
        }
    }
    let period = match cl.control_period() {
        Some(p) if !(p.is_finite() && p > 0.0) || cfg.t_final / p > MAX_STEPS => {
            return Err(SimError::Option {
                name: "control_period".into(),
                value: Num(p).to_string(),
                reason: format!(
                    "must be a positive number of seconds, at most {} periods per run",
                    Num(MAX_STEPS)
                ),
            })
        }
        other => other,
    };
    let cable = !cl.allows_compression();
    let evs = events(cfg);
    let now = Cell::new(0.0_f64);
    let evaluations = Cell::new(0_usize);
    // The smallest tension of the evaluations since the last accepted step: (tension, link).
    let lowest: Cell<(f64, usize)> = Cell::new((f64::INFINITY, 0));
    let held: std::cell::RefCell<Option<Command>> = std::cell::RefCell::new(None);
    let mut field = |t: f64, y: &LieState| -> Result<(Vec<f64>, Evaluation), SimError> {
        evaluations.set(evaluations.get() + 1);
        let s = y.to_state();
        let e = match &*held.borrow() {
            Some(c) => cl.evaluate_held(&s, c),
            None => cl.evaluate_at(t, &s),
        }
        .map_err(|source| SimError::Eval {
            t: now.get(),
            source,
        })?;
        for (i, &tension) in e.accel.tension.iter().enumerate() {
            if tension < lowest.get().0 {
                lowest.set((tension, i));
            }
        }
        Ok((lie_velocity(y, &e.accel), e))
    };
    // A cable in compression at the evaluations of the last accepted step, if any.
    let compressed = |t: f64| -> Option<Compression> {
        let (tension, i) = lowest.replace((f64::INFINITY, 0));
        (cable && tension < 0.0).then_some(Compression {
            t,
            link: i + 1,
            tension,
        })
    };
    let control_at = |t: f64, y: &LieState| -> Result<Command, SimError> {
        #[cfg(feature = "faults")]
        let t = match period {
            Some(p) if crate::fault::active() == crate::fault::IntegratorFault::HoldSampleLate => {
                (t - p).max(0.0)
            }
            _ => t,
        };
        cl.control_at(t, &y.to_state())
            .map_err(|source| SimError::Eval { t, source })
    };

    let mut stats = RunStats {
        min_step: f64::INFINITY,
        max_step: 0.0,
        ..RunStats::default()
    };
    let (mut t_lo, mut t_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut payload_max: f64 = 0.0;
    let tracking = cl.tracking().cloned();
    let mut track = |e: &Evaluation, t: f64, y: &LieState, stats: &mut RunStats| {
        let (lo, hi) = min_max(&e.accel.tension);
        t_lo = t_lo.min(lo);
        t_hi = t_hi.max(hi);
        if lo <= 0.0 && stats.first_slack.is_none() {
            stats.first_slack = Some(t);
        }
        if e.command.status != CommandStatus::Ok {
            stats.degenerate_commands += 1;
        }
        if let Some(tr) = &tracking {
            let s = y.to_state();
            let err = (payload_position(&params.li, &s) - tr.payload(t)).norm();
            payload_max = payload_max.max(err);
        }
    };

    let mut y = LieState::from_state(initial).orthonormalized();
    let mut t = 0.0;
    // The hold boundary count: the command of [k T, (k + 1) T) is computed at k T.
    let mut hold_index: u64 = 0;
    if period.is_some() {
        *held.borrow_mut() = Some(control_at(0.0, &y)?);
        stats.holds = 1;
    }
    let (mut k1, mut e0) = field(t, &y)?;
    track(&e0, t, &y, &mut stats);
    let mut stopped = compressed(t);
    let mut records: Vec<Record> = Vec::with_capacity(evs.len());
    let make_record = |t: f64, y: &LieState, e: &Evaluation, ev: &Event| {
        let state = y.to_state();
        let energy = total_energy(&params, &state);
        let x_d = cl
            .x_d_at(t)
            .map_err(|source| SimError::Eval { t, source })?;
        let payload = payload_position(&params.li, &state);
        let payload_ref = cl.tracking().map(|tr| tr.payload(t));
        let payload_error = payload_ref.map(|r| (payload - r).norm());
        let link_ref = cl
            .flat_links_at(t)
            .map_err(|source| SimError::Eval { t, source })?;
        let record = Record {
            t,
            state,
            command: e.command.clone(),
            tension: e.accel.tension.clone(),
            energy,
            sample: ev.sample,
            snapshot: ev.snapshot,
            x_d,
            payload,
            payload_ref,
            payload_error,
            link_ref,
        };
        match record.non_finite() {
            Some(quantity) => Err(SimError::NonFiniteResult {
                t,
                quantity,
                speed: record.state.v.amax().max(record.state.omega_body.amax()),
            }),
            None => Ok(record),
        }
    };
    let mut h_prop = match cfg.method {
        Method::Rkmk4 { dt } => dt,
        Method::Rkmk45 { .. } => cfg.record_every.min(cfg.t_final).min(1e-3),
    };
    'run: for ev in &evs {
        while t < ev.t && stopped.is_none() {
            if (stats.steps + stats.rejected) as f64 >= MAX_STEPS {
                return Err(SimError::TooManySteps {
                    t,
                    steps: stats.steps + stats.rejected,
                });
            }
            // The next stop: the output time, or an earlier hold boundary (one within rounding
            // of the output time is the output time).
            let (target, boundary) = match period {
                Some(p) => {
                    let b = (hold_index + 1) as f64 * p;
                    let tol = 1e-9 * ev.t.abs().max(1.0) * p.min(1.0);
                    if (b - ev.t).abs() <= tol {
                        (ev.t, true)
                    } else if b < ev.t {
                        (b, true)
                    } else {
                        (ev.t, false)
                    }
                }
                None => (ev.t, false),
            };
            if boundary && target <= t {
                // A boundary within rounding of where the last step landed: no step needed.
                hold_index += 1;
                stats.holds += 1;
                *held.borrow_mut() = Some(control_at(t, &y)?);
                let (k, e) = field(t, &y)?;
                k1 = k;
                e0 = e;
                continue;
            }
            let remaining = target - t;
            let mut landed = false;
            match cfg.method {
                Method::Rkmk4 { dt } => {
                    let steps = (remaining / dt - 1e-9).ceil().max(1.0);
                    let h = remaining / steps;
                    let step = rkmk_step_at(&RK4, &y, t, h, k1, &mut field)?;
                    y = step.y;
                    landed = steps <= 1.0;
                    t = if landed { target } else { t + h };
                    now.set(t);
                    stats.steps += 1;
                    stats.min_step = stats.min_step.min(h);
                    stats.max_step = stats.max_step.max(h);
                    if !y.is_finite() {
                        return Err(SimError::NonFinite { t });
                    }
                    let (k, e) = field(t, &y)?;
                    k1 = k;
                    e0 = e;
                    track(&e0, t, &y, &mut stats);
                    stopped = compressed(t);
                }
                Method::Rkmk45 { rtol, atol } => {
                    // Land on the output time without leaving a sliver: take the rest when
                    // it is within 10% of the proposal, split it in two when within twice.
                    let clipped = 1.1 * h_prop >= remaining;
                    let h = if clipped {
                        remaining
                    } else if 2.0 * h_prop > remaining {
                        0.5 * remaining
                    } else {
                        h_prop
                    };
                    if h < 1e-12 * t.max(1.0) {
                        return Err(SimError::StepSize { t, h });
                    }
                    let step = rkmk_step_at(&DOPRI5, &y, t, h, k1.clone(), &mut field)?;
                    let err = match &step.error {
                        Some(d) => error_norm(&y, &step.y, d, rtol, atol),
                        None => 0.0,
                    };
                    let factor = if err.is_finite() {
                        step_factor(err, 4)
                    } else {
                        0.2
                    };
                    if err <= 1.0 && step.y.is_finite() {
                        y = step.y;
                        landed = clipped;
                        t = if clipped { target } else { t + h };
                        now.set(t);
                        stats.steps += 1;
                        stats.min_step = stats.min_step.min(h);
                        stats.max_step = stats.max_step.max(h);
                        let (k, e) = match step.last {
                            Some(last) => last,
                            None => field(t, &y)?,
                        };
                        k1 = k;
                        e0 = e;
                        track(&e0, t, &y, &mut stats);
                        stopped = compressed(t);
                        let h_new = h * factor;
                        h_prop = if clipped {
                            h_prop.min(h_new.max(h_prop))
                        } else {
                            h_new
                        };
                    } else {
                        // The stages of a rejected step are not on the path.
                        lowest.set((f64::INFINITY, 0));
                        stats.rejected += 1;
                        h_prop = h * factor.min(0.9);
                    }
                }
            }
            if landed && boundary {
                // A new hold period: the command at the boundary, and the field under it.
                hold_index += 1;
                stats.holds += 1;
                *held.borrow_mut() = Some(control_at(t, &y)?);
                let (k, e) = field(t, &y)?;
                k1 = k;
                e0 = e;
            }
            progress(t);
        }
        if stopped.is_some() {
            // The run ends at the step where a link went into compression, with its record.
            let end = Event {
                t,
                sample: true,
                snapshot: false,
            };
            let rec = make_record(t, &y, &e0, &end)?;
            stats.manifold = stats.manifold.max(ManifoldError::of(&rec.state));
            records.push(rec);
            break 'run;
        }
        let rec = make_record(t, &y, &e0, ev)?;
        stats.manifold = stats.manifold.max(ManifoldError::of(&rec.state));
        records.push(rec);
    }
    stats.evaluations = evaluations.get();
    if stats.steps == 0 {
        stats.min_step = 0.0;
    }

    let samples: Vec<Sample> = records
        .iter()
        .filter(|r| r.sample)
        .map(|r| r.to_sample())
        .collect();
    let times: Vec<f64> = records.iter().map(|r| r.t).collect();
    let pos: Vec<f64> = records.iter().map(|r| (r.state.x - r.x_d).norm()).collect();
    let peak = pos.iter().copied().fold(0.0, f64::max);
    let band = (SETTLING_FRACTION * peak).max(SETTLING_FLOOR);
    let last = records
        .last()
        .map(|r| r.to_sample())
        .ok_or(SimError::NonFinite { t: 0.0 })?;
    let payload: Option<Vec<f64>> = records.iter().map(|r| r.payload_error).collect();
    let summary = Summary {
        final_position_error: last.position_error,
        final_e_q: last.e_q,
        final_e_omega: last.e_omega,
        final_e_r: last.e_r,
        min_tension: t_lo,
        max_tension: t_hi,
        settling_time: settling_time(&times, &pos, band),
        final_payload_error: last.payload_error,
        max_payload_error: payload.as_ref().map(|_| payload_max),
        payload_error_rms: payload
            .as_ref()
            .and_then(|p| rms_from(&times, p, 0.5 * cfg.t_final)),
        valid: stopped.is_none(),
        compression: stopped,
    };
    Ok(Trajectory {
        controller: cl.controller(),
        x_d,
        records,
        samples,
        summary,
        stats,
        settling_band: band,
        stopped,
    })
}

/// Builds the scenario's closed loop for `controller` and runs it.
pub fn run_scenario(
    s: &Scenario,
    controller: Controller,
    cfg: &RunConfig,
    progress: &mut dyn FnMut(f64),
) -> Result<Trajectory, SimError> {
    let cl = ClosedLoop::unchecked(
        &s.params,
        &s.gains,
        &s.attitude,
        s.x_d,
        s.b1d,
        s.implementation,
        controller,
    )
    .with_functions(s.functions.clone())
    .map_err(SimError::Setup)?;
    let cl = match &s.tracking {
        Some(tr) => cl.with_tracking(tr.clone()).map_err(SimError::Setup)?,
        None => cl,
    }
    .with_control_period(s.control_period)
    .allowing_compression(s.allow_compression);
    simulate(&cl, &s.initial, cfg, progress)
}
