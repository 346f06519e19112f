//! The lane types of the batch and pair bodies (`Lanes`, `Half`, `Fused`, `Pair`) and their
//! arithmetic.

use std::collections::BTreeMap;

use proc_macro2::TokenStream;
use quote::{format_ident, quote};

use super::ScalarType;

/// States per batch: one AVX-512 register of lanes (8 f64, 16 f32), two AVX2 registers. Four f64
/// lanes on AVX2 reached only 0.30x the single-state time per state: eight keep two states'
/// independent work beside every operation of the dependency chain (docs/performance.md, batch
/// rows).
pub(super) fn lane_count(scalar: ScalarType) -> usize {
    match scalar {
        ScalarType::F64 => 8,
        ScalarType::F32 => 16,
    }
}

/// The lane types and their arithmetic for a module on `scalar`, whose batch body uses the
/// operations `batch_ops` and the fused forms `fused_fns`, with `Pair` when `paired`.
pub(super) fn lane_items(
    scalar: ScalarType,
    batch_ops: &BTreeMap<&'static str, usize>,
    fused_fns: &[&str],
    paired: bool,
) -> (TokenStream, TokenStream) {
    let lane_count = lane_count(scalar);
    let lanes_n = proc_macro2::Literal::usize_unsuffixed(lane_count);
    let half_n = proc_macro2::Literal::usize_unsuffixed(lane_count / 2);
    let (sqrt_fn, sin_fn, cos_fn) = match scalar {
        ScalarType::F64 => (quote!(libm::sqrt), quote!(libm::sin), quote!(libm::cos)),
        ScalarType::F32 => (quote!(libm::sqrtf), quote!(libm::sinf), quote!(libm::cosf)),
    };
    // The arithmetic of a lane type `ty` of `count` lanes, spelled out lane by lane (no loops for
    // LLVM to rotate and unroll: the batch body has thousands of them), so the vectorizer sees
    // independent scalar operations. Helpers only for the operations the body uses.
    let lane_arith = |ty: &proc_macro2::Ident, count: usize| -> (Vec<TokenStream>, TokenStream) {
        let l: Vec<proc_macro2::Literal> = (0..count)
            .map(proc_macro2::Literal::usize_unsuffixed)
            .collect();
        let mut helpers = Vec::new();
        for (name, f) in [("sqrt", &sqrt_fn), ("sin", &sin_fn), ("cos", &cos_fn)] {
            if batch_ops.contains_key(name) {
                let ident = format_ident!("{}", name);
                helpers.push(quote! {
                    #[inline(always)]
                    fn #ident(self) -> #ty {
                        #ty([#(#f(self.0[#l])),*])
                    }
                });
            }
        }
        if batch_ops.contains_key("select") {
            helpers.push(quote! {
                /// Lane-wise `if c >= 0 { a } else { b }`, as the scalar code.
                #[inline(always)]
                fn select(c: #ty, a: #ty, b: #ty) -> #ty {
                    #ty([#(if c.0[#l] >= 0.0 { a.0[#l] } else { b.0[#l] }),*])
                }
            });
        }
        let ops: Vec<TokenStream> = [
            ("Add", "add", quote!(+)),
            ("Sub", "sub", quote!(-)),
            ("Mul", "mul", quote!(*)),
            ("Div", "div", quote!(/)),
        ]
        .iter()
        .map(|(tr, m, op)| {
            let (tr, m) = (format_ident!("{}", tr), format_ident!("{}", m));
            quote! {
                impl core::ops::#tr for #ty {
                    type Output = #ty;
                    #[inline(always)]
                    fn #m(self, o: #ty) -> #ty {
                        #ty([#(self.0[#l] #op o.0[#l]),*])
                    }
                }
            }
        })
        .chain(std::iter::once(quote! {
            impl core::ops::Neg for #ty {
                type Output = #ty;
                #[inline(always)]
                fn neg(self) -> #ty {
                    #ty([#(-self.0[#l]),*])
                }
            }
        }))
        .collect();
        (helpers, quote! { #(#ops)* })
    };
    let (lanes_ty, half_ty) = (format_ident!("Lanes"), format_ident!("Half"));
    let pair_items = if paired {
        pair_type(&lane_arith(&format_ident!("Pair"), 2).1)
    } else {
        quote! {}
    };
    let (lane_helpers, lane_ops) = lane_arith(&lanes_ty, lane_count);
    let (half_helpers, half_portable_ops) = lane_arith(&half_ty, lane_count / 2);
    let half_ops = half_sse2_ops(scalar, &half_portable_ops);
    // `Lanes::half` / `set_half`, with literal indices: lanes of the low and high half, and of a
    // `Half`.
    let lits = |range: std::ops::Range<usize>| -> Vec<proc_macro2::Literal> {
        range.map(proc_macro2::Literal::usize_unsuffixed).collect()
    };
    let (lo, hi, hl) = (
        lits(0..lane_count / 2),
        lits(lane_count / 2..lane_count),
        lits(0..lane_count / 2),
    );
    let fused_items = fused_arith(scalar, lane_count, fused_fns);
    let lane_items = quote! {
        /// Number of states the batch entry points evaluate at once.
        pub const LANES: usize = #lanes_n;
        /// Number of states in a [`Half`] of a batch.
        pub const HALF: usize = #half_n;

        /// One [`Real`] per state of a batch; arithmetic is lane-wise, so LLVM emits SIMD. On
        /// x86-64 one cache line, aligned as one, so that no vector load or store of a batch field
        /// splits across two lines (elsewhere the alignment of `Real`: a Cortex-M frame holding
        /// a batch would have to be realigned).
        #[derive(Clone, Copy, Debug, PartialEq)]
        #[repr(C)]
        #[cfg_attr(target_arch = "x86_64", repr(align(64)))]
        pub struct Lanes(pub [Real; LANES]);

        impl Lanes {
            /// The same value in every lane.
            #[inline(always)]
            pub const fn splat(v: Real) -> Lanes {
                Lanes([v; LANES])
            }

            /// Lanes `H HALF .. (H + 1) HALF` (`H` = 0 or 1).
            #[inline(always)]
            pub fn half<const H: usize>(&self) -> Half {
                const { assert!(H < 2, "a batch has two halves") };
                if H == 0 {
                    Half([#(self.0[#lo]),*])
                } else {
                    Half([#(self.0[#hi]),*])
                }
            }

            /// Overwrites lanes `H HALF .. (H + 1) HALF` (`H` = 0 or 1) with `v`.
            #[inline(always)]
            pub fn set_half<const H: usize>(&mut self, v: Half) {
                const { assert!(H < 2, "a batch has two halves") };
                if H == 0 {
                    #(self.0[#lo] = v.0[#hl];)*
                } else {
                    #(self.0[#hi] = v.0[#hl];)*
                }
            }
            #(#lane_helpers)*
        }

        #lane_ops

        /// Half the lanes of a batch (`HALF` values, one AVX2 register), the unit of the default
        /// entry point unless it is built for AVX-512.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Half(pub [Real; HALF]);

        impl Half {
            /// The same value in every lane.
            #[inline(always)]
            pub const fn splat(v: Real) -> Half {
                Half([v; HALF])
            }
            #(#half_helpers)*
        }
        #fused_items

        #half_ops

    };

    (lane_items, pair_items)
}

/// The body of a lane-type method that applies the x86-64 intrinsic `f` to two registers `reg` at
/// a time: each of `operands` (of type `ty`, `[Real; len]` inside) split into its two halves,
/// `f` on the low halves and on the high halves, the result joined back into a `ty`. The caller
/// states why `f` may be called (the transmutes are between types of one size with no invalid
/// bit patterns).
fn on_two_registers(
    ty: &proc_macro2::Ident,
    len: &proc_macro2::Ident,
    reg: &proc_macro2::Ident,
    f: &proc_macro2::Ident,
    operands: &[TokenStream],
) -> TokenStream {
    let lo: Vec<_> = (0..operands.len())
        .map(|k| format_ident!("lo{}", k))
        .collect();
    let hi: Vec<_> = (0..operands.len())
        .map(|k| format_ident!("hi{}", k))
        .collect();
    quote! {
        use core::arch::x86_64::{#reg, #f};
        use core::mem::transmute;
        type Regs = [#reg; 2];
        unsafe {
            #(let [#lo, #hi] = transmute::<[Real; #len], Regs>(#operands.0);)*
            let r: Regs = [#f(#(#lo),*), #f(#(#hi),*)];
            #ty(transmute::<Regs, [Real; #len]>(r))
        }
    }
}

/// The arithmetic of `Half`: on x86-64 on two SSE2 registers, with the same IEEE operations as
/// the lane-by-lane `portable` form elsewhere (so the bits are the same), written as vector
/// operations because LLVM's SLP vectorizer stops following long chains of scalar ones (the
/// unfused batch body at n >= 16 stayed mostly scalar).
fn half_sse2_ops(scalar: ScalarType, portable: &TokenStream) -> TokenStream {
    let (suffix, reg) = match scalar {
        ScalarType::F64 => ("pd", format_ident!("__m128d")),
        ScalarType::F32 => ("ps", format_ident!("__m128")),
    };
    let (half, half_len) = (format_ident!("Half"), format_ident!("HALF"));
    let ops: Vec<TokenStream> = [
        ("Add", "add"),
        ("Sub", "sub"),
        ("Mul", "mul"),
        ("Div", "div"),
    ]
    .iter()
    .map(|(tr, m)| {
        let (tr, m) = (format_ident!("{}", tr), format_ident!("{}", m));
        let f = format_ident!("_mm_{}_{}", m, suffix);
        let body = on_two_registers(&half, &half_len, &reg, &f, &[quote!(self), quote!(o)]);
        quote! {
            impl core::ops::#tr for Half {
                type Output = Half;
                /// Sound: SSE2 is part of the x86-64 baseline (the transmutes are between types
                /// of one size with no invalid bit patterns).
                #[inline(always)]
                fn #m(self, o: Half) -> Half {
                    #body
                }
            }
        }
    })
    .collect();
    quote! {
        #[cfg(target_arch = "x86_64")]
        mod half_sse2 {
            use super::{Half, Real, HALF};
            #(#ops)*

            impl core::ops::Neg for Half {
                type Output = Half;
                #[inline(always)]
                fn neg(self) -> Half {
                    Half(self.0.map(|v| -v))
                }
            }
        }

        #[cfg(not(target_arch = "x86_64"))]
        mod half_portable {
            use super::Half;
            #portable
        }
    }
}

/// The x86-64 items of the fused batch body: the `Fused` operations it uses (`fns`) on 256-bit
/// (AVX2 and FMA) and 512-bit (AVX-512F) registers, and `realign_frame`.
fn fused_arith(scalar: ScalarType, lanes: usize, fns: &[&str]) -> TokenStream {
    let (suffix, reg256, reg512) = match scalar {
        ScalarType::F64 => ("pd", format_ident!("__m256d"), format_ident!("__m512d")),
        ScalarType::F32 => ("ps", format_ident!("__m256"), format_ident!("__m512")),
    };
    let per256 = lanes / 2;
    let docs = |f: &str| match f {
        "mul_add" => " `a * b + c`, rounded once.",
        "mul_sub" => " `a * b - c`, rounded once.",
        _ => " `c - a * b`, rounded once.",
    };
    let intrinsic = |f: &str| match f {
        "mul_add" => "fmadd",
        "mul_sub" => "fmsub",
        _ => "fnmadd",
    };
    let (mut decls, mut imp256, mut imp512) = (Vec::new(), Vec::new(), Vec::new());
    for &f in fns {
        let (name, doc) = (format_ident!("{}", f), docs(f));
        let i256 = format_ident!("_mm256_{}_{}", intrinsic(f), suffix);
        let i512 = format_ident!("_mm512_{}_{}", intrinsic(f), suffix);
        decls.push(quote! {
            #[doc = #doc]
            ///
            /// # Safety
            /// The CPU must support the implementation's instructions.
            unsafe fn #name(a: Lanes, b: Lanes, c: Lanes) -> Lanes;
        });
        let body = on_two_registers(
            &format_ident!("Lanes"),
            &format_ident!("LANES"),
            &reg256,
            &i256,
            &[quote!(a), quote!(b), quote!(c)],
        );
        imp256.push(quote! {
            /// Sound where the CPU has FMA (the transmutes are between types of one size with
            /// no invalid bit patterns).
            #[inline(always)]
            unsafe fn #name(a: Lanes, b: Lanes, c: Lanes) -> Lanes {
                #body
            }
        });
        imp512.push(quote! {
            /// Sound where the CPU has AVX-512F: the transmutes are between types of one size
            /// with no invalid bit patterns.
            #[inline(always)]
            unsafe fn #name(a: Lanes, b: Lanes, c: Lanes) -> Lanes {
                use core::arch::x86_64::{#reg512, #i512};
                use core::mem::transmute;
                unsafe {
                    let [a, b, c] = [a, b, c].map(|v| transmute::<[Real; LANES], #reg512>(v.0));
                    Lanes(transmute::<#reg512, [Real; LANES]>(#i512(a, b, c)))
                }
            }
        });
    }
    let doc256 =
        format!(" [`Fused`] on two 256-bit registers of {per256} lanes each (AVX2 and FMA).");
    quote! {
        /// Fused multiply-adds on [`Lanes`], for the batch body of the entry points compiled
        /// with FMA.
        #[cfg(target_arch = "x86_64")]
        trait Fused {
            #(#decls)*
        }

        #[doc = #doc256]
        #[cfg(target_arch = "x86_64")]
        struct Fma256;

        #[cfg(target_arch = "x86_64")]
        impl Fused for Fma256 {
            #(#imp256)*
        }

        /// [`Fused`] on one 512-bit register (AVX-512F).
        #[cfg(target_arch = "x86_64")]
        struct Fma512;

        #[cfg(target_arch = "x86_64")]
        impl Fused for Fma512 {
            #(#imp512)*
        }

        /// Makes the entry point it is inlined into realign its stack frame to 64 bytes, so
        /// that its spilled vector registers never straddle a cache line: unaligned, the AVX2
        /// batch took 76 to 139 ns per call depending on the process (docs/performance.md).
        #[cfg(target_arch = "x86_64")]
        #[inline(always)]
        fn realign_frame() {
            #[repr(align(64))]
            #[allow(dead_code)] // only its alignment matters
            struct Line([u8; 64]);
            core::hint::black_box(&mut Line([0; 64]));
        }
    }
}

/// `Pair`, the value type of the paired Jacobian columns: an SSE2 register on x86-64 (always
/// present there), two `f64` elsewhere (`portable_ops`, lane by lane). Bit-identical to scalar
/// code either way: the same IEEE operations, and negation flips the sign bit as `-x` does.
fn pair_type(portable_ops: &TokenStream) -> TokenStream {
    let x86_ops: Vec<TokenStream> = [
        ("Add", "add", "_mm_add_pd"),
        ("Sub", "sub", "_mm_sub_pd"),
        ("Mul", "mul", "_mm_mul_pd"),
        ("Div", "div", "_mm_div_pd"),
    ]
    .iter()
    .map(|(tr, m, f)| {
        let (tr, m, f) = (
            format_ident!("{}", tr),
            format_ident!("{}", m),
            format_ident!("{}", f),
        );
        quote! {
            #[cfg(target_arch = "x86_64")]
            impl core::ops::#tr for Pair {
                type Output = Pair;
                #[inline(always)]
                fn #m(self, o: Pair) -> Pair {
                    // SAFETY: SSE2 is part of the x86-64 baseline.
                    Pair(unsafe { core::arch::x86_64::#f(self.0, o.0) })
                }
            }
        }
    })
    .collect();
    quote! {
        /// Two neighbouring Jacobian columns computed at once: one SSE2 register on x86-64.
        /// Safety of the `unsafe` blocks of its methods: they call SSE2 intrinsics, which every
        /// x86-64 CPU has (the target's baseline), and `store` writes two `f64` into `[f64; 2]`.
        #[cfg(target_arch = "x86_64")]
        #[derive(Clone, Copy)]
        struct Pair(core::arch::x86_64::__m128d);

        #[cfg(target_arch = "x86_64")]
        impl Pair {
            /// `(a, b)`: `a` for the first column, `b` for the second.
            #[inline(always)]
            fn new(a: Real, b: Real) -> Pair {
                // SAFETY: SSE2 is part of the x86-64 baseline.
                Pair(unsafe { core::arch::x86_64::_mm_set_pd(b, a) })
            }

            /// The same value in both lanes.
            #[inline(always)]
            fn splat(v: Real) -> Pair {
                // SAFETY: SSE2 is part of the x86-64 baseline.
                Pair(unsafe { core::arch::x86_64::_mm_set1_pd(v) })
            }

            /// Writes the lanes to `row[c]` and `row[c + 1]`.
            #[inline(always)]
            fn store<const N: usize>(self, row: &mut [Real; N], c: usize) {
                let mut v = [0.0; 2];
                // SAFETY: SSE2 is part of the x86-64 baseline; `v` has room for two `f64`.
                unsafe { core::arch::x86_64::_mm_storeu_pd(v.as_mut_ptr(), self.0) };
                row[c] = v[0];
                row[c + 1] = v[1];
            }
        }

        #(#x86_ops)*

        #[cfg(target_arch = "x86_64")]
        impl core::ops::Neg for Pair {
            type Output = Pair;
            #[inline(always)]
            fn neg(self) -> Pair {
                // SAFETY: SSE2 is part of the x86-64 baseline.
                Pair(unsafe {
                    use core::arch::x86_64::{_mm_set1_pd, _mm_xor_pd};
                    _mm_xor_pd(self.0, _mm_set1_pd(-0.0))
                })
            }
        }

        /// Two neighbouring Jacobian columns computed at once, lane by lane.
        #[cfg(not(target_arch = "x86_64"))]
        #[derive(Clone, Copy)]
        struct Pair([Real; 2]);

        #[cfg(not(target_arch = "x86_64"))]
        impl Pair {
            /// `(a, b)`: `a` for the first column, `b` for the second.
            #[inline(always)]
            fn new(a: Real, b: Real) -> Pair {
                Pair([a, b])
            }

            /// The same value in both lanes.
            #[inline(always)]
            fn splat(v: Real) -> Pair {
                Pair([v; 2])
            }

            /// Writes the lanes to `row[c]` and `row[c + 1]`.
            #[inline(always)]
            fn store<const N: usize>(self, row: &mut [Real; N], c: usize) {
                row[c] = self.0[0];
                row[c + 1] = self.0[1];
            }
        }

        #[cfg(not(target_arch = "x86_64"))]
        const _: () = {
            #portable_ops
        };
    }
}
