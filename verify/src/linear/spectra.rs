//! Spectra of real square matrices: eigenvalues, modes (damping ratio, natural frequency, time
//! constant) and the summary the gain analysis reports.

use faer::{c64, Mat};
use serde::{Deserialize, Serialize};

use super::error::{finite, numerical, LinearError};

/// A complex eigenvalue.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Eigenvalue {
    /// Real part.
    pub re: f64,
    /// Imaginary part.
    pub im: f64,
}

impl Eigenvalue {
    /// Modulus `|lambda|`.
    pub fn abs(self) -> f64 {
        self.re.hypot(self.im)
    }

    pub(crate) fn c(self) -> c64 {
        c64::new(self.re, self.im)
    }
}

impl std::fmt::Display for Eigenvalue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.im == 0.0 {
            write!(f, "{:.6}", self.re)
        } else {
            let sign = if self.im < 0.0 { '-' } else { '+' };
            write!(f, "{:.6} {sign} {:.6}i", self.re, self.im.abs())
        }
    }
}

/// One mode: a real eigenvalue or the upper member of a complex-conjugate pair.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mode {
    /// The eigenvalue (`im >= 0`).
    pub eigenvalue: Eigenvalue,
    /// `true` for a complex pair (`im > 0`).
    pub complex_pair: bool,
    /// Damping ratio `-Re / |lambda|` (`1` or `-1` for a real eigenvalue, NaN-free: `1` at 0).
    pub damping_ratio: f64,
    /// Natural frequency `|lambda|` (rad/s).
    pub natural_frequency: f64,
    /// Time constant `1 / |Re|` (s); infinite when `Re = 0`.
    pub time_constant: f64,
}

/// The spectrum of a real square matrix with the summary the gain analysis reports.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spectrum {
    /// All eigenvalues, by decreasing real part, then decreasing imaginary part.
    pub eigenvalues: Vec<Eigenvalue>,
    /// Largest real part; the matrix is Hurwitz iff this is negative.
    pub max_real: f64,
    /// The slowest mode (largest real part; the upper member if it is a pair).
    pub slowest: Mode,
    /// One entry per real eigenvalue and per complex pair, in the order of `eigenvalues`.
    pub modes: Vec<Mode>,
}

impl Spectrum {
    /// Eigenvalues of `a` with faer's eigendecomposition of a general real matrix.
    pub fn of(a: &Mat<f64>) -> Result<Self, LinearError> {
        if a.nrows() != a.ncols() || a.nrows() == 0 {
            return Err(LinearError::Dimension(format!(
                "spectrum of a {}x{} matrix",
                a.nrows(),
                a.ncols()
            )));
        }
        finite(a, "eigenvalues")?;
        let ev = a
            .eigenvalues()
            .map_err(|_| numerical("eigenvalues", super::error::NO_CONVERGENCE))?;
        let mut eigenvalues: Vec<Eigenvalue> = ev
            .iter()
            .map(|z| Eigenvalue { re: z.re, im: z.im })
            .collect();
        if eigenvalues
            .iter()
            .any(|z| !z.re.is_finite() || !z.im.is_finite())
        {
            return Err(numerical("eigenvalues", "non-finite eigenvalue"));
        }
        eigenvalues.sort_by(|x, y| y.re.total_cmp(&x.re).then(y.im.total_cmp(&x.im)));
        let modes: Vec<Mode> = eigenvalues
            .iter()
            .filter(|z| z.im >= 0.0)
            .map(|&z| mode(z))
            .collect();
        let max_real = eigenvalues[0].re;
        let slowest = modes
            .iter()
            .copied()
            .max_by(|x, y| x.eigenvalue.re.total_cmp(&y.eigenvalue.re))
            .unwrap_or_else(|| mode(eigenvalues[0]));
        Ok(Self {
            eigenvalues,
            max_real,
            slowest,
            modes,
        })
    }

    /// Whether every eigenvalue has a negative real part.
    pub fn is_stable(&self) -> bool {
        self.max_real < 0.0
    }

    /// The complex pairs (upper members) with their damping ratios.
    pub fn pairs(&self) -> impl Iterator<Item = &Mode> {
        self.modes.iter().filter(|m| m.complex_pair)
    }

    /// Smallest damping ratio over the complex pairs (`None` if there are none).
    pub fn min_damping_ratio(&self) -> Option<f64> {
        self.pairs().map(|m| m.damping_ratio).min_by(f64::total_cmp)
    }
}

fn mode(z: Eigenvalue) -> Mode {
    let abs = z.abs();
    let complex_pair = z.im > 0.0;
    let damping_ratio = if abs == 0.0 { 1.0 } else { -z.re / abs };
    Mode {
        eigenvalue: z,
        complex_pair,
        damping_ratio,
        natural_frequency: abs,
        time_constant: if z.re == 0.0 {
            f64::INFINITY
        } else {
            1.0 / z.re.abs()
        },
    }
}
