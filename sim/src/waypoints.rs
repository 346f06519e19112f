//! The flat map as the feasibility oracle of waypoint plans (`quadcable-plan`), and the
//! allocator that finds a plan's durations from its limits: any evaluator with the layout of
//! the generated `flat_map_slice` (the generated one for committed link counts; `quadcable plan`
//! and `flat` pass the interpreter for others).

use quadcable_generated::AVAILABLE_LINKS;
use quadcable_plan::{
    allocate, Allocation, Degeneracy, ErrorKind, FlatOracle, Plan, PlanError, Problem, Sample,
};
use quadcable_verify::case::slice_params;
use quadcable_verify::waypoints::Allocator;
use quadcable_verify::Params;

use crate::flat::{decode, generated_layout, FlatFailure};

/// An evaluator of the flat map in the slice layout: `(params, payload jets, heading jets) ->
/// [status, state, f, M, T, Omega_dot, reference]`.
pub type Evaluate<'a> = dyn Fn(&[f64], &[f64], &[f64; 9]) -> Result<Vec<f64>, String> + 'a;

/// A flat map in the slice layout as a [`FlatOracle`].
pub struct LayoutOracle<'a> {
    n: usize,
    params: Vec<f64>,
    heading: Option<&'a dyn Fn(f64) -> [[f64; 3]; 3]>,
    evaluate: &'a Evaluate<'a>,
}

impl<'a> LayoutOracle<'a> {
    /// The oracle of the model `params` through `evaluate`; `heading` gives `[b1d, b1d',
    /// b1d'']` at a time when the plan carries no yaws.
    pub fn new(
        params: &Params,
        heading: Option<&'a dyn Fn(f64) -> [[f64; 3]; 3]>,
        evaluate: &'a Evaluate<'a>,
    ) -> LayoutOracle<'a> {
        LayoutOracle {
            n: params.links(),
            params: slice_params(params),
            heading,
            evaluate,
        }
    }
}

impl FlatOracle for LayoutOracle<'_> {
    fn links(&self) -> usize {
        self.n
    }

    fn sample(
        &self,
        t: f64,
        payload: &[[f64; 3]],
        heading: Option<&[[f64; 3]; 3]>,
    ) -> Result<Sample, Degeneracy> {
        let jets: Vec<f64> = payload.iter().flatten().copied().collect();
        if let Some(k) = jets.iter().position(|x| !x.is_finite()) {
            return Err(Degeneracy::Failed(format!(
                "the payload derivative of order {} is not finite",
                k / 3
            )));
        }
        let h = match (heading, self.heading) {
            (Some(h), _) => *h,
            (None, Some(f)) => f(t),
            (None, None) => {
                return Err(Degeneracy::Failed(
                    "no heading: the plan carries no yaws and none was given".into(),
                ))
            }
        };
        let mut b1d = [0.0; 9];
        for (k, v) in h.iter().enumerate() {
            b1d[3 * k..3 * k + 3].copy_from_slice(v);
        }
        let out = (self.evaluate)(&self.params, &jets, &b1d).map_err(Degeneracy::Failed)?;
        let p = decode(self.n, &out).map_err(|f| match f {
            FlatFailure::Slack { link } => Degeneracy::Slack { link },
            FlatFailure::Thrust => Degeneracy::Thrust,
            FlatFailure::Heading => Degeneracy::Heading,
            other => Degeneracy::Failed(other.to_string()),
        })?;
        let r = &p.state.r;
        Ok(Sample {
            tension: p.tension,
            direction: p.state.q.iter().map(|q| [q.x, q.y, q.z]).collect(),
            thrust: p.input.f,
            b3: [r[(0, 2)], r[(1, 2)], r[(2, 2)]],
            omega: [
                p.state.omega_body.x,
                p.state.omega_body.y,
                p.state.omega_body.z,
            ],
            b1d: h[0],
        })
    }
}

/// Durations from limits with an evaluator of the flat map for the model's `n`.
pub struct LayoutAllocator<'a> {
    /// The evaluator for `n` links, `None` when there is none for that `n`.
    pub evaluator: &'a dyn Fn(usize) -> Option<Box<Evaluate<'a>>>,
}

impl LayoutAllocator<'_> {
    /// The allocation with its report (`quadcable plan` prints it).
    pub fn allocation(
        &self,
        params: &Params,
        problem: &Problem,
        heading: Option<&dyn Fn(f64) -> [[f64; 3]; 3]>,
    ) -> Result<Allocation, PlanError> {
        let n = params.links();
        let evaluate = (self.evaluator)(n).ok_or_else(|| PlanError {
            field: "limits".into(),
            value: "(limits)".into(),
            reason: format!(
                "durations from limits need the flat map, and n = {n} links has no \
                     generated module here (quadcable plan interprets one: it writes the \
                     durations)"
            ),
            kind: ErrorKind::Oracle,
        })?;
        let oracle = LayoutOracle::new(params, heading, evaluate.as_ref());
        allocate(problem, &oracle)
    }
}

impl Allocator for LayoutAllocator<'_> {
    fn allocate(
        &self,
        params: &Params,
        problem: &Problem,
        heading: Option<&dyn Fn(f64) -> [[f64; 3]; 3]>,
    ) -> Result<Plan, PlanError> {
        self.allocation(params, problem, heading).map(|a| a.plan)
    }
}

/// The generated flat map for a committed link count.
pub fn generated_evaluator<'a>(n: usize) -> Option<Box<Evaluate<'a>>> {
    if AVAILABLE_LINKS.contains(&n) {
        Some(Box::new(move |p: &[f64], x: &[f64], b: &[f64; 9]| {
            generated_layout(n, p, x, b)
        }))
    } else {
        None
    }
}

/// The allocator of tracking scenarios: the generated flat map.
pub const GENERATED: LayoutAllocator<'static> = LayoutAllocator {
    evaluator: &generated_evaluator,
};
