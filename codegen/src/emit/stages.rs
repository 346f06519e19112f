//! The rolled step ([`Order::StageLoops`]): `step` and `step_jacobian` as calls of the runtime's
//! RKMK4 over links (`runtime/rkmk.rs`), whose stages call the module's forward dynamics, and the
//! private method they call for the Jacobian, the forward dynamics' derivative along an ambient
//! direction, scheduled from its trace ([`crate::system::Traced::dynamics_tangent`]).

use std::collections::BTreeMap;

use proc_macro2::TokenStream;
use quote::{format_ident, quote};

use super::api::doc_attrs;
use super::schedule::Visit;
use super::text::Splices;
use super::Module;
use crate::spec::{Arg, Delivery, FunctionSpec, Ty};
use crate::system::DYNAMICS_TANGENT;
use crate::GenError;

/// Operation counts by kind.
type Ops = BTreeMap<&'static str, usize>;

/// The method of `f` (`step` or `step_jacobian`) rolled into the runtime's stage loops, and its
/// operation counts: for `step` those of its trace (the loops perform the same operations), for
/// `step_jacobian` four calls of the dynamics' tangent per column (the loops' own operations on
/// dual numbers, about three times the step's outside the dynamics, are not counted).
pub(super) fn method(m: &Module, f: &FunctionSpec) -> Result<(TokenStream, Ops), GenError> {
    let internal = |what: &str| GenError::Internal(format!("`{}`: {what}", f.name));
    let catalog = &m.t.catalog;
    let arg = |record: &str| {
        catalog
            .record(record)
            .map(|r| format_ident!("{}", r.arg))
            .ok_or_else(|| internal(&format!("no record `{record}`")))
    };
    let (s, u) = (arg("State")?, arg("Input")?);
    let dt = match f.args.as_slice() {
        [Arg::Record(a), Arg::Record(b), Arg::Real(dt, _, _)] if a == "State" && b == "Input" => {
            format_ident!("{dt}")
        }
        _ => {
            return Err(internal(
                "the stage loops take a state, an input and a step",
            ))
        }
    };
    let (name, out) = (format_ident!("{}", f.name), format_ident!("{}", f.output));
    let doc = doc_attrs(&f.doc);
    let chain = quote! {
        rkmk::Chain {
            x: #s.x,
            v: #s.v,
            r: #s.r,
            omega_body: #s.omega_body,
            q: #s.q,
            omega: #s.omega,
        }
    };
    let record = catalog
        .record(&f.output)
        .ok_or_else(|| internal(&format!("no record `{}`", f.output)))?;
    let traced = m.t.function(&f.name).ok_or_else(|| internal("no trace"))?;
    match f.delivery {
        Delivery::Value => {
            let field = match record.fields.as_slice() {
                [field] if field.ty == Ty::record("State") => format_ident!("{}", field.name),
                _ => return Err(internal("the rolled step returns one state")),
            };
            let item = quote! {
                #doc
                pub fn #name(&self, #s: &State, #u: &Input, #dt: Real) -> #out {
                    let y = rkmk::rkmk4(&#chain, #dt, |y: &rkmk::Chain<Real, LINKS>| {
                        let s = State {
                            x: y.x,
                            v: y.v,
                            r: y.r,
                            omega_body: y.omega_body,
                            q: y.q,
                            omega: y.omega,
                        };
                        let a = self.forward_dynamics(&s, #u);
                        rkmk::Rates {
                            xdd: a.xdd,
                            omega_dot_body: a.omega_dot_body,
                            omega_dot: a.omega_dot,
                        }
                    });
                    #out {
                        #field: State {
                            x: y.x,
                            v: y.v,
                            r: y.r,
                            omega_body: y.omega_body,
                            q: y.q,
                            omega: y.omega,
                        },
                    }
                }
            };
            Ok((item, m.t.graph.runtime_ops(&traced.outputs)))
        }
        Delivery::Directional => {
            let (total, rows, store) = super::functions::column_store(f, record)?;
            let item = quote! {
                #doc
                pub fn #name(&self, #s: &State, #u: &Input, #dt: Real, out: &mut #out) {
                    let y0 = #chain;
                    for c in 0..#total {
                        // The unit direction of column c: state tangent coordinates, then
                        // `[df, dM]`.
                        let mut d = [0.0; #total];
                        if let Some(one) = d.get_mut(c) {
                            *one = 1.0;
                        }
                        let at = |k: usize| d.get(STATE_DIM + k).copied().unwrap_or(0.0);
                        let du = Input {
                            f: at(0),
                            moment: [at(1), at(2), at(3)],
                        };
                        let h = rkmk::Dual { v: #dt, d: 0.0 };
                        let y = rkmk::rkmk4(
                            &rkmk::seeded(&y0, &d),
                            h,
                            |y: &rkmk::Chain<rkmk::Dual, LINKS>| {
                                let (s, ds) = y.split();
                                let (a, da) = self.forward_dynamics_tangent(&s, &ds, #u, &du);
                                a.with(&da)
                            },
                        );
                        let mut col = [0.0; #rows];
                        rkmk::tangent_rows(&y, &mut col);
                        for (r, v) in col.iter().enumerate() {
                            #store
                        }
                    }
                }
            };
            let per_call = m.t.graph.runtime_ops(&m.t.dynamics_tangent);
            let calls = 4 * traced.direction.len();
            let ops = per_call.into_iter().map(|(k, v)| (k, calls * v)).collect();
            Ok((item, ops))
        }
        _ => Err(internal("no stage loops for this delivery")),
    }
}

/// The private `forward_dynamics_tangent` of a module with the rolled `step_jacobian`:
/// `[x_ddot, Omega_dot, omega_dot_i]` at the state `s` under `u` and their derivatives along
/// `(ds, du)`, scheduled from [`crate::system::Traced::dynamics_tangent`].
pub(super) fn dynamics_tangent(m: &Module, splices: &mut Splices) -> Result<TokenStream, GenError> {
    let n = m.t.n;
    let mut targets = Vec::new();
    for out in ["a", "da"] {
        targets.extend((0..3).map(|k| format!("{out}.xdd[{k}]")));
        targets.extend((0..3).map(|k| format!("{out}.omega_dot_body[{k}]")));
        for i in 0..n {
            targets.extend((0..3).map(|k| format!("{out}.omega_dot[{i}][{k}]")));
        }
    }
    if targets.len() != m.t.dynamics_tangent.len() {
        return Err(GenError::Internal(format!(
            "`{DYNAMICS_TANGENT}`: {} values for {} places",
            m.t.dynamics_tangent.len(),
            targets.len()
        )));
    }
    let mut body = m.scheduler().schedule(
        &m.t.dynamics_tangent,
        true,
        "t",
        Some(&targets),
        Visit::Latency(2),
    )?;
    let k_binding = body.k_binding();
    let lets = splices.marker(std::mem::take(&mut body.lets));
    let name = format_ident!("{DYNAMICS_TANGENT}");
    Ok(quote! {
        /// `[x_ddot, Omega_dot, omega_dot_i]` of the forward dynamics at `s` under `u`, and their
        /// derivatives along the ambient direction `(ds, du)` (the rolled step's Jacobian calls
        /// it at each stage, once per column).
        #[allow(clippy::approx_constant, clippy::excessive_precision)]
        fn #name(
            &self,
            s: &rkmk::Chain<Real, LINKS>,
            ds: &rkmk::Chain<Real, LINKS>,
            u: &Input,
            du: &Input,
        ) -> (rkmk::Rates<Real, LINKS>, rkmk::Rates<Real, LINKS>) {
            #k_binding
            let mut a = rkmk::Rates::ZERO;
            let mut da = rkmk::Rates::ZERO;
            #lets
            (a, da)
        }
    })
}
