//! The flat map of trajectory-json.md ("The flat map"), written independently of the generator:
//! from the payload position and its raw time derivatives `x_n, x_n', ..., x_n^(2n+4)` and the
//! heading `b1d, b1d', b1d''`, the state, the inputs `(f, M)`, the tensions, `Omega_dot` and the
//! reference derivatives the tracking controller reads.
//!
//! Every quantity is carried as its list of raw derivatives (a jet, not Taylor coefficients) and
//! combined by the binomial Leibniz rule `(ab)^(k) = sum_j C(k, j) a^(j) b^(k-j)`; a norm
//! `s = |v|` and a direction `u = v / s` come from solving the Leibniz identities of `s s = v . v`
//! and `s u = v` for their highest derivative. Nothing here is shared with `quadcable-codegen`
//! (which propagates normalized Taylor coefficients).
//!
//! Degeneracies are errors, checked in the order of the generated code: a slack link from the
//! payload up (`|F_i| < 1e-6 (sum_{j>=i} m_j) g`), then the thrust (`|W| < 1e-6 (m + sum m_i) g`),
//! then the heading (`|b3 x b1d| < 1e-6 |b1d|`).

use nalgebra::{Matrix3, Vector3};
use quadcable_params::ParamsFault;

use crate::chart::vee;
use crate::model::{Input, Params, State};

/// Order of the payload jet for `n` links, `2n + 4`.
pub const fn flat_order(n: usize) -> usize {
    2 * n + 4
}

/// Length of the flat reference slice, `30 + 12n`: `x_0` jets 0..3, `q_i` jets 0..3 link-major,
/// `A` jets 0..2, `b1d` jets 0..2.
pub const fn reference_len(n: usize) -> usize {
    30 + 12 * n
}

/// Length of the flat output, `56 + 19n`: `[status, state (18 + 6n), f, M, T_1..T_n,
/// Omega_dot, reference (30 + 12n)]`, the layout of the generated `flat_map_slice`.
pub const fn flat_map_len(n: usize) -> usize {
    56 + 19 * n
}

/// Relative threshold of every degeneracy test (links, thrust, heading).
pub const DEGENERACY: f64 = 1e-6;

/// Why no flat state exists, or the input is unusable.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SliceError {
    /// The parameters break the rule of `quadcable-params`.
    #[error("invalid parameters: {0}")]
    Params(ParamsFault),
    /// The payload jet does not hold derivatives `0..=2n+4`.
    #[error("the payload jet has {got} derivatives, {n} links need {expected} (orders 0..={})", expected - 1)]
    PayloadOrder {
        /// Number of links.
        n: usize,
        /// `2n + 5`.
        expected: usize,
        /// Given.
        got: usize,
    },
    /// A flat slice has the wrong length.
    #[error("{what} has {got} numbers, expected {expected}")]
    SliceLength {
        /// Which slice.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// A payload or heading derivative is NaN or infinite.
    #[error("{what} derivative {order} is not finite")]
    NonFinite {
        /// `payload` or `b1d`.
        what: &'static str,
        /// Derivative order.
        order: usize,
    },
    /// Link `link` (0-based) would be slack: `|F_i| < 1e-6 (sum_{j>=i} m_j) g`.
    #[error("link {link} (0-based) is slack: |F| = {force:e} N")]
    Slack {
        /// 0-based link index.
        link: usize,
        /// `|F_i|`.
        force: f64,
    },
    /// The quadrotor's force `W = f R e3` (nearly) vanishes.
    #[error("the thrust vanishes: |W| = {0:e} N")]
    ThrustDegenerate(f64),
    /// `b1d` is (nearly) parallel to `b3`.
    #[error("b1d is parallel to b3: |b3 x b1d| = {0:e}")]
    HeadingDegenerate(f64),
}

impl SliceError {
    /// The status code of the slice layout for a degeneracy (`1` thrust, `2` heading, `3 + i`
    /// link `i` slack); `None` for an unusable input, which has no layout.
    pub fn status(&self) -> Option<f64> {
        match self {
            SliceError::ThrustDegenerate(_) => Some(1.0),
            SliceError::HeadingDegenerate(_) => Some(2.0),
            SliceError::Slack { link, .. } => Some(3.0 + *link as f64),
            _ => None,
        }
    }
}

/// The derivatives the tracking controller reads.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    /// Quadrotor position `x_0` and its derivatives 0..3.
    pub x: [Vector3<f64>; 4],
    /// Link directions `q_i` with derivatives 0..3, one per link.
    pub q: Vec<[Vector3<f64>; 4]>,
    /// Ideal force `A = -f R e3` with derivatives 0..2.
    pub a: [Vector3<f64>; 3],
    /// Heading `b1d` with derivatives 0..2.
    pub b1d: [Vector3<f64>; 3],
}

/// The flat state and inputs at one time.
#[derive(Clone, Debug, PartialEq)]
pub struct Flat {
    /// `(x, v, R, Omega, q_i, omega_i)`.
    pub state: State,
    /// `(f, M)`, `M = J Omega_dot + Omega x J Omega`.
    pub input: Input,
    /// `T_i = |F_i|`.
    pub tension: Vec<f64>,
    /// `Omega_dot = vee(skew(R^T R''))`.
    pub omega_dot: Vector3<f64>,
    /// The reference derivatives.
    pub reference: Reference,
}

/// Binomial coefficients `C(k, j)`, `k <= max`, by Pascal's rule.
fn binomials(max: usize) -> Vec<Vec<f64>> {
    let mut rows: Vec<Vec<f64>> = Vec::with_capacity(max + 1);
    for k in 0..=max {
        let mut row = vec![1.0; k + 1];
        for j in 1..k {
            row[j] = rows[k - 1][j - 1] + rows[k - 1][j];
        }
        rows.push(row);
    }
    rows
}

/// Jet arithmetic over raw derivatives, with the binomial table.
struct Leibniz {
    c: Vec<Vec<f64>>,
}

type Jet = Vec<Vector3<f64>>;

impl Leibniz {
    /// `(a . b)^(k)`, `k = 0..len`.
    fn dot(&self, a: &[Vector3<f64>], b: &[Vector3<f64>], len: usize) -> Vec<f64> {
        (0..len)
            .map(|k| (0..=k).map(|j| self.c[k][j] * a[j].dot(&b[k - j])).sum())
            .collect()
    }

    /// `(a x b)^(k)`, `k = 0..len`.
    fn cross(&self, a: &[Vector3<f64>], b: &[Vector3<f64>], len: usize) -> Jet {
        (0..len)
            .map(|k| {
                (0..=k).fold(Vector3::zeros(), |acc, j| {
                    acc + self.c[k][j] * a[j].cross(&b[k - j])
                })
            })
            .collect()
    }

    /// `|v|` and `v / |v|` with `len` derivatives, from `s s = v . v` and `s u = v`:
    /// `2 s s^(k) = (v.v)^(k) - sum_{j=1}^{k-1} C(k,j) s^(j) s^(k-j)`,
    /// `s u^(k) = v^(k) - sum_{j=1}^{k} C(k,j) s^(j) u^(k-j)`. `s` must be positive.
    fn normalize(&self, v: &[Vector3<f64>], len: usize) -> (Vec<f64>, Jet) {
        let w = self.dot(v, v, len);
        let mut s = vec![w[0].sqrt()];
        for k in 1..len {
            let inner: f64 = (1..k).map(|j| self.c[k][j] * s[j] * s[k - j]).sum();
            s.push((w[k] - inner) / (2.0 * s[0]));
        }
        let mut u: Jet = vec![v[0] / s[0]];
        for k in 1..len {
            let inner = (1..=k).fold(Vector3::zeros(), |acc, j| {
                acc + self.c[k][j] * s[j] * u[k - j]
            });
            u.push((v[k] - inner) / s[0]);
        }
        (s, u)
    }
}

/// The attitude jet `R, R', R''` from the columns' jets.
fn attitude(b1: &[Vector3<f64>], b2: &[Vector3<f64>], b3: &[Vector3<f64>]) -> [Matrix3<f64>; 3] {
    std::array::from_fn(|k| Matrix3::from_columns(&[b1[k], b2[k], b3[k]]))
}

fn check_finite(what: &'static str, jet: &[Vector3<f64>]) -> Result<(), SliceError> {
    match jet.iter().position(|v| !v.iter().all(|x| x.is_finite())) {
        Some(order) => Err(SliceError::NonFinite { what, order }),
        None => Ok(()),
    }
}

fn rows(j: &Matrix3<f64>) -> [[f64; 3]; 3] {
    std::array::from_fn(|a| std::array::from_fn(|b| j[(a, b)]))
}

/// The flat map (module documentation): `payload` holds `x_n^(k)`, `k = 0..=2n+4`, `b1d` the
/// heading and its first two derivatives.
pub fn flat_map(
    p: &Params,
    payload: &[Vector3<f64>],
    b1d: &[Vector3<f64>; 3],
) -> Result<Flat, SliceError> {
    quadcable_params::check(p.m, &rows(&p.j), p.g, &p.mi, &p.li).map_err(SliceError::Params)?;
    let n = p.links();
    let order = flat_order(n);
    if payload.len() != order + 1 {
        return Err(SliceError::PayloadOrder {
            n,
            expected: order + 1,
            got: payload.len(),
        });
    }
    check_finite("payload", payload)?;
    check_finite("b1d", b1d)?;
    let lz = Leibniz {
        c: binomials(order),
    };
    let ge3 = Vector3::z() * p.g;
    // From the tip up: `pos` is the jet of the mass at the outer end of link k, with
    // 2k + 7 derivatives; `pull` the jet of F_{k+1} (none beyond the payload).
    let mut pos: Jet = payload.to_vec();
    let mut pull: Option<Jet> = None;
    let mut tail = 0.0;
    let mut q: Vec<Jet> = vec![Vec::new(); n];
    let mut tension = vec![0.0; n];
    for k in (0..n).rev() {
        let len = pos.len() - 2;
        tail += p.mi[k];
        let force: Jet = (0..len)
            .map(|d| {
                let own = if d == 0 { ge3 - pos[2] } else { -pos[d + 2] };
                p.mi[k] * own + pull.as_ref().map_or(Vector3::zeros(), |f| f[d])
            })
            .collect();
        let size = force[0].norm();
        if size < DEGENERACY * tail * p.g || size == 0.0 {
            return Err(SliceError::Slack {
                link: k,
                force: size,
            });
        }
        let (t, dir) = lz.normalize(&force, len);
        tension[k] = t[0];
        pos = (0..len).map(|d| pos[d] - p.li[k] * dir[d]).collect();
        q[k] = dir;
        pull = Some(force);
    }
    // The quadrotor: W = f R e3 = m (g e3 - x_0'') + F_1, derivatives 0..2.
    let f1 = pull.unwrap_or_else(|| vec![Vector3::zeros(); 3]);
    let w: Jet = (0..3)
        .map(|d| {
            let own = if d == 0 { ge3 - pos[2] } else { -pos[d + 2] };
            p.m * own + f1[d]
        })
        .collect();
    let m00 = p.m + p.mi.iter().sum::<f64>();
    let thrust = w[0].norm();
    if thrust < DEGENERACY * m00 * p.g || thrust == 0.0 {
        return Err(SliceError::ThrustDegenerate(thrust));
    }
    let (f, b3) = lz.normalize(&w, 3);
    let c = lz.cross(&b3, b1d, 3);
    let side = c[0].norm();
    if side < DEGENERACY * b1d[0].norm() || side == 0.0 {
        return Err(SliceError::HeadingDegenerate(side));
    }
    let (_, b2) = lz.normalize(&c, 3);
    let b1 = lz.cross(&b2, &b3, 3);
    let r = attitude(&b1, &b2, &b3);
    let omega_body = vee(&(r[0].transpose() * r[1]));
    let rr = r[0].transpose() * r[2];
    let omega_dot = vee(&((rr - rr.transpose()) * 0.5));
    let moment = p.j * omega_dot + omega_body.cross(&(p.j * omega_body));
    let state = State {
        x: pos[0],
        v: pos[1],
        r: r[0],
        omega_body,
        q: q.iter().map(|d| d[0]).collect(),
        omega: q.iter().map(|d| d[0].cross(&d[1])).collect(),
    };
    let reference = Reference {
        x: std::array::from_fn(|d| pos[d]),
        q: q.iter().map(|d| std::array::from_fn(|k| d[k])).collect(),
        a: std::array::from_fn(|d| -w[d]),
        b1d: *b1d,
    };
    Ok(Flat {
        state,
        input: Input { f: f[0], m: moment },
        tension,
        omega_dot,
        reference,
    })
}

/// [`flat_map`] on the slices of the generated `flat_map_slice` (`params` as
/// `case::slice_params`, `payload` `3 (2n + 5)` numbers `[x_n, x_n', ...]`, `b1d` nine), into its
/// `56 + 19n` layout. A degeneracy gives `Ok` with its status in `[0]` and zeros elsewhere (the
/// generated code writes finite values of no meaning there); an unusable input is an error.
pub fn flat_map_slices(p: &Params, payload: &[f64], b1d: &[f64]) -> Result<Vec<f64>, SliceError> {
    let n = p.links();
    let expected = 3 * (flat_order(n) + 1);
    if payload.len() != expected {
        return Err(SliceError::SliceLength {
            what: "payload",
            expected,
            got: payload.len(),
        });
    }
    if b1d.len() != 9 {
        return Err(SliceError::SliceLength {
            what: "b1d",
            expected: 9,
            got: b1d.len(),
        });
    }
    let jet: Jet = payload.chunks(3).map(Vector3::from_column_slice).collect();
    let heading: [Vector3<f64>; 3] =
        std::array::from_fn(|k| Vector3::from_column_slice(&b1d[3 * k..3 * k + 3]));
    match flat_map(p, &jet, &heading) {
        Ok(flat) => Ok(layout(&flat)),
        Err(e) => match e.status() {
            Some(code) => {
                let mut out = vec![0.0; flat_map_len(n)];
                out[0] = code;
                Ok(out)
            }
            None => Err(e),
        },
    }
}

/// The flat output layout of a flat state: `[0 (status), slice_state, f, M, T_1..T_n,
/// Omega_dot, reference_layout]`.
pub fn layout(flat: &Flat) -> Vec<f64> {
    let n = flat.tension.len();
    let mut out = Vec::with_capacity(flat_map_len(n));
    out.push(0.0);
    out.extend(crate::case::slice::slice_state(&flat.state));
    out.push(flat.input.f);
    out.extend(flat.input.m.iter());
    out.extend(&flat.tension);
    out.extend(flat.omega_dot.iter());
    out.extend(reference_layout(&flat.reference));
    out
}

/// The flat reference slice (`30 + 12n`): `x_0` jets 0..3, each link's `q_i` jets 0..3, `A`
/// jets 0..2, `b1d` jets 0..2.
pub fn reference_layout(r: &Reference) -> Vec<f64> {
    let mut out = Vec::with_capacity(reference_len(r.q.len()));
    let mut put = |v: &Vector3<f64>| out.extend(v.iter());
    r.x.iter().for_each(&mut put);
    r.q.iter().flatten().for_each(&mut put);
    r.a.iter().for_each(&mut put);
    r.b1d.iter().for_each(&mut put);
    out
}

/// Where the blocks of the flat output start for `n` links.
pub mod offsets {
    /// The state (`18 + 6n`, `case::slice_state` layout).
    pub const STATE: usize = 1;
    /// `f`.
    pub const fn thrust(n: usize) -> usize {
        19 + 6 * n
    }
    /// `M` (3).
    pub const fn moment(n: usize) -> usize {
        20 + 6 * n
    }
    /// `T_1..T_n`.
    pub const fn tension(n: usize) -> usize {
        23 + 6 * n
    }
    /// `Omega_dot` (3).
    pub const fn omega_dot(n: usize) -> usize {
        23 + 7 * n
    }
    /// The reference (`30 + 12n`).
    pub const fn reference(n: usize) -> usize {
        26 + 7 * n
    }
}

/// The hover reference at `x` with heading `b1d` (unit): the quadrotor at rest at `x`, every
/// link hanging (`q_i = e3`), `A = -(m + sum m_i) g e3`, every derivative zero. The tracking
/// controller must equal the set-point controller there.
pub fn hover_reference(p: &Params, x: &Vector3<f64>, b1d: &Vector3<f64>) -> Reference {
    let z = Vector3::zeros();
    let m00 = p.m + p.mi.iter().sum::<f64>();
    Reference {
        x: [*x, z, z, z],
        q: vec![[Vector3::z(), z, z, z]; p.links()],
        a: [-m00 * p.g * Vector3::z(), z, z],
        b1d: [*b1d, z, z],
    }
}
