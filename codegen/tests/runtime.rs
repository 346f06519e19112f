//! The hand-written runtime of the emitted modules (`src/emit/runtime/`), mounted here on both
//! scalar types as the generated crate mounts it, so that rustfmt and clippy read it and these
//! tests check it: its arithmetic gives the bits of the scalar operations lane by lane, the SSE2
//! forms agree with the portable ones, and the fused forms round once.

#[allow(clippy::duplicate_mod, reason = "the runtime on each scalar type")]
#[path = "../src/emit/runtime/f32.rs"]
mod rt32;
#[allow(clippy::duplicate_mod, reason = "the runtime on each scalar type")]
#[path = "../src/emit/runtime/f64.rs"]
mod rt64;

/// Values on which IEEE operations differ in their last bits, their signs and their specials.
const VALUES: [f64; 8] = [
    1.0 / 3.0,
    -2.5e-3,
    7.0e5,
    -0.0,
    0.1,
    f64::INFINITY,
    -1.7,
    f64::NAN,
];

fn lanes64(shift: usize) -> rt64::Lanes {
    rt64::Lanes(core::array::from_fn(|l| {
        VALUES[(l + shift) % VALUES.len()] * (1.0 + l as f64 / 7.0)
    }))
}

fn lanes32(shift: usize) -> rt32::Lanes {
    rt32::Lanes(core::array::from_fn(|l| {
        (VALUES[(l + shift) % VALUES.len()] * (1.0 + l as f64 / 7.0)) as f32
    }))
}

/// A binary operation on `T` and the same on scalars.
type Op<T, R> = (T, fn(R, R) -> R);

fn bits64<const N: usize>(v: [f64; N]) -> [u64; N] {
    v.map(f64::to_bits)
}

fn bits32<const N: usize>(v: [f32; N]) -> [u32; N] {
    v.map(f32::to_bits)
}

#[test]
fn lanes_arithmetic_is_the_scalar_arithmetic_lane_by_lane() {
    let (a, b) = (lanes64(0), lanes64(3));
    let ops: [Op<rt64::Lanes, f64>; 5] = [
        (a + b, |x, y| x + y),
        (a - b, |x, y| x - y),
        (a * b, |x, y| x * y),
        (a / b, |x, y| x / y),
        (-a, |x, _| -x),
    ];
    for (got, f) in ops {
        let want: [f64; rt64::LANES] = core::array::from_fn(|l| f(a.0[l], b.0[l]));
        assert_eq!(bits64(got.0), bits64(want));
    }
    let (a, b) = (lanes32(1), lanes32(6));
    let ops: [Op<rt32::Lanes, f32>; 5] = [
        (a + b, |x, y| x + y),
        (a - b, |x, y| x - y),
        (a * b, |x, y| x * y),
        (a / b, |x, y| x / y),
        (-a, |x, _| -x),
    ];
    for (got, f) in ops {
        let want: [f32; rt32::LANES] = core::array::from_fn(|l| f(a.0[l], b.0[l]));
        assert_eq!(bits32(got.0), bits32(want));
    }
    assert_eq!(rt64::Lanes::splat(2.5).0, [2.5; rt64::LANES]);
    assert_eq!(rt32::Lanes::splat(2.5).0, [2.5; rt32::LANES]);
}

#[test]
fn halves_read_and_write_their_lanes() {
    assert_eq!((rt64::LANES, rt64::HALF), (8, 4));
    assert_eq!((rt32::LANES, rt32::HALF), (16, 8));
    let a = lanes64(0);
    assert_eq!(bits64(a.half::<0>().0)[..], bits64(a.0)[..rt64::HALF]);
    assert_eq!(bits64(a.half::<1>().0)[..], bits64(a.0)[rt64::HALF..]);
    let mut swapped = rt64::Lanes::splat(0.0);
    swapped.set_half::<0>(a.half::<1>());
    swapped.set_half::<1>(a.half::<0>());
    assert_eq!(bits64(swapped.0)[..rt64::HALF], bits64(a.0)[rt64::HALF..]);
    assert_eq!(bits64(swapped.0)[rt64::HALF..], bits64(a.0)[..rt64::HALF]);
    let b = lanes32(2);
    let mut copy = rt32::Lanes::splat(1.0);
    copy.set_half::<1>(b.half::<1>());
    assert_eq!(bits32(copy.0)[..rt32::HALF], [1.0f32.to_bits(); rt32::HALF]);
    assert_eq!(bits32(copy.0)[rt32::HALF..], bits32(b.0)[rt32::HALF..]);
}

/// `Half`'s operations (on SSE2 registers on x86-64) and the lane-by-lane forms of the other
/// targets give the same bits.
#[test]
fn half_arithmetic_agrees_with_the_portable_form() {
    use rt64::lanes::portable as p64;
    let (a, b) = (lanes64(0).half::<0>(), lanes64(5).half::<1>());
    let pairs = [
        (a + b, p64::add(a, b)),
        (a - b, p64::sub(a, b)),
        (a * b, p64::mul(a, b)),
        (a / b, p64::div(a, b)),
        (-a, p64::neg(a)),
    ];
    for (got, want) in pairs {
        assert_eq!(bits64(got.0), bits64(want.0));
    }
    use rt32::lanes::portable as p32;
    let (a, b) = (lanes32(3).half::<1>(), lanes32(4).half::<0>());
    let pairs = [
        (a + b, p32::add(a, b)),
        (a - b, p32::sub(a, b)),
        (a * b, p32::mul(a, b)),
        (a / b, p32::div(a, b)),
        (-a, p32::neg(a)),
    ];
    for (got, want) in pairs {
        assert_eq!(bits32(got.0), bits32(want.0));
    }
    assert_eq!(bits64(rt64::Half::splat(-0.0).0), [(-0.0f64).to_bits(); 4]);
    assert_eq!(bits32(rt32::Half::splat(-0.0).0), [(-0.0f32).to_bits(); 8]);
}

/// `Pair` computes two columns with the bits of the scalar operations, and its portable form
/// agrees.
#[test]
fn pairs_are_two_scalar_columns() {
    use rt64::pair::portable;
    type PairFn = fn(rt64::Pair, rt64::Pair) -> rt64::Pair;
    let ops: [Op<PairFn, f64>; 5] = [
        (|a, b| a + b, |x, y| x + y),
        (|a, b| a - b, |x, y| x - y),
        (|a, b| a * b, |x, y| x * y),
        (|a, b| a / b, |x, y| x / y),
        (|a, _| -a, |x, _| -x),
    ];
    let portable_ops: [fn(portable::Repr, portable::Repr) -> portable::Repr; 5] = [
        portable::add,
        portable::sub,
        portable::mul,
        portable::div,
        |a, _| portable::neg(a),
    ];
    for (i, &x) in VALUES.iter().enumerate() {
        let (y, z, w) = (
            VALUES[(i + 1) % 8],
            VALUES[(i + 2) % 8],
            VALUES[(i + 5) % 8],
        );
        let (a, b) = (rt64::Pair::new(x, y), rt64::Pair::new(z, w));
        for ((op, f), p) in ops.iter().zip(portable_ops) {
            let mut row = [0.0; 4];
            op(a, b).store(&mut row, 1);
            let want = [f(x, z), f(y, w)];
            assert_eq!(bits64([row[1], row[2]]), bits64(want));
            assert_eq!(bits64([row[0], row[3]]), [0; 2]);
            let q = p(portable::new(x, y), portable::new(z, w));
            assert_eq!(bits64(portable::lanes(q)), bits64(want));
        }
    }
    let mut row = [1.0; 2];
    rt64::Pair::splat(-0.0).store(&mut row, 0);
    assert_eq!(bits64(row), [(-0.0f64).to_bits(); 2]);
    assert_eq!(portable::splat(3.0), [3.0; 2]);
}

/// The fused forms round once: lane by lane they are `mul_add` of the scalar type, on AVX2 and
/// FMA and on AVX-512F where the CPU has them.
#[cfg(target_arch = "x86_64")]
#[test]
fn fused_forms_round_once() {
    use rt64::{Fma256, Fma512, Fused};
    fn check<F: Fused>() {
        let (a, b, c) = (lanes64(0), lanes64(2), lanes64(7));
        // SAFETY: the caller checked that the CPU has F's instructions.
        let got = unsafe {
            [
                F::mul_add(a, b, c),
                F::mul_sub(a, b, c),
                F::neg_mul_add(a, b, c),
            ]
        };
        let want: [[f64; 8]; 3] = [
            core::array::from_fn(|l| a.0[l].mul_add(b.0[l], c.0[l])),
            core::array::from_fn(|l| a.0[l].mul_add(b.0[l], -c.0[l])),
            core::array::from_fn(|l| (-a.0[l]).mul_add(b.0[l], c.0[l])),
        ];
        for (g, w) in got.iter().zip(want) {
            assert_eq!(bits64(g.0.map(quiet)), bits64(w.map(quiet)));
        }
    }
    fn check32<F: rt32::Fused>() {
        let (a, b, c) = (lanes32(1), lanes32(4), lanes32(5));
        // SAFETY: the caller checked that the CPU has F's instructions.
        let got = unsafe {
            [
                F::mul_add(a, b, c),
                F::mul_sub(a, b, c),
                F::neg_mul_add(a, b, c),
            ]
        };
        let want: [[f32; 16]; 3] = [
            core::array::from_fn(|l| a.0[l].mul_add(b.0[l], c.0[l])),
            core::array::from_fn(|l| a.0[l].mul_add(b.0[l], -c.0[l])),
            core::array::from_fn(|l| (-a.0[l]).mul_add(b.0[l], c.0[l])),
        ];
        for (g, w) in got.iter().zip(want) {
            assert_eq!(bits32(g.0.map(quiet32)), bits32(w.map(quiet32)));
        }
    }
    // The sign of a NaN from a fused operation is the hardware's; software `mul_add` may differ.
    fn quiet(v: f64) -> f64 {
        if v.is_nan() {
            f64::NAN
        } else {
            v
        }
    }
    fn quiet32(v: f32) -> f32 {
        if v.is_nan() {
            f32::NAN
        } else {
            v
        }
    }
    // The frame realignment only aligns; it computes nothing.
    rt64::realign_frame();
    rt32::realign_frame();
    if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
        check::<Fma256>();
        check32::<rt32::Fma256>();
    }
    if is_x86_feature_detected!("avx512f") {
        check::<Fma512>();
        check32::<rt32::Fma512>();
    }
}
