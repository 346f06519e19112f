//! The entry points on one state, each emitted from its declaration ([`FunctionSpec`]): the
//! body scheduled in the order its declaration names, its outputs written into the caller's
//! buffer (or a local one it returns) where they are computed, or returned as a struct literal.

use std::time::Instant;

use proc_macro2::TokenStream;
use quote::{format_ident, quote};

use super::api::doc_attrs;
use super::order::{column_major, column_pairs};
use super::paired::{paired_matrix, PairedMatrix};
use super::schedule::{Body, Scheduler, Visit};
use super::text::{parse_all, Splices};
use super::{FunctionStats, Module};
use crate::expr::ExprId;
use crate::spec::{Arg, Catalog, Delivery, FunctionSpec, Order, Paired, Ty};
use crate::GenError;

/// The methods of `impl Model` of the module's functions, with their statistics.
pub(super) fn scalar_methods(
    m: &Module,
    splices: &mut Splices,
) -> Result<(Vec<TokenStream>, Vec<FunctionStats>), GenError> {
    let (mut items, mut stats) = (Vec::new(), Vec::new());
    for f in m.functions() {
        let start = Instant::now();
        let (item, ops) = match (&f.delivery, f.order) {
            (_, Order::StageLoops) => super::stages::method(m, f)?,
            (Delivery::Directional, _) => directional(m, f, splices)?,
            _ => {
                let (mut body, lets) = match f.order {
                    // A few statements, formatted with the rest of the module.
                    Order::JetLoops => {
                        let mut body = jet_loops_body(m, f)?;
                        let text = std::mem::take(&mut body.lets).join("\n");
                        let lets = text.parse::<TokenStream>().map_err(|e| {
                            GenError::Internal(format!("`{}`: {e}: {text}", f.name))
                        })?;
                        (body, lets)
                    }
                    _ => {
                        let mut body = body(m, f)?;
                        let lets = splices.marker(std::mem::take(&mut body.lets));
                        (body, lets)
                    }
                };
                let item = item(m, f, &mut body, lets, splices)?;
                (item, body.ops)
            }
        };
        items.push(item);
        let mut body_methods = vec![f.body_method()];
        // The rolled step's Jacobian calls the dynamics' tangent, emitted with it.
        if f.order == Order::StageLoops && f.delivery == Delivery::Directional {
            items.push(super::stages::dynamics_tangent(m, splices)?);
            body_methods.push(format!("private {}", crate::system::DYNAMICS_TANGENT));
        }
        stats.push(FunctionStats {
            name: f.name.clone(),
            ops,
            lines: 0,
            on_pairs: m.paired && f.paired.is_some(),
            micros: start.elapsed().as_micros(),
            body_methods,
        });
    }
    Ok((items, stats))
}

/// The outputs of function `f`, in the layout of its output record (an error status first).
pub(super) fn outputs<'t>(m: &Module<'t>, f: &FunctionSpec) -> &'t [ExprId] {
    m.t.function(&f.name).map_or(&[], |t| &t.outputs)
}

/// The place expressions of the leaves of `f`'s output record below `out` (`out.xdd[0]`), in
/// layout order.
pub(super) fn targets(catalog: &Catalog, n: usize, record: &str) -> Vec<String> {
    catalog
        .leaves(&Ty::record(record), n, "out")
        .into_iter()
        .map(|l| l.path)
        .collect()
}

/// The (rows, columns) of the matrix fields of record `name`.
fn matrix_blocks(catalog: &Catalog, n: usize, name: &str) -> Vec<(usize, usize)> {
    let Some(r) = catalog.record(name) else {
        return Vec::new();
    };
    r.fields
        .iter()
        .filter_map(|f| match &f.ty {
            Ty::Array(rows, inner) => match inner.as_ref() {
                Ty::Array(cols, _) => Some((rows.value(n), cols.value(n))),
                _ => Some((rows.value(n), 1)),
            },
            _ => None,
        })
        .collect()
}

/// The scheduled body of `f`.
fn body(m: &Module, f: &FunctionSpec) -> Result<Body, GenError> {
    let (n, t, catalog) = (m.t.n, m.t, &m.t.catalog);
    let stored = matches!(
        f.delivery,
        Delivery::Value | Delivery::Buffer | Delivery::Nonzeros(_)
    );
    let targets = stored.then(|| targets(catalog, n, &f.output));
    let blocks = matrix_blocks(catalog, n, &f.output);
    // The statement order that measured fastest (docs/generator.md). The forward dynamics
    // is latency bound: list-scheduled (n = 5: 40.5 against 42.9 ns depth first; n = 50:
    // 376 against 505 ns). The Jacobians have independent work enough, and list
    // scheduling doubled their instructions (spills); the scalar ones (`f32`) go depth first
    // two columns at a time, neighbours in memory together (`f64` n = 8 before the paired
    // columns: 1.38 against 1.69 us row by row), the paired ones column by column.
    let permutation = match f.order {
        Order::ColumnPairs => column_pairs(&blocks),
        Order::ColumnMajor => column_major(&blocks),
        _ => Vec::new(),
    };
    let visit = match f.order {
        Order::Trace => Visit::Trace,
        Order::Latency(w) => Visit::Latency(w),
        Order::Outputs => Visit::Outputs,
        Order::ColumnPairs | Order::ColumnMajor => Visit::Permuted(&permutation),
        Order::JetLoops | Order::StageLoops => {
            return Err(GenError::Internal(format!(
                "`{}`: runtime loops are not scheduled",
                f.name
            )))
        }
    };
    // A function split in two leaves its structural zeros to the outer one.
    let sched = Scheduler {
        skip_zeros: matches!(f.delivery, Delivery::Nonzeros(_)),
        ..m.scheduler()
    };
    let places = || {
        let r = catalog.record(&f.output);
        let field = |k: usize| {
            r.and_then(|r| r.fields.get(k))
                .map_or(String::new(), |x| format!("out.{}", x.name))
        };
        (field(0), field(1))
    };
    match (f.paired, m.paired) {
        (Some(Paired::Jacobians), true) => {
            let (state, input) = places();
            paired_matrix(
                &sched,
                t,
                &PairedMatrix {
                    state: &t.jac_state,
                    input: &t.jac_input,
                    names: (&state, &input),
                    rows: |p| &p.rows,
                },
            )
        }
        (Some(Paired::Linearization), true) => {
            let (state, input) = places();
            paired_matrix(
                &sched,
                t,
                &PairedMatrix {
                    state: &t.a,
                    input: &t.b,
                    names: (&state, &input),
                    rows: |p| &p.lin_rows,
                },
            )
        }
        _ => sched.schedule(outputs(m, f), true, "t", targets.as_deref(), visit),
    }
}

/// The body of a function rolled into the runtime's jet loops ([`Order::JetLoops`], the flat
/// map): its parameter-only values into `flat_jets::JetParams`, the loops into `v`, and the outputs
/// read back from `v` in layout order. Its operation counts are those of its trace: the loops
/// perform the same operations.
fn jet_loops_body(m: &Module, f: &FunctionSpec) -> Result<Body, GenError> {
    let t = m.t;
    let traced = t
        .function(&f.name)
        .ok_or_else(|| GenError::Internal(format!("no trace of `{}`", f.name)))?;
    let n = t.n;
    let fields = &crate::flat::JET_PARAMS;
    let expected: usize = fields.iter().map(|(_, s)| s.len(n)).sum();
    if traced.jet_params.len() != expected || traced.outputs.len() != crate::flat::flat_map_len(n) {
        return Err(GenError::Internal(format!(
            "`{}`: {} jet parameters and {} outputs for {n} links",
            f.name,
            traced.jet_params.len(),
            traced.outputs.len()
        )));
    }
    let p = m
        .scheduler()
        .schedule(&traced.jet_params, true, "t", None, Visit::Trace)?;
    if !p.lets.is_empty() {
        return Err(GenError::Internal(format!(
            "`{}`: a jet parameter is not parameter-only",
            f.name
        )));
    }
    // `flat_jets::JetParams { name: value, .. }` in the layout of `flat::JET_PARAMS`.
    let mut values = p.outputs.iter().map(String::as_str);
    let mut take = |k: usize| values.by_ref().take(k).collect::<Vec<_>>().join(", ");
    let init: Vec<String> = fields
        .iter()
        .map(|(name, shape)| {
            let value = match shape {
                crate::flat::JetShape::One => take(1),
                crate::flat::JetShape::Matrix => {
                    let rows: Vec<String> = (0..3).map(|_| format!("[{}]", take(3))).collect();
                    format!("[{}]", rows.join(", "))
                }
                shape => format!("[{}]", take(shape.len(n))),
            };
            format!("{name}: {value}")
        })
        .collect();
    let arg = params(m, f).1.into_iter().next().map(|a| a.to_string());
    let arg = arg.ok_or_else(|| GenError::Internal(format!("`{}` has no input", f.name)))?;
    let lets = vec![
        format!(
            "let jet_params = flat_jets::JetParams {{ {} }};",
            init.join(", ")
        ),
        "let mut v = [0.0; flat_jets::len(LINKS)];".to_string(),
        format!("flat_jets::flat_map(&jet_params, &{arg}.payload, &{arg}.b1d, &mut v);"),
    ];
    Ok(Body {
        lets,
        outputs: (0..traced.outputs.len())
            .map(|k| format!("v[{k}]"))
            .collect(),
        ops: t.graph.runtime_ops(&traced.outputs),
        uses_k: p.uses_k,
        kept: Vec::new(),
        zeros: Vec::new(),
    })
}

/// The parameters of `f`'s `Model` method and the names that pass them on.
fn params(m: &Module, f: &FunctionSpec) -> (Vec<TokenStream>, Vec<TokenStream>) {
    let catalog = &m.t.catalog;
    f.args
        .iter()
        .map(|a| match a {
            Arg::Record(r) => {
                let arg = format_ident!("{}", catalog.record(r).map_or("x", |r| r.arg.as_str()));
                let ty = format_ident!("{r}");
                (quote!(#arg: &#ty), quote!(#arg))
            }
            Arg::Real(name, _, _) => {
                let name = format_ident!("{name}");
                (quote!(#name: Real), quote!(#name))
            }
        })
        .unzip()
}

/// The method (or methods) of `f` around its statements `lets`.
fn item(
    m: &Module,
    f: &FunctionSpec,
    body: &mut Body,
    lets: TokenStream,
    splices: &mut Splices,
) -> Result<TokenStream, GenError> {
    let k_binding = body.k_binding();
    let (name, out) = (format_ident!("{}", f.name), format_ident!("{}", f.output));
    let doc = doc_attrs(&f.doc);
    let (params, pass) = params(m, f);
    let allow = quote! { #[allow(clippy::approx_constant, clippy::excessive_precision)] };
    Ok(match (&f.delivery, &f.status) {
        (Delivery::Value, None) => quote! {
            #doc
            #allow
            pub fn #name(&self, #(#params),*) -> #out {
                #k_binding
                let mut out = #out::ZERO;
                #lets
                out
            }
        },
        (Delivery::Buffer, None) => quote! {
            #doc
            #allow
            pub fn #name(&self, #(#params,)* out: &mut #out) {
                #k_binding
                #lets
            }
        },
        (Delivery::Nonzeros(nonzeros_doc), None) => {
            let zeros = splices.marker(std::mem::take(&mut body.zeros));
            let inner = format_ident!("{}_nonzeros", f.name);
            let nonzeros_doc = doc_attrs(nonzeros_doc);
            quote! {
                #doc
                pub fn #name(&self, #(#params,)* out: &mut #out) {
                    // The structural zeros, then the rest.
                    #zeros
                    self.#inner(#(#pass,)* out);
                }

                #nonzeros_doc
                #[inline(never)]
                #allow
                pub fn #inner(&self, #(#params,)* out: &mut #out) {
                    #k_binding
                    #lets
                }
            }
        }
        (Delivery::Literal, status) => {
            let outputs = parse_all(&body.outputs)?;
            let mut values = outputs.into_iter();
            let catalog = &m.t.catalog;
            let code = match status {
                Some(_) => values.next(),
                None => None,
            };
            let mut codes = Vec::new();
            let literal = literal(
                catalog,
                m.t.n,
                &Ty::record(&f.output),
                &mut values,
                &mut codes,
            )?;
            let code = match (code, codes.as_slice()) {
                (Some(c), []) => quote! { let code: Real = #c; },
                (None, [c]) => quote! { let code: Real = #c; },
                (None, []) => quote! {},
                _ => {
                    return Err(GenError::Internal(format!(
                        "`{}` has more than one status",
                        f.name
                    )))
                }
            };
            match status {
                None => quote! {
                    #doc
                    #allow
                    pub fn #name(&self, #(#params),*) -> #out {
                        #k_binding
                        #lets
                        #code
                        #literal
                    }
                },
                Some((error, with_status_doc)) => {
                    let s = catalog.status(error).ok_or_else(|| {
                        GenError::Internal(format!("`{}`: no status `{error}`", f.name))
                    })?;
                    let (error, inner) = (
                        format_ident!("{error}"),
                        format_ident!("{}_with_status", f.name),
                    );
                    let var = format_ident!(
                        "{}",
                        catalog.record(&f.output).map_or("out", |r| r.arg.as_str())
                    );
                    let decode = s.decode(|v| quote! { Err(#v) });
                    let with_status_doc = doc_attrs(with_status_doc);
                    quote! {
                        #doc
                        pub fn #name(&self, #(#params),*) -> Result<#out, #error> {
                            let (#var, status) = self.#inner(#(#pass),*);
                            status.map(|()| #var)
                        }

                        #with_status_doc
                        #allow
                        pub fn #inner(&self, #(#params),*) -> (#out, Result<(), #error>) {
                            #k_binding
                            #lets
                            #code
                            let #var = #literal;
                            let status = #decode;
                            (#var, status)
                        }
                    }
                }
            }
        }
        (delivery, status) => {
            return Err(GenError::Internal(format!(
                "`{}`: no emission for {delivery:?} with status {status:?}",
                f.name
            )))
        }
    })
}

/// The struct literal of a value of type `ty` from the output expressions `values`, in layout
/// order; a status field reads `code`, whose expression goes to `codes`.
fn literal(
    catalog: &Catalog,
    n: usize,
    ty: &Ty,
    values: &mut impl Iterator<Item = TokenStream>,
    codes: &mut Vec<TokenStream>,
) -> Result<TokenStream, GenError> {
    let missing = || GenError::Internal("fewer outputs than the record's layout".into());
    Ok(match ty {
        Ty::Real => values.next().ok_or_else(missing)?,
        Ty::Array(d, inner) => {
            let items = (0..d.value(n))
                .map(|_| literal(catalog, n, inner, values, codes))
                .collect::<Result<Vec<_>, _>>()?;
            quote! { [#(#items),*] }
        }
        Ty::Record(name) => {
            let r = catalog
                .record(name)
                .ok_or_else(|| GenError::Internal(format!("no record `{name}`")))?;
            let ident = format_ident!("{name}");
            let fields = r
                .fields
                .iter()
                .map(|f| {
                    let fname = format_ident!("{}", f.name);
                    literal(catalog, n, &f.ty, values, codes).map(|v| quote! { #fname: #v })
                })
                .collect::<Result<Vec<_>, _>>()?;
            quote! { #ident { #(#fields),* } }
        }
        Ty::Status(name) => {
            codes.push(values.next().ok_or_else(missing)?);
            let s = catalog
                .status(name)
                .ok_or_else(|| GenError::Internal(format!("no status `{name}`")))?;
            s.decode(|v| v)
        }
    })
}

/// A Jacobian in the directional form: the values the derivative reads computed once, then per
/// column the derivative along the unit direction `d`, written into that column of `out`.
fn directional(
    m: &Module,
    f: &FunctionSpec,
    splices: &mut Splices,
) -> Result<(TokenStream, std::collections::BTreeMap<&'static str, usize>), GenError> {
    let (t, catalog) = (m.t, &m.t.catalog);
    let traced = t
        .function(&f.name)
        .ok_or_else(|| GenError::Internal(format!("no trace of `{}`", f.name)))?;
    let record = catalog
        .record(&f.output)
        .ok_or_else(|| GenError::Internal(format!("no record `{}`", f.output)))?;
    let (primal, tangent) = super::paired::split_directional(
        &m.scheduler(),
        &t.graph,
        &traced.outputs,
        &traced.direction,
    )?;
    let cols = traced.direction.len();
    let mut ops = primal.ops.clone();
    for (k, v) in &tangent.ops {
        *ops.entry(k).or_insert(0) += cols * v;
    }
    let k_binding = if primal.uses_k || tangent.uses_k {
        quote! { let k = &self.k; }
    } else {
        quote! {}
    };
    let (primal_lets, tangent_lets) = (splices.marker(primal.lets), splices.marker(tangent.lets));
    let (name, out) = (format_ident!("{}", f.name), format_ident!("{}", f.output));
    let doc = doc_attrs(&f.doc);
    let (params, _) = params(m, f);
    let (total, rows, store) = column_store(f, record)?;
    let item = quote! {
        #doc
        #[allow(clippy::approx_constant, clippy::excessive_precision, clippy::identity_op)]
        pub fn #name(&self, #(#params,)* out: &mut #out) {
            #k_binding
            #primal_lets
            for c in 0..#total {
                // The unit direction of column c.
                let mut d = [0.0; #total];
                if let Some(one) = d.get_mut(c) {
                    *one = 1.0;
                }
                let mut col = [0.0; #rows];
                #tangent_lets
                for (r, v) in col.iter().enumerate() {
                    #store
                }
            }
        }
    };
    Ok((item, ops))
}

/// The columns of a Jacobian record (`total`), its rows, and the statement that stores `*v`,
/// row `r` of column `c`, into `out.field[r][c - offset]` of the field whose block holds `c`.
pub(super) fn column_store(
    f: &FunctionSpec,
    record: &crate::spec::Record,
) -> Result<(TokenStream, TokenStream, TokenStream), GenError> {
    // The column blocks: one per field of the Jacobian, `out.field[r][c - offset]`.
    let mut offset = quote!(0);
    let mut blocks: Vec<(TokenStream, TokenStream, TokenStream)> = Vec::new();
    let mut rows = quote!(0);
    for field in &record.fields {
        let Ty::Array(r, inner) = &field.ty else {
            return Err(GenError::Internal(format!("`{}`: not a matrix", f.name)));
        };
        let Ty::Array(c, _) = inner.as_ref() else {
            return Err(GenError::Internal(format!("`{}`: not a matrix", f.name)));
        };
        rows = r.tokens();
        let (fname, width) = (format_ident!("{}", field.name), c.tokens());
        let end = quote!(#offset + #width);
        blocks.push((quote!(#fname), offset.clone(), end.clone()));
        offset = end;
    }
    let mut store = TokenStream::new();
    for (k, (fname, start, end)) in blocks.iter().enumerate() {
        let cond = quote! { c < #end };
        let write = quote! {
            if let Some(slot) = out.#fname.get_mut(r).and_then(|row| row.get_mut(c - (#start))) {
                *slot = *v;
            }
        };
        if k > 0 {
            store.extend(quote! { else });
        }
        store.extend(quote! { if #cond { #write } });
    }
    Ok((offset, rows, store))
}
