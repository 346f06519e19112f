//! Convergence as a law (docs/paper-notes.md, "Convergence about a moving reference"): from an
//! offset start, the tracking error in the modal coordinates of the closed-loop linearization,
//! `w = V^-1 z`, obeys `|w(t)| <= K e^(alpha (t - s)) |w(s)|` for every `s <= t` (`alpha` the
//! spectral abscissa of `verify::linear::full_closed_loop` at the scenario's gains, `K = 2`), and
//! the payload error `|x_n - x_n(t)| <= |C V| |w|` with it. The committed `lissajous-n5-offset`
//! and `lissajous-n3-yaw` obey it; the same loops with one gain wrong in the controller (a
//! flipped direction gain of the first link, a negated rate gain of the last link) break it,
//! except the last at `n = 5`, whose loop converges faster than the bound (`alpha` -0.5082
//! against -0.5052): that one is rejected by the closed loop of the reference implementation.

use faer::linalg::solvers::Solve;
use faer::{c64, Mat};
use nalgebra::{Rotation3, Vector3};
use quadcable_sim::integrator::state_distance;
use quadcable_sim::plant::{Controller, Implementation};
use quadcable_sim::run::{run_scenario, RunConfig, Trajectory};
use quadcable_sim::scenario::{load, Scenario};
use quadcable_verify::chart::log_so3;
use quadcable_verify::flat::{flat_map, flat_order};
use quadcable_verify::linear::{full_closed_loop, AttitudeFeedforward, LinkFeedback, Prop2};

/// The stated constant of the bound: 1 for the linearization itself, the rest for the nonlinear
/// transient of the offset start and the reference's own motion (measured 1.33 and 1.76).
const K: f64 = 2.0;

/// The modal decomposition of the closed-loop linearization at the scenario's gains: the
/// spectral abscissa, the LU of the unit eigenvectors `V`, and `|C V|` (`C` the payload
/// displacement `dx + sum_i l_i (xq_i[1], -xq_i[0], 0)` of the state `z`).
struct Modes {
    alpha: f64,
    v: faer::linalg::solvers::PartialPivLu<c64>,
    payload: f64,
}

fn modes(s: &Scenario) -> Modes {
    let p = &s.params;
    let n = p.links();
    let model = Prop2::new(p).expect("parameters");
    let a = full_closed_loop(
        &model,
        &s.gains,
        LinkFeedback::ADOPTED,
        &s.attitude,
        AttitudeFeedforward::Exact,
    )
    .expect("linearization");
    let dim = a.nrows();
    let eig = a.eigen().expect("eigendecomposition");
    let alpha = (0..dim)
        .map(|k| eig.S()[k].re)
        .fold(f64::NEG_INFINITY, f64::max);
    let v = Mat::<c64>::from_fn(dim, dim, |r, c| eig.U()[(r, c)]);
    let c = Mat::<c64>::from_fn(3, dim, |r, col| {
        let x = match col {
            _ if col < 3 => f64::from(u8::from(col == r)),
            _ if col < 3 + 2 * n => {
                let (i, k) = ((col - 3) / 2, (col - 3) % 2);
                match (r, k) {
                    (0, 1) => p.li[i],
                    (1, 0) => -p.li[i],
                    _ => 0.0,
                }
            }
            _ => 0.0,
        };
        c64::new(x, 0.0)
    });
    let payload = (&c * &v).singular_values().expect("svd")[0];
    Modes {
        alpha,
        v: v.partial_piv_lu(),
        payload,
    }
}

/// The error state `z = [dx, xq_i, dx_dot, xq_i_dot, eta, dOmega]` of `full_closed_loop`'s
/// layout at record `t`, against the independent flat map: `xi_i = q_id x q_i`, `eta =
/// log(R_d^T R)`, `dOmega = Omega - R^T R_d Omega_d`, the inertial parts turned into the
/// reference's heading frame (the model is symmetric about `e3`, the linearization is at
/// heading `e1`).
fn error_state(s: &Scenario, t: f64, x: &quadcable_verify::State) -> Vec<f64> {
    let p = &s.params;
    let n = p.links();
    let tr = s.tracking.as_ref().expect("a tracking scenario");
    let jet: Vec<Vector3<f64>> = tr
        .trajectory
        .derivatives(t, flat_order(n))
        .into_iter()
        .map(Vector3::from)
        .collect();
    let h = tr.heading.derivatives(t, 2);
    let f = flat_map(p, &jet, &[h[0], h[1], h[2]].map(Vector3::from)).expect("flat state");
    let b = f.reference.b1d[0];
    let frame = Rotation3::from_axis_angle(&Vector3::z_axis(), b.y.atan2(b.x)).inverse();
    let d = 3 + 2 * n;
    let mut z = vec![0.0; 2 * d + 6];
    let (dx, dv) = (frame * (x.x - f.state.x), frame * (x.v - f.state.v));
    z[..3].copy_from_slice(dx.as_slice());
    z[d..d + 3].copy_from_slice(dv.as_slice());
    for i in 0..n {
        let (q, q_dot) = (f.reference.q[i][0], f.reference.q[i][1]);
        let xi = frame * q.cross(&x.q[i]);
        let xi_dot = frame * (q_dot.cross(&x.q[i]) + q.cross(&x.omega[i].cross(&x.q[i])));
        z[3 + 2 * i..5 + 2 * i].copy_from_slice(&xi.as_slice()[..2]);
        z[d + 3 + 2 * i..d + 5 + 2 * i].copy_from_slice(&xi_dot.as_slice()[..2]);
    }
    let eta = log_so3(&(f.state.r.transpose() * x.r));
    let dw = x.omega_body - x.r.transpose() * f.state.r * f.state.omega_body;
    z[2 * d..2 * d + 3].copy_from_slice(eta.as_slice());
    z[2 * d + 3..].copy_from_slice(dw.as_slice());
    z
}

/// The largest `|w(t)| e^(-alpha t) / min_{s <= t} |w(s)| e^(-alpha s)` over the records (the
/// smallest `K` of the bound), and the same for the payload error against `|C V| |w(s)|`.
fn constants(s: &Scenario, m: &Modes, run: &Trajectory) -> (f64, f64) {
    let (mut k_w, mut k_p, mut least) = (0.0f64, 0.0f64, f64::INFINITY);
    for r in &run.records {
        let z = error_state(s, r.t, &r.state);
        let zc = Mat::<c64>::from_fn(z.len(), 1, |i, _| c64::new(z[i], 0.0));
        let w = m.v.solve(&zc);
        let norm = (0..z.len())
            .map(|k| w[(k, 0)].norm().powi(2))
            .sum::<f64>()
            .sqrt();
        let decay = (-m.alpha * r.t).exp();
        least = least.min(norm * decay);
        k_w = k_w.max(norm * decay / least);
        let payload = r.payload_error.expect("a tracking run");
        k_p = k_p.max(payload * decay / (m.payload * least));
    }
    (k_w, k_p)
}

fn run(s: &Scenario, t_final: f64) -> Trajectory {
    let mut cfg = RunConfig::from_scenario(s, 1.0);
    cfg.t_final = t_final;
    cfg.record_every = 0.05;
    run_scenario(s, Controller::Tracking, &cfg, &mut |_| {}).expect("run")
}

#[test]
fn the_offset_starts_converge_within_the_bound_and_wrong_gains_do_not() {
    for (name, t_final) in [("lissajous-n5-offset", 20.0), ("lissajous-n3-yaw", 20.0)] {
        let s = load(name).expect("committed scenario");
        let m = modes(&s);
        let n = s.params.links();
        let (k_w, k_p) = constants(&s, &m, &run(&s, t_final));
        eprintln!("{name}: alpha {:.4}, K_w {k_w:.3}, K_p {k_p:.3}", m.alpha);
        assert!(k_w <= K && k_p <= K, "{name}: K_w {k_w}, K_p {k_p}");
        // The same loop with one gain wrong in the controller, the bound of the right gains.
        let mut flipped = s.clone();
        flipped.gains.k_q[0] = -flipped.gains.k_q[0];
        let (k_w, _) = constants(&s, &m, &run(&flipped, 10.0));
        eprintln!("{name}, k_q_1 flipped: K_w {k_w:.3e}");
        assert!(k_w > 5.0 * K, "{name}: a flipped k_q_1 within {k_w}");
        if n == 3 {
            let mut negated = s.clone();
            negated.gains.k_omega[n - 1] = -negated.gains.k_omega[n - 1];
            let (k_w, _) = constants(&s, &m, &run(&negated, t_final));
            eprintln!("{name}, k_omega_{n} negated: K_w {k_w:.3}");
            assert!(k_w > 1.5 * K, "{name}: a negated k_omega_{n} within {k_w}");
        }
    }
}

/// A negated rate gain of the last link at `n = 5` converges faster than the right one (the
/// bound cannot see it); the reference implementation's closed loop (`verify::tracking` on the
/// dense dynamics) with the right gains parts from it at once, while the generated loop with the
/// right gains agrees with it (`reference_and_generated_tracking_loops_agree` in `tracking.rs`).
#[test]
fn a_negated_last_link_rate_gain_parts_from_the_reference_loop() {
    let mut s = load("lissajous-n5-offset").expect("committed scenario");
    let mut cfg = RunConfig::from_scenario(&s, 0.1);
    cfg.t_final = 0.1;
    cfg.record_every = 0.1;
    s.implementation = Implementation::Reference;
    let reference = run_scenario(&s, Controller::Tracking, &cfg, &mut |_| {}).expect("reference");
    s.implementation = Implementation::Generated;
    s.gains.k_omega[4] = -s.gains.k_omega[4];
    let wrong = run_scenario(&s, Controller::Tracking, &cfg, &mut |_| {}).expect("generated");
    let d = state_distance(
        &reference.records.last().expect("a record").state,
        &wrong.records.last().expect("a record").state,
    );
    eprintln!("k_omega_5 negated against the reference loop, 0.1 s: {d:.2e}");
    assert!(d > 1e3 * 1e-8, "{d:e}");
}
