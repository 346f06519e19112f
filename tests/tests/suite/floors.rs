//! The degeneracy floors of every committed flat map and both controllers probed on both sides
//! (`quadcable_verify::checks::floors`: cases at half and twice each floor, the status and every
//! output finite), and the rows shown to bite: a controller whose floor is three times too high
//! or too low, or whose heading floor is absolute (also the seeded `heading_floor_absolute`), is
//! rejected.

use nalgebra::Vector3;
use quadcable_cli::faults::{detection, Seeded, FAULT_LINKS};
use quadcable_cli::subjects::{Generated, Interpreted};
use quadcable_codegen::Fault;
use quadcable_generated::AVAILABLE_LINKS;
use quadcable_verify::checks::{
    check_flat_floors, check_set_point_floors, check_tracking_floors, floor_cases, CheckRow,
    ControlOutput, ControlStatus, ControlSubject,
};
use quadcable_verify::linear::{AttitudeGains, Gains};
use quadcable_verify::{Params, State};

const SEED: u64 = 20261222;

fn params_of(cases: &[(Params, Gains, AttitudeGains)]) -> Vec<Params> {
    cases.iter().map(|c| c.0.clone()).collect()
}

#[test]
fn every_committed_module_answers_both_sides_of_every_floor() {
    for &n in AVAILABLE_LINKS {
        let cases = floor_cases(n, SEED);
        let rows: Vec<CheckRow> = vec![
            check_flat_floors(&Generated { n }, &params_of(&cases)),
            check_tracking_floors(&Generated { n }, &cases),
            check_set_point_floors(&Generated { n }, &cases),
        ];
        // 2 ratios x (all at once, one alone, 3 heading scales) for the flat map; 2 x (|A|, 3
        // heading scales) for each controller.
        for (r, per) in rows.iter().zip([10, 8, 8]) {
            assert!(
                r.passed && r.cases == per * cases.len(),
                "n = {n}: {} ({} cases): {:?}",
                r.function,
                r.cases,
                r.failure
            );
        }
    }
}

/// The committed controller with its status recomputed by another floor: `|A| < thrust M00 g`
/// refused, and the heading refused when `|b3c x b1d| < heading |b1d|` (relative) or `< heading`
/// (absolute).
struct Floored {
    n: usize,
    thrust: f64,
    heading: f64,
    absolute: bool,
}

impl ControlSubject for Floored {
    fn links(&self) -> usize {
        self.n
    }
    fn control(
        &self,
        p: &Params,
        gains: &Gains,
        att: &AttitudeGains,
        x_d: &Vector3<f64>,
        b1d: &Vector3<f64>,
        s: &State,
    ) -> Result<ControlOutput, String> {
        let mut out = Generated { n: self.n }.control(p, gains, att, x_d, b1d, s)?;
        let m00g = (p.m + p.mi.iter().sum::<f64>()) * p.g;
        let sine = (-out.a / out.a.norm()).cross(b1d).norm();
        let floor = if self.absolute {
            self.heading
        } else {
            self.heading * b1d.norm()
        };
        out.status = if out.a.norm() < self.thrust * m00g {
            ControlStatus::ThrustDegenerate
        } else if sine < floor {
            ControlStatus::HeadingDegenerate
        } else {
            ControlStatus::Ok
        };
        Ok(out)
    }
}

#[test]
fn a_floor_moved_by_three_or_made_absolute_is_rejected() {
    let n = 3;
    let cases = floor_cases(n, SEED);
    let right = Floored {
        n,
        thrust: 1e-6,
        heading: 1e-6,
        absolute: false,
    };
    assert!(check_set_point_floors(&right, &cases).passed);
    let wrong = [
        ("thrust floor 3e-6", 3e-6, 1e-6, false),
        ("thrust floor 3.3e-7", 1e-6 / 3.0, 1e-6, false),
        ("heading floor 3e-6", 1e-6, 3e-6, false),
        ("heading floor 3.3e-7", 1e-6, 1e-6 / 3.0, false),
        ("absolute heading floor 1e-6", 1e-6, 1e-6, true),
    ];
    for (what, thrust, heading, absolute) in wrong {
        let subject = Floored {
            n,
            thrust,
            heading,
            absolute,
        };
        let r = check_set_point_floors(&subject, &cases);
        eprintln!("{what}: {}", r.failure.as_deref().unwrap_or("passed"));
        assert!(!r.passed, "{what} passed: {r:?}");
    }
}

/// The seeded `heading_floor_absolute` (the controllers' heading floor not scaled by `|b1d|`,
/// the same for a unit heading) is rejected by `control: floors`, and the correct trace passes.
#[test]
fn the_absolute_heading_floor_is_rejected_by_the_floor_rows() {
    let fault = Fault::HeadingFloorAbsolute;
    let cases = floor_cases(FAULT_LINKS, SEED);
    let rows = |s: &Interpreted| {
        vec![
            check_set_point_floors(s, &cases),
            check_tracking_floors(s, &cases),
        ]
    };
    let faulty = rows(&Interpreted::with_fault(FAULT_LINKS, fault));
    let d = detection(Seeded::Generator(fault), &faulty);
    eprintln!(
        "{} owner {} margin {:?}, rejected by {:?}",
        d.fault, d.owner, d.margin, d.caught_by
    );
    assert!(d.caught_by_owner, "{faulty:?}");
    for r in rows(&Interpreted::new(FAULT_LINKS)) {
        assert!(r.passed, "{}: {:?}", r.function, r.failure);
    }
}
