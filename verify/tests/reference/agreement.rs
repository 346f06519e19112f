//! The two formulations (dense eq. (ELwm) and Newton-Euler with rod tensions) agree to 1e-11,
//! each output measured against max(|output|, natural scale) (see `common::scaled_errors`), and
//! both are compared with a double-double Newton-Euler evaluation at the state projected onto
//! the manifold, as ground truth.
//!
//! Measured (run with `--nocapture`): generic states agree to ~4e-14; nearly folded and exactly
//! folded zig-zag cables with n <= 12 to ~6.4e-12; at n = 64 zig-zags reach ~2.2e-11. The dense
//! reference gives `xdd` and `omega_dot_i` bit-identical to the rounded truth and tensions within
//! ~2e-13; the Newton-Euler error in zig-zags is inherent to it: the rod tensions are large and
//! alternate in sign, and a fold mass's acceleration is their small difference
//! (docs/paper-notes.md).

use crate::common;
use crate::common::{random_case, scaled_errors, Errors, Rng, Shape};
use proptest::prelude::*;
use quadcable_verify::case::validate;
use quadcable_verify::{dense, hp, newton_euler, strategies, Accel, Input, Params, State};

/// Required agreement between the formulations.
const TOL: f64 = 1e-11;
/// Agreement required for fully folded zig-zag cables at n = 64 (Newton-Euler cancellation).
const TOL_FOLDED_64: f64 = 1e-10;
/// Required accuracy of the dense reference against the double-double truth.
const TOL_TRUTH: f64 = 1e-12;

fn both(p: &Params, s: &State, u: &Input) -> (Accel, Accel) {
    let a = dense::forward_dynamics(p, s, u).expect("dense formulation failed on a valid case");
    let b = newton_euler::forward_dynamics(p, s, u)
        .expect("Newton-Euler formulation failed on a valid case");
    (a, b)
}

struct Sweep {
    agreement: Errors,
    dense_truth: Errors,
    ne_truth: Errors,
}

fn sweep(seed: u64, cases: usize, n_of: impl Fn(&mut Rng) -> usize, shape: Shape) -> Sweep {
    let mut rng = Rng::new(seed);
    let mut out = Sweep {
        agreement: Errors::default(),
        dense_truth: Errors::default(),
        ne_truth: Errors::default(),
    };
    for _ in 0..cases {
        let n = n_of(&mut rng);
        let (p, s, u) = random_case(&mut rng, n, shape, 30.0);
        validate(&p, &s, &u).expect("generator made an invalid case");
        let (a, b) = both(&p, &s, &u);
        out.agreement.merge(&scaled_errors(&p, &s, &u, &a, &b));
        // Truth: Newton-Euler in double-double at the state projected onto the manifold.
        let t = hp::forward_dynamics(&p, &s, &u);
        out.dense_truth.merge(&scaled_errors(&p, &s, &u, &t, &a));
        out.ne_truth.merge(&scaled_errors(&p, &s, &u, &t, &b));
    }
    out
}

const SHAPES: [Shape; 4] = [
    Shape::Generic,
    Shape::NearlyFolded,
    Shape::Folded,
    Shape::Mixed,
];

#[test]
fn sweep_n_up_to_12_all_shapes() {
    for (k, shape) in SHAPES.into_iter().enumerate() {
        let r = sweep(100 + k as u64, 1000, |r| 1 + r.below(12), shape);
        eprintln!(
            "n in 1..=12, {shape:?}:\n  dense vs NE {:?}\n  dense vs truth {:?}\n  NE vs truth {:?}",
            r.agreement, r.dense_truth, r.ne_truth
        );
        assert!(r.agreement.max() < TOL, "{shape:?}: {:?}", r.agreement);
        assert!(
            r.dense_truth.max() < TOL_TRUTH,
            "{shape:?}: {:?}",
            r.dense_truth
        );
    }
}

#[test]
fn fixed_cases_n64() {
    for (k, shape) in SHAPES.into_iter().enumerate() {
        let r = sweep(200 + k as u64, 8, |_| 64, shape);
        eprintln!(
            "n = 64, {shape:?}:\n  dense vs NE {:?}\n  dense vs truth {:?}\n  NE vs truth {:?}",
            r.agreement, r.dense_truth, r.ne_truth
        );
        let tol = match shape {
            Shape::Generic | Shape::Mixed => TOL,
            Shape::NearlyFolded | Shape::Folded => TOL_FOLDED_64,
        };
        assert!(r.agreement.max() < tol, "{shape:?}: {:?}", r.agreement);
        assert!(
            r.dense_truth.max() < TOL_TRUTH,
            "{shape:?}: {:?}",
            r.dense_truth
        );
    }
}

#[test]
fn hanging_equilibrium_all_n() {
    let mut rng = Rng::new(7);
    for n in (1..=12).chain([32, 64]) {
        let p = common::random_params(&mut rng, n);
        let (s, u) = common::hanging(&p);
        let (a, b) = both(&p, &s, &u);
        let e = scaled_errors(&p, &s, &u, &a, &b);
        assert!(e.max() < TOL, "n = {n}: {e:?}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 256,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Shared strategies of the workspace: generic, nearly folded and hanging-equilibrium cases.
    #[test]
    fn formulations_agree((p, s, u) in strategies::case(1..=12)) {
        prop_assert!(validate(&p, &s, &u).is_ok());
        let (a, b) = both(&p, &s, &u);
        let e = scaled_errors(&p, &s, &u, &a, &b);
        prop_assert!(e.max() < TOL, "{:?}", e);
    }

    /// The link angular accelerations are tangent: q_i . omega_dot_i = 0 (both formulations).
    #[test]
    fn omega_dot_is_tangent((p, s, u) in strategies::case(1..=12)) {
        let (a, b) = both(&p, &s, &u);
        for i in 0..p.links() {
            let scale = a.omega_dot[i].norm().max(p.g / p.li[i]);
            prop_assert!(s.q[i].dot(&a.omega_dot[i]).abs() < 1e-13 * scale);
            prop_assert!(s.q[i].dot(&b.omega_dot[i]).abs() < 1e-13 * scale);
            // q_i . qdd_i = -|qdot_i|^2 = -|omega_i|^2.
            let w2 = s.omega[i].norm_squared();
            let qscale = a.qdd[i].norm().max(p.g / p.li[i]);
            // Dense: a few ulps (6e-16 of the scale at most over 10,000 cases). Newton-Euler:
            // its folded-cable cancellation (module documentation), 6.8e-13 over the same
            // cases and past 1e-12 in a CI run, so the formulations' agreement bound.
            let dense = (s.q[i].dot(&a.qdd[i]) + w2).abs() / qscale;
            prop_assert!(dense < 1e-12, "dense: {dense:e}");
            let ne = (s.q[i].dot(&b.qdd[i]) + w2).abs() / qscale;
            prop_assert!(ne < TOL, "Newton-Euler: {ne:e}");
        }
    }
}
