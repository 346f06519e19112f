//! `jacobians_nonzeros` against `jacobians` of the same module: the sparse form writes the
//! structural nonzeros only, and they must be the full Jacobians' entries bit for bit; every entry
//! it leaves alone must be exactly zero in the full Jacobians, which must write every entry.

use super::consistency::row_name;
use super::row::{case_json, CheckRow, Tally};
use crate::model::{Input, Params, State};

/// Which of a module's Jacobian entry points to call.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JacobiansFn {
    /// `Model::jacobians`: every entry written.
    Full,
    /// `Model::jacobians_nonzeros`: the entries that are not zero at every state.
    Nonzeros,
}

/// A compiled module's two Jacobian entry points.
pub trait JacobiansSubject {
    /// Number of links.
    fn links(&self) -> usize;
    /// The module's scalar type, `"f64"` or `"f32"`.
    fn scalar(&self) -> &'static str;
    /// `(d accel / d state-tangent, d accel / d input)`, row-major, as `which` leaves them in a
    /// buffer whose every entry was NaN before the call (so an entry it does not write reads NaN).
    fn jacobians_over_nan(
        &self,
        which: JacobiansFn,
        p: &Params,
        s: &State,
        u: &Input,
    ) -> Result<(Vec<f64>, Vec<f64>), String>;
}

/// What is wrong with one entry, if anything: `nonzeros` is what `jacobians_nonzeros` left in a
/// buffer of NaN, `full` what `jacobians` did.
pub fn entry_fault(nonzeros: f64, full: f64) -> Option<String> {
    if full.is_nan() {
        Some(format!(
            "jacobians left it NaN (unwritten, or a NaN result); jacobians_nonzeros {nonzeros}"
        ))
    } else if nonzeros.is_nan() {
        // Left alone by the sparse form: a structural zero.
        (full != 0.0)
            .then(|| format!("a structural zero of jacobians_nonzeros, but jacobians has {full:e}"))
    } else {
        (nonzeros.to_bits() != full.to_bits()).then(|| {
            format!("jacobians_nonzeros wrote {nonzeros:e}, jacobians {full:e} (bits differ)")
        })
    }
}

/// `jacobians_nonzeros` (into a buffer of NaN) against `jacobians` (into a buffer of NaN) on
/// `cases`: per case the number of entries where the written nonzeros differ from the full
/// Jacobians in bits, where an entry left alone is not exactly zero in the full Jacobians, or
/// where the full Jacobians left an entry NaN; tolerance 0.
pub fn check_jacobians_nonzeros(
    subject: &dyn JacobiansSubject,
    cases: &[(Params, State, Input)],
) -> CheckRow {
    let n = subject.links();
    let mut tally = Tally::new();
    for (p, s, u) in cases {
        let call = |which| subject.jacobians_over_nan(which, p, s, u);
        let (full, sparse) = match (call(JacobiansFn::Full), call(JacobiansFn::Nonzeros)) {
            (Ok(f), Ok(z)) => (f, z),
            (Err(e), _) | (_, Err(e)) => {
                tally.error(format!("subject failed: {e}; case {}", case_json(p, s, u)));
                continue;
            }
        };
        if full.0.len() != sparse.0.len() || full.1.len() != sparse.1.len() {
            tally.error("the two entry points return matrices of different sizes".to_string());
            continue;
        }
        let cols_state = full.0.len() / (full.1.len() / 4).max(1);
        let mut bad = 0usize;
        let mut first: Option<String> = None;
        for (name, cols, f, z) in [
            ("state", cols_state, &full.0, &sparse.0),
            ("input", 4, &full.1, &sparse.1),
        ] {
            for (i, (&fv, &zv)) in f.iter().zip(z.iter()).enumerate() {
                if let Some(what) = entry_fault(zv, fv) {
                    bad += 1;
                    first.get_or_insert_with(|| {
                        format!("{name}[{}][{}]: {what}", i / cols, i % cols)
                    });
                }
            }
        }
        tally.record(bad as f64, 0.0, || {
            format!(
                "{bad} entries; first {}; case {}",
                first.as_deref().unwrap_or("?"),
                case_json(p, s, u)
            )
        });
    }
    tally.row(
        &row_name("jacobians_nonzeros", subject.scalar()),
        n,
        0.0,
        "entries: nonzeros != jacobians in bits, or a skipped entry != 0",
    )
}
