//! quadcable's generator: a hash-consed symbolic expression engine, the model written once over a
//! scalar trait and traced into it, and a Rust emitter for link-count-specialized `no_std` code.
//!
//! Layout: [`expr`] (graph, folding, the tracing scalar [`Sym`]), [`diff`] (symbolic forward-mode
//! differentiation), [`scalar`] (the [`Scalar`] trait), [`model`] (the one source of the
//! algorithm), [`control`] (the paper's controller, written once, and its tracking form),
//! [`flat`] (the flat map on Taylor-mode jets), [`system`] (traces dynamics, Jacobians,
//! linearization, controller, flat map and tracking controller), [`emit`] (the Rust emitter:
//! driver, scheduling, text, API items, batch bodies, header, and the hand-written runtime in
//! `emit/runtime/`), [`budget`] (the largest module rustc builds within about 5 minutes and 4 GB),
//! [`crate_lib`] (the `generated` crate's `lib.rs`, `flat.rs` and `runtime/`), [`c_abi`] (the
//! `extern "C"` wrappers and header), [`interp`] (an interpreter of traces, for the checks). The
//! parameter rule of `--bake` is `quadcable-params`'s. Seeded faults (`Fault`,
//! `system::trace_with_fault`) exist only with the `faults` feature, which only the checks enable.
//!
//! Use from a `build.rs`:
//! ```no_run
//! let out = std::path::PathBuf::from(std::env::var("OUT_DIR").unwrap());
//! let module = quadcable_codegen::generate(&quadcable_codegen::Options::new(5)).unwrap();
//! std::fs::write(out.join("links5.rs"), module.source).unwrap();
//! // then, in the crate: mod cable { include!(concat!(env!("OUT_DIR"), "/links5.rs")); }
//! ```

// Index loops mirror the equations (rows, columns, links); iterator chains would hide them.
#![allow(clippy::needless_range_loop)]

pub mod budget;
pub mod c_abi;
pub mod check;
pub mod control;
pub mod crate_lib;
pub mod declare;
pub mod declared;
pub mod diff;
pub mod emit;
pub mod expr;
mod fault;
pub mod flat;
pub mod interp;
mod layout;
pub mod model;
pub mod scalar;
pub mod spec;
pub mod system;

use std::path::Path;

pub use declare::{Declaration, DeclarationError};
pub use emit::{EmittedModule, FunctionStats, Origin, Runtime, ScalarType};
pub use expr::{ExprId, Graph, Node, Sym, SymbolKind};
#[cfg(feature = "faults")]
pub use fault::Fault;
pub use scalar::Scalar;
pub use system::BakedParams;

/// Largest number of links the generator accepts.
pub const MAX_LINKS: usize = 64;

/// Errors of the generator.
#[derive(Debug, thiserror::Error)]
pub enum GenError {
    /// The number of links is outside `1..=64`.
    #[error("number of links must be in 1..={MAX_LINKS}, got {0}")]
    LinkCount(usize),
    /// Baked parameters do not describe a physical system or do not match `n`.
    #[error("invalid baked parameters: {0}")]
    BakedParams(String),
    /// A constant folded to a non-finite value.
    #[error("a constant folded to {0}; refusing to emit it")]
    NonFiniteConstant(f64),
    /// `Options::functions` names a function that is neither built in nor declared.
    #[error("no function `{0}` to emit (neither built in nor declared)")]
    UnknownFunction(String),
    /// A declared function is not valid.
    #[error(transparent)]
    Declaration(#[from] DeclarationError),
    /// The module would be too large for rustc to build within the [`budget`].
    #[error("{}", budget::message(*.links, .over))]
    OverBudget {
        /// Number of links.
        links: usize,
        /// What is over, largest function first, then the sums of bodies.
        over: Vec<budget::OverBudget>,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A committed generated file differs from what the generator emits now.
    #[error("{path} is stale: regenerate it with `{command}`")]
    Stale {
        /// The stale file.
        path: String,
        /// The command that regenerates it.
        command: String,
    },
    /// A bug in the generator itself.
    #[error("internal generator error: {0}")]
    Internal(String),
}

/// What to generate.
#[derive(Clone, Debug)]
pub struct Options {
    /// Number of links, `1..=64`.
    pub links: usize,
    /// Scalar type of the emitted code.
    pub scalar: ScalarType,
    /// Parameters folded into constants, or `None` for a run-time `Params` struct.
    pub baked: Option<BakedParams>,
    /// How the file is made again, as its header says (a build script by default).
    pub origin: Origin,
    /// Where the module finds its runtime (the lane types): inlined, a self-contained file (the
    /// default), or the generated crate's shared `runtime` module.
    pub runtime: Runtime,
    /// The functions to emit, built-in or declared, by name ([`spec::Catalog::builtin`] and
    /// [`declared`] list the built-in ones); `None` emits every one. A rolled `step`
    /// ([`budget::Rolling::rolls_step`]) brings `forward_dynamics`, which it calls.
    pub functions: Option<Vec<String>>,
    /// The user's functions ([`declare::Declaration`]), emitted after the built-in ones.
    pub declared: Vec<Declaration>,
    /// Whether `jacobians`, `linearize`, `flat_map`, `step` and `step_jacobian` are unrolled or
    /// loops ([`budget::Rolling`]; by `n` by default).
    pub rolling: budget::Rolling,
}

impl Options {
    /// `f64`, run-time parameters, written by a build script, self-contained.
    pub fn new(links: usize) -> Options {
        Options {
            links,
            scalar: ScalarType::F64,
            baked: None,
            origin: Origin::BuildScript,
            runtime: Runtime::Inline,
            functions: None,
            declared: Vec::new(),
            rolling: budget::Rolling::Auto,
        }
    }

    /// These options with the user's function `d` declared too.
    pub fn declare(mut self, d: Declaration) -> Options {
        self.declared.push(d);
        self
    }

    /// The declarations of the functions these options emit and of their types: the C ABI's
    /// [`c_abi::CAbiSpec::catalog`], the lists of functions a tool derives.
    pub fn catalog(&self) -> Result<spec::Catalog, GenError> {
        let mut decls = declared::builtin();
        decls.extend(self.declared.iter().cloned());
        let rolled = self.rolling.at(self.links, self.scalar);
        system::catalog_of(&decls, self.functions.as_deref(), rolled)
    }

    /// These options emitting only the functions `names` (built-in or declared).
    pub fn only(mut self, names: &[&str]) -> Options {
        self.functions = Some(names.iter().map(|s| s.to_string()).collect());
        self
    }
}

/// Validates the baked parameters against `n` by the one rule of `quadcable-params`.
fn check_baked(b: &BakedParams, n: usize) -> Result<(), GenError> {
    if b.mi.len() != n || b.li.len() != n {
        return Err(GenError::BakedParams(format!(
            "expected {n} link masses and lengths, got {} and {}",
            b.mi.len(),
            b.li.len()
        )));
    }
    quadcable_params::check(b.m, &b.j, b.g, &b.mi, &b.li)
        .map_err(|fault| GenError::BakedParams(format!("{fault} (J = {:?})", b.j)))
}

/// Traces and emits one module, refusing one that rustc could not build within the [`budget`].
pub fn generate(opts: &Options) -> Result<EmittedModule, GenError> {
    let n = opts.links;
    if n == 0 || n > MAX_LINKS {
        return Err(GenError::LinkCount(n));
    }
    if let Some(b) = &opts.baked {
        check_baked(b, n)?;
    }
    let traced = system::trace_options(opts)?;
    let module = emit::emit_module(&traced, opts)?;
    let over = budget::over_budget(n, &module.stats);
    if !over.is_empty() {
        return Err(GenError::OverBudget { links: n, over });
    }
    Ok(module)
}

/// Writes `contents` to `path` unless it already holds exactly that; in `check` mode a difference
/// is an error naming the file and the regenerating command (rust-analyzer's sourcegen pattern).
/// Writes go to a temporary file that is then renamed, so nothing is left half-written.
pub fn ensure_file_contents(
    path: &Path,
    contents: &str,
    check: bool,
    command: &str,
) -> Result<bool, GenError> {
    let io = |source| GenError::Io {
        path: path.display().to_string(),
        source,
    };
    if let Ok(old) = std::fs::read_to_string(path) {
        if old == contents {
            return Ok(false);
        }
    }
    if check {
        return Err(GenError::Stale {
            path: path.display().to_string(),
            command: command.to_string(),
        });
    }
    let tmp = path.with_extension("rs.tmp");
    std::fs::write(&tmp, contents).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io(e)
    })?;
    Ok(true)
}
