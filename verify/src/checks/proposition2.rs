//! Proposition 2: the linearization at the hanging equilibrium in closed form.

use super::row::{case_json, CheckRow, Tally};
use super::subject::Subject;
use crate::linear::prop2::Prop2;
use crate::model::Params;
use crate::strategies;

/// Allowed difference from Proposition 2, relative to `1 + |expected|`.
pub const PROPOSITION2_TOL: f64 = 1e-9;

/// At the hanging equilibrium (`R = I`, `q_i = e3`, `f = M00 g`) the subject's linearization
/// must reduce to the paper's Proposition 2 ([`Prop2`]): in the `(dx, xi)` and
/// `(dv, domega)` blocks `[0 I; -M^-1 G 0]`, the thrust column `M^-1 [I; 0] (-e3)`, the attitude
/// coupling `M^-1 [I; 0] M00 g hat(e3)`, and `eta_dot = dOmega`, `dOmega_dot = J^-1 dM`.
pub fn check_proposition2(subject: &dyn Subject, params: &[Params]) -> CheckRow {
    let n = subject.links();
    let mut tally = Tally::new();
    for p in params {
        let (s, u) = strategies::hanging_equilibrium(p);
        let space = match Prop2::new(p).and_then(|m| Ok((m.state_space()?, m))) {
            Ok(v) => v,
            Err(e) => {
                tally.error(format!("Proposition 2 failed: {e}"));
                continue;
            }
        };
        let ((ss, model), d) = (space, crate::chart::tangent_dim(n));
        let (a, b) = match subject.linearize(p, &s, &u) {
            Ok(v) if v.0.len() == d * d && v.1.len() == d * 4 => v,
            Ok(_) => {
                tally.error("linearization of the wrong size".to_string());
                continue;
            }
            Err(e) => {
                tally.error(e);
                continue;
            }
        };
        let k = 3 + 2 * n;
        // Positions of Proposition 2's coordinates in the tangent vector.
        let pos: Vec<usize> = (0..3).chain(12..12 + 2 * n).collect();
        let vel: Vec<usize> = (3..6).chain(12 + 2 * n..12 + 4 * n).collect();
        let z: Vec<usize> = pos.iter().chain(&vel).copied().collect();
        let mut worst = (0.0f64, String::new());
        let mut see = |got: f64, want: f64, what: &dyn Fn() -> String| {
            let e = (got - want).abs() / (1.0 + want.abs());
            if e.is_nan() || e > worst.0 {
                worst = (e, what());
            }
        };
        let f0 = model.m00 * p.g;
        let jinv = p.j.try_inverse().unwrap_or_else(nalgebra::Matrix3::zeros);
        for r in 0..2 * k {
            for c in 0..2 * k {
                see(a[z[r] * d + z[c]], ss.a[(r, c)], &|| {
                    format!("A[{}][{}]", z[r], z[c])
                });
            }
            // Thrust: du = -df e3; attitude: du = f0 hat(e3) eta.
            see(b[z[r] * 4], -ss.b[(r, 2)], &|| format!("B[{}][f]", z[r]));
            for e in 0..3 {
                // hat(e3) e_k = e3 x e_k.
                let hat_e3_e = [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 0.0]][e];
                let want: f64 = (0..3).map(|j| ss.b[(r, j)] * f0 * hat_e3_e[j]).sum();
                see(a[z[r] * d + 6 + e], want, &|| {
                    format!("A[{}][eta {e}]", z[r])
                });
                see(b[z[r] * 4 + 1 + e], 0.0, &|| format!("B[{}][M {e}]", z[r]));
            }
        }
        for e in 0..3 {
            see(a[(6 + e) * d + 9 + e], 1.0, &|| {
                format!("A[eta {e}][dOmega {e}]")
            });
            for c in 0..3 {
                see(b[(9 + e) * 4 + 1 + c], jinv[(e, c)], &|| {
                    format!("B[dOmega {e}][M {c}]")
                });
            }
        }
        let (err, at) = worst;
        // The closed form inverts `M` in f64: it is itself only good to about (3 + 2n) cond(M) eps
        // (the forward error bound of the Cholesky solve), which exceeds the tolerance for light
        // links on a long cable (with random seeds, 2% of runs at n = 8 failed at 1.3e-9 to
        // 3.5e-9 while the generated code matched the double-double reference to 4e-14). The
        // allowance grows with the conditioning, never below the tolerance.
        let size = (3 + 2 * n) as f64;
        let allowed = PROPOSITION2_TOL.max(16.0 * size * condition(&model) * f64::EPSILON);
        tally.record(err / allowed, 1.0, || {
            format!(
                "{at}: error {err:e}, allowed {allowed:e}; params {}",
                case_json(p, &s, &u)
            )
        });
    }
    tally.row(
        "proposition 2",
        n,
        1.0,
        "|gen - closed form| / (1 + |closed form|) / max(1e-9, 16 (3+2n) cond(M) eps), at hanging equilibria",
    )
}

/// The 2-norm condition number of Proposition 2's symmetric positive definite `M`.
fn condition(model: &Prop2) -> f64 {
    let k = model.mass.nrows();
    let m = nalgebra::DMatrix::from_fn(k, k, |r, c| model.mass[(r, c)]);
    let eig = m.symmetric_eigenvalues();
    eig.max() / eig.min()
}
