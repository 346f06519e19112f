//! The expression graph: hash-consed scalar operations with constant folding.
//!
//! Every node is created through [`Graph::intern`], which applies the algebraic identities that
//! matter (`x*0`, `x*1`, `x+0`, `-(-x)`, `a-a`, constant folding) and returns the existing id when
//! an identical node already exists, so an identical subexpression exists once. Children always
//! have smaller ids than their parents: id order is a topological order.

use rustc_hash::FxHashMap as HashMap;
use std::cell::RefCell;

/// Index of a node in a [`Graph`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ExprId(pub u32);

impl ExprId {
    /// The index as `usize`.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// What a symbol stands for; decides where its value comes from in emitted code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SymbolKind {
    /// A physical parameter: values that change only when the parameters change.
    Param,
    /// A state, input or other per-call quantity.
    Runtime,
}

/// A named leaf of the graph.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Symbol {
    /// Identifier used in the emitted code.
    pub name: String,
    /// Parameter or per-call quantity.
    pub kind: SymbolKind,
}

/// One scalar operation. Commutative operations keep their operands sorted by id.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    /// A constant, stored as the bits of an `f64` (`-0.0` is normalised to `0.0`).
    Const(u64),
    /// A leaf, index into [`Graph::symbols`].
    Symbol(u32),
    /// `a + b`.
    Add(ExprId, ExprId),
    /// `a - b`.
    Sub(ExprId, ExprId),
    /// `a * b`.
    Mul(ExprId, ExprId),
    /// `a / b`.
    Div(ExprId, ExprId),
    /// `-a`.
    Neg(ExprId),
    /// `1 / a`, kept apart from `Div` so that one reciprocal can be shared by many products.
    Recip(ExprId),
    /// `sqrt(a)`.
    Sqrt(ExprId),
    /// `sin(a)`.
    Sin(ExprId),
    /// `cos(a)`.
    Cos(ExprId),
    /// `if c >= 0 { a } else { b }`: piecewise definitions (charts, safe fallbacks).
    Select(ExprId, ExprId, ExprId),
}

impl Node {
    /// The operands of this node, in order.
    pub fn children(&self) -> impl Iterator<Item = ExprId> {
        let (a, b, c) = match *self {
            Node::Const(_) | Node::Symbol(_) => (None, None, None),
            Node::Add(a, b) | Node::Sub(a, b) | Node::Mul(a, b) | Node::Div(a, b) => {
                (Some(a), Some(b), None)
            }
            Node::Neg(a) | Node::Recip(a) | Node::Sqrt(a) | Node::Sin(a) | Node::Cos(a) => {
                (Some(a), None, None)
            }
            Node::Select(c, a, b) => (Some(c), Some(a), Some(b)),
        };
        a.into_iter().chain(b).chain(c)
    }

    /// Short name of the operation kind, used in operation counts.
    pub fn kind_name(&self) -> &'static str {
        match self {
            Node::Const(_) => "const",
            Node::Symbol(_) => "symbol",
            Node::Add(..) => "add",
            Node::Sub(..) => "sub",
            Node::Mul(..) => "mul",
            Node::Div(..) | Node::Recip(_) => "div",
            Node::Neg(_) => "neg",
            Node::Sqrt(_) => "sqrt",
            Node::Sin(_) => "sin",
            Node::Cos(_) => "cos",
            Node::Select(..) => "select",
        }
    }
}

/// A hash-consed expression graph.
#[derive(Clone, Debug, Default)]
pub struct Graph {
    nodes: Vec<Node>,
    index: HashMap<Node, ExprId>,
    symbols: Vec<Symbol>,
    /// Depends on at least one runtime symbol (parallel to `nodes`).
    runtime: Vec<bool>,
}

fn normalise(c: f64) -> u64 {
    if c == 0.0 {
        0.0f64.to_bits()
    } else {
        c.to_bits()
    }
}

impl Graph {
    /// An empty graph.
    pub fn new() -> Graph {
        Graph::default()
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True when the graph has no node.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The node behind an id.
    pub fn node(&self, id: ExprId) -> Node {
        self.nodes[id.index()]
    }

    /// All symbols, in creation order.
    pub fn symbols(&self) -> &[Symbol] {
        &self.symbols
    }

    /// True when the value of `id` depends on a runtime (non-parameter) symbol.
    pub fn is_runtime(&self, id: ExprId) -> bool {
        self.runtime[id.index()]
    }

    /// The value of a constant node.
    pub fn constant_value(&self, id: ExprId) -> Option<f64> {
        match self.node(id) {
            Node::Const(bits) => Some(f64::from_bits(bits)),
            _ => None,
        }
    }

    /// A constant node.
    pub fn constant(&mut self, c: f64) -> ExprId {
        self.insert(Node::Const(normalise(c)))
    }

    /// A new symbol; names must be unique (the same name returns the existing symbol).
    pub fn symbol(&mut self, name: &str, kind: SymbolKind) -> ExprId {
        if let Some(i) = self.symbols.iter().position(|s| s.name == name) {
            return self.insert(Node::Symbol(i as u32));
        }
        self.symbols.push(Symbol {
            name: name.to_string(),
            kind,
        });
        self.insert(Node::Symbol(self.symbols.len() as u32 - 1))
    }

    fn insert(&mut self, node: Node) -> ExprId {
        if let Some(&id) = self.index.get(&node) {
            return id;
        }
        let runtime = match node {
            Node::Symbol(s) => self.symbols[s as usize].kind == SymbolKind::Runtime,
            _ => node.children().any(|c| self.runtime[c.index()]),
        };
        let id = ExprId(self.nodes.len() as u32);
        self.nodes.push(node);
        self.runtime.push(runtime);
        self.index.insert(node, id);
        id
    }

    /// Creates (or finds) a node after simplification and constant folding.
    pub fn intern(&mut self, node: Node) -> ExprId {
        let k = |g: &Graph, id: ExprId| g.constant_value(id);
        match node {
            Node::Const(_) | Node::Symbol(_) => self.insert(node),
            Node::Add(a, b) => match (k(self, a), k(self, b)) {
                (Some(x), Some(y)) => self.constant(x + y),
                (Some(0.0), None) => b,
                (None, Some(0.0)) => a,
                _ => {
                    if let Node::Neg(nb) = self.node(b) {
                        return self.intern(Node::Sub(a, nb));
                    }
                    if let Node::Neg(na) = self.node(a) {
                        return self.intern(Node::Sub(b, na));
                    }
                    let (a, b) = if a <= b { (a, b) } else { (b, a) };
                    self.insert(Node::Add(a, b))
                }
            },
            Node::Sub(a, b) => match (k(self, a), k(self, b)) {
                (Some(x), Some(y)) => self.constant(x - y),
                (None, Some(0.0)) => a,
                (Some(0.0), None) => self.intern(Node::Neg(b)),
                _ if a == b => self.constant(0.0),
                _ => {
                    if let Node::Neg(nb) = self.node(b) {
                        return self.intern(Node::Add(a, nb));
                    }
                    self.insert(Node::Sub(a, b))
                }
            },
            Node::Mul(a, b) => match (k(self, a), k(self, b)) {
                (Some(x), Some(y)) => self.constant(x * y),
                (Some(0.0), _) | (_, Some(0.0)) => self.constant(0.0),
                (Some(1.0), None) => b,
                (None, Some(1.0)) => a,
                (Some(-1.0), None) => self.intern(Node::Neg(b)),
                (None, Some(-1.0)) => self.intern(Node::Neg(a)),
                _ => match (self.node(a), self.node(b)) {
                    (Node::Neg(na), Node::Neg(nb)) => self.intern(Node::Mul(na, nb)),
                    (Node::Neg(na), _) => {
                        let p = self.intern(Node::Mul(na, b));
                        self.intern(Node::Neg(p))
                    }
                    (_, Node::Neg(nb)) => {
                        let p = self.intern(Node::Mul(a, nb));
                        self.intern(Node::Neg(p))
                    }
                    (_, Node::Recip(rb)) if k(self, a).is_none() && rb == a => self.constant(1.0),
                    _ => {
                        let (a, b) = if a <= b { (a, b) } else { (b, a) };
                        self.insert(Node::Mul(a, b))
                    }
                },
            },
            Node::Div(a, b) => match (k(self, a), k(self, b)) {
                (Some(x), Some(y)) => self.constant(x / y),
                (Some(0.0), None) => self.constant(0.0),
                (Some(1.0), None) => self.intern(Node::Recip(b)),
                (None, Some(1.0)) => a,
                (None, Some(-1.0)) => self.intern(Node::Neg(a)),
                _ if a == b => self.constant(1.0),
                _ => self.insert(Node::Div(a, b)),
            },
            Node::Neg(a) => match (k(self, a), self.node(a)) {
                (Some(x), _) => self.constant(-x),
                (None, Node::Neg(inner)) => inner,
                (None, Node::Sub(x, y)) => self.intern(Node::Sub(y, x)),
                _ => self.insert(Node::Neg(a)),
            },
            Node::Recip(a) => match (k(self, a), self.node(a)) {
                (Some(x), _) => self.constant(1.0 / x),
                (None, Node::Recip(inner)) => inner,
                (None, Node::Neg(inner)) => {
                    let r = self.intern(Node::Recip(inner));
                    self.intern(Node::Neg(r))
                }
                _ => self.insert(Node::Recip(a)),
            },
            Node::Sqrt(a) => match k(self, a) {
                Some(x) => self.constant(x.sqrt()),
                None => self.insert(Node::Sqrt(a)),
            },
            Node::Sin(a) => match k(self, a) {
                Some(x) => self.constant(x.sin()),
                None => self.insert(Node::Sin(a)),
            },
            Node::Cos(a) => match k(self, a) {
                Some(x) => self.constant(x.cos()),
                None => self.insert(Node::Cos(a)),
            },
            Node::Select(c, a, b) => match k(self, c) {
                Some(x) if x >= 0.0 => a,
                Some(_) => b,
                None if a == b => a,
                None => self.insert(Node::Select(c, a, b)),
            },
        }
    }

    /// Evaluates the given outputs with numeric values for every symbol (by symbol index).
    pub fn eval(&self, outputs: &[ExprId], symbol_values: &[f64]) -> Vec<f64> {
        self.eval_as::<f64>(outputs, symbol_values)
    }

    /// [`Graph::eval`] with every operation in the scalar type `T` (constants rounded to `T`,
    /// `sqrt`, `sin`, `cos` from `libm` as the emitted code calls them): the bits the emitted
    /// code of that type computes.
    pub fn eval_as<T: EvalScalar>(&self, outputs: &[ExprId], symbol_values: &[f64]) -> Vec<f64> {
        let max = outputs.iter().map(|o| o.index()).max().map_or(0, |m| m + 1);
        let mut v = vec![T::from_f64(0.0); max];
        for i in 0..max {
            let at = |e: ExprId| v[e.index()];
            v[i] = match self.nodes[i] {
                Node::Const(bits) => T::from_f64(f64::from_bits(bits)),
                Node::Symbol(s) => T::from_f64(symbol_values[s as usize]),
                Node::Add(a, b) => at(a) + at(b),
                Node::Sub(a, b) => at(a) - at(b),
                Node::Mul(a, b) => at(a) * at(b),
                Node::Div(a, b) => at(a) / at(b),
                Node::Neg(a) => -at(a),
                Node::Recip(a) => T::from_f64(1.0) / at(a),
                Node::Sqrt(a) => at(a).sqrt(),
                Node::Sin(a) => at(a).sin(),
                Node::Cos(a) => at(a).cos(),
                Node::Select(c, a, b) => {
                    if at(c) >= T::from_f64(0.0) {
                        at(a)
                    } else {
                        at(b)
                    }
                }
            };
        }
        outputs.iter().map(|o| v[o.index()].to_f64()).collect()
    }

    /// Marks the nodes reachable from `roots` (dead-code elimination works on this set).
    pub fn reachable(&self, roots: &[ExprId]) -> Vec<bool> {
        let mut live = vec![false; self.nodes.len()];
        for r in roots {
            live[r.index()] = true;
        }
        for i in (0..self.nodes.len()).rev() {
            if live[i] {
                for c in self.nodes[i].children() {
                    live[c.index()] = true;
                }
            }
        }
        live
    }

    /// The runtime operations reachable from `outputs`, by kind ([`Node::kind_name`]): what
    /// straight-line code for them computes, constants, symbols and parameter-only nodes (which
    /// `Model::new` hoists) left out.
    pub fn runtime_ops(
        &self,
        outputs: &[ExprId],
    ) -> std::collections::BTreeMap<&'static str, usize> {
        let live = self.reachable(outputs);
        let mut ops = std::collections::BTreeMap::new();
        for (i, node) in self.nodes.iter().enumerate() {
            let counted = live[i] && self.runtime[i];
            if counted && !matches!(node, Node::Const(_) | Node::Symbol(_)) {
                *ops.entry(node.kind_name()).or_insert(0) += 1;
            }
        }
        ops
    }
}

/// A scalar type the graph can be evaluated in ([`Graph::eval_as`]): `f64` or `f32`.
pub trait EvalScalar:
    Copy
    + PartialOrd
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
    + std::ops::Neg<Output = Self>
{
    /// `c` rounded to this type.
    fn from_f64(c: f64) -> Self;
    /// Widened to `f64` (exact).
    fn to_f64(self) -> f64;
    /// `libm`'s square root.
    fn sqrt(self) -> Self;
    /// `libm`'s sine.
    fn sin(self) -> Self;
    /// `libm`'s cosine.
    fn cos(self) -> Self;
}

impl EvalScalar for f64 {
    fn from_f64(c: f64) -> f64 {
        c
    }
    fn to_f64(self) -> f64 {
        self
    }
    fn sqrt(self) -> f64 {
        libm::sqrt(self)
    }
    fn sin(self) -> f64 {
        libm::sin(self)
    }
    fn cos(self) -> f64 {
        libm::cos(self)
    }
}

impl EvalScalar for f32 {
    fn from_f64(c: f64) -> f32 {
        c as f32
    }
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    fn sqrt(self) -> f32 {
        libm::sqrtf(self)
    }
    fn sin(self) -> f32 {
        libm::sinf(self)
    }
    fn cos(self) -> f32 {
        libm::cosf(self)
    }
}

thread_local! {
    static CURRENT: RefCell<Option<Graph>> = const { RefCell::new(None) };
}

/// Runs `f` with `graph` as the graph that [`Sym`] operations record into, and returns it.
///
/// Scopes nest: the previous graph is restored afterwards.
pub fn with_graph<R>(graph: Graph, f: impl FnOnce() -> R) -> (R, Graph) {
    let previous = CURRENT.with(|c| c.replace(Some(graph)));
    let r = f();
    let graph = CURRENT.with(|c| c.replace(previous));
    (
        r,
        graph.expect("the tracing graph was removed during its scope"),
    )
}

/// Applies `f` to the graph of the current tracing scope.
///
/// Panics when called outside [`with_graph`]: that is a bug in the generator, never a user error.
pub fn current<R>(f: impl FnOnce(&mut Graph) -> R) -> R {
    CURRENT.with(|c| {
        let mut guard = c.borrow_mut();
        let g = guard
            .as_mut()
            .expect("symbolic scalar used outside a tracing scope (codegen::expr::with_graph)");
        f(g)
    })
}

/// A symbolic scalar: a handle to a node of the current tracing graph.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Sym(pub ExprId);

impl Sym {
    /// A new symbol of the given kind in the current graph.
    pub fn symbol(name: &str, kind: SymbolKind) -> Sym {
        Sym(current(|g| g.symbol(name, kind)))
    }

    /// A constant in the current graph.
    pub fn constant(c: f64) -> Sym {
        Sym(current(|g| g.constant(c)))
    }

    /// The node id.
    pub fn id(self) -> ExprId {
        self.0
    }

    fn op(node: Node) -> Sym {
        Sym(current(|g| g.intern(node)))
    }

    /// `if c >= 0 { a } else { b }`.
    pub fn select(c: Sym, a: Sym, b: Sym) -> Sym {
        Sym::op(Node::Select(c.0, a.0, b.0))
    }
}

macro_rules! binop {
    ($trait:ident, $method:ident, $variant:ident) => {
        impl std::ops::$trait for Sym {
            type Output = Sym;
            fn $method(self, rhs: Sym) -> Sym {
                Sym::op(Node::$variant(self.0, rhs.0))
            }
        }
    };
}
binop!(Add, add, Add);
binop!(Sub, sub, Sub);
binop!(Mul, mul, Mul);
binop!(Div, div, Div);

impl std::ops::Neg for Sym {
    type Output = Sym;
    fn neg(self) -> Sym {
        Sym::op(Node::Neg(self.0))
    }
}

/// Unary operations on symbols, for the [`crate::Scalar`] implementation.
impl Sym {
    /// `1 / self`.
    pub fn recip(self) -> Sym {
        Sym::op(Node::Recip(self.0))
    }
    /// `sqrt(self)`.
    pub fn sqrt(self) -> Sym {
        Sym::op(Node::Sqrt(self.0))
    }
    /// `sin(self)`.
    pub fn sin(self) -> Sym {
        Sym::op(Node::Sin(self.0))
    }
    /// `cos(self)`.
    pub fn cos(self) -> Sym {
        Sym::op(Node::Cos(self.0))
    }
}
