//! The `generated` crate's `lib.rs`: module declarations and flat, link-count-dispatching entry
//! points (plain slices in, plain slices out) for tools that choose `n` at run time.

use proc_macro2::TokenStream;
use quote::{format_ident, quote};

use crate::emit::{normalize_newlines, ScalarType};
use crate::model::{accel_dim, tangent_dim};
use crate::GenError;

/// One module of the generated crate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct ModuleSpec {
    /// Number of links.
    pub links: usize,
    /// Scalar type.
    pub scalar: ScalarType,
}

impl PartialOrd for ScalarType {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for ScalarType {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        (*self as u8).cmp(&(*other as u8))
    }
}

impl ModuleSpec {
    /// Module (and file stem) name: `links5` or `links5_f32`.
    pub fn name(&self) -> String {
        match self.scalar {
            ScalarType::F64 => format!("links{}", self.links),
            ScalarType::F32 => format!("links{}_f32", self.links),
        }
    }

    /// Parses a file stem produced by [`ModuleSpec::name`].
    pub fn from_name(stem: &str) -> Option<ModuleSpec> {
        let rest = stem.strip_prefix("links")?;
        let (digits, scalar) = match rest.strip_suffix("_f32") {
            Some(d) => (d, ScalarType::F32),
            None => (rest, ScalarType::F64),
        };
        if digits.is_empty()
            || !digits.bytes().all(|b| b.is_ascii_digit())
            || digits.starts_with('0')
        {
            return None;
        }
        let links = digits.parse().ok()?;
        Some(ModuleSpec { links, scalar })
    }

    /// The command that regenerates this module.
    pub fn command(&self) -> String {
        match self.scalar {
            ScalarType::F64 => format!("cargo xtask gen --links {}", self.links),
            ScalarType::F32 => format!("cargo xtask gen --links {} --scalar f32", self.links),
        }
    }
}

fn flat_parts(n: usize) -> TokenStream {
    let m = format_ident!("links{}", n);
    let parts = format_ident!("links{}_parts", n);
    let model_fn = format_ident!("links{}_model", n);
    let (pl, sl) = (
        proc_macro2::Literal::usize_unsuffixed(11 + 2 * n),
        proc_macro2::Literal::usize_unsuffixed(18 + 6 * n),
    );
    let lit = proc_macro2::Literal::usize_unsuffixed;
    let p = |i: usize| {
        let i = lit(i);
        quote!(p[#i])
    };
    let s = |i: usize| {
        let i = lit(i);
        quote!(s[#i])
    };
    let v3 = |f: &dyn Fn(usize) -> TokenStream, o: usize| {
        let (a, b, c) = (f(o), f(o + 1), f(o + 2));
        quote!([#a, #b, #c])
    };
    let m3 = |f: &dyn Fn(usize) -> TokenStream, o: usize| {
        let (a, b, c) = (v3(f, o), v3(f, o + 3), v3(f, o + 6));
        quote!([#a, #b, #c])
    };
    let j = m3(&p, 1);
    let mi: Vec<TokenStream> = (0..n).map(|i| p(11 + i)).collect();
    let li: Vec<TokenStream> = (0..n).map(|i| p(11 + n + i)).collect();
    let (x, v, r, w) = (v3(&s, 0), v3(&s, 3), m3(&s, 6), v3(&s, 15));
    let q: Vec<TokenStream> = (0..n).map(|i| v3(&s, 18 + 3 * i)).collect();
    let om: Vec<TokenStream> = (0..n).map(|i| v3(&s, 18 + 3 * n + 3 * i)).collect();
    quote! {
        fn #model_fn(params: &[f64]) -> Result<#m::Model, FlatError> {
            let p: &[f64; #pl] = params
                .try_into()
                .map_err(|_| FlatError::BadLength("params", #pl, params.len()))?;
            let params = #m::Params { m: p[0], j: #j, g: p[10], mi: [#(#mi),*], li: [#(#li),*] };
            #m::Model::new(&params).map_err(|_| FlatError::InvalidParams)
        }

        fn #parts(
            params: &[f64],
            state: &[f64],
            input: &[f64],
        ) -> Result<(#m::Model, #m::State, #m::Input), FlatError> {
            let model = #model_fn(params)?;
            let s: &[f64; #sl] = state
                .try_into()
                .map_err(|_| FlatError::BadLength("state", #sl, state.len()))?;
            let u: &[f64; 4] = input
                .try_into()
                .map_err(|_| FlatError::BadLength("input", 4, input.len()))?;
            let state = #m::State { x: #x, v: #v, r: #r, big_omega: #w, q: [#(#q),*], omega: [#(#om),*] };
            let input = #m::Input { f: u[0], moment: [u[1], u[2], u[3]] };
            Ok((model, state, input))
        }
    }
}

/// The generated crate's files below `src/`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CrateFiles {
    /// `lib.rs`: crate attributes and module declarations.
    pub lib: String,
    /// `flat.rs`: the slice-based entry points dispatching on `n`.
    pub flat: String,
    /// The runtime the modules share: (path below `src/`, text), `runtime/f64.rs` and the like.
    pub runtime: Vec<(String, String)>,
}

impl CrateFiles {
    /// Every file: (path below `src/`, text), `lib.rs` last.
    pub fn files(&self) -> Vec<(&str, &str)> {
        let mut files: Vec<(&str, &str)> = self
            .runtime
            .iter()
            .map(|(p, t)| (p.as_str(), t.as_str()))
            .collect();
        files.push(("flat.rs", &self.flat));
        files.push(("lib.rs", &self.lib));
        files
    }
}

/// Emits `generated/src/lib.rs`, `flat.rs` and the shared runtime for the given modules (sorted,
/// deduplicated), which are emitted with [`crate::Runtime::Crate`].
pub fn emit_lib(modules: &[ModuleSpec]) -> Result<CrateFiles, GenError> {
    let mut modules = modules.to_vec();
    modules.sort();
    modules.dedup();
    let scalars: Vec<ScalarType> = modules.iter().map(|m| m.scalar).collect();
    let f64s: Vec<usize> = modules
        .iter()
        .filter(|m| m.scalar == ScalarType::F64)
        .map(|m| m.links)
        .collect();
    let lib_header = "// @generated by `cargo xtask gen` (quadcable-codegen). Do not edit by hand.\n\
                      // It lists every module in this folder; `cargo xtask gen --check` fails when it is stale.\n\n";
    let flat_header =
        "// @generated by `cargo xtask gen` (quadcable-codegen). Do not edit by hand.\n\
                       // Slice-based entry points over every f64 module; see lib.rs.\n\n";
    let lib = print(lib_tokens(&modules, &scalars), "lib.rs")?;
    let flat = print(flat_tokens(&f64s), "flat.rs")?;
    Ok(CrateFiles {
        lib: normalize_newlines(&format!("{lib_header}{lib}")),
        flat: normalize_newlines(&format!("{flat_header}use crate::*;\n\n{flat}")),
        runtime: crate::emit::runtime_files(&scalars)?,
    })
}

/// Formats `tokens`, the file `what`.
fn print(tokens: TokenStream, what: &str) -> Result<String, GenError> {
    let file: syn::File = syn::parse2(tokens)
        .map_err(|e| GenError::Internal(format!("emitted {what} does not parse: {e}")))?;
    Ok(prettyplease::unparse(&file))
}

/// `lib.rs`: the crate's attributes, its modules and the runtime they share.
fn lib_tokens(modules: &[ModuleSpec], scalars: &[ScalarType]) -> TokenStream {
    let decls: Vec<TokenStream> = modules
        .iter()
        .map(|m| {
            let name = format_ident!("{}", m.name());
            let doc = format!(
                " Dynamics, Jacobians and linearization for {} link(s), `{}` (`{}`).",
                m.links,
                m.scalar.name(),
                m.command()
            );
            quote! { #[doc = #doc] #[rustfmt::skip] pub mod #name; }
        })
        .collect();
    let runtime = crate::emit::runtime_module(scalars);
    quote! {
        #![no_std]
        #![deny(missing_docs)]
        //! Generated, link-count-specialized dynamics of a quadrotor with a payload on a cable of
        //! rigid links: forward dynamics (O(n) tension formulation), tangent-space Jacobians and the
        //! linearized error dynamics. `no_std`, no allocation, no panics; depends only on `libm`.
        //!
        //! The `linksN` modules share one runtime (their lane types and SIMD wrappers);
        //! `quadcable_codegen::generate` emits the same module with its own copy, one
        //! self-contained file that a build script's output can `include!`. The flat functions
        //! dispatch on `n` at run time, for tools; firmware calls the modules.

        #(#decls)*

        #runtime

        #[rustfmt::skip]
        mod flat;
        pub use flat::*;
    }
}

/// The match arm of `n` in a flat entry point: the model, state and input read from the slices,
/// then `body`.
fn arm(n: usize, body: TokenStream) -> TokenStream {
    let parts = format_ident!("links{}_parts", n);
    let n = proc_macro2::Literal::usize_unsuffixed(n);
    quote! { #n => { let (model, state, input) = #parts(params, state, input)?; #body } }
}

fn forward_dynamics_arm(n: usize) -> TokenStream {
    let k = proc_macro2::Literal::usize_unsuffixed(accel_dim(n));
    arm(
        n,
        quote! {
            let got = out.len();
            let out: &mut [f64; #k] = out
                .try_into()
                .map_err(|_| FlatError::BadLength("out", #k, got))?;
            *out = model.forward_dynamics(&state, &input).to_array();
            Ok(())
        },
    )
}

fn jacobians_arm(n: usize) -> TokenStream {
    let m = format_ident!("links{}", n);
    let (k, d) = (accel_dim(n), tangent_dim(n));
    let lit = proc_macro2::Literal::usize_unsuffixed;
    let (ks, ki) = (lit(k * d), lit(k * 4));
    arm(
        n,
        quote! {
            if jac_state.len() != #ks {
                return Err(FlatError::BadLength("jac_state", #ks, jac_state.len()));
            }
            if jac_input.len() != #ki {
                return Err(FlatError::BadLength("jac_input", #ki, jac_input.len()));
            }
            let mut jac = #m::Jacobians::ZERO;
            model.jacobians_nonzeros(&state, &input, &mut jac);
            copy_rows(jac.state.iter().flatten(), jac_state);
            copy_rows(jac.input.iter().flatten(), jac_input);
            Ok(())
        },
    )
}

fn linearize_arm(n: usize) -> TokenStream {
    let m = format_ident!("links{}", n);
    let d = tangent_dim(n);
    let lit = proc_macro2::Literal::usize_unsuffixed;
    let (la, lb) = (lit(d * d), lit(d * 4));
    arm(
        n,
        quote! {
            if a.len() != #la {
                return Err(FlatError::BadLength("a", #la, a.len()));
            }
            if b.len() != #lb {
                return Err(FlatError::BadLength("b", #lb, b.len()));
            }
            let mut lin = #m::Linearization::ZERO;
            model.linearize(&state, &input, &mut lin);
            copy_rows(lin.a.iter().flatten(), a);
            copy_rows(lin.b.iter().flatten(), b);
            Ok(())
        },
    )
}

/// The statements that read `gains` into `gains: linksN::Gains`.
fn gains_tokens(n: usize) -> TokenStream {
    let m = format_ident!("links{}", n);
    let lit = proc_macro2::Literal::usize_unsuffixed;
    let gl = lit(4 + 2 * n);
    let g = |i: usize| {
        let i = lit(i);
        quote!(g[#i])
    };
    let kq: Vec<TokenStream> = (0..n).map(|i| g(2 + i)).collect();
    let kw: Vec<TokenStream> = (0..n).map(|i| g(2 + n + i)).collect();
    let (kr, kb) = (g(2 + 2 * n), g(3 + 2 * n));
    quote! {
        let g: &[f64; #gl] = gains
            .try_into()
            .map_err(|_| FlatError::BadLength("gains", #gl, gains.len()))?;
        let gains = #m::Gains {
            k_x: g[0],
            k_v: g[1],
            k_q: [#(#kq),*],
            k_omega: [#(#kw),*],
            k_r: #kr,
            k_big_omega: #kb,
        };
    }
}

/// The statements that write the controller's output `c` into `out` (`CONTROL_LEN`).
fn control_out_tokens(n: usize) -> TokenStream {
    let m = format_ident!("links{}", n);
    quote! {
        let status = match c.status {
            #m::ControlStatus::Ok => 0.0,
            #m::ControlStatus::ThrustDegenerate => 1.0,
            #m::ControlStatus::HeadingDegenerate => 2.0,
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
        copy_rows(values, out);
        Ok(())
    }
}

fn control_arm(n: usize) -> TokenStream {
    let m = format_ident!("links{}", n);
    let (gains, write) = (gains_tokens(n), control_out_tokens(n));
    arm(
        n,
        quote! {
            #gains
            let t: &[f64; 6] = target
                .try_into()
                .map_err(|_| FlatError::BadLength("target", 6, target.len()))?;
            let got = out.len();
            let out: &mut [f64; CONTROL_LEN] = out
                .try_into()
                .map_err(|_| FlatError::BadLength("out", CONTROL_LEN, got))?;
            let _ = input;
            let target = #m::Target { x_d: [t[0], t[1], t[2]], b1d: [t[3], t[4], t[5]] };
            let c = model.control(&gains, &target, &state);
            #write
        },
    )
}

fn track_arm(n: usize) -> TokenStream {
    let m = format_ident!("links{}", n);
    let (gains, write) = (gains_tokens(n), control_out_tokens(n));
    let lit = proc_macro2::Literal::usize_unsuffixed;
    let rl = lit(crate::flat::reference_len(n));
    let v3 = |o: usize| {
        let (i, j, k) = (lit(o), lit(o + 1), lit(o + 2));
        quote!([r[#i], r[#j], r[#k]])
    };
    let jets = |o: usize, k: usize| {
        let e: Vec<TokenStream> = (0..k).map(|j| v3(o + 3 * j)).collect();
        quote!([#(#e),*])
    };
    let x = jets(0, 4);
    let q: Vec<TokenStream> = (0..n).map(|i| jets(12 + 12 * i, 4)).collect();
    let (a, b1d) = (jets(12 + 12 * n, 3), jets(21 + 12 * n, 3));
    arm(
        n,
        quote! {
            #gains
            let r: &[f64; #rl] = reference
                .try_into()
                .map_err(|_| FlatError::BadLength("reference", #rl, reference.len()))?;
            let got = out.len();
            let out: &mut [f64; CONTROL_LEN] = out
                .try_into()
                .map_err(|_| FlatError::BadLength("out", CONTROL_LEN, got))?;
            let _ = input;
            let reference = #m::Reference { x: #x, q: [#(#q),*], a: #a, b1d: #b1d };
            let c = model.track(&gains, &reference, &state);
            #write
        },
    )
}

fn flat_map_arm(n: usize) -> TokenStream {
    let m = format_ident!("links{}", n);
    let model_fn = format_ident!("links{}_model", n);
    let lit = proc_macro2::Literal::usize_unsuffixed;
    let order = crate::flat::flat_order(n);
    let (pl, ol) = (lit(3 * (order + 1)), lit(crate::flat::flat_map_len(n)));
    let v3 = |name: &str, o: usize| {
        let a = format_ident!("{}", name);
        let (i, j, k) = (lit(o), lit(o + 1), lit(o + 2));
        quote!([#a[#i], #a[#j], #a[#k]])
    };
    let payload: Vec<TokenStream> = (0..=order).map(|k| v3("pl", 3 * k)).collect();
    let heading: Vec<TokenStream> = (0..3).map(|k| v3("hd", 3 * k)).collect();
    let n_lit = lit(n);
    quote! {
        #n_lit => {
            let model = #model_fn(params)?;
            let pl: &[f64; #pl] = payload
                .try_into()
                .map_err(|_| FlatError::BadLength("payload", #pl, payload.len()))?;
            let hd: &[f64; 9] = b1d
                .try_into()
                .map_err(|_| FlatError::BadLength("b1d", 9, b1d.len()))?;
            let got = out.len();
            let out: &mut [f64; #ol] = out
                .try_into()
                .map_err(|_| FlatError::BadLength("out", #ol, got))?;
            let jets = #m::FlatInput { payload: [#(#payload),*], b1d: [#(#heading),*] };
            let (flat, status) = model.flat_map_with_status(&jets);
            let code = match status {
                Ok(()) => 0.0,
                Err(#m::FlatMapError::ThrustDegenerate) => 1.0,
                Err(#m::FlatMapError::HeadingDegenerate) => 2.0,
                Err(#m::FlatMapError::Slack { link }) => 3.0 + link as f64,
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
            copy_rows(values, out);
            status.map_err(|e| match e {
                #m::FlatMapError::ThrustDegenerate => FlatError::ThrustDegenerate,
                #m::FlatMapError::HeadingDegenerate => FlatError::HeadingDegenerate,
                #m::FlatMapError::Slack { link } => FlatError::Slack(link),
            })
        }
    }
}

/// `flat.rs` for the `f64` modules of `f64s` links.
fn flat_tokens(f64s: &[usize]) -> TokenStream {
    let parts: Vec<TokenStream> = f64s.iter().map(|&n| flat_parts(n)).collect();
    let f64_lits: Vec<proc_macro2::Literal> = f64s
        .iter()
        .map(|&n| proc_macro2::Literal::usize_unsuffixed(n))
        .collect();
    let arms = |f: fn(usize) -> TokenStream| f64s.iter().map(|&n| f(n)).collect::<Vec<_>>();
    let (fd_arms, jac_arms) = (arms(forward_dynamics_arm), arms(jacobians_arm));
    let (lin_arms, control_arms) = (arms(linearize_arm), arms(control_arm));
    let (flat_map_arms, track_arms) = (arms(flat_map_arm), arms(track_arm));
    quote! {
        /// Order of the payload jet the flat map reads for `n` links.
        pub const fn flat_order(n: usize) -> usize {
            2 * n + 4
        }

        /// Length of the flat payload slice: `[x_n, x_n', ..., x_n^(2n+4)]`, 3 values each.
        pub const fn payload_jets_len(n: usize) -> usize {
            3 * (2 * n + 5)
        }

        /// Length of the flat reference slice: `[x jets 0..3 (12), q_i jets 0..3 link-major (12 n),
        /// A jets 0..2 (9), b1d jets 0..2 (9)]`.
        pub const fn reference_len(n: usize) -> usize {
            30 + 12 * n
        }

        /// Length of the flat map's output: `[status, state (state_len), f, M(3), T_1..n,
        /// Omega_dot(3), reference (reference_len)]`; the reference starts at `26 + 7 n`.
        pub const fn flat_map_len(n: usize) -> usize {
            56 + 19 * n
        }

        /// The flat map through flat slices (`b1d = [b1d, b1d', b1d'']`), dispatched on `n`. It
        /// writes all of `out`, status included (0 ok, 1 thrust degenerate, 2 heading
        /// degenerate, `3 + i` link `i` slack; finite stand-ins where a check failed), then
        /// returns the error of a nonzero status.
        pub fn flat_map_flat(
            n: usize,
            params: &[f64],
            payload: &[f64],
            b1d: &[f64],
            out: &mut [f64],
        ) -> Result<(), FlatError> {
            match n {
                #(#flat_map_arms)*
                _ => Err(FlatError::UnsupportedLinks(n)),
            }
        }

        /// Length of the flat controller output: `[f, M(3), status, A(3), A_dot(3), A_ddot(3),
        /// R_c (9, rows), Omega_c(3), Omega_c_dot(3), e_R(3), e_Omega(3)]`; status 0 ok,
        /// 1 thrust degenerate, 2 heading degenerate.
        pub const CONTROL_LEN: usize = 35;

        /// Length of the flat gains slice: `[k_x, k_v, k_q_1..n, k_omega_1..n, k_R/eps^2, k_Omega/eps]`.
        pub const fn gains_len(n: usize) -> usize {
            4 + 2 * n
        }

        /// The geometric controller through flat slices (`target = [x_d, b1d]`), dispatched on `n`.
        /// `input` is ignored (kept so every flat function reads the same `parts`).
        pub fn control_flat(
            n: usize,
            params: &[f64],
            state: &[f64],
            gains: &[f64],
            target: &[f64],
            out: &mut [f64],
        ) -> Result<(), FlatError> {
            let input = &[0.0; 4][..];
            match n {
                #(#control_arms)*
                _ => Err(FlatError::UnsupportedLinks(n)),
            }
        }

        /// The tracking controller through flat slices (`reference` as `reference_len`, the
        /// reference block of `flat_map_flat`'s output), dispatched on `n`; `out` has the layout
        /// of [`control_flat`] (`CONTROL_LEN`).
        pub fn track_flat(
            n: usize,
            params: &[f64],
            state: &[f64],
            gains: &[f64],
            reference: &[f64],
            out: &mut [f64],
        ) -> Result<(), FlatError> {
            let input = &[0.0; 4][..];
            match n {
                #(#track_arms)*
                _ => Err(FlatError::UnsupportedLinks(n)),
            }
        }

        /// Link counts that have an `f64` module, served by the flat entry points.
        pub const AVAILABLE_LINKS: &[usize] = &[#(#f64_lits),*];

        /// Errors of the flat, link-count-dispatching entry points.
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub enum FlatError {
            /// No generated module exists for this number of links.
            UnsupportedLinks(usize),
            /// A slice has the wrong length: (which argument, expected, got).
            BadLength(&'static str, usize, usize),
            /// The parameters are not physical (non-finite, non-positive mass or length, `J` not SPD).
            InvalidParams,
            /// The flat map: link `i` (0-based) would be slack.
            Slack(usize),
            /// The flat map: the thrust vanishes.
            ThrustDegenerate,
            /// The flat map: the heading is along `b3` (or zero).
            HeadingDegenerate,
        }

        /// Length of the flat parameter slice: `[m, J row-major (9), g, m_1..m_n, l_1..l_n]`.
        pub const fn params_len(n: usize) -> usize {
            11 + 2 * n
        }

        /// Length of the flat state slice: `[x, v, R row-major, Omega, q_1..q_n, omega_1..omega_n]`.
        pub const fn state_len(n: usize) -> usize {
            18 + 6 * n
        }

        /// Length of the flat output slice: `[xdd, Omega_dot, omega_dot_1..n, qdd_1..n, T_1..n]`.
        pub const fn accel_len(n: usize) -> usize {
            6 + 7 * n
        }

        /// Dimension of the state tangent space, `12 + 4 n`.
        pub const fn tangent_len(n: usize) -> usize {
            12 + 4 * n
        }

        fn copy_rows<'a>(values: impl Iterator<Item = &'a f64>, out: &mut [f64]) {
            for (slot, v) in out.iter_mut().zip(values) {
                *slot = *v;
            }
        }

        #(#parts)*

        /// Forward dynamics through flat slices (`input = [f, M]`), dispatched on `n`.
        pub fn forward_dynamics_flat(
            n: usize,
            params: &[f64],
            state: &[f64],
            input: &[f64],
            out: &mut [f64],
        ) -> Result<(), FlatError> {
            match n {
                #(#fd_arms)*
                _ => Err(FlatError::UnsupportedLinks(n)),
            }
        }

        /// Jacobians through flat slices: `jac_state` is `accel_len x tangent_len`, `jac_input` is
        /// `accel_len x 4`, both row-major.
        pub fn jacobians_flat(
            n: usize,
            params: &[f64],
            state: &[f64],
            input: &[f64],
            jac_state: &mut [f64],
            jac_input: &mut [f64],
        ) -> Result<(), FlatError> {
            match n {
                #(#jac_arms)*
                _ => Err(FlatError::UnsupportedLinks(n)),
            }
        }

        /// Linearized error dynamics through flat slices: `a` is `tangent_len x tangent_len`, `b` is
        /// `tangent_len x 4`, both row-major.
        pub fn linearize_flat(
            n: usize,
            params: &[f64],
            state: &[f64],
            input: &[f64],
            a: &mut [f64],
            b: &mut [f64],
        ) -> Result<(), FlatError> {
            match n {
                #(#lin_arms)*
                _ => Err(FlatError::UnsupportedLinks(n)),
            }
        }
    }
}
