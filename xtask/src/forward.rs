//! The user commands (`eval`, `verify`, `gains`, `sim`, `flat`), run through the `quadcable`
//! binary: `cargo xtask eval ARGS` is `quadcable eval ARGS`, built in release by cargo on first
//! use, with the caller's working directory, standard streams and exit code.

use std::ffi::OsString;
use std::process::{Command, ExitCode};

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
