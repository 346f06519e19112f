//! One rule for valid parameters: the generator's `--bake` (`quadcable_codegen::generate` with
//! baked parameters), the emitted `Model::new` and the reference's case validation accept and
//! refuse the same parameter sets, and each agrees with `quadcable_params::check`. The sets sit
//! on both sides of every boundary: signs of masses, lengths and `g`, the relative symmetry
//! tolerance of `J`, and the definiteness of `J` (near-singular, indefinite with a positive
//! diagonal).

use nalgebra::Matrix3;
use std::cell::Cell;

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use quadcable_codegen::{BakedParams, Options};
use quadcable_generated::links2 as m2;
use quadcable_params::INERTIA_SYMMETRY_TOL;
use quadcable_verify::{strategies, Params};

/// The three verdicts (and the shared rule's) on one parameter set of two links.
fn verdicts(m: f64, j: [[f64; 3]; 3], g: f64, mi: [f64; 2], li: [f64; 2]) -> [bool; 4] {
    let rule = quadcable_params::check(m, &j, g, &mi, &li).is_ok();
    let emitted = m2::Model::new(&m2::Params { m, j, g, mi, li }).is_ok();
    let baked = quadcable_codegen::generate(&Options {
        baked: Some(BakedParams {
            m,
            j,
            g,
            mi: mi.to_vec(),
            li: li.to_vec(),
        }),
        ..Options::new(2)
    })
    .is_ok();
    let p = Params {
        m,
        j: Matrix3::from_fn(|a, b| j[a][b]),
        g,
        mi: mi.to_vec(),
        li: li.to_vec(),
    };
    let (s, u) = strategies::hanging_equilibrium(&p);
    let reference = quadcable_verify::case::validate(&p, &s, &u).is_ok();
    [rule, emitted, baked, reference]
}

fn assert_agree(m: f64, j: [[f64; 3]; 3], g: f64, mi: [f64; 2], li: [f64; 2], expect: bool) {
    let v = verdicts(m, j, g, mi, li);
    assert_eq!(
        v, [expect; 4],
        "[rule, emitted Model::new, --bake, reference] disagree or differ from {expect} on \
         m = {m}, J = {j:?}, g = {g}, mi = {mi:?}, li = {li:?}"
    );
}

const J: [[f64; 3]; 3] = [[0.557, 0.0, 0.0], [0.0, 0.557, 0.0], [0.0, 0.0, 1.05]];

#[test]
fn the_boundaries_are_the_same_everywhere() {
    let (mi, li) = ([0.1, 0.2], [0.3, 0.4]);
    assert_agree(0.755, J, 9.81, mi, li, true);
    assert_agree(0.755, J, 0.0, mi, li, true);
    assert_agree(0.755, J, -1e-12, mi, li, false);
    assert_agree(0.0, J, 9.81, mi, li, false);
    assert_agree(-0.1, J, 9.81, mi, li, false);
    assert_agree(0.755, J, 9.81, [0.1, 0.0], li, false);
    assert_agree(0.755, J, 9.81, mi, [-0.3, 0.4], false);
    assert_agree(f64::NAN, J, 9.81, mi, li, false);
    assert_agree(0.755, J, f64::INFINITY, mi, li, false);
    // Symmetry: relative to max |J_ab| = 1.05, on both sides of the tolerance. The old emitted
    // rule (1e-6 of the trace) accepted the second; the reference refused it.
    for (factor, ok) in [(0.5, true), (2.0, false), (1e3, false)] {
        let mut j = J;
        j[0][1] = factor * INERTIA_SYMMETRY_TOL * 1.05;
        assert_agree(0.755, j, 9.81, mi, li, ok);
    }
    // Definiteness: a positive diagonal with an indefinite 2x2 block, a singular J, a J with
    // a tiny positive eigenvalue.
    let indefinite = [[1.0, 1.5, 0.0], [1.5, 1.0, 0.0], [0.0, 0.0, 1.0]];
    assert_agree(0.755, indefinite, 9.81, mi, li, false);
    let singular = [[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    assert_agree(0.755, singular, 9.81, mi, li, false);
    let barely = [
        [1.0, 1.0 - 1e-9, 0.0],
        [1.0 - 1e-9, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    assert_agree(0.755, barely, 9.81, mi, li, true);
}

#[test]
fn random_parameter_sets_get_the_same_verdict() {
    // Drawn so that a fair share of the sets is accepted and the rest fails one rule or another:
    // a positive diagonal with off-diagonal entries large enough for indefinite J, asymmetries
    // on both sides of the tolerance, masses of either sign, negative g.
    let diag = 0.2..1.0f64;
    let off = -0.3..0.3f64;
    let j_entries = (
        proptest::array::uniform3(diag),
        proptest::array::uniform3(off),
    );
    let asym = prop_oneof![
        Just(0.0),
        (-3.0..3.0f64).prop_map(|k| k * INERTIA_SYMMETRY_TOL)
    ];
    let sign = prop_oneof![3 => Just(1.0), 1 => Just(-1.0), 1 => Just(0.0)];
    let strategy = (
        j_entries.prop_map(|(d, o)| [[d[0], o[0], o[1]], [0.0, d[1], o[2]], [0.0, 0.0, d[2]]]),
        asym,
        (sign.clone(), 0.1..2.0f64),
        (sign, -1.0..10.0f64),
    );
    let mut runner = TestRunner::new(Config {
        cases: 200,
        ..Config::default()
    });
    let (accepted, refused) = (Cell::new(0), Cell::new(0));
    runner
        .run(&strategy, |(mut j, asym, (ms, m), (ls, g))| {
            for (a, b) in [(1, 0), (2, 0), (2, 1)] {
                j[a][b] = j[b][a] * (1.0 + asym);
            }
            let v = verdicts(ms * m, j, g, [0.1, 0.2], [ls.max(0.0) + 0.3, 0.4]);
            prop_assert!(
                v.iter().all(|&x| x == v[0]),
                "verdicts [rule, emitted, bake, reference] = {v:?} for m = {}, J = {j:?}, g = {g}",
                ms * m
            );
            let count = if v[0] { &accepted } else { &refused };
            count.set(count.get() + 1);
            Ok(())
        })
        .unwrap();
    let (accepted, refused) = (accepted.get(), refused.get());
    assert!(
        accepted > 20 && refused > 20,
        "accepted {accepted}, refused {refused}"
    );
}
