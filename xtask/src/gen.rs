//! `cargo xtask gen`: placeholder until written.
#[derive(clap::Args)]
pub struct GenArgs {}
pub fn run(_args: GenArgs) -> Result<(), Box<dyn std::error::Error>> {
    Err("gen is not implemented yet".into())
}
