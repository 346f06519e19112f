//! Conservation along trajectories: with `f = 0` and `M = 0` the total energy (eqs. (KE) + (PE))
//! is constant and the linear momentum changes only by gravity, `p(t) = p(0) + M00 g e3 t`.
//!
//! The integrator is classical RK4 on the ambient coordinates `(x, v, R, Omega, q_i, omega_i)`
//! with `qdot_i = omega_i x q_i`, `Rdot = R hat(Omega)`. Both formulations keep `|q_i|` and
//! `q_i . omega_i` invariant in continuous time, so the trajectory stays on the manifold up to
//! the integration error; the drift of `|q_i|` is checked too.

use crate::common;
use crate::common::{random_params, random_state, Rng, Shape};
use nalgebra::{Matrix3, Vector3};
use quadcable_verify::case::ModelError;
use quadcable_verify::{dense, energy, newton_euler, Accel, Input, Params, State};

type Dynamics = fn(&Params, &State, &Input) -> Result<Accel, ModelError>;

/// Time derivative of the state, packed as a `State` of rates.
fn rates(p: &Params, s: &State, u: &Input, f: Dynamics) -> State {
    let a = f(p, s, u).expect("dynamics failed along the trajectory");
    State {
        x: s.v,
        v: a.xdd,
        r: s.r * s.omega_body.cross_matrix(),
        omega_body: a.omega_dot_body,
        q: s.q.iter().zip(&s.omega).map(|(q, w)| w.cross(q)).collect(),
        omega: a.omega_dot,
    }
}

/// `s + h k`.
fn axpy(s: &State, h: f64, k: &State) -> State {
    State {
        x: s.x + h * k.x,
        v: s.v + h * k.v,
        r: s.r + h * k.r,
        omega_body: s.omega_body + h * k.omega_body,
        q: s.q.iter().zip(&k.q).map(|(a, b)| a + h * b).collect(),
        omega: s
            .omega
            .iter()
            .zip(&k.omega)
            .map(|(a, b)| a + h * b)
            .collect(),
    }
}

fn rk4(p: &Params, s: &State, u: &Input, h: f64, f: Dynamics) -> State {
    let k1 = rates(p, s, u, f);
    let k2 = rates(p, &axpy(s, 0.5 * h, &k1), u, f);
    let k3 = rates(p, &axpy(s, 0.5 * h, &k2), u, f);
    let k4 = rates(p, &axpy(s, h, &k3), u, f);
    let mut out = axpy(s, h / 6.0, &k1);
    out = axpy(&out, h / 3.0, &k2);
    out = axpy(&out, h / 3.0, &k3);
    axpy(&out, h / 6.0, &k4)
}

struct Drift {
    energy: f64,
    momentum: f64,
    unit: f64,
}

/// Integrates `steps` steps of size `h` with `f = 0`, `M = 0`; returns the largest relative
/// energy drift (against the kinetic + |potential| scale), momentum error and `| |q_i| - 1 |`.
fn integrate(p: &Params, s0: &State, h: f64, steps: usize, f: Dynamics) -> Drift {
    let u = Input {
        f: 0.0,
        m: Vector3::zeros(),
    };
    let e0 = energy::energy(p, s0);
    let escale = e0.kinetic + e0.potential.abs() + 1e-300;
    let p0 = energy::linear_momentum(p, s0);
    let m00 = p.m + p.mi.iter().sum::<f64>();
    let gravity = m00 * p.g * Vector3::z();
    let mut s = s0.clone();
    let mut d = Drift {
        energy: 0.0,
        momentum: 0.0,
        unit: 0.0,
    };
    for k in 1..=steps {
        s = rk4(p, &s, &u, h, f);
        let t = k as f64 * h;
        let e = energy::total_energy(p, &s);
        d.energy = d.energy.max((e - e0.total).abs() / escale);
        let pt = energy::linear_momentum(p, &s);
        let expect = p0 + gravity * t;
        let pscale = p0.norm() + gravity.norm() * t + 1e-300;
        d.momentum = d.momentum.max((pt - expect).norm() / pscale);
        for q in &s.q {
            d.unit = d.unit.max((q.norm() - 1.0).abs());
        }
    }
    d
}

#[test]
fn energy_and_momentum_along_free_flight() {
    let mut rng = Rng::new(42);
    // (n, max link rate, step, steps): 0.2 s of motion, and 0.04 s at high rates.
    let runs = [
        (1, 5.0, 2e-4, 1000),
        (3, 5.0, 2e-4, 1000),
        (6, 3.0, 2e-4, 1000),
        (2, 30.0, 2e-5, 2000),
    ];
    for (n, rate, h, steps) in runs {
        let p = random_params(&mut rng, n);
        let s0 = random_state(&mut rng, n, Shape::Generic, rate);
        for (name, f) in [
            ("dense", dense::forward_dynamics as Dynamics),
            ("newton-euler", newton_euler::forward_dynamics as Dynamics),
        ] {
            let d = integrate(&p, &s0, h, steps, f);
            eprintln!(
                "n = {n} {name}: energy drift {:e}, momentum error {:e}, | |q|-1 | {:e}",
                d.energy, d.momentum, d.unit
            );
            assert!(
                d.energy < 1e-11,
                "n = {n} {name}: energy drift {:e}",
                d.energy
            );
            assert!(
                d.momentum < 1e-12,
                "n = {n} {name}: momentum {:e}",
                d.momentum
            );
            assert!(d.unit < 1e-11, "n = {n} {name}: |q| drift {:e}", d.unit);
        }
    }
}

/// Halving the step divides the energy drift by about 16 (RK4): the drift is integration error,
/// not a modelling error (a wrong term would give an O(1) drift independent of the step).
#[test]
fn energy_drift_converges_at_fourth_order() {
    let mut rng = Rng::new(9);
    let p = random_params(&mut rng, 2);
    let s0 = random_state(&mut rng, 2, Shape::Generic, 20.0);
    let coarse = integrate(&p, &s0, 2e-3, 50, dense::forward_dynamics).energy;
    let fine = integrate(&p, &s0, 1e-3, 100, dense::forward_dynamics).energy;
    eprintln!(
        "energy drift h = 2e-3: {coarse:e}, h = 1e-3: {fine:e}, ratio {}",
        coarse / fine
    );
    assert!(coarse / fine > 12.0, "ratio {}", coarse / fine);
}

/// Analytic momentum balance, eq. (xddot): `M00 xdd + sum M0i qdd_i = -f R e3 + M00 g e3`, for
/// any input.
#[test]
fn momentum_rate_is_thrust_plus_gravity() {
    let mut rng = Rng::new(5);
    let mut worst = 0.0_f64;
    for _ in 0..200 {
        let n = 1 + rng.below(12);
        let (p, s, u) = common::random_case(&mut rng, n, Shape::Mixed, 30.0);
        for f in [
            dense::forward_dynamics as Dynamics,
            newton_euler::forward_dynamics,
        ] {
            let a = f(&p, &s, &u).expect("dynamics failed");
            let lhs = energy::momentum_rate_from_accel(&p, &a);
            let rhs = energy::momentum_rate(&p, &s, &u);
            // Scale: the largest term of the sum.
            let iv = dense::InertiaValues::new(&p);
            let mut scale = iv.m00 * a.xdd.norm() + rhs.norm() + iv.m00 * p.g;
            for i in 0..n {
                scale = scale.max(iv.m0(i) * a.qdd[i].norm());
            }
            worst = worst.max((lhs - rhs).norm() / scale);
        }
    }
    eprintln!("momentum balance: worst relative residual {worst:e}");
    assert!(worst < 1e-13, "{worst:e}");
}

/// Rotation stays in SO(3) to integration accuracy (sanity of the integrator itself).
#[test]
fn integrator_keeps_rotation() {
    let mut rng = Rng::new(3);
    let p = random_params(&mut rng, 1);
    let s0 = random_state(&mut rng, 1, Shape::Generic, 5.0);
    let u = Input {
        f: 0.0,
        m: Vector3::zeros(),
    };
    let mut s = s0;
    for _ in 0..500 {
        s = rk4(&p, &s, &u, 2e-4, dense::forward_dynamics);
    }
    let err = (s.r.transpose() * s.r - Matrix3::identity()).norm();
    assert!(err < 1e-10, "{err:e}");
}
