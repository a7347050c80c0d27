//! The progress bar of a study: the runner tells a [`Progress`] what it does, this draws it
//! on stderr when stderr is a terminal (and `--no-progress` is not given).

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use mergeplan::experiment::Progress;
use std::io::{IsTerminal, Write};

/// A bar over the shard's trials, starting at those already done; the rate and ETA count
/// only this run's trials. Failed trials are printed above it.
pub struct Bar(ProgressBar);

impl Bar {
    /// A bar that is drawn only when `wanted` and stderr is a terminal.
    pub fn new(wanted: bool) -> Self {
        if !wanted || !std::io::stderr().is_terminal() {
            return Bar(ProgressBar::hidden());
        }
        let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr());
        if let Ok(style) = ProgressStyle::with_template(
            "{elapsed_precise} [{wide_bar}] {pos}/{len} trials  {per_sec}  ETA {eta_precise} {msg}",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        Bar(bar)
    }
}

impl Progress for Bar {
    fn start(&self, planned: u64, done: u64) {
        self.0.set_length(planned);
        self.0.set_position(done);
        self.0.reset_eta();
    }

    fn trial_ended(&self) {
        self.0.inc(1);
    }

    fn trial_failed(&self, line: &str, failed: usize) {
        // Never a panic when stderr is gone (a closed pipe): the line is only a note.
        self.0.suspend(|| {
            let _ = writeln!(std::io::stderr(), "{line}");
        });
        self.0.set_message(format!("{failed} failed"));
    }

    fn finish(&self) {
        self.0.finish_and_clear();
    }
}
