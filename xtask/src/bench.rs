//! `cargo xtask bench`: runs the divan benchmarks of `benches/` (crate `quadcable-bench`), counts
//! instructions with callgrind through its probe binary, and prints one table (function, n,
//! median, min, max, operations emitted, instructions per call), or one JSON object per row with
//! `--json`. It also writes an SVG plot of time against `n` under `target/bench/`, and with
//! `--check FILE` compares the instruction counts with a committed baseline (the CI gate).

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::paths::project_root;

type Error = Box<dyn std::error::Error>;

/// States in the probe's ring (`quadcable_bench::RING`).
const RING: usize = 256;

/// Functions whose instruction counts the baseline gates: the generated code, not the
/// finite-difference baseline or the reference (faer, allocation).
const GATED: &[&str] = &[
    "forward_dynamics",
    "forward_dynamics_batch",
    "jacobians",
    "linearize",
    "control",
];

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

/// One row of the result.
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

/// The committed instruction-count baseline.
#[derive(Debug, Deserialize, Serialize)]
struct Baseline {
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

/// What `quadcable-probe ops` reports.
#[derive(Debug, Default)]
struct ProbeInfo {
    ops: BTreeMap<(String, usize), usize>,
    /// States per batch call, by `n`, as the probe reports them (`LANES` of each module).
    lanes: BTreeMap<usize, usize>,
    generated: Vec<(usize, f64)>,
}

/// Runs `cargo xtask bench`.
pub fn run(args: BenchArgs) -> Result<(), Error> {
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
    // Read the baseline first: a bad path should not cost a benchmark run.
    let baseline = args.check.as_deref().map(read_baseline).transpose()?;
    let root = project_root();
    let target = target_dir(&root)?;
    let build = Build {
        root: root.clone(),
        features: !args.small && !args.reuse_test_build,
        native: args.native.then(|| target.join("bench-native")),
        reuse_test_build: args.reuse_test_build,
    };
    let probe = build.probe()?;
    let info = probe_info(&probe)?;

    let mut rows: BTreeMap<(String, usize), Row> = BTreeMap::new();
    if !args.instructions_only {
        for r in build.divan(args.min_time, &args.filters)? {
            if let Some(feature) = missing_feature(&r.function) {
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
        count_instructions(&probe, &target.join("bench").join("callgrind"))?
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
    {
        let per_state: Vec<Row> = rows
            .values()
            .filter(|r| r.function.starts_with("forward_dynamics_batch"))
            .filter_map(|r| {
                let lanes = *info.lanes.get(&r.n)?;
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
            .collect();
        for r in per_state {
            rows.insert((r.function.clone(), r.n), r);
        }
    }
    let rows: Vec<Row> = rows.into_values().collect();
    let peers = if args.peers && !args.instructions_only {
        run_peers(&root, args.native)?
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
        print_table(&rows, &info.lanes);
        print_summary(&rows, &info);
        print_peers(&rows, &peers, args.native);
    }
    if !args.instructions_only {
        let path = target.join("bench").join("time-vs-n.svg");
        plot(&rows, &path)?;
        eprintln!("wrote {}", path.display());
    }
    if let Some(path) = &args.bless {
        bless(&rows, path, args.tolerance)?;
        eprintln!("wrote the baseline {}", path.display());
    }
    if let (Some(path), Some(baseline)) = (&args.check, &baseline) {
        check(&rows, path, baseline)?;
    }
    Ok(())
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

/// How the bench crate is built.
struct Build {
    root: PathBuf,
    features: bool,
    native: Option<PathBuf>,
    reuse_test_build: bool,
}

impl Build {
    fn command(&self, sub: &str) -> Command {
        let mut c = Command::new(cargo());
        c.arg(sub).current_dir(&self.root);
        if self.features {
            c.args(["--features", "quadcable-bench/large-n"]);
        }
        if let Some(dir) = &self.native {
            let flags = std::env::var("RUSTFLAGS").unwrap_or_default();
            c.env("RUSTFLAGS", format!("{flags} -C target-cpu=native").trim())
                .env("CARGO_TARGET_DIR", dir);
        }
        c
    }

    /// Builds the probe binary and returns its path.
    fn probe(&self) -> Result<PathBuf, Error> {
        let mut c = if self.reuse_test_build {
            eprintln!("quadcable-probe from cargo test --workspace --release --no-run");
            let mut c = self.command("test");
            c.args(["--release", "--workspace", "--no-run"]);
            c
        } else {
            eprintln!("building quadcable-probe (release)");
            let mut c = self.command("build");
            c.args([
                "--release",
                "-p",
                "quadcable-bench",
                "--bin",
                "quadcable-probe",
            ]);
            c
        };
        let out = c
            .arg("--message-format=json-render-diagnostics")
            .stderr(Stdio::inherit())
            .output()?;
        if !out.status.success() {
            return Err("building quadcable-probe failed".into());
        }
        let text = String::from_utf8_lossy(&out.stdout);
        for line in text.lines() {
            let Ok(v) = serde_json::from_str::<Value>(line) else {
                continue;
            };
            // The binary itself, not its unit-test harness (`profile.test`).
            let is_probe = v.get("reason").and_then(Value::as_str) == Some("compiler-artifact")
                && v.pointer("/target/name").and_then(Value::as_str) == Some("quadcable-probe")
                && v.pointer("/profile/test").and_then(Value::as_bool) == Some(false);
            if let (true, Some(exe)) = (is_probe, v.get("executable").and_then(Value::as_str)) {
                return Ok(PathBuf::from(exe));
            }
        }
        Err("cargo reported no quadcable-probe executable".into())
    }

    /// Runs the divan benchmarks, echoing their output to stderr, and parses the table.
    fn divan(&self, min_time: Option<f64>, filters: &[String]) -> Result<Vec<Row>, Error> {
        eprintln!("running the divan benchmarks (cargo bench -p quadcable-bench)");
        let mut c = self.command("bench");
        c.args([
            "-p",
            "quadcable-bench",
            "--bench",
            "dynamics",
            "--",
            "--color",
            "never",
        ]);
        if let Some(t) = min_time {
            c.args(["--min-time", &t.to_string()]);
        }
        c.args(filters);
        let mut child = c.stdout(Stdio::piped()).stderr(Stdio::inherit()).spawn()?;
        let mut text = String::new();
        if let Some(stdout) = child.stdout.take() {
            for line in BufReader::new(stdout).lines() {
                let line = line?;
                eprintln!("{line}");
                text.push_str(&line);
                text.push('\n');
            }
        }
        if !child.wait()?.success() {
            return Err("the divan benchmarks failed".into());
        }
        let rows = parse_divan(&text)?;
        if rows.is_empty() {
            return Err(
                "the divan output had no benchmark rows (a filter that matches nothing?)".into(),
            );
        }
        Ok(rows)
    }
}

/// The CPU feature a `_avx2` / `_avx512` benchmark needs, when this CPU lacks it: such a
/// benchmark returns at once without it, and its time means nothing.
fn missing_feature(function: &str) -> Option<&'static str> {
    #[cfg(target_arch = "x86_64")]
    {
        if function.contains("_avx512") && !std::is_x86_feature_detected!("avx512f") {
            return Some("AVX-512F");
        }
        if function.contains("_avx2")
            && !(std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma"))
        {
            return Some("AVX2 and FMA");
        }
        None
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        (function.contains("_avx512") || function.contains("_avx2")).then_some("x86-64 SIMD")
    }
}

/// Parses divan's tree table: `group` lines, then `├─ n  fastest │ slowest │ median │ ...`.
fn parse_divan(text: &str) -> Result<Vec<Row>, Error> {
    let mut rows = Vec::new();
    let mut group: Option<String> = None;
    for line in text.lines() {
        let cells: Vec<&str> = line.split('│').collect();
        let Some(name_pos) = line.find(['├', '╰']) else {
            continue;
        };
        // The tree prefix before the branch mark: empty for a group, "│  " (or spaces) for a leaf.
        let depth = line[..name_pos].chars().count() / 3;
        let first = line[name_pos..]
            .split('│')
            .next()
            .unwrap_or_default()
            .trim_start_matches(['├', '╰', '─', ' ']);
        let mut words = first.split_whitespace();
        let Some(name) = words.next() else { continue };
        let rest: Vec<&str> = words.collect();
        if depth == 0 {
            group = Some(name.to_string());
            if rest.is_empty() {
                continue;
            }
        }
        let (function, n) = match (&group, depth) {
            (Some(g), 1) => (g.clone(), name),
            _ => continue,
        };
        let Ok(n) = n.parse::<usize>() else { continue };
        if rest.len() != 2 || cells.len() < 4 {
            return Err(format!("unexpected divan row: {line}").into());
        }
        let fastest = duration_ns(&rest.join(" "))?;
        let slowest = duration_ns(cells[cells.len() - 5].trim())?;
        let median = duration_ns(cells[cells.len() - 4].trim())?;
        rows.push(Row {
            function,
            n,
            median_ns: Some(median),
            min_ns: Some(fastest),
            max_ns: Some(slowest),
            ops: None,
            instructions: None,
        });
    }
    Ok(rows)
}

/// `"135.5 ns"`, `"1.07 µs"`, `"13.44 s"` in nanoseconds.
fn duration_ns(cell: &str) -> Result<f64, Error> {
    let (value, unit) = cell
        .split_once(' ')
        .ok_or_else(|| format!("not a duration: `{cell}`"))?;
    let value: f64 = value
        .parse()
        .map_err(|_| format!("not a duration: `{cell}`"))?;
    let scale = match unit.trim() {
        "ps" => 1e-3,
        "ns" => 1.0,
        "µs" | "μs" | "us" => 1e3,
        "ms" => 1e6,
        "s" => 1e9,
        _ => return Err(format!("unknown unit in `{cell}`").into()),
    };
    Ok(value * scale)
}

fn probe_info(probe: &Path) -> Result<ProbeInfo, Error> {
    let out = Command::new(probe).arg("ops").output()?;
    if !out.status.success() {
        return Err(format!("{} ops failed", probe.display()).into());
    }
    let mut info = ProbeInfo::default();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let v: Value = serde_json::from_str(line)?;
        let num = |k: &str| v.get(k).and_then(Value::as_u64).map(|x| x as usize);
        if let (Some(f), Some(n), Some(ops)) = (
            v.get("function").and_then(Value::as_str),
            num("n"),
            num("ops"),
        ) {
            info.ops.insert((f.to_string(), n), ops);
        } else if let (Some(l), Some(n)) = (num("lanes"), num("n")) {
            info.lanes.insert(n, l);
        } else if let (Some(n), Some(s)) =
            (num("generated"), v.get("seconds").and_then(Value::as_f64))
        {
            info.generated.push((n, s));
        }
    }
    Ok(info)
}

/// glibc tunables for the callgrind runs: callgrind counts every iteration of a `rep stosb` /
/// `rep movsb` as one instruction, so glibc's `memset`/`memcpy` (which switch to them above 2 KiB,
/// as in the zeroing of a Jacobian) would dominate the counts with a cost natively paid at about
/// 32 bytes per cycle. These thresholds keep them on their vector loops, whose counts are real.
const GLIBC_TUNABLES: &str =
    "glibc.cpu.x86_rep_stosb_threshold=0xffffffffffff:glibc.cpu.x86_rep_movsb_threshold=0xffffffffffff";

/// Counts instructions per call of every probe with callgrind: `(function, n, per call)`.
fn count_instructions(probe: &Path, dir: &Path) -> Result<Vec<(String, usize, f64)>, Error> {
    let version = Command::new("valgrind").arg("--version").output();
    if !version.is_ok_and(|o| o.status.success()) {
        return Err(
            "valgrind is not installed (apt-get install valgrind); instruction counts need \
                    callgrind"
                .into(),
        );
    }
    std::fs::create_dir_all(dir)?;
    let list = Command::new(probe).arg("list").output()?;
    if !list.status.success() {
        return Err(format!("{} list failed", probe.display()).into());
    }
    let rounds = 2;
    let mut counts = Vec::new();
    for line in String::from_utf8_lossy(&list.stdout).lines() {
        let Some((function, n)) = line.split_once(' ') else {
            continue;
        };
        let n: usize = n.parse().map_err(|_| format!("bad probe line `{line}`"))?;
        let file = dir.join(format!("{function}-{n}.out"));
        eprintln!("callgrind: {function} n = {n}");
        let out = Command::new("valgrind")
            .env("GLIBC_TUNABLES", GLIBC_TUNABLES)
            .arg("--tool=callgrind")
            .arg(format!("--callgrind-out-file={}", file.display()))
            .arg(format!("--toggle-collect=quadcable_probe_{function}_{n}"))
            .arg(probe)
            .args(["run", function, &n.to_string(), &rounds.to_string()])
            .output()?;
        if !out.status.success() {
            let err = String::from_utf8_lossy(&out.stderr);
            let tail: Vec<&str> = err.lines().rev().take(8).collect();
            return Err(format!(
                "callgrind on {function} n = {n} failed:\n{}",
                tail.into_iter().rev().collect::<Vec<_>>().join("\n")
            )
            .into());
        }
        let total = callgrind_total(&std::fs::read_to_string(&file)?)
            .ok_or_else(|| format!("no totals line in {}", file.display()))?;
        if total == 0 {
            return Err(format!(
                "callgrind counted nothing in quadcable_probe_{function}_{n} (symbol not found?)"
            )
            .into());
        }
        let per_call = total as f64 / (rounds * RING) as f64;
        counts.push((function.to_string(), n, (per_call * 10.0).round() / 10.0));
    }
    Ok(counts)
}

/// The instruction total of a callgrind output file (`totals:` or `summary:`).
fn callgrind_total(text: &str) -> Option<u64> {
    text.lines()
        .find_map(|l| {
            l.strip_prefix("totals:")
                .or_else(|| l.strip_prefix("summary:"))
        })
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
}

fn fmt_ns(v: Option<f64>) -> String {
    match v {
        None => "-".into(),
        Some(x) if x >= 1e9 => format!("{:.2} s", x / 1e9),
        Some(x) if x >= 1e6 => format!("{:.2} ms", x / 1e6),
        Some(x) if x >= 1e4 => format!("{:.1} us", x / 1e3),
        Some(x) if x >= 1e3 => format!("{:.2} us", x / 1e3),
        Some(x) => format!("{x:.1} ns"),
    }
}

fn print_table(rows: &[Row], lanes: &BTreeMap<usize, usize>) {
    println!(
        "{:<34} {:>3} {:>11} {:>11} {:>11} {:>8} {:>12}",
        "function", "n", "median", "min", "max", "ops", "instructions"
    );
    for r in rows {
        let ops = r.ops.map_or("-".into(), |o| o.to_string());
        let ins = r.instructions.map_or("-".into(), |i| format!("{i:.0}"));
        println!(
            "{:<34} {:>3} {:>11} {:>11} {:>11} {:>8} {:>12}",
            r.function,
            r.n,
            fmt_ns(r.median_ns),
            fmt_ns(r.min_ns),
            fmt_ns(r.max_ns),
            ops,
            ins
        );
    }
    if !lanes.is_empty() {
        let by_n: Vec<String> = lanes
            .iter()
            .map(|(n, l)| format!("{l} at n = {n}"))
            .collect();
        println!(
            "(forward_dynamics_batch[_avx2|_avx512]: one call evaluates LANES states, {}; \
             the _per_state rows divide by it)",
            by_n.join(", ")
        );
    }
}

/// Least-squares `y = a + b n` over `(n, y)`, with `R^2`.
fn linear_fit(points: &[(f64, f64)]) -> Option<(f64, f64, f64)> {
    let k = points.len() as f64;
    if points.len() < 3 {
        return None;
    }
    let (sx, sy) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p.0, b + p.1));
    let (mx, my) = (sx / k, sy / k);
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let syy: f64 = points.iter().map(|p| (p.1 - my).powi(2)).sum();
    if sxx == 0.0 || syy == 0.0 {
        return None;
    }
    let b = sxy / sxx;
    let a = my - b * mx;
    let ss_res: f64 = points.iter().map(|p| (p.1 - a - b * p.0).powi(2)).sum();
    Some((a, b, 1.0 - ss_res / syy))
}

fn series(rows: &[Row], function: &str, value: impl Fn(&Row) -> Option<f64>) -> Vec<(f64, f64)> {
    rows.iter()
        .filter(|r| r.function == function)
        .filter_map(|r| value(r).map(|v| (r.n as f64, v)))
        .collect()
}

/// One timing of benches/peers/run.py.
struct PeerRow {
    peer: String,
    function: String,
    n: usize,
    /// `baked` (parameters folded into literals), `runtime` (the parameter-only quantities ours
    /// hoists, passed per call) or `raw` (the physical parameters passed per call; Pinocchio's
    /// rows are `runtime`: its model holds them as data).
    params: String,
    /// `x86-64` (gcc's default target) or `native`.
    target: String,
    median_ns: f64,
    /// The whole JSON object, for `--json`.
    raw: Value,
}

/// Runs the peer harness and collects its timings (it checks each peer against the reference
/// before timing it, and fails when one disagrees; Pinocchio's rows whose result is off are
/// timed and flagged with `"check": "failed ..."` instead, and a missing Pinocchio is skipped
/// with a message on stderr).
fn run_peers(root: &Path, native: bool) -> Result<Vec<PeerRow>, Error> {
    let script = root.join("benches").join("peers").join("run.py");
    eprintln!("peers: python3 {}", script.display());
    let mut c = Command::new("python3");
    c.arg(&script).current_dir(root).stderr(Stdio::inherit());
    if native {
        c.arg("--native");
    }
    let out = c
        .output()
        .map_err(|e| format!("running python3 {}: {e}", script.display()))?;
    if !out.status.success() {
        return Err(format!(
            "{} failed ({}); install the peers with `pip install -r benches/peers/requirements.txt`",
            script.display(),
            out.status
        )
        .into());
    }
    let mut rows = Vec::new();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let Ok(v) = serde_json::from_str::<Value>(line) else {
            continue;
        };
        let text = |k: &str| v.get(k).and_then(Value::as_str).map(str::to_string);
        let (Some(peer), Some(function), Some(params), Some(target)) = (
            text("peer"),
            text("function"),
            text("params"),
            text("target"),
        ) else {
            continue;
        };
        let (Some(n), Some(median_ns)) = (
            v.get("n").and_then(Value::as_u64),
            v.get("median_ns").and_then(Value::as_f64),
        ) else {
            continue;
        };
        rows.push(PeerRow {
            peer,
            function,
            n: n as usize,
            params,
            target,
            median_ns,
            raw: v,
        });
    }
    if rows.is_empty() {
        return Err(format!("{} printed no timings", script.display()).into());
    }
    Ok(rows)
}

/// Same-run ratios: each of our functions against the peer computing the same thing.
fn print_peers(rows: &[Row], peers: &[PeerRow], native: bool) {
    if peers.is_empty() {
        return;
    }
    let target = if native { "native" } else { "x86-64" };
    println!("same run, peers built by gcc -O3 for {target} (ratio = ours / peer):");
    // (ours, n, peer function, peer parameters)
    let mut pairs = Vec::new();
    for n in [5, 50] {
        for params in ["runtime", "raw"] {
            pairs.push(("forward_dynamics", n, "forward_dynamics", params));
        }
        pairs.push(("forward_dynamics", n, "aba", "runtime"));
    }
    pairs.push(("forward_dynamics_baked", 5, "forward_dynamics", "baked"));
    pairs.push(("jacobians_baked", 5, "jacobian_tangent", "baked"));
    for n in [5, 20] {
        for params in ["baked", "raw"] {
            pairs.push(("jacobians", n, "jacobian_tangent", params));
        }
        pairs.push(("jacobians", n, "aba_derivatives", "runtime"));
    }
    for (ours, n, function, params) in pairs {
        let Some(t) = rows
            .iter()
            .find(|r| r.function == ours && r.n == n)
            .and_then(|r| r.median_ns)
        else {
            continue;
        };
        for p in peers.iter().filter(|p| {
            p.function == function && p.n == n && p.params == params && p.target == target
        }) {
            // Pinocchio's rows are timed even when its result is off the reference (ABA's
            // rounding error on long chains); say so next to the ratio.
            let check = match p.raw.get("check").and_then(Value::as_str) {
                Some(c) if c.starts_with("failed") => format!(
                    ", CHECK FAILED: error {:.2e} vs the reference",
                    p.raw
                        .get("max_abs_rel_err_vs_reference")
                        .and_then(Value::as_f64)
                        .unwrap_or(f64::NAN)
                ),
                _ => String::new(),
            };
            println!(
                "  {ours} n = {n}: {t:.1} ns = {:.2}x {} {function} [{params}: {}] ({:.1} ns{check})",
                t / p.median_ns,
                p.peer,
                params_label(&p.peer, params),
                p.median_ns
            );
        }
    }
}

/// What a peer's parameter variant means (benches/peers/README.md).
fn params_label(peer: &str, params: &str) -> &'static str {
    match (peer, params) {
        (_, "baked") => "parameters folded into literals",
        ("pinocchio_cpp", _) => "parameters are model data; no tension rows",
        (_, "runtime") => "per call: the parameter-only quantities ours hoists",
        (_, "raw") => "per call: m, J, g, m_i, l_i; reciprocals, K_ii, J^-1 in every call",
        _ => "?",
    }
}

/// Peer medians quoted by issue 8, measured on another machine: `(function, n, peer, ns)`.
const PEERS: &[(&str, usize, &str, f64)] = &[
    ("forward_dynamics", 5, "SymForce C++", 89.0),
    ("forward_dynamics", 5, "SymForce Rust", 117.0),
    ("forward_dynamics", 5, "CasADi SX C", 141.0),
    ("forward_dynamics", 5, "Pinocchio ABA", 2400.0),
    ("forward_dynamics", 5, "CasADi dense C", 6800.0),
    ("forward_dynamics", 50, "SymForce C++", 1230.0),
    ("forward_dynamics", 50, "CasADi C", 1260.0),
    ("jacobians", 5, "CasADi C", 3200.0),
    ("jacobians", 5, "Pinocchio ABA derivatives", 9300.0),
];

fn print_summary(rows: &[Row], info: &ProbeInfo) {
    for function in [
        "forward_dynamics",
        "forward_dynamics_batch_per_state",
        "forward_dynamics_batch_avx2_per_state",
        "forward_dynamics_batch_avx512_per_state",
    ] {
        let t = series(rows, function, |r| r.median_ns);
        if let Some((a, b, r2)) = linear_fit(&t) {
            println!("fit {function}: median = {a:.1} ns + {b:.2} ns * n (R^2 = {r2:.4})");
        }
        let i = series(rows, function, |r| r.instructions);
        if let Some((a, b, r2)) = linear_fit(&i) {
            println!("fit {function}: instructions = {a:.0} + {b:.1} * n (R^2 = {r2:.6})");
        }
    }
    for (function, n, peer, ns) in PEERS {
        let ours = rows
            .iter()
            .find(|r| r.function == *function && r.n == *n)
            .and_then(|r| r.median_ns);
        if let Some(t) = ours {
            println!(
                "{function} n = {n}: {:.2}x {peer} ({ns} ns, issue 8's figure, another machine)",
                t / ns
            );
        }
    }
    let median = |f: &str, n: usize| {
        rows.iter()
            .find(|r| r.function == f && r.n == n)
            .and_then(|r| r.median_ns)
    };
    for batch in [
        "forward_dynamics_batch_per_state",
        "forward_dynamics_batch_avx2_per_state",
        "forward_dynamics_batch_avx512_per_state",
    ] {
        for n in [5, 50] {
            if let (Some(b), Some(s)) = (median(batch, n), median("forward_dynamics", n)) {
                println!("{batch} n = {n}: {:.2}x the single-state time", b / s);
            }
        }
    }
    for (n, s) in &info.generated {
        println!("build.rs generated n = {n} in {s:.1} s (unoptimized build-script generator)");
    }
}

/// One plotted series: name, colour, `(n, median ns)` points.
type Line<'a> = (&'a str, RGBColor, Vec<(f64, f64)>);

fn plot(rows: &[Row], path: &Path) -> Result<(), Error> {
    let lines: Vec<Line> = [
        ("forward_dynamics", RGBColor(31, 119, 180)),
        ("forward_dynamics_batch_per_state", RGBColor(23, 190, 207)),
        (
            "forward_dynamics_batch_avx2_per_state",
            RGBColor(148, 103, 189),
        ),
        (
            "forward_dynamics_batch_avx512_per_state",
            RGBColor(140, 86, 75),
        ),
        ("jacobians", RGBColor(214, 39, 40)),
        ("fd_jacobians", RGBColor(255, 127, 14)),
        ("reference_dense", RGBColor(44, 160, 44)),
    ]
    .into_iter()
    .map(|(f, c)| (f, c, series(rows, f, |r| r.median_ns)))
    .filter(|(_, _, p)| !p.is_empty())
    .collect();
    let all = lines.iter().flat_map(|l| l.2.iter());
    let (lo, hi) = all.fold((f64::INFINITY, 0.0f64), |(lo, hi), p| {
        (lo.min(p.1), hi.max(p.1))
    });
    if lines.is_empty() || !(lo > 0.0 && hi.is_finite()) {
        return Ok(());
    }
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 600)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "quadcable: median time per call against links n",
                ("sans-serif", 20),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d((0.9f64..80.0).log_scale(), (lo / 2.0..hi * 2.0).log_scale())
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("links n")
            .y_desc("median time per call")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_label_formatter(&|y| fmt_ns(Some(*y)))
            .light_line_style(RGBColor(240, 240, 240))
            .max_light_lines(4)
            .draw()
            .map_err(plot_err)?;
        for (name, color, points) in lines {
            chart
                .draw_series(LineSeries::new(points.clone(), color.stroke_width(2)))
                .map_err(plot_err)?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                });
            chart
                .draw_series(
                    points
                        .into_iter()
                        .map(|p| Circle::new(p, 3, color.filled())),
                )
                .map_err(plot_err)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    std::fs::write(path, svg)?;
    Ok(())
}

fn plot_err(e: impl std::fmt::Display) -> String {
    format!("plot: {e}")
}

fn gated(rows: &[Row]) -> Vec<BaselineCount> {
    rows.iter()
        .filter(|r| GATED.contains(&r.function.as_str()))
        .filter_map(|r| {
            r.instructions.map(|i| BaselineCount {
                function: r.function.clone(),
                n: r.n,
                instructions: i.round(),
            })
        })
        .collect()
}

fn bless(rows: &[Row], path: &Path, tolerance: f64) -> Result<(), Error> {
    let counts = gated(rows);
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
fn read_baseline(path: &Path) -> Result<Baseline, Error> {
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
fn check(rows: &[Row], path: &Path, baseline: &Baseline) -> Result<(), Error> {
    let measured = gated(rows);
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
            println!("{line} {mark}");
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    const SAMPLE: &str = "\
dynamics                   fastest       │ slowest       │ median        │ mean          │ samples │ iters
├─ forward_dynamics                      │               │               │               │         │
│  ├─ 1                    14.47 ns      │ 31.49 µs      │ 14.59 ns      │ 18.7 ns       │ 9431    │ 2414336
│  ╰─ 50                   1.02 µs       │ 3.1 ms        │ 1.1 µs        │ 1.2 µs        │ 100     │ 6400
├─ forward_dynamics_batch                │               │               │               │         │
│  ╰─ 5                    140.5 ns      │ 246.6 µs      │ 142.4 ns      │ 166 ns        │ 18060   │ 288960
│                          28.46 Mitem/s │ 16.21 Kitem/s │ 28.07 Mitem/s │ 24.08 Mitem/s │         │
╰─ generate                              │               │               │               │         │
   ╰─ 50                   10.37 s       │ 16.68 s       │ 13.44 s       │ 13.49 s       │ 3       │ 3
";

    #[test]
    fn parses_the_divan_table() {
        let rows = parse_divan(SAMPLE).expect("parses");
        let got: Vec<(&str, usize, f64, f64, f64)> = rows
            .iter()
            .map(|r| {
                let v = |x: Option<f64>| x.unwrap_or(f64::NAN);
                (
                    r.function.as_str(),
                    r.n,
                    v(r.min_ns),
                    v(r.max_ns),
                    v(r.median_ns),
                )
            })
            .collect();
        assert_eq!(
            got,
            vec![
                ("forward_dynamics", 1, 14.47, 31490.0, 14.59),
                ("forward_dynamics", 50, 1020.0, 3.1e6, 1100.0),
                ("forward_dynamics_batch", 5, 140.5, 246600.0, 142.4),
                ("generate", 50, 10.37e9, 16.68e9, 13.44e9),
            ]
        );
    }

    #[test]
    fn reads_the_callgrind_total() {
        let text = "events: Ir\nfn=(1) x\n0 5\nsummary: 312863\ntotals: 312863\n";
        assert_eq!(callgrind_total(text), Some(312863));
        assert_eq!(callgrind_total("events: Ir\n"), None);
    }

    #[test]
    fn fits_a_line() {
        let p: Vec<(f64, f64)> = (1..6).map(|n| (n as f64, 3.0 + 2.0 * n as f64)).collect();
        let (a, b, r2) = linear_fit(&p).expect("fit");
        assert!((a - 3.0).abs() < 1e-12 && (b - 2.0).abs() < 1e-12 && (r2 - 1.0).abs() < 1e-12);
    }
}
