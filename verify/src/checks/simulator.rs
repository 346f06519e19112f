//! The simulator against an independent trajectory reference: the classical RK4 on the ambient
//! coordinates ([`crate::ambient`], `R_dot = R hat(Omega)`, `q_i_dot = omega_i x q_i`) of the
//! reference dense dynamics (eq. (ELwm)), at a step five times finer than the simulator's,
//! under the same input law. It shares nothing with the simulator but the model and the input.
//!
//! The tolerance comes from step halving: both integrators are of order 4, so a run at step `h`
//! is off by `16/15 |y_h - y_{h/2}|` to leading order. The simulator's state at `t` must lie
//! within three times the sum of both estimates (plus `1e-11` for rounding) of the reference. A
//! wrong kinematics (an attitude increment applied in the wrong frame, a wrong link rotation)
//! does not shrink with the step and fails by orders of magnitude.
//!
//! The input law may depend on time (a tracking controller and its moving reference): the
//! reference integrates `s' = f(t, s)` with the stages at their times. [`check_simulator_clock`]
//! judges such a field by the finer run's own order-4 prediction, `|y_{h/2} - y*| <=
//! 3 (|y_h - y_{h/2}| / 15 + est_ref) + 1e-11`, so that an integrator of the wrong order in `t`
//! (stages at the wrong times) fails even though it converges. [`check_hold`] checks the
//! zero-order hold: each command held from a boundary `k T` is a fresh command at `(k T,
//! state(k T))`, bit for bit.

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

use super::row::{case_json, CheckRow, Tally};
use crate::ambient::rk4_step_at;
use crate::chart::hat;
use crate::dense;
use crate::model::{Input, Params, State};

/// A simulator under test, with the input law it applies.
pub trait Simulator {
    /// The model it simulates.
    fn params(&self) -> &Params;
    /// The input it applies at time `t` (from the start) and state `s`: its controller (with its
    /// reference at `t`), or zero.
    fn input(&self, t: f64, s: &State) -> Result<Input, String>;
    /// Its state at `t` from `s0` at time 0, fixed steps of `dt`.
    fn simulate(&self, s0: &State, t: f64, dt: f64) -> Result<State, String>;
    /// A run from `s0` over `t` with `(f, M)` held over periods of `period` (zero-order hold),
    /// fixed steps of `dt`: at each boundary `k T`, the time, the state and the input it holds.
    fn held(
        &self,
        s0: &State,
        t: f64,
        dt: f64,
        period: f64,
    ) -> Result<Vec<(f64, State, Input)>, String>;
}

/// Ratio of the simulator's step to the reference's.
const REFINE: usize = 5;

/// Largest entry-wise difference of two states.
fn distance(a: &State, b: &State) -> f64 {
    let mut d = (a.x - b.x).amax().max((a.v - b.v).amax());
    d = d
        .max((a.r - b.r).amax())
        .max((a.omega_body - b.omega_body).amax());
    for i in 0..a.q.len() {
        d = d
            .max((a.q[i] - b.q[i]).amax())
            .max((a.omega[i] - b.omega[i]).amax());
    }
    d
}

/// The reference: `steps` RK4 steps over `t` on the dense dynamics under `sim`'s input law, the
/// stages at their times.
fn reference(sim: &dyn Simulator, s0: &State, t: f64, steps: usize) -> Result<State, String> {
    let p = sim.params();
    let rate = |tau: f64, s: &State| -> Result<State, String> {
        let u = sim.input(tau, s)?;
        let a = dense::forward_dynamics(p, s, &u).map_err(|e| e.to_string())?;
        Ok(State {
            x: s.v,
            v: a.xdd,
            r: s.r * hat(&s.omega_body),
            omega_body: a.omega_dot_body,
            q: s.omega.iter().zip(&s.q).map(|(w, q)| w.cross(q)).collect(),
            omega: a.omega_dot,
        })
    };
    let h = t / steps as f64;
    let mut s = s0.clone();
    for k in 0..steps {
        s = rk4_step_at(rate, k as f64 * h, &s, h)?;
    }
    Ok(s)
}

/// A start on the manifold: attitude `r`, body rate, link `i` tilted from hanging by
/// `tilt (1 + 0.3 i)` about a horizontal axis that turns along the cable, link rates about the
/// vertical.
fn start(n: usize, r: Matrix3<f64>, omega_body: Vector3<f64>, tilt: f64, rate: f64) -> State {
    let mut q = Vec::new();
    let mut omega = Vec::new();
    for i in 0..n {
        let phi = 0.7 * i as f64;
        let axis = Unit::new_normalize(Vector3::new(phi.cos(), phi.sin(), 0.0));
        let qi = Rotation3::from_axis_angle(&axis, tilt * (1.0 + 0.3 * i as f64)) * Vector3::z();
        let wi = Vector3::new(0.0, 0.0, rate * (1.0 - 0.4 * i as f64));
        omega.push(wi - qi * qi.dot(&wi));
        q.push(qi);
    }
    State {
        x: Vector3::new(0.3, -0.2, 0.1),
        v: Vector3::new(0.2, 0.1, -0.3),
        r,
        omega_body,
        q,
        omega,
    }
}

/// Tilted, tumbling and swinging starts for `n` links.
pub fn starts(n: usize) -> Vec<(&'static str, State)> {
    let tilted = Rotation3::from_euler_angles(0.5, -0.3, 1.0).into_inner();
    vec![
        (
            "tilted",
            start(n, tilted, Vector3::new(0.2, -0.1, 0.3), 0.2, 0.0),
        ),
        (
            "tumbling",
            start(n, tilted, Vector3::new(4.0, -3.0, 2.0), 0.05, 0.0),
        ),
        (
            "swinging",
            start(n, Matrix3::identity(), Vector3::zeros(), 0.6, 1.5),
        ),
    ]
}

/// Runs `sim` from each start over `t` at step `dt` and `dt / 2`, the reference at five and
/// ten times finer steps; one row named `function`, each run's error against three times the sum
/// of both estimates (`16/15` of the change from step `h` to `h / 2`).
pub fn check_simulator(
    function: &str,
    sim: &dyn Simulator,
    starts: &[(&str, State)],
    t: f64,
    dt: f64,
) -> CheckRow {
    simulator_row(function, sim, starts, t, dt, 16.0 / 15.0)
}

/// [`check_simulator`] for a time-dependent input law, with the sharper model of the module
/// documentation: the finer run (step `dt / 2`) is allowed three times its own order-4
/// prediction, `|y_h - y_{h/2}| / 15`, plus the reference's estimate. An integrator of order 4
/// measures about a third of it; one whose stages see the wrong time is of order 1 in `t` and
/// measures about five.
pub fn check_simulator_clock(
    function: &str,
    sim: &dyn Simulator,
    starts: &[(&str, State)],
    t: f64,
    dt: f64,
) -> CheckRow {
    simulator_row(function, sim, starts, t, dt, 1.0 / 15.0)
}

fn simulator_row(
    function: &str,
    sim: &dyn Simulator,
    starts: &[(&str, State)],
    t: f64,
    dt: f64,
    sim_factor: f64,
) -> CheckRow {
    let p = sim.params();
    let mut tally = Tally::new();
    let fine = ((t / dt).round() as usize).max(1) * REFINE;
    for (name, s0) in starts {
        let runs = reference(sim, s0, t, fine).and_then(|r1| {
            let r2 = reference(sim, s0, t, 2 * fine)?;
            let s1 = sim.simulate(s0, t, dt)?;
            let s2 = sim.simulate(s0, t, dt / 2.0)?;
            Ok((r1, r2, s1, s2))
        });
        let (r1, r2, s1, s2) = match runs {
            Ok(v) => v,
            Err(e) => {
                tally.error(format!("{name} start: {e}"));
                continue;
            }
        };
        let ref_err = distance(&r1, &r2) * 16.0 / 15.0;
        let sim_err = distance(&s1, &s2) * sim_factor;
        let allowed = 3.0 * (sim_err + ref_err) + 1e-11;
        let err = distance(&s2, &r2);
        // The estimates must mean something: the reference at least as accurate as the run, or
        // both at rounding level.
        if ref_err > (distance(&s1, &s2) * 16.0 / 15.0).max(1e-10) {
            tally.error(format!(
                "{name} start: the reference has not converged ({ref_err:e} > {sim_err:e})"
            ));
            continue;
        }
        let u = sim.input(0.0, s0).unwrap_or(Input {
            f: 0.0,
            m: Vector3::zeros(),
        });
        tally.record(err / allowed, 1.0, || {
            format!(
                "{name} start: |sim - ref| = {err:e} after {t} s, allowed {allowed:e} (step \
                 halving: sim {sim_err:e}, ref {ref_err:e}); initial case {}",
                case_json(p, s0, &u)
            )
        });
    }
    tally.row(
        function,
        p.links(),
        1.0,
        if sim_factor < 1.0 {
            "|sim - ref| / (3 (|y_h - y_h/2| / 15 + est_ref) + 1e-11), time-dependent input, at t"
        } else {
            "|sim - ref| / (3 (est_sim + est_ref) + 1e-11), ambient RK4 5x finer, at t"
        },
    )
}

/// `simulator (hold)`: a run of `sim` from each start over `t` with `(f, M)` held over periods
/// of `period`; at every boundary the held input must be a fresh one at `(k T, state(k T))`, bit
/// for bit. The error is the largest relative difference of `f` and `M` (on `M00 g` and the
/// largest principal moment of `J`), tolerance 0; the number of boundaries is the case count.
pub fn check_hold(
    function: &str,
    sim: &dyn Simulator,
    starts: &[(&str, State)],
    t: f64,
    dt: f64,
    period: f64,
) -> CheckRow {
    let p = sim.params();
    let weight = (p.m + p.mi.iter().sum::<f64>()) * p.g.max(1.0);
    let inertia = p.j.symmetric_eigenvalues().max();
    let mut tally = Tally::new();
    for (name, s0) in starts {
        let boundaries = match sim.held(s0, t, dt, period) {
            Ok(b) => b,
            Err(e) => {
                tally.error(format!("{name} start: {e}"));
                continue;
            }
        };
        let expected = ((t / period).round() as usize) + 1;
        if boundaries.len() != expected {
            tally.error(format!(
                "{name} start: {} hold boundaries in {t} s, expected {expected} (every {period} s)",
                boundaries.len()
            ));
        }
        for (tk, sk, held) in &boundaries {
            match sim.input(*tk, sk) {
                Ok(fresh) => {
                    let err = ((held.f - fresh.f).abs() / weight)
                        .max((held.m - fresh.m).amax() / inertia);
                    let same = held.f.to_bits() == fresh.f.to_bits()
                        && held
                            .m
                            .iter()
                            .zip(fresh.m.iter())
                            .all(|(a, b)| a.to_bits() == b.to_bits());
                    let err = if same {
                        0.0
                    } else {
                        err.max(f64::MIN_POSITIVE)
                    };
                    tally.record(err, 0.0, || {
                        format!(
                            "{name} start: the input held from t = {tk} s is f = {:e}, M = {:?}; a \
                             fresh command there is f = {:e}, M = {:?}; case {}",
                            held.f,
                            held.m.as_slice(),
                            fresh.f,
                            fresh.m.as_slice(),
                            case_json(p, sk, held)
                        )
                    });
                }
                Err(e) => tally.error(format!("{name} start, t = {tk} s: {e}")),
            }
        }
    }
    tally.row(
        function,
        p.links(),
        0.0,
        "held (f, M) at each boundary k T against a fresh command at (k T, state(k T)), bitwise",
    )
}
