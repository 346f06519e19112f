//! Controllability by the Popov-Belevitch-Hautus rank test.

use faer::{c64, Mat};
use serde::{Deserialize, Serialize};

use super::error::{finite, invalid, numerical, LinearError};
use super::spectra::{Eigenvalue, Spectrum};

/// Default relative tolerance of the PBH rank test: `sigma_min <= tol * sigma_max` is rank deficient.
pub const PBH_REL_TOL: f64 = 1e-9;

/// The PBH rank test at one eigenvalue: singular values of `[A - lambda I, B]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PbhTest {
    /// The eigenvalue of `A` tested (the representative of a cluster, `im >= 0`).
    pub eigenvalue: Eigenvalue,
    /// Smallest singular value of `[A - lambda I, B]` (the `nx`-th).
    pub sigma_min: f64,
    /// Largest singular value.
    pub sigma_max: f64,
}

impl PbhTest {
    /// `sigma_min / sigma_max`, the relative distance to rank deficiency.
    pub fn margin(&self) -> f64 {
        if self.sigma_max == 0.0 {
            0.0
        } else {
            self.sigma_min / self.sigma_max
        }
    }
}

/// Result of [`pbh`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "verdict", rename_all = "snake_case")]
pub enum Controllability {
    /// Full rank at every eigenvalue; `weakest` has the smallest margin.
    Controllable {
        /// The test with the smallest relative margin.
        weakest: PbhTest,
        /// The relative tolerance used.
        tol: f64,
    },
    /// Rank deficient at `eigenvalue` (the first such, by decreasing real part); `all` lists
    /// every rank-deficient test.
    Uncontrollable {
        /// An uncontrollable eigenvalue.
        eigenvalue: Eigenvalue,
        /// Every rank-deficient test.
        all: Vec<PbhTest>,
        /// The relative tolerance used.
        tol: f64,
    },
}

impl Controllability {
    /// Whether the pair is controllable.
    pub fn is_controllable(&self) -> bool {
        matches!(self, Controllability::Controllable { .. })
    }
}

/// PBH test: `(A, B)` is controllable iff `rank [A - lambda I, B] = nx` for every eigenvalue
/// `lambda` of `A`, decided by an SVD with `sigma_nx <= rel_tol * sigma_1` meaning deficient.
///
/// Only eigenvalues with `im >= 0` are tested (the rank at a conjugate is the same for real
/// `A, B`), and eigenvalues closer than `1e-8 (1 + |lambda|)` are tested once.
pub fn pbh(a: &Mat<f64>, b: &Mat<f64>, rel_tol: f64) -> Result<Controllability, LinearError> {
    let nx = a.nrows();
    if a.ncols() != nx || b.nrows() != nx || b.ncols() == 0 || nx == 0 {
        return Err(LinearError::Dimension(format!(
            "PBH with A {}x{} and B {}x{}",
            a.nrows(),
            a.ncols(),
            b.nrows(),
            b.ncols()
        )));
    }
    if !(rel_tol.is_finite() && rel_tol > 0.0) {
        return Err(invalid(
            "rel_tol",
            rel_tol.to_string(),
            "must be a finite positive number",
        )
        .into());
    }
    finite(b, "PBH input matrix")?;
    let spec = Spectrum::of(a)?;
    let mut reps: Vec<Eigenvalue> = Vec::new();
    for z in spec.eigenvalues.iter().filter(|z| z.im >= 0.0) {
        let close = reps
            .iter()
            .any(|r| (r.c() - z.c()).norm() <= 1e-8 * (1.0 + z.abs()));
        if !close {
            reps.push(*z);
        }
    }
    let m = b.ncols();
    let mut tests = Vec::with_capacity(reps.len());
    for z in reps {
        let lam = z.c();
        let mat = Mat::<c64>::from_fn(nx, nx + m, |r, c| {
            if c < nx {
                let v = c64::new(a[(r, c)], 0.0);
                if r == c {
                    v - lam
                } else {
                    v
                }
            } else {
                c64::new(b[(r, c - nx)], 0.0)
            }
        });
        let sv = mat
            .singular_values()
            .map_err(|_| numerical("PBH singular values", super::error::NO_CONVERGENCE))?;
        let sigma_max = sv.first().copied().unwrap_or(0.0);
        let sigma_min = sv.get(nx - 1).copied().unwrap_or(0.0);
        tests.push(PbhTest {
            eigenvalue: z,
            sigma_min,
            sigma_max,
        });
    }
    let deficient: Vec<PbhTest> = tests
        .iter()
        .copied()
        .filter(|t| t.margin() <= rel_tol)
        .collect();
    if let Some(first) = deficient.first() {
        return Ok(Controllability::Uncontrollable {
            eigenvalue: first.eigenvalue,
            all: deficient,
            tol: rel_tol,
        });
    }
    let weakest = tests
        .iter()
        .copied()
        .min_by(|x, y| x.margin().total_cmp(&y.margin()))
        .ok_or_else(|| numerical("PBH", "no eigenvalues"))?;
    Ok(Controllability::Controllable {
        weakest,
        tol: rel_tol,
    })
}
