//! The rows of `quadcable verify` for the flat maps and tracking controllers
//! (`quadcable_verify::checks::{flat, tracking}`): every `f64` module, the committed `f32`
//! one and the interpreter, each the generic subject of its functions.

use quadcable_verify::checks::{
    check_f32_tracking, check_flat_f32, check_flat_floors, check_flat_heading_scale,
    check_flat_map, check_flat_rates, check_flat_residual, check_flat_round_trip,
    check_set_point_floors, check_tracking, check_tracking_floors, costly_cases, flat_cases,
    floor_cases, CheckRow, ControlSubject, FlatCase, FlatSubject, FLAT_F32_TOL,
};
use quadcable_verify::Params;

/// The flat cases of the rows for `n` links: [`costly_cases`]`(cases)` from each seed.
pub fn flat_case_set(n: usize, cases: usize, seeds: &[u64]) -> Vec<FlatCase> {
    seeds
        .iter()
        .flat_map(|&s| flat_cases(n, costly_cases(cases), s))
        .collect()
}

/// Cases and horizon of `flat_round_trip` for `n` links: two cases over 5 s up to three links,
/// one beyond (each step evaluates the flat map three times and the dense dynamics four, and the
/// step is halved until converged: about a second per case at `n = 8` compiled).
pub fn round_trip_cases(n: usize, seed: u64) -> Vec<FlatCase> {
    flat_cases(n, if n <= 3 { 2 } else { 1 }, seed)
}

/// Horizon of `flat_round_trip` (s).
pub const ROUND_TRIP_HORIZON: f64 = 5.0;

/// The flat rows for a subject of `n` links on `cases` (`flat_map`, `flat_map: heading scale`,
/// `flat_residual`, `flat_rates`), and `flat_round_trip` on `round_trip` over `horizon` seconds
/// when given.
pub fn flat_rows(
    subject: &dyn FlatSubject,
    cases: &[FlatCase],
    round_trip: Option<(&[FlatCase], f64)>,
) -> Vec<CheckRow> {
    let mut rows = vec![
        check_flat_map(subject, cases),
        check_flat_heading_scale(subject, cases),
        check_flat_residual(subject, cases),
        check_flat_rates(subject, cases),
    ];
    if let Some((trip, horizon)) = round_trip {
        rows.push(check_flat_round_trip(subject, trip, horizon));
    }
    rows
}

/// Every flat and tracking row of `quadcable verify` for the compiled `f64` module of `n` links.
pub fn compiled_flat_rows(n: usize, cases: usize, seeds: &[u64]) -> Vec<CheckRow> {
    let subject = super::Generated { n };
    let set = flat_case_set(n, cases, seeds);
    let trip = round_trip_cases(n, seeds[0]);
    let mut rows = flat_rows(&subject, &set, Some((&trip, ROUND_TRIP_HORIZON)));
    rows.extend(tracking_rows(
        &subject,
        &super::Generated { n },
        cases,
        seeds[0],
    ));
    rows
}

/// The tracking rows for a subject and the set-point controller of the same module, and the
/// degeneracy floors of the module's flat map and both controllers (`flat_map: floors`,
/// `tracking: floors`, `control: floors`).
pub fn tracking_rows(
    subject: &dyn FlatSubject,
    control: &dyn ControlSubject,
    cases: usize,
    seed: u64,
) -> Vec<CheckRow> {
    let mut rows = check_tracking(subject, control, super::control_case_count(cases), seed);
    let floors = floor_cases(subject.links(), seed);
    let params: Vec<Params> = floors.iter().map(|c| c.0.clone()).collect();
    rows.push(check_flat_floors(subject, &params));
    rows.push(check_tracking_floors(subject, &floors));
    rows.push(check_set_point_floors(control, &floors));
    rows
}

/// `flat_map (f32)` for the committed `f32` module: `4 * cases` flat cases of each seed.
pub fn flat_rows_f32(cases: usize, seeds: &[u64]) -> Vec<CheckRow> {
    let n = quadcable_generated::links5_f32::LINKS;
    let set: Vec<FlatCase> = seeds
        .iter()
        .flat_map(|&s| flat_cases(n, 4 * cases, s))
        .collect();
    vec![
        check_flat_f32(&super::GeneratedF32, &set, FLAT_F32_TOL),
        check_f32_tracking(
            &super::GeneratedF32,
            &super::Generated { n },
            4 * cases,
            seeds[0],
        ),
    ]
}
