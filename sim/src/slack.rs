//! The cable stays taut along a payload trajectory: the pull `F_i = T_i q_i` of every link is
//! checked along a whole interval of time, not only at the times someone asked for
//! (`docs/trajectory-json.md`, "Taut along the whole interval").
//!
//! The flat map always returns a positive tension: where the pull of a link passes through zero
//! (the payload accelerating downward faster than `g`, say), `q_i = F_i / |F_i|` flips to the
//! other branch (the link pointing up) and the state there still looks valid. A crossing shows as
//! a sign change of the pull's component along the link's previous direction,
//! `F_i(t_{k+1}) . q_i(t_k) < 0`. The check:
//!
//! 1. **Grid.** The interval is cut at every requested time, at the ends of a rest-to-rest
//!    transfer and the knots of a waypoint plan, and into steps no longer than the
//!    trajectory's shortest time scale ([`time_scale`]) over [`STEPS_PER_SCALE`].
//! 2. **Refinement.** A grid interval over which some link's pull changes by more than its own
//!    size (`|F_i(b) - F_i(a)| > min(|F_i(a)|, |F_i(b)|)`: the grid does not resolve the pull
//!    there, which includes every sign change of `F_i . q_i(a)`) is bisected, down to
//!    [`MIN_WIDTH`] of the time scale.
//! 3. **Crossing.** An interval of that width across which a link still flips (`q_i(a) . q_i(b)
//!    < 0`) holds a zero of its pull: a slack crossing, reported with the link and the time. A
//!    pull that turns quickly but never vanishes resolves under bisection and passes; a time at
//!    which the flat map itself finds a link slack (`|F_i|` below its degeneracy threshold) is a
//!    failure at that time.

use nalgebra::Vector3;
use quadcable_verify::case::Num;
use quadcable_verify::trajectory::Trajectory;

use crate::flat::{FlatFailure, FlatPoint};

/// Grid steps per time scale of the trajectory.
pub const STEPS_PER_SCALE: f64 = 32.0;
/// Refinement stops at intervals this fraction of the time scale wide.
pub const MIN_WIDTH: f64 = 1e-9;
/// Largest number of grid points of one check (before refinement).
pub const MAX_GRID_POINTS: usize = 100_000;
/// Largest number of evaluations refinement may add, per grid point.
const REFINE_PER_POINT: usize = 8;

/// Why the cable is not taut along the interval.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SlackError {
    /// The pull of a link passes through zero between two times of the grid.
    #[error(
        "link {link} goes slack at t = {} s: its pull passes through zero ({}); a cable cannot \
         follow this payload path",
        Num(*t),
        pull_text(*link, *pull)
    )]
    Crossing {
        /// 1-based link index.
        link: usize,
        /// The time of the crossing (s), to [`MIN_WIDTH`] of the time scale.
        t: f64,
        /// The smallest `|F_i|` seen at the crossing (N); `None` when the flat map found it
        /// below its degeneracy threshold.
        pull: Option<f64>,
    },
    /// The flat map has no flat state at a time of the grid.
    #[error("at t = {} s: {failure}", Num(*t))]
    At {
        /// The time (s).
        t: f64,
        /// Why.
        failure: FlatFailure,
    },
    /// The interval needs more grid points than [`MAX_GRID_POINTS`].
    #[error(
        "checking the cable over {} s at the trajectory's time scale of {} s needs {} grid \
         points (limit {MAX_GRID_POINTS}): shorten the interval or slow the trajectory down",
        Num(*span),
        Num(*scale),
        Num(*points)
    )]
    TooLong {
        /// The interval's length (s).
        span: f64,
        /// The time scale (s).
        scale: f64,
        /// Points it would need.
        points: f64,
    },
    /// Refinement did not resolve the pull within its budget.
    #[error("the link pulls could not be resolved along the path within {evaluations} evaluations of the flat map")]
    Unresolved {
        /// Evaluations spent.
        evaluations: usize,
    },
}

fn pull_text(link: usize, pull: Option<f64>) -> String {
    match pull {
        Some(p) => format!("|F_{link}| = {} N at the nearest time checked", Num(p)),
        None => format!("|F_{link}| below the flat map's threshold there"),
    }
}

/// The shortest time scale of a trajectory (s): the period `2 pi / w` of its fastest sinusoid
/// (circle, each Lissajous axis that moves), or `2 duration / (2K + 1)` for a rest-to-rest
/// transfer of degree `2K + 1` (a polynomial of that degree oscillates at most as fast as a
/// sinusoid with `(2K + 1) / 2` periods over the duration), and likewise `2 d / D` for a
/// waypoint plan of degree `D` whose shortest segment lasts `d`; `None` when the trajectory
/// does not move (a hover, a Lissajous figure without amplitude).
pub fn time_scale(tr: &Trajectory) -> Option<f64> {
    use std::f64::consts::TAU;
    match tr {
        Trajectory::Hover { .. } => None,
        Trajectory::Circle { period, .. } => Some(*period),
        Trajectory::Lissajous {
            amplitude,
            frequency,
            ..
        } => (0..3)
            .filter(|&k| amplitude[k] != 0.0 && frequency[k] != 0.0)
            .map(|k| TAU / frequency[k].abs())
            .reduce(f64::min),
        Trajectory::RestToRest {
            duration,
            smoothness,
            ..
        } => {
            let k = smoothness.unwrap_or(quadcable_verify::trajectory::min_smoothness(1));
            Some(2.0 * duration / (2 * k + 1) as f64)
        }
        Trajectory::Waypoints(w) => {
            let p = &w.plan_ref().payload;
            let degree = p.degree().max(1) as f64;
            p.durations()
                .into_iter()
                .filter(|d| *d > 0.0)
                .reduce(f64::min)
                .map(|d| 2.0 * d / degree)
        }
    }
}

/// The span of `[from, to]` over which the trajectory moves, and the times the grid must hold
/// (the ends of a rest-to-rest transfer, the knots of a waypoint plan).
fn moving_span(tr: &Trajectory, from: f64, to: f64) -> (Option<(f64, f64)>, Vec<f64>) {
    match tr {
        Trajectory::RestToRest {
            duration, start, ..
        } => {
            let (a, b) = (start.max(from), (start + duration).min(to));
            let ends = vec![*start, start + duration]
                .into_iter()
                .filter(|t| (from..=to).contains(t))
                .collect();
            ((a < b).then_some((a, b)), ends)
        }
        Trajectory::Waypoints(w) => {
            let p = &w.plan_ref().payload;
            let (start, end) = p.span();
            let (a, b) = (start.max(from), end.min(to));
            let knots = p
                .knots()
                .iter()
                .copied()
                .filter(|t| (from..=to).contains(t))
                .collect();
            ((a < b).then_some((a, b)), knots)
        }
        _ if time_scale(tr).is_some() && from < to => (Some((from, to)), Vec::new()),
        _ => (None, Vec::new()),
    }
}

/// The grid of the check over `[min(times), max(times)]` (module documentation, step 1).
pub fn grid(tr: &Trajectory, times: &[f64]) -> Result<Vec<f64>, SlackError> {
    let mut grid: Vec<f64> = times.iter().copied().filter(|t| t.is_finite()).collect();
    let (Some(&from), Some(&to)) = (
        grid.iter().min_by(|a, b| a.total_cmp(b)),
        grid.iter().max_by(|a, b| a.total_cmp(b)),
    ) else {
        return Ok(grid);
    };
    let (span, ends) = moving_span(tr, from, to);
    grid.extend(ends);
    if let (Some((a, b)), Some(scale)) = (span, time_scale(tr)) {
        let step = scale / STEPS_PER_SCALE;
        let points = ((b - a) / step).ceil();
        if points.is_nan() || points > MAX_GRID_POINTS as f64 {
            return Err(SlackError::TooLong {
                span: b - a,
                scale,
                points,
            });
        }
        let count = points.max(1.0) as usize;
        grid.extend((0..=count).map(|k| a + (b - a) * k as f64 / count as f64));
    }
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    Ok(grid)
}

/// The pulls `F_i = T_i q_i` of a flat point.
fn pulls(p: &FlatPoint) -> Vec<Vector3<f64>> {
    p.tension
        .iter()
        .zip(&p.state.q)
        .map(|(t, q)| *t * q)
        .collect()
}

/// Checks that every link stays taut along `[min(times), max(times)]` (module documentation):
/// `eval` is the flat map at a time, `progress` is told the fraction of the grid done.
/// Returns the number of flat-map evaluations.
pub fn check_taut(
    tr: &Trajectory,
    times: &[f64],
    eval: &mut dyn FnMut(f64) -> Result<FlatPoint, FlatFailure>,
    progress: &mut dyn FnMut(f64),
) -> Result<usize, SlackError> {
    let grid = grid(tr, times)?;
    let scale = time_scale(tr).unwrap_or(1.0);
    let min_width = MIN_WIDTH * scale;
    let budget = grid.len() * (1 + REFINE_PER_POINT) + 64;
    let mut evaluations = 0;
    let mut at = |t: f64, evaluations: &mut usize| -> Result<Vec<Vector3<f64>>, SlackError> {
        *evaluations += 1;
        if *evaluations > budget {
            return Err(SlackError::Unresolved {
                evaluations: budget,
            });
        }
        eval(t).map(|p| pulls(&p)).map_err(|failure| match failure {
            FlatFailure::Slack { link } => SlackError::Crossing {
                link,
                t,
                pull: None,
            },
            failure => SlackError::At { t, failure },
        })
    };
    let Some(&first) = grid.first() else {
        return Ok(0);
    };
    let mut left = (first, at(first, &mut evaluations)?);
    for (k, &t) in grid.iter().enumerate().skip(1) {
        let right = (t, at(t, &mut evaluations)?);
        // Bisect the unresolved stretches of [left, right], left to right.
        let mut stack = vec![right.clone()];
        let mut a = left.clone();
        while let Some(b) = stack.pop() {
            let width = b.0 - a.0;
            let unresolved =
                a.1.iter()
                    .zip(&b.1)
                    .any(|(fa, fb)| (fb - fa).norm() > fa.norm().min(fb.norm()));
            if unresolved && width > min_width {
                let m = a.0 + 0.5 * width;
                let fm = at(m, &mut evaluations)?;
                stack.push(b);
                stack.push((m, fm));
                continue;
            }
            if let Some(i) = (0..a.1.len()).find(|&i| a.1[i].dot(&b.1[i]) < 0.0) {
                // The pulls above a slack link follow it: name the outermost link that flips
                // over this grid interval (the one nearest the payload goes slack first), and
                // find its own crossing.
                let link = (i..a.1.len())
                    .rev()
                    .find(|&j| left.1[j].dot(&right.1[j]) < 0.0)
                    .unwrap_or(i);
                let (mut lo, mut hi) = if link == i {
                    (a.clone(), b)
                } else {
                    (left.clone(), right.clone())
                };
                while hi.0 - lo.0 > min_width {
                    let m = lo.0 + 0.5 * (hi.0 - lo.0);
                    let fm = at(m, &mut evaluations)?;
                    if lo.1[link].dot(&fm[link]) < 0.0 {
                        hi = (m, fm);
                    } else {
                        lo = (m, fm);
                    }
                }
                return Err(SlackError::Crossing {
                    link: link + 1,
                    t: lo.0 + 0.5 * (hi.0 - lo.0),
                    pull: Some(lo.1[link].norm().min(hi.1[link].norm())),
                });
            }
            a = b;
        }
        left = right;
        progress(k as f64 / (grid.len() - 1) as f64);
    }
    Ok(evaluations)
}
