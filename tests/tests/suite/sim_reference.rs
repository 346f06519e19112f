//! The simulator against the independent trajectory reference of
//! `quadcable_verify::checks::simulator` (the classical RK4 on the ambient coordinates of the
//! reference dense dynamics, five times finer, tolerance from step halving): the paper's
//! five-link example from tilted, tumbling and swinging starts, closed loop through the
//! generated controller and zero input, on the generated and on the reference dynamics, over a
//! longer horizon than `quadcable verify` uses; and an attitude increment applied in the wrong
//! frame is rejected. The tracking loop (a time-dependent field) keeps the simulator's order and
//! its hold holds fresh commands (`simulator (tracking)`, `simulator (hold)`).

use quadcable_cli::subjects::{simulator_rows_of, SimSubject, SIM_CHECK_DT};
use quadcable_sim::fault::{with_fault, IntegratorFault};
use quadcable_sim::plant::{Controller, Implementation};
use quadcable_verify::checks::{check_simulator, simulator, Simulator};

fn row(imp: Implementation, ctl: Controller, t: f64) -> quadcable_verify::checks::CheckRow {
    let sim = SimSubject::from_scenario("paper-n5", imp, ctl).unwrap();
    let starts = simulator::starts(sim.params().links());
    check_simulator("simulator", &sim, &starts, t, SIM_CHECK_DT)
}

#[test]
fn the_simulator_matches_the_independent_reference() {
    for (imp, ctl, t) in [
        (Implementation::Generated, Controller::Proposed, 1.0),
        (Implementation::Generated, Controller::ZeroInput, 1.0),
        (Implementation::Reference, Controller::ZeroInput, 0.5),
    ] {
        let r = row(imp, ctl, t);
        eprintln!("{} {}: {r:?}", imp.name(), ctl.name());
        assert!(
            r.passed && r.cases == 3,
            "{} {}: {:?}",
            imp.name(),
            ctl.name(),
            r.failure
        );
    }
}

#[test]
fn an_attitude_update_in_the_wrong_frame_is_rejected() {
    for ctl in [Controller::Proposed, Controller::ZeroInput] {
        let r = with_fault(IntegratorFault::LeftAttitudeUpdate, || {
            row(Implementation::Generated, ctl, 0.5)
        });
        assert!(!r.passed, "{}: the frame error passed: {r:?}", ctl.name());
        assert!(
            r.max_error > 1e3,
            "{}: margin only {}",
            ctl.name(),
            r.max_error
        );
    }
}

#[test]
fn the_tracking_loop_keeps_the_order_and_the_hold_its_commands() {
    for r in simulator_rows_of(&["simulator (tracking)", "simulator (hold)"]) {
        eprintln!("{}: {r:?}", r.function);
        assert!(r.passed && r.cases >= 2, "{}: {:?}", r.function, r.failure);
    }
}
