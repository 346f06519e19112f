//! The flat map as loops over links and jet orders, for the modules whose unrolled flat map
//! passes the build budget (quadcable-codegen's `budget::UNROLLED_FLAT_MAP_MAX_LINKS`).
//!
//! The recurrences are those of quadcable-codegen's `flat.rs` (docs/trajectory-json.md), the same
//! operations in the same order: normalized Taylor coefficients `c_k = x^(k) / k!`, from the tip
//! up `F_i = m_i (g e3 - x_i'') + F_{i+1}`, `q_i = F_i / |F_i|`, `x_{i-1} = x_i - l_i q_i`, each
//! quantity to the order it needs (`F_i`, `q_i` to `2i + 4`), then `W = f R e3` to order 2, the
//! heading, `R`, `Omega`, `Omega_dot` and `M`. Every index is checked (`get`): no panic path.

use super::{sqrt, Real};

type V3 = [Real; 3];

/// The parameter-only values the loops read, computed once per parameter set by `Model::new`.
#[derive(Clone, Copy, Debug)]
pub struct JetParams<const N: usize, const K: usize> {
    /// Quadrotor mass `m`.
    pub m: Real,
    /// Inertia `J`.
    pub j: [[Real; 3]; 3],
    /// Gravity `g`.
    pub g: Real,
    /// Link masses `m_i`.
    pub mi: [Real; N],
    /// Link lengths `l_i`.
    pub li: [Real; N],
    /// The squared slack floor of each link, `(1e-6 (sum_{j>=i} m_j) g)^2`.
    pub floor2: [Real; N],
    /// The squared thrust floor, `(1e-6 (m + sum m_i) g)^2`.
    pub thrust_floor2: Real,
    /// The squared sine floor of the heading check, `1e-12`.
    pub heading_sine2: Real,
    /// `1 / k!`, `k = 0..K`, rounded to [`Real`] from `f64`.
    pub inv_factorial: [Real; K],
}

/// Number of values [`flat_map`] writes for `n` links: `[status, state, f, M, T_1..n,
/// Omega_dot, reference]`.
pub const fn len(n: usize) -> usize {
    56 + 19 * n
}

/// `a[k]`, or zero past its end.
#[inline(always)]
fn at<const K: usize>(a: &[V3; K], k: usize) -> V3 {
    match a.get(k) {
        Some(v) => *v,
        None => [0.0; 3],
    }
}

/// `a[k]`, or zero past its end.
#[inline(always)]
fn at1<const K: usize>(a: &[Real; K], k: usize) -> Real {
    match a.get(k) {
        Some(v) => *v,
        None => 0.0,
    }
}

#[inline(always)]
fn set<T: Copy, const K: usize>(a: &mut [T; K], k: usize, v: T) {
    if let Some(slot) = a.get_mut(k) {
        *slot = v;
    }
}

#[inline(always)]
fn put(out: &mut [Real], k: usize, v: Real) {
    if let Some(slot) = out.get_mut(k) {
        *slot = v;
    }
}

#[inline(always)]
fn put3(out: &mut [Real], k: usize, v: V3) {
    for (c, x) in v.into_iter().enumerate() {
        put(out, k + c, x);
    }
}

#[inline(always)]
fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline(always)]
fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline(always)]
fn scale(s: Real, a: V3) -> V3 {
    [s * a[0], s * a[1], s * a[2]]
}

#[inline(always)]
fn dot(a: V3, b: V3) -> Real {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `if c >= 0 { a } else { b }`, the emitted code's select.
#[inline(always)]
fn select(c: Real, a: Real, b: Real) -> Real {
    if c >= 0.0 {
        a
    } else {
        b
    }
}

/// The norm check of `u = |F|^2`: `>= 0` exactly when `u >= floor2` and `u > 0`.
#[inline(always)]
fn norm_check(u: Real, floor2: Real) -> Real {
    select(-u, -1.0, u - floor2)
}

/// `sum_{j=from..k-from} t(a_j, a_{k-j})` for a symmetric `t`: twice the sum over `j < k - j`
/// (in order) plus the middle term; `None` when the range is empty.
#[inline(always)]
fn symmetric<T: Copy>(a: &[T], k: usize, from: usize, t: impl Fn(T, T) -> Real) -> Option<Real> {
    if k < 2 * from {
        return None;
    }
    let lo = a.get(..=k)?;
    let mut pairs = lo
        .iter()
        .zip(lo.iter().rev())
        .take(k.div_ceil(2))
        .skip(from);
    let doubled = pairs.next().map(|(x, y)| {
        let first = t(*x, *y);
        2.0 * pairs.fold(first, |acc, (x, y)| acc + t(*x, *y))
    });
    let middle = if k.is_multiple_of(2) {
        lo.get(k / 2).map(|m| t(*m, *m))
    } else {
        None
    };
    match (doubled, middle) {
        (Some(d), Some(m)) => Some(d + m),
        (Some(d), None) => Some(d),
        (None, m) => m,
    }
}

/// `m (g e3 - x'')` to `order` into `f`: the coefficients of the second derivative are
/// `(k + 1)(k + 2) c_{k+2}`, folded into the factor `-(k + 1)(k + 2) m`.
#[inline(always)]
fn newton<const K: usize>(x: &[V3; K], m: Real, g: Real, order: usize, f: &mut [V3; K]) {
    for k in 0..=order {
        let factor = m * -(((k + 1) * (k + 2)) as Real);
        let mut v = scale(factor, at(x, k + 2));
        if k == 0 {
            v[2] += m * g;
        }
        set(f, k, v);
    }
}

/// `F / |F|` to `order` into `q`, with `|F|` and the check of its floor; a failed check puts 1
/// in every denominator, so nothing is infinite or NaN. `s` holds the jet of `|F|`.
#[inline(always)]
fn normalize<const K: usize>(
    f: &[V3; K],
    order: usize,
    floor2: Real,
    s: &mut [Real; K],
    q: &mut [V3; K],
) -> (Real, Real) {
    let u = |k: usize| symmetric(f, k, 0, dot).unwrap_or(0.0);
    let u0 = u(0);
    let s0 = sqrt(u0);
    let ok = norm_check(u0, floor2);
    let safe = select(ok, s0, 1.0);
    let inv = 1.0 / safe;
    let half_inv = 0.5 * inv;
    set(s, 0, safe);
    for k in 1..=order {
        let uk = u(k);
        let num = match symmetric(&s[..], k, 1, |x, y| x * y) {
            Some(c) => uk - c,
            None => uk,
        };
        set(s, k, num * half_inv);
    }
    for k in 0..=order {
        // q_k = (f_k - sum_{j=1..k} s_j q_{k-j}) / s_0.
        let mut num = at(f, k);
        if let (Some(sj), Some(qj)) = (s.get(1..=k), q.get(..k)) {
            for (sj, qj) in sj.iter().zip(qj.iter().rev()) {
                num = sub(num, scale(*sj, *qj));
            }
        }
        set(q, k, scale(inv, num));
    }
    (s0, ok)
}

/// The Cauchy cross product `a x b` to `order`: each component summed over `j` in order.
#[inline(always)]
fn cross_jet<const K: usize>(a: &[V3; K], b: &[V3; K], order: usize) -> [V3; K] {
    let mut c = [[0.0; 3]; K];
    for k in 0..=order {
        let mut acc = cross(at(a, 0), at(b, k));
        for j in 1..=k {
            acc = add(acc, cross(at(a, j), at(b, k - j)));
        }
        set(&mut c, k, acc);
    }
    c
}

/// The raw derivative `x^(k) = k! c_k`, `k <= 3`.
#[inline(always)]
fn raw(c: V3, k: usize) -> V3 {
    match k {
        0 | 1 => c,
        2 => scale(2.0, c),
        _ => scale(6.0, c),
    }
}

/// The flat map from the raw payload derivatives `payload[k] = x_n^(k)`, `k = 0..2N+4`
/// (`K = 2N + 5`), and the raw heading derivatives `b1d[k]`, `k = 0..2`, into the first
/// [`len`]`(N)` values of `out` in the layout of the module's `Flat` (the status code first).
pub fn flat_map<const N: usize, const K: usize>(
    p: &JetParams<N, K>,
    payload: &[V3; K],
    b1d: &[V3; 3],
    out: &mut [Real],
) {
    // The offsets of the layout.
    let (q_at, om_at) = (19, 19 + 3 * N);
    let (f_at, moment_at, tension_at) = (19 + 6 * N, 20 + 6 * N, 23 + 6 * N);
    let od_at = 23 + 7 * N;
    let ref_x = 26 + 7 * N;
    let (ref_q, ref_a) = (ref_x + 12, ref_x + 12 + 12 * N);
    let ref_b1d = ref_a + 9;
    let scaled = |v: V3, k: usize| {
        if k < 2 {
            v
        } else {
            scale(at1(&p.inv_factorial, k), v)
        }
    };
    let mut x = [[0.0; 3]; K];
    for (k, (c, d)) in x.iter_mut().zip(payload).enumerate() {
        *c = scaled(*d, k);
    }
    // F_i and F_{i+1} in two buffers that swap roles from link to link.
    let (mut fa, mut fb) = ([[0.0; 3]; K], [[0.0; 3]; K]);
    let mut flip = false;
    let (mut s, mut q) = ([0.0; K], [[0.0; 3]; K]);
    let mut checks = [0.0; N];
    for i in (0..N).rev() {
        let order = 2 * i + 4;
        let (f, below) = if flip { (&mut fb, &fa) } else { (&mut fa, &fb) };
        flip = !flip;
        newton(&x, at1(&p.mi, i), p.g, order, f);
        if i + 1 < N {
            for (fk, bk) in f.iter_mut().zip(below).take(order + 1) {
                *fk = add(*fk, *bk);
            }
        }
        let (t, ok) = normalize(f, order, at1(&p.floor2, i), &mut s, &mut q);
        let li = at1(&p.li, i);
        for (xk, qk) in x.iter_mut().zip(&q).take(order + 1) {
            *xk = sub(*xk, scale(li, *qk));
        }
        put(out, tension_at + i, t);
        set(&mut checks, i, ok);
        put3(out, q_at + 3 * i, at(&q, 0));
        put3(out, om_at + 3 * i, cross(at(&q, 0), at(&q, 1)));
        for k in 0..4 {
            put3(out, ref_q + 12 * i + 3 * k, raw(at(&q, k), k));
        }
    }
    // F_1, the last written.
    let below = if flip { &fa } else { &fb };
    // The quadrotor: W = f R e3 = m (g e3 - a_0) + F_1, to order 2.
    let mut w = [[0.0; 3]; K];
    newton(&x, p.m, p.g, 2, &mut w);
    for (wk, bk) in w.iter_mut().zip(below).take(3) {
        *wk = add(*wk, *bk);
    }
    let mut b3 = [[0.0; 3]; K];
    let (thrust, thrust_ok) = normalize(&w, 2, p.thrust_floor2, &mut s, &mut b3);
    let mut heading = [[0.0; 3]; K];
    for (k, d) in b1d.iter().enumerate() {
        set(&mut heading, k, scaled(*d, k));
    }
    let c = cross_jet(&b3, &heading, 2);
    let mut b2 = [[0.0; 3]; K];
    let heading_floor2 = p.heading_sine2 * dot(b1d[0], b1d[0]);
    let (_, heading_ok) = normalize(&c, 2, heading_floor2, &mut s, &mut b2);
    let b1 = cross_jet(&b2, &b3, 2);
    let rot = |k: usize| -> [V3; 3] {
        let (c1, c2, c3) = (raw(at(&b1, k), k), raw(at(&b2, k), k), raw(at(&b3, k), k));
        [0, 1, 2].map(|r| [c1[r], c2[r], c3[r]])
    };
    let (r, r1, r2) = (rot(0), rot(1), rot(2));
    // vee(R^T A) with (R^T A)_ij = sum_l R_li A_lj.
    let vee_rt = |a: &[V3; 3]| -> V3 {
        let m = |i: usize, j: usize| r[0][i] * a[0][j] + r[1][i] * a[1][j] + r[2][i] * a[2][j];
        [
            0.5 * (m(2, 1) - m(1, 2)),
            0.5 * (m(0, 2) - m(2, 0)),
            0.5 * (m(1, 0) - m(0, 1)),
        ]
    };
    let (omega, omega_dot) = (vee_rt(&r1), vee_rt(&r2));
    let jv = |v: V3| [dot(p.j[0], v), dot(p.j[1], v), dot(p.j[2], v)];
    let moment = add(jv(omega_dot), cross(omega, jv(omega)));
    // The first failing check: links N-1 down to 0, then thrust, then heading.
    let mut status = select(thrust_ok, select(heading_ok, 0.0, 2.0), 1.0);
    for (i, &ok) in checks.iter().enumerate() {
        status = select(ok, status, (3 + i) as Real);
    }
    put(out, 0, status);
    put3(out, 1, at(&x, 0));
    put3(out, 4, at(&x, 1));
    for (row, v) in r.into_iter().enumerate() {
        put3(out, 7 + 3 * row, v);
    }
    put3(out, 16, omega);
    put(out, f_at, thrust);
    put3(out, moment_at, moment);
    put3(out, od_at, omega_dot);
    for k in 0..4 {
        put3(out, ref_x + 3 * k, raw(at(&x, k), k));
    }
    for k in 0..3 {
        put3(out, ref_a + 3 * k, raw(at(&w, k), k).map(|v| -v));
    }
    for (k, d) in b1d.iter().enumerate() {
        put3(out, ref_b1d + 3 * k, *d);
    }
}
