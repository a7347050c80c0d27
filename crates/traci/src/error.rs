//! Errors of this crate. Every failure of SUMO (missing, wrong version, died, hung, refused a
//! command) is an [`Error`](enum@Error) value naming what was asked; nothing panics or blocks forever.

use std::io;
use std::path::PathBuf;
use std::time::Duration;

use thiserror::Error;

/// How to get the tested SUMO, appended to the errors that mean "no usable SUMO here".
pub const INSTALL_HINT: &str = "install: scripts/install-sumo.sh, then export SUMO_HOME=\"$(scripts/install-sumo.sh --print-home)\"";

/// Bytes that do not decode as the TraCI wire format.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum WireError {
    /// The data ended inside a field.
    #[error("truncated: {needed} bytes needed, {left} left")]
    Truncated {
        /// Bytes the field needs.
        needed: usize,
        /// Bytes that were left.
        left: usize,
    },
    /// A length or count field is negative.
    #[error("negative length {0}")]
    NegativeLength(i32),
    /// A type tag this client does not know.
    #[error("unknown value type {0:#04x}")]
    UnknownType(u8),
    /// A command length too small to hold its own header.
    #[error("command length {0} is shorter than its header")]
    BadCommandLength(usize),
    /// A value of another type than the field calls for.
    #[error("expected a {expected}")]
    UnexpectedType {
        /// The type the field calls for.
        expected: &'static str,
    },
    /// A command identifier other than the expected one.
    #[error("expected command {expected:#04x}, found {found:#04x}")]
    UnexpectedCommand {
        /// The identifier expected here.
        expected: u8,
        /// The identifier found.
        found: u8,
    },
}

/// Any failure of starting, talking to or stopping SUMO.
#[derive(Debug, Error)]
pub enum Error {
    /// No `sumo` (or `netconvert`) binary through `SUMO_HOME` or `PATH`.
    #[error("{program} not found ({looked}); {hint}", hint = INSTALL_HINT)]
    NotFound {
        /// The program looked for (`sumo`, `netconvert`).
        program: &'static str,
        /// Where it was looked for.
        looked: String,
    },
    /// The operating system could not start the program.
    #[error("cannot start {}: {source}", binary.display())]
    Spawn {
        /// The binary.
        binary: PathBuf,
        /// The OS error.
        source: io::Error,
    },
    /// No free local TCP port could be reserved.
    #[error("no free local TCP port: {0}")]
    Port(#[source] io::Error),
    /// SUMO ran but accepted no TraCI connection in time.
    #[error(
        "SUMO accepted no TraCI connection on port {port} within {waited:?}{}",
        tail(stderr)
    )]
    ConnectTimeout {
        /// The port SUMO was told to listen on.
        port: u16,
        /// How long the client tried.
        waited: Duration,
        /// The end of SUMO's standard error.
        stderr: String,
    },
    /// The SUMO process ended (by itself, killed, or crashed) while the client needed it.
    #[error("SUMO exited ({status}) {when}{}", tail(stderr))]
    Exited {
        /// Exit status as the OS reports it.
        status: String,
        /// What the client was doing.
        when: String,
        /// The end of SUMO's standard error.
        stderr: String,
    },
    /// The SUMO on this machine is not the version this client was tested with.
    #[error(
        "SUMO {found_sumo:?} speaks TraCI API {found_api}; this client is tested with SUMO \
         {tested_sumo} (TraCI API {tested_api}) only; {hint}",
        hint = INSTALL_HINT
    )]
    VersionMismatch {
        /// SUMO's own identifier string, e.g. `SUMO v1_27_0`.
        found_sumo: String,
        /// SUMO's TraCI API version.
        found_api: i32,
        /// The tested SUMO release.
        tested_sumo: &'static str,
        /// The tested TraCI API version.
        tested_api: i32,
    },
    /// SUMO did not answer within the I/O timeout: it hangs or is stopped.
    #[error("SUMO did not answer {what} within {timeout:?}")]
    Timeout {
        /// The request.
        what: String,
        /// The timeout.
        timeout: Duration,
    },
    /// The connection broke or SUMO closed it.
    #[error("TraCI connection lost during {what}: {source}")]
    Connection {
        /// The request.
        what: String,
        /// The OS error (end of file when SUMO closed the socket).
        source: io::Error,
    },
    /// SUMO answered the request with an error status.
    #[error("SUMO refused {what}: {message}")]
    Refused {
        /// The request.
        what: String,
        /// SUMO's error message.
        message: String,
    },
    /// SUMO does not implement the request.
    #[error("SUMO does not implement {what}: {message}")]
    NotImplemented {
        /// The request.
        what: String,
        /// SUMO's message.
        message: String,
    },
    /// The reply does not decode.
    #[error("malformed reply to {what}: {source}")]
    Wire {
        /// The request.
        what: String,
        /// The decoding failure.
        source: WireError,
    },
    /// The reply decodes but is not what the request calls for.
    #[error("unexpected reply to {what}: {detail}")]
    Protocol {
        /// The request.
        what: String,
        /// What was wrong.
        detail: String,
    },
    /// A file could not be written or read.
    #[error("{}: {source}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: io::Error,
    },
    /// A helper program (netconvert) failed.
    #[error("{program} failed ({status}){}", tail(stderr))]
    Tool {
        /// The program.
        program: &'static str,
        /// Its exit status.
        status: String,
        /// Its standard error.
        stderr: String,
    },
    /// An argument this crate rejects before sending it.
    #[error("invalid {what}: {reason}")]
    Invalid {
        /// The argument.
        what: &'static str,
        /// Why.
        reason: String,
    },
}

/// `": <last lines>"` of a captured standard error, or nothing when it is empty.
fn tail(stderr: &str) -> String {
    let t = stderr.trim();
    if t.is_empty() {
        String::new()
    } else {
        format!("; stderr: {t}")
    }
}

/// Result of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
