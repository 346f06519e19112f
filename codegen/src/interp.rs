//! Evaluates a traced module numerically without compiling it: the same expressions the emitter
//! prints, interpreted. The verification suite uses it to check seeded faults and link counts
//! that have no compiled module.

use crate::expr::{ExprId, Node};
use crate::system::Traced;

/// Outputs of one interpreted evaluation, in the generated crate's flat layouts.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// `[xdd, Omega_dot, omega_dot_i, qdd_i, T_i]`.
    pub accel: Vec<f64>,
    /// `d accel / d state-tangent`, row-major.
    pub jac_state: Vec<f64>,
    /// `d accel / d input`, row-major.
    pub jac_input: Vec<f64>,
    /// `A`, row-major.
    pub a: Vec<f64>,
    /// `B`, row-major.
    pub b: Vec<f64>,
}

/// Errors of [`evaluate`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum InterpError {
    /// A flat slice has the wrong length.
    #[error("{what}: expected {expected} values, got {got}")]
    Length {
        /// Which slice.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
}

/// Evaluates every function of the traced module at flat `params`, `state`, `input`.
pub fn evaluate(
    t: &Traced,
    params: &[f64],
    state: &[f64],
    input: &[f64],
) -> Result<Evaluation, InterpError> {
    let mut values = vec![0.0; t.graph.symbols().len()];
    for ((what, ids), given) in ["params", "state", "input"]
        .into_iter()
        .zip(&t.inputs)
        .zip([params, state, input])
    {
        if ids.len() != given.len() {
            return Err(InterpError::Length {
                what,
                expected: ids.len(),
                got: given.len(),
            });
        }
        for (id, v) in ids.iter().zip(given) {
            if let Node::Symbol(k) = t.graph.node(*id) {
                values[k as usize] = *v;
            }
        }
    }
    let flat = |m: &[Vec<ExprId>]| m.iter().flatten().copied().collect::<Vec<_>>();
    let groups = [
        t.accel.clone(),
        flat(&t.jac_state),
        flat(&t.jac_input),
        flat(&t.a),
        flat(&t.b),
    ];
    let all: Vec<ExprId> = groups.iter().flatten().copied().collect();
    let v = t.graph.eval(&all, &values);
    let mut it = v.into_iter();
    let mut take = |k: usize| it.by_ref().take(k).collect::<Vec<f64>>();
    Ok(Evaluation {
        accel: take(groups[0].len()),
        jac_state: take(groups[1].len()),
        jac_input: take(groups[2].len()),
        a: take(groups[3].len()),
        b: take(groups[4].len()),
    })
}
