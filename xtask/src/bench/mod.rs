//! `cargo xtask bench`: runs the divan benchmarks of `benches/` (crate `quadcable-bench`), counts
//! instructions with callgrind through its probe binary, and prints one table (function, n,
//! median, min, max, operations emitted, instructions per call), or one JSON object per row with
//! `--json`. It also writes an SVG plot of time against `n` under `target/bench/`, and with
//! `--check FILE` compares the instruction counts with a committed baseline (the CI gate).
//!
//! The parts, one module each: building the bench crate and asking its probe what it holds
//! ([`probe`]), the timings ([`divan`]), the instruction counts ([`callgrind`]), the baseline
//! and its gate ([`baseline`]), the SymForce/CasADi/Pinocchio peers ([`peers`]), the printed
//! table and summary ([`report`]) and the plot, drawn by the bench crate's `bench-plot` binary
//! so that this task runner links no plotting crate ([`plot`]). This file holds the arguments
//! and the driver.

mod baseline;
mod callgrind;
mod divan;
mod peers;
mod plot;
mod probe;
mod report;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use serde::Serialize;
use serde_json::Value;

use crate::paths::project_root;
use probe::{Build, ProbeInfo};

type Error = Box<dyn std::error::Error>;

/// Arguments of `cargo xtask bench`.
#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// Print one JSON object per row instead of the table.
    #[arg(long)]
    json: bool,
    /// Only count instructions (callgrind); no timing, no plot.
    #[arg(long)]
    instructions_only: bool,
    /// Leave out the n = 16, 32, 50, 64 modules (no `large-n` feature: a much faster build).
    #[arg(long)]
    small: bool,
    /// Take the probe from `cargo test --workspace --release --no-run` (the build CI has just
    /// made) instead of building it alone, which recompiles dependencies under another feature
    /// set. Implies --small.
    #[arg(long)]
    reuse_test_build: bool,
    /// Build with `-C target-cpu=native` (in target/bench-native); instructions are then not
    /// counted (valgrind does not decode every extension, e.g. AVX-512).
    #[arg(long)]
    native: bool,
    /// Seconds each benchmark runs at least (divan `--min-time`; default: as set per benchmark).
    #[arg(long, value_name = "SECS")]
    min_time: Option<f64>,
    /// Only benchmarks whose names contain one of these (divan filters), e.g. `forward_dynamics`.
    #[arg(long = "filter", value_name = "PATTERN")]
    filters: Vec<String>,
    /// Compare the instruction counts with this baseline; fail when one grew by more than its
    /// tolerance.
    #[arg(long, value_name = "FILE")]
    check: Option<PathBuf>,
    /// Write the measured instruction counts of the gated functions to FILE as the new baseline.
    #[arg(long, value_name = "FILE")]
    bless: Option<PathBuf>,
    /// Relative tolerance written by --bless.
    #[arg(long, default_value_t = 0.03)]
    tolerance: f64,
    /// Also run the peers right after ours (benches/peers/run.py: SymForce-generated C++,
    /// CasADi SX-generated C of the same formulation and Pinocchio's ABA, built with gcc), and
    /// print same-run ratios. Needs `pip install -r benches/peers/requirements.txt`; adds about
    /// 10 minutes (plus 4 to 6 minutes the first time, to compile the Pinocchio harness).
    #[arg(long)]
    peers: bool,
}

/// One row of the result (also a line of `--json` and of the rows the plot reads).
#[derive(Clone, Debug, Default, Serialize)]
struct Row {
    function: String,
    n: usize,
    median_ns: Option<f64>,
    min_ns: Option<f64>,
    max_ns: Option<f64>,
    ops: Option<usize>,
    instructions: Option<f64>,
}

/// Runs `cargo xtask bench`.
pub fn run(args: BenchArgs) -> Result<(), Error> {
    validate(&args)?;
    // Read the baseline first: a bad path should not cost a benchmark run.
    let baseline = args
        .check
        .as_deref()
        .map(baseline::read_baseline)
        .transpose()?;
    let root = project_root();
    let target = target_dir(&root)?;
    let build = Build {
        root: root.clone(),
        features: !args.small && !args.reuse_test_build,
        native: args.native.then(|| target.join("bench-native")),
        reuse_test_build: args.reuse_test_build,
    };
    let probe = build.probe()?;
    let info = probe::probe_info(&probe)?;
    let rows = measure(&args, &build, &probe, &info, &target)?;
    let peers = if args.peers && !args.instructions_only {
        peers::run_peers(&root, args.native)?
    } else {
        Vec::new()
    };

    if args.json {
        for r in &rows {
            println!("{}", serde_json::to_string(r)?);
        }
        for p in &peers {
            println!("{}", serde_json::to_string(&p.raw)?);
        }
    } else {
        report::print_table(&rows, &info.lanes);
        report::print_summary(&rows, &info);
        peers::print_peers(&rows, &peers, args.native);
    }
    if !args.instructions_only {
        plot::plot(&build, &rows, &target.join("bench"))?;
    }
    if let Some(path) = &args.bless {
        baseline::bless(&rows, path, args.tolerance)?;
        eprintln!("wrote the baseline {}", path.display());
    }
    if let (Some(path), Some(baseline)) = (&args.check, &baseline) {
        baseline::check(&rows, path, baseline)?;
    }
    Ok(())
}

/// Refuses meaningless combinations and values before anything is built.
fn validate(args: &BenchArgs) -> Result<(), Error> {
    if !args.tolerance.is_finite() || args.tolerance < 0.0 {
        return Err(format!(
            "--tolerance must be a non-negative number, got {}",
            args.tolerance
        )
        .into());
    }
    if let Some(t) = args.min_time {
        if !t.is_finite() || t < 0.0 {
            return Err(format!("--min-time must be a non-negative number, got {t}").into());
        }
    }
    if args.native && (args.instructions_only || args.check.is_some() || args.bless.is_some()) {
        return Err(
            "--native counts no instructions: it cannot be combined with \
                    --instructions-only, --check or --bless"
                .into(),
        );
    }
    Ok(())
}

/// Times (divan) and counts (callgrind) what the arguments ask for, and returns the rows sorted
/// by function and `n`, with the operation counts and the `_per_state` rows of the batches.
fn measure(
    args: &BenchArgs,
    build: &Build,
    probe: &Path,
    info: &ProbeInfo,
    target: &Path,
) -> Result<Vec<Row>, Error> {
    let mut rows: BTreeMap<(String, usize), Row> = BTreeMap::new();
    if !args.instructions_only {
        for r in divan::run(build, args.min_time, &args.filters)? {
            if let Some(feature) = divan::missing_feature(&r.function) {
                eprintln!(
                    "note: {}: this CPU has no {feature}; row dropped",
                    r.function
                );
                continue;
            }
            rows.insert((r.function.clone(), r.n), r);
        }
    }
    let counted = if args.native {
        eprintln!("note: --native: instructions are not counted");
        Vec::new()
    } else {
        callgrind::count_instructions(probe, &target.join("bench").join("callgrind"))?
    };
    for (function, n, per_call) in &counted {
        let row = rows.entry((function.clone(), *n)).or_insert_with(|| Row {
            function: function.clone(),
            n: *n,
            ..Row::default()
        });
        row.instructions = Some(*per_call);
    }
    for ((function, n), row) in rows.iter_mut() {
        row.ops = info.ops.get(&(function.clone(), *n)).copied();
    }
    for r in per_state(&rows, &info.lanes) {
        rows.insert((r.function.clone(), r.n), r);
    }
    Ok(rows.into_values().collect())
}

/// The batch rows divided by the states per call (`LANES` of each module): `..._per_state`.
fn per_state(rows: &BTreeMap<(String, usize), Row>, lanes: &BTreeMap<usize, usize>) -> Vec<Row> {
    rows.values()
        .filter(|r| r.function.starts_with("forward_dynamics_batch"))
        .filter_map(|r| {
            let lanes = *lanes.get(&r.n)?;
            let per = |v: Option<f64>| v.map(|x| x / lanes as f64);
            Some(Row {
                function: format!("{}_per_state", r.function),
                n: r.n,
                median_ns: per(r.median_ns),
                min_ns: per(r.min_ns),
                max_ns: per(r.max_ns),
                ops: r.ops,
                instructions: per(r.instructions),
            })
        })
        .collect()
}

/// The workspace's target directory (`cargo metadata`, so `CARGO_TARGET_DIR` is honoured).
fn target_dir(root: &Path) -> Result<PathBuf, Error> {
    let out = Command::new(cargo())
        .args(["metadata", "--format-version", "1", "--no-deps"])
        .current_dir(root)
        .stderr(Stdio::inherit())
        .output()?;
    if !out.status.success() {
        return Err("`cargo metadata` failed".into());
    }
    let v: Value = serde_json::from_slice(&out.stdout)?;
    v.get("target_directory")
        .and_then(Value::as_str)
        .map(PathBuf::from)
        .ok_or_else(|| "`cargo metadata` printed no target_directory".into())
}

fn cargo() -> String {
    std::env::var("CARGO").unwrap_or_else(|_| "cargo".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(function: &str, n: usize, median: f64, instructions: f64) -> Row {
        Row {
            function: function.into(),
            n,
            median_ns: Some(median),
            min_ns: Some(median * 0.9),
            max_ns: Some(median * 2.0),
            ops: Some(270),
            instructions: Some(instructions),
        }
    }

    #[test]
    fn batch_rows_get_per_state_rows() {
        let mut rows = BTreeMap::new();
        for r in [
            row("forward_dynamics", 5, 40.0, 494.0),
            row("forward_dynamics_batch", 5, 146.4, 3200.0),
            row("forward_dynamics_batch_avx2", 5, 74.4, 952.0),
            row("forward_dynamics_batch", 7, 1.0, 1.0),
        ] {
            rows.insert((r.function.clone(), r.n), r);
        }
        let lanes = BTreeMap::from([(5, 8)]);
        let got = per_state(&rows, &lanes);
        // n = 7 has no LANES reported: no per-state row.
        assert_eq!(got.len(), 2);
        // In key order: `forward_dynamics_batch` sorts before `forward_dynamics_batch_avx2`.
        assert_eq!(got[0].function, "forward_dynamics_batch_per_state");
        assert_eq!(got[0].n, 5);
        assert_eq!(got[0].ops, Some(270));
        assert_eq!(got[0].min_ns, Some(146.4 * 0.9 / 8.0));
        assert_eq!(got[0].max_ns, Some(146.4 * 2.0 / 8.0));
        assert_eq!(got[1].function, "forward_dynamics_batch_avx2_per_state");
        assert_eq!(got[1].median_ns, Some(9.3));
        assert_eq!(got[1].instructions, Some(119.0));
    }

    #[test]
    fn a_row_serializes_as_the_json_rows() {
        let r = Row {
            function: "linearize".into(),
            n: 5,
            instructions: Some(7424.0),
            ..Row::default()
        };
        assert_eq!(
            serde_json::to_string(&r).expect("serializes"),
            "{\"function\":\"linearize\",\"n\":5,\"median_ns\":null,\"min_ns\":null,\
             \"max_ns\":null,\"ops\":null,\"instructions\":7424.0}"
        );
    }
}
