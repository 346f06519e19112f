//! Plain data types of the reference model: parameters, state, input and accelerations.
//!
//! Conventions are the paper's (Section II) and `docs/case-json.md`: `e3` points down
//! along gravity, the thrust is `-f R e3`, `R` maps body to inertial vectors, `Omega` is in the
//! body frame, `q_i` points from the quadrotor toward the payload and `omega_i` is the link's
//! inertial angular velocity with `q_i . omega_i = 0`.

use nalgebra::{Matrix3, Vector3};

/// Physical parameters of the quadrotor and of the `n` cable links.
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    /// Quadrotor mass `m` (kg).
    pub m: f64,
    /// Quadrotor inertia `J` in the body frame (kg m^2), symmetric positive definite.
    pub j: Matrix3<f64>,
    /// Gravity acceleration `g` (m/s^2), along `+e3`.
    pub g: f64,
    /// Point masses `m_i` at the outboard end of each link (kg); `m_n` is the payload.
    pub mi: Vec<f64>,
    /// Link lengths `l_i` (m).
    pub li: Vec<f64>,
}

/// A point of `R^3 x SO(3) x (TS^2)^n` with the quadrotor velocities.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    /// Quadrotor position `x` (inertial).
    pub x: Vector3<f64>,
    /// Quadrotor velocity `v = x_dot` (inertial).
    pub v: Vector3<f64>,
    /// Attitude `R`, body to inertial.
    pub r: Matrix3<f64>,
    /// Body angular velocity `Omega`.
    pub omega_body: Vector3<f64>,
    /// Link directions `q_i`, unit vectors.
    pub q: Vec<Vector3<f64>>,
    /// Link angular velocities `omega_i` (inertial), `q_i . omega_i = 0`.
    pub omega: Vec<Vector3<f64>>,
}

/// Control input: thrust magnitude `f` and body moment `M`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Input {
    /// Total thrust magnitude `f` (N); the force is `-f R e3`.
    pub f: f64,
    /// Moment `M` in the body frame (N m).
    pub m: Vector3<f64>,
}

/// Outputs of the forward dynamics.
#[derive(Clone, Debug, PartialEq)]
pub struct Accel {
    /// Quadrotor acceleration `x_ddot`.
    pub xdd: Vector3<f64>,
    /// Body angular acceleration `Omega_dot`, eq. (Wdot).
    pub omega_dot_body: Vector3<f64>,
    /// Link angular accelerations `omega_dot_i`, perpendicular to `q_i`.
    pub omega_dot: Vec<Vector3<f64>>,
    /// Second derivatives `q_ddot_i` of the link directions.
    pub qdd: Vec<Vector3<f64>>,
    /// Axial link forces `T_i`, positive when the link pulls its ends together.
    pub tension: Vec<f64>,
}

impl Params {
    /// Number of links `n`.
    pub fn links(&self) -> usize {
        self.mi.len()
    }
}

impl State {
    /// Number of links `n`.
    pub fn links(&self) -> usize {
        self.q.len()
    }
}
