//! A freshly traced module run by the generator's interpreter.

use quadcable_verify::checks::Functions;

/// A freshly traced module evaluated by the graph interpreter: link counts without a compiled
/// module, and seeded faults; a [`Functions`], so a subject of every check of the functions.
pub struct Interpreted {
    traced: quadcable_codegen::system::Traced,
}

impl Interpreted {
    /// Traces the model for `n` links.
    pub fn new(n: usize) -> Interpreted {
        Interpreted {
            traced: quadcable_codegen::system::trace(n, None),
        }
    }

    /// Traces `n` links with a seeded fault (the `faults` feature).
    #[cfg(feature = "faults")]
    pub fn with_fault(n: usize, fault: quadcable_codegen::Fault) -> Interpreted {
        Interpreted {
            traced: quadcable_codegen::system::trace_with_fault(n, None, fault),
        }
    }
}

impl Functions for Interpreted {
    fn links(&self) -> usize {
        self.traced.n
    }
    fn call(
        &self,
        function: &str,
        inputs: &[&[f64]],
        outputs: &mut [&mut [f64]],
    ) -> Result<(), String> {
        let got = quadcable_codegen::interp::evaluate_function(&self.traced, function, inputs)
            .map_err(|e| e.to_string())?;
        if got.len() != outputs.len() {
            return Err(format!(
                "{function}: {} outputs, the trace has {}",
                outputs.len(),
                got.len()
            ));
        }
        for (dst, src) in outputs.iter_mut().zip(&got) {
            if dst.len() != src.len() {
                return Err(format!(
                    "{function}: an output of {} values, the trace has {}",
                    dst.len(),
                    src.len()
                ));
            }
            dst.copy_from_slice(src);
        }
        Ok(())
    }
}
