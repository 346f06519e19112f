//! `quadcable verify --seeded-faults`: the checks are shown to bite. Each seeded fault of the
//! generator (`quadcable_codegen::Fault`) is traced, run through every check by the interpreter,
//! and must be rejected by the check that owns it ([`Fault::owner`]), not merely by some row.
//! The table gives, per fault, its owner, every row that rejected it, and the owner's margin
//! (its worst error over its tolerance: above 1 is a rejection).

use quadcable_codegen::Fault;
use quadcable_verify::checks::{run_all, CheckRow};
use serde::Serialize;

use crate::subjects::Interpreted;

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
    Fault::ALL
        .iter()
        .map(|&fault| {
            let rows = fault_rows(fault, cases, seed);
            detection(fault, &rows)
        })
        .collect()
}

/// The rows of every check on the faulty trace.
pub fn fault_rows(fault: Fault, cases: usize, seed: u64) -> Vec<CheckRow> {
    let subject = Interpreted::with_fault(FAULT_LINKS, fault);
    run_all(&subject, cases, seed)
}

/// The verdict on one fault from the rows its trace produced.
pub fn detection(fault: Fault, rows: &[CheckRow]) -> Detection {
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
    let table = detections(cases, seed);
    if json {
        for d in &table {
            println!("{}", serde_json::to_string(d)?);
        }
    } else {
        println!(
            "{:<32} {:<22} {:<6} {:>10}  caught by",
            "fault (n = 3)", "owning check", "owner", "margin"
        );
        for d in &table {
            let margin = d.margin.map_or("-".to_string(), |m| format!("{m:.2e}"));
            println!(
                "{:<32} {:<22} {:<6} {:>10}  {}",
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
        Err(format!("{} seeded fault(s) escaped their owning check", table.len() - caught).into())
    }
}
