//! A state and parameters for the tests that compare two forms of a function at any `n`.

/// A state on the manifold, in the slice layout: every link bent differently, `flip` of them
/// pointing up (`q_3 < 0`, the other branch of the tangent basis).
pub fn state(n: usize, flip: usize) -> Vec<f64> {
    let (axis, angle) = ([0.3f64, 0.5, 0.8], 0.7f64);
    let norm = axis.iter().map(|a| a * a).sum::<f64>().sqrt();
    let k = axis.map(|a| a / norm);
    let (c, s) = (angle.cos(), angle.sin());
    let mut out = vec![0.1, -0.2, 0.3, 0.4, 0.1, -0.3];
    for a in 0..3 {
        for b in 0..3 {
            let cross = match (a, b) {
                (0, 1) => -k[2],
                (0, 2) => k[1],
                (1, 0) => k[2],
                (1, 2) => -k[0],
                (2, 0) => -k[1],
                (2, 1) => k[0],
                _ => 0.0,
            };
            let id = if a == b { 1.0 } else { 0.0 };
            out.push(c * id + s * cross + (1.0 - c) * k[a] * k[b]);
        }
    }
    out.extend([0.9, -0.6, 1.3]);
    let (mut q, mut w) = (Vec::new(), Vec::new());
    for i in 0..n {
        let t = i as f64;
        let down = if i < flip { -1.0 } else { 1.0 };
        let raw = [0.3 * (1.3 * t + 0.4).sin(), -0.25 * (0.7 * t).cos(), down];
        let len = raw.iter().map(|a| a * a).sum::<f64>().sqrt();
        let qi = raw.map(|a| a / len);
        let a = [0.9, 0.6 - 0.15 * t, -0.4];
        q.extend(qi);
        w.extend([
            qi[1] * a[2] - qi[2] * a[1],
            qi[2] * a[0] - qi[0] * a[2],
            qi[0] * a[1] - qi[1] * a[0],
        ]);
    }
    out.extend(q);
    out.extend(w);
    out
}

/// Parameters in the slice layout `[m, J, g, m_i, l_i]`: a slightly asymmetric inertia, every
/// link a little heavier and longer than the one before.
pub fn params(n: usize) -> Vec<f64> {
    let mut p = vec![
        0.5, 0.00557, 0.0001, 0.0, 0.0001, 0.00557, 0.0, 0.0, 0.0, 0.0105, 9.81,
    ];
    p.extend((0..n).map(|i| 0.1 + 0.01 * i as f64));
    p.extend((0..n).map(|i| 0.1 + 0.02 * i as f64));
    p
}
