//! Every function of a module callable through slices: `FUNCTIONS`, a table of each
//! function's name, its flat inputs and outputs (the layouts of [`crate::spec`]: the slice API's
//! and the C ABI's) and a call that reads the records from the slices, runs the `Model` method
//! and writes its outputs. Callers that choose a function at run time use it: the checks of
//! declared functions ([`crate::check`]), the generated crate's slice API, the no-panic proof.

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

use crate::layout::{self, Part, PartKind};
use crate::spec::{Arg, Catalog, Delivery, FunctionSpec, Ty};

/// `let var: &[Real; len] = ...` (or `&mut`), or the length error naming the slice.
fn sized(part: &Part, len: usize, mutable: bool) -> TokenStream {
    let (var, name) = (part.ident(), part.slice.name.as_str());
    let l = Literal::usize_unsuffixed(len);
    if mutable {
        quote! {
            let got = #var.len();
            let #var: &mut [Real; #l] = (&mut **#var)
                .try_into()
                .map_err(|_| CallError::Length(#name, #l, got))?;
        }
    } else {
        quote! {
            let #var: &[Real; #l] = #var
                .try_into()
                .map_err(|_| CallError::Length(#name, #l, #var.len()))?;
        }
    }
}

/// `read_<record>`: a record read from its slices, their lengths checked.
fn reader(catalog: &Catalog, n: usize, record: &str) -> TokenStream {
    let name = format_ident!("read_{}", record.to_ascii_lowercase());
    let ty = format_ident!("{record}");
    let slices = catalog.slices(record);
    let vars: Vec<proc_macro2::Ident> = slices
        .iter()
        .map(|(s, _)| format_ident!("{}", s.name))
        .collect();
    let checks = slices.iter().map(|(s, t)| {
        let part = Part {
            slice: s.clone(),
            kind: PartKind::Slice(t.clone()),
            status_first: false,
        };
        sized(&part, catalog.len(t, n), false)
    });
    let value = layout::read_record(catalog, n, record, &vars, &quote!());
    quote! {
        fn #name(#(#vars: &[Real]),*) -> Result<#ty, CallError> {
            #(#checks)*
            Ok(#value)
        }
    }
}

/// `call_<name>`: `f` from lists of slices.
fn caller(catalog: &Catalog, n: usize, f: &FunctionSpec, baked: bool) -> TokenStream {
    let inputs = layout::inputs(catalog, f, !baked);
    let outputs = layout::outputs(catalog, f);
    let in_vars: Vec<proc_macro2::Ident> = inputs.iter().map(Part::ident).collect();
    let out_vars: Vec<proc_macro2::Ident> = outputs.iter().map(Part::ident).collect();
    let (ni, no) = (
        Literal::usize_unsuffixed(inputs.len()),
        Literal::usize_unsuffixed(outputs.len()),
    );
    let model = if baked {
        quote! { let model = Model::new(); }
    } else {
        quote! { let model = Model::new(&read_params(params)?).map_err(CallError::Params)?; }
    };
    let mut bindings = Vec::new();
    let mut args = Vec::new();
    for a in &f.args {
        match a {
            Arg::Record(r) => {
                let arg = format_ident!("{}", catalog.record(r).map_or("x", |r| r.arg.as_str()));
                let reader = format_ident!("read_{}", r.to_ascii_lowercase());
                let vars: Vec<proc_macro2::Ident> = catalog
                    .slices(r)
                    .iter()
                    .map(|(s, _)| format_ident!("{}", s.name))
                    .collect();
                bindings.push(quote! { let #arg = #reader(#(#vars),*)?; });
                args.push(quote!(&#arg));
            }
            Arg::Real(name, _, _) => {
                let (var, label) = (format_ident!("{name}"), name.as_str());
                bindings.push(quote! {
                    let #var: Real = match #var {
                        [v] => *v,
                        _ => return Err(CallError::Length(#label, 1, #var.len())),
                    };
                });
                args.push(quote!(#var));
            }
        }
    }
    let checks = outputs.iter().map(|p| sized(p, p.len(catalog, n), true));
    let (name, out) = (format_ident!("{}", f.name), format_ident!("{}", f.output));
    let call = match (&f.delivery, &f.status) {
        (_, Some(_)) => {
            let inner = format_ident!("{}_with_status", f.name);
            quote! { let (value, status) = model.#inner(#(#args),*); }
        }
        (Delivery::Nonzeros(_), None) => {
            let inner = format_ident!("{}_nonzeros", f.name);
            quote! {
                let mut value = #out::ZERO;
                model.#inner(#(#args,)* &mut value);
            }
        }
        (Delivery::Buffer | Delivery::Directional, None) => quote! {
            let mut value = #out::ZERO;
            model.#name(#(#args,)* &mut value);
        },
        (Delivery::Value | Delivery::Literal, None) => {
            quote! { let value = model.#name(#(#args),*); }
        }
    };
    let real = quote!(Real);
    let (prelude, chains) = layout::output_chains(catalog, f, quote!(value), &quote!(), &real);
    let writes = out_vars.iter().zip(&chains).map(|(var, c)| {
        quote! {
            for (slot, v) in #var.iter_mut().zip(#c) {
                *slot = *v;
            }
        }
    });
    let result = if f.status.is_some() {
        quote! {
            if status_code == 0.0 {
                Ok(())
            } else {
                Err(CallError::Status(status_code as usize))
            }
        }
    } else {
        quote! { Ok(()) }
    };
    let caller = format_ident!("call_{}", f.name);
    quote! {
        fn #caller(inputs: &[&[Real]], outputs: &mut [&mut [Real]]) -> Result<(), CallError> {
            let [#(#in_vars),*] = inputs else {
                return Err(CallError::Arity("inputs", #ni, inputs.len()));
            };
            let got = outputs.len();
            let [#(#out_vars),*] = outputs else {
                return Err(CallError::Arity("outputs", #no, got));
            };
            #model
            #(#bindings)*
            #(#checks)*
            #call
            #(#prelude)*
            #(#writes)*
            #result
        }
    }
}

/// The table `FUNCTIONS` of the module's functions `functions`, its types and the callers.
pub(super) fn items(
    catalog: &Catalog,
    n: usize,
    functions: &[&FunctionSpec],
    baked: bool,
) -> TokenStream {
    let mut records: Vec<&str> = if baked { Vec::new() } else { vec!["Params"] };
    for f in functions {
        for a in &f.args {
            if let Arg::Record(r) = a {
                if !records.contains(&r.as_str()) {
                    records.push(r);
                }
            }
        }
    }
    let readers = records.iter().map(|r| reader(catalog, n, r));
    let callers = functions.iter().map(|f| caller(catalog, n, f, baked));
    let rows = functions.iter().map(|f| {
        let arg = |p: &Part| {
            let (name, len) = (
                p.slice.name.as_str(),
                Literal::usize_unsuffixed(p.len(catalog, n)),
            );
            quote!((#name, #len))
        };
        let ins = layout::inputs(catalog, f, !baked);
        let outs = layout::outputs(catalog, f);
        let (ins, outs) = (ins.iter().map(arg), outs.iter().map(arg));
        let (name, caller) = (f.name.as_str(), format_ident!("call_{}", f.name));
        quote! {
            Function {
                name: #name,
                inputs: &[#(#ins),*],
                outputs: &[#(#outs),*],
                call: #caller,
            }
        }
    });
    let params_error = if baked {
        quote! {}
    } else {
        quote! {
            /// The parameters were refused by [`Model::new`].
            Params(ParamsError),
        }
    };
    let _ = Ty::Real;
    quote! {
        /// Why a call through [`FUNCTIONS`] was refused, or the status of a degenerate case.
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub enum CallError {
            /// Wrong number of input or output slices: (which, expected, got).
            Arity(&'static str, usize, usize),
            /// A slice has the wrong length: (which, expected, got).
            Length(&'static str, usize, usize),
            #params_error
            /// The function's status code is not 0 (its outputs are written, with finite
            /// stand-ins where a check failed).
            Status(usize),
        }

        /// How [`Function::call`] is called: the inputs, then the outputs, as slices.
        pub type FunctionCall = fn(&[&[Real]], &mut [&mut [Real]]) -> Result<(), CallError>;

        /// One function of this module called through slices (the layouts of the generated
        /// crate's slice API and of the C ABI), for callers that choose it at run time.
        #[derive(Clone, Copy, Debug)]
        pub struct Function {
            /// The name of the `Model` method.
            pub name: &'static str,
            /// Its inputs in order (the parameters first unless baked; a number as a slice of
            /// one): name and length.
            pub inputs: &'static [(&'static str, usize)],
            /// Its outputs in order (an error status's code first): name and length.
            pub outputs: &'static [(&'static str, usize)],
            /// Reads the inputs, calls the method and writes every output.
            pub call: FunctionCall,
        }

        /// Every function of this module, in the order it lists them.
        pub const FUNCTIONS: &[Function] = &[#(#rows),*];

        #(#readers)*

        #(#callers)*
    }
}
