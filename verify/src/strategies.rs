//! Public proptest strategies for parameters, on-manifold states and inputs, shared by the test
//! crates of the workspace.
//!
//! Every value is built from proptest ranges through `prop_map`, so failures shrink to readable
//! counterexamples: masses and lengths shrink to 1, `J` to `0.01 I`, rotations to the identity,
//! link directions to `e3`, rates and velocities to zero, fold angles to 0.1 rad.

use std::f64::consts::PI;
use std::ops::RangeInclusive;

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use proptest::collection::vec;
use proptest::prelude::*;

use crate::chart::{exp_so3, tangent_basis};
use crate::model::{Input, Params, State};

/// Gravity used by every generated parameter set (m/s^2).
pub const G: f64 = 9.81;
/// Largest link angular rate `|omega_i|` drawn (rad/s).
pub const MAX_LINK_RATE: f64 = 30.0;
/// Largest component of `x` drawn (m).
pub const MAX_POSITION: f64 = 10.0;
/// Largest component of `v` (m/s) and of `Omega` (rad/s) drawn; norms reach about 10.
pub const MAX_RATE_COMPONENT: f64 = 6.0;

/// `10^e` for `e` uniform in `[lo, hi]`: a log-uniform draw in `[10^lo, 10^hi]`.
fn log_uniform(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (lo..=hi).prop_map(|e| 10f64.powf(e))
}

fn vector(bound: f64) -> impl Strategy<Value = Vector3<f64>> {
    (-bound..=bound, -bound..=bound, -bound..=bound).prop_map(|(a, b, c)| Vector3::new(a, b, c))
}

/// Uniformly distributed rotation matrices (Shoemake's unit quaternion from three uniforms).
pub fn rotation() -> impl Strategy<Value = Matrix3<f64>> {
    (0.0..=1.0f64, 0.0..1.0f64, 0.0..1.0f64).prop_map(|(u1, u2, u3)| {
        let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
        let (t2, t3) = (2.0 * PI * u2, 2.0 * PI * u3);
        let quat = Quaternion::new(a * t2.cos(), a * t2.sin(), b * t3.sin(), b * t3.cos());
        UnitQuaternion::from_quaternion(quat)
            .to_rotation_matrix()
            .into_inner()
    })
}

/// Unit vectors uniformly distributed on the sphere (shrinking to `e3`).
pub fn unit_vector() -> impl Strategy<Value = Vector3<f64>> {
    (0.0..=1.0f64, 0.0..1.0f64).prop_map(|(u, t)| sphere_point(u, t))
}

fn sphere_point(u: f64, t: f64) -> Vector3<f64> {
    let c = 1.0 - 2.0 * u;
    let s = 2.0 * (u * (1.0 - u)).max(0.0).sqrt();
    let phi = 2.0 * PI * t;
    Vector3::new(s * phi.cos(), s * phi.sin(), c).normalize()
}

/// A rate of magnitude `r` along direction `psi` in the plane perpendicular to `q`.
fn perpendicular(q: &Vector3<f64>, r: f64, psi: f64) -> Vector3<f64> {
    let (b1, b2) = tangent_basis(q);
    let w = (b1 * psi.cos() + b2 * psi.sin()) * r;
    w - q * q.dot(&w)
}

/// `(rate magnitude, direction angle)` of one link's angular velocity.
fn link_rate() -> impl Strategy<Value = (f64, f64)> {
    (0.0..=MAX_LINK_RATE, 0.0..(2.0 * PI))
}

/// Parameters with exactly `n` links (see [`params`] for the distributions).
pub fn params_n(n: usize) -> impl Strategy<Value = Params> {
    let lmin = 0.05f64.log10();
    let lmax = 5.0f64.log10();
    (
        log_uniform(-1.0, 1.0),
        rotation(),
        log_uniform(-3.0, -2.0),
        (0.0..=1.0f64, 0.0..=1.0f64, 0.0..=1.0f64),
        vec(log_uniform(-2.0, 0.0), n),
        vec(log_uniform(lmin, lmax), n),
    )
        .prop_map(|(m, q, base, (r1, r2, r3), mi, li)| {
            let d = Vector3::new(10f64.powf(r1), 10f64.powf(r2), 10f64.powf(r3)) * base;
            let j = q * Matrix3::from_diagonal(&d) * q.transpose();
            Params {
                m,
                j: (j + j.transpose()) * 0.5,
                g: G,
                mi,
                li,
            }
        })
}

/// Parameters with `n` links, `n` drawn from `n` (an empty range means its start): `m`
/// log-uniform in `[0.1, 10]`, `J = Q diag(d) Q^T` with `Q` uniform and `d` in `[1e-3, 1e-1]`,
/// condition number at most 10, `g = 9.81`, `m_i` log-uniform in `[0.01, 1]`, `l_i` in `[0.05, 5]`.
pub fn params(n: RangeInclusive<usize>) -> impl Strategy<Value = Params> {
    links(n).prop_flat_map(params_n)
}

fn links(n: RangeInclusive<usize>) -> RangeInclusive<usize> {
    let (a, b) = (*n.start(), *n.end());
    a..=b.max(a)
}

fn assemble(
    x: Vector3<f64>,
    v: Vector3<f64>,
    r: Matrix3<f64>,
    omega_body: Vector3<f64>,
    q: Vec<Vector3<f64>>,
    rates: &[(f64, f64)],
) -> State {
    let omega = q
        .iter()
        .zip(rates)
        .map(|(qi, &(r, psi))| perpendicular(qi, r, psi))
        .collect();
    State {
        x,
        v,
        r,
        omega_body,
        q,
        omega,
    }
}

/// Generic on-manifold states with `n` links: `x` within 10 m, `v` and `Omega` components within
/// 6, `R` uniform, `q_i` uniform on the sphere, `omega_i` perpendicular to `q_i` with `|omega_i|`
/// up to 30 rad/s.
pub fn state(n: usize) -> impl Strategy<Value = State> {
    (
        vector(MAX_POSITION),
        vector(MAX_RATE_COMPONENT),
        rotation(),
        vector(MAX_RATE_COMPONENT),
        vec((unit_vector(), link_rate()), n),
    )
        .prop_map(|(x, v, r, w, links)| {
            let (q, rates): (Vec<_>, Vec<_>) = links.into_iter().unzip();
            assemble(x, v, r, w, q, &rates)
        })
}

/// Nearly folded states: as [`state`], but every `q_{i+1}` is within an angle log-uniform in
/// `[1e-3, 0.1]` rad of `-q_i` (a zig-zag cable); for `n = 1` a generic state.
pub fn near_folded_state(n: usize) -> impl Strategy<Value = State> {
    (
        vector(MAX_POSITION),
        vector(MAX_RATE_COMPONENT),
        rotation(),
        vector(MAX_RATE_COMPONENT),
        unit_vector(),
        vec(
            (log_uniform(-3.0, -1.0), 0.0..(2.0 * PI)),
            n.saturating_sub(1),
        ),
        vec(link_rate(), n),
    )
        .prop_map(move |(x, v, r, w, q1, folds, rates)| {
            let mut q = Vec::with_capacity(n);
            if n > 0 {
                q.push(q1);
            }
            for (angle, psi) in folds {
                let prev = q.last().copied().unwrap_or(q1);
                let back = -prev;
                let axis = perpendicular(&back, angle, psi);
                q.push((exp_so3(&axis) * back).normalize());
            }
            assemble(x, v, r, w, q, &rates)
        })
}

/// The hanging equilibrium of `p`: `x = 0`, `R = I`, `q_i = e3`, zero velocities, and the input
/// `f = (m + sum m_i) g`, `M = 0` that holds it.
pub fn hanging_equilibrium(p: &Params) -> (State, Input) {
    let total = p.m + p.mi.iter().sum::<f64>();
    (
        crate::linear::prop2::hanging_state(p.links()),
        Input {
            f: total * p.g,
            m: Vector3::zeros(),
        },
    )
}

/// Inputs independent of any parameters: `f` in `[0, 100]` N, `M` components in `[-1, 1]` N m.
pub fn input() -> impl Strategy<Value = Input> {
    (0.0..=100.0f64, vector(1.0)).prop_map(|(f, m)| Input { f, m })
}

/// Inputs scaled to `p`: `f` between 0 and twice the total weight (shrinking to the weight), `M`
/// components within `1e2 * max J_kk` N m (angular accelerations up to ~100 rad/s^2 per axis).
pub fn input_for(p: &Params) -> impl Strategy<Value = Input> {
    let weight = (p.m + p.mi.iter().sum::<f64>()) * p.g;
    let jmax = p.j.diagonal().max();
    (-1.0..=1.0f64, vector(1e2 * jmax)).prop_map(move |(s, m)| Input {
        f: weight * (1.0 + s),
        m,
    })
}

/// Complete cases `(params, state, input)` with `n` drawn from `n`: generic states (weight 3),
/// near-folded states (weight 2) with inputs from [`input_for`], and exact hanging equilibria
/// (weight 1) with their equilibrium input.
pub fn case(n: RangeInclusive<usize>) -> impl Strategy<Value = (Params, State, Input)> {
    links(n).prop_flat_map(|n| {
        params_n(n).prop_flat_map(move |p| {
            let eq = hanging_equilibrium(&p);
            let generic = (state(n), input_for(&p));
            let folded = (near_folded_state(n), input_for(&p));
            prop_oneof![3 => generic, 2 => folded, 1 => Just(eq)]
                .prop_map(move |(s, u)| (p.clone(), s, u))
        })
    })
}

/// States a flight controller meets: `R` within 45 degrees of hover, links within 60 degrees of
/// hanging (`q_i . e3 >= 1/2`), `|omega_i|` up to 5 rad/s, `Omega` components up to 2 rad/s, `v`
/// up to 3 m/s. Used to bound the error of single-precision code where it is meant to run.
pub fn flight_state(n: usize) -> impl Strategy<Value = State> {
    let tilt = (0.0..=(PI / 4.0), 0.0..(2.0 * PI))
        .prop_map(|(angle, psi)| exp_so3(&(Vector3::new(psi.cos(), psi.sin(), 0.0) * angle)));
    let link = (
        0.0..=(PI / 3.0),
        0.0..(2.0 * PI),
        0.0..=5.0f64,
        0.0..(2.0 * PI),
    );
    (
        vector(MAX_POSITION),
        vector(3.0),
        tilt,
        (0.0..(2.0 * PI)).prop_map(|yaw| exp_so3(&(Vector3::z() * yaw))),
        vector(2.0),
        vec(link, n),
    )
        .prop_map(|(x, v, tilt, yaw, w, links)| {
            let q: Vec<Vector3<f64>> = links
                .iter()
                .map(|&(angle, psi, _, _)| {
                    exp_so3(&(Vector3::new(psi.cos(), psi.sin(), 0.0) * angle)) * Vector3::z()
                })
                .collect();
            let rates: Vec<(f64, f64)> = links.iter().map(|&(_, _, r, psi)| (r, psi)).collect();
            assemble(x, v, tilt * yaw, w, q, &rates)
        })
}

/// Flight cases: [`flight_state`] with inputs from [`input_for`].
pub fn flight_case(n: usize) -> impl Strategy<Value = (Params, State, Input)> {
    params_n(n).prop_flat_map(move |p| {
        (flight_state(n), input_for(&p)).prop_map(move |(s, u)| (p.clone(), s, u))
    })
}
