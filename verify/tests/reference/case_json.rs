//! The case-JSON reader: valid files parse (one case or an array), and every kind of bad input
//! is a typed `CaseError` naming the case index, the field and the value, never a panic.

use proptest::prelude::*;
use quadcable_verify::case::{
    accel_from_slice, parse_case_document, parse_cases, result_json, slice_input, slice_out,
    slice_out_len, slice_params, slice_params_len, slice_state, slice_state_len, CaseDocument,
    CaseError, Extras, ResultJson,
};
use quadcable_verify::{dense, newton_euler};
use serde_json::{json, Value};

/// The example of `docs/case-json.md`.
fn example() -> Value {
    json!({
        "params": {
            "m": 0.5,
            "J": [[0.00557, 0, 0], [0, 0.00557, 0], [0, 0, 0.0105]],
            "g": 9.81,
            "mi": [0.1, 0.1],
            "li": [0.1, 0.1]
        },
        "state": {
            "x": [0.6, -0.7, 0.2],
            "v": [0, 0, 0],
            "R": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
            "Omega": [0, 0, 0],
            "q": [[0, 0, 1], [0, 0, 1]],
            "omega": [[0, 0, 0], [0, 0, 0]]
        },
        "input": { "f": 6.867, "M": [0, 0, 0] }
    })
}

fn err_of(text: &str) -> CaseError {
    match parse_cases(text) {
        Ok(c) => panic!("expected an error, parsed {} cases", c.len()),
        Err(e) => e,
    }
}

/// Applies `edit` to the second case of a two-case array and returns the error.
fn err_in_second(edit: impl FnOnce(&mut Value)) -> CaseError {
    let mut bad = example();
    edit(&mut bad);
    let text = Value::Array(vec![example(), bad]).to_string();
    err_of(&text)
}

#[test]
fn example_parses_and_evaluates() {
    let text = example().to_string();
    let doc = parse_case_document(&text).expect("example must parse");
    assert!(!doc.is_array());
    let cases = doc.cases();
    assert_eq!(cases.len(), 1);
    let c = &cases[0];
    assert_eq!(c.links(), 2);
    let a = dense::forward_dynamics(&c.params, &c.state, &c.input).expect("dense");
    // Hanging equilibrium: f = (0.5 + 0.2) 9.81.
    assert!(a.xdd.norm() < 1e-12);
    assert!((a.tension[0] - 0.2 * 9.81).abs() < 1e-12);
    assert!((a.tension[1] - 0.1 * 9.81).abs() < 1e-12);
    let v = result_json(&a, Some(&Extras::compute(&c.params, &c.state)));
    for key in [
        "xdd",
        "Omega_dot",
        "omega_dot",
        "qdd",
        "tension",
        "energy",
        "momentum",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["omega_dot"].as_array().map(Vec::len), Some(2));
    assert_eq!(v["payload_position"], json!([0.6, -0.7, 0.4]));
    let back: ResultJson = serde_json::from_value(v).expect("result round trip");
    assert_eq!(back.tension, a.tension);
    // Without extras only the required keys.
    let v = result_json(&a, None);
    assert_eq!(v.as_object().map(|o| o.len()), Some(5));
}

#[test]
fn arrays_keep_shape_and_order() {
    let mut second = example();
    second["input"]["f"] = json!(0.0);
    let text = Value::Array(vec![example(), second]).to_string();
    match parse_case_document(&text).expect("array must parse") {
        CaseDocument::Many(v) => {
            assert_eq!(v.len(), 2);
            assert_eq!(v[1].input.f, 0.0);
        }
        CaseDocument::Single(_) => panic!("array parsed as a single case"),
    }
}

#[test]
fn unknown_fields_are_ignored() {
    let mut v = example();
    v["comment"] = json!("hello");
    v["state"]["extra"] = json!([1, 2, 3]);
    assert!(parse_cases(&v.to_string()).is_ok());
}

#[test]
fn case_json_round_trip() {
    let cases = parse_cases(&example().to_string()).expect("parse");
    let json = serde_json::to_string(&cases[0].to_json()).expect("serialise");
    let again = parse_cases(&json).expect("reparse");
    assert_eq!(again, cases);
}

#[test]
fn malformed_json() {
    let e = err_of("{\"params\": ");
    assert_eq!(e.index, None);
    assert_eq!(e.field, "(document)");
    assert!(e.reason.contains("malformed JSON"), "{e}");
    let e = err_of("");
    assert_eq!(e.index, None);
}

#[test]
fn empty_array_and_wrong_top_level() {
    let e = err_of("[]");
    assert_eq!((e.index, e.field.as_str()), (None, "(document)"));
    assert!(e.reason.contains("empty"), "{e}");
    let e = err_of("42");
    assert!(e.reason.contains("expected a case object"), "{e}");
    let e = err_of("[1]");
    assert_eq!(e.index, Some(0));
}

#[test]
fn overflowing_number_is_refused() {
    let text = example().to_string().replace("6.867", "1e400");
    let e = err_of(&text);
    assert!(
        e.reason.contains("number out of range") || e.reason.contains("finite"),
        "{e}"
    );
}

#[test]
fn n_zero() {
    let e = err_in_second(|v| {
        for (k, f) in [
            ("params", "mi"),
            ("params", "li"),
            ("state", "q"),
            ("state", "omega"),
        ] {
            v[k][f] = json!([]);
        }
    });
    assert_eq!(e.index, Some(1));
    assert_eq!(e.field, "params.mi");
    assert!(e.reason.contains("n = 0"), "{e}");
}

#[test]
fn wrong_lengths() {
    let e = err_in_second(|v| v["params"]["li"] = json!([0.1]));
    assert_eq!((e.index, e.field.as_str()), (Some(1), "params.li"));
    let e = err_in_second(|v| v["state"]["omega"] = json!([[0, 0, 0]]));
    assert_eq!(e.field, "state.omega");
    let e = err_in_second(|v| v["state"]["x"] = json!([0, 0]));
    assert_eq!(e.field, "state.x");
    let e = err_in_second(|v| v["state"]["R"] = json!([[1, 0, 0], [0, 1, 0]]));
    assert_eq!(e.field, "state.R");
    let e = err_in_second(|v| v["state"]["q"][1] = json!([0, 0, 1, 0]));
    assert_eq!(e.field, "state.q[1]");
}

#[test]
fn strings_nulls_and_missing_fields() {
    let e = err_in_second(|v| v["params"]["m"] = json!("heavy"));
    assert_eq!((e.index, e.field.as_str()), (Some(1), "params.m"));
    assert_eq!(e.value, "\"heavy\"");
    assert!(e.reason.contains("expected a number"), "{e}");
    let e = err_in_second(|v| v["state"]["q"][1][2] = Value::Null);
    assert_eq!(e.field, "state.q[1][2]");
    let e = err_in_second(|v| {
        v["input"].as_object_mut().map(|o| o.remove("M"));
    });
    assert_eq!(e.field, "input.M");
    assert!(e.reason.contains("missing"), "{e}");
    let e = err_in_second(|v| {
        v.as_object_mut().map(|o| o.remove("state"));
    });
    assert_eq!(e.field, "state");
}

#[test]
fn q_not_unit_and_omega_not_tangent() {
    let e = err_in_second(|v| v["state"]["q"][1] = json!([0, 0, 2]));
    assert_eq!((e.index, e.field.as_str()), (Some(1), "state.q[1]"));
    assert_eq!(e.value, "[0, 0, 2]");
    assert!(e.reason.contains("|q_i|"), "{e}");
    // Within tolerance is accepted.
    let mut ok = example();
    ok["state"]["q"][0] = json!([0, 0, 1.0 + 1e-12]);
    assert!(parse_cases(&ok.to_string()).is_ok());
    let e = err_in_second(|v| v["state"]["omega"][0] = json!([0, 0, 0.5]));
    assert_eq!(e.field, "state.omega[0]");
}

#[test]
fn j_not_spd() {
    let e = err_in_second(|v| v["params"]["J"] = json!([[1, 0, 0], [0, -1, 0], [0, 0, 1]]));
    assert_eq!((e.index, e.field.as_str()), (Some(1), "params.J"));
    assert!(e.reason.contains("positive definite"), "{e}");
    let e = err_in_second(|v| v["params"]["J"] = json!([[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]));
    assert!(e.reason.contains("symmetric"), "{e}");
    let e = err_in_second(|v| v["params"]["J"] = json!([[0, 0, 0], [0, 0, 0], [0, 0, 0]]));
    assert_eq!(e.field, "params.J");
}

/// The parameter rule is `quadcable_params::check`'s (the rule of `--bake` and the emitted
/// `Model::new`): on both sides of every boundary the reference gives its verdict, and a refusal
/// names the field. `check_structure` (every forward-dynamics call) refuses only non-positive
/// masses and lengths; `g` and `J` are left to `validate`.
#[test]
fn parameters_are_decided_by_quadcable_params() {
    use nalgebra::Matrix3;
    use quadcable_params::INERTIA_SYMMETRY_TOL;
    use quadcable_verify::case::{check_structure, validate};
    use quadcable_verify::linear::{hanging_state, paper_params};
    use quadcable_verify::{Input, Params};

    let j0 = [[0.557, 0.0, 0.0], [0.0, 0.557, 0.0], [0.0, 0.0, 1.05]];
    let with_j = |j: [[f64; 3]; 3]| Params {
        j: Matrix3::from_fn(|a, b| j[a][b]),
        ..paper_params(2)
    };
    let mut sets: Vec<(Params, Option<&str>, bool)> = vec![
        (with_j(j0), None, false),
        (
            Params {
                m: 0.0,
                ..with_j(j0)
            },
            Some("params.m"),
            true,
        ),
        (
            Params {
                mi: vec![0.1, -0.1],
                ..with_j(j0)
            },
            Some("params.mi[1]"),
            true,
        ),
        (
            Params {
                li: vec![0.0, 0.1],
                ..with_j(j0)
            },
            Some("params.li[0]"),
            true,
        ),
        (
            Params {
                g: 0.0,
                ..with_j(j0)
            },
            None,
            false,
        ),
        (
            Params {
                g: -1e-12,
                ..with_j(j0)
            },
            Some("params.g"),
            false,
        ),
    ];
    for (factor, ok) in [(0.5, true), (2.0, false)] {
        let mut j = j0;
        j[0][1] = factor * INERTIA_SYMMETRY_TOL * 1.05;
        sets.push((with_j(j), (!ok).then_some("params.J"), false));
    }
    let indefinite = [[1.0, 1.5, 0.0], [1.5, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let singular = [[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let barely = [
        [1.0, 1.0 - 1e-9, 0.0],
        [1.0 - 1e-9, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    let tiny_negative = [[1e-2, 0.0, 0.0], [0.0, 1e-2, 0.0], [0.0, 0.0, -1e-14]];
    sets.push((with_j(indefinite), Some("params.J"), false));
    sets.push((with_j(singular), Some("params.J"), false));
    sets.push((with_j(barely), None, false));
    sets.push((with_j(tiny_negative), Some("params.J"), false));
    let u = Input {
        f: 0.0,
        m: nalgebra::Vector3::zeros(),
    };
    for (p, refused_at, structural) in &sets {
        let s = hanging_state(2);
        let j = [0, 1, 2].map(|a| [p.j[(a, 0)], p.j[(a, 1)], p.j[(a, 2)]]);
        let rule = quadcable_params::check(p.m, &j, p.g, &p.mi, &p.li);
        let got = validate(p, &s, &u);
        assert_eq!(got.is_ok(), rule.is_ok(), "{p:?}: {got:?} vs {rule:?}");
        assert_eq!(
            got.as_ref().err().map(|e| e.field.as_str()),
            *refused_at,
            "{p:?}"
        );
        assert_eq!(check_structure(p, &s, &u).is_err(), *structural, "{p:?}");
    }
    let e = validate(&with_j(indefinite), &hanging_state(2), &u).expect_err("indefinite");
    assert!(
        e.reason.contains("not positive definite") && e.reason.contains("leading principal minors"),
        "{e}"
    );
    assert!(e.reason.contains("[1, -1.25, -1.25]"), "{e}");
}

#[test]
fn non_positive_masses_and_lengths() {
    let e = err_in_second(|v| v["params"]["mi"][1] = json!(-0.1));
    assert_eq!((e.index, e.field.as_str()), (Some(1), "params.mi[1]"));
    assert_eq!(e.value, "-0.1");
    let e = err_in_second(|v| v["params"]["m"] = json!(0));
    assert_eq!(e.field, "params.m");
    let e = err_in_second(|v| v["params"]["li"][0] = json!(0.0));
    assert_eq!(e.field, "params.li[0]");
    let e = err_in_second(|v| v["params"]["g"] = json!(-9.81));
    assert_eq!(e.field, "params.g");
    // g = 0 is accepted.
    let mut ok = example();
    ok["params"]["g"] = json!(0);
    assert!(parse_cases(&ok.to_string()).is_ok());
}

#[test]
fn rotation_not_in_so3() {
    let e = err_in_second(|v| v["state"]["R"] = json!([[1, 0, 0], [0, 1, 0], [0, 0, -1]]));
    assert_eq!((e.index, e.field.as_str()), (Some(1), "state.R"));
    assert!(e.reason.contains("det"), "{e}");
    let e = err_in_second(|v| v["state"]["R"] = json!([[1, 0.1, 0], [0, 1, 0], [0, 0, 1]]));
    assert!(e.reason.contains("orthogonal"), "{e}");
}

#[test]
fn error_display_names_everything() {
    let e = err_in_second(|v| v["state"]["q"][1] = json!([0, 0, 2]));
    let text = e.to_string();
    assert!(
        text.starts_with("case 1: state.q[1] = [0, 0, 2]: "),
        "{text}"
    );
}

#[test]
fn flat_layouts() {
    let c = &parse_cases(&example().to_string()).expect("parse")[0];
    let n = c.links();
    let fp = slice_params(&c.params);
    assert_eq!(fp.len(), slice_params_len(n));
    assert_eq!(fp[0], 0.5);
    assert_eq!(fp[9], 0.0105);
    assert_eq!(fp[10], 9.81);
    assert_eq!(&fp[11..], &[0.1, 0.1, 0.1, 0.1]);
    let fs = slice_state(&c.state);
    assert_eq!(fs.len(), slice_state_len(n));
    assert_eq!(&fs[..3], &[0.6, -0.7, 0.2]);
    assert_eq!(fs[6], 1.0); // R[0][0]
    assert_eq!(&fs[18..21], &[0.0, 0.0, 1.0]); // q_1
    assert_eq!(slice_input(&c.input), [6.867, 0.0, 0.0, 0.0]);
    let a = newton_euler::forward_dynamics(&c.params, &c.state, &c.input).expect("NE");
    let out = slice_out(&a);
    assert_eq!(out.len(), slice_out_len(n));
    assert_eq!(accel_from_slice(n, &out), Some(a.clone()));
    assert_eq!(&out[6 + 6 * n..], a.tension.as_slice());
    assert_eq!(accel_from_slice(n, &out[1..]), None);
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 256,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Arbitrary text never panics the reader.
    #[test]
    fn arbitrary_text_never_panics(text in ".{0,200}") {
        let _ = parse_cases(&text);
    }

    /// Replacing any number of the example by an arbitrary JSON scalar never panics, and any
    /// refusal names a field.
    #[test]
    fn corrupted_example_never_panics(which in 0usize..60, value in prop_oneof![
        Just(json!(null)),
        Just(json!("x")),
        Just(json!(true)),
        Just(json!([])),
        any::<f64>().prop_map(|x| serde_json::Number::from_f64(x).map_or(json!(null), Value::Number)),
    ]) {
        let mut v = example();
        let mut k = 0;
        corrupt(&mut v, which, &mut k, &value);
        if let Err(e) = parse_cases(&v.to_string()) {
            prop_assert_eq!(e.index, Some(0));
            prop_assert!(!e.field.is_empty());
        }
    }
}

/// Replaces the `which`-th number (depth-first) of `v` by `value`.
fn corrupt(v: &mut Value, which: usize, k: &mut usize, value: &Value) {
    match v {
        Value::Number(_) => {
            if *k == which {
                *v = value.clone();
            }
            *k += 1;
        }
        Value::Array(a) => a.iter_mut().for_each(|x| corrupt(x, which, k, value)),
        Value::Object(o) => o.values_mut().for_each(|x| corrupt(x, which, k, value)),
        _ => {}
    }
}

/// The forward-dynamics functions refuse structurally broken model input with an error (no
/// panic): no links, mismatched lengths, non-finite numbers, non-positive masses.
#[test]
fn forward_dynamics_refuses_broken_input() {
    use quadcable_verify::case::ModelError;
    let c = parse_cases(&example().to_string())
        .expect("parse")
        .remove(0);
    let mut broken = Vec::new();
    let mut b = c.clone();
    b.params.mi.clear();
    broken.push(b);
    let mut b = c.clone();
    b.params.li.pop();
    broken.push(b);
    let mut b = c.clone();
    b.state.omega.pop();
    broken.push(b);
    let mut b = c.clone();
    b.state.q[1][0] = f64::NAN;
    broken.push(b);
    let mut b = c.clone();
    b.input.f = f64::INFINITY;
    broken.push(b);
    let mut b = c.clone();
    b.params.mi[0] = 0.0;
    broken.push(b);
    let mut b = c.clone();
    b.params.j = nalgebra::Matrix3::zeros();
    broken.push(b);
    for (k, b) in broken.iter().enumerate() {
        let d = dense::forward_dynamics(&b.params, &b.state, &b.input);
        let n = newton_euler::forward_dynamics(&b.params, &b.state, &b.input);
        assert!(
            matches!(
                d,
                Err(ModelError::Invalid(_)) | Err(ModelError::Singular { .. })
            ),
            "{k}: {d:?}"
        );
        assert!(
            matches!(
                n,
                Err(ModelError::Invalid(_)) | Err(ModelError::Singular { .. })
            ),
            "{k}: {n:?}"
        );
    }
}
