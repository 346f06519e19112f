//! The API items of a module: its dimensions, and the types of its arguments and outputs, each
//! emitted from its declaration ([`crate::spec::Record`], [`crate::spec::Status`]).

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

use super::ScalarType;
use crate::spec::{Catalog, Record, Status, Ty, TypeSpec};

/// `LINKS`, the dimensions and `Real`.
pub(super) fn constants(n: usize, scalar: ScalarType) -> TokenStream {
    let (dim, adim) = crate::system::dims(n);
    let lit = Literal::usize_unsuffixed;
    let (n_lit, dim_lit, adim_lit) = (lit(n), lit(dim), lit(adim));
    let order = lit(crate::flat::flat_order(n));
    let ty = format_ident!("{}", scalar.name());
    quote! {
        /// Number of cable links this module is specialized for.
        pub const LINKS: usize = #n_lit;
        /// Dimension of the state tangent space, `12 + 4 n`.
        pub const STATE_DIM: usize = #dim_lit;
        /// Dimension of the input `(f, M)`.
        pub const INPUT_DIM: usize = 4;
        /// Number of forward-dynamics outputs, `6 + 7 n`.
        pub const ACCEL_DIM: usize = #adim_lit;
        /// Order of the payload jet the flat map reads, `2 n + 4`.
        pub const FLAT_ORDER: usize = #order;

        /// The scalar type of this module.
        pub type Real = #ty;
    }
}

/// `#[doc = ..]` attributes, one per line of `doc`.
pub(crate) fn doc_attrs(doc: &str) -> TokenStream {
    let lines = doc.lines().map(|l| format!(" {l}"));
    quote! { #(#[doc = #lines])* }
}

/// The Rust type of `ty`.
pub(crate) fn ty_tokens(ty: &Ty) -> TokenStream {
    match ty {
        Ty::Real => quote!(Real),
        Ty::Array(d, inner) => {
            let (inner, d) = (ty_tokens(inner), d.tokens());
            quote!([#inner; #d])
        }
        Ty::Record(name) | Ty::Status(name) => {
            let name = format_ident!("{name}");
            quote!(#name)
        }
    }
}

/// The all-zeros value of `ty` (a record's `ZERO`).
fn zero_tokens(ty: &Ty) -> TokenStream {
    match ty {
        Ty::Real => quote!(0.0),
        Ty::Array(d, inner) => {
            let (inner, d) = (zero_tokens(inner), d.tokens());
            quote!([#inner; #d])
        }
        Ty::Record(name) | Ty::Status(name) => {
            let name = format_ident!("{name}");
            quote!(#name::ZERO)
        }
    }
}

/// The types of the catalog but `Params` (which [`super::params`] emits with `Model`), in order.
pub(super) fn types(catalog: &Catalog) -> TokenStream {
    let items = catalog
        .types
        .iter()
        .filter(|t| t.name() != "Params")
        .map(|t| match t {
            TypeSpec::Record(r) => record(r),
            TypeSpec::Status(s) => status(s),
        });
    quote! { #(#items)* }
}

/// A record: its struct, and its `ZERO` and `to_array` when declared.
pub(crate) fn record(r: &Record) -> TokenStream {
    let name = format_ident!("{}", r.name);
    let doc = doc_attrs(&r.doc);
    let fields = r.fields.iter().map(|f| {
        let (doc, fname, ty) = (
            doc_attrs(&f.doc),
            format_ident!("{}", f.name),
            ty_tokens(&f.ty),
        );
        quote! { #doc pub #fname: #ty, }
    });
    let zero = r.zero.as_ref().map(|zdoc| {
        let zdoc = doc_attrs(zdoc);
        let values = r.fields.iter().map(|f| {
            let (fname, z) = (format_ident!("{}", f.name), zero_tokens(&f.ty));
            quote! { #fname: #z, }
        });
        quote! { #zdoc pub const ZERO: #name = #name { #(#values)* }; }
    });
    let to_array = r.to_array.as_ref().map(|(adoc, len)| {
        let (adoc, len) = (doc_attrs(adoc), format_ident!("{len}"));
        let parts: Vec<TokenStream> = r
            .fields
            .iter()
            .map(|f| {
                let fname = format_ident!("{}", f.name);
                let mut depth = 0;
                let mut t = &f.ty;
                while let Ty::Array(_, inner) = t {
                    depth += 1;
                    t = inner;
                }
                let flatten = (1..depth).map(|_| quote!(.flatten()));
                if depth == 0 {
                    quote! { core::slice::from_ref(&self.#fname).iter() }
                } else {
                    quote! { self.#fname.iter() #(#flatten)* }
                }
            })
            .collect();
        let (first, rest) = parts
            .split_first()
            .map_or((quote!(), &[][..]), |(f, r)| (f.clone(), r));
        quote! {
            #adoc
            pub fn to_array(&self) -> [Real; #len] {
                let mut out = [0.0; #len];
                let mut it = out.iter_mut();
                let values = #first #(.chain(#rest))*;
                for v in values {
                    if let Some(slot) = it.next() {
                        *slot = *v;
                    }
                }
                out
            }
        }
    });
    let methods = match (&zero, &to_array) {
        (None, None) => quote! {},
        _ => quote! { impl #name { #zero #to_array } },
    };
    quote! {
        #doc
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct #name {
            #(#fields)*
        }

        #methods
    }
}

/// A status enum.
fn status(s: &Status) -> TokenStream {
    let name = format_ident!("{}", s.name);
    let doc = doc_attrs(&s.doc);
    let variants = s.variants.iter().map(|v| {
        let (vdoc, vname) = (doc_attrs(&v.doc), format_ident!("{}", v.name));
        match &v.payload {
            Some((field, fdoc)) => {
                let (fdoc, field) = (doc_attrs(fdoc), format_ident!("{field}"));
                quote! { #vdoc #vname { #fdoc #field: usize, }, }
            }
            None => quote! { #vdoc #vname, },
        }
    });
    quote! {
        #doc
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub enum #name {
            #(#variants)*
        }
    }
}
