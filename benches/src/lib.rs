//! Benchmark workloads for the generated quadcable code, shared by the divan benchmarks
//! (`benches/dynamics.rs`) and the callgrind probe (`src/bin/quadcable-probe.rs`).
//!
//! Every workload cycles through a [`Ring`] of [`RING`] random on-manifold states, drawn once
//! with a fixed seed, so nothing state-dependent can be hoisted out of a timing loop. For each
//! module, [`cable!`] defines a `Workload` (the model of [`params`], the ring converted to the
//! module's types, also packed for the batch entry point), the controller's `GAINS` and `TARGET`,
//! and the plain central-difference Jacobian that a user without the generator would write
//! (`fd_jacobians`).

use nalgebra::{Matrix3, Vector3};
use proptest::strategy::{Strategy, ValueTree};
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use quadcable_verify::{strategies, Input, Params, State};

/// Operation counts and generation times written by `build.rs`.
pub mod stats {
    include!(concat!(env!("OUT_DIR"), "/stats.rs"));
}

/// Number of states in every ring (a power of two: the index wraps with a mask).
pub const RING: usize = 256;

/// Seed of the ring generator (mixed with `n`).
pub const SEED: u64 = 0x5eed_cab1e;

/// The payload path of the flat-map and tracking benchmarks: a Lissajous figure of 0.4 m by
/// 0.3 m by 0.1 m, as in the committed tracking scenario.
pub fn flat_trajectory() -> quadcable_verify::trajectory::Trajectory {
    quadcable_verify::trajectory::Trajectory::Lissajous {
        center: [0.0, 0.0, 0.0],
        amplitude: [0.4, 0.3, 0.1],
        frequency: [0.6, 0.9, 0.45],
        phase: [0.0, 0.5, 1.0],
    }
}

/// Payload jets (orders `0..=order`) and heading jets (orders `0..=2`) at one time.
pub type Jets = (Vec<[f64; 3]>, Vec<[f64; 3]>);

/// [`RING`] jets of [`flat_trajectory`], at times `20 k / RING` s, the heading turning at
/// 0.2 rad/s.
pub fn flat_jets(order: usize) -> Vec<Jets> {
    let path = flat_trajectory();
    let heading = quadcable_verify::trajectory::Heading::YawRate {
        initial: 0.0,
        rate: 0.2,
    };
    (0..RING)
        .map(|k| {
            let t = 20.0 * k as f64 / RING as f64;
            (path.derivatives(t, order), heading.derivatives(t, 2))
        })
        .collect()
}

/// The waypoint problem of the plan benchmarks: `count` waypoints of a closed tour of a 3 m
/// by 2 m ellipse, 0.3 m of height variation, at rest at both ends, smoothness `2n + 4`,
/// minimum snap, timed by `timing`.
pub fn plan_problem(
    n: usize,
    count: usize,
    timing: quadcable_plan::Timing,
) -> quadcable_plan::Problem {
    let waypoints = (0..count)
        .map(|k| {
            let a = 2.0 * std::f64::consts::PI * k as f64 / count as f64;
            quadcable_plan::Waypoint {
                position: [1.5 * a.cos(), a.sin(), -1.0 - 0.3 * (2.0 * a).sin()],
                ..quadcable_plan::Waypoint::default()
            }
        })
        .collect();
    quadcable_plan::Problem {
        waypoints,
        timing,
        smoothness: quadcable_verify::waypoints::default_smoothness(n),
        cost_derivative: quadcable_plan::DEFAULT_COST_DERIVATIVE,
    }
}

/// Central-difference step `cbrt(eps)` (about `6.06e-6`) used for every tangent and input
/// coordinate: the textbook choice that balances truncation and rounding error for unit scales.
pub const FD_STEP: f64 = 6.055_454_452_393_343e-6;

/// The parameters of every benchmark: the paper's example (`m = 0.5`, `J = diag(0.557e-2,
/// 0.557e-2, 1.05e-2)`, `m_i = 0.1`, `l_i = 0.1`) extended to `n` links.
pub fn params(n: usize) -> Params {
    quadcable_verify::linear::paper_params(n)
}

/// Random states and inputs for `n` links: `verify::strategies::state(n)` (uniform attitude
/// and link directions, `omega_i` perpendicular to `q_i`, `|omega_i|` up to 30 rad/s) and
/// `input_for(params(n))` (thrust up to twice the weight), drawn from a ChaCha runner seeded
/// with [`SEED`] and `n`.
#[derive(Clone, Debug)]
pub struct Ring {
    /// The parameters (see [`params`]).
    pub params: Params,
    /// [`RING`] on-manifold states.
    pub states: Vec<State>,
    /// [`RING`] inputs.
    pub inputs: Vec<Input>,
}

impl Ring {
    /// Draws the ring for `n` links (deterministic).
    pub fn new(n: usize) -> Ring {
        let mut bytes = [0u8; 32];
        bytes[..8].copy_from_slice(&SEED.to_le_bytes());
        bytes[8..16].copy_from_slice(&(n as u64).to_le_bytes());
        let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &bytes);
        let mut runner = TestRunner::new_with_rng(Config::default(), rng);
        let params = params(n);
        let strategy = (strategies::state(n), strategies::input_for(&params));
        let mut states = Vec::with_capacity(RING);
        let mut inputs = Vec::with_capacity(RING);
        while states.len() < RING {
            // The strategies never reject, so `new_tree` cannot fail; skip a draw if it does.
            if let Ok(tree) = strategy.new_tree(&mut runner) {
                let (s, u) = tree.current();
                states.push(s);
                inputs.push(u);
            }
        }
        Ring {
            params,
            states,
            inputs,
        }
    }
}

/// A cursor over a ring: `step()` returns `0, 1, ..., RING - 1, 0, ...` through
/// [`std::hint::black_box`], so the compiler cannot predict the state a loop iteration reads.
#[derive(Clone, Copy, Debug, Default)]
pub struct Cursor(usize);

impl Cursor {
    /// The next ring index.
    #[inline(always)]
    pub fn step(&mut self) -> usize {
        let i = std::hint::black_box(self.0);
        self.0 = (i + 1) & (RING - 1);
        i
    }
}

/// `[[f64; 3]; 3]` from a nalgebra matrix (rows).
pub fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|i| [m[(i, 0)], m[(i, 1)], m[(i, 2)]])
}

/// `[f64; 3]` from a nalgebra vector.
pub fn arr(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// `exp(hat(w))` by Rodrigues' formula (series below `|w| = 1e-4`).
pub fn exp_so3(w: [f64; 3]) -> [[f64; 3]; 3] {
    let t2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
    let (a, b) = if t2 < 1e-8 {
        (1.0 - t2 / 6.0, 0.5 - t2 / 24.0)
    } else {
        let t = t2.sqrt();
        (t.sin() / t, (1.0 - t.cos()) / t2)
    };
    let h = [[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]];
    let mut r = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            let hh: f64 = (0..3).map(|k| h[i][k] * h[k][j]).sum();
            r[i][j] = f64::from(u8::from(i == j)) + a * h[i][j] + b * hh;
        }
    }
    r
}

/// `a b` for 3x3 matrices.
pub fn mat_mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|i| [0, 1, 2].map(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}

/// `a v`.
pub fn mat_vec(a: &[[f64; 3]; 3], v: &[f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2])
}

/// The basis `(b1, b2)` of the plane perpendicular to a unit `q` used by the tangent coordinates
/// (`docs/generator.md`): the minimal rotation from `e3` for `q3 >= 0`, from `-e3` otherwise.
pub fn tangent_basis(q: &[f64; 3]) -> [[f64; 3]; 2] {
    let [q1, q2, q3] = *q;
    if q3 >= 0.0 {
        let c = 1.0 / (1.0 + q3);
        [
            [1.0 - q1 * q1 * c, -q1 * q2 * c, -q1],
            [-q1 * q2 * c, 1.0 - q2 * q2 * c, -q2],
        ]
    } else {
        let c = 1.0 / (1.0 - q3);
        [
            [1.0 - q1 * q1 * c, -q1 * q2 * c, q1],
            [q1 * q2 * c, q2 * q2 * c - 1.0, -q2],
        ]
    }
}

/// Defines `pub mod $name` with the benchmark workload of one generated module (given by its path
/// tokens). `full` modules get every function (forward dynamics, Jacobians, linearization,
/// controller, finite-difference Jacobians); `jacobians` modules forward dynamics, Jacobians and
/// the finite-difference Jacobians; `dynamics` modules only the forward dynamics (the large-`n`
/// modules of `build.rs` are generated with these functions only).
#[macro_export]
macro_rules! cable {
    (@common $($path:tt)+) => {
        /// The generated module.
        pub use $($path)+ as g;

        /// Number of links of this module.
        pub const LINKS: usize = g::LINKS;

        /// The model, the ring in this module's types, controller gains and target.
        pub struct Workload {
            /// The model of [`params`]($crate::params).
            pub model: g::Model,
            /// Its batch form (`Model::batch`).
            pub batch: g::BatchModel,
            /// The ring's states.
            pub states: Vec<g::State>,
            /// The ring's inputs.
            pub inputs: Vec<g::Input>,
            /// The ring's states packed `g::LANES` at a time (`RING / LANES` batches).
            pub state_batches: Vec<g::StateBatch>,
            /// The ring's inputs packed `g::LANES` at a time.
            pub input_batches: Vec<g::InputBatch>,
        }

        impl Workload {
            /// Builds the workload from `Ring::new(LINKS)`.
            pub fn new() -> Workload {
                let ring = $crate::Ring::new(g::LINKS);
                let p = &ring.params;
                let params = g::Params {
                    m: p.m,
                    j: $crate::rows(&p.j),
                    g: p.g,
                    mi: ::core::array::from_fn(|i| p.mi[i]),
                    li: ::core::array::from_fn(|i| p.li[i]),
                };
                let model = match g::Model::new(&params) {
                    Ok(m) => m,
                    Err(e) => panic!("the benchmark parameters are valid: {e:?}"),
                };
                let states: Vec<g::State> = ring.states.iter().map(state).collect();
                let inputs: Vec<g::Input> = ring.inputs.iter().map(input).collect();
                let state_batches = states
                    .chunks_exact(g::LANES)
                    .map(|c| g::StateBatch::from_states(&::core::array::from_fn(|l| c[l])))
                    .collect();
                let input_batches = inputs
                    .chunks_exact(g::LANES)
                    .map(|c| g::InputBatch::from_inputs(&::core::array::from_fn(|l| c[l])))
                    .collect();
                Workload {
                    batch: model.batch(),
                    model,
                    states,
                    inputs,
                    state_batches,
                    input_batches,
                }
            }

            /// Forward dynamics at ring entry `i`.
            #[inline(always)]
            pub fn forward_dynamics(&self, i: usize) -> g::Accel {
                self.model.forward_dynamics(&self.states[i], &self.inputs[i])
            }

            /// The packed ring states `LANES j .. LANES (j + 1)` and their inputs, for
            /// `j = i % (RING / LANES)`.
            #[inline(always)]
            fn batch_at(&self, i: usize) -> (&g::StateBatch, &g::InputBatch) {
                let j = i % ($crate::RING / g::LANES);
                (&self.state_batches[j], &self.input_batches[j])
            }

            /// Batch forward dynamics of the batch `batch_at(i)`.
            #[inline(always)]
            pub fn forward_dynamics_batch(&self, i: usize, out: &mut g::AccelBatch) {
                let (s, u) = self.batch_at(i);
                self.batch.forward_dynamics_batch(s, u, out)
            }

            /// [`Workload::forward_dynamics_batch`] through the AVX2 entry point, dispatched
            /// at run time as a caller would (returns `false`, writing nothing, without AVX2
            /// and FMA).
            #[cfg(target_arch = "x86_64")]
            #[inline(always)]
            pub fn forward_dynamics_batch_avx2(&self, i: usize, out: &mut g::AccelBatch) -> bool {
                if !(std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")) {
                    return false;
                }
                let (s, u) = self.batch_at(i);
                // SAFETY: the CPU has AVX2 and FMA (checked just above).
                unsafe { self.batch.forward_dynamics_batch_avx2(s, u, out) };
                true
            }

            /// [`Workload::forward_dynamics_batch`] through the AVX-512 entry point, dispatched
            /// at run time (returns `false`, writing nothing, without AVX-512F).
            #[cfg(target_arch = "x86_64")]
            #[inline(always)]
            pub fn forward_dynamics_batch_avx512(&self, i: usize, out: &mut g::AccelBatch) -> bool {
                if !std::is_x86_feature_detected!("avx512f") {
                    return false;
                }
                let (s, u) = self.batch_at(i);
                // SAFETY: the CPU has AVX-512F (checked just above).
                unsafe { self.batch.forward_dynamics_batch_avx512(s, u, out) };
                true
            }
        }

        impl Default for Workload {
            fn default() -> Workload {
                Workload::new()
            }
        }

        /// The reference state in this module's types.
        pub fn state(s: &$crate::__State) -> g::State {
            g::State {
                x: $crate::arr(&s.x),
                v: $crate::arr(&s.v),
                r: $crate::rows(&s.r),
                omega_body: $crate::arr(&s.omega_body),
                q: ::core::array::from_fn(|i| $crate::arr(&s.q[i])),
                omega: ::core::array::from_fn(|i| $crate::arr(&s.omega[i])),
            }
        }

        /// The reference input in this module's types.
        pub fn input(u: &$crate::__Input) -> g::Input {
            g::Input {
                f: u.f,
                moment: $crate::arr(&u.m),
            }
        }
    };
    (@jacobians) => {
        /// Writes the plain central-difference Jacobian of the generated forward dynamics into
        /// `out`: for each of the `12 + 4n` state tangent coordinates (through the chart of
        /// `docs/generator.md`: `R exp(hat(eta))`, `exp(hat(xi)) q_i`, ...) and the 4 input
        /// coordinates, `(F(+h) - F(-h)) / 2h` with `h = FD_STEP`: `2 (16 + 4n)` evaluations.
        pub fn fd_jacobians(model: &g::Model, s: &g::State, u: &g::Input, out: &mut g::Jacobians) {
            let h = $crate::FD_STEP;
            let basis: [[[f64; 3]; 2]; g::LINKS] =
                ::core::array::from_fn(|i| $crate::tangent_basis(&s.q[i]));
            for k in 0..g::STATE_DIM {
                let plus = model.forward_dynamics(&perturb(s, &basis, k, h), u).to_array();
                let minus = model.forward_dynamics(&perturb(s, &basis, k, -h), u).to_array();
                for (row, (a, b)) in out.state.iter_mut().zip(plus.iter().zip(minus.iter())) {
                    row[k] = (a - b) / (2.0 * h);
                }
            }
            for k in 0..g::INPUT_DIM {
                let mut up = *u;
                let mut um = *u;
                if k == 0 {
                    up.f += h;
                    um.f -= h;
                } else {
                    up.moment[k - 1] += h;
                    um.moment[k - 1] -= h;
                }
                let plus = model.forward_dynamics(s, &up).to_array();
                let minus = model.forward_dynamics(s, &um).to_array();
                for (row, (a, b)) in out.input.iter_mut().zip(plus.iter().zip(minus.iter())) {
                    row[k] = (a - b) / (2.0 * h);
                }
            }
        }

        /// The state moved by `h` along tangent coordinate `k`.
        fn perturb(
            s: &g::State,
            basis: &[[[f64; 3]; 2]; g::LINKS],
            k: usize,
            h: f64,
        ) -> g::State {
            let n = g::LINKS;
            let mut t = *s;
            match k {
                0..=2 => t.x[k] += h,
                3..=5 => t.v[k - 3] += h,
                6..=8 => {
                    let mut w = [0.0; 3];
                    w[k - 6] = h;
                    t.r = $crate::mat_mul(&s.r, &$crate::exp_so3(w));
                }
                9..=11 => t.omega_body[k - 9] += h,
                _ if k < 12 + 2 * n => {
                    let (i, c) = ((k - 12) / 2, (k - 12) % 2);
                    let b = basis[i][c];
                    let rot = $crate::exp_so3([h * b[0], h * b[1], h * b[2]]);
                    t.q[i] = $crate::mat_vec(&rot, &s.q[i]);
                    t.omega[i] = $crate::mat_vec(&rot, &s.omega[i]);
                }
                _ => {
                    let (i, c) = ((k - 12 - 2 * n) / 2, (k - 12 - 2 * n) % 2);
                    let b = basis[i][c];
                    for j in 0..3 {
                        t.omega[i][j] += h * b[j];
                    }
                }
            }
            t
        }
    };
    (@full) => {
        /// Gains of every controller benchmark: the paper's `k_x = 12.8`, `k_v = 4.22`,
        /// `k_R/eps^2 = 0.65`, `k_Omega/eps = 0.11`; `k_q_i = 1`, `k_omega_i = 0.1`.
        pub const GAINS: g::Gains = g::Gains {
            k_x: 12.8,
            k_v: 4.22,
            k_q: [1.0; g::LINKS],
            k_omega: [0.1; g::LINKS],
            k_r: 0.65,
            k_omega_body: 0.11,
        };

        /// Target of every controller benchmark: hover at the origin heading along `e1`.
        pub const TARGET: g::Target = g::Target {
            x_d: [0.0; 3],
            b1d: [1.0, 0.0, 0.0],
        };

        /// The flat map's inputs along [`$crate::flat_trajectory`] at [`RING`]($crate::RING)
        /// times spread over 20 s, heading turning at 0.2 rad/s.
        pub fn flat_inputs() -> Vec<g::FlatInput> {
            $crate::flat_jets(g::FLAT_ORDER)
                .into_iter()
                .map(|(payload, b1d)| g::FlatInput {
                    payload: ::core::array::from_fn(|k| payload[k]),
                    b1d: ::core::array::from_fn(|k| b1d[k]),
                })
                .collect()
        }

        /// The tracking controller's references: the flat map at [`flat_inputs`].
        pub fn references(model: &g::Model) -> Vec<g::Reference> {
            flat_inputs()
                .iter()
                .map(|jets| match model.flat_map(jets) {
                    Ok(flat) => flat.reference,
                    Err(e) => panic!("the benchmark trajectory has a flat state: {e:?}"),
                })
                .collect()
        }
    };
    (full $(#[$doc:meta])* $name:ident => $($path:tt)+) => {
        $(#[$doc])*
        pub mod $name {
            $crate::cable!(@common $($path)+);
            $crate::cable!(@jacobians);
            $crate::cable!(@full);
        }
    };
    (jacobians $(#[$doc:meta])* $name:ident => $($path:tt)+) => {
        $(#[$doc])*
        pub mod $name {
            $crate::cable!(@common $($path)+);
            $crate::cable!(@jacobians);
        }
    };
    (dynamics $(#[$doc:meta])* $name:ident => $($path:tt)+) => {
        $(#[$doc])*
        pub mod $name {
            $crate::cable!(@common $($path)+);
        }
    };
}

#[doc(hidden)]
pub use quadcable_verify::{Input as __Input, State as __State};

cable!(full
    /// The committed 1-link module.
    links1 => quadcable_generated::links1);
cable!(full
    /// The committed 2-link module.
    links2 => quadcable_generated::links2);
cable!(full
    /// The committed 3-link module.
    links3 => quadcable_generated::links3);
cable!(full
    /// The committed 5-link module.
    links5 => quadcable_generated::links5);
cable!(full
    /// The committed 8-link module.
    links8 => quadcable_generated::links8);

/// The 5-link module with the benchmark parameters baked in (generated by `build.rs`), behind
/// the run-time-parameter `Model::new(&Params)` of the other modules so that [`cable!`] serves
/// it; `new` refuses parameters other than the baked ones.
pub mod baked {
    /// 5 links, parameters of [`params`](crate::params) folded into the code.
    pub mod baked5 {
        // Some items are re-exported below; their docs link to the wrapped module's others.
        #[allow(dead_code, missing_docs, clippy::all, rustdoc::private_intra_doc_links)]
        mod inner {
            include!(concat!(env!("OUT_DIR"), "/baked5.rs"));
        }
        pub use inner::{
            Accel, AccelBatch, BatchModel, Input, InputBatch, Jacobians, Lanes, Real, State,
            StateBatch, ACCEL_DIM, INPUT_DIM, LANES, LINKS, STATE_DIM,
        };

        /// The run-time parameters the other modules take; here only checked against the
        /// baked ones.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Params {
            /// Quadrotor mass.
            pub m: Real,
            /// Inertia rows.
            pub j: [[Real; 3]; 3],
            /// Gravity.
            pub g: Real,
            /// Link masses.
            pub mi: [Real; LINKS],
            /// Link lengths.
            pub li: [Real; LINKS],
        }

        /// The baked model.
        pub struct Model(inner::Model);

        impl Model {
            /// The baked model, if `p` are the parameters it was baked with.
            pub fn new(p: &Params) -> Result<Model, &'static str> {
                let (m, j, g, mi, li) = crate::stats::BAKED5;
                let baked = Params {
                    m,
                    j,
                    g,
                    mi: [mi; LINKS],
                    li: [li; LINKS],
                };
                if *p == baked {
                    Ok(Model(inner::Model::new()))
                } else {
                    Err("not the parameters baked into benches/build.rs")
                }
            }
            /// The generated forward dynamics.
            #[inline(always)]
            pub fn forward_dynamics(&self, s: &State, u: &Input) -> Accel {
                self.0.forward_dynamics(s, u)
            }
            /// The generated batch form of the model.
            pub fn batch(&self) -> BatchModel {
                self.0.batch()
            }
            /// The generated Jacobians.
            #[inline(always)]
            pub fn jacobians(&self, s: &State, u: &Input, out: &mut Jacobians) {
                self.0.jacobians(s, u, out)
            }
            /// The generated Jacobians, structural nonzeros only.
            #[inline(always)]
            pub fn jacobians_nonzeros(&self, s: &State, u: &Input, out: &mut Jacobians) {
                self.0.jacobians_nonzeros(s, u, out)
            }
        }
    }
}

cable!(jacobians
    /// The 5-link module with baked parameters.
    baked5 => crate::baked::baked5);

/// The 8-link module with its Jacobians, linearization, flat map, step and step Jacobian rolled
/// (generated by `build.rs`): their form in the modules above 20, 18, 22 and 33 links, measured
/// against the committed unrolled `links8`.
pub mod rolled {
    /// 8 links, forward dynamics, rolled Jacobians, linearization, flat map, step and step
    /// Jacobian.
    #[allow(dead_code, missing_docs, clippy::all)]
    pub mod rolled8 {
        include!(concat!(env!("OUT_DIR"), "/rolled8.rs"));
    }
}

cable!(dynamics
    /// The 8-link module with its Jacobians, linearization, flat map and step rolled.
    rolled8 => crate::rolled::rolled8);

/// Modules generated by `build.rs` (feature `large-n`) with only the functions the benchmarks
/// call.
#[cfg(feature = "large-n")]
pub mod generated {
    /// 16 links, forward dynamics.
    #[allow(dead_code, missing_docs)]
    pub mod links16 {
        include!(concat!(env!("OUT_DIR"), "/links16.rs"));
    }
    /// 20 links, forward dynamics and Jacobians.
    #[allow(dead_code, missing_docs)]
    pub mod links20 {
        include!(concat!(env!("OUT_DIR"), "/links20.rs"));
    }
    /// 32 links, forward dynamics.
    #[allow(dead_code, missing_docs)]
    pub mod links32 {
        include!(concat!(env!("OUT_DIR"), "/links32.rs"));
    }
    /// 50 links, forward dynamics.
    #[allow(dead_code, missing_docs)]
    pub mod links50 {
        include!(concat!(env!("OUT_DIR"), "/links50.rs"));
    }
    /// 64 links, forward dynamics.
    #[allow(dead_code, missing_docs)]
    pub mod links64 {
        include!(concat!(env!("OUT_DIR"), "/links64.rs"));
    }
}

#[cfg(feature = "large-n")]
cable!(dynamics
    /// 16 links (generated by build.rs).
    links16 => crate::generated::links16);
#[cfg(feature = "large-n")]
cable!(jacobians
    /// 20 links (generated by build.rs, with Jacobians).
    links20 => crate::generated::links20);
#[cfg(feature = "large-n")]
cable!(dynamics
    /// 32 links (generated by build.rs).
    links32 => crate::generated::links32);
#[cfg(feature = "large-n")]
cable!(dynamics
    /// 50 links (generated by build.rs).
    links50 => crate::generated::links50);
#[cfg(feature = "large-n")]
cable!(dynamics
    /// 64 links (generated by build.rs).
    links64 => crate::generated::links64);
