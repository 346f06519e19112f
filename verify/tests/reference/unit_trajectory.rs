//! The tests of `trajectory` (`verify/src/trajectory.rs`), through its public API.

use quadcable_verify::trajectory::*;
use serde_json::json;

/// The transfer polynomial of trajectory-json.md, summed as written.
fn spec_s(k: usize, tau: f64) -> f64 {
    let mut binom = 1.0; // C(K + j, j)
    let mut sum = 0.0;
    for j in 0..=k {
        if j > 0 {
            binom *= (k + j) as f64 / j as f64;
        }
        sum += binom * tau.powi(k as i32 + 1) * (1.0 - tau).powi(j as i32);
    }
    sum
}

fn rest(k: Option<usize>) -> Trajectory {
    Trajectory::RestToRest {
        from: [0.1, -0.2, 0.3],
        to: [1.3, 0.4, -0.5],
        duration: 2.5,
        start: 0.7,
        smoothness: k,
    }
}

#[test]
fn transfer_is_the_formula_of_the_format() {
    for k in [2, 6, 8, 14, 20] {
        for i in 0..=40 {
            let tau = i as f64 / 40.0;
            let ours = transfer_derivative(k, 0, tau);
            let theirs = spec_s(k, tau);
            assert!(
                (ours - theirs).abs() < 1e-12,
                "K = {k}, tau = {tau}: {ours} vs {theirs}"
            );
        }
    }
}

#[test]
fn transfer_boundary_conditions() {
    for k in [2, 6, 10, 14, 20] {
        assert_eq!(transfer_derivative(k, 0, 0.0), 0.0);
        assert!((transfer_derivative(k, 0, 1.0) - 1.0).abs() < 1e-15);
        for j in 1..=k {
            assert_eq!(transfer_derivative(k, j, 0.0), 0.0, "K = {k}, s^({j})(0)");
            assert_eq!(transfer_derivative(k, j, 1.0), 0.0, "K = {k}, s^({j})(1)");
        }
        // Order K + 1 is the first that does not vanish at the ends.
        assert!(transfer_derivative(k, k + 1, 0.0).abs() > 0.0);
        assert!(transfer_derivative(k, k + 1, 1.0).abs() > 0.0);
        // Degree 2K + 1: the derivative of order 2K + 2 vanishes.
        assert_eq!(transfer_derivative(k, 2 * k + 2, 0.3), 0.0);
    }
}

/// Every derivative of order `m <= K` tends to the held value at both ends like
/// `delta^(K + 1 - m)`, and the held side is exact.
#[test]
fn rest_to_rest_is_continuous_at_the_ends() {
    let k = 14;
    let tr = rest(Some(k));
    let (start, duration) = (0.7, 2.5);
    for (end, inward, held) in [
        (start, 1.0, [0.1, -0.2, 0.3]),
        (start + duration, -1.0, [1.3, 0.4, -0.5]),
    ] {
        let at = tr.derivatives(end, k);
        let outside = tr.derivatives(end - inward * 1e-9, k);
        assert_eq!(at[0], held);
        assert_eq!(outside[0], held);
        for m in 1..=k {
            assert_eq!(at[m], [0.0; 3]);
            assert_eq!(outside[m], [0.0; 3]);
        }
        let d1 = tr.derivatives(end + inward * 1e-4 * duration, k);
        let d2 = tr.derivatives(end + inward * 1e-5 * duration, k);
        for m in 1..=k {
            let a = 0; // the x axis moves by 1.2
            let (e1, e2) = (d1[m][a].abs(), d2[m][a].abs());
            let expected = 10f64.powi(-((k + 1 - m) as i32));
            assert!(e1 > 0.0, "order {m} vanishes inside");
            let ratio = e2 / e1;
            assert!(
                ratio < 1.1 * expected && ratio > 0.9 * expected,
                "order {m} at t = {end}: ratio {ratio:e}, expected {expected:e}"
            );
        }
    }
    // Order 0 on s itself (the position's offset would round the difference away).
    // Order 0 on s itself (the position's offset would round the difference away), at the
    // start; the end follows by the symmetry s(1 - tau) = 1 - s(tau).
    let ratio0 = transfer_derivative(k, 0, 1e-4) / transfer_derivative(k, 0, 1e-3);
    assert!(
        ratio0 < 1.1e-15 && ratio0 > 0.9e-15,
        "order 0: ratio {ratio0:e}"
    );
    for tau in [0.1, 0.3, 0.45] {
        let sym = transfer_derivative(k, 0, 1.0 - tau) - (1.0 - transfer_derivative(k, 0, tau));
        assert!(sym.abs() < 1e-15, "symmetry at {tau}: {sym:e}");
    }
    assert_eq!(tr.derivatives(-5.0, 3)[0], [0.1, -0.2, 0.3]);
    assert_eq!(tr.derivatives(50.0, 3)[0], [1.3, 0.4, -0.5]);
    assert_eq!(tr.derivatives(50.0, 3)[2], [0.0; 3]);
}

/// Central differences of order `m - 1` against order `m`, for every kind: the tolerance is
/// the difference's rounding (`eps |x^(m-1)| / h`) plus its truncation (`h^2 |x^(m+2)|`).
fn check_fd(tr: &Trajectory, times: &[f64], order: usize) {
    let h = 1e-4;
    for &t in times {
        let d0 = tr.derivatives(t, order + 2);
        let dp = tr.derivatives(t + h, order);
        let dm = tr.derivatives(t - h, order);
        for m in 1..=order {
            for a in 0..3 {
                let fd = (dp[m - 1][a] - dm[m - 1][a]) / (2.0 * h);
                let tol = 100.0 * f64::EPSILON * (d0[m - 1][a].abs() + 1.0) / h
                    + h * h * d0[m + 2][a].abs()
                    + 1e-12 * d0[m][a].abs();
                assert!(
                    (fd - d0[m][a]).abs() <= tol,
                    "{tr}: t = {t}, order {m}, axis {a}: {fd} vs {} (tol {tol:e})",
                    d0[m][a]
                );
            }
        }
    }
}

#[test]
fn derivatives_against_finite_differences() {
    let times = [0.0, 0.33, 1.1, 2.0, 3.7];
    check_fd(
        &Trajectory::Hover {
            position: [1.0, 2.0, 3.0],
        },
        &times,
        6,
    );
    check_fd(
        &Trajectory::Circle {
            center: [0.5, -1.0, 2.0],
            radius: 0.8,
            period: 4.0,
            phase: 0.3,
        },
        &times,
        14,
    );
    check_fd(
        &Trajectory::Lissajous {
            center: [0.0, 0.0, -1.0],
            amplitude: [1.0, 0.5, 0.2],
            frequency: [0.9, 1.8, 0.45],
            phase: [0.0, 0.5, -1.0],
        },
        &times,
        14,
    );
    check_fd(&rest(Some(14)), &[0.9, 1.5, 2.2, 3.0], 14);
    for h in [
        Heading::Constant([1.0, 0.0, 0.0]),
        Heading::YawRate {
            initial: 0.4,
            rate: 0.7,
        },
    ] {
        let hv = 1e-5;
        for &t in &times {
            let d = h.derivatives(t, 3);
            let p = h.derivatives(t + hv, 3);
            let m = h.derivatives(t - hv, 3);
            for k in 1..=3 {
                for a in 0..3 {
                    let fd = (p[k - 1][a] - m[k - 1][a]) / (2.0 * hv);
                    assert!((fd - d[k][a]).abs() < 1e-8, "{h:?} t {t} order {k}");
                }
            }
        }
    }
}

#[test]
fn reader_names_the_field() {
    let bad = [
        (
            json!({"kind": "circle", "center": [0, 0, 0], "radius": 0, "period": 1}),
            "trajectory.radius",
        ),
        (
            json!({"kind": "circle", "center": [0, 0, 0], "radius": 1, "period": -1}),
            "trajectory.period",
        ),
        (
            json!({"kind": "circle", "center": [0, 0], "radius": 1, "period": 1}),
            "trajectory.center",
        ),
        (
            json!({"kind": "circle", "center": [0, 0, 0], "radius": 1, "period": 1, "phse": 1}),
            "trajectory.phse",
        ),
        (json!({"kind": "spiral"}), "trajectory.kind"),
        (json!({"position": [0, 0, 0]}), "trajectory.kind"),
        (
            json!({"kind": "lissajous", "center": [0, 0, 0], "amplitude": [1, 1, 1], "frequency": [1, "a", 1], "phase": [0, 0, 0]}),
            "trajectory.frequency[1]",
        ),
        (
            json!({"kind": "rest_to_rest", "from": [0, 0, 0], "to": [1, 0, 0], "duration": 0}),
            "trajectory.duration",
        ),
        (
            json!({"kind": "rest_to_rest", "from": [0, 0, 0], "to": [1, 0, 0], "duration": 1, "smoothness": 9}),
            "trajectory.smoothness",
        ),
        (
            json!({"kind": "rest_to_rest", "from": [0, 0, 0], "to": [1, 0, 0], "duration": 1, "smoothness": 10.5}),
            "trajectory.smoothness",
        ),
        (json!({"kind": "hover"}), "trajectory.position"),
    ];
    for (v, field) in bad {
        let e = parse_trajectory(&v, "trajectory", 3).unwrap_err();
        assert_eq!(e.field(), field, "{v}: {e}");
    }
    let ok = parse_trajectory(
        &json!({"kind": "rest_to_rest", "from": [0, 0, 0], "to": [1, 0, 0], "duration": 1}),
        "trajectory",
        3,
    )
    .unwrap();
    assert!(matches!(
        ok,
        Trajectory::RestToRest {
            smoothness: Some(10),
            ..
        }
    ));
    let e = Trajectory::Hover {
        position: [f64::NAN, 0.0, 0.0],
    }
    .validate(1, "trajectory")
    .unwrap_err();
    assert!(matches!(e, TrajectoryError::NonFinite { .. }));
    assert_eq!(e.field(), "trajectory.position[0]");
    assert_eq!(
        (e.value().as_str(), e.reason().as_str()),
        ("NaN", "not a finite number")
    );
    let e = parse_trajectory(&json!({"kind": "hover"}), "trajectory", 1).unwrap_err();
    assert_eq!(
        (e.value().as_str(), e.reason().as_str()),
        ("(missing)", "missing field")
    );
}

#[test]
fn headings() {
    let a = parse_heading(&json!([2, 0, 0]), "heading").unwrap();
    let b = parse_heading(&json!({"b1d": [2, 0, 0]}), "heading").unwrap();
    assert_eq!(a, Heading::Constant([1.0, 0.0, 0.0]));
    assert_eq!(a, b);
    let y = parse_heading(
        &json!({"kind": "yaw_rate", "initial": 0.5, "rate": 0.2}),
        "heading",
    )
    .unwrap();
    assert_eq!(
        y,
        Heading::YawRate {
            initial: 0.5,
            rate: 0.2
        }
    );
    assert_eq!(y.derivatives(0.0, 0)[0], [0.5f64.cos(), 0.5f64.sin(), 0.0]);
    for (v, field) in [
        (json!([0, 0, 1]), "heading"),
        (json!([0, 0, 0]), "heading"),
        (json!({"b1d": [0, 0, -3]}), "heading.b1d"),
        (json!({"kind": "yaw_rate", "initial": 0.5}), "heading.rate"),
        (
            json!({"kind": "yaw", "initial": 0.5, "rate": 1}),
            "heading.kind",
        ),
        (
            json!({"kind": "yaw_rate", "initial": 0.5, "rate": 1, "x": 2}),
            "heading.x",
        ),
        (json!("north"), "heading"),
    ] {
        let e = parse_heading(&v, "heading").unwrap_err();
        assert_eq!(e.field(), field, "{v}: {e}");
    }
    let w = parse_heading(
        &json!({"kind": "yaw_sine", "initial": 0.5, "amplitude": 0.8, "frequency": 1.5}),
        "heading",
    )
    .unwrap();
    assert_eq!(
        w,
        Heading::YawSine {
            initial: 0.5,
            rate: 0.0,
            amplitude: 0.8,
            frequency: 1.5,
            phase: 0.0
        }
    );
    for (v, field) in [
        (
            json!({"kind": "yaw_sine", "initial": 0.5, "frequency": 1}),
            "heading.amplitude",
        ),
        (
            json!({"kind": "yaw_sine", "initial": 0, "amplitude": 1, "frequency": 1, "w": 1}),
            "heading.w",
        ),
        (
            json!({"kind": "yaw_sine", "initial": 0, "amplitude": "1", "frequency": 1}),
            "heading.amplitude",
        ),
    ] {
        let e = parse_heading(&v, "heading").unwrap_err();
        assert_eq!(e.field(), field, "{v}: {e}");
    }
    // Round trip through serde.
    for h in [a, y, w] {
        let s = serde_json::to_string(&h).unwrap();
        let back: Heading = serde_json::from_str(&s).unwrap();
        assert_eq!(back, h);
    }
}

/// The yaw oscillation's derivatives: orders 1 and 2 in closed form (`b1d' = psi' b2`,
/// `b1d'' = psi'' b2 - psi'^2 b1d` with `b2 = e3 x b1d`), every order against central
/// differences of the order below, and the yaw rate as its special case.
#[test]
fn yaw_sine_derivatives() {
    let h = Heading::YawSine {
        initial: 0.3,
        rate: 0.4,
        amplitude: 0.7,
        frequency: 1.3,
        phase: -0.2,
    };
    let t = 0.9;
    let d = h.derivatives(t, 6);
    let th = 1.3 * t - 0.2;
    let psi = 0.3 + 0.4 * t + 0.7 * th.sin();
    let (p1, p2) = (0.4 + 0.7 * 1.3 * th.cos(), -0.7 * 1.3 * 1.3 * th.sin());
    let (b1, b2) = ([psi.cos(), psi.sin()], [-psi.sin(), psi.cos()]);
    for a in 0..2 {
        assert!((d[0][a] - b1[a]).abs() < 1e-15);
        assert!((d[1][a] - p1 * b2[a]).abs() < 1e-15);
        assert!((d[2][a] - (p2 * b2[a] - p1 * p1 * b1[a])).abs() < 1e-14);
    }
    let step = 1e-4;
    for k in 1..=6 {
        let (up, down) = (
            h.derivatives(t + step, k - 1),
            h.derivatives(t - step, k - 1),
        );
        for a in 0..3 {
            let num = (up[k - 1][a] - down[k - 1][a]) / (2.0 * step);
            assert!(
                (num - d[k][a]).abs() < 1e-6 * (1.0 + d[k][a].abs()),
                "order {k}"
            );
        }
    }
    let rate = Heading::YawRate {
        initial: 0.3,
        rate: 0.4,
    };
    let flat = Heading::YawSine {
        initial: 0.3,
        rate: 0.4,
        amplitude: 0.0,
        frequency: 1.3,
        phase: 0.0,
    };
    for (x, y) in rate.derivatives(t, 5).iter().zip(flat.derivatives(t, 5)) {
        for a in 0..3 {
            assert!((x[a] - y[a]).abs() < 1e-15);
        }
    }
}

#[test]
fn flat_requests() {
    let params = json!({"m": 0.5, "J": [[0.00557, 0, 0], [0, 0.00557, 0], [0, 0, 0.0105]],
                        "g": 9.81, "mi": [0.1, 0.1], "li": [0.1, 0.1]});
    let good = json!({"params": params, "trajectory": {"kind": "hover", "position": [0, 0, 0]},
                      "heading": [1, 0, 0], "times": [0, 0.5]});
    let r = parse_flat_request(&good.to_string()).unwrap();
    assert_eq!(r.params.links(), 2);
    assert_eq!(r.times, vec![0.0, 0.5]);
    let mut bad_p = good.clone();
    bad_p["params"]["li"] = json!([0.1, -0.1]);
    assert_eq!(
        parse_flat_request(&bad_p.to_string()).unwrap_err().field(),
        "params.li[1]"
    );
    let mut bad_p = good.clone();
    bad_p["params"]["mi"] = json!([0.1]);
    assert_eq!(
        parse_flat_request(&bad_p.to_string()).unwrap_err().field(),
        "params.li"
    );
    let mut no_t = good.clone();
    no_t["times"] = json!([]);
    assert_eq!(
        parse_flat_request(&no_t.to_string()).unwrap_err().field(),
        "times"
    );
    let mut bad_t = good.clone();
    bad_t["times"] = json!([0, "x"]);
    assert_eq!(
        parse_flat_request(&bad_t.to_string()).unwrap_err().field(),
        "times[1]"
    );
    let mut miss = good.clone();
    miss.as_object_mut().unwrap().remove("heading");
    assert_eq!(
        parse_flat_request(&miss.to_string()).unwrap_err().field(),
        "heading"
    );
    assert_eq!(parse_flat_request("{").unwrap_err().field(), "(document)");
    assert_eq!(parse_flat_request("[1]").unwrap_err().field(), "(document)");
    // Smoothness is checked against this request's n = 2: minimum 8.
    let mut low = good.clone();
    low["trajectory"] = json!({"kind": "rest_to_rest", "from": [0, 0, 0], "to": [1, 0, 0], "duration": 1, "smoothness": 7});
    assert!(matches!(
        parse_flat_request(&low.to_string()).unwrap_err(),
        TrajectoryError::Smoothness {
            minimum: 8,
            links: 2,
            ..
        }
    ));
}
