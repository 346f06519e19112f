//! The tests of `waypoints` (`verify/src/waypoints.rs`), through its public API.

use quadcable_plan::MAX_WAYPOINTS;
use quadcable_verify::model::Params;
use quadcable_verify::trajectory::{
    parse_flat_request, parse_trajectory, parse_trajectory_and_heading, Heading, Trajectory,
};
use serde_json::json;

fn params(n: usize) -> Params {
    quadcable_verify::trajectory::parse_params(&json!({
        "m": 0.5, "J": [[0.00557, 0, 0], [0, 0.00557, 0], [0, 0, 0.0105]], "g": 9.81,
        "mi": vec![0.1; n], "li": vec![0.1; n]
    }))
    .expect("params")
}

#[test]
fn the_minimal_form_meets_its_waypoints_at_rest() {
    let v = json!({"kind": "waypoints", "points": [[0, 0, -1], [1, 0, -1], [1, 1, -1.5]],
                   "times": [0, 2, 3.5]});
    let tr = parse_trajectory(&v, "trajectory", 2).expect("planned");
    let Trajectory::Waypoints(w) = &tr else {
        panic!("{tr:?}")
    };
    assert_eq!(w.problem().smoothness, 8);
    for (t, p) in [
        (0.0, [0.0, 0.0, -1.0]),
        (2.0, [1.0, 0.0, -1.0]),
        (3.5, [1.0, 1.0, -1.5]),
    ] {
        let d = tr.derivatives(t, 8);
        for a in 0..3 {
            assert!((d[0][a] - p[a]).abs() < 1e-15);
        }
        if t != 2.0 {
            assert!(
                d[1..].iter().all(|x| x.iter().all(|c| c.abs() < 1e-12)),
                "{d:?}"
            );
        }
    }
    // Held outside; serialized to a form that plans the same path.
    assert_eq!(tr.derivatives(-1.0, 1)[0], [0.0, 0.0, -1.0]);
    let text = serde_json::to_string(&tr).expect("json");
    let back = parse_trajectory(
        &serde_json::from_str(&text).expect("value"),
        "trajectory",
        2,
    )
    .expect("read back");
    assert_eq!(back, tr, "{text}");
    let de: Trajectory = serde_json::from_str(&text).expect("serde");
    assert_eq!(de, tr);
}

#[test]
fn bad_waypoints_name_the_field() {
    let bad = [
        (
            json!({"kind": "waypoints", "points": [[0, 0, 0]], "times": [0]}),
            "trajectory.points",
        ),
        (
            json!({"kind": "waypoints", "points": [[0, 0, 0], [1, 0, 0]], "times": [0, 0]}),
            "trajectory.times[1]",
        ),
        (
            json!({"kind": "waypoints", "points": [[0, 0, 0], [0, 0, 0], [1, 0, 0]], "duration": 3}),
            "trajectory.points[1]",
        ),
        (
            json!({"kind": "waypoints", "points": [[0, 0, 0], [1, 0, "x"]], "times": [0, 1]}),
            "trajectory.points[1][2]",
        ),
        (
            json!({"kind": "waypoints", "points": [[0, 0, 0], [1, 0, 0]], "times": [0, 1], "duration": 2}),
            "trajectory.duration",
        ),
        (
            json!({"kind": "waypoints", "points": [[0, 0, 0], [1, 0, 0]]}),
            "trajectory.times",
        ),
        (
            json!({"kind": "waypoints", "points": [[0, 0, 0], {"position": [1, 0, 0], "speed": 1}], "times": [0, 1]}),
            "trajectory.points[1].speed",
        ),
        (
            json!({"kind": "waypoints", "points": [[0, 0, 0], [1, 0, 0]], "times": [0, 1], "smoothness": 7}),
            "trajectory.smoothness",
        ),
        (
            json!({"kind": "waypoints", "points": [[0, 0, 0], [1, 0, 0]], "limits": {"thrust": [9, 8]}}),
            "trajectory.limits.thrust[1]",
        ),
        (
            json!({"kind": "waypoints", "points": [[0, 0, 0], [1, 0, 0]], "limits": {"tension_min": 0.1}}),
            "trajectory.limits",
        ),
        (
            json!({"kind": "waypoints", "points": vec![[0, 0, 0]; MAX_WAYPOINTS + 1], "times": [0]}),
            "trajectory.points",
        ),
    ];
    for (v, field) in bad {
        let e = parse_trajectory(&v, "trajectory", 2).expect_err("refused");
        assert_eq!(e.field(), field, "{v}: {e}");
    }
    let e = parse_trajectory(
        &json!({"kind": "waypoints", "points": [[0, 0, 0], [1, 0, 0]], "times": [0, 1]}),
        "trajectory",
        65,
    )
    .expect_err("n = 65");
    assert_eq!(e.field(), "trajectory.smoothness", "{e}");
}

#[test]
fn a_heading_per_waypoint() {
    let traj = json!({"kind": "waypoints", "times": [0, 1, 2],
        "points": [{"position": [0, 0, 0], "yaw": 0}, {"position": [1, 0, 0], "yaw": 0.5},
                   {"position": [2, 0, 0], "yaw": 1.5}]});
    let (tr, h) =
        parse_trajectory_and_heading(&traj, &json!({"kind": "waypoints"}), &params(1), None)
            .expect("read");
    assert!(matches!(tr, Trajectory::Waypoints(_)));
    let d = h.derivatives(1.0, 2);
    assert!((d[0][0] - 0.5f64.cos()).abs() < 1e-15 && (d[0][1] - 0.5f64.sin()).abs() < 1e-15);
    assert_eq!(h.derivatives(0.0, 2)[1], [0.0; 3]);
    assert_eq!(
        serde_json::to_value(&h).expect("json"),
        json!({"kind": "waypoints"})
    );
    // A heading of its own with yaws at the waypoints, and the waypoints heading without.
    let e = parse_trajectory_and_heading(&traj, &json!([1, 0, 0]), &params(1), None)
        .expect_err("two headings");
    assert_eq!(e.field(), "heading");
    let plain = json!({"kind": "waypoints", "points": [[0, 0, 0], [1, 0, 0]], "times": [0, 1]});
    let e = parse_trajectory_and_heading(&plain, &json!({"kind": "waypoints"}), &params(1), None)
        .expect_err("no yaws");
    assert_eq!(e.field(), "heading.kind");
    let (_, h) = parse_trajectory_and_heading(&plain, &json!([0, 1, 0]), &params(1), None)
        .expect("own heading");
    assert_eq!(h, Heading::Constant([0.0, 1.0, 0.0]));
}

#[test]
fn limits_need_an_allocator() {
    let request = json!({
        "params": {"m": 0.5, "J": [[0.00557, 0, 0], [0, 0.00557, 0], [0, 0, 0.0105]], "g": 9.81,
                   "mi": [0.1], "li": [0.1]},
        "trajectory": {"kind": "waypoints", "points": [[0, 0, 0], [1, 0, 0]],
                       "limits": {"thrust": [0, 12]}},
        "heading": [1, 0, 0], "times": [0]});
    let e = parse_flat_request(&request.to_string()).expect_err("no flat map");
    assert_eq!(e.field(), "trajectory.limits", "{e}");
}
