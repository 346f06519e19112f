//! `cargo xtask eval`: placeholder until written.
#[derive(clap::Args)]
pub struct EvalArgs {}
pub fn run(_args: EvalArgs) -> Result<(), Box<dyn std::error::Error>> {
    Err("eval is not implemented yet".into())
}
