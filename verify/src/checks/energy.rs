//! Conservation laws along the subject's own zero-input flow: energy and the constraints.

use super::row::{case_json, CheckRow, Tally};
use super::subject::Subject;
use crate::energy;
use crate::model::{Input, Params, State};

/// Relative energy drift allowed over a short zero-input trajectory.
pub const ENERGY_TOL: f64 = 1e-9;

/// Physical law along a short trajectory of the subject's own dynamics with `f = 0`, `M = 0`:
/// the total energy (eqs. KE, PE) is conserved and `|q_i| = 1`, `q_i . omega_i = 0` hold. Classical RK4 on the ambient coordinates with a
/// small step, so the integration error (O(dt^4)) is far below the tolerance.
pub fn check_energy(subject: &dyn Subject, cases: &[(Params, State, Input)]) -> Vec<CheckRow> {
    let n = subject.links();
    let mut tally = Tally::new();
    let mut constraints = Tally::new();
    let zero = Input {
        f: 0.0,
        m: nalgebra::Vector3::zeros(),
    };
    for (p, s0, _) in cases {
        // Moderate rates keep the step small relative to the fastest motion.
        let mut s = s0.clone();
        for w in &mut s.omega {
            let norm = w.norm();
            if norm > 3.0 {
                *w *= 3.0 / norm;
            }
        }
        let norm = s.omega_body.norm();
        if norm > 3.0 {
            s.omega_body *= 3.0 / norm;
        }
        let e0 = energy::total_energy(p, &s);
        let scale = e0
            .abs()
            .max(energy::kinetic_energy(p, &s))
            .max(p.g * (p.m + p.mi.iter().sum::<f64>()) * p.li.iter().sum::<f64>());
        // The same 0.05 s at two steps: the fine run's own integration error is about
        // |E_coarse - E_fine| / 15 (RK4 is of order 4), so only the drift beyond three times that
        // estimate is charged to the subject. A subject that does not conserve energy drifts
        // alike at both steps and keeps its whole drift.
        let (dt, steps) = (1e-4, 500);
        let mut ends = Vec::new();
        let mut failed = None;
        for refine in [1, 2] {
            let mut y = s.clone();
            for _ in 0..steps * refine {
                match rk4_step(subject, p, &y, &zero, dt / refine as f64) {
                    Ok(next) => y = next,
                    Err(e) => {
                        failed = Some(e);
                        break;
                    }
                }
            }
            ends.push(y);
        }
        if let Some(e) = failed {
            tally.error(format!("subject failed along the trajectory: {e}"));
            continue;
        }
        let (e_coarse, e_fine) = (
            energy::total_energy(p, &ends[0]),
            energy::total_energy(p, &ends[1]),
        );
        let s = ends.swap_remove(1);
        let estimate = (e_coarse - e_fine).abs() / 15.0 / scale;
        let drift = (e_fine - e0).abs() / scale;
        let excess = (drift - 3.0 * estimate).max(0.0);
        tally.record(excess, ENERGY_TOL, || {
            format!(
                "energy drift {drift:e} over {} s, integration error estimate {estimate:e}; \
                 initial case {}",
                dt * steps as f64,
                case_json(p, s0, &zero)
            )
        });
        // With q_i' = omega_i x q_i, |q_i| is kept by the kinematics; q_i . omega_i stays zero
        // only if the subject's omega_dot_i is perpendicular to q_i.
        let off =
            s.q.iter()
                .zip(&s.omega)
                .map(|(q, w)| {
                    (q.norm() - 1.0)
                        .abs()
                        .max(q.dot(w).abs() / (1.0 + w.norm()))
                })
                .fold(0.0, f64::max);
        constraints.record(off, CONSTRAINT_TOL, || {
            format!(
                "constraint drift {off:e}; initial case {}",
                case_json(p, s0, &zero)
            )
        });
    }
    vec![
        tally.row(
            "energy (f = 0, M = 0)",
            n,
            ENERGY_TOL,
            "(|E(t) - E(0)| - 3 RK4 error est.) / energy scale, t = 0.05 s",
        ),
        constraints.row(
            "constraints (f = 0, M = 0)",
            n,
            CONSTRAINT_TOL,
            "max(||q_i| - 1|, |q_i . omega_i| / (1 + |omega_i|)), t = 0.05 s",
        ),
    ]
}

/// Constraint drift allowed along the same trajectory.
pub const CONSTRAINT_TOL: f64 = 1e-10;

/// Derivative of the ambient state `[x, v, R, Omega, q_i, omega_i]` from the subject.
fn ambient_rate(subject: &dyn Subject, p: &Params, s: &State, u: &Input) -> Result<State, String> {
    let n = s.q.len();
    let a = subject.accel(p, s, u)?;
    let v3 = |o: usize| nalgebra::Vector3::new(a[o], a[o + 1], a[o + 2]);
    Ok(State {
        x: s.v,
        v: v3(0),
        r: s.r * crate::chart::hat(&s.omega_body),
        omega_body: v3(3),
        q: (0..n).map(|i| s.omega[i].cross(&s.q[i])).collect(),
        omega: (0..n).map(|i| v3(6 + 3 * i)).collect(),
    })
}

fn rk4_step(
    subject: &dyn Subject,
    p: &Params,
    s: &State,
    u: &Input,
    dt: f64,
) -> Result<State, String> {
    crate::ambient::rk4_step(|s| ambient_rate(subject, p, s, u), s, dt)
}
