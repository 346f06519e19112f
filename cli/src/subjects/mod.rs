//! The subjects of the checks of `quadcable_verify::checks`: the compiled generated modules
//! through their flat entry points, the committed `f32` module, and a freshly traced module run by
//! the generator's interpreter (link counts without a compiled module, seeded faults).

mod f32;
mod generated;
mod interpreted;

pub use f32::GeneratedF32;
pub use generated::{generated_accel, generated_jacobians, Generated};
pub use interpreted::Interpreted;
pub use quadcable_verify::checks::natural_scales;
