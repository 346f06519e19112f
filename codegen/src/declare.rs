//! Functions declared by the user of the generator (a `build.rs`): a name, the inputs it reads,
//! named outputs with shapes, a body written once over the [`Scalar`] trait with the model's
//! building blocks, and optionally its tangent Jacobian on `SO(3) x (S^2)^n` through the
//! generator's differentiation. A declaration becomes a [`FunctionSpec`] like the built-in ones,
//! so it is emitted with the same guarantees: `no_std`, no allocation, no panic path, `f32` and
//! `f64`, a slice entry point, a C wrapper and its header entry. A bad declaration is a
//! [`DeclarationError`] naming the function, returned before any code is written.
//!
//! ```no_run
//! use quadcable_codegen::declare::{Declaration, Input, JacobianForm, Shape};
//! use quadcable_codegen::model;
//!
//! let speed = Declaration::new("payload_speed", "The payload's speed `|v_n|`.")
//!     .input(Input::State)
//!     .output("speed", Shape::Real, "`|v_n|` (m/s).")
//!     .jacobian(JacobianForm::Columns)
//!     .body(|c| {
//!         let v = model::mass_velocities(c.params(), c.state()?);
//!         let vn = v[v.len() - 1];
//!         let speed = quadcable_codegen::scalar::la::dot(vn, vn).sqrt();
//!         c.values().set("speed", [speed])
//!     });
//! let opts = quadcable_codegen::Options::new(3).declare(speed);
//! let module = quadcable_codegen::generate(&opts).unwrap();
//! ```
//!
//! Tangent coordinates are those of docs/generator.md: the Jacobian's columns are the state
//! tangent `[dx, dv, eta, dOmega, xi_i, domega_i]` (when the function reads the state) and the
//! input `[df, dM]` (when it reads the input); its rows are the outputs', a [`Shape::State`]
//! output in the same chart at the output state, every other output additive.

use std::sync::Arc;

use crate::control::{Gains, Reference, Target};
use crate::expr::{ExprId, Node, Sym, SymbolKind};
use crate::model::{Input as ModelInput, Params, State};
use crate::scalar::{la, Scalar, V3};
use crate::spec::{
    Arg, Catalog, Delivery, Dim, Field, Forms, FunctionSpec, Order, Record, Slice, Slicing,
    Tangent, Ty, TypeSpec,
};

/// What is wrong with a declaration; every variant names the function.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DeclarationError {
    /// A name that is not a lower-case Rust identifier, or a keyword.
    #[error("function `{function}`: `{name}` is not a valid name: {why}")]
    InvalidName {
        /// The function.
        function: String,
        /// The name.
        name: String,
        /// Why.
        why: String,
    },
    /// A name already taken (a built-in function, an item of the module, another declaration,
    /// another output).
    #[error("function `{function}`: the name `{name}` clashes with {with}")]
    NameClash {
        /// The function.
        function: String,
        /// The name.
        name: String,
        /// What it clashes with.
        with: String,
    },
    /// The body reads an input the declaration does not list.
    #[error("function `{function}` reads the input `{input}`, which it does not declare")]
    UnknownInput {
        /// The function.
        function: String,
        /// The input.
        input: String,
    },
    /// The body sets an output the declaration does not list.
    #[error("function `{function}` sets the output `{output}`, which it does not declare")]
    UnknownOutput {
        /// The function.
        function: String,
        /// The output.
        output: String,
    },
    /// An output of the wrong length.
    #[error("function `{function}`: output `{output}` has {got} values, its shape has {expected}")]
    OutputLength {
        /// The function.
        function: String,
        /// The output.
        output: String,
        /// The length its shape has.
        expected: usize,
        /// The length the body gave.
        got: usize,
    },
    /// A declared output the body does not set, or sets twice.
    #[error("function `{function}`: output `{output}` is set {times} times, not once")]
    OutputCount {
        /// The function.
        function: String,
        /// The output.
        output: String,
        /// How often the body set it.
        times: usize,
    },
    /// A constant of the body is not finite (`1.0 / 0.0`, a NaN parameter of the declaration).
    #[error("function `{function}`: a constant is {value}; refusing to emit it")]
    NonFiniteConstant {
        /// The function.
        function: String,
        /// The constant.
        value: f64,
    },
    /// Something the declaration asks for that cannot be given.
    #[error("function `{function}`: {what}")]
    Unsupported {
        /// The function.
        function: String,
        /// What.
        what: String,
    },
}

/// An input a declared function reads. Each has the parameter name of the `Model` method and the
/// root of its symbols' paths: `s`, `u`, `gains`, `target`, `reference`, `jets`, or the name of
/// a number.
#[derive(Clone, Debug, PartialEq)]
pub enum Input {
    /// The state `s: &State` (differentiated in the state tangent chart).
    State,
    /// The input `u: &Input` (thrust and moment; differentiated additively).
    Input,
    /// The controller gains `gains: &Gains`.
    Gains,
    /// The set point `target: &Target`.
    Target,
    /// The tracking reference `reference: &Reference`.
    Reference,
    /// The payload and heading jets of the flat map `jets: &FlatInput`.
    Jets,
    /// A number passed by value, with its documentation and the interval `[lo, hi]` the checks
    /// draw it from.
    Real {
        /// Its parameter name.
        name: String,
        /// Its documentation.
        doc: String,
        /// The interval the checks draw it from.
        domain: (f64, f64),
    },
}

impl Input {
    /// A number `name` with its documentation and the interval the checks draw it from.
    pub fn real(name: &str, doc: &str, domain: (f64, f64)) -> Input {
        Input::Real {
            name: name.to_string(),
            doc: doc.to_string(),
            domain,
        }
    }

    /// The record type of this input, or `None` for a number.
    fn record(&self) -> Option<&'static str> {
        match self {
            Input::State => Some("State"),
            Input::Input => Some("Input"),
            Input::Gains => Some("Gains"),
            Input::Target => Some("Target"),
            Input::Reference => Some("Reference"),
            Input::Jets => Some("FlatInput"),
            Input::Real { .. } => None,
        }
    }

    /// The name the body and the errors use for it.
    fn label(&self) -> &str {
        match self {
            Input::State => "state",
            Input::Input => "input",
            Input::Gains => "gains",
            Input::Target => "target",
            Input::Reference => "reference",
            Input::Jets => "jets",
            Input::Real { name, .. } => name,
        }
    }
}

/// The shape of an output.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// One number.
    Real,
    /// `[Real; k]`.
    Vector(usize),
    /// `[[Real; cols]; rows]`, row-major.
    Matrix(usize, usize),
    /// `[[Real; k]; LINKS]`: `k` numbers per link.
    PerLink(usize),
    /// A whole `State` (its rows of a Jacobian are the state tangent coordinates at the output).
    State,
}

impl Shape {
    fn ty(self) -> Ty {
        match self {
            Shape::Real => Ty::Real,
            Shape::Vector(k) => Ty::array(&[Dim::Fixed(k)]),
            Shape::Matrix(r, c) => Ty::array(&[Dim::Fixed(r), Dim::Fixed(c)]),
            Shape::PerLink(k) => Ty::array(&[Dim::Links, Dim::Fixed(k)]),
            Shape::State => Ty::record("State"),
        }
    }

    /// Values for `n` links.
    pub fn len(self, n: usize) -> usize {
        match self {
            Shape::Real => 1,
            Shape::Vector(k) => k,
            Shape::Matrix(r, c) => r * c,
            Shape::PerLink(k) => k * n,
            Shape::State => 18 + 6 * n,
        }
    }

    /// Rows of a Jacobian, `(a, b)` of `a + b n`.
    fn rows(self) -> (usize, usize) {
        match self {
            Shape::Real => (1, 0),
            Shape::Vector(k) => (k, 0),
            Shape::Matrix(r, c) => (r * c, 0),
            Shape::PerLink(k) => (0, k),
            Shape::State => (12, 4),
        }
    }
}

/// How a declared function's Jacobian is emitted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JacobianForm {
    /// One derivative per column, each entry straight-line code where it is computed (as
    /// `Model::jacobians`): the fastest, with code that grows with rows x columns.
    Columns,
    /// The function's values once, then a loop over the columns that runs one derivative along
    /// the unit direction of each: code the size of about three evaluations, run time about
    /// `columns` derivatives. For functions whose Jacobian would be too large unrolled (`step`).
    Directional,
}

/// The body of a declared function: it reads its inputs from the context and returns its outputs.
pub type Body = dyn Fn(&Ctx<Sym>) -> Result<Values<Sym>, DeclarationError> + Send + Sync;

/// One output of a declaration.
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    /// Its field name.
    pub name: String,
    /// Its shape.
    pub shape: Shape,
    /// Its documentation.
    pub doc: String,
}

/// A function declared for emission ([`crate::Options::declare`]).
#[derive(Clone)]
pub struct Declaration {
    name: String,
    doc: String,
    inputs: Vec<Input>,
    outputs: Vec<Output>,
    jacobian: Option<JacobianForm>,
    forms: Forms,
    body: Option<Arc<Body>>,
}

impl std::fmt::Debug for Declaration {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Declaration")
            .field("name", &self.name)
            .field("inputs", &self.inputs)
            .field("outputs", &self.outputs)
            .field("jacobian", &self.jacobian)
            .finish_non_exhaustive()
    }
}

impl Declaration {
    /// A function `name` (the `Model` method, a lower-case identifier) whose documentation is
    /// `doc` (its first line is the summary the lists of functions show).
    pub fn new(name: &str, doc: &str) -> Declaration {
        Declaration {
            name: name.to_string(),
            doc: doc.to_string(),
            inputs: Vec::new(),
            outputs: Vec::new(),
            jacobian: None,
            forms: Forms::DEFAULT,
            body: None,
        }
    }

    /// Reads `input` (in the order of the `Model` method's parameters).
    pub fn input(mut self, input: Input) -> Declaration {
        self.inputs.push(input);
        self
    }

    /// Returns an output `name` of shape `shape`, a field of the output struct.
    pub fn output(mut self, name: &str, shape: Shape, doc: &str) -> Declaration {
        self.outputs.push(Output {
            name: name.to_string(),
            shape,
            doc: doc.to_string(),
        });
        self
    }

    /// Also emits the tangent Jacobian `name_jacobian` in the form `form`.
    pub fn jacobian(mut self, form: JacobianForm) -> Declaration {
        self.jacobian = Some(form);
        self
    }

    /// Whether `f32` modules have it (default: yes).
    pub fn in_f32(mut self, yes: bool) -> Declaration {
        self.forms.f32 = yes;
        self
    }

    /// Whether it has a C wrapper (default: yes).
    pub fn c_abi(mut self, yes: bool) -> Declaration {
        self.forms.c_abi = yes;
        self
    }

    /// The body, traced once with symbolic values.
    pub fn body(
        mut self,
        body: impl Fn(&Ctx<Sym>) -> Result<Values<Sym>, DeclarationError> + Send + Sync + 'static,
    ) -> Declaration {
        self.body = Some(Arc::new(body));
        self
    }

    /// The function's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The inputs it reads.
    pub fn inputs(&self) -> &[Input] {
        &self.inputs
    }

    /// Its outputs.
    pub fn outputs(&self) -> &[Output] {
        &self.outputs
    }

    /// The form of its Jacobian, if it has one.
    pub fn jacobian_form(&self) -> Option<JacobianForm> {
        self.jacobian
    }

    /// The name of its Jacobian function.
    pub fn jacobian_name(&self) -> Option<String> {
        self.jacobian.map(|_| format!("{}_jacobian", self.name))
    }

    fn error_name(&self, name: &str, why: &str) -> DeclarationError {
        DeclarationError::InvalidName {
            function: self.name.clone(),
            name: name.to_string(),
            why: why.to_string(),
        }
    }
}

/// Rust keywords (strict and reserved), which no emitted name may be.
const KEYWORDS: &[&str] = &[
    "as", "async", "await", "break", "const", "continue", "crate", "dyn", "else", "enum", "extern",
    "false", "fn", "for", "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut", "pub",
    "ref", "return", "self", "static", "struct", "super", "trait", "true", "type", "unsafe", "use",
    "where", "while", "abstract", "become", "box", "do", "final", "gen", "macro", "override",
    "priv", "try", "typeof", "unsized", "virtual", "yield",
];

/// Names of a module's items that are not functions of a spec, which no declaration may take.
const RESERVED: &[&str] = &[
    "new",
    "from_valid",
    "batch",
    "params_status",
    "load_model",
    "load_state",
    "load_input",
    "load",
    "store",
    "copy_rows",
    "to_array",
    "sqrt",
    "sin",
    "cos",
];

/// Why `name` is not a lower-case identifier, or `None`.
fn bad_identifier(name: &str) -> Option<&'static str> {
    let mut chars = name.chars();
    match chars.next() {
        None => return Some("it is empty"),
        Some(c) if !c.is_ascii_lowercase() => return Some("it must start with a-z"),
        _ => {}
    }
    if !chars.all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_') {
        return Some("it may hold only a-z, 0-9 and _");
    }
    if KEYWORDS.contains(&name) {
        return Some("it is a Rust keyword");
    }
    None
}

/// `snake_case` to `CamelCase`.
fn camel(name: &str) -> String {
    name.split('_')
        .map(|w| {
            let mut c = w.chars();
            c.next().map_or(String::new(), |f| {
                f.to_ascii_uppercase().to_string() + c.as_str()
            })
        })
        .collect()
}

/// Checks the declarations against the catalog they join and one another, and returns the
/// types and functions they add.
pub(crate) fn specs(
    decls: &[Declaration],
    catalog: &Catalog,
) -> Result<(Vec<TypeSpec>, Vec<FunctionSpec>), DeclarationError> {
    let mut types = Vec::new();
    let mut functions: Vec<FunctionSpec> = Vec::new();
    let taken = |name: &str, functions: &[FunctionSpec], types: &[TypeSpec]| -> Option<String> {
        let all = catalog.functions.iter().chain(functions.iter());
        if let Some(f) = all.clone().find(|f| f.methods().iter().any(|m| m == name)) {
            return Some(format!("a method of `{}`", f.name));
        }
        let records = catalog.types.iter().chain(types.iter());
        for t in records {
            if let TypeSpec::Record(r) = t {
                let slices = match &r.slicing {
                    Slicing::Whole(s) => vec![s],
                    Slicing::PerField(v) => v.iter().collect(),
                };
                if slices
                    .iter()
                    .any(|s| s.name == name || s.len_fn == format!("{name}_len"))
                {
                    return Some(format!("a flat array of the slice API (`{}`)", r.name));
                }
            }
        }
        if RESERVED.contains(&name) {
            return Some("an item every module has".to_string());
        }
        None
    };
    for d in decls {
        if let Some(why) = bad_identifier(&d.name) {
            return Err(d.error_name(&d.name, why));
        }
        let mut names = vec![d.name.clone()];
        names.extend(d.jacobian_name());
        if d.jacobian.is_some() {
            names.push(format!("{}_jac_state", d.name));
            names.push(format!("{}_jac_input", d.name));
        }
        for name in &names {
            if let Some(with) = taken(name, &functions, &types) {
                return Err(DeclarationError::NameClash {
                    function: d.name.clone(),
                    name: name.clone(),
                    with,
                });
            }
        }
        let record_name = camel(&d.name);
        for t in [record_name.clone(), format!("{record_name}Jacobian")] {
            if catalog
                .types
                .iter()
                .chain(&types)
                .any(|x: &TypeSpec| x.name() == t)
            {
                return Err(DeclarationError::NameClash {
                    function: d.name.clone(),
                    name: t,
                    with: "a type of the module".to_string(),
                });
            }
        }
        if d.body.is_none() {
            return Err(DeclarationError::Unsupported {
                function: d.name.clone(),
                what: "it has no body (Declaration::body)".into(),
            });
        }
        if d.outputs.is_empty() {
            return Err(DeclarationError::Unsupported {
                function: d.name.clone(),
                what: "it declares no output".into(),
            });
        }
        let mut seen_inputs: Vec<&str> = Vec::new();
        for i in &d.inputs {
            if let Input::Real { name, domain, .. } = i {
                if let Some(why) = bad_identifier(name) {
                    return Err(d.error_name(name, why));
                }
                if [
                    "s",
                    "u",
                    "gains",
                    "target",
                    "reference",
                    "jets",
                    "out",
                    "p",
                    "params",
                ]
                .contains(&name.as_str())
                {
                    return Err(DeclarationError::NameClash {
                        function: d.name.clone(),
                        name: name.clone(),
                        with: "a parameter of the emitted functions".into(),
                    });
                }
                let (lo, hi) = *domain;
                if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                    return Err(DeclarationError::NonFiniteConstant {
                        function: d.name.clone(),
                        value: if lo.is_finite() { hi } else { lo },
                    });
                }
            }
            if seen_inputs.contains(&i.label()) {
                return Err(DeclarationError::NameClash {
                    function: d.name.clone(),
                    name: i.label().to_string(),
                    with: "another input of the function".into(),
                });
            }
            seen_inputs.push(i.label());
        }
        let mut seen: Vec<&str> = Vec::new();
        for o in &d.outputs {
            if let Some(why) = bad_identifier(&o.name) {
                return Err(d.error_name(&o.name, why));
            }
            if seen.contains(&o.name.as_str()) {
                return Err(DeclarationError::NameClash {
                    function: d.name.clone(),
                    name: o.name.clone(),
                    with: "another output of the function".into(),
                });
            }
            seen.push(&o.name);
            if matches!(
                o.shape,
                Shape::Vector(0) | Shape::Matrix(0, _) | Shape::Matrix(_, 0) | Shape::PerLink(0)
            ) {
                return Err(DeclarationError::Unsupported {
                    function: d.name.clone(),
                    what: format!("output `{}` has no values", o.name),
                });
            }
        }
        let args: Vec<Arg> = d
            .inputs
            .iter()
            .map(|i| match i {
                Input::Real { name, doc, domain } => Arg::Real(name.clone(), doc.clone(), *domain),
                other => Arg::record(other.record().unwrap_or("State")),
            })
            .collect();
        let summary = d
            .doc
            .lines()
            .next()
            .unwrap_or("")
            .trim_end_matches('.')
            .to_string();
        types.push(TypeSpec::Record(Record {
            name: record_name.clone(),
            doc: format!("The outputs of [`Model::{}`].", d.name),
            fields: d
                .outputs
                .iter()
                .map(|o| Field::new(&o.name, o.shape.ty(), &o.doc))
                .collect(),
            zero: Some("All zeros (the starting value the function fills in).".into()),
            to_array: None,
            slicing: Slicing::Whole(Slice::named(
                &d.name,
                &format!(
                    "the outputs of {}: {}",
                    d.name,
                    d.outputs
                        .iter()
                        .map(|o| format!("{}({})", o.name, shape_doc(o.shape)))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )),
            arg: "out".into(),
            tangent: Tangent::None,
        }));
        functions.push(FunctionSpec {
            name: d.name.clone(),
            summary: summary.clone(),
            doc: d.doc.clone(),
            args: args.clone(),
            output: record_name.clone(),
            delivery: Delivery::Value,
            status: None,
            order: Order::Outputs,
            paired: None,
            forms: d.forms,
        });
        if let Some(form) = d.jacobian {
            let blocks = jacobian_blocks(d);
            if blocks.is_empty() {
                return Err(DeclarationError::Unsupported {
                    function: d.name.clone(),
                    what: "a Jacobian needs the state or the input among its inputs".into(),
                });
            }
            let rows = jacobian_rows(d);
            let jname = format!("{}_jacobian", d.name);
            let jrecord = format!("{record_name}Jacobian");
            let mut fields = Vec::new();
            let mut slices = Vec::new();
            for (arg, cols, _) in &blocks {
                let (field, what) = match *arg {
                    "State" => ("state", "state tangent"),
                    _ => ("input", "(f, M)"),
                };
                fields.push(Field::new(
                    field,
                    Ty::array(&[rows, *cols]),
                    &format!("`d(outputs) / d({what})`: rows the outputs' tangent coordinates."),
                ));
                slices.push(Slice::named(
                    &format!("{}_jac_{field}", d.name),
                    &format!("d {} / d {what} (row-major)", d.name),
                ));
            }
            types.push(TypeSpec::Record(Record {
                name: jrecord.clone(),
                doc: format!(
                    "The tangent Jacobian of [`Model::{}`]: rows the outputs in their tangent\n\
                     coordinates (a state in the chart of the file header at the output\n\
                     state, every other output additive), columns the inputs'.",
                    d.name
                ),
                fields,
                zero: Some("All zeros, a starting value of the buffer.".into()),
                to_array: None,
                slicing: Slicing::PerField(slices),
                arg: "jac".into(),
                tangent: Tangent::None,
            }));
            functions.push(FunctionSpec {
                name: jname.clone(),
                summary: format!("The tangent Jacobian of {}", d.name),
                doc: format!(
                    "The tangent Jacobian of [`Model::{}`] ({} form): every entry of `out` is\n\
                     overwritten.",
                    d.name,
                    match form {
                        JacobianForm::Columns => "unrolled, column by column",
                        JacobianForm::Directional =>
                            "directional: the values once, then one derivative per column",
                    }
                ),
                args,
                output: jrecord,
                delivery: match form {
                    JacobianForm::Columns => Delivery::Buffer,
                    JacobianForm::Directional => Delivery::Directional,
                },
                status: None,
                order: Order::ColumnMajor,
                paired: None,
                forms: d.forms,
            });
        }
    }
    Ok((types, functions))
}

/// `3`, `3 x 3`, `3 per link`, `state` for the C header.
fn shape_doc(s: Shape) -> String {
    match s {
        Shape::Real => "1".into(),
        Shape::Vector(k) => k.to_string(),
        Shape::Matrix(r, c) => format!("{r}x{c}, row-major"),
        Shape::PerLink(k) => format!("{k} per link"),
        Shape::State => "a state, as state".into(),
    }
}

/// The column blocks of a Jacobian: (the input's record, its columns, its index among the
/// inputs).
fn jacobian_blocks(d: &Declaration) -> Vec<(&'static str, Dim, usize)> {
    d.inputs
        .iter()
        .enumerate()
        .filter_map(|(k, i)| match i {
            Input::State => Some(("State", Dim::StateDim, k)),
            Input::Input => Some(("Input", Dim::InputDim, k)),
            _ => None,
        })
        .collect()
}

/// The rows of a Jacobian: the outputs' tangent coordinates.
fn jacobian_rows(d: &Declaration) -> Dim {
    let (a, b) = d.outputs.iter().fold((0, 0), |(a, b), o| {
        let (x, y) = o.shape.rows();
        (a + x, b + y)
    });
    if (a, b) == Dim::StateDim.affine() {
        Dim::StateDim
    } else {
        Dim::Affine(a, b)
    }
}

/// The outputs a body returns, by name ([`Ctx::values`]).
#[derive(Clone, Debug)]
pub struct Values<S> {
    function: String,
    entries: Vec<(String, Vec<S>)>,
}

impl<S: Scalar> Values<S> {
    /// Sets the output `name` to `values` (in the output's layout: row-major, link-major).
    pub fn set(
        mut self,
        name: &str,
        values: impl IntoIterator<Item = S>,
    ) -> Result<Values<S>, DeclarationError> {
        self.entries
            .push((name.to_string(), values.into_iter().collect()));
        Ok(self)
    }

    /// Sets the output `name` of [`Shape::State`] to the state `s`.
    pub fn set_state(self, name: &str, s: &State<S>) -> Result<Values<S>, DeclarationError> {
        self.set(name, flatten_state(s))
    }
}

/// A state in the layout of `State`: `[x, v, R rows, Omega, q_i, omega_i]`.
pub fn flatten_state<S: Scalar>(s: &State<S>) -> Vec<S> {
    let mut out: Vec<S> = s.x.to_vec();
    out.extend(s.v);
    out.extend(s.r.iter().flatten());
    out.extend(s.omega_body);
    out.extend(s.q.iter().flatten());
    out.extend(s.omega.iter().flatten());
    out
}

/// The payload jets (orders `0..=2n+4`) and the heading jets of the flat map.
pub type Jets<S> = (Vec<V3<S>>, [V3<S>; 3]);

/// What a body reads: the parameters, the declared inputs, and, for the symbolic trace, the
/// controllers (their derivatives along the flow need the trace).
pub struct Ctx<S> {
    function: String,
    params: Params<S>,
    state: Option<State<S>>,
    input: Option<ModelInput<S>>,
    gains: Option<Gains<S>>,
    target: Option<Target<S>>,
    reference: Option<Reference<S>>,
    jets: Option<Jets<S>>,
    reals: Vec<(String, S)>,
}

impl<S: Scalar> Ctx<S> {
    fn missing(&self, input: &str) -> DeclarationError {
        DeclarationError::UnknownInput {
            function: self.function.clone(),
            input: input.to_string(),
        }
    }

    /// The parameters (symbols, or constants when baked).
    pub fn params(&self) -> &Params<S> {
        &self.params
    }

    /// The state ([`Input::State`]).
    pub fn state(&self) -> Result<&State<S>, DeclarationError> {
        self.state.as_ref().ok_or_else(|| self.missing("state"))
    }

    /// The thrust and moment ([`Input::Input`]).
    pub fn input(&self) -> Result<&ModelInput<S>, DeclarationError> {
        self.input.as_ref().ok_or_else(|| self.missing("input"))
    }

    /// The controller gains ([`Input::Gains`]).
    pub fn gains(&self) -> Result<&Gains<S>, DeclarationError> {
        self.gains.as_ref().ok_or_else(|| self.missing("gains"))
    }

    /// The set point ([`Input::Target`]).
    pub fn target(&self) -> Result<&Target<S>, DeclarationError> {
        self.target.as_ref().ok_or_else(|| self.missing("target"))
    }

    /// The tracking reference ([`Input::Reference`]).
    pub fn reference(&self) -> Result<&Reference<S>, DeclarationError> {
        self.reference
            .as_ref()
            .ok_or_else(|| self.missing("reference"))
    }

    /// The payload jets (orders `0..=2n+4`) and the heading jets ([`Input::Jets`]).
    pub fn jets(&self) -> Result<&Jets<S>, DeclarationError> {
        self.jets.as_ref().ok_or_else(|| self.missing("jets"))
    }

    /// The number `name` ([`Input::Real`]).
    pub fn real(&self, name: &str) -> Result<S, DeclarationError> {
        self.reals
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| *v)
            .ok_or_else(|| self.missing(name))
    }

    /// An empty set of outputs, to fill with [`Values::set`].
    pub fn values(&self) -> Values<S> {
        Values {
            function: self.function.clone(),
            entries: Vec::new(),
        }
    }
}

impl Ctx<Sym> {
    /// The set-point controller `Model::control` at the declared gains, target and state: its
    /// outputs in the layout of `Control` (35 values, the status third).
    pub fn control(&self) -> Result<Vec<Sym>, DeclarationError> {
        let (g, t, s) = (self.gains()?, self.target()?, self.state()?);
        let reference = Reference::hover(&self.params, t);
        Ok(crate::system::controller(
            &self.params,
            s,
            g,
            &reference,
            &[],
        ))
    }

    /// The tracking controller `Model::track` at the declared gains, reference and state, in the
    /// layout of `Control`.
    pub fn track(&self) -> Result<Vec<Sym>, DeclarationError> {
        let (g, r, s) = (self.gains()?, self.reference()?, self.state()?);
        Ok(crate::system::controller(
            &self.params,
            s,
            g,
            r,
            &crate::system::reference_time_seeds(r),
        ))
    }
}

/// A declared function traced into the current graph: its outputs, and those of its Jacobian.
pub(crate) struct TracedDeclaration {
    /// The outputs in the layout of its output record.
    pub outputs: Vec<ExprId>,
    /// The Jacobian's entries (`Columns`, row-major per block) or tangent rows in terms of
    /// `direction` (`Directional`).
    pub jacobian: Option<(Vec<ExprId>, Vec<ExprId>)>,
}

/// The symbols of the inputs a declared function reads (the paths of [`crate::spec`]).
pub(crate) struct Symbols {
    pub params: Params<Sym>,
    pub state: State<Sym>,
    pub input: ModelInput<Sym>,
}

/// Traces `d` into the current graph.
pub(crate) fn trace(
    d: &Declaration,
    n: usize,
    sy: &Symbols,
    fault: crate::fault::Fault,
) -> Result<TracedDeclaration, DeclarationError> {
    let err = |what: String| DeclarationError::Unsupported {
        function: d.name.clone(),
        what,
    };
    let mut ctx = Ctx {
        function: d.name.clone(),
        params: sy.params.clone(),
        state: None,
        input: None,
        gains: None,
        target: None,
        reference: None,
        jets: None,
        reals: Vec::new(),
    };
    for i in &d.inputs {
        match i {
            Input::State => ctx.state = Some(sy.state.clone()),
            Input::Input => ctx.input = Some(sy.input),
            Input::Gains => ctx.gains = Some(crate::system::gain_symbols(n)),
            Input::Target => ctx.target = Some(crate::system::target_symbols()),
            Input::Reference => ctx.reference = Some(crate::system::reference_symbols(n)),
            Input::Jets => ctx.jets = Some(crate::system::jet_symbols(n)),
            Input::Real { name, .. } => ctx
                .reals
                .push((name.clone(), Sym::symbol(name, SymbolKind::Runtime))),
        }
    }
    let body = d
        .body
        .as_ref()
        .ok_or_else(|| err("it has no body".into()))?;
    let values = body(&ctx)?;
    let mut outputs = Vec::new();
    for o in &d.outputs {
        let set: Vec<&(String, Vec<Sym>)> = values
            .entries
            .iter()
            .filter(|(k, _)| *k == o.name)
            .collect();
        if set.len() != 1 {
            return Err(DeclarationError::OutputCount {
                function: d.name.clone(),
                output: o.name.clone(),
                times: set.len(),
            });
        }
        let v = &set[0].1;
        let expected = o.shape.len(n);
        if v.len() != expected {
            return Err(DeclarationError::OutputLength {
                function: d.name.clone(),
                output: o.name.clone(),
                expected,
                got: v.len(),
            });
        }
        outputs.extend(v.iter().map(|s| s.id()));
    }
    if let Some((k, _)) = values
        .entries
        .iter()
        .find(|(k, _)| !d.outputs.iter().any(|o| o.name == *k))
    {
        return Err(DeclarationError::UnknownOutput {
            function: values.function.clone(),
            output: k.clone(),
        });
    }
    let jacobian = match d.jacobian {
        None => None,
        Some(form) => {
            let (mut entries, direction) = jacobian(d, n, sy, &outputs, form);
            if fault == crate::fault::Fault::DeclaredJacobianScaled {
                if let Some(first) = entries.first_mut() {
                    *first = (Sym(*first) * Sym::from_f64(1.0 + 1e-4)).id();
                }
            }
            Some((entries, direction))
        }
    };
    let mut roots = outputs.clone();
    if let Some((j, _)) = &jacobian {
        roots.extend(j);
    }
    crate::expr::current(|g| {
        let live = g.reachable(&roots);
        for (i, &l) in live.iter().enumerate() {
            if let (true, Node::Const(bits)) = (l, g.node(ExprId(i as u32))) {
                let value = f64::from_bits(bits);
                if !value.is_finite() {
                    return Err(DeclarationError::NonFiniteConstant {
                        function: d.name.clone(),
                        value,
                    });
                }
            }
        }
        Ok(())
    })?;
    Ok(TracedDeclaration { outputs, jacobian })
}

/// The ambient velocities of the state's and input's symbols along the tangent direction
/// `dir` (state tangent coordinates first when the function reads the state, then `[df, dM]`):
/// `dR = R hat(eta)`, `dq_i = xi x q_i`, `domega_i = xi x omega_i + w` with
/// `xi = b1 xi_i[0] + b2 xi_i[1]`, `w = b1 domega_i[0] + b2 domega_i[1]` (docs/generator.md).
pub(crate) fn tangent_seeds(blocks: &[&str], sy: &Symbols, dir: &[Sym]) -> Vec<(ExprId, ExprId)> {
    let (s, u) = (&sy.state, &sy.input);
    let n = s.q.len();
    let mut seeds = Vec::new();
    let mut at = 0;
    for b in blocks {
        if *b == "State" {
            let d = &dir[at..at + 12 + 4 * n];
            at += 12 + 4 * n;
            for k in 0..3 {
                seeds.push((s.x[k].id(), d[k].id()));
                seeds.push((s.v[k].id(), d[3 + k].id()));
                seeds.push((s.omega_body[k].id(), d[9 + k].id()));
            }
            let dr = la::mat_mul(&s.r, &la::hat([d[6], d[7], d[8]]));
            for a in 0..3 {
                for c in 0..3 {
                    seeds.push((s.r[a][c].id(), dr[a][c].id()));
                }
            }
            for i in 0..n {
                let (b1, b2) = crate::model::tangent_basis(s.q[i]);
                let xi = la::add(la::scale(d[12 + 2 * i], b1), la::scale(d[13 + 2 * i], b2));
                let w = la::add(
                    la::scale(d[12 + 2 * n + 2 * i], b1),
                    la::scale(d[13 + 2 * n + 2 * i], b2),
                );
                let dq = la::cross(xi, s.q[i]);
                let dw = la::add(la::cross(xi, s.omega[i]), w);
                for k in 0..3 {
                    seeds.push((s.q[i][k].id(), dq[k].id()));
                    seeds.push((s.omega[i][k].id(), dw[k].id()));
                }
            }
        } else {
            seeds.push((u.f.id(), dir[at].id()));
            for k in 0..3 {
                seeds.push((u.moment[k].id(), dir[at + 1 + k].id()));
            }
            at += 4;
        }
    }
    seeds
}

/// The rows of a Jacobian from the outputs' values and their ambient derivatives along one
/// direction: a state in the chart at the output state (`eta = vee(R^T dR)`, `xi = q x dq`,
/// `w = domega - xi x omega` in the basis of the output `q`), every other output as it is.
fn tangent_rows(d: &Declaration, n: usize, values: &[ExprId], ambient: &[ExprId]) -> Vec<Sym> {
    let mut rows = Vec::new();
    let mut at = 0;
    for o in &d.outputs {
        let len = o.shape.len(n);
        let (v, dv): (Vec<Sym>, Vec<Sym>) = (
            values[at..at + len].iter().map(|&e| Sym(e)).collect(),
            ambient[at..at + len].iter().map(|&e| Sym(e)).collect(),
        );
        at += len;
        if o.shape != Shape::State {
            rows.extend(dv);
            continue;
        }
        let v3 = |x: &[Sym], k: usize| [x[k], x[k + 1], x[k + 2]];
        let m3 = |x: &[Sym], k: usize| [v3(x, k), v3(x, k + 3), v3(x, k + 6)];
        rows.extend(&dv[0..6]);
        let (r, dr) = (m3(&v, 6), m3(&dv, 6));
        let eta = crate::control::vee(&la::mat_mul(&crate::control::transpose(&r), &dr));
        rows.extend(eta);
        rows.extend(&dv[15..18]);
        let mut rates = Vec::new();
        for i in 0..n {
            let (q, dq) = (v3(&v, 18 + 3 * i), v3(&dv, 18 + 3 * i));
            let (w, dw) = (v3(&v, 18 + 3 * n + 3 * i), v3(&dv, 18 + 3 * n + 3 * i));
            let (b1, b2) = crate::model::tangent_basis(q);
            let xi = la::cross(q, dq);
            rows.push(la::dot(b1, xi));
            rows.push(la::dot(b2, xi));
            let rate = la::sub(dw, la::cross(xi, w));
            rates.push(la::dot(b1, rate));
            rates.push(la::dot(b2, rate));
        }
        rows.extend(rates);
    }
    rows
}

/// The Jacobian of `d` (entries row-major per column block, or tangent rows along the direction
/// symbols `d[k]`) and the direction symbols (empty for [`JacobianForm::Columns`]).
fn jacobian(
    d: &Declaration,
    n: usize,
    sy: &Symbols,
    outputs: &[ExprId],
    form: JacobianForm,
) -> (Vec<ExprId>, Vec<ExprId>) {
    let blocks: Vec<(&str, usize)> = jacobian_blocks(d)
        .iter()
        .map(|(b, dim, _)| (*b, dim.value(n)))
        .collect();
    let names: Vec<&str> = blocks.iter().map(|(b, _)| *b).collect();
    let cols: usize = blocks.iter().map(|(_, c)| c).sum();
    match form {
        JacobianForm::Directional => {
            let dir: Vec<Sym> = (0..cols)
                .map(|k| Sym::symbol(&format!("d[{k}]"), SymbolKind::Runtime))
                .collect();
            let seeds = tangent_seeds(&names, sy, &dir);
            let ambient = crate::expr::current(|g| g.jvp(outputs, &seeds));
            let rows = tangent_rows(d, n, outputs, &ambient);
            (
                rows.iter().map(|s| s.id()).collect(),
                dir.iter().map(|s| s.id()).collect(),
            )
        }
        JacobianForm::Columns => {
            let columns: Vec<Vec<Sym>> = (0..cols)
                .map(|c| {
                    let dir: Vec<Sym> = (0..cols)
                        .map(|k| if k == c { Sym::one() } else { Sym::zero() })
                        .collect();
                    let seeds = tangent_seeds(&names, sy, &dir);
                    let ambient = crate::expr::current(|g| g.jvp(outputs, &seeds));
                    tangent_rows(d, n, outputs, &ambient)
                })
                .collect();
            let rows = columns.first().map_or(0, Vec::len);
            let mut out = Vec::new();
            let mut first = 0;
            for (_, width) in &blocks {
                for r in 0..rows {
                    for c in first..first + width {
                        out.push(columns[c][r].id());
                    }
                }
                first += width;
            }
            (out, Vec::new())
        }
    }
}
