//! The progress bar of the commands (indicatif), on standard error: `quadcable sim` (the
//! simulated time, from `quadcable_sim::report::Progress`), `quadcable flat` (the times and the
//! check of the cable along the interval), `quadcable verify` (the blocks of checks) and `verify
//! --seeded-faults` (the faults). The bar is drawn here, the same way for every command: only
//! when standard error is a terminal, and only once the work has taken more than
//! [`SHOW_AFTER`], so quick runs and redirected output stay clean. The bar is cleared when it is
//! dropped.

use std::io::IsTerminal;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// How long a command runs before its bar appears.
pub const SHOW_AFTER: Duration = Duration::from_millis(300);

/// Positions of the bar (the fraction done is rounded to one of them).
pub const STEPS: u64 = 1000;

/// A progress bar: a label and the fraction done.
pub struct Bar {
    bar: Option<ProgressBar>,
    start: Instant,
    shown: bool,
    label: String,
}

impl Bar {
    /// A bar, drawn only if `enabled` and standard error is a terminal.
    pub fn new(enabled: bool) -> Self {
        let bar = (enabled && std::io::stderr().is_terminal()).then(|| {
            let bar = ProgressBar::with_draw_target(Some(STEPS), ProgressDrawTarget::hidden());
            if let Ok(style) = ProgressStyle::with_template(
                "{msg} [{bar:40.cyan/blue}] {percent:>3}% {elapsed_precise} (eta {eta})",
            ) {
                bar.set_style(style.progress_chars("=> "));
            }
            bar
        });
        Bar {
            bar,
            start: Instant::now(),
            shown: false,
            label: String::new(),
        }
    }

    /// The label of the last update drawn (empty while nothing was drawn).
    pub fn label(&self) -> &str {
        &self.label
    }

    /// Whether anything was drawn.
    pub fn shown(&self) -> bool {
        self.shown
    }

    /// Whether the bar is drawn at all (enabled, on a terminal).
    pub fn is_active(&self) -> bool {
        self.bar.is_some()
    }

    /// Prints a line on standard error, above the bar when it is drawn.
    pub fn note(&self, line: &str) {
        match &self.bar {
            Some(bar) => bar.suspend(|| eprintln!("{line}")),
            None => eprintln!("{line}"),
        }
    }

    /// Shows `label` and the fraction done (`0` to `1`).
    pub fn update(&mut self, label: &str, fraction: f64) {
        let Some(bar) = &self.bar else { return };
        if self.label != label {
            label.clone_into(&mut self.label);
            bar.set_message(self.label.clone());
        }
        if !self.shown && self.start.elapsed() > SHOW_AFTER {
            bar.set_draw_target(ProgressDrawTarget::stderr());
            self.shown = true;
        }
        bar.set_position(position(fraction));
    }
}

impl Drop for Bar {
    fn drop(&mut self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// The bar position of a fraction done, clamped to the bar.
pub fn position(fraction: f64) -> u64 {
    if fraction.is_nan() {
        return 0;
    }
    (STEPS as f64 * fraction.clamp(0.0, 1.0)).round() as u64
}
