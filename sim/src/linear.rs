//! The closed-loop spectrum at the hanging equilibrium, two ways:
//!
//! - **numerically from the generated code**: `A_cl = A + B K`, with `A`, `B` from the generated
//!   `linearize` (the exact tangent-space linearization of the dynamics at hover) and
//!   `K = d(f, M)/d(delta)` by central differences of the controller along each tangent
//!   coordinate (`verify::chart::retract`, the same chart as `linearize`); this works for the
//!   baseline too;
//! - **from the model of `verify::linear`**: the full linearization with the attitude loop and
//!   the exact feed-forward (`full_closed_loop`, the adopted link-feedback form), which is what
//!   `cargo xtask gains` prints.
//!
//! The slowest eigenvalue predicts the decay rate of the simulated trajectory.

use faer::Mat;
use nalgebra::{Matrix3, Vector3};
use quadcable_generated::{linearize_slice, tangent_len, SliceError, AVAILABLE_LINKS};
use quadcable_verify::case::{slice_input, slice_params, slice_state};
use quadcable_verify::chart::retract;
use quadcable_verify::linear::{
    full_closed_loop, hanging_state, AttitudeFeedforward, AttitudeGains, Gains, LinearError,
    LinkFeedback, Prop2, Spectrum,
};
use quadcable_verify::{Input, Params, State};

use crate::plant::ClosedLoop;

/// Why the spectrum could not be computed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SpectrumError {
    /// No generated module for this `n`.
    #[error("n = {0} links: no generated module")]
    UnsupportedLinks(usize),
    /// The generated code refused its arguments.
    #[error("generated code: {0}")]
    Flat(String),
    /// The linear analysis failed.
    #[error(transparent)]
    Linear(#[from] LinearError),
    /// The chart refused a perturbation.
    #[error("chart: {0}")]
    Chart(String),
    /// The controller failed at a perturbed state.
    #[error("controller: {0}")]
    Control(String),
}

fn flat(e: SliceError) -> SpectrumError {
    SpectrumError::Flat(format!("{e:?}"))
}

/// The hover state at `x_d`: at rest, `q_i = e3`, and `R` the commanded attitude at hover
/// (`b3 = e3`, `b1` the projection of `b1d`).
pub fn hover_state(n: usize, x_d: &Vector3<f64>, b1d: &Vector3<f64>) -> State {
    let mut s = hanging_state(n);
    s.x = *x_d;
    let b3 = Vector3::z();
    let b2 = b3.cross(b1d).normalize();
    let b1 = b2.cross(&b3);
    s.r = Matrix3::from_columns(&[b1, b2, b3]);
    s
}

/// `A + B K` at hover, in the generated tangent coordinates (dimension `12 + 4n`): `A`, `B` from
/// the generated `linearize`, `K` by central differences (step `h`) of the closed loop's own
/// controller (proposed or baseline, generated or reference).
pub fn closed_loop_jacobian(
    cl: &ClosedLoop,
    b1d: &Vector3<f64>,
    h: f64,
) -> Result<Mat<f64>, SpectrumError> {
    let p = cl.params();
    let n = p.links();
    if !AVAILABLE_LINKS.contains(&n) {
        return Err(SpectrumError::UnsupportedLinks(n));
    }
    let command = |s: &State| -> Result<[f64; 4], SpectrumError> {
        let c = cl
            .control(s)
            .map_err(|e| SpectrumError::Control(e.to_string()))?;
        Ok([c.f, c.moment[0], c.moment[1], c.moment[2]])
    };
    let s0 = hover_state(n, &cl.x_d(), b1d);
    let u0 = command(&s0)?;
    let input = Input {
        f: u0[0],
        m: Vector3::new(u0[1], u0[2], u0[3]),
    };
    let dim = tangent_len(n);
    let mut a = vec![0.0; dim * dim];
    let mut b = vec![0.0; dim * 4];
    linearize_slice(
        n,
        &slice_params(p),
        &slice_state(&s0),
        &slice_input(&input),
        &mut a,
        &mut b,
    )
    .map_err(flat)?;
    let mut k = Mat::<f64>::zeros(4, dim);
    for j in 0..dim {
        let mut d = vec![0.0; dim];
        d[j] = h;
        let plus = retract(&s0, &d).map_err(|e| SpectrumError::Chart(format!("{e:?}")))?;
        d[j] = -h;
        let minus = retract(&s0, &d).map_err(|e| SpectrumError::Chart(format!("{e:?}")))?;
        let (up, um) = (command(&plus)?, command(&minus)?);
        for r in 0..4 {
            k[(r, j)] = (up[r] - um[r]) / (2.0 * h);
        }
    }
    Ok(Mat::from_fn(dim, dim, |r, c| {
        a[r * dim + c] + (0..4).map(|i| b[r * 4 + i] * k[(i, c)]).sum::<f64>()
    }))
}

/// The spectrum of [`closed_loop_jacobian`] (finite-difference step `1e-6`).
pub fn numerical_spectrum(cl: &ClosedLoop, b1d: &Vector3<f64>) -> Result<Spectrum, SpectrumError> {
    let a = closed_loop_jacobian(cl, b1d, 1e-6)?;
    Ok(Spectrum::of(&a)?)
}

/// The spectrum of `verify::linear::full_closed_loop` (adopted link feedback, exact
/// feed-forward): the closed loop that `cargo xtask gains` analyses.
pub fn model_spectrum(
    p: &Params,
    gains: &Gains,
    att: &AttitudeGains,
) -> Result<Spectrum, SpectrumError> {
    let model = Prop2::new(p)?;
    let a = full_closed_loop(
        &model,
        gains,
        LinkFeedback::ADOPTED,
        att,
        AttitudeFeedforward::Exact,
    )?;
    Ok(Spectrum::of(&a)?)
}
