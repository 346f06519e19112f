//! The rows of `quadcable verify` that check a module's entry points against one another:
//! `jacobians_nonzeros` against `jacobians`, and the C ABI (the `extern "C"` wrappers emitted by
//! `quadcable_codegen::c_abi`, compiled into quadcable-cli by its build script) against the Rust
//! API. Each accepts every committed module and rejects one entry one ulp off, a structural zero
//! that is not zero, an entry left unwritten, one C ABI output one ulp off.

use quadcable_cli::subjects::{Generated, GeneratedCApi, GeneratedF32};
use quadcable_verify::checks::{
    check_c_abi, check_jacobians_nonzeros, sample_cases, AbiValues, CAbiSubject, CheckRow,
    JacobiansFn, JacobiansSubject,
};
use quadcable_verify::{Input, Params, State};

const CASES: usize = 64;
const SEED: u64 = 13;

#[test]
fn the_nonzeros_row_accepts_every_committed_module() {
    let mut subjects: Vec<Box<dyn JacobiansSubject>> = quadcable_generated::AVAILABLE_LINKS
        .iter()
        .map(|&n| Box::new(Generated { n }) as Box<dyn JacobiansSubject>)
        .collect();
    subjects.push(Box::new(GeneratedF32));
    for subject in &subjects {
        let row = check_jacobians_nonzeros(
            subject.as_ref(),
            &sample_cases(subject.links(), CASES, SEED),
        );
        assert!(row.passed && row.cases == CASES, "{row:?}");
        assert_eq!(row.max_error, 0.0);
    }
}

/// Which wrong answer [`WrongJacobians`] gives.
#[derive(Clone, Copy, Debug)]
enum JacobianFault {
    /// One entry written by `jacobians_nonzeros` one ulp off.
    NonzeroOffByOneUlp,
    /// `jacobians` gives a tiny value where `jacobians_nonzeros` writes nothing.
    StructuralZeroNotZero,
    /// `jacobians` leaves one entry as it found it.
    FullLeavesAnEntry,
}

/// `links5` with one Jacobian entry wrong.
struct WrongJacobians(JacobianFault);

/// An entry of the state Jacobian that `jacobians_nonzeros` writes: d(xdd_x)/d(eta_y).
const WRITTEN: usize = 7;
/// One it leaves alone: d(xdd_x)/d(dx_x), zero at every state.
const STRUCTURAL_ZERO: usize = 0;

impl JacobiansSubject for WrongJacobians {
    fn links(&self) -> usize {
        5
    }
    fn scalar(&self) -> &'static str {
        "f64"
    }
    fn jacobians_over_nan(
        &self,
        which: JacobiansFn,
        p: &Params,
        s: &State,
        u: &Input,
    ) -> Result<(Vec<f64>, Vec<f64>), String> {
        let (mut js, ju) = Generated { n: 5 }.jacobians_over_nan(which, p, s, u)?;
        match (self.0, which) {
            (JacobianFault::NonzeroOffByOneUlp, JacobiansFn::Nonzeros) => {
                js[WRITTEN] = f64::from_bits(js[WRITTEN].to_bits() + 1);
            }
            (JacobianFault::StructuralZeroNotZero, JacobiansFn::Full) => {
                js[STRUCTURAL_ZERO] = 1e-300;
            }
            (JacobianFault::FullLeavesAnEntry, JacobiansFn::Full) => js[WRITTEN] = f64::NAN,
            _ => {}
        }
        Ok((js, ju))
    }
}

#[test]
fn the_nonzeros_row_rejects_one_wrong_entry() {
    let cases = sample_cases(5, CASES, SEED);
    // The entries the wrapper touches are what they are said to be.
    let (sparse, _) = Generated { n: 5 }
        .jacobians_over_nan(JacobiansFn::Nonzeros, &cases[0].0, &cases[0].1, &cases[0].2)
        .expect("links5");
    assert!(sparse[WRITTEN].is_finite() && sparse[STRUCTURAL_ZERO].is_nan());
    for fault in [
        JacobianFault::NonzeroOffByOneUlp,
        JacobianFault::StructuralZeroNotZero,
        JacobianFault::FullLeavesAnEntry,
    ] {
        let row: CheckRow = check_jacobians_nonzeros(&WrongJacobians(fault), &cases);
        assert!(!row.passed, "{fault:?} accepted");
        assert_eq!(row.max_error, 1.0, "{fault:?}: one entry in every case");
        let failure = row.failure.as_deref().expect("a failure");
        assert!(
            failure.contains("state[0][") && failure.contains("\"params\""),
            "{failure}"
        );
    }
}

#[test]
fn the_c_abi_row_accepts_every_committed_module() {
    let names: Vec<&str> = GeneratedCApi::all().iter().map(|m| m.name()).collect();
    for &n in quadcable_generated::AVAILABLE_LINKS {
        assert!(names.contains(&format!("links{n}").as_str()), "{names:?}");
    }
    assert!(names.contains(&"links5_f32"), "{names:?}");
    for module in GeneratedCApi::all() {
        let row = check_c_abi(module, &sample_cases(module.links(), 8, SEED));
        assert!(row.passed && row.cases == 8, "{}: {row:?}", module.name());
        assert_eq!(row.max_error, 0.0);
    }
}

#[test]
fn the_c_abi_calls_every_function_and_writes_every_entry() {
    let module = GeneratedCApi::find(5, "f64").expect("links5");
    let (p, s, u) = &sample_cases(5, 1, SEED)[0];
    let values = module.call(p, s, u).expect("the C ABI accepts the case");
    // Every function of the module (its declarations' table), every output array.
    let want: Vec<(String, usize)> = quadcable_generated::links5::FUNCTIONS
        .iter()
        .flat_map(|f| {
            f.outputs
                .iter()
                .map(move |(o, len)| (format!("quadcable_links5_{} ({o})", f.name), *len))
        })
        .collect();
    let got: Vec<(String, usize)> = values
        .iter()
        .map(|v| (v.function.clone(), v.c_abi.len()))
        .collect();
    assert_eq!(got, want);
    assert!(want.len() >= 12, "{want:?}");
    // The outputs started NaN; the ABI wrote every one.
    assert!(values.iter().all(|v| v.c_abi.iter().all(|x| x.is_finite())));
}

/// `links5`'s C ABI with one output of one function one ulp off.
struct WrongCApi {
    function: usize,
    entry: usize,
}

impl CAbiSubject for WrongCApi {
    fn links(&self) -> usize {
        5
    }
    fn scalar(&self) -> &'static str {
        "f64"
    }
    fn call(&self, p: &Params, s: &State, u: &Input) -> Result<Vec<AbiValues>, String> {
        let mut values = GeneratedCApi::find(5, "f64")
            .expect("links5")
            .call(p, s, u)?;
        let v = &mut values[self.function].c_abi[self.entry];
        *v = f64::from_bits(v.to_bits() + 1);
        Ok(values)
    }
}

#[test]
fn the_c_abi_row_rejects_one_output_one_ulp_off() {
    let cases = sample_cases(5, 4, SEED);
    for (function, entry) in [(0, 40), (1, 7), (3, 33), (4, 127)] {
        let row = check_c_abi(&WrongCApi { function, entry }, &cases);
        assert!(!row.passed, "function {function} entry {entry} accepted");
        assert_eq!(row.max_error, 1.0);
        let failure = row.failure.as_deref().expect("a failure");
        assert!(failure.contains(&format!("[{entry}]")), "{failure}");
    }
}
