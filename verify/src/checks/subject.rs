//! What a check runs: the [`Subject`] under test, the natural scales of its outputs, and the
//! deterministic case sets.

use proptest::strategy::{Strategy, ValueTree};
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

use super::control::ControlOutput;
use crate::linear::feedback::{AttitudeGains, Gains};
use crate::model::{Input, Params, State};
use crate::strategies;

/// An implementation of the dynamics under test, in the generated crate's slice layouts.
pub trait Subject {
    /// Number of links it is specialized for.
    fn links(&self) -> usize;
    /// `[xdd, Omega_dot, omega_dot_i, qdd_i, T_i]`.
    fn accel(&self, p: &Params, s: &State, u: &Input) -> Result<Vec<f64>, String>;
    /// `(d accel / d state-tangent, d accel / d input)`, row-major.
    fn jacobians(&self, p: &Params, s: &State, u: &Input) -> Result<(Vec<f64>, Vec<f64>), String>;
    /// `(A, B)` of the linearized error dynamics, row-major.
    fn linearize(&self, p: &Params, s: &State, u: &Input) -> Result<(Vec<f64>, Vec<f64>), String>;
}

/// A flat map and tracking controller under test (the generated `flat_map_slice` and
/// `track_slice`, the interpreter's `evaluate_flat_map` and `evaluate_track`, the `f32` module).
pub trait FlatSubject {
    /// Number of links it is specialized for.
    fn links(&self) -> usize;
    /// Unit roundoff of its arithmetic (`f64::EPSILON / 2` or `f32::EPSILON / 2`).
    fn unit_roundoff(&self) -> f64 {
        f64::EPSILON / 2.0
    }
    /// The flat map of the payload jet `payload` (`3 (2n + 5)` numbers `[x_n, x_n', ...]`) and
    /// the heading jet `b1d` (nine) in the `56 + 19n` layout of `flat_map_slice` (`verify::flat`),
    /// its status in `[0]`: a degeneracy is `Ok` with a nonzero status, an error is a refused
    /// call.
    fn flat_map(&self, p: &Params, payload: &[f64], b1d: &[f64]) -> Result<Vec<f64>, String>;
    /// The tracking controller at state `s` for the flat reference slice `reference`
    /// (`30 + 12n`, `verify::flat::reference_layout`), with the outputs of the set-point
    /// controller ([`ControlOutput`], the `CONTROL_LEN` layout decoded).
    fn track(
        &self,
        p: &Params,
        gains: &Gains,
        att: &AttitudeGains,
        reference: &[f64],
        s: &State,
    ) -> Result<ControlOutput, String>;
}

/// Natural scale of each output row: `g` for `xdd`, `1 rad/s^2` for `Omega_dot`, `g / l_i` for
/// the link terms, `g sum m_i` for tensions (errors are measured against `max(|ref|, scale)`).
pub fn natural_scales(p: &Params) -> Vec<f64> {
    let n = p.links();
    let mut s = vec![p.g.max(1.0); 3];
    s.extend([1.0; 3]);
    for _ in 0..2 {
        for i in 0..n {
            s.extend([p.g.max(1.0) / p.li[i]; 3]);
        }
    }
    let total: f64 = p.mi.iter().sum();
    s.extend(std::iter::repeat_n(p.g.max(1.0) * total, n));
    s
}

/// Deterministic cases for `n` links: generic, nearly folded and equilibrium states.
pub fn sample_cases(n: usize, count: usize, seed: u64) -> Vec<(Params, State, Input)> {
    draw(strategies::case(n..=n), n, count, seed, 0)
}

/// Deterministic nearly folded cases for `n` links: parameters from [`strategies::params_n`],
/// states from [`strategies::near_folded_state`] (every `q_{i+1}` within 1e-3 to 0.1 rad of
/// `-q_i`; generic for `n = 1`), inputs from [`strategies::input_for`]. A stream of its own: the
/// cases are not those of [`sample_cases`] with the same seed.
pub fn near_folded_cases(n: usize, count: usize, seed: u64) -> Vec<(Params, State, Input)> {
    let strategy = strategies::params_n(n).prop_flat_map(move |p| {
        (strategies::near_folded_state(n), strategies::input_for(&p))
            .prop_map(move |(s, u)| (p.clone(), s, u))
    });
    draw(strategy, n, count, seed, 1)
}

/// `count` values of `strategy` from the ChaCha stream keyed by `(seed, n, stream)`.
pub fn draw<S: Strategy>(
    strategy: S,
    n: usize,
    count: usize,
    seed: u64,
    stream: u64,
) -> Vec<S::Value> {
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    bytes[8..16].copy_from_slice(&(n as u64).to_le_bytes());
    bytes[16..24].copy_from_slice(&stream.to_le_bytes());
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &bytes);
    let mut runner = TestRunner::new_with_rng(Config::default(), rng);
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        match strategy.new_tree(&mut runner) {
            Ok(tree) => out.push(tree.current()),
            Err(_) => break,
        }
    }
    out
}
