//! The matrix functions with paired columns (the `f64` Jacobians and linearization): a scalar
//! part, then one block per pair of columns on `Pair`s (docs/generator.md).

use std::collections::BTreeMap;

use rustc_hash::FxHashMap as HashMap;

use super::schedule::{Body, LaneKind, Scheduler, Visit};
use crate::expr::{ExprId, Graph, Node};
use crate::system::{PairedColumns, Traced};
use crate::GenError;

/// A matrix function with paired columns: the state-tangent block (`state`, stored as
/// `{names.0}[r][c]`), the input block (`input`, `{names.1}[r][c]`, scalar), and which rows of
/// each [`PairedColumns`] are its paired columns.
pub(super) struct PairedMatrix<'a> {
    pub state: &'a [Vec<ExprId>],
    pub input: &'a [Vec<ExprId>],
    pub names: (&'a str, &'a str),
    pub rows: fn(&PairedColumns) -> &[ExprId],
}

/// A matrix function with the paired columns on `Pair`s: first the scalar part (the other
/// columns, the input block and every scalar value the pairs read), then each pair of columns,
/// its lane symbols packed from the scalar values (`let dq: [Pair; 3] = [Pair::new(..), ..];`).
pub(super) fn paired_matrix(
    sched: &Scheduler,
    t: &Traced,
    m: &PairedMatrix,
) -> Result<Body, GenError> {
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
        sparse: true,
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

/// A directional derivative split in two bodies: the values it reads (`primal`, scheduled once,
/// each value the derivative reads kept under a name) and the derivative along the direction
/// symbols (`tangent`: `rows` stored into `col[r]`, the primal values read by name and the
/// direction as `d[k]`), run once per column of a directional Jacobian.
pub(super) fn split_directional(
    sched: &Scheduler,
    g: &Graph,
    rows: &[ExprId],
    direction: &[ExprId],
) -> Result<(Body, Body), GenError> {
    let end = rows.iter().map(|r| r.index() + 1).max().unwrap_or(0);
    let mut lane = vec![false; end];
    for d in direction.iter().filter(|d| d.index() < end) {
        lane[d.index()] = true;
    }
    for i in 0..end {
        if !lane[i] {
            lane[i] = g.node(ExprId(i as u32)).children().any(|c| lane[c.index()]);
        }
    }
    let mut keep = Vec::new();
    let mut seen = vec![false; end];
    let mut stack: Vec<ExprId> = rows.to_vec();
    while let Some(e) = stack.pop() {
        if std::mem::replace(&mut seen[e.index()], true) {
            continue;
        }
        if lane[e.index()] {
            stack.extend(g.node(e).children());
        } else if !matches!(g.node(e), Node::Const(_)) {
            keep.push(e);
        }
    }
    keep.sort_unstable();
    let primal_sched = Scheduler {
        keep: &keep,
        ..*sched
    };
    let mut primal = primal_sched.schedule(&[], true, "t", Some(&[]), Visit::Outputs)?;
    let given: HashMap<ExprId, String> = keep.iter().copied().zip(primal.kept.drain(..)).collect();
    let tangent_sched = Scheduler {
        given: Some(&given),
        lanes: None,
        keep: &[],
        ..*sched
    };
    let targets: Vec<String> = (0..rows.len()).map(|r| format!("col[{r}]")).collect();
    let tangent = tangent_sched.schedule(rows, true, "v", Some(&targets), Visit::Outputs)?;
    Ok((primal, tangent))
}
