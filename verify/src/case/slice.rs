//! The slice layouts of the generated entry points: parameters, state, input and output.

use nalgebra::Vector3;

use crate::model::{Accel, Input, Params, State};

/// Length of the flat parameter slice, `11 + 2n`.
pub const fn slice_params_len(n: usize) -> usize {
    11 + 2 * n
}
/// Length of the flat state slice, `18 + 6n`.
pub const fn slice_state_len(n: usize) -> usize {
    18 + 6 * n
}
/// Length of the flat input slice, 4.
pub const SLICE_INPUT_LEN: usize = 4;
/// Length of the flat output slice, `6 + 7n`.
pub const fn slice_out_len(n: usize) -> usize {
    6 + 7 * n
}

/// Flat parameters `[m, J row-major (9), g, m_1..m_n, l_1..l_n]`.
pub fn slice_params(p: &Params) -> Vec<f64> {
    let mut out = Vec::with_capacity(slice_params_len(p.mi.len()));
    out.push(p.m);
    for r in 0..3 {
        for c in 0..3 {
            out.push(p.j[(r, c)]);
        }
    }
    out.push(p.g);
    out.extend_from_slice(&p.mi);
    out.extend_from_slice(&p.li);
    out
}

/// Flat state `[x, v, R row-major, Omega, q_1..q_n, omega_1..omega_n]`.
pub fn slice_state(s: &State) -> Vec<f64> {
    let mut out = Vec::with_capacity(slice_state_len(s.q.len()));
    out.extend_from_slice(s.x.as_slice());
    out.extend_from_slice(s.v.as_slice());
    for r in 0..3 {
        for c in 0..3 {
            out.push(s.r[(r, c)]);
        }
    }
    out.extend_from_slice(s.omega_body.as_slice());
    for q in &s.q {
        out.extend_from_slice(q.as_slice());
    }
    for w in &s.omega {
        out.extend_from_slice(w.as_slice());
    }
    out
}

/// Flat input `[f, M]`.
pub fn slice_input(u: &Input) -> [f64; SLICE_INPUT_LEN] {
    [u.f, u.m[0], u.m[1], u.m[2]]
}

/// Reads the flat output `[xdd, Omega_dot, omega_dot_1..n, qdd_1..n, T_1..T_n]`; `None` when
/// `out` does not have length `6 + 7n`.
pub fn accel_from_slice(n: usize, out: &[f64]) -> Option<Accel> {
    if out.len() != slice_out_len(n) {
        return None;
    }
    let v = |k: usize| Vector3::new(out[k], out[k + 1], out[k + 2]);
    Some(Accel {
        xdd: v(0),
        omega_dot_body: v(3),
        omega_dot: (0..n).map(|i| v(6 + 3 * i)).collect(),
        qdd: (0..n).map(|i| v(6 + 3 * n + 3 * i)).collect(),
        tension: out[6 + 6 * n..].to_vec(),
    })
}

/// Writes accelerations into the flat output layout (the inverse of [`accel_from_slice`]).
pub fn slice_out(a: &Accel) -> Vec<f64> {
    let n = a.tension.len();
    let mut out = Vec::with_capacity(slice_out_len(n));
    out.extend_from_slice(a.xdd.as_slice());
    out.extend_from_slice(a.omega_dot_body.as_slice());
    for w in &a.omega_dot {
        out.extend_from_slice(w.as_slice());
    }
    for q in &a.qdd {
        out.extend_from_slice(q.as_slice());
    }
    out.extend_from_slice(&a.tension);
    out
}
