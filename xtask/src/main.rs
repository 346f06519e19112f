//! `cargo xtask`: the developers' task runner. `gen`, `bench` and `firmware` run here; `eval`,
//! `verify`, `gains`, `sim`, `flat` and `plan` are the user commands of the `quadcable` binary (crate
//! `quadcable-cli`), which this runs with the same arguments, stdout and exit code.

mod arch;
mod bench;
mod firmware;
mod forward;
mod gen;
mod paths;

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
    /// Generate link-count-specialized dynamics and Jacobian code.
    Gen(gen::GenArgs),
    /// Benchmarks (divan) and instruction counts (callgrind): table, JSON rows, SVG plot, CI gate.
    Bench(bench::BenchArgs),
    /// Cross-build for Cortex-M: code size, stack, the no-panic link proof, C ABI test vectors.
    Firmware(firmware::FirmwareArgs),
    /// Check the crate graph against the rules of docs/architecture.md (exit 1 on a forbidden
    /// arrow).
    Arch(arch::ArchArgs),
    /// Evaluate the forward dynamics of cases in the case-JSON format (`quadcable eval`).
    #[command(disable_help_flag = true)]
    Eval(forward::Forward),
    /// Cross-check the generated code against the reference model and physical laws
    /// (`quadcable verify`).
    #[command(disable_help_flag = true)]
    Verify(forward::Forward),
    /// Linearized model, controllability, closed-loop spectrum and LQR gains (`quadcable gains`).
    #[command(disable_help_flag = true)]
    Gains(forward::Forward),
    /// Closed-loop simulation of a scenario: trajectory CSV, the paper's figures, summary
    /// (`quadcable sim`).
    #[command(disable_help_flag = true)]
    Sim(forward::Forward),
    /// The flat map along a payload trajectory: state, inputs, tensions (`quadcable flat`).
    #[command(disable_help_flag = true)]
    Flat(forward::Forward),
    /// A payload path through waypoints: durations, cost, feasibility, the trajectory JSON and
    /// figures (`quadcable plan`).
    #[command(disable_help_flag = true)]
    Plan(forward::Forward),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Gen(args) => gen::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Arch(args) => arch::run(args),
        Command::Firmware(args) => return firmware::run(args),
        Command::Eval(args) => return args.run("eval"),
        Command::Verify(args) => return args.run("verify"),
        Command::Gains(args) => return args.run("gains"),
        Command::Sim(args) => return args.run("sim"),
        Command::Flat(args) => return args.run("flat"),
        Command::Plan(args) => return args.run("plan"),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::FAILURE
        }
    }
}
