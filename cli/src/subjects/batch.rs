//! The batch entry points of every committed module: per module the helpers that call each path
//! on a CPU that has it (`batch::links5::run`, also used by `tests/tests/suite/batch.rs`), and
//! [`GeneratedBatch`], the subject of `quadcable_verify::checks::check_batch`.

use quadcable_verify::checks::{BatchPath, BatchSubject};
use quadcable_verify::{Input, Params, State};

/// Why `path` cannot run on this CPU (the metric of its skipped row), or `None`.
pub fn unavailable(path: BatchPath) -> Option<&'static str> {
    #[cfg(target_arch = "x86_64")]
    {
        match path {
            BatchPath::Portable => None,
            BatchPath::Avx2 if !std::is_x86_feature_detected!("avx2") => {
                Some("skipped: CPU lacks avx2")
            }
            BatchPath::Avx2 if !std::is_x86_feature_detected!("fma") => {
                Some("skipped: CPU lacks fma")
            }
            BatchPath::Avx2 => None,
            BatchPath::Avx512 if !std::is_x86_feature_detected!("avx512f") => {
                Some("skipped: CPU lacks avx512f")
            }
            BatchPath::Avx512 => None,
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        match path {
            BatchPath::Portable => None,
            _ => Some("skipped: not x86-64 (no AVX entry points)"),
        }
    }
}

macro_rules! batch_modules {
    ($(($m:ident, $real:ty, $n:literal)),* $(,)?) => {
        $(
            #[doc = concat!("The batch entry points of `quadcable_generated::", stringify!($m), "`.")]
            pub mod $m {
                use quadcable_generated::$m as module;
                use quadcable_verify::checks::BatchPath;
                use quadcable_verify::{Input, Params, State};

                /// An output batch whose every field is NaN, so that a field an entry point does
                /// not write shows.
                pub fn unwritten() -> module::AccelBatch {
                    let nan = module::Lanes::splat(<$real>::NAN);
                    module::AccelBatch {
                        xdd: [nan; 3],
                        omega_dot_body: [nan; 3],
                        omega_dot: [[nan; 3]; module::LINKS],
                        qdd: [[nan; 3]; module::LINKS],
                        tension: [nan; module::LINKS],
                    }
                }

                /// `path` on `(s, u)` into [`unwritten`], unpacked per lane; `None` when the CPU
                /// lacks `path` ([`super::unavailable`]).
                pub fn run(
                    path: BatchPath,
                    model: &module::BatchModel,
                    s: &module::StateBatch,
                    u: &module::InputBatch,
                ) -> Option<[module::Accel; module::LANES]> {
                    if super::unavailable(path).is_some() {
                        return None;
                    }
                    let mut out = unwritten();
                    match path {
                        BatchPath::Portable => model.forward_dynamics_batch(s, u, &mut out),
                        // SAFETY: `unavailable` found AVX2 and FMA on this CPU.
                        #[cfg(target_arch = "x86_64")]
                        BatchPath::Avx2 => unsafe {
                            model.forward_dynamics_batch_avx2(s, u, &mut out)
                        },
                        // SAFETY: `unavailable` found AVX-512F on this CPU.
                        #[cfg(target_arch = "x86_64")]
                        BatchPath::Avx512 => unsafe {
                            model.forward_dynamics_batch_avx512(s, u, &mut out)
                        },
                        #[cfg(not(target_arch = "x86_64"))]
                        _ => return None,
                    }
                    Some(out.to_accels())
                }

                /// The single-state forward dynamics, flattened to `f64`.
                pub(super) fn single(p: &Params, s: &State, u: &Input) -> Result<Vec<f64>, String> {
                    let (model, state, input) = $crate::generated_parts!($m, $real, p, s, u)?;
                    let a = model.forward_dynamics(&state, &input).to_array();
                    Ok(a.iter().map(|&x| f64::from(x)).collect())
                }

                /// `path` on `LANES` states with the parameters `p`, flattened per lane.
                pub(super) fn batch(
                    path: BatchPath,
                    p: &Params,
                    states: &[State],
                    inputs: &[Input],
                ) -> Result<Vec<Vec<f64>>, String> {
                    if states.len() != module::LANES || inputs.len() != module::LANES {
                        return Err(format!(
                            "{} states and {} inputs for {} lanes",
                            states.len(),
                            inputs.len(),
                            module::LANES
                        ));
                    }
                    let parts: Vec<(module::State, module::Input)> = states
                        .iter()
                        .zip(inputs)
                        .map(|(s, u)| {
                            $crate::generated_parts!($m, $real, p, s, u).map(|(_, s, u)| (s, u))
                        })
                        .collect::<Result<_, _>>()?;
                    let (model, _, _) = $crate::generated_parts!($m, $real, p, &states[0], &inputs[0])?;
                    let sb = module::StateBatch::from_states(&core::array::from_fn(|l| parts[l].0));
                    let ib = module::InputBatch::from_inputs(&core::array::from_fn(|l| parts[l].1));
                    let out = run(path, &model.batch(), &sb, &ib)
                        .ok_or_else(|| format!("{} cannot run on this CPU", path.function()))?;
                    Ok(out
                        .iter()
                        .map(|a| a.to_array().iter().map(|&x| f64::from(x)).collect())
                        .collect())
                }

                /// The subject of this module's batch rows.
                pub(super) const SUBJECT: super::GeneratedBatch = super::GeneratedBatch {
                    name: stringify!($m),
                    links: $n,
                    scalar: stringify!($real),
                    epsilon: <$real>::EPSILON as f64,
                    lanes: module::LANES,
                    single,
                    batch,
                };
            }
        )*

        /// Every committed module's batch subject.
        const MODULES: &[GeneratedBatch] = &[$($m::SUBJECT),*];
    };
}

for_each_module!(batch_modules);

type SingleFn = fn(&Params, &State, &Input) -> Result<Vec<f64>, String>;
type BatchFn = fn(BatchPath, &Params, &[State], &[Input]) -> Result<Vec<Vec<f64>>, String>;

/// The batch entry points of one committed module against its single-state forward dynamics.
#[derive(Clone, Copy)]
pub struct GeneratedBatch {
    name: &'static str,
    links: usize,
    scalar: &'static str,
    epsilon: f64,
    lanes: usize,
    single: SingleFn,
    batch: BatchFn,
}

impl GeneratedBatch {
    /// Every committed module.
    pub fn all() -> &'static [GeneratedBatch] {
        MODULES
    }

    /// The committed module with `links` links and scalar `scalar` (`"f64"`, `"f32"`).
    pub fn find(links: usize, scalar: &str) -> Option<GeneratedBatch> {
        MODULES
            .iter()
            .find(|m| m.links == links && m.scalar == scalar)
            .copied()
    }

    /// The module's name (`links5`, `links5_f32`).
    pub fn name(&self) -> &'static str {
        self.name
    }
}

impl BatchSubject for GeneratedBatch {
    fn links(&self) -> usize {
        self.links
    }
    fn scalar(&self) -> &'static str {
        self.scalar
    }
    fn epsilon(&self) -> f64 {
        self.epsilon
    }
    fn lanes(&self) -> usize {
        self.lanes
    }
    fn unavailable(&self, path: BatchPath) -> Option<&'static str> {
        unavailable(path)
    }
    fn single(&self, p: &Params, s: &State, u: &Input) -> Result<Vec<f64>, String> {
        (self.single)(p, s, u)
    }
    fn batch(
        &self,
        path: BatchPath,
        p: &Params,
        states: &[State],
        inputs: &[Input],
    ) -> Result<Vec<Vec<f64>>, String> {
        (self.batch)(path, p, states, inputs)
    }
}
