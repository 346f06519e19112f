//! Declared functions: the built-in `payload_state` and `step` pass the checks of
//! `quadcable_codegen::check` on their trace, and bad declarations are typed errors naming the
//! function.

use quadcable_codegen::check::{check_functions, Config, JACOBIAN_TOL};
use quadcable_codegen::declare::{Declaration, DeclarationError, Input, JacobianForm, Shape};
use quadcable_codegen::{generate, GenError, Options, ScalarType};

/// The interpreter of a fresh trace as the "compiled" module: the emitted-code rows are then
/// trivial, the Jacobian rows are not.
fn interpreted(opts: &Options) -> Box<quadcable_codegen::check::Call<'static>> {
    let t = quadcable_codegen::system::trace_options(opts).expect("traces");
    Box::new(
        move |name: &str, inputs: &[&[f64]], outputs: &mut [&mut [f64]]| {
            let got = quadcable_codegen::interp::evaluate_function(&t, name, inputs)
                .map_err(|e| e.to_string())?;
            for (dst, src) in outputs.iter_mut().zip(got) {
                dst.copy_from_slice(&src);
            }
            Ok(())
        },
    )
}

#[test]
fn payload_state_and_step_jacobians_match_richardson_differences() {
    for n in [1, 3] {
        let opts = Options::new(n);
        let call = interpreted(&opts);
        let names = [
            "payload_state",
            "payload_state_jacobian",
            "step",
            "step_jacobian",
        ];
        let report = check_functions(&opts, &names, &call, &Config::new(4, 7)).expect("checks");
        assert!(report.passed(), "n = {n}:\n{report}");
        for r in report.rows.iter().filter(|r| r.check == "jacobian") {
            // A margin of at least 10 under the tolerance.
            assert!(r.worst < JACOBIAN_TOL / 10.0, "{r:?}");
        }
    }
}

#[test]
fn a_user_function_is_emitted_with_its_jacobian_and_c_abi() {
    let energy = Declaration::new("energy", "Kinetic and potential energy.")
        .input(Input::State)
        .output("kinetic", Shape::Real, "`T`.")
        .output("potential", Shape::Real, "`V`.")
        .jacobian(JacobianForm::Columns)
        .body(|c| {
            let (p, s) = (c.params(), c.state()?);
            c.values()
                .set("kinetic", [quadcable_codegen::model::kinetic_energy(p, s)])?
                .set(
                    "potential",
                    [quadcable_codegen::model::potential_energy(p, s)],
                )
        });
    for scalar in [ScalarType::F64, ScalarType::F32] {
        let opts = Options {
            scalar,
            ..Options::new(2).declare(energy.clone())
        };
        let module = generate(&opts).expect("generates");
        for item in [
            "pub fn energy(&self, s: &State) -> Energy {",
            "pub fn energy_jacobian(&self, s: &State, out: &mut EnergyJacobian) {",
            "pub struct EnergyJacobian {",
            "name: \"energy_jacobian\"",
        ] {
            assert!(module.source.contains(item), "{scalar:?} lacks {item:?}");
        }
        assert!(module.stats.iter().any(|s| s.name == "energy_jacobian"));
        let abi = quadcable_codegen::c_abi::emit_c_abi(&quadcable_codegen::c_abi::CAbiSpec {
            module: quadcable_codegen::crate_lib::ModuleSpec { links: 2, scalar },
            baked: false,
            command: "a build script".into(),
            catalog: module.catalog.clone(),
        })
        .expect("C ABI");
        assert!(
            abi.header.contains("_energy_jacobian(const "),
            "{}",
            abi.header
        );
        assert!(
            abi.header.contains("_ENERGY_JAC_STATE_LEN 40"),
            "{}",
            abi.header
        );
    }
    let opts = Options::new(2).declare(energy);
    let call = interpreted(&opts);
    let report = check_functions(
        &opts,
        &["energy", "energy_jacobian"],
        &call,
        &Config::new(4, 3),
    )
    .expect("checks");
    assert!(report.passed(), "{report}");
}

fn declaration_error(d: Declaration) -> DeclarationError {
    match generate(&Options::new(2).declare(d)) {
        Err(GenError::Declaration(e)) => e,
        other => panic!("expected a declaration error, got {other:?}"),
    }
}

#[test]
fn bad_declarations_are_typed_errors_naming_the_function() {
    let good = || {
        Declaration::new("tilt", "The tilt of the thrust axis.")
            .input(Input::State)
            .output("cos", Shape::Real, "`e3 . R e3`.")
            .body(|c| c.values().set("cos", [c.state()?.r[2][2]]))
    };
    assert!(generate(&Options::new(2).declare(good())).is_ok());
    // An output of the wrong length.
    let e = declaration_error(good().body(|c| {
        c.values()
            .set("cos", [c.state()?.r[2][2], c.state()?.r[1][2]])
    }));
    assert_eq!(
        e,
        DeclarationError::OutputLength {
            function: "tilt".into(),
            output: "cos".into(),
            expected: 1,
            got: 2
        }
    );
    // An unknown input.
    let e = declaration_error(good().body(|c| c.values().set("cos", [c.input()?.f])));
    assert!(
        matches!(&e, DeclarationError::UnknownInput { function, input } if function == "tilt" && input == "input"),
        "{e}"
    );
    // An unknown output, a missing one.
    let e = declaration_error(good().body(|c| c.values().set("sin", [c.state()?.r[2][2]])));
    assert!(matches!(e, DeclarationError::OutputCount { .. }), "{e}");
    // A name clash with a built-in function, an item of every module, another output.
    for name in ["forward_dynamics", "jacobians_nonzeros", "new", "state"] {
        let e = declaration_error(
            Declaration::new(name, "x")
                .input(Input::State)
                .output("y", Shape::Real, "y")
                .body(|c| c.values().set("y", [c.state()?.x[0]])),
        );
        assert!(
            matches!(&e, DeclarationError::NameClash { function, .. } if function == name),
            "{name}: {e}"
        );
    }
    let e = declaration_error(good().output("cos", Shape::Real, "again"));
    assert!(matches!(e, DeclarationError::NameClash { .. }), "{e}");
    // Not a lower-case identifier, a keyword.
    for name in ["Tilt", "2x", "fn", "a-b"] {
        let e = declaration_error(
            Declaration::new(name, "x")
                .output("y", Shape::Real, "y")
                .body(|c| c.values().set("y", [c.params().g])),
        );
        assert!(
            matches!(e, DeclarationError::InvalidName { .. }),
            "{name}: {e}"
        );
    }
    // A non-finite constant, in the body or in a declared domain.
    let e = declaration_error(good().body(|c| {
        use quadcable_codegen::Scalar;
        let s = c.state()?;
        c.values().set(
            "cos",
            [s.r[2][2] * quadcable_codegen::Sym::from_f64(f64::NAN)],
        )
    }));
    assert!(
        matches!(&e, DeclarationError::NonFiniteConstant { function, .. } if function == "tilt"),
        "{e}"
    );
    let e = declaration_error(good().input(Input::real("k", "a gain", (0.0, f64::INFINITY))));
    assert!(
        matches!(e, DeclarationError::NonFiniteConstant { .. }),
        "{e}"
    );
    // A Jacobian of a function that reads neither the state nor the input; no body; no output.
    let e = declaration_error(
        Declaration::new("g2", "x")
            .output("y", Shape::Real, "y")
            .jacobian(JacobianForm::Columns)
            .body(|c| c.values().set("y", [c.params().g])),
    );
    assert!(matches!(e, DeclarationError::Unsupported { .. }), "{e}");
    let e = declaration_error(Declaration::new("g3", "x").output("y", Shape::Real, "y"));
    assert!(matches!(e, DeclarationError::Unsupported { .. }), "{e}");
    // Every message names the function.
    assert!(e.to_string().contains("`g3`"), "{e}");
}

/// The seeded fault of a declared Jacobian is rejected by the `jacobian` row of the function
/// that owns it, by a margin.
#[cfg(feature = "faults")]
#[test]
fn the_seeded_fault_of_a_declared_jacobian_is_rejected_by_its_owner() {
    use quadcable_codegen::check::check_functions_with_fault;
    use quadcable_codegen::Fault;
    let fault = Fault::DeclaredJacobianScaled;
    let opts = Options::new(2);
    let call = interpreted(&opts);
    let report = check_functions_with_fault(
        &opts,
        &["payload_state_jacobian"],
        &call,
        &Config::new(4, 5),
        fault,
    )
    .expect("checks");
    let owner = report
        .rows
        .iter()
        .find(|r| format!("{}: {}", r.function, r.check) == fault.owner())
        .expect("the owning row");
    assert!(!owner.passed, "{report}");
    assert!(owner.worst > 100.0 * owner.tolerance, "{report}");
}

#[test]
#[ignore = "prints the measured errors (cargo test -- --ignored --nocapture)"]
fn print_the_errors_of_the_declared_functions() {
    for n in [1, 3, 5, 8] {
        let opts = Options::new(n);
        let call = interpreted(&opts);
        let names = ["payload_state_jacobian", "step_jacobian"];
        let report = check_functions(&opts, &names, &call, &Config::new(16, 11)).expect("checks");
        println!("{report}");
    }
}
