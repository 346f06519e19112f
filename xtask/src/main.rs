//! `cargo xtask`: the project's command line (evaluation, generation, verification).

mod eval;
mod gains;
mod gen;
#[cfg(feature = "generated")]
mod verify;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "xtask", about = "quadcable developer and user commands")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Evaluate the forward dynamics of cases in the case-JSON format.
    Eval(eval::EvalArgs),
    /// Generate link-count-specialized dynamics and Jacobian code.
    Gen(gen::GenArgs),
    /// Linearized model, controllability, closed-loop spectrum and LQR gains.
    Gains(gains::GainsArgs),
    /// Cross-check the generated code against the reference model and physical laws.
    #[cfg(feature = "generated")]
    Verify(verify::VerifyArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Eval(args) => eval::run(args),
        Command::Gen(args) => gen::run(args),
        Command::Gains(args) => gains::run(args),
        #[cfg(feature = "generated")]
        Command::Verify(args) => verify::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::FAILURE
        }
    }
}
