//! The checks of the dynamics run together, as `quadcable verify` runs them per link count: the
//! case sets of a [`Suite`] (drawn from one or more seeds), its rows, and every case that failed
//! a row ([`FailingCase`]), for the case files `quadcable verify` keeps.

use super::dynamics::check_forward_dynamics;
use super::energy::check_energy;
use super::jacobians::{check_jacobians, check_jacobians_near_folded, check_linearization};
use super::proposition2::check_proposition2;
use super::row::CheckRow;
use super::subject::{near_folded_cases, sample_cases, Subject};
use crate::case::json::{Case, CaseJson};
use crate::linear::prop2::paper_params;
use crate::model::{Input, Params, State};
use crate::strategies::hanging_equilibrium;

/// Fewest cases, per seed, of every costly check (Jacobians, near-folded Jacobians,
/// linearization, energy and constraints, Proposition 2 beside the paper's parameters).
pub const MIN_COSTLY_CASES: usize = 16;

/// Cases per seed of the costly checks when the forward dynamics gets `cases`: a quarter of them,
/// at least [`MIN_COSTLY_CASES`].
pub fn costly_cases(cases: usize) -> usize {
    (cases / 4).max(MIN_COSTLY_CASES)
}

type Drawn = (Params, State, Input);

/// One check of the suite: which function runs on which case set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// Forward dynamics and tensions on the sample.
    Dynamics,
    /// Proposition 2 at the hanging equilibrium of the paper's and the costly cases' parameters.
    Proposition2,
    /// Jacobians against f64 differences of the dense reference, costly cases.
    Jacobians,
    /// Jacobians against the double-double reference, near-folded cases.
    NearFolded,
    /// The linearization, costly cases.
    Linearization,
    /// Energy and constraints along the flow, costly cases.
    Energy,
}

/// The rows of [`Suite::run`], in order: what a caller looking for one row can tell without a
/// run (a test compares them with one).
pub const SUITE_ROWS: [&str; 8] = [
    "forward_dynamics",
    "tensions",
    "proposition 2",
    "jacobians",
    "jacobians (near-folded)",
    "linearize",
    "energy (f = 0, M = 0)",
    "constraints (f = 0, M = 0)",
];

const PARTS: [Part; 6] = [
    Part::Dynamics,
    Part::Proposition2,
    Part::Jacobians,
    Part::NearFolded,
    Part::Linearization,
    Part::Energy,
];

/// The case sets of every check for one link count, drawn from each seed in turn: `cases` random
/// cases ([`sample_cases`]) for the forward dynamics, the first [`costly_cases`] of them for the
/// costly checks, as many near-folded cases ([`near_folded_cases`]), and for Proposition 2 the
/// paper's parameters and those of the costly cases.
#[derive(Clone, Debug)]
pub struct Suite {
    n: usize,
    seeds: Vec<u64>,
    /// The sampled flight cases, in order.
    pub sample: Vec<Drawn>,
    costly: Vec<Drawn>,
    /// The near-folded cases, in order.
    pub folded: Vec<Drawn>,
    params: Vec<Params>,
}

/// The rows of one run of a [`Suite`], in order, and which check made each (for
/// [`Suite::failing_cases`]).
#[derive(Clone, Debug)]
pub struct SuiteRun {
    /// The rows of the verification table.
    pub rows: Vec<CheckRow>,
    parts: Vec<Part>,
}

/// One case that failed a row: the row, the check's account of the failure, and the case in the
/// case-JSON format (`quadcable eval` reads it).
#[derive(Clone, Debug, PartialEq)]
pub struct FailingCase {
    /// The row's `function`.
    pub function: String,
    /// Number of links.
    pub n: usize,
    /// What went wrong (the check's message for this case alone).
    pub what: String,
    /// The case: the one the check's message names when it names one (the energy check's
    /// initial state with zero input, say), else the case drawn.
    pub case: CaseJson,
}

impl Suite {
    /// The case sets for `n` links, `cases` forward-dynamics cases per seed, drawn from every
    /// distinct seed of `seeds` in order.
    pub fn new(n: usize, cases: usize, seeds: &[u64]) -> Suite {
        let mut distinct: Vec<u64> = Vec::with_capacity(seeds.len());
        for &s in seeds {
            if !distinct.contains(&s) {
                distinct.push(s);
            }
        }
        let (cases, costly) = (cases.max(1), costly_cases(cases));
        let mut suite = Suite {
            n,
            seeds: distinct,
            sample: Vec::new(),
            costly: Vec::new(),
            folded: Vec::new(),
            params: vec![paper_params(n)],
        };
        for &seed in &suite.seeds {
            let drawn = sample_cases(n, cases.max(costly), seed);
            suite
                .sample
                .extend_from_slice(&drawn[..cases.min(drawn.len())]);
            suite
                .costly
                .extend_from_slice(&drawn[..costly.min(drawn.len())]);
            suite.folded.extend(near_folded_cases(n, costly, seed));
        }
        suite
            .params
            .extend(suite.costly.iter().map(|(p, _, _)| p.clone()));
        suite
    }

    /// The distinct seeds the cases were drawn from, in order.
    pub fn seeds(&self) -> &[u64] {
        &self.seeds
    }

    /// Runs every check on `subject` (which must have the suite's link count).
    pub fn run(&self, subject: &dyn Subject) -> SuiteRun {
        let mut run = SuiteRun {
            rows: Vec::new(),
            parts: Vec::new(),
        };
        for part in PARTS {
            let rows = self.check(part, subject, None);
            run.parts.extend(std::iter::repeat_n(part, rows.len()));
            run.rows.extend(rows);
        }
        run
    }

    /// The rows of [`Suite::run`] up to the first check that has a row named `row` (every row
    /// when none has).
    pub fn run_until(&self, subject: &dyn Subject, row: &str) -> Vec<CheckRow> {
        let mut rows = Vec::new();
        for part in PARTS {
            rows.extend(self.check(part, subject, None));
            if rows.iter().any(|r| r.function == row) {
                break;
            }
        }
        rows
    }

    /// Every case that fails a failed row of `run` (a run of this suite on `subject`): each case
    /// of the row's check is checked alone again, and those whose row fails are returned with the
    /// check's message. Nothing is rerun for a passing row.
    pub fn failing_cases(&self, subject: &dyn Subject, run: &SuiteRun) -> Vec<FailingCase> {
        let mut out = Vec::new();
        for part in PARTS {
            let failed: Vec<&str> = run
                .rows
                .iter()
                .zip(&run.parts)
                .filter(|(r, p)| **p == part && !r.passed)
                .map(|(r, _)| r.function.as_str())
                .collect();
            if failed.is_empty() {
                continue;
            }
            for k in 0..self.count(part) {
                for row in self.check(part, subject, Some(k)) {
                    if row.passed || !failed.contains(&row.function.as_str()) {
                        continue;
                    }
                    let what = row.failure.clone().unwrap_or_default();
                    let case = case_in(&what).unwrap_or_else(|| self.drawn(part, k));
                    out.push(FailingCase {
                        function: row.function,
                        n: self.n,
                        what,
                        case,
                    });
                }
            }
        }
        out
    }

    fn count(&self, part: Part) -> usize {
        match part {
            Part::Dynamics => self.sample.len(),
            Part::Proposition2 => self.params.len(),
            Part::Jacobians | Part::Linearization | Part::Energy => self.costly.len(),
            Part::NearFolded => self.folded.len(),
        }
    }

    /// Case `k` of `part`'s set in the case-JSON format.
    pub fn drawn(&self, part: Part, k: usize) -> CaseJson {
        let (params, state, input) = match part {
            Part::Dynamics => self.sample[k].clone(),
            Part::Proposition2 => {
                let (s, u) = hanging_equilibrium(&self.params[k]);
                (self.params[k].clone(), s, u)
            }
            Part::Jacobians | Part::Linearization | Part::Energy => self.costly[k].clone(),
            Part::NearFolded => self.folded[k].clone(),
        };
        Case {
            params,
            state,
            input,
        }
        .to_json()
    }

    /// The rows of `part` on its whole case set, or on its case `only` alone.
    fn check(&self, part: Part, subject: &dyn Subject, only: Option<usize>) -> Vec<CheckRow> {
        fn pick<T>(all: &[T], only: Option<usize>) -> &[T] {
            match only {
                Some(k) => &all[k..=k],
                None => all,
            }
        }
        match part {
            Part::Dynamics => check_forward_dynamics(subject, pick(&self.sample, only)),
            Part::Proposition2 => vec![check_proposition2(subject, pick(&self.params, only))],
            Part::Jacobians => vec![check_jacobians(subject, pick(&self.costly, only))],
            Part::NearFolded => vec![check_jacobians_near_folded(
                subject,
                pick(&self.folded, only),
            )],
            Part::Linearization => vec![check_linearization(subject, pick(&self.costly, only))],
            Part::Energy => check_energy(subject, pick(&self.costly, only)),
        }
    }
}

impl FailingCase {
    /// The first failing case of a row from its `failure` message (the case JSON the checks
    /// append to it); `None` for a passing row or a message without a case.
    pub fn of_row(row: &CheckRow) -> Option<FailingCase> {
        let what = row.failure.as_ref().filter(|_| !row.passed)?;
        Some(FailingCase {
            function: row.function.clone(),
            n: row.n,
            what: what.clone(),
            case: case_in(what)?,
        })
    }

    /// The file name of the `k`-th failing case of its row: `<function>-n<n>-<k>.json`, the
    /// function's name lower-cased with every run of other characters than letters and digits
    /// made one `-` (`jacobians-near-folded-n5-0.json`).
    pub fn file_name(&self, k: usize) -> String {
        let mut slug = String::new();
        for ch in self.function.chars() {
            if ch.is_ascii_alphanumeric() {
                slug.push(ch.to_ascii_lowercase());
            } else if !slug.is_empty() && !slug.ends_with('-') {
                slug.push('-');
            }
        }
        let slug = slug.trim_end_matches('-');
        format!("{slug}-n{}-{k}.json", self.n)
    }
}

/// The first case-JSON object embedded in `text` (the checks end their messages with one).
fn case_in(text: &str) -> Option<CaseJson> {
    text.match_indices('{').find_map(|(i, _)| {
        serde_json::Deserializer::from_str(&text[i..])
            .into_iter::<CaseJson>()
            .next()
            .and_then(Result::ok)
    })
}

/// Every check on `cases` random cases drawn from `seed` (a [`Suite`] of one seed); the costly
/// checks get [`costly_cases`] of them.
pub fn run_all(subject: &dyn Subject, cases: usize, seed: u64) -> Vec<CheckRow> {
    Suite::new(subject.links(), cases, &[seed])
        .run(subject)
        .rows
}
