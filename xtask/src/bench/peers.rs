//! The peers (`benches/peers/`, `--peers`): SymForce C++, CasADi C and Pinocchio built by gcc and
//! timed by `benches/peers/run.py` in the same run as ours, and the same-run ratios.

use std::path::Path;
use std::process::{Command, Stdio};

use serde_json::Value;

use super::{Error, Row};

/// One timing of benches/peers/run.py.
pub(super) struct PeerRow {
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
    pub raw: Value,
}

/// Runs the peer harness and collects its timings (it checks each peer against the reference
/// before timing it, and fails when one disagrees; Pinocchio's rows whose result is off are
/// timed and flagged with `"check": "failed ..."` instead, and a missing Pinocchio is skipped
/// with a message on stderr).
pub(super) fn run_peers(root: &Path, native: bool) -> Result<Vec<PeerRow>, Error> {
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
    let rows = parse_peers(&String::from_utf8_lossy(&out.stdout));
    if rows.is_empty() {
        return Err(format!("{} printed no timings", script.display()).into());
    }
    Ok(rows)
}

/// The timings among the lines run.py prints (other lines and incomplete objects skipped).
fn parse_peers(text: &str) -> Vec<PeerRow> {
    let mut rows = Vec::new();
    for line in text.lines() {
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
    rows
}

/// The comparisons printed: `(ours, n, peer function, peer parameters)`.
fn pairs() -> Vec<(&'static str, usize, &'static str, &'static str)> {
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
    pairs
}

/// Same-run ratios: each of our functions against the peer computing the same thing.
pub(super) fn print_peers(rows: &[Row], peers: &[PeerRow], native: bool) {
    if peers.is_empty() {
        return;
    }
    for line in ratio_lines(rows, peers, native) {
        println!("{line}");
    }
}

/// The lines of [`print_peers`].
fn ratio_lines(rows: &[Row], peers: &[PeerRow], native: bool) -> Vec<String> {
    let target = if native { "native" } else { "x86-64" };
    let mut lines = vec![format!(
        "same run, peers built by gcc -O3 for {target} (ratio = ours / peer):"
    )];
    for (ours, n, function, params) in pairs() {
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
            lines.push(format!(
                "  {ours} n = {n}: {t:.1} ns = {:.2}x {} {function} [{params}: {}] ({:.1} ns{check})",
                t / p.median_ns,
                p.peer,
                params_label(&p.peer, params),
                p.median_ns
            ));
        }
    }
    lines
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_our_rows_with_the_peers_of_the_same_run() {
        let peers = parse_peers(
            "building...\n\
             {\"peer\":\"casadi_c\",\"function\":\"forward_dynamics\",\"n\":5,\"params\":\"raw\",\"target\":\"x86-64\",\"median_ns\":80.0}\n\
             {\"peer\":\"casadi_c\",\"function\":\"forward_dynamics\",\"n\":5,\"params\":\"raw\",\"target\":\"native\",\"median_ns\":70.0}\n\
             {\"peer\":\"pinocchio_cpp\",\"function\":\"aba\",\"n\":50,\"params\":\"runtime\",\"target\":\"x86-64\",\"median_ns\":1000.0,\"check\":\"failed: off\",\"max_abs_rel_err_vs_reference\":0.6}\n\
             {\"peer\":\"symforce_cpp\",\"function\":\"forward_dynamics\",\"n\":5,\"params\":\"raw\"}\n",
        );
        assert_eq!(peers.len(), 3);
        let rows = [
            Row {
                function: "forward_dynamics".into(),
                n: 5,
                median_ns: Some(40.0),
                ..Row::default()
            },
            Row {
                function: "forward_dynamics".into(),
                n: 50,
                median_ns: Some(400.0),
                ..Row::default()
            },
        ];
        assert_eq!(
            ratio_lines(&rows, &peers, false),
            vec![
                "same run, peers built by gcc -O3 for x86-64 (ratio = ours / peer):",
                "  forward_dynamics n = 5: 40.0 ns = 0.50x casadi_c forward_dynamics [raw: per \
                 call: m, J, g, m_i, l_i; reciprocals, K_ii, J^-1 in every call] (80.0 ns)",
                "  forward_dynamics n = 50: 400.0 ns = 0.40x pinocchio_cpp aba [runtime: \
                 parameters are model data; no tension rows] (1000.0 ns, CHECK FAILED: error \
                 6.00e-1 vs the reference)",
            ]
        );
    }
}
