//! Shared helpers of the verify integration tests: a small deterministic generator of cases
//! (independent of `quadcable_verify::strategies`, so the two sources of cases differ), and the
//! scaled error measure between two sets of accelerations.

#![allow(dead_code)]

use std::f64::consts::PI;

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use quadcable_verify::{Accel, Input, Params, State};

/// SplitMix64: tiny, deterministic, good enough for test inputs.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed ^ 0x9E37_79B9_7F4A_7C15)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    pub fn log_uniform(&mut self, lo: f64, hi: f64) -> f64 {
        10f64.powf(self.range(lo.log10(), hi.log10()))
    }

    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    pub fn vector(&mut self, bound: f64) -> Vector3<f64> {
        Vector3::new(
            self.range(-bound, bound),
            self.range(-bound, bound),
            self.range(-bound, bound),
        )
    }

    /// Uniform on the unit sphere.
    pub fn unit(&mut self) -> Vector3<f64> {
        let z = self.range(-1.0, 1.0);
        let phi = self.range(0.0, 2.0 * PI);
        let r = (1.0 - z * z).max(0.0).sqrt();
        Vector3::new(r * phi.cos(), r * phi.sin(), z).normalize()
    }

    /// Uniform rotation from a uniform unit quaternion (Shoemake).
    pub fn rotation(&mut self) -> Matrix3<f64> {
        let (u1, u2, u3) = (self.uniform(), self.uniform(), self.uniform());
        let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
        let (t2, t3) = (2.0 * PI * u2, 2.0 * PI * u3);
        let q = Quaternion::new(a * t2.cos(), a * t2.sin(), b * t3.sin(), b * t3.cos());
        UnitQuaternion::from_quaternion(q)
            .to_rotation_matrix()
            .into_inner()
    }

    /// A vector perpendicular to the unit vector `q`, of magnitude `r`, random direction.
    pub fn perpendicular(&mut self, q: &Vector3<f64>, r: f64) -> Vector3<f64> {
        let w = self.vector(1.0);
        let w = w - q * q.dot(&w);
        let nw = w.norm();
        if nw < 1e-6 {
            return Vector3::zeros();
        }
        let w = w * (r / nw);
        w - q * q.dot(&w)
    }
}

/// How the link directions of a random case are drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// `q_i` uniform on the sphere.
    Generic,
    /// `q_{i+1}` within a small angle of `-q_i` (zig-zag).
    NearlyFolded,
    /// `q_{i+1} = -q_i` exactly (up to rounding of the negation, which is exact).
    Folded,
    /// Mixture: each link generic or nearly folded at random.
    Mixed,
}

/// Random parameters: `m` log-uniform in [0.1, 10], `m_i` in [0.01, 1] (two decades), `l_i` in
/// [0.05, 5] (two decades), `J = Q diag(d) Q^T` with `d` log-uniform in [1e-3, 1e-1].
pub fn random_params(rng: &mut Rng, n: usize) -> Params {
    let q = rng.rotation();
    let d = Vector3::new(
        rng.log_uniform(1e-3, 1e-1),
        rng.log_uniform(1e-3, 1e-1),
        rng.log_uniform(1e-3, 1e-1),
    );
    let j = q * Matrix3::from_diagonal(&d) * q.transpose();
    Params {
        m: rng.log_uniform(0.1, 10.0),
        j: (j + j.transpose()) * 0.5,
        g: 9.81,
        mi: (0..n).map(|_| rng.log_uniform(0.01, 1.0)).collect(),
        li: (0..n).map(|_| rng.log_uniform(0.05, 5.0)).collect(),
    }
}

/// Random on-manifold state with link rates up to `max_rate` rad/s.
pub fn random_state(rng: &mut Rng, n: usize, shape: Shape, max_rate: f64) -> State {
    let mut q: Vec<Vector3<f64>> = Vec::with_capacity(n);
    for i in 0..n {
        let fold = match shape {
            Shape::Generic => None,
            Shape::NearlyFolded => Some(rng.log_uniform(1e-6, 1e-1)),
            Shape::Folded => Some(0.0),
            Shape::Mixed => {
                if rng.below(2) == 0 {
                    Some(rng.log_uniform(1e-6, 1e-1))
                } else {
                    None
                }
            }
        };
        let qi = match (i, fold) {
            (0, _) | (_, None) => rng.unit(),
            (_, Some(angle)) => {
                let back = -q[i - 1];
                if angle == 0.0 {
                    back
                } else {
                    let axis = rng.perpendicular(&back, angle);
                    (UnitQuaternion::from_scaled_axis(axis) * back).normalize()
                }
            }
        };
        q.push(qi);
    }
    let omega = q
        .iter()
        .map(|qi| {
            let r = rng.range(0.0, max_rate);
            rng.perpendicular(qi, r)
        })
        .collect();
    State {
        x: rng.vector(10.0),
        v: rng.vector(6.0),
        r: rng.rotation(),
        omega_body: rng.vector(6.0),
        q,
        omega,
    }
}

/// Random input: `f` in [0, 2 M00 g], `M` components within `100 max J_kk`.
pub fn random_input(rng: &mut Rng, p: &Params) -> Input {
    let weight = (p.m + p.mi.iter().sum::<f64>()) * p.g;
    let jmax = p.j.diagonal().max();
    Input {
        f: rng.range(0.0, 2.0 * weight),
        m: rng.vector(100.0 * jmax),
    }
}

/// A complete random case.
pub fn random_case(rng: &mut Rng, n: usize, shape: Shape, max_rate: f64) -> (Params, State, Input) {
    let p = random_params(rng, n);
    let s = random_state(rng, n, shape, max_rate);
    let u = random_input(rng, &p);
    (p, s, u)
}

/// The hanging equilibrium: `q_i = e3`, zero rates, `R = I`, `f = M00 g`, `M = 0`.
pub fn hanging(p: &Params) -> (State, Input) {
    let n = p.mi.len();
    let m00 = p.m + p.mi.iter().sum::<f64>();
    (
        State {
            x: Vector3::new(0.6, -0.7, 0.2),
            v: Vector3::zeros(),
            r: Matrix3::identity(),
            omega_body: Vector3::zeros(),
            q: vec![Vector3::z(); n],
            omega: vec![Vector3::zeros(); n],
        },
        Input {
            f: m00 * p.g,
            m: Vector3::zeros(),
        },
    )
}

/// Largest scaled errors between two evaluations, per output kind.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Errors {
    pub xdd: f64,
    pub omega_dot_body: f64,
    pub omega_dot: f64,
    pub qdd: f64,
    pub tension: f64,
}

impl Errors {
    pub fn max(&self) -> f64 {
        self.xdd
            .max(self.omega_dot_body)
            .max(self.omega_dot)
            .max(self.qdd)
            .max(self.tension)
    }

    pub fn merge(&mut self, o: &Errors) {
        self.xdd = self.xdd.max(o.xdd);
        self.omega_dot_body = self.omega_dot_body.max(o.omega_dot_body);
        self.omega_dot = self.omega_dot.max(o.omega_dot);
        self.qdd = self.qdd.max(o.qdd);
        self.tension = self.tension.max(o.tension);
    }
}

/// Scaled errors of `b` against `a`: `|a - b| / max(|a|, natural scale)` with natural scales
/// `g` for `xdd`, `g / l_i` for `omega_dot_i` and `qdd_i`, `g * sum_a m_a` for the tensions and
/// `(|M| + |Omega x J Omega|) / lambda_min(J)` for `Omega_dot`.
pub fn scaled_errors(p: &Params, s: &State, u: &Input, a: &Accel, b: &Accel) -> Errors {
    let g = p.g.max(f64::MIN_POSITIVE);
    let rel = |d: f64, x: f64, scale: f64| d / x.max(scale).max(f64::MIN_POSITIVE);
    let mut e = Errors {
        xdd: rel((a.xdd - b.xdd).norm(), a.xdd.norm(), g),
        ..Errors::default()
    };
    let lmin = nalgebra::SymmetricEigen::new(p.j).eigenvalues.min();
    let w = s.omega_body;
    let wscale = (u.m.norm() + w.cross(&(p.j * w)).norm()) / lmin;
    e.omega_dot_body = rel(
        (a.omega_dot_body - b.omega_dot_body).norm(),
        a.omega_dot_body.norm(),
        wscale,
    );
    let cable: f64 = p.mi.iter().sum();
    for i in 0..p.mi.len() {
        let link = g / p.li[i];
        e.omega_dot = e.omega_dot.max(rel(
            (a.omega_dot[i] - b.omega_dot[i]).norm(),
            a.omega_dot[i].norm(),
            link,
        ));
        e.qdd = e
            .qdd
            .max(rel((a.qdd[i] - b.qdd[i]).norm(), a.qdd[i].norm(), link));
        e.tension = e.tension.max(rel(
            (a.tension[i] - b.tension[i]).abs(),
            a.tension[i].abs(),
            g * cable,
        ));
    }
    e
}
