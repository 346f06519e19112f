//! Scheduling a traced graph into straight-line statements: which nodes a body needs, in which
//! order they are printed ([`Visit`]), which are bound to `let`s and which are inlined, and where
//! each output is stored.

use std::collections::BTreeMap;

use proc_macro2::TokenStream;
use quote::quote;
use rustc_hash::FxHashMap as HashMap;

use super::order::{list_order, post_order};
use super::ScalarType;
use crate::expr::{ExprId, Graph, Node};
use crate::GenError;

/// The statements of one scheduled body.
pub(super) struct Body {
    /// `let name: Type = expr;`, one per bound node, in schedule order (unindented).
    pub lets: Vec<String>,
    /// The printed expression of each output (empty when they were stored through targets).
    pub outputs: Vec<String>,
    /// Operations by kind; in a fused body also how many became each fused form (`mul_add`..).
    pub ops: BTreeMap<&'static str, usize>,
    /// Whether the body reads the precomputed quantities `k`.
    pub uses_k: bool,
    /// The names (or literals, places) of [`Scheduler::keep`], in order.
    pub kept: Vec<String>,
    /// With [`Scheduler::skip_zeros`]: the stores of the zero outputs left out of `lets`.
    pub zeros: Vec<String>,
}

impl Body {
    /// `let k = &self.k;` when the body reads the precomputed quantities, else nothing.
    pub fn k_binding(&self) -> TokenStream {
        if self.uses_k {
            quote! { let k = &self.k; }
        } else {
            quote! {}
        }
    }
}

/// Per-node values of a body, `T::default()` where nothing was written: a vector over the
/// graph for the large bodies, a map for the pair bodies, which reach a few hundred nodes of a
/// graph of millions (a vector each made the n = 50 Jacobians take 0.7 s).
enum NodeMap<T> {
    Dense(Vec<T>),
    Sparse(HashMap<usize, T>, T),
}

impl<T: Default + Clone + PartialEq> NodeMap<T> {
    fn new(sparse: bool, len: usize) -> Self {
        if sparse {
            NodeMap::Sparse(HashMap::default(), T::default())
        } else {
            NodeMap::Dense(vec![T::default(); len])
        }
    }

    /// The nodes written, in increasing order.
    fn keys(&self) -> Vec<usize> {
        match self {
            NodeMap::Dense(v) => (0..v.len()).filter(|&i| v[i] != T::default()).collect(),
            NodeMap::Sparse(m, _) => {
                let mut k: Vec<usize> = m.keys().copied().collect();
                k.sort_unstable();
                k
            }
        }
    }
}

impl<T> std::ops::Index<usize> for NodeMap<T> {
    type Output = T;
    fn index(&self, i: usize) -> &T {
        match self {
            NodeMap::Dense(v) => &v[i],
            NodeMap::Sparse(m, zero) => m.get(&i).unwrap_or(zero),
        }
    }
}

impl<T: Default> std::ops::IndexMut<usize> for NodeMap<T> {
    fn index_mut(&mut self, i: usize) -> &mut T {
        match self {
            NodeMap::Dense(v) => &mut v[i],
            NodeMap::Sparse(m, _) => m.entry(i).or_default(),
        }
    }
}

/// How one body is scheduled and printed.
#[derive(Clone, Copy)]
pub(super) struct Scheduler<'a> {
    pub g: &'a Graph,
    pub scalar: ScalarType,
    /// Hoisted parameter-only node -> index in `Model::k`.
    pub hoisted: &'a HashMap<ExprId, usize>,
    pub names: &'a HashMap<ExprId, String>,
    /// Emit for a lane type (one value per state of a batch) instead of `Real`.
    pub lanes: Option<LaneKind>,
    /// The values computed before this body (their names): on pairs read splatted (every other
    /// symbol a pair body reads is a seed, already a `Pair`), in a directional body as they are.
    pub given: Option<&'a HashMap<ExprId, String>>,
    /// Nodes to bind and return the names of ([`Body::kept`]), for a later pair body.
    pub keep: &'a [ExprId],
    /// Store no output that is the constant zero (a sparse output into a zeroed buffer).
    pub skip_zeros: bool,
    /// On lanes: fuse each single-use product into the sum or difference that reads it
    /// (`mul_add`, `mul_sub`, `neg_mul_add`: one rounding, for entry points compiled with FMA).
    pub fused: bool,
    /// Per-node values in hash maps rather than vectors over the graph: for bodies that reach a
    /// few hundred nodes of a large graph (the pair blocks).
    pub sparse: bool,
}

/// The lane type a batch body is written on.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum LaneKind {
    /// `Lanes`: every state of the batch (one AVX-512 register of `f64`).
    Full,
    /// `Half`: half of them, `H` (a const generic of the body) choosing which; its inputs are
    /// read with `.half::<H>()` and its outputs written with `.set_half::<H>(..)`.
    Half,
    /// `Pair`: two neighbouring Jacobian columns ([`crate::system::PairedColumns`]); outputs
    /// are written with `.store(&mut row, column)`.
    Pair,
}

impl LaneKind {
    fn ty(self) -> &'static str {
        match self {
            LaneKind::Full => "Lanes",
            LaneKind::Half => "Half",
            LaneKind::Pair => "Pair",
        }
    }

    /// How a `Lanes` place (a batch field or `k[..]`) is read.
    fn read(self, place: &str) -> String {
        match self {
            LaneKind::Full | LaneKind::Pair => place.to_string(),
            LaneKind::Half => format!("{place}.half::<H>()"),
        }
    }
}

/// The order in which [`Scheduler::schedule`] emits the statements.
#[derive(Clone, Copy)]
pub(super) enum Visit<'a> {
    /// Trace order: the order in which the model created the nodes.
    Trace,
    /// Depth first from each output in turn ([`post_order`]).
    Outputs,
    /// Depth first from the outputs taken in this order (indices into the outputs).
    Permuted(&'a [usize]),
    /// List-scheduled by latency ([`list_order`]), this many operations per cycle.
    Latency(usize),
}

const PREC_ADD: u8 = 1;
const PREC_MUL: u8 = 2;
const PREC_UNARY: u8 = 3;
const PREC_ATOM: u8 = 4;
/// Inlined expressions longer than this get their own `let`.
const MAX_INLINE: usize = 90;

/// A printed expression and its precedence (0: not an operand without parentheses).
type Printed = (String, u8);

impl Scheduler<'_> {
    /// `place = value;`, or on halves the write of half `H` of the `Lanes` place.
    fn store(&self, place: &str, value: &str) -> String {
        match self.lanes {
            Some(LaneKind::Half) => format!("{place}.set_half::<H>({value});"),
            Some(LaneKind::Pair) => format!("Pair::store({value}, {place});"),
            _ => format!("{place} = {value};"),
        }
    }

    /// The name of the elementary function `f` on this body's value type.
    fn lane_fn(&self, f: &str) -> String {
        match self.lanes {
            Some(l) => format!("{}::{f}", l.ty()),
            None => f.to_string(),
        }
    }

    /// The literal `c` on this body's value type.
    pub fn literal(&self, c: f64) -> Result<Printed, GenError> {
        if !c.is_finite() {
            return Err(GenError::NonFiniteConstant(c));
        }
        let text = match self.scalar {
            ScalarType::F64 => format!("{c:?}"),
            ScalarType::F32 => format!("{:?}", c as f32),
        };
        if let Some(l) = self.lanes {
            return Ok((format!("{}::splat({text})", l.ty()), PREC_ATOM));
        }
        let prec = if c < 0.0 { PREC_UNARY } else { PREC_ATOM };
        Ok((text, prec))
    }

    /// Schedules the nodes needed by `outputs`. In a runtime body, parameter-only nodes come from
    /// `k[..]`; in the precompute body (`runtime == false`) they are computed from `p`.
    ///
    /// With `targets` (one place expression per output, e.g. `out.state[3][4]`), each output is
    /// stored right where it is computed, `target = value;`, in among the `let`s: a matrix of
    /// outputs then never has to be held live (spilled) until the end of the function. Outputs that
    /// are literals, symbols or `k[..]` are stored last, in output order. `visit` chooses the
    /// statement order ([`Visit`]).
    pub fn schedule(
        &self,
        outputs: &[ExprId],
        runtime: bool,
        prefix: &str,
        targets: Option<&[String]>,
        visit: Visit,
    ) -> Result<Body, GenError> {
        let g = self.g;
        let given = |id: ExprId| self.given.is_some_and(|m| m.contains_key(&id));
        let stop = |id: ExprId| -> bool {
            matches!(g.node(id), Node::Const(_) | Node::Symbol(_))
                || (runtime && self.hoisted.contains_key(&id))
                || given(id)
        };
        let uses = self.count_uses(outputs, &stop);
        let order: Vec<usize> = match visit {
            Visit::Trace => uses.keys(),
            Visit::Outputs => {
                let visit: Vec<ExprId> = outputs.iter().chain(self.keep).copied().collect();
                post_order(g, &visit, &stop)
            }
            Visit::Permuted(p) => {
                let visit: Vec<ExprId> = p
                    .iter()
                    .map(|&k| outputs[k])
                    .chain(self.keep.iter().copied())
                    .collect();
                post_order(g, &visit, &stop)
            }
            Visit::Latency(width) => list_order(g, outputs, &stop, width),
        };
        let mut printer = Printer::new(self, outputs, targets, uses, prefix);
        for i in order {
            printer.visit(i, runtime)?;
        }
        Ok(printer.finish())
    }

    /// Uses of each node the body needs (its key set is the live set), found depth first: a
    /// pair body reaches a few hundred nodes of a graph of millions.
    fn count_uses(&self, outputs: &[ExprId], stop: &dyn Fn(ExprId) -> bool) -> NodeMap<usize> {
        let g = self.g;
        let mut uses = NodeMap::<usize>::new(self.sparse, g.len());
        let mut stack: Vec<ExprId> = Vec::new();
        for &o in outputs.iter().chain(self.keep) {
            uses[o.index()] += 1;
            if uses[o.index()] == 1 {
                stack.push(o);
            }
        }
        while let Some(id) = stack.pop() {
            if stop(id) {
                continue;
            }
            for c in g.node(id).children() {
                uses[c.index()] += 1;
                if uses[c.index()] == 1 {
                    stack.push(c);
                }
            }
        }
        uses
    }
}

/// The state of one body being printed, node by node in schedule order.
struct Printer<'s, 'a> {
    s: &'s Scheduler<'a>,
    outputs: &'s [ExprId],
    targets: Option<&'s [String]>,
    prefix: &'s str,
    uses: NodeMap<usize>,
    kept: NodeMap<bool>,
    /// Printed form of each scheduled node; an inlined single-use expression is moved into its
    /// consumer, everything else (names, symbols, literals) is cloned.
    text: NodeMap<Printed>,
    body: Body,
    counter: usize,
    used_names: HashMap<String, usize>,
    /// With `fused`: the operands of each single-use product still printed inline.
    products: HashMap<usize, (String, String)>,
    /// Output indices of each node, for the stores of `targets`.
    stored_at: HashMap<ExprId, Vec<usize>>,
    stored: Vec<bool>,
}

impl<'s, 'a> Printer<'s, 'a> {
    fn new(
        s: &'s Scheduler<'a>,
        outputs: &'s [ExprId],
        targets: Option<&'s [String]>,
        uses: NodeMap<usize>,
        prefix: &'s str,
    ) -> Self {
        let (sparse, len) = (s.sparse, s.g.len());
        let mut stored_at: HashMap<ExprId, Vec<usize>> = HashMap::default();
        if targets.is_some() {
            for (k, o) in outputs.iter().enumerate() {
                stored_at.entry(*o).or_default().push(k);
            }
        }
        let mut kept = NodeMap::<bool>::new(sparse, len);
        for k in s.keep {
            kept[k.index()] = true;
        }
        Printer {
            s,
            outputs,
            targets,
            prefix,
            uses,
            kept,
            text: NodeMap::new(sparse, len),
            body: Body {
                lets: Vec::new(),
                outputs: Vec::new(),
                ops: BTreeMap::new(),
                uses_k: false,
                kept: Vec::new(),
                zeros: Vec::new(),
            },
            counter: 0,
            used_names: HashMap::default(),
            products: HashMap::default(),
            stored_at,
            stored: vec![false; outputs.len()],
        }
    }

    /// The printed form of a node that is read rather than computed (a value given to a pair
    /// body, a literal, `k[..]`, a symbol), or `None` for an operation.
    fn leaf(&mut self, id: ExprId, runtime: bool) -> Result<Option<Printed>, GenError> {
        let s = self.s;
        let node = s.g.node(id);
        if let Some(name) = s.given.and_then(|m| m.get(&id)) {
            return Ok(Some(match s.lanes {
                Some(LaneKind::Pair) => (format!("Pair::splat({name})"), PREC_ATOM),
                _ => (name.clone(), PREC_ATOM),
            }));
        }
        if let Node::Const(bits) = node {
            return s.literal(f64::from_bits(bits)).map(Some);
        }
        if runtime {
            if let Some(&k) = s.hoisted.get(&id) {
                self.body.uses_k = true;
                // On lanes, `k` is `BatchModel::k`: already one `Lanes` per quantity.
                let place = format!("k[{k}]");
                return Ok(Some(match s.lanes {
                    Some(l) => (l.read(&place), PREC_ATOM),
                    None => (place, PREC_ATOM),
                }));
            }
        }
        if let Node::Symbol(sym) = node {
            let name = &s.g.symbols()[sym as usize].name;
            return Ok(Some(match s.lanes {
                Some(l) => (l.read(name), PREC_ATOM),
                None => (name.clone(), PREC_ATOM),
            }));
        }
        Ok(None)
    }

    /// Appends the text of operand `e` to `out`, in parentheses when `wrap`.
    fn operand(&self, out: &mut String, e: ExprId, wrap: bool) {
        let s = &self.text[e.index()].0;
        if wrap {
            out.push('(');
            out.push_str(s);
            out.push(')');
        } else {
            out.push_str(s);
        }
    }

    fn prec(&self, e: ExprId) -> u8 {
        self.text[e.index()].1
    }

    /// `a sym b` with left-associative precedence `p`.
    fn binary(&self, a: ExprId, sym: &str, b: ExprId, p: u8) -> Printed {
        let mut out =
            String::with_capacity(self.text[a.index()].0.len() + self.text[b.index()].0.len() + 7);
        self.operand(&mut out, a, self.prec(a) < p);
        out.push_str(sym);
        self.operand(&mut out, b, self.prec(b) <= p);
        (out, p)
    }

    /// `f(a)`.
    fn call(&self, f: &str, a: ExprId) -> Printed {
        let mut out = String::with_capacity(f.len() + self.text[a.index()].0.len() + 2);
        out.push_str(f);
        out.push('(');
        self.operand(&mut out, a, false);
        out.push(')');
        (out, PREC_ATOM)
    }

    /// The fused form of a sum or difference whose operand is a single-use product still
    /// printed inline: `a + x y`, `x y + b`, `a - x y`, `x y - b` (the product on the right
    /// first), as `F::mul_add(x, y, c)` and the like.
    fn fusion(&self, node: Node) -> Option<(&'static str, Printed)> {
        let product = |e: ExprId| self.products.get(&e.index());
        let (f, (x, y), c) = match node {
            Node::Add(a, b) => product(b)
                .map(|p| ("mul_add", p, a))
                .or_else(|| product(a).map(|p| ("mul_add", p, b))),
            Node::Sub(a, b) => product(b)
                .map(|p| ("neg_mul_add", p, a))
                .or_else(|| product(a).map(|p| ("mul_sub", p, b))),
            _ => None,
        }?;
        let mut out = format!("F::{f}({x}, {y}, ");
        self.operand(&mut out, c, false);
        out.push(')');
        Some((f, (out, PREC_ATOM)))
    }

    /// `if c >= 0.0 { a } else { b }`, lane-wise on a batch (`Lanes::select(c, a, b)`); on pairs
    /// the condition is the scalar value named in the scalar part (seeds enter only branches).
    fn select(&self, c: ExprId, a: ExprId, b: ExprId) -> Result<Printed, GenError> {
        let lanes = self.s.lanes;
        let lane_wise = matches!(lanes, Some(LaneKind::Full | LaneKind::Half));
        let (s, m, e) = match lanes {
            Some(l) if lane_wise => (format!("{}::select(", l.ty()), ", ", ")"),
            _ => ("if ".to_string(), " >= 0.0 { ", " } else { "),
        };
        let mut out = s;
        match (lanes, self.s.given.and_then(|m| m.get(&c))) {
            (Some(LaneKind::Pair), Some(name)) => out.push_str(name),
            (Some(LaneKind::Pair), None) => {
                return Err(GenError::Internal(
                    "a pair body's select depends on its seeds".into(),
                ))
            }
            _ => self.operand(&mut out, c, false),
        }
        out.push_str(m);
        self.operand(&mut out, a, false);
        out.push_str(e);
        self.operand(&mut out, b, false);
        if !lane_wise {
            out.push_str(" }");
        }
        Ok((out, 0))
    }

    /// The expression of operation `node` from its operands' texts, and the fused form it took.
    fn print(&self, node: Node) -> Result<(Printed, Option<&'static str>), GenError> {
        if let Some((f, printed)) = self.fusion(node) {
            return Ok((printed, Some(f)));
        }
        let printed = match node {
            Node::Add(a, b) => self.binary(a, " + ", b, PREC_ADD),
            Node::Sub(a, b) => self.binary(a, " - ", b, PREC_ADD),
            Node::Mul(a, b) => self.binary(a, " * ", b, PREC_MUL),
            Node::Div(a, b) => self.binary(a, " / ", b, PREC_MUL),
            Node::Recip(a) => {
                let mut out = match self.s.lanes {
                    Some(l) => format!("{}::splat(1.0) / ", l.ty()),
                    None => String::from("1.0 / "),
                };
                self.operand(&mut out, a, self.prec(a) <= PREC_MUL);
                (out, PREC_MUL)
            }
            Node::Neg(a) => {
                let mut out = String::from("-");
                let wrap = self.prec(a) < PREC_UNARY || self.text[a.index()].0.starts_with('-');
                self.operand(&mut out, a, wrap);
                (out, PREC_UNARY)
            }
            Node::Sqrt(a) => self.call(&self.s.lane_fn("sqrt"), a),
            Node::Sin(a) => self.call(&self.s.lane_fn("sin"), a),
            Node::Cos(a) => self.call(&self.s.lane_fn("cos"), a),
            Node::Select(c, a, b) => self.select(c, a, b)?,
            Node::Const(_) | Node::Symbol(_) => {
                return Err(GenError::Internal("a leaf printed as an operation".into()))
            }
        };
        Ok((printed, None))
    }

    /// The name of the next bound value: the model's name for it (numbered when it repeats), or
    /// the body's prefix and a counter.
    fn fresh_name(&mut self, named: Option<&String>) -> String {
        match named {
            Some(base) => {
                let k = self.used_names.entry(base.clone()).or_insert(0);
                *k += 1;
                if *k == 1 {
                    base.clone()
                } else {
                    format!("{base}_{k}")
                }
            }
            None => {
                self.counter += 1;
                format!("{}{}", self.prefix, self.counter)
            }
        }
    }

    /// Prints node `i`: a leaf's text, or an operation inlined into its consumer or bound to a
    /// `let`, then stored into its targets.
    fn visit(&mut self, i: usize, runtime: bool) -> Result<(), GenError> {
        let s = self.s;
        let id = ExprId(i as u32);
        let node = s.g.node(id);
        if let Some(leaf) = self.leaf(id, runtime)? {
            self.text[i] = leaf;
            return Ok(());
        }
        let ((expr, prec), fused_as) = self.print(node)?;
        if s.fused && matches!(node, Node::Add(..) | Node::Sub(..)) {
            for c in node.children() {
                self.products.remove(&c.index());
            }
        }
        let named = s.names.get(&id);
        let bind = self.uses[i] > 1
            || named.is_some()
            || prec == 0
            || expr.len() > MAX_INLINE
            || self.kept[i];
        if let (true, false, Node::Mul(a, b)) = (s.fused, bind, node) {
            let parts = (
                self.text[a.index()].0.clone(),
                self.text[b.index()].0.clone(),
            );
            self.products.insert(i, parts);
        }
        for c in node.children() {
            if self.uses[c.index()] == 1 {
                self.text[c.index()] = (String::new(), 0);
            }
        }
        *self.body.ops.entry(node.kind_name()).or_insert(0) += 1;
        if let Some(f) = fused_as {
            *self.body.ops.entry(f).or_insert(0) += 1;
        }
        if bind {
            let name = self.fresh_name(named);
            let ty = match s.lanes {
                Some(l) => l.ty(),
                None => s.scalar.name(),
            };
            self.body.lets.push(format!("let {name}: {ty} = {expr};"));
            self.text[i] = (name, PREC_ATOM);
        } else {
            self.text[i] = (expr, prec);
        }
        if let (Some(targets), Some(ks)) = (self.targets, self.stored_at.get(&id)) {
            for &k in ks {
                self.body.lets.push(s.store(&targets[k], &self.text[i].0));
                self.stored[k] = true;
            }
        }
        Ok(())
    }

    /// The body, with the outputs not stored where they were computed stored first (or returned
    /// as expressions without targets).
    fn finish(mut self) -> Body {
        let s = self.s;
        self.body.kept = s
            .keep
            .iter()
            .map(|k| self.text[k.index()].0.clone())
            .collect();
        match self.targets {
            Some(targets) => {
                // Constants and inputs first: a zero stored last pairs, in a vector store, with a
                // neighbour computed early, which then stays live (spilled) to the end.
                let mut first = Vec::new();
                let unstored = self.outputs.iter().enumerate();
                for (k, o) in unstored.filter(|&(k, _)| !self.stored[k]) {
                    let store = s.store(&targets[k], &self.text[o.index()].0);
                    if s.skip_zeros && s.g.constant_value(*o) == Some(0.0) {
                        self.body.zeros.push(store);
                    } else {
                        first.push(store);
                    }
                }
                self.body.lets.splice(0..0, first);
            }
            None => {
                for o in self.outputs {
                    self.body.outputs.push(self.text[o.index()].0.clone());
                }
            }
        }
        self.body
    }
}

/// Chooses the parameter-only nodes that runtime code reads from `Model::k`.
pub(super) fn hoist(g: &Graph, roots: &[ExprId]) -> Vec<ExprId> {
    let live = g.reachable(roots);
    let mut hoisted = vec![false; g.len()];
    let param_only = |id: ExprId| !g.is_runtime(id) && !matches!(g.node(id), Node::Const(_));
    for r in roots {
        if param_only(*r) {
            hoisted[r.index()] = true;
        }
    }
    for i in 0..g.len() {
        let id = ExprId(i as u32);
        if live[i] && g.is_runtime(id) {
            for c in g.node(id).children() {
                if param_only(c) {
                    hoisted[c.index()] = true;
                }
            }
        }
    }
    (0..g.len())
        .filter(|&i| hoisted[i])
        .map(|i| ExprId(i as u32))
        .collect()
}
