//! `cargo xtask gen`: emits link-count-specialized modules into `generated/src` (or `--out DIR`)
//! and keeps `generated/src/lib.rs` listing them; `--check` fails on stale committed files.

pub mod c_abi;

use std::path::{Path, PathBuf};
use std::time::Instant;

use quadcable_codegen::budget::Rolling;
use quadcable_codegen::crate_lib::{emit_lib, ModuleSpec};
use quadcable_codegen::{
    ensure_file_contents, BakedParams, Options, Origin, Runtime, ScalarType, MAX_LINKS,
};

/// Modules committed in `generated/src`, regenerated and checked on every run.
pub const COMMITTED: &[ModuleSpec] = &[
    ModuleSpec {
        links: 1,
        scalar: ScalarType::F64,
    },
    ModuleSpec {
        links: 2,
        scalar: ScalarType::F64,
    },
    ModuleSpec {
        links: 3,
        scalar: ScalarType::F64,
    },
    ModuleSpec {
        links: 5,
        scalar: ScalarType::F64,
    },
    ModuleSpec {
        links: 8,
        scalar: ScalarType::F64,
    },
    ModuleSpec {
        links: 5,
        scalar: ScalarType::F32,
    },
];

/// Scalar type argument.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum ScalarArg {
    /// 32-bit floats.
    F32,
    /// 64-bit floats.
    F64,
}

/// Arguments of `cargo xtask gen`.
#[derive(clap::Args, Debug)]
pub struct GenArgs {
    /// Number of links, 1..=64. Without it, every module in generated/src is regenerated.
    #[arg(long)]
    links: Option<usize>,
    /// Scalar type of the emitted code.
    #[arg(long, value_enum, default_value = "f64")]
    scalar: ScalarArg,
    /// Fold the parameters of this case-JSON file (a case or its `params` object) into constants.
    /// Needs --out: generated/ holds run-time-parameter modules only.
    #[arg(long, value_name = "FILE")]
    bake: Option<PathBuf>,
    /// Write the module into DIR instead of generated/src (lib.rs is then left alone).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Do not write: fail, naming the file, if a committed generated file is stale.
    #[arg(long)]
    check: bool,
    /// Also write the C ABI next to the module: `<module>_capi.rs` (`extern "C"` wrappers) and
    /// `quadcable_<module>.h`. Needs --links N.
    #[arg(long)]
    c_header: bool,
    /// Emit only these functions (names separated by commas, as the module's header lists them;
    /// every one by default). Needs --out: the modules of generated/src hold every function.
    #[arg(long, value_delimiter = ',', value_name = "NAMES")]
    functions: Option<Vec<String>>,
    /// `jacobians`, `linearize`, `flat_map`, `step` and `step_jacobian` unrolled or as loops
    /// (over columns; over links and jet orders; over links and RK stages): `auto` rolls them
    /// above 20, 18, 22 and 33 links (the matrix functions above 16 in `f32`; docs/generator.md,
    /// "Large n"). Not `auto` needs --out.
    #[arg(long, value_enum, default_value = "auto")]
    rolled: RolledArg,
}

/// `--rolled` argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum RolledArg {
    /// Unrolled up to 20 (`jacobians`), 18 (`linearize`), 22 (`flat_map`) and 33 (`step`,
    /// `step_jacobian`) links, rolled above.
    Auto,
    /// Rolled at every link count.
    Always,
    /// Unrolled at every link count (refused by the build budget past 18 links).
    Never,
}

fn rolling(arg: RolledArg) -> Rolling {
    match arg {
        RolledArg::Auto => Rolling::Auto,
        RolledArg::Always => Rolling::Always,
        RolledArg::Never => Rolling::Never,
    }
}

/// Modules present as files in generated/src.
pub(crate) fn existing_modules(dir: &Path) -> Result<Vec<ModuleSpec>, Box<dyn std::error::Error>> {
    let mut set = Vec::new();
    let entries = std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for entry in entries {
        let path = entry.map_err(|e| format!("{}: {e}", dir.display()))?.path();
        if path.extension().and_then(|e| e.to_str()) != Some("rs") {
            continue;
        }
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("");
        if let Some(spec) = ModuleSpec::from_name(stem) {
            if (1..=MAX_LINKS).contains(&spec.links) {
                set.push(spec);
            }
        }
    }
    set.sort();
    set.dedup();
    Ok(set)
}

fn scalar(arg: ScalarArg) -> ScalarType {
    match arg {
        ScalarArg::F32 => ScalarType::F32,
        ScalarArg::F64 => ScalarType::F64,
    }
}

fn read_baked(path: &Path) -> Result<BakedParams, Box<dyn std::error::Error>> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read bake file {}: {e}", path.display()))?;
    let value: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| format!("bake file {} is not JSON: {e}", path.display()))?;
    let p = value.get("params").unwrap_or(&value);
    let field = |name: &str| {
        p.get(name)
            .ok_or_else(|| format!("bake file {}: missing field params.{name}", path.display()))
    };
    let num = |v: &serde_json::Value, what: &str| {
        v.as_f64().ok_or_else(|| {
            format!(
                "bake file {}: params.{what} = {v} is not a number",
                path.display()
            )
        })
    };
    let list = |name: &str| -> Result<Vec<f64>, String> {
        let v = field(name)?;
        let arr = v.as_array().ok_or_else(|| {
            format!(
                "bake file {}: params.{name} is not an array",
                path.display()
            )
        })?;
        arr.iter()
            .enumerate()
            .map(|(i, x)| num(x, &format!("{name}[{i}]")))
            .collect()
    };
    let jv = field("J")?;
    let rows = jv
        .as_array()
        .filter(|r| r.len() == 3)
        .ok_or_else(|| format!("bake file {}: params.J must be 3 rows", path.display()))?;
    let mut j = [[0.0; 3]; 3];
    for (a, row) in rows.iter().enumerate() {
        let cells = row.as_array().filter(|r| r.len() == 3).ok_or_else(|| {
            format!(
                "bake file {}: params.J[{a}] must have 3 entries",
                path.display()
            )
        })?;
        for (b, cell) in cells.iter().enumerate() {
            j[a][b] = num(cell, &format!("J[{a}][{b}]"))?;
        }
    }
    Ok(BakedParams {
        m: num(field("m")?, "m")?,
        j,
        g: num(field("g")?, "g")?,
        mi: list("mi")?,
        li: list("li")?,
    })
}

/// Emits the module `opts` asks for (its `origin` set here) into `dir`. `command` regenerates
/// it; it names no path (the header of the file quotes it): a committed module with the crate's
/// shared runtime, or a self-contained one elsewhere (`--out`).
fn emit_one(
    opts: Options,
    spec: ModuleSpec,
    command: String,
    dir: &Path,
    check: bool,
) -> Result<(), Box<dyn std::error::Error>> {
    let start = Instant::now();
    let origin = match opts.runtime {
        Runtime::Crate => Origin::Committed(command.clone()),
        Runtime::Inline => Origin::Command(command.clone()),
    };
    let opts = Options { origin, ..opts };
    let module = quadcable_codegen::generate(&opts)?;
    let path = dir.join(format!("{}.rs", spec.name()));
    let changed = ensure_file_contents(&path, &module.source, check, &command)?;
    let elapsed = start.elapsed();
    println!(
        "{} ({} lines, {:.3} s{})",
        path.display(),
        module.source.lines().count(),
        elapsed.as_secs_f64(),
        if check {
            ", up to date"
        } else if changed {
            ", written"
        } else {
            ", unchanged"
        }
    );
    println!(
        "  {:<18} {:>8} {:>8} {:>9}  operations by kind",
        "function", "ops", "lines", "ms"
    );
    for s in &module.stats {
        println!(
            "  {:<18} {:>8} {:>8} {:>9.1}  {}",
            s.name,
            s.total(),
            s.lines,
            s.micros as f64 / 1000.0,
            s.summary()
        );
    }
    Ok(())
}

/// Runs `cargo xtask gen`.
pub fn run(args: GenArgs) -> Result<(), Box<dyn std::error::Error>> {
    if let Some(n) = args.links {
        if n == 0 || n > MAX_LINKS {
            return Err(format!("--links must be in 1..={MAX_LINKS}, got {n}").into());
        }
    }
    if args.check && (args.out.is_some() || args.bake.is_some()) {
        return Err(
            "--check verifies generated/src; it does not combine with --out or --bake".into(),
        );
    }
    if args.bake.is_some() && args.out.is_none() {
        return Err(
            "--bake needs --out DIR: generated/ holds only run-time-parameter modules".into(),
        );
    }
    if args.rolled != RolledArg::Auto && args.out.is_none() {
        return Err(
            "--rolled always|never needs --out DIR: the modules of generated/src are rolled by \
             their link count"
                .into(),
        );
    }
    if args.functions.is_some() && args.out.is_none() {
        return Err(
            "--functions needs --out DIR: the modules of generated/src hold every function".into(),
        );
    }
    if args.c_header && (args.links.is_none() || args.check) {
        return Err("--c-header needs --links N and does not combine with --check".into());
    }
    let scalar = scalar(args.scalar);
    if let Some(dir) = &args.out {
        let Some(links) = args.links else {
            return Err("--out needs --links N".into());
        };
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create output folder {}: {e}", dir.display()))?;
        let baked = args.bake.as_deref().map(read_baked).transpose()?;
        // No path in the command the headers quote: the bake file by its name, the output
        // folder as `<dir>`, so a file is the same wherever it is generated.
        let mut command = format!("cargo xtask gen --links {links}");
        if scalar == ScalarType::F32 {
            command.push_str(" --scalar f32");
        }
        if let Some(b) = &args.bake {
            let name = b.file_name().unwrap_or(b.as_os_str()).to_string_lossy();
            command.push_str(&format!(" --bake {name}"));
        }
        if let Some(names) = &args.functions {
            command.push_str(&format!(" --functions {}", names.join(",")));
        }
        match args.rolled {
            RolledArg::Auto => {}
            RolledArg::Always => command.push_str(" --rolled always"),
            RolledArg::Never => command.push_str(" --rolled never"),
        }
        command.push_str(" --out <dir>");
        let spec = ModuleSpec { links, scalar };
        let opts = Options {
            scalar,
            baked,
            runtime: Runtime::Inline,
            functions: args.functions.clone(),
            rolling: rolling(args.rolled),
            ..Options::new(links)
        };
        emit_one(opts.clone(), spec, command.clone(), dir, false)?;
        if args.c_header {
            let catalog = opts.catalog()?;
            c_abi::write_c_abi(spec, args.bake.is_some(), &command, dir, catalog)?;
        }
        return Ok(());
    }

    let dir = crate::paths::generated_src();
    let mut set = existing_modules(&dir)?;
    let targets: Vec<ModuleSpec> = match args.links {
        Some(links) if !args.check => vec![ModuleSpec { links, scalar }],
        // Everything committed, and whatever else a user generated into the folder.
        _ => COMMITTED.iter().chain(set.iter()).copied().collect(),
    };
    set.extend(targets.iter().copied());
    set.sort();
    set.dedup();
    let mut targets = targets;
    targets.sort();
    targets.dedup();
    for &spec in &targets {
        let opts = Options {
            scalar: spec.scalar,
            runtime: Runtime::Crate,
            ..Options::new(spec.links)
        };
        emit_one(opts, spec, spec.command(), &dir, args.check)?;
        if args.c_header {
            let catalog = quadcable_codegen::crate_lib::crate_catalog()?;
            c_abi::write_c_abi(spec, false, &spec.command(), &dir, catalog)?;
        }
    }
    let files = emit_lib(&set)?;
    for (file, text) in files.files() {
        let path = dir.join(file);
        if let Some(parent) = path.parent().filter(|_| !args.check) {
            std::fs::create_dir_all(parent)
                .map_err(|e| format!("cannot create {}: {e}", parent.display()))?;
        }
        ensure_file_contents(&path, text, args.check, "cargo xtask gen")?;
    }
    println!("{} ({} modules)", dir.join("lib.rs").display(), set.len());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The committed generated files are what the generator emits now (rust-analyzer's sourcegen
    /// test): a stale file fails `cargo test`, naming the file and the command that fixes it.
    #[test]
    fn generated_code_is_fresh() {
        let args = GenArgs {
            links: None,
            scalar: ScalarArg::F64,
            bake: None,
            out: None,
            check: true,
            c_header: false,
            functions: None,
            rolled: RolledArg::Auto,
        };
        if let Err(e) = run(args) {
            panic!("{e}");
        }
    }

    #[test]
    fn bad_arguments_are_refused() {
        let base = || GenArgs {
            links: Some(3),
            scalar: ScalarArg::F64,
            bake: None,
            out: None,
            check: false,
            c_header: false,
            functions: None,
            rolled: RolledArg::Auto,
        };
        for links in [0, 65] {
            let err = run(GenArgs {
                links: Some(links),
                ..base()
            })
            .unwrap_err();
            assert!(err.to_string().contains("1..=64"), "{err}");
        }
        let err = run(GenArgs {
            bake: Some("p.json".into()),
            ..base()
        })
        .unwrap_err();
        assert!(err.to_string().contains("--out"), "{err}");
        let err = run(GenArgs {
            functions: Some(vec!["step".into()]),
            ..base()
        })
        .unwrap_err();
        assert!(err.to_string().contains("--functions needs --out"), "{err}");
        let dir = std::env::temp_dir().join(format!("quadcable-gen-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let missing = dir.join("missing.json");
        let err = run(GenArgs {
            bake: Some(missing),
            out: Some(dir.clone()),
            ..base()
        })
        .unwrap_err();
        assert!(err.to_string().contains("cannot read bake file"), "{err}");
        let blocker = dir.join("file");
        std::fs::write(&blocker, "x").unwrap();
        let err = run(GenArgs {
            out: Some(blocker.join("sub")),
            ..base()
        })
        .unwrap_err();
        assert!(
            err.to_string().contains("cannot create output folder"),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// `--functions` emits only the functions named (and their C ABI); a module over the build
    /// budget is refused by name and nothing is written.
    #[test]
    fn functions_choose_what_is_emitted_and_the_budget_refuses_the_rest() {
        let dir = std::env::temp_dir().join(format!("quadcable-fns-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let args = |links, names: &[&str]| GenArgs {
            links: Some(links),
            scalar: ScalarArg::F64,
            bake: None,
            out: Some(dir.clone()),
            check: false,
            c_header: true,
            functions: Some(names.iter().map(|s| s.to_string()).collect()),
            rolled: RolledArg::Auto,
        };
        run(args(2, &["payload_state", "step"])).unwrap();
        let text = std::fs::read_to_string(dir.join("links2.rs")).unwrap();
        assert!(text.contains("pub fn payload_state(") && text.contains("pub fn step("));
        assert!(!text.contains("pub fn jacobians(") && !text.contains("pub fn flat_map("));
        assert!(text.contains("--functions payload_state,step --out <dir>"));
        let header = std::fs::read_to_string(dir.join("quadcable_links2.h")).unwrap();
        assert!(header.contains("quadcable_links2_step(") && !header.contains("_jacobians("));
        let unrolled = |links, names: &[&str]| GenArgs {
            rolled: RolledArg::Never,
            ..args(links, names)
        };
        let err = run(unrolled(64, &["forward_dynamics", "step_jacobian"])).unwrap_err();
        let err = err.to_string();
        assert!(
            err.contains("step_jacobian has 4") && !err.contains("forward_dynamics"),
            "{err}"
        );
        assert!(!dir.join("links64.rs").exists(), "nothing is written");
        let err = run(args(2, &["no_such_function"])).unwrap_err();
        assert!(err.to_string().contains("no_such_function"), "{err}");
        // --rolled always: the rolled Jacobians, no `jacobians_nonzeros`; it needs --out.
        run(GenArgs {
            rolled: RolledArg::Always,
            ..args(2, &["forward_dynamics", "jacobians"])
        })
        .unwrap();
        let text = std::fs::read_to_string(dir.join("links2.rs")).unwrap();
        assert!(text.contains("pub fn jacobians(") && !text.contains("jacobians_nonzeros("));
        assert!(text.contains("--functions forward_dynamics,jacobians --rolled always --out"));
        let err = run(GenArgs {
            rolled: RolledArg::Never,
            out: None,
            c_header: false,
            functions: None,
            ..args(2, &[])
        })
        .unwrap_err();
        assert!(
            err.to_string()
                .contains("--rolled always|never needs --out"),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bake_folds_parameters_into_a_standalone_module() {
        let dir = std::env::temp_dir().join(format!("quadcable-bake-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let params = dir.join("params.json");
        std::fs::write(
            &params,
            r#"{"params": {"m": 0.5, "J": [[0.00557,0,0],[0,0.00557,0],[0,0,0.0105]],
                "g": 9.81, "mi": [0.1, 0.2], "li": [0.1, 0.3]}}"#,
        )
        .unwrap();
        let args = GenArgs {
            links: Some(2),
            scalar: ScalarArg::F32,
            bake: Some(params.clone()),
            out: Some(dir.clone()),
            check: false,
            c_header: false,
            functions: None,
            rolled: RolledArg::Auto,
        };
        run(args).unwrap();
        let text = std::fs::read_to_string(dir.join("links2_f32.rs")).unwrap();
        assert!(text.contains("pub type Real = f32;"));
        assert!(
            !text.contains("pub struct Params"),
            "baked modules take no parameters"
        );
        assert!(text.contains("Parameters baked in: m = 0.5"));
        // The header names the bake file, not its path, and not the output folder.
        assert!(text.contains("--bake params.json --out <dir>`"));
        assert!(!text.contains(&*dir.to_string_lossy()));
        // A wrong link count in the bake file is an error naming it.
        let args = GenArgs {
            links: Some(3),
            scalar: ScalarArg::F64,
            bake: Some(params),
            out: Some(dir.clone()),
            check: false,
            c_header: false,
            functions: None,
            rolled: RolledArg::Auto,
        };
        let err = run(args).unwrap_err();
        assert!(err.to_string().contains("expected 3 link masses"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
