//! The generated flat maps against the independent map of `quadcable_verify::flat` and the laws
//! of `quadcable_verify::checks::flat` (equations of motion at the flat state, its time
//! derivatives, a round trip through the reference dynamics), the `f32` module within its
//! stated bound, and the checks shown to bite: perturbed flat maps and the seeded faults
//! `flat_jet_term`, `flat_link_mass_1e-6` and `flat_heading_acceleration` are rejected by the
//! rows that own them.

use quadcable_cli::faults::{detection, Seeded, FAULT_LINKS};
use quadcable_cli::subjects::{flat_case_set, flat_rows, Generated, GeneratedF32, Interpreted};
use quadcable_codegen::Fault;
use quadcable_generated::AVAILABLE_LINKS;
use quadcable_verify::checks::{
    check_flat_f32, check_flat_map, check_flat_rates, check_flat_residual, check_flat_round_trip,
    flat_cases, rounding_tolerance, CheckRow, ControlOutput, FlatSubject, FLAT_F32_TOL,
};
use quadcable_verify::flat::offsets;
use quadcable_verify::linear::{AttitudeGains, Gains};
use quadcable_verify::{Params, State};

const SEED: u64 = 20261217;
const CASES: usize = 16;

fn report(r: &CheckRow) {
    eprintln!(
        "n = {} {:<16} cases {:>3} max {:.2e} / tol {:.0e} = {:.1e}",
        r.n,
        r.function,
        r.cases,
        r.max_error,
        r.tolerance,
        r.max_error / r.tolerance
    );
}

#[test]
fn every_committed_flat_map_passes() {
    for &n in AVAILABLE_LINKS {
        let cases = flat_cases(n, CASES, SEED);
        assert_eq!(cases.len(), CASES);
        for r in flat_rows(&Generated { n }, &cases, None) {
            report(&r);
            assert!(r.passed, "n = {n}: {} failed: {:?}", r.function, r.failure);
            assert!(
                r.max_error <= r.tolerance / 100.0,
                "n = {n}: {} only {}",
                r.function,
                r.max_error
            );
        }
    }
}

/// The round trip's cases: a seed whose first cases take few RK4 steps (5465 at `n = 1`, 3796
/// at `n = 3` at the first level; `SEED` draws a fast circle of 23555 at `n = 1`).
const ROUND_TRIP_SEED: u64 = 20261221;

#[test]
fn the_flat_inputs_drive_the_payload_along_the_trajectory() {
    for n in [1, 3] {
        let r = check_flat_round_trip(&Generated { n }, &flat_cases(n, 1, ROUND_TRIP_SEED), 5.0);
        report(&r);
        assert!(r.passed && r.cases == 1, "n = {n}: {:?}", r.failure);
    }
}

#[test]
fn the_f32_flat_map_is_within_its_bound() {
    let count = std::env::var("QUADCABLE_F32_FLAT_CASES")
        .map_or(8 * CASES, |v| v.parse().unwrap_or(8 * CASES));
    let cases = flat_cases(5, count, SEED);
    let r = check_flat_f32(&GeneratedF32, &cases, FLAT_F32_TOL);
    report(&r);
    let mut each: Vec<f64> = cases
        .iter()
        .map(|c| check_flat_f32(&GeneratedF32, std::slice::from_ref(c), FLAT_F32_TOL).max_error)
        .collect();
    each.sort_by(f64::total_cmp);
    let q = |f: f64| each[((each.len() - 1) as f64 * f) as usize];
    eprintln!(
        "f32 flat map over {} cases: median {:.2e}, p99 {:.2e}, max {:.2e}",
        each.len(),
        q(0.5),
        q(0.99),
        q(1.0)
    );
    assert!(r.passed, "{:?}", r.failure);
    // Twice the bound in the thrust is an error the row must see.
    let r = check_flat_f32(
        &Perturbed {
            inner: &GeneratedF32,
            perturb: |_, out| out[offsets::thrust(5)] *= 1.0 + 2.0 * FLAT_F32_TOL,
        },
        &cases,
        FLAT_F32_TOL,
    );
    assert!(!r.passed, "{r:?}");
}

/// A flat map with one deliberate error in its output.
struct Perturbed<'a> {
    inner: &'a dyn FlatSubject,
    perturb: fn(&Params, &mut Vec<f64>),
}

impl FlatSubject for Perturbed<'_> {
    fn links(&self) -> usize {
        self.inner.links()
    }
    fn unit_roundoff(&self) -> f64 {
        self.inner.unit_roundoff()
    }
    fn flat_map(&self, p: &Params, payload: &[f64], b1d: &[f64]) -> Result<Vec<f64>, String> {
        let mut out = self.inner.flat_map(p, payload, b1d)?;
        (self.perturb)(p, &mut out);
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
        self.inner.track(p, gains, att, reference, s)
    }
}

#[test]
fn perturbed_flat_maps_are_rejected_by_their_rows() {
    let n = 3;
    let inner = Generated { n };
    let cases = flat_cases(n, CASES, SEED);
    type Row = fn(&dyn FlatSubject, &[quadcable_verify::checks::FlatCase]) -> CheckRow;
    type Perturb = fn(&Params, &mut Vec<f64>);
    let perturbations: &[(&str, Row, Perturb)] = &[
        ("T_1 1e-8 too large", check_flat_residual, |_, o| {
            o[offsets::tension(3)] *= 1.0 + 1e-8
        }),
        ("M off by 1e-6 of |J|", check_flat_residual, |p, o| {
            o[offsets::moment(3)] += 1e-6 * p.j.symmetric_eigenvalues().max()
        }),
        ("ref q_1'' off by 1e-7 g", check_flat_rates, |p, o| {
            o[offsets::reference(3) + 12 + 6] += 1e-7 * p.g
        }),
        ("ref A'' off by 1e-6 M00 g", check_flat_map, |p, o| {
            o[offsets::reference(3) + 12 + 36 + 6] += 1e-6 * (p.m + p.mi.iter().sum::<f64>()) * p.g
        }),
        // Just above the rounding tolerance of n = 3 (8.9e-13 on the natural scales): twice it.
        ("f 1.8e-12 of itself too large", check_flat_map, |_, o| {
            o[offsets::thrust(3)] *= 1.0 + 2.0 * rounding_tolerance(3)
        }),
        (
            "T_1 1.8e-12 of itself too large",
            check_flat_residual,
            |_, o| o[offsets::tension(3)] *= 1.0 + 2.0 * rounding_tolerance(3),
        ),
    ];
    for &(what, row, perturb) in perturbations {
        let r = row(
            &Perturbed {
                inner: &inner,
                perturb,
            },
            &cases,
        );
        eprintln!(
            "{what}: {} margin {:.1e}",
            r.function,
            r.max_error / r.tolerance
        );
        assert!(
            !r.passed && r.max_error > r.tolerance,
            "{what} passed {}: {r:?}",
            r.function
        );
    }
    // A thrust 1e-9 of itself too large drifts the payload off the trajectory.
    let r = check_flat_round_trip(
        &Perturbed {
            inner: &Generated { n: 1 },
            perturb: |_, o| o[offsets::thrust(1)] *= 1.0 + 1e-9,
        },
        &flat_cases(1, 1, ROUND_TRIP_SEED),
        5.0,
    );
    eprintln!(
        "f 1e-9 too large: flat_round_trip margin {:.1e}",
        r.max_error / r.tolerance
    );
    assert!(!r.passed && r.max_error > r.tolerance, "{r:?}");
}

#[test]
fn the_flat_faults_are_rejected_by_their_owners() {
    for fault in [
        Fault::FlatJetTerm,
        Fault::FlatLinkMass,
        Fault::FlatHeadingAcceleration,
    ] {
        let subject = Interpreted::with_fault(FAULT_LINKS, fault);
        let rows = flat_rows(&subject, &flat_case_set(FAULT_LINKS, 32, &[SEED]), None);
        let d = detection(Seeded::Generator(fault), &rows);
        eprintln!(
            "{:<24} owner {:<14} margin {:?}, rejected by {:?}",
            d.fault, d.owner, d.margin, d.caught_by
        );
        assert!(
            d.caught_by_owner,
            "{} escaped {}: {rows:?}",
            d.fault, d.owner
        );
    }
    // The correct trace passes.
    let subject = Interpreted::new(FAULT_LINKS);
    for r in flat_rows(&subject, &flat_case_set(FAULT_LINKS, 32, &[SEED]), None) {
        assert!(r.passed, "{}: {:?}", r.function, r.failure);
    }
}

/// `flat_heading_acceleration` is invisible to the headings the checks drew before the heading
/// domain grew (constant or at a constant yaw rate, unit): there `b1d''` lies along `b1d` and
/// the normalization removes it (`flat_map` measures rounding); a yaw that accelerates shows it.
#[test]
fn the_heading_acceleration_needs_a_yaw_that_accelerates() {
    use quadcable_verify::trajectory::Heading;
    let subject = Interpreted::with_fault(FAULT_LINKS, Fault::FlatHeadingAcceleration);
    let cases = flat_cases(FAULT_LINKS, 48, SEED);
    let (accelerating, steady): (Vec<_>, Vec<_>) = cases
        .into_iter()
        .partition(|c| matches!(c.heading, Heading::YawSine { .. }));
    let steady: Vec<_> = steady.iter().map(|c| c.unscaled()).collect();
    let (a, b) = (
        check_flat_map(&subject, &accelerating),
        check_flat_map(&subject, &steady),
    );
    eprintln!(
        "flat_heading_acceleration: yaw_sine {} cases {:.1e} / {:.0e}, steady {} cases {:.1e}",
        a.cases, a.max_error, a.tolerance, b.cases, b.max_error
    );
    assert!(!a.passed && a.max_error > 1e6 * a.tolerance, "{a:?}");
    assert!(b.passed && b.max_error < 1e-13, "{b:?}");
}

/// The rolled flat map (the runtime's loops over links and jet orders, as in the modules above
/// 22 links), compiled at three links: bit for bit the committed unrolled `links3`, values and
/// status, over the check's cases (moving, yaw-accelerating and scaled headings) and degenerate
/// jets (hover, free fall, a heading along the thrust or zero).
#[test]
fn the_rolled_flat_map_is_the_unrolled_one_bit_for_bit() {
    use crate::links3_rolled as r;
    use quadcable_generated::links3 as u;
    let mut compared = 0;
    for c in flat_cases(u::LINKS, 64, SEED) {
        let p = &c.params;
        let j: [[f64; 3]; 3] = std::array::from_fn(|a| std::array::from_fn(|b| p.j[(a, b)]));
        let (mi, li) = (
            std::array::from_fn(|i| p.mi[i]),
            std::array::from_fn(|i| p.li[i]),
        );
        let rolled = r::Model::new(&r::Params {
            m: p.m,
            j,
            g: p.g,
            mi,
            li,
        })
        .expect("valid");
        let unrolled = u::Model::new(&u::Params {
            m: p.m,
            j,
            g: p.g,
            mi,
            li,
        })
        .expect("valid");
        let (payload, b1d) = (c.payload(c.t), c.b1d(c.t));
        let mut jets = vec![u::FlatInput {
            payload: std::array::from_fn(|k| std::array::from_fn(|a| payload[3 * k + a])),
            b1d: std::array::from_fn(|k| std::array::from_fn(|a| b1d[3 * k + a])),
        }];
        // Hover, free fall, a heading along the thrust, no heading.
        let mut rest = [[0.0; 3]; u::FLAT_ORDER + 1];
        rest[0] = jets[0].payload[0];
        let mut fall = rest;
        fall[2] = [0.0, 0.0, p.g];
        let e1 = [[1.0, 0.0, 0.0], [0.0; 3], [0.0; 3]];
        for (payload, b1d) in [
            (rest, e1),
            (fall, e1),
            (rest, [[0.0, 0.0, 1.0], [0.0; 3], [0.0; 3]]),
            (rest, [[0.0; 3]; 3]),
        ] {
            jets.push(u::FlatInput { payload, b1d });
        }
        for jet in jets {
            let (payload, b1d) = (jet.payload, jet.b1d);
            let got = rolled.flat_map_with_status(&r::FlatInput { payload, b1d });
            let want = unrolled.flat_map_with_status(&jet);
            // Debug prints every f64 so that it reads back to the same bits (and -0.0 as such).
            assert_eq!(format!("{got:?}"), format!("{want:?}"), "{c:?}");
            compared += 1;
        }
    }
    assert_eq!(compared, 64 * 5);
}
