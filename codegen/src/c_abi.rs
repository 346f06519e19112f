//! The C ABI of one generated module: `extern "C"` wrappers (Rust, printed through
//! quote/prettyplease) and the matching C header (text), over plain arrays in the slice layouts of
//! the generated crate's `slice.rs`.
//!
//! The wrapper file refers to its module as `super::<module>`: compile it as a sibling module of the
//! module it wraps (`mod links3; mod links3_capi;`, or `use quadcable_generated::links3;` next to
//! it). Every function checks its pointers for null, reads its inputs with unaligned loads into
//! locals before it writes anything, and returns a status code; nothing can panic.

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

use crate::crate_lib::ModuleSpec;
use crate::emit::{normalize_newlines, ScalarType};
use crate::layout::{self, Part, PartKind};
use crate::spec::{Arg, Catalog, Delivery, FunctionSpec};
use crate::GenError;

/// Status codes shared by every module's C ABI: (C macro name, value, meaning).
pub const STATUS_CODES: &[(&str, i32, &str)] = &[
    ("QUADCABLE_OK", 0, "success; the outputs were written"),
    (
        "QUADCABLE_ERR_NULL_POINTER",
        -1,
        "an argument is a null pointer; nothing was written",
    ),
    (
        "QUADCABLE_ERR_NON_FINITE",
        -2,
        "a parameter is NaN or infinite; nothing was written",
    ),
    (
        "QUADCABLE_ERR_QUADROTOR_MASS",
        -3,
        "the quadrotor mass m is not positive; nothing was written",
    ),
    (
        "QUADCABLE_ERR_LINK_MASS",
        -4,
        "a link mass m_i is not positive; nothing was written",
    ),
    (
        "QUADCABLE_ERR_LINK_LENGTH",
        -5,
        "a link length l_i is not positive; nothing was written",
    ),
    (
        "QUADCABLE_ERR_INERTIA",
        -6,
        "J is not symmetric positive definite; nothing was written",
    ),
    (
        "QUADCABLE_ERR_GRAVITY",
        -7,
        "g is negative; nothing was written",
    ),
    (
        "QUADCABLE_ERR_SLACK_LINK",
        -8,
        "the flat map: link out[0] - 3 (0-based) would be slack; out holds finite stand-ins",
    ),
    (
        "QUADCABLE_ERR_THRUST_DEGENERATE",
        -9,
        "the flat map: the thrust vanishes; out holds finite stand-ins",
    ),
    (
        "QUADCABLE_ERR_HEADING_DEGENERATE",
        -10,
        "the flat map: the heading is along b3 or zero; out holds finite stand-ins",
    ),
];

/// What to emit the C ABI for.
#[derive(Clone, Debug, PartialEq)]
pub struct CAbiSpec {
    /// The module (link count and scalar type).
    pub module: ModuleSpec,
    /// Whether the module was generated with baked parameters (`Model::new()` takes none).
    pub baked: bool,
    /// The command written in both headers as the way to regenerate the files.
    pub command: String,
    /// The module's functions and types (those with a C form get a wrapper):
    /// [`crate::crate_lib::crate_catalog`] for a committed module, [`crate::EmittedModule`]'s
    /// for one a build script generates.
    pub catalog: Catalog,
}

/// The emitted C ABI of one module.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CAbi {
    /// File name of the Rust wrappers, `<module>_capi.rs`.
    pub rust_file: String,
    /// The Rust wrappers (`#[no_mangle] extern "C"` functions), header comment included.
    pub rust: String,
    /// File name of the C header, `quadcable_<module>.h`.
    pub header_file: String,
    /// The C header.
    pub header: String,
}

/// The marker line the wrapper file carries so that tools can identify it without parsing Rust.
pub fn marker_line(spec: &CAbiSpec) -> String {
    format!(
        "// quadcable-capi: module={} scalar={} params={}",
        spec.module.name(),
        spec.module.scalar.name(),
        if spec.baked { "baked" } else { "runtime" }
    )
}

/// Emits the Rust wrappers and the C header of one module.
pub fn emit_c_abi(spec: &CAbiSpec) -> Result<CAbi, GenError> {
    let n = spec.module.links;
    if n == 0 || n > crate::MAX_LINKS {
        return Err(GenError::LinkCount(n));
    }
    let name = spec.module.name();
    let rust = rust_wrappers(spec)?;
    Ok(CAbi {
        rust_file: format!("{name}_capi.rs"),
        rust: normalize_newlines(&rust),
        header_file: format!("quadcable_{name}.h"),
        header: normalize_newlines(&c_header(spec)),
    })
}

fn usize_lit(v: usize) -> Literal {
    Literal::usize_unsuffixed(v)
}

/// The functions of `spec` that have a C wrapper, in order.
fn c_functions(spec: &CAbiSpec) -> Vec<&FunctionSpec> {
    let f32 = spec.module.scalar == ScalarType::F32;
    spec.catalog
        .functions
        .iter()
        .filter(|f| f.forms.c_abi && (f.forms.f32 || !f32))
        .collect()
}

/// Every distinct array of the module's C functions, in order of first use (parameters first
/// unless baked).
fn arrays(spec: &CAbiSpec) -> Vec<Part> {
    let mut parts: Vec<Part> = Vec::new();
    for f in c_functions(spec) {
        let all = layout::inputs(&spec.catalog, f, !spec.baked)
            .into_iter()
            .chain(layout::outputs(&spec.catalog, f));
        for p in all.filter(|p| matches!(p.kind, PartKind::Slice(_))) {
            if !parts.iter().any(|q| q.slice.len_const == p.slice.len_const) {
                parts.push(p);
            }
        }
    }
    parts
}

fn rust_wrappers(spec: &CAbiSpec) -> Result<String, GenError> {
    let n = spec.module.links;
    let name = spec.module.name();
    let loader = model_loader(spec);
    let entries: Vec<TokenStream> = c_functions(spec)
        .into_iter()
        .map(|f| entry_point(spec, &loader, f))
        .collect();
    let items = [
        constants(spec, &loader),
        readers(&loader),
        quote! { #(#entries)* },
        table(spec),
    ];
    let tokens = quote! { #(#items)* };
    let file: syn::File = syn::parse2(tokens)
        .map_err(|e| GenError::Internal(format!("emitted C ABI wrappers do not parse: {e}")))?;
    let body = prettyplease::unparse(&file);
    let header = format!(
        "// @generated by `{cmd}` (quadcable-codegen). Do not edit by hand.\n\
         {marker}\n\
         //\n\
         // C ABI of the module `{name}` ({n} link(s), {scalar}): `extern \"C\"` functions over plain\n\
         // arrays, declared in `quadcable_{name}.h`. Compile this file as a sibling module of `{name}`\n\
         // (it refers to it as `super::{name}`) in a `staticlib` crate; see docs/firmware.md.\n\
         // Array layouts are those of the generated crate's slice entry points.\n\n",
        cmd = spec.command,
        marker = marker_line(spec),
        scalar = spec.module.scalar.name(),
    );
    Ok(format!("{header}{body}"))
}

/// How the wrappers of a module get its `Model`: from a `params` array (run-time parameters) or
/// as the baked constants.
struct Loader {
    /// `load_model` (and, for run-time parameters, `params_status`).
    items: TokenStream,
    /// The `params` argument of each entry point, or nothing.
    arg: TokenStream,
    /// `params.is_null() ||`, or nothing.
    null: TokenStream,
    /// The safety requirement on `params`, or nothing.
    safety: &'static str,
    /// `PARAMS_LEN`, or nothing.
    len_const: TokenStream,
    /// The call of `load_model` in an entry point.
    call: TokenStream,
}

fn model_loader(spec: &CAbiSpec) -> Loader {
    let n = spec.module.links;
    let pl = usize_lit(spec.catalog.len(&crate::spec::Ty::record("Params"), n));
    if spec.baked {
        return Loader {
            items: quote! {
                /// The baked model (its parameters were validated by the generator).
                #[inline(always)]
                fn load_model() -> Result<model::Model, c_int> {
                    Ok(model::Model::new())
                }
            },
            arg: quote! {},
            null: quote! {},
            safety: "",
            len_const: quote! {},
            call: quote! { load_model() },
        };
    }
    let p = format_ident!("p");
    let params = layout::read_record(&spec.catalog, n, "Params", &[p], &quote!(model::));
    Loader {
        items: quote! {
            /// Maps a refused parameter set to its status code.
            fn params_status(e: model::ParamsError) -> c_int {
                match e {
                    model::ParamsError::NonFinite => QUADCABLE_ERR_NON_FINITE,
                    model::ParamsError::QuadrotorMass => QUADCABLE_ERR_QUADROTOR_MASS,
                    model::ParamsError::LinkMass(_) => QUADCABLE_ERR_LINK_MASS,
                    model::ParamsError::LinkLength(_) => QUADCABLE_ERR_LINK_LENGTH,
                    model::ParamsError::Gravity => QUADCABLE_ERR_GRAVITY,
                    model::ParamsError::Inertia => QUADCABLE_ERR_INERTIA,
                }
            }

            /// Reads, validates and precomputes the parameters.
            ///
            /// # Safety
            /// `params` must be valid for reads of [`PARAMS_LEN`] values.
            #[inline(always)]
            unsafe fn load_model(params: *const Real) -> Result<model::Model, c_int> {
                // SAFETY: forwarded from the caller.
                let p: [Real; PARAMS_LEN] = unsafe { load(params) };
                let params = #params;
                model::Model::new(&params).map_err(params_status)
            }
        },
        arg: quote! { params: *const Real, },
        null: quote! { params.is_null() || },
        safety: "`params` must be valid for reads of [`PARAMS_LEN`] values, ",
        len_const: quote! {
            /// Length of the parameter array: `[m, J row-major (9), g, m_1..m_n, l_1..l_n]`.
            pub const PARAMS_LEN: usize = #pl;
        },
        call: quote! { unsafe { load_model(params) } },
    }
}

/// The imports, the status codes and the array lengths.
fn constants(spec: &CAbiSpec, loader: &Loader) -> TokenStream {
    let n = spec.module.links;
    let module = format_ident!("{}", spec.module.name());
    let status_consts: Vec<TokenStream> = STATUS_CODES
        .iter()
        .map(|(cname, value, doc)| {
            let ident = format_ident!("{}", cname);
            let value = Literal::i32_unsuffixed(*value);
            let doc = format!(" `{cname}`: {doc}.");
            quote! { #[doc = #doc] pub const #ident: c_int = #value; }
        })
        .collect();
    let lens = arrays(spec)
        .into_iter()
        .filter(|p| p.slice.name != "params")
        .map(|p| {
            let (c, v) = (
                format_ident!("{}", p.slice.len_const),
                usize_lit(p.len(&spec.catalog, n)),
            );
            let doc = format!(" Length of the `{}` array: {}.", p.slice.name, p.slice.doc);
            quote! { #[doc = #doc] pub const #c: usize = #v; }
        });
    let tl = usize_lit(crate::model::tangent_dim(n));
    let params_len_const = &loader.len_const;
    quote! {
        use core::ffi::c_int;

        use super::#module as model;

        /// The scalar type of the arrays (the module's `Real`).
        pub type Real = model::Real;

        #(#status_consts)*

        #params_len_const
        /// Dimension of the state tangent space, `12 + 4 n`.
        pub const TANGENT_LEN: usize = #tl;
        #(#lens)*
    }
}

/// The unaligned loads and stores, and the reader of the model.
fn readers(loader: &Loader) -> TokenStream {
    let model_loader = &loader.items;
    quote! {
        /// Reads `N` values from `ptr`, which need not be aligned.
        ///
        /// # Safety
        /// `ptr` must be valid for reads of `N` values.
        #[inline(always)]
        unsafe fn load<const N: usize>(ptr: *const Real) -> [Real; N] {
            let mut out = [0.0; N];
            for (i, slot) in out.iter_mut().enumerate() {
                // SAFETY: `i < N` and the caller guarantees `N` readable values.
                *slot = unsafe { ptr.add(i).read_unaligned() };
            }
            out
        }

        /// Writes `values` to consecutive slots from `ptr`, which need not be aligned.
        ///
        /// # Safety
        /// `ptr` must be valid for writes of as many values as `values` yields.
        #[inline(always)]
        unsafe fn store<'a>(values: impl Iterator<Item = &'a Real>, ptr: *mut Real) {
            for (i, v) in values.enumerate() {
                // SAFETY: the caller guarantees room for every value.
                unsafe { ptr.add(i).write_unaligned(*v) };
            }
        }

        #model_loader
    }
}

/// The `extern "C"` wrapper of `f`: `quadcable_<module>_<name>`.
fn entry_point(spec: &CAbiSpec, loader: &Loader, f: &FunctionSpec) -> TokenStream {
    let (catalog, n) = (&spec.catalog, spec.module.links);
    let c_name = format_ident!("quadcable_{}_{}", spec.module.name(), f.name);
    let (params_arg, params_null, params_safety) = (&loader.arg, &loader.null, loader.safety);
    let load_model_call = &loader.call;
    let inputs = layout::inputs(catalog, f, false);
    let outputs = layout::outputs(catalog, f);
    let path = quote!(model::);
    let args = inputs.iter().map(|p| {
        let var = p.ident();
        match p.kind {
            PartKind::Slice(_) => quote!(#var: *const Real,),
            PartKind::Real => quote!(#var: Real,),
        }
    });
    let outs = outputs.iter().map(|p| {
        let var = p.ident();
        quote!(#var: *mut Real,)
    });
    let pointers: Vec<proc_macro2::Ident> = inputs
        .iter()
        .filter(|p| matches!(p.kind, PartKind::Slice(_)))
        .chain(&outputs)
        .map(Part::ident)
        .collect();
    let loads: Vec<TokenStream> = inputs
        .iter()
        .filter(|p| matches!(p.kind, PartKind::Slice(_)))
        .map(|p| {
            let (var, len) = (p.ident(), format_ident!("{}", p.slice.len_const));
            quote! { let #var: [Real; #len] = unsafe { load(#var) }; }
        })
        .collect();
    let mut bindings = Vec::new();
    let mut call_args = Vec::new();
    for a in &f.args {
        match a {
            Arg::Record(r) => {
                let arg = format_ident!("{}", catalog.record(r).map_or("x", |r| r.arg.as_str()));
                let vars: Vec<proc_macro2::Ident> = catalog
                    .slices(r)
                    .iter()
                    .map(|(s, _)| format_ident!("{}", s.name))
                    .collect();
                let value = layout::read_record(catalog, n, r, &vars, &path);
                bindings.push(quote! { let #arg = #value; });
                call_args.push(quote!(&#arg));
            }
            Arg::Real(name, _, _) => {
                let name = format_ident!("{name}");
                call_args.push(quote!(#name));
            }
        }
    }
    let (name, out) = (format_ident!("{}", f.name), format_ident!("{}", f.output));
    let call = match (&f.delivery, &f.status) {
        (_, Some(_)) => {
            let inner = format_ident!("{}_with_status", f.name);
            quote! { let (value, status) = model.#inner(#(#call_args),*); }
        }
        (Delivery::Nonzeros(_), None) => {
            let inner = format_ident!("{}_nonzeros", f.name);
            quote! {
                let mut value = model::#out::ZERO;
                model.#inner(#(#call_args,)* &mut value);
            }
        }
        (Delivery::Buffer | Delivery::Directional, None) => quote! {
            let mut value = model::#out::ZERO;
            model.#name(#(#call_args,)* &mut value);
        },
        (Delivery::Value | Delivery::Literal, None) => {
            quote! { let value = model.#name(#(#call_args),*); }
        }
    };
    let real = quote!(Real);
    let (prelude, chains) = layout::output_chains(catalog, f, quote!(value), &path, &real);
    let stores = outputs.iter().zip(&chains).map(|(p, c)| {
        let (var, len) = (p.ident(), format_ident!("{}", p.slice.len_const));
        quote! { store((#c).take(#len), #var); }
    });
    let status = f.status.as_ref().and_then(|(s, _)| catalog.status(s));
    let ret = match status {
        Some(s) => {
            let ty = format_ident!("{}", s.name);
            let arms = s.variants.iter().filter_map(|v| {
                let (variant, (_, code)) = (format_ident!("{}", v.name), v.error.as_ref()?);
                let code = format_ident!("{code}");
                Some(match &v.payload {
                    Some(_) => quote! { Err(model::#ty::#variant { .. }) => #code, },
                    None => quote! { Err(model::#ty::#variant) => #code, },
                })
            });
            quote! { match status { Ok(()) => QUADCABLE_OK, #(#arms)* } }
        }
        None => quote! { QUADCABLE_OK },
    };
    let describe = |parts: &[Part], how: &str| -> Vec<String> {
        parts
            .iter()
            .filter(|p| matches!(p.kind, PartKind::Slice(_)))
            .map(|p| {
                format!(
                    "`{}` for {how} of [`{}`] values",
                    p.slice.name, p.slice.len_const
                )
            })
            .collect()
    };
    let mut reqs = describe(&inputs, "reads");
    reqs.extend(describe(&outputs, "writes"));
    let safety = format!(
        " {params_safety}{}. No alignment is required; inputs may overlap outputs (all inputs \
         are read first), outputs must not overlap each other.",
        reqs.join(", ")
    );
    let out_names: Vec<String> = outputs
        .iter()
        .map(|p| format!("`{}`", p.slice.name))
        .collect();
    let mut doc = format!(
        "{} ([`model::Model::{}`]) into {}; returns `QUADCABLE_OK` or an error code",
        f.summary,
        f.name,
        out_names.join(" and ")
    );
    match status {
        Some(_) => doc.push_str(
            ". For a degenerate case the outputs are written with finite stand-ins and the \
             code says why (its status code first in the first output); on any other error \
             nothing is written.",
        ),
        None => doc.push_str(", and writes nothing on error."),
    }
    let doc = crate::emit::doc_attrs(&doc);
    quote! {
        #doc
        ///
        /// # Safety
        #[doc = #safety]
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn #c_name(
            #params_arg
            #(#args)*
            #(#outs)*
        ) -> c_int {
            if #params_null #(#pointers.is_null())||* {
                return QUADCABLE_ERR_NULL_POINTER;
            }
            let model = match #load_model_call {
                Ok(m) => m,
                Err(code) => return code,
            };
            // SAFETY: non-null; the caller guarantees the lengths.
            #(#loads)*
            #(#bindings)*
            #call
            #(#prelude)*
            // SAFETY: the caller guarantees the lengths of the outputs.
            unsafe {
                #(#stores)*
            }
            #ret
        }
    }
}

/// `C_FUNCTIONS`: every C function of the module called through flat arrays whose lengths are
/// checked first, for callers that choose one at run time (the no-panic proof, the checks).
fn table(spec: &CAbiSpec) -> TokenStream {
    let catalog = &spec.catalog;
    let n = spec.module.links;
    let mut shims = Vec::new();
    let mut rows = Vec::new();
    for f in c_functions(spec) {
        let c_name = format_ident!("quadcable_{}_{}", spec.module.name(), f.name);
        let shim = format_ident!("c_{}", f.name);
        let inputs = layout::inputs(catalog, f, !spec.baked);
        let outputs = layout::outputs(catalog, f);
        let in_vars: Vec<proc_macro2::Ident> = inputs.iter().map(Part::ident).collect();
        let out_vars: Vec<proc_macro2::Ident> = outputs.iter().map(Part::ident).collect();
        let checks = inputs.iter().chain(&outputs).map(|p| {
            let (var, name) = (p.ident(), p.slice.name.as_str());
            let len = usize_lit(p.len(catalog, n));
            quote! {
                if #var.len() != #len {
                    return Err(#name);
                }
            }
        });
        let args = inputs.iter().map(|p| {
            let var = p.ident();
            match p.kind {
                PartKind::Slice(_) => quote!(#var.as_ptr()),
                PartKind::Real => quote!(#var[0]),
            }
        });
        let outs = out_vars.iter().map(|v| quote!(#v.as_mut_ptr()));
        shims.push(quote! {
            fn #shim(inputs: &[&[Real]], outputs: &mut [&mut [Real]]) -> Result<c_int, &'static str> {
                let [#(#in_vars),*] = inputs else {
                    return Err("inputs");
                };
                let [#(#out_vars),*] = outputs else {
                    return Err("outputs");
                };
                #(#checks)*
                // SAFETY: every array has the length the function reads or writes (checked
                // above), and the outputs are distinct mutable slices.
                Ok(unsafe { #c_name(#(#args,)* #(#outs),*) })
            }
        });
        let name = f.name.as_str();
        rows.push(quote! { CFunction { name: #name, call: #shim } });
    }
    quote! {
        /// How [`CFunction::call`] is called: the inputs, then the outputs, as arrays.
        pub type CFunctionCall = fn(&[&[Real]], &mut [&mut [Real]]) -> Result<c_int, &'static str>;

        /// One C function of this module called through arrays (the layouts of the module's
        /// `FUNCTIONS`), for callers that choose it at run time.
        #[derive(Clone, Copy, Debug)]
        pub struct CFunction {
            /// The name of the `Model` method it wraps.
            pub name: &'static str,
            /// Calls it with its inputs and outputs in order (a number as an array of one), or
            /// names the array whose length is wrong; the C status code otherwise.
            pub call: CFunctionCall,
        }

        /// Every C function of this module.
        pub const C_FUNCTIONS: &[CFunction] = &[#(#rows),*];

        #(#shims)*
    }
}

fn c_type(scalar: ScalarType) -> &'static str {
    match scalar {
        ScalarType::F32 => "float",
        ScalarType::F64 => "double",
    }
}

/// The conventions of the tangent coordinates, for the header.
const TANGENT: &str = "\
 *   Tangent coordinates (the columns of the Jacobians, the rows of A and of a state's rows):\n\
 *       [dx(3), dv(3), eta(3), dOmega(3), xi_1..xi_n (2 each), domega_1..domega_n (2 each)]:\n\
 *       x + dx, v + dv, R exp(hat(eta)), Omega + dOmega, and per link\n\
 *       (q, omega) -> (exp(hat(xi)) q, exp(hat(xi)) (omega + w)) with xi = b1 xi[0] + b2 xi[1],\n\
 *       w = b1 domega[0] + b2 domega[1]. Basis (b1 x b2 = q): for q3 >= 0,\n\
 *       b1 = (1 - q1^2/(1+q3), -q1 q2/(1+q3), -q1), b2 = (-q1 q2/(1+q3), 1 - q2^2/(1+q3), -q2);\n\
 *       for q3 < 0, b1 = (1 - q1^2/(1-q3), -q1 q2/(1-q3), q1), b2 = (q1 q2/(1-q3), q2^2/(1-q3) - 1, -q2).\n\
 *       Input coordinates: [df, dM(3)].\n";

fn c_header(spec: &CAbiSpec) -> String {
    let n = spec.module.links;
    let name = spec.module.name();
    let upper = format!("QUADCABLE_{}", name.to_ascii_uppercase());
    let real = c_type(spec.module.scalar);
    let prefix = format!("quadcable_{name}");
    let size = match spec.module.scalar {
        ScalarType::F32 => 4,
        ScalarType::F64 => 8,
    };
    let catalog = &spec.catalog;
    let arrays = arrays(spec);
    let mut array_doc = String::new();
    for p in &arrays {
        if p.slice.name == "params" {
            array_doc.push_str(&format!(
                " *   params[{upper}_PARAMS_LEN = {}]: m, J (3x3, row-major, body frame), g,\n\
                 *       m_1..m_n (link point masses, m_n the payload), l_1..l_n (link lengths).\n\
                 *       Validated on every call by the rule of quadcable-params (finite; m, m_i,\n\
                 *       l_i > 0; g >= 0; J symmetric to {tol:e} of its largest entry, positive\n\
                 *       definite); the parameter-only constants are recomputed on every call.\n",
                p.len(catalog, n),
                tol = quadcable_params::INERTIA_SYMMETRY_TOL,
            ));
        } else {
            array_doc.push_str(&format!(
                " *   {}[{upper}_{} = {}]: {}.\n",
                p.slice.name,
                p.slice.len_const,
                p.len(catalog, n),
                p.slice.doc
            ));
        }
    }
    if spec.baked {
        array_doc.insert_str(
            0,
            " * Parameters: baked into the code at generation time (no params argument).\n",
        );
    }
    let status: String = STATUS_CODES
        .iter()
        .map(|(cname, value, doc)| {
            let v = if *value < 0 {
                format!("({value})")
            } else {
                value.to_string()
            };
            format!("/** {doc}. */\n#define {cname} {v}\n")
        })
        .collect();
    let macros: String = arrays
        .iter()
        .map(|p| {
            format!(
                "/** Length of the {} array: {}. */\n#define {upper}_{} {}\n",
                p.slice.name,
                p.slice.doc,
                p.slice.len_const,
                p.len(catalog, n)
            )
        })
        .collect();
    let mut prototypes = String::new();
    let mut stack = Vec::new();
    for f in c_functions(spec) {
        let inputs = layout::inputs(catalog, f, !spec.baked);
        let outputs = layout::outputs(catalog, f);
        let mut params: Vec<String> = inputs
            .iter()
            .map(|p| match p.kind {
                PartKind::Slice(_) => format!("const {real} *{}", p.slice.name),
                PartKind::Real => format!("{real} {}", p.slice.name),
            })
            .collect();
        params.extend(outputs.iter().map(|p| format!("{real} *{}", p.slice.name)));
        prototypes.push_str(&format!(
            "/** {}. */\nint {prefix}_{}({});\n\n",
            f.summary,
            f.name,
            params.join(", ")
        ));
        let bytes = catalog.len(&crate::spec::Ty::record(&f.output), n) * size;
        stack.push(format!(" *   {}: {bytes}\n", f.name));
    }
    format!(
        "/* @generated by `{cmd}` (quadcable-codegen). Do not edit by hand.\n\
         *\n\
         * C ABI of the quadcable module `{name}`: a quadrotor with a payload on a cable of {n}\n\
         * rigid link(s) (Goodarzi, Lee, Lee), scalar `{real}`. Link a static library built from\n\
         * `{name}.rs` and `{name}_capi.rs` (docs/firmware.md). The functions are reentrant: no\n\
         * global state, no heap, no panics (firmware/proof proves the latter at link time).\n\
         *\n\
         * Conventions (as in the generated Rust module): e3 points down (gravity +g e3), thrust\n\
         * -f R e3, R body-to-inertial, Omega in the body frame, q_i unit vectors from the quadrotor\n\
         * toward the payload, omega_i inertial with q_i . omega_i = 0. SI units.\n\
         *\n\
         * Arrays (plain, contiguous `{real}`; no alignment needed; matrices row-major):\n\
         {array_doc}\
         {TANGENT}\
         *\n\
         * Every function returns QUADCABLE_OK or a negative error code and writes its outputs only\n\
         * on success, but for the flat map's three degeneracy codes (SLACK_LINK, THRUST_DEGENERATE,\n\
         * HEADING_DEGENERATE), which write out with finite stand-ins. Inputs may overlap outputs\n\
         * (all inputs are read first); outputs must not overlap each other. Stack: a wrapper holds\n\
         * its function's output struct (bytes below) on top of the generated function's own frame\n\
         * (`cargo xtask firmware` measures both):\n\
         {stack}\
         */\n\
         #ifndef {upper}_H\n\
         #define {upper}_H\n\
         \n\
         #ifndef QUADCABLE_STATUS_CODES\n\
         #define QUADCABLE_STATUS_CODES\n\
         {status}\
         #endif /* QUADCABLE_STATUS_CODES */\n\
         \n\
         /** Number of cable links of this module. */\n\
         #define {upper}_LINKS {n}\n\
         /** Dimension of the state tangent space, 12 + 4 n. */\n\
         #define {upper}_TANGENT_LEN {tl}\n\
         {macros}\
         \n\
         /** The scalar type of every array of this module. */\n\
         typedef {real} {prefix}_real;\n\
         \n\
         #ifdef __cplusplus\n\
         extern \"C\" {{\n\
         #endif\n\
         \n\
         {prototypes}\
         #ifdef __cplusplus\n\
         }} /* extern \"C\" */\n\
         #endif\n\
         \n\
         #endif /* {upper}_H */\n",
        cmd = spec.command,
        stack = stack.concat(),
        tl = crate::model::tangent_dim(n),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(links: usize, scalar: ScalarType, baked: bool) -> CAbiSpec {
        CAbiSpec {
            module: ModuleSpec { links, scalar },
            baked,
            command: format!("cargo xtask gen --links {links} --c-header"),
            catalog: crate::crate_lib::crate_catalog().expect("the built-in declarations"),
        }
    }

    #[test]
    fn header_has_guards_macros_and_prototypes() {
        let abi = emit_c_abi(&spec(3, ScalarType::F64, false)).unwrap();
        assert_eq!(abi.header_file, "quadcable_links3.h");
        assert_eq!(abi.rust_file, "links3_capi.rs");
        let h = &abi.header;
        for needle in [
            "#ifndef QUADCABLE_LINKS3_H",
            "#define QUADCABLE_LINKS3_H",
            "#endif /* QUADCABLE_LINKS3_H */",
            "#ifdef __cplusplus\nextern \"C\" {",
            "#define QUADCABLE_LINKS3_PARAMS_LEN 17",
            "#define QUADCABLE_LINKS3_STATE_LEN 36",
            "#define QUADCABLE_LINKS3_ACCEL_LEN 27",
            "#define QUADCABLE_LINKS3_TANGENT_LEN 24",
            "#define QUADCABLE_ERR_NULL_POINTER (-1)",
            "typedef double quadcable_links3_real;",
            "int quadcable_links3_forward_dynamics(const double *params, const double *state,",
            "int quadcable_links3_jacobians(",
            "int quadcable_links3_linearize(",
            "#define QUADCABLE_LINKS3_PAYLOAD_LEN 33",
            "#define QUADCABLE_LINKS3_FLAT_MAP_LEN 113",
            "#define QUADCABLE_LINKS3_REFERENCE_LEN 66",
            "#define QUADCABLE_ERR_HEADING_DEGENERATE (-10)",
            "int quadcable_links3_flat_map(const double *params, const double *payload,",
            "int quadcable_links3_track(const double *params, const double *state,",
        ] {
            assert!(h.contains(needle), "header lacks {needle:?}:\n{h}");
        }
        assert!(h.contains("#define QUADCABLE_ERR_GRAVITY (-7)"));
        assert!(h.contains("J symmetric to 1e-9 of its largest entry"));
        assert!(abi
            .rust
            .contains("model::ParamsError::Gravity => QUADCABLE_ERR_GRAVITY"));
        // The status codes of the header and of the Rust wrappers are the same table.
        for (name, value, _) in STATUS_CODES {
            assert!(abi
                .rust
                .contains(&format!("pub const {name}: c_int = {value};")));
        }
    }

    #[test]
    fn wrappers_name_every_function_and_the_sibling_module() {
        let abi = emit_c_abi(&spec(5, ScalarType::F32, false)).unwrap();
        let r = &abi.rust;
        assert!(r.contains("// quadcable-capi: module=links5_f32 scalar=f32 params=runtime"));
        assert!(r.contains("use super::links5_f32 as model;"));
        for f in [
            "forward_dynamics",
            "jacobians",
            "linearize",
            "flat_map",
            "track",
        ] {
            assert!(r.contains(&format!(
                "pub unsafe extern \"C\" fn quadcable_links5_f32_{f}("
            )));
        }
        assert!(r.contains("pub const PARAMS_LEN: usize = 21;"));
        assert!(abi
            .header
            .contains("typedef float quadcable_links5_f32_real;"));
        assert!(abi.header.contains("const float *params"));
        // The last state index read is STATE_LEN - 1.
        assert!(r.contains("state[47]") && !r.contains("state[48]"));
    }

    #[test]
    fn baked_modules_take_no_params() {
        let abi = emit_c_abi(&spec(2, ScalarType::F64, true)).unwrap();
        assert!(abi.rust.contains("params=baked"));
        assert!(!abi.rust.contains("PARAMS_LEN"));
        assert!(!abi.rust.contains("params:"));
        assert!(!abi.header.contains("PARAMS_LEN"));
        assert!(abi
            .header
            .contains("int quadcable_links2_forward_dynamics(const double *state,"));
    }

    #[test]
    fn bad_link_counts_are_refused() {
        for n in [0, crate::MAX_LINKS + 1] {
            let err = emit_c_abi(&spec(n, ScalarType::F64, false)).unwrap_err();
            assert!(matches!(err, GenError::LinkCount(m) if m == n));
        }
    }
}
