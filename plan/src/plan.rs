//! A plan: the payload path (three channels, smoothness `K`) and, when the waypoints carry
//! yaws, the yaw path (`C^2`, minimum jerk), over the same knots.

use crate::error::{ErrorKind, PlanError};
use crate::piecewise::Piecewise;
use crate::problem::Problem;
use crate::solve::minimum_derivative;

/// A planned payload path (and yaw).
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The payload position `x_n(t)`, `C^K`, degree `2K + 1`.
    pub payload: Piecewise,
    /// The yaw `psi(t)` (rad), `C^2`, degree 5, when the waypoints carry yaws.
    pub yaw: Option<Piecewise>,
    /// Smoothness `K`.
    pub smoothness: usize,
    /// Cost derivative `r`.
    pub cost_derivative: usize,
    /// The payload's cost `int |x^(r)|^2 dt` (m^2 / s^(2r-1)).
    pub cost: f64,
    /// The relative backward error of the payload's linear solve.
    pub backward_error: f64,
}

fn solve_error(e: crate::solve::SolveError) -> PlanError {
    PlanError::new(ErrorKind::Solve, "points", "(the plan)", e.to_string())
}

impl Plan {
    /// Plans an explicitly timed problem (validated here); [`Timing::Limits`](crate::Timing::Limits) needs a flat map
    /// ([`crate::timing::allocate`]).
    pub fn new(problem: &Problem) -> Result<Plan, PlanError> {
        problem.validate()?;
        match problem.knot_times() {
            Some(times) => Plan::with_times(problem, &times),
            None => Err(PlanError::new(
                ErrorKind::Timing,
                "limits",
                "(limits)",
                "durations from limits need the model's flat map (quadcable plan, flat and \
                 sim find them)",
            )),
        }
    }

    /// Plans a validated problem at the knot times `times` (one per waypoint, increasing).
    pub fn with_times(problem: &Problem, times: &[f64]) -> Result<Plan, PlanError> {
        let solved = minimum_derivative(times, &problem.payload_data()).map_err(solve_error)?;
        let yaw = match problem.yaw_data() {
            Some(data) => Some(minimum_derivative(times, &data).map_err(solve_error)?.path),
            None => None,
        };
        Ok(Plan {
            payload: solved.path,
            yaw,
            smoothness: problem.smoothness,
            cost_derivative: problem.cost_derivative,
            cost: solved.cost,
            backward_error: solved.backward_error,
        })
    }

    /// The knot times.
    pub fn knots(&self) -> &[f64] {
        self.payload.knots()
    }

    /// The segment durations.
    pub fn durations(&self) -> Vec<f64> {
        self.payload.durations()
    }

    /// `x_n(t)` and its derivatives of orders `0..=order`.
    pub fn payload_jets(&self, t: f64, order: usize) -> Vec<[f64; 3]> {
        let d = self.payload.derivatives_vec(t, order);
        d.chunks(3).map(|c| [c[0], c[1], c[2]]).collect()
    }

    /// The derivatives at local time `tau` of segment `s` (`tau = 1`: the left limit at the
    /// segment's end).
    pub fn payload_jets_in(&self, s: usize, tau: f64, order: usize) -> Vec<[f64; 3]> {
        let mut d = vec![0.0; 3 * (order + 1)];
        self.payload.segment_derivatives(s, tau, order, &mut d);
        d.chunks(3).map(|c| [c[0], c[1], c[2]]).collect()
    }

    /// `[b1d, b1d', b1d'']` at `t` from the yaw path, `b1d = [cos psi, sin psi, 0]`; `None`
    /// without yaws.
    pub fn heading(&self, t: f64) -> Option<[[f64; 3]; 3]> {
        let d = self.heading_derivatives(t, 2)?;
        Some([d[0], d[1], d[2]])
    }

    /// `b1d` and its derivatives of orders `0..=order` at `t` ([`heading_jets`]).
    pub fn heading_derivatives(&self, t: f64, order: usize) -> Option<Vec<[f64; 3]>> {
        let yaw = self.yaw.as_ref()?;
        Some(heading_jets(&yaw.derivatives_vec(t, order)))
    }

    /// [`Plan::heading`] at local time `tau` of segment `s`.
    pub fn heading_in(&self, s: usize, tau: f64) -> Option<[[f64; 3]; 3]> {
        let yaw = self.yaw.as_ref()?;
        let mut d = [0.0; 3];
        yaw.segment_derivatives(s, tau, 2, &mut d);
        Some(heading_from_yaw(d))
    }

    /// The plan run `k` times slower from its first knot: every derivative of order `j` is
    /// multiplied by `k^-j` (the cost by `k^-(2r-1)`).
    pub fn scaled(&self, k: f64) -> Plan {
        Plan {
            payload: self.payload.scaled(k),
            yaw: self.yaw.as_ref().map(|y| y.scaled(k)),
            smoothness: self.smoothness,
            cost_derivative: self.cost_derivative,
            cost: self.cost * k.powi(1 - 2 * self.cost_derivative as i32),
            backward_error: self.backward_error,
        }
    }
}

/// `[b1d, b1d', b1d'']` from `[psi, psi', psi'']`, `b1d = [cos psi, sin psi, 0]`
/// ([`heading_jets`] to order 2).
pub fn heading_from_yaw(psi: [f64; 3]) -> [[f64; 3]; 3] {
    let d = heading_jets(&psi);
    [d[0], d[1], d[2]]
}

/// The derivatives of `b1d = [cos psi, sin psi, 0]` of orders `0..psi.len()` from those of
/// `psi`: with `u = e^(i psi)`, `u' = i psi' u`, so `u^(k) = sum_{j<k} C(k-1, j) i psi^(j+1)
/// u^(k-1-j)` (Leibniz), and `b1d^(k) = [Re u^(k), Im u^(k), 0]`.
pub fn heading_jets(psi: &[f64]) -> Vec<[f64; 3]> {
    let mut u: Vec<(f64, f64)> = Vec::with_capacity(psi.len());
    if psi.is_empty() {
        return Vec::new();
    }
    let (s, c) = psi[0].sin_cos();
    u.push((c, s));
    for k in 1..psi.len() {
        let (mut re, mut im) = (0.0, 0.0);
        let mut binom = 1.0; // C(k - 1, j)
        for j in 0..k {
            if j > 0 {
                binom = binom * (k - j) as f64 / j as f64;
            }
            let w = psi[j + 1];
            let (a, b) = u[k - 1 - j];
            // i w (a + i b) = -w b + i w a
            re -= binom * w * b;
            im += binom * w * a;
        }
        u.push((re, im));
    }
    u.into_iter().map(|(re, im)| [re, im, 0.0]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The derivatives of `[cos psi, sin psi]` for a polynomial `psi` against central
    /// differences of the lower order.
    #[test]
    fn heading_jets_are_the_derivatives() {
        let psi = |t: f64| {
            [
                0.3 + 0.8 * t - 0.5 * t * t + 0.2 * t * t * t,
                0.8 - t + 0.6 * t * t,
                -1.0 + 1.2 * t,
                1.2,
            ]
        };
        let h = 1e-5;
        for &t in &[-0.4, 0.1, 0.9] {
            let d = heading_jets(&psi(t));
            let p = heading_jets(&psi(t + h));
            let m = heading_jets(&psi(t - h));
            assert!((d[0][0] - (psi(t)[0]).cos()).abs() < 1e-15);
            for k in 1..4 {
                for a in 0..2 {
                    let fd = (p[k - 1][a] - m[k - 1][a]) / (2.0 * h);
                    assert!((fd - d[k][a]).abs() < 1e-8, "t {t} order {k} axis {a}");
                }
            }
        }
    }
}
