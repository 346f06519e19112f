//! The entry points on one state: forward dynamics, Jacobians, linearization and controller, each
//! scheduled in the order that measured fastest and written into the caller's buffer.

use std::time::Instant;

use proc_macro2::TokenStream;
use quote::quote;

use super::order::{column_major, column_pairs};
use super::paired::{paired_matrix, PairedMatrix};
use super::schedule::{Body, Scheduler, Visit};
use super::text::{parse_all, Splices};
use super::{FnKind, FunctionStats, Module};
use crate::expr::ExprId;
use crate::GenError;

/// The methods of `impl Model` for [`FnKind::SCALAR`], with their statistics.
pub(super) fn scalar_methods(
    m: &Module,
    splices: &mut Splices,
) -> Result<(Vec<TokenStream>, Vec<FunctionStats>), GenError> {
    let (dim, adim) = crate::system::dims(m.t.n);
    let orders = Orders {
        linearize: column_major(&[(dim, dim), (dim, 4)]),
        jacobians: column_pairs(&[(adim, dim), (adim, 4)]),
    };
    let (mut items, mut stats) = (Vec::new(), Vec::new());
    for kind in FnKind::SCALAR {
        let start = Instant::now();
        let mut body = body(m, kind, &orders)?;
        let lets = splices.marker(std::mem::take(&mut body.lets));
        items.push(item(kind, m.t.n, &mut body, lets, splices)?);
        stats.push(FunctionStats {
            name: kind.name().to_string(),
            kind,
            ops: body.ops,
            lines: 0,
            micros: start.elapsed().as_micros(),
        });
    }
    Ok((items, stats))
}

/// The output orders the matrix functions are scheduled from.
struct Orders {
    linearize: Vec<usize>,
    jacobians: Vec<usize>,
}

/// The outputs of a function on one state, in the order of their targets.
pub(super) fn outputs(m: &Module, kind: FnKind) -> Vec<ExprId> {
    let t = m.t;
    let flat = |m: &[Vec<ExprId>]| m.iter().flatten().copied().collect::<Vec<_>>();
    match kind {
        FnKind::ForwardDynamics | FnKind::ForwardDynamicsBatch => t.accel.clone(),
        FnKind::Jacobians => [flat(&t.jac_state), flat(&t.jac_input)].concat(),
        FnKind::Linearize => [flat(&t.a), flat(&t.b)].concat(),
        FnKind::Control => t.control.clone(),
        FnKind::FlatMap => t.flat.clone(),
        FnKind::Track => t.track.clone(),
    }
}

/// The scheduled body of `kind`.
fn body(m: &Module, kind: FnKind, orders: &Orders) -> Result<Body, GenError> {
    let (n, t) = (m.t.n, m.t);
    let (dim, adim) = crate::system::dims(n);
    let targets = match kind {
        FnKind::ForwardDynamics => Some(accel_targets(n)),
        FnKind::Jacobians => Some(matrix_targets(&[
            ("out.state", adim, dim),
            ("out.input", adim, 4),
        ])),
        FnKind::Linearize => Some(matrix_targets(&[("out.a", dim, dim), ("out.b", dim, 4)])),
        FnKind::Control | FnKind::FlatMap | FnKind::Track | FnKind::ForwardDynamicsBatch => None,
    };
    // The statement order that measured fastest (docs/generator.md). The forward dynamics
    // is latency bound: list-scheduled (n = 5: 40.5 against 42.9 ns depth first; n = 50:
    // 376 against 505 ns). The Jacobians have independent work enough, and list
    // scheduling doubled their instructions (spills); the scalar ones (`f32`) go depth first
    // two columns at a time, neighbours in memory together (`f64` n = 8 before the paired
    // columns: 1.38 against 1.69 us row by row), the paired ones column by column.
    let visit = match kind {
        FnKind::Jacobians => Visit::Permuted(&orders.jacobians),
        FnKind::ForwardDynamics => Visit::Latency(2),
        FnKind::Control | FnKind::FlatMap | FnKind::Track => Visit::Trace,
        FnKind::Linearize => Visit::Permuted(&orders.linearize),
        FnKind::ForwardDynamicsBatch => Visit::Outputs,
    };
    // The Jacobians leave their structural zeros to `jacobians` (Model::jacobians_nonzeros).
    let sched = Scheduler {
        skip_zeros: kind == FnKind::Jacobians,
        ..m.scheduler()
    };
    match kind {
        FnKind::Jacobians if m.paired => paired_matrix(
            &sched,
            t,
            &PairedMatrix {
                state: &t.jac_state,
                input: &t.jac_input,
                names: ("out.state", "out.input"),
                rows: |p| &p.rows,
            },
        ),
        FnKind::Linearize if m.paired => paired_matrix(
            &sched,
            t,
            &PairedMatrix {
                state: &t.a,
                input: &t.b,
                names: ("out.a", "out.b"),
                rows: |p| &p.lin_rows,
            },
        ),
        _ => sched.schedule(&outputs(m, kind), true, "t", targets.as_deref(), visit),
    }
}

/// The method (or methods) of `kind` around its statements `lets`.
fn item(
    kind: FnKind,
    n: usize,
    body: &mut Body,
    lets: TokenStream,
    splices: &mut Splices,
) -> Result<TokenStream, GenError> {
    let k_binding = body.k_binding();
    Ok(match kind {
        FnKind::ForwardDynamics => quote! {
            /// Forward dynamics: accelerations and link tensions at state `s` under input `u`
            /// (O(n) tension formulation, an unrolled tridiagonal solve).
            #[allow(clippy::approx_constant, clippy::excessive_precision)]
            pub fn forward_dynamics(&self, s: &State, u: &Input) -> Accel {
                #k_binding
                // Each output is stored as soon as it is computed (fewer values held live).
                let mut out = Accel::ZERO;
                #lets
                out
            }
        },
        FnKind::Jacobians => {
            let zeros = splices.marker(std::mem::take(&mut body.zeros));
            quote! {
                /// Jacobians of the forward-dynamics outputs (rows as in [`Accel::to_array`])
                /// with respect to the state tangent coordinates and the input. Every entry
                /// of `out` is overwritten.
                pub fn jacobians(&self, s: &State, u: &Input, out: &mut Jacobians) {
                    // The structural zeros, then the rest.
                    #zeros
                    self.jacobians_nonzeros(s, u, out);
                }

                /// [`Model::jacobians`] writing only the structural nonzeros, as sparse
                /// outputs do: the entries zero at every state (the `dx` and `dv` columns,
                /// most of the `dOmega` and `dM` ones) are left as they are, so `out` must
                /// start as [`Jacobians::ZERO`] or hold an earlier result of this module.
                #[inline(never)]
                #[allow(clippy::approx_constant, clippy::excessive_precision)]
                pub fn jacobians_nonzeros(&self, s: &State, u: &Input, out: &mut Jacobians) {
                    #k_binding
                    #lets
                }
            }
        }
        FnKind::Control => control_item(body, &k_binding, &lets, &control_head())?,
        FnKind::Track => control_item(body, &k_binding, &lets, &track_head())?,
        FnKind::FlatMap => flat_item(n, body, &k_binding, &lets)?,
        FnKind::Linearize => quote! {
            /// Linearized state-error dynamics `d(delta)/dt = A delta + B du` in the tangent
            /// coordinates (see the file header); at the hanging equilibrium this is the
            /// paper's Proposition 2 extended by the attitude states.
            #[allow(clippy::approx_constant, clippy::excessive_precision)]
            pub fn linearize(&self, s: &State, u: &Input, out: &mut Linearization) {
                #k_binding
                #lets
            }
        },
        FnKind::ForwardDynamicsBatch => {
            return Err(GenError::Internal(
                "the batch is emitted by emit::batch".into(),
            ))
        }
    })
}

/// The doc and signature of `Model::control`.
fn control_head() -> TokenStream {
    quote! {
        /// The geometric controller of Section IV (signs corrected, link feedback along
        /// the deflection; docs/paper-notes.md), with `Omega_c` and `Omega_c_dot` exact:
        /// `A_dot`, `A_ddot` are Lie derivatives along the closed-loop flow.
        #[allow(clippy::approx_constant, clippy::excessive_precision)]
        pub fn control(&self, gains: &Gains, target: &Target, s: &State) -> Control
    }
}

/// The doc and signature of `Model::track`.
fn track_head() -> TokenStream {
    quote! {
        /// The tracking controller: [`Model::control`]'s law about a moving reference
        /// (`e_x = x - ref.x[0]`, `e_v = v - ref.x[1]`, link errors against `ref.q`,
        /// `A = ref.a[0] - k_x e_x - k_v e_v + sum_i k_q_i P (q_i - ref.q_i)
        /// + k_omega_i P (q_i' - ref.q_i')`, `P = I - e3 e3^T`), its derivatives total: along
        /// the closed-loop flow and the reference's. On the trajectory
        /// ([`Model::flat_map`]) it returns the flat inputs; about a hover reference it is
        /// [`Model::control`].
        #[allow(clippy::approx_constant, clippy::excessive_precision)]
        pub fn track(&self, gains: &Gains, reference: &Reference, s: &State) -> Control
    }
}

/// `Model::control` or `Model::track` (`head`: doc and signature), its outputs returned as a
/// `Control`.
fn control_item(
    body: &Body,
    k_binding: &TokenStream,
    lets: &TokenStream,
    head: &TokenStream,
) -> Result<TokenStream, GenError> {
    let o = &parse_all(&body.outputs)?;
    let mut at = 0;
    let mut next = |k: usize| {
        let e = &o[at..at + k];
        at += k;
        e
    };
    let f = &next(1)[0];
    let m = next(3);
    let status = &next(1)[0];
    let (a, a_dot, a_ddot) = (next(3), next(3), next(3));
    let rc = next(9);
    let (rc0, rc1, rc2) = (&rc[0..3], &rc[3..6], &rc[6..9]);
    let (wc, wc_dot, e_r, e_w) = (next(3), next(3), next(3), next(3));
    Ok(quote! {
        #head {
            #k_binding
            #lets
            let code: Real = #status;
            Control {
                f: #f,
                moment: [#(#m),*],
                status: if code >= 1.5 {
                    ControlStatus::HeadingDegenerate
                } else if code >= 0.5 {
                    ControlStatus::ThrustDegenerate
                } else {
                    ControlStatus::Ok
                },
                a: [#(#a),*],
                a_dot: [#(#a_dot),*],
                a_ddot: [#(#a_ddot),*],
                r_c: [[#(#rc0),*], [#(#rc1),*], [#(#rc2),*]],
                big_omega_c: [#(#wc),*],
                big_omega_c_dot: [#(#wc_dot),*],
                e_r: [#(#e_r),*],
                e_big_omega: [#(#e_w),*],
            }
        }
    })
}

/// `Model::flat_map` and `Model::flat_map_with_status`, the outputs in a `Flat`.
fn flat_item(
    n: usize,
    body: &Body,
    k_binding: &TokenStream,
    lets: &TokenStream,
) -> Result<TokenStream, GenError> {
    let o = &parse_all(&body.outputs)?;
    let mut at = 0;
    let mut next = |k: usize| {
        let e = o[at..at + k].to_vec();
        at += k;
        e
    };
    let v3 = |e: Vec<TokenStream>| quote! { [#(#e),*] };
    let status = &next(1)[0];
    let (x, v) = (v3(next(3)), v3(next(3)));
    let r: Vec<TokenStream> = (0..3).map(|_| v3(next(3))).collect();
    let w = v3(next(3));
    let q: Vec<TokenStream> = (0..n).map(|_| v3(next(3))).collect();
    let om: Vec<TokenStream> = (0..n).map(|_| v3(next(3))).collect();
    let f = &next(1)[0];
    let moment = v3(next(3));
    let tension = next(n);
    let w_dot = v3(next(3));
    let rx: Vec<TokenStream> = (0..4).map(|_| v3(next(3))).collect();
    let rq: Vec<TokenStream> = (0..n)
        .map(|_| {
            let k: Vec<TokenStream> = (0..4).map(|_| v3(next(3))).collect();
            quote! { [#(#k),*] }
        })
        .collect();
    let ra: Vec<TokenStream> = (0..3).map(|_| v3(next(3))).collect();
    let rb: Vec<TokenStream> = (0..3).map(|_| v3(next(3))).collect();
    Ok(quote! {
        /// The flat map (docs/trajectory-json.md): the state on the trajectory, the inputs,
        /// the tensions and the tracking controller's reference from the payload's jets and
        /// the heading's; an error for a slack link, a vanishing thrust or a heading along
        /// `b3` (checked in that order, the link with the largest index first).
        pub fn flat_map(&self, jets: &FlatInput) -> Result<Flat, FlatMapError> {
            let (flat, status) = self.flat_map_with_status(jets);
            status.map(|()| flat)
        }

        /// [`Model::flat_map`] with the values even when a check fails: a failed norm is
        /// replaced by 1 in every denominator, so they are finite (and meaningless).
        /// Taylor-mode jets, each quantity to the order it needs (docs/generator.md).
        #[allow(clippy::approx_constant, clippy::excessive_precision)]
        pub fn flat_map_with_status(&self, jets: &FlatInput) -> (Flat, Result<(), FlatMapError>) {
            #k_binding
            #lets
            let code: Real = #status;
            let flat = Flat {
                state: State {
                    x: #x,
                    v: #v,
                    r: [#(#r),*],
                    big_omega: #w,
                    q: [#(#q),*],
                    omega: [#(#om),*],
                },
                input: Input { f: #f, moment: #moment },
                tension: [#(#tension),*],
                big_omega_dot: #w_dot,
                reference: Reference {
                    x: [#(#rx),*],
                    q: [#(#rq),*],
                    a: [#(#ra),*],
                    b1d: [#(#rb),*],
                },
            };
            // Status codes: 0 ok, 1 thrust, 2 heading, 3 + i link i slack.
            let status = if code >= 2.5 {
                Err(FlatMapError::Slack { link: (code - 2.5) as usize })
            } else if code >= 1.5 {
                Err(FlatMapError::HeadingDegenerate)
            } else if code >= 0.5 {
                Err(FlatMapError::ThrustDegenerate)
            } else {
                Ok(())
            };
            (flat, status)
        }
    })
}

/// The place expressions of the fields of `Accel` or `AccelBatch` (`out.xdd[0]`, ...), in
/// `Accel::to_array` order.
pub(super) fn accel_targets(n: usize) -> Vec<String> {
    let mut out = Vec::new();
    for field in ["xdd", "big_omega_dot"] {
        out.extend((0..3).map(|k| format!("out.{field}[{k}]")));
    }
    for field in ["omega_dot", "qdd"] {
        for i in 0..n {
            out.extend((0..3).map(|k| format!("out.{field}[{i}][{k}]")));
        }
    }
    out.extend((0..n).map(|i| format!("out.tension[{i}]")));
    out
}

/// The place expressions `name[r][c]` of row-major matrix blocks `(name, rows, cols)`, in order.
fn matrix_targets(blocks: &[(&str, usize, usize)]) -> Vec<String> {
    let mut out = Vec::new();
    for &(name, rows, cols) in blocks {
        for r in 0..rows {
            for c in 0..cols {
                out.push(format!("{name}[{r}][{c}]"));
            }
        }
    }
    out
}
