//! Checks of the functions of a module that need no independent reference, the ones a user's
//! declared function gets ([`crate::declare`]): a library call a downstream crate's tests run
//! on its compiled module, and `quadcable verify` on the project's own declared functions.
//!
//! For every function, on cases drawn from each input's declared domain:
//!
//! - `emitted = trace`: the compiled function against the interpreter of its trace evaluated
//!   with every operation in the module's scalar type ([`crate::interp::evaluate_function_as`]):
//!   the emitted code performs the same IEEE operations on the same operands (Rust does not
//!   contract `a * b + c`; `sqrt`, `sin`, `cos` come from `libm` in both), so the tolerance is
//!   0 ulp: bit for bit;
//! - `finite`: every compiled output is finite;
//! - for a function's tangent Jacobian (`name_jacobian`), `jacobian`: the Jacobian (interpreted
//!   in `f64`; the compiled one is the interpretation bit for bit by the row above) against
//!   Richardson-extrapolated central differences of the function on the manifold chart of
//!   docs/generator.md, moved by exponentials and read back by logarithms written here, apart
//!   from the trace's symbolic seeds. Error model: with steps `h` and `h/2`
//!   ([`RICHARDSON_STEP`]) the extrapolation's truncation is `O(h^4)` (`1e-12` times the fifth
//!   derivative) and its rounding `u |F| / h` (`1e-13 |F|`); [`JACOBIAN_TOL`] (relative to the
//!   larger of 1 and the entry's row scale) leaves four orders of magnitude above both.
//!
//! Domains: the parameters about a quadrotor of 0.5 to 1.5 kg with links of 10 to 200 g and 0.1
//! to 0.5 m; states anywhere on the manifold (any attitude, link directions on the whole sphere,
//! `|v|`, `|Omega|`, `|omega_i|` up to 2); thrust 0.5 to 1.5 times the weight and moments up to
//! 0.05 N m; positive gains; set points within 2 m with headings of any direction off `e3`;
//! payload jets of random smooth paths and heading jets whose second derivative has a component
//! across the heading (yaw acceleration) and whose length is not 1; references from the flat map
//! of such jets; a number uniformly in its declared interval.

use crate::interp::evaluate_function_as;
use crate::layout::{self, Part, PartKind};
use crate::spec::{Arg, Catalog, FunctionSpec};
use crate::system::Traced;
use crate::{GenError, Options, ScalarType};

/// Central-difference step of the Jacobian check, in tangent coordinates (and its half).
pub const RICHARDSON_STEP: f64 = 1e-3;
/// Tolerance of the Jacobian check, relative to the larger of 1 and the row's largest entry.
pub const JACOBIAN_TOL: f64 = 1e-8;

/// A compiled module's functions called through slices (its `FUNCTIONS` table, the values
/// widened to `f64`; [`crate::module_call`] makes one): `(name, inputs, outputs)`. A status
/// that is not ok is not an error here: the outputs are written.
pub type Call<'a> = dyn Fn(&str, &[&[f64]], &mut [&mut [f64]]) -> Result<(), String> + 'a;

/// How many cases, from which seed, for a module of which scalar type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Config {
    /// Cases per function.
    pub cases: usize,
    /// Seed of the case generator.
    pub seed: u64,
}

impl Config {
    /// `cases` cases from `seed`.
    pub fn new(cases: usize, seed: u64) -> Config {
        Config { cases, seed }
    }
}

impl Default for Config {
    /// 16 cases from seed 1.
    fn default() -> Config {
        Config::new(16, 1)
    }
}

/// One check of one function.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// The function.
    pub function: String,
    /// The check: `emitted = trace`, `finite` or `jacobian`.
    pub check: &'static str,
    /// The number of links.
    pub n: usize,
    /// The cases run.
    pub cases: usize,
    /// The worst error (ulps for `emitted = trace`, non-finite outputs for `finite`, relative
    /// error for `jacobian`).
    pub worst: f64,
    /// The median of the per-case errors.
    pub median: f64,
    /// The tolerance.
    pub tolerance: f64,
    /// Whether every case is within it.
    pub passed: bool,
    /// The first failure: case, entry and values.
    pub failure: Option<String>,
}

/// The rows of a run of [`check_functions`].
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// One row per function and check.
    pub rows: Vec<Row>,
}

impl Report {
    /// Whether every row passed.
    pub fn passed(&self) -> bool {
        self.rows.iter().all(|r| r.passed)
    }
}

impl std::fmt::Display for Report {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for r in &self.rows {
            writeln!(
                f,
                "{:<4} {:<28} {:<16} n = {:<2} {:>4} cases  worst {:.3e}  median {:.3e}  tol {:.1e}{}",
                if r.passed { "ok" } else { "FAIL" },
                r.function,
                r.check,
                r.n,
                r.cases,
                r.worst,
                r.median,
                r.tolerance,
                r.failure
                    .as_ref()
                    .map_or(String::new(), |x| format!("  ({x})"))
            )?;
        }
        Ok(())
    }
}

/// The checks of the functions the options declare ([`Options::declared`]) and of their
/// Jacobians, on the compiled module `call` (generated with these options).
pub fn check_declared(opts: &Options, call: &Call, config: &Config) -> Result<Report, GenError> {
    let mut names = Vec::new();
    for d in &opts.declared {
        names.push(d.name().to_string());
        names.extend(d.jacobian_name());
    }
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    check_functions(opts, &names, call, config)
}

/// The checks of the functions `names` of the module the options generate, compiled as `call`.
pub fn check_functions(
    opts: &Options,
    names: &[&str],
    call: &Call,
    config: &Config,
) -> Result<Report, GenError> {
    check_traced(opts, names, call, config, &|o| {
        crate::system::trace_options(o)
    })
}

/// [`check_functions`] on traces with a seeded fault (`faults` feature: the checks of the checks).
#[cfg(feature = "faults")]
pub fn check_functions_with_fault(
    opts: &Options,
    names: &[&str],
    call: &Call,
    config: &Config,
    fault: crate::Fault,
) -> Result<Report, GenError> {
    check_traced(opts, names, call, config, &|o| {
        crate::system::trace_options_with_fault(o, fault)
    })
}

/// A trace of the options.
type Tracer<'a> = dyn Fn(&Options) -> Result<Traced, GenError> + 'a;

fn check_traced(
    opts: &Options,
    names: &[&str],
    call: &Call,
    config: &Config,
    tracer: &Tracer,
) -> Result<Report, GenError> {
    let n = opts.links;
    let mut rows = Vec::new();
    for &name in names {
        // A trace of the function alone (and its base, for a Jacobian): a small graph.
        let base = name.strip_suffix("_jacobian").map(str::to_string);
        let mut only = vec![name.to_string()];
        only.extend(base.clone());
        // References are drawn from the flat map of random jets.
        let reads_reference = |f: &FunctionSpec| f.args.contains(&Arg::record("Reference"));
        let spec = Options {
            functions: Some(only.clone()),
            ..opts.clone()
        }
        .catalog()?;
        if spec.functions.iter().any(reads_reference) {
            only.push("flat_map".to_string());
        }
        let traced = tracer(&Options {
            functions: Some(only),
            ..opts.clone()
        })?;
        let f = traced
            .catalog
            .function(name)
            .ok_or_else(|| GenError::UnknownFunction(name.to_string()))?
            .clone();
        let cases = draw_cases(&traced, &f, opts, config);
        rows.extend(emitted_rows(&traced, &f, opts, &cases, call));
        if let Some(base) = base.as_deref().and_then(|b| traced.catalog.function(b)) {
            rows.push(jacobian_row(&traced, base, &f, &cases, n));
        }
    }
    Ok(Report { rows })
}

/// `emitted = trace` and `finite` of `f`.
fn emitted_rows(
    t: &Traced,
    f: &FunctionSpec,
    opts: &Options,
    cases: &[Vec<Vec<f64>>],
    call: &Call,
) -> Vec<Row> {
    let n = t.n;
    let outputs = layout::outputs(&t.catalog, f);
    let mut ulps = Vec::new();
    let mut nonfinite = Vec::new();
    let (mut failure, mut finite_failure) = (None, None);
    for (k, case) in cases.iter().enumerate() {
        let inputs: Vec<&[f64]> = case.iter().map(Vec::as_slice).collect();
        let want = match evaluate_function_as(t, &f.name, &inputs, opts.scalar) {
            Ok(w) => w,
            Err(e) => {
                failure.get_or_insert(format!("case {k}: the interpreter refused it: {e}"));
                ulps.push(f64::INFINITY);
                continue;
            }
        };
        let mut got: Vec<Vec<f64>> = outputs
            .iter()
            .map(|p| vec![f64::NAN; p.len(&t.catalog, n)])
            .collect();
        // A baked module takes no parameters.
        let compiled_inputs = if opts.baked.is_some() {
            &inputs[1..]
        } else {
            &inputs[..]
        };
        let mut refs: Vec<&mut [f64]> = got.iter_mut().map(Vec::as_mut_slice).collect();
        if let Err(e) = call(&f.name, compiled_inputs, &mut refs) {
            failure.get_or_insert(format!("case {k}: the compiled call failed: {e}"));
            ulps.push(f64::INFINITY);
            continue;
        }
        let mut worst = 0.0f64;
        let mut bad = 0;
        for (p, (g, w)) in outputs.iter().zip(got.iter().zip(&want)) {
            for (i, (a, b)) in g.iter().zip(w).enumerate() {
                if !a.is_finite() {
                    bad += 1;
                    finite_failure.get_or_insert(format!("case {k}: {}[{i}] = {a}", p.slice.name));
                }
                let d = ulp_distance(*a, *b, opts.scalar);
                if d > worst {
                    worst = d;
                    if d > 0.0 && failure.is_none() {
                        failure = Some(format!(
                            "case {k}: {}[{i}]: compiled {a:e}, trace {b:e}",
                            p.slice.name
                        ));
                    }
                }
            }
        }
        ulps.push(worst);
        nonfinite.push(bad as f64);
    }
    vec![
        row(&f.name, "emitted = trace", n, &ulps, 0.0, failure),
        row(&f.name, "finite", n, &nonfinite, 0.0, finite_failure),
    ]
}

/// The distance of `a` and `b` in units in the last place of `scalar` (0 when the bits are equal,
/// infinite when one is NaN and the other not).
fn ulp_distance(a: f64, b: f64, scalar: ScalarType) -> f64 {
    if a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()) {
        return 0.0;
    }
    if !(a.is_finite() && b.is_finite()) {
        return f64::INFINITY;
    }
    let key = |x: f64| -> i64 {
        match scalar {
            ScalarType::F64 => {
                let i = x.to_bits() as i64;
                if i < 0 {
                    i64::MIN - i
                } else {
                    i
                }
            }
            ScalarType::F32 => {
                let i = (x as f32).to_bits() as i32;
                i64::from(if i < 0 { i32::MIN - i } else { i })
            }
        }
    };
    (key(a) - key(b)).unsigned_abs() as f64
}

fn row(
    function: &str,
    check: &'static str,
    n: usize,
    errors: &[f64],
    tolerance: f64,
    failure: Option<String>,
) -> Row {
    let mut sorted: Vec<f64> = errors.to_vec();
    sorted.sort_by(f64::total_cmp);
    let worst = sorted.last().copied().unwrap_or(f64::NAN);
    let median = sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN);
    let passed = !errors.is_empty() && errors.iter().all(|e| *e <= tolerance);
    Row {
        function: function.to_string(),
        check,
        n,
        cases: errors.len(),
        worst,
        median,
        tolerance,
        passed,
        failure: if passed { None } else { failure },
    }
}

/// `jacobian`: the interpreted Jacobian `jac` of `base` against Richardson differences of `base`.
fn jacobian_row(
    t: &Traced,
    base: &FunctionSpec,
    jac: &FunctionSpec,
    cases: &[Vec<Vec<f64>>],
    n: usize,
) -> Row {
    let catalog = &t.catalog;
    let parts = layout::inputs(catalog, base, true);
    let mut errors = Vec::new();
    let mut failure = None;
    for (k, case) in cases.iter().enumerate() {
        let inputs: Vec<&[f64]> = case.iter().map(Vec::as_slice).collect();
        let Ok(j) = crate::interp::evaluate_function(t, &jac.name, &inputs) else {
            errors.push(f64::INFINITY);
            failure.get_or_insert(format!("case {k}: the interpreter refused the Jacobian"));
            continue;
        };
        // The column blocks: the state's tangent, then the input's.
        let blocks: Vec<usize> = parts
            .iter()
            .enumerate()
            .filter(|(_, p)| matches!(p.slice.name.as_str(), "state" | "input"))
            .map(|(i, _)| i)
            .collect();
        let f0 = match base_values(t, base, &inputs) {
            Some(v) => v,
            None => {
                errors.push(f64::INFINITY);
                continue;
            }
        };
        let rows = j.first().map_or(0, |b| b.len()) / tangent_len(&parts[blocks[0]], n).max(1);
        let mut worst = 0.0f64;
        for (block, &pi) in blocks.iter().enumerate() {
            let width = tangent_len(&parts[pi], n);
            for c in 0..width {
                let column = |h: f64| -> Option<Vec<f64>> {
                    let (plus, minus) = (
                        moved(case, &parts, pi, c, h, n),
                        moved(case, &parts, pi, c, -h, n),
                    );
                    let p: Vec<&[f64]> = plus.iter().map(Vec::as_slice).collect();
                    let m: Vec<&[f64]> = minus.iter().map(Vec::as_slice).collect();
                    let (fp, fm) = (base_values(t, base, &p)?, base_values(t, base, &m)?);
                    let (cp, cm) = (
                        chart(base, catalog, &f0, &fp, n),
                        chart(base, catalog, &f0, &fm, n),
                    );
                    Some(
                        cp.iter()
                            .zip(&cm)
                            .map(|(a, b)| (a - b) / (2.0 * h))
                            .collect(),
                    )
                };
                let (Some(d1), Some(d2)) = (column(RICHARDSON_STEP), column(RICHARDSON_STEP / 2.0))
                else {
                    worst = f64::INFINITY;
                    continue;
                };
                for r in 0..rows {
                    let richardson = (4.0 * d2[r] - d1[r]) / 3.0;
                    let entry = j[block][r * width + c];
                    let scale = j[block][r * width..(r + 1) * width]
                        .iter()
                        .fold(1.0f64, |m, x| m.max(x.abs()));
                    let e = (entry - richardson).abs() / scale;
                    if e > worst {
                        worst = e;
                        if e > JACOBIAN_TOL && failure.is_none() {
                            failure = Some(format!(
                                "case {k}: {}[{r}][{c}] = {entry:e}, Richardson {richardson:e}",
                                jac.name
                            ));
                        }
                    }
                }
            }
        }
        errors.push(worst);
    }
    row(&jac.name, "jacobian", n, &errors, JACOBIAN_TOL, failure)
}

/// Tangent coordinates of an input part: the state's `12 + 4 n`, the input's 4.
fn tangent_len(p: &Part, n: usize) -> usize {
    match p.slice.name.as_str() {
        "state" => 12 + 4 * n,
        _ => 4,
    }
}

/// The outputs of `base` at `inputs`, one flat vector (its records in layout order).
fn base_values(t: &Traced, base: &FunctionSpec, inputs: &[&[f64]]) -> Option<Vec<f64>> {
    crate::interp::evaluate_function(t, &base.name, inputs)
        .ok()
        .map(|v| v.concat())
}

/// The case `case` with input part `pi` moved along its tangent coordinate `c` by `h`.
fn moved(
    case: &[Vec<f64>],
    parts: &[Part],
    pi: usize,
    c: usize,
    h: f64,
    n: usize,
) -> Vec<Vec<f64>> {
    let mut out = case.to_vec();
    let mut d = vec![0.0; tangent_len(&parts[pi], n)];
    d[c] = h;
    if parts[pi].slice.name == "state" {
        out[pi] = retract(&case[pi], &d, n);
    } else {
        for (x, dx) in out[pi].iter_mut().zip(&d) {
            *x += dx;
        }
    }
    out
}

type V3 = [f64; 3];

fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn axpy(a: f64, x: V3, y: V3) -> V3 {
    [a * x[0] + y[0], a * x[1] + y[1], a * x[2] + y[2]]
}

/// `exp(hat(w)) v` by Rodrigues' formula, in `f64`.
fn rotate(w: V3, v: V3) -> V3 {
    let t = dot(w, w).sqrt();
    if t == 0.0 {
        return v;
    }
    let k = [w[0] / t, w[1] / t, w[2] / t];
    let kv = cross(k, v);
    let kkv = cross(k, kv);
    axpy(t.sin(), kv, axpy(1.0 - t.cos(), kkv, v))
}

/// The basis `(b1, b2)` of the plane normal to a unit `q` (docs/generator.md), written here
/// again from the documented formulas.
fn basis(q: V3) -> (V3, V3) {
    if q[2] >= 0.0 {
        let c = 1.0 / (1.0 + q[2]);
        (
            [1.0 - q[0] * q[0] * c, -q[0] * q[1] * c, -q[0]],
            [-q[0] * q[1] * c, 1.0 - q[1] * q[1] * c, -q[1]],
        )
    } else {
        let c = 1.0 / (1.0 - q[2]);
        (
            [1.0 - q[0] * q[0] * c, -q[0] * q[1] * c, q[0]],
            [q[0] * q[1] * c, q[1] * q[1] * c - 1.0, -q[1]],
        )
    }
}

fn v3(s: &[f64], k: usize) -> V3 {
    [s[k], s[k + 1], s[k + 2]]
}

/// The state `s` (flat) moved by the tangent vector `d` through the chart: `x + dx`, `v + dv`,
/// `R exp(hat(eta))`, `Omega + dOmega`, `(exp(hat(xi)) q_i, exp(hat(xi)) (omega_i + w))`.
fn retract(s: &[f64], d: &[f64], n: usize) -> Vec<f64> {
    let mut out = s.to_vec();
    for k in 0..3 {
        out[k] += d[k];
        out[3 + k] += d[3 + k];
        out[15 + k] += d[9 + k];
    }
    // Rows of R exp(hat(eta)): row r is exp(-hat(eta)) applied to r.
    let eta = v3(d, 6);
    let minus = [-eta[0], -eta[1], -eta[2]];
    for row in 0..3 {
        let r = rotate(minus, v3(s, 6 + 3 * row));
        out[6 + 3 * row..9 + 3 * row].copy_from_slice(&r);
    }
    for i in 0..n {
        let (q, w) = (v3(s, 18 + 3 * i), v3(s, 18 + 3 * n + 3 * i));
        let (b1, b2) = basis(q);
        let xi = axpy(
            d[12 + 2 * i],
            b1,
            [
                d[13 + 2 * i] * b2[0],
                d[13 + 2 * i] * b2[1],
                d[13 + 2 * i] * b2[2],
            ],
        );
        let dw = axpy(
            d[12 + 2 * n + 2 * i],
            b1,
            [
                d[13 + 2 * n + 2 * i] * b2[0],
                d[13 + 2 * n + 2 * i] * b2[1],
                d[13 + 2 * n + 2 * i] * b2[2],
            ],
        );
        let q2 = rotate(xi, q);
        let w2 = rotate(xi, axpy(1.0, w, dw));
        out[18 + 3 * i..21 + 3 * i].copy_from_slice(&q2);
        out[18 + 3 * n + 3 * i..21 + 3 * n + 3 * i].copy_from_slice(&w2);
    }
    out
}

/// The coordinates of the outputs `f` relative to the outputs `f0`: a state output in the
/// chart at `f0` (`log(R0^T R)`, the rotation vector from `q0` to `q`, `exp(-hat(xi)) omega -
/// omega0` in the basis at `q0`), every other output as a difference.
fn chart(base: &FunctionSpec, catalog: &Catalog, f0: &[f64], f: &[f64], n: usize) -> Vec<f64> {
    let Some(record) = catalog.record(&base.output) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let mut at = 0;
    for field in &record.fields {
        let len = catalog.len(&field.ty, n);
        let (a, b) = (&f0[at..at + len], &f[at..at + len]);
        at += len;
        if field.ty != crate::spec::Ty::record("State") {
            out.extend(a.iter().zip(b).map(|(x, y)| y - x));
            continue;
        }
        for k in 0..6 {
            out.push(b[k] - a[k]);
        }
        // R0^T R.
        let m = |s: &[f64], r: usize, c: usize| s[6 + 3 * r + c];
        let mut rel = [[0.0; 3]; 3];
        for (r, row) in rel.iter_mut().enumerate() {
            for (c, x) in row.iter_mut().enumerate() {
                *x = (0..3).map(|k| m(a, k, r) * m(b, k, c)).sum();
            }
        }
        out.extend(log_so3(&rel));
        for k in 15..18 {
            out.push(b[k] - a[k]);
        }
        let mut rates = Vec::new();
        for i in 0..n {
            let (q0, q) = (v3(a, 18 + 3 * i), v3(b, 18 + 3 * i));
            let (w0, w) = (v3(a, 18 + 3 * n + 3 * i), v3(b, 18 + 3 * n + 3 * i));
            let axis = cross(q0, q);
            let s = dot(axis, axis).sqrt();
            let angle = s.atan2(dot(q0, q));
            let xi = if s == 0.0 {
                [0.0; 3]
            } else {
                [
                    axis[0] * angle / s,
                    axis[1] * angle / s,
                    axis[2] * angle / s,
                ]
            };
            let (b1, b2) = basis(q0);
            out.push(dot(b1, xi));
            out.push(dot(b2, xi));
            let back = rotate([-xi[0], -xi[1], -xi[2]], w);
            let dw = [back[0] - w0[0], back[1] - w0[1], back[2] - w0[2]];
            rates.push(dot(b1, dw));
            rates.push(dot(b2, dw));
        }
        out.extend(rates);
    }
    out
}

/// The rotation vector of a rotation near the identity (`|w| < pi / 2`).
fn log_so3(r: &[[f64; 3]; 3]) -> V3 {
    let v = [
        0.5 * (r[2][1] - r[1][2]),
        0.5 * (r[0][2] - r[2][0]),
        0.5 * (r[1][0] - r[0][1]),
    ];
    let s = dot(v, v).sqrt();
    let c = 0.5 * (r[0][0] + r[1][1] + r[2][2] - 1.0);
    let angle = s.atan2(c);
    if s == 0.0 {
        v
    } else {
        [v[0] * angle / s, v[1] * angle / s, v[2] * angle / s]
    }
}

/// SplitMix64: a deterministic stream of numbers for the cases.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[lo, hi)`.
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next() >> 11) as f64 / (1u64 << 53) as f64)
    }

    /// A vector uniform in the ball of radius `r`... close enough: each component in `[-r, r]`.
    fn vector(&mut self, r: f64) -> V3 {
        [
            self.uniform(-r, r),
            self.uniform(-r, r),
            self.uniform(-r, r),
        ]
    }

    /// A unit vector, uniform on the sphere.
    fn unit(&mut self) -> V3 {
        loop {
            let v = self.vector(1.0);
            let s = dot(v, v);
            if s > 1e-4 && s <= 1.0 {
                let s = s.sqrt();
                return [v[0] / s, v[1] / s, v[2] / s];
            }
        }
    }
}

/// The cases of `f`: its inputs in slice order (the parameters first), drawn from their domains.
fn draw_cases(t: &Traced, f: &FunctionSpec, opts: &Options, config: &Config) -> Vec<Vec<Vec<f64>>> {
    let n = t.n;
    let mut rng = Rng(config.seed ^ (n as u64).wrapping_mul(0x2545_F491_4F6C_DD1D));
    let parts = layout::inputs(&t.catalog, f, true);
    (0..config.cases)
        .map(|_| {
            let params = match &opts.baked {
                Some(b) => {
                    let mut p = vec![b.m];
                    p.extend(b.j.iter().flatten());
                    p.push(b.g);
                    p.extend(&b.mi);
                    p.extend(&b.li);
                    p
                }
                None => draw_params(&mut rng, n),
            };
            parts
                .iter()
                .map(|p| match p.slice.name.as_str() {
                    "params" => params.clone(),
                    _ => draw_part(&mut rng, t, f, p, &params, n),
                })
                .collect()
        })
        .collect()
}

fn draw_params(rng: &mut Rng, n: usize) -> Vec<f64> {
    let (a, b, c) = (
        rng.uniform(0.004, 0.02),
        rng.uniform(0.004, 0.02),
        rng.uniform(0.008, 0.03),
    );
    let (xy, xz) = (rng.uniform(-2e-4, 2e-4), rng.uniform(-2e-4, 2e-4));
    let mut p = vec![
        rng.uniform(0.5, 1.5),
        a,
        xy,
        xz,
        xy,
        b,
        0.0,
        xz,
        0.0,
        c,
        9.81,
    ];
    p.extend((0..n).map(|_| rng.uniform(0.01, 0.2)));
    p.extend((0..n).map(|_| rng.uniform(0.1, 0.5)));
    p
}

/// A flat state anywhere on the manifold.
fn draw_state(rng: &mut Rng, n: usize) -> Vec<f64> {
    let mut s = Vec::with_capacity(18 + 6 * n);
    s.extend(rng.vector(2.0));
    s.extend(rng.vector(2.0));
    // R from a random unit quaternion.
    let (w, x, y, z) = loop {
        let q = [
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
        ];
        let s2: f64 = q.iter().map(|v| v * v).sum();
        if s2 > 1e-4 && s2 <= 1.0 {
            let s = s2.sqrt();
            break (q[0] / s, q[1] / s, q[2] / s, q[3] / s);
        }
    };
    s.extend([
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    ]);
    s.extend(rng.vector(2.0));
    let qs: Vec<V3> = (0..n).map(|_| rng.unit()).collect();
    for q in &qs {
        s.extend(q);
    }
    for q in &qs {
        let r = rng.vector(2.0);
        s.extend(cross(*q, r).map(|v| v / 1.8));
    }
    s
}

/// Payload jets of a smooth path (orders `0..=2n+4`, each a tenth of the one before) and heading
/// jets `b1d, b1d', b1d''` of length 0.5 to 2 off `e3`, with `b1d''` across `b1d`.
fn draw_jets(rng: &mut Rng, n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut payload = Vec::new();
    for k in 0..=crate::flat::flat_order(n) {
        let scale = if k == 0 {
            1.0
        } else {
            0.5 * 0.3f64.powi(k as i32 - 1)
        };
        payload.extend(rng.vector(scale));
    }
    let heading = loop {
        let h = rng.unit();
        if h[2].abs() < 0.7 {
            break h;
        }
    };
    let len = rng.uniform(0.5, 2.0);
    let mut b1d: Vec<f64> = heading.iter().map(|v| v * len).collect();
    b1d.extend(rng.vector(0.5));
    let across = cross([0.0, 0.0, 1.0], heading);
    let yaw = rng.uniform(-1.0, 1.0);
    let r = rng.vector(0.2);
    b1d.extend([
        r[0] + yaw * across[0],
        r[1] + yaw * across[1],
        r[2] + yaw * across[2],
    ]);
    (payload, b1d)
}

fn draw_part(
    rng: &mut Rng,
    t: &Traced,
    f: &FunctionSpec,
    p: &Part,
    params: &[f64],
    n: usize,
) -> Vec<f64> {
    let weight = (params[0] + params[11..11 + n].iter().sum::<f64>()) * params[10];
    match (p.slice.name.as_str(), &p.kind) {
        ("state", _) => draw_state(rng, n),
        ("input", _) => {
            let mut u = vec![rng.uniform(0.5, 1.5) * weight];
            u.extend(rng.vector(0.05));
            u
        }
        ("gains", _) => {
            let mut g = vec![rng.uniform(2.0, 20.0), rng.uniform(1.0, 8.0)];
            g.extend((0..2 * n).map(|_| rng.uniform(0.1, 2.0)));
            g.extend([rng.uniform(2.0, 20.0), rng.uniform(0.5, 5.0)]);
            g
        }
        ("target", _) => {
            let mut x = rng.vector(2.0).to_vec();
            let h = loop {
                let h = rng.unit();
                if h[2].abs() < 0.9 {
                    break h;
                }
            };
            x.extend(h);
            x
        }
        ("payload", _) => draw_jets(rng, n).0,
        ("b1d", _) => draw_jets(rng, n).1,
        ("reference", _) => {
            // The flat map's reference of random jets, when the trace has the flat map;
            // else random jets of the reference's layout about hover.
            let (payload, b1d) = draw_jets(rng, n);
            let len = crate::flat::reference_len(n);
            if t.function("flat_map").is_some() {
                if let Ok(out) =
                    crate::interp::evaluate_function(t, "flat_map", &[params, &payload, &b1d])
                {
                    let flat = out.concat();
                    return flat[26 + 7 * n..26 + 7 * n + len].to_vec();
                }
            }
            let mut r = vec![0.0; len];
            for (k, x) in r.iter_mut().enumerate() {
                *x = rng.uniform(-0.2, 0.2) / (1 + k % 12) as f64;
            }
            for i in 0..n {
                r[12 + 12 * i + 2] = 1.0;
            }
            r[12 + 12 * n + 2] = -weight;
            r[21 + 12 * n..24 + 12 * n].copy_from_slice(&b1d[..3]);
            r
        }
        (name, PartKind::Real) => {
            let domain = f
                .args
                .iter()
                .find_map(|a| match a {
                    Arg::Real(x, _, d) if x == name => Some(*d),
                    _ => None,
                })
                .unwrap_or((0.0, 1.0));
            vec![rng.uniform(domain.0, domain.1)]
        }
        (_, PartKind::Slice(ty)) => (0..t.catalog.len(ty, n))
            .map(|_| rng.uniform(-1.0, 1.0))
            .collect(),
    }
}

/// A [`Call`] over a module's `FUNCTIONS` table (a module emitted by
/// [`crate::generate`], included in the caller's crate): the values converted to the module's
/// `Real` and back, a status that is not ok accepted (the outputs are written).
///
/// ```ignore
/// let call = quadcable_codegen::module_call!(my_crate::dynamics);
/// let report = quadcable_codegen::check::check_declared(&options, &call, &Default::default())?;
/// ```
#[macro_export]
macro_rules! module_call {
    ($m:path) => {
        |name: &str,
         inputs: &[&[f64]],
         outputs: &mut [&mut [f64]]|
         -> ::core::result::Result<(), ::std::string::String> {
            use $m as module;
            let f = module::FUNCTIONS
                .iter()
                .find(|f| f.name == name)
                .ok_or_else(|| ::std::format!("the module has no function `{name}`"))?;
            let ins: ::std::vec::Vec<::std::vec::Vec<module::Real>> = inputs
                .iter()
                .map(|s| s.iter().map(|&x| x as module::Real).collect())
                .collect();
            let ins: ::std::vec::Vec<&[module::Real]> = ins.iter().map(|v| v.as_slice()).collect();
            let mut outs: ::std::vec::Vec<::std::vec::Vec<module::Real>> = outputs
                .iter()
                .map(|s| ::std::vec![0.0 as module::Real; s.len()])
                .collect();
            let mut refs: ::std::vec::Vec<&mut [module::Real]> =
                outs.iter_mut().map(|v| v.as_mut_slice()).collect();
            match (f.call)(&ins, &mut refs) {
                Ok(()) | Err(module::CallError::Status(_)) => {}
                Err(e) => return Err(::std::format!("{e:?}")),
            }
            for (dst, src) in outputs.iter_mut().zip(&outs) {
                for (d, s) in dst.iter_mut().zip(src) {
                    *d = f64::from(*s);
                }
            }
            Ok(())
        }
    };
}
