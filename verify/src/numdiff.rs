//! Numerical linearization on the manifold: central differences through the tangent-coordinate
//! chart of [`crate::chart`], Richardson-extrapolated, with an error estimate per entry.
//!
//! # Method
//! For coordinate `k` with step `h`, the central differences `D(h)`, `D(h/2)`, `D(h/4)`
//! (`D(h) = (f(x + h e_k) - f(x - h e_k)) / 2h = f' + c2 h^2 + c4 h^4 + ...`) are combined by
//! Richardson extrapolation into two `O(h^4)` estimates `R1a = (4 D(h/2) - D(h)) / 3`,
//! `R1b = (4 D(h/4) - D(h/2)) / 3`, and one `O(h^6)` estimate `R2 = (16 R1b - R1a) / 15`
//! (equivalently `(64 D(h/4) - 20 D(h/2) + D(h)) / 45`), which is the returned value.
//!
//! The error estimate is `|R2 - R1b|` (the lower order's error, which bounds the higher order's
//! in the asymptotic regime) plus a rounding term
//! `(297/45) (max(noise * F_i, N_i) + eps * a_k * |J_ik|) / h`, where
//! - `297/45` is the sum of the stencil's absolute weights times the step ratios (the worst-case
//!   gain from one evaluation's error to the estimate);
//! - `noise * F_i` is the a-priori accuracy of one evaluation of `f_i`: [`Options::noise`] times
//!   the largest `|f_i|` met on the stencil (or the row's [`Options::output_floor`] if larger);
//! - `N_i` is the noise of `f_i` *measured* on the stencil: the seven values along each coordinate
//!   (at `0, +-h/4, +-h/2, +-h`) admit one combination, `(1, -20, 64, -90, 64, -20, 1)`, that
//!   annihilates every polynomial of degree <= 5, so for a smooth `f` its magnitude (divided by
//!   the weights' norm) is noise; `N_i` is its largest value over all coordinates. This catches
//!   ill-conditioned evaluations (a dense solve at large mass ratios) without tuning `noise`;
//! - `eps * a_k * |J_ik|` accounts for the rounding of the perturbed argument (`a_k` is the
//!   coordinate's magnitude; it is zero for [`jacobian_vec`], which differentiates with the steps
//!   actually realised in floating point).
//!
//! The estimate is not a rigorous bound (no finite-difference estimate is). On the analytic test
//! functions of `tests/chart_numdiff.rs` it exceeds the true error everywhere: at the default
//! `h0 = 2^-8` by a factor of at least 6 (median ~600), at `h0 = 2^-11` by at least 2.6. Rounding
//! that is locally *smooth* in the perturbation (correlated, not noise-like) is invisible to the
//! measured term; cover it with [`Options::noise`] set to the function's known relative accuracy
//! and [`Options::output_floor`] set to the natural scale of outputs that vanish at the point.
//!
//! # Steps
//! [`state_steps`] and [`input_steps`] choose `h_k = h0 * max(1, |base value|)` for the additive
//! coordinates (`dx`, `dv`, `dOmega` per component, `domega_i` with `|omega_i|`, `df`, `dM`) and
//! `h0` for the rotations (`eta`, `xi_i`), rounded down to a power of two so that `h/2`, `h/4` and
//! most `x +- h` are exact.

use nalgebra::{DMatrix, Vector3};

use crate::chart::{
    idx_domega, idx_xi, local, retract, retract_input, tangent_dim, ChartError, IDX_ETA, IDX_OMEGA,
    IDX_V, IDX_X, INPUT_DIM,
};
use crate::model::{Input, State};

/// Sum over the stencil `(64 D(h/4) - 20 D(h/2) + D(h)) / 45` of `|weight| * (h / step)`: the
/// factor by which one evaluation's rounding error, divided by `h`, reaches the estimate.
const ROUNDING_GAIN: f64 = 297.0 / 45.0;

/// Euclidean norm of the weights `(1, -20, 64, -90, 64, -20, 1)` at `(-h, -h/2, -h/4, 0, h/4,
/// h/2, h)`, the combination of the stencil's values that annihilates polynomials of degree <= 5:
/// dividing its magnitude by this norm estimates the standard deviation of one evaluation's noise.
const NOISE_COMB_NORM: f64 = 130.744_024_720_061_3;

/// A numerical Jacobian and an estimate of its error, entry by entry.
#[derive(Clone, Debug, PartialEq)]
pub struct NumJacobian {
    /// The Richardson-extrapolated (`O(h^6)`) estimate; rows are outputs, columns coordinates.
    pub value: DMatrix<f64>,
    /// Estimated absolute error of each entry of `value` (truncation plus rounding).
    pub error: DMatrix<f64>,
}

/// Settings of the numerical linearization.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// Base step `h0` (see the module doc); the default `2^-8` balances the `O(h^4)` truncation
    /// estimate against rounding for functions that vary on a unit scale.
    pub h0: f64,
    /// Relative accuracy of one evaluation of `f`, as a fraction of the output's magnitude; the
    /// default is `64 eps`. Raise it for functions whose rounding is correlated across nearby
    /// points (not caught by the measured-noise term), e.g. a recursion with cancellation.
    pub noise: f64,
    /// Per-output lower bound on the magnitude used in the rounding term (the natural scale of an
    /// output that is a small difference of large terms); empty means none, else one per output.
    pub output_floor: Vec<f64>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            h0: 1.0 / 256.0,
            noise: 64.0 * f64::EPSILON,
            output_floor: Vec::new(),
        }
    }
}

/// The per-row magnitude floors of `opts` for `rows` outputs.
fn floor_for(opts: &Options, rows: usize) -> Result<Vec<f64>, ChartError> {
    if opts.output_floor.is_empty() {
        Ok(vec![0.0; rows])
    } else if opts.output_floor.len() == rows {
        Ok(opts.output_floor.iter().map(|v| v.abs()).collect())
    } else {
        Err(ChartError::FloorLength {
            expected: rows,
            got: opts.output_floor.len(),
        })
    }
}

/// The largest power of two not above `x` (for positive finite `x`; others pass through and are
/// rejected by the step check).
fn pow2_floor(x: f64) -> f64 {
    if x.is_finite() && x > 0.0 {
        let e = x.log2().floor();
        let p = 2f64.powi(e as i32);
        // Guard against log2 rounding up across a power of two.
        if p > x {
            p * 0.5
        } else {
            p
        }
    } else {
        x
    }
}

/// The core: Richardson-extrapolated central differences of a fallible `f` at `x0`.
fn core<F, E>(
    f: F,
    x0: &[f64],
    steps: &[f64],
    arg_scale: &[f64],
    opts: &Options,
) -> Result<NumJacobian, E>
where
    F: Fn(&[f64]) -> Result<Vec<f64>, E>,
    E: From<ChartError>,
{
    let dim = x0.len();
    if steps.len() != dim {
        return Err(ChartError::StepLength {
            expected: dim,
            got: steps.len(),
        }
        .into());
    }
    if let Some((index, &value)) = steps
        .iter()
        .enumerate()
        .find(|(_, h)| !(h.is_finite() && **h > 0.0))
    {
        return Err(ChartError::BadStep { index, value }.into());
    }
    let f0 = f(x0)?;
    let rows = f0.len();
    if let Some(output) = f0.iter().position(|v| !v.is_finite()) {
        return Err(ChartError::NonFinite {
            coordinate: None,
            output,
        }
        .into());
    }
    let floor = floor_for(opts, rows)?;
    let mut value = DMatrix::zeros(rows, dim);
    let mut lower = DMatrix::zeros(rows, dim);
    let mut mag = DMatrix::zeros(rows, dim);
    // Largest |noise combination| met per output row, over all coordinates.
    let mut noise_seen = vec![0.0f64; rows];
    let mut x = x0.to_vec();
    for k in 0..dim {
        let mut d = [vec![0.0; rows], vec![0.0; rows], vec![0.0; rows]];
        let mut sums = [vec![0.0; rows], vec![0.0; rows], vec![0.0; rows]];
        for i in 0..rows {
            mag[(i, k)] = f0[i].abs().max(floor[i]);
        }
        for level in 0..3 {
            let h = steps[k] / [1.0, 2.0, 4.0][level];
            let xp = x0[k] + h;
            let xm = x0[k] - h;
            x[k] = xp;
            let fp = f(&x)?;
            x[k] = xm;
            let fm = f(&x)?;
            x[k] = x0[k];
            let width = (xp - x0[k]) + (x0[k] - xm);
            for fv in [&fp, &fm] {
                if fv.len() != rows {
                    return Err(ChartError::OutputLength {
                        expected: rows,
                        got: fv.len(),
                    }
                    .into());
                }
                if let Some(output) = fv.iter().position(|v| !v.is_finite()) {
                    return Err(ChartError::NonFinite {
                        coordinate: Some(k),
                        output,
                    }
                    .into());
                }
            }
            for i in 0..rows {
                d[level][i] = (fp[i] - fm[i]) / width;
                sums[level][i] = fp[i] + fm[i];
                mag[(i, k)] = mag[(i, k)].max(fp[i].abs()).max(fm[i].abs());
            }
        }
        for i in 0..rows {
            let r1a = (4.0 * d[1][i] - d[0][i]) / 3.0;
            let r1b = (4.0 * d[2][i] - d[1][i]) / 3.0;
            value[(i, k)] = (16.0 * r1b - r1a) / 15.0;
            lower[(i, k)] = r1b;
            let comb = sums[0][i] - 20.0 * sums[1][i] + 64.0 * sums[2][i] - 90.0 * f0[i];
            noise_seen[i] = noise_seen[i].max(comb.abs() / NOISE_COMB_NORM);
        }
    }
    let mut error = DMatrix::zeros(rows, dim);
    for k in 0..dim {
        let h = steps[k];
        for i in 0..rows {
            let r2: f64 = value[(i, k)];
            let per_eval = (opts.noise * mag[(i, k)]).max(noise_seen[i]);
            let rounding = ROUNDING_GAIN * (per_eval + f64::EPSILON * arg_scale[k] * r2.abs()) / h;
            error[(i, k)] = (r2 - lower[(i, k)]).abs() + rounding;
        }
    }
    Ok(NumJacobian { value, error })
}

/// The Jacobian of `f: R^d -> R^m` at `x0` with base steps `steps` (one per coordinate), by
/// Richardson-extrapolated central differences (module doc); default [`Options`] noise.
///
/// Errors on a wrong number of steps, a non-positive step, outputs of varying length or
/// non-finite outputs.
pub fn jacobian_vec<F>(f: F, x0: &[f64], steps: &[f64]) -> Result<NumJacobian, ChartError>
where
    F: Fn(&[f64]) -> Vec<f64>,
{
    try_jacobian_vec(|x| Ok(f(x)), x0, steps, &Options::default())
}

/// [`jacobian_vec`] for a fallible `f` (its error is passed through) and explicit [`Options`]
/// (`opts.h0` is unused: the steps are given).
pub fn try_jacobian_vec<F, E>(
    f: F,
    x0: &[f64],
    steps: &[f64],
    opts: &Options,
) -> Result<NumJacobian, E>
where
    F: Fn(&[f64]) -> Result<Vec<f64>, E>,
    E: From<ChartError>,
{
    core(f, x0, steps, &vec![0.0; x0.len()], opts)
}

fn additive_step(h0: f64, base: f64) -> (f64, f64) {
    let a = base.abs().max(1.0);
    (pow2_floor(h0 * a), a)
}

/// Steps and argument magnitudes for the state tangent coordinates at `s`.
fn state_steps_scales(s: &State, opts: &Options) -> Result<(Vec<f64>, Vec<f64>), ChartError> {
    if s.q.len() != s.omega.len() {
        return Err(ChartError::LinkShape {
            q: s.q.len(),
            omega: s.omega.len(),
        });
    }
    let n = s.q.len();
    let dim = tangent_dim(n);
    let mut steps = vec![0.0; dim];
    let mut scale = vec![1.0; dim];
    let mut set3 = |k: usize, v: &Vector3<f64>, steps: &mut [f64]| {
        for j in 0..3 {
            let (h, a) = additive_step(opts.h0, v[j]);
            steps[k + j] = h;
            scale[k + j] = a;
        }
    };
    set3(IDX_X, &s.x, &mut steps);
    set3(IDX_V, &s.v, &mut steps);
    set3(IDX_OMEGA, &s.omega_body, &mut steps);
    let rot = pow2_floor(opts.h0);
    steps[IDX_ETA..IDX_ETA + 3].fill(rot);
    for i in 0..n {
        let a = idx_xi(n, i);
        steps[a..a + 2].fill(rot);
        let (h, sc) = additive_step(opts.h0, s.omega[i].norm());
        let b = idx_domega(n, i);
        steps[b..b + 2].fill(h);
        scale[b..b + 2].fill(sc);
    }
    Ok((steps, scale))
}

/// The base steps [`jacobian_state`] uses at `s` (module doc), one per state tangent coordinate.
pub fn state_steps(s: &State, opts: &Options) -> Result<Vec<f64>, ChartError> {
    state_steps_scales(s, opts).map(|(h, _)| h)
}

/// The base steps [`jacobian_input`] uses at `u`: `h0 * max(1, |f|)` and `h0 * max(1, |M_k|)`,
/// rounded down to powers of two.
pub fn input_steps(u: &Input, opts: &Options) -> Vec<f64> {
    input_steps_scales(u, opts).0
}

fn input_steps_scales(u: &Input, opts: &Options) -> (Vec<f64>, Vec<f64>) {
    let vals = [u.f, u.m.x, u.m.y, u.m.z];
    let (mut h, mut a) = (Vec::with_capacity(INPUT_DIM), Vec::with_capacity(INPUT_DIM));
    for v in vals {
        let (hk, ak) = additive_step(opts.h0, v);
        h.push(hk);
        a.push(ak);
    }
    (h, a)
}

/// The Jacobian of `f(state, input)` with respect to the state tangent coordinates at `s`
/// (columns in [`crate::chart`] order, `12 + 4n`), through [`retract`].
pub fn jacobian_state<F>(
    f: F,
    s: &State,
    u: &Input,
    opts: &Options,
) -> Result<NumJacobian, ChartError>
where
    F: Fn(&State, &Input) -> Vec<f64>,
{
    try_jacobian_state(|s, u| Ok(f(s, u)), s, u, opts)
}

/// [`jacobian_state`] for a fallible `f` (e.g. a model evaluation returning `Result`); its error
/// type must absorb [`ChartError`].
pub fn try_jacobian_state<F, E>(
    f: F,
    s: &State,
    u: &Input,
    opts: &Options,
) -> Result<NumJacobian, E>
where
    F: Fn(&State, &Input) -> Result<Vec<f64>, E>,
    E: From<ChartError>,
{
    let (steps, scale) = state_steps_scales(s, opts)?;
    let g = |d: &[f64]| -> Result<Vec<f64>, E> { f(&retract(s, d)?, u) };
    core(g, &vec![0.0; steps.len()], &steps, &scale, opts)
}

/// The Jacobian of `f(state, input)` with respect to the input tangent `[df, dM]` at `u`.
pub fn jacobian_input<F>(
    f: F,
    s: &State,
    u: &Input,
    opts: &Options,
) -> Result<NumJacobian, ChartError>
where
    F: Fn(&State, &Input) -> Vec<f64>,
{
    try_jacobian_input(|s, u| Ok(f(s, u)), s, u, opts)
}

/// [`jacobian_input`] for a fallible `f`; its error type must absorb [`ChartError`].
pub fn try_jacobian_input<F, E>(
    f: F,
    s: &State,
    u: &Input,
    opts: &Options,
) -> Result<NumJacobian, E>
where
    F: Fn(&State, &Input) -> Result<Vec<f64>, E>,
    E: From<ChartError>,
{
    let (steps, scale) = input_steps_scales(u, opts);
    let g = |d: &[f64]| -> Result<Vec<f64>, E> { f(s, &retract_input(u, d)?) };
    core(g, &[0.0; INPUT_DIM], &steps, &scale, opts)
}

/// The point at time `t` of a curve on the manifold through `s` with the velocity given by the
/// kinematics and the accelerations `a` (`R exp(t hat(Omega))`, `exp(t hat(omega_i)) q_i`, ...).
pub fn tangent_curve(s: &State, a: &crate::model::Accel, t: f64) -> State {
    use crate::chart::exp_so3;
    State {
        x: s.x + s.v * t,
        v: s.v + a.xdd * t,
        r: s.r * exp_so3(&(s.omega_body * t)),
        omega_body: s.omega_body + a.omega_dot_body * t,
        q: s.q
            .iter()
            .zip(&s.omega)
            .map(|(q, w)| exp_so3(&(w * t)) * q)
            .collect(),
        omega: s
            .omega
            .iter()
            .zip(&a.omega_dot)
            .map(|(w, wd)| exp_so3(&(w * t)) * (w + wd * t))
            .collect(),
    }
}

/// Numerical linearization `(A, B)` at `(s, u)` of the vector field pulled back through the chart:
/// `F(delta, du) = d/dt local(s, flow_t(retract(s, delta)))` at `t = 0`, differentiated in `delta`
/// and `du` (both levels by Richardson-extrapolated central differences). `accel` is the model.
pub fn linearization<F, E>(
    accel: F,
    s: &State,
    u: &Input,
    opts: &Options,
) -> Result<(NumJacobian, NumJacobian), E>
where
    F: Fn(&State, &Input) -> Result<crate::model::Accel, E>,
    E: From<ChartError>,
{
    let n = s.q.len();
    let dim = tangent_dim(n);
    // The pulled-back field at a perturbed state and input.
    let field = |delta: &[f64], du: &[f64]| -> Result<Vec<f64>, E> {
        let s1 = retract(s, delta)?;
        let u1 = retract_input(u, du)?;
        let a = accel(&s1, &u1)?;
        let curve =
            |t: &[f64]| -> Result<Vec<f64>, E> { Ok(local(s, &tangent_curve(&s1, &a, t[0]))?) };
        let d = try_jacobian_vec(curve, &[0.0], &[opts.h0 / 4.0], &Options::default())?;
        Ok(d.value.column(0).iter().copied().collect())
    };
    let zero_u = [0.0; INPUT_DIM];
    let zero_s = vec![0.0; dim];
    let a = try_jacobian_vec(|d| field(d, &zero_u), &zero_s, &state_steps(s, opts)?, opts)?;
    let b = try_jacobian_vec(
        |du| field(&zero_s, du),
        &zero_u,
        &input_steps(u, opts),
        opts,
    )?;
    Ok((a, b))
}
