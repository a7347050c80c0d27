//! Errors of the SUMO world: a configuration it cannot run, a SUMO that is missing, dies, hangs
//! or refuses a command (each naming what was being done), a file it cannot write.

use std::path::{Path, PathBuf};

use bounds::RangeError;
use thiserror::Error;

/// A configuration the SUMO world cannot run, found without SUMO.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SumoConfigError {
    /// A `[sumo]` value out of its range (the message names the field and the range).
    #[error(transparent)]
    OutOfRange(#[from] RangeError),
    /// A setting that does not fit the SUMO world (the message names the field and why).
    #[error("{field} = {value}: {reason}")]
    Inconsistent {
        /// Dotted path of the field.
        field: String,
        /// The value, as written.
        value: String,
        /// Why the SUMO world cannot use it.
        reason: String,
    },
    /// A vehicle-type attribute that the driver type's SUMO car-following model does not
    /// read: SUMO 1.28 ignores it without a word, so the driver would silently keep SUMO's
    /// default (the message names the attribute, the model and what it does read).
    #[error(
        "{field}: \"{attribute}\" is not a parameter of SUMO's {model} car-following model{}; \
         allowed: {allowed}",
        read_by_note(.read_by)
    )]
    NotAModelParameter {
        /// Dotted path of the field (`sumo.drivers[0].attrs.delta`, `sumo.drivers[0].sigma`).
        field: String,
        /// The vType attribute.
        attribute: String,
        /// The driver type's `carFollowModel`.
        model: String,
        /// The models that do read it (empty: none, e.g. a misspelt name).
        read_by: Vec<String>,
        /// What the model accepts instead.
        allowed: String,
    },
}

/// `" (a parameter of IDM, EIDM)"`, or nothing for an attribute no model reads.
fn read_by_note(models: &[String]) -> String {
    if models.is_empty() {
        String::new()
    } else {
        format!(" (a parameter of {})", models.join(", "))
    }
}

/// Why a SUMO world could not be built or stepped.
#[derive(Debug, Error)]
pub enum Error {
    /// A configuration the SUMO world cannot run.
    #[error(transparent)]
    Config(#[from] SumoConfigError),
    /// SUMO failed (missing, wrong version, exited, timed out, refused a command).
    #[error("SUMO world, {what}: {source}")]
    Sumo {
        /// What the world was doing.
        what: String,
        /// The client's error.
        source: traci::Error,
    },
    /// Something in the simulation is not as the world set it up.
    #[error("SUMO world: {0}")]
    Setup(String),
    /// A file of the work directory could not be written.
    #[error("SUMO world: {}: {source}", path.display())]
    File {
        /// The file or directory.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
}

impl Error {
    pub(crate) fn file(path: &Path, source: std::io::Error) -> Self {
        Error::File {
            path: path.to_path_buf(),
            source,
        }
    }

    /// The error of SUMO step `step`, which started at simulated time `time` s: a SUMO
    /// failure says when it happened ("stepping at t = 1.00 s (step 21)").
    pub(crate) fn at_time(self, time: f64, step: u64) -> Self {
        match self {
            Error::Sumo { what, source } => Error::Sumo {
                what: format!("{what} at t = {time:.2} s (step {step})"),
                source,
            },
            other => other,
        }
    }

    /// The error of the run of a trial without its switch, said so.
    pub(crate) fn in_counterfactual(self) -> Self {
        match self {
            Error::Sumo { what, source } => Error::Sumo {
                what: format!("the run without the switch, {what}"),
                source,
            },
            Error::Setup(m) => Error::Setup(format!("the run without the switch: {m}")),
            other => other,
        }
    }

    /// A SUMO error while doing `what`.
    pub(crate) fn sumo(what: impl Into<String>) -> impl FnOnce(traci::Error) -> Self {
        let what = what.into();
        move |source| Error::Sumo { what, source }
    }
}
