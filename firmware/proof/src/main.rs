//! Link-time proof that no panic path survives in a release build of the generated code.
//!
//! This `no_std`, `no_main` binary calls every public function of `quadcable-generated` (every
//! module, `f64` and `f32`, the slice entry points) and every C ABI wrapper, on inputs read through
//! volatile loads so that the optimizer cannot see through them: every declared function through
//! the tables the generator emits from the declarations (a module's `FUNCTIONS` and
//! `C_FUNCTIONS`, the slice API's `FUNCTIONS`), so a new function needs no edit here, and by
//! name the module items that are not a function's and the behaviours that need their own
//! inputs (batches, null pointers, refused parameters, a degenerate flat map), and the rolled
//! forms of the modules above 18 links in a 3-link module of their own. Its panic handler
//! calls a function that is declared but defined nowhere: if any panic path (a bounds check, an
//! `unwrap`, an overflow check, ...) is still reachable after optimization, the link fails naming
//! `quadcable_no_panic_proof_failed_a_panic_path_survived`. `cargo xtask firmware --host-proof`
//! builds and runs it on the host; `cargo xtask firmware` links it for the Cortex-M target.
//!
//! Run on the host, it also checks that every output is finite, that the C ABI returns the same
//! bits as the Rust API, and that null pointers and invalid parameters give their status codes.
#![no_std]
#![no_main]

use core::ffi::c_int;

use quadcable_capi as capi;
use quadcable_generated as generated;

/// The public functions of the generated crate that are not a declared function's (a method, its
/// slice entry point or a length function of its slices, which the loops over the `FUNCTIONS`
/// tables call, [`prove_tables`] and [`prove_slices`]) and that this proof calls by name;
/// `cargo xtask firmware` fails when generated/src has a `pub fn` that is neither (it derives the
/// declared ones from the generator's declarations).
const COVERED: &[&str] = &[
    "new",
    "to_array",
    "splat",
    "from_states",
    "from_inputs",
    "batch",
    "half",
    "set_half",
    "to_accels",
    "to_states",
    "to_inputs",
    "from_accels",
    "flat_order",
    "tangent_len",
];

/// A flat input of a function by its name (the layouts of the `FUNCTIONS` tables) for `n` links:
/// the proof's parameters, state and input, and for the others values in their domains (gains,
/// a set point, an accelerating payload with a turning heading, a hover reference, a step).
fn fill<R: From<f32> + Copy>(name: &str, out: &mut [R], n: usize) {
    match name {
        "params" => slice_params(out, n, M),
        "state" => slice_state(out, n),
        "input" => slice_input(out, n),
        _ => {
            let hover = ((M + MI * n as f64) * G) as f32;
            for (i, slot) in out.iter_mut().enumerate() {
                *slot = R::from(match name {
                    "gains" => {
                        if i < 2 {
                            4.0
                        } else {
                            1.0
                        }
                    }
                    "target" => [0.0, 0.0, 0.0, 1.0, 0.0, 0.0]
                        .get(i)
                        .copied()
                        .unwrap_or(0.0),
                    "payload" => match i {
                        2 => -1.0,
                        6 => 0.5,
                        10 => 0.25,
                        _ => 0.0,
                    },
                    "b1d" => [1.0, 0.0, 0.0, 0.0, 0.25, 0.0, -0.0625, 0.0, 0.0]
                        .get(i)
                        .copied()
                        .unwrap_or(0.0),
                    // q_i = e3, A = -weight e3, b1d = e1, every derivative zero.
                    "reference" => {
                        let links = 12 + 12 * n;
                        if i >= 12 && i < links && (i - 12) % 12 == 2 {
                            1.0
                        } else if i == links + 2 {
                            -hover
                        } else if i == links + 9 {
                            1.0
                        } else {
                            0.0
                        }
                    }
                    _ => 0.005,
                });
            }
        }
    }
}

/// Largest flat array of any function of a committed module (8 links: the Jacobians' 2728).
const CAP: usize = 4096;

/// Every function of module `$m` through its `FUNCTIONS` table (the Rust API) and its C ABI
/// (`C_FUNCTIONS` of `$capi`) on the same inputs: finite outputs, the same bits, `true` when
/// every check of the run passed.
macro_rules! prove_tables {
    ($m:ident, $capi:ident) => {{
        use capi::$capi as c;
        use capi::$m as m;
        let mut ok = true;
        let mut inputs = [[0.0 as m::Real; CAP]; 6];
        let mut rust = [[0.0 as m::Real; CAP]; 3];
        let mut cabi = [[0.0 as m::Real; CAP]; 3];
        for f in m::FUNCTIONS {
            ok &= f.inputs.len() <= inputs.len() && f.outputs.len() <= rust.len();
            for (buf, &(name, len)) in inputs.iter_mut().zip(f.inputs) {
                match buf.get_mut(..len) {
                    Some(slot) => fill(name, slot, m::LINKS),
                    None => ok = false,
                }
            }
            let mut ins: [&[m::Real]; 6] = Default::default();
            for ((slot, buf), &(_, len)) in ins.iter_mut().zip(inputs.iter()).zip(f.inputs) {
                *slot = buf.get(..len).unwrap_or(&[]);
            }
            let ins = &ins[..f.inputs.len().min(6)];
            let mut outs: [&mut [m::Real]; 3] = Default::default();
            for ((slot, buf), &(_, len)) in outs.iter_mut().zip(rust.iter_mut()).zip(f.outputs) {
                *slot = buf.get_mut(..len).unwrap_or(&mut []);
            }
            let written = (f.call)(opaque(ins), &mut outs[..f.outputs.len().min(3)]);
            ok &= matches!(written, Ok(()) | Err(m::CallError::Status(_)));
            ok &= outs.iter().all(|o| finite(o.iter()));
            match c::C_FUNCTIONS.iter().find(|cf| cf.name == f.name) {
                Some(cf) => {
                    let mut couts: [&mut [m::Real]; 3] = Default::default();
                    for ((slot, buf), &(_, len)) in
                        couts.iter_mut().zip(cabi.iter_mut()).zip(f.outputs)
                    {
                        *slot = buf.get_mut(..len).unwrap_or(&mut []);
                    }
                    let code = (cf.call)(opaque(ins), &mut couts[..f.outputs.len().min(3)]);
                    ok &= matches!(
                        code,
                        Ok(c::QUADCABLE_OK
                            | c::QUADCABLE_ERR_SLACK_LINK
                            | c::QUADCABLE_ERR_THRUST_DEGENERATE
                            | c::QUADCABLE_ERR_HEADING_DEGENERATE)
                    );
                    ok &= outs
                        .iter()
                        .zip(couts.iter())
                        .all(|(a, b)| same_bits(a.iter(), b.iter()));
                    sink(&couts);
                }
                None => ok = false,
            }
            sink(&outs);
        }
        ok &= m::FUNCTIONS.len() == c::C_FUNCTIONS.len();
        ok
    }};
}

/// Three links with every function and `jacobians`, `linearize`, `flat_map`, `step` and
/// `step_jacobian` rolled (`Rolling::Always`: their form above 20, 18, 22 and 33 links, which no
/// committed module has), written by `cargo xtask firmware` next to the C ABI files.
#[allow(dead_code, clippy::all)]
mod rolled {
    include!(concat!(env!("QUADCABLE_CAPI_DIR"), "/rolled.rs"));
}

/// Every function of the rolled module through its `FUNCTIONS` table, beside the committed
/// `links3`'s on the same inputs: finite outputs; the flat map's, the step's and its
/// Jacobian's equal (the rolled loops perform the unrolled bodies' operations); the others
/// within `1e-9` of their scale (the rolled matrices differentiate the tension solve another
/// way).
fn prove_rolled() -> bool {
    use generated::links3 as u;
    use rolled as r;
    let mut ok = r::FUNCTIONS.len() == u::FUNCTIONS.len() && r::LINKS == u::LINKS;
    let mut inputs = [[0.0f64; CAP]; 6];
    let (mut got, mut want) = ([[0.0f64; CAP]; 3], [[0.0f64; CAP]; 3]);
    for (f, g) in r::FUNCTIONS.iter().zip(u::FUNCTIONS) {
        ok &= f.name == g.name && f.inputs == g.inputs && f.outputs == g.outputs;
        ok &= f.inputs.len() <= inputs.len() && f.outputs.len() <= got.len();
        for (buf, &(name, len)) in inputs.iter_mut().zip(f.inputs) {
            match buf.get_mut(..len) {
                Some(slot) => fill(name, slot, r::LINKS),
                None => ok = false,
            }
        }
        let mut ins: [&[f64]; 6] = Default::default();
        for ((slot, buf), &(_, len)) in ins.iter_mut().zip(inputs.iter()).zip(f.inputs) {
            *slot = buf.get(..len).unwrap_or(&[]);
        }
        let ins = &ins[..f.inputs.len().min(6)];
        let mut outs: [&mut [f64]; 3] = Default::default();
        for ((slot, buf), &(_, len)) in outs.iter_mut().zip(got.iter_mut()).zip(f.outputs) {
            *slot = buf.get_mut(..len).unwrap_or(&mut []);
        }
        let mut refs: [&mut [f64]; 3] = Default::default();
        for ((slot, buf), &(_, len)) in refs.iter_mut().zip(want.iter_mut()).zip(f.outputs) {
            *slot = buf.get_mut(..len).unwrap_or(&mut []);
        }
        let k = f.outputs.len().min(3);
        let written = (f.call)(opaque(ins), &mut outs[..k]);
        ok &= matches!(written, Ok(()) | Err(r::CallError::Status(_)));
        ok &= (g.call)(ins, &mut refs[..k]).is_ok() == written.is_ok();
        for (a, b) in outs.iter().zip(refs.iter()) {
            ok &= finite(a.iter());
            ok &= if f.name == "flat_map" {
                same_bits(a.iter(), b.iter())
            } else if f.name == "step" || f.name == "step_jacobian" {
                a.len() == b.len() && a.iter().zip(b.iter()).all(|(x, y)| x == y)
            } else {
                let scale = b.iter().fold(1.0f64, |m, y| m.max(y.abs()));
                a.len() == b.len()
                    && a.iter()
                        .zip(b.iter())
                        .all(|(x, y)| (x - y).abs() <= 1e-9 * scale)
            };
        }
        sink(&outs);
    }
    ok
}

/// Every function of the slice API for every link count it serves (`FUNCTIONS` of the
/// generated crate): finite outputs, and a wrong length is an error, not a panic.
fn prove_slices() -> bool {
    let mut ok = true;
    let mut inputs = [[0.0f64; CAP]; 6];
    let mut outputs = [[0.0f64; CAP]; 3];
    for &n in generated::AVAILABLE_LINKS {
        let n = opaque(n);
        for f in generated::FUNCTIONS {
            ok &= f.inputs.len() <= inputs.len() && f.outputs.len() <= outputs.len();
            for (buf, arg) in inputs.iter_mut().zip(f.inputs) {
                match buf.get_mut(..(arg.len)(n)) {
                    Some(slot) => fill(arg.name, slot, n),
                    None => ok = false,
                }
            }
            let mut ins: [&[f64]; 6] = Default::default();
            for ((slot, buf), arg) in ins.iter_mut().zip(inputs.iter()).zip(f.inputs) {
                *slot = buf.get(..(arg.len)(n)).unwrap_or(&[]);
            }
            let ins = &ins[..f.inputs.len().min(6)];
            let mut outs: [&mut [f64]; 3] = Default::default();
            for ((slot, buf), arg) in outs.iter_mut().zip(outputs.iter_mut()).zip(f.outputs) {
                *slot = buf.get_mut(..(arg.len)(n)).unwrap_or(&mut []);
            }
            let k = f.outputs.len().min(3);
            let written = (f.call)(n, opaque(ins), &mut outs[..k]);
            ok &= matches!(
                written,
                Ok(())
                    | Err(generated::SliceError::Slack(_)
                        | generated::SliceError::ThrustDegenerate
                        | generated::SliceError::HeadingDegenerate)
            );
            ok &= outs.iter().all(|o| finite(o.iter()));
            // One output too short: an error, nothing panics.
            if let Some(first) = outs.first_mut() {
                let len = first.len();
                let short: &mut [f64] = first.get_mut(..len.saturating_sub(1)).unwrap_or(&mut []);
                let mut fewer: [&mut [f64]; 1] = [short];
                ok &= (f.call)(n, ins, &mut fewer).is_err();
            }
            sink(&outs);
        }
    }
    ok
}

/// Whether the CPU has AVX2 and FMA and the OS saves the AVX registers (cpuid and xgetbv, as
/// `std::is_x86_feature_detected!` does; this binary has no std).
#[cfg(target_arch = "x86_64")]
fn has_avx2_fma() -> bool {
    use core::arch::x86_64::{__cpuid, __cpuid_count, _xgetbv};
    let leaf1 = __cpuid(1);
    let (osxsave, avx) = (leaf1.ecx & (1 << 27) != 0, leaf1.ecx & (1 << 28) != 0);
    let fma = leaf1.ecx & (1 << 12) != 0;
    if !(osxsave && avx && fma) {
        return false;
    }
    // SAFETY: OSXSAVE is set, so xgetbv is enabled; XCR0 bits 1 and 2 are the SSE and AVX state.
    let xcr0 = unsafe { _xgetbv(0) };
    let leaf7 = __cpuid_count(7, 0);
    xcr0 & 0b110 == 0b110 && leaf7.ebx & (1 << 5) != 0
}

/// Whether the CPU has AVX-512F and the OS saves the opmask and ZMM registers (XCR0 bits 5 to 7,
/// on top of what [`has_avx2_fma`] checks).
#[cfg(target_arch = "x86_64")]
fn has_avx512f() -> bool {
    use core::arch::x86_64::{__cpuid_count, _xgetbv};
    if !has_avx2_fma() {
        return false;
    }
    // SAFETY: `has_avx2_fma` found OSXSAVE set, so xgetbv is enabled.
    let xcr0 = unsafe { _xgetbv(0) };
    xcr0 & 0b1110_0000 == 0b1110_0000 && __cpuid_count(7, 0).ebx & (1 << 16) != 0
}

/// `v`, through a volatile read: the optimizer must treat the result as unknown.
#[inline(always)]
fn opaque<T: Copy>(v: T) -> T {
    // SAFETY: `&v` is a valid, aligned reference to an initialized `T`.
    unsafe { core::ptr::read_volatile(&v) }
}

/// Makes the optimizer assume `v` is read, so the computation of `v` cannot be dropped.
#[inline(always)]
fn sink<T>(v: &T) {
    core::hint::black_box(v);
}

/// Whether every value is finite.
fn finite<'a, R: 'a + Copy + Into<f64>>(values: impl IntoIterator<Item = &'a R>) -> bool {
    values.into_iter().all(|v| (*v).into().is_finite())
}

/// Whether two sequences hold the same bits.
fn same_bits<'a, R: 'a + Copy + Into<f64>>(
    a: impl IntoIterator<Item = &'a R>,
    b: impl IntoIterator<Item = &'a R>,
) -> bool {
    let mut b = b.into_iter();
    a.into_iter().all(|x| {
        b.next()
            .is_some_and(|y| (*x).into().to_bits() == (*y).into().to_bits())
    }) && b.next().is_none()
}

/// Whether `a` is `b` to within `1e-4` of `b`'s largest entry (or of 1): a fused entry point's
/// rounding, in `f32` as in `f64`.
#[cfg(target_arch = "x86_64")]
fn equal_to_rounding<R: Copy + Into<f64>>(a: &[R], b: &[R]) -> bool {
    let scale = b.iter().fold(1.0f64, |m, y| m.max((*y).into().abs()));
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| ((*x).into() - (*y).into()).abs() <= 1e-4 * scale)
}

/// Quadrotor mass, inertia diagonal, gravity, link mass and length of the proof's parameters.
const M: f64 = 0.755;
const J: [f64; 3] = [0.0082, 0.0082, 0.0148];
const G: f64 = 9.81;
const MI: f64 = 0.012;
const LI: f64 = 0.2;

/// Flat parameters `[m, J (9), g, m_1..m_n, l_1..l_n]` for `n` links.
fn slice_params<R: From<f32> + Copy>(out: &mut [R], n: usize, mass: f64) {
    for (i, slot) in out.iter_mut().enumerate() {
        let v = match i {
            0 => mass,
            1 => J[0],
            5 => J[1],
            9 => J[2],
            2..=8 => 0.0,
            10 => G,
            _ if i < 11 + n => MI,
            _ => LI,
        };
        *slot = R::from(v as f32);
    }
}

/// Flat state `[x, v, R, Omega, q_i, omega_i]`: hanging links, a moving, spinning quadrotor.
fn slice_state<R: From<f32> + Copy>(out: &mut [R], n: usize) {
    for (i, slot) in out.iter_mut().enumerate() {
        let v: f32 = match i {
            0 => 0.1,
            1 => -0.2,
            2 => -1.0,
            3 => 0.3,
            5 => 0.1,
            6 | 10 | 14 => 1.0,
            15 => 0.1,
            16 => -0.2,
            17 => 0.05,
            _ if i >= 18 && i < 18 + 3 * n && (i - 18) % 3 == 2 => 1.0,
            _ => 0.0,
        };
        *slot = R::from(v);
    }
}

/// Flat input `[f, M]`: hover thrust and a small moment.
fn slice_input<R: From<f32> + Copy>(out: &mut [R], n: usize) {
    let hover = (M + MI * n as f64) * G;
    for (i, slot) in out.iter_mut().enumerate() {
        *slot = R::from(match i {
            0 => hover as f32,
            1 => 0.01,
            3 => -0.02,
            _ => 0.0,
        });
    }
}

/// Calls every function of one module through the Rust API and its C ABI; `true` when every
/// check of the run passed.
macro_rules! prove {
    (runtime, $m:ident, $capi:ident, $fd:ident, $jac:ident, $lin:ident, $fm:ident,
     $tr:ident) => {{
        use capi::$capi as c;
        use capi::$m as m;
        let mut ok = true;
        let mut p = [0.0 as m::Real; c::PARAMS_LEN];
        slice_params(&mut p, m::LINKS, M);
        let p = opaque(p);
        let (mut mi, mut li) = ([0.0 as m::Real; m::LINKS], [0.0 as m::Real; m::LINKS]);
        for (slot, v) in mi.iter_mut().zip(p.iter().skip(11)) {
            *slot = *v;
        }
        for (slot, v) in li.iter_mut().zip(p.iter().skip(11 + m::LINKS)) {
            *slot = *v;
        }
        let params = m::Params {
            m: p[0],
            j: [[p[1], p[2], p[3]], [p[4], p[5], p[6]], [p[7], p[8], p[9]]],
            g: p[10],
            mi,
            li,
        };
        // An invalid parameter set is refused (with the matching code through the C ABI).
        let mut bad = p;
        bad[0] = -1.0;
        let bad = opaque(bad);
        let refused = m::Model::new(&m::Params { m: bad[0], ..params });
        ok &= matches!(refused, Err(m::ParamsError::QuadrotorMass));
        sink(&refused);
        match m::Model::new(&params) {
            Ok(model) => {
                ok &= prove!(@model m, c, model, $fd, $jac, $lin, $fm, $tr, [p.as_ptr()],
                    [bad.as_ptr()])
            }
            Err(e) => {
                sink(&e);
                ok = false;
            }
        }
        ok
    }};
    (baked, $m:ident, $capi:ident, $fd:ident, $jac:ident, $lin:ident, $fm:ident,
     $tr:ident) => {{
        use capi::$capi as c;
        use capi::$m as m;
        let model = opaque(m::Model::new());
        prove!(@model m, c, model, $fd, $jac, $lin, $fm, $tr, [], [])
    }};
    (@model $m:ident, $c:ident, $model:ident, $fd:ident, $jac:ident, $lin:ident, $fm:ident,
     $tr:ident, [$($pp:expr)?], [$($bad:expr)?]) => {{
        let mut ok = true;
        let mut s = [0.0 as $m::Real; $c::STATE_LEN];
        slice_state(&mut s, $m::LINKS);
        let mut u = [0.0 as $m::Real; $c::INPUT_LEN];
        slice_input(&mut u, $m::LINKS);
        let (s, u) = (opaque(s), opaque(u));
        let mut q = [[0.0 as $m::Real; 3]; $m::LINKS];
        for (qi, v) in q.iter_mut().zip(s.chunks_exact(3).skip(6)) {
            for (slot, x) in qi.iter_mut().zip(v) {
                *slot = *x;
            }
        }
        let state = opaque($m::State {
            x: [s[0], s[1], s[2]],
            v: [s[3], s[4], s[5]],
            r: [[s[6], s[7], s[8]], [s[9], s[10], s[11]], [s[12], s[13], s[14]]],
            omega_body: [s[15], s[16], s[17]],
            q,
            omega: [[0.0; 3]; $m::LINKS],
        });
        let input = opaque($m::Input { f: u[0], moment: [u[1], u[2], u[3]] });

        let accel = $model.forward_dynamics(&state, &input);
        let flat = accel.to_array();
        ok &= finite(flat.iter());
        sink(&flat);
        // The batch entry point: every lane gives the bits of the single-state call.
        let states = opaque([state; $m::LANES]);
        let inputs = opaque([input; $m::LANES]);
        let batch_model = $model.batch();
        let (state_batch, input_batch) = (
            $m::StateBatch::from_states(&states),
            $m::InputBatch::from_inputs(&inputs),
        );
        let mut batch = $m::AccelBatch::ZERO;
        batch_model.forward_dynamics_batch(&state_batch, &input_batch, &mut batch);
        let accels = batch.to_accels();
        ok &= accels
            .iter()
            .all(|a| same_bits(a.to_array().iter(), flat.iter()));
        sink(&accels);
        // The AVX2 build of the batch (x86-64 only), when this CPU and OS support AVX2 and FMA:
        // fused multiply-adds, so equal to rounding.
        #[cfg(target_arch = "x86_64")]
        if has_avx2_fma() {
            // SAFETY: the CPU supports AVX2 and FMA and the OS saves the AVX state.
            let mut avx2 = $m::AccelBatch::ZERO;
            unsafe { batch_model.forward_dynamics_batch_avx2(&state_batch, &input_batch, &mut avx2) };
            ok &= avx2
                .to_accels()
                .iter()
                .all(|a| equal_to_rounding(&a.to_array(), &flat));
            sink(&avx2);
        }
        // The AVX-512 build of the batch, likewise.
        #[cfg(target_arch = "x86_64")]
        if has_avx512f() {
            // SAFETY: the CPU supports AVX-512F and the OS saves its state (`has_avx512f`).
            let mut avx512 = $m::AccelBatch::ZERO;
            unsafe {
                batch_model.forward_dynamics_batch_avx512(&state_batch, &input_batch, &mut avx512)
            };
            ok &= avx512
                .to_accels()
                .iter()
                .all(|a| equal_to_rounding(&a.to_array(), &flat));
            sink(&avx512);
        }
        // The inverse packings give back what was packed.
        ok &= state_batch.to_states() == states && input_batch.to_inputs() == inputs;
        ok &= $m::AccelBatch::from_accels(&accels) == batch;
        // The halves of a batch field, read and written back.
        let mut lanes = $m::Lanes::splat(opaque(1.0));
        let (lo, hi) = (lanes.half::<0>(), lanes.half::<1>());
        lanes.set_half::<0>(hi);
        lanes.set_half::<1>(lo);
        sink(&$m::Half::splat(opaque(1.0)));
        sink(&lanes);
        let mut jac = $m::Jacobians::ZERO;
        $model.jacobians(&state, &input, &mut jac);
        ok &= finite(jac.state.iter().flatten()) && finite(jac.input.iter().flatten());
        // The nonzeros only, into the buffer of the full call: the same entries again.
        let full = jac;
        $model.jacobians_nonzeros(&state, &input, &mut jac);
        ok &= jac == full;
        sink(&jac);
        let mut lin = $m::Linearization::ZERO;
        $model.linearize(&state, &input, &mut lin);
        ok &= finite(lin.a.iter().flatten()) && finite(lin.b.iter().flatten());
        sink(&lin);
        let gains = opaque($m::Gains {
            k_x: 16.0,
            k_v: 5.6,
            k_q: [1.0; $m::LINKS],
            k_omega: [0.5; $m::LINKS],
            k_r: 8.81,
            k_omega_body: 2.54,
        });
        let target = opaque($m::Target { x_d: [0.0; 3], b1d: [1.0, 0.0, 0.0] });
        let control = $model.control(&gains, &target, &state);
        ok &= finite(control.moment.iter()) && finite([control.f].iter());
        sink(&control);
        // The flat map on an accelerating payload with a turning heading, then the tracking
        // controller at its state and reference; a zero heading is refused with finite values.
        let mut jets = $m::FlatInput {
            payload: [[0.0; 3]; $m::FLAT_ORDER + 1],
            b1d: [[0.0; 3]; 3],
        };
        jets.payload[0] = [s[0], s[1], s[2]];
        jets.payload[2] = [0.5, -0.25, 0.0];
        jets.payload[3] = [0.0, 0.125, 0.25];
        jets.b1d = [[1.0, 0.0, 0.0], [0.0, 0.25, 0.0], [-0.0625, 0.0, 0.0]];
        let jets = opaque(jets);
        match $model.flat_map(&jets) {
            Ok(on) => {
                ok &= finite(on.input.moment.iter()) && finite(on.tension.iter());
                let tracked = $model.track(&gains, &on.reference, &on.state);
                ok &= finite(tracked.moment.iter()) && finite([tracked.f].iter());
                // The C ABI: the same bits.
                let mut pj = [0.0 as $m::Real; $c::PAYLOAD_LEN];
                for (slot, v) in pj.iter_mut().zip(jets.payload.iter().flatten()) {
                    *slot = *v;
                }
                let mut hj = [0.0 as $m::Real; $c::B1D_LEN];
                for (slot, v) in hj.iter_mut().zip(jets.b1d.iter().flatten()) {
                    *slot = *v;
                }
                let mut fo = [0.0 as $m::Real; $c::FLAT_MAP_LEN];
                // SAFETY: every array has the length the wrapper documents.
                let code = unsafe { $c::$fm($($pp,)? pj.as_ptr(), hj.as_ptr(), fo.as_mut_ptr()) };
                ok &= code == $c::QUADCABLE_OK
                    && fo[0] == 0.0
                    && same_bits(fo[1..4].iter(), on.state.x.iter())
                    && same_bits(fo[19 + 6 * $m::LINKS..20 + 6 * $m::LINKS].iter(), [on.input.f].iter());
                let start = 26 + 7 * $m::LINKS;
                let mut gv = [0.0 as $m::Real; $c::GAINS_LEN];
                gv[0] = gains.k_x;
                gv[1] = gains.k_v;
                for i in 0..$m::LINKS {
                    gv[2 + i] = gains.k_q[i];
                    gv[2 + $m::LINKS + i] = gains.k_omega[i];
                }
                gv[2 + 2 * $m::LINKS] = gains.k_r;
                gv[3 + 2 * $m::LINKS] = gains.k_omega_body;
                let mut co = [0.0 as $m::Real; $c::CONTROL_LEN];
                // SAFETY: as above; the state and reference are the flat map's output.
                let code = unsafe {
                    $c::$tr(
                        $($pp,)?
                        fo[1..].as_ptr(),
                        gv.as_ptr(),
                        fo[start..].as_ptr(),
                        co.as_mut_ptr(),
                    )
                };
                ok &= code == $c::QUADCABLE_OK
                    && same_bits(co[..1].iter(), [tracked.f].iter())
                    && same_bits(co[1..4].iter(), tracked.moment.iter());
                // SAFETY: a null pointer is refused before anything is read.
                let code = unsafe {
                    $c::$tr($($pp,)? fo.as_ptr(), gv.as_ptr(), core::ptr::null(), co.as_mut_ptr())
                };
                ok &= code == $c::QUADCABLE_ERR_NULL_POINTER;
                let mut zero = hj;
                zero.iter_mut().for_each(|v| *v = 0.0);
                let zero = opaque(zero);
                // SAFETY: as above.
                let code = unsafe { $c::$fm($($pp,)? pj.as_ptr(), zero.as_ptr(), fo.as_mut_ptr()) };
                ok &= code == $c::QUADCABLE_ERR_HEADING_DEGENERATE && fo[0] == 2.0;
                ok &= finite(fo.iter());
                sink(&fo);
                sink(&co);
                sink(&tracked);
                sink(&on);
            }
            Err(e) => {
                sink(&e);
                ok = false;
            }
        }
        let mut down = jets;
        down.b1d = [[0.0; 3]; 3];
        let (stand_in, status) = $model.flat_map_with_status(&opaque(down));
        ok &= status == Err($m::FlatMapError::HeadingDegenerate);
        ok &= finite(stand_in.state.r.iter().flatten()) && finite(stand_in.input.moment.iter());
        sink(&stand_in);

        // The C ABI: the same bits as the Rust API, and the status codes.
        let mut out = [0.0 as $m::Real; $c::ACCEL_LEN];
        // SAFETY: every array has the length the wrapper documents.
        let code = unsafe { $c::$fd($($pp,)? s.as_ptr(), u.as_ptr(), out.as_mut_ptr()) };
        ok &= code == $c::QUADCABLE_OK && same_bits(out.iter(), flat.iter());
        sink(&out);
        let mut js = [0.0 as $m::Real; $c::JAC_STATE_LEN];
        let mut ju = [0.0 as $m::Real; $c::JAC_INPUT_LEN];
        // SAFETY: as above.
        let code =
            unsafe { $c::$jac($($pp,)? s.as_ptr(), u.as_ptr(), js.as_mut_ptr(), ju.as_mut_ptr()) };
        ok &= code == $c::QUADCABLE_OK
            && same_bits(js.iter(), jac.state.iter().flatten())
            && same_bits(ju.iter(), jac.input.iter().flatten());
        sink(&js);
        sink(&ju);
        let mut a = [0.0 as $m::Real; $c::A_LEN];
        let mut b = [0.0 as $m::Real; $c::B_LEN];
        // SAFETY: as above.
        let code =
            unsafe { $c::$lin($($pp,)? s.as_ptr(), u.as_ptr(), a.as_mut_ptr(), b.as_mut_ptr()) };
        ok &= code == $c::QUADCABLE_OK
            && same_bits(a.iter(), lin.a.iter().flatten())
            && same_bits(b.iter(), lin.b.iter().flatten());
        sink(&a);
        sink(&b);
        // SAFETY: a null pointer is refused before anything is read.
        let code = unsafe { $c::$fd($($pp,)? s.as_ptr(), core::ptr::null(), out.as_mut_ptr()) };
        ok &= code == $c::QUADCABLE_ERR_NULL_POINTER;
        $(
            // SAFETY: as above; the parameters are read and refused.
            let code = unsafe { $c::$fd($bad, s.as_ptr(), u.as_ptr(), out.as_mut_ptr()) };
            ok &= code == $c::QUADCABLE_ERR_QUADROTOR_MASS;
        )?
        ok
    }};
}

/// The flat, link-count-dispatching entry points of the `f64` modules.
fn prove_flat() -> bool {
    // Large enough for every committed module (8 links: 2728 Jacobian entries).
    const CAP: usize = 4096;
    let mut ok = true;
    let mut inputs = [[0.0f64; CAP]; 4];
    let mut outputs = [[0.0f64; CAP]; 6];
    for &n in generated::AVAILABLE_LINKS {
        let n = opaque(n);
        let (al, tl) = (generated::accel_len(n), generated::tangent_len(n));
        let [pb, sb, ub, gb] = &mut inputs;
        let [o_acc, o_js, o_ju, o_a, o_b, o_ctl] = &mut outputs;
        let (Some(p), Some(s), Some(u), Some(g)) = (
            pb.get_mut(..generated::params_len(n)),
            sb.get_mut(..generated::state_len(n)),
            ub.get_mut(..4),
            gb.get_mut(..generated::gains_len(n)),
        ) else {
            return false;
        };
        let (Some(acc), Some(js), Some(ju), Some(a), Some(b), Some(ctl)) = (
            o_acc.get_mut(..al),
            o_js.get_mut(..al * tl),
            o_ju.get_mut(..al * 4),
            o_a.get_mut(..tl * tl),
            o_b.get_mut(..tl * 4),
            o_ctl.get_mut(..generated::CONTROL_LEN),
        ) else {
            return false;
        };
        slice_params(p, n, M);
        slice_state(s, n);
        slice_input(u, n);
        for (i, slot) in g.iter_mut().enumerate() {
            *slot = if i < 2 { 4.0 } else { 1.0 };
        }
        let target = opaque([0.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
        ok &= generated::forward_dynamics_slice(n, p, s, u, acc).is_ok() && finite(acc.iter());
        ok &= generated::jacobians_slice(n, p, s, u, js, ju).is_ok() && finite(js.iter());
        ok &= generated::linearize_slice(n, p, s, u, a, b).is_ok() && finite(a.iter());
        ok &= generated::control_slice(n, p, s, g, &target, ctl).is_ok() && finite(ctl.iter());
        // The flat map and the tracking controller at its reference.
        let mut payload = [0.0f64; 128];
        let mut flat = [0.0f64; 512];
        let mut tracked = [0.0f64; 64];
        let (Some(pl), Some(fl), Some(tr)) = (
            payload.get_mut(..generated::payload_jets_len(n)),
            flat.get_mut(..generated::flat_map_len(n)),
            tracked.get_mut(..generated::CONTROL_LEN),
        ) else {
            return false;
        };
        ok &= generated::flat_order(n) + 1 == pl.len() / 3;
        for (i, slot) in pl.iter_mut().enumerate() {
            *slot = match i {
                2 => -1.0,
                6 => 0.5,
                10 => 0.25,
                _ => 0.0,
            };
        }
        let heading = opaque([1.0, 0.0, 0.0, 0.0, 0.25, 0.0, -0.0625, 0.0, 0.0]);
        ok &= generated::flat_map_slice(n, p, pl, &heading, fl).is_ok() && finite(fl.iter());
        let start = 26 + 7 * n;
        let (Some(state), Some(reference)) = (
            fl.get(1..1 + generated::state_len(n)),
            fl.get(start..start + generated::reference_len(n)),
        ) else {
            return false;
        };
        ok &= generated::track_slice(n, p, state, g, reference, tr).is_ok() && finite(tr.iter());
        ok &= generated::track_slice(n, p, state, g, &[], tr).is_err();
        let down = opaque([0.0; 9]);
        ok &= generated::flat_map_slice(n, p, pl, &down, fl)
            == Err(generated::SliceError::HeadingDegenerate);
        sink(&flat);
        sink(&tracked);
        // Wrong lengths are errors, not panics.
        ok &= generated::jacobians_slice(n, p, s, u, &mut [], ju).is_err();
        ok &= generated::linearize_slice(n, p, s, u, a, &mut []).is_err();
        sink(&outputs);
    }
    // A link count without a module is an error.
    ok &= generated::forward_dynamics_slice(opaque(0), &[], &[], &[], &mut []).is_err();
    ok
}

/// Every module, the slice entry points and the C ABI; `true` when the run's checks passed.
fn prove_all() -> bool {
    let mut ok = prove_flat() & prove_slices() & prove_rolled();
    macro_rules! tables {
        ($kind:ident, $m:ident, $capi:ident, $fd:ident, $jac:ident, $lin:ident, $fm:ident,
         $tr:ident) => {
            ok &= prove_tables!($m, $capi);
        };
    }
    capi::for_each_module!(tables);
    macro_rules! each {
        ($kind:ident, $m:ident, $capi:ident, $fd:ident, $jac:ident, $lin:ident, $fm:ident,
         $tr:ident) => {
            ok &= prove!($kind, $m, $capi, $fd, $jac, $lin, $fm, $tr);
        };
    }
    capi::for_each_module!(each);
    sink(&COVERED);
    ok
}

#[cfg(not(target_os = "none"))]
#[link(name = "c")]
extern "C" {}

/// Host entry point (called by the C runtime): 0 when every check passed.
#[cfg(not(target_os = "none"))]
#[unsafe(no_mangle)]
pub extern "C" fn main(_argc: c_int, _argv: *const *const u8) -> c_int {
    if prove_all() {
        0
    } else {
        1
    }
}

/// Never called: `core` for the host is built to unwind, so loading any of its code brings an
/// unwind table that names this personality routine; with `panic = "abort"` nothing unwinds.
#[cfg(not(target_os = "none"))]
#[unsafe(no_mangle)]
pub extern "C" fn rust_eh_personality() {}

/// Bare-metal entry point: the proof is the link itself; the result is kept observable.
#[cfg(target_os = "none")]
#[unsafe(no_mangle)]
pub extern "C" fn _start() -> ! {
    let ok: c_int = if prove_all() { 0 } else { 1 };
    sink(&ok);
    loop {
        core::hint::spin_loop();
    }
}

extern "C" {
    /// Declared, defined nowhere: referencing it makes the link fail.
    fn quadcable_no_panic_proof_failed_a_panic_path_survived() -> !;
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    // SAFETY: never linked; a reachable panic makes the link fail instead.
    unsafe { quadcable_no_panic_proof_failed_a_panic_path_survived() }
}
