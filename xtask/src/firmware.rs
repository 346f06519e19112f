//! `cargo xtask firmware`: cross-builds the generated crate for a Cortex-M target and reports the
//! code size and worst-case stack of every emitted function; runs the link-time no-panic proof
//! (`firmware/proof`); writes the C ABI files (also for `cargo xtask gen --c-header`) and the
//! reference vectors of the C test (`tests/c`). docs/firmware.md describes all of it.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};

use quadcable_codegen::crate_lib::ModuleSpec;
use quadcable_codegen::MAX_LINKS;

use crate::gen::c_abi::write_c_abi_files;
use crate::paths::project_root;

/// Exit code when the cross-compilation target is not installed and cannot be installed.
pub const EXIT_SKIPPED: u8 = 2;

/// The cross-compilation target of the report.
pub const DEFAULT_TARGET: &str = "thumbv7em-none-eabihf";

/// How long `rustup target add` may take before the target counts as unavailable.
const RUSTUP_TIMEOUT_S: u64 = 300;

/// The symbol the proof's panic handler calls; it is defined nowhere.
const PROOF_SYMBOL: &str = "quadcable_no_panic_proof_failed_a_panic_path_survived";

const AFTER_HELP: &str = "\
Without --host-proof or --c-vectors: cross-builds firmware/staticlib (the generated crate and the
C ABI wrappers of every committed module) and firmware/proof for TARGET in release, prints per
function its code size (ELF symbol table) and its worst-case stack (own frame decoded from the
Thumb code, plus the deepest chain of callees from the call relocations), and so also runs the
no-panic link proof on TARGET. --compiler-stack-sizes also has the compiler emit `.stack_sizes`
(the unstable `-Z emit-stack-sizes`, enabled on stable through RUSTC_BOOTSTRAP=1, in a separate
target folder) and fails if any decoded frame disagrees with it. When TARGET is not installed and
`rustup target add` fails, it prints SKIPPED and exits with code 2 (1 is an error).";

/// Arguments of `cargo xtask firmware`.
#[derive(clap::Args, Debug)]
#[command(after_help = AFTER_HELP)]
pub struct FirmwareArgs {
    /// Report only the modules with this many links (their f64 and f32 variants).
    #[arg(long)]
    links: Option<usize>,
    /// Cross-compilation target (a Thumb target: the stack analysis decodes Thumb prologues).
    #[arg(long, default_value = DEFAULT_TARGET)]
    target: String,
    /// `-C target-cpu` of the cross build, e.g. `cortex-m7` for a double-precision FPU.
    #[arg(long, value_name = "CPU")]
    target_cpu: Option<String>,
    /// Do not try `rustup target add` when TARGET is missing.
    #[arg(long)]
    no_install: bool,
    /// Cross-check the decoded frames against the compiler's `-Z emit-stack-sizes` output
    /// (RUSTC_BOOTSTRAP=1 on stable; a separate target folder).
    #[arg(long)]
    compiler_stack_sizes: bool,
    /// Only the no-panic link proof, on the host target: build and run firmware/proof.
    #[arg(long, conflicts_with_all = ["target", "target_cpu", "compiler_stack_sizes", "c_vectors"])]
    host_proof: bool,
    /// Write the reference vectors of the C test (tests/c) for the cases of --cases to FILE.
    #[arg(long, value_name = "FILE", requires = "cases")]
    c_vectors: Option<PathBuf>,
    /// Case files (case-JSON) for --c-vectors.
    #[arg(long, value_name = "FILE", num_args = 1..)]
    cases: Vec<PathBuf>,
}

type Error = Box<dyn std::error::Error>;

/// Outcome of the cross build: done, or skipped because the target is unavailable.
enum Outcome {
    Done,
    Skipped(String),
}

/// Runs `cargo xtask firmware` and maps its outcome to the exit code (0, 1, or 2 for SKIPPED).
pub fn run(args: FirmwareArgs) -> ExitCode {
    let result = if let Some(out) = &args.c_vectors {
        c_vectors(&args.cases, out).map(|()| Outcome::Done)
    } else if args.host_proof {
        host_proof(args.links).map(|()| Outcome::Done)
    } else {
        cross_report(&args)
    };
    match result {
        Ok(Outcome::Done) => ExitCode::SUCCESS,
        Ok(Outcome::Skipped(why)) => {
            let bar = "=".repeat(78);
            eprintln!("{bar}\nSKIPPED: cargo xtask firmware: {why}\n{bar}");
            println!("SKIPPED: {why}");
            ExitCode::from(EXIT_SKIPPED)
        }
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::FAILURE
        }
    }
}

/// The modules present in generated/src, sorted.
fn committed_modules() -> Result<Vec<ModuleSpec>, Error> {
    let dir = project_root().join("generated").join("src");
    let set = crate::gen::existing_modules(&dir)?;
    if set.is_empty() {
        return Err(format!("no generated module in {}", dir.display()).into());
    }
    Ok(set)
}

/// Writes the C ABI of every committed module into target/firmware/capi (stale files removed).
fn write_committed_c_abi(modules: &[ModuleSpec]) -> Result<PathBuf, Error> {
    let dir = project_root().join("target").join("firmware").join("capi");
    std::fs::create_dir_all(&dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let keep: Vec<String> = modules
        .iter()
        .flat_map(|m| {
            [
                format!("{}_capi.rs", m.name()),
                format!("quadcable_{}.h", m.name()),
            ]
        })
        .chain([ROLLED_FILE.to_string()])
        .collect();
    for entry in std::fs::read_dir(&dir).map_err(|e| format!("{}: {e}", dir.display()))? {
        let path = entry.map_err(|e| format!("{}: {e}", dir.display()))?.path();
        let name = path.file_name().and_then(|f| f.to_str()).unwrap_or("");
        if !keep.iter().any(|k| k == name) {
            std::fs::remove_file(&path)
                .map_err(|e| format!("cannot remove {}: {e}", path.display()))?;
        }
    }
    for &m in modules {
        let catalog = quadcable_codegen::crate_lib::crate_catalog()?;
        write_c_abi_files(m, false, &m.command(), &dir, catalog)?;
    }
    write_rolled(&dir)?;
    println!(
        "C ABI of {} committed module(s) and the rolled 3-link module in {}",
        modules.len(),
        dir.display()
    );
    Ok(dir)
}

/// The standalone module the no-panic proof mounts for the rolled forms, in the C ABI folder.
const ROLLED_FILE: &str = "rolled.rs";

/// Writes [`ROLLED_FILE`]: three links, every function, `jacobians`, `linearize`, `flat_map`,
/// `step` and `step_jacobian` rolled (`Rolling::Always`, their form above 20, 18, 22 and 33
/// links, which no committed module has), for `firmware/proof` to prove and run beside the
/// committed `links3`.
fn write_rolled(dir: &Path) -> Result<(), Error> {
    let opts = quadcable_codegen::Options {
        rolling: quadcable_codegen::budget::Rolling::Always,
        ..quadcable_codegen::Options::new(3)
    };
    let module = quadcable_codegen::generate(&opts)?;
    quadcable_codegen::ensure_file_contents(
        &dir.join(ROLLED_FILE),
        &module.source,
        false,
        "cargo xtask firmware",
    )?;
    Ok(())
}

/// Names of the public functions of the generated crate (`pub fn` and `pub const fn`).
fn generated_functions() -> Result<Vec<(String, String)>, Error> {
    let dir = project_root().join("generated").join("src");
    let mut names = Vec::new();
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().and_then(|e| e.to_str()) == Some("rs"))
        .collect();
    files.sort();
    for path in files {
        let text = std::fs::read_to_string(&path)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        let file = path
            .file_name()
            .and_then(|f| f.to_str())
            .unwrap_or("")
            .to_string();
        for line in text.lines() {
            let t = line.trim_start();
            let rest = t
                .strip_prefix("pub fn ")
                .or_else(|| t.strip_prefix("pub const fn "));
            if let Some(rest) = rest {
                let name: String = rest
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect();
                if !name.is_empty() && !names.iter().any(|(n, _)| *n == name) {
                    names.push((name, file.clone()));
                }
            }
        }
    }
    Ok(names)
}

/// The names listed in `COVERED` of firmware/proof/src/main.rs.
fn proof_covered(source: &str) -> Result<Vec<String>, Error> {
    let start = source
        .find("const COVERED")
        .ok_or("firmware/proof/src/main.rs has no `const COVERED` list")?;
    let rest = &source[start..];
    let open = rest.find('[').ok_or("malformed COVERED list")?;
    let rest = &rest[open..];
    let close = rest.find("];").ok_or("malformed COVERED list")?;
    Ok(rest[..close]
        .split('"')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect())
}

/// The public functions of the generated crate a declared function emits (its methods, its slice
/// entry point, the length functions of its slices): the no-panic proof calls every one through
/// the `FUNCTIONS` tables emitted from the same declarations.
pub fn declared_functions() -> Result<Vec<String>, Error> {
    use quadcable_codegen::crate_lib::{crate_catalog, SLICE_SUFFIX};
    let catalog = crate_catalog()?;
    let mut names = Vec::new();
    for f in &catalog.functions {
        names.extend(f.methods());
        names.push(format!("{}{SLICE_SUFFIX}", f.name));
        for record in f.args.iter().filter_map(|a| match a {
            quadcable_codegen::spec::Arg::Record(r) => Some(r.as_str()),
            _ => None,
        }) {
            names.extend(catalog.slices(record).into_iter().map(|(s, _)| s.len_fn));
        }
        names.extend(catalog.slices(&f.output).into_iter().map(|(s, _)| s.len_fn));
    }
    names.extend(catalog.slices("Params").into_iter().map(|(s, _)| s.len_fn));
    Ok(names)
}

/// Fails, naming the function, when a public generated function is missing from the proof.
fn check_proof_coverage() -> Result<(), Error> {
    let path = project_root()
        .join("firmware")
        .join("proof")
        .join("src")
        .join("main.rs");
    let source = std::fs::read_to_string(&path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let mut covered = proof_covered(&source)?;
    covered.extend(declared_functions()?);
    let missing: Vec<String> = generated_functions()?
        .into_iter()
        .filter(|(n, _)| !covered.contains(n))
        .map(|(n, f)| format!("`{n}` (generated/src/{f})"))
        .collect();
    if !missing.is_empty() {
        return Err(format!(
            "the no-panic proof does not call {}: it is no declared function's (which the proof \
             calls through the FUNCTIONS tables); call it in {} and list it in COVERED",
            missing.join(", "),
            path.display()
        )
        .into());
    }
    Ok(())
}

/// Fails unless generated/ is `#![no_std]`, allocation-free and depends on `libm` only.
fn check_generated_crate() -> Result<(), Error> {
    let dir = project_root().join("generated");
    let manifest = std::fs::read_to_string(dir.join("Cargo.toml"))
        .map_err(|e| format!("cannot read generated/Cargo.toml: {e}"))?;
    let mut section = String::new();
    for line in manifest.lines().map(str::trim) {
        if line.starts_with('[') {
            section = line.to_string();
            continue;
        }
        let is_dep_section = section.contains("dependencies");
        let key = line.split(['=', ' ', '.']).next().unwrap_or("");
        if is_dep_section && !key.is_empty() && !key.starts_with('#') && key != "libm" {
            return Err(format!(
                "generated/Cargo.toml: `{key}` in {section}; the generated crate may depend on \
                 libm only"
            )
            .into());
        }
    }
    let lib = std::fs::read_to_string(dir.join("src").join("lib.rs"))
        .map_err(|e| format!("cannot read generated/src/lib.rs: {e}"))?;
    if !lib.lines().any(|l| l.trim() == "#![no_std]") {
        return Err("generated/src/lib.rs is not #![no_std]".into());
    }
    let src = dir.join("src");
    for entry in std::fs::read_dir(&src).map_err(|e| format!("{}: {e}", src.display()))? {
        let path = entry.map_err(|e| format!("{}: {e}", src.display()))?.path();
        if path.extension().and_then(|e| e.to_str()) != Some("rs") {
            continue;
        }
        let text = std::fs::read_to_string(&path)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        if let Some(word) = ["extern crate alloc", "alloc::", "extern crate std", "std::"]
            .iter()
            .find(|w| text.contains(*w))
        {
            return Err(format!(
                "{} uses `{word}`: the generated code must not allocate or need std",
                path.display()
            )
            .into());
        }
    }
    Ok(())
}

fn cargo() -> Command {
    Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()))
}

fn firmware_manifest() -> PathBuf {
    project_root().join("firmware").join("Cargo.toml")
}

/// The folder of the firmware builds (separate from the workspace's: other flags, `panic=abort`).
fn firmware_target_dir() -> PathBuf {
    project_root().join("target").join("firmware")
}

fn host_triple() -> Result<String, Error> {
    let out = Command::new("rustc")
        .arg("-vV")
        .output()
        .map_err(|e| format!("cannot run rustc -vV: {e}"))?;
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines()
        .find_map(|l| l.strip_prefix("host: "))
        .map(str::to_string)
        .ok_or_else(|| "rustc -vV printed no host triple".into())
}

/// Whether the standard library of `target` is installed for the active toolchain.
fn target_installed(target: &str) -> bool {
    let Ok(out) = Command::new("rustc")
        .args(["--print", "target-libdir", "--target", target])
        .output()
    else {
        return false;
    };
    if !out.status.success() {
        return false;
    }
    let dir = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
    std::fs::read_dir(&dir).is_ok_and(|entries| {
        entries.filter_map(|e| e.ok()).any(|e| {
            let name = e.file_name();
            let name = name.to_string_lossy();
            name.starts_with("libcore-") && name.ends_with(".rlib")
        })
    })
}

/// Makes sure `target` is installed (trying `rustup target add` unless `no_install`); the reason
/// it is not, otherwise.
fn ensure_target(target: &str, no_install: bool) -> Result<(), String> {
    if target_installed(target) {
        return Ok(());
    }
    if no_install {
        return Err(format!(
            "target {target} is not installed (--no-install given; `rustup target add {target}`)"
        ));
    }
    println!("== rustup target add {target}");
    let mut child = match Command::new("rustup")
        .args(["target", "add", target])
        .spawn()
    {
        Ok(c) => c,
        Err(e) => {
            return Err(format!(
                "target {target} is not installed and rustup cannot be run ({e})"
            ))
        }
    };
    // Without network, rustup may retry for a long time: give it a bounded time.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(RUSTUP_TIMEOUT_S);
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break status,
            Ok(None) if std::time::Instant::now() < deadline => {
                std::thread::sleep(std::time::Duration::from_millis(200));
            }
            Ok(None) => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(format!(
                    "target {target} is not installed and `rustup target add {target}` did not \
                     finish within {RUSTUP_TIMEOUT_S} s"
                ));
            }
            Err(e) => return Err(format!("waiting for rustup failed: {e}")),
        }
    };
    if status.success() && target_installed(target) {
        Ok(())
    } else {
        Err(format!(
            "target {target} is not installed and `rustup target add {target}` failed ({status})"
        ))
    }
}

/// One cargo build of the firmware workspace: target, C ABI folder, flags, target folder.
struct FirmwareBuild<'a> {
    target: &'a str,
    capi_dir: &'a Path,
    /// `RUSTFLAGS` replacing the environment's (`None`: the environment's).
    rustflags: Option<&'a str>,
    target_dir: &'a Path,
}

impl FirmwareBuild<'_> {
    fn command(&self, packages: &[&str]) -> Command {
        let mut cmd = cargo();
        cmd.args(["build", "--release"])
            .arg("--manifest-path")
            .arg(firmware_manifest())
            .arg("--target-dir")
            .arg(self.target_dir)
            .arg("--target")
            .arg(self.target)
            .env("QUADCABLE_CAPI_DIR", self.capi_dir);
        for p in packages {
            cmd.args(["-p", p]);
        }
        if let Some(flags) = self.rustflags {
            cmd.env_remove("RUSTFLAGS")
                .env("CARGO_ENCODED_RUSTFLAGS", flags.replace(' ', "\x1f"));
            if flags.contains("-Z ") {
                // The one unstable flag this tool uses (see --compiler-stack-sizes).
                cmd.env("RUSTC_BOOTSTRAP", "1");
            }
        }
        cmd
    }

    /// Builds `packages`, echoing cargo's output; a failed link that needs the proof's symbol
    /// is reported as a failed no-panic proof, with the functions that still panic.
    fn run(&self, packages: &[&str]) -> Result<(), Error> {
        println!(
            "== cargo build --release --target {} -p {}{}",
            self.target,
            packages.join(" -p "),
            self.rustflags
                .filter(|f| !f.is_empty())
                .map(|f| format!("  (RUSTFLAGS: {f})"))
                .unwrap_or_default()
        );
        let mut child = self
            .command(packages)
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| format!("cannot run cargo: {e}"))?;
        let mut stderr = String::new();
        if let Some(pipe) = child.stderr.take() {
            use std::io::BufRead as _;
            for line in std::io::BufReader::new(pipe).lines() {
                let line = line.map_err(|e| format!("reading cargo's output: {e}"))?;
                eprintln!("{line}");
                stderr.push_str(&line);
                stderr.push('\n');
            }
        }
        let status = child
            .wait()
            .map_err(|e| format!("waiting for cargo: {e}"))?;
        if status.success() {
            return Ok(());
        }
        if stderr.contains(PROOF_SYMBOL) {
            let diagnosis = self
                .diagnose_panics()
                .unwrap_or_else(|e| format!("(no diagnosis: {e})"));
            return Err(format!(
                "no-panic proof FAILED for {}: the link needs `{PROOF_SYMBOL}`, so a panic path \
                 (bounds check, unwrap, overflow, ...) survives in a release build of a function \
                 that firmware/proof calls. Functions of the project that call a panic \
                 function:\n{diagnosis}",
                self.target
            )
            .into());
        }
        Err(format!("cargo build for {} failed ({status})", self.target).into())
    }

    /// The functions of the project's crates that still call a panic function, read from the
    /// static library built with the same flags.
    fn diagnose_panics(&self) -> Result<String, Error> {
        let status = self
            .command(&["quadcable-staticlib"])
            .arg("-q")
            .status()
            .map_err(|e| format!("cannot run cargo: {e}"))?;
        if !status.success() {
            return Err(format!("building the static library failed ({status})").into());
        }
        let out = Command::new(build_analyzer()?)
            .arg(self.staticlib())
            .arg("--panic-paths")
            .output()
            .map_err(|e| format!("cannot run the analyzer: {e}"))?;
        Ok(String::from_utf8_lossy(&out.stdout).trim_end().to_string())
    }

    /// The static library this build produces.
    fn staticlib(&self) -> PathBuf {
        self.target_dir
            .join(self.target)
            .join("release")
            .join("libquadcable.a")
    }
}

/// Builds the analyzer (a host tool of the firmware workspace) and returns its path.
fn build_analyzer() -> Result<PathBuf, Error> {
    let status = cargo()
        .args(["build", "--release", "-q", "-p", "quadcable-fw-analyze"])
        .arg("--manifest-path")
        .arg(firmware_manifest())
        .arg("--target-dir")
        .arg(firmware_target_dir())
        .status()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    if !status.success() {
        return Err(format!("building the analyzer failed ({status})").into());
    }
    Ok(firmware_target_dir()
        .join("release")
        .join("quadcable-fw-analyze"))
}

fn modules_filter(all: &[ModuleSpec], links: Option<usize>) -> Result<Vec<ModuleSpec>, Error> {
    let Some(n) = links else {
        return Ok(all.to_vec());
    };
    if n == 0 || n > MAX_LINKS {
        return Err(format!("--links must be in 1..={MAX_LINKS}, got {n}").into());
    }
    let chosen: Vec<ModuleSpec> = all.iter().copied().filter(|m| m.links == n).collect();
    if chosen.is_empty() {
        let names: Vec<String> = all.iter().map(ModuleSpec::name).collect();
        return Err(format!(
            "no generated module for {n} links (have {}); create one with \
             `cargo xtask gen --links {n}`",
            names.join(", ")
        )
        .into());
    }
    Ok(chosen)
}

/// `cargo xtask firmware --host-proof`: build the proof for the host and run it.
fn host_proof(links: Option<usize>) -> Result<(), Error> {
    let all = committed_modules()?;
    modules_filter(&all, links)?;
    check_generated_crate()?;
    check_proof_coverage()?;
    let capi = write_committed_c_abi(&all)?;
    let host = host_triple()?;
    let target_dir = firmware_target_dir();
    let build = FirmwareBuild {
        target: &host,
        capi_dir: &capi,
        rustflags: None,
        target_dir: &target_dir,
    };
    build.run(&["quadcable-no-panic-proof"])?;
    let exe = firmware_target_dir()
        .join(&host)
        .join("release")
        .join("quadcable-no-panic-proof");
    let status = Command::new(&exe)
        .status()
        .map_err(|e| format!("cannot run {}: {e}", exe.display()))?;
    if !status.success() {
        return Err(format!(
            "{} linked (no panic path) but its run failed ({status}): an output was not finite \
             or a status code was wrong",
            exe.display()
        )
        .into());
    }
    println!(
        "no-panic link proof ({host}): OK: every generated function of {} module(s), the flat \
         entry points and the C ABI wrappers linked without a panic handler and ran",
        all.len()
    );
    Ok(())
}

/// `cargo xtask firmware`: the cross build and the size and stack report.
fn cross_report(args: &FirmwareArgs) -> Result<Outcome, Error> {
    let all = committed_modules()?;
    let chosen = modules_filter(&all, args.links)?;
    if !args.target.starts_with("thumb") {
        return Err(format!(
            "--target {}: the stack analysis reads Thumb code; use a thumb* target",
            args.target
        )
        .into());
    }
    check_generated_crate()?;
    check_proof_coverage()?;
    let capi = write_committed_c_abi(&all)?;
    if let Err(why) = ensure_target(&args.target, args.no_install) {
        return Ok(Outcome::Skipped(format!(
            "{why}; no code size or stack report, no no-panic proof on {}",
            args.target
        )));
    }
    let mut flags = Vec::new();
    if let Some(cpu) = &args.target_cpu {
        if cpu.is_empty() || cpu.contains(char::is_whitespace) {
            return Err(format!("--target-cpu {cpu:?} is not a CPU name").into());
        }
        flags.push(format!("-C target-cpu={cpu}"));
    }
    // The compiler's stack sizes change the flags of every crate: a separate folder keeps the
    // default build's artifacts.
    let target_dir = if args.compiler_stack_sizes {
        flags.push("-Z emit-stack-sizes".to_string());
        firmware_target_dir().join("stack-sizes")
    } else {
        firmware_target_dir()
    };
    let flags = flags.join(" ");
    let build = FirmwareBuild {
        target: &args.target,
        capi_dir: &capi,
        rustflags: Some(&flags),
        target_dir: &target_dir,
    };
    // The report first (it is useful even when the proof fails), then the proof's link.
    build.run(&["quadcable-staticlib"])?;
    let analyzer = build_analyzer()?;
    let names: Vec<String> = chosen.iter().map(ModuleSpec::name).collect();
    // The functions of the report: every declared function with a C form, in order.
    let functions: Vec<String> = quadcable_codegen::crate_lib::crate_catalog()?
        .functions
        .iter()
        .filter(|f| f.forms.c_abi)
        .map(|f| f.name.clone())
        .collect();
    let status = Command::new(&analyzer)
        .arg(build.staticlib())
        .arg("--modules")
        .arg(names.join(","))
        .arg("--functions")
        .arg(functions.join(","))
        .arg("--title")
        .arg(format!(
            "{}{}, release (opt-level 3, panic=abort)",
            args.target,
            args.target_cpu
                .as_deref()
                .map(|c| format!(" -C target-cpu={c}"))
                .unwrap_or_default()
        ))
        .status()
        .map_err(|e| format!("cannot run {}: {e}", analyzer.display()))?;
    let proof = build.run(&["quadcable-no-panic-proof"]);
    if !status.success() {
        return Err(format!("the size and stack analysis failed ({status})").into());
    }
    proof?;
    println!(
        "no-panic link proof ({}): OK: firmware/proof linked without a panic handler",
        args.target
    );
    Ok(Outcome::Done)
}

/// `cargo xtask firmware --c-vectors FILE --cases ...`: the reference vectors of tests/c, written
/// by the `quadcable-c-vectors` binary of the tests crate (it links the reference and the
/// generated code, which this task runner never does), taken from the workspace's test build.
fn c_vectors(cases: &[PathBuf], out: &Path) -> Result<(), Error> {
    let exe = crate::forward::test_build_executable("quadcable-c-vectors")?;
    let status = Command::new(&exe)
        .arg(out)
        .args(cases)
        .status()
        .map_err(|e| format!("cannot run {}: {e}", exe.display()))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("quadcable-c-vectors failed ({status})").into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use quadcable_codegen::ScalarType;

    #[test]
    fn the_proof_calls_every_generated_function() {
        check_proof_coverage().unwrap();
    }

    #[test]
    fn the_generated_crate_is_no_std_and_depends_on_libm_only() {
        check_generated_crate().unwrap();
    }

    #[test]
    fn covered_list_is_parsed() {
        let src = "x\nconst COVERED: &[&str] = &[\n    \"new\", \"jacobians\",\n];\n";
        assert_eq!(proof_covered(src).unwrap(), ["new", "jacobians"]);
        assert!(proof_covered("fn main() {}").is_err());
    }

    #[test]
    fn link_filter_names_the_missing_module() {
        let all = [ModuleSpec {
            links: 3,
            scalar: ScalarType::F64,
        }];
        assert_eq!(modules_filter(&all, Some(3)).unwrap().len(), 1);
        let err = modules_filter(&all, Some(4)).unwrap_err().to_string();
        assert!(err.contains("cargo xtask gen --links 4"), "{err}");
        let err = modules_filter(&all, Some(0)).unwrap_err().to_string();
        assert!(err.contains("1..=64"), "{err}");
    }
}
