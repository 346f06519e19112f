//! The build budget: how large an emitted module may be for rustc to build it within about 5
//! minutes and 4 GB on a 2-core machine (release profile), measured per function body
//! (docs/generator.md, "Large n"). [`crate::generate`] refuses a request over it with
//! [`crate::GenError::OverBudget`], naming each function (or sum of bodies) that is too large,
//! before any code is written, so every module it returns builds.

use crate::emit::FunctionStats;
use crate::ScalarType;

/// Most lines of formatted code in one scalar function body: rustc's time grows faster than the
/// size of one function (LLVM works on a function at a time).
pub const MAX_SCALAR_LINES: usize = 22_000;

/// Most lines in one body on `Pair`s (the `f64` Jacobians and linearization): about four times
/// the memory of a scalar line.
pub const MAX_PAIR_LINES: usize = 16_500;

/// Most lines in all the bodies on `Pair`s of one module: a module is one codegen unit, its IR
/// held whole while each function is optimized, and the two matrix bodies on pairs of the
/// `n = 18` module (28,661 lines) took 3.8 GB together.
pub const MAX_PAIR_LINES_TOTAL: usize = 29_000;

/// Most lines of formatted code in all the bodies of one module together, times its number of
/// links: rustc took about 0.14 ms per line and link (n = 8: 22 s, n = 16: 110 s, n = 18:
/// 200 s, n = 64: 300 s for 32,688 lines), so this is about 5 minutes.
pub const MAX_MODULE_LINK_LINES: usize = 2_100_000;

/// The most lines of all the bodies of a module of `n` links ([`MAX_MODULE_LINK_LINES`]` / n`).
pub fn module_limit(n: usize) -> usize {
    MAX_MODULE_LINK_LINES / n.max(1)
}

/// Most links at which an `f64` module emits `jacobians` unrolled (paired columns, with
/// `jacobians_nonzeros`) by default: at 21 its body passes [`MAX_PAIR_LINES`]. Above, it is
/// rolled: the forward dynamics once, then a loop over the columns, each one derivative along
/// its unit direction ([`crate::spec::Delivery::Directional`]), code that grows as `n`.
pub const UNROLLED_JACOBIANS_MAX_LINKS: usize = 20;

/// Most links at which an `f64` module emits `linearize` unrolled (paired columns) by default:
/// at 19 its body passes [`MAX_PAIR_LINES`]. Above, it is rolled as `jacobians` is: the forward
/// dynamics once, then one column of `[A B]` per unit direction.
pub const UNROLLED_LINEARIZE_MAX_LINKS: usize = 18;

/// Most links at which an `f32` module emits both matrix functions unrolled: its bodies are
/// scalar (no pairs), and at 17 links each passes [`MAX_SCALAR_LINES`].
pub const UNROLLED_F32_MATRICES_MAX_LINKS: usize = 16;

/// Most links at which a module emits the flat map unrolled (straight-line jets, `f64` and
/// `f32`): at 23 its body passes [`MAX_SCALAR_LINES`] (its operations grow as `n^3`). Above, it
/// is rolled: the runtime's loops over links and jet orders (`runtime/flat_jets.rs`), the same
/// operations in the same order ([`crate::spec::Order::JetLoops`]).
pub const UNROLLED_FLAT_MAP_MAX_LINKS: usize = 22;

/// Most links at which a module emits `step` and `step_jacobian` unrolled (straight-line
/// stages, `f64` and `f32`): at 34 links `step_jacobian` passes [`MAX_SCALAR_LINES`]. Above,
/// both are rolled: the runtime's RKMK4 over links (`runtime/rkmk.rs`), calling the module's
/// forward dynamics (the step) or their derivative along one direction per column (its
/// Jacobian, [`crate::spec::Order::StageLoops`]).
pub const UNROLLED_STEP_MAX_LINKS: usize = 33;

/// How the functions with a rolled form (`jacobians`, `linearize`, `flat_map`, `step`,
/// `step_jacobian`) are emitted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Rolling {
    /// Unrolled up to their thresholds ([`UNROLLED_JACOBIANS_MAX_LINKS`],
    /// [`UNROLLED_LINEARIZE_MAX_LINKS`], [`UNROLLED_F32_MATRICES_MAX_LINKS`],
    /// [`UNROLLED_FLAT_MAP_MAX_LINKS`], [`UNROLLED_STEP_MAX_LINKS`]), rolled above.
    #[default]
    Auto,
    /// Rolled at every `n` (to compare the two forms where both build).
    Always,
    /// Unrolled at every `n` (over the budget past 18 links).
    Never,
}

impl Rolling {
    /// Whether `jacobians` is rolled at `n` links in `scalar`.
    pub fn rolls_jacobians(self, n: usize, scalar: ScalarType) -> bool {
        self.rolls_above(n, scalar, UNROLLED_JACOBIANS_MAX_LINKS)
    }

    /// Whether `linearize` is rolled at `n` links in `scalar`.
    pub fn rolls_linearize(self, n: usize, scalar: ScalarType) -> bool {
        self.rolls_above(n, scalar, UNROLLED_LINEARIZE_MAX_LINKS)
    }

    /// Whether `flat_map` is rolled at `n` links (either scalar type).
    pub fn rolls_flat_map(self, n: usize) -> bool {
        match self {
            Rolling::Auto => n > UNROLLED_FLAT_MAP_MAX_LINKS,
            Rolling::Always => true,
            Rolling::Never => false,
        }
    }

    /// Whether `step` and `step_jacobian` are rolled at `n` links (either scalar type).
    pub fn rolls_step(self, n: usize) -> bool {
        match self {
            Rolling::Auto => n > UNROLLED_STEP_MAX_LINKS,
            Rolling::Always => true,
            Rolling::Never => false,
        }
    }

    fn rolls_above(self, n: usize, scalar: ScalarType, f64_max: usize) -> bool {
        let max = match scalar {
            ScalarType::F64 => f64_max,
            ScalarType::F32 => UNROLLED_F32_MATRICES_MAX_LINKS,
        };
        match self {
            Rolling::Auto => n > max,
            Rolling::Always => true,
            Rolling::Never => false,
        }
    }

    /// The functions rolled at `n` links in `scalar`.
    pub(crate) fn at(self, n: usize, scalar: ScalarType) -> Rolled {
        Rolled {
            jacobians: self.rolls_jacobians(n, scalar),
            linearize: self.rolls_linearize(n, scalar),
            flat_map: self.rolls_flat_map(n),
            step: self.rolls_step(n),
        }
    }
}

/// Which functions a module emits rolled ([`Rolling::at`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Rolled {
    pub jacobians: bool,
    pub linearize: bool,
    pub flat_map: bool,
    pub step: bool,
}

/// The limit of one body ([`MAX_PAIR_LINES`] or [`MAX_SCALAR_LINES`]).
pub fn function_limit(on_pairs: bool) -> usize {
    if on_pairs {
        MAX_PAIR_LINES
    } else {
        MAX_SCALAR_LINES
    }
}

/// What part of a module is over the budget.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Part {
    /// One function's body ([`FunctionStats::name`]).
    Function(String),
    /// The bodies on `Pair`s together ([`MAX_PAIR_LINES_TOTAL`]).
    PairBodies,
    /// All the bodies together ([`module_limit`]).
    AllBodies,
}

/// A part of a module over the budget: which, its lines and its limit.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OverBudget {
    /// The part.
    pub part: Part,
    /// Lines of formatted code.
    pub lines: usize,
    /// Its limit.
    pub limit: usize,
}

/// The parts of a module of `n` links with the bodies `stats` that are over the budget, largest
/// first (empty when it is within budget).
pub(crate) fn over_budget(n: usize, stats: &[FunctionStats]) -> Vec<OverBudget> {
    let mut over: Vec<OverBudget> = stats
        .iter()
        .filter(|s| s.lines > function_limit(s.on_pairs))
        .map(|s| OverBudget {
            part: Part::Function(s.name.clone()),
            lines: s.lines,
            limit: function_limit(s.on_pairs),
        })
        .collect();
    over.sort_by_key(|o| std::cmp::Reverse(o.lines));
    let sum = |pairs_only: bool| -> usize {
        let bodies = stats.iter().filter(|s| s.on_pairs || !pairs_only);
        bodies.map(|s| s.lines).sum()
    };
    for (part, lines, limit) in [
        (Part::PairBodies, sum(true), MAX_PAIR_LINES_TOTAL),
        (Part::AllBodies, sum(false), module_limit(n)),
    ] {
        if lines > limit {
            over.push(OverBudget { part, lines, limit });
        }
    }
    over
}

/// The message of [`crate::GenError::OverBudget`].
pub(crate) fn message(links: usize, over: &[OverBudget]) -> String {
    let parts: Vec<String> = over
        .iter()
        .map(|o| {
            let what = match &o.part {
                Part::Function(name) => format!("{name} has"),
                Part::PairBodies => "its bodies on pairs together have".to_string(),
                Part::AllBodies => "all its bodies together have".to_string(),
            };
            let (lines, limit) = (thousands(o.lines), thousands(o.limit));
            format!("{what} {lines} lines (at most {limit})")
        })
        .collect();
    format!(
        "the module for {links} links would not build within the budget (about 5 minutes and \
         4 GB for rustc): {}; emit fewer functions (`--functions`, `Options::functions`) or \
         fewer links (docs/generator.md, \"Large n\")",
        parts.join(", ")
    )
}

/// `402879` as `402,879`.
fn thousands(k: usize) -> String {
    let digits = k.to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{generate, GenError, Options, ScalarType};

    /// The functions `generate` refuses at `n` links (empty when it emits the module).
    fn refused(opts: &Options) -> Vec<String> {
        match generate(opts) {
            Ok(_) => Vec::new(),
            Err(GenError::OverBudget { over, .. }) => {
                let mut names: Vec<String> = over
                    .into_iter()
                    .map(|o| match o.part {
                        Part::Function(name) => name,
                        Part::PairBodies => "(pairs)".into(),
                        Part::AllBodies => "(all)".into(),
                    })
                    .collect();
                names.sort();
                names
            }
            Err(e) => panic!("n = {}: {e}", opts.links),
        }
    }

    /// The budget table of docs/generator.md states the limits of this module, and the largest
    /// default module it names is the largest within budget.
    #[test]
    fn the_budget_in_the_docs_is_this_one() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/generator.md");
        let doc = std::fs::read_to_string(path).unwrap();
        let marked = |key: &str| -> usize {
            let open = format!("<!-- budget:{key} -->");
            let start = doc.find(&open).unwrap_or_else(|| panic!("no {open}")) + open.len();
            let end = start + doc[start..].find("<!--").unwrap();
            doc[start..end].replace(',', "").parse().unwrap()
        };
        assert_eq!(marked("pairs"), MAX_PAIR_LINES);
        assert_eq!(marked("scalar"), MAX_SCALAR_LINES);
        assert_eq!(marked("pair-total"), MAX_PAIR_LINES_TOTAL);
        assert_eq!(marked("module"), MAX_MODULE_LINK_LINES);
        assert_eq!(marked("unrolled-jacobians"), UNROLLED_JACOBIANS_MAX_LINKS);
        assert_eq!(marked("unrolled-linearize"), UNROLLED_LINEARIZE_MAX_LINKS);
        assert_eq!(marked("unrolled-f32"), UNROLLED_F32_MATRICES_MAX_LINKS);
        assert_eq!(marked("unrolled-flat-map"), UNROLLED_FLAT_MAP_MAX_LINKS);
        assert_eq!(marked("unrolled-step"), UNROLLED_STEP_MAX_LINKS);
        // Every link count `gen` accepts: `at_64_links_every_function_is_emitted` generates it.
        assert_eq!(marked("largest-default"), crate::MAX_LINKS);
    }

    /// Every default module is within budget up to 64 links, `f64` and `f32`: the matrix
    /// functions, the flat map and the step roll past their thresholds. Unrolled past their
    /// thresholds the rolled functions are refused by name.
    #[test]
    fn every_default_module_is_within_budget() {
        let opts = |n, scalar, rolling| Options {
            scalar,
            rolling,
            ..Options::new(n)
        };
        // `f64` at 64 links: `at_64_links_every_function_is_emitted`.
        assert!(refused(&opts(crate::MAX_LINKS, ScalarType::F32, Rolling::Auto)).is_empty());
        assert!(refused(&opts(34, ScalarType::F64, Rolling::Auto)).is_empty());
        let never = |n, scalar| refused(&opts(n, scalar, Rolling::Never));
        assert!(never(18, ScalarType::F64).is_empty());
        assert_eq!(never(19, ScalarType::F64), ["(pairs)", "linearize"]);
        assert_eq!(
            never(21, ScalarType::F64),
            ["(pairs)", "jacobians", "linearize"]
        );
        assert!(never(16, ScalarType::F32).is_empty());
        assert_eq!(never(17, ScalarType::F32), ["jacobians", "linearize"]);
        // The flat map alone: unrolled up to 22 links, refused at 23 unless rolled.
        let only = |n, rolling, names: &[&str]| Options {
            rolling,
            ..Options::new(n).only(names)
        };
        assert!(refused(&only(22, Rolling::Never, &["flat_map"])).is_empty());
        assert_eq!(
            refused(&only(23, Rolling::Never, &["flat_map"])),
            ["flat_map"]
        );
        // The step's Jacobian alone: unrolled up to 33 links, refused at 34 unless rolled.
        let step = ["step", "step_jacobian"];
        assert!(refused(&only(33, Rolling::Never, &step)).is_empty());
        assert_eq!(refused(&only(34, Rolling::Never, &step)), ["step_jacobian"]);
        // The n = 20 Jacobian alone is within budget (the benchmarks build it).
        assert!(refused(&Options::new(20).only(&["forward_dynamics", "jacobians"])).is_empty());
    }

    /// At 64 links the module of every function is within every limit, the sum of its bodies
    /// included (measured: it builds in 113 s of CPU and 1.2 GB, docs/generator.md); the
    /// unrolled `step_jacobian` is refused by name, with the remedy in the message.
    #[test]
    fn at_64_links_every_function_is_emitted() {
        let module = generate(&Options::new(64)).expect("within budget");
        let lines: usize = module.stats.iter().map(|s| s.lines).sum();
        assert!(lines <= module_limit(64), "{lines}");
        for name in ["step", "step_jacobian"] {
            let s = module
                .stats
                .iter()
                .find(|s| s.name == name)
                .expect("emitted");
            assert!(s.lines < 4_000, "{name}: {} lines", s.lines);
        }
        let unrolled = Options {
            rolling: Rolling::Never,
            ..Options::new(64).only(&["step_jacobian"])
        };
        let e = generate(&unrolled).unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("step_jacobian has 4") && text.contains("(at most 22,000)"),
            "{e}"
        );
        assert!(text.contains("--functions"), "{e}");
    }

    /// Bodies each within their limit are refused when their sums are over.
    #[test]
    fn sums_of_bodies_are_refused() {
        let body = |lines, on_pairs| FunctionStats::of_body("f", lines, on_pairs);
        let parts = |stats: &[FunctionStats]| -> Vec<Part> {
            over_budget(30, stats).into_iter().map(|o| o.part).collect()
        };
        let pairs = [body(15_000, true), body(15_000, true)];
        assert_eq!(parts(&pairs), [Part::PairBodies]);
        assert!(parts(&pairs[..1]).is_empty());
        // 30 links: at most 70,000 lines in all.
        let scalar = vec![body(20_000, false); 4];
        assert_eq!(parts(&scalar), [Part::AllBodies]);
        assert!(parts(&scalar[..3]).is_empty());
        let e = GenError::OverBudget {
            links: 30,
            over: over_budget(30, &scalar),
        };
        let text = e.to_string();
        assert!(text.contains("all its bodies together have 80,000 lines (at most 70,000)"));
    }

    #[test]
    fn thousands_are_grouped() {
        assert_eq!(thousands(7), "7");
        assert_eq!(thousands(1_000), "1,000");
        assert_eq!(thousands(402_879), "402,879");
        assert_eq!(thousands(1_987_875), "1,987,875");
    }
}
