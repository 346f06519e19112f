//! The slice layouts of [`crate::spec`] in emitted code: the slices a function reads and writes
//! through the slice API and the C ABI, the struct literal that reads a record from its slice,
//! the iterator chain that writes one into its slice, and the codes of a status. Both
//! [`crate::crate_lib`] and [`crate::c_abi`] write these, so the two agree by construction.

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

use crate::spec::{Arg, Catalog, FunctionSpec, Slice, Status, Ty};

/// What one flat argument of a function holds.
#[derive(Clone, Debug)]
pub(crate) enum PartKind {
    /// A slice holding a value of this type (a whole record or one field of it).
    Slice(Ty),
    /// A number passed by value.
    Real,
}

/// One flat argument of a function in the slice API and the C ABI.
#[derive(Clone, Debug)]
pub(crate) struct Part {
    /// The slice (its name, length function and constant, doc).
    pub slice: Slice,
    /// What it holds.
    pub kind: PartKind,
    /// For an output: whether the function's status code comes first.
    pub status_first: bool,
}

impl Part {
    /// The parameter name.
    pub fn ident(&self) -> proc_macro2::Ident {
        format_ident!("{}", self.slice.name)
    }

    /// Its length for `n` links.
    pub fn len(&self, catalog: &Catalog, n: usize) -> usize {
        match &self.kind {
            PartKind::Slice(ty) => catalog.len(ty, n) + usize::from(self.status_first),
            PartKind::Real => 1,
        }
    }

    /// Its length as `[c0, c1, c2]` of `c0 + c1 n + c2 n^2`.
    pub fn len_poly(&self, catalog: &Catalog) -> [usize; 3] {
        match &self.kind {
            PartKind::Slice(ty) => {
                let mut p = catalog.len_poly(ty);
                p[0] += usize::from(self.status_first);
                p
            }
            PartKind::Real => [1, 0, 0],
        }
    }
}

/// The inputs of `f` in the slice order: the parameters (when `params`), then each argument's
/// slices or number.
pub(crate) fn inputs(catalog: &Catalog, f: &FunctionSpec, params: bool) -> Vec<Part> {
    let mut parts = Vec::new();
    if params {
        parts.extend(record_parts(catalog, "Params", false));
    }
    for a in f.slice_args() {
        match a {
            Arg::Record(r) => parts.extend(record_parts(catalog, r, false)),
            Arg::Real(name, doc, _) => parts.push(Part {
                slice: Slice::named(name, doc),
                kind: PartKind::Real,
                status_first: false,
            }),
        }
    }
    parts
}

/// The outputs of `f`: its output record's slices, the status code first in the first.
pub(crate) fn outputs(catalog: &Catalog, f: &FunctionSpec) -> Vec<Part> {
    record_parts(catalog, &f.output, f.status.is_some())
}

fn record_parts(catalog: &Catalog, record: &str, status: bool) -> Vec<Part> {
    catalog
        .slices(record)
        .into_iter()
        .enumerate()
        .map(|(k, (slice, ty))| Part {
            slice,
            kind: PartKind::Slice(ty),
            status_first: status && k == 0,
        })
        .collect()
}

/// `ident[i]` with `i` a literal.
fn at(var: &proc_macro2::Ident, i: usize) -> TokenStream {
    let i = Literal::usize_unsuffixed(i);
    quote!(#var[#i])
}

/// The literal of a value of type `ty` read from the array `var` from index `*from` on, its
/// records named through `path` (`links5::`, `model::`).
pub(crate) fn read(
    catalog: &Catalog,
    n: usize,
    ty: &Ty,
    var: &proc_macro2::Ident,
    from: &mut usize,
    path: &TokenStream,
) -> TokenStream {
    match ty {
        Ty::Real | Ty::Status(_) => {
            let t = at(var, *from);
            *from += 1;
            t
        }
        Ty::Array(d, inner) => {
            let items: Vec<TokenStream> = (0..d.value(n))
                .map(|_| read(catalog, n, inner, var, from, path))
                .collect();
            quote!([#(#items),*])
        }
        Ty::Record(name) => {
            let fields: Vec<TokenStream> = catalog
                .record(name)
                .map(|r| {
                    r.fields
                        .iter()
                        .map(|f| {
                            let (fname, v) = (
                                format_ident!("{}", f.name),
                                read(catalog, n, &f.ty, var, from, path),
                            );
                            quote!(#fname: #v)
                        })
                        .collect()
                })
                .unwrap_or_default();
            let ident = format_ident!("{name}");
            quote!(#path #ident { #(#fields),* })
        }
    }
}

/// The literal of the record `record` from its slices `vars` (one, or one per field).
pub(crate) fn read_record(
    catalog: &Catalog,
    n: usize,
    record: &str,
    vars: &[proc_macro2::Ident],
    path: &TokenStream,
) -> TokenStream {
    match (catalog.record(record), vars) {
        (Some(r), [one]) if catalog.slices(record).len() == 1 => {
            read(catalog, n, &Ty::record(&r.name), one, &mut 0, path)
        }
        (Some(r), _) => {
            let fields = r.fields.iter().zip(vars).map(|(f, var)| {
                let (fname, v) = (
                    format_ident!("{}", f.name),
                    read(catalog, n, &f.ty, var, &mut 0, path),
                );
                quote!(#fname: #v)
            });
            let ident = format_ident!("{record}");
            quote!(#path #ident { #(#fields),* })
        }
        (None, _) => quote!(),
    }
}

/// The code of a status value `expr` as `real` (`f64`, `Real`).
pub(crate) fn encode(
    s: &Status,
    expr: TokenStream,
    path: &TokenStream,
    real: &TokenStream,
) -> TokenStream {
    let ty = format_ident!("{}", s.name);
    let arms = s.variants.iter().map(|v| {
        let (name, code) = (
            format_ident!("{}", v.name),
            Literal::f64_unsuffixed(v.code as f64),
        );
        let pattern = match &v.payload {
            Some((field, _)) => {
                let field = format_ident!("{field}");
                quote!(#path #ty::#name { #field })
            }
            None => quote!(#path #ty::#name),
        };
        let pattern = if s.error {
            quote!(Err(#pattern))
        } else {
            pattern
        };
        let value = match &v.payload {
            Some((field, _)) => {
                let field = format_ident!("{field}");
                quote!(#code + #field as #real)
            }
            None => quote!(#code),
        };
        quote!(#pattern => #value,)
    });
    let ok = if s.error {
        quote!(Ok(()) => 0.0,)
    } else {
        quote!()
    };
    quote! { match #expr { #ok #(#arms)* } }
}

/// The iterators over the numbers of the value `expr` of type `ty`, in layout order; a status
/// field's code is bound in `prelude` first.
pub(crate) fn chain(
    catalog: &Catalog,
    ty: &Ty,
    expr: TokenStream,
    path: &TokenStream,
    real: &TokenStream,
    prelude: &mut Vec<TokenStream>,
) -> Vec<TokenStream> {
    match ty {
        Ty::Real => vec![quote!(core::slice::from_ref(&#expr).iter())],
        Ty::Array(_, inner) => {
            let mut depth = 1;
            let mut t = inner.as_ref();
            while let Ty::Array(_, i) = t {
                depth += 1;
                t = i;
            }
            let flatten = (1..depth).map(|_| quote!(.flatten()));
            vec![quote!(#expr.iter() #(#flatten)*)]
        }
        Ty::Record(name) => catalog
            .record(name)
            .map(|r| {
                r.fields
                    .iter()
                    .flat_map(|f| {
                        let fname = format_ident!("{}", f.name);
                        chain(catalog, &f.ty, quote!(#expr.#fname), path, real, prelude)
                    })
                    .collect()
            })
            .unwrap_or_default(),
        Ty::Status(name) => {
            let var = format_ident!("code_{}", prelude.len());
            if let Some(s) = catalog.status(name) {
                let code = encode(s, expr, path, real);
                prelude.push(quote! { let #var: #real = #code; });
            }
            vec![quote!(core::slice::from_ref(&#var).iter())]
        }
    }
}

/// `first.chain(second)...` of a list of iterators.
pub(crate) fn chained(parts: &[TokenStream]) -> TokenStream {
    match parts.split_first() {
        Some((first, rest)) => quote!(#first #(.chain(#rest))*),
        None => quote!(core::iter::empty()),
    }
}

/// The outputs of a call written into their slices: for each output part, the iterator over
/// its numbers (a status code first where the part says so), with the statements that bind
/// the codes. `value` is the output record's value, `status` the status variable of a
/// function with an error status.
pub(crate) fn output_chains(
    catalog: &Catalog,
    f: &FunctionSpec,
    value: TokenStream,
    path: &TokenStream,
    real: &TokenStream,
) -> (Vec<TokenStream>, Vec<TokenStream>) {
    let mut prelude = Vec::new();
    let parts = outputs(catalog, f);
    let slices = catalog.slices(&f.output);
    let whole = slices.len() == 1;
    let mut chains = Vec::new();
    for (part, (_, ty)) in parts.iter().zip(&slices) {
        let expr = match (whole, ty) {
            (true, _) => value.clone(),
            (false, _) => {
                let k = chains.len();
                let field = catalog
                    .record(&f.output)
                    .and_then(|r| r.fields.get(k))
                    .map(|x| format_ident!("{}", x.name));
                quote!(#value.#field)
            }
        };
        let mut items = Vec::new();
        if part.status_first {
            if let Some(s) = f.status.as_ref().and_then(|(s, _)| catalog.status(s)) {
                let code = encode(s, quote!(status), path, real);
                prelude.push(quote! { let status_code: #real = #code; });
                items.push(quote!(core::slice::from_ref(&status_code).iter()));
            }
        }
        items.extend(chain(catalog, ty, expr, path, real, &mut prelude));
        chains.push(chained(&items));
    }
    (prelude, chains)
}
