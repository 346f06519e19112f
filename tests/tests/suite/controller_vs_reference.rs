//! The generated controller against the independent reference controller of `verify::control`
//! (printed formulas, feed-forward by numerical differentiation along the reference flow).

use nalgebra::Vector3;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use quadcable_generated::{control_slice, AVAILABLE_LINKS, CONTROL_LEN};
use quadcable_verify::case::{slice_params, slice_state};
use quadcable_verify::control::{control, flat_gains};
use quadcable_verify::linear::{AttitudeGains, Gains, LinkFeedback};
use quadcable_verify::strategies;

fn gains_for(n: usize) -> Gains {
    let mut g = Gains::paper_n5();
    g.k_q.resize(n, 0.05);
    g.k_omega.resize(n, 0.02);
    g
}

#[test]
fn generated_controller_matches_the_reference() {
    for &n in AVAILABLE_LINKS {
        let mut runner = TestRunner::new(Config {
            cases: 24,
            failure_persistence: None,
            ..Config::default()
        });
        // Moderate states: the flight envelope where the controller is used.
        let strategy =
            (strategies::params_n(n), strategies::state(n)).prop_map(move |(p, mut s)| {
                s.x *= 0.1;
                s.v *= 0.1;
                s.omega_body *= 0.1;
                for w in &mut s.omega {
                    *w *= 0.05;
                }
                (p, s)
            });
        let result = runner.run(&strategy, |(p, s)| {
            let gains = gains_for(n);
            let (x_d, b1d) = (Vector3::new(0.1, -0.2, 0.3), Vector3::x());
            let att = AttitudeGains::paper();
            let form = LinkFeedback::DisplacementFollow;
            let reference = match control(&p, &gains, &att, &x_d, &b1d, &s, form) {
                Ok(c) => c,
                Err(e) => return Err(TestCaseError::reject(e.to_string())),
            };
            let mut out = [0.0; CONTROL_LEN];
            let target = [x_d.x, x_d.y, x_d.z, b1d.x, b1d.y, b1d.z];
            control_slice(
                n,
                &slice_params(&p),
                &slice_state(&s),
                &flat_gains(&gains, &att),
                &target,
                &mut out,
            )
            .map_err(|e| TestCaseError::fail(format!("{e:?}")))?;
            let close = |what: &str, g: f64, r: f64, scale: f64, tol: f64| {
                prop_assert!(
                    (g - r).abs() <= tol * scale.max(r.abs()),
                    "n = {n}: {what}: generated {g} vs reference {r}"
                );
                Ok(())
            };
            let weight = (p.m + p.mi.iter().sum::<f64>()) * p.g;
            close("f", out[0], reference.f, weight, 1e-12)?;
            prop_assert_eq!(out[4], 0.0, "status");
            // The reference differentiates numerically: allow its own error estimate.
            let (ew, ewd) = reference.feed_forward_error;
            for k in 0..3 {
                close("A", out[5 + k], reference.a[k], weight, 1e-12)?;
                for c in 0..3 {
                    close(
                        "R_c",
                        out[14 + 3 * k + c],
                        reference.r_c[(k, c)],
                        1.0,
                        1e-12,
                    )?;
                }
                let wc_scale = reference.omega_c.norm().max(1.0);
                close("Omega_c", out[23 + k], reference.omega_c[k], wc_scale, 1e-7)?;
                let wd_scale = reference.omega_c_dot.norm().max(1.0);
                close(
                    "Omega_c_dot",
                    out[26 + k],
                    reference.omega_c_dot[k],
                    wd_scale,
                    1e-5,
                )?;
                close("e_R", out[29 + k], reference.e_r[k], 1.0, 1e-12)?;
                // M is linear in Omega_c_dot through J: the same error, times |J|.
                let jn = p.j.norm();
                let m_scale = reference.moment.norm().max(1e-3);
                close(
                    "M",
                    out[1 + k],
                    reference.moment[k],
                    1.0,
                    1e-7 * m_scale + 10.0 * jn * (ewd + ew * ew.max(1.0)) + 1e-9 * jn * wd_scale,
                )?;
            }
            Ok(())
        });
        if let Err(e) = result {
            panic!("{e}");
        }
    }
}
