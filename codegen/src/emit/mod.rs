//! The Rust emitter: schedules a traced graph into straight-line code. The module's items are
//! built with quote and formatted by prettyplease; the straight-line bodies (hundreds of
//! thousands of lines at large `n`) are printed as text and spliced into the formatted skeleton,
//! wrapped at 100 columns, which keeps generation time linear in the size of the code.
//!
//! Parameter-only subexpressions (inverse masses, the constant diagonal of the tension system,
//! `J^-1`) are hoisted into `Model::new`, computed once per parameter set; everything else is
//! emitted as SSA `let` bindings, with single-use short expressions inlined.
//!
//! Layout: this driver (the functions a module has are those of its catalog, [`crate::spec`],
//! each emitted from its declaration); `schedule` (which nodes a body needs, bound or inlined,
//! where outputs are stored) with `order` (statement orders); `text` (splices, wrapping,
//! newlines); `api` (the types of the records), `params` (`Model::new`), `functions` (the
//! entry points on one state), `call` (the `FUNCTIONS` table: every function through slices),
//! `stages` (the rolled step), `paired` (the `Pair` columns), `batch` (the batch bodies and entry points), `runtime` (where a
//! module finds the hand-written lane types of `runtime/`), `header` (and [`Origin`]).

pub(crate) mod api;
mod batch;
mod call;
mod functions;
mod header;
mod order;
mod paired;
mod params;
mod runtime;
mod schedule;
mod stages;
mod text;

use std::collections::BTreeMap;

use proc_macro2::TokenStream;
use quote::quote;
use rustc_hash::FxHashMap as HashMap;

use crate::expr::ExprId;
use crate::system::Traced;
use crate::GenError;
use schedule::{hoist, Scheduler, Visit};
use text::{parse_all, Splices};

pub(crate) use api::doc_attrs;
pub use header::Origin;
pub use runtime::{crate_files as runtime_files, crate_module as runtime_module, Runtime};
pub(crate) use text::normalize_newlines;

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
    /// Function name (its declaration's, [`crate::spec::FunctionSpec::name`]; a batch form
    /// `forward_dynamics_batch`).
    pub name: String,
    /// Operations by kind (`add`, `sub`, `mul`, `div`, `neg`, `sqrt`, `select`, ...).
    pub ops: BTreeMap<&'static str, usize>,
    /// Lines of formatted code of the function.
    pub lines: usize,
    /// Whether its body computes on `Pair`s (the `f64` Jacobians and linearization), which
    /// costs rustc about four times the memory of a scalar line ([`crate::budget`]).
    pub on_pairs: bool,
    /// Time spent scheduling and printing it (not stable; not part of the emitted file).
    pub micros: u128,
    /// The methods whose bodies hold the work (those [`FunctionStats::lines`] counts; `private
    /// name` for a private one).
    body_methods: Vec<String>,
}

impl FunctionStats {
    /// The statistics of a body of `lines` lines and no operation (the budget's tests).
    #[cfg(test)]
    pub(crate) fn of_body(name: &str, lines: usize, on_pairs: bool) -> FunctionStats {
        FunctionStats {
            name: name.to_string(),
            ops: BTreeMap::new(),
            lines,
            on_pairs,
            micros: 0,
            body_methods: vec![name.to_string()],
        }
    }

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
    /// The declarations of its functions and types (for its C ABI,
    /// [`crate::c_abi::CAbiSpec::catalog`]).
    pub catalog: crate::spec::Catalog,
}

/// What the parts of the emitter share about one module.
struct Module<'a> {
    t: &'a Traced,
    scalar: ScalarType,
    /// Whether the matrix functions compute their paired columns on `Pair`s (`f64`).
    paired: bool,
    /// The hoisted parameter-only nodes, in the order of `Model::k`.
    hoisted_list: Vec<ExprId>,
    hoisted: HashMap<ExprId, usize>,
    names: HashMap<ExprId, String>,
}

impl<'a> Module<'a> {
    fn new(t: &'a Traced, scalar: ScalarType) -> Self {
        // The f64 Jacobians and linearization compute each link's paired columns on `Pair`s
        // (docs/generator.md).
        let paired = scalar == ScalarType::F64;
        let mut m = Module {
            t,
            scalar,
            paired,
            hoisted_list: Vec::new(),
            hoisted: HashMap::default(),
            names: HashMap::default(),
        };
        let pair_nodes = t.jac_pairs.iter().filter(|_| paired).flat_map(|p| {
            let lanes = p.seeds.iter().flat_map(|(_, l)| l);
            p.rows.iter().chain(&p.lin_rows).chain(lanes).copied()
        });
        // The roots of each body: its outputs, for the runtime's jet loops the parameter-only
        // values they read, for the stage loops the dynamics' tangent the Jacobian calls (the
        // step calls `forward_dynamics`).
        let all: Vec<ExprId> = m
            .functions()
            .flat_map(|f| match (f.order, &f.delivery) {
                (crate::spec::Order::JetLoops, _) => t
                    .function(&f.name)
                    .map_or(&[][..], |t| &t.jet_params)
                    .iter()
                    .copied(),
                (crate::spec::Order::StageLoops, crate::spec::Delivery::Directional) => {
                    t.dynamics_tangent.iter().copied()
                }
                (crate::spec::Order::StageLoops, _) => [].iter().copied(),
                _ => functions::outputs(&m, f).iter().copied(),
            })
            .chain(pair_nodes)
            .collect();
        m.hoisted_list = hoist(&t.graph, &all);
        m.hoisted = m
            .hoisted_list
            .iter()
            .enumerate()
            .map(|(i, &id)| (id, i))
            .collect();
        for (id, name) in &t.names {
            m.names.entry(*id).or_insert_with(|| name.clone());
        }
        m
    }

    /// The functions this module emits, in order (those without an `f32` form left out of an
    /// `f32` module).
    fn functions(&self) -> impl Iterator<Item = &'a crate::spec::FunctionSpec> {
        let f32 = self.scalar == ScalarType::F32;
        self.t
            .catalog
            .functions
            .iter()
            .filter(move |f| f.forms.f32 || !f32)
    }

    /// The scheduler of a scalar body of this module.
    fn scheduler(&self) -> Scheduler<'_> {
        Scheduler {
            g: &self.t.graph,
            scalar: self.scalar,
            hoisted: &self.hoisted,
            names: &self.names,
            lanes: None,
            given: None,
            keep: &[],
            skip_zeros: false,
            fused: false,
            sparse: false,
        }
    }
}

/// Emits the module source for a traced system.
pub fn emit_module(t: &Traced, opts: &crate::Options) -> Result<EmittedModule, GenError> {
    let (scalar, baked) = (opts.scalar, opts.baked.as_ref());
    let m = Module::new(t, scalar);
    let mut splices = Splices::default();

    // Model::new: validation, then the hoisted parameter-only values.
    let pre = m
        .scheduler()
        .schedule(&m.hoisted_list, false, "c", None, Visit::Trace)?;
    let pre_out = parse_all(&pre.outputs)?;
    let pre_lets = splices.marker(pre.lets);
    let nk = m.hoisted_list.len();
    let params_record = t
        .catalog
        .record("Params")
        .ok_or_else(|| GenError::Internal("no record `Params`".into()))?;
    let model_items = params::model_items(
        scalar,
        baked.is_some(),
        nk,
        &pre_lets,
        &pre_out,
        params_record,
    )?;

    let (fn_items, mut stats) = functions::scalar_methods(&m, &mut splices)?;
    let emitted: Vec<&crate::spec::FunctionSpec> = m.functions().collect();
    let call_items = call::items(&t.catalog, t.n, &emitted, baked.is_some());
    let has_batch = m.functions().any(|f| f.forms.batch);
    let batch = if has_batch {
        Some(batch::batch_methods(&m, &mut splices)?)
    } else {
        None
    };
    if let Some(b) = &batch {
        stats.push(b.stats.clone());
    }
    let in_loops = |order: crate::spec::Order| {
        m.functions()
            .filter(|f| f.order == order)
            .map(|f| f.name.as_str())
            .collect::<Vec<&str>>()
    };
    let (jet_loops, stage_loops) = (
        in_loops(crate::spec::Order::JetLoops),
        in_loops(crate::spec::Order::StageLoops),
    );
    // From the generated crate's runtime, `Pair` only where a body computes on pairs (not when
    // every matrix function is rolled); an inlined runtime's `pub use pair::Pair` is used by
    // this import whatever the bodies.
    let on_pairs = match opts.runtime {
        Runtime::Inline => m.paired,
        Runtime::Crate => m.paired && m.functions().any(|f| f.paired.is_some()),
    };
    let imports = runtime::imports(
        opts.runtime,
        scalar,
        on_pairs,
        has_batch,
        !jet_loops.is_empty(),
        !stage_loops.is_empty(),
    );
    // The runtime's loops call their own square root, sine and cosine; the dynamics' tangent
    // of the rolled step's Jacobian is a body of the module.
    let tangent_ops = t.graph.runtime_ops(&t.dynamics_tangent);
    let helpers = scalar_helpers(scalar, |k| {
        let mut emitted = stats.iter().filter(|s| {
            !jet_loops.contains(&s.name.as_str()) && !stage_loops.contains(&s.name.as_str())
        });
        emitted.any(|s| s.ops.contains_key(k))
            || pre.ops.contains_key(k)
            || (!stage_loops.is_empty() && tangent_ops.contains_key(k))
    });

    let constants = api::constants(t.n, scalar);
    let types = api::types(&t.catalog);
    let (batch_types, pack_items, batch_constructor, batch_model) = match &batch {
        Some(b) => (
            batch::batch_types(),
            batch::pack_items(t.n, runtime::lane_count(scalar)),
            batch::batch_constructor(),
            batch::batch_model(nk, &b.methods),
        ),
        None => Default::default(),
    };
    let tokens = quote! {
        #imports

        #constants

        #(#helpers)*

        #model_items

        #types

        #call_items

        #batch_types

        #pack_items

        impl Model {
            #(#fn_items)*

            #batch_constructor
        }

        #batch_model
    };
    let file: syn::File = syn::parse2(tokens)
        .map_err(|e| GenError::Internal(format!("emitted module does not parse: {e}")))?;
    let body = unlink_absent_methods(&splices.apply(&prettyplease::unparse(&file))?);
    count_lines(&body, &mut stats);
    let runtime = match opts.runtime {
        Runtime::Inline => runtime::inline(scalar)?,
        Runtime::Crate => String::new(),
    };
    let header = header::header(&header::HeaderInfo {
        t,
        scalar,
        baked,
        origin: &opts.origin,
        runtime: opts.runtime,
        stats: &stats,
        nk,
    });
    let source = normalize_newlines(&format!("{header}{body}{runtime}"));
    Ok(EmittedModule {
        source,
        stats,
        catalog: t.catalog.clone(),
    })
}

/// `sqrt`, `sin`, `cos` on `Real` (libm), those that `uses` says a body calls.
fn scalar_helpers(scalar: ScalarType, uses: impl Fn(&str) -> bool) -> Vec<TokenStream> {
    let (sqrt_fn, sin_fn, cos_fn) = match scalar {
        ScalarType::F64 => (quote!(libm::sqrt), quote!(libm::sin), quote!(libm::cos)),
        ScalarType::F32 => (quote!(libm::sqrtf), quote!(libm::sinf), quote!(libm::cosf)),
    };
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
    helpers
}

/// The doc links ``[`Model::name`]`` of `source` to methods it does not define (the types'
/// docs name every function; a module of some functions lacks the others) as plain code.
fn unlink_absent_methods(source: &str) -> String {
    const OPEN: &str = "[`Model::";
    let mut out = String::with_capacity(source.len());
    let mut rest = source;
    while let Some(at) = rest.find(OPEN) {
        out.push_str(&rest[..at]);
        let after = &rest[at + OPEN.len()..];
        let name_len = after
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .unwrap_or(after.len());
        let name = &after[..name_len];
        let closes = after[name_len..].starts_with("`]");
        if closes && !source.contains(&format!("pub fn {name}(")) {
            out.push_str("`Model::");
            out.push_str(name);
            out.push('`');
            rest = &after[name_len + 2..];
        } else {
            out.push_str(OPEN);
            rest = after;
        }
    }
    out.push_str(rest);
    out
}

/// Lines of each function's methods in the formatted `impl Model` (each from `pub fn name(` to
/// its closing brace).
fn count_lines(source: &str, stats: &mut [FunctionStats]) {
    let lines: Vec<&str> = source.lines().collect();
    for s in stats.iter_mut() {
        s.lines = 0;
        for method in &s.body_methods {
            // A method whose work is in another counts that one.
            let head = match method.strip_prefix("private ") {
                Some(private) => format!("    fn {private}("),
                None => format!("    pub fn {method}("),
            };
            let found = lines.iter().position(|l| l.starts_with(head.as_str()));
            if let Some(start) = found {
                let end = lines[start..]
                    .iter()
                    .position(|l| *l == "    }")
                    .map_or(lines.len(), |k| start + k + 1);
                s.lines += end - start;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    /// Links to the methods a module defines stay; the others become plain code.
    #[test]
    fn links_to_absent_methods_become_code() {
        let src = "/// [`Model::a`] and [`Model::b`], [`Model::a_x`].\npub fn a(";
        let got = super::unlink_absent_methods(src);
        assert_eq!(
            got,
            "/// [`Model::a`] and `Model::b`, `Model::a_x`.\npub fn a("
        );
    }
}
