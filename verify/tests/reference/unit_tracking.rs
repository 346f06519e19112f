//! The tests of `tracking` (`verify/src/tracking.rs`), through its public API.

use nalgebra::Vector3;
use quadcable_verify::control;
use quadcable_verify::flat::hover_reference;
use quadcable_verify::flat::Reference;
use quadcable_verify::linear::feedback::LinkFeedback;
use quadcable_verify::linear::feedback::{AttitudeGains, Gains};
use quadcable_verify::linear::prop2::{hanging_state, paper_params};
use quadcable_verify::tracking::*;

/// About a hover reference the tracking law is the set-point controller of
/// [`quadcable_verify::control`] (the adopted link feedback): the same `A`, `f`, `R_c`, and `Omega_c`,
/// `Omega_c_dot` within the set-point reference's own numerical error.
#[test]
fn at_a_hover_reference_it_is_the_set_point_controller() {
    let p = paper_params(3);
    let (gains, att) = (
        Gains {
            k_x: 12.8,
            k_v: 4.22,
            k_q: vec![11.0, 6.7, 2.0],
            k_omega: vec![0.93, 0.24, 0.03],
        },
        AttitudeGains::paper(),
    );
    let mut s = hanging_state(3);
    s.x = Vector3::new(0.1, -0.05, 0.02);
    s.v = Vector3::new(0.05, 0.02, -0.1);
    s.q[1] = Vector3::new(0.1, 0.05, 1.0).normalize();
    s.omega[1] = s.q[1].cross(&Vector3::new(0.3, -0.2, 0.1));
    s.omega_body = Vector3::new(0.2, -0.1, 0.3);
    let (x_d, b1d) = (
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(1.0, 0.2, 0.0).normalize(),
    );
    let want = control::control(&p, &gains, &att, &x_d, &b1d, &s, LinkFeedback::ADOPTED)
        .expect("set-point reference");
    let got = track(&p, &gains, &att, &hover_reference(&p, &x_d, &b1d), &s).expect("track");
    assert!((got.a - want.a).norm() < 1e-13 * 10.0);
    assert!((got.f - want.f).abs() < 1e-13 * 10.0);
    assert!((got.r_c - want.r_c).norm() < 1e-14);
    let (ew, ewd) = want.feed_forward_error;
    assert!(
        (got.omega_c - want.omega_c).norm() < 10.0 * ew + 1e-9,
        "{:?} {:?}",
        got.omega_c,
        want.omega_c
    );
    assert!(
        (got.omega_c_dot - want.omega_c_dot).norm()
            < 10.0 * ewd + 1e-6 * (1.0 + want.omega_c_dot.norm()),
        "{:?} {:?}",
        got.omega_c_dot,
        want.omega_c_dot
    );
    assert!(got.estimate.1.norm() < 1e-8 * (1.0 + got.omega_c_dot.norm()));
}

#[test]
fn the_taylor_advance_is_exact_on_polynomials() {
    let z = Vector3::zeros();
    let r = Reference {
        x: [
            Vector3::new(1.0, 2.0, 3.0),
            Vector3::x(),
            Vector3::y(),
            Vector3::z(),
        ],
        q: vec![[Vector3::z(), z, z, z]],
        a: [Vector3::new(0.0, 0.0, -9.81), Vector3::x(), Vector3::y()],
        b1d: [Vector3::x(), Vector3::y(), z],
    };
    let t = 0.5;
    let s = advanced(&r, t);
    assert_eq!(
        s.x[0],
        Vector3::new(1.0 + t, 2.0 + t * t / 2.0, 3.0 + t * t * t / 6.0)
    );
    assert_eq!(s.x[1], Vector3::new(1.0, t, t * t / 2.0));
    assert_eq!(s.x[3], Vector3::z());
    assert_eq!(s.a[0], Vector3::new(t, t * t / 2.0, -9.81));
    assert_eq!(s.b1d[0], Vector3::new(1.0, t, 0.0));
}
