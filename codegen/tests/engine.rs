//! Unit tests of the expression engine: folding, hash-consing, differentiation, emission.

use proptest::prelude::*;
use quadcable_codegen::expr::{with_graph, Graph, Node, Sym, SymbolKind};
use quadcable_codegen::{generate, Options, Scalar};

fn sym(name: &str) -> Sym {
    Sym::symbol(name, SymbolKind::Runtime)
}

#[test]
fn identical_subexpressions_exist_once() {
    let ((a, b), g) = with_graph(Graph::new(), || {
        let (x, y) = (sym("x"), sym("y"));
        (x * y + x, y * x + x)
    });
    assert_eq!(
        a, b,
        "commutative operands are canonicalised and hash-consed"
    );
    // x, y, x*y, x*y + x
    assert_eq!(g.len(), 4);
}

#[test]
fn algebraic_identities_fold() {
    let (ids, g) = with_graph(Graph::new(), || {
        let x = sym("x");
        let zero = Sym::from_f64(0.0);
        let one = Sym::from_f64(1.0);
        vec![
            (x * zero).id(),
            (x * one).id(),
            (x + zero).id(),
            (-(-x)).id(),
            (x - x).id(),
            (Sym::from_f64(2.0) * Sym::from_f64(3.5)).id(),
            (x / x).id(),
            x.recip().recip().id(),
            x.id(),
        ]
    });
    let x = ids[8];
    assert_eq!(g.constant_value(ids[0]), Some(0.0));
    assert_eq!(ids[1], x);
    assert_eq!(ids[2], x);
    assert_eq!(ids[3], x);
    assert_eq!(g.constant_value(ids[4]), Some(0.0));
    assert_eq!(g.constant_value(ids[5]), Some(7.0));
    assert_eq!(g.constant_value(ids[6]), Some(1.0));
    assert_eq!(ids[7], x);
}

#[test]
fn dead_code_is_not_reachable() {
    let ((live, dead), g) = with_graph(Graph::new(), || {
        let (x, y) = (sym("x"), sym("y"));
        let dead = x * y * y;
        (x + y, dead)
    });
    let reach = g.reachable(&[live.id()]);
    assert!(reach[live.id().index()]);
    assert!(!reach[dead.id().index()]);
}

/// Every operation's symbolic derivative matches a central difference of its evaluation.
fn check_derivative(f: fn(Sym, Sym) -> Sym, x0: f64, y0: f64) {
    let ((out, dx, dy, xs, ys), mut g) = with_graph(Graph::new(), || {
        let (x, y) = (sym("x"), sym("y"));
        let out = f(x, y);
        (out.id(), x.id(), y.id(), x.id(), y.id())
    });
    let _ = (xs, ys);
    let ddx = g.derivative(&[out], dx)[0];
    let ddy = g.derivative(&[out], dy)[0];
    let eval = |g: &Graph, id, x: f64, y: f64| g.eval(&[id], &[x, y])[0];
    for (d, sx, sy) in [(ddx, 1.0, 0.0), (ddy, 0.0, 1.0)] {
        let h = 1e-6;
        let fd = (eval(&g, out, x0 + sx * h, y0 + sy * h)
            - eval(&g, out, x0 - sx * h, y0 - sy * h))
            / (2.0 * h);
        let an = eval(&g, d, x0, y0);
        assert!(
            (an - fd).abs() <= 1e-6 * (1.0 + an.abs()),
            "derivative {an} vs finite difference {fd} at ({x0}, {y0})"
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn derivatives_match_finite_differences(x in 0.2f64..3.0, y in 0.2f64..3.0) {
        check_derivative(|x, y| x + y, x, y);
        check_derivative(|x, y| x - y, x, y);
        check_derivative(|x, y| x * y, x, y);
        check_derivative(|x, y| x / y, x, y);
        check_derivative(|x, y| -(x * y), x, y);
        check_derivative(|x, y| (x * y).recip(), x, y);
        check_derivative(|x, y| (x * x + y).sqrt(), x, y);
        check_derivative(|x, y| (x * y).sin(), x, y);
        check_derivative(|x, y| (x - y).cos(), x, y);
        if (x - y).abs() > 1e-3 {
            check_derivative(|x, y| Sym::select(x - y, x * x, y * y * y), x, y);
        }
        check_derivative(|x, y| ((x + y) * (x + y) / (x * y + 1.0.into_sym())).sqrt(), x, y);
    }

    /// Folding never changes a value: evaluating a folded graph equals evaluating with f64.
    #[test]
    fn folding_preserves_values(a in -3.0f64..3.0, b in -3.0f64..3.0) {
        let f = |x: f64, y: f64| (x * 1.0 + 0.0) - (-(-y)) * (x - x + 2.0) + x / (y * y + 1.0);
        let (out, g) = with_graph(Graph::new(), || {
            let (x, y) = (sym("x"), sym("y"));
            let one = Sym::from_f64(1.0);
            let zero = Sym::from_f64(0.0);
            let two = Sym::from_f64(2.0);
            ((x * one + zero) - (-(-y)) * (x - x + two) + x / (y * y + one)).id()
        });
        let v = g.eval(&[out], &[a, b])[0];
        prop_assert!((v - f(a, b)).abs() <= 1e-14 * (1.0 + v.abs()));
    }
}

trait IntoSym {
    fn into_sym(self) -> Sym;
}
impl IntoSym for f64 {
    fn into_sym(self) -> Sym {
        Sym::from_f64(self)
    }
}

#[test]
fn select_node_is_kept_for_symbolic_condition() {
    let (id, g) = with_graph(Graph::new(), || {
        Sym::select(sym("c"), sym("a"), sym("b")).id()
    });
    assert!(matches!(g.node(id), Node::Select(..)));
}

#[test]
fn emission_is_deterministic() {
    let a = generate(&Options::new(3)).expect("generates");
    let b = generate(&Options::new(3)).expect("generates");
    assert_eq!(a.source, b.source);
}

#[test]
fn link_count_out_of_range_is_an_error() {
    assert!(generate(&Options::new(0)).is_err());
    assert!(generate(&Options::new(65)).is_err());
}

#[test]
fn operation_counts_are_reported_per_kind() {
    let m = generate(&Options::new(2)).expect("generates");
    let fd = &m.stats[0];
    assert_eq!(fd.name, "forward_dynamics");
    // One reciprocal per pivot of the tension sweep but the first, whose pivot depends on the
    // parameters only and is precomputed; nothing else divides at run time.
    assert_eq!(fd.ops.get("div"), Some(&1));
    assert!(fd.total() > 50);
}
