//! Feasibility of a plan along its whole path, from a flat map the caller supplies
//! ([`FlatOracle`]; this crate knows no model).
//!
//! Sampling: every segment at `4N + 1` equally spaced local times (spacing `T_s / (4N)`, `N` the
//! degree, ends included): the payload's derivatives are polynomials of degree `N`, with features
//! about `1/N` wide, but the quantities are nonlinear functions of up to `2n + 4` of them, and
//! their features can be narrower (a light link far from the payload turning fast).
//!
//! Resolution: the full report adds the midpoint of every interval, and again of the two halves
//! around every midpoint worse than the cubic through the samples around it by more than
//! [`RESOLVE_TOL`] of a quantity's range, at most [`MAX_DOUBLINGS`] rounds and
//! [`MAX_RESOLVE_POINTS`] points; a grid still unresolved makes the report infeasible
//! ([`Report::resolved`]).
//!
//! Refinement: the sampled local extrema of each quantity are ranked by the extremum of the
//! parabola through each and its two neighbours; the best (and up to three more within 1 % of
//! the quantity's range) get a golden-section search on the two neighbouring intervals to
//! `0.618^30` of their width. The worst value of each quantity is reported with its time and
//! segment.
//!
//! The tension is signed along the path: each link keeps the orientation it has at the first
//! sample (positive when it hangs, `q_i . e3 >= 0`) and flips it when its direction reverses
//! between samples (`q_i . q_i_previous < 0`), so a link that goes through zero tension onto the
//! other branch of the flat map shows a negative tension, not a positive one on the wrong branch.

use crate::plan::{heading_from_yaw, Plan};
use crate::problem::{Limits, DEFAULT_HEADING_MIN, DEFAULT_TENSION_FRACTION};

/// Samples per unit of degree and segment: the spacing is `T_s / (SAMPLES_PER_DEGREE N)`.
pub const SAMPLES_PER_DEGREE: usize = 4;
/// Golden-section steps of a refinement (the bracket shrinks to `0.618^30 = 5e-7` of itself).
pub const GOLDEN_STEPS: usize = 30;
/// Sampled local extrema whose parabola reaches within this fraction of a quantity's range of
/// the furthest one are refined too (at most [`MAX_CANDIDATES`]).
pub const REFINE_WITHIN: f64 = 0.01;
/// Most refined extrema per quantity.
pub const MAX_CANDIDATES: usize = 4;
/// A grid resolves a quantity when no midpoint added by halving its spacing is worse than the
/// cubic through the old samples around it by more than this fraction of the quantity's range.
pub const RESOLVE_TOL: f64 = 0.02;
/// Most rounds of refinement a full report makes to resolve every quantity (a spacing down to
/// 1/16 of the base one).
pub const MAX_DOUBLINGS: usize = 4;
/// Most points of a refined grid, over all segments (the taut-cable check's limit,
/// docs/limits.md): past it the report keeps the grid it has, unresolved.
pub const MAX_RESOLVE_POINTS: usize = 100_000;

/// What the flat map gives at one time.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Link tensions `T_1..T_n = |F_i|` (N).
    pub tension: Vec<f64>,
    /// Link directions `q_1..q_n`.
    pub direction: Vec<[f64; 3]>,
    /// Thrust `f` (N).
    pub thrust: f64,
    /// `b3 = R e3`.
    pub b3: [f64; 3],
    /// Body angular velocity `Omega` (rad/s).
    pub omega: [f64; 3],
    /// The heading `b1d` used.
    pub b1d: [f64; 3],
}

/// Why the flat map has no state at a time.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Degeneracy {
    /// Link `link` (1-based) is slack.
    #[error("link {link} is slack (T_{link} = 0)")]
    Slack {
        /// 1-based link index.
        link: usize,
    },
    /// The thrust vanishes.
    #[error("the thrust vanishes")]
    Thrust,
    /// The heading is parallel to `b3`.
    #[error("the heading b1d is parallel to b3")]
    Heading,
    /// The flat map refused (non-finite jets, an evaluator error).
    #[error("{0}")]
    Failed(String),
}

/// A flat map: from the payload jets (orders `0..=2n+4`) and, for a plan with yaws, the
/// heading jets `[b1d, b1d', b1d'']`, what feasibility needs. Without heading jets the oracle
/// uses its own heading at `t`.
pub trait FlatOracle {
    /// Number of links `n`.
    fn links(&self) -> usize;
    /// The flat map at time `t`.
    fn sample(
        &self,
        t: f64,
        payload: &[[f64; 3]],
        heading: Option<&[[f64; 3]; 3]>,
    ) -> Result<Sample, Degeneracy>;
}

/// A quantity checked along the plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// Signed tension of link `i` (1-based), N: smallest.
    Tension(usize),
    /// Thrust, N: smallest.
    ThrustMin,
    /// Thrust, N: largest.
    ThrustMax,
    /// Tilt of `b3` from `e3`, rad: largest.
    Tilt,
    /// `|Omega|`, rad/s: largest.
    Omega,
    /// `|b3 x b1d| / |b1d|`: smallest.
    Heading,
}

impl Quantity {
    /// Every quantity for `n` links, in report order.
    pub fn all(n: usize) -> Vec<Quantity> {
        let mut q: Vec<Quantity> = (1..=n).map(Quantity::Tension).collect();
        q.extend([
            Quantity::ThrustMin,
            Quantity::ThrustMax,
            Quantity::Tilt,
            Quantity::Omega,
            Quantity::Heading,
        ]);
        q
    }

    /// Its name in tables and JSON (`tension_3`, `thrust_min`, ...).
    pub fn name(&self) -> String {
        match self {
            Quantity::Tension(i) => format!("tension_{i}"),
            Quantity::ThrustMin => "thrust_min".into(),
            Quantity::ThrustMax => "thrust_max".into(),
            Quantity::Tilt => "tilt".into(),
            Quantity::Omega => "omega".into(),
            Quantity::Heading => "heading".into(),
        }
    }

    /// The limit's field in the limits object.
    pub fn limit_field(&self) -> &'static str {
        match self {
            Quantity::Tension(_) => "limits.tension_min",
            Quantity::ThrustMin => "limits.thrust[0]",
            Quantity::ThrustMax => "limits.thrust[1]",
            Quantity::Tilt => "limits.tilt_max",
            Quantity::Omega => "limits.omega_max",
            Quantity::Heading => "limits.heading_min",
        }
    }

    /// Whether the smallest value is the worst.
    pub fn lower_is_worse(&self) -> bool {
        matches!(
            self,
            Quantity::Tension(_) | Quantity::ThrustMin | Quantity::Heading
        )
    }

    /// The value at a sample (the tension signed by the orientation `orient`).
    pub fn value(&self, s: &Sample, orient: &[f64]) -> f64 {
        match *self {
            Quantity::Tension(i) => orient[i - 1] * s.tension[i - 1],
            Quantity::ThrustMin | Quantity::ThrustMax => s.thrust,
            Quantity::Tilt => s.b3[2].clamp(-1.0, 1.0).acos(),
            Quantity::Omega => norm(&s.omega),
            Quantity::Heading => {
                let c = cross(&s.b3, &s.b1d);
                norm(&c) / norm(&s.b1d)
            }
        }
    }

    /// Larger is worse.
    fn score(&self, v: f64) -> f64 {
        if self.lower_is_worse() {
            -v
        } else {
            v
        }
    }
}

fn norm(a: &[f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The limits a report checks, defaults resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct Margins {
    /// Smallest tension of every link (N).
    pub tension_min: f64,
    /// `[f_min, f_max]` (N).
    pub thrust: Option<[f64; 2]>,
    /// Largest tilt (rad).
    pub tilt_max: Option<f64>,
    /// Largest `|Omega|` (rad/s).
    pub omega_max: Option<f64>,
    /// Smallest `|b3 x b1d| / |b1d|`.
    pub heading_min: f64,
}

impl Margins {
    /// The limits with their defaults: the tension margin [`DEFAULT_TENSION_FRACTION`] of the
    /// smallest hover tension in `hover`, the heading [`DEFAULT_HEADING_MIN`].
    pub fn resolve(limits: &Limits, hover: &Sample) -> Margins {
        let smallest = hover.tension.iter().copied().fold(f64::INFINITY, f64::min);
        Margins {
            tension_min: limits
                .tension_min
                .unwrap_or(DEFAULT_TENSION_FRACTION * smallest),
            thrust: limits.thrust,
            tilt_max: limits.tilt_max,
            omega_max: limits.omega_max,
            heading_min: limits.heading_min.unwrap_or(DEFAULT_HEADING_MIN),
        }
    }

    /// The bound on a quantity, if any.
    pub fn limit(&self, q: Quantity) -> Option<f64> {
        match q {
            Quantity::Tension(_) => Some(self.tension_min),
            Quantity::ThrustMin => self.thrust.map(|t| t[0]),
            Quantity::ThrustMax => self.thrust.map(|t| t[1]),
            Quantity::Tilt => self.tilt_max,
            Quantity::Omega => self.omega_max,
            Quantity::Heading => Some(self.heading_min),
        }
    }

    /// Whether `v` meets the bound on `q`.
    pub fn meets(&self, q: Quantity, v: f64) -> bool {
        match self.limit(q) {
            None => v.is_finite(),
            Some(l) if q.lower_is_worse() => v >= l,
            Some(l) => v <= l,
        }
    }
}

/// The worst value of one quantity along the plan.
#[derive(Clone, Debug, PartialEq)]
pub struct Worst {
    /// Which quantity.
    pub quantity: Quantity,
    /// Its worst value.
    pub value: f64,
    /// Where (s).
    pub t: f64,
    /// In which segment (0-based).
    pub segment: usize,
    /// At which local time of the segment.
    pub tau: f64,
    /// The bound, if any.
    pub limit: Option<f64>,
    /// Whether the bound is met.
    pub satisfied: bool,
}

/// A time where the flat map has no state.
#[derive(Clone, Debug, PartialEq)]
pub struct Failure {
    /// Time (s).
    pub t: f64,
    /// Segment.
    pub segment: usize,
    /// Why.
    pub what: Degeneracy,
}

/// The feasibility of a plan: the worst of every quantity, the first degenerate time.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// One entry per quantity ([`Quantity::all`] order).
    pub worst: Vec<Worst>,
    /// The first time (in sampling order) the flat map had no state.
    pub failure: Option<Failure>,
    /// Most samples in one segment (of the refined grid).
    pub samples_per_segment: usize,
    /// Whether the grid resolved every quantity ([`RESOLVE_TOL`]); a full report that could
    /// not within [`MAX_DOUBLINGS`] or [`MAX_RESOLVE_POINTS`] is infeasible.
    pub resolved: bool,
    /// Flat-map evaluations, refinement included.
    pub evaluations: usize,
}

impl Report {
    /// Every bound met, no degenerate time, and the grid resolved the quantities.
    pub fn feasible(&self) -> bool {
        self.failure.is_none() && self.resolved && self.worst.iter().all(|w| w.satisfied)
    }

    /// The quantity closest to (or furthest past) its bound, relative to the bound.
    pub fn binding(&self) -> Option<&Worst> {
        let slack = |w: &Worst| {
            w.limit.map(|l| {
                let d = if w.quantity.lower_is_worse() {
                    w.value - l
                } else {
                    l - w.value
                };
                d / l.abs().max(f64::MIN_POSITIVE)
            })
        };
        self.worst
            .iter()
            .filter(|w| slack(w).is_some())
            .min_by(|a, b| {
                slack(a)
                    .unwrap_or(f64::INFINITY)
                    .total_cmp(&slack(b).unwrap_or(f64::INFINITY))
            })
    }
}

/// One sample along the plan.
struct Point {
    segment: usize,
    tau: f64,
    t: f64,
    sample: Option<Sample>,
    orient: Vec<f64>,
}

/// The time of local time `tau` of segment `s`.
fn time_of(plan: &Plan, s: usize, tau: f64) -> f64 {
    let knots = plan.knots();
    if tau >= 1.0 {
        knots[s + 1]
    } else {
        knots[s] + tau * (knots[s + 1] - knots[s])
    }
}

/// Evaluates the oracle at local time `tau` of segment `s`.
fn evaluate(
    plan: &Plan,
    oracle: &dyn FlatOracle,
    s: usize,
    tau: f64,
) -> (f64, Result<Sample, Degeneracy>) {
    let t = time_of(plan, s, tau);
    let order = 2 * oracle.links() + 4;
    let jets = plan.payload_jets_in(s, tau, order);
    let heading = plan.heading_in(s, tau);
    (t, oracle.sample(t, &jets, heading.as_ref()))
}

/// The jets of a plan at its sample times (payload orders `0..=2n+4`, yaw orders `0..=2`), to
/// report on the same plan run `k` times slower without evaluating it again: there the
/// derivatives of order `j` are these times `k^-j`.
pub struct SampleCache {
    per: usize,
    payload: Vec<Vec<[f64; 3]>>,
    yaw: Vec<Option<[f64; 3]>>,
}

impl SampleCache {
    /// The jets of `plan` at every sample time for `n` links.
    pub fn new(plan: &Plan, n: usize) -> SampleCache {
        let per = SAMPLES_PER_DEGREE * plan.payload.degree();
        let order = 2 * n + 4;
        let mut payload = Vec::new();
        let mut yaw = Vec::new();
        for s in 0..plan.payload.segments() {
            for i in 0..=per {
                let tau = i as f64 / per as f64;
                payload.push(plan.payload_jets_in(s, tau, order));
                yaw.push(plan.yaw.as_ref().map(|y| {
                    let mut d = [0.0; 3];
                    y.segment_derivatives(s, tau, 2, &mut d);
                    d
                }));
            }
        }
        SampleCache { per, payload, yaw }
    }

    /// The payload jets and the heading at sample `index` of the plan scaled by `k`.
    fn at(&self, index: usize, k: f64) -> (Vec<[f64; 3]>, Option<[[f64; 3]; 3]>) {
        let mut f = 1.0;
        let jets = self.payload[index]
            .iter()
            .map(|d| {
                let v = d.map(|x| x * f);
                f /= k;
                v
            })
            .collect();
        let heading = self.yaw[index].map(|y| heading_from_yaw([y[0], y[1] / k, y[2] / (k * k)]));
        (jets, heading)
    }
}

/// How a report is computed.
pub struct Options<'a> {
    /// Sample jets of the unscaled plan and the scale of the plan reported on (the plan must be
    /// that plan scaled by `k`).
    pub cache: Option<(&'a SampleCache, f64)>,
    /// Refine every quantity (`false`: only those with a bound whose sampled worst is within
    /// [`SEARCH_BAND`] of it, enough for the scale search's verdicts).
    pub refine_all: bool,
}

/// During the scale search, a bounded quantity whose sampled worst is more than this fraction of
/// its bound inside it is not refined (the refined extremum differs from the sampled one by the
/// grid's `O(h^2)` miss, far less); the final report refines everything.
pub const SEARCH_BAND: f64 = 0.05;

/// The feasibility report of `plan` against `margins` (module documentation).
pub fn report(plan: &Plan, oracle: &dyn FlatOracle, margins: &Margins) -> Report {
    report_with(
        plan,
        oracle,
        margins,
        &Options {
            cache: None,
            refine_all: true,
        },
    )
}

/// One evaluation of the grid, before the orientation pass.
struct Raw {
    segment: usize,
    tau: f64,
    t: f64,
    sample: Result<Sample, Degeneracy>,
}

/// The grid of `per + 1` local times per segment, segment by segment; from the cache when it
/// holds that grid.
fn sample_grid(
    plan: &Plan,
    oracle: &dyn FlatOracle,
    opts: &Options,
    per: usize,
    evaluations: &mut usize,
) -> Vec<Raw> {
    let mut raw = Vec::with_capacity(plan.payload.segments() * (per + 1));
    for s in 0..plan.payload.segments() {
        for i in 0..=per {
            let tau = i as f64 / per as f64;
            let (t, sample) = match opts.cache {
                Some((cache, k)) if cache.per == per => {
                    let t = time_of(plan, s, tau);
                    let (jets, heading) = cache.at(s * (per + 1) + i, k);
                    (t, oracle.sample(t, &jets, heading.as_ref()))
                }
                _ => evaluate(plan, oracle, s, tau),
            };
            *evaluations += 1;
            raw.push(Raw {
                segment: s,
                tau,
                t,
                sample,
            });
        }
    }
    raw
}

/// The samples in order with each link's orientation (module documentation), and the first
/// time without a state.
fn with_orientation(raw: &[Raw], n: usize) -> (Vec<Point>, Option<Failure>) {
    let mut failure: Option<Failure> = None;
    let mut last: Option<Vec<[f64; 3]>> = None;
    let mut orient: Vec<f64> = vec![1.0; n];
    let mut points = Vec::with_capacity(raw.len());
    for r in raw {
        let sample = match &r.sample {
            Ok(sample) => {
                match &last {
                    None => {
                        for (o, q) in orient.iter_mut().zip(&sample.direction) {
                            *o = if q[2] >= 0.0 { 1.0 } else { -1.0 };
                        }
                    }
                    Some(prev) => {
                        for ((o, q), p) in orient.iter_mut().zip(&sample.direction).zip(prev) {
                            if dot(q, p) < 0.0 {
                                *o = -*o;
                            }
                        }
                    }
                }
                last = Some(sample.direction.clone());
                Some(sample.clone())
            }
            Err(what) => {
                failure.get_or_insert(Failure {
                    t: r.t,
                    segment: r.segment,
                    what: what.clone(),
                });
                None
            }
        };
        points.push(Point {
            segment: r.segment,
            tau: r.tau,
            t: r.t,
            sample,
            orient: orient.clone(),
        });
    }
    (points, failure)
}

/// The value at `x` of the polynomial through `nodes` (`(x_k, y_k)`, Lagrange form).
fn lagrange(nodes: &[(f64, f64)], x: f64) -> f64 {
    nodes
        .iter()
        .enumerate()
        .map(|(k, &(xk, yk))| {
            let weight: f64 = nodes
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != k)
                .map(|(_, &(xj, _))| (x - xj) / (xk - xj))
                .product();
            yk * weight
        })
        .sum()
}

/// A midpoint added by [`resolve_grid`]: its place in the grid and those of the old samples
/// around it (`a` and `d` beyond the interval `b..c`, when in the same segment).
struct Midpoint {
    at: usize,
    a: Option<usize>,
    b: usize,
    c: usize,
    d: Option<usize>,
}

/// Whether the sample at `m` is no worse, for any quantity, than the cubic through the old
/// samples around it (the line through two at a segment's ends) by more than [`RESOLVE_TOL`] of
/// the quantity's range along the grid (`ranges`, `(lowest, highest)` score). Only the worse
/// side counts: a norm's kink at zero (the tilt or `|Omega|` at rest) is no hidden extremum.
fn midpoint_resolved(
    points: &[Point],
    scores: &[Vec<Option<f64>>],
    ranges: &[(f64, f64)],
    m: &Midpoint,
) -> bool {
    scores.iter().zip(ranges).all(|(score, &(lo, hi))| {
        let node = |i: usize| score[i].map(|v| (points[i].tau, v));
        let (Some(v), Some(b), Some(c)) = (score[m.at], node(m.b), node(m.c)) else {
            return true;
        };
        let interp = match (m.a.and_then(node), m.d.and_then(node)) {
            (Some(a), Some(d)) => lagrange(&[a, b, c, d], points[m.at].tau),
            _ => lagrange(&[b, c], points[m.at].tau),
        };
        let allowed = RESOLVE_TOL * (hi - lo) + 1e-12 * lo.abs().max(hi.abs());
        v - interp <= allowed
    })
}

/// The grid refined where it does not resolve the quantities (module documentation): each round
/// adds the midpoint of every marked interval (at first every one) and keeps marked the two
/// halves around a midpoint [`midpoint_resolved`] rejects, at most [`MAX_DOUBLINGS`] rounds and
/// [`MAX_RESOLVE_POINTS`] points. Returns the grid and whether no interval is left marked.
fn resolve_grid(
    plan: &Plan,
    oracle: &dyn FlatOracle,
    mut raw: Vec<Raw>,
    evaluations: &mut usize,
) -> (Vec<Raw>, bool) {
    let n = oracle.links();
    let same = |raw: &[Raw], i: usize| raw[i].segment == raw[i + 1].segment;
    let mut marked: Vec<bool> = (0..raw.len().saturating_sub(1))
        .map(|i| same(&raw, i))
        .collect();
    for _ in 0..MAX_DOUBLINGS {
        let adding = marked.iter().filter(|&&m| m).count();
        // A time without a state makes the plan infeasible whatever the grid misses.
        if adding == 0 || raw.iter().any(|r| r.sample.is_err()) {
            return (raw, true);
        }
        if raw.len() + adding > MAX_RESOLVE_POINTS {
            return (raw, false);
        }
        let old: Vec<(usize, f64)> = raw.iter().map(|r| (r.segment, r.tau)).collect();
        let mut grid = Vec::with_capacity(raw.len() + adding);
        let mut place = Vec::with_capacity(raw.len());
        let mut mids = Vec::with_capacity(adding);
        for (i, r) in raw.into_iter().enumerate() {
            place.push(grid.len());
            grid.push(r);
            if marked.get(i).copied().unwrap_or(false) {
                let (s, tau) = (old[i].0, 0.5 * (old[i].1 + old[i + 1].1));
                let (t, sample) = evaluate(plan, oracle, s, tau);
                *evaluations += 1;
                mids.push(i);
                grid.push(Raw {
                    segment: s,
                    tau,
                    t,
                    sample,
                });
            }
        }
        let in_segment = |i: usize, j: usize| old[i].0 == old[j].0;
        let mids: Vec<Midpoint> = mids
            .into_iter()
            .map(|i| Midpoint {
                at: place[i] + 1,
                a: (i > 0 && in_segment(i - 1, i)).then(|| place[i - 1]),
                b: place[i],
                c: place[i + 1],
                d: (i + 2 < old.len() && in_segment(i + 2, i)).then(|| place[i + 2]),
            })
            .collect();
        let (points, _) = with_orientation(&grid, n);
        let scores: Vec<Vec<Option<f64>>> = Quantity::all(n)
            .into_iter()
            .map(|q| {
                points
                    .iter()
                    .map(|p| p.sample.as_ref().map(|s| q.score(q.value(s, &p.orient))))
                    .collect()
            })
            .collect();
        let ranges: Vec<(f64, f64)> = scores
            .iter()
            .map(|score| {
                score
                    .iter()
                    .flatten()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                        (a.min(v), b.max(v))
                    })
            })
            .collect();
        marked = vec![false; grid.len().saturating_sub(1)];
        for m in &mids {
            if !midpoint_resolved(&points, &scores, &ranges, m) {
                marked[m.at - 1] = true;
                marked[m.at] = true;
            }
        }
        raw = grid;
    }
    let resolved = !marked.iter().any(|&m| m);
    (raw, resolved)
}

/// [`report`] with its options.
pub fn report_with(
    plan: &Plan,
    oracle: &dyn FlatOracle,
    margins: &Margins,
    opts: &Options,
) -> Report {
    let n = oracle.links();
    let per = SAMPLES_PER_DEGREE * plan.payload.degree();
    let mut evaluations = 0;
    let raw = sample_grid(plan, oracle, opts, per, &mut evaluations);
    // The full report refines the grid until it resolves every quantity: a quantity is a
    // nonlinear function of the jets, and its features can be narrower than the base spacing.
    let (raw, grid_resolved) = if opts.refine_all {
        resolve_grid(plan, oracle, raw, &mut evaluations)
    } else {
        (raw, true)
    };
    let samples_per_segment = (0..plan.payload.segments())
        .map(|s| raw.iter().filter(|r| r.segment == s).count())
        .max()
        .unwrap_or(0);
    let (points, mut failure) = with_orientation(&raw, n);
    let mut worst = Vec::new();
    for q in Quantity::all(n) {
        let values: Vec<Option<f64>> = points
            .iter()
            .map(|p| p.sample.as_ref().map(|s| q.value(s, &p.orient)))
            .collect();
        let scores: Vec<f64> = values
            .iter()
            .map(|v| v.map_or(f64::NEG_INFINITY, |v| q.score(v)))
            .collect();
        let (top, bottom) = scores
            .iter()
            .filter(|s| s.is_finite())
            .fold((f64::NEG_INFINITY, f64::INFINITY), |(a, b), &s| {
                (a.max(s), b.min(s))
            });
        if !top.is_finite() {
            // No sample had a state: report the first failure's time.
            let f = failure.as_ref();
            worst.push(Worst {
                quantity: q,
                value: f64::NAN,
                t: f.map_or(plan.knots()[0], |f| f.t),
                segment: f.map_or(0, |f| f.segment),
                tau: 0.0,
                limit: margins.limit(q),
                satisfied: false,
            });
            continue;
        }
        // Sampled local extrema (within a segment), ranked by the extremum of the parabola
        // through each and its neighbours: a narrow peak between two samples is ranked by how
        // far it reaches, not by the samples beside it.
        let local: Vec<(usize, f64)> = (0..points.len())
            .filter_map(|i| {
                let s = points[i].segment;
                let left = i > 0 && points[i - 1].segment == s;
                let right = i + 1 < points.len() && points[i + 1].segment == s;
                let peak = scores[i].is_finite()
                    && (!left || scores[i] >= scores[i - 1])
                    && (!right || scores[i] >= scores[i + 1]);
                peak.then(|| {
                    if left && right {
                        let (a, b, c) = (scores[i - 1], scores[i], scores[i + 1]);
                        let curvature = 2.0 * b - a - c;
                        if curvature > 0.0 && (c - a).is_finite() {
                            return (i, b + (c - a) * (c - a) / (8.0 * curvature));
                        }
                    }
                    (i, scores[i])
                })
            })
            .collect();
        let reach = local.iter().fold(top, |m, &(_, p)| m.max(p));
        let band = REFINE_WITHIN * (reach - bottom);
        let mut ranked: Vec<(usize, f64)> = local
            .into_iter()
            .filter(|&(_, p)| p >= reach - band)
            .collect();
        ranked.sort_by(|a, b| b.1.total_cmp(&a.1));
        let mut candidates: Vec<usize> = ranked.into_iter().map(|(i, _)| i).collect();
        let near = margins.limit(q).is_some_and(|l| {
            let v = if q.lower_is_worse() { -top } else { top };
            let inside = if q.lower_is_worse() { v - l } else { l - v };
            inside <= SEARCH_BAND * l.abs()
        });
        candidates.truncate(if opts.refine_all || near {
            MAX_CANDIDATES
        } else {
            0
        });
        let mut best: Option<(f64, f64, usize, f64)> = None; // (score, t, segment, tau)
        for &i in &candidates {
            let p = &points[i];
            let lo = if i > 0 && points[i - 1].segment == p.segment {
                points[i - 1].tau
            } else {
                p.tau
            };
            let hi = if i + 1 < points.len() && points[i + 1].segment == p.segment {
                points[i + 1].tau
            } else {
                p.tau
            };
            let reference = p.sample.as_ref().map(|s| s.direction.clone());
            let mut at = |tau: f64| -> (f64, f64) {
                let (t, r) = evaluate(plan, oracle, p.segment, tau);
                evaluations += 1;
                match r {
                    Ok(s) => {
                        let mut o = p.orient.clone();
                        if let Some(refd) = &reference {
                            for ((oi, q), r) in o.iter_mut().zip(&s.direction).zip(refd) {
                                if dot(q, r) < 0.0 {
                                    *oi = -*oi;
                                }
                            }
                        }
                        (q.score(q.value(&s, &o)), t)
                    }
                    Err(what) => {
                        failure.get_or_insert(Failure {
                            t,
                            segment: p.segment,
                            what,
                        });
                        // The failure makes the report infeasible and names the time; the worst
                        // values are those of the times with a state.
                        (f64::NEG_INFINITY, t)
                    }
                }
            };
            let (score, t, tau) = golden(&mut at, lo, hi, (scores[i], p.t, p.tau));
            if best.is_none_or(|b| score > b.0) {
                best = Some((score, t, p.segment, tau));
            }
        }
        let (score, t, segment, tau) = best.unwrap_or((top, points[0].t, 0, 0.0));
        let value = if q.lower_is_worse() { -score } else { score };
        worst.push(Worst {
            quantity: q,
            value,
            t,
            segment,
            tau,
            limit: margins.limit(q),
            satisfied: margins.meets(q, value),
        });
    }
    Report {
        worst,
        failure,
        samples_per_segment,
        resolved: grid_resolved,
        evaluations,
    }
}

/// Golden-section search for the largest `f` on `[lo, hi]`, starting from the known point
/// `start = (score, t, tau)`; returns the best `(score, t, tau)` seen.
fn golden(
    f: &mut dyn FnMut(f64) -> (f64, f64),
    lo: f64,
    hi: f64,
    start: (f64, f64, f64),
) -> (f64, f64, f64) {
    let mut best = start;
    if hi <= lo {
        return best;
    }
    let r = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (lo, hi);
    let mut c = b - r * (b - a);
    let mut d = a + r * (b - a);
    let (mut fc, tc) = f(c);
    let (mut fd, td) = f(d);
    for (s, t, tau) in [(fc, tc, c), (fd, td, d)] {
        if s > best.0 {
            best = (s, t, tau);
        }
    }
    for _ in 0..GOLDEN_STEPS {
        if fc >= fd {
            b = d;
            d = c;
            fd = fc;
            c = b - r * (b - a);
            let (s, t) = f(c);
            fc = s;
            if s > best.0 {
                best = (s, t, c);
            }
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + r * (b - a);
            let (s, t) = f(d);
            fd = s;
            if s > best.0 {
                best = (s, t, d);
            }
        }
    }
    best
}
