//! A piecewise polynomial of `dims` channels in scaled Bernstein form: on segment `s`,
//! `x(t) = o_s + sum_i c_{s,i} B_{i,N}((t - t_s) / T_s)`, `T_s = t_{s+1} - t_s`. The offset
//! `o_s` is the segment's first point, so that the coefficients carry the motion inside the
//! segment and not its distance from the origin (the rounding of a derivative of order `j` is
//! `2^j` times that of the coefficients). Derivatives of every order are exact polynomial
//! derivatives, `x^(j)(t) = p^(j)(tau) / T_s^j`, from one de Casteljau triangle.
//!
//! Outside `[t_0, t_m]` the path is held at its first and last points, every derivative zero.

use crate::bernstein::{falling, pascal, tau_derivatives};
use crate::dd::Dd;

/// A piecewise polynomial of degree `degree` in `dims` channels over the knots `t_0 < ... < t_m`.
#[derive(Clone, Debug, PartialEq)]
pub struct Piecewise {
    knots: Vec<f64>,
    degree: usize,
    dims: usize,
    /// `m x dims` offsets `o_s`.
    offsets: Vec<f64>,
    /// `m x dims x (degree + 1)` coefficients `c_{s,i}`, in double-double (the derivatives of
    /// order `j` are differences that cancel by up to `2^j`).
    coeffs: Vec<Dd>,
}

impl Piecewise {
    /// Assembles the polynomial from its knots (increasing, at least two), its per-segment
    /// offsets (`m x dims`) and coefficients (`m x dims x (degree + 1)`); the caller guarantees
    /// the shapes ([`crate::solve`] builds every instance).
    pub(crate) fn new(
        knots: Vec<f64>,
        degree: usize,
        dims: usize,
        offsets: Vec<f64>,
        coeffs: Vec<Dd>,
    ) -> Piecewise {
        debug_assert_eq!(offsets.len(), (knots.len() - 1) * dims);
        debug_assert_eq!(coeffs.len(), (knots.len() - 1) * dims * (degree + 1));
        Piecewise {
            knots,
            degree,
            dims,
            offsets,
            coeffs,
        }
    }

    /// The knots `t_0..t_m` (s).
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// The segment durations `T_s = t_{s+1} - t_s` (s).
    pub fn durations(&self) -> Vec<f64> {
        self.knots.windows(2).map(|w| w[1] - w[0]).collect()
    }

    /// Number of segments `m`.
    pub fn segments(&self) -> usize {
        self.knots.len() - 1
    }

    /// Polynomial degree `N`.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// Number of channels.
    pub fn dims(&self) -> usize {
        self.dims
    }

    /// First and last knot.
    pub fn span(&self) -> (f64, f64) {
        (self.knots[0], self.knots[self.knots.len() - 1])
    }

    /// The Bernstein coefficients of channel `a` on segment `s`, offset included, rounded to
    /// `f64`.
    pub fn bernstein(&self, s: usize, a: usize) -> Vec<f64> {
        let n1 = self.degree + 1;
        let base = (s * self.dims + a) * n1;
        let o = Dd::new(self.offsets[s * self.dims + a]);
        self.coeffs[base..base + n1]
            .iter()
            .map(|&c| (c + o).to_f64())
            .collect()
    }

    /// The segment holding `t`: `s` with `t_s <= t < t_{s+1}` (the last one holds `t_m`), or
    /// `None` outside `[t_0, t_m]`.
    pub fn segment_of(&self, t: f64) -> Option<usize> {
        let (t0, tm) = self.span();
        if !(t >= t0 && t <= tm) {
            return None;
        }
        let m = self.segments();
        // partition_point: the number of interior knots <= t.
        let s = self.knots[1..m].partition_point(|&k| k <= t);
        Some(s.min(m - 1))
    }

    /// Derivatives of orders `0..=order` of every channel at local time `tau` of segment `s`
    /// into `out[j * dims + a]` (`(order + 1) dims` values): `tau = 1` is the left limit at
    /// `t_{s+1}`, which is how continuity at a knot is measured.
    pub fn segment_derivatives(&self, s: usize, tau: f64, order: usize, out: &mut [f64]) {
        let ctx = Context::new(self.degree, order);
        self.segment_derivatives_with(&ctx, s, tau, out);
    }

    fn segment_derivatives_with(&self, ctx: &Context, s: usize, tau: f64, out: &mut [f64]) {
        let order = ctx.order;
        let dims = self.dims;
        let n1 = self.degree + 1;
        let duration = self.knots[s + 1] - self.knots[s];
        let mut d = vec![0.0; order + 1];
        for a in 0..dims {
            let base = (s * dims + a) * n1;
            tau_derivatives(
                &self.coeffs[base..base + n1],
                tau,
                &ctx.pascal,
                &ctx.falling,
                &mut d,
            );
            let mut scale = 1.0;
            for (j, dj) in d.iter().enumerate() {
                out[j * dims + a] = dj * scale;
                scale /= duration;
            }
            out[a] += self.offsets[s * dims + a];
        }
    }

    /// Derivatives of orders `0..=order` of every channel at `t` into `out[j * dims + a]`;
    /// held at the end points outside `[t_0, t_m]`.
    pub fn derivatives(&self, t: f64, order: usize, out: &mut [f64]) {
        let ctx = Context::new(self.degree, order);
        self.derivatives_with(&ctx, t, out);
    }

    /// [`Piecewise::derivatives`] as a vector.
    pub fn derivatives_vec(&self, t: f64, order: usize) -> Vec<f64> {
        let mut out = vec![0.0; (order + 1) * self.dims];
        self.derivatives(t, order, &mut out);
        out
    }

    fn derivatives_with(&self, ctx: &Context, t: f64, out: &mut [f64]) {
        match self.segment_of(t) {
            Some(s) => {
                let tau = (t - self.knots[s]) / (self.knots[s + 1] - self.knots[s]);
                self.segment_derivatives_with(ctx, s, tau.clamp(0.0, 1.0), out);
            }
            None => {
                out.iter_mut().for_each(|o| *o = 0.0);
                let m = self.segments();
                let (s, tau) = if t < self.knots[0] {
                    (0, 0.0)
                } else {
                    (m - 1, 1.0)
                };
                let mut d = vec![0.0; self.dims];
                let c = Context::new(self.degree, 0);
                self.segment_derivatives_with(&c, s, tau, &mut d);
                out[..self.dims].copy_from_slice(&d);
            }
        }
    }

    /// The same path run `k` times slower: knots `t_0 + k (t_s - t_0)`, the same coefficients
    /// (so `x_k^(j)(t_0 + k u) = k^-j x^(j)(t_0 + u)`).
    pub fn scaled(&self, k: f64) -> Piecewise {
        let t0 = self.knots[0];
        let mut out = self.clone();
        for (i, t) in out.knots.iter_mut().enumerate() {
            *t = if i == 0 { t0 } else { t0 + k * (*t - t0) };
        }
        out
    }

    /// The same path with its knots shifted by `dt`.
    pub fn shifted(&self, dt: f64) -> Piecewise {
        let mut out = self.clone();
        out.knots.iter_mut().for_each(|t| *t += dt);
        out
    }
}

/// Tables for evaluating derivatives up to `order` of a degree: Pascal's rows and the falling
/// factorials.
#[derive(Clone, Debug)]
pub(crate) struct Context {
    order: usize,
    pascal: Vec<Vec<f64>>,
    falling: Vec<f64>,
}

impl Context {
    pub(crate) fn new(degree: usize, order: usize) -> Context {
        Context {
            order,
            pascal: pascal(order),
            falling: falling(degree, order),
        }
    }
}
