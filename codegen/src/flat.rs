//! The flat map of docs/trajectory-json.md, written once over [`Scalar`] with Taylor-mode jets:
//! from the payload position and its derivatives (orders `0..2n+4`) and the heading (orders
//! `0..2`) to the whole state, the inputs, the tensions and the reference the tracking
//! controller reads.
//!
//! A jet holds normalized Taylor coefficients `c_k = x^(k) / k!`, so that products are Cauchy
//! products without binomial factors. Each quantity carries only the orders it needs: `q_i` and
//! `F_i` orders `0..2i+2`, `x_0` orders `0..4`, `W = f R e3` orders `0..2`. Inputs are raw
//! derivatives (divided by `k!` on entry) and outputs are raw derivatives again.
//!
//! Why jets and not a time-derivative operator (repeated [`crate::Graph::jvp`] with the seeds
//! `x^(k) -> x^(k+1)`): the operator differentiates the expression of each derivative again,
//! so the `k`-th derivative of `q_i = F_i / |F_i|` is an expanded Faà di Bruno sum, while the
//! jet recurrences reuse every lower coefficient. Runtime operations reachable from the outputs
//! (test `jets_take_fewer_operations_than_a_time_derivative_operator`): n = 1: 645 against
//! 800, n = 2: 1023 against 1548, n = 3: 1593 against 2955; the gap grows with the order.

use crate::control::{heading_check, norm_check, thrust_check, Reference};
use crate::fault::Fault;
use crate::model::{Input, Params, State};
use crate::scalar::{la, Scalar, M3, V3};

/// Smallest `|F_i|`, relative to the weight `(sum_{j>=i} m_j) g` it carries, of a taut link.
pub const MIN_TENSION_RATIO: f64 = 1e-6;

/// Status of the flat map: every check passed.
pub const STATUS_OK: f64 = 0.0;
/// Status of the flat map: `|W| < 1e-6 (m + sum m_i) g` (or zero).
pub const STATUS_THRUST: f64 = 1.0;
/// Status of the flat map: `|b3 x b1d| < 1e-6 |b1d|` (or zero).
pub const STATUS_HEADING: f64 = 2.0;
/// Status of the flat map: link `i` (0-based) slack is `STATUS_SLACK + i`.
pub const STATUS_SLACK: f64 = 3.0;

/// Order of the payload jet for `n` links.
pub const fn flat_order(n: usize) -> usize {
    2 * n + 4
}

/// Length of the flat map's output: `[status, state, f, M, T_1..n, Omega_dot, reference]`.
pub const fn flat_map_len(n: usize) -> usize {
    56 + 19 * n
}

/// Length of the flat reference: `[x jets 0..3, q_i jets 0..3, A jets 0..2, b1d jets 0..2]`.
pub const fn reference_len(n: usize) -> usize {
    30 + 12 * n
}

fn factorial(k: usize) -> f64 {
    (1..=k).map(|j| j as f64).product()
}

/// A scalar jet: normalized Taylor coefficients `c_k = x^(k) / k!`, `k = 0..order`.
#[derive(Clone, Debug, PartialEq)]
pub struct Jet<S>(pub Vec<S>);

/// A 3-vector jet: one coefficient vector per order.
#[derive(Clone, Debug, PartialEq)]
pub struct VJet<S>(pub Vec<V3<S>>);

impl<S: Scalar> Jet<S> {
    /// The highest order held.
    pub fn order(&self) -> usize {
        self.0.len() - 1
    }

    /// The jet of raw derivatives `d[k] = x^(k)`.
    pub fn from_raw(d: &[S]) -> Jet<S> {
        Jet(d.iter().enumerate().map(|(k, &x)| scaled(x, k)).collect())
    }

    /// The raw derivative `x^(k) = k! c_k`.
    pub fn raw(&self, k: usize) -> S {
        unscaled(self.0[k], k)
    }

    /// `a + b`, to the smaller order.
    pub fn add(&self, b: &Jet<S>) -> Jet<S> {
        Jet(self.0.iter().zip(&b.0).map(|(&x, &y)| x + y).collect())
    }

    /// `a - b`, to the smaller order.
    pub fn sub(&self, b: &Jet<S>) -> Jet<S> {
        Jet(self.0.iter().zip(&b.0).map(|(&x, &y)| x - y).collect())
    }

    /// `s a` for a constant `s`.
    pub fn scale(&self, s: S) -> Jet<S> {
        Jet(self.0.iter().map(|&x| s * x).collect())
    }

    /// The Cauchy product `a b`, to the smaller order.
    pub fn mul(&self, b: &Jet<S>) -> Jet<S> {
        let k = self.order().min(b.order());
        Jet((0..=k)
            .map(|k| sum((0..=k).map(|j| self.0[j] * b.0[k - j])))
            .collect())
    }

    /// `sqrt(u)` given `s0 = sqrt(u_0)` (or a safe stand-in) and `half_inv = 1 / (2 s0)`:
    /// `s_k = (u_k - sum_{j=1..k-1} s_j s_{k-j}) / (2 s_0)`, the symmetric sum taken once per pair.
    pub fn sqrt(&self, s0: S, half_inv: S) -> Jet<S> {
        let mut s = vec![s0];
        for k in 1..=self.order() {
            let conv = symmetric(k, |j| s[j] * s[k - j], 1);
            let num = match conv {
                Some(c) => self.0[k] - c,
                None => self.0[k],
            };
            s.push(num * half_inv);
        }
        Jet(s)
    }
}

impl<S: Scalar> VJet<S> {
    /// The highest order held.
    pub fn order(&self) -> usize {
        self.0.len() - 1
    }

    /// The jet of raw derivatives `d[k] = x^(k)`.
    pub fn from_raw(d: &[V3<S>]) -> VJet<S> {
        VJet(
            d.iter()
                .enumerate()
                .map(|(k, v)| v.map(|x| scaled(x, k)))
                .collect(),
        )
    }

    /// The raw derivative `x^(k) = k! c_k`.
    pub fn raw(&self, k: usize) -> V3<S> {
        self.0[k].map(|x| unscaled(x, k))
    }

    /// The orders `0..=order` of this jet.
    pub fn truncated(&self, order: usize) -> VJet<S> {
        VJet(self.0[..=order.min(self.order())].to_vec())
    }

    /// `a + b`, to the smaller order.
    pub fn add(&self, b: &VJet<S>) -> VJet<S> {
        VJet(
            self.0
                .iter()
                .zip(&b.0)
                .map(|(&x, &y)| la::add(x, y))
                .collect(),
        )
    }

    /// `a - b`, to the smaller order.
    pub fn sub(&self, b: &VJet<S>) -> VJet<S> {
        VJet(
            self.0
                .iter()
                .zip(&b.0)
                .map(|(&x, &y)| la::sub(x, y))
                .collect(),
        )
    }

    /// `s a` for a constant `s`.
    pub fn scale(&self, s: S) -> VJet<S> {
        VJet(self.0.iter().map(|&x| la::scale(s, x)).collect())
    }

    /// The Cauchy dot product `a . b`, to the smaller order.
    pub fn dot(&self, b: &VJet<S>) -> Jet<S> {
        let k = self.order().min(b.order());
        Jet((0..=k)
            .map(|k| sum((0..=k).map(|j| la::dot(self.0[j], b.0[k - j]))))
            .collect())
    }

    /// `a . a`, each symmetric pair of the Cauchy sum taken once.
    pub fn norm2(&self) -> Jet<S> {
        Jet((0..=self.order())
            .map(|k| symmetric(k, |j| la::dot(self.0[j], self.0[k - j]), 0).unwrap_or_else(S::zero))
            .collect())
    }

    /// The Cauchy cross product `a x b`, to the smaller order.
    pub fn cross(&self, b: &VJet<S>) -> VJet<S> {
        let k = self.order().min(b.order());
        VJet(
            (0..=k)
                .map(|k| {
                    let terms: Vec<V3<S>> =
                        (0..=k).map(|j| la::cross(self.0[j], b.0[k - j])).collect();
                    [0, 1, 2].map(|c| sum(terms.iter().map(|t| t[c])))
                })
                .collect(),
        )
    }

    /// `a / b` for a scalar jet `b` with `inv_b0 = 1 / b_0` (or a safe stand-in):
    /// `q_k = (a_k - sum_{j=1..k} b_j q_{k-j}) / b_0`, to the smaller order. `drop` leaves out
    /// the term `j` of order `k` (a seeded fault).
    pub fn div(&self, b: &Jet<S>, inv_b0: S, drop: Option<(usize, usize)>) -> VJet<S> {
        let order = self.order().min(b.order());
        let mut q: Vec<V3<S>> = Vec::with_capacity(order + 1);
        for k in 0..=order {
            let terms: Vec<V3<S>> = (1..=k)
                .filter(|&j| drop != Some((k, j)))
                .map(|j| la::scale(b.0[j], q[k - j]))
                .collect();
            let num = [0, 1, 2].map(|c| {
                terms
                    .iter()
                    .fold(self.0[k][c], |acc: S, t: &V3<S>| acc - t[c])
            });
            q.push(la::scale(inv_b0, num));
        }
        VJet(q)
    }

    /// `m (g e3 - x'')` to order `order`: the coefficients of the second derivative are
    /// `(k + 1)(k + 2) c_{k+2}`, folded into the parameter-only factor `-(k + 1)(k + 2) m`.
    pub fn newton(&self, m: S, g: S, order: usize) -> VJet<S> {
        VJet(
            (0..=order)
                .map(|k| {
                    let factor = m * S::from_f64(-(((k + 1) * (k + 2)) as f64));
                    let mut f = la::scale(factor, self.0[k + 2]);
                    if k == 0 {
                        f[2] = f[2] + m * g;
                    }
                    f
                })
                .collect(),
        )
    }
}

/// `c / k!` (no operation for `k < 2`).
fn scaled<S: Scalar>(x: S, k: usize) -> S {
    if k < 2 {
        x
    } else {
        S::from_f64(1.0 / factorial(k)) * x
    }
}

/// `k! c` (no operation for `k < 2`).
fn unscaled<S: Scalar>(x: S, k: usize) -> S {
    if k < 2 {
        x
    } else {
        S::from_f64(factorial(k)) * x
    }
}

/// A sum of terms in order (`None` for no term).
fn sum<S: Scalar>(mut terms: impl Iterator<Item = S>) -> S {
    let first = terms.next().unwrap_or_else(S::zero);
    terms.fold(first, |a, t| a + t)
}

/// `sum_{j=from..k-from} t(j)` with `t(j) = t(k - j)` symmetric: `2 sum_{j < k - j} t(j)`
/// plus the middle term; `None` when the range is empty.
fn symmetric<S: Scalar>(k: usize, t: impl Fn(usize) -> S, from: usize) -> Option<S> {
    if k < 2 * from {
        return None;
    }
    let pairs: Vec<S> = (from..).take_while(|&j| j < k - j).map(&t).collect();
    let middle = k.is_multiple_of(2).then(|| t(k / 2));
    let doubled = (!pairs.is_empty()).then(|| S::from_f64(2.0) * sum(pairs.into_iter()));
    match (doubled, middle) {
        (Some(d), Some(m)) => Some(d + m),
        (Some(d), None) => Some(d),
        (None, m) => m,
    }
}

/// `F / |F|` and `|F|` as jets, with the check `c = check(|F|^2) >= 0` of the degeneracy floor;
/// when the check fails, `|F|` is replaced by 1 in every denominator, so nothing is infinite or
/// NaN.
fn normalize<S: Scalar>(
    f: &VJet<S>,
    check: impl FnOnce(S) -> S,
    drop: Option<(usize, usize)>,
) -> (VJet<S>, S, S) {
    let u = f.norm2();
    let s0 = u.0[0].sqrt();
    let ok = check(u.0[0]);
    let safe = S::select(ok, s0, S::one());
    let inv = safe.recip();
    let s = u.sqrt(safe, S::from_f64(0.5) * inv);
    (f.div(&s, inv, drop), s0, ok)
}

/// The shape of one field of the rolled flat map's parameters ([`JET_PARAMS`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JetShape {
    /// One number.
    One,
    /// A 3 x 3 matrix, row by row.
    Matrix,
    /// One number per link.
    Links,
    /// One number per jet order `0..=2n+4`.
    Orders,
}

impl JetShape {
    /// How many numbers the field holds at `n` links.
    pub const fn len(self, n: usize) -> usize {
        match self {
            JetShape::One => 1,
            JetShape::Matrix => 9,
            JetShape::Links => n,
            JetShape::Orders => flat_order(n) + 1,
        }
    }
}

/// The fields of the rolled flat map's parameters (`flat_jets::JetParams` of the runtime), in the
/// order of [`jet_params`]: the one declaration of their layout.
pub const JET_PARAMS: [(&str, JetShape); 9] = [
    ("m", JetShape::One),
    ("j", JetShape::Matrix),
    ("g", JetShape::One),
    ("mi", JetShape::Links),
    ("li", JetShape::Links),
    ("floor2", JetShape::Links),
    ("thrust_floor2", JetShape::One),
    ("heading_sine2", JetShape::One),
    ("inv_factorial", JetShape::Orders),
];

/// The parameter-only values the rolled flat map reads, in the layout of [`JET_PARAMS`]: `m`,
/// `J`, `g`, `m_i`, `l_i`, each link's squared slack floor, the squared thrust floor, the squared
/// heading sine floor and `1 / k!`, computed by the operations [`flat_map`] uses.
pub fn jet_params<S: Scalar>(p: &Params<S>) -> Vec<S> {
    let n = p.mi.len();
    let small = |ratio: f64, mass: S| {
        let floor = S::from_f64(ratio) * mass * p.g;
        floor * floor
    };
    let mut floor2 = vec![S::zero(); n];
    let mut tail = p.mi[n - 1];
    for i in (0..n).rev() {
        if i + 1 < n {
            tail = tail + p.mi[i];
        }
        floor2[i] = small(MIN_TENSION_RATIO, tail);
    }
    let m00 = p.mi.iter().fold(p.m, |acc, &mi| acc + mi);
    let thrust = S::from_f64(crate::control::MIN_THRUST_RATIO) * m00 * p.g;
    let sine = crate::control::MIN_HEADING_SINE;
    let mut out = vec![p.m];
    out.extend(p.j.iter().flatten().copied());
    out.push(p.g);
    out.extend(p.mi.iter().copied());
    out.extend(p.li.iter().copied());
    out.extend(floor2);
    out.push(thrust * thrust);
    out.push(S::from_f64(sine * sine));
    out.extend((0..=flat_order(n)).map(|k| S::from_f64(1.0 / factorial(k))));
    out
}

/// What the flat map returns, in the layout of [`FlatMap::flatten`].
#[derive(Clone, Debug)]
pub struct FlatMap<S> {
    /// 0 ok, 1 thrust degenerate, 2 heading degenerate, `3 + i` link `i` (0-based) slack; the
    /// first failing check among: links `n-1` down to 0, thrust, heading.
    pub status: S,
    /// The state on the trajectory.
    pub state: State<S>,
    /// The inputs `f = |W|`, `M = J Omega_dot + Omega x J Omega`.
    pub input: Input<S>,
    /// Link tensions `T_i = |F_i|`.
    pub tension: Vec<S>,
    /// `Omega_dot = vee(R^T R'')`.
    pub omega_dot_body: V3<S>,
    /// The reference of the tracking controller.
    pub reference: Reference<S>,
}

impl<S: Scalar> FlatMap<S> {
    /// `[status, state (x, v, R rows, Omega, q_i, omega_i), f, M, T_1..n, Omega_dot,
    /// reference (Reference::flatten)]`, `56 + 19 n` values.
    pub fn flatten(&self) -> Vec<S> {
        let s = &self.state;
        let mut out = vec![self.status];
        out.extend(s.x);
        out.extend(s.v);
        out.extend(s.r.iter().flatten());
        out.extend(s.omega_body);
        out.extend(s.q.iter().flatten());
        out.extend(s.omega.iter().flatten());
        out.push(self.input.f);
        out.extend(self.input.moment);
        out.extend(self.tension.iter().copied());
        out.extend(self.omega_dot_body);
        out.extend(self.reference.flatten());
        out
    }
}

/// The flat map (docs/trajectory-json.md) from the raw payload derivatives `payload[k] = x_n^(k)`,
/// `k = 0..2n+4`, and the raw heading derivatives `b1d[k]`, `k = 0..2`.
pub fn flat_map<S: Scalar>(p: &Params<S>, payload: &[V3<S>], b1d: &[V3<S>; 3]) -> FlatMap<S> {
    flat_map_with(p, payload, b1d, Fault::None)
}

/// [`flat_map`] with an optional seeded fault.
pub(crate) fn flat_map_with<S: Scalar>(
    p: &Params<S>,
    payload: &[V3<S>],
    b1d: &[V3<S>; 3],
    fault: Fault,
) -> FlatMap<S> {
    let n = p.mi.len();
    debug_assert_eq!(payload.len(), flat_order(n) + 1);
    // Squared link floors: (ratio mass g)^2, parameter-only.
    let small = |ratio: f64, mass: S| {
        let floor = S::from_f64(ratio) * mass * p.g;
        floor * floor
    };
    // From the tip up: F_i = m_i (g e3 - a_i) + F_{i+1}, q_i = F_i / |F_i|, x_{i-1} = x_i - l_i q_i.
    let mut x = VJet::from_raw(payload);
    let mut below: Option<VJet<S>> = None;
    let mut tail = p.mi[n - 1];
    let mut q = vec![VJet(Vec::new()); n];
    let (mut tension, mut checks) = (vec![S::zero(); n], vec![S::zero(); n]);
    for i in (0..n).rev() {
        let order = 2 * i + 4;
        if i + 1 < n {
            tail = tail + p.mi[i];
        }
        let mass = if fault == Fault::FlatLinkMass && i == 0 {
            p.mi[0] * S::from_f64(1.0 + 1e-6)
        } else {
            p.mi[i]
        };
        let mut f = x.newton(mass, p.g, order);
        if let Some(b) = &below {
            f = f.add(b);
        }
        let drop = (fault == Fault::FlatJetTerm && i == n - 1).then_some((2, 1));
        let floor2 = small(MIN_TENSION_RATIO, tail);
        let (qi, t, ok) = normalize(&f, |u| norm_check(u, floor2), drop);
        x = x.truncated(order).sub(&qi.scale(p.li[i]));
        tension[i] = t;
        checks[i] = ok;
        q[i] = qi;
        below = Some(f);
    }
    // The quadrotor: W = f R e3 = m (g e3 - a_0) + F_1, to order 2.
    let m00 = p.mi.iter().fold(p.m, |acc, &mi| acc + mi);
    let mut w = x.newton(p.m, p.g, 2);
    if let Some(f1) = &below {
        w = w.add(&f1.truncated(2));
    }
    let (b3, thrust, thrust_ok) = normalize(&w, |u| thrust_check(u, m00, p.g), None);
    // A seeded fault reads the heading's second derivative as zero.
    let heading = if fault == Fault::FlatHeadingAcceleration {
        VJet::from_raw(&[b1d[0], b1d[1], [S::zero(); 3]])
    } else {
        VJet::from_raw(b1d)
    };
    let c = b3.cross(&heading);
    let (b2, _, heading_ok) = normalize(&c, |u| heading_check(u, b1d[0]), None);
    let b1 = b2.cross(&b3);
    let rot = |k: usize| -> M3<S> {
        let (c1, c2, c3) = (b1.raw(k), b2.raw(k), b3.raw(k));
        [0, 1, 2].map(|r| [c1[r], c2[r], c3[r]])
    };
    let (r, r1, r2) = (rot(0), rot(1), rot(2));
    let rt = crate::control::transpose(&r);
    let omega = crate::control::vee(&la::mat_mul(&rt, &r1));
    let omega_dot = crate::control::vee(&la::mat_mul(&rt, &r2));
    let moment = la::add(
        la::mat_vec(&p.j, omega_dot),
        la::cross(omega, la::mat_vec(&p.j, omega)),
    );
    // The first failing check: links n-1 down to 0, then thrust, then heading.
    let code = |c: f64| S::from_f64(c);
    let mut status = S::select(
        thrust_ok,
        S::select(heading_ok, code(STATUS_OK), code(STATUS_HEADING)),
        code(STATUS_THRUST),
    );
    for (i, &ok) in checks.iter().enumerate() {
        status = S::select(ok, status, code(STATUS_SLACK + i as f64));
    }
    let state = State {
        x: x.raw(0),
        v: x.raw(1),
        r,
        omega_body: omega,
        q: q.iter().map(|qi| qi.raw(0)).collect(),
        omega: q.iter().map(|qi| la::cross(qi.raw(0), qi.raw(1))).collect(),
    };
    let reference = Reference {
        x: [0, 1, 2, 3].map(|k| x.raw(k)),
        q: q.iter().map(|qi| [0, 1, 2, 3].map(|k| qi.raw(k))).collect(),
        a: [0, 1, 2].map(|k| w.raw(k).map(|v| -v)),
        b1d: *b1d,
    };
    FlatMap {
        status,
        state,
        input: Input { f: thrust, moment },
        tension,
        omega_dot_body: omega_dot,
        reference,
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// `F(t) = (1 + t^2) (cos t, sin t, 0)`: `|F| = 1 + t^2`, `F / |F| = (cos t, sin t, 0)`.
    #[test]
    fn normalization_matches_a_closed_form() {
        let t0 = 0.3f64;
        let order = 9;
        let p = [1.0 + t0 * t0, 2.0 * t0, 2.0];
        let trig = |k: usize| {
            let phase = t0 + k as f64 * std::f64::consts::FRAC_PI_2;
            [phase.cos(), phase.sin(), 0.0]
        };
        let binom = |k: usize, j: usize| factorial(k) / (factorial(j) * factorial(k - j));
        let raw: Vec<V3<f64>> = (0..=order)
            .map(|k| {
                (0..=k.min(2)).fold([0.0; 3], |acc, j| {
                    la::add(acc, la::scale(binom(k, j) * p[j], trig(k - j)))
                })
            })
            .collect();
        let (q, s0, ok) = normalize(&VJet::from_raw(&raw), |u| norm_check(u, 1e-6), None);
        assert!(ok >= 0.0);
        assert!((s0 - p[0]).abs() < 1e-15);
        for k in 0..=order {
            // Coefficients c_k = q^(k) / k! to rounding.
            let (got, want) = (q.0[k], trig(k).map(|v| v / factorial(k)));
            for c in 0..3 {
                assert!(
                    (got[c] - want[c]).abs() < 1e-14,
                    "order {k}: {got:?} against {want:?}"
                );
            }
        }
        let s = VJet::from_raw(&raw).norm2();
        let root = s.sqrt(p[0], 0.5 / p[0]);
        for k in 0..=order {
            let want = if k < 3 { p[k] / factorial(k) } else { 0.0 };
            assert!((root.0[k] - want).abs() < 1e-14, "sqrt order {k}");
        }
        // The jet algebra's identities: q |F| = F, (a x b) . a = 0.
        let qs = q.0.iter().map(|v| v[0]).collect::<Vec<_>>();
        let back = Jet(qs).mul(&root);
        for k in 0..=order {
            assert!((back.0[k] - VJet::from_raw(&raw).0[k][0]).abs() < 1e-12);
        }
        let f = VJet::from_raw(&raw);
        let e = VJet::from_raw(&[[0.1, 0.2, 0.9], [0.3, -0.1, 0.0], [0.0, 0.5, 0.2]]);
        let triple = f.cross(&e).dot(&f);
        assert!(triple.0.iter().all(|v| v.abs() < 1e-12));
    }

    fn params(n: usize) -> Params<f64> {
        Params {
            m: 0.6,
            j: [[0.01, 0.001, 0.0], [0.001, 0.012, 0.0], [0.0, 0.0, 0.02]],
            g: 9.81,
            mi: (0..n).map(|i| 0.1 + 0.02 * i as f64).collect(),
            li: (0..n).map(|i| 0.2 + 0.05 * i as f64).collect(),
        }
    }

    /// `jet_params` writes the layout `JET_PARAMS` declares.
    #[test]
    fn jet_params_have_the_declared_layout() {
        for n in [1, 4, 64] {
            let p = params(n);
            let v = jet_params(&p);
            let len: usize = JET_PARAMS.iter().map(|(_, s)| s.len(n)).sum();
            assert_eq!(v.len(), len);
            let at = |name: &str| {
                let k = JET_PARAMS.iter().position(|(f, _)| *f == name).unwrap();
                JET_PARAMS[..k].iter().map(|(_, s)| s.len(n)).sum::<usize>()
            };
            assert_eq!(v[at("g")], p.g);
            assert_eq!(v[at("li") + n - 1], p.li[n - 1]);
            assert_eq!(v[at("inv_factorial") + 3], 1.0 / 6.0);
        }
    }

    #[test]
    fn hover_hangs_every_link_straight_down() {
        for n in [1, 2, 5] {
            let p = params(n);
            let mut payload = vec![[0.0; 3]; flat_order(n) + 1];
            payload[0] = [0.4, -0.3, -1.0];
            let b1d = [[1.0, 0.0, 0.0], [0.0; 3], [0.0; 3]];
            let out = flat_map(&p, &payload, &b1d);
            assert_eq!(out.status, STATUS_OK);
            let total: f64 = p.m + p.mi.iter().sum::<f64>();
            assert!((out.input.f - total * p.g).abs() < 1e-12);
            let mut x = payload[0];
            for i in (0..n).rev() {
                let carried: f64 = p.mi[i..].iter().sum();
                assert!((out.tension[i] - carried * p.g).abs() < 1e-12);
                assert_eq!(out.state.q[i], [0.0, 0.0, 1.0]);
                assert_eq!(out.state.omega[i], [0.0; 3]);
                x[2] -= p.li[i];
            }
            for k in 0..3 {
                assert!((out.state.x[k] - x[k]).abs() < 1e-15);
                for c in 0..3 {
                    let id = if k == c { 1.0 } else { 0.0 };
                    assert!((out.state.r[k][c] - id).abs() < 1e-15);
                }
            }
            assert!(out.state.omega_body.iter().all(|v| v.abs() < 1e-15));
            assert!(out.input.moment.iter().all(|v| v.abs() < 1e-15));
            let a = out.reference.a[0];
            assert!(a[0] == 0.0 && a[1] == 0.0 && (a[2] + total * p.g).abs() < 1e-12);
        }
    }

    #[test]
    fn degenerate_cases_return_their_status_and_finite_values() {
        let n = 3;
        let p = params(n);
        let mut payload = vec![[0.0; 3]; flat_order(n) + 1];
        let e1 = [[1.0, 0.0, 0.0], [0.0; 3], [0.0; 3]];
        // Free fall: the last link (and every other) carries nothing; the largest index wins.
        payload[2] = [0.0, 0.0, p.g];
        let out = flat_map(&p, &payload, &e1);
        assert_eq!(out.status, STATUS_SLACK + (n - 1) as f64);
        assert!(out.flatten().iter().all(|v| v.is_finite()));
        // Hanging, heading straight down: the heading check.
        payload[2] = [0.0; 3];
        let down = [[0.0, 0.0, 1.0], [0.0; 3], [0.0; 3]];
        let out = flat_map(&p, &payload, &down);
        assert_eq!(out.status, STATUS_HEADING);
        assert!(out.flatten().iter().all(|v| v.is_finite()));
        // No heading at all.
        let out = flat_map(&p, &payload, &[[0.0; 3]; 3]);
        assert_eq!(out.status, STATUS_HEADING);
        assert!(out.flatten().iter().all(|v| v.is_finite()));
        // Zero gravity at rest: every tension is zero, the last link is reported.
        let mut p0 = p.clone();
        p0.g = 0.0;
        let out = flat_map(&p0, &payload, &e1);
        assert_eq!(out.status, STATUS_SLACK + (n - 1) as f64);
        assert!(out.flatten().iter().all(|v| v.is_finite()));
    }

    /// Runtime operations reachable from `outputs`.
    fn runtime_ops(g: &crate::Graph, outputs: &[crate::ExprId]) -> usize {
        g.runtime_ops(outputs).values().sum()
    }

    fn symbols(n: usize) -> (Params<Sym>, Vec<V3<Sym>>, [V3<Sym>; 3]) {
        use crate::SymbolKind::{Param, Runtime};
        let v3 = |p: String, kind| [0, 1, 2].map(|c| Sym::symbol(&format!("{p}[{c}]"), kind));
        let p = Params {
            m: Sym::symbol("p.m", Param),
            j: [0, 1, 2].map(|a| v3(format!("p.j[{a}]"), Param)),
            g: Sym::symbol("p.g", Param),
            mi: (0..n)
                .map(|i| Sym::symbol(&format!("p.mi[{i}]"), Param))
                .collect(),
            li: (0..n)
                .map(|i| Sym::symbol(&format!("p.li[{i}]"), Param))
                .collect(),
        };
        let payload = (0..=flat_order(n))
            .map(|k| v3(format!("payload[{k}]"), Runtime))
            .collect();
        let b1d = [0, 1, 2].map(|k| v3(format!("b1d[{k}]"), Runtime));
        (p, payload, b1d)
    }

    use crate::expr::{with_graph, Graph, Sym};

    fn jet_ops(n: usize) -> usize {
        let (ids, g) = with_graph(Graph::new(), || {
            let (p, payload, b1d) = symbols(n);
            let out = flat_map(&p, &payload, &b1d).flatten();
            out.iter().map(|s| s.id()).collect::<Vec<_>>()
        });
        runtime_ops(&g, &ids)
    }

    /// The same map by a time-derivative operator: the order-0 formulas, differentiated by
    /// repeated `jvp` along the seeds `x^(k) -> x^(k+1)`, with the same checks and safe
    /// denominators.
    fn operator_ops(n: usize) -> usize {
        let (ids, g) = with_graph(Graph::new(), || {
            let (p, payload, b1d) = symbols(n);
            let mut seeds = Vec::new();
            for k in 0..flat_order(n) {
                for c in 0..3 {
                    seeds.push((payload[k][c].id(), payload[k + 1][c].id()));
                }
            }
            for k in 0..2 {
                for c in 0..3 {
                    seeds.push((b1d[k][c].id(), b1d[k + 1][c].id()));
                }
            }
            let d = |e: &[Sym]| -> Vec<Sym> {
                let ids: Vec<crate::ExprId> = e.iter().map(|s| s.id()).collect();
                crate::expr::current(|g| g.jvp(&ids, &seeds))
                    .into_iter()
                    .map(Sym)
                    .collect()
            };
            let d3 = |v: V3<Sym>| {
                let w = d(&v);
                [w[0], w[1], w[2]]
            };
            let unit = |f: V3<Sym>, check: &dyn Fn(Sym) -> Sym| {
                let u = la::dot(f, f);
                let ok = check(u);
                let s0 = u.sqrt();
                (
                    la::scale(Sym::select(ok, s0, Sym::one()).recip(), f),
                    s0,
                    ok,
                )
            };
            let newton = |m: Sym, x: V3<Sym>| {
                let a = d3(d3(x));
                la::scale(m, [-a[0], -a[1], p.g - a[2]])
            };
            let sq = |r: f64, mass: Sym| {
                let f = Sym::from_f64(r) * mass * p.g;
                f * f
            };
            let mut x = payload[0];
            let mut below: Option<V3<Sym>> = None;
            let mut tail = p.mi[n - 1];
            let mut q = vec![[Sym::zero(); 3]; n];
            let mut out = Vec::new();
            let mut checks = vec![Sym::zero(); n];
            for i in (0..n).rev() {
                if i + 1 < n {
                    tail = tail + p.mi[i];
                }
                let mut f = newton(p.mi[i], x);
                if let Some(b) = below {
                    f = la::add(f, b);
                }
                let floor2 = sq(MIN_TENSION_RATIO, tail);
                let (qi, t, ok) = unit(f, &|u| norm_check(u, floor2));
                out.push(t);
                checks[i] = ok;
                q[i] = qi;
                x = la::sub(x, la::scale(p.li[i], qi));
                below = Some(f);
            }
            let m00 = p.mi.iter().fold(p.m, |a, &m| a + m);
            let w = la::add(newton(p.m, x), below.unwrap_or([Sym::zero(); 3]));
            let (b3, f, thrust_ok) = unit(w, &|u| thrust_check(u, m00, p.g));
            let c = la::cross(b3, b1d[0]);
            let (b2, _, heading_ok) = unit(c, &|u| heading_check(u, b1d[0]));
            let b1 = la::cross(b2, b3);
            let r: Vec<Sym> = (0..3).flat_map(|k| [b1[k], b2[k], b3[k]]).collect();
            let r1 = d(&r);
            let r2 = d(&r1);
            let m3 = |v: &[Sym]| [0, 1, 2].map(|a| [0, 1, 2].map(|b| v[3 * a + b]));
            let rt = crate::control::transpose(&m3(&r));
            let om = crate::control::vee(&la::mat_mul(&rt, &m3(&r1)));
            let om_dot = crate::control::vee(&la::mat_mul(&rt, &m3(&r2)));
            let moment = la::add(
                la::mat_vec(&p.j, om_dot),
                la::cross(om, la::mat_vec(&p.j, om)),
            );
            let mut status = Sym::select(
                thrust_ok,
                Sym::select(heading_ok, Sym::zero(), Sym::from_f64(2.0)),
                Sym::one(),
            );
            for (i, &ok) in checks.iter().enumerate() {
                status = Sym::select(ok, status, Sym::from_f64(3.0 + i as f64));
            }
            out.push(status);
            out.extend(r);
            out.extend(om);
            out.extend(om_dot);
            out.extend(moment);
            out.push(f);
            let mut xk = x;
            for _ in 0..4 {
                out.extend(xk);
                xk = d3(xk);
            }
            for qi in &q {
                let mut qk = *qi;
                out.extend(la::cross(qk, d3(qk)));
                for _ in 0..4 {
                    out.extend(qk);
                    qk = d3(qk);
                }
            }
            let mut ak = w;
            for _ in 0..3 {
                out.extend(ak.map(|v| -v));
                ak = d3(ak);
            }
            out.iter().map(|s| s.id()).collect::<Vec<_>>()
        });
        runtime_ops(&g, &ids)
    }

    #[test]
    fn jets_take_fewer_operations_than_a_time_derivative_operator() {
        for n in [1, 2, 3] {
            let (jets, operator) = (jet_ops(n), operator_ops(n));
            println!("n = {n}: jets {jets} ops, time-derivative operator {operator} ops");
            assert!(jets < operator, "n = {n}: jets {jets} against {operator}");
        }
    }

    /// Lissajous payload derivatives `x^(k)` at `t` and a turning heading.
    pub(crate) fn lissajous(n: usize, t: f64) -> (Vec<V3<f64>>, [V3<f64>; 3]) {
        let (amp, freq, phase) = ([0.4, 0.3, 0.2], [1.1, 1.7, 0.9], [0.1, 0.5, -0.3]);
        let payload = (0..=flat_order(n))
            .map(|k| {
                [0, 1, 2].map(|c| {
                    let arg = freq[c] * t + phase[c] + k as f64 * std::f64::consts::FRAC_PI_2;
                    let base = if k == 0 { [0.1, -0.2, -1.0][c] } else { 0.0 };
                    base + amp[c] * freq[c].powi(k as i32) * arg.sin()
                })
            })
            .collect();
        let (psi, rate) = (0.3 + 0.4 * t, 0.4);
        let b1d = [
            [psi.cos(), psi.sin(), 0.0],
            [-rate * psi.sin(), rate * psi.cos(), 0.0],
            [-rate * rate * psi.cos(), -rate * rate * psi.sin(), 0.0],
        ];
        (payload, b1d)
    }

    /// On a moving trajectory, the forward dynamics at the flat state under the flat inputs
    /// reproduces the jets' accelerations, tensions and `Omega_dot`.
    #[test]
    fn forward_dynamics_at_the_flat_state_follows_the_jets() {
        for n in [1, 2, 3, 5] {
            let p = params(n);
            let (payload, b1d) = lissajous(n, 0.7);
            let out = flat_map(&p, &payload, &b1d);
            assert_eq!(out.status, STATUS_OK);
            let acc = crate::model::forward_dynamics(&p, &out.state, &out.input);
            let close = |a: f64, b: f64, what: &str| {
                assert!(
                    (a - b).abs() <= 1e-9 * (1.0 + b.abs()),
                    "n = {n}, {what}: {a} against {b}"
                );
            };
            for c in 0..3 {
                close(acc.xdd[c], out.reference.x[2][c], "xdd");
                close(acc.omega_dot_body[c], out.omega_dot_body[c], "Omega_dot");
                for i in 0..n {
                    close(acc.qdd[i][c], out.reference.q[i][2][c], "qdd");
                }
            }
            for i in 0..n {
                close(acc.tension[i], out.tension[i], "tension");
            }
            // R in SO(3), b3 along the thrust, b1 in the plane of b1d and b3.
            let r = out.state.r;
            let rtr = la::mat_mul(&crate::control::transpose(&r), &r);
            for a in 0..3 {
                for b in 0..3 {
                    close(rtr[a][b], if a == b { 1.0 } else { 0.0 }, "R^T R");
                }
            }
            let re3 = [r[0][2], r[1][2], r[2][2]];
            let a0 = out.reference.a[0];
            for c in 0..3 {
                close(-out.input.f * re3[c], a0[c], "A = -f R e3");
            }
        }
    }
}
