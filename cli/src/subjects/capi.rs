//! The C ABI of every committed module, compiled here: `build.rs` emits each module's `extern "C"`
//! wrappers with `quadcable_codegen::c_abi::emit_c_abi` (exactly what `cargo xtask gen --links N
//! --c-header` writes) and this file mounts them beside their module, as the generated header asks
//! (`use super::<module> as model`). [`GeneratedCApi`] calls them on the flat arrays of a case and
//! the module's Rust API on the same values, for `quadcable_verify::checks::check_c_abi`.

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

/// The [`GeneratedCApi`] of module `$m`, wrappers `$capi`, scalar `$real`, `$n` links, C functions
/// `$fd`, `$jac`, `$lin`: calls each C function on arrays filled with NaN and the Rust API
/// (`forward_dynamics`, `jacobians` on `Jacobians::ZERO`, `linearize` on `Linearization::ZERO`)
/// on the same values.
macro_rules! c_abi_module {
    ($m:ident, $capi:ident, $real:ty, $n:literal, $fd:ident, $jac:ident, $lin:ident) => {{
        fn call(p: &Params, s: &State, u: &Input) -> Result<Vec<AbiValues>, String> {
            use quadcable_generated::$m as module;
            use $capi as c;
            let (model, state, input) = $crate::generated_parts!($m, $real, p, s, u)?;
            let narrow = |v: &[f64]| -> Vec<$real> { v.iter().map(|&x| x as $real).collect() };
            let wide = |v: &[$real]| -> Vec<f64> { v.iter().map(|&x| f64::from(x)).collect() };
            let (fp, fs, fu) = (
                narrow(&quadcable_verify::case::flat_params(p)),
                narrow(&quadcable_verify::case::flat_state(s)),
                narrow(&quadcable_verify::case::flat_input(u)),
            );
            if fp.len() != c::PARAMS_LEN || fs.len() != c::STATE_LEN || fu.len() != c::INPUT_LEN {
                return Err(format!(
                    "flat arrays of {}, {}, {} values; the C ABI reads {}, {}, {}",
                    fp.len(),
                    fs.len(),
                    fu.len(),
                    c::PARAMS_LEN,
                    c::STATE_LEN,
                    c::INPUT_LEN
                ));
            }
            let status = |name: &str, code: core::ffi::c_int| {
                if code == c::QUADCABLE_OK {
                    Ok(())
                } else {
                    Err(format!("{name} returned {code}"))
                }
            };
            let nan = |len: usize| vec![<$real>::NAN; len];
            let mut out = Vec::new();

            let mut accel = nan(c::ACCEL_LEN);
            // SAFETY: the inputs hold PARAMS_LEN, STATE_LEN and INPUT_LEN values (checked above),
            // the output ACCEL_LEN, and they do not overlap.
            let code = unsafe { c::$fd(fp.as_ptr(), fs.as_ptr(), fu.as_ptr(), accel.as_mut_ptr()) };
            status(stringify!($fd), code)?;
            out.push(AbiValues {
                function: stringify!($fd).to_string(),
                c_abi: wide(&accel),
                rust: wide(&model.forward_dynamics(&state, &input).to_array()),
            });

            let (mut js, mut ju) = (nan(c::JAC_STATE_LEN), nan(c::JAC_INPUT_LEN));
            // SAFETY: as above; the outputs hold JAC_STATE_LEN and JAC_INPUT_LEN values.
            let code = unsafe {
                c::$jac(
                    fp.as_ptr(),
                    fs.as_ptr(),
                    fu.as_ptr(),
                    js.as_mut_ptr(),
                    ju.as_mut_ptr(),
                )
            };
            status(stringify!($jac), code)?;
            let mut j = module::Jacobians::ZERO;
            model.jacobians(&state, &input, &mut j);
            out.push(AbiValues {
                function: concat!(stringify!($jac), " (state)").to_string(),
                c_abi: wide(&js),
                rust: wide(j.state.as_flattened()),
            });
            out.push(AbiValues {
                function: concat!(stringify!($jac), " (input)").to_string(),
                c_abi: wide(&ju),
                rust: wide(j.input.as_flattened()),
            });

            let (mut a, mut b) = (nan(c::A_LEN), nan(c::B_LEN));
            // SAFETY: as above; the outputs hold A_LEN and B_LEN values.
            let code = unsafe {
                c::$lin(
                    fp.as_ptr(),
                    fs.as_ptr(),
                    fu.as_ptr(),
                    a.as_mut_ptr(),
                    b.as_mut_ptr(),
                )
            };
            status(stringify!($lin), code)?;
            let mut l = module::Linearization::ZERO;
            model.linearize(&state, &input, &mut l);
            out.push(AbiValues {
                function: concat!(stringify!($lin), " (A)").to_string(),
                c_abi: wide(&a),
                rust: wide(l.a.as_flattened()),
            });
            out.push(AbiValues {
                function: concat!(stringify!($lin), " (B)").to_string(),
                c_abi: wide(&b),
                rust: wide(l.b.as_flattened()),
            });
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
