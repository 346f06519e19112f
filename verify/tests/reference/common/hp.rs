//! A high-precision (double-double, about 32 digits) Newton-Euler evaluation used as ground
//! truth when measuring the accuracy of the f64 formulations. Inputs are read exactly from f64;
//! only the outputs are rounded.

use std::ops::{Add, Div, Mul, Neg, Sub};

use nalgebra::Vector3;
use qd::Quad;
use quadcable_verify::{Accel, Input, Params, State};

/// Double-double with the accurate (not "sloppy") addition.
#[derive(Clone, Copy, Debug)]
pub struct Dd(Quad);

impl Dd {
    pub fn from(x: f64) -> Self {
        Dd(Quad::from_f64(x))
    }
    pub fn f64(self) -> f64 {
        self.0 .0 + self.0 .1
    }
}

impl Add for Dd {
    type Output = Dd;
    fn add(self, o: Dd) -> Dd {
        Dd(self.0.add_accurate(o.0))
    }
}
impl Sub for Dd {
    type Output = Dd;
    fn sub(self, o: Dd) -> Dd {
        Dd(self.0.sub_accurate(o.0))
    }
}
impl Mul for Dd {
    type Output = Dd;
    fn mul(self, o: Dd) -> Dd {
        Dd(self.0 * o.0)
    }
}
impl Div for Dd {
    type Output = Dd;
    fn div(self, o: Dd) -> Dd {
        Dd(self.0 / o.0)
    }
}
impl Neg for Dd {
    type Output = Dd;
    fn neg(self) -> Dd {
        Dd(-self.0)
    }
}

#[derive(Clone, Copy, Debug)]
struct V3([Dd; 3]);

impl V3 {
    fn from(v: &Vector3<f64>) -> Self {
        V3([Dd::from(v[0]), Dd::from(v[1]), Dd::from(v[2])])
    }
    fn zero() -> Self {
        V3([Dd::from(0.0); 3])
    }
    fn dot(&self, o: &V3) -> Dd {
        self.0[0] * o.0[0] + self.0[1] * o.0[1] + self.0[2] * o.0[2]
    }
    fn cross(&self, o: &V3) -> V3 {
        let (a, b) = (&self.0, &o.0);
        V3([
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ])
    }
    fn scale(&self, s: Dd) -> V3 {
        V3([self.0[0] * s, self.0[1] * s, self.0[2] * s])
    }
    fn add(&self, o: &V3) -> V3 {
        V3([self.0[0] + o.0[0], self.0[1] + o.0[1], self.0[2] + o.0[2]])
    }
    fn sub(&self, o: &V3) -> V3 {
        V3([self.0[0] - o.0[0], self.0[1] - o.0[1], self.0[2] - o.0[2]])
    }
    fn f64(&self) -> Vector3<f64> {
        Vector3::new(self.0[0].f64(), self.0[1].f64(), self.0[2].f64())
    }
}

/// Newton-Euler link dynamics (xdd, omega_dot_i, qdd_i, T_i) in double-double; `Omega_dot` is
/// taken from the f64 `fallback` (it is the same closed form in both formulations).
pub fn newton_euler_dd(p: &Params, s: &State, u: &Input, omega_dot_body: Vector3<f64>) -> Accel {
    newton_euler_dd_opt(p, s, u, omega_dot_body, false)
}

/// As [`newton_euler_dd`]; with `project`, the state is first projected onto the manifold in
/// double-double (`q_i / |q_i|`, `omega_i` minus its component along `q_i`).
pub fn newton_euler_dd_opt(
    p: &Params,
    s: &State,
    u: &Input,
    omega_dot_body: Vector3<f64>,
    project: bool,
) -> Accel {
    let n = p.mi.len();
    let one = Dd::from(1.0);
    let mu: Vec<Dd> = std::iter::once(one / Dd::from(p.m))
        .chain(p.mi.iter().map(|&m| one / Dd::from(m)))
        .collect();
    let mut q: Vec<V3> = s.q.iter().map(V3::from).collect();
    let mut w: Vec<V3> = s.omega.iter().map(V3::from).collect();
    if project {
        for (qi, wi) in q.iter_mut().zip(w.iter_mut()) {
            let norm = Dd(qi.dot(qi).0.sqrt());
            *qi = qi.scale(one / norm);
            *wi = wi.sub(&qi.scale(qi.dot(wi)));
        }
    }
    let re3 = V3([
        Dd::from(s.r[(0, 2)]),
        Dd::from(s.r[(1, 2)]),
        Dd::from(s.r[(2, 2)]),
    ]);
    let f = Dd::from(u.f);
    let d: Vec<Dd> = (0..n).map(|k| mu[k] + mu[k + 1]).collect();
    let e: Vec<Dd> = (0..n.saturating_sub(1))
        .map(|k| -(mu[k + 1] * q[k].dot(&q[k + 1])))
        .collect();
    let r: Vec<Dd> = (0..n)
        .map(|k| {
            let c = Dd::from(p.li[k]) * w[k].dot(&w[k]);
            if k == 0 {
                c + mu[0] * f * q[0].dot(&re3)
            } else {
                c
            }
        })
        .collect();
    // Thomas.
    let mut c = vec![Dd::from(0.0); n];
    let mut y = vec![Dd::from(0.0); n];
    for i in 0..n {
        let (pc, py, cp) = if i > 0 {
            (c[i - 1], y[i - 1], e[i - 1])
        } else {
            (Dd::from(0.0), Dd::from(0.0), Dd::from(0.0))
        };
        let piv = d[i] - cp * pc;
        if i + 1 < n {
            c[i] = e[i] / piv;
        }
        y[i] = (r[i] - cp * py) / piv;
    }
    let mut t = y;
    for i in (0..n.saturating_sub(1)).rev() {
        t[i] = t[i] - c[i] * t[i + 1];
    }
    let mut b = Vec::with_capacity(n + 1);
    b.push(re3.scale(-f).add(&q[0].scale(t[0])).scale(mu[0]));
    for k in 0..n {
        let outer = if k + 1 < n {
            q[k + 1].scale(t[k + 1])
        } else {
            V3::zero()
        };
        b.push(outer.sub(&q[k].scale(t[k])).scale(mu[k + 1]));
    }
    let qdd: Vec<V3> = (0..n)
        .map(|k| b[k + 1].sub(&b[k]).scale(one / Dd::from(p.li[k])))
        .collect();
    let omega_dot = (0..n).map(|k| q[k].cross(&qdd[k]).f64()).collect();
    let g = V3([Dd::from(0.0), Dd::from(0.0), Dd::from(p.g)]);
    Accel {
        xdd: g.add(&b[0]).f64(),
        omega_dot_body,
        omega_dot,
        qdd: qdd.iter().map(V3::f64).collect(),
        tension: t.iter().map(|x| x.f64()).collect(),
    }
}
