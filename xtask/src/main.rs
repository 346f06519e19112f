//! `cargo xtask`: the project's command line (evaluation, generation, verification).

mod bench;
mod eval;
mod firmware;
mod gains;
mod gen;
#[cfg(feature = "generated")]
mod sim;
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
    /// Benchmarks (divan) and instruction counts (callgrind): table, JSON rows, SVG plot, CI gate.
    Bench(bench::BenchArgs),
    /// Cross-build for Cortex-M: code size, stack, the no-panic link proof, C ABI test vectors.
    Firmware(firmware::FirmwareArgs),
    /// Linearized model, controllability, closed-loop spectrum and LQR gains.
    Gains(gains::GainsArgs),
    /// Cross-check the generated code against the reference model and physical laws.
    #[cfg(feature = "generated")]
    Verify(verify::VerifyArgs),
    /// Closed-loop simulation of a scenario: trajectory CSV, the paper's figures, summary.
    #[cfg(feature = "generated")]
    Sim(sim::SimArgs),
}

fn main() -> ExitCode {
    // Die quietly on a closed pipe (`cargo xtask eval case.json | head`), as Unix tools do,
    // instead of panicking inside `println!`.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Eval(args) => eval::run(args),
        Command::Gen(args) => gen::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Firmware(args) => return firmware::run(args),
        Command::Gains(args) => gains::run(args),
        #[cfg(feature = "generated")]
        Command::Verify(args) => verify::run(args),
        #[cfg(feature = "generated")]
        Command::Sim(args) => sim::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::FAILURE
        }
    }
}
