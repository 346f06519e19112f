//! Statement orders: the list scheduler of the forward dynamics, the depth-first post-order of the
//! other bodies, and the output orders (column by column, two columns at a time) they start from.

use crate::expr::{ExprId, Graph, Node};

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
pub(super) fn list_order(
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
pub(super) fn post_order(
    g: &Graph,
    outputs: &[ExprId],
    stop: &dyn Fn(ExprId) -> bool,
) -> Vec<usize> {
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

/// Indices into the row-major entries of consecutive matrix blocks `(rows, cols)`, column by
/// column within each block.
pub(super) fn column_major(blocks: &[(usize, usize)]) -> Vec<usize> {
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

/// Output indices of row-major blocks `(rows, cols)` two columns at a time, row by row
/// (`(0, c), (0, c + 1), (1, c), ...`): neighbours in memory are computed together.
pub(super) fn column_pairs(blocks: &[(usize, usize)]) -> Vec<usize> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expr::SymbolKind;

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
}
