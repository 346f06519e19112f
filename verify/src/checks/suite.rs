//! The checks of the dynamics run together, as `quadcable verify` runs them per link count.

use super::dynamics::check_forward_dynamics;
use super::energy::check_energy;
use super::jacobians::{check_jacobians, check_linearization};
use super::proposition2::check_proposition2;
use super::row::CheckRow;
use super::subject::{sample_cases, Subject};
use crate::linear::prop2::paper_params;

/// Every check, with `cases` random cases for the dynamics and fewer for the costlier ones.
pub fn run_all(subject: &dyn Subject, cases: usize, seed: u64) -> Vec<CheckRow> {
    let n = subject.links();
    let sample = sample_cases(n, cases.max(1), seed);
    let few = &sample[..(cases / 8).clamp(2, sample.len())];
    let mut rows = check_forward_dynamics(subject, &sample);
    let mut params = vec![paper_params(n)];
    params.extend(few.iter().map(|(p, _, _)| p.clone()));
    rows.push(check_proposition2(subject, &params));
    rows.push(check_jacobians(subject, few));
    rows.push(check_linearization(subject, &few[..few.len().min(4)]));
    rows.extend(check_energy(subject, few));
    rows
}
