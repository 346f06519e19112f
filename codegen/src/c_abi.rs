//! The C ABI of one generated module: `extern "C"` wrappers (Rust, printed through
//! quote/prettyplease) and the matching C header (text), over plain arrays in the flat layouts of
//! the generated crate's `flat.rs`.
//!
//! The wrapper file refers to its module as `super::<module>`: compile it as a sibling module of the
//! module it wraps (`mod links3; mod links3_capi;`, or `use quadcable_generated::links3;` next to
//! it). Every function checks its pointers for null, reads its inputs with unaligned loads into
//! locals before it writes anything, and returns a status code; nothing can panic.

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

use crate::crate_lib::ModuleSpec;
use crate::emit::{normalize_newlines, ScalarType};
use crate::model::{accel_dim, tangent_dim};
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
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CAbiSpec {
    /// The module (link count and scalar type).
    pub module: ModuleSpec,
    /// Whether the module was generated with baked parameters (`Model::new()` takes none).
    pub baked: bool,
    /// The command written in both headers as the way to regenerate the files.
    pub command: String,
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

/// Sizes of the flat arrays of an `n`-link module.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    /// Number of links.
    pub links: usize,
    /// `11 + 2 n`: `[m, J row-major (9), g, m_1..m_n, l_1..l_n]`.
    pub params: usize,
    /// `18 + 6 n`: `[x, v, R row-major, Omega, q_1..q_n, omega_1..omega_n]`.
    pub state: usize,
    /// `4`: `[f, M]`.
    pub input: usize,
    /// `6 + 7 n`: `[xdd, Omega_dot, omega_dot_1..n, qdd_1..n, T_1..n]`.
    pub accel: usize,
    /// `12 + 4 n`: the state tangent dimension.
    pub tangent: usize,
    /// `3 (2 n + 5)`: the payload jets `[x_n, x_n', ..., x_n^(2n+4)]`.
    pub payload: usize,
    /// `56 + 19 n`: the flat map's output (`flat_map_flat`'s layout).
    pub flat: usize,
    /// `4 + 2 n`: the gains `[k_x, k_v, k_q_i, k_omega_i, k_R, k_Omega]`.
    pub gains: usize,
    /// `30 + 12 n`: the tracking reference.
    pub reference: usize,
}

impl Layout {
    /// The layout of an `n`-link module.
    pub fn new(n: usize) -> Layout {
        Layout {
            links: n,
            params: 11 + 2 * n,
            state: 18 + 6 * n,
            input: 4,
            accel: accel_dim(n),
            tangent: tangent_dim(n),
            payload: 3 * (crate::flat::flat_order(n) + 1),
            flat: crate::flat::flat_map_len(n),
            gains: 4 + 2 * n,
            reference: crate::flat::reference_len(n),
        }
    }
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

fn rust_wrappers(spec: &CAbiSpec) -> Result<String, GenError> {
    let n = spec.module.links;
    let lay = Layout::new(n);
    let name = spec.module.name();
    let loader = model_loader(spec, &lay);
    let items = [
        constants(spec, &lay, &loader),
        readers(&loader, n),
        entry_points(spec, &loader),
        flat_entry_points(spec, &loader, &lay),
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
         // Array layouts are those of the generated crate's flat entry points.\n\n",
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

fn model_loader(spec: &CAbiSpec, lay: &Layout) -> Loader {
    let n = lay.links;
    let pl = usize_lit(lay.params);
    let idx = |base: &str, i: usize| -> TokenStream {
        let b = format_ident!("{}", base);
        let i = usize_lit(i);
        quote!(#b[#i])
    };
    let v3 = |base: &str, o: usize| {
        let (a, b, c) = (idx(base, o), idx(base, o + 1), idx(base, o + 2));
        quote!([#a, #b, #c])
    };
    let m3 = |base: &str, o: usize| {
        let (a, b, c) = (v3(base, o), v3(base, o + 3), v3(base, o + 6));
        quote!([#a, #b, #c])
    };

    let (model_loader, params_arg, params_null, params_safety, params_len_const) = if spec.baked {
        (
            quote! {
                /// The baked model (its parameters were validated by the generator).
                #[inline(always)]
                fn load_model() -> Result<model::Model, c_int> {
                    Ok(model::Model::new())
                }
            },
            quote! {},
            quote! {},
            "",
            quote! {},
        )
    } else {
        let j = m3("p", 1);
        let mi: Vec<TokenStream> = (0..n).map(|i| idx("p", 11 + i)).collect();
        let li: Vec<TokenStream> = (0..n).map(|i| idx("p", 11 + n + i)).collect();
        (
            quote! {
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
                    let params = model::Params {
                        m: p[0],
                        j: #j,
                        g: p[10],
                        mi: [#(#mi),*],
                        li: [#(#li),*],
                    };
                    model::Model::new(&params).map_err(params_status)
                }
            },
            quote! { params: *const Real, },
            quote! { params.is_null() || },
            "`params` must be valid for reads of [`PARAMS_LEN`] values, ",
            quote! {
                /// Length of the parameter array: `[m, J row-major (9), g, m_1..m_n, l_1..l_n]`.
                pub const PARAMS_LEN: usize = #pl;
            },
        )
    };
    let load_model_call = if spec.baked {
        quote! { load_model() }
    } else {
        quote! { unsafe { load_model(params) } }
    };
    Loader {
        items: model_loader,
        arg: params_arg,
        null: params_null,
        safety: params_safety,
        len_const: params_len_const,
        call: load_model_call,
    }
}

/// `s[i]` and the like.
fn idx(base: &str, i: usize) -> TokenStream {
    let b = format_ident!("{}", base);
    let i = usize_lit(i);
    quote!(#b[#i])
}

/// `[s[o], s[o + 1], s[o + 2]]`.
fn v3(base: &str, o: usize) -> TokenStream {
    let (a, b, c) = (idx(base, o), idx(base, o + 1), idx(base, o + 2));
    quote!([#a, #b, #c])
}

/// Three rows of [`v3`] from `o`.
fn m3(base: &str, o: usize) -> TokenStream {
    let (a, b, c) = (v3(base, o), v3(base, o + 3), v3(base, o + 6));
    quote!([#a, #b, #c])
}

/// The imports, the status codes and the array lengths.
fn constants(spec: &CAbiSpec, lay: &Layout, loader: &Loader) -> TokenStream {
    let module = format_ident!("{}", spec.module.name());
    let (sl, al, tl) = (
        usize_lit(lay.state),
        usize_lit(lay.accel),
        usize_lit(lay.tangent),
    );
    let (payload, flat, gains, reference) = (
        usize_lit(lay.payload),
        usize_lit(lay.flat),
        usize_lit(lay.gains),
        usize_lit(lay.reference),
    );
    let status_consts: Vec<TokenStream> = STATUS_CODES
        .iter()
        .map(|(cname, value, doc)| {
            let ident = format_ident!("{}", cname);
            let value = Literal::i32_unsuffixed(*value);
            let doc = format!(" `{cname}`: {doc}.");
            quote! { #[doc = #doc] pub const #ident: c_int = #value; }
        })
        .collect();

    let params_len_const = &loader.len_const;
    quote! {
        use core::ffi::c_int;

        use super::#module as model;

        /// The scalar type of the arrays (the module's `Real`).
        pub type Real = model::Real;

        #(#status_consts)*

        #params_len_const
        /// Length of the state array: `[x, v, R row-major, Omega, q_1..q_n, omega_1..omega_n]`.
        pub const STATE_LEN: usize = #sl;
        /// Length of the input array: `[f, M]`.
        pub const INPUT_LEN: usize = 4;
        /// Length of the forward-dynamics output: `[xdd, Omega_dot, omega_dot_1..n, qdd_1..n, T_1..n]`.
        pub const ACCEL_LEN: usize = #al;
        /// Dimension of the state tangent space, `12 + 4 n`.
        pub const TANGENT_LEN: usize = #tl;
        /// Length of `d accel / d state-tangent`, `ACCEL_LEN x TANGENT_LEN` row-major.
        pub const JAC_STATE_LEN: usize = ACCEL_LEN * TANGENT_LEN;
        /// Length of `d accel / d input`, `ACCEL_LEN x 4` row-major.
        pub const JAC_INPUT_LEN: usize = ACCEL_LEN * INPUT_LEN;
        /// Length of the linearization `A`, `TANGENT_LEN x TANGENT_LEN` row-major.
        pub const A_LEN: usize = TANGENT_LEN * TANGENT_LEN;
        /// Length of the linearization `B`, `TANGENT_LEN x 4` row-major.
        pub const B_LEN: usize = TANGENT_LEN * INPUT_LEN;
        /// Length of the payload jets `[x_n, x_n', ..., x_n^(2n+4)]`.
        pub const PAYLOAD_LEN: usize = #payload;
        /// Length of the heading jets `[b1d, b1d', b1d'']`.
        pub const B1D_LEN: usize = 9;
        /// Length of the flat map's output: `[status, state, f, M, T_1..n, Omega_dot, reference]`.
        pub const FLAT_MAP_LEN: usize = #flat;
        /// Length of the gains: `[k_x, k_v, k_q_1..n, k_omega_1..n, k_R/eps^2, k_Omega/eps]`.
        pub const GAINS_LEN: usize = #gains;
        /// Length of the tracking reference: `[x jets 0..3, q_i jets 0..3, A jets 0..2, b1d jets 0..2]`.
        pub const REFERENCE_LEN: usize = #reference;
        /// Length of the controller output: `[f, M, status, A, A_dot, A_ddot, R_c, Omega_c,
        /// Omega_c_dot, e_R, e_Omega]`.
        pub const CONTROL_LEN: usize = 35;
    }
}

/// The unaligned loads and stores, and the readers of the model, the state and the input.
fn readers(loader: &Loader, n: usize) -> TokenStream {
    let model_loader = &loader.items;
    let (x, v, r, w) = (v3("s", 0), v3("s", 3), m3("s", 6), v3("s", 15));
    let q: Vec<TokenStream> = (0..n).map(|i| v3("s", 18 + 3 * i)).collect();
    let om: Vec<TokenStream> = (0..n).map(|i| v3("s", 18 + 3 * n + 3 * i)).collect();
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

        /// Reads the state array.
        ///
        /// # Safety
        /// `state` must be valid for reads of [`STATE_LEN`] values.
        #[inline(always)]
        unsafe fn load_state(state: *const Real) -> model::State {
            // SAFETY: forwarded from the caller.
            let s: [Real; STATE_LEN] = unsafe { load(state) };
            model::State {
                x: #x,
                v: #v,
                r: #r,
                big_omega: #w,
                q: [#(#q),*],
                omega: [#(#om),*],
            }
        }

        /// Reads the input array `[f, M]`.
        ///
        /// # Safety
        /// `input` must be valid for reads of [`INPUT_LEN`] values.
        #[inline(always)]
        unsafe fn load_input(input: *const Real) -> model::Input {
            // SAFETY: forwarded from the caller.
            let u: [Real; INPUT_LEN] = unsafe { load(input) };
            model::Input { f: u[0], moment: [u[1], u[2], u[3]] }
        }
    }
}

/// The three `extern "C"` functions.
fn entry_points(spec: &CAbiSpec, loader: &Loader) -> TokenStream {
    let prefix = format!("quadcable_{}", spec.module.name());
    let fd_fn = format_ident!("{}_forward_dynamics", prefix);
    let jac_fn = format_ident!("{}_jacobians", prefix);
    let lin_fn = format_ident!("{}_linearize", prefix);
    let (params_arg, params_null, params_safety) = (&loader.arg, &loader.null, loader.safety);
    let load_model_call = &loader.call;
    let safety = |outputs: &str| {
        format!(
            " {params_safety}`state` for reads of [`STATE_LEN`] values, `input` for reads of \
             [`INPUT_LEN`] values, {outputs}. No alignment is required; inputs may overlap \
             outputs (all inputs are read first), outputs must not overlap each other."
        )
    };
    let fd_safety = safety("`accel` for writes of [`ACCEL_LEN`] values");
    let jac_safety = safety(
        "`jac_state` for writes of [`JAC_STATE_LEN`] values and `jac_input` for writes of \
         [`JAC_INPUT_LEN`] values",
    );
    let lin_safety =
        safety("`a` for writes of [`A_LEN`] values and `b` for writes of [`B_LEN`] values");

    quote! {
        /// Forward dynamics into `accel` (`[xdd, Omega_dot, omega_dot_i, qdd_i, T_i]`); returns
        /// `QUADCABLE_OK` or an error code, and writes nothing on error.
        ///
        /// # Safety
        #[doc = #fd_safety]
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn #fd_fn(
            #params_arg
            state: *const Real,
            input: *const Real,
            accel: *mut Real,
        ) -> c_int {
            if #params_null state.is_null() || input.is_null() || accel.is_null() {
                return QUADCABLE_ERR_NULL_POINTER;
            }
            let model = match #load_model_call {
                Ok(m) => m,
                Err(code) => return code,
            };
            // SAFETY: non-null; the caller guarantees the lengths.
            let (s, u) = unsafe { (load_state(state), load_input(input)) };
            let out = model.forward_dynamics(&s, &u).to_array();
            // SAFETY: the caller guarantees ACCEL_LEN writable values.
            unsafe { store(out.iter(), accel) };
            QUADCABLE_OK
        }

        /// Jacobians of the forward-dynamics outputs: `jac_state` (`ACCEL_LEN x TANGENT_LEN`) and
        /// `jac_input` (`ACCEL_LEN x 4`), row-major; returns `QUADCABLE_OK` or an error code.
        ///
        /// # Safety
        #[doc = #jac_safety]
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn #jac_fn(
            #params_arg
            state: *const Real,
            input: *const Real,
            jac_state: *mut Real,
            jac_input: *mut Real,
        ) -> c_int {
            if #params_null state.is_null() || input.is_null() || jac_state.is_null()
                || jac_input.is_null()
            {
                return QUADCABLE_ERR_NULL_POINTER;
            }
            let model = match #load_model_call {
                Ok(m) => m,
                Err(code) => return code,
            };
            // SAFETY: non-null; the caller guarantees the lengths.
            let (s, u) = unsafe { (load_state(state), load_input(input)) };
            let mut jac = model::Jacobians::ZERO;
            model.jacobians_nonzeros(&s, &u, &mut jac);
            // SAFETY: the caller guarantees JAC_STATE_LEN and JAC_INPUT_LEN writable values.
            unsafe {
                store(jac.state.iter().flatten(), jac_state);
                store(jac.input.iter().flatten(), jac_input);
            }
            QUADCABLE_OK
        }

        /// Linearized error dynamics `A` (`TANGENT_LEN x TANGENT_LEN`) and `B`
        /// (`TANGENT_LEN x 4`), row-major; returns `QUADCABLE_OK` or an error code.
        ///
        /// # Safety
        #[doc = #lin_safety]
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn #lin_fn(
            #params_arg
            state: *const Real,
            input: *const Real,
            a: *mut Real,
            b: *mut Real,
        ) -> c_int {
            if #params_null state.is_null() || input.is_null() || a.is_null() || b.is_null() {
                return QUADCABLE_ERR_NULL_POINTER;
            }
            let model = match #load_model_call {
                Ok(m) => m,
                Err(code) => return code,
            };
            // SAFETY: non-null; the caller guarantees the lengths.
            let (s, u) = unsafe { (load_state(state), load_input(input)) };
            let mut lin = model::Linearization::ZERO;
            model.linearize(&s, &u, &mut lin);
            // SAFETY: the caller guarantees A_LEN and B_LEN writable values.
            unsafe {
                store(lin.a.iter().flatten(), a);
                store(lin.b.iter().flatten(), b);
            }
            QUADCABLE_OK
        }
    }
}

/// The flat map and the tracking controller: `quadcable_<module>_flat_map` and `_track`.
fn flat_entry_points(spec: &CAbiSpec, loader: &Loader, lay: &Layout) -> TokenStream {
    let n = lay.links;
    let prefix = format!("quadcable_{}", spec.module.name());
    let flat_fn = format_ident!("{}_flat_map", prefix);
    let track_fn = format_ident!("{}_track", prefix);
    let (params_arg, params_null, params_safety) = (&loader.arg, &loader.null, loader.safety);
    let load_model_call = &loader.call;
    let payload: Vec<TokenStream> = (0..lay.payload / 3).map(|k| v3("p", 3 * k)).collect();
    let heading: Vec<TokenStream> = (0..3).map(|k| v3("h", 3 * k)).collect();
    let g = |i: usize| idx("g", i);
    let (kq, kw): (Vec<TokenStream>, Vec<TokenStream>) = (
        (0..n).map(|i| g(2 + i)).collect(),
        (0..n).map(|i| g(2 + n + i)).collect(),
    );
    let (kr, kb) = (g(2 + 2 * n), g(3 + 2 * n));
    let jets = |o: usize, k: usize| {
        let e: Vec<TokenStream> = (0..k).map(|j| v3("r", o + 3 * j)).collect();
        quote!([#(#e),*])
    };
    let rx = jets(0, 4);
    let rq: Vec<TokenStream> = (0..n).map(|i| jets(12 + 12 * i, 4)).collect();
    let (ra, rb) = (jets(12 + 12 * n, 3), jets(21 + 12 * n, 3));
    let flat_safety = format!(
        " {params_safety}`payload` for reads of [`PAYLOAD_LEN`] values, `b1d` for reads of \
         [`B1D_LEN`] values, `out` for writes of [`FLAT_MAP_LEN`] values. No alignment is \
         required; inputs may overlap the output (all inputs are read first)."
    );
    let track_safety = format!(
        " {params_safety}`state` for reads of [`STATE_LEN`] values, `gains` for reads of \
         [`GAINS_LEN`] values, `reference` for reads of [`REFERENCE_LEN`] values, `control` \
         for writes of [`CONTROL_LEN`] values. No alignment is required; inputs may overlap \
         the output (all inputs are read first)."
    );
    quote! {
        /// The flat map into `out` (`[status, state, f, M, T_1..n, Omega_dot, reference]`,
        /// status 0 ok, 1 thrust degenerate, 2 heading degenerate, `3 + i` link `i` slack).
        /// Returns `QUADCABLE_OK`; for a degenerate trajectory `out` is written with finite
        /// stand-ins and the code says why (`QUADCABLE_ERR_SLACK_LINK`, `_THRUST_DEGENERATE`,
        /// `_HEADING_DEGENERATE`); on any other error nothing is written.
        ///
        /// # Safety
        #[doc = #flat_safety]
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn #flat_fn(
            #params_arg
            payload: *const Real,
            b1d: *const Real,
            out: *mut Real,
        ) -> c_int {
            if #params_null payload.is_null() || b1d.is_null() || out.is_null() {
                return QUADCABLE_ERR_NULL_POINTER;
            }
            let model = match #load_model_call {
                Ok(m) => m,
                Err(code) => return code,
            };
            // SAFETY: non-null; the caller guarantees the lengths.
            let (p, h): ([Real; PAYLOAD_LEN], [Real; B1D_LEN]) =
                unsafe { (load(payload), load(b1d)) };
            let jets = model::FlatInput { payload: [#(#payload),*], b1d: [#(#heading),*] };
            let (flat, status) = model.flat_map_with_status(&jets);
            let (code, ret) = match status {
                Ok(()) => (0.0, QUADCABLE_OK),
                Err(model::FlatMapError::ThrustDegenerate) => {
                    (1.0, QUADCABLE_ERR_THRUST_DEGENERATE)
                }
                Err(model::FlatMapError::HeadingDegenerate) => {
                    (2.0, QUADCABLE_ERR_HEADING_DEGENERATE)
                }
                Err(model::FlatMapError::Slack { link }) => {
                    (3.0 + link as Real, QUADCABLE_ERR_SLACK_LINK)
                }
            };
            let (s, r) = (&flat.state, &flat.reference);
            let (head, f) = ([code], [flat.input.f]);
            let values = head
                .iter()
                .chain(s.x.iter())
                .chain(s.v.iter())
                .chain(s.r.iter().flatten())
                .chain(s.big_omega.iter())
                .chain(s.q.iter().flatten())
                .chain(s.omega.iter().flatten())
                .chain(f.iter())
                .chain(flat.input.moment.iter())
                .chain(flat.tension.iter())
                .chain(flat.big_omega_dot.iter())
                .chain(r.x.iter().flatten())
                .chain(r.q.iter().flatten().flatten())
                .chain(r.a.iter().flatten())
                .chain(r.b1d.iter().flatten());
            // Exactly FLAT_MAP_LEN values, whatever the layout above yields.
            let mut all = [0.0 as Real; FLAT_MAP_LEN];
            for (slot, v) in all.iter_mut().zip(values) {
                *slot = *v;
            }
            // SAFETY: the caller guarantees FLAT_MAP_LEN writable values.
            unsafe { store(all.iter(), out) };
            ret
        }

        /// The tracking controller into `control` (the layout of [`CONTROL_LEN`], status 0 ok,
        /// 1 thrust degenerate, 2 heading degenerate in `control[4]`); returns `QUADCABLE_OK` or
        /// an error code, and writes nothing on error.
        ///
        /// # Safety
        #[doc = #track_safety]
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn #track_fn(
            #params_arg
            state: *const Real,
            gains: *const Real,
            reference: *const Real,
            control: *mut Real,
        ) -> c_int {
            if #params_null state.is_null() || gains.is_null() || reference.is_null()
                || control.is_null()
            {
                return QUADCABLE_ERR_NULL_POINTER;
            }
            let model = match #load_model_call {
                Ok(m) => m,
                Err(code) => return code,
            };
            // SAFETY: non-null; the caller guarantees the lengths.
            let (s, g, r): (model::State, [Real; GAINS_LEN], [Real; REFERENCE_LEN]) =
                unsafe { (load_state(state), load(gains), load(reference)) };
            let gains = model::Gains {
                k_x: g[0],
                k_v: g[1],
                k_q: [#(#kq),*],
                k_omega: [#(#kw),*],
                k_r: #kr,
                k_big_omega: #kb,
            };
            let reference = model::Reference { x: #rx, q: [#(#rq),*], a: #ra, b1d: #rb };
            let c = model.track(&gains, &reference, &s);
            let status: Real = match c.status {
                model::ControlStatus::Ok => 0.0,
                model::ControlStatus::ThrustDegenerate => 1.0,
                model::ControlStatus::HeadingDegenerate => 2.0,
            };
            let (head, code) = ([c.f], [status]);
            let values = head
                .iter()
                .chain(c.moment.iter())
                .chain(code.iter())
                .chain(c.a.iter())
                .chain(c.a_dot.iter())
                .chain(c.a_ddot.iter())
                .chain(c.r_c.iter().flatten())
                .chain(c.big_omega_c.iter())
                .chain(c.big_omega_c_dot.iter())
                .chain(c.e_r.iter())
                .chain(c.e_big_omega.iter());
            // Exactly CONTROL_LEN values, whatever the layout above yields.
            let mut all = [0.0 as Real; CONTROL_LEN];
            for (slot, v) in all.iter_mut().zip(values) {
                *slot = *v;
            }
            // SAFETY: the caller guarantees CONTROL_LEN writable values.
            unsafe { store(all.iter(), control) };
            QUADCABLE_OK
        }
    }
}

fn c_type(scalar: ScalarType) -> &'static str {
    match scalar {
        ScalarType::F32 => "float",
        ScalarType::F64 => "double",
    }
}

fn c_header(spec: &CAbiSpec) -> String {
    let n = spec.module.links;
    let lay = Layout::new(n);
    let name = spec.module.name();
    let upper = format!("QUADCABLE_{}", name.to_ascii_uppercase());
    let real = c_type(spec.module.scalar);
    let prefix = format!("quadcable_{name}");
    let size = match spec.module.scalar {
        ScalarType::F32 => 4,
        ScalarType::F64 => 8,
    };
    let jac_bytes = lay.accel * (lay.tangent + 4) * size;
    let lin_bytes = lay.tangent * (lay.tangent + 4) * size;
    let (params_decl, params_doc, params_macro) = if spec.baked {
        (
            String::new(),
            " * Parameters: baked into the code at generation time (no params argument).\n"
                .to_string(),
            String::new(),
        )
    } else {
        (
            format!("const {real} *params, "),
            format!(
                " *   params[{upper}_PARAMS_LEN = {}]: m, J (3x3, row-major, body frame), g,\n\
                 *       m_1..m_n (link point masses, m_n the payload), l_1..l_n (link lengths).\n\
                 *       Validated on every call by the rule of quadcable-params (finite; m, m_i,\n\
                 *       l_i > 0; g >= 0; J symmetric to {tol:e} of its largest entry, positive\n\
                 *       definite); the parameter-only constants are recomputed on every call.\n",
                lay.params,
                tol = quadcable_params::INERTIA_SYMMETRY_TOL,
            ),
            format!(
                "/** Length of the params array: m, J (9, row-major), g, m_1..m_n, l_1..l_n. */\n\
                 #define {upper}_PARAMS_LEN {}\n",
                lay.params
            ),
        )
    };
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
         {params_doc}\
         *   state[{upper}_STATE_LEN = {sl}]: x(3), v(3), R (3x3, row-major), Omega(3),\n\
         *       q_1..q_n (3 each), omega_1..omega_n (3 each).\n\
         *   input[{upper}_INPUT_LEN = 4]: f, M(3) (thrust magnitude, body moment).\n\
         *   accel[{upper}_ACCEL_LEN = {al}]: xdd(3), Omega_dot(3), omega_dot_1..n (3 each),\n\
         *       qdd_1..n (3 each), T_1..n (link tensions, positive when pulling).\n\
         *   jac_state[{upper}_JAC_STATE_LEN = {al} x {tl}]: d accel / d state tangent; rows as accel,\n\
         *       columns the tangent coordinates [dx(3), dv(3), eta(3), dOmega(3), xi_1..xi_n (2 each),\n\
         *       domega_1..domega_n (2 each)]: x + dx, v + dv, R exp(hat(eta)), Omega + dOmega, and per\n\
         *       link (q, omega) -> (exp(hat(xi)) q, exp(hat(xi)) (omega + w)) with xi = b1 xi[0] + b2 xi[1],\n\
         *       w = b1 domega[0] + b2 domega[1]. Basis (b1 x b2 = q): for q3 >= 0,\n\
         *       b1 = (1 - q1^2/(1+q3), -q1 q2/(1+q3), -q1), b2 = (-q1 q2/(1+q3), 1 - q2^2/(1+q3), -q2);\n\
         *       for q3 < 0, b1 = (1 - q1^2/(1-q3), -q1 q2/(1-q3), q1), b2 = (q1 q2/(1-q3), q2^2/(1-q3) - 1, -q2).\n\
         *   jac_input[{upper}_JAC_INPUT_LEN = {al} x 4]: d accel / d (f, M).\n\
         *   a[{upper}_A_LEN = {tl} x {tl}], b[{upper}_B_LEN = {tl} x 4]: linearized error dynamics\n\
         *       d(delta)/dt = A delta + B du in the tangent coordinates above.\n\
         *   payload[{upper}_PAYLOAD_LEN = {pl}]: x_n, x_n', ..., x_n^(2n+4) (3 each), the payload\n\
         *       position's raw derivatives; b1d[{upper}_B1D_LEN = 9]: b1d, b1d', b1d'' (heading).\n\
         *   out[{upper}_FLAT_MAP_LEN = {fl}]: the flat map: status (0 ok, 1 thrust, 2 heading,\n\
         *       3 + i link i slack), state (as above), f, M(3), T_1..n, Omega_dot(3), and from\n\
         *       index 26 + 7n the reference.\n\
         *   reference[{upper}_REFERENCE_LEN = {rl}]: x jets 0..3 (12), q_i jets 0..3 (12 each,\n\
         *       link-major), A = -f R e3 jets 0..2 (9), b1d jets 0..2 (9).\n\
         *   gains[{upper}_GAINS_LEN = {gl}]: k_x, k_v, k_q_1..n, k_omega_1..n, k_R/eps^2, k_Omega/eps.\n\
         *   control[{upper}_CONTROL_LEN = 35]: f, M(3), status (0 ok, 1 thrust, 2 heading\n\
         *       degenerate), A(3), A_dot(3), A_ddot(3), R_c (9, row-major), Omega_c(3),\n\
         *       Omega_c_dot(3), e_R(3), e_Omega(3).\n\
         *\n\
         * Every function returns QUADCABLE_OK or a negative error code and writes its outputs only\n\
         * on success, but for the flat map's three degeneracy codes (SLACK_LINK, THRUST_DEGENERATE,\n\
         * HEADING_DEGENERATE), which write out with finite stand-ins. Inputs may overlap outputs (all inputs are read first); outputs must not\n\
         * overlap each other. Stack: the Jacobian call holds a {jac_bytes}-byte temporary, the\n\
         * linearization a {lin_bytes}-byte one, on top of the generated function's own frame\n\
         * (`cargo xtask firmware` measures both).\n\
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
         {params_macro}\
         /** Length of the state array: x, v, R (9, row-major), Omega, q_1..q_n, omega_1..omega_n. */\n\
         #define {upper}_STATE_LEN {sl}\n\
         /** Length of the input array: f, M. */\n\
         #define {upper}_INPUT_LEN 4\n\
         /** Length of the forward-dynamics output: xdd, Omega_dot, omega_dot_i, qdd_i, T_i. */\n\
         #define {upper}_ACCEL_LEN {al}\n\
         /** Dimension of the state tangent space, 12 + 4 n. */\n\
         #define {upper}_TANGENT_LEN {tl}\n\
         /** Length of d accel / d state tangent (ACCEL_LEN x TANGENT_LEN, row-major). */\n\
         #define {upper}_JAC_STATE_LEN ({al} * {tl})\n\
         /** Length of d accel / d input (ACCEL_LEN x 4, row-major). */\n\
         #define {upper}_JAC_INPUT_LEN ({al} * 4)\n\
         /** Length of A (TANGENT_LEN x TANGENT_LEN, row-major). */\n\
         #define {upper}_A_LEN ({tl} * {tl})\n\
         /** Length of B (TANGENT_LEN x 4, row-major). */\n\
         #define {upper}_B_LEN ({tl} * 4)\n\
         /** Length of the payload jets: x_n, x_n', ..., x_n^(2n+4), 3 each. */\n\
         #define {upper}_PAYLOAD_LEN {pl}\n\
         /** Length of the heading jets: b1d, b1d', b1d''. */\n\
         #define {upper}_B1D_LEN 9\n\
         /** Length of the flat map's output. */\n\
         #define {upper}_FLAT_MAP_LEN {fl}\n\
         /** Length of the gains. */\n\
         #define {upper}_GAINS_LEN {gl}\n\
         /** Length of the tracking reference. */\n\
         #define {upper}_REFERENCE_LEN {rl}\n\
         /** Length of the controller output. */\n\
         #define {upper}_CONTROL_LEN 35\n\
         \n\
         /** The scalar type of every array of this module. */\n\
         typedef {real} {prefix}_real;\n\
         \n\
         #ifdef __cplusplus\n\
         extern \"C\" {{\n\
         #endif\n\
         \n\
         /** Forward dynamics: accelerations and link tensions into accel. */\n\
         int {prefix}_forward_dynamics({params_decl}const {real} *state, const {real} *input,\n\
         \x20   {real} *accel);\n\
         \n\
         /** Jacobians of the forward-dynamics outputs along the state tangent and the input. */\n\
         int {prefix}_jacobians({params_decl}const {real} *state, const {real} *input,\n\
         \x20   {real} *jac_state, {real} *jac_input);\n\
         \n\
         /** Linearized state-error dynamics A, B in the tangent coordinates. */\n\
         int {prefix}_linearize({params_decl}const {real} *state, const {real} *input,\n\
         \x20   {real} *a, {real} *b);\n\
         \n\
         /** The flat map: state, inputs, tensions and tracking reference from the payload's jets. */\n\
         int {prefix}_flat_map({params_decl}const {real} *payload, const {real} *b1d,\n\
         \x20   {real} *out);\n\
         \n\
         /** The tracking controller about a reference (the flat map's). */\n\
         int {prefix}_track({params_decl}const {real} *state, const {real} *gains,\n\
         \x20   const {real} *reference, {real} *control);\n\
         \n\
         #ifdef __cplusplus\n\
         }} /* extern \"C\" */\n\
         #endif\n\
         \n\
         #endif /* {upper}_H */\n",
        cmd = spec.command,
        sl = lay.state,
        al = lay.accel,
        tl = lay.tangent,
        pl = lay.payload,
        fl = lay.flat,
        gl = lay.gains,
        rl = lay.reference,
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
        assert!(r.contains("s[47]") && !r.contains("s[48]"));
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
