//! The tests of `flat` (`verify/src/flat.rs`), through its public API.

use nalgebra::{Matrix3, Vector3};
use quadcable_params::ParamsFault;
use quadcable_verify::chart::vee;
use quadcable_verify::flat::*;
use quadcable_verify::model::Params;

/// Raw derivatives `0..=order` of a 3-vector.
type Jet = Vec<Vector3<f64>>;
use quadcable_verify::linear::prop2::paper_params;

/// `c + a sin(w t + phi)` per axis, derivatives 0..=order.
fn lissajous(t: f64, order: usize) -> Jet {
    let (c, a, w, phi): (Vector3<f64>, Vector3<f64>, Vector3<f64>, Vector3<f64>) = (
        Vector3::new(0.3, -0.2, 1.0),
        Vector3::new(0.8, 0.5, 0.2),
        Vector3::new(0.9, 1.3, 0.7),
        Vector3::new(0.1, 0.7, -0.4),
    );
    (0..=order)
        .map(|k| {
            let v = Vector3::from_fn(|i, _| {
                a[i] * w[i].powi(k as i32)
                    * (w[i] * t + phi[i] + k as f64 * std::f64::consts::FRAC_PI_2).sin()
            });
            if k == 0 {
                c + v
            } else {
                v
            }
        })
        .collect()
}

/// `b1d = [cos(psi), sin(psi), 0]`, `psi = 0.3 + 0.5 t`.
fn heading(t: f64) -> [Vector3<f64>; 3] {
    let (psi, r) = (0.3 + 0.5 * t, 0.5);
    [
        Vector3::new(psi.cos(), psi.sin(), 0.0),
        r * Vector3::new(-psi.sin(), psi.cos(), 0.0),
        -r * r * Vector3::new(psi.cos(), psi.sin(), 0.0),
    ]
}

fn at(p: &Params, t: f64) -> Flat {
    flat_map(p, &lissajous(t, flat_order(p.links())), &heading(t)).expect("flat")
}

#[test]
fn hover_gives_the_equilibrium() {
    for n in [1, 3, 5] {
        let p = paper_params(n);
        let mut jet = vec![Vector3::zeros(); flat_order(n) + 1];
        jet[0] = Vector3::new(1.0, 2.0, 3.0);
        let b1d = [Vector3::x(), Vector3::zeros(), Vector3::zeros()];
        let flat = flat_map(&p, &jet, &b1d).expect("hover");
        let m00 = p.m + p.mi.iter().sum::<f64>();
        assert!((flat.input.f - m00 * p.g).abs() < 1e-12 * m00 * p.g);
        assert!(flat.input.m.norm() < 1e-15);
        assert!((flat.state.r - Matrix3::identity()).norm() < 1e-15);
        for i in 0..n {
            assert!((flat.state.q[i] - Vector3::z()).norm() < 1e-15);
            let tail: f64 = p.mi[i..].iter().sum();
            assert!((flat.tension[i] - tail * p.g).abs() < 1e-12 * tail * p.g);
        }
        let below: f64 = p.li.iter().sum();
        assert!((flat.state.x - (jet[0] - below * Vector3::z())).norm() < 1e-14);
        assert_eq!(
            flat.reference,
            hover_reference(&p, &flat.state.x, &Vector3::x())
        );
    }
}

#[test]
fn the_flat_state_obeys_the_equations_of_motion() {
    for n in [1, 2, 5] {
        let p = paper_params(n);
        for t in [0.0, 0.7, 2.1] {
            let flat = at(&p, t);
            let acc = quadcable_verify::dense::forward_dynamics(&p, &flat.state, &flat.input)
                .expect("dense");
            assert!(
                (acc.xdd - flat.reference.x[2]).norm() < 1e-11 * p.g,
                "n {n} t {t}"
            );
            assert!((acc.omega_dot_body - flat.omega_dot).norm() < 1e-10);
            let mut payload = acc.xdd;
            for i in 0..n {
                assert!((acc.qdd[i] - flat.reference.q[i][2]).norm() * p.li[i] < 1e-11 * p.g);
                assert!((acc.tension[i] - flat.tension[i]).abs() < 1e-10 * p.g);
                payload += p.li[i] * acc.qdd[i];
            }
            let jet = lissajous(t, 2);
            assert!((payload - jet[2]).norm() < 1e-11 * p.g);
        }
    }
}

#[test]
fn the_flat_state_is_the_derivative_of_itself() {
    let p = paper_params(3);
    let (t, h) = (0.4, 1e-3);
    // Fourth-order central differences in time.
    let d = |f: &dyn Fn(&Flat) -> Vec<f64>| -> Vec<f64> {
        let v: Vec<Vec<f64>> = [-2.0, -1.0, 1.0, 2.0]
            .iter()
            .map(|k| f(&at(&p, t + k * h)))
            .collect();
        (0..v[0].len())
            .map(|i| (v[0][i] - 8.0 * v[1][i] + 8.0 * v[2][i] - v[3][i]) / (12.0 * h))
            .collect()
    };
    let flat = at(&p, t);
    let xd = d(&|f| f.state.x.as_slice().to_vec());
    assert!((Vector3::from_column_slice(&xd) - flat.state.v).norm() < 1e-9);
    let rd = Matrix3::from_column_slice(&d(&|f| f.state.r.as_slice().to_vec()));
    assert!((vee(&(flat.state.r.transpose() * rd)) - flat.state.omega_body).norm() < 1e-9);
    let wd = d(&|f| f.state.omega_body.as_slice().to_vec());
    assert!((Vector3::from_column_slice(&wd) - flat.omega_dot).norm() < 1e-8);
    for i in 0..3 {
        let qd = Vector3::from_column_slice(&d(&|f| f.state.q[i].as_slice().to_vec()));
        assert!((flat.state.q[i].cross(&qd) - flat.state.omega[i]).norm() < 1e-9);
        assert!((qd - flat.reference.q[i][1]).norm() < 1e-9);
    }
    let ad = Vector3::from_column_slice(&d(&|f| f.reference.a[0].as_slice().to_vec()));
    assert!((ad - flat.reference.a[1]).norm() < 1e-8);
}

#[test]
fn degeneracies_in_the_generated_order() {
    let p = paper_params(3);
    let b1d = [Vector3::x(), Vector3::zeros(), Vector3::zeros()];
    // Free fall of the payload: every link slack; the outermost is reported.
    let mut jet = vec![Vector3::zeros(); flat_order(3) + 1];
    jet[2] = p.g * Vector3::z();
    let e = flat_map(&p, &jet, &b1d).unwrap_err();
    assert!(matches!(e, SliceError::Slack { link: 2, .. }), "{e}");
    assert_eq!(e.status(), Some(5.0));
    // A vertical heading.
    let mut jet = vec![Vector3::zeros(); flat_order(3) + 1];
    jet[0] = Vector3::new(0.0, 0.0, 1.0);
    let up = [Vector3::z(), Vector3::zeros(), Vector3::zeros()];
    let e = flat_map(&p, &jet, &up).unwrap_err();
    assert!(matches!(e, SliceError::HeadingDegenerate(_)), "{e}");
    let flat = flat_map_slices(
        &p,
        &jet.iter()
            .flat_map(|v| v.iter().copied())
            .collect::<Vec<_>>(),
        &[0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    )
    .expect("a status");
    assert_eq!(flat.len(), flat_map_len(3));
    assert_eq!(flat[0], 2.0);
    // Unusable inputs.
    assert!(matches!(
        flat_map(&p, &jet[..5], &b1d),
        Err(SliceError::PayloadOrder {
            expected: 11,
            got: 5,
            ..
        })
    ));
    let mut bad = jet.clone();
    bad[4].x = f64::NAN;
    assert_eq!(
        flat_map(&p, &bad, &b1d),
        Err(SliceError::NonFinite {
            what: "payload",
            order: 4
        })
    );
    let mut q = p.clone();
    q.mi[1] = 0.0;
    assert_eq!(
        flat_map(&q, &jet, &b1d),
        Err(SliceError::Params(ParamsFault::LinkMass(1)))
    );
}

#[test]
fn the_layout_has_the_generated_length_and_offsets() {
    let p = paper_params(2);
    let flat = at(&p, 0.3);
    let out = layout(&flat);
    assert_eq!(out.len(), flat_map_len(2));
    assert_eq!(out[offsets::thrust(2)], flat.input.f);
    assert_eq!(out[offsets::tension(2) + 1], flat.tension[1]);
    assert_eq!(out[offsets::omega_dot(2)], flat.omega_dot.x);
    assert_eq!(out[offsets::reference(2)], flat.reference.x[0].x);
    assert_eq!(out.len() - offsets::reference(2), reference_len(2));
}
