//! The committed instruction-count baseline (`benches/instructions.json`): `--bless` writes it,
//! `--check` gates on it (the CI gate).

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{Error, Row};

/// The functions whose counts the baseline gates: every function of the generated crate (from
/// its declarations) and the batch form, not the finite-difference baseline or the reference
/// (faer, allocation).
fn gated_functions() -> Result<Vec<String>, Error> {
    let catalog = quadcable_codegen::crate_lib::crate_catalog()?;
    let mut names: Vec<String> = catalog.functions.into_iter().map(|f| f.name).collect();
    names.push("forward_dynamics_batch".to_string());
    Ok(names)
}

/// The committed instruction-count baseline.
#[derive(Debug, Deserialize, Serialize)]
pub(super) struct Baseline {
    /// How the counts were made and how to update them.
    note: String,
    /// Allowed relative growth.
    tolerance: f64,
    /// Per-call instruction counts.
    counts: Vec<BaselineCount>,
}

#[derive(Debug, Deserialize, Serialize)]
struct BaselineCount {
    function: String,
    n: usize,
    instructions: f64,
}

/// The gated rows' instruction counts, rounded to whole instructions.
fn gated(rows: &[Row]) -> Result<Vec<BaselineCount>, Error> {
    let names = gated_functions()?;
    Ok(rows
        .iter()
        .filter(|r| names.contains(&r.function))
        .filter_map(|r| {
            r.instructions.map(|i| BaselineCount {
                function: r.function.clone(),
                n: r.n,
                instructions: i.round(),
            })
        })
        .collect())
}

/// Writes the measured counts of the gated functions to `path` as the new baseline.
pub(super) fn bless(rows: &[Row], path: &Path, tolerance: f64) -> Result<(), Error> {
    let counts = gated(rows)?;
    if counts.is_empty() {
        return Err("no instruction counts to write (was callgrind run?)".into());
    }
    let baseline = Baseline {
        note:
            "Instructions per call (callgrind, quadcable-probe, ring of 256 states). Update with \
               `cargo xtask bench --instructions-only --small --bless benches/instructions.json` \
               when the emitted code changes on purpose."
                .into(),
        tolerance,
        counts,
    };
    std::fs::write(path, serde_json::to_string_pretty(&baseline)? + "\n")?;
    Ok(())
}

/// Reads and validates an instruction-count baseline file.
pub(super) fn read_baseline(path: &Path) -> Result<Baseline, Error> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let baseline: Baseline =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    if !baseline.tolerance.is_finite() || baseline.tolerance < 0.0 {
        return Err(format!(
            "{}: tolerance must be a non-negative number",
            path.display()
        )
        .into());
    }
    Ok(baseline)
}

/// Fails when a gated count grew by more than the baseline's tolerance (or disappeared); notes
/// counts that shrank by more than it, so the baseline can be tightened.
pub(super) fn check(rows: &[Row], path: &Path, baseline: &Baseline) -> Result<(), Error> {
    let (lines, failures) = compare(rows, baseline)?;
    for line in lines {
        println!("{line}");
    }
    if failures.is_empty() {
        println!(
            "instruction counts within {:.0}% of {}",
            baseline.tolerance * 100.0,
            path.display()
        );
        Ok(())
    } else {
        Err(format!(
            "instruction counts above the baseline {} (tolerance {:.0}%):\n  {}\n\
             if the change is intended: cargo xtask bench --instructions-only --small --bless {}",
            path.display(),
            baseline.tolerance * 100.0,
            failures.join("\n  "),
            path.display()
        )
        .into())
    }
}

/// The report lines of the counts within the tolerance (or below it), and the failures.
fn compare(rows: &[Row], baseline: &Baseline) -> Result<(Vec<String>, Vec<String>), Error> {
    let measured = gated(rows)?;
    let mut lines = Vec::new();
    let mut failures = Vec::new();
    for b in &baseline.counts {
        let Some(m) = measured
            .iter()
            .find(|m| m.function == b.function && m.n == b.n)
        else {
            failures.push(format!("{} n = {}: not measured", b.function, b.n));
            continue;
        };
        let ratio = m.instructions / b.instructions;
        let line = format!(
            "{} n = {}: {} instructions, baseline {} ({:+.1}%)",
            b.function,
            b.n,
            m.instructions,
            b.instructions,
            (ratio - 1.0) * 100.0
        );
        if ratio > 1.0 + baseline.tolerance {
            failures.push(line);
        } else {
            let mark = if ratio < 1.0 - baseline.tolerance {
                "improved beyond the tolerance: bless a new baseline"
            } else {
                "ok"
            };
            lines.push(format!("{line} {mark}"));
        }
    }
    Ok((lines, failures))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(function: &str, n: usize, instructions: f64) -> Row {
        Row {
            function: function.into(),
            n,
            instructions: Some(instructions),
            ..Row::default()
        }
    }

    fn baseline(counts: &[(&str, usize, f64)]) -> Baseline {
        Baseline {
            note: String::new(),
            tolerance: 0.03,
            counts: counts
                .iter()
                .map(|&(function, n, instructions)| BaselineCount {
                    function: function.into(),
                    n,
                    instructions,
                })
                .collect(),
        }
    }

    #[test]
    fn gates_only_the_generated_functions() {
        let rows = [
            row("forward_dynamics", 5, 494.4),
            row("fd_jacobians", 5, 30000.0),
            row("forward_dynamics_batch_per_state", 5, 119.0),
            row("step_jacobian", 3, 80123.4),
            Row {
                function: "jacobians".into(),
                n: 5,
                ..Row::default()
            },
        ];
        let got: Vec<(String, usize, f64)> = gated(&rows)
            .unwrap()
            .into_iter()
            .map(|c| (c.function, c.n, c.instructions))
            .collect();
        let expected = [
            ("forward_dynamics", 5, 494.0),
            ("step_jacobian", 3, 80123.0),
        ];
        let expected: Vec<(String, usize, f64)> =
            expected.iter().map(|&(f, n, i)| (f.into(), n, i)).collect();
        assert_eq!(got, expected);
    }

    #[test]
    fn fails_above_the_tolerance_and_when_missing() {
        let b = baseline(&[
            ("forward_dynamics", 5, 500.0),
            ("jacobians", 5, 5000.0),
            ("control", 5, 2000.0),
            ("linearize", 5, 7000.0),
        ]);
        let rows = [
            row("forward_dynamics", 5, 514.0),
            row("jacobians", 5, 5200.0),
            row("control", 5, 1900.0),
        ];
        let (lines, failures) = compare(&rows, &b).unwrap();
        assert_eq!(
            lines,
            vec![
                "forward_dynamics n = 5: 514 instructions, baseline 500 (+2.8%) ok",
                "control n = 5: 1900 instructions, baseline 2000 (-5.0%) improved beyond the \
                 tolerance: bless a new baseline",
            ]
        );
        assert_eq!(
            failures,
            vec![
                "jacobians n = 5: 5200 instructions, baseline 5000 (+4.0%)",
                "linearize n = 5: not measured",
            ]
        );
    }

    #[test]
    fn reads_the_committed_baseline_and_refuses_a_negative_tolerance() {
        let path = crate::paths::project_root().join("benches/instructions.json");
        let b = read_baseline(&path).expect("reads");
        assert!(b.tolerance > 0.0 && !b.counts.is_empty());
        let bad = std::env::temp_dir().join(format!("xtask-baseline-{}.json", std::process::id()));
        std::fs::write(&bad, "{\"note\":\"\",\"tolerance\":-1,\"counts\":[]}").expect("writes");
        let err = read_baseline(&bad).expect_err("refused").to_string();
        std::fs::remove_file(&bad).expect("removes");
        assert!(
            err.ends_with("tolerance must be a non-negative number"),
            "{err}"
        );
    }
}
