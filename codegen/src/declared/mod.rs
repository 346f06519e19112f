//! The functions of every module that are declared through [`crate::declare`], as a user's are:
//! each file holds one function's code and its declaration.

mod payload_state;
mod step;

use crate::declare::Declaration;

/// The project's own declared functions, in the order a module lists them (after the built-in
/// ones of [`crate::spec::builtin`]).
pub fn builtin() -> Vec<Declaration> {
    vec![payload_state::declaration(), step::declaration()]
}
