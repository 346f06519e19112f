//! The timings: runs the divan benchmarks of `benches/benches/dynamics.rs` and parses divan's
//! tree table into rows (median, fastest and slowest sample mean per function and `n`).

use std::io::{BufRead, BufReader};
use std::process::Stdio;

use super::probe::Build;
use super::{Error, Row};

/// Runs the divan benchmarks, echoing their output to stderr, and parses the table.
pub(super) fn run(
    build: &Build,
    min_time: Option<f64>,
    filters: &[String],
) -> Result<Vec<Row>, Error> {
    eprintln!("running the divan benchmarks (cargo bench -p quadcable-bench)");
    let mut c = build.command("bench");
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

/// The CPU feature a `_avx2` / `_avx512` benchmark needs, when this CPU lacks it: such a
/// benchmark returns at once without it, and its time means nothing.
pub(super) fn missing_feature(function: &str) -> Option<&'static str> {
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
    fn reads_durations() {
        assert_eq!(duration_ns("135.5 ns").expect("ns"), 135.5);
        assert_eq!(duration_ns("2 µs").expect("µs"), 2000.0);
        assert_eq!(duration_ns("500 ps").expect("ps"), 0.5);
        assert!(duration_ns("12 furlongs").is_err());
        assert!(duration_ns("12ns").is_err());
    }
}
