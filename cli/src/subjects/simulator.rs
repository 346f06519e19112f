//! The simulator of `quadcable-sim` (fixed-step RKMK4 on the closed loop of a scenario) as a
//! subject of the independent trajectory check.

use quadcable_sim::plant::{ClosedLoop, Controller, Implementation};
use quadcable_sim::run::{simulate, RunConfig};
use quadcable_sim::scenario::{self, Method};
use quadcable_verify::checks::{check_simulator, simulator, CheckRow, Simulator};
use quadcable_verify::{Input, Params, State};

/// A closed loop of the simulator.
pub struct SimSubject {
    cl: ClosedLoop,
}

impl SimSubject {
    /// The committed scenario `name`'s model, gains and set point, with `controller` on
    /// `implementation`.
    pub fn from_scenario(
        name: &str,
        implementation: Implementation,
        controller: Controller,
    ) -> Result<SimSubject, String> {
        let s = scenario::load(name).map_err(|e| e.to_string())?;
        let cl = ClosedLoop::new(
            &s.params,
            &s.gains,
            &s.attitude,
            s.x_d,
            s.b1d,
            implementation,
            controller,
        )
        .map_err(|e| e.to_string())?;
        Ok(SimSubject { cl })
    }
}

impl Simulator for SimSubject {
    fn params(&self) -> &Params {
        self.cl.params()
    }

    fn input(&self, s: &State) -> Result<Input, String> {
        Ok(self.cl.control(s).map_err(|e| e.to_string())?.input())
    }

    fn simulate(&self, s0: &State, t: f64, dt: f64) -> Result<State, String> {
        let cfg = RunConfig {
            t_final: t,
            method: Method::Rkmk4 { dt },
            sample_every: t,
            record_every: t,
            snapshot_times: Vec::new(),
        };
        let tr = simulate(&self.cl, s0, &cfg, &mut |_| {}).map_err(|e| e.to_string())?;
        match tr.records.last() {
            Some(r) if (r.t - t).abs() <= 1e-12 * t.max(1.0) => Ok(r.state.clone()),
            _ => Err(format!("the run did not end at t = {t}")),
        }
    }
}

/// Horizon and step of the simulator rows of `quadcable verify`.
pub const SIM_CHECK_T: f64 = 0.4;
/// The simulator's step in those rows (the reference runs five times finer).
pub const SIM_CHECK_DT: f64 = 2e-3;

/// The simulator rows of `quadcable verify`: the paper's five-link example from tilted,
/// tumbling and swinging starts, closed loop (generated code) and zero input.
pub fn simulator_rows() -> Vec<CheckRow> {
    let mut rows = Vec::new();
    for (function, controller) in [
        ("simulator (closed loop)", Controller::Proposed),
        ("simulator (zero input)", Controller::ZeroInput),
    ] {
        match SimSubject::from_scenario("paper-n5", Implementation::Generated, controller) {
            Ok(sim) => {
                let starts = simulator::starts(sim.params().links());
                rows.push(check_simulator(
                    function,
                    &sim,
                    &starts,
                    SIM_CHECK_T,
                    SIM_CHECK_DT,
                ));
            }
            Err(e) => rows.push(CheckRow {
                function: function.to_string(),
                n: 5,
                cases: 0,
                max_error: f64::NAN,
                median_error: f64::NAN,
                tolerance: 1.0,
                metric: "setup",
                passed: false,
                failure: Some(e),
            }),
        }
    }
    rows
}
