//! Analytic special cases, the printed equations of Section II checked against the reference,
//! the energy forms (eqs. (TQ), (TL), (KE), (PE)), the variations of Appendix A and the
//! linearization of Section III (Proposition 2).

// Index loops mirror the sums of the printed equations.
#![allow(clippy::needless_range_loop)]

use crate::common;
use crate::common::{random_case, random_params, random_state, Rng, Shape};
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};
use quadcable_verify::case::ModelError;
use quadcable_verify::dense::{elwm_residual, elwm_system, InertiaValues};
use quadcable_verify::{dense, energy, newton_euler, Accel, Input, Params, State};

type Dynamics = fn(&Params, &State, &Input) -> Result<Accel, ModelError>;
/// Both formulations, with a tolerance factor: Newton-Euler gets accelerations as differences of
/// large rod forces, `(T_{i+1} q_{i+1} - T_i q_i) / m_i`, and loses up to `S_i / m_i` in relative
/// accuracy (about 1e3 for the small masses of long cables), the dense solve does not.
const BOTH: [(&str, Dynamics, f64); 2] = [
    ("dense", dense::forward_dynamics, 1.0),
    ("newton-euler", newton_euler::forward_dynamics, 100.0),
];

fn e3() -> Vector3<f64> {
    Vector3::z()
}

fn tail(p: &Params) -> Vec<f64> {
    InertiaValues::new(p).tail
}

/// Checks accelerations against expected values, scaled as in the agreement tests.
fn assert_accel(p: &Params, got: &Accel, want: &Accel, tol: f64, what: &str) {
    let g = p.g;
    let cable: f64 = p.mi.iter().sum();
    let e = (got.xdd - want.xdd).norm() / want.xdd.norm().max(g);
    assert!(e < tol, "{what}: xdd {:?} vs {:?}", got.xdd, want.xdd);
    for i in 0..p.links() {
        let s = want.qdd[i].norm().max(g / p.li[i]);
        assert!(
            (got.qdd[i] - want.qdd[i]).norm() < tol * s,
            "{what}: qdd[{i}] {:?} vs {:?}",
            got.qdd[i],
            want.qdd[i]
        );
        let s = want.omega_dot[i].norm().max(g / p.li[i]);
        assert!(
            (got.omega_dot[i] - want.omega_dot[i]).norm() < tol * s,
            "{what}: omega_dot[{i}] {:?} vs {:?}",
            got.omega_dot[i],
            want.omega_dot[i]
        );
        let s = want.tension[i].abs().max(g * cable);
        assert!(
            (got.tension[i] - want.tension[i]).abs() < tol * s,
            "{what}: tension[{i}] {} vs {}",
            got.tension[i],
            want.tension[i]
        );
    }
}

fn zero_links(n: usize) -> Vec<Vector3<f64>> {
    vec![Vector3::zeros(); n]
}

// ------------------------------------------------------------------------------------------
// Analytic special cases
// ------------------------------------------------------------------------------------------

/// Hanging equilibrium, `f = M00 g`, `R = I`, `q_i = e3`: zero accelerations and
/// `T_i = g sum_{a>=i} m_a`.
#[test]
fn hanging_equilibrium() {
    let mut rng = Rng::new(1);
    for n in (1..=12).chain([64]) {
        let p = random_params(&mut rng, n);
        let (s, u) = common::hanging(&p);
        let want = Accel {
            xdd: Vector3::zeros(),
            omega_dot_body: Vector3::zeros(),
            omega_dot: zero_links(n),
            qdd: zero_links(n),
            tension: tail(&p).iter().map(|t| p.g * t).collect(),
        };
        for (name, f, k) in BOTH {
            let a = f(&p, &s, &u).expect("dynamics failed");
            assert_accel(&p, &a, &want, k * 1e-13, &format!("{name}, n = {n}"));
            assert_eq!(a.omega_dot_body, Vector3::zeros());
        }
    }
}

/// Straight cable along the thrust axis, `q_i = R e3`, no link rates, any `f` and `R`: the
/// whole system accelerates as one body, `xdd = g e3 - (f/M00) R e3`, `T_i = (f/M00) S_i`.
/// (Generalises the hanging equilibrium to tilted, accelerating flight.)
#[test]
fn aligned_cable_accelerates_rigidly() {
    let mut rng = Rng::new(2);
    for n in [1, 2, 5, 12, 40] {
        let p = random_params(&mut rng, n);
        let mut s = random_state(&mut rng, n, Shape::Generic, 0.0);
        let u = common::random_input(&mut rng, &p);
        let b3 = s.r * e3();
        s.q = vec![b3; n];
        s.omega = zero_links(n);
        let m00 = InertiaValues::new(&p).m00;
        let want = Accel {
            xdd: p.g * e3() - (u.f / m00) * b3,
            omega_dot_body: Vector3::zeros(),
            omega_dot: zero_links(n),
            qdd: zero_links(n),
            tension: tail(&p).iter().map(|t| u.f / m00 * t).collect(),
        };
        for (name, f, k) in BOTH {
            let a = f(&p, &s, &u).expect("dynamics failed");
            assert_accel(&p, &a, &want, k * 1e-12, &format!("{name}, n = {n}"));
        }
    }
}

/// Free fall from rest (`f = 0`, `omega_i = 0`, any configuration): every mass falls with `g e3`
/// and every tension vanishes; in particular a single link in free fall has zero tension.
#[test]
fn free_fall_from_rest_has_zero_tension() {
    let mut rng = Rng::new(3);
    for n in [1, 1, 1, 2, 3, 7, 12] {
        let p = random_params(&mut rng, n);
        let mut s = random_state(&mut rng, n, Shape::Mixed, 0.0);
        s.omega = zero_links(n);
        let u = Input {
            f: 0.0,
            m: Vector3::zeros(),
        };
        let want = Accel {
            xdd: p.g * e3(),
            omega_dot_body: Vector3::zeros(),
            omega_dot: zero_links(n),
            qdd: zero_links(n),
            tension: vec![0.0; n],
        };
        for (name, f, k) in BOTH {
            let a = f(&p, &s, &u).expect("dynamics failed");
            assert_accel(&p, &a, &want, k * 1e-13, &format!("{name}, n = {n}"));
        }
    }
}

/// A single spinning link in free fall (`f = 0`, `omega ⊥ q`): uniform rotation about the
/// centre of mass, `omega_dot = 0`, `qdd = -|omega|^2 q`, centripetal tension
/// `T = m m_1 / (m + m_1) l |omega|^2`, `xdd = g e3 + (T/m) q`.
#[test]
fn single_link_spin_in_free_fall() {
    let mut rng = Rng::new(4);
    for _ in 0..20 {
        let p = random_params(&mut rng, 1);
        let s = random_state(&mut rng, 1, Shape::Generic, 30.0);
        let u = Input {
            f: 0.0,
            m: Vector3::zeros(),
        };
        let (q, w2) = (s.q[0], s.omega[0].norm_squared());
        let t = p.m * p.mi[0] / (p.m + p.mi[0]) * p.li[0] * w2;
        let want = Accel {
            xdd: p.g * e3() + (t / p.m) * q,
            omega_dot_body: Vector3::zeros(),
            omega_dot: zero_links(1),
            qdd: vec![-w2 * q],
            tension: vec![t],
        };
        for (name, f, k) in BOTH {
            let a = f(&p, &s, &u).expect("dynamics failed");
            assert_accel(&p, &a, &want, k * 1e-13, name);
        }
    }
}

/// A straight cable spinning rigidly in free fall (`q_i = q`, `omega_i = omega ⊥ q`, `f = 0`):
/// every mass circles the centre of mass, so `omega_dot_i = 0`, `qdd_i = -|omega|^2 q` and
/// `T_i = |omega|^2 sum_{a>=i} m_a (d_a - d_c)`, with `d_a` the distance of `m_a` from the
/// quadrotor along `q` and `d_c` that of the centre of mass.
#[test]
fn straight_cable_rigid_spin() {
    let mut rng = Rng::new(5);
    for n in [2, 3, 6, 12, 30] {
        let p = random_params(&mut rng, n);
        let mut s = random_state(&mut rng, n, Shape::Generic, 0.0);
        let q = rng.unit();
        let rate = rng.range(1.0, 20.0);
        let w = rng.perpendicular(&q, rate);
        s.q = vec![q; n];
        s.omega = vec![w; n];
        let u = Input {
            f: 0.0,
            m: Vector3::zeros(),
        };
        let d: Vec<f64> =
            p.li.iter()
                .scan(0.0, |acc, l| {
                    *acc += l;
                    Some(*acc)
                })
                .collect();
        let m00 = InertiaValues::new(&p).m00;
        let dc = p.mi.iter().zip(&d).map(|(m, d)| m * d).sum::<f64>() / m00;
        let w2 = w.norm_squared();
        let tension: Vec<f64> = (0..n)
            .map(|i| w2 * (i..n).map(|a| p.mi[a] * (d[a] - dc)).sum::<f64>())
            .collect();
        let want = Accel {
            xdd: p.g * e3() + (tension[0] / p.m) * q,
            omega_dot_body: Vector3::zeros(),
            omega_dot: zero_links(n),
            qdd: vec![-w2 * q; n],
            tension,
        };
        for (name, f, k) in BOTH {
            let a = f(&p, &s, &u).expect("dynamics failed");
            assert_accel(&p, &a, &want, k * 1e-12, &format!("{name}, n = {n}"));
        }
    }
}

/// Eq. (Wdot): torque-free spin about a principal axis has `Omega_dot = 0`; in general
/// `J Omega_dot + Omega x J Omega = M`.
#[test]
fn attitude_dynamics() {
    let mut rng = Rng::new(6);
    for _ in 0..50 {
        let (p, mut s, u) = random_case(&mut rng, 2, Shape::Generic, 10.0);
        for (name, f, _) in BOTH {
            let a = f(&p, &s, &u).expect("dynamics failed");
            let w = s.omega_body;
            let res = p.j * a.omega_dot_body + w.cross(&(p.j * w)) - u.m;
            let scale = u.m.norm() + w.cross(&(p.j * w)).norm();
            assert!(res.norm() < 1e-13 * scale, "{name}: {res:?}");
        }
        let eig = nalgebra::SymmetricEigen::new(p.j);
        let axis = eig.eigenvectors.column(rng.below(3)).into_owned();
        s.omega_body = axis * rng.range(-20.0, 20.0);
        let free = Input {
            f: u.f,
            m: Vector3::zeros(),
        };
        for (name, f, _) in BOTH {
            let a = f(&p, &s, &free).expect("dynamics failed");
            assert!(
                a.omega_dot_body.norm() < 1e-12 * s.omega_body.norm_squared(),
                "{name}: {:?}",
                a.omega_dot_body
            );
        }
    }
}

// ------------------------------------------------------------------------------------------
// The printed equations, checked on the dense reference
// ------------------------------------------------------------------------------------------

/// The dense solution (from eq. (ELwm)) satisfies the other printed forms: eq. (xddot),
/// eq. (qddot) (the rows of eq. (ELm)) and eq. (qddot0); its tensions satisfy Newton's law on
/// every body in full (the recursion only used the components along `q_i`).
#[test]
fn printed_forms_and_newton_residuals() {
    let mut rng = Rng::new(7);
    let mut worst = [0.0_f64; 4];
    for _ in 0..200 {
        let n = 1 + rng.below(10);
        let (p, s, u) = random_case(&mut rng, n, Shape::Mixed, 30.0);
        let a = dense::forward_dynamics(&p, &s, &u).expect("dense failed");
        let iv = InertiaValues::new(&p);
        let hat = |v: &Vector3<f64>| v.cross_matrix();
        let qdot: Vec<Vector3<f64>> = energy::q_dots(&s);

        // eq. (xddot)
        let mut lhs = iv.m00 * a.xdd;
        let mut scale = iv.m00 * a.xdd.norm() + u.f + iv.m00 * p.g;
        for i in 0..n {
            lhs += iv.m0(i) * a.qdd[i];
            scale = scale.max(iv.m0(i) * a.qdd[i].norm());
        }
        let r = lhs - (-u.f * s.r * e3() + iv.m00 * p.g * e3());
        worst[0] = worst[0].max(r.norm() / scale);

        for i in 0..n {
            let h2 = hat(&s.q[i]) * hat(&s.q[i]);
            let c = iv.tail[i] * p.g * iv.l[i];
            // eq. (qddot): M_ii qdd_i - hat(q_i)^2 (M_i0 xdd + sum_{j!=i} M_ij qdd_j)
            //   = -M_ii |qdot_i|^2 q_i - c_i hat(q_i)^2 e3
            let mut inner = iv.m0(i) * a.xdd;
            let mut sc = iv.m0(i) * a.xdd.norm() + iv.mij(i, i) * a.qdd[i].norm() + c;
            for j in 0..n {
                if j != i {
                    inner += iv.mij(i, j) * a.qdd[j];
                    sc = sc.max(iv.mij(i, j) * a.qdd[j].norm());
                }
            }
            let r = iv.mij(i, i) * a.qdd[i] - h2 * inner
                + iv.mij(i, i) * qdot[i].norm_squared() * s.q[i]
                + c * (h2 * e3());
            worst[1] = worst[1].max(r.norm() / sc);
            // eq. (qddot0): -hat(q_i)^2 (M_i0 xdd + sum_j M_ij qdd_j) + c_i hat(q_i)^2 e3 = 0
            let full = inner + iv.mij(i, i) * a.qdd[i];
            let r0 = -h2 * full + c * (h2 * e3());
            worst[2] = worst[2].max(r0.norm() / sc);
        }

        // Newton on every body with the dense tensions.
        let acc: Vec<Vector3<f64>> = std::iter::once(a.xdd)
            .chain((0..n).scan(a.xdd, |x, i| {
                *x += p.li[i] * a.qdd[i];
                Some(*x)
            }))
            .collect();
        let t = &a.tension;
        let f0 = -u.f * s.r * e3() + p.m * p.g * e3() + t[0] * s.q[0];
        let cable: f64 = p.mi.iter().sum();
        let fscale = u.f + p.m * p.g + t[0].abs() + p.g * cable;
        worst[3] = worst[3].max((p.m * acc[0] - f0).norm() / (fscale + p.m * acc[0].norm()));
        for i in 0..n {
            let outer = if i + 1 < n {
                t[i + 1] * s.q[i + 1]
            } else {
                Vector3::zeros()
            };
            let fi = p.mi[i] * p.g * e3() - t[i] * s.q[i] + outer;
            let sc = p.mi[i] * acc[i + 1].norm() + t[i].abs() + outer.norm() + p.g * cable;
            worst[3] = worst[3].max((p.mi[i] * acc[i + 1] - fi).norm() / sc);
        }
    }
    eprintln!(
        "relative residuals: (xddot) {:e}, (qddot)/(ELm) {:e}, (qddot0) {:e}, Newton {:e}",
        worst[0], worst[1], worst[2], worst[3]
    );
    assert!(worst.iter().all(|&w| w < 1e-12), "{worst:?}");
}

/// The assembled matrix of eq. (ELwm) and the term-by-term residual agree: `b - A z` computed
/// from [`elwm_system`] equals [`elwm_residual`] for random `z` on the manifold.
#[test]
fn assembled_matrix_matches_residual() {
    let mut rng = Rng::new(8);
    for _ in 0..50 {
        let n = 1 + rng.below(8);
        let (p, s, u) = random_case(&mut rng, n, Shape::Generic, 30.0);
        let (a, b) = elwm_system(&p, &s, &u);
        let dim = 3 + 3 * n;
        let z: Vec<f64> = (0..dim).map(|_| rng.range(-100.0, 100.0)).collect();
        let r64 = elwm_residual::<f64>(&p, &s, &u, &z);
        let rdd = elwm_residual::<dense::DoubleDouble>(&p, &s, &u, &z);
        let mut scale = 0.0_f64;
        for r in 0..dim {
            let mut az = 0.0;
            for c in 0..dim {
                az += a[(r, c)] * z[c];
                scale = scale.max((a[(r, c)] * z[c]).abs());
            }
            scale = scale.max(b[r].abs());
            let direct = b[r] - az;
            assert!((direct - r64[r]).abs() < 1e-12 * scale, "row {r}");
            assert!((direct - rdd[r]).abs() < 1e-12 * scale, "row {r}");
        }
    }
}

// ------------------------------------------------------------------------------------------
// Energies (Section II-A)
// ------------------------------------------------------------------------------------------

/// Eq. (KE) equals the plain sum (TQ) + first line of (TL); the second line of (TL) holds with
/// `||xdot||^2` (printed: `||xdot||`, a typo); eq. (PE) second line equals its first line.
#[test]
fn energy_forms_agree() {
    let mut rng = Rng::new(9);
    for _ in 0..100 {
        let n = 1 + rng.below(12);
        let p = random_params(&mut rng, n);
        let mut s = random_state(&mut rng, n, Shape::Mixed, 30.0);
        s.v = s.v.normalize() * 2.0; // |xdot| = 2 tells ||xdot|| from ||xdot||^2
        let t1 = energy::kinetic_energy(&p, &s);
        let t2 = energy::kinetic_energy_point_masses(&p, &s);
        assert!((t1 - t2).abs() < 1e-12 * t2, "KE {t1} vs {t2}");

        // Second line of (TL), with the square.
        let qd = energy::q_dots(&s);
        let cable: f64 = p.mi.iter().sum();
        let mut tl = 0.5 * cable * s.v.norm_squared();
        let mut tl_printed = 0.5 * cable * s.v.norm();
        let mut cross = 0.0;
        for i in 0..n {
            let sa: f64 = p.mi[i..].iter().sum();
            cross += s.v.dot(&(sa * p.li[i] * qd[i]));
        }
        let mut rel = 0.0;
        for i in 0..n {
            let mut sum = Vector3::zeros();
            for a in 0..=i {
                sum += p.li[a] * qd[a];
            }
            rel += 0.5 * p.mi[i] * sum.norm_squared();
        }
        tl += cross + rel;
        tl_printed += cross + rel;
        let tl_direct =
            t2 - 0.5 * p.m * s.v.norm_squared() - 0.5 * s.omega_body.dot(&(p.j * s.omega_body));
        assert!(
            (tl - tl_direct).abs() < 1e-12 * t2,
            "TL {tl} vs {tl_direct}"
        );
        assert!(
            (tl_printed - tl_direct).abs() > 0.1 * cable,
            "printed TL should differ"
        );

        let v1 = energy::potential_energy(&p, &s);
        let v2 = energy::potential_energy_point_masses(&p, &s);
        let vscale: f64 = energy::positions(&p, &s)
            .iter()
            .map(|x| x[2].abs())
            .fold(0.0, f64::max)
            * (p.m + cable)
            * p.g;
        assert!((v1 - v2).abs() < 1e-13 * vscale, "PE {v1} vs {v2}");

        // Momentum: M00 v + sum M0i qdot_i = m v + sum m_i v_i.
        let pm = energy::linear_momentum(&p, &s);
        let vel = energy::velocities(&p, &s);
        let direct = p.m * vel[0]
            + p.mi
                .iter()
                .zip(&vel[1..])
                .fold(Vector3::zeros(), |acc, (m, v)| acc + *m * v);
        assert!((pm - direct).norm() < 1e-12 * (1.0 + direct.norm()));
        // Payload position.
        let xn = s.x + (0..n).fold(Vector3::zeros(), |acc, i| acc + p.li[i] * s.q[i]);
        assert!((energy::payload_position(&p, &s) - xn).norm() < 1e-12 * (1.0 + xn.norm()));
    }
}

// ------------------------------------------------------------------------------------------
// Appendix A: variations
// ------------------------------------------------------------------------------------------

fn exp(v: &Vector3<f64>) -> Matrix3<f64> {
    Rotation3::new(*v).into_inner()
}

/// `delta qdot_i = xi_dot x q_i + xi_i x qdot_i` (printed: `xi_i x q_i`, a typo), by mixed
/// central differences of `q(t, eps) = exp(eps hat(xi(t))) q(t)`.
#[test]
fn variation_of_qdot() {
    let mut rng = Rng::new(10);
    for _ in 0..20 {
        let q0 = rng.unit();
        let rate = rng.range(1.0, 5.0);
        let w = rng.perpendicular(&q0, rate);
        let (xi0, xi1) = (rng.vector(1.0), rng.vector(1.0));
        let q = |t: f64, e: f64| exp(&((xi0 + t * xi1) * e)) * (exp(&(w * t)) * q0);
        let (h, e) = (1e-4, 1e-4);
        let mixed = (q(h, e) - q(-h, e) - q(h, -e) + q(-h, -e)) / (4.0 * h * e);
        let qdot = w.cross(&q0);
        let correct = xi1.cross(&q0) + xi0.cross(&qdot);
        let printed = xi1.cross(&q0) + xi0.cross(&q0);
        assert!((mixed - correct).norm() < 1e-6 * (1.0 + correct.norm()));
        assert!((mixed - printed).norm() > 1e-3);
    }
}

/// `delta R = d/deps R exp(eps hat(eta)) = R hat(eta)` (printed `exp R(eps hat eta)`) and
/// `delta Omega = eta_dot + Omega x eta`, by central differences.
#[test]
fn variation_of_rotation_and_omega() {
    let mut rng = Rng::new(11);
    for _ in 0..20 {
        let r0 = rng.rotation();
        let w0 = rng.vector(3.0);
        let (eta0, eta1) = (rng.vector(1.0), rng.vector(1.0));
        let rot = |t: f64, e: f64| r0 * exp(&(w0 * t)) * exp(&((eta0 + t * eta1) * e));
        let h = 1e-5;
        let dr = (rot(0.0, h) - rot(0.0, -h)) / (2.0 * h);
        assert!((dr - r0 * eta0.cross_matrix()).norm() < 1e-8);
        let omega = |e: f64| {
            let rdot = (rot(h, e) - rot(-h, e)) / (2.0 * h);
            let m = rot(0.0, e).transpose() * rdot;
            Vector3::new(m[(2, 1)], m[(0, 2)], m[(1, 0)])
        };
        let d_omega = (omega(1e-4) - omega(-1e-4)) / 2e-4;
        let want = eta1 + w0.cross(&eta0);
        assert!(
            (d_omega - want).norm() < 1e-5 * (1.0 + want.norm()),
            "{d_omega:?} vs {want:?}"
        );
    }
}

// ------------------------------------------------------------------------------------------
// Section III: the linearization (Proposition 2) of the simplified model
// ------------------------------------------------------------------------------------------

/// The simplified model replaces `-f R e3` by `u`; with the reference model, `u` is realised by
/// `f = |u|`, `R e3 = -u/|u|`. Returns `(xdd, C^T omega_dot_i)` at the state given by
/// `(delta x, C^T xi_i, delta xdot, C^T delta omega_i)` and input `u = -M00 g e3 + delta u`.
fn simplified(p: &Params, x: &DVector<f64>, du: &Vector3<f64>, eq_sign: f64) -> DVector<f64> {
    let n = p.links();
    let m00 = InertiaValues::new(p).m00;
    let c = |k: usize| Vector3::new(x[k], x[k + 1], 0.0); // C [a; b]
    let q: Vec<Vector3<f64>> = (0..n).map(|i| exp(&c(3 + 2 * i)) * e3()).collect();
    let off = 6 + 2 * n;
    let omega: Vec<Vector3<f64>> = (0..n)
        .map(|i| {
            let w = c(off + 2 * i);
            w - q[i] * q[i].dot(&w)
        })
        .collect();
    let u = eq_sign * m00 * p.g * e3() + du;
    let b3 = -u / u.norm();
    // R with R e3 = b3 to full accuracy (atan2, not acos, for the small angles used here).
    let axis = e3().cross(&b3);
    let angle = axis.norm().atan2(e3().dot(&b3));
    let r = if axis.norm() > 0.0 {
        exp(&(axis.normalize() * angle))
    } else if b3[2] > 0.0 {
        Matrix3::identity()
    } else {
        exp(&(Vector3::x() * std::f64::consts::PI))
    };
    let s = State {
        x: Vector3::new(x[0], x[1], x[2]),
        v: Vector3::new(x[3 + 2 * n], x[4 + 2 * n], x[5 + 2 * n]),
        r,
        omega_body: Vector3::zeros(),
        q,
        omega,
    };
    let inp = Input {
        f: u.norm(),
        m: Vector3::zeros(),
    };
    let a = dense::forward_dynamics(p, &s, &inp).expect("dense failed");
    let mut out = DVector::zeros(3 + 2 * n);
    out.fixed_rows_mut::<3>(0).copy_from(&a.xdd);
    for i in 0..n {
        out[3 + 2 * i] = a.omega_dot[i][0];
        out[4 + 2 * i] = a.omega_dot[i][1];
    }
    out
}

/// Prop. 2: `M xdd + G x = B delta u` with the printed `M_xx, M_xq = [-M0i hat(e3) C], M_qx =
/// M_xq^T, M_qq = [M_ij I_2], G_qq = diag(sum_{a>=i} m_a g l_i I_2)`, about the hanging equilibrium
/// with `delta u = u + M00 g e3` (printed `u - M00 g e3`, a sign typo: the equilibrium thrust
/// is `u = -M00 g e3` because `e3` points down). Checked against central differences of the
/// reference; velocity terms are absent (no linear damping).
#[test]
fn linearization_proposition_2() {
    let mut rng = Rng::new(12);
    for n in [1, 2, 3, 5] {
        let p = random_params(&mut rng, n);
        let iv = InertiaValues::new(&p);
        let dim = 3 + 2 * n;
        // Printed matrices.
        let mut m = DMatrix::<f64>::zeros(dim, dim);
        let mut g = DMatrix::<f64>::zeros(dim, dim);
        let e3c = nalgebra::Matrix3x2::new(0.0, -1.0, 1.0, 0.0, 0.0, 0.0); // hat(e3) C
        for k in 0..3 {
            m[(k, k)] = iv.m00;
        }
        for i in 0..n {
            let blk = -iv.m0(i) * e3c;
            m.view_mut((0, 3 + 2 * i), (3, 2)).copy_from(&blk);
            m.view_mut((3 + 2 * i, 0), (2, 3))
                .copy_from(&blk.transpose());
            for j in 0..n {
                for k in 0..2 {
                    m[(3 + 2 * i + k, 3 + 2 * j + k)] = iv.mij(i, j);
                }
            }
            for k in 0..2 {
                g[(3 + 2 * i + k, 3 + 2 * i + k)] = iv.tail[i] * p.g * iv.l[i];
            }
        }
        let minv = m.clone().try_inverse().expect("M singular");
        let want_x = -&minv * &g;
        let want_u = minv.columns(0, 3).into_owned();

        // Central differences of the reference about the equilibrium.
        let nx = 6 + 4 * n;
        let x0 = DVector::<f64>::zeros(nx);
        let zero = Vector3::zeros();
        let h = 1e-6;
        let mut jac_x = DMatrix::<f64>::zeros(dim, nx);
        for k in 0..nx {
            let mut xp = x0.clone();
            let mut xm = x0.clone();
            xp[k] += h;
            xm[k] -= h;
            let d =
                (simplified(&p, &xp, &zero, -1.0) - simplified(&p, &xm, &zero, -1.0)) / (2.0 * h);
            jac_x.set_column(k, &d);
        }
        let hu = 1e-6 * iv.m00 * p.g;
        let mut jac_u = DMatrix::<f64>::zeros(dim, 3);
        for k in 0..3 {
            let mut du = Vector3::zeros();
            du[k] = hu;
            let d =
                (simplified(&p, &x0, &du, -1.0) - simplified(&p, &x0, &(-du), -1.0)) / (2.0 * hu);
            jac_u.set_column(k, &d);
        }
        let scale_x = want_x.amax().max(1.0);
        let err_x = (jac_x.columns(0, dim) - &want_x).amax() / scale_x;
        let err_v = jac_x.columns(dim, nx - dim).amax() / scale_x;
        let err_u = (&jac_u - &want_u).amax() / want_u.amax();
        eprintln!("n = {n}: Prop. 2 position {err_x:e}, velocity {err_v:e}, input {err_u:e}");
        assert!(err_x < 1e-8 && err_v < 1e-8 && err_u < 1e-8);

        // With the printed delta u = u - M00 g e3, delta u = 0 is not an equilibrium.
        let printed = simplified(&p, &x0, &zero, 1.0);
        assert!((printed.fixed_rows::<3>(0) - 2.0 * p.g * e3()).norm() < 1e-12 * p.g);
    }
}
