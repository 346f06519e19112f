//! `Model` and its construction: `Params`, `ParamsError` and the validating `Model::new` for
//! run-time parameters, or the parameter-free `Model::new` of a baked module; both end in the
//! hoisted parameter-only values.

use proc_macro2::{Literal, TokenStream};
use quote::quote;

/// `Model` and its constructor: `pre_lets` and `pre_out` compute the hoisted values `k`.
pub(super) fn model_items(
    baked: bool,
    nk: usize,
    pre_lets: &TokenStream,
    pre_out: &[TokenStream],
) -> TokenStream {
    let nk = Literal::usize_unsuffixed(nk);
    if baked {
        return baked_model(&nk, pre_lets, pre_out);
    }
    let params = params_types();
    quote! {
        #params

        /// Parameter-dependent constants computed once per parameter set.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Model {
            k: [Real; #nk],
        }

        impl Model {
            /// Validates `p` and precomputes every parameter-only quantity (inverse masses,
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
                let j = &p.j;
                let scale = j[0][0].abs() + j[1][1].abs() + j[2][2].abs();
                let asym = (j[0][1] - j[1][0]).abs() + (j[0][2] - j[2][0]).abs() + (j[1][2] - j[2][1]).abs();
                let minor2 = j[0][0] * j[1][1] - j[0][1] * j[1][0];
                let det = j[0][0] * (j[1][1] * j[2][2] - j[1][2] * j[2][1])
                    - j[0][1] * (j[1][0] * j[2][2] - j[1][2] * j[2][0])
                    + j[0][2] * (j[1][0] * j[2][1] - j[1][1] * j[2][0]);
                if asym > 1e-6 * scale || j[0][0] <= 0.0 || minor2 <= 0.0 || det <= 0.0 {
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
    }
}

/// `Params` and `ParamsError`.
fn params_types() -> TokenStream {
    quote! {
        /// Physical parameters of the quadrotor and the cable (SI units).
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Params {
            /// Quadrotor mass `m`.
            pub m: Real,
            /// Quadrotor inertia `J` in the body frame, rows; symmetric positive definite.
            pub j: [[Real; 3]; 3],
            /// Gravity acceleration along `+e3` (down).
            pub g: Real,
            /// Link point masses `m_i`; `m_n` is the payload.
            pub mi: [Real; LINKS],
            /// Link lengths `l_i`.
            pub li: [Real; LINKS],
        }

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
            /// `J` is not symmetric positive definite.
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
