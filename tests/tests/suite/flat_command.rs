//! `quadcable flat` (trajectory-json.md): the output of the command's library against the
//! independent flat map of `quadcable-verify` for a compiled link count (n = 3) and an
//! interpreted one (n = 4), the hanging cable at hover, the JSON-lines shape, and the errors,
//! each naming the field or the time, with nothing printed.

use nalgebra::Vector3;
use quadcable_cli::flat::{output, FlatCommandError};
use quadcable_verify::trajectory::parse_flat_request;
use serde_json::{json, Value};

fn params(n: usize) -> Value {
    json!({"m": 0.5, "J": [[0.00557, 0, 0], [0, 0.00557, 0], [0, 0, 0.0105]], "g": 9.81,
           "mi": vec![0.1; n], "li": vec![0.1; n]})
}

fn lissajous() -> Value {
    json!({"kind": "lissajous", "center": [0.1, -0.2, 0.3], "amplitude": [0.4, 0.3, 0.1],
           "frequency": [0.8, 1.6, 1.2], "phase": [0.0, 0.5, 1.0]})
}

fn request(n: usize, trajectory: Value, heading: Value, times: &[f64]) -> String {
    json!({"params": params(n), "trajectory": trajectory, "heading": heading, "times": times})
        .to_string()
}

fn lines(text: &str) -> Vec<Value> {
    text.lines()
        .map(|l| serde_json::from_str(l).expect("each line is one JSON object"))
        .collect()
}

fn v3(v: &Value) -> Vector3<f64> {
    Vector3::new(
        v[0].as_f64().unwrap(),
        v[1].as_f64().unwrap(),
        v[2].as_f64().unwrap(),
    )
}

/// Largest difference between a `--json` line and the independent flat map at the same time.
fn against_independent(text: &str, line: &Value) -> f64 {
    let req = parse_flat_request(text).unwrap();
    let n = req.params.links();
    let t = line["t"].as_f64().unwrap();
    let payload: Vec<Vector3<f64>> = req
        .trajectory
        .derivatives(t, 2 * n + 4)
        .iter()
        .map(|d| Vector3::new(d[0], d[1], d[2]))
        .collect();
    let h = req.heading.derivatives(t, 2);
    let b1d = [0, 1, 2].map(|k| Vector3::new(h[k][0], h[k][1], h[k][2]));
    let flat = quadcable_verify::flat::flat_map(&req.params, &payload, &b1d).unwrap();
    let s = &line["state"];
    let mut d: f64 = 0.0;
    let mut upd = |a: Vector3<f64>, b: Vector3<f64>| d = d.max((a - b).amax());
    upd(v3(&s["x"]), flat.state.x);
    upd(v3(&s["v"]), flat.state.v);
    upd(v3(&s["Omega"]), flat.state.omega_body);
    for r in 0..3 {
        upd(v3(&s["R"][r]), flat.state.r.row(r).transpose());
    }
    for i in 0..n {
        upd(v3(&s["q"][i]), flat.state.q[i]);
        upd(v3(&s["omega"][i]), flat.state.omega[i]);
        let ti = line["tension"][i].as_f64().unwrap();
        upd(
            Vector3::new(ti, 0.0, 0.0),
            Vector3::new(flat.tension[i], 0.0, 0.0),
        );
    }
    upd(v3(&line["input"]["M"]), flat.input.m);
    let f = line["input"]["f"].as_f64().unwrap();
    upd(
        Vector3::new(f, 0.0, 0.0),
        Vector3::new(flat.input.f, 0.0, 0.0),
    );
    d
}

#[test]
fn compiled_and_interpreted_agree_with_the_independent_flat_map() {
    let times = [0.0, 0.37, 1.4];
    for (n, heading) in [
        (3, json!({"kind": "yaw_rate", "initial": 0.3, "rate": 0.4})),
        (
            3,
            json!({"kind": "yaw_sine", "initial": 0.3, "rate": 0.2, "amplitude": 0.6,
                   "frequency": 1.5}),
        ),
        (4, json!([1, 0.2, 0])),
    ] {
        let text = request(n, lissajous(), heading, &times);
        let out = lines(&output(&text, true).unwrap());
        assert_eq!(out.len(), times.len());
        for (line, t) in out.iter().zip(times) {
            assert_eq!(line["t"].as_f64(), Some(t));
            let d = against_independent(&text, line);
            assert!(d < 1e-9, "n = {n}, t = {t}: {d:e}");
            // The payload is where the trajectory puts it: x + sum l_i q_i = x_n(t).
            let mut tip = v3(&line["state"]["x"]);
            for i in 0..n {
                tip += 0.1 * v3(&line["state"]["q"][i]);
            }
            let req = parse_flat_request(&text).unwrap();
            let x_n = req.trajectory.derivatives(t, 0)[0];
            assert!((tip - Vector3::from(x_n)).amax() < 1e-14, "n = {n}: {tip}");
        }
    }
}

#[test]
fn hover_is_the_hanging_cable() {
    let text = request(
        5,
        json!({"kind": "hover", "position": [0.2, 0.3, -1.0]}),
        json!({"b1d": [2, 0, 0]}),
        &[0.0, 5.0],
    );
    for line in lines(&output(&text, true).unwrap()) {
        let x = v3(&line["state"]["x"]);
        assert!((x - Vector3::new(0.2, 0.3, -1.5)).amax() < 1e-15, "{x}");
        assert!((line["input"]["f"].as_f64().unwrap() - 9.81).abs() < 1e-12);
        assert!(v3(&line["input"]["M"]).amax() < 1e-15);
        for i in 0..5 {
            let ti = line["tension"][i].as_f64().unwrap();
            assert!((ti - 0.1 * (5 - i) as f64 * 9.81).abs() < 1e-12, "T_{i}");
            assert!((v3(&line["state"]["q"][i]) - Vector3::z()).amax() < 1e-15);
        }
        assert_eq!(
            line["state"]["R"],
            json!([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
        );
    }
    let table = output(&text, false).unwrap();
    assert!(table.contains("n = 5 links, 2 times"), "{table}");
    assert_eq!(table.lines().count(), 4, "{table}");
}

fn error(text: &str) -> String {
    let e: FlatCommandError = output(text, true).unwrap_err();
    e.to_string()
}

#[test]
fn errors_name_the_field_or_the_time() {
    // A payload in free fall at the second time (z'' = g, e3 down): the last link is slack.
    let fall = json!({"kind": "lissajous", "center": [0, 0, 0], "amplitude": [0, 0, 9.81 / 25.0],
                      "frequency": [0, 0, 5], "phase": [0, 0, 0]});
    let t_slack = 3.0 * std::f64::consts::PI / 10.0;
    let e = error(&request(2, fall, json!([1, 0, 0]), &[0.0, t_slack]));
    assert!(
        e.starts_with("times[1] = ") && e.contains("link 2 is slack"),
        "{e}"
    );

    // A heading along b3: b1d set to the flat b3 at t = 0 of a circle.
    let circle = json!({"kind": "circle", "center": [0, 0, 0], "radius": 0.5, "period": 3});
    let first =
        lines(&output(&request(2, circle.clone(), json!([1, 0, 0]), &[0.0]), true).unwrap());
    let r = &first[0]["state"]["R"];
    let b3 = [0, 1, 2].map(|k| r[k][2].as_f64().unwrap());
    let e = error(&request(2, circle, json!(b3), &[0.0]));
    assert!(
        e.starts_with("times[0] = 0") && e.contains("parallel to b3"),
        "{e}"
    );

    let bad_radius = json!({"kind": "circle", "center": [0, 0, 0], "radius": -1, "period": 3});
    let e = error(&request(2, bad_radius, json!([1, 0, 0]), &[0.0]));
    assert!(
        e.contains("trajectory.radius") && e.contains("positive"),
        "{e}"
    );
    let e = error(&request(2, lissajous(), json!([0, 0, 1]), &[0.0]));
    assert!(e.contains("heading") && e.contains("vertical"), "{e}");
    let e = error("{\"params\": ");
    assert!(e.contains("malformed JSON"), "{e}");
    let mut p = params(2);
    p["mi"] = json!([0.1, 0.0]);
    let text = json!({"params": p, "trajectory": lissajous(), "heading": [1, 0, 0], "times": [0]});
    let e = error(&text.to_string());
    assert!(e.contains("params.mi[1]"), "{e}");
    let e = error(&request(65, lissajous(), json!([1, 0, 0]), &[0.0]));
    assert!(e.contains("n = 65") && e.contains("out of range"), "{e}");
    let low = json!({"kind": "rest_to_rest", "from": [0, 0, 0], "to": [1, 0, 0], "duration": 2,
                     "smoothness": 7});
    let e = error(&request(2, low, json!([1, 0, 0]), &[0.0]));
    assert!(
        e.contains("trajectory.smoothness") && e.contains("2n + 4 = 8"),
        "{e}"
    );
}

/// `z(t) = A sin(w t)` (`e3` down) with `A w^2 = 25 > g`: the payload is pulled down faster than
/// it falls where `sin(w t) < -g / (A w^2)`, so every link's pull passes through zero at
/// `t* = (pi + asin(g / 25)) / w` and again half a dip later. Taut at the requested times 0 and
/// 1, slack in between.
#[test]
fn a_link_going_slack_between_requested_times_is_refused() {
    let (a, w): (f64, f64) = (1.0, 5.0);
    let fall = json!({"kind": "lissajous", "center": [0, 0, 0], "amplitude": [0, 0, a],
                      "frequency": [0, 0, w], "phase": [0, 0, 0]});
    let text = request(2, fall.clone(), json!([1, 0, 0]), &[0.0, 1.0]);
    // Taut at each requested time on its own.
    for t in [0.0, 1.0] {
        output(&request(2, fall.clone(), json!([1, 0, 0]), &[t]), true).expect("taut at t");
    }
    let e = output(&text, true).unwrap_err();
    let FlatCommandError::Between { between, error } = &e else {
        panic!("expected a slack crossing, got {e}");
    };
    assert_eq!(*between, (0, 0.0, 1, 1.0));
    let t_star = (std::f64::consts::PI + (9.81 / (a * w * w)).asin()) / w;
    match error {
        quadcable_sim::slack::SlackError::Crossing { link, t, pull } => {
            // The outermost link, at the crossing to 1e-9 of the trajectory's period (1.26 s),
            // or, where the bisection met the flat map's own slack threshold first
            // (`|F_2| < 1e-6 m_2 g`), within the time the pull `|F_2'| = m_2 A w^3 |cos(w t)|`
            // takes to grow past that threshold (8.5e-8 s here).
            assert_eq!(*link, 2, "{e}");
            let width = 2e-9;
            let zone = 1e-6 * 9.81 / (a * w.powi(3) * (w * t_star).cos().abs());
            let tol = if pull.is_none() { zone + width } else { width };
            assert!((t - t_star).abs() < tol, "{t} vs {t_star} ({pull:?})");
            assert!(pull.is_none_or(|p| p < 1e-5), "{pull:?}");
        }
        other => panic!("expected a crossing, got {other}"),
    }
    let msg = e.to_string();
    assert!(
        msg.starts_with("between times[0] = 0 and times[1] = 1: link 2 goes slack at t = 0.70896")
            && msg.contains("cannot follow"),
        "{msg}"
    );
    // The same path turned sideways stays taut (gravity holds the cable): accepted.
    let sideways = json!({"kind": "lissajous", "center": [0, 0, 0], "amplitude": [a, 0, 0],
                          "frequency": [w, 0, 0], "phase": [0, 0, 0]});
    output(&request(2, sideways, json!([0, 1, 0]), &[0.0, 1.0]), true).expect("taut");
}
