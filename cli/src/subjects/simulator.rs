//! The simulator of `quadcable-sim` (fixed-step RKMK4 on the closed loop of a scenario) as a
//! subject of the independent trajectory check and of the hold check.

use quadcable_sim::plant::{ClosedLoop, Controller, Implementation};
use quadcable_sim::run::{simulate, RunConfig};
use quadcable_sim::scenario::{self, Method};
use quadcable_verify::checks::{
    check_hold, check_simulator, check_simulator_clock, simulator, CheckRow, Simulator,
};
use quadcable_verify::{Input, Params, State};

/// A closed loop of the simulator.
pub struct SimSubject {
    cl: ClosedLoop,
    initial: State,
}

impl SimSubject {
    /// The committed scenario `name`'s model, gains and set point (or moving reference, for a
    /// tracking scenario), with `controller` on `implementation`.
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
        let cl = match &s.tracking {
            Some(tr) => cl.with_tracking(tr.clone()).map_err(|e| e.to_string())?,
            None => cl,
        };
        Ok(SimSubject {
            cl,
            initial: s.initial,
        })
    }

    /// The scenario's initial state.
    pub fn initial(&self) -> &State {
        &self.initial
    }

    fn run(
        &self,
        cl: &ClosedLoop,
        s0: &State,
        t: f64,
        dt: f64,
        every: f64,
    ) -> Result<Vec<quadcable_sim::run::Record>, String> {
        let cfg = RunConfig {
            t_final: t,
            method: Method::Rkmk4 { dt },
            sample_every: t,
            record_every: every,
            snapshot_times: Vec::new(),
        };
        Ok(simulate(cl, s0, &cfg, &mut |_| {})
            .map_err(|e| e.to_string())?
            .records)
    }
}

impl Simulator for SimSubject {
    fn params(&self) -> &Params {
        self.cl.params()
    }

    fn input(&self, t: f64, s: &State) -> Result<Input, String> {
        Ok(self.cl.control_at(t, s).map_err(|e| e.to_string())?.input())
    }

    fn simulate(&self, s0: &State, t: f64, dt: f64) -> Result<State, String> {
        let records = self.run(&self.cl, s0, t, dt, t)?;
        match records.last() {
            Some(r) if (r.t - t).abs() <= 1e-12 * t.max(1.0) => Ok(r.state.clone()),
            _ => Err(format!("the run did not end at t = {t}")),
        }
    }

    fn held(
        &self,
        s0: &State,
        t: f64,
        dt: f64,
        period: f64,
    ) -> Result<Vec<(f64, State, Input)>, String> {
        let cl = self.cl.clone().with_control_period(Some(period));
        Ok(self
            .run(&cl, s0, t, dt, period)?
            .into_iter()
            .map(|r| (r.t, r.state, r.command.input()))
            .collect())
    }
}

/// Horizon and step of the simulator rows of `quadcable verify`.
pub const SIM_CHECK_T: f64 = 0.4;
/// The simulator's step in those rows (the reference runs five times finer).
pub const SIM_CHECK_DT: f64 = 2e-3;
/// The hold period of `simulator (hold)` (s), two steps.
pub const HOLD_CHECK_PERIOD: f64 = 4e-3;

/// The starts of `simulator (tracking)` and `simulator (hold)`: the offset start of
/// `lissajous-n5-offset` (at rest, 0.36 m off its reference) and the same tilted by the
/// swinging start of the set-point rows.
pub fn tracking_starts(sim: &SimSubject) -> Vec<(&'static str, State)> {
    let mut swinging = sim.initial().clone();
    let swing = &simulator::starts(sim.params().links())[2].1;
    swinging.q.clone_from(&swing.q);
    swinging.omega.clone_from(&swing.omega);
    vec![
        ("offset", sim.initial().clone()),
        ("offset, swinging", swinging),
    ]
}

fn setup_failure(function: &str, n: usize, e: String) -> CheckRow {
    CheckRow {
        function: function.to_string(),
        n,
        cases: 0,
        max_error: f64::NAN,
        median_error: f64::NAN,
        tolerance: 1.0,
        metric: "setup",
        passed: false,
        failure: Some(e),
    }
}

/// The simulator rows of `quadcable verify`, in order.
pub const SIMULATOR_ROWS: [&str; 4] = [
    "simulator (closed loop)",
    "simulator (zero input)",
    "simulator (tracking)",
    "simulator (hold)",
];

/// The simulator rows of `quadcable verify` ([`SIMULATOR_ROWS`]): the paper's five-link example
/// from tilted, tumbling and swinging starts, closed loop (generated code) and zero input over
/// 0.4 s; the tracking controller of `lissajous-n5-offset` (a time-dependent field) by the
/// clock's sharper model over 0.2 s; and its zero-order hold at 250 Hz over 0.2 s, bit for bit.
pub fn simulator_rows() -> Vec<CheckRow> {
    simulator_rows_of(&SIMULATOR_ROWS)
}

/// The rows of [`simulator_rows`] whose names are in `which` (a seeded fault runs those that can
/// see it).
pub fn simulator_rows_of(which: &[&str]) -> Vec<CheckRow> {
    let mut rows = Vec::new();
    for (function, controller) in [
        (SIMULATOR_ROWS[0], Controller::Proposed),
        (SIMULATOR_ROWS[1], Controller::ZeroInput),
    ] {
        if !which.contains(&function) {
            continue;
        }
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
            Err(e) => rows.push(setup_failure(function, 5, e)),
        }
    }
    let (tracking, hold) = (SIMULATOR_ROWS[2], SIMULATOR_ROWS[3]);
    if !(which.contains(&tracking) || which.contains(&hold)) {
        return rows;
    }
    match SimSubject::from_scenario(
        "lissajous-n5-offset",
        Implementation::Generated,
        Controller::Tracking,
    ) {
        Ok(sim) => {
            let starts = tracking_starts(&sim);
            if which.contains(&tracking) {
                rows.push(check_simulator_clock(
                    tracking,
                    &sim,
                    &starts,
                    SIM_CHECK_T / 2.0,
                    SIM_CHECK_DT,
                ));
            }
            if which.contains(&hold) {
                rows.push(check_hold(
                    hold,
                    &sim,
                    &starts,
                    SIM_CHECK_T / 2.0,
                    SIM_CHECK_DT,
                    HOLD_CHECK_PERIOD,
                ));
            }
        }
        Err(e) => {
            for f in [tracking, hold].into_iter().filter(|f| which.contains(f)) {
                rows.push(setup_failure(f, 5, e.clone()));
            }
        }
    }
    rows
}
