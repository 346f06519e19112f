//! The case-JSON exchange format (`docs/case-json.md`) and everything around it, one file per
//! part:
//!
//! - [`document`]: reading an input document (a file or standard input, bounded in size);
//! - [`validation`]: the typed errors, the structural checks of every forward-dynamics call and
//!   the full validation of a case (parameters by `quadcable_params`, then the state);
//! - [`json`]: the serde types of the format and the path-aware, validating reader;
//! - [`results`]: the result of one case (`xdd`, ..., `tension`, and the extras);
//! - [`slice`](mod@slice): the slice layouts of the generated entry points;
//! - [`text`]: how messages print numbers and values, and malformed JSON.
//!
//! Every public item is re-exported here, so `case::parse_cases`, `case::validate`, ... name the
//! same items as `case::json::parse_cases`, `case::validation::validate`, ...

pub mod document;
pub mod json;
pub mod results;
pub mod slice;
pub mod text;
pub mod validation;

pub use document::{read_document, ReadError, MAX_DOCUMENT_BYTES};
pub use json::{
    parse_case_document, parse_cases, Case, CaseDocument, CaseError, CaseJson, InputJson,
    ParamsJson, StateJson, MAX_LINKS,
};
pub use results::{result_json, EnergyJson, Extras, ResultJson};
pub use slice::{
    accel_from_slice, slice_input, slice_out, slice_out_len, slice_params, slice_params_len,
    slice_state, slice_state_len, SLICE_INPUT_LEN,
};
pub use text::{malformed_json, value_text, Num};
pub use validation::{
    check_finite_accel, check_structure, validate, ModelError, ValidationError, ROTATION_TOL,
    SYMMETRY_TOL, TANGENT_TOL, UNIT_TOL,
};
