//! `quadcable verify --seeded-faults`: the checks are shown to bite. Each seeded fault of the
//! generator (`quadcable_codegen::Fault`) is traced and run through every check by the
//! interpreter; each seeded fault of the simulator's integrator
//! (`quadcable_sim::fault::IntegratorFault`) is run through the simulator rows; each seeded
//! fault of the `f32` emission ([`F32Fault`], compiled by `build.rs`) is run through the `f32`
//! rows. Each must be
//! rejected by the check that owns it ([`Seeded::owner`]), not merely by some row.
//! The table gives, per fault, its owner, every row that rejected it, and the owner's margin
//! (its worst error over its tolerance: above 1 is a rejection).

use quadcable_codegen::Fault;
use quadcable_sim::fault::{with_fault, IntegratorFault};
use quadcable_verify::checks::{check_control, CheckRow, Suite, SUITE_ROWS};
use serde::Serialize;

use crate::subjects::{
    control_case_count, flat_case_set, flat_rows, library_with_fault, simulator_rows_of,
    tracking_rows, Interpreted, SIMULATOR_ROWS,
};

pub mod f32_constant;
pub use f32_constant::F32Fault;

/// A seeded fault of the generator or of the simulator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Seeded {
    /// A fault traced into the generator's model, linearization or controller.
    Generator(Fault),
    /// A fault of the simulator's integrator.
    Integrator(IntegratorFault),
    /// A fault of the `f32` emission, compiled by `build.rs`.
    F32(F32Fault),
}

impl Seeded {
    /// Every seeded fault, the generator's first.
    pub fn all() -> Vec<Seeded> {
        // The flat map's and the tracking controller's faults (`Fault::FLAT`), owned by the
        // flat and tracking rows, once each.
        let flat = Fault::FLAT.into_iter().filter(|f| !Fault::ALL.contains(f));
        let generator = Fault::ALL
            .into_iter()
            .chain(flat)
            .chain(Fault::DECLARED)
            .map(Seeded::Generator);
        generator
            .chain(IntegratorFault::ALL.into_iter().map(Seeded::Integrator))
            .chain(F32Fault::ALL.into_iter().map(Seeded::F32))
            .collect()
    }

    /// Its name in the table.
    pub fn name(self) -> &'static str {
        match self {
            Seeded::Generator(f) => f.name(),
            Seeded::Integrator(f) => f.name(),
            Seeded::F32(f) => f.name(),
        }
    }

    /// The row (`function` of `quadcable verify`) that must reject it.
    pub fn owner(self) -> &'static str {
        match self {
            Seeded::Generator(f) => f.owner(),
            Seeded::Integrator(f) => f.owner(),
            Seeded::F32(f) => f.owner(),
        }
    }

    /// The rows of every check that can see it, with the fault active.
    pub fn rows(self, cases: usize, seed: u64) -> Vec<CheckRow> {
        self.rows_until(cases, seed, None)
    }

    /// [`Seeded::rows`] up to the owner's row: the checks in the same order, each run only
    /// while the owner has no row yet, the reference suite only when it holds the owner's row
    /// ([`SUITE_ROWS`]). Enough to see whether the owner rejects the fault (the other rows
    /// that do are in [`Seeded::rows`]).
    pub fn owner_rows(self, cases: usize, seed: u64) -> Vec<CheckRow> {
        self.rows_until(cases, seed, Some(self.owner()))
    }

    fn rows_until(self, cases: usize, seed: u64, owner: Option<&str>) -> Vec<CheckRow> {
        match self {
            Seeded::Generator(fault) => {
                let subject = Interpreted::with_fault(FAULT_LINKS, fault);
                let suite = Suite::new(FAULT_LINKS, cases, &[seed]);
                let mut rows = match owner {
                    Some(row) if SUITE_ROWS.contains(&row) => suite.run_until(&subject, row),
                    Some(_) => Vec::new(),
                    None => suite.run(&subject).rows,
                };
                // The flat rows but the round trip (the interpreter is slow, and no fault is
                // its own), the tracking rows with the interpreter's set-point controller and
                // the checks of the declared functions on the fault's trace.
                let more: [&dyn Fn() -> Vec<CheckRow>; 4] = [
                    &|| check_control(&subject, control_case_count(cases), seed),
                    &|| flat_rows(&subject, &flat_case_set(FAULT_LINKS, cases, &[seed]), None),
                    &|| tracking_rows(&subject, &subject, cases, seed),
                    &|| library_with_fault(FAULT_LINKS, fault, 4, seed),
                ];
                for group in more {
                    if owner.is_some_and(|o| rows.iter().any(|r| r.function == o)) {
                        break;
                    }
                    rows.extend(group());
                }
                rows
            }
            // The rows that can see it: an integrator's frame error every set-point row, a
            // clock fault its own row.
            Seeded::Integrator(fault) => {
                let rows: &[&str] = match fault {
                    IntegratorFault::LeftAttitudeUpdate => &SIMULATOR_ROWS[..2],
                    other => &[other.owner()],
                };
                with_fault(fault, || simulator_rows_of(rows))
            }
            Seeded::F32(fault) => fault.rows(cases, seed),
        }
    }
}

/// Link count of the traced faults: the smallest at which every fault exists
/// (`SwappedLinkIndex` needs two links) and the chain has an interior link.
pub const FAULT_LINKS: usize = 3;

/// One line of the detection table.
#[derive(Clone, Debug, Serialize)]
pub struct Detection {
    /// The fault (`Fault::name`).
    pub fault: &'static str,
    /// The row that must reject it.
    pub owner: &'static str,
    /// Whether the owner rejected it.
    pub caught_by_owner: bool,
    /// Every row that rejected it.
    pub caught_by: Vec<String>,
    /// The owner's worst error over its tolerance (rejected above 1); `None` if no row of the
    /// owner's name ran.
    pub margin: Option<f64>,
}

/// Runs every seeded fault through the checks (`cases` cases, seed `seed`).
pub fn detections(cases: usize, seed: u64) -> Vec<Detection> {
    Seeded::all()
        .into_iter()
        .map(|fault| detection(fault, &fault.rows(cases, seed)))
        .collect()
}

/// The verdict on one fault from the rows it produced.
pub fn detection(fault: Seeded, rows: &[CheckRow]) -> Detection {
    let owner = fault.owner();
    let own = rows.iter().find(|r| r.function == owner);
    Detection {
        fault: fault.name(),
        owner,
        caught_by_owner: own.is_some_and(|r| !r.passed),
        caught_by: rows
            .iter()
            .filter(|r| !r.passed)
            .map(|r| r.function.clone())
            .collect(),
        margin: own.map(|r| {
            if r.max_error.is_nan() || r.failure.is_some() && r.max_error <= r.tolerance {
                // An evaluation error (non-finite output, refused case) is a rejection
                // without a finite margin.
                f64::INFINITY
            } else {
                r.max_error / r.tolerance
            }
        }),
    }
}

/// Prints the table (or JSON lines) and fails unless every fault was caught by its owner.
pub fn run(cases: usize, seed: u64, json: bool) -> Result<(), Box<dyn std::error::Error>> {
    let faults = Seeded::all();
    let table: Vec<Detection> = {
        let mut bar = crate::progress::Bar::new(true);
        faults
            .iter()
            .enumerate()
            .map(|(k, &fault)| {
                bar.update(fault.name(), k as f64 / faults.len() as f64);
                detection(fault, &fault.rows(cases, seed))
            })
            .collect()
    };
    if json {
        for d in &table {
            println!("{}", serde_json::to_string(d)?);
        }
    } else {
        println!(
            "{:<32} {:<24} {:<6} {:>10}  caught by",
            "fault", "owning check", "owner", "margin"
        );
        for d in &table {
            let margin = d.margin.map_or("-".to_string(), |m| format!("{m:.2e}"));
            println!(
                "{:<32} {:<24} {:<6} {:>10}  {}",
                d.fault,
                d.owner,
                if d.caught_by_owner { "yes" } else { "NO" },
                margin,
                d.caught_by.join(", ")
            );
        }
    }
    let caught = table.iter().filter(|d| d.caught_by_owner).count();
    eprintln!(
        "seeded faults caught by their owners: {caught}/{} ({:.0}%)",
        table.len(),
        100.0 * caught as f64 / table.len() as f64
    );
    if caught == table.len() {
        Ok(())
    } else {
        Err(format!(
            "{} seeded fault(s) escaped their owning check",
            table.len() - caught
        )
        .into())
    }
}
