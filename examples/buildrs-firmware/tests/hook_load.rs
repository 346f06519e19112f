//! The firmware's own function `hook_load` checked by the generator's library call
//! (`quadcable_codegen::check::check_declared`): the compiled code against the interpreter of its
//! trace bit for bit, finite outputs, and its Jacobian against Richardson differences on the
//! manifold chart, on cases drawn from each input's domain; in both variants.

mod common;
#[path = "../functions.rs"]
mod functions;

use buildrs_firmware::{baked, runtime};
use quadcable_codegen::check::{check_declared, Config};

#[test]
fn hook_load_passes_the_generators_checks_in_both_variants() {
    let [(_, runtime_opts), (_, baked_opts)] = functions::variants();
    let config = Config::new(16, 1);
    let runtime_call = quadcable_codegen::module_call!(runtime);
    let report = check_declared(&runtime_opts, &runtime_call, &config).expect("traces");
    assert!(report.passed(), "runtime:\n{report}");
    for (function, check) in [
        ("hook_load", "emitted = trace"),
        ("hook_load", "finite"),
        ("hook_load_jacobian", "emitted = trace"),
        ("hook_load_jacobian", "jacobian"),
    ] {
        let row = report
            .rows
            .iter()
            .find(|r| r.function == function && r.check == check);
        assert!(
            row.is_some_and(|r| r.cases == 16),
            "no {function}: {check}:\n{report}"
        );
    }
    let baked_call = quadcable_codegen::module_call!(baked);
    let report = check_declared(&baked_opts, &baked_call, &config).expect("traces");
    assert!(report.passed(), "baked:\n{report}");
}

#[test]
fn hook_load_is_the_forward_dynamics_top_tension_and_the_cable_offset() {
    let (p, state, input) = common::swinging();
    let model = runtime::Model::new(&p).expect("valid parameters");
    let load = model.hook_load(&state, &input);
    assert_eq!(
        load.tension,
        model.forward_dynamics(&state, &input).tension[0]
    );
    for k in 0..3 {
        let offset: f64 = (0..3).map(|i| p.li[i] * state.q[i][k]).sum();
        assert!((load.offset[k] - offset).abs() < 1e-15, "{k}: {load:?}");
    }
}

/// The check catches a wrong compiled Jacobian: the module with `hook_load_jacobian` scaled by
/// `1 + 1e-4` fails `emitted = trace` (a wrong Jacobian in the trace itself fails `jacobian`:
/// the seeded fault `declared_jacobian_1e-4` of `quadcable verify --seeded-faults`).
#[test]
fn a_compiled_jacobian_off_by_1e_minus_4_fails_the_check() {
    let [(_, opts), _] = functions::variants();
    let call = quadcable_codegen::module_call!(runtime);
    let faulty = |name: &str, inputs: &[&[f64]], outputs: &mut [&mut [f64]]| {
        call(name, inputs, outputs)?;
        if name == "hook_load_jacobian" {
            outputs
                .iter_mut()
                .for_each(|o| o.iter_mut().for_each(|x| *x *= 1.0 + 1e-4));
        }
        Ok(())
    };
    let report = check_declared(&opts, &faulty, &Config::new(4, 1)).expect("traces");
    let row = |check: &str| {
        report
            .rows
            .iter()
            .find(|r| r.function == "hook_load_jacobian" && r.check == check)
            .expect("a row")
    };
    assert!(!row("emitted = trace").passed, "{report}");
    assert!(!report.passed());
}
