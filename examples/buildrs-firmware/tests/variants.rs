//! The two modules `build.rs` generates, against each other: the baked `f32` module's forward
//! dynamics is the run-time-parameter `f64` module's to `f32` rounding.

mod common;

use buildrs_firmware::{baked, runtime};

#[test]
fn baked_f32_matches_runtime_f64_at_a_swinging_state() {
    let (p, state, input) = common::swinging();
    let model = runtime::Model::new(&p).expect("valid parameters");
    let a64 = model.forward_dynamics(&state, &input);

    let to32 = |v: [f64; 3]| v.map(|x| x as f32);
    let state32 = baked::State {
        x: to32(state.x),
        v: to32(state.v),
        r: state.r.map(to32),
        omega_body: to32(state.omega_body),
        q: state.q.map(to32),
        omega: state.omega.map(to32),
    };
    let input32 = baked::Input {
        f: 7.8,
        moment: [0.01, 0.0, -0.02],
    };
    let a32 = baked::Model::new().forward_dynamics(&state32, &input32);
    for (x, y) in a64.to_array().iter().zip(a32.to_array().iter()) {
        assert!((x - *y as f64).abs() < 1e-3 * (1.0 + x.abs()), "{x} vs {y}");
    }
    // The cable hangs under tension and the tensions decrease toward the payload.
    assert!(a64.tension[0] > a64.tension[2] && a64.tension[2] > 0.0);
}
