//! Evaluates a traced module numerically without compiling it: the same expressions the emitter
//! prints, interpreted. The verification suite uses it to check seeded faults and link counts
//! that have no compiled module.

use crate::expr::{ExprId, Node};
use crate::system::Traced;

/// Outputs of one interpreted evaluation, in the generated crate's slice layouts.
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
    /// No traced function has this name.
    #[error("no traced function `{0}`")]
    UnknownFunction(String),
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

/// The forward dynamics of `t` alone (the `accel` layout of [`Evaluation`]), without the
/// derivatives [`evaluate`] adds: what a simulation step needs.
pub fn evaluate_accel(
    t: &Traced,
    params: &[f64],
    state: &[f64],
    input: &[f64],
) -> Result<Vec<f64>, InterpError> {
    let values = symbol_values(t, params, state, input)?;
    Ok(t.graph.eval(&t.accel, &values))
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

/// Evaluates the traced function `name` ([`crate::spec`]) at its flat inputs, in the order of
/// the slice API (the parameters first, then each argument's slices, a number as a slice of
/// one; [`crate::spec::FunctionSpec::slice_args`]), and returns its flat outputs (the status
/// code first in the first for a function with an error status), the layouts of the generated
/// crate's slice entry points. A directional Jacobian is evaluated column by column along the
/// unit directions, as the emitted loop does.
pub fn evaluate_function(
    t: &Traced,
    name: &str,
    inputs: &[&[f64]],
) -> Result<Vec<Vec<f64>>, InterpError> {
    evaluate_function_as(t, name, inputs, crate::ScalarType::F64)
}

/// [`evaluate_function`] with every operation in `scalar` (the inputs rounded to it first):
/// the bits the module emitted for that scalar type computes, widened to `f64`.
pub fn evaluate_function_as(
    t: &Traced,
    name: &str,
    inputs: &[&[f64]],
    scalar: crate::ScalarType,
) -> Result<Vec<Vec<f64>>, InterpError> {
    let eval = |outputs: &[crate::expr::ExprId], values: &[f64]| match scalar {
        crate::ScalarType::F64 => t.graph.eval_as::<f64>(outputs, values),
        crate::ScalarType::F32 => t.graph.eval_as::<f32>(outputs, values),
    };
    let catalog = &t.catalog;
    let (Some(f), Some(traced)) = (catalog.function(name), t.function(name)) else {
        return Err(InterpError::UnknownFunction(name.to_string()));
    };
    let parts = crate::layout::inputs(catalog, f, true);
    if parts.len() != inputs.len() {
        return Err(InterpError::Length {
            what: "inputs",
            expected: parts.len(),
            got: inputs.len(),
        });
    }
    let index: std::collections::HashMap<&str, usize> = t
        .graph
        .symbols()
        .iter()
        .enumerate()
        .map(|(k, s)| (s.name.as_str(), k))
        .collect();
    let mut values = vec![0.0; t.graph.symbols().len()];
    let roots = |part: &crate::layout::Part| -> Vec<String> {
        match &part.kind {
            crate::layout::PartKind::Real => vec![part.slice.name.clone()],
            crate::layout::PartKind::Slice(ty) => {
                // The root of the symbols' paths: the argument's name (a whole record) or the
                // argument's name and the field (a record crossing as one slice per field).
                let root = slice_root(catalog, f, &part.slice.name);
                catalog
                    .leaves(ty, t.n, &root)
                    .into_iter()
                    .map(|l| l.path)
                    .collect()
            }
        }
    };
    for (part, given) in parts.iter().zip(inputs) {
        let paths = roots(part);
        if paths.len() != given.len() {
            return Err(InterpError::Length {
                what: leak(&part.slice.name),
                expected: paths.len(),
                got: given.len(),
            });
        }
        for (path, v) in paths.iter().zip(given.iter()) {
            // A leaf the trace does not read (a baked parameter, an unused gain) has no symbol.
            if let Some(&k) = index.get(path.as_str()) {
                values[k] = *v;
            }
        }
    }
    let flat: Vec<f64> = if traced.direction.is_empty() {
        eval(&traced.outputs, &values)
    } else {
        // Column by column, then row-major per column block.
        let cols = traced.direction.len();
        let rows = traced.outputs.len();
        let mut columns = Vec::with_capacity(cols);
        for c in 0..cols {
            for (k, d) in traced.direction.iter().enumerate() {
                if let crate::expr::Node::Symbol(s) = t.graph.node(*d) {
                    values[s as usize] = if k == c { 1.0 } else { 0.0 };
                }
            }
            columns.push(eval(&traced.outputs, &values));
        }
        let widths: Vec<usize> = crate::layout::outputs(catalog, f)
            .iter()
            .map(|p| p.len(catalog, t.n) / rows.max(1))
            .collect();
        let mut out = Vec::with_capacity(rows * cols);
        let mut first = 0;
        for w in widths {
            for r in 0..rows {
                for column in &columns[first..first + w] {
                    out.push(column[r]);
                }
            }
            first += w;
        }
        out
    };
    let mut it = flat.into_iter();
    Ok(crate::layout::outputs(catalog, f)
        .iter()
        .map(|p| it.by_ref().take(p.len(catalog, t.n)).collect())
        .collect())
}

/// The root of the symbols of the input slice `slice` of `f`: `s` for the state, `jets.payload`
/// for the payload jets of a record crossing as one slice per field.
fn slice_root(
    catalog: &crate::spec::Catalog,
    f: &crate::spec::FunctionSpec,
    slice: &str,
) -> String {
    let mut records: Vec<&str> = vec!["Params"];
    for a in &f.args {
        if let crate::spec::Arg::Record(r) = a {
            records.push(r);
        }
    }
    for r in records {
        let Some(rec) = catalog.record(r) else {
            continue;
        };
        match &rec.slicing {
            crate::spec::Slicing::Whole(s) if s.name == slice => return rec.arg.clone(),
            crate::spec::Slicing::PerField(v) => {
                if let Some(k) = v.iter().position(|s| s.name == slice) {
                    return format!("{}.{}", rec.arg, rec.fields[k].name);
                }
            }
            _ => {}
        }
    }
    slice.to_string()
}

/// A slice name as a `'static` label for [`InterpError::Length`] (the names are few and fixed).
fn leak(name: &str) -> &'static str {
    const NAMES: &[&str] = &[
        "params",
        "state",
        "input",
        "gains",
        "target",
        "reference",
        "payload",
        "b1d",
        "dt",
    ];
    NAMES
        .iter()
        .find(|n| **n == name)
        .copied()
        .unwrap_or("input")
}

fn unpack(mut v: Vec<Vec<f64>>) -> Vec<f64> {
    v.drain(..).next().unwrap_or_default()
}

/// The flat map of `t` ([`Traced::flat`], `56 + 19 n` values, the status first) at the flat
/// parameters, the payload jets `[x_n, x_n', ..., x_n^(2n+4)]` and the heading jets
/// `[b1d, b1d', b1d'']`, the layouts of the generated `flat_map_slice`.
pub fn evaluate_flat_map(
    t: &Traced,
    params: &[f64],
    payload: &[f64],
    b1d: &[f64],
) -> Result<Vec<f64>, InterpError> {
    evaluate_function(t, "flat_map", &[params, payload, b1d]).map(unpack)
}

/// The tracking controller's outputs of `t` ([`Traced::track`], the layout of `Control`) at
/// the flat parameters and state, with flat gains and the flat reference, the layouts of the
/// generated `track_slice`.
pub fn evaluate_track(
    t: &Traced,
    params: &[f64],
    state: &[f64],
    gains: &[f64],
    reference: &[f64],
) -> Result<Vec<f64>, InterpError> {
    evaluate_function(t, "track", &[params, state, gains, reference]).map(unpack)
}

/// The controller outputs of `t` (the layout of `Control`) at the flat parameters and state,
/// with flat gains `[k_x, k_v, k_q_i, k_omega_i, k_R/eps^2, k_Omega/eps]` and target
/// `[x_d, b1d]`, the layouts of the generated `control_slice`.
pub fn evaluate_control(
    t: &Traced,
    params: &[f64],
    state: &[f64],
    gains: &[f64],
    target: &[f64],
) -> Result<Vec<f64>, InterpError> {
    evaluate_function(t, "control", &[params, state, gains, target]).map(unpack)
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(super) fn slice_params(n: usize) -> Vec<f64> {
        let mut p = vec![
            0.6, 0.01, 0.001, 0.0, 0.001, 0.012, 0.0, 0.0, 0.0, 0.02, 9.81,
        ];
        p.extend((0..n).map(|i| 0.1 + 0.02 * i as f64));
        p.extend((0..n).map(|i| 0.2 + 0.05 * i as f64));
        p
    }

    /// The interpreted trace of the flat map equals the model evaluated in `f64`.
    #[test]
    fn flat_map_trace_evaluates_to_the_model() {
        for n in [1, 3] {
            let t = crate::system::trace(n, None);
            let pv = slice_params(n);
            let (payload, b1d) = crate::flat::tests::lissajous(n, 0.4);
            let flat: Vec<f64> = payload.iter().flatten().copied().collect();
            let heading: Vec<f64> = b1d.iter().flatten().copied().collect();
            let got = evaluate_flat_map(&t, &pv, &flat, &heading).expect("lengths");
            let p = crate::model::Params {
                m: pv[0],
                j: [
                    [pv[1], pv[2], pv[3]],
                    [pv[4], pv[5], pv[6]],
                    [pv[7], pv[8], pv[9]],
                ],
                g: pv[10],
                mi: pv[11..11 + n].to_vec(),
                li: pv[11 + n..].to_vec(),
            };
            let want = crate::flat::flat_map(&p, &payload, &b1d).flatten();
            assert_eq!(got.len(), crate::flat::flat_map_len(n));
            for (k, (g, w)) in got.iter().zip(&want).enumerate() {
                assert!(
                    (g - w).abs() <= 1e-12 * (1.0 + w.abs()),
                    "n = {n}, [{k}]: {g} against {w}"
                );
            }
            assert!(evaluate_flat_map(&t, &pv, &flat[1..], &heading).is_err());
        }
    }

    pub(super) fn gains(n: usize) -> Vec<f64> {
        let mut g = vec![3.1, 2.4];
        g.extend((0..n).map(|i| 0.8 + 0.1 * i as f64));
        g.extend((0..n).map(|i| 0.3 + 0.05 * i as f64));
        g.extend([1.9, 0.7]);
        g
    }

    /// A generic state (not on any trajectory) in the slice layout.
    fn generic_state(n: usize) -> Vec<f64> {
        let (c, s) = (0.3f64.cos(), 0.3f64.sin());
        let mut state = vec![0.1, -0.2, 0.3, 0.5, 0.1, -0.4];
        state.extend([c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0, 0.2, -0.7, 0.4]);
        let qs: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                let (a, b) = (0.4 + 0.3 * i as f64, 2.5 - 1.1 * i as f64);
                [a.sin() * b.cos(), a.sin() * b.sin(), a.cos()]
            })
            .collect();
        let ws: Vec<[f64; 3]> = qs
            .iter()
            .enumerate()
            .map(|(i, q)| crate::scalar::la::cross(*q, [0.3, -0.8 + 0.1 * i as f64, 0.5]))
            .collect();
        state.extend(qs.iter().flatten());
        state.extend(ws.iter().flatten());
        state
    }

    #[test]
    fn track_about_a_hover_reference_is_control() {
        for n in [1, 2, 4] {
            let t = crate::system::trace(n, None);
            let (p, state, g) = (slice_params(n), generic_state(n), gains(n));
            let m00 = p[0] + p[11..11 + n].iter().sum::<f64>();
            let target = [0.3, -0.1, -0.8, 0.8, 0.6, 0.0];
            let mut reference = target[..3].to_vec();
            reference.extend([0.0; 9]);
            for _ in 0..n {
                reference.extend([0.0, 0.0, 1.0]);
                reference.extend([0.0; 9]);
            }
            reference.extend([0.0, 0.0, -m00 * p[10]]);
            reference.extend([0.0; 6]);
            reference.extend(&target[3..]);
            reference.extend([0.0; 6]);
            let want = evaluate_control(&t, &p, &state, &g, &target).expect("lengths");
            let got = evaluate_track(&t, &p, &state, &g, &reference).expect("lengths");
            assert_eq!(got.len(), want.len());
            for (k, (a, b)) in got.iter().zip(&want).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-12 * (1.0 + b.abs()),
                    "n = {n}, [{k}]: {a} against {b}"
                );
            }
            assert!(evaluate_track(&t, &p, &state, &g, &reference[1..]).is_err());
        }
    }

    #[test]
    fn track_on_the_trajectory_returns_the_flat_inputs() {
        for n in [1, 2, 3, 5] {
            let t = crate::system::trace(n, None);
            let (p, g) = (slice_params(n), gains(n));
            for time in [0.0, 0.9, 2.3] {
                let (payload, b1d) = crate::flat::tests::lissajous(n, time);
                let flat: Vec<f64> = payload.iter().flatten().copied().collect();
                let heading: Vec<f64> = b1d.iter().flatten().copied().collect();
                let out = evaluate_flat_map(&t, &p, &flat, &heading).expect("lengths");
                assert_eq!(out[0], 0.0);
                let state = &out[1..19 + 6 * n];
                let input = &out[19 + 6 * n..23 + 6 * n];
                let reference = &out[26 + 7 * n..];
                let c = evaluate_track(&t, &p, state, &g, reference).expect("lengths");
                assert_eq!(c[4], 0.0, "status");
                for k in 0..4 {
                    let (a, b) = (c[k], input[k]);
                    assert!(
                        (a - b).abs() <= 1e-9 * (1.0 + b.abs()),
                        "n = {n}, t = {time}, input {k}: {a} against {b}"
                    );
                }
                // No attitude error on the trajectory.
                assert!(c[29..35].iter().all(|e| e.abs() < 1e-9), "{:?}", &c[29..35]);
            }
        }
    }
}

/// The seeded faults of the flat map and the tracking controller change what they claim to.
#[cfg(all(test, feature = "faults"))]
mod fault_tests {
    use super::tests::{gains, slice_params};
    use super::*;
    use crate::fault::Fault;

    fn largest_relative(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs() / (1.0 + y.abs()))
            .fold(0.0, f64::max)
    }

    #[test]
    fn flat_faults_move_the_flat_map_on_a_moving_trajectory_only_as_designed() {
        let n = 3;
        let p = slice_params(n);
        let (payload, b1d) = crate::flat::tests::lissajous(n, 0.6);
        let flat: Vec<f64> = payload.iter().flatten().copied().collect();
        let heading: Vec<f64> = b1d.iter().flatten().copied().collect();
        let good = crate::system::trace(n, None);
        let want = evaluate_flat_map(&good, &p, &flat, &heading).expect("lengths");
        let mut hover = vec![0.0; flat.len()];
        hover[..3].copy_from_slice(&flat[..3]);
        let still = evaluate_flat_map(&good, &p, &hover, &heading).expect("lengths");
        for (fault, low, high) in [
            (Fault::FlatJetTerm, 1e-6, 10.0),
            (Fault::FlatLinkMass, 1e-9, 1e-5),
        ] {
            let t = crate::system::trace_with_fault(n, None, fault);
            let got = evaluate_flat_map(&t, &p, &flat, &heading).expect("lengths");
            let d = largest_relative(&got, &want);
            assert!(d > low && d < high, "{fault:?}: {d}");
            let at_rest = evaluate_flat_map(&t, &p, &hover, &heading).expect("lengths");
            let d_rest = largest_relative(&at_rest, &still);
            if fault == Fault::FlatJetTerm {
                assert_eq!(d_rest, 0.0, "the dropped term vanishes at hover");
            }
        }
    }

    #[test]
    fn the_dropped_time_seed_moves_the_tracking_controller_with_a_moving_reference() {
        let n = 2;
        let (p, g) = (slice_params(n), gains(n));
        let (payload, b1d) = crate::flat::tests::lissajous(n, 1.1);
        let flat: Vec<f64> = payload.iter().flatten().copied().collect();
        let heading: Vec<f64> = b1d.iter().flatten().copied().collect();
        let good = crate::system::trace(n, None);
        let out = evaluate_flat_map(&good, &p, &flat, &heading).expect("lengths");
        let (state, reference) = (&out[1..19 + 6 * n], &out[26 + 7 * n..]);
        let bad = crate::system::trace_with_fault(n, None, Fault::TrackingTimeSeedDropped);
        let want = evaluate_track(&good, &p, state, &g, reference).expect("lengths");
        let got = evaluate_track(&bad, &p, state, &g, reference).expect("lengths");
        assert!(largest_relative(&got, &want) > 1e-6);
        // The set-point controller has no time seeds: unchanged.
        let target = [0.0, 0.0, -1.0, 1.0, 0.0, 0.0];
        let c_good = evaluate_control(&good, &p, state, &g, &target).expect("lengths");
        let c_bad = evaluate_control(&bad, &p, state, &g, &target).expect("lengths");
        assert_eq!(c_good, c_bad);
    }
}
