//! The progress of a study on stderr: the runner tells a [`Progress`] what it does; this draws
//! a bar when stderr is a terminal, and otherwise (a cluster job's log) writes a plain line
//! every [`LINE_INTERVAL`], unless `--no-progress` is given.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};
use mergeplan::experiment::Progress;
use std::io::{IsTerminal, Write};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// How often a log without a terminal gets a progress line: often enough to see a run move,
/// rarely enough that a day-long study's log stays readable.
pub const LINE_INTERVAL: Duration = Duration::from_secs(10);

/// The progress of a study; the rate and time left count only this run's trials (a resumed
/// run's earlier trials took no time now). Failed trials are printed as they happen.
pub enum Bar {
    /// A bar over the shard's trials on a terminal, starting at those already done.
    Drawn(ProgressBar),
    /// A line every [`LINE_INTERVAL`] on a stderr that is not a terminal.
    Lines(Mutex<(Instant, Lines)>),
    /// Nothing but the failed trials.
    Hidden,
}

impl Bar {
    /// A bar when `wanted` and stderr is a terminal, plain lines when `wanted` only.
    pub fn new(wanted: bool) -> Self {
        if !wanted {
            return Bar::Hidden;
        }
        if !std::io::stderr().is_terminal() {
            return Bar::Lines(Mutex::new((Instant::now(), Lines::new(0, 0))));
        }
        let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr());
        if let Ok(style) = ProgressStyle::with_template(
            "{elapsed_precise} [{wide_bar}] {pos}/{len} trials  {rate}  ETA {eta_precise} {msg}",
        ) {
            let rate = |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = w.write_str(&rate_text(s.per_sec()));
            };
            bar.set_style(style.with_key("rate", rate).progress_chars("=> "));
        }
        Bar::Drawn(bar)
    }
}

/// Never a panic when stderr is gone (a closed pipe): progress is only a note.
fn note(line: &str) {
    let _ = writeln!(std::io::stderr(), "{line}");
}

impl Progress for Bar {
    fn start(&self, planned: u64, done: u64) {
        match self {
            Bar::Drawn(bar) => {
                bar.set_length(planned);
                bar.set_position(done);
                bar.reset_eta();
            }
            Bar::Lines(m) => {
                if let Ok(mut g) = m.lock() {
                    *g = (Instant::now(), Lines::new(planned, done));
                }
            }
            Bar::Hidden => {}
        }
    }

    fn trial_ended(&self) {
        match self {
            Bar::Drawn(bar) => bar.inc(1),
            Bar::Lines(m) => {
                let line = m.lock().ok().and_then(|mut g| {
                    let now = g.0.elapsed();
                    g.1.ended(now)
                });
                if let Some(l) = line {
                    note(&l);
                }
            }
            Bar::Hidden => {}
        }
    }

    fn trial_failed(&self, line: &str, failed: usize) {
        match self {
            Bar::Drawn(bar) => {
                bar.suspend(|| note(line));
                bar.set_message(format!("{failed} failed"));
            }
            Bar::Lines(_) | Bar::Hidden => note(line),
        }
    }

    fn finish(&self) {
        if let Bar::Drawn(bar) = self {
            bar.finish_and_clear();
        }
    }
}

/// The plain progress lines of a run, told the time since it started (so that tests need no
/// clock).
#[derive(Debug, Clone, PartialEq)]
pub struct Lines {
    planned: u64,
    done_before: u64,
    pos: u64,
    last_line: Duration,
}

impl Lines {
    /// A run of `planned` trials, `done` of which were there before it.
    pub fn new(planned: u64, done: u64) -> Self {
        Lines {
            planned,
            done_before: done,
            pos: done,
            last_line: Duration::ZERO,
        }
    }

    /// One more trial ended `now` after the start: the line to print, when one is due.
    pub fn ended(&mut self, now: Duration) -> Option<String> {
        self.pos += 1;
        if now < self.last_line + LINE_INTERVAL {
            return None;
        }
        self.last_line = now;
        let rate = (self.pos - self.done_before) as f64 / now.as_secs_f64();
        Some(status_line(self.pos, self.planned, rate))
    }
}

/// `x` with at most three significant digits, no trailing zeros (`7.31`, `42.7`, `1230`).
fn three_digits(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let magnitude = x.abs().log10().floor() as i32;
    let text = if magnitude >= 2 {
        let unit = 10f64.powi(magnitude - 2);
        format!("{:.0}", (x / unit).round() * unit)
    } else {
        format!("{x:.*}", (2 - magnitude) as usize)
    };
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        text
    }
}

/// A rate of trials: `7.31 trials/s`.
pub fn rate_text(per_second: f64) -> String {
    format!("{} trials/s", three_digits(per_second))
}

/// A time span to the second under an hour, to the minute above: `45 s`, `1 min 30 s`,
/// `2 h 5 min`.
pub fn duration_text(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    match (s / 3600, s % 3600 / 60, s % 60) {
        (0, 0, sec) => format!("{sec} s"),
        (0, min, 0) => format!("{min} min"),
        (0, min, sec) => format!("{min} min {sec} s"),
        (h, 0, _) => format!("{h} h"),
        (h, min, _) => format!("{h} h {min} min"),
    }
}

/// `42/500 trials (8.4 %), 5.1 trials/s, about 1 min 30 s left`; without a rate (no trial of
/// this run ended yet) only the count.
pub fn status_line(pos: u64, planned: u64, rate: f64) -> String {
    let percent = if planned == 0 {
        100.0
    } else {
        100.0 * pos as f64 / planned as f64
    };
    let mut line = format!("{pos}/{planned} trials ({percent:.1} %)");
    if rate > 0.0 && rate.is_finite() {
        line.push_str(&format!(", {}", rate_text(rate)));
        let left = planned.saturating_sub(pos);
        if left > 0 {
            line.push_str(&format!(
                ", about {} left",
                duration_text(left as f64 / rate)
            ));
        }
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_have_at_most_three_significant_digits_and_a_unit() {
        assert_eq!(rate_text(7.3144), "7.31 trials/s");
        assert_eq!(rate_text(5.1), "5.1 trials/s");
        assert_eq!(rate_text(42.66), "42.7 trials/s");
        assert_eq!(rate_text(123.6), "124 trials/s");
        assert_eq!(rate_text(1234.0), "1230 trials/s");
        assert_eq!(rate_text(0.04567), "0.0457 trials/s");
        assert_eq!(rate_text(9.999), "10 trials/s");
        assert_eq!(rate_text(0.0), "0 trials/s");
    }

    #[test]
    fn durations_read_as_minutes_and_seconds() {
        assert_eq!(duration_text(45.0), "45 s");
        assert_eq!(duration_text(89.8), "1 min 30 s");
        assert_eq!(duration_text(120.0), "2 min");
        assert_eq!(duration_text(7530.0), "2 h 5 min");
    }

    #[test]
    fn a_status_line_says_how_far_how_fast_and_how_long() {
        assert_eq!(
            status_line(42, 500, 5.1),
            "42/500 trials (8.4 %), 5.1 trials/s, about 1 min 30 s left"
        );
        // No trial of this run has ended yet: no rate to tell, nor a time left.
        assert_eq!(status_line(100, 500, 0.0), "100/500 trials (20.0 %)");
        assert_eq!(
            status_line(500, 500, 2.0),
            "500/500 trials (100.0 %), 2 trials/s"
        );
    }

    #[test]
    fn without_a_terminal_a_line_is_due_every_ten_seconds() {
        // Resumed with 40 of 500 done: the rate counts this run's trials only.
        let mut lines = Lines::new(500, 40);
        assert_eq!(lines.ended(Duration::from_secs(4)), None);
        assert_eq!(
            lines.ended(Duration::from_secs(10)).as_deref(),
            Some("42/500 trials (8.4 %), 0.2 trials/s, about 38 min 10 s left")
        );
        assert_eq!(lines.ended(Duration::from_secs(15)), None);
        assert_eq!(
            lines.ended(Duration::from_secs(20)).as_deref(),
            Some("44/500 trials (8.8 %), 0.2 trials/s, about 38 min left")
        );
    }
}
