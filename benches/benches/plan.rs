//! Timing benchmarks (divan) of waypoint plans (`docs/planning.md`): the closed-form plan of 10
//! waypoints for n = 1, 3, 5, 8 (the target: under 50 ms at n = 5), the durations found
//! from limits with the generated flat map (n = 5), and one evaluation of the payload jets
//! (orders `0..=2n+4`) at a point of the plan. Run with `cargo bench -p quadcable-bench --bench
//! plan`.

use divan::{black_box, Bencher};
use quadcable_bench as qb;
use quadcable_plan::{allocate, Limits, Plan, Timing};
use quadcable_sim::waypoints::{generated_evaluator, LayoutOracle};

fn main() {
    divan::main();
}

/// The timing of the explicit plans: one second per segment.
fn times(count: usize) -> Vec<f64> {
    (0..count).map(|k| k as f64).collect()
}

/// The closed-form minimum-snap plan through 10 waypoints at given times.
#[divan::bench(args = [1, 3, 5, 8], min_time = 1, sample_size = 1)]
fn plan_solve(b: Bencher, n: usize) {
    let p = qb::plan_problem(n, 10, Timing::Times(times(10)));
    b.bench_local(|| black_box(Plan::new(black_box(&p)).expect("planned")));
}

/// Durations from limits (thrust in [2, 14] N, tensions >= 0.2 N, tilt <= 0.5 rad, |Omega| <=
/// 2 rad/s) for 10 waypoints, with the generated flat map: the hover check, the bracket, the
/// bisection to 0.1 %, a feasibility report (every segment at 4N + 1 times, refined) per trial.
#[divan::bench(args = [5], min_time = 2, sample_size = 1)]
fn plan_allocate(b: Bencher, n: usize) {
    let limits = Limits {
        thrust: Some([2.0, 14.0]),
        tension_min: Some(0.2),
        tilt_max: Some(0.5),
        omega_max: Some(2.0),
        heading_min: None,
    };
    let p = qb::plan_problem(n, 10, Timing::Limits { start: 0.0, limits });
    let params = qb::params(n);
    let heading = |_: f64| [[1.0, 0.0, 0.0], [0.0; 3], [0.0; 3]];
    let evaluate = generated_evaluator(n).expect("a generated module");
    let oracle = LayoutOracle::new(&params, Some(&heading), evaluate.as_ref());
    b.bench_local(|| black_box(allocate(black_box(&p), &oracle).expect("allocated")));
}

/// One evaluation of the payload jets (orders `0..=2n+4`) of the 10-waypoint plan.
#[divan::bench(args = [1, 3, 5, 8], min_time = 1, sample_size = 64)]
fn plan_jets(b: Bencher, n: usize) {
    let plan = Plan::new(&qb::plan_problem(n, 10, Timing::Times(times(10)))).expect("planned");
    let mut k = 0usize;
    b.bench_local(move || {
        k = (k + 1) % 1024;
        let t = 9.0 * k as f64 / 1024.0;
        black_box(plan.payload_jets(black_box(t), 2 * n + 4))
    });
}
