//! The rolled step (`runtime/rkmk.rs`, the modules above `budget::UNROLLED_STEP_MAX_LINKS`
//! links): the runtime's RKMK4 over links, its stages calling the forward dynamics (for the
//! step) or their tangent along the stage's direction (for its Jacobian, on dual numbers) of the
//! trace, against the interpreter of the unrolled step and its Jacobian, at link counts on both
//! sides of the threshold. The loops perform the trace's operations in its order, so the two
//! agree bit for bit (equal as numbers: a zero may differ in sign).

mod common;
#[path = "rkmk/rt32.rs"]
mod rt32;
#[path = "rkmk/rt64.rs"]
mod rt64;

use std::collections::HashMap;

use quadcable_codegen::budget::Rolling;
use quadcable_codegen::interp::evaluate_function_as;
use quadcable_codegen::{system, Options, ScalarType};

/// A module's trace with the rolled step, and its symbols by name.
struct Traced {
    t: system::Traced,
    index: HashMap<String, usize>,
    params: Vec<f64>,
}

impl Traced {
    fn new(n: usize) -> Traced {
        let opts = Options {
            rolling: Rolling::Always,
            ..Options::new(n).only(&["step", "step_jacobian"])
        };
        let t = system::trace_options(&opts).expect("traces");
        let index = t
            .graph
            .symbols()
            .iter()
            .enumerate()
            .map(|(k, s)| (s.name.clone(), k))
            .collect();
        Traced {
            t,
            index,
            params: common::params(n),
        }
    }

    /// The forward dynamics of the trace at the state `y` (slice layout) under `u`, every
    /// operation in `scalar`: `[x_ddot, Omega_dot, omega_dot_i, ..]`.
    fn dynamics(&self, y: &[f64], u: &[f64; 4], scalar: ScalarType) -> Vec<f64> {
        let inputs: [&[f64]; 3] = [&self.params, y, u];
        evaluate_function_as(&self.t, "forward_dynamics", &inputs, scalar)
            .expect("evaluates")
            .concat()
    }

    /// The dynamics' tangent of the trace ([`system::Traced::dynamics_tangent`]) at the state
    /// `y` along `(dy, du)` (slice layouts), every operation in `scalar`.
    fn tangent(
        &self,
        y: &[f64],
        dy: &[f64],
        u: &[f64; 4],
        du: &[f64; 4],
        scalar: ScalarType,
    ) -> Vec<f64> {
        let n = (y.len() - 18) / 6;
        let mut values = vec![0.0; self.t.graph.symbols().len()];
        let mut set = |name: String, v: f64| {
            if let Some(&k) = self.index.get(&name) {
                values[k] = v;
            }
        };
        let mut params = vec!["p.m".to_string()];
        params.extend((0..9).map(|k| format!("p.j[{}][{}]", k / 3, k % 3)));
        params.push("p.g".into());
        params.extend((0..n).map(|i| format!("p.mi[{i}]")));
        params.extend((0..n).map(|i| format!("p.li[{i}]")));
        for (name, v) in params.into_iter().zip(&self.params) {
            set(name, *v);
        }
        for (root, c) in [("s", y), ("ds", dy)] {
            let mut paths = Vec::new();
            paths.extend((0..3).map(|k| format!("{root}.x[{k}]")));
            paths.extend((0..3).map(|k| format!("{root}.v[{k}]")));
            paths.extend((0..9).map(|k| format!("{root}.r[{}][{}]", k / 3, k % 3)));
            paths.extend((0..3).map(|k| format!("{root}.omega_body[{k}]")));
            paths.extend((0..3 * n).map(|k| format!("{root}.q[{}][{}]", k / 3, k % 3)));
            paths.extend((0..3 * n).map(|k| format!("{root}.omega[{}][{}]", k / 3, k % 3)));
            for (name, v) in paths.into_iter().zip(c) {
                set(name, *v);
            }
        }
        for (root, w) in [("u", u), ("du", du)] {
            set(format!("{root}.f"), w[0]);
            for k in 0..3 {
                set(format!("{root}.moment[{k}]"), w[1 + k]);
            }
        }
        let g = &self.t.graph;
        match scalar {
            ScalarType::F64 => g.eval_as::<f64>(&self.t.dynamics_tangent, &values),
            ScalarType::F32 => g.eval_as::<f32>(&self.t.dynamics_tangent, &values),
        }
    }
}

/// Whether `a` and `b` are equal as numbers, entry by entry (NaN equal to NaN): the index of
/// the first that is not.
fn same(a: &[f64], b: &[f64]) -> Option<usize> {
    if a.len() != b.len() {
        return Some(usize::MAX);
    }
    a.iter()
        .zip(b)
        .position(|(x, y)| x != y && !(x.is_nan() && y.is_nan()))
}

const INPUT: [f64; 4] = [7.0, 0.02, -0.03, 0.004];
const DT: f64 = 0.012;

/// The checks on the runtime `$rt` (its `Real` is `$real`) against the interpreter in
/// `$scalar`.
macro_rules! checks {
    ($name:ident, $rt:ident, $real:ty, $scalar:expr) => {
        mod $name {
            use super::{same, Traced, DT, INPUT};
            use crate::common::state;
            use crate::$rt::rkmk::{self, Chain, Dual, Rates};

            type Real = $real;

            /// The values of `v` in `Real` (exact: they are `Real`s widened).
            fn real(v: &[f64]) -> Vec<Real> {
                v.iter().map(|&x| x as Real).collect()
            }

            /// `[x_ddot, Omega_dot, omega_dot_i, ..]` as rates.
            fn rates<const N: usize>(v: &[Real]) -> Rates<Real, N> {
                let v3 = |k: usize| [v[k], v[k + 1], v[k + 2]];
                Rates {
                    xdd: v3(0),
                    omega_dot_body: v3(3),
                    omega_dot: std::array::from_fn(|i| v3(6 + 3 * i)),
                }
            }

            /// The state in the slice layout `[x, v, R, Omega, q_i, omega_i]`, widened.
            fn flat<const N: usize>(y: &Chain<Real, N>) -> Vec<f64> {
                let mut s = Vec::new();
                s.extend(y.x);
                s.extend(y.v);
                s.extend(y.r.iter().flatten());
                s.extend(y.omega_body);
                s.extend(y.q.iter().flatten());
                s.extend(y.omega.iter().flatten());
                s.into_iter().map(f64::from).collect()
            }

            /// The state of a slice (rounded to `Real`).
            fn chain<const N: usize>(s: &[f64]) -> Chain<Real, N> {
                let s = real(s);
                let v3 = |k: usize| [s[k], s[k + 1], s[k + 2]];
                Chain {
                    x: v3(0),
                    v: v3(3),
                    r: [v3(6), v3(9), v3(12)],
                    omega_body: v3(15),
                    q: std::array::from_fn(|i| v3(18 + 3 * i)),
                    omega: std::array::from_fn(|i| v3(18 + 3 * N + 3 * i)),
                }
            }

            /// The rolled step equals the interpreter of the unrolled step's trace.
            pub fn step_matches<const N: usize>() {
                let t = Traced::new(N);
                let u = real(&INPUT);
                let u = [u[0], u[1], u[2], u[3]].map(f64::from);
                for flip in [0, 2] {
                    let y0 = chain::<N>(&state(N, flip));
                    let got = rkmk::rkmk4(&y0, DT as Real, |y: &Chain<Real, N>| {
                        rates(&real(&t.dynamics(&flat(y), &u, $scalar)))
                    });
                    let inputs: [&[f64]; 4] = [&t.params, &flat(&y0), &u, &[DT]];
                    let want = quadcable_codegen::interp::evaluate_function_as(
                        &t.t, "step", &inputs, $scalar,
                    )
                    .expect("evaluates")
                    .concat();
                    assert_eq!(same(&flat(&got), &want), None, "n = {N}, flip {flip}");
                }
            }

            /// The rolled step's Jacobian (per column the step on dual numbers, each stage
            /// calling the dynamics' tangent) equals the interpreter of the unrolled
            /// Jacobian's trace; a perturbed tangent of the dynamics is seen.
            pub fn jacobian_matches<const N: usize>() {
                let t = Traced::new(N);
                let dim = 12 + 4 * N;
                let u = real(&INPUT);
                let u = [u[0], u[1], u[2], u[3]].map(f64::from);
                for flip in [0, 2] {
                    let y0 = chain::<N>(&state(N, flip));
                    let jacobian = |scale: Real| {
                        let mut cols = Vec::new();
                        for c in 0..dim + 4 {
                            let mut d = vec![0.0; dim + 4];
                            d[c] = 1.0;
                            let du: [f64; 4] = std::array::from_fn(|k| f64::from(d[dim + k]));
                            let h = Dual {
                                v: DT as Real,
                                d: 0.0,
                            };
                            let y = rkmk::rkmk4(&rkmk::seeded(&y0, &d), h, |y: &Chain<Dual, N>| {
                                let (s, ds) = y.split();
                                let v = real(&t.tangent(&flat(&s), &flat(&ds), &u, &du, $scalar));
                                let half = v.len() / 2;
                                let mut r = rates::<N>(&v[..half]).with(&rates(&v[half..]));
                                r.xdd[0].d *= scale;
                                r
                            });
                            let mut col = vec![0.0; dim];
                            rkmk::tangent_rows(&y, &mut col);
                            cols.push(col);
                        }
                        // Row-major per block: `d/d state`, then `d/d input`.
                        let mut out = Vec::new();
                        for (first, width) in [(0, dim), (dim, 4)] {
                            let cols = &cols;
                            out.extend((0..dim).flat_map(|r| {
                                (first..first + width).map(move |c| f64::from(cols[c][r]))
                            }));
                        }
                        out
                    };
                    let inputs: [&[f64]; 4] = [&t.params, &flat(&y0), &u, &[DT]];
                    let want = quadcable_codegen::interp::evaluate_function_as(
                        &t.t,
                        "step_jacobian",
                        &inputs,
                        $scalar,
                    )
                    .expect("evaluates")
                    .concat();
                    assert_eq!(same(&jacobian(1.0), &want), None, "n = {N}, flip {flip}");
                    let seen = same(&jacobian(1.0 + 1e-6), &want).is_some();
                    assert!(seen, "n = {N}");
                }
            }
        }
    };
}

checks!(on_f64, rt64, f64, quadcable_codegen::ScalarType::F64);
checks!(on_f32, rt32, f32, quadcable_codegen::ScalarType::F32);

#[test]
fn the_rolled_step_is_the_unrolled_one() {
    on_f64::step_matches::<1>();
    on_f64::step_matches::<2>();
    on_f64::step_matches::<5>();
    on_f64::step_matches::<40>();
    on_f64::step_matches::<64>();
    on_f32::step_matches::<1>();
    on_f32::step_matches::<5>();
    on_f32::step_matches::<40>();
}

#[test]
fn the_rolled_step_jacobian_is_the_unrolled_one() {
    on_f64::jacobian_matches::<1>();
    on_f64::jacobian_matches::<3>();
    on_f64::jacobian_matches::<8>();
    on_f64::jacobian_matches::<40>();
    on_f32::jacobian_matches::<1>();
    on_f32::jacobian_matches::<3>();
    on_f32::jacobian_matches::<8>();
}
