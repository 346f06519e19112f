//! The rolled step and its Jacobian (the runtime's RKMK4 over links, as the modules above 33
//! links have them), compiled at three links: the committed unrolled `links3`'s step and
//! step-transition matrix, bit for bit (equal as numbers), over random states and inputs.

use proptest::test_runner::TestRunner;

use crate::links3_rolled as r;
use quadcable_generated::links3 as u;

#[test]
fn the_rolled_step_is_the_unrolled_one_bit_for_bit() {
    let mut runner = TestRunner::deterministic();
    let (rolled, unrolled) = crate::rolled_pair::models(&crate::rolled_pair::params());
    let mut jacobians = 0;
    for k in 0..48 {
        let (us, rs) = crate::rolled_pair::draw(&mut runner);
        let (f, moment) = (4.0 + 0.25 * k as f64, [0.01, -0.002 * k as f64, 0.003]);
        let dt = 1e-3 + 4e-4 * k as f64;
        let got = rolled.step(&rs, &r::Input { f, moment }, dt).state;
        let want = unrolled.step(&us, &u::Input { f, moment }, dt).state;
        let pairs = |a: &r::State, b: &u::State| -> Vec<(f64, f64)> {
            let left = a.x.iter().chain(&a.v).chain(a.r.iter().flatten());
            let left = left.chain(&a.omega_body).chain(a.q.iter().flatten());
            let right = b.x.iter().chain(&b.v).chain(b.r.iter().flatten());
            let right = right.chain(&b.omega_body).chain(b.q.iter().flatten());
            let left = left.chain(a.omega.iter().flatten());
            let right = right.chain(b.omega.iter().flatten());
            left.copied().zip(right.copied()).collect()
        };
        for (a, b) in pairs(&got, &want) {
            assert!(a == b, "case {k}: step {a:e} against {b:e}");
        }
        let mut got = Box::new(r::StepJacobian {
            state: [[f64::NAN; r::STATE_DIM]; r::STATE_DIM],
            input: [[f64::NAN; r::INPUT_DIM]; r::STATE_DIM],
        });
        rolled.step_jacobian(&rs, &r::Input { f, moment }, dt, &mut got);
        let mut want = Box::new(u::StepJacobian::ZERO);
        unrolled.step_jacobian(&us, &u::Input { f, moment }, dt, &mut want);
        let rows = got.state.iter().zip(&got.input);
        for (row, (a, b)) in rows.zip(want.state.iter().zip(&want.input)).enumerate() {
            let (left, right) = (a.0.iter().chain(a.1), b.0.iter().chain(b.1));
            for (col, (x, y)) in left.zip(right).enumerate() {
                assert!(x == y, "case {k}: d step[{row}][{col}] {x:e} against {y:e}");
                jacobians += 1;
            }
        }
    }
    assert_eq!(jacobians, 48 * 24 * 28);
}
