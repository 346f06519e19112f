//! `quadcable verify` (and `cargo xtask verify`): runs the cross-checks of `quadcable_verify::checks` against the
//! committed generated modules (or a freshly traced `N`) and prints the table a user reads before
//! flashing regenerated code.

use quadcable_verify::checks::{run_all, CheckRow, Subject};

/// Arguments of `quadcable verify`.
#[derive(clap::Args, Debug)]
pub struct VerifyArgs {
    /// Verify only this link count (1..=64); without a compiled module it is traced afresh and
    /// interpreted.
    #[arg(long)]
    links: Option<usize>,
    /// Random cases for the forward dynamics (an eighth of them, at least 2, for the costlier
    /// Jacobian, linearization and energy checks).
    #[arg(long, default_value_t = 64)]
    cases: usize,
    /// Seed of the case generator.
    #[arg(long, default_value_t = 1)]
    seed: u64,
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
    let subjects: Vec<(Box<dyn Subject>, &str)> = match args.links {
        Some(n) if n == 0 || n > quadcable_codegen::MAX_LINKS => {
            return Err(format!(
                "--links must be in 1..={}, got {n}",
                quadcable_codegen::MAX_LINKS
            )
            .into())
        }
        Some(n) if available.contains(&n) => {
            vec![(Box::new(crate::subjects::Generated { n }), "compiled")]
        }
        Some(n) => vec![(
            Box::new(crate::subjects::Interpreted::new(n)),
            "traced and interpreted (no compiled module; `cargo xtask gen --links N` makes one)",
        )],
        None => available
            .iter()
            .map(|&n| -> (Box<dyn Subject>, &str) {
                (Box::new(crate::subjects::Generated { n }), "compiled")
            })
            .collect(),
    };
    let mut rows: Vec<CheckRow> = Vec::new();
    for (subject, how) in &subjects {
        if !args.json {
            eprintln!("checking n = {} ({how}) ...", subject.links());
        }
        rows.extend(run_all(subject.as_ref(), args.cases, args.seed));
    }
    if args.links.is_none_or(|n| n == 5) {
        if !args.json {
            eprintln!("checking n = 5 (f32, compiled) at flight states ...");
        }
        rows.push(quadcable_verify::checks::check_f32_flight(
            &crate::subjects::GeneratedF32,
            args.cases * 4,
            args.seed,
        ));
    }
    if args.json {
        for r in &rows {
            println!("{}", serde_json::to_string(r)?);
        }
    } else {
        print_table(&rows);
    }
    let failed: Vec<&CheckRow> = rows.iter().filter(|r| !r.passed).collect();
    if failed.is_empty() {
        Ok(())
    } else {
        for r in &failed {
            eprintln!(
                "FAIL {} (n = {}): {}",
                r.function,
                r.n,
                r.failure.as_deref().unwrap_or("no case evaluated")
            );
        }
        Err(format!("{} of {} checks failed", failed.len(), rows.len()).into())
    }
}

fn print_table(rows: &[CheckRow]) {
    println!(
        "{:<24} {:>3} {:>6} {:>11} {:>11} {:>9}  verdict  metric",
        "function", "n", "cases", "max err", "median err", "tolerance"
    );
    for r in rows {
        println!(
            "{:<24} {:>3} {:>6} {:>11.3e} {:>11.3e} {:>9.1e}  {:<7}  {}",
            r.function,
            r.n,
            r.cases,
            r.max_error,
            r.median_error,
            r.tolerance,
            if r.passed { "pass" } else { "FAIL" },
            r.metric
        );
    }
}
