//! Runge–Kutta–Munthe-Kaas (RKMK) integrators on the lifted state space of [`crate::lie`], and a
//! plain ambient RK4 (with or without re-normalisation) to measure them against.
//!
//! RKMK: over one step, write the solution as `Y(t0 + t) = Y0 exp(theta(t))` with `theta` in the
//! algebra. Then `theta_dot = dexp^-1_{-theta}(xi(Y0 exp(theta)))`, an ODE on a vector space, is
//! solved by an explicit Runge–Kutta tableau from `theta(0) = 0`, and `Y1 = Y0 exp(theta_1)`. The
//! method has the order of the tableau when `dexp^-1` is exact, which it is here: on `so(3)`,
//! `dexp^-1_{-theta}(a) = a + theta x a / 2 + c(|theta|) theta x (theta x a)` in closed form, and
//! the vector parts are translations. Every update is a product with an exact rotation, so `R`,
//! the link frames and hence `|q_i| = 1`, `q_i . omega_i = 0` stay exact to rounding, whatever
//! the step.
//!
//! Tableaus: the classical RK4 (fixed step, `rkmk4`) and Dormand–Prince 5(4) (`rkmk45`, adaptive:
//! the difference of the fifth- and fourth-order `theta` is the local error estimate, measured in
//! the algebra at `Y0`; first-same-as-last, so an accepted step costs six evaluations).

use nalgebra::{Matrix3, Vector3};
use quadcable_verify::ambient::axpy;
use quadcable_verify::chart::hat;
use quadcable_verify::{Accel, State};

use crate::lie::{algebra_dim, dexpinv_all, idx_frame, idx_rate, nearest_rotation, LieState};

/// An explicit Runge–Kutta tableau, optionally with an embedded lower-order solution.
#[derive(Clone, Copy, Debug)]
pub struct Tableau {
    /// Short name (`rk4`, `dopri5`).
    pub name: &'static str,
    /// Nodes `c_i`.
    pub c: &'static [f64],
    /// Strictly lower-triangular coefficients, row `i` has `i` entries.
    pub a: &'static [&'static [f64]],
    /// Weights of the propagated solution.
    pub b: &'static [f64],
    /// Weights of the embedded solution (error estimate), if any.
    pub b_hat: Option<&'static [f64]>,
    /// Order of the propagated solution.
    pub order: u32,
    /// Whether the last stage is evaluated at the new point (first same as last).
    pub fsal: bool,
}

/// The classical fourth-order Runge–Kutta tableau.
pub const RK4: Tableau = Tableau {
    name: "rk4",
    c: &[0.0, 0.5, 0.5, 1.0],
    a: &[&[], &[0.5], &[0.0, 0.5], &[0.0, 0.0, 1.0]],
    b: &[1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0],
    b_hat: None,
    order: 4,
    fsal: false,
};

/// Dormand–Prince 5(4) (Hairer, Nørsett, Wanner, *Solving ODEs I*, Table 5.2).
pub const DOPRI5: Tableau = Tableau {
    name: "dopri5",
    c: &[0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0],
    a: &[
        &[],
        &[1.0 / 5.0],
        &[3.0 / 40.0, 9.0 / 40.0],
        &[44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0],
        &[
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
        ],
        &[
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
        ],
        &[
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
        ],
    ],
    b: &[
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
        0.0,
    ],
    b_hat: Some(&[
        5179.0 / 57600.0,
        0.0,
        7571.0 / 16695.0,
        393.0 / 640.0,
        -92097.0 / 339200.0,
        187.0 / 2100.0,
        1.0 / 40.0,
    ]),
    order: 5,
    fsal: true,
};

/// Every tableau of the simulator (the consistency test checks `c_i = sum_j a_ij` on each).
pub const TABLEAUS: [&Tableau; 2] = [&RK4, &DOPRI5];

/// The velocity of the lifted state in the algebra (body velocities of the rotational blocks):
/// `[v, xdd, Omega, Omega_dot, ([w_i; 0])_i, (P Q_i^T omega_dot_i)_i]`.
pub fn lie_velocity(y: &LieState, accel: &Accel) -> Vec<f64> {
    let n = y.links();
    let mut k = vec![0.0; algebra_dim(n)];
    k[0..3].copy_from_slice(y.v.as_slice());
    k[3..6].copy_from_slice(accel.xdd.as_slice());
    k[6..9].copy_from_slice(y.omega_body.as_slice());
    k[9..12].copy_from_slice(accel.omega_dot_body.as_slice());
    for i in 0..n {
        let f = idx_frame(i);
        k[f] = y.w[i][0];
        k[f + 1] = y.w[i][1];
        k[f + 2] = 0.0;
        let body = y.frames[i].transpose() * accel.omega_dot[i];
        let r = idx_rate(n, i);
        k[r] = body[0];
        k[r + 1] = body[1];
    }
    k
}

/// The outcome of one RKMK step.
#[derive(Clone, Debug)]
pub struct Step<A> {
    /// The new state.
    pub y: LieState,
    /// `theta - theta_hat` (propagated minus embedded), when the tableau has an embedded pair.
    pub error: Option<Vec<f64>>,
    /// The raw velocity and auxiliary output at the new state, for a first-same-as-last tableau.
    pub last: Option<(Vec<f64>, A)>,
}

fn combine(h: f64, coeffs: &[f64], ks: &[Vec<f64>], dim: usize) -> Vec<f64> {
    let mut out = vec![0.0; dim];
    for (c, k) in coeffs.iter().zip(ks) {
        if *c != 0.0 {
            for (o, v) in out.iter_mut().zip(k) {
                *o += h * c * v;
            }
        }
    }
    out
}

/// One RKMK step of size `h` from `y0`, whose velocity `k1` (the field at `y0`) is given.
/// `field` returns the raw algebra velocity ([`lie_velocity`]) and any auxiliary output.
pub fn rkmk_step<A, E, F>(
    tab: &Tableau,
    y0: &LieState,
    h: f64,
    k1: Vec<f64>,
    field: &mut F,
) -> Result<Step<A>, E>
where
    F: FnMut(&LieState) -> Result<(Vec<f64>, A), E>,
{
    rkmk_step_at(tab, y0, 0.0, h, k1, &mut |_, y: &LieState| field(y))
}

/// [`rkmk_step`] for a time-dependent field: stage `i` is evaluated at `t0 + c_i h`.
pub fn rkmk_step_at<A, E, F>(
    tab: &Tableau,
    y0: &LieState,
    t0: f64,
    h: f64,
    k1: Vec<f64>,
    field: &mut F,
) -> Result<Step<A>, E>
where
    F: FnMut(f64, &LieState) -> Result<(Vec<f64>, A), E>,
{
    let n = y0.links();
    let dim = algebra_dim(n);
    let stages = tab.b.len();
    let mut ks: Vec<Vec<f64>> = Vec::with_capacity(stages);
    ks.push(k1);
    let mut last = None;
    let mut y_last = None;
    for i in 1..stages {
        let theta = combine(h, tab.a[i], &ks, dim);
        let yi = y0.exp_act(&theta);
        // The last stage of a first-same-as-last tableau is the step's end, exactly.
        let ti = if tab.c[i] == 1.0 {
            t0 + h
        } else {
            t0 + tab.c[i] * h
        };
        #[cfg(feature = "faults")]
        let ti = if crate::fault::active() == crate::fault::IntegratorFault::StageTimeAtStart {
            t0
        } else {
            ti
        };
        let (raw, aux) = field(ti, &yi)?;
        let mut k = raw.clone();
        dexpinv_all(n, &theta, &mut k);
        ks.push(k);
        if tab.fsal && i == stages - 1 {
            last = Some((raw, aux));
            y_last = Some(yi);
        }
    }
    let theta = combine(h, tab.b, &ks, dim);
    let y = match y_last {
        Some(y) => y,
        None => y0.exp_act(&theta),
    };
    let error = tab.b_hat.map(|bh| {
        let th = combine(h, bh, &ks, dim);
        theta.iter().zip(&th).map(|(a, b)| a - b).collect()
    });
    Ok(Step { y, error, last })
}

/// The RMS of the error estimate `err` scaled per component by `atol + rtol |y|` (`|y|` the
/// larger of the two states' component; 1 for the rotation vectors of `R` and the link frames).
pub fn error_norm(y0: &LieState, y1: &LieState, err: &[f64], rtol: f64, atol: f64) -> f64 {
    let n = y0.links();
    let mut sum = 0.0;
    let mut add = |e: f64, scale: f64| {
        let s = atol + rtol * scale;
        sum += (e / s) * (e / s);
    };
    for k in 0..3 {
        add(err[k], y0.x[k].abs().max(y1.x[k].abs()));
        add(err[3 + k], y0.v[k].abs().max(y1.v[k].abs()));
        add(err[6 + k], 1.0);
        add(
            err[9 + k],
            y0.omega_body[k].abs().max(y1.omega_body[k].abs()),
        );
    }
    for i in 0..n {
        for k in 0..3 {
            add(err[idx_frame(i) + k], 1.0);
        }
        for k in 0..2 {
            add(
                err[idx_rate(n, i) + k],
                y0.w[i][k].abs().max(y1.w[i][k].abs()),
            );
        }
    }
    (sum / algebra_dim(n) as f64).sqrt()
}

/// Step-size factor after a step with scaled error `err` for a pair whose lower order is `q`:
/// `0.9 err^(-1/(q+1))`, clipped to `[0.2, 5]`.
pub fn step_factor(err: f64, q: u32) -> f64 {
    if err == 0.0 {
        return 5.0;
    }
    (0.9 * err.powf(-1.0 / (q as f64 + 1.0))).clamp(0.2, 5.0)
}

/// `steps` fixed RKMK steps of size `duration / steps` (the auxiliary output is discarded).
pub fn integrate_fixed<A, E, F>(
    tab: &Tableau,
    y0: &LieState,
    duration: f64,
    steps: usize,
    field: &mut F,
) -> Result<LieState, E>
where
    F: FnMut(&LieState) -> Result<(Vec<f64>, A), E>,
{
    let h = duration / steps as f64;
    let mut y = y0.clone();
    let mut k1: Option<Vec<f64>> = None;
    for _ in 0..steps {
        let k = match k1.take() {
            Some(k) => k,
            None => field(&y)?.0,
        };
        let step = rkmk_step(tab, &y, h, k, field)?;
        y = step.y;
        k1 = step.last.map(|(k, _)| k);
    }
    Ok(y)
}

/// The ambient time derivative of a state given its accelerations:
/// `(v, xdd, R hat(Omega), Omega_dot, omega_i x q_i, omega_dot_i)`.
fn ambient_rate(s: &State, a: &Accel) -> State {
    State {
        x: s.v,
        v: a.xdd,
        r: s.r * hat(&s.omega_body),
        omega_body: a.omega_dot_body,
        q: s.q.iter().zip(&s.omega).map(|(q, w)| w.cross(q)).collect(),
        omega: a.omega_dot.clone(),
    }
}

/// Projects an ambient state back onto the manifold: `q_i / |q_i|`, `omega_i` minus its
/// component along `q_i`, and `R` replaced by its nearest rotation.
pub fn renormalize(s: &State) -> State {
    let q: Vec<Vector3<f64>> = s.q.iter().map(|q| q / q.norm()).collect();
    let omega = q
        .iter()
        .zip(&s.omega)
        .map(|(q, w)| w - q * q.dot(w))
        .collect();
    State {
        x: s.x,
        v: s.v,
        r: nearest_rotation(&s.r),
        omega_body: s.omega_body,
        q,
        omega,
    }
}

/// One classical RK4 step on the ambient coordinates `(x, v, R, Omega, q_i, omega_i)` in
/// `R^(18 + 6n)`, optionally followed by [`renormalize`] (the usual practice this crate is
/// measured against).
pub fn ambient_rk4_step<E, F>(s: &State, h: f64, renorm: bool, accel: &mut F) -> Result<State, E>
where
    F: FnMut(&State) -> Result<Accel, E>,
{
    let k1 = ambient_rate(s, &accel(s)?);
    let s2 = axpy(s, h / 2.0, &k1);
    let k2 = ambient_rate(&s2, &accel(&s2)?);
    let s3 = axpy(s, h / 2.0, &k2);
    let k3 = ambient_rate(&s3, &accel(&s3)?);
    let s4 = axpy(s, h, &k3);
    let k4 = ambient_rate(&s4, &accel(&s4)?);
    let mut out = axpy(s, h / 6.0, &k1);
    out = axpy(&out, h / 3.0, &k2);
    out = axpy(&out, h / 3.0, &k3);
    out = axpy(&out, h / 6.0, &k4);
    Ok(if renorm { renormalize(&out) } else { out })
}

/// Deviations of an ambient state from the manifold.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ManifoldError {
    /// `max_i | |q_i| - 1 |`.
    pub unit: f64,
    /// `max_i |q_i . omega_i| / max(1, |omega_i|)`.
    pub tangent: f64,
    /// `||R^T R - I||_F`.
    pub rotation: f64,
}

impl ManifoldError {
    /// Measures `s`.
    pub fn of(s: &State) -> Self {
        let unit =
            s.q.iter()
                .map(|q| (q.norm() - 1.0).abs())
                .fold(0.0, f64::max);
        let tangent =
            s.q.iter()
                .zip(&s.omega)
                .map(|(q, w)| q.dot(w).abs() / w.norm().max(1.0))
                .fold(0.0, f64::max);
        let rotation = (s.r.transpose() * s.r - Matrix3::identity()).norm();
        ManifoldError {
            unit,
            tangent,
            rotation,
        }
    }

    /// The componentwise maximum of two measurements.
    pub fn max(self, o: Self) -> Self {
        ManifoldError {
            unit: self.unit.max(o.unit),
            tangent: self.tangent.max(o.tangent),
            rotation: self.rotation.max(o.rotation),
        }
    }
}

/// A distance between two ambient states for convergence tests: the largest of the component
/// differences of `x, v, R, Omega, q_i, omega_i` (max norm).
pub fn state_distance(a: &State, b: &State) -> f64 {
    let mut d: f64 = 0.0;
    let mut upd = |x: f64| d = d.max(x.abs());
    for k in 0..3 {
        upd(a.x[k] - b.x[k]);
        upd(a.v[k] - b.v[k]);
        upd(a.omega_body[k] - b.omega_body[k]);
    }
    for (x, y) in a.r.iter().zip(b.r.iter()) {
        upd(x - y);
    }
    for (p, q) in a.q.iter().zip(&b.q) {
        for k in 0..3 {
            upd(p[k] - q[k]);
        }
    }
    for (p, q) in a.omega.iter().zip(&b.omega) {
        for k in 0..3 {
            upd(p[k] - q[k]);
        }
    }
    d
}
