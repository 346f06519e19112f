//! `Model` and its construction: `Params`, `ParamsError` and the validating `Model::new` for
//! run-time parameters, or the parameter-free `Model::new` of a baked module; both end in the
//! hoisted parameter-only values.

use proc_macro2::{Literal, TokenStream};
use quote::quote;

use super::text::parse_expr;
use super::ScalarType;
use crate::GenError;

/// `Model` and its constructor: `pre_lets` and `pre_out` compute the hoisted values `k`.
pub(super) fn model_items(
    scalar: ScalarType,
    baked: bool,
    nk: usize,
    pre_lets: &TokenStream,
    pre_out: &[TokenStream],
    params_record: &crate::spec::Record,
) -> Result<TokenStream, GenError> {
    let nk = Literal::usize_unsuffixed(nk);
    if baked {
        return Ok(baked_model(&nk, pre_lets, pre_out));
    }
    let (params, inertia) = (params_types(params_record), inertia_check(scalar)?);
    Ok(quote! {
        #params

        /// Parameter-dependent constants computed once per parameter set.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Model {
            k: [Real; #nk],
        }

        impl Model {
            /// Validates `p` by the rule of quadcable-params (its checks in its order, the first
            /// failure reported) and precomputes every parameter-only quantity (inverse masses,
            /// the constant diagonal of the tension system, `J^-1`).
            pub fn new(p: &Params) -> Result<Model, ParamsError> {
                let finite = |v: Real| v.is_finite();
                let all_finite = finite(p.m)
                    && finite(p.g)
                    && p.j.iter().flatten().all(|&v| finite(v))
                    && p.mi.iter().chain(p.li.iter()).all(|&v| finite(v));
                if !all_finite {
                    return Err(ParamsError::NonFinite);
                }
                if p.m <= 0.0 {
                    return Err(ParamsError::QuadrotorMass);
                }
                if let Some(i) = p.mi.iter().position(|&v| v <= 0.0) {
                    return Err(ParamsError::LinkMass(i));
                }
                if let Some(i) = p.li.iter().position(|&v| v <= 0.0) {
                    return Err(ParamsError::LinkLength(i));
                }
                if p.g < 0.0 {
                    return Err(ParamsError::Gravity);
                }
                if !inertia_is_valid(&p.j) {
                    return Err(ParamsError::Inertia);
                }
                Ok(Model::from_valid(p))
            }

            #[allow(clippy::approx_constant, clippy::excessive_precision)]
            fn from_valid(p: &Params) -> Model {
                #pre_lets
                Model { k: [#(#pre_out),*] }
            }
        }

        #inertia
    })
}

/// `inertia_is_valid`: rules 4 and 5 of quadcable-params (`check_inertia`), with the same
/// operations in the same order, in `f64` (an `f32` entry converts exactly), and its tolerance
/// `INERTIA_SYMMETRY_TOL` as a literal: the emitted `Model::new`, `--bake` and the reference
/// accept and refuse the same `J`.
fn inertia_check(scalar: ScalarType) -> Result<TokenStream, GenError> {
    // `{:e}` prints the shortest form that reads back as the same `f64` (`1e-9`).
    let tol = parse_expr(&format!("{:e}", quadcable_params::INERTIA_SYMMETRY_TOL))?;
    let to_f64 = match scalar {
        ScalarType::F64 => quote! { *j },
        ScalarType::F32 => quote! { j.map(|row| row.map(f64::from)) },
    };
    Ok(quote! {
        /// Whether `J` is symmetric (`max |J_ab - J_ba| <= tol max |J_ab|`) and its symmetric
        /// part positive definite (Sylvester's criterion), by the rule of quadcable-params.
        fn inertia_is_valid(j: &[[Real; 3]; 3]) -> bool {
            let j: [[f64; 3]; 3] = #to_f64;
            let d01 = (j[0][1] - j[1][0]).abs();
            let d02 = (j[0][2] - j[2][0]).abs();
            let d12 = (j[1][2] - j[2][1]).abs();
            let asymmetry = d01.max(d02).max(d12);
            let mut scale = 0.0_f64;
            for row in &j {
                for v in row {
                    scale = scale.max(v.abs());
                }
            }
            if asymmetry > #tol * scale {
                return false;
            }
            let s01 = 0.5 * (j[0][1] + j[1][0]);
            let s02 = 0.5 * (j[0][2] + j[2][0]);
            let s12 = 0.5 * (j[1][2] + j[2][1]);
            let (s00, s11, s22) = (j[0][0], j[1][1], j[2][2]);
            let minor2 = s00 * s11 - s01 * s01;
            let det = s00 * (s11 * s22 - s12 * s12) - s01 * (s01 * s22 - s12 * s02)
                + s02 * (s01 * s12 - s11 * s02);
            s00 > 0.0 && minor2 > 0.0 && det > 0.0
        }
    })
}

/// `Params` (from its declaration) and `ParamsError`.
fn params_types(params_record: &crate::spec::Record) -> TokenStream {
    let inertia_doc = format!(
        " `J` is not symmetric (to `{:e}` of its largest entry) or its symmetric part is not \
         positive definite.",
        quadcable_params::INERTIA_SYMMETRY_TOL
    );
    let params = super::api::record(params_record);
    quote! {
        #params

        /// Why a parameter set was refused by [`Model::new`].
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub enum ParamsError {
            /// A parameter is NaN or infinite.
            NonFinite,
            /// The quadrotor mass is not positive.
            QuadrotorMass,
            /// The mass of link `i` (0-based) is not positive.
            LinkMass(usize),
            /// The length of link `i` (0-based) is not positive.
            LinkLength(usize),
            /// `g` is negative (gravity is `+g e3`, `e3` down; `g = 0` is free fall).
            Gravity,
            #[doc = #inertia_doc]
            Inertia,
        }
    }
}

/// The `Model` of a baked module, whose parameters were validated by the generator.
fn baked_model(nk: &Literal, pre_lets: &TokenStream, pre_out: &[TokenStream]) -> TokenStream {
    quote! {
        /// The model with its parameters folded into the code at generation time.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Model {
            k: [Real; #nk],
        }

        impl Model {
            /// The baked model (its parameters were validated by the generator).
            #[allow(clippy::approx_constant, clippy::excessive_precision)]
            pub fn new() -> Model {
                #pre_lets
                Model { k: [#(#pre_out),*] }
            }
        }

        impl Default for Model {
            fn default() -> Model {
                Model::new()
            }
        }
    }
}
