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
    let values = symbol_values(t, params, state, input)?;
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

/// The value of every symbol of `t` from the flat parameters, state and input.
fn symbol_values(
    t: &Traced,
    params: &[f64],
    state: &[f64],
    input: &[f64],
) -> Result<Vec<f64>, InterpError> {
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
    Ok(values)
}

/// The controller outputs of `t` (the layout of [`Traced::control`]) at the flat parameters and
/// state, with flat gains `[k_x, k_v, k_q_i, k_omega_i, k_R/eps^2, k_Omega/eps]` and target
/// `[x_d, b1d]`, the layouts of the generated `control_flat`.
pub fn evaluate_control(
    t: &Traced,
    params: &[f64],
    state: &[f64],
    gains: &[f64],
    target: &[f64],
) -> Result<Vec<f64>, InterpError> {
    let n = t.n;
    let length = |what, expected, got: &[f64]| {
        if got.len() == expected {
            Ok(())
        } else {
            Err(InterpError::Length {
                what,
                expected,
                got: got.len(),
            })
        }
    };
    length("gains", 4 + 2 * n, gains)?;
    length("target", 6, target)?;
    let mut values = symbol_values(t, params, state, &[0.0; 4])?;
    let mut named = vec![
        ("gains.k_x".to_string(), gains[0]),
        ("gains.k_v".to_string(), gains[1]),
        ("gains.k_r".to_string(), gains[2 + 2 * n]),
        ("gains.k_big_omega".to_string(), gains[3 + 2 * n]),
    ];
    for i in 0..n {
        named.push((format!("gains.k_q[{i}]"), gains[2 + i]));
        named.push((format!("gains.k_omega[{i}]"), gains[2 + n + i]));
    }
    for k in 0..3 {
        named.push((format!("target.x_d[{k}]"), target[k]));
        named.push((format!("target.b1d[{k}]"), target[3 + k]));
    }
    for (name, v) in named {
        // A gain the traced controller does not read has no symbol; nothing to set.
        if let Some(k) = t.graph.symbols().iter().position(|s| s.name == name) {
            values[k] = v;
        }
    }
    Ok(t.graph.eval(&t.control, &values))
}
