//! The cross-checks run by `cargo xtask verify` and the test suite, against any implementation of
//! the dynamics (a [`Subject`]): compiled generated code, an interpreted trace, a seeded fault.
//!
//! Each check draws on-manifold cases from [`crate::strategies`] with a fixed seed, compares the
//! subject with the reference (or with a physical law) and returns a [`CheckRow`]: the worst and
//! median error, the tolerance and the verdict, and the first failing case as case JSON.

use proptest::strategy::{Strategy, ValueTree};
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

use crate::case::flat::flat_out;
use crate::case::json::{Case, CaseJson};
use crate::chart::ChartError;
use crate::energy;
use crate::linear::prop2::{paper_params, Prop2};
use crate::model::{Accel, Input, Params, State};
use crate::numdiff::{self, NumJacobian, Options};
use crate::{dense, strategies};

/// An implementation of the dynamics under test, in the generated crate's flat layouts.
pub trait Subject {
    /// Number of links it is specialized for.
    fn links(&self) -> usize;
    /// `[xdd, Omega_dot, omega_dot_i, qdd_i, T_i]`.
    fn accel(&self, p: &Params, s: &State, u: &Input) -> Result<Vec<f64>, String>;
    /// `(d accel / d state-tangent, d accel / d input)`, row-major.
    fn jacobians(&self, p: &Params, s: &State, u: &Input) -> Result<(Vec<f64>, Vec<f64>), String>;
    /// `(A, B)` of the linearized error dynamics, row-major.
    fn linearize(&self, p: &Params, s: &State, u: &Input) -> Result<(Vec<f64>, Vec<f64>), String>;
}

/// One line of the verification table.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CheckRow {
    /// What was checked (`forward_dynamics`, `tensions`, `jacobians`, ...).
    pub function: String,
    /// Number of links.
    pub n: usize,
    /// Number of cases evaluated.
    pub cases: usize,
    /// Largest error over all cases and outputs (see `metric`).
    pub max_error: f64,
    /// Median over cases of the per-case largest error.
    pub median_error: f64,
    /// The error allowed.
    pub tolerance: f64,
    /// How the error is measured.
    pub metric: &'static str,
    /// `max_error <= tolerance` and every evaluation succeeded.
    pub passed: bool,
    /// The first failure: what went wrong and the case (case JSON), for `cargo xtask eval`.
    pub failure: Option<String>,
}

/// Relative error of the forward dynamics allowed against the reference.
pub const DYNAMICS_TOL: f64 = 1e-11;

/// Natural scale of each output row: `g` for `xdd`, `1 rad/s^2` for `Omega_dot`, `g / l_i` for
/// the link terms, `g sum m_i` for tensions (errors are measured against `max(|ref|, scale)`).
pub fn natural_scales(p: &Params) -> Vec<f64> {
    let n = p.links();
    let mut s = vec![p.g.max(1.0); 3];
    s.extend([1.0; 3]);
    for _ in 0..2 {
        for i in 0..n {
            s.extend([p.g.max(1.0) / p.li[i]; 3]);
        }
    }
    let total: f64 = p.mi.iter().sum();
    s.extend(std::iter::repeat_n(p.g.max(1.0) * total, n));
    s
}

/// Deterministic cases for `n` links: generic, nearly folded and equilibrium states.
pub fn sample_cases(n: usize, count: usize, seed: u64) -> Vec<(Params, State, Input)> {
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    bytes[8..16].copy_from_slice(&(n as u64).to_le_bytes());
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &bytes);
    let mut runner = TestRunner::new_with_rng(Config::default(), rng);
    let strategy = strategies::case(n..=n);
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        match strategy.new_tree(&mut runner) {
            Ok(tree) => out.push(tree.current()),
            Err(_) => break,
        }
    }
    out
}

fn case_json(p: &Params, s: &State, u: &Input) -> String {
    let case = Case {
        params: p.clone(),
        state: s.clone(),
        input: *u,
    };
    let json: CaseJson = case.to_json();
    serde_json::to_string(&json).unwrap_or_else(|e| format!("(unprintable case: {e})"))
}

struct Tally {
    per_case: Vec<f64>,
    failure: Option<String>,
    errored: bool,
}

impl Tally {
    fn new() -> Tally {
        Tally {
            per_case: Vec::new(),
            failure: None,
            errored: false,
        }
    }

    fn record(&mut self, err: f64, tol: f64, what: impl FnOnce() -> String) {
        self.per_case.push(err);
        if (err.is_nan() || err > tol) && self.failure.is_none() {
            self.failure = Some(what());
        }
    }

    fn error(&mut self, what: String) {
        self.errored = true;
        if self.failure.is_none() {
            self.failure = Some(what);
        }
    }

    fn row(mut self, function: &str, n: usize, tol: f64, metric: &'static str) -> CheckRow {
        self.per_case.sort_by(|a, b| a.total_cmp(b));
        let max = self.per_case.last().copied().unwrap_or(0.0);
        let median = self
            .per_case
            .get(self.per_case.len() / 2)
            .copied()
            .unwrap_or(0.0);
        CheckRow {
            function: function.to_string(),
            n,
            cases: self.per_case.len(),
            max_error: max,
            median_error: median,
            tolerance: tol,
            metric,
            passed: !self.errored && max <= tol && !self.per_case.is_empty(),
            failure: self.failure,
        }
    }
}

/// Worst `|a - b| / max(|b|, scale)` over `rows`, with its row.
fn relative(a: &[f64], b: &[f64], scales: &[f64], rows: std::ops::Range<usize>) -> (f64, usize) {
    rows.map(|i| ((a[i] - b[i]).abs() / b[i].abs().max(scales[i]), i))
        .fold(
            (0.0, 0),
            |acc, e| if e.0.is_nan() || e.0 > acc.0 { e } else { acc },
        )
}

/// Forward dynamics (accelerations) and tensions against the reference dense solve.
pub fn check_forward_dynamics(
    subject: &dyn Subject,
    cases: &[(Params, State, Input)],
) -> Vec<CheckRow> {
    let n = subject.links();
    let (mut acc, mut ten) = (Tally::new(), Tally::new());
    for (p, s, u) in cases {
        let reference = match dense::forward_dynamics(p, s, u) {
            Ok(a) => flat_out(&a),
            Err(e) => {
                acc.error(format!(
                    "reference failed: {e}; case {}",
                    case_json(p, s, u)
                ));
                continue;
            }
        };
        let got = match subject.accel(p, s, u) {
            Ok(v) if v.len() == reference.len() => v,
            Ok(v) => {
                acc.error(format!("{} outputs, expected {}", v.len(), reference.len()));
                continue;
            }
            Err(e) => {
                acc.error(format!("subject failed: {e}; case {}", case_json(p, s, u)));
                continue;
            }
        };
        let scales = natural_scales(p);
        let split = 6 + 6 * n;
        let (ea, ra) = relative(&got, &reference, &scales, 0..split);
        let (et, rt) = relative(&got, &reference, &scales, split..split + n);
        let describe = |row: usize| {
            format!(
                "output row {row}: {} vs reference {}; case {}",
                got[row],
                reference[row],
                case_json(p, s, u)
            )
        };
        acc.record(ea, DYNAMICS_TOL, || describe(ra));
        ten.record(et, DYNAMICS_TOL, || describe(rt));
    }
    let metric = "|gen - ref| / max(|ref|, natural scale)";
    vec![
        acc.row("forward_dynamics", n, DYNAMICS_TOL, metric),
        ten.row("tensions", n, DYNAMICS_TOL, metric),
    ]
}

/// Largest `|gen - num| / (8 err + rel (|num| + row scale))` over the matrix, with its entry.
fn normalized(gen: &[f64], num: &NumJacobian, scales: &[f64], rel: f64) -> (f64, usize, usize) {
    let cols = num.value.ncols();
    let mut worst = (0.0, 0, 0);
    for r in 0..num.value.nrows() {
        for c in 0..cols {
            let (g, v, e) = (gen[r * cols + c], num.value[(r, c)], num.error[(r, c)]);
            let allowed = 8.0 * e + rel * (v.abs() + scales[r]);
            let x = (g - v).abs() / allowed;
            if x.is_nan() || x > worst.0 {
                worst = (x, r, c);
            }
        }
    }
    worst
}

/// Tangent-space Jacobians against Richardson central differences of the reference through the
/// chart; the error is normalized by the difference's own error estimate (tolerance 1).
pub fn check_jacobians(subject: &dyn Subject, cases: &[(Params, State, Input)]) -> CheckRow {
    let n = subject.links();
    let mut tally = Tally::new();
    for (p, s, u) in cases {
        let scales = natural_scales(p);
        let opts = Options {
            output_floor: scales.clone(),
            ..Options::default()
        };
        let f = |s: &State, u: &Input| -> Result<Vec<f64>, ChartError> {
            dense::forward_dynamics(p, s, u)
                .map(|a| flat_out(&a))
                .map_err(|_| ChartError::NonFinite {
                    coordinate: None,
                    output: 0,
                })
        };
        let num = numdiff::try_jacobian_state(f, s, u, &opts)
            .and_then(|js| Ok((js, numdiff::try_jacobian_input(f, s, u, &opts)?)));
        let (num_s, num_u) = match num {
            Ok(v) => v,
            Err(e) => {
                tally.error(format!("numerical Jacobian failed: {e}"));
                continue;
            }
        };
        let (js, ju) = match subject.jacobians(p, s, u) {
            Ok(v) if v.0.len() == num_s.value.len() && v.1.len() == num_u.value.len() => v,
            Ok(_) => {
                tally.error("Jacobians of the wrong size".to_string());
                continue;
            }
            Err(e) => {
                tally.error(format!("subject failed: {e}"));
                continue;
            }
        };
        let a = normalized(&js, &num_s, &scales, 1e-9);
        let b = normalized(&ju, &num_u, &scales, 1e-9);
        let (x, what, r, c, g, v) = if a.0 >= b.0 {
            let cols = num_s.value.ncols();
            (
                a.0,
                "state",
                a.1,
                a.2,
                js[a.1 * cols + a.2],
                num_s.value[(a.1, a.2)],
            )
        } else {
            (
                b.0,
                "input",
                b.1,
                b.2,
                ju[b.1 * 4 + b.2],
                num_u.value[(b.1, b.2)],
            )
        };
        tally.record(x, 1.0, || {
            format!(
                "d/d{what}[{r}][{c}]: {g} vs numeric {v}; case {}",
                case_json(p, s, u)
            )
        });
    }
    tally.row(
        "jacobians",
        n,
        1.0,
        "|gen - num| / (8 est + 1e-9 (|num| + scale))",
    )
}

/// The linearization `(A, B)` against the numerical linearization of the reference's vector
/// field pulled back through the chart (normalized like [`check_jacobians`]).
pub fn check_linearization(subject: &dyn Subject, cases: &[(Params, State, Input)]) -> CheckRow {
    let n = subject.links();
    let mut tally = Tally::new();
    for (p, s, u) in cases {
        let model = |s: &State, u: &Input| -> Result<Accel, ChartError> {
            dense::forward_dynamics(p, s, u).map_err(|_| ChartError::NonFinite {
                coordinate: None,
                output: 0,
            })
        };
        let (num_a, num_b) = match numdiff::linearization(model, s, u, &Options::default()) {
            Ok(v) => v,
            Err(e) => {
                tally.error(format!("numerical linearization failed: {e}"));
                continue;
            }
        };
        let (ga, gb) = match subject.linearize(p, s, u) {
            Ok(v) if v.0.len() == num_a.value.len() && v.1.len() == num_b.value.len() => v,
            Ok(_) => {
                tally.error("linearization of the wrong size".to_string());
                continue;
            }
            Err(e) => {
                tally.error(format!("subject failed: {e}"));
                continue;
            }
        };
        let row_scales = |m: &NumJacobian| -> Vec<f64> {
            (0..m.value.nrows())
                .map(|r| m.value.row(r).iter().fold(1.0f64, |a, v| a.max(v.abs())))
                .collect()
        };
        let a = normalized(&ga, &num_a, &row_scales(&num_a), 1e-7);
        let b = normalized(&gb, &num_b, &row_scales(&num_b), 1e-7);
        let worst = a.0.max(b.0);
        tally.record(worst, 1.0, || {
            let (m, e) = if a.0 >= b.0 { ("A", a) } else { ("B", b) };
            format!("{m}[{}][{}]; case {}", e.1, e.2, case_json(p, s, u))
        });
    }
    tally.row(
        "linearize",
        n,
        1.0,
        "|gen - num| / (8 est + 1e-7 (|num| + row max))",
    )
}

/// Relative energy drift allowed over a short zero-input trajectory.
pub const ENERGY_TOL: f64 = 1e-9;

/// Physical law along a short trajectory of the subject's own dynamics with `f = 0`, `M = 0`:
/// the total energy (eqs. KE, PE) is conserved and `|q_i| = 1`, `q_i . omega_i = 0` hold. Classical RK4 on the ambient coordinates with a
/// small step, so the integration error (O(dt^4)) is far below the tolerance.
pub fn check_energy(subject: &dyn Subject, cases: &[(Params, State, Input)]) -> Vec<CheckRow> {
    let n = subject.links();
    let mut tally = Tally::new();
    let mut constraints = Tally::new();
    let zero = Input {
        f: 0.0,
        m: nalgebra::Vector3::zeros(),
    };
    for (p, s0, _) in cases {
        // Moderate rates keep the step small relative to the fastest motion.
        let mut s = s0.clone();
        for w in &mut s.omega {
            let norm = w.norm();
            if norm > 3.0 {
                *w *= 3.0 / norm;
            }
        }
        let norm = s.omega_body.norm();
        if norm > 3.0 {
            s.omega_body *= 3.0 / norm;
        }
        let e0 = energy::total_energy(p, &s);
        let scale = e0
            .abs()
            .max(energy::kinetic_energy(p, &s))
            .max(p.g * (p.m + p.mi.iter().sum::<f64>()) * p.li.iter().sum::<f64>());
        let (dt, steps) = (1e-4, 500);
        let mut failed = None;
        for _ in 0..steps {
            match rk4_step(subject, p, &s, &zero, dt) {
                Ok(next) => s = next,
                Err(e) => {
                    failed = Some(e);
                    break;
                }
            }
        }
        if let Some(e) = failed {
            tally.error(format!("subject failed along the trajectory: {e}"));
            continue;
        }
        let drift = (energy::total_energy(p, &s) - e0).abs() / scale;
        tally.record(drift, ENERGY_TOL, || {
            format!(
                "energy drift {drift:e} over {} s; initial case {}",
                dt * steps as f64,
                case_json(p, s0, &zero)
            )
        });
        // With q_i' = omega_i x q_i, |q_i| is kept by the kinematics; q_i . omega_i stays zero
        // only if the subject's omega_dot_i is perpendicular to q_i.
        let off =
            s.q.iter()
                .zip(&s.omega)
                .map(|(q, w)| {
                    (q.norm() - 1.0)
                        .abs()
                        .max(q.dot(w).abs() / (1.0 + w.norm()))
                })
                .fold(0.0, f64::max);
        constraints.record(off, CONSTRAINT_TOL, || {
            format!(
                "constraint drift {off:e}; initial case {}",
                case_json(p, s0, &zero)
            )
        });
    }
    vec![
        tally.row(
            "energy (f = 0, M = 0)",
            n,
            ENERGY_TOL,
            "|E(t) - E(0)| / energy scale, t = 0.05 s",
        ),
        constraints.row(
            "constraints (f = 0, M = 0)",
            n,
            CONSTRAINT_TOL,
            "max(||q_i| - 1|, |q_i . omega_i| / (1 + |omega_i|)), t = 0.05 s",
        ),
    ]
}

/// Constraint drift allowed along the same trajectory.
pub const CONSTRAINT_TOL: f64 = 1e-10;

/// Derivative of the ambient state `[x, v, R, Omega, q_i, omega_i]` from the subject.
fn ambient_rate(subject: &dyn Subject, p: &Params, s: &State, u: &Input) -> Result<State, String> {
    let n = s.q.len();
    let a = subject.accel(p, s, u)?;
    let v3 = |o: usize| nalgebra::Vector3::new(a[o], a[o + 1], a[o + 2]);
    Ok(State {
        x: s.v,
        v: v3(0),
        r: s.r * crate::chart::hat(&s.omega_body),
        omega_body: v3(3),
        q: (0..n).map(|i| s.omega[i].cross(&s.q[i])).collect(),
        omega: (0..n).map(|i| v3(6 + 3 * i)).collect(),
    })
}

fn rk4_step(
    subject: &dyn Subject,
    p: &Params,
    s: &State,
    u: &Input,
    dt: f64,
) -> Result<State, String> {
    crate::ambient::rk4_step(|s| ambient_rate(subject, p, s, u), s, dt)
}

/// Every check, with `cases` random cases for the dynamics and fewer for the costlier ones.
pub fn run_all(subject: &dyn Subject, cases: usize, seed: u64) -> Vec<CheckRow> {
    let n = subject.links();
    let sample = sample_cases(n, cases.max(1), seed);
    let few = &sample[..(cases / 8).clamp(2, sample.len())];
    let mut rows = check_forward_dynamics(subject, &sample);
    let mut params = vec![paper_params(n)];
    params.extend(few.iter().map(|(p, _, _)| p.clone()));
    rows.push(check_proposition2(subject, &params));
    rows.push(check_jacobians(subject, few));
    rows.push(check_linearization(subject, &few[..few.len().min(4)]));
    rows.extend(check_energy(subject, few));
    rows
}

/// Relative error (natural scales) allowed for single-precision forward dynamics at flight states.
pub const F32_FLIGHT_TOL: f64 = 5e-5;

/// Error distribution of a single-precision subject's forward dynamics against the reference at
/// flight states ([`strategies::flight_case`]): one row with max and median, tolerance
/// [`F32_FLIGHT_TOL`], and the 99th percentile in the metric text.
pub fn check_f32_flight(subject: &dyn Subject, cases: usize, seed: u64) -> CheckRow {
    let n = subject.links();
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let mut runner = TestRunner::new_with_rng(
        Config::default(),
        TestRng::from_seed(RngAlgorithm::ChaCha, &bytes),
    );
    let strategy = strategies::flight_case(n);
    let mut tally = Tally::new();
    for _ in 0..cases {
        let Ok(tree) = strategy.new_tree(&mut runner) else {
            break;
        };
        let (p, s, u) = tree.current();
        let reference = match dense::forward_dynamics(&p, &s, &u) {
            Ok(a) => flat_out(&a),
            Err(e) => {
                tally.error(format!("reference failed: {e}"));
                continue;
            }
        };
        match subject.accel(&p, &s, &u) {
            Ok(got) if got.len() == reference.len() => {
                let scales = natural_scales(&p);
                let (err, row) = relative(&got, &reference, &scales, 0..got.len());
                tally.record(err, F32_FLIGHT_TOL, || {
                    format!(
                        "row {row}: {} vs {}; case {}",
                        got[row],
                        reference[row],
                        case_json(&p, &s, &u)
                    )
                });
            }
            Ok(_) => tally.error("wrong number of outputs".to_string()),
            Err(e) => tally.error(e),
        }
    }
    tally.row(
        "forward_dynamics (f32)",
        n,
        F32_FLIGHT_TOL,
        "|gen - ref| / max(|ref|, natural scale), flight states",
    )
}

/// Allowed difference from Proposition 2, relative to `1 + |expected|`.
pub const PROPOSITION2_TOL: f64 = 1e-9;

/// At the hanging equilibrium (`R = I`, `q_i = e3`, `f = M00 g`) the subject's linearization
/// must reduce to the paper's Proposition 2 ([`Prop2`]): in the `(dx, xi)` and
/// `(dv, domega)` blocks `[0 I; -M^-1 G 0]`, the thrust column `M^-1 [I; 0] (-e3)`, the attitude
/// coupling `M^-1 [I; 0] M00 g hat(e3)`, and `eta_dot = dOmega`, `dOmega_dot = J^-1 dM`.
pub fn check_proposition2(subject: &dyn Subject, params: &[Params]) -> CheckRow {
    let n = subject.links();
    let mut tally = Tally::new();
    for p in params {
        let (s, u) = strategies::hanging_equilibrium(p);
        let space = match Prop2::new(p).and_then(|m| Ok((m.state_space()?, m))) {
            Ok(v) => v,
            Err(e) => {
                tally.error(format!("Proposition 2 failed: {e}"));
                continue;
            }
        };
        let ((ss, model), d) = (space, crate::chart::tangent_dim(n));
        let (a, b) = match subject.linearize(p, &s, &u) {
            Ok(v) if v.0.len() == d * d && v.1.len() == d * 4 => v,
            Ok(_) => {
                tally.error("linearization of the wrong size".to_string());
                continue;
            }
            Err(e) => {
                tally.error(e);
                continue;
            }
        };
        let k = 3 + 2 * n;
        // Positions of Proposition 2's coordinates in the tangent vector.
        let pos: Vec<usize> = (0..3).chain(12..12 + 2 * n).collect();
        let vel: Vec<usize> = (3..6).chain(12 + 2 * n..12 + 4 * n).collect();
        let z: Vec<usize> = pos.iter().chain(&vel).copied().collect();
        let mut worst = (0.0f64, String::new());
        let mut see = |got: f64, want: f64, what: &dyn Fn() -> String| {
            let e = (got - want).abs() / (1.0 + want.abs());
            if e.is_nan() || e > worst.0 {
                worst = (e, what());
            }
        };
        let f0 = model.m00 * p.g;
        let jinv = p.j.try_inverse().unwrap_or_else(nalgebra::Matrix3::zeros);
        for r in 0..2 * k {
            for c in 0..2 * k {
                see(a[z[r] * d + z[c]], ss.a[(r, c)], &|| {
                    format!("A[{}][{}]", z[r], z[c])
                });
            }
            // Thrust: du = -df e3; attitude: du = f0 hat(e3) eta.
            see(b[z[r] * 4], -ss.b[(r, 2)], &|| format!("B[{}][f]", z[r]));
            for e in 0..3 {
                // hat(e3) e_k = e3 x e_k.
                let hat_e3_e = [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 0.0]][e];
                let want: f64 = (0..3).map(|j| ss.b[(r, j)] * f0 * hat_e3_e[j]).sum();
                see(a[z[r] * d + 6 + e], want, &|| {
                    format!("A[{}][eta {e}]", z[r])
                });
                see(b[z[r] * 4 + 1 + e], 0.0, &|| format!("B[{}][M {e}]", z[r]));
            }
        }
        for e in 0..3 {
            see(a[(6 + e) * d + 9 + e], 1.0, &|| {
                format!("A[eta {e}][dOmega {e}]")
            });
            for c in 0..3 {
                see(b[(9 + e) * 4 + 1 + c], jinv[(e, c)], &|| {
                    format!("B[dOmega {e}][M {c}]")
                });
            }
        }
        let (err, at) = worst;
        tally.record(err, PROPOSITION2_TOL, || {
            format!("{at}; params {}", case_json(p, &s, &u))
        });
    }
    tally.row(
        "proposition 2",
        n,
        PROPOSITION2_TOL,
        "|gen - closed form| / (1 + |closed form|) at hanging equilibria",
    )
}
