//! The generated flat maps and tracking controllers as subjects of
//! `quadcable_verify::checks::{flat, tracking}`: every `f64` module through `flat_map_flat` and
//! `track_flat`, the committed `f32` module through `Model::flat_map_with_status` (its
//! tracking controller is not checked), and the interpreter (in `interpreted.rs`); the rows
//! `quadcable verify` prints for them.

use quadcable_generated::FlatError;
use quadcable_verify::case::{flat_params, flat_state};
use quadcable_verify::checks::{
    check_f32_tracking, check_flat_f32, check_flat_floors, check_flat_heading_scale,
    check_flat_map, check_flat_rates, check_flat_residual, check_flat_round_trip,
    check_set_point_floors, check_tracking, check_tracking_floors, costly_cases, flat_cases,
    floor_cases, CheckRow, ControlOutput, ControlSubject, FlatCase, FlatSubject, FLAT_F32_TOL,
};
use quadcable_verify::control::flat_gains;
use quadcable_verify::flat::flat_map_len;
use quadcable_verify::linear::{AttitudeGains, Gains};
use quadcable_verify::{Params, State};

/// The compiled `f64` flat map and tracking controller for `n` links.
pub struct GeneratedFlat {
    /// Number of links.
    pub n: usize,
}

/// `out` when `result` is `Ok` or a degeneracy (a status in `out[0]`), else the error.
pub(super) fn with_status(
    result: Result<(), FlatError>,
    out: Vec<f64>,
) -> Result<Vec<f64>, String> {
    match result {
        Ok(())
        | Err(FlatError::Slack(_) | FlatError::ThrustDegenerate | FlatError::HeadingDegenerate) => {
            Ok(out)
        }
        Err(e) => Err(format!("{e:?}")),
    }
}

impl FlatSubject for GeneratedFlat {
    fn links(&self) -> usize {
        self.n
    }
    fn flat_map(&self, p: &Params, payload: &[f64], b1d: &[f64]) -> Result<Vec<f64>, String> {
        let mut out = vec![0.0; quadcable_generated::flat_map_len(self.n)];
        let r = quadcable_generated::flat_map_flat(self.n, &flat_params(p), payload, b1d, &mut out);
        with_status(r, out)
    }
    fn track(
        &self,
        p: &Params,
        gains: &Gains,
        att: &AttitudeGains,
        reference: &[f64],
        s: &State,
    ) -> Result<ControlOutput, String> {
        let mut out = [0.0; quadcable_generated::CONTROL_LEN];
        quadcable_generated::track_flat(
            self.n,
            &flat_params(p),
            &flat_state(s),
            &flat_gains(gains, att),
            reference,
            &mut out,
        )
        .map_err(|e| format!("{e:?}"))?;
        Ok(super::control::decode(&out))
    }
}

/// The committed single-precision 5-link flat map, evaluated from `f64` data and widened back
/// into the `56 + 19n` layout.
pub struct GeneratedFlatF32;

impl FlatSubject for GeneratedFlatF32 {
    fn links(&self) -> usize {
        quadcable_generated::links5_f32::LINKS
    }
    fn unit_roundoff(&self) -> f64 {
        f64::from(f32::EPSILON) / 2.0
    }
    fn flat_map(&self, p: &Params, payload: &[f64], b1d: &[f64]) -> Result<Vec<f64>, String> {
        use quadcable_generated::links5_f32 as m;
        let model = super::control::f32_params_model(p)?;
        if payload.len() != 3 * (m::FLAT_ORDER + 1) || b1d.len() != 9 {
            return Err(format!(
                "{} payload and {} heading numbers, expected {} and 9",
                payload.len(),
                b1d.len(),
                3 * (m::FLAT_ORDER + 1)
            ));
        }
        let jets = m::FlatInput {
            payload: core::array::from_fn(|k| core::array::from_fn(|c| payload[3 * k + c] as f32)),
            b1d: core::array::from_fn(|k| core::array::from_fn(|c| b1d[3 * k + c] as f32)),
        };
        let (flat, status) = model.flat_map_with_status(&jets);
        let code = match status {
            Ok(()) => 0.0,
            Err(m::FlatMapError::ThrustDegenerate) => 1.0,
            Err(m::FlatMapError::HeadingDegenerate) => 2.0,
            Err(m::FlatMapError::Slack { link }) => 3.0 + link as f64,
        };
        let w = |v: &[f32]| v.iter().map(|&x| f64::from(x)).collect::<Vec<f64>>();
        let s = &flat.state;
        let mut out = vec![code];
        out.extend(w(&s.x));
        out.extend(w(&s.v));
        out.extend(w(s.r.as_flattened()));
        out.extend(w(&s.big_omega));
        out.extend(w(s.q.as_flattened()));
        out.extend(w(s.omega.as_flattened()));
        out.push(f64::from(flat.input.f));
        out.extend(w(&flat.input.moment));
        out.extend(w(&flat.tension));
        out.extend(w(&flat.big_omega_dot));
        let r = &flat.reference;
        out.extend(w(r.x.as_flattened()));
        out.extend(w(r.q.as_flattened().as_flattened()));
        out.extend(w(r.a.as_flattened()));
        out.extend(w(r.b1d.as_flattened()));
        debug_assert_eq!(out.len(), flat_map_len(m::LINKS));
        Ok(out)
    }
    fn track(
        &self,
        p: &Params,
        gains: &Gains,
        att: &AttitudeGains,
        reference: &[f64],
        s: &State,
    ) -> Result<ControlOutput, String> {
        use quadcable_generated::links5_f32 as m;
        let (model, gains) = super::control::f32_model(p, gains, att)?;
        let n = m::LINKS;
        if reference.len() != 30 + 12 * n {
            return Err(format!(
                "{} reference numbers, expected {}",
                reference.len(),
                30 + 12 * n
            ));
        }
        let at = |k: usize| -> [f32; 3] { core::array::from_fn(|c| reference[3 * k + c] as f32) };
        let reference = m::Reference {
            x: core::array::from_fn(at),
            q: core::array::from_fn(|i| core::array::from_fn(|k| at(4 + 4 * i + k))),
            a: core::array::from_fn(|k| at(4 + 4 * n + k)),
            b1d: core::array::from_fn(|k| at(7 + 4 * n + k)),
        };
        let state = crate::generated_state!(links5_f32, f32, s);
        Ok(super::control::f32_output(
            &model.track(&gains, &reference, &state),
        ))
    }
}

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
    let subject = GeneratedFlat { n };
    let set = flat_case_set(n, cases, seeds);
    let trip = round_trip_cases(n, seeds[0]);
    let mut rows = flat_rows(&subject, &set, Some((&trip, ROUND_TRIP_HORIZON)));
    rows.extend(tracking_rows(
        &subject,
        &super::GeneratedControl { n },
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
        check_flat_f32(&GeneratedFlatF32, &set, FLAT_F32_TOL),
        check_f32_tracking(&GeneratedFlatF32, &GeneratedFlat { n }, 4 * cases, seeds[0]),
    ]
}
