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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linear::prop2::paper_params;

    #[test]
    fn paper_example_n5_adopted_form_is_stable_printed_is_not() {
        let a = GainsAnalysis::new(paper_params(5))
            .expect("model")
            .with_gains(Gains::paper_n5(), Some(AttitudeGains::paper()))
            .expect("closed loops");
        assert_eq!(a.links(), 5);
        assert!(a.controllability.is_controllable());
        assert!(
            a.open_loop.max_real.abs() < 1e-9,
            "the hanging chain is undamped"
        );
        let g = a.gains.as_ref().expect("gains");
        assert_eq!(g.forms.len(), LinkFeedback::ALL.len());
        let spectrum = |form| &g.form(form).expect("every form").spectrum;
        assert!(spectrum(LinkFeedback::ADOPTED).is_stable());
        assert!(!spectrum(LinkFeedback::AsPrinted).is_stable());
        let full = g
            .full
            .as_ref()
            .expect("attitude gains give the full linearization");
        assert_eq!(full.exact.eigenvalues.len(), 12 + 4 * 5);
        assert!(full.exact.is_stable());
        assert!(!full.no_feedforward.is_stable());
        assert!(a.lqr.is_none());
    }

    #[test]
    fn without_attitude_gains_there_is_no_full_linearization() {
        let g = GainsAnalysis::new(paper_params(5))
            .and_then(|a| {
                a.with_gains(Gains::paper_n5(), None)
                    .map_err(GainsError::Numerical)
            })
            .expect("closed loops")
            .gains
            .expect("gains");
        assert!(g.full.is_none() && g.attitude.is_none());
    }

    #[test]
    fn lqr_from_scalar_weights() {
        let w = Weights::diagonal(&[1.0; 10], &[1.0; 3]);
        let a = GainsAnalysis::new(paper_params(1))
            .expect("model")
            .with_lqr(&w)
            .expect("lqr");
        let l = a.lqr.as_ref().expect("lqr report");
        assert!(l.solution.spectrum.is_stable());
        assert!(l.solution.residual < 1e-12);
        assert!(l.adopted_fit.fits);
        assert_eq!((l.q_diag.len(), l.r_diag.clone()), (10, vec![1.0; 3]));
        assert!(a.gains.is_none());
    }

    #[test]
    fn refused_parameters_and_inputs_are_errors_of_their_step() {
        let mut p = paper_params(2);
        p.mi[1] = -0.1;
        match GainsAnalysis::new(p) {
            Err(GainsError::Params(LinearError::Invalid(e))) => assert_eq!(e.field, "params.mi[1]"),
            other => panic!("expected a parameter error, got {other:?}"),
        }
        let a = GainsAnalysis::new(paper_params(3)).expect("model");
        let short = Gains {
            k_q: vec![1.0; 2],
            ..Gains::paper_n5()
        };
        let e = a
            .clone()
            .with_gains(short, None)
            .expect_err("k_q too short");
        assert!(e.to_string().contains("n = 3"), "{e}");
        let e = a
            .with_lqr(&Weights::diagonal(&[1.0; 10], &[1.0; 3]))
            .expect_err("Q of n = 1 for n = 3");
        assert!(matches!(e, LinearError::Dimension(_)), "{e}");
    }
}
