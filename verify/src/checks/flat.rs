//! The flat map checked against the independent map of [`crate::flat`] and by the laws it must
//! satisfy:
//!
//! - `flat_map`: the subject's `56 + 19n` output against [`crate::flat::flat_map_slices`],
//!   entry by entry on natural scales, and the status of degenerate jets (every link slack, a
//!   vertical heading) in the contract's precedence;
//! - `flat_residual`: the reference forward dynamics ([`dense::forward_dynamics`], eq. (ELwm)) at
//!   the subject's flat state and inputs reproduce the accelerations of its jets (`x_0''`,
//!   `q_i''`), the payload's (the trajectory's `x_n''`), its `Omega_dot` and its tensions;
//! - `flat_rates`: Richardson central differences in time ([`numdiff::try_jacobian_vec`]) of the
//!   subject's outputs along the trajectory equal its rates (`v`, `R hat(Omega)`, `Omega_dot`,
//!   `omega_i x q_i`) and each derivative of its reference jets the next one;
//! - `flat_round_trip`: the subject's flat inputs `(f(t), M(t))` drive the reference dynamics
//!   (ambient RK4, step halved until its own error estimate is below a tenth of the tolerance)
//!   from its flat state at the case's time over a horizon; the payload must follow the
//!   trajectory within `1e-9 m`;
//! - `flat_map (f32)`: a single-precision flat map against the independent `f64` map.
//!
//! Cases ([`flat_cases`]): random parameters of [`crate::strategies::params_n`], random
//! Lissajous figures and circles (random centre, amplitudes, frequencies and phases) kept
//! non-slack (payload acceleration at most `0.3 g`, frequencies at most `0.7 sqrt(g / sum l_i)`,
//! so that every link's own acceleration stays below about `0.15 g`), constant headings at
//! least 60 degrees from the vertical, a random yaw rate or a yaw that accelerates, scaled by a
//! random positive `c(t)` (two cases in three; the heading jet need not be unit), and a random
//! time in `[0, 10] s`. `flat_map: heading scale` checks that the scale changes nothing.

use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;

use super::row::{rounding_tolerance, CheckRow, Tally};
use super::subject::{draw, FlatSubject};
use crate::case::json::Case;
use crate::chart::hat;
use crate::dense;
use crate::flat::{self, flat_map_len, flat_order, offsets, SliceError};
use crate::model::{Input, Params, State};
use crate::numdiff::{self, Options};
use crate::strategies;
use crate::trajectory::{FlatRequestJson, Heading, Trajectory};

/// `flat_rates`: the normalized error `|gen - num| / (8 est + 1e-9 (|num| + scale))`.
pub const FLAT_RATES_TOL: f64 = 1.0;
/// `flat_round_trip`: the payload's distance from the trajectory (m).
pub const FLAT_ROUND_TRIP_TOL: f64 = 1e-9;
/// `flat_map (f32)`, relative to `max(|ref|, natural scale)` at the cases of [`flat_cases`]:
/// `links5_f32` measured over 20000 cases (seed 20261217, the heading domain of [`flat_cases`])
/// median `1.25e-7`, worst `1.16e-6`; the bound is four times the worst.
pub const FLAT_F32_TOL: f64 = 5e-6;

/// One flat-map case: a model, a payload trajectory, a heading and its scale, and a time.
#[derive(Clone, Debug, PartialEq)]
pub struct FlatCase {
    /// Model parameters.
    pub params: Params,
    /// Payload trajectory.
    pub trajectory: Trajectory,
    /// Heading.
    pub heading: Heading,
    /// `(c0, lambda)`: the heading jet the subject reads is `c(t) b1d(t)` with
    /// `c(t) = c0 e^(lambda (t - t_case))`, a positive scale that changes nothing (the flat map
    /// and the controllers use only the direction of `b3 x b1d`) but the jet's length and
    /// derivatives; `(1, 0)` is the heading itself.
    pub heading_scale: (f64, f64),
    /// Time (s).
    pub t: f64,
}

fn v3(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn slice3(a: &[f64], k: usize) -> Vector3<f64> {
    Vector3::new(a[k], a[k + 1], a[k + 2])
}

impl FlatCase {
    /// Number of links.
    pub fn links(&self) -> usize {
        self.params.links()
    }

    /// The payload jet at time `t` as `3 (2n + 5)` numbers `[x_n, x_n', ...]`.
    pub fn payload(&self, t: f64) -> Vec<f64> {
        self.trajectory
            .derivatives(t, flat_order(self.links()))
            .into_iter()
            .flatten()
            .collect()
    }

    /// The heading jet at time `t`, scaled by `c(t)` ([`FlatCase::heading_scale`]):
    /// `(c u)^(k) = sum_j C(k, j) c^(j) u^(k-j)` with `c^(j) = lambda^j c`.
    pub fn heading_jet(&self, t: f64) -> [Vector3<f64>; 3] {
        let u = self.heading.derivatives(t, 2);
        let (c0, l) = self.heading_scale;
        let c = c0 * (l * (t - self.t)).exp();
        let u = [v3(&u[0]), v3(&u[1]), v3(&u[2])];
        [
            c * u[0],
            c * (l * u[0] + u[1]),
            c * (l * l * u[0] + 2.0 * l * u[1] + u[2]),
        ]
    }

    /// The heading jet at time `t`, nine numbers `[b1d, b1d', b1d'']` ([`FlatCase::heading_jet`]).
    pub fn b1d(&self, t: f64) -> Vec<f64> {
        self.heading_jet(t)
            .iter()
            .flat_map(|v| v.iter().copied())
            .collect()
    }

    /// The same case with the heading unscaled (`heading_scale = (1, 0)`).
    pub fn unscaled(&self) -> FlatCase {
        FlatCase {
            heading_scale: (1.0, 0.0),
            ..self.clone()
        }
    }

    /// The payload position at `t`.
    pub fn position(&self, t: f64) -> Vector3<f64> {
        v3(&self.trajectory.derivatives(t, 0)[0])
    }

    /// The independent flat map at `t`.
    pub fn independent(&self, t: f64) -> Result<flat::Flat, SliceError> {
        let jet: Vec<Vector3<f64>> = self
            .trajectory
            .derivatives(t, flat_order(self.links()))
            .iter()
            .map(v3)
            .collect();
        flat::flat_map(&self.params, &jet, &self.heading_jet(t))
    }

    /// The fastest rate of the trajectory and the heading (1/s, at least `0.1`).
    pub fn rate(&self) -> f64 {
        let traj = match &self.trajectory {
            Trajectory::Hover { .. } => 0.0,
            Trajectory::Circle { period, .. } => 2.0 * std::f64::consts::PI / period,
            Trajectory::Lissajous { frequency, .. } => {
                frequency.iter().fold(0.0f64, |a, w| a.max(w.abs()))
            }
            Trajectory::RestToRest { duration, .. } => 20.0 / duration,
            Trajectory::Waypoints(w) => w.rate(),
        };
        let head = match &self.heading {
            Heading::Constant(_) => 0.0,
            Heading::YawRate { rate, .. } => rate.abs(),
            Heading::Waypoints(_) => traj,
            Heading::YawSine {
                rate,
                amplitude,
                frequency,
                ..
            } => (rate.abs() + (amplitude * frequency).abs()).max(frequency.abs()),
        };
        traj.max(head).max(self.heading_scale.1.abs()).max(0.1)
    }

    /// The case as a flat request (`cargo xtask flat` reads it), the time in `times`; a scaled
    /// heading adds `"heading_scale": {"c0", "lambda", "about_t"}`, which the reader ignores (the
    /// scale changes nothing: the request reproduces the case with the heading unscaled).
    pub fn json(&self) -> String {
        let json = request_json(
            &self.params,
            self.trajectory.clone(),
            self.heading.clone(),
            vec![self.t],
        );
        if self.heading_scale == (1.0, 0.0) {
            return json;
        }
        let Ok(mut v) = serde_json::from_str::<serde_json::Value>(&json) else {
            return json;
        };
        let (c0, lambda) = self.heading_scale;
        v["heading_scale"] = serde_json::json!({"c0": c0, "lambda": lambda, "about_t": self.t});
        v.to_string()
    }
}

/// A flat request (`cargo xtask flat` reads it) as JSON text.
pub(crate) fn request_json(
    params: &Params,
    trajectory: Trajectory,
    heading: Heading,
    times: Vec<f64>,
) -> String {
    let u = Input {
        f: 0.0,
        m: Vector3::zeros(),
    };
    let state = crate::linear::prop2::hanging_state(params.links());
    let request = FlatRequestJson {
        params: Case {
            params: params.clone(),
            state,
            input: u,
        }
        .to_json()
        .params,
        trajectory,
        heading,
        times,
    };
    serde_json::to_string(&request).unwrap_or_else(|e| format!("(unprintable case: {e})"))
}

/// Random trajectories for `p` (module documentation).
fn trajectory_for(p: &Params) -> impl Strategy<Value = Trajectory> {
    let g = p.g.max(1.0);
    let w_cap = 0.7 * (g / p.li.iter().sum::<f64>()).sqrt();
    let lu = |lo: f64, hi: f64| (lo.log10()..=hi.log10()).prop_map(|e| 10f64.powf(e));
    let centre = || (-5.0..=5.0f64, -5.0..=5.0f64, -5.0..=5.0f64);
    let axis = move || {
        (
            lu(0.2 * w_cap, w_cap),
            0.1..=1.0f64,
            0.0..(2.0 * std::f64::consts::PI),
        )
    };
    prop_oneof![
        (centre(), axis(), axis(), axis()).prop_map(move |((a, b, c), x, y, z)| {
            // |x_n''| <= sqrt(3) 0.17 g < 0.3 g; amplitudes at most 5 m.
            let amp = |(w, u, _): (f64, f64, f64)| (u * 0.17 * g / (w * w)).min(5.0);
            Trajectory::Lissajous {
                center: [a, b, c],
                amplitude: [amp(x), amp(y), amp(z)],
                frequency: [x.0, y.0, z.0],
                phase: [x.2, y.2, z.2],
            }
        }),
        (centre(), axis()).prop_map(move |((a, b, c), (w, u, phase))| Trajectory::Circle {
            center: [a, b, c],
            radius: (u * 0.3 * g / (w * w)).min(5.0),
            period: 2.0 * std::f64::consts::PI / w,
            phase,
        }),
    ]
}

/// Constant headings at least 60 degrees from the vertical, a yaw rate within 1 rad/s, or a yaw
/// that accelerates (`yaw_sine`: mean rate within 0.5 rad/s, amplitude 0.1 to 1 rad, frequency
/// 0.2 to 1.5 rad/s, so `|psi''|` up to 2.25 rad/s^2), in turn.
pub(crate) fn heading() -> impl Strategy<Value = Heading> {
    prop_oneof![
        (strategies::unit_vector()).prop_map(|u| {
            let h = Vector3::new(
                u.x,
                u.y,
                u.z.clamp(-0.5, 0.5) * (u.x * u.x + u.y * u.y).sqrt(),
            );
            let h = if h.xy().norm() < 0.1 {
                Vector3::new(1.0, 0.0, h.z)
            } else {
                h
            }
            .normalize();
            Heading::Constant([h.x, h.y, h.z])
        }),
        (0.0..(2.0 * std::f64::consts::PI), -1.0..=1.0f64)
            .prop_map(|(initial, rate)| Heading::YawRate { initial, rate }),
        (
            0.0..(2.0 * std::f64::consts::PI),
            -0.5..=0.5f64,
            0.1..=1.0f64,
            0.2..=1.5f64,
            0.0..(2.0 * std::f64::consts::PI),
        )
            .prop_map(
                |(initial, rate, amplitude, frequency, phase)| Heading::YawSine {
                    initial,
                    rate,
                    amplitude,
                    frequency,
                    phase,
                }
            ),
    ]
}

/// The heading's scale `(c0, lambda)`: `c0` log-uniform in `[1e-2, 1e2]`, `lambda` in
/// `[-1, 1] 1/s`; every third case unscaled.
fn heading_scale() -> impl Strategy<Value = (f64, f64)> {
    prop_oneof![
        2 => (-2.0..=2.0f64, -1.0..=1.0f64).prop_map(|(e, l)| (10f64.powf(e), l)),
        1 => Just((1.0, 0.0)),
    ]
}

/// Deterministic flat cases for `n` links (module documentation), from the stream of
/// `(seed, n)`; a case whose independent map fails (it should not) is skipped.
pub fn flat_cases(n: usize, count: usize, seed: u64) -> Vec<FlatCase> {
    let strategy = strategies::params_n(n).prop_flat_map(|p| {
        (
            trajectory_for(&p),
            (heading(), heading_scale()),
            0.0..=10.0f64,
            Just(p),
        )
    });
    draw(strategy, n, 2 * count, seed, 2)
        .into_iter()
        .map(
            |(trajectory, (heading, heading_scale), t, params)| FlatCase {
                params,
                trajectory,
                heading,
                heading_scale,
                t,
            },
        )
        .filter(|c| c.independent(c.t).is_ok())
        .take(count)
        .collect()
}

/// Natural scale of each entry of the `56 + 19n` layout: metres for positions and their
/// derivatives (per `s^k`), 1 for directions, rotations and rates, `M00 g` for the thrust and
/// the ideal force, the largest principal moment of `J` (times `1 rad/s^2`) for `M`, `g sum m_i`
/// for the tensions.
pub fn layout_scales(p: &Params) -> Vec<f64> {
    let n = p.links();
    let g = p.g.max(1.0);
    let m00 = p.m + p.mi.iter().sum::<f64>();
    let mut s = vec![1.0; flat_map_len(n)];
    s[offsets::thrust(n)] = m00 * g;
    let jn = p.j.symmetric_eigenvalues().max();
    s[offsets::moment(n)..offsets::moment(n) + 3].fill(jn);
    s[offsets::tension(n)..offsets::tension(n) + n].fill(g * p.mi.iter().sum::<f64>());
    let a = offsets::reference(n) + 12 + 12 * n;
    s[a..a + 9].fill(m00 * g);
    s
}

/// Worst `|a - b| / max(|b|, scale)` over `rows`, with its index.
fn worst_entry(a: &[f64], b: &[f64], scales: &[f64], rows: std::ops::Range<usize>) -> (f64, usize) {
    rows.map(|i| ((a[i] - b[i]).abs() / b[i].abs().max(scales[i]), i))
        .fold(
            (0.0, 0),
            |acc, e| if e.0.is_nan() || e.0 > acc.0 { e } else { acc },
        )
}

/// Name of entry `i` of the layout for `n` links.
pub fn entry_name(n: usize, i: usize) -> String {
    let r = offsets::reference(n);
    let state = |k: usize| -> String {
        let names = ["x", "v"];
        match k {
            0..=5 => format!("{}[{}]", names[k / 3], k % 3),
            6..=14 => format!("R[{}][{}]", (k - 6) / 3, (k - 6) % 3),
            15..=17 => format!("Omega[{}]", k - 15),
            _ if k < 18 + 3 * n => format!("q_{}[{}]", (k - 18) / 3 + 1, (k - 18) % 3),
            _ => format!("omega_{}[{}]", (k - 18 - 3 * n) / 3 + 1, (k - 18) % 3),
        }
    };
    match i {
        0 => "status".into(),
        _ if i < offsets::thrust(n) => state(i - 1),
        _ if i == offsets::thrust(n) => "f".into(),
        _ if i < offsets::tension(n) => format!("M[{}]", i - offsets::moment(n)),
        _ if i < offsets::omega_dot(n) => format!("T_{}", i - offsets::tension(n) + 1),
        _ if i < r => format!("Omega_dot[{}]", i - offsets::omega_dot(n)),
        _ if i < r + 12 => format!("ref x_0^({})[{}]", (i - r) / 3, (i - r) % 3),
        _ if i < r + 12 + 12 * n => {
            let k = i - r - 12;
            format!("ref q_{}^({})[{}]", k / 12 + 1, (k % 12) / 3, k % 3)
        }
        _ if i < r + 21 + 12 * n => {
            let k = i - r - 12 - 12 * n;
            format!("ref A^({})[{}]", k / 3, k % 3)
        }
        _ => {
            let k = i - r - 21 - 12 * n;
            format!("ref b1d^({})[{}]", k / 3, k % 3)
        }
    }
}

/// The subject's output at the case's time `t`, refused unless its length is the layout's and
/// its status is 0.
fn evaluate(subject: &dyn FlatSubject, c: &FlatCase, t: f64) -> Result<Vec<f64>, String> {
    let n = c.links();
    let out = subject.flat_map(&c.params, &c.payload(t), &c.b1d(t))?;
    if out.len() != flat_map_len(n) {
        return Err(format!(
            "{} outputs, expected {}",
            out.len(),
            flat_map_len(n)
        ));
    }
    if out[0] != 0.0 {
        return Err(format!(
            "status {} at t = {t} s on a non-degenerate jet",
            out[0]
        ));
    }
    Ok(out)
}

/// The state of a layout.
fn state_of(n: usize, out: &[f64]) -> State {
    let s = &out[offsets::STATE..];
    State {
        x: slice3(s, 0),
        v: slice3(s, 3),
        r: Matrix3::from_fn(|a, b| s[6 + 3 * a + b]),
        omega_body: slice3(s, 15),
        q: (0..n).map(|i| slice3(s, 18 + 3 * i)).collect(),
        omega: (0..n).map(|i| slice3(s, 18 + 3 * n + 3 * i)).collect(),
    }
}

/// The input of a layout.
fn input_of(n: usize, out: &[f64]) -> Input {
    Input {
        f: out[offsets::thrust(n)],
        m: slice3(out, offsets::moment(n)),
    }
}

/// `flat_map`: the subject against [`flat::flat_map_slices`] on `cases`, then the status on
/// degenerate jets of the first case's parameters (free fall: every link slack, the outermost
/// reported; a vertical heading). Relative to `max(|ref|, natural scale)` within
/// [`rounding_tolerance`]`(n)`: the two formulations differ by rounding only.
pub fn check_flat_map(subject: &dyn FlatSubject, cases: &[FlatCase]) -> CheckRow {
    let n = subject.links();
    let tol = rounding_tolerance(n);
    let mut tally = Tally::new();
    for c in cases {
        let (payload, b1d) = (c.payload(c.t), c.b1d(c.t));
        let reference = match flat::flat_map_slices(&c.params, &payload, &b1d) {
            Ok(v) => v,
            Err(e) => {
                tally.error(format!("independent map: {e}; case {}", c.json()));
                continue;
            }
        };
        match subject.flat_map(&c.params, &payload, &b1d) {
            Ok(out) if out.len() == reference.len() => {
                let (err, i) = if out[0] != reference[0] {
                    (f64::INFINITY, 0)
                } else {
                    worst_entry(&out, &reference, &layout_scales(&c.params), 1..out.len())
                };
                tally.record(err, tol, || {
                    format!(
                        "{}: {:e} against {:e} (relative {err:e}); case {}",
                        entry_name(n, i),
                        out[i],
                        reference[i],
                        c.json()
                    )
                });
            }
            Ok(out) => tally.error(format!(
                "{} outputs, expected {}",
                out.len(),
                reference.len()
            )),
            Err(e) => tally.error(format!("{e}; case {}", c.json())),
        }
    }
    if let Some(c) = cases.first() {
        for (what, payload, b1d) in degenerate_jets(&c.params) {
            let expected = flat::flat_map_slices(&c.params, &payload, &b1d).map(|v| v[0]);
            match (subject.flat_map(&c.params, &payload, &b1d), expected) {
                (Ok(out), Ok(code)) => tally.record(
                    if out.first() == Some(&code) {
                        0.0
                    } else {
                        f64::INFINITY
                    },
                    tol,
                    || format!("{what}: status {:?}, expected {code}", out.first()),
                ),
                (Err(e), _) => tally.error(format!("{what}: {e}")),
                (_, Err(e)) => tally.error(format!("{what}: independent map: {e}")),
            }
        }
    }
    tally.row(
        "flat_map",
        n,
        tol,
        "|gen - independent| / max(|independent|, natural scale), and the status of degenerate jets",
    )
}

/// The case `c` with its heading scaled otherwise: unscaled when `c` is scaled, else scaled by
/// `c(t) = 50 e^(-0.7 (t - t_case))` (what the law rows compare).
pub fn rescaled(c: &FlatCase) -> FlatCase {
    if c.heading_scale == (1.0, 0.0) {
        FlatCase {
            heading_scale: (50.0, -0.7),
            ..c.clone()
        }
    } else {
        c.unscaled()
    }
}

/// `flat_map: heading scale`: scaling the heading jet by a positive `c(t)` changes nothing. The
/// subject at each case against itself at [`rescaled`]: the status, and every entry but the
/// reference's `b1d` jets within [`rounding_tolerance`] on natural scales; the `b1d` jets are
/// the input's, bit for bit, in both.
pub fn check_flat_heading_scale(subject: &dyn FlatSubject, cases: &[FlatCase]) -> CheckRow {
    let n = subject.links();
    let tol = rounding_tolerance(n);
    let mut tally = Tally::new();
    let b1d_at = flat_map_len(n) - 9;
    for c in cases {
        let other = rescaled(c);
        let got = subject.flat_map(&c.params, &c.payload(c.t), &c.b1d(c.t));
        let want = subject.flat_map(&other.params, &other.payload(c.t), &other.b1d(c.t));
        match (got, want) {
            (Ok(a), Ok(b)) if a.len() == flat_map_len(n) && b.len() == a.len() => {
                let passed_through =
                    a[b1d_at..] == c.b1d(c.t)[..] && b[b1d_at..] == other.b1d(c.t)[..];
                let (err, i) = if a[0] != b[0] {
                    (f64::INFINITY, 0)
                } else if !passed_through {
                    (f64::INFINITY, b1d_at)
                } else {
                    worst_entry(&a, &b, &layout_scales(&c.params), 1..b1d_at)
                };
                tally.record(err, tol, || {
                    format!(
                        "{}: {:e} with the heading scaled by {:?}, {:e} by {:?} (relative {err:e}); case {}",
                        entry_name(n, i),
                        a[i],
                        c.heading_scale,
                        b[i],
                        other.heading_scale,
                        c.json()
                    )
                });
            }
            (Ok(a), Ok(_)) => {
                tally.error(format!("{} outputs, expected {}", a.len(), flat_map_len(n)))
            }
            (Err(e), _) | (_, Err(e)) => tally.error(format!("{e}; case {}", c.json())),
        }
    }
    tally.row(
        "flat_map: heading scale",
        n,
        tol,
        "|out(c(t) b1d) - out(b1d)| / max(|out|, natural scale), every entry but the b1d jets",
    )
}

/// Degenerate jets for `p`: the payload in free fall (every link slack) and a vertical heading.
fn degenerate_jets(p: &Params) -> Vec<(&'static str, Vec<f64>, Vec<f64>)> {
    let len = 3 * (flat_order(p.links()) + 1);
    let mut fall = vec![0.0; len];
    fall[8] = p.g;
    let mut rest = vec![0.0; len];
    rest[2] = 1.0;
    let ahead = vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let up = vec![0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    vec![
        ("payload in free fall", fall, ahead),
        ("vertical heading", rest, up),
    ]
}

/// `flat_residual`: at the subject's flat state and inputs, [`dense::forward_dynamics`] must give
/// the accelerations of the subject's jets (`x_0''` on `g`, `q_i''` on `g / l_i`), the payload's
/// `x_n''` (on `g`), its `Omega_dot` (on `1 rad/s^2`) and its tensions (on `g sum m_i`), within
/// [`rounding_tolerance`]`(n)`: rounding only, the flat map's and the dense dynamics' (the
/// tension system is well conditioned on the drawn trajectories, where no link is near slack).
pub fn check_flat_residual(subject: &dyn FlatSubject, cases: &[FlatCase]) -> CheckRow {
    let n = subject.links();
    let tol = rounding_tolerance(n);
    let mut tally = Tally::new();
    for c in cases {
        let out = match evaluate(subject, c, c.t) {
            Ok(v) => v,
            Err(e) => {
                tally.error(format!("{e}; case {}", c.json()));
                continue;
            }
        };
        let p = &c.params;
        let (s, u) = (state_of(n, &out), input_of(n, &out));
        let acc = match dense::forward_dynamics(p, &s, &u) {
            Ok(a) => a,
            Err(e) => {
                tally.error(format!("reference dynamics: {e}; case {}", c.json()));
                continue;
            }
        };
        let g = p.g.max(1.0);
        let r = offsets::reference(n);
        let rel =
            |a: Vector3<f64>, b: Vector3<f64>, scale: f64| (a - b).norm() / b.norm().max(scale);
        let payload = c.trajectory.derivatives(c.t, 2);
        let mut parts = vec![
            (rel(acc.xdd, slice3(&out, r + 6), g), "x_0''".to_string()),
            (
                rel(acc.omega_dot_body, slice3(&out, offsets::omega_dot(n)), 1.0),
                "Omega_dot".to_string(),
            ),
        ];
        let mut tip = acc.xdd;
        let total = g * p.mi.iter().sum::<f64>();
        for i in 0..n {
            let q2 = slice3(&out, r + 12 + 12 * i + 6);
            parts.push((rel(acc.qdd[i], q2, g / p.li[i]), format!("q_{}''", i + 1)));
            let t = out[offsets::tension(n) + i];
            parts.push((
                (acc.tension[i] - t).abs() / t.abs().max(total),
                format!("T_{}", i + 1),
            ));
            tip += p.li[i] * acc.qdd[i];
        }
        parts.push((rel(tip, v3(&payload[2]), g), "payload x_n''".to_string()));
        let (err, what) = parts.into_iter().fold((0.0, String::new()), |a, e| {
            if e.0.is_nan() || e.0 > a.0 {
                e
            } else {
                a
            }
        });
        tally.record(err, tol, || {
            format!("{what}: relative residual {err:e}; case {}", c.json())
        });
    }
    tally.row(
        "flat_residual",
        n,
        tol,
        "reference dynamics at the flat state and inputs vs the jets' accelerations, natural scales",
    )
}

/// What is differentiated in time for `flat_rates`: `x`, `v`, `R` (9, row-major), `Omega`, each
/// `q_i`, and the reference jets (`x_0` 0..2, `q_i` 0..2, `A` 0..1, `b1d` 0..1).
fn differentiated(n: usize, out: &[f64]) -> Vec<f64> {
    let r = offsets::reference(n);
    let mut v = out[offsets::STATE..offsets::STATE + 18].to_vec();
    v.extend(&out[offsets::STATE + 18..offsets::STATE + 18 + 3 * n]);
    v.extend(&out[r..r + 9]);
    for i in 0..n {
        v.extend(&out[r + 12 + 12 * i..r + 12 + 12 * i + 9]);
    }
    let a = r + 12 + 12 * n;
    v.extend(&out[a..a + 6]);
    v.extend(&out[a + 9..a + 15]);
    v
}

/// What the derivatives of [`differentiated`] must equal, with a name and a scale each.
fn rates(n: usize, p: &Params, out: &[f64]) -> Vec<(f64, String, f64)> {
    let s = state_of(n, out);
    let r = offsets::reference(n);
    let mut v: Vec<(f64, String, f64)> = Vec::new();
    let mut push = |x: &[f64], name: &str, scale: f64| {
        for (k, &e) in x.iter().enumerate() {
            v.push((e, format!("{name}[{k}]"), scale));
        }
    };
    let g = p.g.max(1.0);
    let m00g = (p.m + p.mi.iter().sum::<f64>()) * g;
    push(s.v.as_slice(), "x' = v", 1.0);
    push(&out[r + 6..r + 9], "v' = ref x_0''", g);
    let rdot = s.r * hat(&s.omega_body);
    let rows: Vec<f64> = (0..9).map(|k| rdot[(k / 3, k % 3)]).collect();
    push(&rows, "R' = R hat(Omega)", 1.0);
    push(
        &out[offsets::omega_dot(n)..offsets::omega_dot(n) + 3],
        "Omega' = Omega_dot",
        1.0,
    );
    for i in 0..n {
        push(
            s.omega[i].cross(&s.q[i]).as_slice(),
            &format!("q_{}' = omega x q", i + 1),
            1.0,
        );
    }
    push(&out[r + 3..r + 12], "ref x_0^(k+1)", g);
    for i in 0..n {
        let o = r + 12 + 12 * i;
        push(&out[o + 3..o + 12], &format!("ref q_{}^(k+1)", i + 1), 1.0);
    }
    let a = r + 12 + 12 * n;
    push(&out[a + 3..a + 9], "ref A^(k+1)", m00g);
    push(&out[a + 12..a + 18], "ref b1d^(k+1)", 1.0);
    v
}

/// Relative part of the `flat_rates` allowance, beside eight times the difference's estimate.
const RATES_REL: f64 = 1e-9;

/// `flat_rates`: Richardson central differences in time of the subject's flat state and
/// reference jets against its own rates (`rates`), accepted within
/// `8 est + 1e-9 (|num| + scale)` (`est` the difference's error estimate); the metric is the
/// ratio (tolerance 1). The step is `2^-4 / rate` (rounded down to a power of two).
pub fn check_flat_rates(subject: &dyn FlatSubject, cases: &[FlatCase]) -> CheckRow {
    let n = subject.links();
    let mut tally = Tally::new();
    for c in cases {
        let base = match evaluate(subject, c, c.t) {
            Ok(v) => v,
            Err(e) => {
                tally.error(format!("{e}; case {}", c.json()));
                continue;
            }
        };
        let h = 2f64.powi((0.0625 / c.rate()).log2().floor() as i32);
        let opts = Options {
            output_floor: rates(n, &c.params, &base)
                .iter()
                .map(|r| r.2 * 1e-3)
                .collect(),
            ..Options::default()
        };
        let f = |t: &[f64]| -> Result<Vec<f64>, RatesError> {
            evaluate(subject, c, t[0])
                .map(|o| differentiated(n, &o))
                .map_err(RatesError::Subject)
        };
        let num = match numdiff::try_jacobian_vec(f, &[c.t], &[h], &opts) {
            Ok(j) => j,
            Err(e) => {
                tally.error(format!("{e}; case {}", c.json()));
                continue;
            }
        };
        let expected = rates(n, &c.params, &base);
        let mut worst = (0.0, 0);
        for (k, (gen, _, scale)) in expected.iter().enumerate() {
            let (v, est) = (num.value[(k, 0)], num.error[(k, 0)]);
            let x = (gen - v).abs() / (8.0 * est + RATES_REL * (v.abs() + scale));
            if x.is_nan() || x > worst.0 {
                worst = (x, k);
            }
        }
        let (err, k) = worst;
        tally.record(err, FLAT_RATES_TOL, || {
            format!(
                "{}: {:e} against the time difference {:e} (estimate {:e}, h = {h:e} s); case {}",
                expected[k].1,
                expected[k].0,
                num.value[(k, 0)],
                num.error[(k, 0)],
                c.json()
            )
        });
    }
    tally.row(
        "flat_rates",
        n,
        FLAT_RATES_TOL,
        "|rate - d/dt| / (8 est + 1e-9 (|d/dt| + scale)), Richardson in time along the trajectory",
    )
}

/// Errors of the time differences: the subject's, or the differentiation's.
#[derive(Debug, thiserror::Error)]
enum RatesError {
    #[error("{0}")]
    Subject(String),
    #[error("{0}")]
    Chart(#[from] crate::chart::ChartError),
}

/// The fastest oscillation of the free cable (rad/s): `sqrt(T_i (1/m_{i-1} + 1/m_i) / l_i)` with
/// the hanging tensions, `m_0 = m`.
fn cable_rate(p: &Params) -> f64 {
    let n = p.links();
    (0..n)
        .map(|i| {
            let tail: f64 = p.mi[i..].iter().sum();
            let inner = if i == 0 { p.m } else { p.mi[i - 1] };
            (p.g.max(1.0) * tail * (1.0 / inner + 1.0 / p.mi[i]) / p.li[i]).sqrt()
        })
        .fold(0.0, f64::max)
}

/// The largest payload distance from the trajectory over `steps` RK4 steps of the reference
/// dynamics under the subject's flat inputs from its flat state at `c.t`, sampled at every step,
/// and the payload positions at the `samples + 1` equally spaced times.
fn drive(
    subject: &dyn FlatSubject,
    c: &FlatCase,
    horizon: f64,
    steps: usize,
    samples: usize,
) -> Result<(f64, Vec<Vector3<f64>>), String> {
    let n = c.links();
    let p = &c.params;
    let start = evaluate(subject, c, c.t)?;
    let rate = |tau: f64, s: &State| -> Result<State, String> {
        let u = input_of(n, &evaluate(subject, c, c.t + tau)?);
        let a = dense::forward_dynamics(p, s, &u).map_err(|e| format!("reference: {e}"))?;
        Ok(State {
            x: s.v,
            v: a.xdd,
            r: s.r * hat(&s.omega_body),
            omega_body: a.omega_dot_body,
            q: s.omega.iter().zip(&s.q).map(|(w, q)| w.cross(q)).collect(),
            omega: a.omega_dot,
        })
    };
    let tip = |s: &State| {
        s.x + s
            .q
            .iter()
            .zip(&p.li)
            .map(|(q, l)| q * *l)
            .sum::<Vector3<f64>>()
    };
    let dt = horizon / steps as f64;
    let mut s = state_of(n, &start);
    let mut worst = (tip(&s) - c.position(c.t)).norm();
    let mut at = vec![tip(&s)];
    for k in 0..steps {
        s = crate::ambient::rk4_step_at(rate, k as f64 * dt, &s, dt)?;
        let tau = (k + 1) as f64 * dt;
        worst = worst.max((tip(&s) - c.position(c.t + tau)).norm());
        if (k + 1) % (steps / samples) == 0 {
            at.push(tip(&s));
        }
    }
    Ok((worst, at))
}

/// `flat_round_trip`: the subject's flat inputs drive the reference dynamics from its flat state
/// over `horizon` seconds; the payload must stay within [`FLAT_ROUND_TRIP_TOL`] of the
/// trajectory. RK4 at a step of at most `1e-3 / rate` and `0.2 / cable rate`, halved (at most
/// four times) until the run's own error estimate, `16/15` of the largest payload difference
/// from the run at twice the step, is below a tenth of the tolerance; an unresolved case fails.
pub fn check_flat_round_trip(
    subject: &dyn FlatSubject,
    cases: &[FlatCase],
    horizon: f64,
) -> CheckRow {
    let n = subject.links();
    let mut tally = Tally::new();
    const SAMPLES: usize = 10;
    for c in cases {
        let dt = (1e-3 / c.rate()).min(0.2 / cable_rate(&c.params));
        let mut steps = SAMPLES * ((horizon / dt / SAMPLES as f64).ceil() as usize).max(1);
        let mut previous: Option<Vec<Vector3<f64>>> = None;
        let mut result = Err("no run".to_string());
        for _ in 0..5 {
            match drive(subject, c, horizon, steps, SAMPLES) {
                Ok((err, at)) => {
                    let est = previous.as_ref().map(|prev| {
                        prev.iter()
                            .zip(&at)
                            .map(|(a, b)| (a - b).norm())
                            .fold(0.0, f64::max)
                            * 16.0
                            / 15.0
                    });
                    result = Ok((err, est, steps));
                    if est.is_some_and(|e| e <= FLAT_ROUND_TRIP_TOL / 10.0) {
                        break;
                    }
                    previous = Some(at);
                }
                Err(e) => {
                    result = Err(e);
                    break;
                }
            }
            steps *= 2;
        }
        match result {
            Ok((err, Some(est), steps)) if est <= FLAT_ROUND_TRIP_TOL / 10.0 => {
                tally.record(err, FLAT_ROUND_TRIP_TOL, || {
                    format!(
                        "payload {err:e} m from the trajectory within {horizon} s (RK4, {steps} \
                         steps, estimate {est:e} m); case {}",
                        c.json()
                    )
                })
            }
            Ok((err, est, steps)) => tally.error(format!(
                "integration not resolved: estimate {est:?} m at {steps} steps (payload error \
                 {err:e} m); case {}",
                c.json()
            )),
            Err(e) => tally.error(format!("{e}; case {}", c.json())),
        }
    }
    tally.row(
        "flat_round_trip",
        n,
        FLAT_ROUND_TRIP_TOL,
        "max |payload - trajectory| (m) under the flat inputs from the flat state, RK4 step-halved",
    )
}

/// `flat_map (f32)`: a single-precision subject against the independent `f64` map, relative to
/// `max(|ref|, natural scale)`, with the bound `tol` ([`FLAT_F32_TOL`] for [`flat_cases`]).
pub fn check_flat_f32(subject: &dyn FlatSubject, cases: &[FlatCase], tol: f64) -> CheckRow {
    let mut row = check_flat_map_with(subject, cases, tol);
    row.function = "flat_map (f32)".into();
    row.metric = "|f32 - independent f64| / max(|independent|, natural scale)";
    row
}

fn check_flat_map_with(subject: &dyn FlatSubject, cases: &[FlatCase], tol: f64) -> CheckRow {
    let n = subject.links();
    let mut tally = Tally::new();
    for c in cases {
        let (payload, b1d) = (c.payload(c.t), c.b1d(c.t));
        let reference = match flat::flat_map_slices(&c.params, &payload, &b1d) {
            Ok(v) => v,
            Err(e) => {
                tally.error(format!("independent map: {e}; case {}", c.json()));
                continue;
            }
        };
        match evaluate(subject, c, c.t) {
            Ok(out) => {
                let (err, i) =
                    worst_entry(&out, &reference, &layout_scales(&c.params), 1..out.len());
                tally.record(err, tol, || {
                    format!(
                        "{}: {:e} against {:e} (relative {err:e}); case {}",
                        entry_name(n, i),
                        out[i],
                        reference[i],
                        c.json()
                    )
                });
            }
            Err(e) => tally.error(format!("{e}; case {}", c.json())),
        }
    }
    tally.row("flat_map", n, tol, "")
}

/// The independent map as a subject (no tracking controller): what the checks are developed and
/// unit-tested on, and a reference for subjects that wrap it.
pub struct Independent {
    /// Number of links.
    pub n: usize,
}

impl FlatSubject for Independent {
    fn links(&self) -> usize {
        self.n
    }
    fn flat_map(&self, p: &Params, payload: &[f64], b1d: &[f64]) -> Result<Vec<f64>, String> {
        flat::flat_map_slices(p, payload, b1d).map_err(|e| e.to_string())
    }
    fn track(
        &self,
        _: &Params,
        _: &crate::linear::feedback::Gains,
        _: &crate::linear::feedback::AttitudeGains,
        _: &[f64],
        _: &State,
    ) -> Result<super::control::ControlOutput, String> {
        Err("the independent flat map has no tracking controller".into())
    }
}
