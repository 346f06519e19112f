//! The rolled flat map (`runtime/flat_jets.rs`, the modules above
//! `budget::UNROLLED_FLAT_MAP_MAX_LINKS` links) computes the jets of `flat.rs` bit for bit: the
//! same operations in the same order, at every link count the loops are instantiated for,
//! on moving, degenerate and random trajectories and headings (yaw acceleration, not unit); on
//! `f32`, bit for bit the `f32` evaluation of the trace (what the unrolled `f32` module computes).

use quadcable_codegen::flat::{flat_map, flat_map_len, flat_order, jet_params, JET_PARAMS};
use quadcable_codegen::model::Params;

#[path = "flat_jets/rt32.rs"]
mod rt32;
#[path = "flat_jets/rt64.rs"]
mod rt64;

use rt64::flat_jets;

type V3 = [f64; 3];

/// A small deterministic generator (xorshift64*), uniform in `[-1, 1)`.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let bits = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
        2.0 * (bits as f64 / (1u64 << 53) as f64) - 1.0
    }
}

fn params(n: usize, rng: &mut Rng) -> Params<f64> {
    Params {
        m: 0.5 + 0.4 * rng.next(),
        j: [
            [0.01, 0.001, 0.0],
            [0.001, 0.012, 0.0002],
            [0.0, 0.0002, 0.02],
        ],
        g: 9.81,
        mi: (0..n).map(|_| 0.1 + 0.08 * rng.next()).collect(),
        li: (0..n).map(|_| 0.3 + 0.25 * rng.next()).collect(),
    }
}

/// Payload derivatives of a sum of sinusoids (decaying with the order so that the jets stay
/// finite at 64 links) and a heading with a yaw acceleration, not of unit length.
fn moving(n: usize, rng: &mut Rng) -> (Vec<V3>, [V3; 3]) {
    let (amp, freq, phase) = (
        [0.3 * rng.next(), 0.3 * rng.next(), 0.2 * rng.next()],
        [
            0.9 + 0.3 * rng.next(),
            0.8 + 0.3 * rng.next(),
            0.7 + 0.2 * rng.next(),
        ],
        [rng.next(), rng.next(), rng.next()],
    );
    let payload = (0..=flat_order(n))
        .map(|k| {
            [0, 1, 2].map(|c| {
                let arg = phase[c] + k as f64 * std::f64::consts::FRAC_PI_2;
                let base = if k == 0 { [0.1, -0.2, -1.0][c] } else { 0.0 };
                base + amp[c] * freq[c].powi(k as i32) * arg.sin()
            })
        })
        .collect();
    let b1d = [
        [1.3 * rng.next() + 1.5, rng.next(), 0.2 * rng.next()],
        [rng.next(), rng.next(), 0.1 * rng.next()],
        [rng.next(), rng.next(), 0.3 * rng.next()],
    ];
    (payload, b1d)
}

/// Where field `name` of `flat::JET_PARAMS` starts at `n` links.
fn offset(name: &str, n: usize) -> usize {
    let k = JET_PARAMS.iter().position(|(f, _)| *f == name);
    let k = k.unwrap_or_else(|| panic!("no jet parameter `{name}`"));
    JET_PARAMS[..k].iter().map(|(_, s)| s.len(n)).sum()
}

/// The runtime's parameters from the values of `flat::jet_params` (in either scalar type).
macro_rules! runtime_params {
    ($rt:ident, $v:expr, $n:expr, $k:expr) => {{
        let v = $v;
        let at = |name: &str| offset(name, $n);
        let arr = |name: &str| std::array::from_fn(|i| v[at(name) + i]);
        $rt::flat_jets::JetParams {
            m: v[at("m")],
            j: [0, 1, 2].map(|r| std::array::from_fn(|c| v[at("j") + 3 * r + c])),
            g: v[at("g")],
            mi: arr("mi"),
            li: arr("li"),
            floor2: arr("floor2"),
            thrust_floor2: v[at("thrust_floor2")],
            heading_sine2: v[at("heading_sine2")],
            inv_factorial: std::array::from_fn(|k| v[at("inv_factorial") + k]),
        }
    }};
}

/// The loops at `N` links against `flat::flat_map`, every value compared by its bits.
fn agree<const N: usize, const K: usize>(p: &Params<f64>, payload: &[V3], b1d: &[V3; 3]) {
    let v = jet_params(p);
    assert_eq!(v.len(), offset("inv_factorial", N) + K);
    let jp: flat_jets::JetParams<N, K> = runtime_params!(rt64, &v, N, K);
    let jets: [V3; K] = std::array::from_fn(|k| payload[k]);
    let mut got = vec![f64::NAN; flat_jets::len(N)];
    flat_jets::flat_map(&jp, &jets, b1d, &mut got);
    let want = flat_map(p, payload, b1d).flatten();
    assert_eq!(want.len(), flat_map_len(N));
    for (k, (g, w)) in got.iter().zip(&want).enumerate() {
        assert_eq!(
            g.to_bits(),
            w.to_bits(),
            "n = {N}, value {k}: {g:e} against {w:e} (status {})",
            want[0]
        );
    }
}

/// Every trajectory of the check at `N` links: moving ones, hover, free fall (every link slack),
/// a heading along the thrust and no heading, and zero gravity.
fn cases<const N: usize, const K: usize>(seed: u64) {
    let mut rng = Rng(seed);
    for _ in 0..6 {
        let p = params(N, &mut rng);
        let (payload, b1d) = moving(N, &mut rng);
        agree::<N, K>(&p, &payload, &b1d);
    }
    let p = params(N, &mut rng);
    let mut rest = vec![[0.0; 3]; flat_order(N) + 1];
    rest[0] = [0.4, -0.3, -1.0];
    let e1 = [[1.0, 0.0, 0.0], [0.0; 3], [0.0; 3]];
    agree::<N, K>(&p, &rest, &e1);
    agree::<N, K>(&p, &rest, &[[0.0, 0.0, 1.0], [0.0; 3], [0.0; 3]]);
    agree::<N, K>(&p, &rest, &[[0.0; 3]; 3]);
    let mut fall = rest.clone();
    fall[2] = [0.0, 0.0, p.g];
    agree::<N, K>(&p, &fall, &e1);
    let weightless = Params { g: 0.0, ..p };
    agree::<N, K>(&weightless, &rest, &e1);
}

#[test]
fn the_loops_compute_the_jets_bit_for_bit() {
    cases::<1, 7>(1);
    cases::<2, 9>(2);
    cases::<3, 11>(3);
    cases::<5, 15>(5);
    cases::<8, 21>(8);
    cases::<22, 49>(22);
    cases::<23, 51>(23);
    cases::<40, 85>(40);
    cases::<64, 133>(64);
}

/// On `f32` at `N` links: the loops against the trace evaluated in `f32` (parameters, hoisted
/// values and jets rounded as the emitted `f32` module rounds them).
fn agree_f32<const N: usize, const K: usize>(seed: u64) {
    use quadcable_codegen::budget::Rolling;
    use quadcable_codegen::{system, Options, ScalarType};
    let opts = Options {
        scalar: ScalarType::F32,
        rolling: Rolling::Always,
        ..Options::new(N).only(&["flat_map"])
    };
    let t = system::trace_options(&opts).expect("traces");
    let f = t.function("flat_map").expect("traced");
    let mut rng = Rng(seed);
    for case in 0..8 {
        let p = params(N, &mut rng);
        let (mut payload, b1d) = moving(N, &mut rng);
        if case == 7 {
            payload[2] = [0.0, 0.0, p.g];
        }
        let value = |name: &str| -> f64 {
            let at = |s: &str| -> Vec<usize> {
                s.split(['[', ']']).filter_map(|x| x.parse().ok()).collect()
            };
            let ix = at(name);
            match name.split('[').next().unwrap_or("") {
                "p.m" => p.m,
                "p.g" => p.g,
                "p.j" => p.j[ix[0]][ix[1]],
                "p.mi" => p.mi[ix[0]],
                "p.li" => p.li[ix[0]],
                "jets.payload" => payload[ix[0]][ix[1]],
                "jets.b1d" => b1d[ix[0]][ix[1]],
                // The state and input symbols of the forward dynamics, always traced.
                _ => 0.0,
            }
        };
        let values: Vec<f64> = t.graph.symbols().iter().map(|s| value(&s.name)).collect();
        let v = t.graph.eval_as::<f32>(&f.jet_params, &values);
        let want = t.graph.eval_as::<f32>(&f.outputs, &values);
        let v: Vec<f32> = v.iter().map(|&x| x as f32).collect();
        let jp: rt32::flat_jets::JetParams<N, K> = runtime_params!(rt32, &v, N, K);
        let round = |a: V3| a.map(|x| x as f32);
        let jets: [[f32; 3]; K] = std::array::from_fn(|k| round(payload[k]));
        let mut got = vec![f32::NAN; rt32::flat_jets::len(N)];
        rt32::flat_jets::flat_map(&jp, &jets, &b1d.map(round), &mut got);
        for (k, (g, w)) in got.iter().zip(&want).enumerate() {
            // IEEE leaves the sign of a NaN result unspecified (x86 gives the negative one).
            let same = g.to_bits() == (*w as f32).to_bits() || (g.is_nan() && w.is_nan());
            assert!(
                same,
                "f32, n = {N}, case {case}, value {k}: {g:e} against {w:e}"
            );
        }
    }
}

#[test]
fn the_f32_loops_compute_the_f32_trace_bit_for_bit() {
    agree_f32::<1, 7>(11);
    agree_f32::<3, 11>(13);
    agree_f32::<8, 21>(18);
    agree_f32::<23, 51>(23);
}
