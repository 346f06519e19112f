//! Timing benchmarks (divan) of the generated code, the reference model and the generator.
//!
//! Every timed closure reads the next entry of a ring of 256 random on-manifold states
//! (`quadcable_bench::Ring`) through a black-boxed index, so no state-dependent work can be
//! hoisted out of the loop. Run with `cargo bench -p quadcable-bench --features large-n` (adds
//! n = 16, 32, 50, 64) or through `cargo xtask bench`, which also counts instructions.

use divan::{black_box, Bencher};
use quadcable_bench as qb;

fn main() {
    divan::main();
}

/// Link counts of the committed modules (every function).
const COMMITTED: &[usize] = &[1, 2, 3, 5, 8];

/// Link counts with forward dynamics.
#[cfg(feature = "large-n")]
const DYNAMICS: &[usize] = &[1, 2, 3, 5, 8, 16, 20, 32, 50, 64];
#[cfg(not(feature = "large-n"))]
const DYNAMICS: &[usize] = COMMITTED;

/// Link counts with generated and finite-difference Jacobians.
#[cfg(feature = "large-n")]
const JACOBIANS: &[usize] = &[1, 2, 3, 5, 8, 20];
#[cfg(not(feature = "large-n"))]
const JACOBIANS: &[usize] = COMMITTED;

/// Link counts of the reference dense solve.
const REFERENCE: &[usize] = &[1, 2, 3, 5, 8, 16, 32, 50];

/// Calls `$body!(module, bencher)` for the module with `n` links among `[$module, ...]`.
macro_rules! on {
    ($n:expr, $b:expr, $body:ident, [$($m:ident),+ $(,)?]) => {
        match $n {
            $(n if n == qb::$m::LINKS => $body!($m, $b),)+
            n => panic!("no module with {n} links in this benchmark"),
        }
    };
}

/// `on!` over every module that has forward dynamics.
macro_rules! on_dynamics {
    ($n:expr, $b:expr, $body:ident) => {{
        #[cfg(feature = "large-n")]
        on!(
            $n,
            $b,
            $body,
            [links1, links2, links3, links5, links8, links16, links20, links32, links50, links64]
        );
        #[cfg(not(feature = "large-n"))]
        on!($n, $b, $body, [links1, links2, links3, links5, links8]);
    }};
}

/// `on!` over every module that has Jacobians.
macro_rules! on_jacobians {
    ($n:expr, $b:expr, $body:ident) => {{
        #[cfg(feature = "large-n")]
        on!(
            $n,
            $b,
            $body,
            [links1, links2, links3, links5, links8, links20]
        );
        #[cfg(not(feature = "large-n"))]
        on!($n, $b, $body, [links1, links2, links3, links5, links8]);
    }};
}

macro_rules! forward_dynamics_body {
    ($m:ident, $b:expr) => {{
        let w = qb::$m::Workload::new();
        let mut c = qb::Cursor::default();
        $b.bench_local(move || black_box(&w.forward_dynamics(c.step())).xdd[0]);
    }};
}

/// Times `$call`, which writes into `$out`, a buffer of type `$ty` that lives across calls as a
/// caller would keep it; `$lanes` states per call.
macro_rules! buffer_body {
    ($m:ident, $b:expr, $ty:ident, $lanes:expr, |$w:ident, $i:ident, $out:ident| $call:expr) => {{
        let $w = qb::$m::Workload::new();
        let mut c = qb::Cursor::default();
        let mut $out = Box::new(qb::$m::g::$ty::ZERO);
        $b.counter(divan::counter::ItemsCount::new($lanes))
            .bench_local(move || {
                let $i = c.step();
                $call;
                black_box(&mut *$out);
            });
    }};
}

macro_rules! forward_dynamics_batch_body {
    ($m:ident, $b:expr) => {
        buffer_body!($m, $b, AccelBatch, qb::$m::g::LANES, |w, i, out| {
            w.forward_dynamics_batch(i, &mut out)
        })
    };
}

macro_rules! forward_dynamics_batch_avx2_body {
    ($m:ident, $b:expr) => {
        buffer_body!($m, $b, AccelBatch, qb::$m::g::LANES, |w, i, out| {
            w.forward_dynamics_batch_avx2(i, &mut out)
        })
    };
}

macro_rules! forward_dynamics_batch_avx512_body {
    ($m:ident, $b:expr) => {
        buffer_body!($m, $b, AccelBatch, qb::$m::g::LANES, |w, i, out| {
            w.forward_dynamics_batch_avx512(i, &mut out)
        })
    };
}

/// The structural nonzeros into a reused buffer: the same work as the peers' sparse outputs.
macro_rules! jacobians_body {
    ($m:ident, $b:expr) => {
        buffer_body!($m, $b, Jacobians, 1usize, |w, i, out| {
            w.model
                .jacobians_nonzeros(&w.states[i], &w.inputs[i], &mut out)
        })
    };
}

/// Every entry overwritten (`Model::jacobians`).
macro_rules! jacobians_full_body {
    ($m:ident, $b:expr) => {
        buffer_body!($m, $b, Jacobians, 1usize, |w, i, out| {
            w.model.jacobians(&w.states[i], &w.inputs[i], &mut out)
        })
    };
}

macro_rules! fd_jacobians_body {
    ($m:ident, $b:expr) => {
        buffer_body!($m, $b, Jacobians, 1usize, |w, i, out| {
            qb::$m::fd_jacobians(&w.model, &w.states[i], &w.inputs[i], &mut out)
        })
    };
}

macro_rules! linearize_body {
    ($m:ident, $b:expr) => {
        buffer_body!($m, $b, Linearization, 1usize, |w, i, out| {
            w.model.linearize(&w.states[i], &w.inputs[i], &mut out)
        })
    };
}

macro_rules! control_body {
    ($m:ident, $b:expr) => {{
        let w = qb::$m::Workload::new();
        let mut c = qb::Cursor::default();
        $b.bench_local(move || {
            let i = c.step();
            black_box(
                &w.model
                    .control(&qb::$m::GAINS, &qb::$m::TARGET, &w.states[i]),
            )
            .f
        });
    }};
}

/// Generated forward dynamics (tension formulation, unrolled Thomas sweep).
#[divan::bench(args = DYNAMICS, min_time = 2, sample_size = 64)]
fn forward_dynamics(b: Bencher, n: usize) {
    on_dynamics!(n, b, forward_dynamics_body);
}

/// Generated batch forward dynamics: `LANES` pre-packed states per call (time per call).
#[divan::bench(args = DYNAMICS, min_time = 2, sample_size = 64)]
fn forward_dynamics_batch(b: Bencher, n: usize) {
    on_dynamics!(n, b, forward_dynamics_batch_body);
}

/// The batch entry point compiled for AVX2, dispatched at run time (time per call; returns
/// `false` at once on a CPU without AVX2).
#[cfg(target_arch = "x86_64")]
#[divan::bench(args = DYNAMICS, min_time = 2, sample_size = 64)]
fn forward_dynamics_batch_avx2(b: Bencher, n: usize) {
    on_dynamics!(n, b, forward_dynamics_batch_avx2_body);
}

/// The batch entry point compiled for AVX-512F, dispatched at run time (time per call; returns
/// `false` at once on a CPU without AVX-512F).
#[cfg(target_arch = "x86_64")]
#[divan::bench(args = DYNAMICS, min_time = 2, sample_size = 64)]
fn forward_dynamics_batch_avx512(b: Bencher, n: usize) {
    on_dynamics!(n, b, forward_dynamics_batch_avx512_body);
}

/// Generated Jacobians of the accelerations and tensions w.r.t. state tangent and input: the
/// structural nonzeros (`Model::jacobians_nonzeros`) into a reused buffer, as the peers write.
#[divan::bench(args = JACOBIANS, min_time = 1, sample_size = 16)]
fn jacobians(b: Bencher, n: usize) {
    on_jacobians!(n, b, jacobians_body);
}

/// The generated Jacobians with every entry of the output written (zeros included).
#[divan::bench(args = JACOBIANS, min_time = 1, sample_size = 16)]
fn jacobians_full(b: Bencher, n: usize) {
    on_jacobians!(n, b, jacobians_full_body);
}

/// Forward dynamics of the 5-link module with the parameters baked in (as the peers measure).
#[divan::bench(args = [5], min_time = 2, sample_size = 64)]
fn forward_dynamics_baked(b: Bencher, _n: usize) {
    forward_dynamics_body!(baked5, b);
}

/// The AVX2 batch of the baked 5-link module (time per call of `LANES` states).
#[cfg(target_arch = "x86_64")]
#[divan::bench(args = [5], min_time = 2, sample_size = 64)]
fn forward_dynamics_batch_avx2_baked(b: Bencher, _n: usize) {
    forward_dynamics_batch_avx2_body!(baked5, b);
}

/// Jacobians of the baked 5-link module.
#[divan::bench(args = [5], min_time = 1, sample_size = 16)]
fn jacobians_baked(b: Bencher, _n: usize) {
    jacobians_body!(baked5, b);
}

/// Central differences of the generated forward dynamics through the tangent chart.
#[divan::bench(args = JACOBIANS, min_time = 1, sample_size = 4)]
fn fd_jacobians(b: Bencher, n: usize) {
    on_jacobians!(n, b, fd_jacobians_body);
}

/// Generated linearization `A`, `B` of the error dynamics.
#[divan::bench(args = COMMITTED, min_time = 1, sample_size = 16)]
fn linearize(b: Bencher, n: usize) {
    on!(
        n,
        b,
        linearize_body,
        [links1, links2, links3, links5, links8]
    );
}

/// Generated geometric controller (with the exact feed-forward terms).
#[divan::bench(args = COMMITTED, min_time = 1, sample_size = 32)]
fn control(b: Bencher, n: usize) {
    on!(n, b, control_body, [links1, links2, links3, links5, links8]);
}

macro_rules! flat_map_body {
    ($m:ident, $b:expr) => {{
        let w = qb::$m::Workload::new();
        let jets = qb::$m::flat_inputs();
        let mut c = qb::Cursor::default();
        $b.bench_local(move || {
            let i = c.step();
            black_box(w.model.flat_map(&jets[i])).is_ok()
        });
    }};
}

macro_rules! track_body {
    ($m:ident, $b:expr) => {{
        let w = qb::$m::Workload::new();
        let refs = qb::$m::references(&w.model);
        let mut c = qb::Cursor::default();
        $b.bench_local(move || {
            let i = c.step();
            black_box(&w.model.track(&qb::$m::GAINS, &refs[i], &w.states[i])).f
        });
    }};
}

/// Generated flat map: state, inputs, tensions and the tracking reference from the payload's
/// jets (orders `0..2n+4`) along a Lissajous path.
#[divan::bench(args = COMMITTED, min_time = 1, sample_size = 32)]
fn flat_map(b: Bencher, n: usize) {
    on!(
        n,
        b,
        flat_map_body,
        [links1, links2, links3, links5, links8]
    );
}

/// Generated tracking controller (the paper's law about the flat map's reference, exact
/// `Omega_c`, `Omega_c_dot`), at the ring's states.
#[divan::bench(args = COMMITTED, min_time = 1, sample_size = 32)]
fn track(b: Bencher, n: usize) {
    on!(n, b, track_body, [links1, links2, links3, links5, links8]);
}

/// The step of the `step` benchmarks (s), inside its declared domain `[1e-3, 2e-2]`.
const STEP_DT: f64 = 0.01;

macro_rules! payload_state_body {
    ($m:ident, $b:expr) => {{
        let w = qb::$m::Workload::new();
        let mut c = qb::Cursor::default();
        $b.bench_local(move || {
            let i = c.step();
            black_box(&w.model.payload_state(&w.states[i], &w.inputs[i])).a[0]
        });
    }};
}

macro_rules! payload_state_jacobian_body {
    ($m:ident, $b:expr) => {
        buffer_body!($m, $b, PayloadStateJacobian, 1usize, |w, i, out| {
            w.model
                .payload_state_jacobian(&w.states[i], &w.inputs[i], &mut out)
        })
    };
}

macro_rules! step_body {
    ($m:ident, $b:expr) => {{
        let w = qb::$m::Workload::new();
        let mut c = qb::Cursor::default();
        $b.bench_local(move || {
            let i = c.step();
            black_box(&w.model.step(&w.states[i], &w.inputs[i], STEP_DT))
                .state
                .x[0]
        });
    }};
}

macro_rules! step_jacobian_body {
    ($m:ident, $b:expr) => {
        buffer_body!($m, $b, StepJacobian, 1usize, |w, i, out| {
            w.model
                .step_jacobian(&w.states[i], &w.inputs[i], STEP_DT, &mut out)
        })
    };
}

/// Generated payload position, velocity and acceleration (a forward-dynamics solve inside).
#[divan::bench(args = COMMITTED, min_time = 1, sample_size = 32)]
fn payload_state(b: Bencher, n: usize) {
    on!(
        n,
        b,
        payload_state_body,
        [links1, links2, links3, links5, links8]
    );
}

/// Its tangent Jacobian (directional form: one derivative per column).
#[divan::bench(args = COMMITTED, min_time = 1, sample_size = 8)]
fn payload_state_jacobian(b: Bencher, n: usize) {
    on!(
        n,
        b,
        payload_state_jacobian_body,
        [links1, links2, links3, links5, links8]
    );
}

/// Generated RKMK4 step of `STEP_DT` under a held input (four forward-dynamics solves).
#[divan::bench(args = COMMITTED, min_time = 1, sample_size = 16)]
fn step(b: Bencher, n: usize) {
    on!(n, b, step_body, [links1, links2, links3, links5, links8]);
}

/// Its state-transition matrix (directional form).
#[divan::bench(args = COMMITTED, min_time = 1, sample_size = 2)]
fn step_jacobian(b: Bencher, n: usize) {
    on!(
        n,
        b,
        step_jacobian_body,
        [links1, links2, links3, links5, links8]
    );
}

/// The reference: the paper's dense eq. (ELwm) solved with faer, double-double refined
/// (`quadcable_verify::dense::forward_dynamics`).
#[divan::bench(args = REFERENCE, min_time = 1, sample_size = 1)]
fn reference_dense(b: Bencher, n: usize) {
    let ring = qb::Ring::new(n);
    let mut c = qb::Cursor::default();
    b.bench_local(move || {
        let i = c.step();
        quadcable_verify::dense::forward_dynamics(&ring.params, &ring.states[i], &ring.inputs[i])
    });
}

/// The generator: trace and emit the whole module (`quadcable_codegen::generate`).
#[divan::bench(args = [5, 50], sample_count = 3, sample_size = 1)]
fn generate(b: Bencher, n: usize) {
    let opts = quadcable_codegen::Options::new(n);
    b.bench_local(|| quadcable_codegen::generate(&opts).map(|m| m.source.len()));
}
