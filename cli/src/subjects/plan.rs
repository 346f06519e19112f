//! The rows of waypoint plans: the plan crate's plans by their laws, and its feasibility
//! reports, computed with the subject's flat map (`quadcable_sim::waypoints::LayoutOracle` over
//! the subject), against the independent flat map.

use quadcable_plan::{report, Limits, Margins, Report};
use quadcable_sim::waypoints::LayoutOracle;
use quadcable_verify::checks::{
    check_plan_continuity, check_plan_derivatives, check_plan_feasibility, check_plan_scaling,
    check_plan_waypoints, plan_cases, plan_jets, CheckRow, FlatSubject, PlanCase,
};

/// Plan cases per link count and seed: each feasibility report samples every segment at
/// `4N + 1` times (`N = 4n + 17`) and the check four times as densely.
pub fn plan_case_count(cases: usize) -> usize {
    (cases / 16).clamp(2, 8)
}

/// The report of a case with the subject's flat map, the default margins.
pub fn subject_report(subject: &dyn FlatSubject, c: &PlanCase) -> Result<Report, String> {
    let evaluate =
        |_: &[f64], payload: &[f64], b1d: &[f64; 9]| subject.flat_map(&c.params, payload, b1d);
    let heading = |t: f64| c.heading.jets(t);
    let oracle = LayoutOracle::new(&c.params, Some(&heading), &evaluate);
    let hover = quadcable_plan::hover(c.waypoints.problem(), &oracle).map_err(|e| e.to_string())?;
    Ok(report(
        c.plan(),
        &oracle,
        &Margins::resolve(&Limits::default(), &hover),
    ))
}

/// Every plan row for a subject of `n` links.
pub fn plan_rows(subject: &dyn FlatSubject, cases: usize, seed: u64) -> Vec<CheckRow> {
    let n = subject.links();
    let set = plan_cases(n, plan_case_count(cases), seed);
    let mut reported = Vec::new();
    let mut reports = Vec::new();
    let mut failed = None;
    for c in &set {
        match subject_report(subject, c) {
            Ok(r) => {
                reported.push(c.clone());
                reports.push(r);
            }
            Err(e) => failed = Some(format!("{e}; case {}", c.json())),
        }
    }
    let mut feasibility = check_plan_feasibility(&reported, &reports);
    if let Some(e) = failed {
        feasibility.passed = false;
        feasibility.failure.get_or_insert(e);
    }
    vec![
        check_plan_waypoints(&plan_jets, &set),
        check_plan_continuity(&plan_jets, &set),
        check_plan_derivatives(&plan_jets, &set),
        feasibility,
        check_plan_scaling(subject, &|p, k| p.scaled(k), &set),
    ]
}
