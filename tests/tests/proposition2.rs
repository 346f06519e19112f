//! At the hanging equilibrium the generated linearization reduces to the paper's Proposition 2
//! (`M x_dd + G x = B du`), built here in closed form from the printed block matrices.

use nalgebra::{DMatrix, Matrix3, Vector3};
use proptest::prelude::*;
use quadcable_generated::{linearize_flat, tangent_len, AVAILABLE_LINKS};

/// `M`, `G` of Proposition 2 for masses `mi`, lengths `li`: state `[dx (3), C^T xi_i (2 each)]`.
fn proposition2(m: f64, g: f64, mi: &[f64], li: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = mi.len();
    let tail = |i: usize| mi[i..].iter().sum::<f64>();
    let m00 = m + mi.iter().sum::<f64>();
    let m0 = |i: usize| tail(i) * li[i];
    let mij = |i: usize, j: usize| tail(i.max(j)) * li[i] * li[j];
    let dim = 3 + 2 * n;
    let mut big_m = DMatrix::zeros(dim, dim);
    let mut big_g = DMatrix::zeros(dim, dim);
    for k in 0..3 {
        big_m[(k, k)] = m00;
    }
    let e3_hat = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..n {
        // M_xq = -M_0i hat(e3) C, M_qx = M_xq^T
        for r in 0..3 {
            for c in 0..2 {
                let v = -m0(i) * e3_hat[(r, c)];
                big_m[(r, 3 + 2 * i + c)] = v;
                big_m[(3 + 2 * i + c, r)] = v;
            }
        }
        for j in 0..n {
            for c in 0..2 {
                big_m[(3 + 2 * i + c, 3 + 2 * j + c)] = mij(i, j);
            }
        }
        for c in 0..2 {
            big_g[(3 + 2 * i + c, 3 + 2 * i + c)] = tail(i) * g * li[i];
        }
    }
    (big_m, big_g)
}

fn check(n: usize, m: f64, mi: &[f64], li: &[f64], jd: [f64; 3]) {
    let g = 9.81;
    let m00 = m + mi.iter().sum::<f64>();
    let f0 = m00 * g;
    let mut params = vec![m, jd[0], 0.0, 0.0, 0.0, jd[1], 0.0, 0.0, 0.0, jd[2], g];
    params.extend_from_slice(mi);
    params.extend_from_slice(li);
    let mut state = vec![0.0; 18 + 6 * n];
    for k in [6, 10, 14] {
        state[k] = 1.0; // R = I
    }
    for i in 0..n {
        state[18 + 3 * i + 2] = 1.0; // q_i = e3
    }
    let input = [f0, 0.0, 0.0, 0.0];
    let d = tangent_len(n);
    let (mut a, mut b) = (vec![0.0; d * d], vec![0.0; d * 4]);
    linearize_flat(n, &params, &state, &input, &mut a, &mut b).expect("committed module");
    let a = DMatrix::from_row_slice(d, d, &a);
    let b = DMatrix::from_row_slice(d, 4, &b);

    let (big_m, big_g) = proposition2(m, g, mi, li);
    let m_inv = big_m.clone().try_inverse().expect("M is positive definite");
    // Positions of Prop. 2's coordinates in the generated tangent vector.
    let pos: Vec<usize> = (0..3).chain((0..2 * n).map(|k| 12 + k)).collect();
    let vel: Vec<usize> = (3..6).chain((0..2 * n).map(|k| 12 + 2 * n + k)).collect();
    let dim = 3 + 2 * n;
    let expect_acc_pos = -&m_inv * &big_g;
    // Thrust perturbation du = -df e3 + f0 hat(e3) eta at R = I.
    let e3_hat = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let tol = 1e-9;
    let close = |x: f64, y: f64, what: &str| {
        let scale = 1.0 + y.abs();
        assert!(
            (x - y).abs() <= tol * scale,
            "n = {n}: {what}: generated {x}, Prop. 2 {y}"
        );
    };
    for r in 0..dim {
        for c in 0..dim {
            close(
                a[(vel[r], pos[c])],
                expect_acc_pos[(r, c)],
                &format!("A[acc {r}, pos {c}]"),
            );
            close(a[(vel[r], vel[c])], 0.0, &format!("A[acc {r}, vel {c}]"));
            close(
                a[(pos[r], vel[c])],
                if r == c { 1.0 } else { 0.0 },
                "kinematics",
            );
            close(a[(pos[r], pos[c])], 0.0, "kinematics");
        }
        let col = m_inv.column(0).len();
        assert_eq!(col, dim);
        // df column: M^-1 [I; 0] (-e3)
        let minus_e3 = Vector3::new(0.0, 0.0, -1.0);
        let mut expect_f = 0.0;
        for k in 0..3 {
            expect_f += m_inv[(r, k)] * minus_e3[k];
        }
        close(b[(vel[r], 0)], expect_f, &format!("B[acc {r}, f]"));
        for k in 0..3 {
            // eta column k: M^-1 [I; 0] f0 hat(e3) e_k
            let mut expect_eta = 0.0;
            for j in 0..3 {
                expect_eta += m_inv[(r, j)] * f0 * e3_hat[(j, k)];
            }
            close(
                a[(vel[r], 6 + k)],
                expect_eta,
                &format!("A[acc {r}, eta {k}]"),
            );
            close(
                b[(vel[r], 1 + k)],
                0.0,
                "moment does not move x or the links",
            );
        }
    }
    // Attitude: eta_dot = dOmega, dOmega_dot = J^-1 dM.
    for k in 0..3 {
        close(a[(6 + k, 9 + k)], 1.0, "eta_dot = dOmega");
        close(b[(9 + k, 1 + k)], 1.0 / jd[k], "J^-1");
    }
}

#[test]
fn paper_example_n5_reduces_to_proposition_2() {
    check(5, 0.5, &[0.1; 5], &[0.1; 5], [0.00557, 0.00557, 0.0105]);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]
    #[test]
    fn every_committed_module_reduces_to_proposition_2(
        which in 0usize..AVAILABLE_LINKS.len(),
        m in 0.1f64..5.0,
        masses in proptest::collection::vec(0.01f64..1.0, 8),
        lengths in proptest::collection::vec(0.05f64..5.0, 8),
    ) {
        let n = AVAILABLE_LINKS[which];
        check(n, m, &masses[..n], &lengths[..n], [0.01, 0.02, 0.03]);
    }
}
