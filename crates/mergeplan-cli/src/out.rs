//! Printing that survives a reader who stops reading: `mergeplan run ... | head -3` closes
//! the pipe after three lines, and `println!` would then panic (Rust ignores SIGPIPE, so the
//! write fails with EPIPE instead of ending the process). Every line of the binary goes
//! through [`line`](fn@line) (the [`say!`] macro): the first failed write to stdout is recorded and
//! the rest of the output is dropped, while the command goes on with its work (files are
//! still written, no computed result is lost). `main` then ends the process quietly with
//! exit code [`BROKEN_PIPE_EXIT`] when the reader went away, or reports any other stdout
//! failure (a full disk) as a runtime error. Writes to stderr ([`err_line`]) ignore
//! failures: with stderr gone there is nobody left to tell.

use std::fmt;
use std::io::{self, Write};
use std::sync::OnceLock;

/// Exit code when stdout's reader closed the pipe: 128 + SIGPIPE (13), what a shell reports
/// for a conventional Unix tool ended by SIGPIPE (`yes | head -1` leaves `yes` with 141), so
/// a script with `set -o pipefail` sees `mergeplan` as it sees `cat` or `grep`.
pub const BROKEN_PIPE_EXIT: u8 = 141;

static STDOUT_FAILURE: OnceLock<io::Error> = OnceLock::new();

/// Writes one line to stdout; after a failed write, does nothing.
pub fn line(args: fmt::Arguments<'_>) {
    if STDOUT_FAILURE.get().is_some() {
        return;
    }
    let mut out = io::stdout().lock();
    if let Err(e) = out.write_fmt(args).and_then(|()| out.write_all(b"\n")) {
        let _ = STDOUT_FAILURE.set(e);
    }
}

/// Writes `text` as it is to stdout; after a failed write, does nothing.
pub fn text(text: &str) {
    if STDOUT_FAILURE.get().is_some() {
        return;
    }
    if let Err(e) = io::stdout().lock().write_all(text.as_bytes()) {
        let _ = STDOUT_FAILURE.set(e);
    }
}

/// Writes one line to stderr, ignoring failure.
pub fn err_line(args: fmt::Arguments<'_>) {
    let _ = writeln!(io::stderr().lock(), "{args}");
}

/// Flushes stdout and returns the first failure of any write to it.
pub fn finish() -> Option<&'static io::Error> {
    if STDOUT_FAILURE.get().is_none()
        && let Err(e) = io::stdout().lock().flush()
    {
        let _ = STDOUT_FAILURE.set(e);
    }
    STDOUT_FAILURE.get()
}

/// `println!` through [`line`].
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::out::line(format_args!($($arg)*))
    };
}
pub(crate) use say;
