//! The flat map of `docs/trajectory-json.md` at one time: the payload and heading jets from a
//! trajectory in closed form, the generated flat map (compiled, or any evaluator of
//! [`crate::functions`]), and the decoded output (state, inputs, tensions, the tracking
//! controller's reference). Shared by tracking scenarios, waypoint plans and `quadcable flat`.

use nalgebra::{Matrix3, Vector3};
use quadcable_generated::flat_map_len;
use quadcable_verify::case::slice_state_len;
use quadcable_verify::trajectory::{Heading, Trajectory};
use quadcable_verify::{Input, State};

use crate::functions::{Functions, Generated};

/// Order of the payload jet the flat map reads for `n` links, `2n + 4`.
pub const fn flat_order(n: usize) -> usize {
    2 * n + 4
}

/// The flat state and inputs at one time.
#[derive(Clone, Debug, PartialEq)]
pub struct FlatPoint {
    /// The state `(x, v, R, Omega, q_i, omega_i)`.
    pub state: State,
    /// The inputs `(f, M)`.
    pub input: Input,
    /// Link tensions `T_1..T_n`.
    pub tension: Vec<f64>,
    /// `Omega_dot`.
    pub omega_dot: Vector3<f64>,
    /// The tracking controller's reference slice (`30 + 12 n` values, `reference_len`).
    pub reference: Vec<f64>,
}

/// Why the flat map has no flat state at a time.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FlatFailure {
    /// Link `link` (1-based) would be slack (`T_i <= 0`).
    #[error("link {link} is slack (T_{link} <= 0): no flat state")]
    Slack {
        /// 1-based link index.
        link: usize,
    },
    /// The thrust vanishes.
    #[error("the thrust vanishes (f R e3 = 0): no attitude")]
    Thrust,
    /// The heading is parallel to `b3`.
    #[error("the heading b1d is parallel to b3: no attitude")]
    Heading,
    /// A jet or an output is not finite.
    #[error("{0} is not finite")]
    NonFinite(String),
    /// The evaluator refused its arguments.
    #[error("{0}")]
    Evaluator(String),
}

/// `[x_n, x_n', ..., x_n^(2n+4)]` at `t`, flattened (`3 (2n + 5)` values, the layout of
/// `payload_jets_len`).
pub fn payload_jets(tr: &Trajectory, t: f64, n: usize) -> Result<Vec<f64>, FlatFailure> {
    let d = tr.derivatives(t, flat_order(n));
    for (k, v) in d.iter().enumerate() {
        if v.iter().any(|x| !x.is_finite()) {
            return Err(FlatFailure::NonFinite(format!(
                "the payload derivative of order {k}"
            )));
        }
    }
    Ok(d.into_iter().flatten().collect())
}

/// `[b1d, b1d', b1d'']` at `t`, flattened.
pub fn heading_jets(h: &Heading, t: f64) -> [f64; 9] {
    let d = h.derivatives(t, 2);
    let mut out = [0.0; 9];
    for k in 0..3 {
        out[3 * k..3 * k + 3].copy_from_slice(&d[k]);
    }
    out
}

/// Decodes the flat map's output `[status, state, f, M, T_1..n, Omega_dot, reference]`
/// (`flat_map_len(n)` values, status 0 ok, 1 thrust, 2 heading, `3 + i` link `i` slack).
pub fn decode(n: usize, out: &[f64]) -> Result<FlatPoint, FlatFailure> {
    if out.len() != flat_map_len(n) {
        return Err(FlatFailure::Evaluator(format!(
            "flat map output has {} values, expected {}",
            out.len(),
            flat_map_len(n)
        )));
    }
    let status = out[0];
    if status != 0.0 {
        return Err(if status == 1.0 {
            FlatFailure::Thrust
        } else if status == 2.0 {
            FlatFailure::Heading
        } else if status >= 3.0 && status.fract() == 0.0 {
            FlatFailure::Slack {
                link: status as usize - 2,
            }
        } else {
            FlatFailure::Evaluator(format!("unknown flat map status {status}"))
        });
    }
    if let Some(k) = out.iter().position(|v| !v.is_finite()) {
        return Err(FlatFailure::NonFinite(format!("flat map output [{k}]")));
    }
    let s = &out[1..1 + slice_state_len(n)];
    let v = |k: usize| Vector3::new(s[k], s[k + 1], s[k + 2]);
    let state = State {
        x: v(0),
        v: v(3),
        r: Matrix3::from_fn(|r, c| s[6 + 3 * r + c]),
        omega_body: v(15),
        q: (0..n).map(|i| v(18 + 3 * i)).collect(),
        omega: (0..n).map(|i| v(18 + 3 * n + 3 * i)).collect(),
    };
    let rest = &out[1 + slice_state_len(n)..];
    let input = Input {
        f: rest[0],
        m: Vector3::new(rest[1], rest[2], rest[3]),
    };
    let tension = rest[4..4 + n].to_vec();
    let omega_dot = Vector3::new(rest[4 + n], rest[5 + n], rest[6 + n]);
    let reference = rest[7 + n..].to_vec();
    Ok(FlatPoint {
        state,
        input,
        tension,
        omega_dot,
        reference,
    })
}

/// The generated flat map at `t` (`params` in the slice layout), compiled.
pub fn flat_point(
    n: usize,
    params: &[f64],
    tr: &Trajectory,
    heading: &Heading,
    t: f64,
) -> Result<FlatPoint, FlatFailure> {
    match Functions::compiled(n).get() {
        Some(f) => flat_point_with(f, n, params, tr, heading, t),
        None => Err(FlatFailure::Evaluator(format!(
            "no compiled flat map for n = {n} links"
        ))),
    }
}

/// The flat map at `t` evaluated by `f` (the functions of `n` links).
pub fn flat_point_with(
    f: &dyn Generated,
    n: usize,
    params: &[f64],
    tr: &Trajectory,
    heading: &Heading,
    t: f64,
) -> Result<FlatPoint, FlatFailure> {
    let payload = payload_jets(tr, t, n)?;
    let b1d = heading_jets(heading, t);
    let mut out = vec![0.0; flat_map_len(n)];
    f.flat_map(params, &payload, &b1d, &mut out)
        .map_err(|e| FlatFailure::Evaluator(format!("the flat map: {e}")))?;
    decode(n, &out)
}

/// The compiled flat map of `n` links in its layout (a degeneracy is in the status, not an
/// error).
pub fn generated_layout(
    n: usize,
    params: &[f64],
    payload: &[f64],
    b1d: &[f64; 9],
) -> Result<Vec<f64>, String> {
    let functions = Functions::compiled(n);
    let f = functions
        .get()
        .ok_or_else(|| format!("no compiled flat map for n = {n} links"))?;
    let mut out = vec![0.0; flat_map_len(n)];
    f.flat_map(params, payload, b1d, &mut out)
        .map_err(|e| format!("the flat map: {e}"))?;
    Ok(out)
}
