//! Results in the case-JSON format: the accelerations and tensions of one case, and the extras
//! that depend on the state only (energies, linear momentum, payload position; computed by
//! [`Extras::compute`], which lives in [`crate::energy`]).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::model::Accel;

/// Energies of a state, eqs. (KE), (PE).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnergyJson {
    /// Kinetic energy `T`, eq. (KE).
    pub kinetic: f64,
    /// Potential energy `V`, eq. (PE).
    pub potential: f64,
    /// `T + V`.
    pub total: f64,
}

/// Extra outputs that depend on the state only: energies, linear momentum, payload position.
#[derive(Clone, Debug, PartialEq)]
pub struct Extras {
    /// Energies.
    pub energy: EnergyJson,
    /// Linear momentum `p = M00 v + sum M0i qdot_i`.
    pub momentum: Vector3<f64>,
    /// Payload position `x_n = x + sum l_i q_i`.
    pub payload_position: Vector3<f64>,
}

/// One evaluation result as in the format: required fields, then optional extras.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResultJson {
    /// Quadrotor acceleration.
    pub xdd: [f64; 3],
    /// Body angular acceleration, eq. (Wdot).
    #[serde(rename = "Omega_dot")]
    pub omega_dot_body: [f64; 3],
    /// Link angular accelerations.
    pub omega_dot: Vec<[f64; 3]>,
    /// Second derivatives of the link directions.
    pub qdd: Vec<[f64; 3]>,
    /// Link tensions.
    pub tension: Vec<f64>,
    /// Energies (extra).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub energy: Option<EnergyJson>,
    /// Linear momentum (extra).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub momentum: Option<[f64; 3]>,
    /// Payload position (extra).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub payload_position: Option<[f64; 3]>,
}

impl ResultJson {
    /// Builds the result of one case from accelerations and optional extras.
    pub fn new(accel: &Accel, extras: Option<&Extras>) -> Self {
        Self {
            xdd: accel.xdd.into(),
            omega_dot_body: accel.omega_dot_body.into(),
            omega_dot: accel.omega_dot.iter().map(|&w| w.into()).collect(),
            qdd: accel.qdd.iter().map(|&q| q.into()).collect(),
            tension: accel.tension.clone(),
            energy: extras.map(|e| e.energy),
            momentum: extras.map(|e| e.momentum.into()),
            payload_position: extras.map(|e| e.payload_position.into()),
        }
    }
}

/// The result of one case as a JSON value (`{"xdd","Omega_dot","omega_dot","qdd","tension"}` plus
/// extras when given).
pub fn result_json(accel: &Accel, extras: Option<&Extras>) -> Value {
    // Serialising plain arrays of finite-or-not f64 cannot fail; non-finite numbers become null.
    serde_json::to_value(ResultJson::new(accel, extras)).unwrap_or(Value::Null)
}
