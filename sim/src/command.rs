//! The controller's output: the command `(f, M)` with the intermediate values the figures and
//! the CSV show, and whether the commanded attitude was defined. Shared by the proposed
//! controller's closed loop ([`crate::plant`]) and the payload-blind baseline
//! ([`crate::baseline`]). The baseline depends on this module only, so that `plant`, which
//! calls the baseline, and the baseline do not import each other.

use nalgebra::{Matrix3, Vector3};
use quadcable_verify::Input;

/// Whether the commanded attitude was defined.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CommandStatus {
    /// Normal operation.
    Ok,
    /// `|A|` (nearly) zero: attitude held, body rate damped.
    ThrustDegenerate,
    /// `b1d` parallel to `b3c`: attitude held, body rate damped.
    HeadingDegenerate,
}

/// A controller output with the intermediate values the figures show.
#[derive(Clone, Debug, PartialEq)]
pub struct Command {
    /// Thrust magnitude `f`.
    pub f: f64,
    /// Body moment `M`.
    pub moment: Vector3<f64>,
    /// Ideal force `A` (zero for the zero-input controller).
    pub a: Vector3<f64>,
    /// Commanded attitude `R_c`.
    pub r_c: Matrix3<f64>,
    /// Commanded angular velocity `Omega_c`.
    pub omega_c: Vector3<f64>,
    /// Its derivative `Omega_c_dot`.
    pub omega_c_dot: Vector3<f64>,
    /// Attitude error `e_R`.
    pub e_r: Vector3<f64>,
    /// Angular-velocity error `e_Omega`.
    pub e_omega: Vector3<f64>,
    /// Whether the command was regular.
    pub status: CommandStatus,
}

impl Command {
    /// The input `(f, M)`.
    pub fn input(&self) -> Input {
        Input {
            f: self.f,
            m: self.moment,
        }
    }
}
