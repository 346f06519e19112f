//! Gain analysis: the linearized model of Proposition 2, the link-feedback forms of eq. (delu),
//! PBH controllability, closed-loop spectra and LQR (`docs/paper-notes.md, "Controller"`).

use faer::Mat;
use nalgebra::{Matrix3, Vector3};
use quadcable_verify::chart::exp_so3;
use quadcable_verify::dense::forward_dynamics;
use quadcable_verify::linear::*;
use quadcable_verify::lqr::*;
use quadcable_verify::{Input, Params};

fn close(x: f64, y: f64, tol: f64, what: &str) {
    assert!(
        (x - y).abs() <= tol * (1.0 + y.abs()),
        "{what}: got {x}, expected {y}"
    );
}

fn params(m: f64, mi: &[f64], li: &[f64]) -> Params {
    Params {
        m,
        j: Matrix3::from_diagonal(&Vector3::new(0.01, 0.02, 0.03)),
        g: 9.81,
        mi: mi.to_vec(),
        li: li.to_vec(),
    }
}

fn mat(rows: &[&[f64]]) -> Mat<f64> {
    Mat::from_fn(rows.len(), rows[0].len(), |r, c| rows[r][c])
}

// ---------------------------------------------------------------------------------------------
// Proposition 2
// ---------------------------------------------------------------------------------------------

#[test]
fn proposition2_n1_by_hand() {
    let (m, m1, l, g) = (0.7, 0.3, 0.8, 9.81);
    let model = Prop2::new(&params(m, &[m1], &[l])).expect("valid");
    let m00 = m + m1;
    let m01 = m1 * l;
    let m11 = m1 * l * l;
    // M = [[m00 I3, -m01 hat(e3) C], [., m11 I2]], hat(e3) C = [[0,-1],[1,0],[0,0]].
    let expect_m = [
        [m00, 0.0, 0.0, 0.0, m01],
        [0.0, m00, 0.0, -m01, 0.0],
        [0.0, 0.0, m00, 0.0, 0.0],
        [0.0, -m01, 0.0, m11, 0.0],
        [m01, 0.0, 0.0, 0.0, m11],
    ];
    for (r, row) in expect_m.iter().enumerate() {
        for (c, &expected) in row.iter().enumerate() {
            close(model.mass[(r, c)], expected, 1e-15, &format!("M[{r}][{c}]"));
            let gdiag = if r == c && r >= 3 { m1 * g * l } else { 0.0 };
            close(
                model.stiffness[(r, c)],
                gdiag,
                1e-15,
                &format!("G[{r}][{c}]"),
            );
        }
        for c in 0..3 {
            close(
                model.input[(r, c)],
                if r == c { 1.0 } else { 0.0 },
                0.0,
                "B",
            );
        }
    }
    close(model.m00, m00, 1e-15, "M00");
    // Pendulum on a free cart: x-axis with d = xi_y. Non-zero eigenvalues +-i sqrt(g M00 / (m l)).
    let ss = model.state_space().expect("state space");
    let s = Spectrum::of(&ss.a).expect("spectrum");
    let w = (g * m00 / (m * l)).sqrt();
    let top = s.eigenvalues.iter().map(|z| z.im).fold(0.0f64, f64::max);
    close(top, w, 1e-10, "pendulum frequency");
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    for n in [1usize, 2, 3, 5, 8, 20, 64] {
        let mi: Vec<f64> = (0..n).map(|i| 0.01 + 0.3 * ((i * 7 % 5) as f64)).collect();
        let li: Vec<f64> = (0..n).map(|i| 0.05 + 0.4 * ((i * 3 % 4) as f64)).collect();
        let model = Prop2::new(&params(1.3, &mi, &li)).expect("valid");
        let d = model.dim();
        for r in 0..d {
            for c in 0..d {
                assert_eq!(
                    model.mass[(r, c)],
                    model.mass[(c, r)],
                    "n = {n}: M not symmetric"
                );
            }
        }
        let ev = model
            .mass
            .self_adjoint_eigenvalues(faer::Side::Lower)
            .expect("eigenvalues");
        assert!(ev[0] > 0.0, "n = {n}: smallest eigenvalue of M {}", ev[0]);
        model.mass_inverse().expect("Cholesky");
    }
}

/// The linearization, column by column, against central differences of the nonlinear reference
/// model (`dense::forward_dynamics`, eq. (ELwm)) at the hanging equilibrium.
#[test]
fn linearization_matches_the_nonlinear_reference_model() {
    let p = params(0.6, &[0.2, 0.05, 0.4], &[0.3, 0.7, 0.2]);
    let n = p.links();
    let model = Prop2::new(&p).expect("valid");
    let ss = model.state_space().expect("state space");
    let d = model.dim();
    let m00g = model.m00 * p.g;
    let hover = Input {
        f: m00g,
        m: Vector3::zeros(),
    };
    // Accelerations in Prop. 2 coordinates: [x_dd, C^T omega_dot_i] (xi_dd = domega_dot).
    let acc = |z: &[f64], eta: Vector3<f64>, df: f64| -> Vec<f64> {
        let mut s = hanging_state(n);
        s.x = Vector3::new(z[0], z[1], z[2]);
        s.v = Vector3::new(z[d], z[d + 1], z[d + 2]);
        s.r = exp_so3(&eta);
        for i in 0..n {
            let xi = Vector3::new(z[3 + 2 * i], z[4 + 2 * i], 0.0);
            let w = Vector3::new(z[d + 3 + 2 * i], z[d + 4 + 2 * i], 0.0);
            let rot = exp_so3(&xi);
            s.q[i] = rot * Vector3::z();
            s.omega[i] = rot * w;
        }
        let u = Input {
            f: hover.f + df,
            ..hover
        };
        let a = forward_dynamics(&p, &s, &u).expect("dynamics");
        let mut out = vec![a.xdd[0], a.xdd[1], a.xdd[2] - p.g];
        for i in 0..n {
            out.push(a.omega_dot[i][0]);
            out.push(a.omega_dot[i][1]);
        }
        out
    };
    let h = 1e-6;
    for c in 0..2 * d {
        let mut zp = vec![0.0; 2 * d];
        let mut zm = vec![0.0; 2 * d];
        zp[c] = h;
        zm[c] = -h;
        let (ap, am) = (
            acc(&zp, Vector3::zeros(), 0.0),
            acc(&zm, Vector3::zeros(), 0.0),
        );
        for r in 0..d {
            let fd = (ap[r] - am[r]) / (2.0 * h);
            close(
                ss.a[(d + r, c)],
                fd,
                1e-6,
                &format!("A[acc {r}, state {c}]"),
            );
        }
    }
    // Inputs: du_z = -df; du_x = -M00 g sin(eta_2) (tilt about e2), du_y = M00 g sin(eta_1).
    // (input column, tilt direction, thrust direction, d(du_k)/dt)
    let cols = [
        (0, Vector3::new(0.0, 1.0, 0.0), 0.0, -m00g),
        (1, Vector3::new(1.0, 0.0, 0.0), 0.0, m00g),
        (2, Vector3::zeros(), 1.0, -1.0),
    ];
    let z0 = vec![0.0; 2 * d];
    for (k, eta, df, dudt) in cols {
        let (ap, am) = (acc(&z0, eta * h, df * h), acc(&z0, -eta * h, -df * h));
        for r in 0..d {
            let fd = (ap[r] - am[r]) / (2.0 * h) / dudt;
            close(ss.b[(d + r, k)], fd, 1e-6, &format!("B[acc {r}, du {k}]"));
        }
    }
}

#[test]
fn invalid_parameters_are_refused() {
    let e = Prop2::new(&params(0.5, &[0.1, -0.1], &[0.1, 0.1])).expect_err("negative mass");
    assert!(e.to_string().contains("params.mi[1]"), "{e}");
    let e = Prop2::new(&params(0.5, &[], &[])).expect_err("n = 0");
    assert!(e.to_string().contains("params.mi"), "{e}");
    let e = Prop2::new(&params(0.5, &[0.1; 65], &[0.1; 65])).expect_err("n = 65");
    assert!(e.to_string().contains("at most 64"), "{e}");
    let e = Prop2::new(&params(0.5, &[0.1, 0.1], &[0.1])).expect_err("lengths");
    assert!(e.to_string().contains("params.li"), "{e}");
}

// ---------------------------------------------------------------------------------------------
// Controllability
// ---------------------------------------------------------------------------------------------

#[test]
fn pbh_paper_example_is_controllable() {
    let model = Prop2::new(&paper_params(5)).expect("valid");
    let ss = model.state_space().expect("state space");
    match pbh(&ss.a, &ss.b, PBH_REL_TOL).expect("pbh") {
        Controllability::Controllable { weakest, .. } => {
            // Recorded: the fastest link mode (35.5 rad/s) is the least controllable, margin 1.8e-4.
            assert!(weakest.margin() > 1e-5, "margin {}", weakest.margin());
        }
        other => panic!("expected controllable, got {other:?}"),
    }
}

#[test]
fn pbh_names_the_uncontrollable_eigenvalue() {
    // diag(-1, 2, 3) with B = [1; 1; 0]: eigenvalue 3 is uncontrollable; hidden by a similarity.
    let t = mat(&[&[1.0, 2.0, 0.5], &[0.0, 1.0, -1.0], &[0.3, 0.0, 1.0]]);
    let tinv = {
        use faer::linalg::solvers::DenseSolveCore;
        t.partial_piv_lu().inverse()
    };
    let a = &t * mat(&[&[-1.0, 0.0, 0.0], &[0.0, 2.0, 0.0], &[0.0, 0.0, 3.0]]) * &tinv;
    let b = &t * mat(&[&[1.0], &[1.0], &[0.0]]);
    match pbh(&a, &b, PBH_REL_TOL).expect("pbh") {
        Controllability::Uncontrollable {
            eigenvalue, all, ..
        } => {
            close(eigenvalue.re, 3.0, 1e-10, "uncontrollable eigenvalue");
            close(eigenvalue.im, 0.0, 1e-10, "uncontrollable eigenvalue");
            assert_eq!(all.len(), 1);
        }
        other => panic!("expected uncontrollable, got {other:?}"),
    }
    // The cable model with the vertical force only: the pendulum modes are uncontrollable.
    let model = Prop2::new(&paper_params(2)).expect("valid");
    let ss = model.state_space().expect("state space");
    let bz = Mat::from_fn(ss.b.nrows(), 1, |r, _| ss.b[(r, 2)]);
    let c = pbh(&ss.a, &bz, PBH_REL_TOL).expect("pbh");
    match c {
        Controllability::Uncontrollable { eigenvalue, .. } => {
            assert!(eigenvalue.im.abs() > 1.0, "{eigenvalue}")
        }
        other => panic!("expected uncontrollable, got {other:?}"),
    }
    assert!(
        pbh(&a, &Mat::zeros(2, 1), PBH_REL_TOL).is_err(),
        "shape mismatch"
    );
}

/// The rank tolerance must be finite and positive: 0 would call every rank full (found by
/// cargo-mutants, `docs/mutation.md`: accepting `rel_tol = 0` passed every other test).
#[test]
fn pbh_refuses_a_tolerance_that_is_not_finite_and_positive() {
    let a = mat(&[&[0.0, 1.0], &[-4.0, -2.0]]);
    let b = mat(&[&[0.0], &[1.0]]);
    assert!(pbh(&a, &b, PBH_REL_TOL).is_ok());
    for tol in [0.0, -1e-9, f64::NAN, f64::INFINITY] {
        assert!(pbh(&a, &b, tol).is_err(), "rel_tol = {tol} accepted");
    }
}

// ---------------------------------------------------------------------------------------------
// Spectra with the paper's gains
// ---------------------------------------------------------------------------------------------

#[test]
fn spectrum_summary_of_a_known_matrix() {
    // s^2 + 2 s + 4: -1 +- sqrt(3) i, zeta = 0.5, omega_n = 2, tau = 1.
    let s = Spectrum::of(&mat(&[&[0.0, 1.0], &[-4.0, -2.0]])).expect("spectrum");
    assert!(s.is_stable());
    close(s.max_real, -1.0, 1e-14, "max Re");
    assert_eq!(s.modes.len(), 1);
    let m = s.slowest;
    assert!(m.complex_pair);
    close(m.eigenvalue.im, 3f64.sqrt(), 1e-14, "Im");
    close(m.damping_ratio, 0.5, 1e-14, "zeta");
    close(m.natural_frequency, 2.0, 1e-14, "omega_n");
    close(m.time_constant, 1.0, 1e-14, "tau");
}

/// Recorded spectra of the n = 5 example with the printed gains (docs/paper-notes.md, "Controller").
#[test]
fn paper_gains_closed_loop_spectra() {
    let model = Prop2::new(&paper_params(5)).expect("valid");
    let gains = Gains::paper_n5();
    let spec = |form| {
        Spectrum::of(&reduced_closed_loop(&model, &gains, form).expect("closed loop"))
            .expect("spectrum")
    };
    let printed = spec(LinkFeedback::AsPrinted);
    let negated = spec(LinkFeedback::AsPrintedNegated);
    let oppose = spec(LinkFeedback::DisplacementOppose);
    let follow = spec(LinkFeedback::DisplacementFollow);
    close(printed.max_real, 0.734048, 1e-5, "as printed");
    close(printed.slowest.eigenvalue.im, 2.502109, 1e-5, "as printed");
    // Mirror-conjugate of the printed law: the same spectrum.
    close(
        negated.max_real,
        printed.max_real,
        1e-9,
        "as printed, negated",
    );
    close(oppose.max_real, 4.948049, 1e-5, "displacement, oppose");
    close(follow.max_real, -0.505211, 1e-5, "displacement, follow");
    close(
        follow.slowest.eigenvalue.im,
        1.949629,
        1e-5,
        "displacement, follow",
    );
    close(
        follow.slowest.damping_ratio,
        0.250847,
        1e-5,
        "displacement, follow",
    );
    assert!(!printed.is_stable() && !negated.is_stable() && !oppose.is_stable());
    assert!(follow.is_stable());
    assert_eq!(LinkFeedback::ADOPTED, LinkFeedback::DisplacementFollow);
    // Vertical axis: M00 s^2 + k_v s + k_x = 0, untouched by the link terms.
    let disc = (gains.k_x / model.m00 - (gains.k_v / (2.0 * model.m00)).powi(2)).sqrt();
    for s in [&printed, &follow] {
        assert!(s
            .eigenvalues
            .iter()
            .any(|z| (z.re + gains.k_v / (2.0 * model.m00)).abs() < 1e-9
                && (z.im - disc).abs() < 1e-9));
    }
    // Horizontal axes decouple in the displacement forms: every mode but the vertical one twice.
    let mut singles = 0;
    for z in follow.eigenvalues.iter() {
        let k = follow
            .eigenvalues
            .iter()
            .filter(|w| (w.re - z.re).hypot(w.im - z.im) < 1e-7)
            .count();
        if k == 1 {
            singles += 1;
        }
    }
    assert_eq!(singles, 2);
}

#[test]
fn full_linearization_with_attitude_loop() {
    let model = Prop2::new(&paper_params(5)).expect("valid");
    let gains = Gains::paper_n5();
    let att = AttitudeGains::paper();
    let form = LinkFeedback::ADOPTED;
    let reduced =
        Spectrum::of(&reduced_closed_loop(&model, &gains, form).expect("cl")).expect("spectrum");
    let exact = Spectrum::of(
        &full_closed_loop(&model, &gains, form, &att, AttitudeFeedforward::Exact).expect("full"),
    )
    .expect("spectrum");
    assert_eq!(exact.eigenvalues.len(), 6 + 4 * 5 + 6);
    // Exact feedforward: the attitude error obeys J e_dd + kW e_d + kR e = 0, decoupled, so the
    // spectrum is the reduced one plus the attitude roots.
    let has = |z: Eigenvalue| {
        exact
            .eigenvalues
            .iter()
            .any(|w| (w.re - z.re).hypot(w.im - z.im) < 1e-6 * (1.0 + z.abs()))
    };
    for z in &reduced.eigenvalues {
        assert!(has(*z), "reduced eigenvalue {z} missing");
    }
    for jk in [model.j[(0, 0)], model.j[(2, 2)]] {
        let (b, c) = (att.k_omega_over_eps / jk, att.k_r_over_eps2 / jk);
        let z = Eigenvalue {
            re: -b / 2.0,
            im: (c - b * b / 4.0).sqrt(),
        };
        assert!(has(z), "attitude root {z} missing");
    }
    close(exact.max_real, reduced.max_real, 1e-9, "max Re");
    // Without the feedforward the paper's attitude gains are too slow: recorded unstable.
    let none = Spectrum::of(
        &full_closed_loop(&model, &gains, form, &att, AttitudeFeedforward::None).expect("full"),
    )
    .expect("spectrum");
    close(none.max_real, 1.508357, 1e-5, "no feedforward");
}

#[test]
fn gains_are_checked() {
    let model = Prop2::new(&paper_params(3)).expect("valid");
    let e =
        reduced_closed_loop(&model, &Gains::paper_n5(), LinkFeedback::ADOPTED).expect_err("length");
    assert!(
        e.to_string().contains("gains.k_q") && e.to_string().contains("n = 3"),
        "{e}"
    );
    let v: serde_json::Value =
        serde_json::json!({"k_x": 1, "k_v": 2, "k_q": [1, "a"], "k_omega": [1, 2]});
    let e = gains_from_json(&v, 2).expect_err("not a number");
    assert_eq!(e.field, "k_q[1]");
    let v = serde_json::json!({"gains": {"k_x": 1, "k_v": 2, "k_q": [1], "k_omega": [1], "k_R_over_eps2": 0.6}});
    let e = gains_from_json(&v, 1).expect_err("half the attitude gains");
    assert_eq!(e.field, "gains.k_Omega_over_eps");
    let v = serde_json::json!({"k_x": 1, "k_v": 2, "k_q": [1], "k_omega": [1], "k_R_over_eps2": 0.6, "k_Omega_over_eps": -1});
    let e = gains_from_json(&v, 1).expect_err("negative");
    assert_eq!(e.field, "k_Omega_over_eps");
}

// ---------------------------------------------------------------------------------------------
// LQR
// ---------------------------------------------------------------------------------------------

#[test]
fn lqr_scalar_closed_form() {
    for (a, b, q, r) in [
        (1.0, 2.0, 3.0, 4.0),
        (-2.0, 0.5, 1.0, 0.1),
        (0.0, 1.0, 1.0, 1.0),
    ] {
        let s = care(&mat(&[&[a]]), &mat(&[&[b]]), &mat(&[&[q]]), &mat(&[&[r]])).expect("care");
        let p = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
        close(s.p[(0, 0)], p, 1e-13, "scalar P");
        close(s.k[(0, 0)], b * p / r, 1e-13, "scalar K");
        assert!(s.residual < 1e-14, "residual {}", s.residual);
        close(s.spectrum.max_real, a - b * b * p / r, 1e-12, "closed loop");
    }
}

#[test]
fn lqr_double_integrator() {
    let a = mat(&[&[0.0, 1.0], &[0.0, 0.0]]);
    let b = mat(&[&[0.0], &[1.0]]);
    let q = Mat::<f64>::identity(2, 2);
    let r = mat(&[&[1.0]]);
    let s3 = 3f64.sqrt();
    for s in [
        care(&a, &b, &q, &r).expect("sign method"),
        care_newton_kleinman(&a, &b, &q, &r, &mat(&[&[1.0, 1.0]])).expect("Newton-Kleinman"),
    ] {
        close(s.k[(0, 0)], 1.0, 1e-12, "k1");
        close(s.k[(0, 1)], s3, 1e-12, "k2");
        close(s.p[(0, 0)], s3, 1e-12, "P11");
        close(s.p[(0, 1)], 1.0, 1e-12, "P12");
        close(s.p[(1, 1)], s3, 1e-12, "P22");
        assert!(s.residual < 1e-14);
        // s^2 + sqrt(3) s + 1: zeta = sqrt(3)/2.
        close(s.spectrum.slowest.damping_ratio, s3 / 2.0, 1e-12, "zeta");
    }
}

#[test]
fn lqr_general_system_residual_and_newton_agreement() {
    let a = mat(&[
        &[0.1, 1.0, 0.0, -0.3],
        &[-2.0, 0.3, 0.5, 0.0],
        &[0.0, 0.2, 0.4, 1.0],
        &[1.0, 0.0, -1.5, -0.2],
    ]);
    let b = mat(&[&[0.0, 1.0], &[1.0, 0.0], &[0.0, 0.5], &[0.3, 0.0]]);
    let q = mat(&[
        &[2.0, 0.1, 0.0, 0.0],
        &[0.1, 1.0, 0.0, 0.0],
        &[0.0, 0.0, 0.5, 0.0],
        &[0.0, 0.0, 0.0, 1.0],
    ]);
    let r = mat(&[&[1.0, 0.2], &[0.2, 0.5]]);
    let s = care(&a, &b, &q, &r).expect("care");
    assert!(s.residual < 1e-13, "residual {}", s.residual);
    assert!(s.spectrum.is_stable());
    let nk = care_newton_kleinman(&a, &b, &q, &r, &(&s.k * 2.0)).expect("NK from 2 K*");
    let diff = (&nk.p - &s.p).norm_l2() / s.p.norm_l2();
    assert!(diff < 1e-11, "sign vs Newton-Kleinman: {diff}");
    // The Lyapunov solver on its own.
    let ak = &a - &b * &s.k;
    let x = lyapunov(&ak, &q).expect("lyapunov");
    let res = ak.transpose() * &x + &x * &ak + &q;
    assert!(
        res.norm_l2() < 1e-12 * q.norm_l2(),
        "Lyapunov residual {}",
        res.norm_l2()
    );
}

#[test]
fn lqr_refuses_bad_problems() {
    // (A, B) not stabilizable: the unstable mode 1 is not reached.
    let a = mat(&[&[1.0, 0.0], &[0.0, -1.0]]);
    let b = mat(&[&[0.0], &[1.0]]);
    let q = Mat::<f64>::identity(2, 2);
    assert!(care(&a, &b, &q, &mat(&[&[1.0]])).is_err());
    assert!(
        care(&a, &mat(&[&[1.0], &[0.0]]), &q, &mat(&[&[-1.0]])).is_err(),
        "R not PD"
    );
    assert!(
        care(&a, &b, &mat(&[&[-1.0, 0.0], &[0.0, 1.0]]), &mat(&[&[1.0]])).is_err(),
        "Q indefinite"
    );
    assert!(
        care_newton_kleinman(
            &a,
            &mat(&[&[1.0], &[0.0]]),
            &q,
            &mat(&[&[1.0]]),
            &mat(&[&[0.0, 0.0]])
        )
        .is_err(),
        "K0 not stabilizing"
    );
    assert!(lyapunov(&a, &q).is_err(), "A not Hurwitz");
}

#[test]
fn lqr_on_the_paper_model_stabilizes_and_has_the_displacement_structure() {
    let model = Prop2::new(&paper_params(5)).expect("valid");
    let res = lqr(&model, &Weights::identity(5)).expect("lqr");
    let s = &res.solution;
    assert!(s.residual < 1e-12, "residual {}", s.residual);
    assert!(s.spectrum.is_stable());
    close(s.spectrum.max_real, -0.862600, 1e-5, "recorded LQR max Re");
    // Mirror symmetry forces the displacement structure; the printed structure is orthogonal to it.
    assert!(
        res.adopted_fit.fits,
        "residual {}",
        res.adopted_fit.residual
    );
    assert!(!res.printed_fit.fits);
    assert!(
        !res.adopted_fit.paper_structure,
        "vertical and horizontal gains differ for Q = I"
    );
    // The first link is fed back with the follow sign.
    assert!(res.adopted_fit.gains.k_q[0] > 0.0 && res.adopted_fit.gains.k_omega[0] > 0.0);
    close(res.adopted_fit.gains.k_x, 1.0, 1e-10, "k_x");
    close(
        res.adopted_fit.k_v_vertical,
        3f64.sqrt(),
        1e-10,
        "vertical k_v (M00 = 1)",
    );
    // Newton-Kleinman from the paper's gains (adopted form, stabilizing) reaches the same P.
    let k0 = gain_matrix(5, &Gains::paper_n5(), LinkFeedback::ADOPTED).expect("gain");
    let w = Weights::identity(5);
    let nk = care_newton_kleinman(&res.system.a, &res.system.b, &w.q, &w.r, &k0).expect("NK");
    let diff = (&nk.p - &s.p).norm_l2() / s.p.norm_l2();
    assert!(diff < 1e-10, "{diff}");
}

#[test]
fn structure_fit_recovers_the_scalars() {
    let g = Gains::paper_n5();
    for form in LinkFeedback::ALL {
        let k = gain_matrix(5, &g, form).expect("gain");
        let fit = fit_structure(&k, 5, form, STRUCTURE_TOL).expect("fit");
        assert!(fit.fits && fit.paper_structure, "{form:?}");
        for i in 0..5 {
            close(fit.gains.k_q[i], g.k_q[i], 1e-14, "k_q");
            close(fit.gains.k_omega[i], g.k_omega[i], 1e-14, "k_omega");
        }
    }
    let k = gain_matrix(5, &g, LinkFeedback::DisplacementFollow).expect("gain");
    let fit = fit_structure(&k, 5, LinkFeedback::DisplacementOppose, STRUCTURE_TOL).expect("fit");
    assert!(
        fit.fits && fit.gains.k_q[0] < 0.0,
        "opposite sign shows as negative gains"
    );
    assert!(
        !fit_structure(&k, 5, LinkFeedback::AsPrinted, STRUCTURE_TOL)
            .expect("fit")
            .fits
    );
}

#[test]
fn weights_from_json() {
    let n = 2;
    let w = Weights::from_json(
        &serde_json::json!({"q_x": 2, "q_v": 3, "q_q": [4, 5], "q_omega": 6, "r": 7}),
        n,
    )
    .expect("scalar form");
    let diag: Vec<f64> = (0..14).map(|i| w.q[(i, i)]).collect();
    assert_eq!(
        diag,
        vec![2., 2., 2., 4., 4., 5., 5., 3., 3., 3., 6., 6., 6., 6.]
    );
    assert_eq!(w.r[(2, 2)], 7.0);
    let e = Weights::from_json(
        &serde_json::json!({"lqr": {"Q_diag": [1, 1, 1], "R_diag": [1, 1, 1]}}),
        n,
    )
    .expect_err("len");
    assert_eq!(e.field, "lqr.Q_diag");
    let e = Weights::from_json(
        &serde_json::json!({"q_x": 1, "q_v": 1, "q_q": [1], "q_omega": 1, "r": 1}),
        n,
    )
    .expect_err("len");
    assert_eq!(e.field, "q_q");
    let e = Weights::from_json(
        &serde_json::json!({"q_x": -1, "q_v": 1, "q_q": 1, "q_omega": 1, "r": 1}),
        n,
    )
    .expect_err("negative");
    assert_eq!(e.field, "q[0]");
}
