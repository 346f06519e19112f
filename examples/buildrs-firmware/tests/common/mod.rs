//! What the example's tests share: the aircraft and a swinging state of its run-time-parameter
//! module.

use buildrs_firmware::runtime;

/// The aircraft's parameters, a swinging state (the quadrotor rolled by 0.2 rad, the first and
/// last links deflected opposite ways, every link turning) and a near-hover input.
pub fn swinging() -> (runtime::Params, runtime::State, runtime::Input) {
    let p = runtime::Params {
        m: 0.755,
        j: [[0.0082, 0.0, 0.0], [0.0, 0.0082, 0.0], [0.0, 0.0, 0.0148]],
        g: 9.81,
        mi: [0.012; 3],
        li: [0.5 / 3.0; 3],
    };
    let (c, s) = (0.2f64.cos(), 0.2f64.sin());
    let state = runtime::State {
        x: [0.1, -0.2, -1.0],
        v: [0.3, 0.0, 0.1],
        r: [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]],
        omega_body: [0.1, -0.2, 0.05],
        q: [[s, 0.0, c], [0.0, 0.0, 1.0], [-s, 0.0, c]],
        omega: [[0.0, 0.5, 0.0], [0.3, 0.0, 0.0], [0.0, -0.4, 0.0]],
    };
    let input = runtime::Input {
        f: 7.8,
        moment: [0.01, 0.0, -0.02],
    };
    (p, state, input)
}
