//! The simulator against an independent trajectory reference. The reference is written here and
//! shares nothing with `quadcable-sim` but the model: the classical RK4 on the ambient
//! coordinates `(x, v, R, Omega, q_i, omega_i)` with `R_dot = R hat(Omega)` and
//! `q_i_dot = omega_i x q_i`, at a step ten times finer than the simulator's, on the
//! reference dense dynamics (eq. (ELwm)); closed loop through the generated controller's flat
//! entry point, open loop with zero input. The simulator runs its RKMK4 on the generated (or the
//! reference) dynamics from tilted, tumbling and swinging starts.
//!
//! Tolerances come from step halving, not from a guess: both integrators are of order 4, so the
//! error of a run at step `h` is `16/15 |y_h - y_{h/2}|` to leading order. The simulator must be
//! within three times the sum of both estimates (plus rounding) of the reference. A wrong
//! kinematics (a left-trivialized attitude update, a frame error in the link rotation) does not
//! shrink with the step and fails by orders of magnitude.

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};
use quadcable_sim::plant::{ClosedLoop, Controller, Implementation};
use quadcable_sim::run::{simulate, RunConfig};
use quadcable_sim::scenario::{self, Method};
use quadcable_verify::case::{flat_params, flat_state};
use quadcable_verify::control::flat_gains;
use quadcable_verify::linear::{AttitudeGains, Gains};
use quadcable_verify::{dense, Input, Params, State};

/// The scenario's model and gains (paper-n5: the paper's Section V example, five links).
struct Setup {
    params: Params,
    gains: Gains,
    attitude: AttitudeGains,
    x_d: Vector3<f64>,
    b1d: Vector3<f64>,
}

fn setup() -> Setup {
    let s = scenario::load("paper-n5").expect("committed scenario");
    Setup {
        params: s.params,
        gains: s.gains,
        attitude: s.attitude,
        x_d: s.x_d,
        b1d: s.b1d,
    }
}

fn hat(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

/// The generated controller's `(f, M)` at `s` (flat entry point).
fn generated_input(su: &Setup, s: &State) -> Input {
    let n = su.params.links();
    let mut out = [0.0; quadcable_generated::CONTROL_LEN];
    let target = [su.x_d.x, su.x_d.y, su.x_d.z, su.b1d.x, su.b1d.y, su.b1d.z];
    quadcable_generated::control_flat(
        n,
        &flat_params(&su.params),
        &flat_state(s),
        &flat_gains(&su.gains, &su.attitude),
        &target,
        &mut out,
    )
    .expect("generated controller");
    Input {
        f: out[0],
        m: Vector3::new(out[1], out[2], out[3]),
    }
}

/// The ambient time derivative of `s` under the reference dynamics.
fn rate(su: &Setup, closed: bool, s: &State) -> State {
    let u = if closed {
        generated_input(su, s)
    } else {
        Input {
            f: 0.0,
            m: Vector3::zeros(),
        }
    };
    let a = dense::forward_dynamics(&su.params, s, &u).expect("reference dynamics");
    State {
        x: s.v,
        v: a.xdd,
        r: s.r * hat(&s.omega_body),
        omega_body: a.omega_dot_body,
        q: s.omega.iter().zip(&s.q).map(|(w, q)| w.cross(q)).collect(),
        omega: a.omega_dot,
    }
}

/// `s + h d`, entry by entry.
fn add(s: &State, h: f64, d: &State) -> State {
    let zip = |a: &[Vector3<f64>], b: &[Vector3<f64>]| -> Vec<Vector3<f64>> {
        a.iter().zip(b).map(|(a, b)| a + b * h).collect()
    };
    State {
        x: s.x + d.x * h,
        v: s.v + d.v * h,
        r: s.r + d.r * h,
        omega_body: s.omega_body + d.omega_body * h,
        q: zip(&s.q, &d.q),
        omega: zip(&s.omega, &d.omega),
    }
}

/// The classical RK4 from `s0` over `t` in `steps` steps.
fn ambient_rk4(su: &Setup, closed: bool, s0: &State, t: f64, steps: usize) -> State {
    let h = t / steps as f64;
    let mut s = s0.clone();
    for _ in 0..steps {
        let k1 = rate(su, closed, &s);
        let k2 = rate(su, closed, &add(&s, h / 2.0, &k1));
        let k3 = rate(su, closed, &add(&s, h / 2.0, &k2));
        let k4 = rate(su, closed, &add(&s, h, &k3));
        let mut d = add(&k1, 2.0, &k2);
        d = add(&d, 2.0, &k3);
        d = add(&d, 1.0, &k4);
        s = add(&s, h / 6.0, &d);
    }
    s
}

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

/// The simulator's state at `t` from `s0`, fixed-step RKMK4 at `dt`.
fn simulated(
    su: &Setup,
    imp: Implementation,
    ctl: Controller,
    s0: &State,
    t: f64,
    dt: f64,
) -> State {
    let cl = ClosedLoop::new(
        &su.params,
        &su.gains,
        &su.attitude,
        su.x_d,
        su.b1d,
        imp,
        ctl,
    )
    .expect("closed loop");
    let cfg = RunConfig {
        t_final: t,
        method: Method::Rkmk4 { dt },
        sample_every: t,
        record_every: t,
        snapshot_times: Vec::new(),
    };
    let tr = simulate(&cl, s0, &cfg, &mut |_| {}).expect("simulation");
    let last = tr.records.last().expect("a record at t_final");
    assert!(
        (last.t - t).abs() < 1e-12,
        "last record at {} not {t}",
        last.t
    );
    last.state.clone()
}

/// A start on the manifold: attitude `R`, body rate, each link tilted from hanging by `tilt`
/// about a horizontal axis that turns along the cable, link rates `rate` about the vertical.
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

fn starts(n: usize) -> Vec<(&'static str, State)> {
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

fn check(imp: Implementation, ctl: Controller, t: f64) {
    let su = setup();
    let closed = ctl == Controller::Proposed;
    let dt = 2e-3;
    let fine = (t / dt) as usize * 10;
    for (name, s0) in starts(su.params.links()) {
        let r1 = ambient_rk4(&su, closed, &s0, t, fine);
        let r2 = ambient_rk4(&su, closed, &s0, t, 2 * fine);
        let ref_err = distance(&r1, &r2) * 16.0 / 15.0;
        let s1 = simulated(&su, imp, ctl, &s0, t, dt);
        let s2 = simulated(&su, imp, ctl, &s0, t, dt / 2.0);
        let sim_err = distance(&s1, &s2) * 16.0 / 15.0;
        let tol = 3.0 * (sim_err + ref_err) + 1e-11;
        let err = distance(&s1, &r2);
        eprintln!(
            "{name} ({}, {}): |sim - ref| = {err:.3e}, estimates sim {sim_err:.3e}, \
             ref {ref_err:.3e}, tolerance {tol:.3e}",
            imp.name(),
            ctl.name()
        );
        assert!(
            err <= tol,
            "{name} start, {} dynamics, {}: the simulator is {err:e} from the independent \
             reference after {t} s (tolerance {tol:e} from step halving)",
            imp.name(),
            ctl.name()
        );
        // The estimates must mean something: the reference is more accurate than the run, or
        // both are at rounding level.
        assert!(
            ref_err <= sim_err.max(1e-10),
            "{name}: the reference has not converged"
        );
    }
}

#[test]
fn closed_loop_matches_the_independent_reference() {
    check(Implementation::Generated, Controller::Proposed, 1.0);
}

#[test]
fn zero_input_matches_the_independent_reference() {
    check(Implementation::Generated, Controller::ZeroInput, 1.0);
    check(Implementation::Reference, Controller::ZeroInput, 0.5);
}
