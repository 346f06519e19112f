//! The linearized simplified model of Proposition 2, the link-feedback forms of eq. (delu), the
//! PBH controllability test and closed-loop spectra (`docs/paper-notes.md, "Controller"`).
//!
//! Coordinates are the paper's: `delta q_i = xi_i x e3` with `xi_i . e3 = 0`, the link coordinates
//! are `C^T xi_i` (`C = [e1, e2]`), and `delta u = u + M00 g e3` is the deviation of the force on
//! the quadrotor from its hover value `u0 = -M00 g e3` (`e3` points down). The first-order state is
//! `[dx (3), C^T xi_1..n (2n), dx_dot (3), C^T xi_dot_1..n (2n)]`, dimension `6 + 4n`.
//!
//! Derivation (from eq. (xddot) and the Euler-Lagrange equation
//! `q_i x (M_i0 x_dd + sum_j M_ij q_j_dd) = S_i g l_i q_i x e3`, `S_i = sum_{a>=i} m_a`, linearized
//! at `q_i = e3` with `e3 x (xi x e3) = xi` and `(xi x e3) x e3 = -xi`):
//! `M00 dx_dd - sum_i M_0i hat(e3) C xq_i_dd = du` and
//! `M_i0 C^T hat(e3) dx_dd + sum_j M_ij xq_j_dd + S_i g l_i xq_i = 0`: the printed
//! `M_xq = [-M_0i hat(e3) C]`, `M_qq = [M_ij I2]`, `G_qq = diag(S_i g l_i I2)`.
//!
//! One file per part: [`prop2`] (the model, its state space, the paper's parameters),
//! [`feedback`] (gains, link-feedback forms, closed loops), [`spectra`], [`pbh`](mod@pbh)
//! (controllability), [`json`] (readers of gains and weights) and [`error`]. Every public item is
//! re-exported here (`linear::Prop2` is `linear::prop2::Prop2`).

pub mod error;
pub mod feedback;
pub mod json;
pub mod pbh;
pub mod prop2;
pub mod spectra;

pub use error::LinearError;
pub use feedback::{
    closed_loop, full_closed_loop, gain_matrix, gains_from_json, reduced_closed_loop,
    AttitudeFeedforward, AttitudeGains, Gains, LinkFeedback,
};
pub use pbh::{pbh, Controllability, PbhTest, PBH_REL_TOL};
pub use prop2::{check_params, hanging_state, paper_params, Prop2, StateSpace, MAX_LINKS};
pub use spectra::{Eigenvalue, Mode, Spectrum};
