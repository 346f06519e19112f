//! The plot: the rows go to `target/bench/rows.jsonl` (the lines `--json` prints for them), and
//! the bench crate's `bench-plot` binary draws `target/bench/time-vs-n.svg` from them, so that
//! the task runner itself links no plotting crate. It is run with the same features and flags
//! as the benchmarks just built (`--native` included), so cargo only has that small binary to
//! build (`crate::forward::cargo_run` would build the bench library again without `large-n`).

use std::path::Path;

use super::probe::Build;
use super::{Error, Row};

/// Writes the rows to `dir/rows.jsonl` and runs `bench-plot` on them, which writes
/// `dir/time-vs-n.svg` (nothing when no plotted function was timed).
pub(super) fn plot(build: &Build, rows: &[Row], dir: &Path) -> Result<(), Error> {
    std::fs::create_dir_all(dir)?;
    let rows_path = dir.join("rows.jsonl");
    std::fs::write(&rows_path, json_lines(rows)?)
        .map_err(|e| format!("{}: {e}", rows_path.display()))?;
    let svg = dir.join("time-vs-n.svg");
    let mut c = build.command("run");
    c.args([
        "--release",
        "-p",
        "quadcable-bench",
        "--bin",
        "bench-plot",
        "--",
    ])
    .arg(&rows_path)
    .arg(&svg)
    // Our stdout is the table or the JSON rows: anything the plot prints goes to stderr.
    .stdout(std::io::stderr());
    let status = c
        .status()
        .map_err(|e| format!("running cargo for bench-plot: {e}"))?;
    if !status.success() {
        return Err(format!("bench-plot failed ({status}) on {}", rows_path.display()).into());
    }
    Ok(())
}

/// One JSON object per row and line, as `--json` prints them.
fn json_lines(rows: &[Row]) -> Result<String, Error> {
    let mut text = String::new();
    for r in rows {
        text.push_str(&serde_json::to_string(r)?);
        text.push('\n');
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rows_file_is_the_json_lines() {
        let rows = [
            Row {
                function: "forward_dynamics".into(),
                n: 5,
                median_ns: Some(40.5),
                ..Row::default()
            },
            Row {
                function: "jacobians".into(),
                n: 8,
                instructions: Some(12000.0),
                ..Row::default()
            },
        ];
        let text = json_lines(&rows).expect("serializes");
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 2);
        assert!(text.ends_with('\n'));
        for (line, row) in lines.iter().zip(&rows) {
            assert_eq!(*line, serde_json::to_string(row).expect("serializes"));
        }
    }
}
