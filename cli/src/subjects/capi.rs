//! The C ABI of every committed module, compiled here: `build.rs` emits each module's `extern "C"`
//! wrappers with `quadcable_codegen::c_abi::emit_c_abi` (exactly what `cargo xtask gen --links N
//! --c-header` writes) and this file mounts them beside their module, as the generated header asks
//! (`use super::<module> as model`). [`GeneratedCApi`] calls every one (the wrappers' `C_FUNCTIONS`)
//! on the flat arrays of a case and the module's Rust API on the same values (its `FUNCTIONS`),
//! for `quadcable_verify::checks::check_c_abi`.

use quadcable_verify::checks::{AbiValues, CAbiSubject};
use quadcable_verify::{Input, Params, State};

type CallFn = fn(&Params, &State, &Input) -> Result<Vec<AbiValues>, String>;

/// One committed module's C ABI beside its Rust API.
#[derive(Clone, Copy)]
pub struct GeneratedCApi {
    name: &'static str,
    links: usize,
    scalar: &'static str,
    call: CallFn,
}

impl GeneratedCApi {
    /// Every committed module.
    pub fn all() -> &'static [GeneratedCApi] {
        MODULES
    }

    /// The committed module with `links` links and scalar `scalar` (`"f64"`, `"f32"`).
    pub fn find(links: usize, scalar: &str) -> Option<GeneratedCApi> {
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

impl CAbiSubject for GeneratedCApi {
    fn links(&self) -> usize {
        self.links
    }
    fn scalar(&self) -> &'static str {
        self.scalar
    }
    fn call(&self, p: &Params, s: &State, u: &Input) -> Result<Vec<AbiValues>, String> {
        (self.call)(p, s, u)
    }
}

/// A flat input of the C ABI check that is not in the case `(p, s, u)`: gains, a set point,
/// payload and heading jets, a reference, a step. The check compares bits, so any finite
/// values in the functions' domains do: these are fixed, a hover-like reference and a moving
/// payload.
fn filler(name: &str, len: usize, weight: f64) -> Vec<f64> {
    match name {
        "gains" => (0..len).map(|k| if k < 2 { 4.0 } else { 1.0 }).collect(),
        "target" => vec![0.1, -0.2, -1.0, 1.0, 0.0, 0.0],
        "payload" => (0..len)
            .map(|k| match k {
                2 => -1.0,
                6 => 0.5,
                10 => 0.25,
                _ => 0.0,
            })
            .collect(),
        "b1d" => vec![1.0, 0.1, 0.0, 0.0, 0.25, 0.0, -0.0625, 0.0, 0.0],
        "reference" => {
            let mut r = vec![0.0; len];
            let n = (len - 30) / 12;
            for i in 0..n {
                r[12 + 12 * i + 2] = 1.0;
            }
            r[12 + 12 * n + 2] = -weight;
            r[21 + 12 * n] = 1.0;
            r
        }
        _ => vec![0.005; len],
    }
}

/// The [`GeneratedCApi`] of module `$m`, wrappers `$capi`, scalar `$real`, `$n` links: calls
/// every function of its `C_FUNCTIONS` on arrays filled with NaN and the function of the same
/// name of the module's `FUNCTIONS` (the Rust API) on the same values.
macro_rules! c_abi_module {
    ($m:ident, $capi:ident, $real:ty, $n:literal) => {{
        fn call(p: &Params, s: &State, u: &Input) -> Result<Vec<AbiValues>, String> {
            use quadcable_generated::$m as module;
            use $capi as c;
            let narrow = |v: &[f64]| -> Vec<$real> { v.iter().map(|&x| x as $real).collect() };
            let wide = |v: &[$real]| -> Vec<f64> { v.iter().map(|&x| f64::from(x)).collect() };
            let weight = (p.m + p.mi.iter().sum::<f64>()) * p.g;
            let mut out = Vec::new();
            for cf in c::C_FUNCTIONS {
                let f = module::FUNCTIONS
                    .iter()
                    .find(|f| f.name == cf.name)
                    .ok_or_else(|| format!("{}: no Rust function {}", stringify!($m), cf.name))?;
                let inputs: Vec<Vec<$real>> = f
                    .inputs
                    .iter()
                    .map(|&(name, len)| {
                        narrow(&match name {
                            "params" => quadcable_verify::case::slice_params(p),
                            "state" => quadcable_verify::case::slice_state(s),
                            "input" => quadcable_verify::case::slice_input(u).to_vec(),
                            other => filler(other, len, weight),
                        })
                    })
                    .collect();
                let ins: Vec<&[$real]> = inputs.iter().map(Vec::as_slice).collect();
                let nan = |len: usize| vec![<$real>::NAN; len];
                let mut c_out: Vec<Vec<$real>> = f.outputs.iter().map(|&(_, l)| nan(l)).collect();
                let mut rust: Vec<Vec<$real>> = f.outputs.iter().map(|&(_, l)| nan(l)).collect();
                let mut refs: Vec<&mut [$real]> = c_out.iter_mut().map(Vec::as_mut_slice).collect();
                let code = (cf.call)(&ins, &mut refs)
                    .map_err(|what| format!("{}: {what} has the wrong length", cf.name))?;
                // OK, or a degenerate flat map (the outputs are written all the same).
                if code != c::QUADCABLE_OK
                    && ![
                        c::QUADCABLE_ERR_SLACK_LINK,
                        c::QUADCABLE_ERR_THRUST_DEGENERATE,
                        c::QUADCABLE_ERR_HEADING_DEGENERATE,
                    ]
                    .contains(&code)
                {
                    return Err(format!(
                        "quadcable_{}_{} returned {code}",
                        stringify!($m),
                        cf.name
                    ));
                }
                let mut refs: Vec<&mut [$real]> = rust.iter_mut().map(Vec::as_mut_slice).collect();
                match (f.call)(&ins, &mut refs) {
                    Ok(()) | Err(module::CallError::Status(_)) => {}
                    Err(e) => return Err(format!("{}::{}: {e:?}", stringify!($m), f.name)),
                }
                for (k, (a, b)) in c_out.iter().zip(&rust).enumerate() {
                    out.push(AbiValues {
                        function: format!(
                            "quadcable_{}_{} ({})",
                            stringify!($m),
                            cf.name,
                            f.outputs[k].0
                        ),
                        c_abi: wide(a),
                        rust: wide(b),
                    });
                }
            }
            Ok(out)
        }
        GeneratedCApi {
            name: stringify!($m),
            links: $n,
            scalar: stringify!($real),
            call,
        }
    }};
}

// `use quadcable_generated::<module>;`, `mod <module>_capi { include!(...) }` per committed module
// and `const MODULES: &[GeneratedCApi]`, written by build.rs.
include!(concat!(env!("OUT_DIR"), "/c_abi_modules.rs"));
