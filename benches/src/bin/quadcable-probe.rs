//! Instruction-count probe for callgrind, and the operation counts of the benchmarked modules.
//!
//! `quadcable-probe run FUNCTION N [ROUNDS]` calls one function of the `N`-link module `ROUNDS`
//! times (default 2) over the whole ring of 256 states, inside a function named
//! `quadcable_probe_FUNCTION_N` that callgrind counts alone:
//! `valgrind --tool=callgrind --toggle-collect=quadcable_probe_FUNCTION_N ...`. Instructions per
//! call are `Ir / (ROUNDS * 256)` (for a batch function: per call of `LANES` states); they include
//! the 4 to 6 instructions of the loop and the ring cursor.
//! `quadcable-probe list` prints the `FUNCTION N` pairs it has, `quadcable-probe ops` one JSON
//! object per generated function with its operation count.

use std::hint::black_box;
use std::io::Write;
use std::process::ExitCode;

use quadcable_bench::{stats, Cursor, Ring, RING};

/// Defines a `#[no_mangle]` probe `$name(workload, calls)` running `$call(workload, index)`.
macro_rules! probe {
    ($name:ident $m:ident |$w:ident, $i:ident| $call:expr) => {
        #[no_mangle]
        #[inline(never)]
        fn $name($w: &quadcable_bench::$m::Workload, calls: usize) {
            let mut c = Cursor::default();
            for _ in 0..calls {
                let $i = c.step();
                // By reference: the result stays where the call wrote it (by value, black_box
                // would add a copy of the whole output struct to every call).
                black_box(&$call);
            }
        }
    };
}

/// Defines a probe `$name` whose call writes into `$out`, a buffer of type `$ty` that lives
/// across calls, as a caller would keep it.
macro_rules! buffer_probe {
    ($name:ident $m:ident $ty:ident |$w:ident, $i:ident, $out:ident| $call:expr) => {
        #[no_mangle]
        #[inline(never)]
        fn $name($w: &quadcable_bench::$m::Workload, calls: usize) {
            let mut c = Cursor::default();
            let mut $out = Box::new(quadcable_bench::$m::g::$ty::ZERO);
            for _ in 0..calls {
                let $i = c.step();
                $call;
                black_box(&mut *$out);
            }
        }
    };
}

/// Probes of the functions every module has.
macro_rules! dynamics_probes {
    ($m:ident $fd:ident $batch:ident) => {
        probe!($fd $m |w, i| w.forward_dynamics(i));
        buffer_probe!($batch $m AccelBatch |w, i, out| w.forward_dynamics_batch(i, &mut out));
    };
}

/// The Jacobian probe `$name` of module `$m`: the structural nonzeros, as the `jacobians` bench.
macro_rules! jacobians_probe {
    ($name:ident $m:ident) => {
        buffer_probe!($name $m Jacobians |w, i, out| w.model.jacobians_nonzeros(&w.states[i], &w.inputs[i], &mut out));
    };
}

/// Probes of the functions of the committed modules.
macro_rules! full_probes {
    ($m:ident $jac:ident $lin:ident $ctl:ident) => {
        jacobians_probe!($jac $m);
        buffer_probe!($lin $m Linearization |w, i, out| w.model.linearize(&w.states[i], &w.inputs[i], &mut out));
        probe!($ctl $m |w, i| {
            use quadcable_bench::$m::{GAINS, TARGET};
            w.model.control(&GAINS, &TARGET, &w.states[i])
        });
    };
}

dynamics_probes!(links1 quadcable_probe_forward_dynamics_1 quadcable_probe_forward_dynamics_batch_1);
dynamics_probes!(links2 quadcable_probe_forward_dynamics_2 quadcable_probe_forward_dynamics_batch_2);
dynamics_probes!(links3 quadcable_probe_forward_dynamics_3 quadcable_probe_forward_dynamics_batch_3);
dynamics_probes!(links5 quadcable_probe_forward_dynamics_5 quadcable_probe_forward_dynamics_batch_5);
#[cfg(target_arch = "x86_64")]
buffer_probe!(quadcable_probe_forward_dynamics_batch_avx2_5 links5 AccelBatch |w, i, out| w.forward_dynamics_batch_avx2(i, &mut out));
probe!(quadcable_probe_forward_dynamics_baked_5 baked5 |w, i| w.forward_dynamics(i));
dynamics_probes!(links8 quadcable_probe_forward_dynamics_8 quadcable_probe_forward_dynamics_batch_8);
#[cfg(feature = "large-n")]
dynamics_probes!(links16 quadcable_probe_forward_dynamics_16 quadcable_probe_forward_dynamics_batch_16);
#[cfg(feature = "large-n")]
dynamics_probes!(links20 quadcable_probe_forward_dynamics_20 quadcable_probe_forward_dynamics_batch_20);
#[cfg(feature = "large-n")]
jacobians_probe!(quadcable_probe_jacobians_20 links20);
#[cfg(feature = "large-n")]
dynamics_probes!(links32 quadcable_probe_forward_dynamics_32 quadcable_probe_forward_dynamics_batch_32);
#[cfg(feature = "large-n")]
dynamics_probes!(links50 quadcable_probe_forward_dynamics_50 quadcable_probe_forward_dynamics_batch_50);
#[cfg(feature = "large-n")]
dynamics_probes!(links64 quadcable_probe_forward_dynamics_64 quadcable_probe_forward_dynamics_batch_64);
full_probes!(links1 quadcable_probe_jacobians_1 quadcable_probe_linearize_1 quadcable_probe_control_1);
full_probes!(links2 quadcable_probe_jacobians_2 quadcable_probe_linearize_2 quadcable_probe_control_2);
full_probes!(links3 quadcable_probe_jacobians_3 quadcable_probe_linearize_3 quadcable_probe_control_3);
full_probes!(links5 quadcable_probe_jacobians_5 quadcable_probe_linearize_5 quadcable_probe_control_5);
full_probes!(links8 quadcable_probe_jacobians_8 quadcable_probe_linearize_8 quadcable_probe_control_8);

/// The flat-map probe `$flat` and the tracking-controller probe `$track` of module `$m`: the
/// payload jets of `flat_inputs()` and the references of `references()`, as the benches.
macro_rules! flat_probes {
    ($m:ident $flat:ident $track:ident) => {
        #[no_mangle]
        #[inline(never)]
        fn $flat(
            w: &quadcable_bench::$m::Workload,
            jets: &[quadcable_bench::$m::g::FlatInput],
            calls: usize,
        ) {
            let mut c = Cursor::default();
            for _ in 0..calls {
                let i = c.step();
                black_box(&w.model.flat_map(&jets[i]));
            }
        }

        #[no_mangle]
        #[inline(never)]
        fn $track(
            w: &quadcable_bench::$m::Workload,
            refs: &[quadcable_bench::$m::g::Reference],
            calls: usize,
        ) {
            let mut c = Cursor::default();
            for _ in 0..calls {
                let i = c.step();
                black_box(
                    &w.model
                        .track(&quadcable_bench::$m::GAINS, &refs[i], &w.states[i]),
                );
            }
        }
    };
}

/// The step of the `step` probes (s), as the `step` benchmarks: inside its declared domain.
const STEP_DT: f64 = 0.01;

/// Probes of the declared functions (`payload_state`, `step` and their Jacobians) of module `$m`.
macro_rules! declared_probes {
    ($m:ident $ps:ident $psj:ident $step:ident $stepj:ident) => {
        probe!($ps $m |w, i| w.model.payload_state(&w.states[i], &w.inputs[i]));
        buffer_probe!($psj $m PayloadStateJacobian |w, i, out| w.model.payload_state_jacobian(&w.states[i], &w.inputs[i], &mut out));
        probe!($step $m |w, i| w.model.step(&w.states[i], &w.inputs[i], STEP_DT));
        buffer_probe!($stepj $m StepJacobian |w, i, out| w.model.step_jacobian(&w.states[i], &w.inputs[i], STEP_DT, &mut out));
    };
}
declared_probes!(links1 quadcable_probe_payload_state_1 quadcable_probe_payload_state_jacobian_1 quadcable_probe_step_1 quadcable_probe_step_jacobian_1);
declared_probes!(links3 quadcable_probe_payload_state_3 quadcable_probe_payload_state_jacobian_3 quadcable_probe_step_3 quadcable_probe_step_jacobian_3);
declared_probes!(links5 quadcable_probe_payload_state_5 quadcable_probe_payload_state_jacobian_5 quadcable_probe_step_5 quadcable_probe_step_jacobian_5);
declared_probes!(links8 quadcable_probe_payload_state_8 quadcable_probe_payload_state_jacobian_8 quadcable_probe_step_8 quadcable_probe_step_jacobian_8);

flat_probes!(links1 quadcable_probe_flat_map_1 quadcable_probe_track_1);
flat_probes!(links3 quadcable_probe_flat_map_3 quadcable_probe_track_3);
flat_probes!(links5 quadcable_probe_flat_map_5 quadcable_probe_track_5);
flat_probes!(links8 quadcable_probe_flat_map_8 quadcable_probe_track_8);

jacobians_probe!(quadcable_probe_jacobians_baked_5 baked5);
buffer_probe!(quadcable_probe_jacobians_rolled_8 rolled8 Jacobians |w, i, out| w.model.jacobians(&w.states[i], &w.inputs[i], &mut out));
buffer_probe!(quadcable_probe_linearize_rolled_8 rolled8 Linearization |w, i, out| w.model.linearize(&w.states[i], &w.inputs[i], &mut out));
probe!(quadcable_probe_step_rolled_8 rolled8 |w, i| w.model.step(&w.states[i], &w.inputs[i], STEP_DT));
buffer_probe!(quadcable_probe_step_jacobian_rolled_8 rolled8 StepJacobian |w, i, out| w.model.step_jacobian(&w.states[i], &w.inputs[i], STEP_DT, &mut out));

/// The rolled flat map at n = 8 on the jets of the committed module's benchmark.
#[no_mangle]
#[inline(never)]
fn quadcable_probe_flat_map_rolled_8(
    w: &quadcable_bench::rolled8::Workload,
    jets: &[quadcable_bench::rolled8::g::FlatInput],
    calls: usize,
) {
    let mut c = Cursor::default();
    for _ in 0..calls {
        let i = c.step();
        black_box(&w.model.flat_map(&jets[i]));
    }
}

buffer_probe!(quadcable_probe_fd_jacobians_5 links5 Jacobians |w, i, out| {
    quadcable_bench::links5::fd_jacobians(&w.model, &w.states[i], &w.inputs[i], &mut out)
});

#[no_mangle]
#[inline(never)]
fn quadcable_probe_reference_dense_5(ring: &Ring, calls: usize) {
    let mut c = Cursor::default();
    for _ in 0..calls {
        let i = c.step();
        let p = &ring.params;
        let a = quadcable_verify::dense::forward_dynamics(p, &ring.states[i], &ring.inputs[i]);
        black_box(a.ok());
    }
}

/// One probe: `(function, n, runner(calls))`.
type Probe = (&'static str, usize, fn(usize));

/// Every probe this binary has.
fn probes() -> Vec<Probe> {
    use quadcable_bench as qb;
    macro_rules! with {
        ($m:ident, $f:expr) => {
            |calls| $f(&qb::$m::Workload::new(), calls)
        };
    }
    macro_rules! committed {
        ($n:literal $m:ident $fd:ident $batch:ident $jac:ident $lin:ident $ctl:ident) => {
            [
                ("forward_dynamics", $n, with!($m, $fd) as fn(usize)),
                ("forward_dynamics_batch", $n, with!($m, $batch)),
                ("jacobians", $n, with!($m, $jac)),
                ("linearize", $n, with!($m, $lin)),
                ("control", $n, with!($m, $ctl)),
            ]
        };
    }
    let mut list: Vec<Probe> = Vec::new();
    list.extend(committed!(1 links1 quadcable_probe_forward_dynamics_1 quadcable_probe_forward_dynamics_batch_1 quadcable_probe_jacobians_1 quadcable_probe_linearize_1 quadcable_probe_control_1));
    list.extend(committed!(2 links2 quadcable_probe_forward_dynamics_2 quadcable_probe_forward_dynamics_batch_2 quadcable_probe_jacobians_2 quadcable_probe_linearize_2 quadcable_probe_control_2));
    list.extend(committed!(3 links3 quadcable_probe_forward_dynamics_3 quadcable_probe_forward_dynamics_batch_3 quadcable_probe_jacobians_3 quadcable_probe_linearize_3 quadcable_probe_control_3));
    list.extend(committed!(5 links5 quadcable_probe_forward_dynamics_5 quadcable_probe_forward_dynamics_batch_5 quadcable_probe_jacobians_5 quadcable_probe_linearize_5 quadcable_probe_control_5));
    list.extend(committed!(8 links8 quadcable_probe_forward_dynamics_8 quadcable_probe_forward_dynamics_batch_8 quadcable_probe_jacobians_8 quadcable_probe_linearize_8 quadcable_probe_control_8));
    macro_rules! flat {
        ($n:literal $m:ident $flat:ident $track:ident) => {
            [
                (
                    "flat_map",
                    $n,
                    (|calls| $flat(&qb::$m::Workload::new(), &qb::$m::flat_inputs(), calls))
                        as fn(usize),
                ),
                ("track", $n, |calls| {
                    let w = qb::$m::Workload::new();
                    $track(&w, &qb::$m::references(&w.model), calls)
                }),
            ]
        };
    }
    list.extend(flat!(1 links1 quadcable_probe_flat_map_1 quadcable_probe_track_1));
    list.extend(flat!(3 links3 quadcable_probe_flat_map_3 quadcable_probe_track_3));
    list.extend(flat!(5 links5 quadcable_probe_flat_map_5 quadcable_probe_track_5));
    list.extend(flat!(8 links8 quadcable_probe_flat_map_8 quadcable_probe_track_8));
    macro_rules! declared {
        ($n:literal $m:ident $ps:ident $psj:ident $step:ident $stepj:ident) => {
            [
                ("payload_state", $n, with!($m, $ps) as fn(usize)),
                ("payload_state_jacobian", $n, with!($m, $psj)),
                ("step", $n, with!($m, $step)),
                ("step_jacobian", $n, with!($m, $stepj)),
            ]
        };
    }
    list.extend(declared!(1 links1 quadcable_probe_payload_state_1 quadcable_probe_payload_state_jacobian_1 quadcable_probe_step_1 quadcable_probe_step_jacobian_1));
    list.extend(declared!(3 links3 quadcable_probe_payload_state_3 quadcable_probe_payload_state_jacobian_3 quadcable_probe_step_3 quadcable_probe_step_jacobian_3));
    list.extend(declared!(5 links5 quadcable_probe_payload_state_5 quadcable_probe_payload_state_jacobian_5 quadcable_probe_step_5 quadcable_probe_step_jacobian_5));
    list.extend(declared!(8 links8 quadcable_probe_payload_state_8 quadcable_probe_payload_state_jacobian_8 quadcable_probe_step_8 quadcable_probe_step_jacobian_8));
    // Counted, not gated: it depends on the CPU having AVX2.
    #[cfg(target_arch = "x86_64")]
    list.push((
        "forward_dynamics_batch_avx2",
        5,
        with!(links5, quadcable_probe_forward_dynamics_batch_avx2_5),
    ));
    list.push((
        "forward_dynamics_baked",
        5,
        with!(baked5, quadcable_probe_forward_dynamics_baked_5),
    ));
    list.push((
        "jacobians_baked",
        5,
        with!(baked5, quadcable_probe_jacobians_baked_5),
    ));
    // Counted, not gated: the rolled forms of the modules above 20, 18, 22 and 33 links, at
    // n = 8.
    list.push((
        "step_rolled",
        8,
        with!(rolled8, quadcable_probe_step_rolled_8),
    ));
    list.push((
        "step_jacobian_rolled",
        8,
        with!(rolled8, quadcable_probe_step_jacobian_rolled_8),
    ));
    list.push((
        "jacobians_rolled",
        8,
        with!(rolled8, quadcable_probe_jacobians_rolled_8),
    ));
    list.push((
        "linearize_rolled",
        8,
        with!(rolled8, quadcable_probe_linearize_rolled_8),
    ));
    list.push(("flat_map_rolled", 8, |calls| {
        let jets: Vec<qb::rolled8::g::FlatInput> = qb::links8::flat_inputs()
            .into_iter()
            .map(|j| qb::rolled8::g::FlatInput {
                payload: j.payload,
                b1d: j.b1d,
            })
            .collect();
        quadcable_probe_flat_map_rolled_8(&qb::rolled8::Workload::new(), &jets, calls)
    }));
    list.push((
        "fd_jacobians",
        5,
        with!(links5, quadcable_probe_fd_jacobians_5),
    ));
    list.push(("reference_dense", 5, |calls| {
        quadcable_probe_reference_dense_5(&Ring::new(5), calls)
    }));
    #[cfg(feature = "large-n")]
    list.extend([
        (
            "forward_dynamics",
            16,
            with!(links16, quadcable_probe_forward_dynamics_16) as fn(usize),
        ),
        (
            "forward_dynamics",
            20,
            with!(links20, quadcable_probe_forward_dynamics_20),
        ),
        (
            "forward_dynamics_batch",
            20,
            with!(links20, quadcable_probe_forward_dynamics_batch_20),
        ),
        (
            "jacobians",
            20,
            with!(links20, quadcable_probe_jacobians_20),
        ),
        (
            "forward_dynamics",
            32,
            with!(links32, quadcable_probe_forward_dynamics_32),
        ),
        (
            "forward_dynamics",
            50,
            with!(links50, quadcable_probe_forward_dynamics_50),
        ),
        (
            "forward_dynamics",
            64,
            with!(links64, quadcable_probe_forward_dynamics_64),
        ),
        (
            "forward_dynamics_batch",
            16,
            with!(links16, quadcable_probe_forward_dynamics_batch_16),
        ),
        (
            "forward_dynamics_batch",
            32,
            with!(links32, quadcable_probe_forward_dynamics_batch_32),
        ),
        (
            "forward_dynamics_batch",
            50,
            with!(links50, quadcable_probe_forward_dynamics_batch_50),
        ),
        (
            "forward_dynamics_batch",
            64,
            with!(links64, quadcable_probe_forward_dynamics_batch_64),
        ),
    ]);
    list
}

fn print_ops(out: &mut impl Write) -> std::io::Result<()> {
    for (function, n, ops) in stats::OPS {
        writeln!(
            out,
            "{{\"function\":\"{function}\",\"n\":{n},\"ops\":{ops}}}"
        )?;
    }
    use quadcable_bench as qb;
    #[allow(unused_mut)]
    let mut lanes = vec![
        (1, qb::links1::g::LANES),
        (2, qb::links2::g::LANES),
        (3, qb::links3::g::LANES),
        (5, qb::links5::g::LANES),
        (8, qb::links8::g::LANES),
    ];
    #[cfg(feature = "large-n")]
    lanes.extend([
        (16, qb::links16::g::LANES),
        (20, qb::links20::g::LANES),
        (32, qb::links32::g::LANES),
        (50, qb::links50::g::LANES),
        (64, qb::links64::g::LANES),
    ]);
    for (n, l) in lanes {
        writeln!(out, "{{\"lanes\":{l},\"n\":{n}}}")?;
    }
    for (n, seconds, emitted) in stats::GENERATED {
        writeln!(
            out,
            "{{\"generated\":{n},\"seconds\":{seconds},\"emitted_bytes\":{emitted}}}"
        )?;
    }
    Ok(())
}

fn print_list(out: &mut impl Write) -> std::io::Result<()> {
    for (function, n, _) in probes() {
        writeln!(out, "{function} {n}")?;
    }
    Ok(())
}

const USAGE: &str = "usage: quadcable-probe run FUNCTION N [ROUNDS] | list | ops";

fn run(function: &str, n: &str, rounds: Option<&str>) -> Result<(), String> {
    let n: usize = n
        .parse()
        .map_err(|_| format!("N must be a link count, got `{n}`"))?;
    let rounds = match rounds {
        None => 2,
        Some(r) => match r.parse::<usize>() {
            Ok(r) if r > 0 => r,
            _ => return Err(format!("ROUNDS must be a positive integer, got `{r}`")),
        },
    };
    let probes = probes();
    let Some((_, _, runner)) = probes.iter().find(|p| p.0 == function && p.1 == n) else {
        return Err(format!(
            "no probe `{function}` for n = {n}; `quadcable-probe list` shows them"
        ));
    };
    runner(rounds * RING);
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let result = match args[..] {
        ["ops"] => print_ops(&mut std::io::stdout().lock()).map_err(|e| e.to_string()),
        ["list"] => print_list(&mut std::io::stdout().lock()).map_err(|e| e.to_string()),
        ["run", function, n] => run(function, n, None),
        ["run", function, n, rounds] => run(function, n, Some(rounds)),
        _ => Err(USAGE.to_string()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
