//! The tests of `quadcable-cli`'s modules through its public API, linked as one test binary
//! (the command line end to end is tested by the workspace's `tests/` crate).

mod unit_eval;
mod unit_figures;
mod unit_gains;
mod unit_interpreter;
mod unit_progress;
mod unit_sim;
mod unit_sim_folder;
mod unit_verify;
