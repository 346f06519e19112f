//! The generated geometric controller: hover, exact feed-forward (`Omega_c`, `Omega_c_dot` against
//! finite differences of `R_c` along a simulated closed-loop trajectory), singular cases, and
//! closed-loop convergence of the paper's example.

#![allow(clippy::needless_range_loop)] // index loops mirror the matrix algebra

use quadcable_generated::links5 as m5;

fn params5() -> m5::Params {
    m5::Params {
        m: 0.5,
        j: [[0.00557, 0.0, 0.0], [0.0, 0.00557, 0.0], [0.0, 0.0, 0.0105]],
        g: 9.81,
        mi: [0.1; 5],
        li: [0.1; 5],
    }
}

fn paper_gains() -> m5::Gains {
    m5::Gains {
        k_x: 12.8,
        k_v: 4.22,
        k_q: [11.01, 6.67, 1.97, 0.41, 0.069],
        k_omega: [0.93, 0.24, 0.032, 0.030, 0.025],
        k_r: 0.65,
        k_omega_body: 0.11,
    }
}

const TARGET: m5::Target = m5::Target {
    x_d: [0.0; 3],
    b1d: [1.0, 0.0, 0.0],
};

fn hover() -> m5::State {
    m5::State {
        x: [0.0; 3],
        v: [0.0; 3],
        r: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        omega_body: [0.0; 3],
        q: [[0.0, 0.0, 1.0]; 5],
        omega: [[0.0; 3]; 5],
    }
}

fn hat(w: [f64; 3]) -> [[f64; 3]; 3] {
    [[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]]
}

fn mat_mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    c
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Ambient time derivative of the closed-loop state.
fn rate(model: &m5::Model, s: &m5::State) -> m5::State {
    let c = model.control(&paper_gains(), &TARGET, s);
    let a = model.forward_dynamics(
        s,
        &m5::Input {
            f: c.f,
            moment: c.moment,
        },
    );
    let rh = mat_mul(&s.r, &hat(s.omega_body));
    m5::State {
        x: s.v,
        v: a.xdd,
        r: rh,
        omega_body: a.omega_dot_body,
        q: core::array::from_fn(|i| cross(s.omega[i], s.q[i])),
        omega: a.omega_dot,
    }
}

fn axpy(s: &m5::State, h: f64, d: &m5::State) -> m5::State {
    let v3 = |a: [f64; 3], b: [f64; 3]| [a[0] + h * b[0], a[1] + h * b[1], a[2] + h * b[2]];
    m5::State {
        x: v3(s.x, d.x),
        v: v3(s.v, d.v),
        r: core::array::from_fn(|i| v3(s.r[i], d.r[i])),
        omega_body: v3(s.omega_body, d.omega_body),
        q: core::array::from_fn(|i| v3(s.q[i], d.q[i])),
        omega: core::array::from_fn(|i| v3(s.omega[i], d.omega[i])),
    }
}

fn rk4(model: &m5::Model, s: &m5::State, dt: f64) -> m5::State {
    let k1 = rate(model, s);
    let k2 = rate(model, &axpy(s, dt / 2.0, &k1));
    let k3 = rate(model, &axpy(s, dt / 2.0, &k2));
    let k4 = rate(model, &axpy(s, dt, &k3));
    let mut out = axpy(s, dt / 6.0, &k1);
    out = axpy(&out, dt / 3.0, &k2);
    out = axpy(&out, dt / 3.0, &k3);
    axpy(&out, dt / 6.0, &k4)
}

/// The paper's initial condition with the cable curved in the x-z plane.
fn paper_start() -> m5::State {
    let mut s = hover();
    s.x = [0.6, -0.7, 0.2];
    for i in 0..5 {
        let th = 0.15 * (i + 1) as f64;
        s.q[i] = [th.sin(), 0.0, th.cos()];
    }
    s
}

#[test]
fn hover_needs_the_weight_and_no_moment() {
    let model = m5::Model::new(&params5()).unwrap();
    let c = model.control(&paper_gains(), &TARGET, &hover());
    let weight = (0.5 + 0.5) * 9.81;
    assert!((c.f - weight).abs() < 1e-12, "f = {}", c.f);
    assert!(c.moment.iter().all(|v| v.abs() < 1e-12));
    assert_eq!(c.status, m5::ControlStatus::Ok);
    assert!(c
        .omega_body_c
        .iter()
        .chain(&c.omega_body_c_dot)
        .all(|v| v.abs() < 1e-12));
    for i in 0..3 {
        for j in 0..3 {
            let id = if i == j { 1.0 } else { 0.0 };
            assert!((c.r_c[i][j] - id).abs() < 1e-12);
        }
    }
}

/// `log(R_c(0)^T R_c(t)) = t Omega_c + t^2/2 Omega_c_dot + O(t^3)` along the closed-loop flow.
#[test]
fn feed_forward_matches_finite_differences_along_the_closed_loop_flow() {
    let model = m5::Model::new(&params5()).unwrap();
    // Start from a state a little into the paper's manoeuvre so that every term is active.
    let mut s = paper_start();
    s.omega[1] = cross([0.3, -0.2, 0.5], s.q[1]);
    s.omega_body = [0.2, -0.1, 0.05];
    s.v = [0.3, 0.2, -0.1];
    for _ in 0..20 {
        s = rk4(&model, &s, 1e-3);
    }
    let c0 = model.control(&paper_gains(), &TARGET, &s);
    // R_c varies fast (third derivative ~1e3 rad/s^3 here): a small step, fourth-order stencils.
    let h = 2.5e-4;
    let at = |t: f64| -> [f64; 3] {
        let steps = 40;
        let mut x = s;
        for _ in 0..steps {
            x = rk4(&model, &x, t / steps as f64);
        }
        let rc = model.control(&paper_gains(), &TARGET, &x).r_c;
        let mut rel = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                rel[i][j] = (0..3).map(|k| c0.r_c[k][i] * rc[k][j]).sum();
            }
        }
        // Small-angle log: vee of the skew part, corrected to third order.
        let w = [
            0.5 * (rel[2][1] - rel[1][2]),
            0.5 * (rel[0][2] - rel[2][0]),
            0.5 * (rel[1][0] - rel[0][1]),
        ];
        let s2: f64 = w.iter().map(|v| v * v).sum();
        let k = if s2 > 0.0 {
            s2.sqrt().asin() / s2.sqrt()
        } else {
            1.0
        };
        w.map(|v| v * k)
    };
    let (p1, m1, p2, m2) = (at(h), at(-h), at(2.0 * h), at(-2.0 * h));
    for k in 0..3 {
        let d1 = (8.0 * (p1[k] - m1[k]) - (p2[k] - m2[k])) / (12.0 * h);
        let d2 = (16.0 * (p1[k] + m1[k]) - (p2[k] + m2[k])) / (12.0 * h * h);
        let (w, wd) = (c0.omega_body_c[k], c0.omega_body_c_dot[k]);
        assert!(
            (d1 - w).abs() < 1e-7 * (1.0 + w.abs()),
            "Omega_c[{k}]: {w} vs {d1}"
        );
        assert!(
            (d2 - wd).abs() < 1e-5 * (1.0 + wd.abs()),
            "Omega_c_dot[{k}]: {wd} vs {d2}"
        );
    }
}

#[test]
fn singular_commands_fall_back_without_nan() {
    let model = m5::Model::new(&params5()).unwrap();
    let mut gains = paper_gains();
    // |A| = 0: the position error exactly cancels gravity.
    let mut s = hover();
    gains.k_x = 1.0;
    s.x = [0.0, 0.0, -(1.0 * 9.81)];
    let c = model.control(&gains, &TARGET, &s);
    assert_eq!(c.status, m5::ControlStatus::ThrustDegenerate);
    assert!(c.moment.iter().all(|v| v.is_finite()) && c.f.is_finite());
    // b1d parallel to b3c.
    let target = m5::Target {
        x_d: [0.0; 3],
        b1d: [0.0, 0.0, 1.0],
    };
    let c = model.control(&paper_gains(), &target, &hover());
    assert_eq!(c.status, m5::ControlStatus::HeadingDegenerate);
    assert!(c
        .moment
        .iter()
        .chain(&c.omega_body_c)
        .all(|v| v.is_finite()));
}

#[test]
fn paper_example_converges_in_closed_loop() {
    let model = m5::Model::new(&params5()).unwrap();
    let mut s = paper_start();
    let dt = 1e-3;
    for _ in 0..20_000 {
        s = rk4(&model, &s, dt);
    }
    let ex: f64 = s.x.iter().map(|v| v * v).sum::<f64>().sqrt();
    let eq: f64 =
        s.q.iter()
            .map(|q| (q[0] * q[0] + q[1] * q[1] + (q[2] - 1.0) * (q[2] - 1.0)).sqrt())
            .sum();
    eprintln!("t = 20 s: |x - x_d| = {ex:e}, e_q = {eq:e}");
    assert!(ex < 1e-4 && eq < 1e-4, "|x - x_d| = {ex}, e_q = {eq}");
}
