//! The geometric controller checked by what it must do, not by a second transcription of it.
//!
//! Along the actual closed-loop flow (the reference dynamics [`dense::forward_dynamics`] driven by
//! the subject's own `(f, M)`, integrated by classical RK4) the time derivatives are taken
//! numerically, and the subject's outputs must satisfy:
//!
//! - **the attitude law** that eq. (Mi) is designed to impose,
//!   `J e_Omega_dot + k_R e_R + k_Omega e_Omega = 0` (`k_R`, `k_Omega` the printed
//!   `k_R / eps^2`, `k_Omega / eps`), with `e_R = vee(R_c^T R - R^T R_c) / 2` and
//!   `e_Omega = Omega - R^T R_c Omega_c` formed here from `R`, `Omega` and the subject's `R_c`,
//!   `Omega_c` along the flow;
//! - **the feed-forward**: `hat(Omega_c) = R_c^T dR_c/dt` and
//!   `hat(Omega_c_dot) = skew(R_c^T d^2R_c/dt^2)` (since `R_c'' = R_c (hat(Omega_c)^2 +
//!   hat(Omega_c_dot))` and `hat^2` is symmetric);
//! - **the derivatives of the ideal force**: `A_dot`, `A_ddot` against those of the subject's `A`;
//! - **the algebra of eq. (fi) and of `R_c`**: `f = -A . R e3`, `R_c e3 = -A / |A|`,
//!   `R_c in SO(3)`, `b1c` in the plane of `b1d` and `b3c` with `b1c . b1d > 0`, and the subject's
//!   own `e_R`, `e_Omega` equal to the definitions;
//! - **hover**: at a resting hanging state at the set point with the heading `b1d = R e1`, the
//!   command holds it: `f = M00 g`, `M = 0`, `R_c = R`, no acceleration of the reference.
//!
//! Cases ([`control_cases`]): random parameters and on-manifold states of
//! [`crate::strategies`] (generic, nearly folded, flight, in turn), random set points `x_d` and
//! headings `b1d` (at least 20 degrees from `b3c`, `|A| >= 0.2 M00 g`), random positive gains
//! scaled to the parameters, and every fourth case the paper's example with the paper's gains.
//! Single precision is checked at flight states ([`flight_control_cases`]).
//!
//! # Step and tolerance
//!
//! The derivatives at `t = 0` are eighth-order central differences on nine samples at
//! `t = j h / 2`, `j = -4..4`, the state carried there by RK4 steps of `h / 4` from `t = 0`. The
//! RK4 error is smooth in `t` and of order `(h/4)^4` with a small constant (`~1/2880` against
//! `1/90` for a fourth-order stencil), so the error of a step is of fourth order at least. The
//! step sweeps down by halves from `16 STEP / rho` (`rho` the fastest rate of the state and of
//! the command: body and link rates, `Omega_c`, `|A_dot| / |A|`, square roots of the link
//! accelerations, of `|Omega_c_dot|` and of `|A_ddot| / |A|`). The error of a step is estimated
//! from the next one, `16/15 |D(h) - D(h/2)|` (fourth order at least), or, where three steps show
//! the differences falling by 12 or more, `|D(h) - D(h/2)| / 15` for the shorter one; to either
//! is added the rounding, three times the noise of the samples (their eighth difference, the
//! smallest over the steps, carried through the weights). Each row keeps its step with the
//! smallest estimate; the sweep stops when every row has one below a hundredth of its tolerance
//! (or at a quarter of `STEP` over the attitude loop's rates `sqrt(k_R / J)`, `k_Omega / J`). A
//! case whose best estimate stays above a tenth of the tolerance is reported as unresolved: a
//! failure of the check, never a pass. The tolerances ([`Bounds`]) are fixed and relative to the
//! natural scale of each quantity; measured errors of the committed modules and of perturbed
//! controllers are in docs/verification.md.

use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

use super::row::{case_json, CheckRow, Tally};
use crate::chart::{hat, vee};
use crate::control::ideal_force;
use crate::dense;
use crate::linear::feedback::{AttitudeGains, Gains, LinkFeedback};
use crate::linear::prop2::paper_params;
use crate::model::{Input, Params, State};
use crate::strategies;

/// Whether the subject could form a command.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControlStatus {
    /// A command was formed.
    Ok,
    /// `|A|` (nearly) vanishes.
    ThrustDegenerate,
    /// `b1d` is (nearly) parallel to `b3c`.
    HeadingDegenerate,
}

/// What a controller returns (the fields of the generated `Control`).
#[derive(Clone, Debug, PartialEq)]
pub struct ControlOutput {
    /// Thrust `f`.
    pub f: f64,
    /// Moment `M`.
    pub moment: Vector3<f64>,
    /// Ideal force `A`.
    pub a: Vector3<f64>,
    /// `A_dot` along the closed-loop flow.
    pub a_dot: Vector3<f64>,
    /// `A_ddot` along the closed-loop flow.
    pub a_ddot: Vector3<f64>,
    /// Commanded attitude `R_c`.
    pub r_c: Matrix3<f64>,
    /// `Omega_c`.
    pub omega_c: Vector3<f64>,
    /// `Omega_c_dot`.
    pub omega_c_dot: Vector3<f64>,
    /// The subject's attitude error `e_R`.
    pub e_r: Vector3<f64>,
    /// The subject's angular velocity error `e_Omega`.
    pub e_omega: Vector3<f64>,
    /// Whether the command was defined.
    pub status: ControlStatus,
}

/// A controller under test.
pub trait ControlSubject {
    /// Number of links it is specialized for.
    fn links(&self) -> usize;
    /// Unit roundoff of its arithmetic (`f64::EPSILON / 2` or `f32::EPSILON / 2`); single
    /// precision is checked with the looser bounds of [`Bounds::single`].
    fn unit_roundoff(&self) -> f64 {
        f64::EPSILON / 2.0
    }
    /// The command at state `s` for the set point `x_d` and the heading `b1d`.
    fn control(
        &self,
        p: &Params,
        gains: &Gains,
        att: &AttitudeGains,
        x_d: &Vector3<f64>,
        b1d: &Vector3<f64>,
        s: &State,
    ) -> Result<ControlOutput, String>;
}

/// One case of the control check.
#[derive(Clone, Debug, PartialEq)]
pub struct ControlCase {
    /// Model parameters.
    pub params: Params,
    /// Position and link gains.
    pub gains: Gains,
    /// Attitude gains.
    pub att: AttitudeGains,
    /// Set point.
    pub x_d: Vector3<f64>,
    /// Desired heading (unit).
    pub b1d: Vector3<f64>,
    /// State.
    pub state: State,
}

/// The tolerances of the rows and the relative step of the differentiation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// Attitude law, relative to the moment scale.
    pub law: f64,
    /// `Omega_c`, `Omega_c_dot`, relative to their scales.
    pub feed_forward: f64,
    /// `A_dot`, `A_ddot`, relative to their scales.
    pub force: f64,
    /// `f`, `R_c`, `e_R`, `e_Omega` (no differentiation).
    pub algebra: f64,
    /// Hover.
    pub hover: f64,
    /// `h rho`, the motion over one step.
    pub step: f64,
    /// Whether `Omega_c_dot` and `A_ddot` are compared (second derivatives), or only `Omega_c`
    /// and `A_dot`.
    pub second_derivatives: bool,
}

impl Bounds {
    /// Double precision. The committed modules measure at most `1e-10` on the attitude law
    /// (a first derivative) and `1.2e-8` on the feed-forward and the derivatives of `A` (second
    /// derivatives, rounding-limited in stiff cases); the tolerances sit about a hundred times
    /// above, and a fault of `1e-3` of one term of the moment, the feed-forward or `A_dot`,
    /// `A_ddot` lands three orders of magnitude (or more) above them. The algebra and hover are
    /// rounding only (measured `1e-15`, `3e-13`).
    pub const fn double() -> Bounds {
        Bounds {
            law: 1e-8,
            feed_forward: 1e-6,
            force: 1e-6,
            algebra: 1e-12,
            hover: 1e-12,
            step: 1e-2,
            second_derivatives: true,
        }
    }

    /// Single precision (the `f32` module, at flight states). Its outputs carry rounding of
    /// `1e-7` and more (positions of metres in `f32` times `k_x`), which second differences
    /// amplify past any useful bound (`5e-3` measured), so `Omega_c_dot` and `A_ddot` are not
    /// compared (a wrong `Omega_c_dot` still shows in the attitude law, through `M`); measured
    /// `3e-5` on the attitude law, `5e-5` on `Omega_c` and `A_dot`, `4e-7` on the algebra,
    /// `2.5e-7` at hover. Faults of `1e-2` of `Omega_c`, `A_dot` and `1e-4` of `f` are caught,
    /// `1e-3` ones are not.
    pub const fn single() -> Bounds {
        Bounds {
            law: 1e-3,
            feed_forward: 1e-3,
            force: 1e-3,
            algebra: 1e-5,
            hover: 1e-5,
            step: 5e-2,
            second_derivatives: false,
        }
    }

    /// The row name for these bounds: `function`, with ` (f32)` for single precision.
    pub fn name(&self, function: &str) -> String {
        if *self == Bounds::single() {
            format!("{function} (f32)")
        } else {
            function.to_string()
        }
    }

    /// The bounds for a subject of this unit roundoff.
    pub fn for_roundoff(u: f64) -> Bounds {
        if u > 1e-10 {
            Bounds::single()
        } else {
            Bounds::double()
        }
    }
}

/// Smallest angle between `b1d` and `b3c` in the cases (radians, 20 degrees).
pub const MIN_HEADING_ANGLE: f64 = 0.35;

/// Smallest `|A| / (M00 g)` in the cases.
pub const MIN_FORCE: f64 = 0.2;

fn seeded_runner(n: usize, seed: u64) -> TestRunner {
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    bytes[8..16].copy_from_slice(&(n as u64).to_le_bytes());
    bytes[16..24].copy_from_slice(b"control!");
    TestRunner::new_with_rng(
        Config::default(),
        TestRng::from_seed(RngAlgorithm::ChaCha, &bytes),
    )
}

pub(crate) fn total_mass(p: &Params) -> f64 {
    p.m + p.mi.iter().sum::<f64>()
}

/// Random positive gains for `p`: `k_x / M00` log-uniform in `[1, 30] 1/s^2`, `k_v / M00` in
/// `[1, 10] 1/s`, `k_q_i / (M00 g)` in `[0.01, 2]`, `k_omega_i / M00` in `[0.01, 1] s`; the
/// attitude loop `k_R / eps^2 = |J| w^2`, `k_Omega / eps = 2 zeta w |J|` with `w` log-uniform in
/// `[3, 30] rad/s` and `zeta` in `[0.3, 1.5]` (the paper's are `w = 10.8`, `zeta = 0.91`).
pub(crate) fn gains_for(p: &Params) -> impl Strategy<Value = (Gains, AttitudeGains)> {
    let n = p.links();
    let m00 = total_mass(p);
    let jn = p.j.symmetric_eigenvalues().max();
    let g = p.g.max(1.0);
    let lu = |lo: f64, hi: f64| (lo.log10()..=hi.log10()).prop_map(|e| 10f64.powf(e));
    (
        lu(1.0, 30.0),
        lu(1.0, 10.0),
        proptest::collection::vec((lu(0.01, 2.0), lu(0.01, 1.0)), n),
        lu(3.0, 30.0),
        0.3..=1.5f64,
    )
        .prop_map(move |(kx, kv, links, w, zeta)| {
            (
                Gains {
                    k_x: m00 * kx,
                    k_v: m00 * kv,
                    k_q: links.iter().map(|l| m00 * g * l.0).collect(),
                    k_omega: links.iter().map(|l| m00 * l.1).collect(),
                },
                AttitudeGains {
                    k_r_over_eps2: jn * w * w,
                    k_omega_over_eps: 2.0 * zeta * w * jn,
                },
            )
        })
}

/// The paper's gains, the link gains cut or extended (by the last) to `n` links.
fn paper_gains(n: usize) -> (Gains, AttitudeGains) {
    let mut g = Gains::paper_n5();
    let (q, w) = (g.k_q[4], g.k_omega[4]);
    g.k_q.resize(n, q);
    g.k_omega.resize(n, w);
    (g, AttitudeGains::paper())
}

fn state_for(n: usize, kind: usize) -> BoxedStrategy<State> {
    match kind {
        0 => strategies::state(n).boxed(),
        1 => strategies::near_folded_state(n).boxed(),
        _ => strategies::flight_state(n).boxed(),
    }
}

/// Deterministic control cases for `n` links (see the module documentation): generic, nearly
/// folded and flight states in turn, set points within 5 m of the origin.
pub fn control_cases(n: usize, count: usize, seed: u64) -> Vec<ControlCase> {
    draw_cases(n, count, seed, false)
}

/// Deterministic control cases at flight states ([`strategies::flight_state`]) with set points
/// within 1 m of the quadrotor: where single-precision code is meant to run.
pub fn flight_control_cases(n: usize, count: usize, seed: u64) -> Vec<ControlCase> {
    draw_cases(n, count, seed, true)
}

fn draw_cases(n: usize, count: usize, seed: u64, flight: bool) -> Vec<ControlCase> {
    let mut runner = seeded_runner(n, seed);
    let mut out = Vec::with_capacity(count);
    let mut draws = 0;
    while out.len() < count && draws < 100 * count.max(1) {
        draws += 1;
        let paper = out.len() % 4 == 3;
        let kind = if flight { 2 } else { out.len() % 3 };
        let params = if paper {
            Just(paper_params(n)).boxed()
        } else {
            strategies::params_n(n).boxed()
        };
        let strategy = params.prop_flat_map(move |p| {
            let gains = if paper {
                Just(paper_gains(n)).boxed()
            } else {
                gains_for(&p).boxed()
            };
            (
                Just(p),
                gains,
                state_for(n, kind),
                (-5.0..=5.0f64, -5.0..=5.0f64, -5.0..=5.0f64),
                strategies::unit_vector(),
            )
        });
        let Ok(tree) = strategy.new_tree(&mut runner) else {
            break;
        };
        let (params, (gains, att), state, (a, b, c), b1d) = tree.current();
        let x_d = if flight {
            state.x + Vector3::new(a, b, c) / 5.0
        } else {
            Vector3::new(a, b, c)
        };
        let force = ideal_force(
            &params,
            &gains,
            &x_d,
            &state,
            LinkFeedback::DisplacementFollow,
        );
        if force.norm() < MIN_FORCE * total_mass(&params) * params.g {
            continue;
        }
        let b3c = -force.normalize();
        if b3c.cross(&b1d).norm() < MIN_HEADING_ANGLE.sin() {
            continue;
        }
        out.push(ControlCase {
            params,
            gains,
            att,
            x_d,
            b1d,
            state,
        });
    }
    out
}

/// Hover cases: `x = x_d`, `v = 0`, `R` a yaw, `Omega = 0`, `q_i = e3`, `omega_i = 0`,
/// `b1d = R e1`.
pub fn hover_cases(n: usize, count: usize, seed: u64) -> Vec<ControlCase> {
    let mut runner = seeded_runner(n, seed ^ 0x686f766572);
    let strategy = strategies::params_n(n).prop_flat_map(|p| {
        (
            gains_for(&p),
            Just(p),
            0.0..(2.0 * std::f64::consts::PI),
            (-5.0..=5.0f64, -5.0..=5.0f64, -5.0..=5.0f64),
        )
    });
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let Ok(tree) = strategy.new_tree(&mut runner) else {
            break;
        };
        let ((gains, att), params, yaw, (a, b, c)) = tree.current();
        let x_d = Vector3::new(a, b, c);
        let r = crate::chart::exp_so3(&(Vector3::z() * yaw));
        let mut state = crate::linear::prop2::hanging_state(n);
        state.x = x_d;
        state.r = r;
        out.push(ControlCase {
            params,
            gains,
            att,
            x_d,
            b1d: r * Vector3::x(),
            state,
        });
    }
    out
}

fn evaluate(
    subject: &dyn ControlSubject,
    c: &ControlCase,
    s: &State,
) -> Result<ControlOutput, String> {
    let out = subject.control(&c.params, &c.gains, &c.att, &c.x_d, &c.b1d, s)?;
    if out.status != ControlStatus::Ok {
        return Err(format!("the subject reports {:?}", out.status));
    }
    Ok(out)
}

/// A command along the flow: the controller's output at time `t` (from the case's `t = 0`) and
/// state `s`. The set-point controller ignores `t`; the tracking controller reads its moving
/// reference at `t` (`checks::tracking`).
pub(crate) type Command<'a> = dyn Fn(f64, &State) -> Result<ControlOutput, String> + 'a;

/// Ambient rate of the closed loop: the reference dynamics under the command's `(f, M)`.
fn closed_loop_rate(
    command: &Command,
    c: &ControlCase,
    t: f64,
    s: &State,
) -> Result<State, String> {
    let out = command(t, s)?;
    let u = Input {
        f: out.f,
        m: out.moment,
    };
    let acc = dense::forward_dynamics(&c.params, s, &u).map_err(|e| format!("reference: {e}"))?;
    Ok(State {
        x: s.v,
        v: acc.xdd,
        r: s.r * hat(&s.omega_body),
        omega_body: acc.omega_dot_body,
        q: s.q.iter().zip(&s.omega).map(|(q, w)| w.cross(q)).collect(),
        omega: acc.omega_dot,
    })
}

/// What is differentiated at each sample: `A` (3), `R_c` (9, column-major), `Omega` (3),
/// `w = R^T R_c Omega_c` (3).
const SAMPLE: usize = 18;

fn sample(s: &State, out: &ControlOutput) -> [f64; SAMPLE] {
    let w = s.r.transpose() * out.r_c * out.omega_c;
    let mut v = [0.0; SAMPLE];
    v[..3].copy_from_slice(out.a.as_slice());
    v[3..12].copy_from_slice(out.r_c.as_slice());
    v[12..15].copy_from_slice(s.omega_body.as_slice());
    v[15..].copy_from_slice(w.as_slice());
    v
}

/// First and second derivatives at 0 of the sampled quantities (eighth order, [`stencil`]).
#[derive(Clone, Copy)]
struct Derivatives {
    d1: [f64; SAMPLE],
    d2: [f64; SAMPLE],
}

/// First-derivative weights of the eighth-order central difference, `j = 1..4`.
const D1: [f64; 4] = [4.0 / 5.0, -1.0 / 5.0, 4.0 / 105.0, -1.0 / 280.0];
/// Second-derivative weights, the centre and `j = 1..4`.
const D2_CENTRE: f64 = -205.0 / 72.0;
const D2: [f64; 4] = [8.0 / 5.0, -1.0 / 5.0, 8.0 / 315.0, -1.0 / 560.0];

/// Eighth-order central differences at 0 of `samples[k]` at `t = (k - 4) delta`, `k = 0..9`.
fn stencil(samples: &[[f64; SAMPLE]; 9], delta: f64) -> Derivatives {
    let mut d = Derivatives {
        d1: [0.0; SAMPLE],
        d2: [0.0; SAMPLE],
    };
    for (i, (d1, d2)) in d.d1.iter_mut().zip(d.d2.iter_mut()).enumerate() {
        let (mut first, mut second) = (0.0, D2_CENTRE * samples[4][i]);
        for j in 1..=4 {
            let (p, m) = (samples[4 + j][i], samples[4 - j][i]);
            first += D1[j - 1] * (p - m);
            second += D2[j - 1] * (p + m);
        }
        *d1 = first / delta;
        *d2 = second / (delta * delta);
    }
    d
}

/// Samples along the closed-loop flow at `t = (k - 4) h / 2`, RK4 steps of `h / 4`.
fn samples_along_flow(
    command: &Command,
    c: &ControlCase,
    h: f64,
) -> Result<[[f64; SAMPLE]; 9], String> {
    let mut out = [[0.0; SAMPLE]; 9];
    out[4] = sample(&c.state, &command(0.0, &c.state)?);
    for sign in [1.0, -1.0] {
        let mut s = c.state.clone();
        for j in 1..=4 {
            for half in 0..2 {
                // The step starts at t = sign (2 (j - 1) + half) h / 4.
                let t = sign * (2 * (j - 1) + half) as f64 * h / 4.0;
                s = crate::ambient::rk4_step_at(
                    |tau, x| closed_loop_rate(command, c, tau, x),
                    t,
                    &s,
                    sign * h / 4.0,
                )?;
            }
            let k = if sign > 0.0 { 4 + j } else { 4 - j };
            out[k] = sample(&s, &command(sign * j as f64 * h / 2.0, &s)?);
        }
    }
    Ok(out)
}

fn v3(a: &[f64], o: usize) -> Vector3<f64> {
    Vector3::new(a[o], a[o + 1], a[o + 2])
}

fn m3(a: &[f64], o: usize) -> Matrix3<f64> {
    Matrix3::from_column_slice(&a[o..o + 9])
}

/// The numerical values at `t = 0` that the subject's outputs are compared with.
struct Numerical {
    /// `J e_Omega_dot`.
    j_e_omega_dot: Vector3<f64>,
    /// `vee(R_c^T R_c')`, `vee(R_c^T R_c'')`.
    omega_c: Vector3<f64>,
    omega_c_dot: Vector3<f64>,
    /// `A'`, `A''`.
    a_dot: Vector3<f64>,
    a_ddot: Vector3<f64>,
}

fn numerical(c: &ControlCase, out: &ControlOutput, d: &Derivatives) -> Numerical {
    let r_c = out.r_c;
    Numerical {
        j_e_omega_dot: c.params.j * (v3(&d.d1, 12) - v3(&d.d1, 15)),
        omega_c: vee(&(r_c.transpose() * m3(&d.d1, 3))),
        omega_c_dot: vee(&(r_c.transpose() * m3(&d.d2, 3))),
        a_dot: v3(&d.d1, 0),
        a_ddot: v3(&d.d2, 0),
    }
}

/// The scales the errors are measured on, from the numerical derivatives.
struct Scales {
    /// `|J| (1 rad/s^2 + |Omega_dot| + |d/dt (R^T R_c Omega_c)|) + |k_R e_R| + |k_Omega e_Omega|`.
    moment: f64,
    /// `1 rad/s + |Omega_c|`.
    omega_c: f64,
    /// `1 rad/s^2 + |Omega_c_dot| + |Omega_c|^2`.
    omega_c_dot: f64,
    /// `M00 g (1/s) + |A_dot|`, `M00 g (1/s^2) + |A_ddot|`.
    a_dot: f64,
    a_ddot: f64,
}

/// `e_R = vee(R_c^T R - R^T R_c) / 2`, `e_Omega = Omega - R^T R_c Omega_c`, from the definitions.
fn attitude_errors(s: &State, out: &ControlOutput) -> (Vector3<f64>, Vector3<f64>) {
    let r_c = out.r_c;
    let e_r = 0.5 * vee(&(r_c.transpose() * s.r - s.r.transpose() * r_c));
    let e_w = s.omega_body - s.r.transpose() * r_c * out.omega_c;
    (e_r, e_w)
}

fn scales(c: &ControlCase, out: &ControlOutput, d: &Derivatives, num: &Numerical) -> Scales {
    let jn = c.params.j.symmetric_eigenvalues().max();
    let (e_r, e_w) = attitude_errors(&c.state, out);
    let fs = total_mass(&c.params) * c.params.g.max(1.0);
    Scales {
        moment: jn * (1.0 + v3(&d.d1, 12).norm() + v3(&d.d1, 15).norm())
            + c.att.k_r_over_eps2 * e_r.norm()
            + c.att.k_omega_over_eps * e_w.norm(),
        omega_c: 1.0 + num.omega_c.norm(),
        omega_c_dot: 1.0 + num.omega_c_dot.norm() + num.omega_c.norm_squared(),
        a_dot: fs + num.a_dot.norm(),
        a_ddot: fs + num.a_ddot.norm(),
    }
}

/// The groups of errors, one a row: the attitude law, the feed-forward, the derivatives of `A`.
const GROUPS: usize = 3;

/// The relative errors of the outputs `out` at `t = 0` against the numerical values `num`, one a
/// group, each with the name of its worst part.
fn law_errors(
    c: &ControlCase,
    out: &ControlOutput,
    num: &Numerical,
    sc: &Scales,
    second: bool,
) -> [(f64, &'static str); GROUPS] {
    // Without second derivatives those parts count as zero.
    let keep = |e: f64| if second { e } else { 0.0 };
    let (e_r, e_w) = attitude_errors(&c.state, out);
    let residual = num.j_e_omega_dot + c.att.k_r_over_eps2 * e_r + c.att.k_omega_over_eps * e_w;
    [
        (
            residual.norm() / sc.moment,
            "J e_Omega_dot + k_R e_R + k_Omega e_Omega",
        ),
        worst(&[
            ((out.omega_c - num.omega_c).norm() / sc.omega_c, "Omega_c"),
            (
                keep((out.omega_c_dot - num.omega_c_dot).norm() / sc.omega_c_dot),
                "Omega_c_dot",
            ),
        ]),
        worst(&[
            ((out.a_dot - num.a_dot).norm() / sc.a_dot, "A_dot"),
            (keep((out.a_ddot - num.a_ddot).norm() / sc.a_ddot), "A_ddot"),
        ]),
    ]
}

/// Rounding noise of each sampled component. The eighth difference of the nine equally spaced
/// samples is `(h/2)^8 f^(8)` for a smooth function, negligible wherever the step resolves it,
/// and `sqrt(sum_k C(8,k)^2) sigma = 113 sigma` for independent noise of size `sigma`.
fn noise(samples: &[[f64; SAMPLE]; 9]) -> [f64; SAMPLE] {
    const BINOMIAL: [f64; 9] = [1.0, -8.0, 28.0, -56.0, 70.0, -56.0, 28.0, -8.0, 1.0];
    let mut out = [0.0; SAMPLE];
    for (i, o) in out.iter_mut().enumerate() {
        let d: f64 = samples.iter().zip(BINOMIAL).map(|(x, b)| b * x[i]).sum();
        *o = d.abs() / 12870f64.sqrt();
    }
    out
}

/// Rounding in the derivatives at spacing `delta`, one a group on its scale: three times the
/// noise of [`noise`] carried through the weights (`sqrt(2 sum D1^2) / delta`,
/// `sqrt(D2_CENTRE^2 + 2 sum D2^2) / delta^2`).
fn rounding(
    c: &ControlCase,
    sc: &Scales,
    sigma: &[f64; SAMPLE],
    delta: f64,
    second: bool,
) -> [f64; GROUPS] {
    let norm = |r: std::ops::Range<usize>| sigma[r].iter().map(|x| x * x).sum::<f64>().sqrt();
    let w1 = (2.0 * D1.iter().map(|w| w * w).sum::<f64>()).sqrt();
    let w2 = (D2_CENTRE * D2_CENTRE + 2.0 * D2.iter().map(|w| w * w).sum::<f64>()).sqrt();
    let r1 = 3.0 * w1 / delta;
    let r2 = if second {
        3.0 * w2 / (delta * delta)
    } else {
        0.0
    };
    let jn = c.params.j.symmetric_eigenvalues().max();
    let (n_a, n_rc, n_w) = (norm(0..3), norm(3..12), norm(12..18));
    [
        jn * r1 * n_w / sc.moment,
        (r1 * n_rc / sc.omega_c).max(r2 * n_rc / sc.omega_c_dot),
        (r1 * n_a / sc.a_dot).max(r2 * n_a / sc.a_ddot),
    ]
}

/// `|a - b|` on the scales `sc`, one a group.
fn difference(a: &Numerical, b: &Numerical, sc: &Scales, second: bool) -> [f64; GROUPS] {
    let d = |x: &Vector3<f64>, y: &Vector3<f64>, s: f64| (x - y).norm() / s;
    let d2 = |x: &Vector3<f64>, y: &Vector3<f64>, s: f64| if second { d(x, y, s) } else { 0.0 };
    [
        d(&a.j_e_omega_dot, &b.j_e_omega_dot, sc.moment),
        d(&a.omega_c, &b.omega_c, sc.omega_c).max(d2(
            &a.omega_c_dot,
            &b.omega_c_dot,
            sc.omega_c_dot,
        )),
        d(&a.a_dot, &b.a_dot, sc.a_dot).max(d2(&a.a_ddot, &b.a_ddot, sc.a_ddot)),
    ]
}

fn worst(parts: &[(f64, &'static str)]) -> (f64, &'static str) {
    parts.iter().copied().fold((0.0, ""), |acc, e| {
        if e.0.is_nan() || e.0 > acc.0 || acc.1.is_empty() {
            e
        } else {
            acc
        }
    })
}

/// The rates of the case at `t = 0` (1/s): `(slow, fast)`, the fastest motion of the state and
/// of the command, and that together with the attitude loop's own rates (`sqrt(k_R / J)`,
/// `k_Omega / J` on the smallest principal moment).
fn case_rates(c: &ControlCase, out: &ControlOutput) -> Result<(f64, f64), String> {
    let (p, s) = (&c.params, &c.state);
    let u = Input {
        f: out.f,
        m: out.moment,
    };
    let acc = dense::forward_dynamics(p, s, &u).map_err(|e| format!("reference: {e}"))?;
    let jmin = p.j.symmetric_eigenvalues().min();
    let an = out.a.norm().max(f64::MIN_POSITIVE);
    let mut slow = 1.0f64
        .max(s.omega_body.norm())
        .max(out.omega_c.norm())
        .max(out.omega_c_dot.norm().sqrt())
        .max(out.a_dot.norm() / an)
        .max((out.a_ddot.norm() / an).sqrt());
    for (w, wd) in s.omega.iter().zip(&acc.omega_dot) {
        slow = slow.max(w.norm()).max(wd.norm().sqrt());
    }
    let fast = slow
        .max(acc.omega_dot_body.norm().sqrt())
        .max((c.att.k_r_over_eps2 / jmin).sqrt())
        .max(c.att.k_omega_over_eps / jmin);
    Ok((slow, fast))
}

/// The error of one group at `t = 0`: relative error, its worst part, the estimated numerical
/// error of the derivative it was measured with, and the step.
#[derive(Clone, Copy)]
struct Measured {
    error: f64,
    part: &'static str,
    estimate: f64,
    step: f64,
}

/// The derivatives at one step.
struct Level {
    num: Numerical,
    sc: Scales,
    errors: [(f64, &'static str); GROUPS],
    h: f64,
}

/// The best estimate of each group over the consecutive `levels` (longest step first), with
/// the rounding from the noise `sigma`.
fn best_of(
    c: &ControlCase,
    levels: &[Level],
    sigma: &[f64; SAMPLE],
    second: bool,
    best: &mut [Option<Measured>; GROUPS],
) {
    let mut offer = |g: usize, l: &Level, truncation: f64| {
        let m = Measured {
            error: l.errors[g].0,
            part: l.errors[g].1,
            estimate: truncation + rounding(c, &l.sc, sigma, l.h / 2.0, second)[g],
            step: l.h,
        };
        if best[g].is_none_or(|b| b.estimate.is_nan() || b.estimate > m.estimate) {
            best[g] = Some(m);
        }
    };
    for k in 1..levels.len() {
        let (a, b) = (&levels[k - 1], &levels[k]);
        let d_ab = difference(&a.num, &b.num, &a.sc, second);
        let d_ab_fine = difference(&a.num, &b.num, &b.sc, second);
        let d_before = (k >= 2).then(|| difference(&levels[k - 2].num, &a.num, &a.sc, second));
        for g in 0..GROUPS {
            // The error is at least fourth order in the step (the RK4 flow; the stencil is
            // eighth), so the longer step's is at most 16/15 of the difference, plus its
            // rounding...
            offer(g, a, d_ab[g] * 16.0 / 15.0);
            // ... and where the differences were seen to fall at that rate (by at least 12),
            // the shorter step's error is a fifteenth of it, plus its rounding.
            if d_before.is_some_and(|d| d[g] >= 12.0 * d_ab[g]) {
                offer(g, b, d_ab_fine[g] / 15.0);
            }
        }
    }
}

/// The errors of the case at `t = 0`, one a group. The step sweeps from `16 STEP / slow` down
/// by halves until every group has met an estimated numerical error below a hundredth of its
/// tolerance, or the step reaches a quarter of `STEP / fast`; each group keeps the step of its
/// smallest estimate (the truncation falls and the rounding grows as the step shrinks). The
/// noise of the samples is the smallest seen at any step (at long steps the eighth difference
/// is still truncation). A step so long that the flow fails is skipped.
fn errors_along_flow(
    command: &Command,
    c: &ControlCase,
    out: &ControlOutput,
    bounds: &Bounds,
) -> Result<[Measured; GROUPS], String> {
    let tol = [bounds.law, bounds.feed_forward, bounds.force];
    let (slow, fast) = case_rates(c, out)?;
    let h_min = (bounds.step / fast / 4.0).min(bounds.step / slow);
    let mut h = 16.0 * bounds.step / slow;
    let mut best: [Option<Measured>; GROUPS];
    // The consecutive steps of the current run (longest first), reset where the flow failed.
    let (mut runs, mut levels): (Vec<Vec<Level>>, Vec<Level>) = (Vec::new(), Vec::new());
    let mut sigma = [f64::INFINITY; SAMPLE];
    loop {
        let samples = match samples_along_flow(command, c, h) {
            Ok(v) => Some(v),
            // Too long a step can leave the region where the subject or the reference is defined.
            Err(_) if h > bounds.step / slow => None,
            Err(e) => return Err(e),
        };
        match samples {
            None => runs.push(std::mem::take(&mut levels)),
            Some(samples) => {
                let d = stencil(&samples, h / 2.0);
                let num = numerical(c, out, &d);
                let sc = scales(c, out, &d, &num);
                for (s, l) in sigma.iter_mut().zip(noise(&samples)) {
                    *s = s.min(l);
                }
                let errors = law_errors(c, out, &num, &sc, bounds.second_derivatives);
                levels.push(Level { num, sc, errors, h });
            }
        }
        best = [None; GROUPS];
        for run in runs.iter().chain([&levels]) {
            best_of(c, run, &sigma, bounds.second_derivatives, &mut best);
        }
        let resolved = (0..GROUPS).all(|g| best[g].is_some_and(|b| b.estimate <= tol[g] / 100.0));
        if resolved || h <= h_min {
            break;
        }
        h /= 2.0;
    }
    let unresolved = Measured {
        error: f64::NAN,
        part: "no step",
        estimate: f64::INFINITY,
        step: h,
    };
    Ok(best.map(|b| b.unwrap_or(unresolved)))
}

/// Rows of the control check on `cases` cases (and as many hover cases) drawn with `seed`:
/// [`control_cases`] for double precision, [`flight_control_cases`] for single.
pub fn check_control(subject: &dyn ControlSubject, cases: usize, seed: u64) -> Vec<CheckRow> {
    let n = subject.links();
    let sample = if Bounds::for_roundoff(subject.unit_roundoff()) == Bounds::single() {
        flight_control_cases(n, cases, seed)
    } else {
        control_cases(n, cases, seed)
    };
    let mut rows = check_control_cases(subject, &sample);
    rows.push(check_hover(subject, &hover_cases(n, cases, seed)));
    rows
}

fn describe(c: &ControlCase, out: Option<&ControlOutput>) -> String {
    let u = out.map_or(
        Input {
            f: 0.0,
            m: Vector3::zeros(),
        },
        |o| Input {
            f: o.f,
            m: o.moment,
        },
    );
    format!(
        "gains {:?}, {:?}, x_d {:?}, b1d {:?}; case (input = the subject's command) {}",
        c.gains,
        c.att,
        c.x_d.as_slice(),
        c.b1d.as_slice(),
        case_json(&c.params, &c.state, &u)
    )
}

/// The four law rows (attitude law, feed-forward, derivatives of `A`, algebra) on given cases.
pub fn check_control_cases(subject: &dyn ControlSubject, cases: &[ControlCase]) -> Vec<CheckRow> {
    let bounds = Bounds::for_roundoff(subject.unit_roundoff());
    law_rows("control", subject.links(), &bounds, cases, &|k, _, s| {
        evaluate(subject, &cases[k], s)
    })
}

/// The four law rows named `<prefix>: ...` for the command `command(k, t, s)` of case `k` at
/// time `t` along its closed-loop flow (the set-point controller, or the tracking controller
/// with its moving reference): the attitude law, the feed-forward, the derivatives of `A` along
/// the flow, and the algebra at `t = 0` (with the case's `b1d` the heading at `t = 0`).
pub(crate) fn law_rows(
    prefix: &str,
    n: usize,
    bounds: &Bounds,
    cases: &[ControlCase],
    command: &dyn Fn(usize, f64, &State) -> Result<ControlOutput, String>,
) -> Vec<CheckRow> {
    let bounds = *bounds;
    let (mut law, mut ff, mut force, mut algebra) =
        (Tally::new(), Tally::new(), Tally::new(), Tally::new());
    for (k, c) in cases.iter().enumerate() {
        let along = |t: f64, s: &State| command(k, t, s);
        let out = match along(0.0, &c.state) {
            Ok(o) => o,
            Err(e) => {
                let what = format!("{e}; {}", describe(c, None));
                for t in [&mut law, &mut ff, &mut force, &mut algebra] {
                    t.error(what.clone());
                }
                continue;
            }
        };
        let (err, part) = algebra_error(c, &out);
        algebra.record(err, bounds.algebra, || {
            format!("{part} off by {err:e}; {}", describe(c, Some(&out)))
        });
        let measured = match errors_along_flow(&along, c, &out, &bounds) {
            Ok(v) => v,
            Err(e) => {
                let what = format!("along the flow: {e}; {}", describe(c, Some(&out)));
                for t in [&mut law, &mut ff, &mut force] {
                    t.error(what.clone());
                }
                continue;
            }
        };
        let tallies = [
            (&mut law, bounds.law),
            (&mut ff, bounds.feed_forward),
            (&mut force, bounds.force),
        ];
        for ((tally, tol), m) in tallies.into_iter().zip(measured) {
            let (err, est, h) = (m.error, m.estimate, m.step);
            if est.is_nan() || est > tol / 10.0 {
                tally.error(format!(
                    "{}: numerical derivative not resolved (estimated error {est:e} at h = \
                     {h:e} s, error {err:e}); {}",
                    m.part,
                    describe(c, Some(&out))
                ));
            } else {
                tally.record(err, tol, || {
                    format!(
                        "{}: relative error {err:e} (numerical estimate {est:e}, h = {h:e} s); {}",
                        m.part,
                        describe(c, Some(&out))
                    )
                });
            }
        }
    }
    vec![
        law.row(
            &bounds.name(&format!("{prefix}: attitude law")),
            n,
            bounds.law,
            "|J e_Omega_dot + k_R e_R + k_Omega e_Omega| / moment scale along the reference flow",
        ),
        if bounds.second_derivatives {
            ff.row(
                &bounds.name(&format!("{prefix}: Omega_c(_dot)")),
                n,
                bounds.feed_forward,
                "Omega_c, Omega_c_dot vs skew(R_c^T dR_c/dt, R_c^T d2R_c/dt2), relative",
            )
        } else {
            ff.row(
                &bounds.name(&format!("{prefix}: Omega_c")),
                n,
                bounds.feed_forward,
                "Omega_c vs skew(R_c^T dR_c/dt), relative, flight states",
            )
        },
        if bounds.second_derivatives {
            force.row(
                &bounds.name(&format!("{prefix}: A_dot, A_ddot")),
                n,
                bounds.force,
                "A_dot, A_ddot vs d/dt, d2/dt2 of A along the flow, / (M00 g + |ref|)",
            )
        } else {
            force.row(
                &bounds.name(&format!("{prefix}: A_dot")),
                n,
                bounds.force,
                "A_dot vs d/dt A along the flow, / (M00 g + |ref|), flight states",
            )
        },
        algebra.row(
            &bounds.name(&format!("{prefix}: f, R_c, errors")),
            n,
            bounds.algebra,
            "f = -A.Re3, R_c e3 = -A/|A|, R_c in SO(3), b1c in span(b1d, b3c), e_R, e_Omega",
        ),
    ]
}

/// Worst violation of the algebraic relations at `t = 0`, with its name.
fn algebra_error(c: &ControlCase, out: &ControlOutput) -> (f64, &'static str) {
    let s = &c.state;
    let a = out.a;
    let an = a.norm();
    let e3 = Vector3::z();
    let r_c = out.r_c;
    let (b1c, b3c) = (r_c.column(0).into_owned(), r_c.column(2).into_owned());
    let normal = b3c.cross(&c.b1d);
    let normal = normal / normal.norm();
    let (e_r, e_w) = attitude_errors(s, out);
    let w_scale = 1.0 + s.omega_body.norm() + out.omega_c.norm();
    let heading = if b1c.dot(&c.b1d) > 0.0 { 0.0 } else { 1.0 };
    worst(&[
        ((out.f + a.dot(&(s.r * e3))).abs() / an, "f = -A . R e3"),
        ((r_c * e3 + a / an).norm(), "R_c e3 = -A / |A|"),
        (
            (r_c.transpose() * r_c - Matrix3::identity()).norm(),
            "R_c^T R_c = I",
        ),
        ((r_c.determinant() - 1.0).abs(), "det R_c = 1"),
        (b1c.dot(&normal).abs(), "b1c in the plane of b1d and b3c"),
        (heading, "b1c . b1d > 0"),
        ((out.e_r - e_r).norm(), "e_R"),
        ((out.e_omega - e_w).norm() / w_scale, "e_Omega"),
    ])
}

/// At rest at the set point, heading `b1d = R e1`: `f = M00 g`, `M = 0`, `R_c = R`, and the
/// reference accelerations under the command vanish.
pub fn check_hover(subject: &dyn ControlSubject, cases: &[ControlCase]) -> CheckRow {
    let n = subject.links();
    let bounds = Bounds::for_roundoff(subject.unit_roundoff());
    let mut tally = Tally::new();
    for c in cases {
        let out = match evaluate(subject, c, &c.state) {
            Ok(o) => o,
            Err(e) => {
                tally.error(format!("{e}; {}", describe(c, None)));
                continue;
            }
        };
        let p = &c.params;
        let weight = total_mass(p) * p.g;
        // The moment and the angular acceleration the attitude loop applies per radian of error.
        let k_r = c.att.k_r_over_eps2.max(p.j.symmetric_eigenvalues().max());
        let jmin = p.j.symmetric_eigenvalues().min();
        let u = Input {
            f: out.f,
            m: out.moment,
        };
        let acc = match dense::forward_dynamics(p, &c.state, &u) {
            Ok(a) => a,
            Err(e) => {
                tally.error(format!("reference: {e}; {}", describe(c, Some(&out))));
                continue;
            }
        };
        let mut parts = vec![
            ((out.f - weight).abs() / weight, "f = M00 g"),
            (out.moment.norm() / k_r, "M = 0 (per k_R/eps^2 rad)"),
            ((out.r_c - c.state.r).norm(), "R_c = R"),
            (acc.xdd.norm() / p.g, "x_dd = 0 (per g)"),
            (
                acc.omega_dot_body.norm() / (k_r / jmin),
                "Omega_dot = 0 (per k_R/(eps^2 J_min) rad)",
            ),
        ];
        for (wd, l) in acc.omega_dot.iter().zip(&p.li) {
            parts.push((wd.norm() * l / p.g, "omega_dot_i = 0 (per g / l_i)"));
        }
        let (err, part) = worst(&parts);
        tally.record(err, bounds.hover, || {
            format!("{part} off by {err:e}; {}", describe(c, Some(&out)))
        });
    }
    tally.row(
        &bounds.name("control: hover"),
        n,
        bounds.hover,
        "at rest at x_d, b1d = R e1: f = M00 g, M = 0, R_c = R, no acceleration (natural scales)",
    )
}
