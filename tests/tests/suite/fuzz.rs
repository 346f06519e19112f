//! The command line fuzzed in-process: structured mutations of a valid file of each kind the
//! user gives it (a case for `eval`, a flat request for `flat`, a scenario for `sim`, the
//! parameters, gains and LQR weights of `gains`) — deleted and retyped fields, extreme and
//! non-finite numbers, wrong lengths, `n = 0` and `n = 65`, hostile names, malformed bytes —
//! each run through the command's library function with a time bound. Every case must end in a
//! clean error (one readable line, no internal type, numbers of at most six digits) or a
//! success whose every number is finite, must not panic or hang, and `sim` must write nothing
//! outside its output folder. The seed is fixed (`QUADCABLE_FUZZ_SEED` overrides it) and every
//! failure names it and the case.

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use quadcable_cli::{eval, flat, gains, sim};
use serde_json::{json, Value};

/// The seed of CI.
const SEED: u64 = 0x2022_0022;
/// Mutations per kind.
const PER_KIND: usize = 200;
/// The time bound of one case (CI shares two cores between several jobs).
const BOUND: Duration = Duration::from_secs(20);

/// splitmix64: small, fast, and the same on every platform.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }

    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    Case,
    Trajectory,
    Scenario,
    Params,
    Gains,
    Lqr,
}

const KINDS: [Kind; 6] = [
    Kind::Case,
    Kind::Trajectory,
    Kind::Scenario,
    Kind::Params,
    Kind::Gains,
    Kind::Lqr,
];

fn params(n: usize) -> Value {
    json!({"m": 0.5, "J": [[0.00557, 0, 0], [0, 0.00557, 0], [0, 0, 0.0105]], "g": 9.81,
           "mi": vec![0.1; n], "li": vec![0.1; n]})
}

/// A valid file of each kind (`variant` picks among two for a kind that has two shapes).
fn base(kind: Kind, variant: usize) -> Value {
    let hanging = |n: usize| {
        json!({"x": [0.6, -0.7, 0.2], "v": [0, 0, 0], "R": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
               "Omega": [0, 0, 0], "q": vec![[0, 0, 1]; n], "omega": vec![[0, 0, 0]; n]})
    };
    match kind {
        Kind::Case => json!({"params": params(2), "state": hanging(2),
                             "input": {"f": 6.867, "M": [0, 0, 0]}}),
        Kind::Trajectory => json!({"params": params(2),
            "trajectory": {"kind": "lissajous", "center": [0, 0, -1], "amplitude": [0.3, 0.2, 0.1],
                           "frequency": [0.5, 1.0, 0.5], "phase": [0, 0.5, 1]},
            "heading": {"kind": "yaw_rate", "initial": 0.2, "rate": 0.3},
            "times": [0, 0.5, 1.0]}),
        Kind::Scenario if variant.is_multiple_of(2) => json!({"name": "fuzz", "params": params(1),
            "state": hanging(1),
            "gains": {"k_x": 10, "k_v": 7.58, "k_q": [15.53], "k_omega": [1.5],
                      "k_R_over_eps2": 0.981, "k_Omega_over_eps": 0.166},
            "x_d": [0, 0, 0], "b1d": [1, 0, 0], "t_final": 0.05, "dt": 0.001,
            "record_every": 0.01, "snapshot_times": [0, 0.05], "compare_controller": "baseline"}),
        Kind::Scenario => json!({"name": "fuzz-tracking", "params": params(1),
            "gains": {"k_x": 10, "k_v": 7.58, "k_q": [15.53], "k_omega": [1.5],
                      "k_R_over_eps2": 0.981, "k_Omega_over_eps": 0.166},
            "trajectory": {"kind": "circle", "center": [0, 0, -1], "radius": 0.3, "period": 4},
            "heading": [1, 0, 0], "t_final": 0.05, "dt": 0.001, "record_every": 0.01,
            "snapshot_times": [0, 0.05], "state": "on_trajectory"}),
        Kind::Params => params(2),
        Kind::Gains => json!({"k_x": 12.8, "k_v": 4.22, "k_q": [11.01, 6.67],
                              "k_omega": [0.93, 0.24], "k_R_over_eps2": 0.65,
                              "k_Omega_over_eps": 0.11}),
        Kind::Lqr if variant.is_multiple_of(2) => {
            json!({"q_x": 10, "q_v": 1, "q_q": 10, "q_omega": 1, "r": [0.1, 0.1, 0.1]})
        }
        Kind::Lqr => json!({"Q_diag": vec![1.0; 14], "R_diag": [1, 1, 1]}),
    }
}

/// Every path into a JSON value (keys and indices), the root excluded.
fn paths(v: &Value, at: &mut Vec<Vec<Value>>, prefix: &mut Vec<Value>) {
    match v {
        Value::Object(map) => {
            for (k, x) in map {
                prefix.push(Value::from(k.clone()));
                at.push(prefix.clone());
                paths(x, at, prefix);
                prefix.pop();
            }
        }
        Value::Array(items) => {
            for (i, x) in items.iter().enumerate() {
                prefix.push(Value::from(i));
                at.push(prefix.clone());
                paths(x, at, prefix);
                prefix.pop();
            }
        }
        _ => {}
    }
}

fn node<'a>(v: &'a mut Value, path: &[Value]) -> Option<&'a mut Value> {
    path.iter().try_fold(v, |v, k| match (v, k) {
        (Value::Object(m), Value::String(k)) => m.get_mut(k),
        (Value::Array(a), Value::Number(i)) => a.get_mut(i.as_u64()? as usize),
        _ => None,
    })
}

fn remove(v: &mut Value, path: &[Value]) {
    let Some((last, parent)) = path.split_last() else {
        return;
    };
    match (node(v, parent), last) {
        (Some(Value::Object(m)), Value::String(k)) => {
            m.remove(k);
        }
        (Some(Value::Array(a)), Value::Number(i)) => {
            if let Some(i) = i.as_u64().map(|i| i as usize).filter(|&i| i < a.len()) {
                a.remove(i);
            }
        }
        _ => {}
    }
}

/// The arrays with one entry per link, resized to `n` (repeating the first entry).
fn resize_links(v: &mut Value, n: usize) {
    fn walk(v: &mut Value, n: usize) {
        if let Value::Object(m) = v {
            for (k, x) in m.iter_mut() {
                let per_link =
                    matches!(k.as_str(), "mi" | "li" | "q" | "omega" | "k_q" | "k_omega");
                match x {
                    Value::Array(a) if per_link && !a.is_empty() => {
                        let first = a[0].clone();
                        a.resize(n, first);
                    }
                    Value::Number(_) if per_link && k == "q_q" => {}
                    _ => walk(x, n),
                }
            }
        }
    }
    walk(v, n);
    // LQR weights on the state have 6 + 4n entries.
    if let Some(Value::Array(a)) = v.get_mut("Q_diag") {
        a.resize(6 + 4 * n, json!(1.0));
    }
}

const EXTREMES: [f64; 11] = [
    0.0,
    -0.0,
    -1.0,
    1e-300,
    -1e-300,
    1e300,
    -1e300,
    f64::MAX,
    f64::MIN_POSITIVE,
    5e-324,
    1e16,
];

/// Strings a hostile file might hold where a name or a kind goes.
fn hostile(rng: &mut Rng, tag: &str) -> Value {
    let names = [
        "..".to_string(),
        ".".to_string(),
        String::new(),
        format!("../{tag}-escape"),
        format!("../../{tag}-escape"),
        format!("{}/{tag}-abs", std::env::temp_dir().display()),
        "a/b".into(),
        "\u{0}".into(),
        "x".repeat(5000),
        "NaN".into(),
        "on_trajectory".into(),
        "tracking".into(),
    ];
    Value::from(rng.pick(&names).clone())
}

/// A mutated document of `kind` as bytes, and what was done (for the failure message).
fn mutate(kind: Kind, rng: &mut Rng, k: usize, tag: &str) -> (Vec<u8>, String) {
    let mut v = base(kind, k);
    let mut at = Vec::new();
    paths(&v, &mut at, &mut Vec::new());
    let path = rng.pick(&at).clone();
    let where_ = Value::Array(path.clone()).to_string();
    let what = rng.below(9);
    match what {
        0 => {
            remove(&mut v, &path);
            (v.to_string().into_bytes(), format!("deleted {where_}"))
        }
        1 => {
            let retyped = rng
                .pick(&[
                    Value::Null,
                    json!(true),
                    json!("text"),
                    json!([]),
                    json!({}),
                    json!(1),
                    json!([1, 2, 3]),
                    json!({"kind": "hover"}),
                ])
                .clone();
            if let Some(x) = node(&mut v, &path) {
                *x = retyped.clone();
            }
            (
                v.to_string().into_bytes(),
                format!("retyped {where_} to {retyped}"),
            )
        }
        2 => {
            let x = *rng.pick(&EXTREMES);
            if let Some(slot) = node(&mut v, &path) {
                *slot = json!(x);
            }
            (v.to_string().into_bytes(), format!("{where_} = {x:e}"))
        }
        3 => {
            // A token JSON does not have, where a number was.
            let token = *rng.pick(&["NaN", "Infinity", "-Infinity", "1e400", "-1e999"]);
            if let Some(slot) = node(&mut v, &path) {
                *slot = json!("@@TOKEN@@");
            }
            (
                v.to_string().replace("\"@@TOKEN@@\"", token).into_bytes(),
                format!("{where_} = {token}"),
            )
        }
        4 => {
            let grow = rng.below(3);
            if let Some(Value::Array(a)) = node(&mut v, &path) {
                match grow {
                    0 => {
                        a.pop();
                    }
                    1 => {
                        let copy = a.first().cloned().unwrap_or(json!(0));
                        a.push(copy);
                    }
                    _ => a.clear(),
                }
            } else if let Some(slot) = node(&mut v, &path) {
                *slot = json!([slot.clone(), slot.clone()]);
            }
            (
                v.to_string().into_bytes(),
                format!("changed the length at {where_} ({grow})"),
            )
        }
        5 => {
            let n = *rng.pick(&[0, 65]);
            resize_links(&mut v, n);
            // `gains` is asked for that n too (`--links N`).
            (v.to_string().into_bytes(), format!("n = {n}"))
        }
        6 => {
            let s = hostile(rng, tag);
            let key = *rng.pick(&["name", "kind", "controller", "state", "impl"]);
            match v.get_mut("trajectory") {
                Some(t @ Value::Object(_)) if key == "kind" => t["kind"] = s.clone(),
                _ => {
                    if let Value::Object(m) = &mut v {
                        m.insert(key.to_string(), s.clone());
                    }
                }
            }
            let shown: String = s.to_string().chars().take(40).collect();
            (v.to_string().into_bytes(), format!("{key} = {shown}"))
        }
        7 => (v.to_string().into_bytes(), "unchanged".into()),
        _ => {
            // Malformed bytes.
            let mut bytes = v.to_string().into_bytes();
            let how = rng.below(6);
            let at = rng.below(bytes.len());
            match how {
                0 => bytes.truncate(at),
                1 => bytes.insert(at, (rng.next() & 0xff) as u8),
                2 => bytes.insert(at, 0xff),
                3 => {
                    let mut b = vec![0xef, 0xbb, 0xbf];
                    b.extend(bytes);
                    bytes = b;
                }
                4 => bytes = "[".repeat(100_000).into_bytes(),
                _ => bytes[at] = b'\x07',
            }
            (bytes, format!("malformed bytes ({how} at {at})"))
        }
    }
}

/// The keys a JSON output documents `null` for: a settling time not reached, the time
/// constant of a mode that does not decay, the smallest damping ratio of a spectrum without a
/// complex pair.
const DOCUMENTED_NULLS: [&str; 3] = ["settling_time", "time_constant", "min_damping_ratio"];

/// Whether a success holds only finite numbers (JSON: no `null` but the documented ones;
/// tables: no `NaN`, no `inf`).
fn finite_success(out: &str) -> Result<(), String> {
    fn walk(v: &Value, key: &str) -> Result<(), String> {
        match v {
            Value::Null if DOCUMENTED_NULLS.contains(&key) => Ok(()),
            Value::Null => Err(format!("{key} is null")),
            Value::Number(n) if !n.as_f64().is_some_and(f64::is_finite) => {
                Err(format!("{key} = {n}"))
            }
            Value::Array(a) => a.iter().try_for_each(|x| walk(x, key)),
            Value::Object(m) => m.iter().try_for_each(|(k, x)| walk(x, k)),
            _ => Ok(()),
        }
    }
    let lines: Vec<Value> = out
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect();
    match serde_json::from_str::<Value>(out) {
        Ok(v) => walk(&v, "(document)"),
        Err(_) if !lines.is_empty() => lines.iter().try_for_each(|v| walk(v, "(line)")),
        Err(_) => {
            let lower = out.to_lowercase();
            for bad in ["nan", " inf", "-inf"] {
                if let Some(at) = lower.find(bad) {
                    let line = out[..at].lines().count();
                    let shown: String = out
                        .lines()
                        .nth(line.saturating_sub(1))
                        .unwrap_or("")
                        .chars()
                        .take(120)
                        .collect();
                    return Err(format!("the table shows {bad:?}: {shown}"));
                }
            }
            Ok(())
        }
    }
}

/// Whether an error message is clean: not empty, no internal type shown raw, no number with
/// more than six significant digits.
fn clean_error(msg: &str) -> Result<(), String> {
    if msg.trim().is_empty() {
        return Err("empty message".into());
    }
    for raw in [
        " { ", "Some(", "None)", "Err(", "Ok(", "Error {", "panicked",
    ] {
        if msg.contains(raw) {
            return Err(format!("shows {raw:?}"));
        }
    }
    // Numbers: a run of digits with a decimal point or an exponent.
    let chars: Vec<char> = msg.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        if chars[i].is_ascii_digit() && (i == 0 || !chars[i - 1].is_alphanumeric()) {
            let start = i;
            while i < chars.len() && (chars[i].is_ascii_digit() || chars[i] == '.') {
                i += 1;
            }
            let token: String = chars[start..i].iter().collect();
            let token = token.trim_end_matches('.');
            if token.contains('.') {
                let digits = token.trim_start_matches(['0', '.']).replace('.', "");
                if digits.len() > 6 {
                    return Err(format!("prints {token} with more than 6 digits"));
                }
            }
        }
        i += 1;
    }
    Ok(())
}

/// The outcome of one case.
enum Outcome {
    Success,
    Error,
    Panic(String),
    Hang,
    Wrong(String),
}

/// Runs `case` on another thread, within [`BOUND`].
fn bounded(case: impl FnOnce() -> Result<String, String> + Send + 'static) -> Outcome {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(case));
        let _ = tx.send(r);
    });
    match rx.recv_timeout(BOUND) {
        Ok(Ok(Ok(out))) => match finite_success(&out) {
            Ok(()) => Outcome::Success,
            Err(e) => Outcome::Wrong(format!("a success with a non-finite number: {e}")),
        },
        Ok(Ok(Err(msg))) => match clean_error(&msg) {
            Ok(()) => Outcome::Error,
            Err(e) => Outcome::Wrong(format!("an unclean error ({e}): {msg}")),
        },
        Ok(Err(p)) => Outcome::Panic(
            p.downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default(),
        ),
        Err(_) => Outcome::Hang,
    }
}

/// Every file under `dir`, relative to it.
fn tree(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p.clone());
            }
            out.push(p.strip_prefix(dir).unwrap_or(&p).to_path_buf());
        }
    }
    out.sort();
    out
}

/// Runs one mutated document of `kind` (written to `file`) through its command.
fn run_case(kind: Kind, k: usize, file: PathBuf, out_parent: PathBuf, links: usize) -> Outcome {
    bounded(move || {
        let err = |e: Box<dyn std::error::Error>| e.to_string();
        match kind {
            Kind::Case => eval::execute(&eval::EvalArgs {
                implementation: if k.is_multiple_of(2) {
                    eval::Impl::Reference
                } else {
                    eval::Impl::Generated
                },
                formulation: eval::Formulation::Dense,
                file,
            })
            .map_err(err),
            Kind::Trajectory => flat::execute(
                &flat::FlatArgs {
                    json: k.is_multiple_of(2),
                    file,
                },
                false,
            )
            .map_err(|e| e.to_string()),
            Kind::Scenario => {
                let mut cmd = sim::SimCommand::new(file.to_string_lossy(), None);
                cmd.default_parent = out_parent.clone();
                cmd.json = true;
                let out = sim::execute(&cmd).map_err(|e| e.to_string())?;
                // Every file in one plain folder directly under the default one.
                for f in &out.files {
                    let folder = f.parent().and_then(|p| p.strip_prefix(&out_parent).ok());
                    if folder.map(|p| p.components().count()) != Some(1) {
                        return Err(format!("panicked: wrote {} outside", f.display()));
                    }
                }
                Ok(out.stdout)
            }
            Kind::Params | Kind::Gains | Kind::Lqr => {
                let slot = Some(file);
                let (params, gains, lqr) = match kind {
                    Kind::Params => (slot, None, None),
                    Kind::Gains => (None, slot, None),
                    _ => (None, None, slot),
                };
                gains::output(&gains::GainsArgs {
                    links,
                    params,
                    gains,
                    lqr,
                    json: k.is_multiple_of(2),
                })
                .map_err(err)
            }
        }
    })
}

#[test]
fn the_command_line_survives_structured_mutations_of_every_input() {
    let seed = std::env::var("QUADCABLE_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(SEED);
    let tag = format!("quadcable-fuzz-{}", std::process::id());
    let scratch = std::env::temp_dir().join(&tag);
    let _ = std::fs::remove_dir_all(&scratch);
    let input = scratch.join("in");
    let out_parent = scratch.join("out").join("sims");
    std::fs::create_dir_all(&input).expect("scratch");
    let ours = |p: &PathBuf| {
        let s = p.to_string_lossy();
        s.contains("fuzz") || s.contains("escape") || s.starts_with("quadcable-sim")
    };
    let cwd_before: Vec<PathBuf> = tree(Path::new(".")).into_iter().filter(ours).collect();
    let start = Instant::now();
    let mut rng = Rng(seed);
    let mut table = Vec::new();
    let mut failures = Vec::new();
    for kind in KINDS {
        let (mut errors, mut successes, mut panics, mut hangs) = (0, 0, 0, 0);
        let begun = Instant::now();
        for k in 0..PER_KIND {
            let (bytes, what) = mutate(kind, &mut rng, k, &tag);
            let file = input.join(format!("{kind:?}-{k}.json"));
            std::fs::write(&file, &bytes).expect("input");
            let links = match what.as_str() {
                "n = 0" => 0,
                "n = 65" => 65,
                _ => 2,
            };
            let outcome = run_case(kind, k, file, out_parent.clone(), links);
            let mut fail = |why: String| {
                failures.push(format!(
                    "seed {seed:#x}, {kind:?} case {k} ({what}): {why}; input: {}",
                    String::from_utf8_lossy(&bytes)
                        .chars()
                        .take(300)
                        .collect::<String>()
                ))
            };
            match outcome {
                Outcome::Success => successes += 1,
                Outcome::Error => errors += 1,
                Outcome::Panic(p) => {
                    panics += 1;
                    fail(format!("panicked: {p}"));
                }
                Outcome::Hang => {
                    hangs += 1;
                    fail(format!("no answer within {BOUND:?}"));
                }
                Outcome::Wrong(w) => {
                    errors += 1;
                    fail(w);
                }
            }
        }
        table.push(format!(
            "{:<11} {:>5} {:>12} {:>9} {:>6} {:>5} {:>7.2}",
            format!("{kind:?}"),
            PER_KIND,
            errors,
            successes,
            panics,
            hangs,
            begun.elapsed().as_secs_f64()
        ));
    }
    // Nothing outside the output folder: the scratch folder holds the inputs and the runs'
    // folders only, the hostile names made nothing beside it, the current folder is unchanged.
    for p in tree(&scratch) {
        let ok = p.starts_with("in") || p == Path::new("out") || p.starts_with("out/sims");
        if !ok {
            failures.push(format!(
                "seed {seed:#x}: a file outside the output folder: {p:?}"
            ));
        }
    }
    for name in [
        format!("{tag}-escape"),
        format!("{tag}-abs"),
        "a".to_string(),
    ] {
        for root in [std::env::temp_dir(), scratch.clone(), scratch.join("out")] {
            if root.join(&name).exists() {
                failures.push(format!(
                    "seed {seed:#x}: wrote {}",
                    root.join(&name).display()
                ));
            }
        }
    }
    let cwd_after: Vec<PathBuf> = tree(Path::new(".")).into_iter().filter(ours).collect();
    assert_eq!(
        cwd_after, cwd_before,
        "seed {seed:#x}: a file in the current folder"
    );
    let _ = std::fs::remove_dir_all(&scratch);
    let report = format!(
        "fuzz, seed {seed:#x}, {:.1} s\nkind        tried clean errors successes panics hangs  time s\n{}",
        start.elapsed().as_secs_f64(),
        table.join("\n")
    );
    println!("{report}");
    assert!(failures.is_empty(), "{report}\n{}", failures.join("\n"));
}
