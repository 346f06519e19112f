//! The RKMK integrators: the manifold is preserved to rounding by construction, the drift of
//! `|q_i|`, `R^T R` and the energy is measured against plain RK4 (with and without
//! re-normalisation) on a long zero-input run, and the convergence orders are confirmed by step
//! halving, on an autonomous field and on a time-dependent one (the tracking loop); every
//! tableau is consistent (`c_i = sum_j a_ij`).

use nalgebra::{Matrix3, Vector3};
use quadcable_sim::integrator::{
    ambient_rk4_step, integrate_fixed, lie_velocity, rkmk_step_at, state_distance, ManifoldError,
    Tableau, DOPRI5, RK4, TABLEAUS,
};
use quadcable_sim::lie::LieState;
use quadcable_sim::plant::{ClosedLoop, Controller, EvalError, Implementation};
use quadcable_sim::scenario::load;
use quadcable_verify::chart::exp_so3;
use quadcable_verify::energy::total_energy;
use quadcable_verify::linear::{AttitudeGains, Gains};
use quadcable_verify::{Params, State};

fn params(n: usize) -> Params {
    Params {
        m: 0.5,
        j: Matrix3::from_diagonal(&Vector3::new(0.00557, 0.0071, 0.0105)),
        g: 9.81,
        mi: vec![0.1; n],
        li: vec![0.1; n],
    }
}

/// A tumbling quadrotor with a swinging, twisted cable (no input): every coupling is active.
fn tumbling(n: usize) -> State {
    let mut q = Vec::new();
    let mut omega = Vec::new();
    for i in 0..n {
        let a = 0.4 + 0.3 * i as f64;
        let qi = exp_so3(&Vector3::new(0.3 * a, -0.8 * a, 0.1)) * Vector3::z();
        let w = Vector3::new(1.5 - 0.4 * i as f64, 2.0, -1.0 + 0.7 * i as f64);
        omega.push(w - qi * qi.dot(&w));
        q.push(qi);
    }
    State {
        x: Vector3::new(0.1, -0.2, 0.3),
        v: Vector3::new(0.5, -0.3, 0.2),
        r: exp_so3(&Vector3::new(0.3, -0.5, 0.9)),
        omega_body: Vector3::new(2.0, -3.0, 1.5),
        q,
        omega,
    }
}

fn zero_input(p: &Params) -> ClosedLoop {
    let n = p.links();
    let gains = Gains {
        k_x: 0.0,
        k_v: 0.0,
        k_q: vec![0.0; n],
        k_omega: vec![0.0; n],
    };
    let att = AttitudeGains {
        k_r_over_eps2: 0.0,
        k_omega_over_eps: 0.0,
    };
    ClosedLoop::new(
        p,
        &gains,
        &att,
        Vector3::zeros(),
        Vector3::x(),
        Implementation::Generated,
        Controller::ZeroInput,
    )
    .expect("generated module")
}

fn field(cl: &ClosedLoop) -> impl FnMut(&LieState) -> Result<(Vec<f64>, ()), EvalError> + '_ {
    move |y: &LieState| {
        let e = cl.evaluate(&y.to_state())?;
        Ok((lie_velocity(y, &e.accel), ()))
    }
}

#[test]
fn rkmk_keeps_the_manifold_to_rounding_whatever_the_step() {
    let p = params(5);
    let cl = zero_input(&p);
    for tab in [&RK4, &DOPRI5] {
        // 0.02 s steps through a tumble at ~3 rad/s, where plain RK4 leaves the manifold.
        let mut y = LieState::from_state(&tumbling(5)).orthonormalized();
        let mut worst = ManifoldError::default();
        for _ in 0..50 {
            y = integrate_fixed(tab, &y, 4.0, 200, &mut field(&cl)).expect("run");
            worst = worst.max(ManifoldError::of(&y.to_state()));
        }
        eprintln!("{}: 10^4 steps of 0.02 s: {worst:?}", tab.name);
        if tab.name == "rk4" {
            let plain = drift_rk4(&p, &tumbling(5), 0.02, 10_000, false);
            eprintln!("ambient RK4, same steps: {:?}", plain.manifold);
            assert!(plain.manifold.unit > 1e-7 && plain.manifold.rotation > 1e-7);
        }
        // Each step multiplies by an exact rotation: only the rounding of the products
        // accumulates (~1e-18 a step here), nothing of the truncation error.
        assert!(worst.unit < 1e-12, "{worst:?}");
        assert!(worst.tangent < 1e-12, "{worst:?}");
        assert!(worst.rotation < 1e-12, "{worst:?}");
    }
}

/// The long zero-input run of the drift comparison: `steps` of size `h`.
struct Drift {
    manifold: ManifoldError,
    energy: f64,
}

fn drift_rkmk(p: &Params, s0: &State, h: f64, steps: usize) -> Drift {
    let cl = zero_input(p);
    let e0 = total_energy(p, s0);
    let mut y = LieState::from_state(s0).orthonormalized();
    let mut d = Drift {
        manifold: ManifoldError::default(),
        energy: 0.0,
    };
    for _ in 0..steps / 100 {
        y = integrate_fixed(&RK4, &y, 100.0 * h, 100, &mut field(&cl)).expect("run");
        let s = y.to_state();
        d.manifold = d.manifold.max(ManifoldError::of(&s));
        d.energy = d.energy.max((total_energy(p, &s) - e0).abs() / e0.abs());
    }
    d
}

fn drift_rk4(p: &Params, s0: &State, h: f64, steps: usize, renorm: bool) -> Drift {
    let cl = zero_input(p);
    let e0 = total_energy(p, s0);
    let mut s = s0.clone();
    let mut d = Drift {
        manifold: ManifoldError::default(),
        energy: 0.0,
    };
    let mut accel = |s: &State| cl.evaluate(s).map(|e| e.accel);
    for k in 0..steps {
        s = ambient_rk4_step(&s, h, renorm, &mut accel).expect("run");
        if k % 100 == 99 {
            d.manifold = d.manifold.max(ManifoldError::of(&s));
            d.energy = d.energy.max((total_energy(p, &s) - e0).abs() / e0.abs());
        }
    }
    d
}

/// 100 s of free tumbling (zero input, no gravity so that the energy is all internal), n = 5,
/// step 5 ms: RKMK4 against ambient RK4 at the same cost (four evaluations a step).
#[test]
fn drift_against_plain_and_renormalized_rk4() {
    let mut p = params(5);
    p.g = 0.0;
    let s0 = tumbling(5);
    let (h, steps) = (5e-3, 20_000);
    let lie = drift_rkmk(&p, &s0, h, steps);
    let plain = drift_rk4(&p, &s0, h, steps, false);
    let renorm = drift_rk4(&p, &s0, h, steps, true);
    eprintln!("100 s, h = 5 ms, n = 5, zero input, g = 0:");
    for (name, d) in [
        ("RKMK4", &lie),
        ("RK4", &plain),
        ("RK4 + renormalization", &renorm),
    ] {
        eprintln!(
            "  {name:<22} max | |q_i| - 1 | = {:.2e}, max |q.omega|/|omega| = {:.2e}, \
             max ||R^T R - I|| = {:.2e}, max |E - E0|/E0 = {:.2e}",
            d.manifold.unit, d.manifold.tangent, d.manifold.rotation, d.energy
        );
    }
    assert!(lie.manifold.unit < 1e-12 && lie.manifold.rotation < 1e-12);
    assert!(lie.manifold.tangent < 1e-12);
    // Plain RK4 drifts off the manifold by orders of magnitude more.
    assert!(plain.manifold.unit > 1e4 * lie.manifold.unit.max(1e-16));
    assert!(plain.manifold.rotation > 1e4 * lie.manifold.rotation.max(1e-16));
    // Energy: neither is symplectic; the drift is the truncation error, and RKMK4's is smaller
    // than RK4's with or without re-normalisation at the same step (measured: ~70 times).
    assert!(lie.energy < 1e-8, "RKMK4 energy drift {}", lie.energy);
    assert!(
        lie.energy < 0.1 * renorm.energy,
        "{} vs {}",
        lie.energy,
        renorm.energy
    );
    assert!(
        lie.energy < 0.1 * plain.energy,
        "{} vs {}",
        lie.energy,
        plain.energy
    );
}

fn order_estimates(
    tab: &Tableau,
    cl: &ClosedLoop,
    s0: &State,
    t: f64,
    steps: &[usize],
) -> Vec<f64> {
    let y0 = LieState::from_state(s0).orthonormalized();
    let sols: Vec<State> = steps
        .iter()
        .map(|&k| {
            integrate_fixed(tab, &y0, t, k, &mut field(cl))
                .expect("run")
                .to_state()
        })
        .collect();
    let errs: Vec<f64> = sols
        .windows(2)
        .map(|w| state_distance(&w[0], &w[1]))
        .collect();
    eprintln!("{}: successive differences {errs:?}", tab.name);
    errs.windows(2).map(|e| (e[0] / e[1]).log2()).collect()
}

/// Step halving on the paper's closed loop (the first 0.5 s, the most violent part): the
/// difference between the solutions at `h` and `h/2` shrinks by `2^p`.
#[test]
fn convergence_orders_by_step_halving() {
    let s = load("paper-n5").expect("scenario");
    let cl = ClosedLoop::new(
        &s.params,
        &s.gains,
        &s.attitude,
        s.x_d,
        s.b1d,
        Implementation::Generated,
        Controller::Proposed,
    )
    .expect("closed loop");
    let rk4 = order_estimates(&RK4, &cl, &s.initial, 0.5, &[100, 200, 400, 800, 1600]);
    eprintln!("RKMK4 observed orders {rk4:.3?}");
    assert!(rk4.iter().all(|p| (p - 4.0).abs() < 0.25), "{rk4:?}");
    let dp = order_estimates(&DOPRI5, &cl, &s.initial, 0.5, &[50, 100, 200, 400]);
    eprintln!("RKMK-DP5 observed orders {dp:.3?}");
    assert!(dp.iter().all(|p| (p - 5.0).abs() < 0.35), "{dp:?}");
}

/// Every tableau's nodes are its row sums, `c_i = sum_j a_ij` (what makes a stage's time the
/// time its state belongs to), its weights sum to 1, and a first-same-as-last tableau's last row
/// is its weights with `c = 1`.
#[test]
fn every_tableau_is_consistent() {
    for tab in TABLEAUS {
        let stages = tab.b.len();
        assert_eq!((tab.c.len(), tab.a.len()), (stages, stages), "{}", tab.name);
        for (i, row) in tab.a.iter().enumerate() {
            assert_eq!(row.len(), i, "{}: row {i}", tab.name);
            let sum: f64 = row.iter().sum();
            assert!(
                (tab.c[i] - sum).abs() <= 4.0 * f64::EPSILON,
                "{}: c_{i} = {} but the row sums to {sum}",
                tab.name,
                tab.c[i]
            );
        }
        for weights in std::iter::once(tab.b).chain(tab.b_hat) {
            assert_eq!(weights.len(), stages, "{}", tab.name);
            let sum: f64 = weights.iter().sum();
            assert!(
                (sum - 1.0).abs() <= 4.0 * f64::EPSILON,
                "{}: {sum}",
                tab.name
            );
        }
        if tab.fsal {
            assert_eq!(tab.c[stages - 1], 1.0, "{}", tab.name);
            assert_eq!(tab.a[stages - 1], &tab.b[..stages - 1], "{}", tab.name);
            assert_eq!(tab.b[stages - 1], 0.0, "{}", tab.name);
        }
    }
}

/// Step halving on a time-dependent field: the tracking loop of `lissajous-n5-offset` (its
/// command moves with the reference) over its first 0.5 s, each stage at `t0 + c_i h`. RKMK4
/// and RKMK-DP5 keep at least their orders 4 and 5 (observed 4.0 and 5.3 to 5.1); a stage at the
/// wrong time would drop them to 1.
#[test]
fn convergence_orders_on_a_time_dependent_field() {
    let s = load("lissajous-n5-offset").expect("scenario");
    let cl = ClosedLoop::new(
        &s.params,
        &s.gains,
        &s.attitude,
        s.x_d,
        s.b1d,
        Implementation::Generated,
        Controller::Tracking,
    )
    .and_then(|cl| cl.with_tracking(s.tracking.clone().expect("a trajectory")))
    .expect("closed loop");
    let y0 = LieState::from_state(&s.initial).orthonormalized();
    let mut f = |t: f64, y: &LieState| -> Result<(Vec<f64>, ()), EvalError> {
        let e = cl.evaluate_at(t, &y.to_state())?;
        Ok((lie_velocity(y, &e.accel), ()))
    };
    let mut run = |tab: &Tableau, steps: usize| -> State {
        let h = 0.5 / steps as f64;
        let mut y = y0.clone();
        for k in 0..steps {
            let t = k as f64 * h;
            let k1 = f(t, &y).expect("field").0;
            y = rkmk_step_at(tab, &y, t, h, k1, &mut f).expect("step").y;
        }
        y.to_state()
    };
    for (tab, steps, order) in [
        (&RK4, [50, 100, 200, 400], 4.0),
        (&DOPRI5, [50, 100, 200, 400], 5.0),
    ] {
        let sols: Vec<State> = steps.iter().map(|&k| run(tab, k)).collect();
        let d: Vec<f64> = sols
            .windows(2)
            .map(|w| state_distance(&w[0], &w[1]))
            .collect();
        let p: Vec<f64> = d.windows(2).map(|e| (e[0] / e[1]).log2()).collect();
        eprintln!(
            "{} on the tracking loop: differences {d:?}, orders {p:.3?}",
            tab.name
        );
        assert!(
            p.iter().all(|p| (p - order).abs() < 0.35),
            "{}: {p:?}",
            tab.name
        );
    }
}
