//! How the bench crate is built (features, `--native`, the CI's test build), the probe binary
//! `quadcable-probe` it builds, and what the probe reports about the modules it holds.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use serde_json::Value;

use super::{cargo, Error};

/// How the bench crate is built.
pub(super) struct Build {
    pub root: PathBuf,
    /// With the `large-n` feature (the n = 16 to 64 modules).
    pub features: bool,
    /// `--native`: the target directory of the `-C target-cpu=native` build.
    pub native: Option<PathBuf>,
    /// Take the probe from `cargo test --workspace --release --no-run`.
    pub reuse_test_build: bool,
}

impl Build {
    /// `cargo SUB` on the workspace with this build's features and flags.
    pub fn command(&self, sub: &str) -> Command {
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
    pub fn probe(&self) -> Result<PathBuf, Error> {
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
        crate::forward::executable_in(&String::from_utf8_lossy(&out.stdout), "quadcable-probe")
            .ok_or_else(|| "cargo reported no quadcable-probe executable".into())
    }
}

/// What `quadcable-probe ops` reports.
#[derive(Debug, Default)]
pub(super) struct ProbeInfo {
    /// Operations the generator emitted, by function and `n`.
    pub ops: BTreeMap<(String, usize), usize>,
    /// States per batch call, by `n`, as the probe reports them (`LANES` of each module).
    pub lanes: BTreeMap<usize, usize>,
    /// Seconds `build.rs` took to generate each large module.
    pub generated: Vec<(usize, f64)>,
}

/// Runs `quadcable-probe ops`.
pub(super) fn probe_info(probe: &Path) -> Result<ProbeInfo, Error> {
    let out = Command::new(probe).arg("ops").output()?;
    if !out.status.success() {
        return Err(format!("{} ops failed", probe.display()).into());
    }
    parse_ops(&String::from_utf8_lossy(&out.stdout))
}

/// Parses the JSON lines of `quadcable-probe ops`.
fn parse_ops(text: &str) -> Result<ProbeInfo, Error> {
    let mut info = ProbeInfo::default();
    for line in text.lines() {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_probe_binary_not_its_test_harness() {
        let messages = "\
{\"reason\":\"compiler-artifact\",\"target\":{\"name\":\"quadcable-probe\"},\"profile\":{\"test\":true},\"executable\":\"/t/deps/quadcable_probe-1\"}
not json
{\"reason\":\"compiler-artifact\",\"target\":{\"name\":\"quadcable-bench\"},\"profile\":{\"test\":false},\"executable\":null}
{\"reason\":\"compiler-artifact\",\"target\":{\"name\":\"quadcable-probe\"},\"profile\":{\"test\":false},\"executable\":\"/t/release/quadcable-probe\"}
{\"reason\":\"build-finished\",\"success\":true}
";
        assert_eq!(
            crate::forward::executable_in(messages, "quadcable-probe"),
            Some(PathBuf::from("/t/release/quadcable-probe"))
        );
        assert_eq!(
            crate::forward::executable_in("{\"reason\":\"build-finished\"}", "quadcable-probe"),
            None
        );
    }

    #[test]
    fn parses_the_ops_report() {
        let info = parse_ops(
            "{\"function\":\"forward_dynamics\",\"n\":5,\"ops\":270}\n\
             {\"lanes\":8,\"n\":5}\n\
             {\"generated\":50,\"seconds\":2.0}\n",
        )
        .expect("parses");
        assert_eq!(info.ops.get(&("forward_dynamics".into(), 5)), Some(&270));
        assert_eq!(info.lanes.get(&5), Some(&8));
        assert_eq!(info.generated, vec![(50, 2.0)]);
        assert!(parse_ops("not json\n").is_err());
    }
}
