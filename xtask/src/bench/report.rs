//! The printed report: the table of rows, the linear fits in `n`, the ratios against issue 8's
//! peer figures and the batch against the single state, and the generation times of `build.rs`.

use std::collections::BTreeMap;

use super::probe::ProbeInfo;
use super::Row;

/// A duration for the table (`-` when not measured).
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

/// The table: one line per row, then what the batch rows mean.
pub(super) fn print_table(rows: &[Row], lanes: &BTreeMap<usize, usize>) {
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

/// `(n, value)` of one function, in row order.
fn series(rows: &[Row], function: &str, value: impl Fn(&Row) -> Option<f64>) -> Vec<(f64, f64)> {
    rows.iter()
        .filter(|r| r.function == function)
        .filter_map(|r| value(r).map(|v| (r.n as f64, v)))
        .collect()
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

/// The fits in `n`, the ratios against issue 8's figures and of the batch against the single
/// state, and how long `build.rs` took to generate the large modules.
pub(super) fn print_summary(rows: &[Row], info: &ProbeInfo) {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_a_line() {
        let p: Vec<(f64, f64)> = (1..6).map(|n| (n as f64, 3.0 + 2.0 * n as f64)).collect();
        let (a, b, r2) = linear_fit(&p).expect("fit");
        assert!((a - 3.0).abs() < 1e-12 && (b - 2.0).abs() < 1e-12 && (r2 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn formats_durations() {
        let values = [
            None,
            Some(12.34),
            Some(1234.0),
            Some(12345.0),
            Some(2.5e6),
            Some(3.25e9),
        ];
        let got: Vec<String> = values.into_iter().map(fmt_ns).collect();
        assert_eq!(
            got,
            ["-", "12.3 ns", "1.23 us", "12.3 us", "2.50 ms", "3.25 s"]
        );
    }
}
