//! The tests of `checks::suite` (`verify/src/checks/suite.rs`), through its public API.

use quadcable_verify::case::json::parse_case_document;
use quadcable_verify::case::json::{Case, CaseJson};
use quadcable_verify::case::slice::slice_out;
use quadcable_verify::chart::ChartError;
use quadcable_verify::checks::row::CheckRow;
use quadcable_verify::checks::subject::Subject;
use quadcable_verify::checks::suite::*;
use quadcable_verify::model::{Input, Params, State};
use quadcable_verify::{dense, hp, numdiff};

/// The references as a subject: dense forward dynamics, double-double Jacobians, the
/// numerical linearization of the dense vector field; with `fault`, `xdd[0]` is off by
/// `1e-6 g` wherever `x[0] > 0`.
struct Reference {
    n: usize,
    fault: bool,
}

fn row_major(m: &nalgebra::DMatrix<f64>) -> Vec<f64> {
    (0..m.nrows())
        .flat_map(|r| (0..m.ncols()).map(move |c| m[(r, c)]))
        .collect()
}

impl Subject for Reference {
    fn links(&self) -> usize {
        self.n
    }
    fn accel(&self, p: &Params, s: &State, u: &Input) -> Result<Vec<f64>, String> {
        let mut a = dense::forward_dynamics(p, s, u)
            .map(|a| slice_out(&a))
            .map_err(|e| e.to_string())?;
        if self.fault && s.x[0] > 0.0 {
            a[0] += 1e-6 * p.g;
        }
        Ok(a)
    }
    fn jacobians(&self, p: &Params, s: &State, u: &Input) -> Result<(Vec<f64>, Vec<f64>), String> {
        let (js, ju) = hp::jacobians(p, s, u).map_err(|e| e.to_string())?;
        Ok((row_major(&js.value), row_major(&ju.value)))
    }
    fn linearize(&self, p: &Params, s: &State, u: &Input) -> Result<(Vec<f64>, Vec<f64>), String> {
        let model = |s: &State, u: &Input| {
            dense::forward_dynamics(p, s, u).map_err(|_| ChartError::NonFinite {
                coordinate: None,
                output: 0,
            })
        };
        let (a, b) = numdiff::linearization(model, s, u, &numdiff::Options::default())
            .map_err(|e| e.to_string())?;
        Ok((row_major(&a.value), row_major(&b.value)))
    }
}

fn row<'a>(run: &'a SuiteRun, function: &str) -> &'a CheckRow {
    run.rows
        .iter()
        .find(|r| r.function == function)
        .unwrap_or_else(|| panic!("no row {function}"))
}

#[test]
fn every_seed_adds_its_cases_and_repeated_seeds_count_once() {
    let suite = Suite::new(2, 8, &[1, 2, 1]);
    assert_eq!(suite.seeds(), &[1, 2]);
    let run = suite.run(&Reference { n: 2, fault: false });
    let cases = |f: &str| row(&run, f).cases;
    assert_eq!(cases("forward_dynamics"), 16);
    for f in [
        "jacobians",
        "jacobians (near-folded)",
        "linearize",
        "energy (f = 0, M = 0)",
        "constraints (f = 0, M = 0)",
    ] {
        assert_eq!(cases(f), 2 * MIN_COSTLY_CASES, "{f}");
    }
    assert_eq!(cases("proposition 2"), 1 + 2 * MIN_COSTLY_CASES);
    // The first seed's cases are those of a suite of that seed alone.
    let alone = Suite::new(2, 8, &[1]);
    assert_eq!(alone.sample[..], suite.sample[..8]);
    assert_eq!(alone.folded[..], suite.folded[..MIN_COSTLY_CASES]);
    // The reference passes, so there is no failing case to keep.
    for r in &run.rows {
        assert!(r.passed, "{r:?}");
    }
    assert!(suite
        .failing_cases(&Reference { n: 2, fault: false }, &run)
        .is_empty());
}

#[test]
fn every_failing_case_is_returned_as_case_json() {
    let (n, subject) = (2, Reference { n: 2, fault: true });
    let suite = Suite::new(n, 24, &[5]);
    let run = suite.run(&subject);
    assert!(!row(&run, "forward_dynamics").passed);
    let failing = suite.failing_cases(&subject, &run);
    let dynamics: Vec<&FailingCase> = failing
        .iter()
        .filter(|f| f.function == "forward_dynamics")
        .collect();
    let expected: Vec<CaseJson> = suite
        .sample
        .iter()
        .filter(|(_, s, _)| s.x[0] > 0.0)
        .map(|(p, s, u)| {
            Case {
                params: p.clone(),
                state: s.clone(),
                input: *u,
            }
            .to_json()
        })
        .collect();
    assert!(!expected.is_empty());
    let got: Vec<CaseJson> = dynamics.iter().map(|f| f.case.clone()).collect();
    assert_eq!(got, expected);
    for f in &failing {
        assert_eq!(f.n, n);
        assert!(!f.what.is_empty());
        // What `quadcable eval` reads.
        let text = serde_json::to_string_pretty(&f.case).expect("serializable");
        let doc = parse_case_document(&text).expect("a valid case file");
        assert_eq!(doc.cases().len(), 1);
    }
    // Only failed rows are rerun: the Jacobians pass and contribute nothing.
    assert!(row(&run, "jacobians").passed);
    assert!(failing.iter().all(|f| !f.function.starts_with("jacobians")));
    // The row's own first failure gives the first failing case.
    let first = FailingCase::of_row(row(&run, "forward_dynamics")).expect("a case");
    assert_eq!(first.case, expected[0]);
    assert_eq!(first.file_name(0), "forward-dynamics-n2-0.json");
}

#[test]
fn file_names_are_plain() {
    let case = |function: &str| FailingCase {
        function: function.to_string(),
        n: 5,
        what: String::new(),
        case: Suite::new(5, 1, &[1]).drawn(Part::Dynamics, 0),
    };
    assert_eq!(
        case("jacobians (near-folded)").file_name(3),
        "jacobians-near-folded-n5-3.json"
    );
    assert_eq!(
        case("energy (f = 0, M = 0)").file_name(0),
        "energy-f-0-m-0-n5-0.json"
    );
    assert_eq!(
        case("proposition 2").file_name(1),
        "proposition-2-n5-1.json"
    );
}

/// `SUITE_ROWS` names the rows of a run, in order.
#[test]
fn the_suite_rows_are_those_of_a_run() {
    let run = Suite::new(1, 2, &[1]).run(&Reference { n: 1, fault: false });
    let names: Vec<&str> = run.rows.iter().map(|r| r.function.as_str()).collect();
    assert_eq!(names, SUITE_ROWS);
}
