//! Errors of this crate: every rejected number names its field (a dotted path into the
//! configuration, such as `scenario.ego.speed`), the value and the allowed range.

use thiserror::Error;

/// A configuration or parameter value that cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ConfigError {
    /// A number outside its allowed range (a NaN or infinity is always outside).
    #[error("{field} = {value} is out of range; allowed: {allowed}")]
    OutOfRange {
        /// Dotted path of the field, e.g. `scenario.trailing.idm.v0`.
        field: String,
        /// The rejected value.
        value: f64,
        /// The allowed range in interval notation, e.g. `(0, 100]`.
        allowed: String,
    },
    /// Two fields that must be ordered (`low <= high`) are not.
    #[error("{low_field} = {low} must not exceed {high_field} = {high}")]
    Misordered {
        /// Field that must be the smaller one.
        low_field: String,
        /// Its value.
        low: f64,
        /// Field that must be the larger one.
        high_field: String,
        /// Its value.
        high: f64,
    },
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

/// Kind of interval end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum End {
    /// The bound itself is allowed.
    Closed(f64),
    /// The bound itself is excluded.
    Open(f64),
}

/// Joins a dotted path; only called on the error path, so the allocation is harmless.
pub(crate) fn join(prefix: &str, name: &str) -> String {
    if prefix.is_empty() {
        name.to_string()
    } else {
        format!("{prefix}.{name}")
    }
}

/// Checks that `value` is finite and lies in the interval `lo .. hi`.
pub(crate) fn check(
    prefix: &str,
    name: &str,
    value: f64,
    lo: End,
    hi: End,
) -> Result<(), ConfigError> {
    let lo_ok = match lo {
        End::Closed(b) => value >= b,
        End::Open(b) => value > b,
    };
    let hi_ok = match hi {
        End::Closed(b) => value <= b,
        End::Open(b) => value < b,
    };
    if value.is_finite() && lo_ok && hi_ok {
        return Ok(());
    }
    let fmt = |x: f64| {
        if x.is_infinite() {
            if x > 0.0 {
                "inf".to_string()
            } else {
                "-inf".to_string()
            }
        } else {
            format!("{x}")
        }
    };
    let allowed = match (lo, hi) {
        (End::Closed(a), End::Closed(b)) => format!("[{}, {}]", fmt(a), fmt(b)),
        (End::Closed(a), End::Open(b)) => format!("[{}, {})", fmt(a), fmt(b)),
        (End::Open(a), End::Closed(b)) => format!("({}, {}]", fmt(a), fmt(b)),
        (End::Open(a), End::Open(b)) => format!("({}, {})", fmt(a), fmt(b)),
    };
    Err(ConfigError::OutOfRange {
        field: join(prefix, name),
        value,
        allowed: format!("finite, in {allowed}"),
    })
}

/// Checks `low <= high` for two already range-checked fields.
pub(crate) fn check_order(
    prefix: &str,
    low_name: &str,
    low: f64,
    high_name: &str,
    high: f64,
) -> Result<(), ConfigError> {
    if low <= high {
        Ok(())
    } else {
        Err(ConfigError::Misordered {
            low_field: join(prefix, low_name),
            low,
            high_field: join(prefix, high_name),
            high,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_field_value_and_range() {
        let e = check(
            "scenario.ego",
            "speed",
            f64::NAN,
            End::Closed(0.0),
            End::Closed(60.0),
        )
        .unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("scenario.ego.speed"), "{msg}");
        assert!(msg.contains("NaN"), "{msg}");
        assert!(msg.contains("[0, 60]"), "{msg}");
        assert!(check("a", "b", 0.0, End::Open(0.0), End::Open(f64::INFINITY)).is_err());
        assert!(check("a", "b", 1e300, End::Open(0.0), End::Open(f64::INFINITY)).is_ok());
        assert!(
            check(
                "a",
                "b",
                f64::INFINITY,
                End::Open(0.0),
                End::Open(f64::INFINITY)
            )
            .is_err()
        );
        let o = check_order("w", "jerk_min", 1.0, "jerk_max", 0.5).unwrap_err();
        assert!(
            o.to_string()
                .contains("w.jerk_min = 1 must not exceed w.jerk_max = 0.5")
        );
    }
}
