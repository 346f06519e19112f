//! The Rust emitter: schedules a traced graph into straight-line code. The module's items are
//! built with quote and formatted by prettyplease; the straight-line bodies (hundreds of
//! thousands of lines at large `n`) are printed as text and spliced into the formatted skeleton,
//! wrapped at 100 columns, which keeps generation time linear in the size of the code.
//!
//! Parameter-only subexpressions (inverse masses, the constant diagonal of the tension system,
//! `J^-1`) are hoisted into `Model::new`, computed once per parameter set; everything else is
//! emitted as SSA `let` bindings in id order, with single-use short expressions inlined.

use std::collections::BTreeMap;

use rustc_hash::FxHashMap as HashMap;
use std::fmt::Write as _;
use std::time::Instant;

use proc_macro2::TokenStream;
use quote::{format_ident, quote};

use crate::expr::{ExprId, Graph, Node};
use crate::system::{BakedParams, PairedColumns, Traced};
use crate::GenError;

/// Floating-point type of the emitted code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScalarType {
    /// `f32`, for FPUs without double precision.
    F32,
    /// `f64`, the default.
    F64,
}

impl ScalarType {
    /// The Rust type name.
    pub fn name(self) -> &'static str {
        match self {
            ScalarType::F32 => "f32",
            ScalarType::F64 => "f64",
        }
    }
}

/// Operation counts and size of one emitted function.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FunctionStats {
    /// Function name.
    pub name: String,
    /// Operations by kind (`add`, `sub`, `mul`, `div`, `neg`, `sqrt`, `select`, ...).
    pub ops: BTreeMap<&'static str, usize>,
    /// Lines of formatted code of the function.
    pub lines: usize,
    /// Time spent scheduling and printing it (not stable; not part of the emitted file).
    pub micros: u128,
}

impl FunctionStats {
    /// Total number of arithmetic operations.
    pub fn total(&self) -> usize {
        self.ops.values().sum()
    }

    /// `add 12, mul 30, ...` in a fixed order.
    pub fn summary(&self) -> String {
        let parts: Vec<String> = self.ops.iter().map(|(k, v)| format!("{k} {v}")).collect();
        parts.join(", ")
    }
}

/// One emitted module and its statistics.
#[derive(Clone, Debug)]
pub struct EmittedModule {
    /// The formatted source, header included.
    pub source: String,
    /// Per-function statistics.
    pub stats: Vec<FunctionStats>,
}

struct Body {
    /// `let name: Type = expr;`, one per bound node, in schedule order (unindented).
    lets: Vec<String>,
    /// The printed expression of each output (empty when they were stored through targets).
    outputs: Vec<String>,
    /// Operations by kind; in a fused body also how many became each fused form (`mul_add`..).
    ops: BTreeMap<&'static str, usize>,
    uses_k: bool,
    /// The names (or literals, places) of [`Scheduler::keep`], in order.
    kept: Vec<String>,
    /// With [`Scheduler::skip_zeros`]: the stores of the zero outputs left out of `lets`.
    zeros: Vec<String>,
}

impl Body {
    /// `let k = &self.k;` when the body reads the precomputed quantities, else nothing.
    fn k_binding(&self) -> TokenStream {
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

struct Scheduler<'a> {
    g: &'a Graph,
    scalar: ScalarType,
    /// Hoisted parameter-only node -> index in `Model::k`.
    hoisted: &'a HashMap<ExprId, usize>,
    names: &'a HashMap<ExprId, String>,
    /// Emit for a lane type (one value per state of a batch) instead of `Real`.
    lanes: Option<LaneKind>,
    /// On pairs: the scalar values computed before the pair body (their names), which it
    /// reads splatted; every other symbol it reads is a seed, already a `Pair`.
    given: Option<&'a HashMap<ExprId, String>>,
    /// Nodes to bind and return the names of ([`Body::kept`]), for a later pair body.
    keep: &'a [ExprId],
    /// Store no output that is the constant zero (a sparse output into a zeroed buffer).
    skip_zeros: bool,
    /// On lanes: fuse each single-use product into the sum or difference that reads it
    /// (`mul_add`, `mul_sub`, `neg_mul_add`: one rounding, for entry points compiled with FMA).
    fused: bool,
}

/// The lane type a batch body is written on.
#[derive(Clone, Copy)]
enum LaneKind {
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

const PREC_ADD: u8 = 1;
const PREC_MUL: u8 = 2;
const PREC_UNARY: u8 = 3;
const PREC_ATOM: u8 = 4;
/// Inlined expressions longer than this get their own `let`.
const MAX_INLINE: usize = 90;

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

    fn literal(&self, c: f64) -> Result<(String, u8), GenError> {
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
    fn schedule(
        &self,
        outputs: &[ExprId],
        runtime: bool,
        prefix: &str,
        targets: Option<&[String]>,
        visit: Visit,
    ) -> Result<Body, GenError> {
        let g = self.g;
        // Output indices of each node, for the stores of `targets`.
        let mut stored_at: HashMap<ExprId, Vec<usize>> = HashMap::default();
        if targets.is_some() {
            for (k, o) in outputs.iter().enumerate() {
                stored_at.entry(*o).or_default().push(k);
            }
        }
        let mut stored = vec![false; outputs.len()];
        let given = |id: ExprId| self.given.is_some_and(|m| m.contains_key(&id));
        let stop = |id: ExprId| -> bool {
            matches!(g.node(id), Node::Const(_) | Node::Symbol(_))
                || (runtime && self.hoisted.contains_key(&id))
                || given(id)
        };
        // Uses of each node the body needs (its key set is the live set), found depth first: a
        // pair body reaches a few hundred nodes of a graph of millions.
        let sparse = self.given.is_some();
        let mut uses = NodeMap::<usize>::new(sparse, g.len());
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
        let mut kept = NodeMap::<bool>::new(sparse, g.len());
        for k in self.keep {
            kept[k.index()] = true;
        }
        // Printed form of each scheduled node; an inlined single-use expression is moved into its
        // consumer, everything else (names, symbols, literals) is cloned.
        let mut text = NodeMap::<(String, u8)>::new(sparse, g.len());
        let mut body = Body {
            lets: Vec::new(),
            outputs: Vec::new(),
            ops: BTreeMap::new(),
            uses_k: false,
            kept: Vec::new(),
            zeros: Vec::new(),
        };
        let mut counter = 0usize;
        let mut used_names: HashMap<String, usize> = HashMap::default();
        // With `fused`: the operands of each single-use product still printed inline.
        let mut products: HashMap<usize, (String, String)> = HashMap::default();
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
        for i in order {
            let id = ExprId(i as u32);
            let node = g.node(id);
            if let Some(name) = self.given.and_then(|m| m.get(&id)) {
                text[i] = (format!("Pair::splat({name})"), PREC_ATOM);
                continue;
            }
            if let Node::Const(bits) = node {
                text[i] = self.literal(f64::from_bits(bits))?;
                continue;
            }
            if runtime {
                if let Some(&k) = self.hoisted.get(&id) {
                    body.uses_k = true;
                    // On lanes, `k` is `BatchModel::k`: already one `Lanes` per quantity.
                    let place = format!("k[{k}]");
                    text[i] = match self.lanes {
                        Some(l) => (l.read(&place), PREC_ATOM),
                        None => (place, PREC_ATOM),
                    };
                    continue;
                }
            }
            if let Node::Symbol(s) = node {
                let name = &g.symbols()[s as usize].name;
                text[i] = match self.lanes {
                    Some(l) => (l.read(name), PREC_ATOM),
                    None => (name.clone(), PREC_ATOM),
                };
                continue;
            }
            // The expression is written into one string; operands are copied from their slots
            // (no clone or parenthesized copy each), and single-use slots are freed after.
            let (expr, prec, fused_as) = {
                let text = &text;
                let q = |e: ExprId| text[e.index()].1;
                let op = |out: &mut String, e: ExprId, wrap: bool| {
                    let s = &text[e.index()].0;
                    if wrap {
                        out.push('(');
                        out.push_str(s);
                        out.push(')');
                    } else {
                        out.push_str(s);
                    }
                };
                // `a sym b` with left-associative precedence `p`.
                let binary = |a: ExprId, sym: &str, b: ExprId, p: u8| {
                    let mut out = String::with_capacity(
                        text[a.index()].0.len() + text[b.index()].0.len() + 7,
                    );
                    op(&mut out, a, q(a) < p);
                    out.push_str(sym);
                    op(&mut out, b, q(b) <= p);
                    (out, p)
                };
                let call = |f: &str, a: ExprId| {
                    let mut out = String::with_capacity(f.len() + text[a.index()].0.len() + 2);
                    out.push_str(f);
                    out.push('(');
                    op(&mut out, a, false);
                    out.push(')');
                    (out, PREC_ATOM)
                };
                let fuse = |f: &str, (x, y): &(String, String), c: ExprId| {
                    let mut out = format!("F::{f}({x}, {y}, ");
                    op(&mut out, c, false);
                    out.push(')');
                    (out, PREC_ATOM)
                };
                let product = |e: ExprId| products.get(&e.index());
                // `a + x y`, `x y + b`, `a - x y`, `x y - b`: the product on the right first.
                let fusion = match node {
                    Node::Add(a, b) => product(b)
                        .map(|p| ("mul_add", p, a))
                        .or_else(|| product(a).map(|p| ("mul_add", p, b))),
                    Node::Sub(a, b) => product(b)
                        .map(|p| ("neg_mul_add", p, a))
                        .or_else(|| product(a).map(|p| ("mul_sub", p, b))),
                    _ => None,
                };
                if let Some((f, p, c)) = fusion {
                    let (e, q) = fuse(f, p, c);
                    (e, q, Some(f))
                } else {
                    let (e, q) = match node {
                        Node::Add(a, b) => binary(a, " + ", b, PREC_ADD),
                        Node::Sub(a, b) => binary(a, " - ", b, PREC_ADD),
                        Node::Mul(a, b) => binary(a, " * ", b, PREC_MUL),
                        Node::Div(a, b) => binary(a, " / ", b, PREC_MUL),
                        Node::Recip(a) => {
                            let mut out = match self.lanes {
                                Some(l) => format!("{}::splat(1.0) / ", l.ty()),
                                None => String::from("1.0 / "),
                            };
                            op(&mut out, a, q(a) <= PREC_MUL);
                            (out, PREC_MUL)
                        }
                        Node::Neg(a) => {
                            let mut out = String::from("-");
                            op(
                                &mut out,
                                a,
                                q(a) < PREC_UNARY || text[a.index()].0.starts_with('-'),
                            );
                            (out, PREC_UNARY)
                        }
                        Node::Sqrt(a) => call(&self.lane_fn("sqrt"), a),
                        Node::Sin(a) => call(&self.lane_fn("sin"), a),
                        Node::Cos(a) => call(&self.lane_fn("cos"), a),
                        Node::Select(c, a, b) => {
                            // Lane-wise on a batch; an `if` on a scalar condition otherwise, on pairs
                            // the scalar value named in the scalar part (seeds enter only branches).
                            let lane_wise =
                                matches!(self.lanes, Some(LaneKind::Full | LaneKind::Half));
                            let (s, m, e) = match self.lanes {
                                Some(l) if lane_wise => (format!("{}::select(", l.ty()), ", ", ")"),
                                _ => ("if ".to_string(), " >= 0.0 { ", " } else { "),
                            };
                            let mut out = s;
                            match (self.lanes, self.given.and_then(|m| m.get(&c))) {
                                (Some(LaneKind::Pair), Some(name)) => out.push_str(name),
                                (Some(LaneKind::Pair), None) => {
                                    return Err(GenError::Internal(
                                        "a pair body's select depends on its seeds".into(),
                                    ))
                                }
                                _ => op(&mut out, c, false),
                            }
                            out.push_str(m);
                            op(&mut out, a, false);
                            out.push_str(e);
                            op(&mut out, b, false);
                            if !lane_wise {
                                out.push_str(" }");
                            }
                            (out, 0)
                        }
                        Node::Const(_) | Node::Symbol(_) => unreachable!("handled above"),
                    };
                    (e, q, None)
                }
            };
            if self.fused && matches!(node, Node::Add(..) | Node::Sub(..)) {
                for c in node.children() {
                    products.remove(&c.index());
                }
            }
            let named = self.names.get(&id);
            let bind =
                uses[i] > 1 || named.is_some() || prec == 0 || expr.len() > MAX_INLINE || kept[i];
            if let (true, false, Node::Mul(a, b)) = (self.fused, bind, node) {
                let parts = (text[a.index()].0.clone(), text[b.index()].0.clone());
                products.insert(i, parts);
            }
            for c in node.children() {
                if uses[c.index()] == 1 {
                    text[c.index()] = (String::new(), 0);
                }
            }
            *body.ops.entry(node.kind_name()).or_insert(0) += 1;
            if let Some(f) = fused_as {
                *body.ops.entry(f).or_insert(0) += 1;
            }
            if bind {
                let name = match named {
                    Some(base) => {
                        let k = used_names.entry(base.clone()).or_insert(0);
                        *k += 1;
                        if *k == 1 {
                            base.clone()
                        } else {
                            format!("{base}_{k}")
                        }
                    }
                    None => {
                        counter += 1;
                        format!("{prefix}{counter}")
                    }
                };
                let ty = match self.lanes {
                    Some(l) => l.ty(),
                    None => self.scalar.name(),
                };
                body.lets.push(format!("let {name}: {ty} = {expr};"));
                text[i] = (name, PREC_ATOM);
            } else {
                text[i] = (expr, prec);
            }
            if let (Some(targets), Some(ks)) = (targets, stored_at.get(&id)) {
                for &k in ks {
                    body.lets.push(self.store(&targets[k], &text[i].0));
                    stored[k] = true;
                }
            }
        }
        body.kept = self
            .keep
            .iter()
            .map(|k| text[k.index()].0.clone())
            .collect();
        match targets {
            Some(targets) => {
                // Constants and inputs first: a zero stored last pairs, in a vector store, with a
                // neighbour computed early, which then stays live (spilled) to the end.
                let mut first = Vec::new();
                for (k, o) in outputs.iter().enumerate().filter(|&(k, _)| !stored[k]) {
                    let store = self.store(&targets[k], &text[o.index()].0);
                    if self.skip_zeros && g.constant_value(*o) == Some(0.0) {
                        body.zeros.push(store);
                    } else {
                        first.push(store);
                    }
                }
                body.lets.splice(0..0, first);
            }
            None => {
                for o in outputs {
                    body.outputs.push(text[o.index()].0.clone());
                }
            }
        }
        Ok(body)
    }
}

/// Lexes an expression printed by the scheduler (the skeleton is parsed once, by syn, before
/// formatting).
fn parse_expr(s: &str) -> Result<TokenStream, GenError> {
    s.parse()
        .map_err(|e| GenError::Internal(format!("unlexable expression `{s}`: {e}")))
}

/// Lexes a run of outputs.
fn parse_all(v: &[String]) -> Result<Vec<TokenStream>, GenError> {
    v.iter().map(|s| parse_expr(s)).collect()
}

/// Statement runs printed as text, stood in for in the token skeleton by
/// `__quadcable_splice!(k);` and put back after formatting ([`Splices::apply`]).
#[derive(Default)]
struct Splices(Vec<Vec<String>>);

/// The widest line the splicer aims for (rustfmt's default `max_width`).
const MARGIN: usize = 100;

impl Splices {
    /// Stores `lines` and returns the marker statement that stands for them.
    fn marker(&mut self, lines: Vec<String>) -> TokenStream {
        let k = proc_macro2::Literal::usize_unsuffixed(self.0.len());
        self.0.push(lines);
        quote! { __quadcable_splice!(#k); }
    }

    /// Replaces every marker line of the formatted `source` by its statements, at the marker's
    /// indentation.
    fn apply(&self, source: &str) -> Result<String, GenError> {
        let mut out = String::with_capacity(
            source.len() + self.0.iter().flatten().map(|l| l.len() + 12).sum::<usize>(),
        );
        let mut used = vec![false; self.0.len()];
        for line in source.lines() {
            let trimmed = line.trim_start();
            let index = trimmed
                .strip_prefix("__quadcable_splice!(")
                .and_then(|r| r.strip_suffix(");"))
                .map(|k| k.parse::<usize>());
            match index {
                Some(Ok(k)) if k < self.0.len() && !used[k] => {
                    used[k] = true;
                    let indent = line.len() - trimmed.len();
                    for stmt in &self.0[k] {
                        push_wrapped(&mut out, indent, stmt);
                    }
                }
                Some(_) => {
                    return Err(GenError::Internal(format!("bad splice marker `{trimmed}`")));
                }
                None => {
                    out.push_str(line);
                    out.push('\n');
                }
            }
        }
        if let Some(k) = used.iter().position(|u| !u) {
            return Err(GenError::Internal(format!("splice {k} lost in formatting")));
        }
        Ok(out)
    }
}

/// Byte offsets of the binary operators (` + `, ` - `, ` * `, ` / `) outside any bracket in `e`,
/// with their precedence (1 additive, 2 multiplicative).
fn top_level_ops(e: &str) -> Vec<(usize, u8)> {
    let b = e.as_bytes();
    let mut depth = 0i32;
    let mut ops = Vec::new();
    for i in 0..b.len() {
        match b[i] {
            b'(' | b'[' | b'{' => depth += 1,
            b')' | b']' | b'}' => depth -= 1,
            b'+' | b'-' | b'*' | b'/'
                if depth == 0 && i > 0 && b[i - 1] == b' ' && b.get(i + 1) == Some(&b' ') =>
            {
                ops.push((i, if matches!(b[i], b'+' | b'-') { 1 } else { 2 }));
            }
            _ => {}
        }
    }
    ops
}

/// Appends the statement `stmt` (`head = expr;`) at `indent`, broken before top-level operators
/// of the lowest precedence present when it is wider than [`MARGIN`] (continuation lines indented
/// four more), the way prettyplease breaks binary expressions.
fn push_wrapped(out: &mut String, indent: usize, stmt: &str) {
    if indent + stmt.len() <= MARGIN {
        return push_line(out, indent, &[stmt]);
    }
    match stmt.find(" = ") {
        Some(eq) => {
            let expr = stmt[eq + 3..].strip_suffix(';').unwrap_or(&stmt[eq + 3..]);
            wrap_expr(out, indent, &stmt[..eq + 3], expr, ";");
        }
        _ => push_line(out, indent, &[stmt]),
    }
}

/// Appends the concatenation of `parts` as one line at `indent`.
fn push_line(out: &mut String, indent: usize, parts: &[&str]) {
    out.extend(std::iter::repeat_n(' ', indent));
    for p in parts {
        out.push_str(p);
    }
    out.push('\n');
}

/// Appends `head expr tail`, `expr` broken as [`push_wrapped`] describes; a top-level
/// `if c >= 0.0 { a } else { b }` (the only bracketed form the scheduler prints) becomes a block.
fn wrap_expr(out: &mut String, indent: usize, head: &str, expr: &str, tail: &str) {
    if indent + head.len() + expr.len() + tail.len() <= MARGIN {
        return push_line(out, indent, &[head, expr, tail]);
    }
    if let Some(rest) = expr.strip_prefix("if ") {
        if let (Some(open), Some(mid)) = (rest.find(" { "), rest.find(" } else { ")) {
            let (cond, a) = (&rest[..open], &rest[open + 3..mid]);
            let b = rest[mid + 10..]
                .strip_suffix(" }")
                .unwrap_or(&rest[mid + 10..]);
            push_line(out, indent, &[head, "if ", cond, " {"]);
            wrap_expr(out, indent + 4, "", a, "");
            push_line(out, indent, &["} else {"]);
            wrap_expr(out, indent + 4, "", b, "");
            return push_line(out, indent, &["}", tail]);
        }
    }
    let ops = top_level_ops(expr);
    let Some(low) = ops.iter().map(|&(_, p)| p).min() else {
        return push_line(out, indent, &[head, expr, tail]);
    };
    let mut pieces = Vec::new();
    let mut start = 0;
    for &(at, p) in &ops {
        if p == low {
            pieces.push(&expr[start..at - 1]);
            start = at;
        }
    }
    pieces.push(&expr[start..]);
    // Greedy fill: the first line holds `head` and as many pieces as fit, then the rest.
    let mut line = head.to_string();
    let mut line_indent = indent;
    for (i, piece) in pieces.iter().enumerate() {
        let sep = if i == 0 { "" } else { " " };
        if i > 0 && line_indent + line.len() + 1 + piece.len() > MARGIN {
            push_line(out, line_indent, &[&line]);
            line_indent = indent + 4;
            line = piece.to_string();
        } else {
            line.push_str(sep);
            line.push_str(piece);
        }
    }
    push_line(out, line_indent, &[&line, tail]);
}

/// Chooses the parameter-only nodes that runtime code reads from `Model::k`.
fn hoist(g: &Graph, roots: &[ExprId]) -> Vec<ExprId> {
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

/// Emits the module source for a traced system.
pub fn emit_module(
    t: &Traced,
    scalar: ScalarType,
    baked: Option<&BakedParams>,
    command: &str,
) -> Result<EmittedModule, GenError> {
    let n = t.n;
    let (dim, adim) = crate::system::dims(n);
    let lit = proc_macro2::Literal::usize_unsuffixed;
    let (n_lit, dim_lit, adim_lit) = (lit(n), lit(dim), lit(adim));
    let flat = |m: &[Vec<ExprId>]| m.iter().flatten().copied().collect::<Vec<_>>();
    let functions: Vec<(&str, Vec<ExprId>)> = vec![
        ("forward_dynamics", t.accel.clone()),
        (
            "jacobians",
            [flat(&t.jac_state), flat(&t.jac_input)].concat(),
        ),
        ("linearize", [flat(&t.a), flat(&t.b)].concat()),
        ("control", t.control.clone()),
    ];
    // The f64 Jacobians and linearization compute each link's paired columns on `Pair`s
    // (docs/generator.md).
    let paired = scalar == ScalarType::F64;
    let pair_nodes: Vec<ExprId> = if paired {
        t.jac_pairs
            .iter()
            .flat_map(|p| {
                let lanes = p.seeds.iter().flat_map(|(_, l)| l);
                p.rows.iter().chain(&p.lin_rows).chain(lanes)
            })
            .copied()
            .collect()
    } else {
        Vec::new()
    };
    let all: Vec<ExprId> = functions
        .iter()
        .flat_map(|(_, o)| o.iter().copied())
        .chain(pair_nodes)
        .collect();
    let hoisted_list = hoist(&t.graph, &all);
    let hoisted: HashMap<ExprId, usize> = hoisted_list
        .iter()
        .enumerate()
        .map(|(i, &id)| (id, i))
        .collect();
    let names: HashMap<ExprId, String> = {
        let mut m = HashMap::default();
        for (id, name) in &t.names {
            m.entry(*id).or_insert_with(|| name.clone());
        }
        m
    };
    let sched = Scheduler {
        g: &t.graph,
        scalar,
        hoisted: &hoisted,
        names: &names,
        lanes: None,
        given: None,
        keep: &[],
        skip_zeros: false,
        fused: false,
    };
    let lane_sched = Scheduler {
        lanes: Some(LaneKind::Full),
        ..sched
    };
    let half_sched = Scheduler {
        lanes: Some(LaneKind::Half),
        ..sched
    };
    let ty = format_ident!("{}", scalar.name());
    let nk = proc_macro2::Literal::usize_unsuffixed(hoisted_list.len());
    let nk_count = hoisted_list.len();
    let mut stats = Vec::new();

    // Model::new: validation, then the hoisted parameter-only values.
    let mut splices = Splices::default();
    let pre = sched.schedule(&hoisted_list, false, "c", None, Visit::Trace)?;
    let pre_lets = splices.marker(pre.lets);
    let pre_out = parse_all(&pre.outputs)?;
    let model_items = if baked.is_some() {
        quote! {
            /// The model with its parameters folded into the code at generation time.
            #[derive(Clone, Copy, Debug, PartialEq)]
            pub struct Model {
                k: [Real; #nk],
            }

            impl Model {
                /// The baked model (its parameters were validated by the generator).
                #[allow(clippy::approx_constant, clippy::excessive_precision)]
                pub fn new() -> Model {
                    #pre_lets
                    Model { k: [#(#pre_out),*] }
                }
            }

            impl Default for Model {
                fn default() -> Model {
                    Model::new()
                }
            }
        }
    } else {
        quote! {
            /// Physical parameters of the quadrotor and the cable (SI units).
            #[derive(Clone, Copy, Debug, PartialEq)]
            pub struct Params {
                /// Quadrotor mass `m`.
                pub m: Real,
                /// Quadrotor inertia `J` in the body frame, rows; symmetric positive definite.
                pub j: [[Real; 3]; 3],
                /// Gravity acceleration along `+e3` (down).
                pub g: Real,
                /// Link point masses `m_i`; `m_n` is the payload.
                pub mi: [Real; LINKS],
                /// Link lengths `l_i`.
                pub li: [Real; LINKS],
            }

            /// Why a parameter set was refused by [`Model::new`].
            #[derive(Clone, Copy, Debug, PartialEq, Eq)]
            pub enum ParamsError {
                /// A parameter is NaN or infinite.
                NonFinite,
                /// The quadrotor mass is not positive.
                QuadrotorMass,
                /// The mass of link `i` (0-based) is not positive.
                LinkMass(usize),
                /// The length of link `i` (0-based) is not positive.
                LinkLength(usize),
                /// `J` is not symmetric positive definite.
                Inertia,
            }

            /// Parameter-dependent constants computed once per parameter set.
            #[derive(Clone, Copy, Debug, PartialEq)]
            pub struct Model {
                k: [Real; #nk],
            }

            impl Model {
                /// Validates `p` and precomputes every parameter-only quantity (inverse masses,
                /// the constant diagonal of the tension system, `J^-1`).
                pub fn new(p: &Params) -> Result<Model, ParamsError> {
                    let finite = |v: Real| v.is_finite();
                    let all_finite = finite(p.m)
                        && finite(p.g)
                        && p.j.iter().flatten().all(|&v| finite(v))
                        && p.mi.iter().chain(p.li.iter()).all(|&v| finite(v));
                    if !all_finite {
                        return Err(ParamsError::NonFinite);
                    }
                    if p.m <= 0.0 {
                        return Err(ParamsError::QuadrotorMass);
                    }
                    if let Some(i) = p.mi.iter().position(|&v| v <= 0.0) {
                        return Err(ParamsError::LinkMass(i));
                    }
                    if let Some(i) = p.li.iter().position(|&v| v <= 0.0) {
                        return Err(ParamsError::LinkLength(i));
                    }
                    let j = &p.j;
                    let scale = j[0][0].abs() + j[1][1].abs() + j[2][2].abs();
                    let asym = (j[0][1] - j[1][0]).abs() + (j[0][2] - j[2][0]).abs() + (j[1][2] - j[2][1]).abs();
                    let minor2 = j[0][0] * j[1][1] - j[0][1] * j[1][0];
                    let det = j[0][0] * (j[1][1] * j[2][2] - j[1][2] * j[2][1])
                        - j[0][1] * (j[1][0] * j[2][2] - j[1][2] * j[2][0])
                        + j[0][2] * (j[1][0] * j[2][1] - j[1][1] * j[2][0]);
                    if asym > 1e-6 * scale || j[0][0] <= 0.0 || minor2 <= 0.0 || det <= 0.0 {
                        return Err(ParamsError::Inertia);
                    }
                    Ok(Model::from_valid(p))
                }

                #[allow(clippy::approx_constant, clippy::excessive_precision)]
                fn from_valid(p: &Params) -> Model {
                    #pre_lets
                    Model { k: [#(#pre_out),*] }
                }
            }
        }
    };

    let mut fn_items = Vec::new();
    let linearize_order = column_major(&[(dim, dim), (dim, 4)]);
    let jacobian_order = column_pairs(&[(adim, dim), (adim, 4)]);
    for (name, outputs) in &functions {
        let start = Instant::now();
        let targets = match *name {
            "forward_dynamics" => Some(accel_targets(n)),
            "jacobians" => Some(matrix_targets(&[
                ("out.state", adim, dim),
                ("out.input", adim, 4),
            ])),
            "linearize" => Some(matrix_targets(&[("out.a", dim, dim), ("out.b", dim, 4)])),
            _ => None,
        };
        // The statement order that measured fastest (docs/generator.md). The forward dynamics
        // is latency bound: list-scheduled (n = 5: 40.5 against 42.9 ns depth first; n = 50:
        // 376 against 505 ns). The Jacobians have independent work enough, and list
        // scheduling doubled their instructions (spills); the scalar ones (`f32`) go depth first
        // two columns at a time, neighbours in memory together (`f64` n = 8 before the paired
        // columns: 1.38 against 1.69 us row by row), the paired ones column by column.
        let visit = match *name {
            "jacobians" => Visit::Permuted(&jacobian_order),
            "forward_dynamics" => Visit::Latency(2),
            "control" => Visit::Trace,
            "linearize" => Visit::Permuted(&linearize_order),
            _ => Visit::Outputs,
        };
        // The Jacobians leave their structural zeros to `jacobians` (Model::jacobians_nonzeros).
        let fn_sched = Scheduler {
            skip_zeros: *name == "jacobians",
            ..sched
        };
        let body = match *name {
            "jacobians" if paired => paired_matrix(
                &fn_sched,
                t,
                &PairedMatrix {
                    state: &t.jac_state,
                    input: &t.jac_input,
                    names: ("out.state", "out.input"),
                    rows: |p| &p.rows,
                },
            )?,
            "linearize" if paired => paired_matrix(
                &fn_sched,
                t,
                &PairedMatrix {
                    state: &t.a,
                    input: &t.b,
                    names: ("out.a", "out.b"),
                    rows: |p| &p.lin_rows,
                },
            )?,
            _ => fn_sched.schedule(outputs, true, "t", targets.as_deref(), visit)?,
        };
        let k_binding = body.k_binding();
        let lets = splices.marker(body.lets);
        let item = match *name {
            "forward_dynamics" => {
                quote! {
                    /// Forward dynamics: accelerations and link tensions at state `s` under input `u`
                    /// (O(n) tension formulation, an unrolled tridiagonal solve).
                    #[allow(clippy::approx_constant, clippy::excessive_precision)]
                    pub fn forward_dynamics(&self, s: &State, u: &Input) -> Accel {
                        #k_binding
                        // Each output is stored as soon as it is computed (fewer values held live).
                        let mut out = Accel::ZERO;
                        #lets
                        out
                    }
                }
            }
            "jacobians" => {
                let zeros = splices.marker(body.zeros);
                quote! {
                    /// Jacobians of the forward-dynamics outputs (rows as in [`Accel::to_array`])
                    /// with respect to the state tangent coordinates and the input. Every entry
                    /// of `out` is overwritten.
                    pub fn jacobians(&self, s: &State, u: &Input, out: &mut Jacobians) {
                        // The structural zeros, then the rest.
                        #zeros
                        self.jacobians_nonzeros(s, u, out);
                    }

                    /// [`Model::jacobians`] writing only the structural nonzeros, as sparse
                    /// outputs do: the entries zero at every state (the `dx` and `dv` columns,
                    /// most of the `dOmega` and `dM` ones) are left as they are, so `out` must
                    /// start as [`Jacobians::ZERO`] or hold an earlier result of this module.
                    #[inline(never)]
                    #[allow(clippy::approx_constant, clippy::excessive_precision)]
                    pub fn jacobians_nonzeros(&self, s: &State, u: &Input, out: &mut Jacobians) {
                        #k_binding
                        #lets
                    }
                }
            }
            "control" => {
                let o = &parse_all(&body.outputs)?;
                let mut at = 0;
                let mut next = |k: usize| {
                    let e = &o[at..at + k];
                    at += k;
                    e
                };
                let f = &next(1)[0];
                let m = next(3);
                let status = &next(1)[0];
                let (a, a_dot, a_ddot) = (next(3), next(3), next(3));
                let rc = next(9);
                let (rc0, rc1, rc2) = (&rc[0..3], &rc[3..6], &rc[6..9]);
                let (wc, wc_dot, e_r, e_w) = (next(3), next(3), next(3), next(3));
                quote! {
                    /// The geometric controller of Section IV (signs corrected, link feedback along
                    /// the deflection; docs/paper-notes.md), with `Omega_c` and `Omega_c_dot` exact:
                    /// `A_dot`, `A_ddot` are Lie derivatives along the closed-loop flow.
                    #[allow(clippy::approx_constant, clippy::excessive_precision)]
                    pub fn control(&self, gains: &Gains, target: &Target, s: &State) -> Control {
                        #k_binding
                        #lets
                        let code: Real = #status;
                        Control {
                            f: #f,
                            moment: [#(#m),*],
                            status: if code >= 1.5 {
                                ControlStatus::HeadingDegenerate
                            } else if code >= 0.5 {
                                ControlStatus::ThrustDegenerate
                            } else {
                                ControlStatus::Ok
                            },
                            a: [#(#a),*],
                            a_dot: [#(#a_dot),*],
                            a_ddot: [#(#a_ddot),*],
                            r_c: [[#(#rc0),*], [#(#rc1),*], [#(#rc2),*]],
                            big_omega_c: [#(#wc),*],
                            big_omega_c_dot: [#(#wc_dot),*],
                            e_r: [#(#e_r),*],
                            e_big_omega: [#(#e_w),*],
                        }
                    }
                }
            }
            _ => {
                quote! {
                    /// Linearized state-error dynamics `d(delta)/dt = A delta + B du` in the tangent
                    /// coordinates (see the file header); at the hanging equilibrium this is the
                    /// paper's Proposition 2 extended by the attitude states.
                    #[allow(clippy::approx_constant, clippy::excessive_precision)]
                    pub fn linearize(&self, s: &State, u: &Input, out: &mut Linearization) {
                        #k_binding
                        #lets
                    }
                }
            }
        };
        stats.push(FunctionStats {
            name: name.to_string(),
            ops: body.ops,
            lines: 0,
            micros: start.elapsed().as_micros(),
        });
        fn_items.push(item);
    }

    // The batch entry points: the forward dynamics again, on lanes (structure of arrays): on
    // `Lanes` (every state), on `Half` (half the states, which the default entry point runs twice),
    // and on `Lanes` with fused multiply-adds for the AVX2 and AVX-512 entry points.
    let start = Instant::now();
    // Written through `out` (each output stored where it is computed): returning a struct
    // literal held every output live to the end and copied it from the stack (docs/performance.md).
    let targets = accel_targets(n);
    let full = lane_sched.schedule(&t.accel, true, "t", Some(&targets), Visit::Outputs)?;
    let half = half_sched.schedule(&t.accel, true, "t", Some(&targets), Visit::Outputs)?;
    let fused_sched = Scheduler {
        fused: true,
        ..lane_sched
    };
    let fused = fused_sched.schedule(&t.accel, true, "t", Some(&targets), Visit::Outputs)?;
    let batch_ops = full.ops.clone();
    let fused_fns: Vec<&str>;
    let batch_item = {
        let (full_k, half_k, fused_k) = (full.k_binding(), half.k_binding(), fused.k_binding());
        let full_lets = splices.marker(full.lets);
        let half_lets = splices.marker(half.lets);
        fused_fns = ["mul_add", "mul_sub", "neg_mul_add"]
            .into_iter()
            .filter(|f| fused.ops.contains_key(f))
            .collect();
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
        quote! {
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
        }
    };
    stats.push(FunctionStats {
        name: "forward_dynamics_batch".to_string(),
        ops: batch_ops.clone(),
        lines: 0,
        micros: start.elapsed().as_micros(),
    });
    // One AVX-512 register of lanes (8 f64, 16 f32), two AVX2 registers. Four f64 lanes on AVX2
    // reached only 0.30x the single-state time per state: eight keep two states' independent
    // work beside every operation of the dependency chain (docs/performance.md, batch rows).
    let lane_count = match scalar {
        ScalarType::F64 => 8usize,
        ScalarType::F32 => 16usize,
    };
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
    // Packing and unpacking, unrolled with literal indices (closures over a lane index would
    // keep bounds checks, i.e. panic paths, in the binary).
    let lit = proc_macro2::Literal::usize_unsuffixed;
    let gather = |src: &TokenStream, path: TokenStream| -> TokenStream {
        let lanes: Vec<TokenStream> = (0..lane_count)
            .map(|l| {
                let l = lit(l);
                quote! { #src[#l]#path }
            })
            .collect();
        quote! { Lanes([#(#lanes),*]) }
    };
    let gather3 = |src: &TokenStream, path: TokenStream| -> TokenStream {
        let parts: Vec<TokenStream> = (0..3)
            .map(|k| {
                let k = lit(k);
                gather(src, quote! { #path[#k] })
            })
            .collect();
        quote! { [#(#parts),*] }
    };
    let st = quote!(states);
    let per_link = |field: TokenStream| -> Vec<TokenStream> {
        (0..n)
            .map(|i| {
                let i = lit(i);
                gather3(&st, quote! { .#field[#i] })
            })
            .collect()
    };
    let (px, pv, pw) = (
        gather3(&st, quote!(.x)),
        gather3(&st, quote!(.v)),
        gather3(&st, quote!(.big_omega)),
    );
    let pr: Vec<TokenStream> = (0..3)
        .map(|a| {
            let a = lit(a);
            gather3(&st, quote! { .r[#a] })
        })
        .collect();
    let (pq, po) = (per_link(quote!(q)), per_link(quote!(omega)));
    let inp = quote!(inputs);
    let (pf, pm) = (gather(&inp, quote!(.f)), gather3(&inp, quote!(.moment)));
    let unpack: Vec<TokenStream> = (0..lane_count)
        .map(|l| {
            let l = lit(l);
            let pick = |v: TokenStream| {
                quote! { [#v[0].0[#l], #v[1].0[#l], #v[2].0[#l]] }
            };
            let (xdd, wdot) = (pick(quote!(self.xdd)), pick(quote!(self.big_omega_dot)));
            let od: Vec<TokenStream> = (0..n)
                .map(|i| {
                    let i = lit(i);
                    pick(quote! { self.omega_dot[#i] })
                })
                .collect();
            let qd: Vec<TokenStream> = (0..n)
                .map(|i| {
                    let i = lit(i);
                    pick(quote! { self.qdd[#i] })
                })
                .collect();
            let ten: Vec<TokenStream> = (0..n)
                .map(|i| {
                    let i = lit(i);
                    quote! { self.tension[#i].0[#l] }
                })
                .collect();
            quote! {
                Accel {
                    xdd: #xdd,
                    big_omega_dot: #wdot,
                    omega_dot: [#(#od),*],
                    qdd: [#(#qd),*],
                    tension: [#(#ten),*],
                }
            }
        })
        .collect();
    // The inverse packings (lane `l` of each field), and the batch of `LANES` accelerations.
    let pick3 = |l: &proc_macro2::Literal, v: TokenStream| {
        quote! { [#v[0].0[#l], #v[1].0[#l], #v[2].0[#l]] }
    };
    let to_states: Vec<TokenStream> = (0..lane_count)
        .map(|l| {
            let l = lit(l);
            let (x, v, w) = (
                pick3(&l, quote!(self.x)),
                pick3(&l, quote!(self.v)),
                pick3(&l, quote!(self.big_omega)),
            );
            let r: Vec<TokenStream> = (0..3)
                .map(|a| {
                    let a = lit(a);
                    pick3(&l, quote! { self.r[#a] })
                })
                .collect();
            let link = |field: TokenStream| -> Vec<TokenStream> {
                (0..n)
                    .map(|i| {
                        let i = lit(i);
                        pick3(&l, quote! { self.#field[#i] })
                    })
                    .collect()
            };
            let (q, o) = (link(quote!(q)), link(quote!(omega)));
            quote! {
                State { x: #x, v: #v, r: [#(#r),*], big_omega: #w, q: [#(#q),*], omega: [#(#o),*] }
            }
        })
        .collect();
    let to_inputs: Vec<TokenStream> = (0..lane_count)
        .map(|l| {
            let l = lit(l);
            let m = pick3(&l, quote!(self.moment));
            quote! { Input { f: self.f.0[#l], moment: #m } }
        })
        .collect();
    let acc = quote!(accels);
    let acc_link = |field: TokenStream| -> Vec<TokenStream> {
        (0..n)
            .map(|i| {
                let i = lit(i);
                gather3(&acc, quote! { .#field[#i] })
            })
            .collect()
    };
    let (a_xdd, a_wdot) = (
        gather3(&acc, quote!(.xdd)),
        gather3(&acc, quote!(.big_omega_dot)),
    );
    let (a_od, a_qd) = (acc_link(quote!(omega_dot)), acc_link(quote!(qdd)));
    let a_ten: Vec<TokenStream> = (0..n)
        .map(|i| {
            let i = lit(i);
            gather(&acc, quote! { .tension[#i] })
        })
        .collect();
    let pack_items = quote! {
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
                    big_omega: #pw,
                    q: [#(#pq),*],
                    omega: [#(#po),*],
                }
            }
        }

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

        impl AccelBatch {
            /// All zeros: a buffer for [`BatchModel::forward_dynamics_batch`] to fill in.
            pub const ZERO: AccelBatch = AccelBatch {
                xdd: [Lanes::splat(0.0); 3],
                big_omega_dot: [Lanes::splat(0.0); 3],
                omega_dot: [[Lanes::splat(0.0); 3]; LINKS],
                qdd: [[Lanes::splat(0.0); 3]; LINKS],
                tension: [Lanes::splat(0.0); LINKS],
            };

            /// Packs `LANES` accelerations.
            pub fn from_accels(accels: &[Accel; LANES]) -> AccelBatch {
                AccelBatch {
                    xdd: #a_xdd,
                    big_omega_dot: #a_wdot,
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
    };
    let fused_items = fused_arith(scalar, lane_count, &fused_fns);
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
            pub big_omega: [Lanes; 3],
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
            pub big_omega_dot: [Lanes; 3],
            /// `omega_dot_i`.
            pub omega_dot: [[Lanes; 3]; LINKS],
            /// `q_ddot_i`.
            pub qdd: [[Lanes; 3]; LINKS],
            /// Tensions.
            pub tension: [Lanes; LINKS],
        }

        #pack_items
    };

    let (sqrt_fn, sin_fn, cos_fn) = match scalar {
        ScalarType::F64 => (quote!(libm::sqrt), quote!(libm::sin), quote!(libm::cos)),
        ScalarType::F32 => (quote!(libm::sqrtf), quote!(libm::sinf), quote!(libm::cosf)),
    };
    let uses = |k: &str| stats.iter().any(|s| s.ops.contains_key(k)) || pre.ops.contains_key(k);
    let mut helpers = Vec::new();
    if uses("sqrt") {
        helpers.push(quote! { #[inline(always)] fn sqrt(x: Real) -> Real { #sqrt_fn(x) } });
    }
    if uses("sin") {
        helpers.push(quote! { #[inline(always)] fn sin(x: Real) -> Real { #sin_fn(x) } });
    }
    if uses("cos") {
        helpers.push(quote! { #[inline(always)] fn cos(x: Real) -> Real { #cos_fn(x) } });
    }

    let tokens = quote! {
        /// Number of cable links this module is specialized for.
        pub const LINKS: usize = #n_lit;
        /// Dimension of the state tangent space, `12 + 4 n`.
        pub const STATE_DIM: usize = #dim_lit;
        /// Dimension of the input `(f, M)`.
        pub const INPUT_DIM: usize = 4;
        /// Number of forward-dynamics outputs, `6 + 7 n`.
        pub const ACCEL_DIM: usize = #adim_lit;

        /// The scalar type of this module.
        pub type Real = #ty;

        #(#helpers)*

        #model_items

        /// State: position, velocity, attitude, body rate, link directions and link rates.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct State {
            /// Quadrotor position `x` (inertial, `e3` down).
            pub x: [Real; 3],
            /// Quadrotor velocity `v`.
            pub v: [Real; 3],
            /// Attitude `R` (body to inertial), rows.
            pub r: [[Real; 3]; 3],
            /// Body angular velocity `Omega`.
            pub big_omega: [Real; 3],
            /// Unit link directions `q_i`, from the quadrotor toward the payload.
            pub q: [[Real; 3]; LINKS],
            /// Link angular velocities `omega_i` (inertial), perpendicular to `q_i`.
            pub omega: [[Real; 3]; LINKS],
        }

        /// Control input.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Input {
            /// Total thrust magnitude `f`; the force on the quadrotor is `-f R e3`.
            pub f: Real,
            /// Moment `M` in the body frame.
            pub moment: [Real; 3],
        }

        /// Forward-dynamics outputs.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Accel {
            /// Quadrotor acceleration `x_ddot`.
            pub xdd: [Real; 3],
            /// Body angular acceleration `Omega_dot`, eq. (Wdot).
            pub big_omega_dot: [Real; 3],
            /// Link angular accelerations `omega_dot_i` (perpendicular to `q_i`).
            pub omega_dot: [[Real; 3]; LINKS],
            /// Second derivatives `q_ddot_i`.
            pub qdd: [[Real; 3]; LINKS],
            /// Link tensions `T_i`, positive when the link pulls its ends together.
            pub tension: [Real; LINKS],
        }

        impl Accel {
            /// All zeros (the starting value `Model::forward_dynamics` fills in).
            pub const ZERO: Accel = Accel {
                xdd: [0.0; 3],
                big_omega_dot: [0.0; 3],
                omega_dot: [[0.0; 3]; LINKS],
                qdd: [[0.0; 3]; LINKS],
                tension: [0.0; LINKS],
            };

            /// The outputs as one array: `[xdd, Omega_dot, omega_dot_1..n, qdd_1..n, T_1..n]`,
            /// the row order of [`Jacobians`].
            pub fn to_array(&self) -> [Real; ACCEL_DIM] {
                let mut out = [0.0; ACCEL_DIM];
                let mut it = out.iter_mut();
                let values = self.xdd.iter()
                    .chain(self.big_omega_dot.iter())
                    .chain(self.omega_dot.iter().flatten())
                    .chain(self.qdd.iter().flatten())
                    .chain(self.tension.iter());
                for v in values {
                    if let Some(slot) = it.next() {
                        *slot = *v;
                    }
                }
                out
            }
        }

        /// Jacobians of the outputs: rows as in [`Accel::to_array`]; columns the state tangent
        /// coordinates `[dx, dv, eta, dOmega, xi_1..xi_n, domega_1..domega_n]` and the input `[df, dM]`.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Jacobians {
            /// `d(output) / d(state tangent)`.
            pub state: [[Real; STATE_DIM]; ACCEL_DIM],
            /// `d(output) / d(f, M)`.
            pub input: [[Real; INPUT_DIM]; ACCEL_DIM],
        }

        impl Jacobians {
            /// All zeros: the starting value of a buffer for [`Model::jacobians_nonzeros`], which
            /// writes only the entries that are not zero at every state.
            pub const ZERO: Jacobians = Jacobians {
                state: [[0.0; STATE_DIM]; ACCEL_DIM],
                input: [[0.0; INPUT_DIM]; ACCEL_DIM],
            };
        }

        /// Linearized state-error dynamics `A`, `B` in the tangent coordinates.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Linearization {
            /// `d(delta_dot) / d(delta)`.
            pub a: [[Real; STATE_DIM]; STATE_DIM],
            /// `d(delta_dot) / d(f, M)`.
            pub b: [[Real; INPUT_DIM]; STATE_DIM],
        }

        impl Linearization {
            /// All zeros, a starting value for [`Model::linearize`].
            pub const ZERO: Linearization = Linearization {
                a: [[0.0; STATE_DIM]; STATE_DIM],
                b: [[0.0; INPUT_DIM]; STATE_DIM],
            };
        }

        /// Controller gains, as in the paper's numerical example.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Gains {
            /// Position gain `k_x`.
            pub k_x: Real,
            /// Velocity gain `k_v`.
            pub k_v: Real,
            /// Link direction gains `k_q_i`.
            pub k_q: [Real; LINKS],
            /// Link rate gains `k_omega_i`.
            pub k_omega: [Real; LINKS],
            /// Attitude gain `k_R / eps^2`.
            pub k_r: Real,
            /// Body-rate gain `k_Omega / eps`.
            pub k_big_omega: Real,
        }

        /// The set point of the controller.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Target {
            /// Desired quadrotor position `x_d`.
            pub x_d: [Real; 3],
            /// Desired heading `b1d` (unit; projected onto the plane normal to `b3c`).
            pub b1d: [Real; 3],
        }

        /// Whether the commanded attitude was defined.
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub enum ControlStatus {
            /// Normal operation.
            Ok,
            /// `|A|` below `1e-6 M00 g`: attitude held (`R_c = R`), body rate damped.
            ThrustDegenerate,
            /// `b1d` parallel to `b3c` (`|b3c x b1d| < 1e-6`): attitude held, body rate damped.
            HeadingDegenerate,
        }

        /// Controller outputs and the intermediate values of Section IV.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Control {
            /// Thrust magnitude `f = -A . R e3`, eq. (fi).
            pub f: Real,
            /// Moment `M`, eq. (Mi).
            pub moment: [Real; 3],
            /// Whether the commanded attitude was defined (else a safe fallback is returned).
            pub status: ControlStatus,
            /// Ideal force `A`, eq. (A) with corrected signs.
            pub a: [Real; 3],
            /// `A_dot` along the closed-loop flow.
            pub a_dot: [Real; 3],
            /// `A_ddot` along the closed-loop flow.
            pub a_ddot: [Real; 3],
            /// Commanded attitude `R_c`, rows.
            pub r_c: [[Real; 3]; 3],
            /// Commanded angular velocity `Omega_c = vee(R_c^T R_c_dot)`.
            pub big_omega_c: [Real; 3],
            /// Its time derivative.
            pub big_omega_c_dot: [Real; 3],
            /// Attitude error `e_R`.
            pub e_r: [Real; 3],
            /// Angular velocity error `e_Omega`.
            pub e_big_omega: [Real; 3],
        }

        #lane_items

        #pair_items

        impl Model {
            #(#fn_items)*

            /// The batch form of this model: each precomputed quantity splatted into [`Lanes`]
            /// once here, not at every call.
            pub fn batch(&self) -> BatchModel {
                BatchModel {
                    k: core::array::from_fn(|i| Lanes::splat(self.k[i])),
                }
            }
        }

        /// A [`Model`] for the batch entry points ([`Model::batch`]): its parameter-only
        /// quantities, one [`Lanes`] each.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct BatchModel {
            k: [Lanes; #nk],
        }

        impl BatchModel {
            #batch_item
        }
    };
    let file: syn::File = syn::parse2(tokens)
        .map_err(|e| GenError::Internal(format!("emitted module does not parse: {e}")))?;
    let body = splices.apply(&prettyplease::unparse(&file))?;
    count_lines(&body, &mut stats);
    let source = format!(
        "{}{}",
        header(t, scalar, baked, command, &stats, nk_count),
        body
    );
    Ok(EmittedModule { source, stats })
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

/// Lines of each method in the formatted `impl Model` (from `pub fn name(` to its closing brace).
fn count_lines(source: &str, stats: &mut [FunctionStats]) {
    let lines: Vec<&str> = source.lines().collect();
    for s in stats.iter_mut() {
        // A method whose work is in another counts that one.
        let head = match s.name.as_str() {
            "forward_dynamics_batch" => "    fn forward_dynamics_lanes(".to_string(),
            "jacobians" => "    pub fn jacobians_nonzeros(".to_string(),
            name => format!("    pub fn {name}("),
        };
        let found = lines.iter().position(|l| l.starts_with(head.as_str()));
        if let Some(start) = found {
            let end = lines[start..]
                .iter()
                .position(|l| *l == "    }")
                .map_or(lines.len(), |k| start + k + 1);
            s.lines = end - start;
        }
    }
}

/// The order in which [`Scheduler::schedule`] emits the statements.
#[derive(Clone, Copy)]
enum Visit<'a> {
    /// Trace order: the order in which the model created the nodes.
    Trace,
    /// Depth first from each output in turn ([`post_order`]).
    Outputs,
    /// Depth first from the outputs taken in this order (indices into the outputs).
    Permuted(&'a [usize]),
    /// List-scheduled by latency ([`list_order`]), this many operations per cycle.
    Latency(usize),
}

/// Latency in cycles the list scheduler assumes for `node` (x86-64, Zen/Skylake class).
fn latency(node: Node) -> u32 {
    match node {
        Node::Const(_) | Node::Symbol(_) => 0,
        Node::Neg(_) | Node::Select(..) => 1,
        Node::Add(..) | Node::Sub(..) | Node::Mul(..) => 3,
        Node::Div(..) | Node::Recip(_) => 13,
        Node::Sqrt(_) => 20,
        Node::Sin(_) | Node::Cos(_) => 40,
    }
}

/// The nodes `outputs` need in list-scheduling order: a simulated machine issues up to `width`
/// operations per cycle, each once its operands are done ([`latency`]), the one with the longest
/// path to an output first. Long chains (the tension sweep) start early and independent work fills
/// their latency, so the straight-line order already interleaves what the CPU's scheduling window
/// is too small to find. Leaves (symbols, constants, `k[..]`) come first; they print nothing.
fn list_order(
    g: &Graph,
    outputs: &[ExprId],
    stop: &dyn Fn(ExprId) -> bool,
    width: usize,
) -> Vec<usize> {
    let len = g.len();
    let mut live = vec![false; len];
    for o in outputs {
        live[o.index()] = true;
    }
    // Distinct consumers of each node, and how many distinct operands each node waits for.
    let mut consumers: Vec<Vec<usize>> = vec![Vec::new(); len];
    let mut pending = vec![0usize; len];
    for i in (0..len).rev() {
        if !live[i] || stop(ExprId(i as u32)) {
            continue;
        }
        for c in g.node(ExprId(i as u32)).children() {
            live[c.index()] = true;
            if !consumers[c.index()].contains(&i) {
                consumers[c.index()].push(i);
                pending[i] += 1;
            }
        }
    }
    // Longest latency path from each node to an output, its own latency included (operands have
    // lower indices than their consumers).
    let mut height = vec![0u32; len];
    for i in (0..len).rev().filter(|&i| live[i]) {
        let below = consumers[i].iter().map(|&c| height[c]).max().unwrap_or(0);
        height[i] = latency(g.node(ExprId(i as u32))) + below;
    }
    let mut order = Vec::with_capacity(len);
    let mut done_at = vec![0u32; len];
    // Nodes whose operands are all issued, with the cycle their last operand is done.
    let mut waiting: Vec<(u32, usize)> = Vec::new();
    // Leaves first, at cycle 0; then each cycle the `width` highest ready nodes.
    let mut picked: Vec<usize> = (0..len).filter(|&i| live[i] && pending[i] == 0).collect();
    let mut cycle = 0u32;
    loop {
        for &i in &picked {
            order.push(i);
            done_at[i] = cycle + latency(g.node(ExprId(i as u32)));
            for &c in &consumers[i] {
                pending[c] -= 1;
                if pending[c] == 0 {
                    let operands = g.node(ExprId(c as u32)).children();
                    let at = operands.map(|x| done_at[x.index()]).max().unwrap_or(0);
                    waiting.push((at, c));
                }
            }
        }
        picked.clear();
        let Some(next) = waiting.iter().map(|&(at, _)| at).min() else {
            break;
        };
        cycle = next.max(cycle + 1);
        while picked.len() < width {
            let best = waiting
                .iter()
                .enumerate()
                .filter(|(_, &(at, _))| at <= cycle)
                .max_by_key(|(_, &(_, i))| (height[i], std::cmp::Reverse(i)))
                .map(|(k, _)| k);
            match best {
                Some(k) => picked.push(waiting.swap_remove(k).1),
                None => break,
            }
        }
    }
    order
}

/// The nodes that `outputs` need, each right after the last of its operands, in the depth-first
/// post-order of the outputs (operands left to right): a value is computed just before its first
/// use, not in trace order, which keeps fewer values live (LLVM keeps straight-line source order).
fn post_order(g: &Graph, outputs: &[ExprId], stop: &dyn Fn(ExprId) -> bool) -> Vec<usize> {
    let mut seen = vec![false; g.len()];
    let mut order = Vec::new();
    // (node, children pushed yet)
    let mut stack: Vec<(ExprId, bool)> = Vec::new();
    for &o in outputs {
        stack.push((o, false));
        while let Some((id, expanded)) = stack.pop() {
            if expanded {
                order.push(id.index());
                continue;
            }
            if seen[id.index()] {
                continue;
            }
            seen[id.index()] = true;
            stack.push((id, true));
            if !stop(id) {
                let (mut ops, mut k) = ([ExprId(0); 3], 0);
                for c in g.node(id).children() {
                    ops[k] = c;
                    k += 1;
                }
                for &c in ops[..k].iter().rev() {
                    if !seen[c.index()] {
                        stack.push((c, false));
                    }
                }
            }
        }
    }
    order
}

/// The place expressions of the fields of `Accel` or `AccelBatch` (`out.xdd[0]`, ...), in
/// `Accel::to_array` order.
fn accel_targets(n: usize) -> Vec<String> {
    let mut out = Vec::new();
    for field in ["xdd", "big_omega_dot"] {
        out.extend((0..3).map(|k| format!("out.{field}[{k}]")));
    }
    for field in ["omega_dot", "qdd"] {
        for i in 0..n {
            out.extend((0..3).map(|k| format!("out.{field}[{i}][{k}]")));
        }
    }
    out.extend((0..n).map(|i| format!("out.tension[{i}]")));
    out
}

/// Indices into the row-major entries of consecutive matrix blocks `(rows, cols)`, column by
/// column within each block.
fn column_major(blocks: &[(usize, usize)]) -> Vec<usize> {
    let mut out = Vec::new();
    let mut offset = 0;
    for &(rows, cols) in blocks {
        for c in 0..cols {
            out.extend((0..rows).map(|r| offset + r * cols + c));
        }
        offset += rows * cols;
    }
    out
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

/// A matrix function with paired columns: the state-tangent block (`state`, stored as
/// `{names.0}[r][c]`), the input block (`input`, `{names.1}[r][c]`, scalar), and which rows of
/// each [`PairedColumns`] are its paired columns.
struct PairedMatrix<'a> {
    state: &'a [Vec<ExprId>],
    input: &'a [Vec<ExprId>],
    names: (&'a str, &'a str),
    rows: fn(&PairedColumns) -> &[ExprId],
}

/// A matrix function with the paired columns on `Pair`s: first the scalar part (the other
/// columns, the input block and every scalar value the pairs read), then each pair of columns,
/// its lane symbols packed from the scalar values (`let dq: [Pair; 3] = [Pair::new(..), ..];`).
fn paired_matrix(sched: &Scheduler, t: &Traced, m: &PairedMatrix) -> Result<Body, GenError> {
    let g = &t.graph;
    let (dim, nrows) = (crate::system::dims(t.n).0, m.state.len());
    let mut is_paired = vec![false; dim];
    for p in &t.jac_pairs {
        is_paired[p.column] = true;
        is_paired[p.column + 1] = true;
    }
    let (mut outputs, mut targets) = (Vec::new(), Vec::new());
    let columns = (0..dim)
        .filter(|&c| !is_paired[c])
        .map(|c| (m.state, m.names.0, c));
    for (block, name, c) in columns.chain((0..4).map(|c| (m.input, m.names.1, c))) {
        for (r, row) in block.iter().enumerate() {
            outputs.push(row[c]);
            targets.push(format!("{name}[{r}][{c}]"));
        }
    }
    // Lane nodes depend on a lane symbol; the pair bodies read the scalar nodes at their
    // frontier, and the lanes of the symbols they reach.
    let mut lane = vec![false; g.len()];
    for p in &t.jac_pairs {
        for (s, _) in &p.seeds {
            lane[s.index()] = true;
        }
    }
    for i in 0..g.len() {
        if !lane[i] {
            lane[i] = g.node(ExprId(i as u32)).children().any(|c| lane[c.index()]);
        }
    }
    let mut keep = Vec::new();
    let mut seen = vec![false; g.len()];
    // A scalar value a pair body reads: computed (and named) in the scalar part, once.
    let mut frontier = |e: ExprId| {
        if !seen[e.index()] && !matches!(g.node(e), Node::Const(_)) {
            seen[e.index()] = true;
            keep.push(e);
        }
    };
    let mut reached: Vec<std::collections::HashSet<ExprId>> = Vec::new();
    for p in &t.jac_pairs {
        let mut pair_lanes = std::collections::HashSet::default();
        let mut stack: Vec<ExprId> = (m.rows)(p).to_vec();
        while let Some(e) = stack.pop() {
            if !lane[e.index()] {
                frontier(e);
            } else if pair_lanes.insert(e) {
                stack.extend(g.node(e).children());
            }
        }
        for (_, l) in p.seeds.iter().filter(|(s, _)| pair_lanes.contains(s)) {
            l.iter().for_each(|&e| frontier(e));
        }
        reached.push(pair_lanes);
    }
    let scalar = Scheduler {
        keep: &keep,
        ..*sched
    };
    let mut body = scalar.schedule(&outputs, true, "t", Some(&targets), Visit::Outputs)?;
    let given: HashMap<ExprId, String> = keep.iter().copied().zip(body.kept.drain(..)).collect();
    let pair = Scheduler {
        lanes: Some(LaneKind::Pair),
        given: Some(&given),
        ..*sched
    };
    for (p, reached) in t.jac_pairs.iter().zip(&reached) {
        let targets: Vec<String> = (0..nrows)
            .map(|r| format!("&mut {}[{r}], {}", m.names.0, p.column))
            .collect();
        let rows = pair.schedule((m.rows)(p), true, "v", Some(&targets), Visit::Outputs)?;
        // The lane symbols the rows read (`dq[k]`, `dw[k]`, ...), as arrays of `Pair`s.
        let mut arrays: BTreeMap<&str, (bool, Vec<String>)> = BTreeMap::new();
        for (s, l) in &p.seeds {
            let Node::Symbol(k) = g.node(*s) else {
                return Err(GenError::Internal("a pair seed is not a symbol".into()));
            };
            let name = &g.symbols()[k as usize].name;
            let base = name.split('[').next().unwrap_or(name);
            let lanes = [l[0], l[1]].map(|e| match given.get(&e) {
                Some(v) => Ok(v.clone()),
                None => sched
                    .literal(g.constant_value(e).unwrap_or(f64::NAN))
                    .map(|t| t.0),
            });
            let [a, b] = lanes;
            let array = arrays.entry(base).or_default();
            array.0 |= reached.contains(s);
            array.1.push(format!("Pair::new({}, {})", a?, b?));
        }
        for (base, (used, values)) in arrays {
            if used {
                body.lets.push(format!(
                    "let {base}: [Pair; {}] = [{}];",
                    values.len(),
                    values.join(", ")
                ));
            }
        }
        body.lets.extend(rows.lets);
        body.zeros.extend(rows.zeros);
        for (k, v) in rows.ops {
            *body.ops.entry(k).or_insert(0) += v;
        }
        body.uses_k |= rows.uses_k;
    }
    Ok(body)
}

/// Output indices of row-major blocks `(rows, cols)` two columns at a time, row by row
/// (`(0, c), (0, c + 1), (1, c), ...`): neighbours in memory are computed together.
fn column_pairs(blocks: &[(usize, usize)]) -> Vec<usize> {
    let mut out = Vec::new();
    let mut offset = 0;
    for &(rows, cols) in blocks {
        for c in (0..cols).step_by(2) {
            for r in 0..rows {
                out.extend((c..cols.min(c + 2)).map(|c| offset + r * cols + c));
            }
        }
        offset += rows * cols;
    }
    out
}

/// The place expressions `name[r][c]` of row-major matrix blocks `(name, rows, cols)`, in order.
fn matrix_targets(blocks: &[(&str, usize, usize)]) -> Vec<String> {
    let mut out = Vec::new();
    for &(name, rows, cols) in blocks {
        for r in 0..rows {
            for c in 0..cols {
                out.push(format!("{name}[{r}][{c}]"));
            }
        }
    }
    out
}

fn header(
    t: &Traced,
    scalar: ScalarType,
    baked: Option<&BakedParams>,
    command: &str,
    stats: &[FunctionStats],
    nk: usize,
) -> String {
    let n = t.n;
    let mut h = String::new();
    let _ = writeln!(
        h,
        "// @generated by `{command}` (quadcable-codegen). Do not edit by hand."
    );
    let _ = writeln!(h, "// Regenerate with the same command; `cargo xtask gen --check` fails when this file is stale.");
    let _ = writeln!(h, "//");
    let _ = writeln!(
        h,
        "// Quadrotor with a payload on a cable of {n} rigid link(s) (Goodarzi, Lee, Lee), scalar {}.",
        scalar.name()
    );
    let _ = writeln!(h, "// Conventions: e3 points down (gravity +g e3), thrust -f R e3, R body-to-inertial, Omega in");
    let _ = writeln!(h, "// the body frame, q_i from the quadrotor toward the payload, omega_i inertial with q_i . omega_i = 0.");
    let _ = writeln!(h, "// Forward dynamics: the O(n) tension formulation (Newton on each point mass, rod constraints give a");
    let _ = writeln!(
        h,
        "// symmetric tridiagonal system in the tensions, solved by an unrolled twisted factorization from both ends)."
    );
    let _ = writeln!(h, "//");
    let _ = writeln!(
        h,
        "// Tangent coordinates (Jacobian columns, rows of A), dimension 12 + 4n = {}:",
        12 + 4 * n
    );
    let _ = writeln!(
        h,
        "//   [dx(3), dv(3), eta(3), dOmega(3), xi_1..xi_n (2 each), domega_1..domega_n (2 each)],"
    );
    let _ = writeln!(h, "//   x + dx, v + dv, R exp(hat(eta)), Omega + dOmega, and per link with b = (b1, b2) the basis below,");
    let _ = writeln!(
        h,
        "//   xi = b1 xi[0] + b2 xi[1], w = b1 domega[0] + b2 domega[1]:"
    );
    let _ = writeln!(h, "//   (q_i, omega_i) -> (exp(hat(xi)) q_i, exp(hat(xi)) (omega_i + w)), which keeps q_i . omega_i = 0.");
    let _ = writeln!(h, "//   Basis of the plane perpendicular to q (b1 x b2 = q): for q3 >= 0 the minimal rotation from e3,");
    let _ = writeln!(h, "//   b1 = (1 - q1^2/(1+q3), -q1 q2/(1+q3), -q1), b2 = (-q1 q2/(1+q3), 1 - q2^2/(1+q3), -q2) ([e1, e2] at e3);");
    let _ = writeln!(h, "//   for q3 < 0, b1 = (1 - q1^2/(1-q3), -q1 q2/(1-q3), q1), b2 = (q1 q2/(1-q3), q2^2/(1-q3) - 1, -q2).");
    let _ = writeln!(h, "//   Input coordinates: [df, dM(3)].");
    let _ = writeln!(h, "// Output rows: [xdd(3), Omega_dot(3), omega_dot_1..n (3 each), qdd_1..n (3 each), T_1..n].");
    let _ = writeln!(h, "//");
    match baked {
        Some(b) => {
            let _ = writeln!(
                h,
                "// Parameters baked in: m = {:?}, g = {:?}, J = {:?},",
                b.m, b.g, b.j
            );
            let _ = writeln!(h, "//   m_i = {:?},", b.mi);
            let _ = writeln!(h, "//   l_i = {:?}.", b.li);
        }
        None => {
            let _ = writeln!(h, "// Parameters at run time: `Model::new(&Params)` validates them and precomputes {nk} constants.");
        }
    }
    let _ = writeln!(h, "// Operation counts per call:");
    if scalar == ScalarType::F64 {
        let _ = writeln!(
            h,
            "//   (jacobians: an operation on a `Pair`, two columns at once, counts once)"
        );
    }
    for s in stats {
        let _ = writeln!(h, "//   {}: {} ({} ops)", s.name, s.summary(), s.total());
    }
    h.push('\n');
    h
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expr::SymbolKind;

    fn squeeze(s: &str) -> String {
        s.split_whitespace().collect::<Vec<_>>().join(" ")
    }

    /// The list order has every needed node once, each after its operands, and starts the long
    /// chain (a division and what depends on it) before independent short work.
    #[test]
    fn list_order_is_topological_and_starts_the_critical_path() {
        let mut g = Graph::new();
        let (a, b) = (
            g.symbol("a", SymbolKind::Runtime),
            g.symbol("b", SymbolKind::Runtime),
        );
        // Short work created first: (a + b) * a.
        let sum = g.intern(Node::Add(a, b));
        let short = g.intern(Node::Mul(sum, a));
        // The long chain: (1 / b) * b - a.
        let recip = g.intern(Node::Recip(b));
        let prod = g.intern(Node::Mul(recip, b));
        let long = g.intern(Node::Sub(prod, a));
        let unused = g.intern(Node::Mul(a, a));
        let is_leaf = |id: ExprId| matches!(g.node(id), Node::Symbol(_) | Node::Const(_));
        let order = list_order(&g, &[short, long], &is_leaf, 1);
        let pos = |id: ExprId| order.iter().position(|&i| i == id.index());
        assert_eq!(order.len(), 7, "{order:?}");
        assert!(pos(unused).is_none());
        for &i in &order {
            for c in g.node(ExprId(i as u32)).children() {
                assert!(pos(c) < pos(ExprId(i as u32)), "{order:?}");
            }
        }
        assert!(pos(recip) < pos(sum), "the division first: {order:?}");
    }

    /// Wrapping changes only whitespace, keeps to the margin where an operator allows it, and
    /// breaks before operators of the lowest precedence.
    #[test]
    fn wrapping_keeps_the_statement_and_the_margin() {
        let long_sum = format!(
            "let t1: f64 = {};",
            (0..12)
                .map(|i| format!("s.q[{i}][0] * k[{i}]"))
                .collect::<Vec<_>>()
                .join(" + ")
        );
        let product = format!(
            "out.a[3][4] = t7 * ({}) * t9;",
            "a + b ".repeat(30).trim_end()
        );
        let select = format!(
            "let t2: f64 = if s.q[2][2] >= 0.0 {{ {} }} else {{ 1.0 - t5 }};",
            "t3 * t4 - ".repeat(12) + "t6"
        );
        for stmt in [
            long_sum.as_str(),
            &product,
            &select,
            "let t3: f64 = t1 * t2;",
        ] {
            let mut out = String::new();
            push_wrapped(&mut out, 8, stmt);
            assert_eq!(squeeze(&out), squeeze(stmt), "{out}");
            if stmt != product {
                assert!(out.lines().all(|l| l.len() <= MARGIN), "{out}");
            }
            assert!(out.lines().all(|l| l.starts_with("        ")), "{out}");
        }
        let mut out = String::new();
        push_wrapped(&mut out, 8, &long_sum);
        assert!(out
            .lines()
            .skip(1)
            .all(|l| l.trim_start().starts_with("+ ")));
        let mut out = String::new();
        push_wrapped(&mut out, 8, &select);
        assert!(out.lines().any(|l| l.trim() == "} else {"), "{out}");
    }

    #[test]
    fn top_level_operators_skip_brackets_and_unary_minus() {
        let ops = top_level_ops("-a * (b + c) - f(d - e) / -g[1 + 2]");
        assert_eq!(ops, vec![(3, 2), (13, 1), (24, 2)]);
    }

    /// Every marker comes back exactly once, at the marker's indentation.
    #[test]
    fn splices_return_at_their_markers() {
        let mut sp = Splices::default();
        let a = sp.marker(vec!["let a: f64 = 1.0;".into()]);
        let b = sp.marker(vec!["let b: f64 = a;".into(), "out.x = b;".into()]);
        let file: syn::File = syn::parse2(quote! { fn f() { #a if true { #b } } }).unwrap();
        let text = sp.apply(&prettyplease::unparse(&file)).unwrap();
        assert!(text.contains("\n    let a: f64 = 1.0;\n"), "{text}");
        assert!(
            text.contains("\n        let b: f64 = a;\n        out.x = b;\n"),
            "{text}"
        );
        assert!(!text.contains("__quadcable_splice"));
        let mut lost = Splices::default();
        let _ = lost.marker(vec!["x;".into()]);
        assert!(lost.apply("fn f() {}\n").is_err());
    }
}
