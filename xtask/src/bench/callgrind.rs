//! The instruction counts: each probe of `quadcable-probe` under `valgrind --tool=callgrind`,
//! counting only the probe's own function (`--toggle-collect`), per call over the ring.

use std::path::Path;
use std::process::Command;

use super::Error;

/// States in the probe's ring (`quadcable_bench::RING`).
const RING: usize = 256;

/// glibc tunables for the callgrind runs: callgrind counts every iteration of a `rep stosb` /
/// `rep movsb` as one instruction, so glibc's `memset`/`memcpy` (which switch to them above 2 KiB,
/// as in the zeroing of a Jacobian) would dominate the counts with a cost natively paid at about
/// 32 bytes per cycle. These thresholds keep them on their vector loops, whose counts are real.
const GLIBC_TUNABLES: &str =
    "glibc.cpu.x86_rep_stosb_threshold=0xffffffffffff:glibc.cpu.x86_rep_movsb_threshold=0xffffffffffff";

/// Counts instructions per call of every probe with callgrind: `(function, n, per call)`.
pub(super) fn count_instructions(
    probe: &Path,
    dir: &Path,
) -> Result<Vec<(String, usize, f64)>, Error> {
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
    let mut probes = Vec::new();
    for line in String::from_utf8_lossy(&list.stdout).lines() {
        let Some((function, n)) = line.split_once(' ') else {
            continue;
        };
        let n: usize = n.parse().map_err(|_| format!("bad probe line `{line}`"))?;
        probes.push((function.to_string(), n));
    }
    // One valgrind process per probe, as many at a time as there are cores: a count depends
    // only on its own process.
    let next = std::sync::atomic::AtomicUsize::new(0);
    let workers = std::thread::available_parallelism().map_or(1, |p| p.get());
    let results: Vec<Vec<(usize, Result<u64, String>)>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers.min(probes.len()).max(1))
            .map(|_| {
                scope.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some((function, n)) = probes.get(k) else {
                            break done;
                        };
                        let total = count_one(probe, dir, function, *n, rounds);
                        done.push((k, total.map_err(|e| e.to_string())));
                    }
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_default())
            .collect()
    });
    let mut totals: Vec<(usize, Result<u64, String>)> = results.into_iter().flatten().collect();
    if totals.len() != probes.len() {
        return Err("a callgrind worker stopped before its probes were counted".into());
    }
    totals.sort_by_key(|(k, _)| *k);
    let mut counts = Vec::new();
    for ((function, n), (_, total)) in probes.iter().zip(totals) {
        let per_call = total? as f64 / (rounds * RING) as f64;
        counts.push((function.clone(), *n, (per_call * 10.0).round() / 10.0));
    }
    Ok(counts)
}

/// Runs one probe under callgrind and returns the instructions it counted in
/// `quadcable_probe_FUNCTION_N` (`rounds` passes over the ring).
fn count_one(
    probe: &Path,
    dir: &Path,
    function: &str,
    n: usize,
    rounds: usize,
) -> Result<u64, Error> {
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
    Ok(total)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_callgrind_total() {
        let text = "events: Ir\nfn=(1) x\n0 5\nsummary: 312863\ntotals: 312863\n";
        assert_eq!(callgrind_total(text), Some(312863));
        assert_eq!(callgrind_total("events: Ir\n"), None);
    }
}
