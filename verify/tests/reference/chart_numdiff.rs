//! Tests of the tangent-coordinate chart, the numerical linearization and the proptest strategies.

use std::f64::consts::PI;
use std::ops::RangeInclusive;

use nalgebra::{DMatrix, Matrix3, Rotation3, Vector3};
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::{Config, TestError, TestRunner};

use quadcable_verify::chart::{
    embed_tangent, exp_s2, exp_so3, hat, idx_domega, idx_xi, local, local_input, log_so3,
    project_tangent, retract, retract_input, tangent_basis, tangent_dim, vee, ChartError, IDX_ETA,
    IDX_OMEGA, IDX_V, IDX_X, INPUT_DIM,
};
use quadcable_verify::numdiff::{
    input_steps, jacobian_input, jacobian_state, jacobian_vec, state_steps, try_jacobian_state,
    try_jacobian_vec, NumJacobian, Options,
};
use quadcable_verify::strategies::{self, G, MAX_LINK_RATE};
use quadcable_verify::{Input, Params, State};

// ---------------------------------------------------------------- helpers

fn max_abs(m: &Matrix3<f64>) -> f64 {
    m.iter().fold(0.0f64, |a, v| a.max(v.abs()))
}

fn orthogonality_defect(r: &Matrix3<f64>) -> f64 {
    max_abs(&(r.transpose() * r - Matrix3::identity()))
}

/// Panics with a description if `s` is not on the manifold (tolerances of the brief: 1e-12).
fn assert_on_manifold(s: &State) {
    assert!(orthogonality_defect(&s.r) <= 1e-12, "R^T R != I: {}", s.r);
    assert!((s.r.determinant() - 1.0).abs() <= 1e-12, "det R != 1");
    assert_eq!(s.q.len(), s.omega.len());
    for (i, (q, w)) in s.q.iter().zip(&s.omega).enumerate() {
        assert!((q.norm() - 1.0).abs() <= 1e-12, "|q_{i}| = {}", q.norm());
        assert!(
            q.dot(w).abs() <= 1e-12 * w.norm().max(1.0),
            "q_{i} . omega_{i} = {}",
            q.dot(w)
        );
    }
}

fn state_distance(a: &State, b: &State) -> f64 {
    let mut d = (a.x - b.x).amax();
    d = d.max((a.v - b.v).amax());
    d = d.max(max_abs(&(a.r - b.r)));
    d = d.max((a.omega_body - b.omega_body).amax());
    for i in 0..a.q.len() {
        d = d.max((a.q[i] - b.q[i]).amax());
        d = d.max((a.omega[i] - b.omega[i]).amax());
    }
    d
}

/// A fixed, generic two-link state (`q_2` on the lower half-sphere to exercise both bases).
fn sample_state() -> State {
    let q1 = Vector3::new(0.3, -0.4, 0.8).normalize();
    let q2 = Vector3::new(-0.5, 0.2, -0.6).normalize();
    let w1 = q1.cross(&Vector3::new(1.0, 2.0, -3.0)) * 4.0;
    let w2 = q2.cross(&Vector3::new(-2.0, 0.5, 1.0)) * 7.0;
    State {
        x: Vector3::new(1.5, -20.0, 0.25),
        v: Vector3::new(-3.0, 0.5, 7.0),
        r: exp_so3(&Vector3::new(0.4, -1.1, 2.0)),
        omega_body: Vector3::new(2.0, -0.3, 9.0),
        q: vec![q1, q2],
        omega: vec![w1, w2],
    }
}

fn sample_input() -> Input {
    Input {
        f: 12.5,
        m: Vector3::new(0.02, -0.5, 3.0),
    }
}

/// `cases` cases, and no regression files written into the source tree.
fn cfg(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// Largest `|value - exact|`, largest `error`, and whether `error` bounds the true error.
fn compare(j: &NumJacobian, exact: &DMatrix<f64>) -> (f64, f64, bool) {
    assert_eq!(j.value.shape(), exact.shape());
    let mut worst_true = 0.0f64;
    let mut worst_est = 0.0f64;
    let mut bounded = true;
    for ((v, e), x) in j.value.iter().zip(j.error.iter()).zip(exact.iter()) {
        let t = (v - x).abs();
        worst_true = worst_true.max(t);
        worst_est = worst_est.max(*e);
        bounded &= t <= *e;
    }
    (worst_true, worst_est, bounded)
}

// ---------------------------------------------------------------- chart: SO(3)

#[test]
fn hat_and_vee_are_inverse_and_give_the_cross_product() {
    let w = Vector3::new(0.3, -1.2, 2.5);
    let v = Vector3::new(-0.7, 0.4, 1.1);
    assert!((hat(&w) * v - w.cross(&v)).amax() <= 1e-15);
    assert_eq!(vee(&hat(&w)), w);
    assert_eq!(hat(&w) + hat(&w).transpose(), Matrix3::zeros());
    // vee takes the skew-symmetric part of a general matrix.
    let m = Matrix3::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0);
    assert_eq!(vee(&m), vee(&((m - m.transpose()) * 0.5)));
}

#[test]
fn exp_so3_matches_nalgebra_and_is_a_rotation() {
    for w in [
        Vector3::new(0.3, -1.2, 2.5),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(0.0, 0.0, PI - 1e-9),
        Vector3::new(2.0, 2.0, -2.0),
        Vector3::new(1e-3, 2e-3, -5e-4),
        Vector3::new(7.0, -4.0, 1.0),
    ] {
        let r = exp_so3(&w);
        let reference = Rotation3::new(w).into_inner();
        assert!(max_abs(&(r - reference)) <= 2e-15, "w = {w}");
        assert!(orthogonality_defect(&r) <= 2e-15);
        assert!((r.determinant() - 1.0).abs() <= 2e-15);
        assert!((r * w - w).amax() <= 1e-14 * w.norm());
    }
}

#[test]
fn exp_so3_is_accurate_for_tiny_angles_and_continuous_at_the_taylor_switch() {
    for t in [0.0, 1e-300, 1e-12, 1e-8, 1e-6, 5e-5] {
        let w = Vector3::new(0.6, -0.8, 0.0) * t;
        let k = hat(&w);
        let series = Matrix3::identity() + k + k * k * 0.5 + k * k * k / 6.0;
        assert!(max_abs(&(exp_so3(&w) - series)) <= 1e-16, "t = {t}");
    }
    let dir = Vector3::new(2.0, -1.0, 2.0) / 3.0;
    let below = exp_so3(&(dir * (1e-4 * (1.0 - 1e-12))));
    let above = exp_so3(&(dir * (1e-4 * (1.0 + 1e-12))));
    assert!(max_abs(&(below - above)) <= 1e-15);
    assert_eq!(exp_so3(&Vector3::zeros()), Matrix3::identity());
}

#[test]
fn log_so3_inverts_exp_near_zero_moderate_and_near_pi() {
    let dir = Vector3::new(1.0, -2.0, 2.0) / 3.0;
    for t in [
        1e-14,
        1e-9,
        1e-5,
        0.1,
        1.0,
        2.5,
        PI - 1e-3,
        PI - 1e-6,
        PI - 1e-9,
    ] {
        let w = dir * t;
        let back = log_so3(&exp_so3(&w));
        assert!(
            (back - w).norm() <= 1e-14 * t.max(1e-300) + 1e-15 * t.min(1.0) + 5e-16,
            "t = {t}: {back} vs {w}"
        );
    }
    // At exactly pi both signs are the same rotation.
    let w = dir * PI;
    let back = log_so3(&exp_so3(&w));
    assert!((back - w).norm().min((back + w).norm()) <= 1e-14);
    // Rotations by pi about each axis (exact matrices; the trace branch is not the largest).
    for k in 0..3 {
        let mut d = Vector3::repeat(-1.0);
        d[k] = 1.0;
        let back = log_so3(&Matrix3::from_diagonal(&d));
        let mut expected = Vector3::zeros();
        expected[k] = PI;
        assert!((back.abs() - expected).norm() <= 1e-15, "axis {k}: {back}");
    }
    assert_eq!(log_so3(&Matrix3::identity()), Vector3::zeros());
}

proptest! {
    #![proptest_config(cfg(128))]

    #[test]
    fn log_exp_round_trip_in_the_ball(u in -1.0..1.0f64, v in -1.0..1.0f64, t in 0.0..0.999f64) {
        let dir = Vector3::new(u, v, (1.0 - 0.5 * (u * u + v * v)).max(0.1)).normalize();
        let w = dir * (t * PI);
        prop_assert!((log_so3(&exp_so3(&w)) - w).norm() <= 1e-13);
    }

    #[test]
    fn exp_log_round_trip_on_rotations(r in strategies::rotation()) {
        prop_assert!(max_abs(&(exp_so3(&log_so3(&r)) - r)) <= 1e-14);
        prop_assert!(log_so3(&r).norm() <= PI + 1e-12);
    }
}

// ---------------------------------------------------------------- chart: S^2

#[test]
fn exp_s2_moves_along_the_great_circle() {
    let q = Vector3::new(0.3, -0.4, 0.8).normalize();
    let (b1, b2) = tangent_basis(&q);
    for (a, b) in [(0.1, 0.0), (0.0, -1.3), (2.0, 1.0), (1e-9, 2e-9)] {
        let xi = b1 * a + b2 * b;
        let t = xi.norm();
        let p = exp_s2(&xi, &q);
        let expected = q * t.cos() + xi.cross(&q) * (t.sin() / t);
        assert!((p - expected).amax() <= 1e-15, "xi = ({a}, {b})");
        assert!((p.norm() - 1.0).abs() <= 1e-15);
        assert_eq!(p, exp_so3(&xi) * q);
    }
}

#[test]
fn tangent_basis_values_at_the_poles() {
    let (b1, b2) = tangent_basis(&Vector3::z());
    assert_eq!((b1, b2), (Vector3::x(), Vector3::y()));
    let (b1, b2) = tangent_basis(&-Vector3::z());
    assert_eq!((b1, b2), (Vector3::x(), -Vector3::y()));
    // Equator points use the upper branch (q3 = 0 counts as q3 >= 0).
    let (b1, b2) = tangent_basis(&Vector3::x());
    assert_eq!((b1, b2), (-Vector3::z(), Vector3::y()));
}

fn check_basis(q: &Vector3<f64>) -> Result<(), TestCaseError> {
    let (b1, b2) = tangent_basis(q);
    prop_assert!((b1.norm() - 1.0).abs() <= 1e-15, "|b1| at {q}");
    prop_assert!((b2.norm() - 1.0).abs() <= 1e-15, "|b2| at {q}");
    prop_assert!(b1.dot(&b2).abs() <= 1e-15);
    prop_assert!(b1.dot(q).abs() <= 1e-15 && b2.dot(q).abs() <= 1e-15);
    prop_assert!((b1.cross(&b2) - q).amax() <= 1e-15, "b1 x b2 != q at {q}");
    // The basis is the minimal rotation from +-e3 to q applied to (e1, +-e2).
    let (pole, e2) = if q.z >= 0.0 {
        (Vector3::z(), Vector3::y())
    } else {
        (-Vector3::z(), -Vector3::y())
    };
    // (nalgebra's rotation_between is inaccurate for nearly parallel vectors; build it here.)
    let axis = pole.cross(q);
    let sin = axis.norm();
    let rot = if sin == 0.0 {
        Matrix3::identity()
    } else {
        exp_so3(&(axis * (sin.atan2(pole.dot(q)) / sin)))
    };
    prop_assert!((rot * Vector3::x() - b1).amax() <= 1e-14, "b1 at {q}");
    prop_assert!((rot * e2 - b2).amax() <= 1e-14, "b2 at {q}");
    Ok(())
}

proptest! {
    #![proptest_config(cfg(256))]

    #[test]
    fn tangent_basis_is_orthonormal_right_handed_minimal_rotation(q in strategies::unit_vector()) {
        check_basis(&q)?;
        check_projection(&q)?;
    }
}

/// `project_tangent` inverts `embed_tangent`, and their composition is the orthogonal projection
/// onto the tangent plane, to a few roundings of numbers of order 2 (8 eps of the size; 1e-15,
/// 2 ulps of 2.0, failed on a random seed, [`tangent_projection_at_a_seed_that_failed`]).
fn check_projection(q: &Vector3<f64>) -> Result<(), TestCaseError> {
    let tol = |size: f64| 8.0 * f64::EPSILON * size;
    let c = [0.7, -1.9];
    let back = project_tangent(q, &embed_tangent(q, c));
    prop_assert!((back[0] - c[0]).abs() <= tol(2.0) && (back[1] - c[1]).abs() <= tol(2.0));
    let w = Vector3::new(0.3, 2.0, -1.0);
    let p = embed_tangent(q, project_tangent(q, &w));
    prop_assert!((p - (w - q * q.dot(&w))).amax() <= tol(w.norm()));
    Ok(())
}

#[test]
fn tangent_projection_at_a_seed_that_failed() {
    let q = Vector3::new(
        0.1631987437705888,
        0.9865644183055327,
        -0.007537809042949206,
    );
    check_projection(&q.normalize()).unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn tangent_basis_near_the_equator_and_the_poles() {
    for q in [
        Vector3::new(1.0, 0.0, 1e-17).normalize(),
        Vector3::new(0.6, 0.8, -1e-17).normalize(),
        Vector3::new(0.6, -0.8, -0.0),
        Vector3::new(1e-9, -2e-9, -1.0).normalize(),
        Vector3::new(1e-9, -2e-9, 1.0).normalize(),
    ] {
        check_basis(&q).unwrap_or_else(|e| panic!("{e}"));
    }
}

// ---------------------------------------------------------------- chart: retraction

#[test]
fn tangent_layout_constants() {
    const D3: usize = tangent_dim(3);
    assert_eq!(D3, 24);
    assert_eq!(tangent_dim(0), 12);
    assert_eq!(
        (IDX_X, IDX_V, IDX_ETA, IDX_OMEGA, INPUT_DIM),
        (0, 3, 6, 9, 4)
    );
    assert_eq!(idx_xi(3, 0), 12);
    assert_eq!(idx_xi(3, 2), 16);
    assert_eq!(idx_domega(3, 0), 18);
    assert_eq!(idx_domega(3, 2), 22);
    assert_eq!(idx_domega(3, 2) + 2, tangent_dim(3));
}

#[test]
fn retract_with_zero_is_the_identity_and_each_block_acts_as_documented() {
    let s = sample_state();
    let n = s.links();
    assert_eq!(retract(&s, &vec![0.0; tangent_dim(n)]), Ok(s.clone()));

    let mut d = vec![0.0; tangent_dim(n)];
    d[IDX_X..IDX_X + 3].copy_from_slice(&[0.1, 0.2, 0.3]);
    d[IDX_V..IDX_V + 3].copy_from_slice(&[-1.0, 0.0, 2.0]);
    d[IDX_ETA..IDX_ETA + 3].copy_from_slice(&[0.3, -0.2, 0.5]);
    d[IDX_OMEGA..IDX_OMEGA + 3].copy_from_slice(&[4.0, 5.0, 6.0]);
    let (xi, dw) = ([0.2, -0.7], [1.5, 3.0]);
    d[idx_xi(n, 1)..idx_xi(n, 1) + 2].copy_from_slice(&xi);
    d[idx_domega(n, 1)..idx_domega(n, 1) + 2].copy_from_slice(&dw);
    let s1 = retract(&s, &d).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s1.x, s.x + Vector3::new(0.1, 0.2, 0.3));
    assert_eq!(s1.v, s.v + Vector3::new(-1.0, 0.0, 2.0));
    assert_eq!(s1.r, s.r * exp_so3(&Vector3::new(0.3, -0.2, 0.5)));
    assert_eq!(s1.omega_body, s.omega_body + Vector3::new(4.0, 5.0, 6.0));
    assert_eq!(s1.q[0], s.q[0]);
    assert_eq!(s1.omega[0], s.omega[0]);
    let (b1, b2) = tangent_basis(&s.q[1]);
    let rot = exp_so3(&(b1 * xi[0] + b2 * xi[1]));
    assert!((s1.q[1] - rot * s.q[1]).amax() <= 1e-15);
    assert!((s1.omega[1] - rot * (s.omega[1] + b1 * dw[0] + b2 * dw[1])).amax() <= 1e-14);
    assert_on_manifold(&s1);
}

#[test]
fn chart_errors_are_typed() {
    let s = sample_state();
    assert_eq!(
        retract(&s, &[0.0; 5]),
        Err(ChartError::DeltaLength {
            expected: 20,
            got: 5,
            links: 2
        })
    );
    let mut bad = s.clone();
    bad.omega.pop();
    assert_eq!(
        retract(&bad, &[0.0; 20]),
        Err(ChartError::LinkShape { q: 2, omega: 1 })
    );
    assert!(matches!(local(&bad, &s), Err(ChartError::LinkShape { .. })));
    let mut one = s.clone();
    one.q.pop();
    one.omega.pop();
    assert_eq!(
        local(&s, &one),
        Err(ChartError::LinkCountMismatch { a: 2, b: 1 })
    );
    let mut flipped = s.clone();
    flipped.q[1] = -s.q[1];
    let err = local(&s, &flipped);
    assert!(
        matches!(err, Err(ChartError::Antipodal { link: 1, .. })),
        "{err:?}"
    );
    if let Err(e) = err {
        assert!(e.to_string().contains("link 1"));
    }
    assert_eq!(
        retract_input(&sample_input(), &[1.0]),
        Err(ChartError::InputDeltaLength { got: 1 })
    );
}

#[test]
fn local_works_close_to_antipodal_links() {
    let s = sample_state();
    let n = s.links();
    let mut d = vec![0.0; tangent_dim(n)];
    let t = PI - 1e-6;
    d[idx_xi(n, 0)] = t * 0.6;
    d[idx_xi(n, 0) + 1] = t * 0.8;
    let s1 = retract(&s, &d).unwrap_or_else(|e| panic!("{e}"));
    let back = local(&s, &s1).unwrap_or_else(|e| panic!("{e}"));
    // The link log has condition ~ 1 / sin(angle) = 1e6 here: the axis of q0 x q1 (|.| = 1e-6)
    // is known to ~1e-10, and the transported |omega| ~ 15 turns that into ~2e-9 on domega.
    let err = back
        .iter()
        .zip(&d)
        .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
    assert!(err <= 1e-8, "{err}");
    let xi_err = (back[idx_xi(n, 0)] - d[idx_xi(n, 0)]).abs();
    assert!(xi_err <= 1e-9, "{xi_err}");
}

fn delta_strategy(n: usize) -> impl Strategy<Value = Vec<f64>> {
    proptest::collection::vec(-1.5..1.5f64, tangent_dim(n))
}

proptest! {
    #![proptest_config(cfg(64))]

    #[test]
    fn retract_stays_on_the_manifold_and_local_inverts_it(
        (s, d) in strategies::case(1..=4).prop_flat_map(|(_, s, _)| {
            let n = s.links();
            (Just(s), delta_strategy(n))
        })
    ) {
        let s1 = retract(&s, &d)?;
        assert_on_manifold(&s1);
        let back = local(&s, &s1)?;
        let err = back.iter().zip(&d).fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
        prop_assert!(err <= 1e-12, "round-trip error {err}");
    }

    #[test]
    fn retract_of_local_reaches_the_other_state(
        (a, b) in (1usize..=4).prop_flat_map(|n| (strategies::state(n), strategies::state(n)))
    ) {
        let d = local(&a, &b)?;
        let b1 = retract(&a, &d)?;
        let dist = state_distance(&b, &b1);
        prop_assert!(dist <= 1e-12 * MAX_LINK_RATE, "distance {dist}");
    }

    #[test]
    fn input_retract_and_local_are_inverse(u in strategies::input(), du in proptest::collection::vec(-5.0..5.0f64, 4)) {
        let u1 = retract_input(&u, &du)?;
        prop_assert_eq!(u1.f, u.f + du[0]);
        prop_assert_eq!(u1.m, u.m + Vector3::new(du[1], du[2], du[3]));
        let back = local_input(&u, &u1);
        for k in 0..4 {
            prop_assert!((back[k] - du[k]).abs() <= 1e-13);
        }
    }
}

// ---------------------------------------------------------------- numdiff: analytic functions

/// A test function `R^3 -> R^5` mixing polynomial, trigonometric, exponential and rational terms.
fn analytic(x: &[f64]) -> Vec<f64> {
    let (a, b, c) = (x[0], x[1], x[2]);
    vec![
        a * a * a * b + c * c,
        a.sin() * b.exp(),
        (a * b * c).exp(),
        1.0 / (1.0 + a * a + c * c),
        (3.0 * b).cos() * c,
    ]
}

fn analytic_jacobian(x: &[f64]) -> DMatrix<f64> {
    let (a, b, c) = (x[0], x[1], x[2]);
    let e = (a * b * c).exp();
    let den = 1.0 + a * a + c * c;
    DMatrix::from_row_slice(
        5,
        3,
        &[
            3.0 * a * a * b,
            a * a * a,
            2.0 * c,
            a.cos() * b.exp(),
            a.sin() * b.exp(),
            0.0,
            b * c * e,
            a * c * e,
            a * b * e,
            -2.0 * a / (den * den),
            0.0,
            -2.0 * c / (den * den),
            0.0,
            -3.0 * (3.0 * b).sin() * c,
            (3.0 * b).cos(),
        ],
    )
}

fn scaled_steps(x: &[f64], h0: f64) -> Vec<f64> {
    x.iter().map(|v| h0 * v.abs().max(1.0)).collect()
}

proptest! {
    #![proptest_config(cfg(128))]

    #[test]
    fn error_estimate_bounds_the_true_error_on_analytic_functions(
        x in proptest::collection::vec(-1.5..1.5f64, 3)
    ) {
        let j = jacobian_vec(analytic, &x, &scaled_steps(&x, 1.0 / 256.0))?;
        let (t, e, bounded) = compare(&j, &analytic_jacobian(&x));
        prop_assert!(bounded, "true error {t} exceeds the estimate somewhere (max estimate {e})");
        prop_assert!(e <= 1e-9, "estimate {e} is not informative");
    }
}

#[test]
fn polynomials_up_to_degree_six_are_differentiated_to_rounding() {
    let f = |x: &[f64]| {
        let t = x[0];
        vec![
            t.powi(6) - 2.0 * t.powi(5) + t * t - 7.0,
            3.0 * t.powi(3) * x[1] + x[1].powi(4),
        ]
    };
    let x = [1.3, -0.4];
    let exact = DMatrix::from_row_slice(
        2,
        2,
        &[
            6.0 * 1.3f64.powi(5) - 10.0 * 1.3f64.powi(4) + 2.6,
            0.0,
            9.0 * 1.3f64.powi(2) * -0.4,
            3.0 * 1.3f64.powi(3) + 4.0 * (-0.4f64).powi(3),
        ],
    );
    // A large step: the O(h^6) stencil is exact for degree 6, only rounding remains.
    let j = jacobian_vec(f, &x, &[0.25, 0.25]).unwrap_or_else(|e| panic!("{e}"));
    let (t, e, bounded) = compare(&j, &exact);
    assert!(t <= 1e-13, "true error {t}");
    assert!(bounded, "true {t} vs estimate {e}");
}

/// Measured accuracy of the default stencil on the analytic test function, printed for the
/// record (`cargo test -- --nocapture`), and the claims the module doc makes about it.
#[test]
fn measured_accuracy_across_step_sizes() {
    let points: Vec<Vec<f64>> = (0..20)
        .map(|k| {
            let t = f64::from(k);
            vec![
                (0.7 * t).sin() * 1.4,
                (1.3 * t).cos() * 1.4,
                (0.4 * t + 1.0).sin(),
            ]
        })
        .collect();
    for h0 in [1.0 / 32.0, 1.0 / 256.0, 1.0 / 2048.0] {
        let (mut worst_true, mut worst_est, mut min_ratio) = (0.0f64, 0.0f64, f64::INFINITY);
        let mut ratios = Vec::new();
        for x in &points {
            let j =
                jacobian_vec(analytic, x, &scaled_steps(x, h0)).unwrap_or_else(|e| panic!("{e}"));
            let exact = analytic_jacobian(x);
            let (t, e, bounded) = compare(&j, &exact);
            assert!(bounded, "h0 = {h0}: true {t} > estimate");
            worst_true = worst_true.max(t);
            worst_est = worst_est.max(e);
            for (v, (er, ex)) in j.value.iter().zip(j.error.iter().zip(exact.iter())) {
                let tr = (v - ex).abs();
                if tr > 0.0 {
                    min_ratio = min_ratio.min(er / tr);
                    ratios.push(er / tr);
                }
            }
        }
        ratios.sort_by(f64::total_cmp);
        let median = ratios.get(ratios.len() / 2).copied().unwrap_or(f64::NAN);
        eprintln!(
            "h0 = 2^{:.0}: max true error {worst_true:.2e}, max estimate {worst_est:.2e}, \
             estimate/true min {min_ratio:.1} median {median:.0}",
            h0.log2()
        );
        if h0 == 1.0 / 256.0 {
            assert!(worst_true <= 1e-11 && worst_est <= 1e-9);
        }
    }
}

// ---------------------------------------------------------------- numdiff: errors and options

#[derive(Debug, PartialEq)]
enum ModelError {
    Chart(ChartError),
    Refused(&'static str),
}

impl From<ChartError> for ModelError {
    fn from(e: ChartError) -> Self {
        ModelError::Chart(e)
    }
}

#[test]
fn numdiff_errors_are_typed() {
    let f = |x: &[f64]| vec![x[0] * x[1]];
    assert_eq!(
        jacobian_vec(f, &[1.0, 2.0], &[0.1]),
        Err(ChartError::StepLength {
            expected: 2,
            got: 1
        })
    );
    for bad in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            jacobian_vec(f, &[1.0, 2.0], &[0.1, bad]),
            Err(ChartError::BadStep { index: 1, .. })
        ));
    }
    let varying = |x: &[f64]| {
        if x[0] > 0.0 {
            vec![1.0, 2.0]
        } else {
            vec![1.0]
        }
    };
    assert_eq!(
        jacobian_vec(varying, &[0.0], &[0.1]),
        Err(ChartError::OutputLength {
            expected: 1,
            got: 2
        })
    );
    let singular = |x: &[f64]| vec![0.0, 1.0 / x[0]];
    assert_eq!(
        jacobian_vec(singular, &[0.0], &[0.1]),
        Err(ChartError::NonFinite {
            coordinate: None,
            output: 1
        })
    );
    let sqrt = |x: &[f64]| vec![x[1].sqrt()];
    assert_eq!(
        jacobian_vec(sqrt, &[0.0, 0.0], &[0.1, 0.1]),
        Err(ChartError::NonFinite {
            coordinate: Some(1),
            output: 0
        })
    );
    let opts = Options {
        output_floor: vec![1.0, 2.0],
        ..Options::default()
    };
    assert_eq!(
        try_jacobian_vec(
            |x: &[f64]| Ok::<_, ChartError>(vec![x[0]]),
            &[0.0],
            &[0.1],
            &opts
        ),
        Err(ChartError::FloorLength {
            expected: 1,
            got: 2
        })
    );
    // Empty input: a 1 x 0 Jacobian.
    let j = jacobian_vec(|_| vec![3.0], &[], &[]).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(j.value.shape(), (1, 0));
}

#[test]
fn try_variants_pass_the_functions_error_through() {
    let opts = Options::default();
    let refuse = |x: &[f64]| {
        if x[0] > 1.0 {
            Err(ModelError::Refused("x0 > 1"))
        } else {
            Ok(vec![x[0]])
        }
    };
    assert_eq!(
        try_jacobian_vec(refuse, &[1.0], &[0.5], &opts),
        Err(ModelError::Refused("x0 > 1"))
    );
    assert_eq!(
        try_jacobian_vec(refuse, &[1.0], &[], &opts),
        Err(ModelError::Chart(ChartError::StepLength {
            expected: 1,
            got: 0
        }))
    );
    let ok = try_jacobian_vec(refuse, &[0.0], &[0.5], &opts).unwrap_or_else(|e| panic!("{e:?}"));
    assert!((ok.value[(0, 0)] - 1.0).abs() <= 1e-15);
    let s = sample_state();
    let u = sample_input();
    let model = |s: &State, _: &Input| {
        if s.x.x > 1.5 {
            Err(ModelError::Refused("x too large"))
        } else {
            Ok(vec![s.x.x])
        }
    };
    assert_eq!(
        try_jacobian_state(model, &s, &u, &opts),
        Err(ModelError::Refused("x too large"))
    );
}

#[test]
fn output_floor_raises_the_rounding_term() {
    let f = |x: &[f64]| vec![x[0].sin() * 1e-3];
    let plain = try_jacobian_vec(
        |x: &[f64]| Ok::<_, ChartError>(f(x)),
        &[0.5],
        &[1e-3],
        &Options::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let floored = try_jacobian_vec(
        |x: &[f64]| Ok::<_, ChartError>(f(x)),
        &[0.5],
        &[1e-3],
        &Options {
            output_floor: vec![10.0],
            ..Options::default()
        },
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(plain.value, floored.value);
    assert!(floored.error[(0, 0)] > 1e3 * plain.error[(0, 0)]);
}

#[test]
fn steps_are_scaled_powers_of_two() {
    let s = sample_state();
    let opts = Options::default();
    let h = state_steps(&s, &opts).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(h.len(), tangent_dim(2));
    let n = s.links();
    let base = |k: usize| -> f64 {
        match k {
            0..=2 => s.x[k],
            3..=5 => s.v[k - 3],
            9..=11 => s.omega_body[k - 9],
            _ if k >= idx_domega(n, 0) => s.omega[(k - idx_domega(n, 0)) / 2].norm(),
            _ => 0.0,
        }
    };
    for (k, hk) in h.iter().enumerate() {
        assert_eq!(hk.log2().fract(), 0.0, "step {k} = {hk}");
        let target = opts.h0 * base(k).abs().max(1.0);
        assert!(
            *hk <= target && 2.0 * hk > target,
            "step {k} = {hk}, target {target}"
        );
    }
    assert_eq!(h[IDX_ETA], 1.0 / 256.0);
    assert_eq!(h[idx_xi(n, 1)], 1.0 / 256.0);
    assert_eq!(h[1], 1.0 / 16.0); // |x2| = 20
    let hu = input_steps(&sample_input(), &opts);
    assert_eq!(hu, vec![1.0 / 32.0, 1.0 / 256.0, 1.0 / 256.0, 1.0 / 128.0]);
    let mut bad = s.clone();
    bad.q.push(Vector3::z());
    assert_eq!(
        state_steps(&bad, &opts),
        Err(ChartError::LinkShape { q: 3, omega: 2 })
    );
}

// ---------------------------------------------------------------- numdiff: through the chart

/// Outputs `[x, v, Omega, R e1, R e2, R e3, q_1..q_n, omega_1..omega_n, q_1^T R e3]` of a state.
fn features(s: &State, _: &Input) -> Vec<f64> {
    let mut out = Vec::new();
    out.extend_from_slice(s.x.as_slice());
    out.extend_from_slice(s.v.as_slice());
    out.extend_from_slice(s.omega_body.as_slice());
    out.extend_from_slice(s.r.as_slice()); // column-major: R e1, R e2, R e3
    for q in &s.q {
        out.extend_from_slice(q.as_slice());
    }
    for w in &s.omega {
        out.extend_from_slice(w.as_slice());
    }
    out.push(s.q[0].dot(&s.r.column(2)));
    out
}

/// The exact Jacobian of [`features`] in the chart coordinates.
fn features_jacobian(s: &State) -> DMatrix<f64> {
    let n = s.links();
    let rows = 19 + 6 * n;
    let mut j = DMatrix::zeros(rows, tangent_dim(n));
    for k in 0..3 {
        j[(k, IDX_X + k)] = 1.0;
        j[(3 + k, IDX_V + k)] = 1.0;
        j[(6 + k, IDX_OMEGA + k)] = 1.0;
    }
    let e = [Vector3::x(), Vector3::y(), Vector3::z()];
    // d/deta_a (R exp(eta) e_k) = R (e_a x e_k)
    for k in 0..3 {
        for a in 0..3 {
            let col = s.r * e[a].cross(&e[k]);
            for r in 0..3 {
                j[(9 + 3 * k + r, IDX_ETA + a)] = col[r];
            }
        }
    }
    let last = rows - 1;
    for i in 0..n {
        let (b1, b2) = tangent_basis(&s.q[i]);
        for (a, b) in [b1, b2].iter().enumerate() {
            let dq = b.cross(&s.q[i]); // d q / d xi_a
            let dw = b.cross(&s.omega[i]); // d omega / d xi_a (transport)
            for r in 0..3 {
                j[(18 + 3 * i + r, idx_xi(n, i) + a)] = dq[r];
                j[(18 + 3 * n + 3 * i + r, idx_xi(n, i) + a)] = dw[r];
                j[(18 + 3 * n + 3 * i + r, idx_domega(n, i) + a)] = b[r];
            }
            if i == 0 {
                j[(last, idx_xi(n, 0) + a)] = dq.dot(&s.r.column(2));
            }
        }
    }
    for a in 0..3 {
        j[(last, IDX_ETA + a)] = s.q[0].dot(&(s.r * e[a].cross(&Vector3::z())));
    }
    j
}

#[test]
fn chart_jacobian_of_known_features_at_a_fixed_state() {
    let s = sample_state();
    let j = jacobian_state(features, &s, &sample_input(), &Options::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let (t, e, bounded) = compare(&j, &features_jacobian(&s));
    eprintln!("features at sample state: max true error {t:.2e}, max estimate {e:.2e}");
    assert!(bounded, "true {t} > estimate");
    assert!(t <= 1e-12 && e <= 1e-9, "true {t}, estimate {e}");
}

proptest! {
    #![proptest_config(cfg(24))]

    #[test]
    fn chart_jacobian_of_known_features_on_generated_cases((_, s, u) in strategies::case(1..=3)) {
        let j = jacobian_state(features, &s, &u, &Options::default())?;
        let (t, e, bounded) = compare(&j, &features_jacobian(&s));
        prop_assert!(bounded, "true {t} > estimate {e}");
        prop_assert!(e <= 1e-8, "estimate {e}");
    }
}

#[test]
fn input_jacobian_of_a_known_function() {
    let s = sample_state();
    let u = sample_input();
    let a = Matrix3::new(1.0, 2.0, 0.0, -1.0, 0.5, 3.0, 0.0, 0.0, 2.0);
    let f = |s: &State, u: &Input| {
        let thrust = s.r.column(2) * -u.f;
        let m = a * u.m;
        vec![
            thrust.x,
            thrust.y,
            thrust.z,
            m.x,
            m.y,
            m.z,
            u.f * u.f,
            u.m.norm_squared(),
        ]
    };
    let j = jacobian_input(f, &s, &u, &Options::default()).unwrap_or_else(|e| panic!("{e}"));
    let mut exact = DMatrix::zeros(8, 4);
    for r in 0..3 {
        exact[(r, 0)] = -s.r[(r, 2)];
        for c in 0..3 {
            exact[(3 + r, 1 + c)] = a[(r, c)];
        }
        exact[(7, 1 + r)] = 2.0 * u.m[r];
    }
    exact[(6, 0)] = 2.0 * u.f;
    let (t, e, bounded) = compare(&j, &exact);
    assert!(bounded && t <= 1e-12, "true {t}, estimate {e}");
    // The state Jacobian of the same function sees only the attitude.
    let js = jacobian_state(f, &s, &u, &Options::default()).unwrap_or_else(|e| panic!("{e}"));
    for c in 0..tangent_dim(2) {
        if !(IDX_ETA..IDX_ETA + 3).contains(&c) {
            assert!(js.value.column(c).amax() == 0.0, "column {c}");
        }
    }
}

// ---------------------------------------------------------------- strategies

proptest! {
    #![proptest_config(cfg(64))]

    #[test]
    fn generated_params_are_valid(p in strategies::params(1..=5)) {
        let n = p.links();
        prop_assert!((1..=5).contains(&n));
        prop_assert_eq!(p.li.len(), n);
        prop_assert!((0.1..=10.0).contains(&p.m));
        prop_assert_eq!(p.g, G);
        prop_assert!(p.mi.iter().all(|m| (0.01 * (1.0 - 1e-12)..=1.0).contains(m)));
        prop_assert!(p.li.iter().all(|l| (0.05 * (1.0 - 1e-12)..=5.0 * (1.0 + 1e-12)).contains(l)));
        prop_assert_eq!(p.j, p.j.transpose());
        let eig = p.j.symmetric_eigen().eigenvalues;
        let (lo, hi) = (eig.min(), eig.max());
        prop_assert!(lo >= 1e-3 * (1.0 - 1e-9) && hi <= 1e-1 * (1.0 + 1e-9), "{eig}");
        prop_assert!(hi / lo <= 10.0 * (1.0 + 1e-9));
    }

    #[test]
    fn generated_states_are_on_the_manifold(s in (0usize..=6).prop_flat_map(strategies::state)) {
        assert_on_manifold(&s);
        prop_assert!(s.x.amax() <= 10.0 && s.v.amax() <= 6.0 && s.omega_body.amax() <= 6.0);
        prop_assert!(s.omega.iter().all(|w| w.norm() <= MAX_LINK_RATE * (1.0 + 1e-12)));
    }

    #[test]
    fn near_folded_states_are_folded_and_on_the_manifold(s in (1usize..=6).prop_flat_map(strategies::near_folded_state)) {
        assert_on_manifold(&s);
        for i in 1..s.links() {
            let angle = s.q[i].cross(&-s.q[i - 1]).norm().atan2(-s.q[i].dot(&s.q[i - 1]));
            prop_assert!((1e-3 * (1.0 - 1e-6)..=0.1 * (1.0 + 1e-6)).contains(&angle), "link {i}: {angle}");
        }
    }

    #[test]
    fn inputs_are_in_range(u in strategies::input(), (p, v) in strategies::params(1..=3).prop_flat_map(|p| (Just(p.clone()), strategies::input_for(&p)))) {
        prop_assert!((0.0..=100.0).contains(&u.f) && u.m.amax() <= 1.0);
        let weight = (p.m + p.mi.iter().sum::<f64>()) * p.g;
        prop_assert!(v.f >= 0.0 && v.f <= 2.0 * weight * (1.0 + 1e-12));
        prop_assert!(v.m.amax() <= 100.0 * p.j.diagonal().max());
    }
}

#[test]
fn an_empty_link_range_means_its_start() {
    let mut runner = TestRunner::deterministic();
    for _ in 0..10 {
        let p = strategies::params(RangeInclusive::new(3, 1))
            .new_tree(&mut runner)
            .unwrap_or_else(|e| panic!("{e}"))
            .current();
        assert_eq!((p.mi.len(), p.li.len()), (3, 3));
        let (_, s, _) = strategies::case(RangeInclusive::new(2, 0))
            .new_tree(&mut runner)
            .unwrap_or_else(|e| panic!("{e}"))
            .current();
        assert_eq!(s.links(), 2);
    }
}

#[test]
fn hanging_equilibrium_is_exact() {
    let p = Params {
        m: 0.5,
        j: Matrix3::from_diagonal(&Vector3::new(0.00557, 0.00557, 0.0105)),
        g: 9.81,
        mi: vec![0.1, 0.2],
        li: vec![0.1, 0.3],
    };
    let (s, u) = strategies::hanging_equilibrium(&p);
    assert_eq!(s.x, Vector3::zeros());
    assert_eq!(s.v, Vector3::zeros());
    assert_eq!(s.r, Matrix3::identity());
    assert_eq!(s.omega_body, Vector3::zeros());
    assert_eq!(s.q, vec![Vector3::z(); 2]);
    assert_eq!(s.omega, vec![Vector3::zeros(); 2]);
    assert_eq!(u.f, (0.5 + 0.1 + 0.2) * 9.81);
    assert_eq!(u.m, Vector3::zeros());
}

#[test]
fn cases_mix_generic_folded_and_equilibrium_states() {
    let mut runner = TestRunner::deterministic();
    let strat = strategies::case(2..=4);
    let (mut eq, mut folded, mut generic) = (0, 0, 0);
    for _ in 0..300 {
        let (p, s, u) = strat
            .new_tree(&mut runner)
            .unwrap_or_else(|e| panic!("{e}"))
            .current();
        assert_eq!(p.links(), s.links());
        assert!((2..=4).contains(&s.links()));
        assert_on_manifold(&s);
        let is_eq =
            s.q.iter().all(|q| *q == Vector3::z()) && s.omega.iter().all(|w| w.norm() == 0.0);
        let is_folded = s.q.windows(2).all(|w| w[0].dot(&w[1]) < -0.99);
        if is_eq {
            eq += 1;
            assert_eq!(u, strategies::hanging_equilibrium(&p).1);
        } else if is_folded {
            folded += 1;
        } else {
            generic += 1;
        }
    }
    assert!(
        eq > 20 && folded > 50 && generic > 100,
        "{eq} {folded} {generic}"
    );
}

#[test]
fn failures_shrink_to_readable_states() {
    // A property that fails whenever some link rotates faster than 5 rad/s: the minimal
    // counterexample has every other field at its simplest value.
    let mut runner = TestRunner::new(Config {
        cases: 256,
        failure_persistence: None,
        ..Config::default()
    });
    let result = runner.run(&strategies::state(2), |s| {
        prop_assert!(s.omega.iter().all(|w| w.norm() <= 5.0));
        Ok(())
    });
    match result {
        Err(TestError::Fail(_, s)) => {
            assert_eq!(s.x, Vector3::zeros());
            assert_eq!(s.v, Vector3::zeros());
            assert_eq!(s.omega_body, Vector3::zeros());
            assert_eq!(s.r, Matrix3::identity());
            assert_eq!(s.q, vec![Vector3::z(); 2]);
            let rates: Vec<f64> = s.omega.iter().map(|w| w.norm()).collect();
            assert!(rates.iter().filter(|r| **r > 5.0).count() == 1, "{rates:?}");
            assert!(
                rates.iter().filter(|r| **r == 0.0).count() == 1,
                "{rates:?}"
            );
            // The fast link's rate lies in the e1 direction (its direction angle shrank to 0).
            assert!(
                s.omega.iter().all(|w| w.y == 0.0 && w.z == 0.0),
                "{:?}",
                s.omega
            );
        }
        other => panic!("expected a shrunk failure, got {other:?}"),
    }
}
