//! The user commands (`eval`, `verify`, `gains`, `sim`, `flat`, `plan`), run through the `quadcable`
//! binary: `cargo xtask eval ARGS` is `quadcable eval ARGS`, built in release by cargo on first
//! use, with the caller's working directory, standard streams and exit code.

use std::ffi::OsString;
use std::path::PathBuf;
use std::process::{Command, ExitCode, Stdio};

use serde_json::Value;

/// Everything after the command name, passed through unparsed (`--help` included).
#[derive(clap::Args, Debug)]
pub struct Forward {
    /// Arguments of the `quadcable` command.
    #[arg(
        trailing_var_arg = true,
        allow_hyphen_values = true,
        value_name = "ARGS"
    )]
    args: Vec<OsString>,
}

impl Forward {
    /// Runs `quadcable <command> ARGS` and returns its exit code.
    pub fn run(&self, command: &str) -> ExitCode {
        let status = cargo_run("quadcable-cli", "quadcable")
            .arg(command)
            .args(&self.args)
            .status();
        exit_code(status, "quadcable")
    }
}

/// `cargo run --release -p PACKAGE --bin BIN --` on this workspace, from the caller's folder.
pub fn cargo_run(package: &str, bin: &str) -> Command {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let mut cmd = Command::new(cargo);
    cmd.arg("run")
        .arg("--release")
        .arg("--manifest-path")
        .arg(crate::paths::project_root().join("Cargo.toml"))
        .args(["--package", package, "--bin", bin, "--"]);
    cmd
}

/// The binary `bin` as `cargo test --workspace --release --no-run` builds it: cargo builds the
/// binaries of a package that has integration tests with them, with the features of the whole
/// workspace's test build, so after `cargo test --workspace --release` (as in CI) this compiles
/// nothing, where `cargo run -p` would rebuild its crates with other features.
pub fn test_build_executable(bin: &str) -> Result<PathBuf, String> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let out = Command::new(cargo)
        .args(["test", "--release", "--workspace", "--no-run"])
        .arg("--manifest-path")
        .arg(crate::paths::project_root().join("Cargo.toml"))
        .arg("--message-format=json-render-diagnostics")
        .stderr(Stdio::inherit())
        .output()
        .map_err(|e| format!("cannot run cargo test --no-run for {bin}: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "cargo test --workspace --release --no-run failed ({bin})"
        ));
    }
    executable_in(&String::from_utf8_lossy(&out.stdout), bin)
        .ok_or_else(|| format!("cargo reported no {bin} executable"))
}

/// The executable of binary target `bin` (not its test harness) in cargo's JSON messages.
pub fn executable_in(messages: &str, bin: &str) -> Option<PathBuf> {
    messages.lines().find_map(|line| {
        let v = serde_json::from_str::<Value>(line).ok()?;
        let is_bin = v.get("reason").and_then(Value::as_str) == Some("compiler-artifact")
            && v.pointer("/target/name").and_then(Value::as_str) == Some(bin)
            && v.pointer("/profile/test").and_then(Value::as_bool) == Some(false);
        let exe = v.get("executable").and_then(Value::as_str)?;
        is_bin.then(|| PathBuf::from(exe))
    })
}

/// The exit code of a child: its own, 1 if it could not start or was killed by a signal.
pub fn exit_code(status: std::io::Result<std::process::ExitStatus>, what: &str) -> ExitCode {
    match status {
        Ok(s) => match s.code() {
            Some(code) => ExitCode::from(u8::try_from(code).unwrap_or(1)),
            None => {
                eprintln!("error: {what} was stopped by a signal ({s})");
                ExitCode::FAILURE
            }
        },
        Err(e) => {
            eprintln!("error: cannot run cargo for {what}: {e}");
            ExitCode::FAILURE
        }
    }
}
