//! The fixed API items of a module: its dimensions and the types of its states, inputs and
//! outputs (the same at every `n`, sized by the constants).

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

use super::ScalarType;

/// `LINKS`, the dimensions and `Real`.
pub(super) fn constants(n: usize, scalar: ScalarType) -> TokenStream {
    let (dim, adim) = crate::system::dims(n);
    let lit = Literal::usize_unsuffixed;
    let (n_lit, dim_lit, adim_lit) = (lit(n), lit(dim), lit(adim));
    let order = lit(crate::flat::flat_order(n));
    let ty = format_ident!("{}", scalar.name());
    quote! {
        /// Number of cable links this module is specialized for.
        pub const LINKS: usize = #n_lit;
        /// Dimension of the state tangent space, `12 + 4 n`.
        pub const STATE_DIM: usize = #dim_lit;
        /// Dimension of the input `(f, M)`.
        pub const INPUT_DIM: usize = 4;
        /// Number of forward-dynamics outputs, `6 + 7 n`.
        pub const ACCEL_DIM: usize = #adim_lit;
        /// Order of the payload jet the flat map reads, `2 n + 4`.
        pub const FLAT_ORDER: usize = #order;

        /// The scalar type of this module.
        pub type Real = #ty;
    }
}

/// `State`, `Input`, `Accel`, `Jacobians`, `Linearization`, the controller's types and the
/// flat map's.
pub(super) fn types() -> TokenStream {
    let (state, matrices, control) = (state_types(), matrix_types(), control_types());
    let flat = flat_types();
    quote! {
        #state
        #matrices
        #control
        #flat
    }
}

/// `FlatInput`, `Reference`, `Flat` and `FlatMapError`.
fn flat_types() -> TokenStream {
    quote! {
        /// What the flat map reads: the payload position's derivatives and the heading's
        /// (raw derivatives, not Taylor coefficients).
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct FlatInput {
            /// `x_n, x_n', ..., x_n^(2n+4)`: the payload (the last point mass).
            pub payload: [[Real; 3]; FLAT_ORDER + 1],
            /// `b1d, b1d', b1d''`: the desired heading (any length but zero, not along `b3`).
            pub b1d: [[Real; 3]; 3],
        }

        /// What the tracking controller follows: the quadrotor position's derivatives `0..3`,
        /// the link directions' `0..3`, the ideal force `A = -f R e3`'s `0..2` and the
        /// heading's `0..2` (raw derivatives; [`Model::flat_map`] computes them).
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Reference {
            /// `x, x', x'', x'''` of the quadrotor.
            pub x: [[Real; 3]; 4],
            /// Per link, `q_i, q_i', q_i'', q_i'''`.
            pub q: [[[Real; 3]; 4]; LINKS],
            /// `A, A', A''`, `A = -f R e3` the force of the thrust.
            pub a: [[Real; 3]; 3],
            /// `b1d, b1d', b1d''`.
            pub b1d: [[Real; 3]; 3],
        }

        /// The flat map's outputs.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Flat {
            /// The state on the trajectory.
            pub state: State,
            /// The inputs that keep it there: `f = |W|`, `M = J Omega_dot + Omega x J Omega`.
            pub input: Input,
            /// Link tensions `T_i = |F_i|`.
            pub tension: [Real; LINKS],
            /// `Omega_dot = vee(R^T R'')`.
            pub big_omega_dot: [Real; 3],
            /// The reference of [`Model::track`].
            pub reference: Reference,
        }

        /// Why the trajectory has no flat state (thresholds relative to the weight carried).
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub enum FlatMapError {
            /// Link `link` (0-based) would be slack: `|F_i| < 1e-6 (sum_{j>=i} m_j) g`.
            Slack {
                /// The link, 0-based.
                link: usize,
            },
            /// The thrust vanishes: `|W| < 1e-6 (m + sum m_i) g`.
            ThrustDegenerate,
            /// The heading is along `b3` (or zero): `|b3 x b1d| < 1e-6 |b1d|`.
            HeadingDegenerate,
        }
    }
}

/// `State`, `Input` and `Accel`.
fn state_types() -> TokenStream {
    quote! {
        /// State: position, velocity, attitude, body rate, link directions and link rates.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct State {
            /// Quadrotor position `x` (inertial, `e3` down).
            pub x: [Real; 3],
            /// Quadrotor velocity `v`.
            pub v: [Real; 3],
            /// Attitude `R` (body to inertial), rows.
            pub r: [[Real; 3]; 3],
            /// Body angular velocity `Omega`.
            pub big_omega: [Real; 3],
            /// Unit link directions `q_i`, from the quadrotor toward the payload.
            pub q: [[Real; 3]; LINKS],
            /// Link angular velocities `omega_i` (inertial), perpendicular to `q_i`.
            pub omega: [[Real; 3]; LINKS],
        }

        /// Control input.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Input {
            /// Total thrust magnitude `f`; the force on the quadrotor is `-f R e3`.
            pub f: Real,
            /// Moment `M` in the body frame.
            pub moment: [Real; 3],
        }

        /// Forward-dynamics outputs.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Accel {
            /// Quadrotor acceleration `x_ddot`.
            pub xdd: [Real; 3],
            /// Body angular acceleration `Omega_dot`, eq. (Wdot).
            pub big_omega_dot: [Real; 3],
            /// Link angular accelerations `omega_dot_i` (perpendicular to `q_i`).
            pub omega_dot: [[Real; 3]; LINKS],
            /// Second derivatives `q_ddot_i`.
            pub qdd: [[Real; 3]; LINKS],
            /// Link tensions `T_i`, positive when the link pulls its ends together.
            pub tension: [Real; LINKS],
        }

        impl Accel {
            /// All zeros (the starting value `Model::forward_dynamics` fills in).
            pub const ZERO: Accel = Accel {
                xdd: [0.0; 3],
                big_omega_dot: [0.0; 3],
                omega_dot: [[0.0; 3]; LINKS],
                qdd: [[0.0; 3]; LINKS],
                tension: [0.0; LINKS],
            };

            /// The outputs as one array: `[xdd, Omega_dot, omega_dot_1..n, qdd_1..n, T_1..n]`,
            /// the row order of [`Jacobians`].
            pub fn to_array(&self) -> [Real; ACCEL_DIM] {
                let mut out = [0.0; ACCEL_DIM];
                let mut it = out.iter_mut();
                let values = self.xdd.iter()
                    .chain(self.big_omega_dot.iter())
                    .chain(self.omega_dot.iter().flatten())
                    .chain(self.qdd.iter().flatten())
                    .chain(self.tension.iter());
                for v in values {
                    if let Some(slot) = it.next() {
                        *slot = *v;
                    }
                }
                out
            }
        }
    }
}

/// `Jacobians` and `Linearization`.
fn matrix_types() -> TokenStream {
    quote! {
        /// Jacobians of the outputs: rows as in [`Accel::to_array`]; columns the state tangent
        /// coordinates `[dx, dv, eta, dOmega, xi_1..xi_n, domega_1..domega_n]` and the input `[df, dM]`.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Jacobians {
            /// `d(output) / d(state tangent)`.
            pub state: [[Real; STATE_DIM]; ACCEL_DIM],
            /// `d(output) / d(f, M)`.
            pub input: [[Real; INPUT_DIM]; ACCEL_DIM],
        }

        impl Jacobians {
            /// All zeros: the starting value of a buffer for [`Model::jacobians_nonzeros`], which
            /// writes only the entries that are not zero at every state.
            pub const ZERO: Jacobians = Jacobians {
                state: [[0.0; STATE_DIM]; ACCEL_DIM],
                input: [[0.0; INPUT_DIM]; ACCEL_DIM],
            };
        }

        /// Linearized state-error dynamics `A`, `B` in the tangent coordinates.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Linearization {
            /// `d(delta_dot) / d(delta)`.
            pub a: [[Real; STATE_DIM]; STATE_DIM],
            /// `d(delta_dot) / d(f, M)`.
            pub b: [[Real; INPUT_DIM]; STATE_DIM],
        }

        impl Linearization {
            /// All zeros, a starting value for [`Model::linearize`].
            pub const ZERO: Linearization = Linearization {
                a: [[0.0; STATE_DIM]; STATE_DIM],
                b: [[0.0; INPUT_DIM]; STATE_DIM],
            };
        }
    }
}

/// `Gains`, `Target`, `ControlStatus` and `Control`.
fn control_types() -> TokenStream {
    quote! {
        /// Controller gains, as in the paper's numerical example.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Gains {
            /// Position gain `k_x`.
            pub k_x: Real,
            /// Velocity gain `k_v`.
            pub k_v: Real,
            /// Link direction gains `k_q_i`.
            pub k_q: [Real; LINKS],
            /// Link rate gains `k_omega_i`.
            pub k_omega: [Real; LINKS],
            /// Attitude gain `k_R / eps^2`.
            pub k_r: Real,
            /// Body-rate gain `k_Omega / eps`.
            pub k_big_omega: Real,
        }

        /// The set point of the controller.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Target {
            /// Desired quadrotor position `x_d`.
            pub x_d: [Real; 3],
            /// Desired heading `b1d` (unit; projected onto the plane normal to `b3c`).
            pub b1d: [Real; 3],
        }

        /// Whether the commanded attitude was defined.
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub enum ControlStatus {
            /// Normal operation.
            Ok,
            /// `|A|` below `1e-6 M00 g` (or zero): attitude held (`R_c = R`), body rate damped.
            ThrustDegenerate,
            /// `b1d` along `b3c` (`|b3c x b1d| < 1e-6 |b1d|`, or zero), the flat map's floor:
            /// attitude held, body rate damped.
            HeadingDegenerate,
        }

        /// Controller outputs and the intermediate values of Section IV.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Control {
            /// Thrust magnitude `f = -A . R e3`, eq. (fi).
            pub f: Real,
            /// Moment `M`, eq. (Mi).
            pub moment: [Real; 3],
            /// Whether the commanded attitude was defined (else a safe fallback is returned).
            pub status: ControlStatus,
            /// Ideal force `A`, eq. (A) with corrected signs.
            pub a: [Real; 3],
            /// `A_dot` along the closed-loop flow.
            pub a_dot: [Real; 3],
            /// `A_ddot` along the closed-loop flow.
            pub a_ddot: [Real; 3],
            /// Commanded attitude `R_c`, rows.
            pub r_c: [[Real; 3]; 3],
            /// Commanded angular velocity `Omega_c = vee(R_c^T R_c_dot)`.
            pub big_omega_c: [Real; 3],
            /// Its time derivative.
            pub big_omega_c_dot: [Real; 3],
            /// Attitude error `e_R`.
            pub e_r: [Real; 3],
            /// Angular velocity error `e_Omega`.
            pub e_big_omega: [Real; 3],
        }
    }
}
