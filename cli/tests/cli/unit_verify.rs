//! The tests of `verify` (`cli/src/verify.rs`), through its public API.

use clap::Parser;
use quadcable_cli::subjects::Generated;
use quadcable_cli::verify::*;
use quadcable_verify::case::parse_case_document;
use quadcable_verify::checks::{Subject, Suite};
use quadcable_verify::{Input, Params, State};
use std::path::PathBuf;

#[derive(clap::Parser)]
struct Cli {
    #[command(flatten)]
    args: VerifyArgs,
}

/// The compiled module with `xdd[0]` off by `1e-6 g` wherever `x[0] > 0`.
struct Off(Generated);

impl Subject for Off {
    fn links(&self) -> usize {
        self.0.links()
    }
    fn accel(&self, p: &Params, s: &State, u: &Input) -> Result<Vec<f64>, String> {
        let mut a = self.0.accel(p, s, u)?;
        if s.x[0] > 0.0 {
            a[0] += 1e-6 * p.g;
        }
        Ok(a)
    }
    fn jacobians(&self, p: &Params, s: &State, u: &Input) -> Result<(Vec<f64>, Vec<f64>), String> {
        self.0.jacobians(p, s, u)
    }
    fn linearize(&self, p: &Params, s: &State, u: &Input) -> Result<(Vec<f64>, Vec<f64>), String> {
        self.0.linearize(p, s, u)
    }
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "quadcable-verify-failures-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn every_failing_case_is_kept_as_a_case_file() {
    let dir = scratch("failing");
    let subject = Off(Generated { n: 1 });
    let suite = Suite::new(1, 16, &[1, 2]);
    let run = suite.run(&subject);
    let failing = with_first_failures(suite.failing_cases(&subject, &run), &run.rows);
    let files = keep_failures(&dir, &failing).expect("written");
    let dynamics: Vec<&PathBuf> = files
        .iter()
        .filter(|f| {
            f.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("forward-dynamics-n1-"))
        })
        .collect();
    assert!(dynamics.len() >= 2, "{files:?}");
    for (k, path) in dynamics.iter().enumerate() {
        assert_eq!(path, &&dir.join(format!("forward-dynamics-n1-{k}.json")));
        // What `quadcable eval` reads, and a case the subject gets wrong.
        let text = std::fs::read_to_string(path).expect("readable");
        let doc = parse_case_document(&text).expect("a case file");
        let case = &doc.cases()[0];
        assert!(case.state.x[0] > 0.0);
        let reference =
            quadcable_verify::dense::forward_dynamics(&case.params, &case.state, &case.input)
                .expect("reference");
        let got = subject
            .accel(&case.params, &case.state, &case.input)
            .expect("subject");
        assert!((got[0] - reference.xdd[0]).abs() > 1e-7 * case.params.g);
    }
    std::fs::remove_dir_all(&dir).expect("removed");
}

#[test]
fn a_passing_run_writes_nothing() {
    let dir = scratch("passing");
    let cli = Cli::try_parse_from([
        "verify",
        "--links",
        "1",
        "--cases",
        "4",
        "--random-seed",
        "2",
        "--json",
        "--failures",
        dir.to_str().expect("utf-8"),
    ])
    .expect("arguments");
    run(cli.args).expect("every check passes");
    assert!(!dir.exists());
}
