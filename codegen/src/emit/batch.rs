//! The batch forward dynamics: the body on `Lanes`, on `Half` and fused, the entry points that run
//! them (`BatchModel`), and the structure-of-arrays types with their packing.

use std::time::Instant;

use proc_macro2::{Literal, TokenStream};
use quote::quote;

use super::functions::targets;
use super::schedule::{LaneKind, Scheduler, Visit};
use super::text::{parse_all, Splices};
use super::{FunctionStats, Module};
use crate::GenError;

/// The batch items of a module.
pub(super) struct BatchItems {
    /// The methods of `impl BatchModel`.
    pub methods: TokenStream,
    /// Operations of one evaluation of the body, by kind.
    pub stats: FunctionStats,
}

/// The three batch bodies and the entry points that run them: on `Lanes` (every state), on
/// `Half` (half the states, which the default entry point runs twice), and on `Lanes` with fused
/// multiply-adds for the AVX2 and AVX-512 entry points.
pub(super) fn batch_methods(m: &Module, splices: &mut Splices) -> Result<BatchItems, GenError> {
    let start = Instant::now();
    let t = m.t;
    let lane = |lanes: LaneKind, fused: bool| Scheduler {
        lanes: Some(lanes),
        fused,
        ..m.scheduler()
    };
    // Written through `out` (each output stored where it is computed): returning a struct
    // literal held every output live to the end and copied it from the stack (docs/performance.md).
    let targets = targets(&t.catalog, t.n, "Accel");
    let schedule = |s: Scheduler| s.schedule(&t.accel, true, "t", Some(&targets), Visit::Outputs);
    let full = schedule(lane(LaneKind::Full, false))?;
    let half = schedule(lane(LaneKind::Half, false))?;
    let fused = schedule(lane(LaneKind::Full, true))?;
    let (full_k, half_k, fused_k) = (full.k_binding(), half.k_binding(), fused.k_binding());
    let full_lets = splices.marker(full.lets);
    let half_lets = splices.marker(half.lets);
    // The runtime's lane types have the arithmetic of the forward dynamics only.
    if let Some(op) = ["sqrt", "sin", "cos", "select"]
        .into_iter()
        .find(|op| full.ops.contains_key(op))
    {
        return Err(GenError::Internal(format!(
            "the batch body needs `{op}` on lanes, which the runtime (emit/runtime) lacks"
        )));
    }
    // Formatted by prettyplease, which breaks the nested calls (the splicer breaks only
    // at operators).
    let fused_lets = parse_all(&fused.lets)?;
    // Through splices, which keep the comments that `quote!` drops.
    let mut entry = |features: &str, imp: &str| {
        splices.marker(vec![
            "realign_frame();".to_string(),
            format!("// SAFETY: compiled with {features}, the instructions `{imp}` uses."),
            format!("unsafe {{ self.forward_dynamics_fused::<{imp}>(s, u, out) }}"),
        ])
    };
    let avx2_body = entry("AVX2 and FMA", "Fma256");
    let avx512_body = entry("AVX-512F", "Fma512");
    let methods = quote! {
        /// [`Model::forward_dynamics`] for `LANES` states at once, laid out as structure of
        /// arrays: the same straight-line code on lanes, which LLVM vectorizes for the target's
        /// SIMD width, with bit-identical results. Built for AVX-512 it runs on all the lanes at
        /// once; otherwise on each [`Half`] in turn (2 `f64` per SSE2 register on the default
        /// x86-64 target). Every field of `out` is overwritten.
        pub fn forward_dynamics_batch(&self, s: &StateBatch, u: &InputBatch, out: &mut AccelBatch) {
            if cfg!(all(target_arch = "x86_64", target_feature = "avx512f")) {
                self.forward_dynamics_lanes(s, u, out)
            } else {
                self.forward_dynamics_half::<0>(s, u, out);
                self.forward_dynamics_half::<1>(s, u, out);
            }
        }

        /// [`BatchModel::forward_dynamics_batch`] compiled with AVX2 and FMA enabled (x86-64-v3),
        /// whatever the build target: two 256-bit registers per [`Lanes`], each product fused
        /// into the sum that reads it (rounded once, so the last bits differ from
        /// [`Model::forward_dynamics`]).
        ///
        /// # Safety
        /// The CPU must support AVX2 and FMA (check with `is_x86_feature_detected!("avx2")`
        /// and `is_x86_feature_detected!("fma")`); calling it from code compiled without them
        /// is therefore `unsafe`.
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        pub fn forward_dynamics_batch_avx2(&self, s: &StateBatch, u: &InputBatch, out: &mut AccelBatch) {
            #avx2_body
        }

        /// [`BatchModel::forward_dynamics_batch`] compiled with AVX-512F enabled, whatever the
        /// build target: one 512-bit register per [`Lanes`], with fused multiply-adds as
        /// [`BatchModel::forward_dynamics_batch_avx2`] (bit-identical to it).
        ///
        /// # Safety
        /// The CPU must support AVX-512F (check with `is_x86_feature_detected!("avx512f")`);
        /// calling it from code compiled without AVX-512F is therefore `unsafe`.
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx512f")]
        pub fn forward_dynamics_batch_avx512(&self, s: &StateBatch, u: &InputBatch, out: &mut AccelBatch) {
            #avx512_body
        }

        /// The batch body on all the lanes, inlined into the entry points.
        #[inline(always)]
        #[allow(clippy::approx_constant, clippy::excessive_precision)]
        fn forward_dynamics_lanes(&self, s: &StateBatch, u: &InputBatch, out: &mut AccelBatch) {
            #full_k
            #full_lets
        }

        /// The batch body on half `H` of the lanes (`H` = 0 or 1), inlined into the entry
        /// points.
        #[inline(always)]
        #[allow(clippy::approx_constant, clippy::excessive_precision)]
        fn forward_dynamics_half<const H: usize>(&self, s: &StateBatch, u: &InputBatch, out: &mut AccelBatch) {
            #half_k
            #half_lets
        }

        /// The batch body on all the lanes with each single-use product fused into the sum
        /// or difference that reads it, inlined into the entry points.
        ///
        /// # Safety
        /// The CPU must support the instructions `F` uses, and the caller be compiled with
        /// them.
        #[cfg(target_arch = "x86_64")]
        #[inline(always)]
        #[allow(clippy::approx_constant, clippy::excessive_precision)]
        unsafe fn forward_dynamics_fused<F: Fused>(&self, s: &StateBatch, u: &InputBatch, out: &mut AccelBatch) {
            #fused_k
            unsafe {
                #(#fused_lets)*
            }
        }
    };
    let stats = FunctionStats {
        name: "forward_dynamics_batch".to_string(),
        ops: full.ops,
        lines: 0,
        on_pairs: false,
        micros: start.elapsed().as_micros(),
        body_methods: vec!["private forward_dynamics_lanes".to_string()],
    };
    Ok(BatchItems { methods, stats })
}

/// `Model::batch`, the method that makes the batch form of a model.
pub(super) fn batch_constructor() -> TokenStream {
    quote! {
        /// The batch form of this model: each precomputed quantity splatted into [`Lanes`]
        /// once here, not at every call.
        pub fn batch(&self) -> BatchModel {
            BatchModel {
                k: core::array::from_fn(|i| Lanes::splat(self.k[i])),
            }
        }
    }
}

/// `BatchModel` and its methods.
pub(super) fn batch_model(nk: usize, methods: &TokenStream) -> TokenStream {
    let nk = Literal::usize_unsuffixed(nk);
    quote! {
        /// A [`Model`] for the batch entry points ([`Model::batch`]): its parameter-only
        /// quantities, one [`Lanes`] each.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct BatchModel {
            k: [Lanes; #nk],
        }

        impl BatchModel {
            #methods
        }
    }
}

/// The structure-of-arrays types of a batch.
pub(super) fn batch_types() -> TokenStream {
    quote! {
        /// `LANES` states as structure of arrays (the fields of [`State`], one lane per state).
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct StateBatch {
            /// Positions.
            pub x: [Lanes; 3],
            /// Velocities.
            pub v: [Lanes; 3],
            /// Attitudes, rows.
            pub r: [[Lanes; 3]; 3],
            /// Body angular velocities.
            pub omega_body: [Lanes; 3],
            /// Link directions.
            pub q: [[Lanes; 3]; LINKS],
            /// Link angular velocities.
            pub omega: [[Lanes; 3]; LINKS],
        }

        /// `LANES` inputs as structure of arrays.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct InputBatch {
            /// Thrusts.
            pub f: Lanes,
            /// Moments.
            pub moment: [Lanes; 3],
        }

        /// Forward-dynamics outputs of a batch.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct AccelBatch {
            /// `x_ddot`.
            pub xdd: [Lanes; 3],
            /// `Omega_dot`.
            pub omega_dot_body: [Lanes; 3],
            /// `omega_dot_i`.
            pub omega_dot: [[Lanes; 3]; LINKS],
            /// `q_ddot_i`.
            pub qdd: [[Lanes; 3]; LINKS],
            /// Tensions.
            pub tension: [Lanes; LINKS],
        }
    }
}

/// Packing and unpacking of batches, unrolled with literal indices (closures over a lane index
/// would keep bounds checks, i.e. panic paths, in the binary).
struct Packing {
    n: usize,
    lanes: usize,
}

fn lit(v: usize) -> Literal {
    Literal::usize_unsuffixed(v)
}

impl Packing {
    /// `Lanes([src[0]path, .., src[LANES - 1]path])`.
    fn gather(&self, src: &TokenStream, path: TokenStream) -> TokenStream {
        let lanes: Vec<TokenStream> = (0..self.lanes)
            .map(|l| {
                let l = lit(l);
                quote! { #src[#l]#path }
            })
            .collect();
        quote! { Lanes([#(#lanes),*]) }
    }

    /// `[gather(path[0]), gather(path[1]), gather(path[2])]`.
    fn gather3(&self, src: &TokenStream, path: TokenStream) -> TokenStream {
        let parts: Vec<TokenStream> = (0..3)
            .map(|k| {
                let k = lit(k);
                self.gather(src, quote! { #path[#k] })
            })
            .collect();
        quote! { [#(#parts),*] }
    }

    /// [`Packing::gather3`] of `src[..].field[i]` for each link `i`.
    fn per_link(&self, src: &TokenStream, field: TokenStream) -> Vec<TokenStream> {
        (0..self.n)
            .map(|i| {
                let i = lit(i);
                self.gather3(src, quote! { .#field[#i] })
            })
            .collect()
    }

    /// Lane `l` of a field of three `Lanes`.
    fn pick3(l: &Literal, v: TokenStream) -> TokenStream {
        quote! { [#v[0].0[#l], #v[1].0[#l], #v[2].0[#l]] }
    }

    /// Lane `l` of a per-link field of three `Lanes` each.
    fn pick_links(&self, l: &Literal, field: TokenStream) -> Vec<TokenStream> {
        (0..self.n)
            .map(|i| {
                let i = lit(i);
                Self::pick3(l, quote! { self.#field[#i] })
            })
            .collect()
    }

    fn states(&self) -> TokenStream {
        let st = quote!(states);
        let (px, pv, pw) = (
            self.gather3(&st, quote!(.x)),
            self.gather3(&st, quote!(.v)),
            self.gather3(&st, quote!(.omega_body)),
        );
        let pr: Vec<TokenStream> = (0..3)
            .map(|a| {
                let a = lit(a);
                self.gather3(&st, quote! { .r[#a] })
            })
            .collect();
        let (pq, po) = (
            self.per_link(&st, quote!(q)),
            self.per_link(&st, quote!(omega)),
        );
        let to_states: Vec<TokenStream> = (0..self.lanes)
            .map(|l| {
                let l = lit(l);
                let (x, v, w) = (
                    Self::pick3(&l, quote!(self.x)),
                    Self::pick3(&l, quote!(self.v)),
                    Self::pick3(&l, quote!(self.omega_body)),
                );
                let r: Vec<TokenStream> = (0..3)
                    .map(|a| {
                        let a = lit(a);
                        Self::pick3(&l, quote! { self.r[#a] })
                    })
                    .collect();
                let (q, o) = (
                    self.pick_links(&l, quote!(q)),
                    self.pick_links(&l, quote!(omega)),
                );
                quote! {
                    State { x: #x, v: #v, r: [#(#r),*], omega_body: #w, q: [#(#q),*], omega: [#(#o),*] }
                }
            })
            .collect();
        quote! {
            impl StateBatch {
                /// Unpacks the batch into one [`State`] per lane.
                pub fn to_states(&self) -> [State; LANES] {
                    [#(#to_states),*]
                }

                /// Packs `LANES` states.
                pub fn from_states(states: &[State; LANES]) -> StateBatch {
                    StateBatch {
                        x: #px,
                        v: #pv,
                        r: [#(#pr),*],
                        omega_body: #pw,
                        q: [#(#pq),*],
                        omega: [#(#po),*],
                    }
                }
            }
        }
    }

    fn inputs(&self) -> TokenStream {
        let inp = quote!(inputs);
        let (pf, pm) = (
            self.gather(&inp, quote!(.f)),
            self.gather3(&inp, quote!(.moment)),
        );
        let to_inputs: Vec<TokenStream> = (0..self.lanes)
            .map(|l| {
                let l = lit(l);
                let m = Self::pick3(&l, quote!(self.moment));
                quote! { Input { f: self.f.0[#l], moment: #m } }
            })
            .collect();
        quote! {
            impl InputBatch {
                /// Unpacks the batch into one [`Input`] per lane.
                pub fn to_inputs(&self) -> [Input; LANES] {
                    [#(#to_inputs),*]
                }

                /// Packs `LANES` inputs.
                pub fn from_inputs(inputs: &[Input; LANES]) -> InputBatch {
                    InputBatch {
                        f: #pf,
                        moment: #pm,
                    }
                }
            }
        }
    }

    fn accels(&self) -> TokenStream {
        let acc = quote!(accels);
        let (a_xdd, a_wdot) = (
            self.gather3(&acc, quote!(.xdd)),
            self.gather3(&acc, quote!(.omega_dot_body)),
        );
        let (a_od, a_qd) = (
            self.per_link(&acc, quote!(omega_dot)),
            self.per_link(&acc, quote!(qdd)),
        );
        let a_ten: Vec<TokenStream> = (0..self.n)
            .map(|i| {
                let i = lit(i);
                self.gather(&acc, quote! { .tension[#i] })
            })
            .collect();
        let unpack: Vec<TokenStream> = (0..self.lanes)
            .map(|l| {
                let l = lit(l);
                let (xdd, wdot) = (
                    Self::pick3(&l, quote!(self.xdd)),
                    Self::pick3(&l, quote!(self.omega_dot_body)),
                );
                let (od, qd) = (
                    self.pick_links(&l, quote!(omega_dot)),
                    self.pick_links(&l, quote!(qdd)),
                );
                let ten: Vec<TokenStream> = (0..self.n)
                    .map(|i| {
                        let i = lit(i);
                        quote! { self.tension[#i].0[#l] }
                    })
                    .collect();
                quote! {
                    Accel {
                        xdd: #xdd,
                        omega_dot_body: #wdot,
                        omega_dot: [#(#od),*],
                        qdd: [#(#qd),*],
                        tension: [#(#ten),*],
                    }
                }
            })
            .collect();
        quote! {
            impl AccelBatch {
                /// All zeros: a buffer for [`BatchModel::forward_dynamics_batch`] to fill in.
                pub const ZERO: AccelBatch = AccelBatch {
                    xdd: [Lanes::splat(0.0); 3],
                    omega_dot_body: [Lanes::splat(0.0); 3],
                    omega_dot: [[Lanes::splat(0.0); 3]; LINKS],
                    qdd: [[Lanes::splat(0.0); 3]; LINKS],
                    tension: [Lanes::splat(0.0); LINKS],
                };

                /// Packs `LANES` accelerations.
                pub fn from_accels(accels: &[Accel; LANES]) -> AccelBatch {
                    AccelBatch {
                        xdd: #a_xdd,
                        omega_dot_body: #a_wdot,
                        omega_dot: [#(#a_od),*],
                        qdd: [#(#a_qd),*],
                        tension: [#(#a_ten),*],
                    }
                }

                /// Unpacks the batch into one [`Accel`] per state.
                pub fn to_accels(&self) -> [Accel; LANES] {
                    [#(#unpack),*]
                }
            }
        }
    }
}

/// `from_states`, `to_states` and the like for `n` links and `lanes` lanes.
pub(super) fn pack_items(n: usize, lanes: usize) -> TokenStream {
    let p = Packing { n, lanes };
    let (states, inputs, accels) = (p.states(), p.inputs(), p.accels());
    quote! {
        #states
        #inputs
        #accels
    }
}
