//! One declaration per emitted function ([`FunctionSpec`]) and per type it reads or returns
//! ([`Record`], [`Status`]): the single source from which the emitter derives the `Model`
//! method and its output struct, the slice API of the generated crate (its dispatch on `n` and
//! its length functions), the C wrapper, the header entry and its length constants, the
//! interpreter's evaluation, the operation counts of the header and the lists other tools read
//! (the no-panic proof's coverage, the firmware report's functions, the bench selection).
//!
//! A layout by position is written once, here: a record's fields in order, each array
//! flattened row-major, a status as one number (its code). The slices of the generated
//! crate, the C arrays and the interpreter's inputs and outputs are these layouts, and the
//! symbols a trace reads are named by the leaf paths of its arguments (`s.q[1][2]`).
//!
//! The built-in declarations are in [`builtin`]; [`crate::declare`] adds a user's.

pub mod builtin;

use proc_macro2::TokenStream;
use quote::quote;

/// A dimension of an emitted array: a number, or one of the constants of a module (which depend
/// on its number of links `n`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Dim {
    /// A fixed length.
    Fixed(usize),
    /// `LINKS`: `n`.
    Links,
    /// `STATE_DIM`: the state tangent dimension, `12 + 4 n`.
    StateDim,
    /// `INPUT_DIM`: `4`.
    InputDim,
    /// `ACCEL_DIM`: the forward-dynamics outputs, `6 + 7 n`.
    AccelDim,
    /// `FLAT_ORDER + 1`: the orders `0..=2n+4` of the payload jet.
    Jets,
    /// `a + b n`, spelled `a + b * LINKS`.
    Affine(usize, usize),
}

impl Dim {
    /// `(a, b)` of the value `a + b n`.
    pub const fn affine(self) -> (usize, usize) {
        match self {
            Dim::Fixed(k) => (k, 0),
            Dim::Links => (0, 1),
            Dim::StateDim => (12, 4),
            Dim::InputDim => (4, 0),
            Dim::AccelDim => (6, 7),
            Dim::Jets => (5, 2),
            Dim::Affine(a, b) => (a, b),
        }
    }

    /// The value for `n` links.
    pub const fn value(self, n: usize) -> usize {
        let (a, b) = self.affine();
        a + b * n
    }

    /// The length as the emitted code spells it (`3`, `LINKS`, `FLAT_ORDER + 1`).
    pub(crate) fn tokens(self) -> TokenStream {
        match self {
            Dim::Fixed(k) => {
                let k = proc_macro2::Literal::usize_unsuffixed(k);
                quote!(#k)
            }
            Dim::Links => quote!(LINKS),
            Dim::StateDim => quote!(STATE_DIM),
            Dim::InputDim => quote!(INPUT_DIM),
            Dim::AccelDim => quote!(ACCEL_DIM),
            Dim::Jets => quote!(FLAT_ORDER + 1),
            Dim::Affine(a, b) => {
                let (a, b) = (
                    proc_macro2::Literal::usize_unsuffixed(a),
                    proc_macro2::Literal::usize_unsuffixed(b),
                );
                match (a.to_string().as_str(), b.to_string().as_str()) {
                    (_, "0") => quote!(#a),
                    ("0", "1") => quote!(LINKS),
                    ("0", _) => quote!(#b * LINKS),
                    (_, "1") => quote!(#a + LINKS),
                    _ => quote!(#a + #b * LINKS),
                }
            }
        }
    }
}

/// The type of a field or an argument.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Ty {
    /// One number (`Real`, the scalar type of the module).
    Real,
    /// `[T; dim]`.
    Array(Dim, Box<Ty>),
    /// A [`Record`], by name.
    Record(String),
    /// A [`Status`], by name (one number in a slice layout: its code).
    Status(String),
}

impl Ty {
    /// An array of numbers with the dimensions `dims`, outermost first (`[LINKS, 3]` is
    /// `[[Real; 3]; LINKS]`).
    pub fn array(dims: &[Dim]) -> Ty {
        dims.iter()
            .rev()
            .fold(Ty::Real, |t, &d| Ty::Array(d, Box::new(t)))
    }

    /// A record type.
    pub fn record(name: &str) -> Ty {
        Ty::Record(name.to_string())
    }
}

/// A named field of a [`Record`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Field {
    /// The field name (a Rust identifier).
    pub name: String,
    /// Its documentation (lines separated by `\n`).
    pub doc: String,
    /// Its type.
    pub ty: Ty,
}

impl Field {
    /// A field.
    pub fn new(name: &str, ty: Ty, doc: &str) -> Field {
        Field {
            name: name.to_string(),
            doc: doc.to_string(),
            ty,
        }
    }
}

/// One flat array of the slice API and the C ABI: a whole record or one field of it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Slice {
    /// The argument name (`state`, `jac_state`).
    pub name: String,
    /// The length function of the slice API (`state_len`).
    pub len_fn: String,
    /// The length constant of the C ABI (`STATE_LEN`; `QUADCABLE_<MODULE>_STATE_LEN` in C).
    pub len_const: String,
    /// What it holds, for the C header (`x(3), v(3), ...`).
    pub doc: String,
}

impl Slice {
    /// A slice named `name` with the length function `{name}_len` and constant `{NAME}_LEN`.
    pub fn named(name: &str, doc: &str) -> Slice {
        Slice::with_len(name, &format!("{name}_len"), doc)
    }

    /// A slice named `name` with the length function `len_fn` and constant `LEN_FN`.
    pub fn with_len(name: &str, len_fn: &str, doc: &str) -> Slice {
        Slice {
            name: name.to_string(),
            len_fn: len_fn.to_string(),
            len_const: len_fn.to_ascii_uppercase(),
            doc: doc.to_string(),
        }
    }
}

/// How a value of a record type crosses the slice API and the C ABI.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Slicing {
    /// As one flat array.
    Whole(Slice),
    /// As one flat array per field, in field order.
    PerField(Vec<Slice>),
}

/// The manifold a record lives on, for tangent Jacobians.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tangent {
    /// Not differentiated.
    None,
    /// `R^3 x R^3 x SO(3) x R^3 x (TS^2)^n` in the chart of docs/generator.md: `STATE_DIM`
    /// coordinates `[dx, dv, eta, dOmega, xi_i, domega_i]`.
    State,
    /// Additive coordinates, one per number (`[df, dM]`).
    Euclidean,
}

/// A struct of the emitted module.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Record {
    /// The type name.
    pub name: String,
    /// Its documentation.
    pub doc: String,
    /// Its fields, in layout order.
    pub fields: Vec<Field>,
    /// The doc of its `pub const ZERO`, when it has one.
    pub zero: Option<String>,
    /// `to_array`: its doc and the constant that sizes the array (`ACCEL_DIM`).
    pub to_array: Option<(String, String)>,
    /// How it crosses the slice API and the C ABI.
    pub slicing: Slicing,
    /// The parameter name of an argument of this type (`s`): the root of its symbols' paths.
    pub arg: String,
    /// Its manifold, for tangent Jacobians.
    pub tangent: Tangent,
}

/// One variant of a [`Status`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Variant {
    /// The variant name.
    pub name: String,
    /// Its documentation.
    pub doc: String,
    /// Its code in a slice layout; a variant with a payload takes the codes from this one up,
    /// `code + payload`.
    pub code: u32,
    /// A `usize` payload (name, doc), as `Slack { link }`.
    pub payload: Option<(String, String)>,
    /// For an error status: the variant of the slice API's error (`Slack`) and the C ABI's
    /// status code (`QUADCABLE_ERR_SLACK_LINK`).
    pub error: Option<(String, String)>,
}

/// An enum of the emitted module whose variants are codes in the slice layouts.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Status {
    /// The type name.
    pub name: String,
    /// Its documentation.
    pub doc: String,
    /// Its variants, in declaration order.
    pub variants: Vec<Variant>,
    /// Whether it is an error (code 0 is `Ok(())`, not a variant) rather than a field.
    pub error: bool,
}

impl Status {
    /// The `if code >= .. else if ..` chain that decodes `code` (a `Real` in scope) into the
    /// status, its variants wrapped by `wrap` (`Err(..)` for an error, whose code 0 is `Ok(())`).
    pub(crate) fn decode(&self, wrap: impl Fn(TokenStream) -> TokenStream) -> TokenStream {
        let ty = quote::format_ident!("{}", self.name);
        let mut variants: Vec<&Variant> = self.variants.iter().collect();
        variants.sort_by_key(|v| std::cmp::Reverse(v.code));
        let value = |v: &Variant| {
            let name = quote::format_ident!("{}", v.name);
            match &v.payload {
                Some((field, _)) => {
                    let field = quote::format_ident!("{field}");
                    let base = proc_macro2::Literal::f64_unsuffixed(v.code as f64 - 0.5);
                    wrap(quote! { #ty::#name { #field: (code - #base) as usize } })
                }
                None => wrap(quote! { #ty::#name }),
            }
        };
        let (guarded, last) = if self.error {
            (&variants[..], quote! { Ok(()) })
        } else {
            match variants.split_last() {
                Some((last, rest)) => (rest, value(last)),
                None => return quote! {},
            }
        };
        let mut chain = TokenStream::new();
        for (k, v) in guarded.iter().enumerate() {
            let threshold = proc_macro2::Literal::f64_unsuffixed(v.code as f64 - 0.5);
            let then = value(v);
            if k > 0 {
                chain.extend(quote! { else });
            }
            chain.extend(quote! { if code >= #threshold { #then } });
        }
        if guarded.is_empty() {
            return last;
        }
        chain.extend(quote! { else { #last } });
        chain
    }
}

/// A type of the emitted module.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TypeSpec {
    /// A struct.
    Record(Record),
    /// An enum of codes.
    Status(Status),
}

impl TypeSpec {
    /// The type name.
    pub fn name(&self) -> &str {
        match self {
            TypeSpec::Record(r) => &r.name,
            TypeSpec::Status(s) => &s.name,
        }
    }
}

/// One argument of a function.
#[derive(Clone, Debug, PartialEq)]
pub enum Arg {
    /// A record, passed by reference as the record's parameter name ([`Record::arg`]).
    Record(String),
    /// A number passed by value (`dt`): its name, documentation and the interval `[lo, hi]` the
    /// checks draw it from.
    Real(String, String, (f64, f64)),
}

impl Arg {
    /// A record argument.
    pub fn record(name: &str) -> Arg {
        Arg::Record(name.to_string())
    }
}

/// How a function delivers its outputs.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Delivery {
    /// Returned by value: the body stores each output into a local `out` (starting as the
    /// record's `ZERO`) where it is computed, and returns it.
    Value,
    /// Into the caller's `out: &mut Record`, each output stored where it is computed.
    Buffer,
    /// As [`Delivery::Buffer`], split in two methods: `name` writes the outputs that are zero at
    /// every state and calls `name_nonzeros` (whose doc this is), which writes the others.
    Nonzeros(String),
    /// Returned as a struct literal of the outputs' expressions.
    Literal,
    /// A tangent Jacobian in the directional form: the function's values once, then one pass of
    /// the derivative per column along the unit direction (`crate::declare::JacobianForm`).
    Directional,
}

/// The statement order of a body (docs/generator.md explains each choice).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Order {
    /// Trace order.
    Trace,
    /// List-scheduled by latency, this many operations per cycle.
    Latency(usize),
    /// Depth first from each output in turn.
    Outputs,
    /// Depth first, two columns of the output matrices at a time.
    ColumnPairs,
    /// Depth first, column by column of the output matrices.
    ColumnMajor,
    /// Not scheduled from the trace: the runtime's loops over links and jet orders
    /// (`runtime/flat_jets.rs`), the flat map's operations in the order of its trace, reading the
    /// parameter-only values [`crate::system::TracedFunction::jet_params`] (the flat map above
    /// [`crate::budget::UNROLLED_FLAT_MAP_MAX_LINKS`] links).
    JetLoops,
    /// Not scheduled from the trace: the runtime's RKMK4 over links (`runtime/rkmk.rs`), the
    /// step's operations in the order of its trace, calling `Model::forward_dynamics` at each
    /// stage (`step`) or, on dual numbers once per column, the module's private
    /// `forward_dynamics_tangent` ([`crate::system::Traced::dynamics_tangent`];
    /// `step_jacobian`); `step` and `step_jacobian` above
    /// [`crate::budget::UNROLLED_STEP_MAX_LINKS`] links.
    StageLoops,
}

/// The paired columns a matrix function computes on `Pair`s in `f64` modules.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Paired {
    /// The Jacobians' rows of [`crate::system::PairedColumns`].
    Jacobians,
    /// The linearization's.
    Linearization,
}

/// The other forms a function has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Forms {
    /// A batch form on lanes (`BatchModel::name_batch`, its AVX2 and AVX-512 entry points).
    pub batch: bool,
    /// Emitted in `f32` modules too.
    pub f32: bool,
    /// An `extern "C"` wrapper (`quadcable_<module>_<name>`).
    pub c_abi: bool,
}

impl Forms {
    /// `f32` and C ABI, no batch.
    pub const DEFAULT: Forms = Forms {
        batch: false,
        f32: true,
        c_abi: true,
    };
}

/// One emitted function.
#[derive(Clone, Debug, PartialEq)]
pub struct FunctionSpec {
    /// The method name (`forward_dynamics`).
    pub name: String,
    /// One line saying what it computes, for lists (header, C header, docs).
    pub summary: String,
    /// The documentation of the method.
    pub doc: String,
    /// Its arguments, in the order of the `Model` method (the slice API and the C ABI take the
    /// parameters first, then the state and input arguments, then the others in this order).
    pub args: Vec<Arg>,
    /// The record it returns.
    pub output: String,
    /// How it returns it.
    pub delivery: Delivery,
    /// An error status: the first traced output is its code, and the method `name` returns
    /// `Result<Record, Status>` through `name_with_status`, whose doc this is.
    pub status: Option<(String, String)>,
    /// The statement order of its body.
    pub order: Order,
    /// Its paired columns (`f64` modules).
    pub paired: Option<Paired>,
    /// Its other forms.
    pub forms: Forms,
}

impl FunctionSpec {
    /// The public methods of `Model` (and `BatchModel`) it emits.
    pub fn methods(&self) -> Vec<String> {
        let mut m = vec![self.name.clone()];
        if let Delivery::Nonzeros(_) = self.delivery {
            m.push(format!("{}_nonzeros", self.name));
        }
        if self.status.is_some() {
            m.push(format!("{}_with_status", self.name));
        }
        if self.forms.batch {
            for suffix in ["batch", "batch_avx2", "batch_avx512"] {
                m.push(format!("{}_{suffix}", self.name));
            }
        }
        m
    }

    /// The method whose body holds the work (the one the header's line count counts).
    pub(crate) fn body_method(&self) -> String {
        match (&self.delivery, &self.status) {
            (Delivery::Nonzeros(_), _) => format!("{}_nonzeros", self.name),
            (_, Some(_)) => format!("{}_with_status", self.name),
            _ => self.name.clone(),
        }
    }

    /// The arguments in the order of the slice API and the C ABI: the state and the input first,
    /// then the others in declaration order.
    pub fn slice_args(&self) -> Vec<&Arg> {
        let first = |a: &&Arg| matches!(a, Arg::Record(r) if r == "State" || r == "Input");
        let mut args: Vec<&Arg> = self.args.iter().filter(first).collect();
        args.sort_by_key(|a| matches!(a, Arg::Record(r) if r == "Input"));
        args.extend(self.args.iter().filter(|a| !first(a)));
        args
    }
}

/// A leaf of a slice layout: its place expression below a root (`s.q[1][2]`), and whether it is
/// a status code rather than a number.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Leaf {
    /// The place expression.
    pub path: String,
    /// Whether it is a status code.
    pub status: bool,
}

/// The declarations of a module: its types and functions, in emission order.
#[derive(Clone, Debug, PartialEq)]
pub struct Catalog {
    /// The types, in the order the module defines them.
    pub types: Vec<TypeSpec>,
    /// The functions, in the order the module lists them.
    pub functions: Vec<FunctionSpec>,
}

impl Catalog {
    /// The built-in declarations ([`builtin`]).
    pub fn builtin() -> Catalog {
        Catalog {
            types: builtin::types(),
            functions: builtin::functions(),
        }
    }

    /// The record named `name`.
    pub fn record(&self, name: &str) -> Option<&Record> {
        self.types.iter().find_map(|t| match t {
            TypeSpec::Record(r) if r.name == name => Some(r),
            _ => None,
        })
    }

    /// The status named `name`.
    pub fn status(&self, name: &str) -> Option<&Status> {
        self.types.iter().find_map(|t| match t {
            TypeSpec::Status(s) if s.name == name => Some(s),
            _ => None,
        })
    }

    /// The function named `name`.
    pub fn function(&self, name: &str) -> Option<&FunctionSpec> {
        self.functions.iter().find(|f| f.name == name)
    }

    /// The leaves of a value of type `ty` at `root`, in layout order, for `n` links.
    pub fn leaves(&self, ty: &Ty, n: usize, root: &str) -> Vec<Leaf> {
        let mut out = Vec::new();
        self.push_leaves(ty, n, root, &mut out);
        out
    }

    fn push_leaves(&self, ty: &Ty, n: usize, root: &str, out: &mut Vec<Leaf>) {
        match ty {
            Ty::Real => out.push(Leaf {
                path: root.to_string(),
                status: false,
            }),
            Ty::Status(_) => out.push(Leaf {
                path: root.to_string(),
                status: true,
            }),
            Ty::Array(d, inner) => {
                for i in 0..d.value(n) {
                    self.push_leaves(inner, n, &format!("{root}[{i}]"), out);
                }
            }
            Ty::Record(name) => {
                if let Some(r) = self.record(name) {
                    for f in &r.fields {
                        self.push_leaves(&f.ty, n, &format!("{root}.{}", f.name), out);
                    }
                }
            }
        }
    }

    /// The number of values of a value of type `ty` for `n` links.
    pub fn len(&self, ty: &Ty, n: usize) -> usize {
        match ty {
            Ty::Real | Ty::Status(_) => 1,
            Ty::Array(d, inner) => d.value(n) * self.len(inner, n),
            Ty::Record(name) => self
                .record(name)
                .map_or(0, |r| r.fields.iter().map(|f| self.len(&f.ty, n)).sum()),
        }
    }

    /// The slices of a value of record `name` (one, or one per field) with the type each
    /// holds.
    pub fn slices(&self, name: &str) -> Vec<(Slice, Ty)> {
        match self.record(name) {
            Some(r) => match &r.slicing {
                Slicing::Whole(s) => vec![(s.clone(), Ty::record(name))],
                Slicing::PerField(s) => s
                    .iter()
                    .cloned()
                    .zip(r.fields.iter().map(|f| f.ty.clone()))
                    .collect(),
            },
            None => Vec::new(),
        }
    }

    /// The slices of a function's output: the output record's, with the status code first
    /// in the first slice when the function has an error status.
    pub fn output_slices(&self, f: &FunctionSpec) -> Vec<(Slice, Ty)> {
        self.slices(&f.output)
    }

    /// The number of values of the output slice `k` of `f` (the status included).
    pub fn output_slice_len(&self, f: &FunctionSpec, k: usize, n: usize) -> usize {
        let slices = self.output_slices(f);
        let status = usize::from(k == 0 && f.status.is_some());
        slices.get(k).map_or(0, |(_, ty)| self.len(ty, n)) + status
    }

    /// The length of a slice of type `ty` as a polynomial in `n`: `[c0, c1, c2]` of
    /// `c0 + c1 n + c2 n^2`.
    pub fn len_poly(&self, ty: &Ty) -> [usize; 3] {
        let mul = |a: [usize; 3], (c, d): (usize, usize)| {
            [a[0] * c, a[1] * c + a[0] * d, a[2] * c + a[1] * d]
        };
        match ty {
            Ty::Real | Ty::Status(_) => [1, 0, 0],
            Ty::Array(d, inner) => mul(self.len_poly(inner), d.affine()),
            Ty::Record(name) => self.record(name).map_or([0; 3], |r| {
                r.fields.iter().fold([0; 3], |acc, f| {
                    let p = self.len_poly(&f.ty);
                    [acc[0] + p[0], acc[1] + p[1], acc[2] + p[2]]
                })
            }),
        }
    }
}

/// `c0 + c1 n + c2 n^2` as Rust tokens over `n` (`6 + 7 * n`).
pub(crate) fn poly_tokens(p: [usize; 3]) -> TokenStream {
    let lit = proc_macro2::Literal::usize_unsuffixed;
    let mut terms = Vec::new();
    if p[0] != 0 || (p[1] == 0 && p[2] == 0) {
        let c = lit(p[0]);
        terms.push(quote!(#c));
    }
    match p[1] {
        0 => {}
        1 => terms.push(quote!(n)),
        c => {
            let c = lit(c);
            terms.push(quote!(#c * n));
        }
    }
    match p[2] {
        0 => {}
        1 => terms.push(quote!(n * n)),
        c => {
            let c = lit(c);
            terms.push(quote!(#c * n * n));
        }
    }
    quote!(#(#terms)+*)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_have_the_documented_lengths() {
        let c = Catalog::builtin();
        for n in [1, 3, 8] {
            let len = |name: &str| c.len(&Ty::record(name), n);
            assert_eq!(len("State"), 18 + 6 * n);
            assert_eq!(len("Input"), 4);
            assert_eq!(len("Params"), 11 + 2 * n);
            assert_eq!(len("Accel"), crate::model::accel_dim(n));
            assert_eq!(len("Gains"), 4 + 2 * n);
            assert_eq!(len("Reference"), crate::flat::reference_len(n));
            assert_eq!(len("Control"), 35);
            assert_eq!(len("Flat") + 1, crate::flat::flat_map_len(n));
            let p = c.len_poly(&Ty::record("Jacobians"));
            assert_eq!(p[0] + p[1] * n + p[2] * n * n, len("Jacobians"));
        }
        let leaves = c.leaves(&Ty::record("State"), 2, "s");
        assert_eq!(leaves[15].path, "s.omega_body[0]");
        assert_eq!(leaves[21].path, "s.q[1][0]");
    }

    #[test]
    fn every_argument_and_output_is_declared() {
        let c = Catalog::builtin();
        for f in &c.functions {
            assert!(c.record(&f.output).is_some(), "{}: {}", f.name, f.output);
            for a in &f.args {
                if let Arg::Record(r) = a {
                    assert!(c.record(r).is_some(), "{}: {r}", f.name);
                }
            }
            if let Some((s, _)) = &f.status {
                assert!(c.status(s).is_some_and(|s| s.error), "{}: {s}", f.name);
            }
        }
    }
}
