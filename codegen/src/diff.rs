//! Symbolic differentiation: forward mode (Jacobian-vector products) on the graph.
//!
//! A tangent direction is given as seeds: for each symbol, the expression of its derivative
//! along the direction. This is what tangent-space Jacobians need: on `SO(3)` the seed of `R` along
//! `eta_k` is `R hat(e_k)`, an expression, not a unit vector.

use crate::expr::{ExprId, Graph, Node};

impl Graph {
    /// Directional derivatives of `outputs` along the direction that moves each seeded symbol
    /// with the velocity given by its seed expression (unseeded symbols stay fixed).
    pub fn jvp(&mut self, outputs: &[ExprId], seeds: &[(ExprId, ExprId)]) -> Vec<ExprId> {
        self.jvp_with(outputs, seeds, &[])
    }

    /// [`Graph::jvp`] where the derivatives of some intermediate nodes are already known
    /// (`known`: node, its derivative along the direction): those are used as given and their
    /// own inputs are not differentiated through them. This is how a linear solve is
    /// differentiated implicitly (`dT = K^-1 (dr - dK T)`) instead of through its elimination.
    pub fn jvp_with(
        &mut self,
        outputs: &[ExprId],
        seeds: &[(ExprId, ExprId)],
        known: &[(ExprId, ExprId)],
    ) -> Vec<ExprId> {
        let zero = self.constant(0.0);
        let Some(start) = seeds.iter().chain(known).map(|(s, _)| s.index()).min() else {
            return vec![zero; outputs.len()];
        };
        let end = outputs.iter().map(|o| o.index() + 1).max().unwrap_or(0);
        if end <= start {
            return vec![zero; outputs.len()];
        }
        let mut is_known = vec![false; end - start];
        for &(k, _) in known {
            if k.index() < end {
                is_known[k.index() - start] = true;
            }
        }
        // Reachable from the outputs without passing through a known node.
        let mut live = vec![false; end];
        for o in outputs {
            live[o.index()] = true;
        }
        for i in (start..end).rev() {
            if live[i] && !is_known[i - start] {
                for c in self.node(ExprId(i as u32)).children() {
                    live[c.index()] = true;
                }
            }
        }
        // d[i - start]: derivative of node i, for start <= i < end.
        let mut d: Vec<ExprId> = vec![zero; end - start];
        for &(s, seed) in seeds {
            debug_assert!(
                matches!(self.node(s), Node::Symbol(_)),
                "seeds are for symbols"
            );
            if s.index() < end {
                d[s.index() - start] = seed;
            }
        }
        for &(k, dk) in known {
            if k.index() < end {
                d[k.index() - start] = dk;
            }
        }
        let get = |d: &[ExprId], e: ExprId| {
            if e.index() < start {
                zero
            } else {
                d[e.index() - start]
            }
        };
        for i in start..end {
            if !live[i] || is_known[i - start] {
                continue;
            }
            let node = self.node(ExprId(i as u32));
            let this = ExprId(i as u32);
            let di = match node {
                Node::Const(_) | Node::Symbol(_) => continue,
                Node::Add(a, b) => {
                    let (da, db) = (get(&d, a), get(&d, b));
                    self.intern(Node::Add(da, db))
                }
                Node::Sub(a, b) => {
                    let (da, db) = (get(&d, a), get(&d, b));
                    self.intern(Node::Sub(da, db))
                }
                Node::Mul(a, b) => {
                    let (da, db) = (get(&d, a), get(&d, b));
                    let t1 = self.intern(Node::Mul(da, b));
                    let t2 = self.intern(Node::Mul(a, db));
                    self.intern(Node::Add(t1, t2))
                }
                Node::Div(a, b) => {
                    // d(a/b) = (da - (a/b) db) / b
                    let (da, db) = (get(&d, a), get(&d, b));
                    let t = self.intern(Node::Mul(this, db));
                    let num = self.intern(Node::Sub(da, t));
                    self.intern(Node::Div(num, b))
                }
                Node::Neg(a) => {
                    let da = get(&d, a);
                    self.intern(Node::Neg(da))
                }
                Node::Recip(a) => {
                    // d(1/a) = -(1/a)^2 da, sharing the reciprocal
                    let da = get(&d, a);
                    let r2 = self.intern(Node::Mul(this, this));
                    let t = self.intern(Node::Mul(r2, da));
                    self.intern(Node::Neg(t))
                }
                Node::Sqrt(a) => {
                    // d sqrt(a) = da / (2 sqrt(a))
                    let da = get(&d, a);
                    let r = self.intern(Node::Recip(this));
                    let half = self.constant(0.5);
                    let hr = self.intern(Node::Mul(half, r));
                    self.intern(Node::Mul(hr, da))
                }
                Node::Sin(a) => {
                    let da = get(&d, a);
                    let c = self.intern(Node::Cos(a));
                    self.intern(Node::Mul(c, da))
                }
                Node::Cos(a) => {
                    let da = get(&d, a);
                    let s = self.intern(Node::Sin(a));
                    let t = self.intern(Node::Mul(s, da));
                    self.intern(Node::Neg(t))
                }
                Node::Select(c, a, b) => {
                    let (da, db) = (get(&d, a), get(&d, b));
                    self.intern(Node::Select(c, da, db))
                }
            };
            d[i - start] = di;
        }
        outputs.iter().map(|&o| get(&d, o)).collect()
    }

    /// Partial derivatives of `outputs` with respect to one symbol.
    pub fn derivative(&mut self, outputs: &[ExprId], symbol: ExprId) -> Vec<ExprId> {
        let one = self.constant(1.0);
        self.jvp(outputs, &[(symbol, one)])
    }
}
