//! The gain analysis of `quadcable gains` (`docs/paper-notes.md, "Controller"`), as plain data:
//! the linearized model of Proposition 2 with its PBH controllability and open-loop spectrum;
//! for given gains, the closed-loop spectrum of every link-feedback form and the full
//! linearization with the attitude loop; for given weights, the LQR gain, its closed loop and its
//! fits to the paper's structure. Reading files and rendering (tables, JSON) are the caller's.
//!
//! The analysis is built in steps ([`GainsAnalysis::new`], then [`GainsAnalysis::with_gains`],
//! [`GainsAnalysis::with_lqr`]), so a caller that reads its inputs one after the other reports
//! the first failure in that order.

use crate::linear::error::LinearError;
use crate::linear::feedback::{
    full_closed_loop, reduced_closed_loop, AttitudeFeedforward, AttitudeGains, Gains, LinkFeedback,
};
use crate::linear::pbh::{pbh, Controllability, PBH_REL_TOL};
use crate::linear::prop2::Prop2;
use crate::linear::spectra::Spectrum;
use crate::lqr::{lqr, CareSolution, StructureFit, Weights};
use crate::model::Params;

/// Failure of the first step, [`GainsAnalysis::new`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GainsError {
    /// The parameters are refused ([`Prop2::new`]: the case validation, `1 <= n <= 64`).
    #[error("{0}")]
    Params(LinearError),
    /// A computation on valid parameters failed (state space, PBH, spectrum).
    #[error("{0}")]
    Numerical(LinearError),
}

/// The closed loop `A - B K` of the simplified model for one link-feedback form.
#[derive(Clone, Debug)]
pub struct FormSpectrum {
    /// The form of the link term.
    pub form: LinkFeedback,
    /// The spectrum of its closed loop.
    pub spectrum: Spectrum,
}

/// The full linearization with the attitude loop, for the adopted form
/// ([`full_closed_loop`], state `[dx, C^T xi_i, dx_dot, C^T xi_dot_i, eta, Omega]`).
#[derive(Clone, Debug)]
pub struct AttitudeLoop {
    /// With the exact `Omega_c`, `Omega_c_dot` feedforward of eq. (Mi).
    pub exact: Spectrum,
    /// Without it (`Omega_c = Omega_c_dot = 0`).
    pub no_feedforward: Spectrum,
}

/// The closed loops of given gains.
#[derive(Clone, Debug)]
pub struct GainsReport {
    /// The gains of eq. (delu).
    pub gains: Gains,
    /// The attitude gains of eq. (Mi), when given.
    pub attitude: Option<AttitudeGains>,
    /// One closed loop per form, in the order of [`LinkFeedback::ALL`].
    pub forms: Vec<FormSpectrum>,
    /// The full linearization, when the attitude gains are given.
    pub full: Option<AttitudeLoop>,
}

impl GainsReport {
    /// The closed loop of `form`.
    pub fn form(&self, form: LinkFeedback) -> Option<&FormSpectrum> {
        self.forms.iter().find(|f| f.form == form)
    }
}

/// The LQR gain of given weights.
#[derive(Clone, Debug)]
pub struct LqrReport {
    /// The diagonal of `Q`.
    pub q_diag: Vec<f64>,
    /// The diagonal of `R`.
    pub r_diag: Vec<f64>,
    /// The CARE solution: gain, residual, iterations, closed-loop spectrum.
    pub solution: CareSolution,
    /// The fit of the gain to the adopted form.
    pub adopted_fit: StructureFit,
    /// The fit of the gain to the printed form.
    pub printed_fit: StructureFit,
}

/// Everything the gain analysis finds.
#[derive(Clone, Debug)]
pub struct GainsAnalysis {
    /// The parameters analysed.
    pub params: Params,
    /// The linearized model of Proposition 2.
    pub model: Prop2,
    /// PBH controllability of `(A, B)`.
    pub controllability: Controllability,
    /// The spectrum of `A`.
    pub open_loop: Spectrum,
    /// The closed loops of the gains ([`GainsAnalysis::with_gains`]).
    pub gains: Option<GainsReport>,
    /// The LQR gain ([`GainsAnalysis::with_lqr`]).
    pub lqr: Option<LqrReport>,
}

impl GainsAnalysis {
    /// The model, its controllability (relative tolerance [`PBH_REL_TOL`]) and its open loop.
    pub fn new(params: Params) -> Result<Self, GainsError> {
        let model = Prop2::new(&params).map_err(GainsError::Params)?;
        let ss = model.state_space().map_err(GainsError::Numerical)?;
        let controllability = pbh(&ss.a, &ss.b, PBH_REL_TOL).map_err(GainsError::Numerical)?;
        let open_loop = Spectrum::of(&ss.a).map_err(GainsError::Numerical)?;
        Ok(Self {
            params,
            model,
            controllability,
            open_loop,
            gains: None,
            lqr: None,
        })
    }

    /// Number of links `n`.
    pub fn links(&self) -> usize {
        self.model.n
    }

    /// Adds the closed loops of `gains`: every link-feedback form, and with `attitude` the full
    /// linearization of the adopted form with and without the feedforward.
    pub fn with_gains(
        mut self,
        gains: Gains,
        attitude: Option<AttitudeGains>,
    ) -> Result<Self, LinearError> {
        let forms = LinkFeedback::ALL
            .iter()
            .map(|&form| {
                let cl = reduced_closed_loop(&self.model, &gains, form)?;
                Ok(FormSpectrum {
                    form,
                    spectrum: Spectrum::of(&cl)?,
                })
            })
            .collect::<Result<Vec<_>, LinearError>>()?;
        let full = match &attitude {
            Some(att) => {
                let full = |feedforward| {
                    full_closed_loop(&self.model, &gains, LinkFeedback::ADOPTED, att, feedforward)
                };
                let exact = full(AttitudeFeedforward::Exact)?;
                let none = full(AttitudeFeedforward::None)?;
                Some(AttitudeLoop {
                    exact: Spectrum::of(&exact)?,
                    no_feedforward: Spectrum::of(&none)?,
                })
            }
            None => None,
        };
        self.gains = Some(GainsReport {
            gains,
            attitude,
            forms,
            full,
        });
        Ok(self)
    }

    /// Adds the LQR gain of `weights` and its fits to the adopted and the printed forms.
    pub fn with_lqr(mut self, weights: &Weights) -> Result<Self, LinearError> {
        let res = lqr(&self.model, weights)?;
        self.lqr = Some(LqrReport {
            q_diag: (0..weights.q.nrows()).map(|i| weights.q[(i, i)]).collect(),
            r_diag: (0..weights.r.nrows()).map(|i| weights.r[(i, i)]).collect(),
            solution: res.solution,
            adopted_fit: res.adopted_fit,
            printed_fit: res.printed_fit,
        });
        Ok(self)
    }
}
