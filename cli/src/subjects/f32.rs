//! The committed single-precision module.

use quadcable_verify::{Input, Params, State};

/// The committed single-precision 5-link module, evaluated from `f64` data.
pub struct GeneratedF32;

impl GeneratedF32 {
    fn parts(
        p: &Params,
        s: &State,
        u: &Input,
    ) -> Result<
        (
            quadcable_generated::links5_f32::Model,
            quadcable_generated::links5_f32::State,
            quadcable_generated::links5_f32::Input,
        ),
        String,
    > {
        use quadcable_generated::links5_f32 as m;
        if p.links() != m::LINKS {
            return Err(format!(
                "the f32 module has {} links, not {}",
                m::LINKS,
                p.links()
            ));
        }
        let v3 = |v: &nalgebra::Vector3<f64>| [v.x as f32, v.y as f32, v.z as f32];
        let arr5 = |v: &[f64]| core::array::from_fn(|i| v[i] as f32);
        let params = m::Params {
            m: p.m as f32,
            j: core::array::from_fn(|a| core::array::from_fn(|b| p.j[(a, b)] as f32)),
            g: p.g as f32,
            mi: arr5(&p.mi),
            li: arr5(&p.li),
        };
        let model = m::Model::new(&params).map_err(|e| format!("{e:?}"))?;
        let state = crate::generated_state!(links5_f32, f32, s);
        let input = m::Input {
            f: u.f as f32,
            moment: v3(&u.m),
        };
        Ok((model, state, input))
    }
}

impl quadcable_verify::checks::Subject for GeneratedF32 {
    fn links(&self) -> usize {
        quadcable_generated::links5_f32::LINKS
    }
    fn accel(&self, p: &Params, s: &State, u: &Input) -> Result<Vec<f64>, String> {
        let (model, state, input) = Self::parts(p, s, u)?;
        let a = model.forward_dynamics(&state, &input).to_array();
        Ok(a.iter().map(|&v| v as f64).collect())
    }
    fn jacobians(&self, p: &Params, s: &State, u: &Input) -> Result<(Vec<f64>, Vec<f64>), String> {
        let (model, state, input) = Self::parts(p, s, u)?;
        let mut j = quadcable_generated::links5_f32::Jacobians::ZERO;
        model.jacobians(&state, &input, &mut j);
        let flat = |m: &[f32]| m.iter().map(|&v| v as f64).collect();
        Ok((flat(j.state.as_flattened()), flat(j.input.as_flattened())))
    }
    fn linearize(&self, p: &Params, s: &State, u: &Input) -> Result<(Vec<f64>, Vec<f64>), String> {
        let (model, state, input) = Self::parts(p, s, u)?;
        let mut l = quadcable_generated::links5_f32::Linearization::ZERO;
        model.linearize(&state, &input, &mut l);
        let flat = |m: &[f32]| m.iter().map(|&v| v as f64).collect();
        Ok((flat(l.a.as_flattened()), flat(l.b.as_flattened())))
    }
}
