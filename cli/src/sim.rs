//! `quadcable sim` (and `cargo xtask sim`): closed-loop simulation of a scenario with the structure-preserving
//! integrator of `quadcable-sim` (CSV trajectory, SVG figures, summary table or JSON).

use std::path::PathBuf;

use quadcable_sim::plant::Implementation;
use quadcable_sim::report::{self, SimOptions};

const AFTER_HELP: &str = "\
SCENARIO is a committed name (paper-n5: Section V, five links; experiment-n1: Section VI in
simulation, Case II proposed against Case I payload-blind baseline) or a path to a scenario file:
case-JSON \"params\" and \"state\" (the initial state), \"gains\" {k_x, k_v, k_q[], k_omega[],
k_R_over_eps2, k_Omega_over_eps}, \"x_d\", \"b1d\", \"t_final\", optional \"controller\"
(\"proposed\" | \"baseline\" | \"zero_input\"), \"compare_controller\", \"impl\"
(\"generated\" | \"reference\"), \"dt\" (fixed-step RKMK4; without it the adaptive RKMK-DP5(4)
with \"rtol\", \"atol\"), \"record_every\", \"snapshot_times\" (docs/simulation.md).

Writes to DIR (default target/sim/NAME): trajectory.csv (and trajectory-<controller>.csv for the
comparison), fig2a-position.svg, fig2b-link-errors.svg, fig2c-angular-velocity.svg,
fig2d-force.svg (the paper's Fig. 2), fig3-snapshots.svg (Fig. 3), tensions.svg,
fig6-deflection.svg (with a comparison: Fig. 6) and summary.json. Prints the summary table, or
with --json one JSON object {summary: {final_position_error, final_e_q, final_e_omega,
final_e_R, min_tension, max_tension, settling_time}, samples: [{t, position_error, e_q,
e_omega, e_R, tension_min, tension_max, f}, ...], comparison?}. Settling time: the last time
|x - x_d| is above 2% of its peak over the run (null if still above at t_final). A minimum
tension <= 0 (slack cable) is reported as a warning. Exit code 1 on any error.";

/// Which implementation runs the dynamics and the proposed controller.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ImplArg {
    /// The generated code through its flat entry points (what firmware runs).
    Generated,
    /// The reference model and reference controller (slow; for cross-checks).
    Reference,
}

/// Arguments of `quadcable sim`.
#[derive(clap::Args, Debug)]
#[command(after_long_help = AFTER_HELP)]
pub struct SimArgs {
    /// A committed scenario name (paper-n5, experiment-n1) or a path to a scenario file.
    #[arg(value_name = "SCENARIO")]
    pub scenario: String,
    /// Duration in seconds (overrides the scenario's t_final).
    #[arg(long, value_name = "T")]
    pub t_final: Option<f64>,
    /// Output directory for the CSV and SVG files (default target/sim/NAME).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print one JSON object (summary and samples) instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Spacing of the reported samples in seconds (t = 0 and t_final always included).
    #[arg(long, value_name = "DT", default_value_t = 0.1)]
    pub sample_every: f64,
    /// Implementation (overrides the scenario's "impl").
    #[arg(long = "impl", value_name = "IMPL", value_enum)]
    pub implementation: Option<ImplArg>,
    /// Fixed-step RKMK4 with this step in seconds (overrides the scenario's integrator).
    #[arg(long, value_name = "DT")]
    pub dt: Option<f64>,
}

/// Runs the command: prints the table or the JSON on stdout, warnings on stderr.
pub fn run(args: SimArgs) -> Result<(), Box<dyn std::error::Error>> {
    let opts = SimOptions {
        scenario: args.scenario,
        t_final: args.t_final,
        out: args.out,
        json: args.json,
        sample_every: args.sample_every,
        implementation: args.implementation.map(|i| match i {
            ImplArg::Generated => Implementation::Generated,
            ImplArg::Reference => Implementation::Reference,
        }),
        dt: args.dt,
        progress: true,
    };
    let out = report::run(&opts)?;
    for w in &out.warnings {
        eprintln!("warning: {w}");
    }
    print!("{}", out.stdout);
    Ok(())
}
