//! The generated functions a closed loop and the flat map call (forward dynamics, the set-point
//! and the tracking controllers, the flat map), in the slice layouts of `quadcable-generated`:
//! the compiled modules, or any other evaluator of the same functions handed in by the caller.
//! The `quadcable` command line hands in the generator's interpreter of a freshly traced model
//! for a link count without a compiled module; this crate never depends on the generator.

use std::fmt;
use std::sync::Arc;

use quadcable_generated::{
    control_slice, flat_map_slice, forward_dynamics_slice, track_slice, SliceError, AVAILABLE_LINKS,
};

/// The generated functions of one link count, in the slice layouts of `quadcable-generated`
/// (`forward_dynamics_slice`, `control_slice`, `track_slice`, `flat_map_slice`). An error is an
/// unusable argument (a wrong length, parameters off the one parameter rule).
pub trait Generated: Send + Sync {
    /// Forward dynamics: `out` is `accel_len(n)` long.
    fn forward_dynamics(
        &self,
        params: &[f64],
        state: &[f64],
        input: &[f64],
        out: &mut [f64],
    ) -> Result<(), String>;
    /// The set-point controller: `out` is `CONTROL_LEN` long.
    fn control(
        &self,
        params: &[f64],
        state: &[f64],
        gains: &[f64],
        target: &[f64],
        out: &mut [f64],
    ) -> Result<(), String>;
    /// The tracking controller: `out` is `CONTROL_LEN` long.
    fn track(
        &self,
        params: &[f64],
        state: &[f64],
        gains: &[f64],
        reference: &[f64],
        out: &mut [f64],
    ) -> Result<(), String>;
    /// The flat map: `out` is `flat_map_len(n)` long, its status first (a degeneracy is a
    /// status, not an error).
    fn flat_map(
        &self,
        params: &[f64],
        payload: &[f64],
        b1d: &[f64],
        out: &mut [f64],
    ) -> Result<(), String>;
}

/// What the compiled functions refuse, in words.
fn refused(e: SliceError) -> String {
    match e {
        SliceError::UnsupportedLinks(n) => format!("no compiled module for n = {n} links"),
        SliceError::BadLength(what, expected, got) => {
            format!("{what} has {got} values, expected {expected}")
        }
        SliceError::InvalidParams => "the parameters break the parameter rule".into(),
        SliceError::Slack(i) => format!("link {} is slack", i + 1),
        SliceError::ThrustDegenerate => "the thrust vanishes".into(),
        SliceError::HeadingDegenerate => "the heading is along b3".into(),
    }
}

/// The compiled module of `n` links.
struct Compiled(usize);

impl Generated for Compiled {
    fn forward_dynamics(
        &self,
        params: &[f64],
        state: &[f64],
        input: &[f64],
        out: &mut [f64],
    ) -> Result<(), String> {
        forward_dynamics_slice(self.0, params, state, input, out).map_err(refused)
    }
    fn control(
        &self,
        params: &[f64],
        state: &[f64],
        gains: &[f64],
        target: &[f64],
        out: &mut [f64],
    ) -> Result<(), String> {
        control_slice(self.0, params, state, gains, target, out).map_err(refused)
    }
    fn track(
        &self,
        params: &[f64],
        state: &[f64],
        gains: &[f64],
        reference: &[f64],
        out: &mut [f64],
    ) -> Result<(), String> {
        track_slice(self.0, params, state, gains, reference, out).map_err(refused)
    }
    fn flat_map(
        &self,
        params: &[f64],
        payload: &[f64],
        b1d: &[f64],
        out: &mut [f64],
    ) -> Result<(), String> {
        match flat_map_slice(self.0, params, payload, b1d, out) {
            Ok(())
            | Err(
                SliceError::Slack(_) | SliceError::ThrustDegenerate | SliceError::HeadingDegenerate,
            ) => Ok(()),
            Err(e) => Err(refused(e)),
        }
    }
}

/// Who evaluates the generated functions of a link count: the compiled module, an evaluator
/// handed in (named by `how`, e.g. `interpreted`), or nobody.
#[derive(Clone)]
pub struct Functions {
    n: usize,
    how: &'static str,
    f: Option<Arc<dyn Generated>>,
}

impl Functions {
    /// The compiled module of `n` links, or nobody when there is none.
    pub fn compiled(n: usize) -> Functions {
        Functions {
            n,
            how: "compiled",
            f: AVAILABLE_LINKS
                .contains(&n)
                .then(|| Arc::new(Compiled(n)) as Arc<dyn Generated>),
        }
    }

    /// An evaluator of the functions of `n` links handed in by the caller; `how` names it in
    /// reports (`interpreted`).
    pub fn given(n: usize, how: &'static str, f: Arc<dyn Generated>) -> Functions {
        Functions { n, how, f: Some(f) }
    }

    /// The link count.
    pub fn links(&self) -> usize {
        self.n
    }

    /// `compiled`, the name of an evaluator handed in, or `none`.
    pub fn how(&self) -> &'static str {
        if self.f.is_some() {
            self.how
        } else {
            "none"
        }
    }

    /// The functions, if anybody evaluates them.
    pub fn get(&self) -> Option<&dyn Generated> {
        self.f.as_deref()
    }
}

impl fmt::Debug for Functions {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Functions({}, n = {})", self.how(), self.n)
    }
}

impl PartialEq for Functions {
    /// The same link count evaluated by the same evaluator.
    fn eq(&self, other: &Self) -> bool {
        self.n == other.n
            && self.how() == other.how()
            && match (&self.f, &other.f) {
                (Some(a), Some(b)) => self.how == "compiled" || Arc::ptr_eq(a, b),
                (None, None) => true,
                _ => false,
            }
    }
}

/// Makes the functions of a link count that has no compiled module (the `quadcable` command
/// line traces and interprets the model); `Err` says why it cannot.
pub type Provider<'a> = &'a dyn Fn(usize) -> Result<Arc<dyn Generated>, String>;

/// The functions of `n` links: the compiled module, else what `provider` makes (named `how`),
/// else nobody.
pub fn resolve(n: usize, provider: Option<(&'static str, Provider)>) -> Result<Functions, String> {
    let compiled = Functions::compiled(n);
    match provider {
        Some((how, make)) if compiled.get().is_none() => Ok(Functions::given(n, how, make(n)?)),
        _ => Ok(compiled),
    }
}
