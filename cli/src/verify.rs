//! `quadcable verify` (and `cargo xtask verify`): runs the cross-checks of `quadcable_verify::checks` against the
//! committed generated modules (or a freshly traced `N`) and prints the table a user reads before
//! flashing regenerated code.

use std::path::{Path, PathBuf};

use quadcable_verify::checks::{is_skipped, CheckRow, FailingCase, Subject, Suite};

/// Arguments of `quadcable verify`.
#[derive(clap::Args, Debug)]
pub struct VerifyArgs {
    /// Verify only this link count (1..=64); without a compiled module it is traced afresh and
    /// interpreted.
    #[arg(long)]
    links: Option<usize>,
    /// Random cases for the forward dynamics, per seed (a quarter of them, at least 16, for the
    /// costlier Proposition 2, Jacobian, near-folded Jacobian, linearization and energy checks).
    #[arg(long, default_value_t = 64)]
    cases: usize,
    /// Seed of the case generator: the fixed seed, which every check draws its cases from, the
    /// same in every run unless given.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// A second seed the checks of the dynamics (forward dynamics to energy) also draw as many
    /// cases from; without it one is drawn from the clock. Both seeds are printed on stderr:
    /// `--seed S --random-seed R` reruns a run exactly.
    #[arg(long, value_name = "R")]
    random_seed: Option<u64>,
    /// Folder every failing case is written to, one case-JSON file each
    /// (`<function>-n<n>-<k>.json`, read by `quadcable eval`); default `target/verify-failures`
    /// of the workspace when cargo runs quadcable, else `quadcable-verify-failures` in the
    /// current folder. Nothing is written when every check passes.
    #[arg(long, value_name = "DIR")]
    failures: Option<PathBuf>,
    /// Print one JSON object per row instead of a table.
    #[arg(long)]
    json: bool,
    /// Instead of the committed modules, trace every seeded fault of the generator and print
    /// the detection table (fault, owning check, caught by, margin); fails unless each fault is
    /// rejected by the check that owns it.
    #[cfg(feature = "faults")]
    #[arg(long, conflicts_with = "links")]
    seeded_faults: bool,
}

/// Runs `quadcable verify`.
pub fn run(args: VerifyArgs) -> Result<(), Box<dyn std::error::Error>> {
    if args.cases == 0 {
        return Err("--cases must be at least 1".into());
    }
    #[cfg(feature = "faults")]
    if args.seeded_faults {
        return crate::faults::run(args.cases, args.seed, args.json);
    }
    let available = quadcable_generated::AVAILABLE_LINKS;
    let subjects: Vec<(Checked, &str)> = match args.links {
        Some(n) if n == 0 || n > quadcable_codegen::MAX_LINKS => {
            return Err(format!(
                "--links must be in 1..={}, got {n}",
                quadcable_codegen::MAX_LINKS
            )
            .into())
        }
        Some(n) if available.contains(&n) => {
            vec![(
                Checked::Compiled(crate::subjects::Generated { n }),
                "compiled",
            )]
        }
        Some(n) => vec![(
            Checked::Traced(Box::new(crate::subjects::Interpreted::new(n))),
            "traced and interpreted (no compiled module)",
        )],
        None => available
            .iter()
            .map(|&n| {
                (
                    Checked::Compiled(crate::subjects::Generated { n }),
                    "compiled",
                )
            })
            .collect(),
    };
    let random_seed = args.random_seed.unwrap_or_else(clock_seed);
    let seeds = [args.seed, random_seed];
    eprintln!(
        "seeds: {} (fixed) and {random_seed} ({}); rerun with --seed {} --random-seed {random_seed}",
        args.seed,
        if args.random_seed.is_some() {
            "given"
        } else {
            "drawn from the clock"
        },
        args.seed
    );
    let mut rows: Vec<CheckRow> = Vec::new();
    let mut failing: Vec<FailingCase> = Vec::new();
    // Progress: four blocks per link count, five for the simulator and the f32 module.
    let with_five = args.links.is_none_or(|n| n == 5);
    let blocks = 4 * subjects.len() + if with_five { 5 } else { 0 };
    let mut bar = crate::progress::Bar::new(true);
    let mut done = 0;
    let mut step = |bar: &mut crate::progress::Bar, label: &str| {
        bar.update(label, done as f64 / blocks as f64);
        done += 1;
    };
    for (checked, how) in &subjects {
        let subject = checked.subject();
        let n = subject.links();
        if !args.json {
            bar.note(&format!("checking n = {n} ({how}) ..."));
        }
        step(&mut bar, &format!("n = {n}: dynamics"));
        let suite = Suite::new(subject.links(), args.cases, &seeds);
        let run = suite.run(subject);
        failing.extend(suite.failing_cases(subject, &run));
        rows.extend(run.rows);
        step(&mut bar, &format!("n = {n}: entry points"));
        if available.contains(&subject.links()) {
            rows.extend(crate::subjects::entry_point_rows(
                subject.links(),
                "f64",
                args.cases,
                args.seed,
            )?);
        }
        step(&mut bar, &format!("n = {n}: controller"));
        if available.contains(&subject.links()) {
            rows.extend(crate::subjects::control_rows(
                subject.links(),
                args.cases,
                args.seed,
            ));
        }
        step(&mut bar, &format!("n = {n}: flat map and tracking"));
        rows.extend(checked.flat_rows(args.cases, &seeds));
        if !args.json {
            eprintln!("checking waypoint plans (n = {}) ...", subject.links());
        }
        rows.extend(checked.plan_rows(args.cases, args.seed));
        rows.extend(checked.declared_rows(args.cases, args.seed));
    }
    if with_five {
        if !args.json {
            bar.note("checking the simulator (n = 5) against an independent reference ...");
        }
        step(&mut bar, "simulator");
        rows.extend(crate::subjects::simulator_rows());
        if !args.json {
            bar.note("checking n = 5 (f32, compiled) at flight states ...");
        }
        step(&mut bar, "f32: flight states");
        rows.push(quadcable_verify::checks::check_f32_flight(
            &crate::subjects::GeneratedF32,
            args.cases * 4,
            args.seed,
        ));
        step(&mut bar, "f32: entry points");
        rows.extend(crate::subjects::f32_rows(args.cases, args.seed)?);
        step(&mut bar, "f32: controller");
        rows.extend(crate::subjects::control_rows_f32(args.cases, args.seed));
        step(&mut bar, "f32: flat map");
        rows.extend(crate::subjects::flat_rows_f32(args.cases, &seeds));
        rows.extend(crate::subjects::declared_rows_f32(args.cases, args.seed));
    }
    drop(bar);
    if args.json {
        for r in &rows {
            println!("{}", serde_json::to_string(r)?);
        }
    } else {
        print_table(&rows);
    }
    let failed: Vec<&CheckRow> = rows.iter().filter(|r| !r.passed).collect();
    // A row that could not run here (a SIMD path the CPU lacks) is neither a pass nor a failure.
    let skipped: Vec<&CheckRow> = rows.iter().filter(|r| is_skipped(r)).collect();
    let mut reasons: Vec<&str> = skipped.iter().map(|r| r.metric).collect();
    reasons.dedup();
    if failed.is_empty() {
        eprintln!(
            "{} of {} checks passed{}",
            rows.len() - skipped.len(),
            rows.len(),
            if skipped.is_empty() {
                String::new()
            } else {
                format!("; {} not run ({})", skipped.len(), reasons.join("; "))
            }
        );
        Ok(())
    } else {
        let dir = args.failures.clone().unwrap_or_else(default_failures_dir);
        match keep_failures(&dir, &with_first_failures(failing, &rows)) {
            Ok(files) if files.is_empty() => {
                eprintln!("no failing row names a case to keep");
            }
            Ok(files) => {
                eprintln!(
                    "kept {} failing case(s) as case JSON (quadcable eval FILE reads one):",
                    files.len()
                );
                for f in &files {
                    eprintln!("  {}", f.display());
                }
            }
            Err(e) => eprintln!("could not keep the failing cases in {}: {e}", dir.display()),
        }
        for r in &failed {
            eprintln!(
                "FAIL {} (n = {}): {}",
                r.function,
                r.n,
                r.failure.as_deref().unwrap_or("no case evaluated")
            );
        }
        Err(format!(
            "{} of {} checks failed ({} not run)",
            failed.len(),
            rows.len(),
            skipped.len()
        )
        .into())
    }
}

/// What `quadcable verify` checks for one link count: a compiled module or a fresh trace.
enum Checked {
    /// The committed module.
    Compiled(crate::subjects::Generated),
    /// Traced and interpreted.
    Traced(Box<crate::subjects::Interpreted>),
}

/// Horizon of `flat_round_trip` for an interpreted module (s): the interpreter walks the whole
/// expression graph at every evaluation, far slower than compiled code, and the round trip
/// evaluates the flat map three times a step.
const TRACED_ROUND_TRIP_HORIZON: f64 = 0.5;

impl Checked {
    fn subject(&self) -> &dyn Subject {
        match self {
            Checked::Compiled(s) => s,
            Checked::Traced(s) => s.as_ref(),
        }
    }

    /// The waypoint plans' rows with this module's flat map.
    fn plan_rows(&self, cases: usize, seed: u64) -> Vec<CheckRow> {
        match self {
            Checked::Compiled(g) => crate::subjects::plan_rows(g, cases, seed),
            Checked::Traced(t) => crate::subjects::plan_rows(t.as_ref(), cases, seed),
        }
    }

    /// The rows of the declared functions (`payload_state`, `step`, their Jacobians).
    fn declared_rows(&self, cases: usize, seed: u64) -> Vec<CheckRow> {
        match self {
            Checked::Compiled(g) => crate::subjects::declared_rows(g.n, cases, seed),
            Checked::Traced(t) => crate::subjects::declared_rows_traced(t, cases, seed),
        }
    }

    /// The flat-map and tracking rows (`flat_map`, `flat_residual`, `flat_rates`,
    /// `flat_round_trip`, `tracking: ...`).
    fn flat_rows(&self, cases: usize, seeds: &[u64]) -> Vec<CheckRow> {
        match self {
            Checked::Compiled(g) => crate::subjects::compiled_flat_rows(g.n, cases, seeds),
            Checked::Traced(t) => {
                let t: &crate::subjects::Interpreted = t;
                let n = t.links();
                let set = crate::subjects::flat_case_set(n, cases, seeds);
                let trip = quadcable_verify::checks::flat_cases(n, 1, seeds[0]);
                let mut rows =
                    crate::subjects::flat_rows(t, &set, Some((&trip, TRACED_ROUND_TRIP_HORIZON)));
                rows.extend(crate::subjects::tracking_rows(t, t, cases, seeds[0]));
                rows
            }
        }
    }
}

/// A seed from the clock (nanoseconds since the epoch through the splitmix64 finalizer, 32 bits
/// so that it is short to type).
fn clock_seed() -> u64 {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64);
    let mut z = nanos.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    (z ^ (z >> 31)) >> 32
}

/// The folder failing cases are kept in by default: `target/verify-failures` of the workspace
/// when cargo runs this binary (it sets `CARGO_PKG_NAME` and `CARGO_MANIFEST_DIR`), else
/// `quadcable-verify-failures` in the current folder.
fn default_failures_dir() -> PathBuf {
    let ours = std::env::var_os("CARGO_PKG_NAME").is_some_and(|p| p == env!("CARGO_PKG_NAME"));
    match std::env::var_os("CARGO_MANIFEST_DIR") {
        Some(dir) if ours => match Path::new(&dir).parent() {
            Some(root) => root.join("target").join("verify-failures"),
            None => PathBuf::from("quadcable-verify-failures"),
        },
        _ => PathBuf::from("quadcable-verify-failures"),
    }
}

/// `failing` (every failing case of the suites' rows) completed by the first failing case of
/// each other failed row that names one (rows outside the suites keep only their first).
pub fn with_first_failures(mut failing: Vec<FailingCase>, rows: &[CheckRow]) -> Vec<FailingCase> {
    for r in rows.iter().filter(|r| !r.passed) {
        if !failing
            .iter()
            .any(|f| f.function == r.function && f.n == r.n)
        {
            failing.extend(FailingCase::of_row(r));
        }
    }
    failing
}

/// Writes each failing case to `dir` as `<function>-n<n>-<k>.json` (`k` counts the cases of
/// one row from 0; an older file of the same name is replaced) and returns the paths; creates
/// `dir` only when there is something to write.
pub fn keep_failures(dir: &Path, failing: &[FailingCase]) -> std::io::Result<Vec<PathBuf>> {
    let mut files = Vec::with_capacity(failing.len());
    for (i, f) in failing.iter().enumerate() {
        if i == 0 {
            std::fs::create_dir_all(dir)?;
        }
        let k = failing[..i]
            .iter()
            .filter(|g| g.function == f.function && g.n == f.n)
            .count();
        let path = dir.join(f.file_name(k));
        let mut text = serde_json::to_string_pretty(&f.case).map_err(std::io::Error::other)?;
        text.push('\n');
        std::fs::write(&path, text)?;
        files.push(path);
    }
    Ok(files)
}

fn print_table(rows: &[CheckRow]) {
    let w = rows.iter().map(|r| r.function.len()).fold(24, usize::max);
    println!(
        "{:<w$} {:>3} {:>6} {:>11} {:>11} {:>9}  verdict  metric",
        "function", "n", "cases", "max err", "median err", "tolerance"
    );
    for r in rows {
        println!(
            "{:<w$} {:>3} {:>6} {:>11.3e} {:>11.3e} {:>9.1e}  {:<7}  {}",
            r.function,
            r.n,
            r.cases,
            r.max_error,
            r.median_error,
            r.tolerance,
            if is_skipped(r) {
                "skip"
            } else if r.passed {
                "pass"
            } else {
                "FAIL"
            },
            r.metric
        );
    }
}
