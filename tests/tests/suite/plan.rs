//! Waypoint plans (docs/planning.md): the rows of `quadcable verify` pass for compiled modules
//! with room, each rejects the perturbation it owns (margins printed), the conditioning study's
//! bound holds on representative cases, and `quadcable plan` (its library) plans, writes and
//! refuses bad requests naming the field.

use quadcable_cli::plan::{execute, plan_request, PlanCommandError};
use quadcable_cli::subjects::{plan_rows, subject_report, Generated};
use quadcable_plan::{minimum_derivative, KnotData, Plan, Report};
use quadcable_verify::checks::{
    check_plan_continuity, check_plan_derivatives, check_plan_feasibility, check_plan_scaling,
    check_plan_waypoints, plan_cases, plan_jets, CheckRow, PlanCase,
};
use serde_json::{json, Value};

const SEED: u64 = 20261223;

fn show(what: &str, r: &CheckRow) {
    eprintln!(
        "{what:<34} {:<26} n = {} cases {:>3} max {:.2e} / tol {:.0e} = {:.1e}",
        r.function,
        r.n,
        r.cases,
        r.max_error,
        r.tolerance,
        r.max_error / r.tolerance
    );
}

#[test]
fn the_plan_rows_pass_with_room() {
    for n in [1, 3] {
        let rows = plan_rows(&Generated { n }, 32, SEED);
        assert_eq!(rows.len(), 5);
        for r in &rows {
            show("", r);
            assert!(
                r.passed && r.cases >= 2,
                "n = {n}: {}: {:?}",
                r.function,
                r.failure
            );
            assert!(
                r.max_error <= r.tolerance / 10.0,
                "n = {n}: {} at {:e}",
                r.function,
                r.max_error
            );
        }
    }
}

fn cases() -> Vec<PlanCase> {
    plan_cases(3, 2, SEED)
}

fn rejected(what: &str, r: &CheckRow) {
    show(what, r);
    assert!(!r.passed, "{what}: {} passed", r.function);
}

#[test]
fn each_plan_row_rejects_its_perturbation() {
    let c = cases();
    // A jump of 1e-9 (relative) in the third derivative where a segment starts.
    let jump = |p: &Plan, s: usize, tau: f64, o: usize| {
        let mut d = plan_jets(p, s, tau, o);
        if tau == 0.0 && o >= 3 {
            d[3][0] += 1e-9 * d[3][0].abs().max(1e-3);
        }
        d
    };
    rejected("a 1e-9 jump of x'''", &check_plan_continuity(&jump, &c));
    // The position 1e-9 m off at the end of every segment.
    let off = |p: &Plan, s: usize, tau: f64, o: usize| {
        let mut d = plan_jets(p, s, tau, o);
        if tau == 1.0 {
            d[0][1] += 1e-9;
        }
        d
    };
    rejected(
        "the position 1e-9 m off at knots",
        &check_plan_waypoints(&off, &c),
    );
    // The acceleration 1e-6 too large everywhere (continuous, so only the derivatives see it).
    let acc = |p: &Plan, s: usize, tau: f64, o: usize| {
        let mut d = plan_jets(p, s, tau, o);
        if o >= 2 {
            d[2] = d[2].map(|x| x * (1.0 + 1e-6));
        }
        d
    };
    assert!(check_plan_continuity(&acc, &c).passed);
    rejected("x'' 1e-6 too large", &check_plan_derivatives(&acc, &c));
    // Time scaling by k (1 + 1e-6) instead of k.
    let subject = Generated { n: 3 };
    let wrong = |p: &Plan, k: f64| p.scaled(k * (1.0 + 1e-6));
    rejected(
        "scaled by k (1 + 1e-6)",
        &check_plan_scaling(&subject, &wrong, &c),
    );
    assert!(check_plan_scaling(&subject, &|p: &Plan, k| p.scaled(k), &c).passed);
    // Reports: a worst value 1e-8 off, and a worst moved to a time that is not the worst.
    let reports: Vec<Report> = c
        .iter()
        .map(|x| subject_report(&subject, x).expect("report"))
        .collect();
    assert!(check_plan_feasibility(&c, &reports).passed);
    let mut off = reports.clone();
    off[0].worst[0].value *= 1.0 + 1e-8;
    rejected(
        "a worst tension 1e-8 off",
        &check_plan_feasibility(&c, &off),
    );
    let mut moved = reports.clone();
    let plan = c[0].plan();
    let w = moved[0]
        .worst
        .iter_mut()
        .find(|w| w.quantity == quadcable_plan::Quantity::ThrustMax)
        .expect("thrust");
    // The thrust at the start (the hover): the value there, not the largest.
    let f = c[0].independent(plan, 0, 0.0).expect("hover").input.f;
    (w.segment, w.tau, w.t, w.value) = (0, 0.0, plan.knots()[0], f);
    rejected(
        "the largest thrust moved to the hover",
        &check_plan_feasibility(&c, &moved),
    );
}

/// The conditioning study's bound on representative cases (docs/planning.md has the whole
/// table): n = 8 (degree 41) with 20 waypoints at uneven durations, every order continuous
/// within 1e-12 of its scale, every waypoint met within 1e-12 m.
#[test]
fn plans_at_n8_with_20_waypoints_are_continuous() {
    let n = 8;
    let k = 2 * n + 4;
    let mut seed = 7u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let count = 20;
    let positions: Vec<f64> = (0..3 * count).map(|_| 4.0 * rnd() - 2.0).collect();
    let mut times = vec![0.0];
    for _ in 1..count {
        let last = times[times.len() - 1];
        times.push(last + 0.5 + 2.0 * rnd());
    }
    let s =
        minimum_derivative(&times, &KnotData::rest_to_rest(k, 4, 3, &positions)).expect("solved");
    let p = &s.path;
    let mut scale = vec![0.0f64; k + 1];
    let mut d = vec![0.0; 3 * (k + 1)];
    for seg in 0..p.segments() {
        for i in 0..=64 {
            p.segment_derivatives(seg, i as f64 / 64.0, k, &mut d);
            for j in 0..=k {
                scale[j] =
                    scale[j].max(d[3 * j..3 * j + 3].iter().fold(0.0, |a, x| a.max(x.abs())));
            }
        }
    }
    let (mut l, mut r) = (vec![0.0; 3 * (k + 1)], vec![0.0; 3 * (k + 1)]);
    let mut worst = 0.0f64;
    for knot in 1..count - 1 {
        p.segment_derivatives(knot - 1, 1.0, k, &mut l);
        p.segment_derivatives(knot, 0.0, k, &mut r);
        for j in 0..=k {
            for a in 0..3 {
                worst = worst.max((l[3 * j + a] - r[3 * j + a]).abs() / scale[j]);
            }
        }
        for a in 0..3 {
            let e = (r[a] - positions[3 * knot + a]).abs();
            assert!(e <= 1e-12, "waypoint {knot}: {e:e}");
        }
    }
    eprintln!("n = 8, 20 waypoints: continuity {worst:.2e} of the natural scale");
    assert!(worst <= 1e-12, "{worst:e}");
}

fn request(trajectory: Value, heading: Value) -> String {
    json!({
        "params": {"m": 0.5, "J": [[0.00557, 0, 0], [0, 0.00557, 0], [0, 0, 0.0105]], "g": 9.81,
                   "mi": [0.1, 0.1], "li": [0.1, 0.1]},
        "trajectory": trajectory,
        "heading": heading,
    })
    .to_string()
}

#[test]
fn quadcable_plan_plans_writes_and_refuses() {
    let dir = std::env::temp_dir().join(format!("quadcable-plan-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let traj = json!({"kind": "waypoints",
        "points": [[0, 0, -1], [1, 0, -1.2], [1, 1, -1], [0, 1, -1.1]],
        "limits": {"thrust": [2, 12], "tilt_max": 0.4}});
    let out = execute(&request(traj, json!([1, 0, 0])), &dir, true).expect("planned");
    assert!(out.planned.report.feasible());
    let names: Vec<String> = out
        .files
        .iter()
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "trajectory.json",
            "plan-path.svg",
            "plan-tensions.svg",
            "plan-thrust.svg",
            "plan-attitude.svg",
            "report.json"
        ]
    );
    // The trajectory JSON is a flat request that replans the same path.
    let text = std::fs::read_to_string(dir.join("trajectory.json")).expect("written");
    let flat = quadcable_cli::flat::output(&text, true).expect("quadcable flat reads it");
    assert!(flat.lines().count() > 10);
    let reread: Value = serde_json::from_str(&text).expect("json");
    let again = plan_request(&text).expect("replanned");
    assert_eq!(
        again.waypoints.plan_ref().knots(),
        out.planned.waypoints.plan_ref().knots()
    );
    assert!(reread["trajectory"]["times"].is_array());
    let report: Value = serde_json::from_str(&out.stdout).expect("--json");
    assert_eq!(report["feasible"], json!(true));
    assert!(report["allocation"]["scale"].as_f64().unwrap() > 0.0);
    std::fs::remove_dir_all(&dir).expect("removed");

    // Refusals name the field; nothing is written.
    let bad = [
        (
            request(
                json!({"kind": "waypoints", "points": [[0, 0, 0]], "times": [0]}),
                json!([1, 0, 0]),
            ),
            "trajectory.points",
        ),
        (
            request(
                json!({"kind": "waypoints", "points": [[0, 0, 0], [0, 0, 0], [1, 0, 0]], "duration": 2}),
                json!([1, 0, 0]),
            ),
            "trajectory.points[1]",
        ),
        (
            request(
                json!({"kind": "waypoints", "points": [[0, 0, 0], [1, 0, 0]], "times": [0, -1]}),
                json!([1, 0, 0]),
            ),
            "trajectory.times[1]",
        ),
        (
            request(
                json!({"kind": "waypoints", "points": [[0, 0, 0], [1, 0, 0]], "limits": {"thrust": [0, 5]}}),
                json!([1, 0, 0]),
            ),
            "trajectory.limits.thrust[1]",
        ),
        (
            request(
                json!({"kind": "waypoints", "points": [[0, 0, 0], [1, 0, 0]], "limits": {"tilt_max": -1}}),
                json!([1, 0, 0]),
            ),
            "trajectory.limits.tilt_max",
        ),
        (
            request(
                json!({"kind": "waypoints", "points": [[0, 0, 0], [1, 0, 0]], "times": [0, 1]}),
                json!([0, 0, 1]),
            ),
            "heading",
        ),
        (
            request(
                json!({"kind": "hover", "position": [0, 0, 0]}),
                json!([1, 0, 0]),
            ),
            "trajectory.kind",
        ),
    ];
    let dir = std::env::temp_dir().join(format!("quadcable-plan-bad-{}", std::process::id()));
    for (text, field) in &bad {
        let e = match execute(text, &dir, false) {
            Ok(_) => panic!("{field}: accepted"),
            Err(e) => e,
        };
        let named = match &e {
            PlanCommandError::Request(t) => t.field().to_string(),
            PlanCommandError::Waypoints(w) => w.field.clone(),
            other => panic!("{field}: {other}"),
        };
        assert_eq!(&named, field, "{e}");
        assert!(!dir.exists(), "{field}: wrote {}", dir.display());
    }
    let mut big = serde_json::from_str::<Value>(&bad[0].0).expect("json");
    big["params"]["mi"] = json!(vec![0.1; 65]);
    big["params"]["li"] = json!(vec![0.1; 65]);
    // Refused by the case reader of every command, naming the field and the range.
    let e = match execute(&big.to_string(), &dir, false) {
        Ok(_) => panic!("n = 65: accepted"),
        Err(e) => e,
    };
    assert!(
        matches!(&e, PlanCommandError::Request(t) if t.field() == "params.mi")
            && e.to_string()
                .contains("n = 65 links is out of range (1..=64)"),
        "{e}"
    );
}
