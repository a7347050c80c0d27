//! Errors of this crate: every rejected number names its field (a dotted path into the
//! configuration, such as `scenario.ego.speed`), the value and the allowed range. Range and
//! order checks and their wording are the workspace's one way, [`bounds`]; this enum wraps
//! them and adds the two kinds that are particular to traffic.

use bounds::{OrderError, RangeError};
use thiserror::Error;

/// A configuration or parameter value that cannot be used.
///
/// # Example
/// ```
/// use traffic::config::TrafficConfig;
/// use traffic::error::TrafficConfigError;
/// let e = TrafficConfig::from_toml_str("[scenario.ego]\nspeed = nan").unwrap_err();
/// assert!(matches!(&e, TrafficConfigError::OutOfRange(r) if r.field == "scenario.ego.speed"));
/// assert_eq!(e.to_string(), "scenario.ego.speed = NaN is out of range; allowed: [0, 60]");
/// ```
#[derive(Debug, Clone, PartialEq, Error)]
pub enum TrafficConfigError {
    /// A number outside its allowed range (a NaN or infinity is always outside).
    #[error(transparent)]
    OutOfRange(#[from] RangeError),
    /// Two fields that must be ordered (`low <= high`) are not.
    #[error(transparent)]
    Misordered(#[from] OrderError),
    /// A value that is in range by itself but inconsistent with other fields.
    #[error("{field} = {value}: {reason}")]
    Inconsistent {
        /// Dotted path of the field.
        field: String,
        /// The rejected value.
        value: f64,
        /// Why it is rejected, naming the other fields involved.
        reason: String,
    },
    /// The TOML text could not be parsed into the configuration structs.
    #[error("invalid TOML configuration: {0}")]
    Parse(String),
}
