//! `quadcable`: the user command line. Evaluates cases, verifies the generated code, analyses
//! gains, simulates scenarios, evaluates the flat map along payload trajectories and plans paths
//! through waypoints, on the user's own files from any folder. `cargo xtask eval`, `verify`,
//! `gains`, `sim`, `flat` and `plan` run this binary.

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use quadcable_cli::{eval, flat, gains, plan, sim, verify};

#[derive(Parser)]
#[command(
    name = "quadcable",
    version,
    about = "quadcable: verified quadrotor-with-cable dynamics"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Evaluate the forward dynamics of cases in the case-JSON format.
    Eval(eval::EvalArgs),
    /// Cross-check the generated code against the reference model and physical laws.
    Verify(verify::VerifyArgs),
    /// Linearized model, controllability, closed-loop spectrum and LQR gains.
    Gains(gains::GainsArgs),
    /// Closed-loop simulation of a scenario: trajectory CSV, the paper's figures, summary.
    Sim(sim::SimArgs),
    /// The flat map: state, inputs and tensions along a payload trajectory (trajectory-json.md).
    Flat(flat::FlatArgs),
    /// A payload path through waypoints: durations, cost, feasibility, trajectory JSON, figures.
    Plan(plan::PlanArgs),
}

fn main() -> ExitCode {
    // Die quietly on a closed pipe (`quadcable eval case.json | head`), as Unix tools do,
    // instead of panicking inside `println!`.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Eval(args) => eval::run(args),
        Command::Verify(args) => verify::run(args),
        Command::Gains(args) => gains::run(args),
        Command::Sim(args) => sim::run(args),
        Command::Flat(args) => flat::run(args),
        Command::Plan(args) => plan::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::from(quadcable_cli::exit_code(err.as_ref()))
        }
    }
}
