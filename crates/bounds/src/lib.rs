//! One way, for every crate of the workspace, to check that a configuration value lies in its
//! allowed range and to word the error when it does not. The allowed range is given once, as
//! an [`Interval`], and the message is derived from it, so the text a user reads can never
//! disagree with the test the code made. A NaN or an infinity is outside every interval.
//!
//! Each crate wraps [`RangeError`] and [`OrderError`] in its own error enum (`#[from]`), so
//! messages read the same everywhere: `scenario.ego.speed = NaN is out of range; allowed:
//! [0, 60]`.
//!
//! ```
//! use bounds::{Interval, check, check_int};
//! assert!(check("planner.eps", 0.01, Interval::closed_open(0.0, 1.0)).is_ok());
//! let e = check("planner.eps", f64::NAN, Interval::closed_open(0.0, 1.0)).unwrap_err();
//! assert_eq!(e.to_string(), "planner.eps = NaN is out of range; allowed: [0, 1)");
//! let e = check_int("filter.particles", 0, 1, 10_000_000).unwrap_err();
//! assert_eq!(e.to_string(), "filter.particles = 0 is out of range; allowed: 1 ..= 10000000");
//! ```
//!
//! A section's keys are documented once, by the doc comments of its fields: [`key_docs!`]
//! wraps the section's struct and gives it [`KeyDocs`], each key with its doc comment on one
//! line, so that a tool printing the configuration says what the rustdoc says.

#![warn(missing_docs)]

use std::fmt;
use thiserror::Error;

/// One end of an [`Interval`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum End {
    /// The bound itself is allowed.
    Closed(f64),
    /// The bound itself is excluded (use `Open(f64::INFINITY)` for "no upper bound").
    Open(f64),
}

/// An interval of allowed values; its [`Display`](fmt::Display) is the interval notation used
/// in error messages (`[0, 1)`, `(0, inf)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Lower end.
    pub lo: End,
    /// Upper end.
    pub hi: End,
}

impl Interval {
    /// `[lo, hi]`.
    pub const fn closed(lo: f64, hi: f64) -> Self {
        Interval {
            lo: End::Closed(lo),
            hi: End::Closed(hi),
        }
    }
    /// `(lo, hi)`.
    pub const fn open(lo: f64, hi: f64) -> Self {
        Interval {
            lo: End::Open(lo),
            hi: End::Open(hi),
        }
    }
    /// `[lo, hi)`.
    pub const fn closed_open(lo: f64, hi: f64) -> Self {
        Interval {
            lo: End::Closed(lo),
            hi: End::Open(hi),
        }
    }
    /// `(lo, hi]`.
    pub const fn open_closed(lo: f64, hi: f64) -> Self {
        Interval {
            lo: End::Open(lo),
            hi: End::Closed(hi),
        }
    }
    /// `[lo, inf)`: any finite value from `lo` up.
    pub const fn at_least(lo: f64) -> Self {
        Self::closed_open(lo, f64::INFINITY)
    }
    /// `(lo, inf)`: any finite value above `lo`.
    pub const fn above(lo: f64) -> Self {
        Self::open(lo, f64::INFINITY)
    }

    /// Whether `x` is finite and inside. Written with comparisons that are false for NaN.
    pub fn contains(&self, x: f64) -> bool {
        let lo_ok = match self.lo {
            End::Closed(b) => x >= b,
            End::Open(b) => x > b,
        };
        let hi_ok = match self.hi {
            End::Closed(b) => x <= b,
            End::Open(b) => x < b,
        };
        x.is_finite() && lo_ok && hi_ok
    }
}

impl fmt::Display for Interval {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (open, a) = match self.lo {
            End::Closed(b) => ('[', b),
            End::Open(b) => ('(', b),
        };
        let (close, b) = match self.hi {
            End::Closed(b) => (']', b),
            End::Open(b) => (')', b),
        };
        write!(f, "{open}{a}, {b}{close}")
    }
}

/// A value outside its allowed range: names the field (a dotted path such as
/// `scenario.ego.speed`), the value and what would have been accepted.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{field} = {value} is out of range; allowed: {allowed}")]
pub struct RangeError {
    /// Dotted path of the field.
    pub field: String,
    /// The rejected value, as written.
    pub value: String,
    /// The allowed range, with any note on special values.
    pub allowed: String,
}

impl RangeError {
    /// A range error whose allowed set is not an interval (a list, a set of names); prefer
    /// [`check`] and [`check_int`] where it is.
    pub fn new(
        field: impl Into<String>,
        value: impl fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        RangeError {
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }

    /// Adds a note on the allowed values, e.g. what a special value means: `[0, 1) (0 = off)`.
    pub fn note(mut self, note: &str) -> Self {
        self.allowed = format!("{} ({note})", self.allowed);
        self
    }
}

/// Two fields that must be ordered (`low <= high`) are not.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{low_field} = {low} must not exceed {high_field} = {high}")]
pub struct OrderError {
    /// Field that must be the smaller one.
    pub low_field: String,
    /// Its value.
    pub low: f64,
    /// Field that must be the larger one.
    pub high_field: String,
    /// Its value.
    pub high: f64,
}

/// Checks that `value` is finite and in `allowed`.
pub fn check(field: &str, value: f64, allowed: Interval) -> Result<(), RangeError> {
    if allowed.contains(value) {
        Ok(())
    } else {
        Err(RangeError::new(field, value, allowed.to_string()))
    }
}

/// [`check`] for a field `name` of the section `prefix`; the dotted path is only built when
/// the check fails.
pub fn check_in(prefix: &str, name: &str, value: f64, allowed: Interval) -> Result<(), RangeError> {
    if allowed.contains(value) {
        Ok(())
    } else {
        Err(RangeError::new(
            join(prefix, name),
            value,
            allowed.to_string(),
        ))
    }
}

/// Checks an integer against the inclusive range `lo ..= hi`.
pub fn check_int<T>(field: &str, value: T, lo: T, hi: T) -> Result<(), RangeError>
where
    T: PartialOrd + fmt::Display + Copy,
{
    if lo <= value && value <= hi {
        Ok(())
    } else {
        Err(RangeError::new(field, value, format!("{lo} ..= {hi}")))
    }
}

/// Checks `low <= high` for two fields already checked on their own.
pub fn check_order(
    low_field: &str,
    low: f64,
    high_field: &str,
    high: f64,
) -> Result<(), OrderError> {
    if low <= high {
        Ok(())
    } else {
        Err(OrderError {
            low_field: low_field.into(),
            low,
            high_field: high_field.into(),
            high,
        })
    }
}

/// `prefix.name`, or `name` when the prefix is empty.
pub fn join(prefix: &str, name: &str) -> String {
    if prefix.is_empty() {
        name.to_string()
    } else {
        format!("{prefix}.{name}")
    }
}

/// The documentation of a configuration section's keys.
pub trait KeyDocs {
    /// `(key, documentation)` of every field, in declaration order: the key as serde names
    /// it, the field's doc comment joined into one line (meaning, unit, allowed range).
    const KEY_DOCS: &'static [(&'static str, &'static str)];
}

/// Wraps a section's struct definition, passes it through unchanged (derives, serde and doc
/// attributes included) and implements [`KeyDocs`] for it from its fields' doc comments. A
/// field's `#[serde(rename = "...")]` names its key.
///
/// ```
/// bounds::key_docs! {
///     /// `[road]`.
///     #[derive(Debug, Default)]
///     pub struct Road {
///         /// Arc length of the lane, m;
///         /// (0, 5000].
///         pub length: f64,
///         #[allow(dead_code)]
///         /// Lane width, m.
///         width: f64,
///     }
/// }
/// use bounds::KeyDocs;
/// assert_eq!(
///     Road::KEY_DOCS,
///     [("length", "Arc length of the lane, m; (0, 5000]."), ("width", "Lane width, m.")]
/// );
/// ```
#[macro_export]
macro_rules! key_docs {
    (
        $(#[$attr:meta])*
        $vis:vis struct $name:ident {
            $(
                $(#[$($field_attr:tt)*])*
                $field_vis:vis $field:ident : $ty:ty
            ),* $(,)?
        }
    ) => {
        $(#[$attr])*
        $vis struct $name {
            $(
                $(#[$($field_attr)*])*
                $field_vis $field : $ty,
            )*
        }

        impl $crate::KeyDocs for $name {
            const KEY_DOCS: &'static [(&'static str, &'static str)] = &[
                $((
                    $crate::field_key!($field; $([$($field_attr)*])*),
                    $crate::field_doc!($([$($field_attr)*])*),
                ),)*
            ];
        }
    };
}

/// The doc comment of a field as one line, from its attributes each in brackets (`[doc =
/// "..."]`, as a macro captures `#[...]`); other attributes are passed over. For key lists
/// written by hand beside a struct that [`key_docs!`] cannot wrap.
///
/// ```
/// const DOC: &str = bounds::field_doc!([doc = " Lane width,"] [serde(default)] [doc = " m."]);
/// assert_eq!(DOC, "Lane width, m.");
/// ```
#[macro_export]
macro_rules! field_doc {
    ($([$($attr:tt)*])*) => {
        // Every doc line starts with the space after `///`, which separates it from the one
        // before; only the first one's is left to trim.
        concat!($($crate::__doc_line!($($attr)*)),*).trim_ascii()
    };
}

/// The key of field `name` with the given attributes (each in brackets): the
/// `#[serde(rename = "...")]` if there is one, else the field's name.
///
/// ```
/// assert_eq!(bounds::field_key!(max_time; [doc = " Budget."]), "max_time");
/// assert_eq!(
///     bounds::field_key!(max_time; [serde(default, rename = "max_time_ms")]),
///     "max_time_ms"
/// );
/// ```
#[macro_export]
macro_rules! field_key {
    ($field:ident;) => {
        stringify!($field)
    };
    ($field:ident; [serde($($arg:tt)*)] $($more:tt)*) => {
        $crate::field_key!(@serde $field; [$($more)*] $($arg)*)
    };
    (@serde $field:ident; [$($more:tt)*] rename = $key:literal $($rest:tt)*) => {
        $key
    };
    (@serde $field:ident; [$($more:tt)*] $skip:tt $($rest:tt)*) => {
        $crate::field_key!(@serde $field; [$($more)*] $($rest)*)
    };
    (@serde $field:ident; [$($more:tt)*]) => {
        $crate::field_key!($field; $($more)*)
    };
    ($field:ident; [$($other:tt)*] $($more:tt)*) => {
        $crate::field_key!($field; $($more)*)
    };
}

/// One doc line's text, or nothing for another attribute ([`field_doc!`]'s helper).
#[doc(hidden)]
#[macro_export]
macro_rules! __doc_line {
    (doc = $line:literal) => {
        $line
    };
    ($($other:tt)*) => {
        ""
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interval_notation() {
        assert_eq!(Interval::closed(0.0, 60.0).to_string(), "[0, 60]");
        assert_eq!(Interval::above(0.0).to_string(), "(0, inf)");
        assert_eq!(Interval::at_least(1.5).to_string(), "[1.5, inf)");
        assert_eq!(Interval::open_closed(0.0, 1e6).to_string(), "(0, 1000000]");
    }

    #[test]
    fn ends_are_respected_and_non_finite_values_fail() {
        let c = Interval::closed(0.0, 1.0);
        let o = Interval::open(0.0, 1.0);
        assert!(c.contains(0.0) && c.contains(1.0));
        assert!(!o.contains(0.0) && !o.contains(1.0) && o.contains(0.5));
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(!Interval::open(f64::NEG_INFINITY, f64::INFINITY).contains(x));
        }
        assert!(Interval::above(0.0).contains(1e300));
    }

    #[test]
    fn messages_name_field_value_and_range() {
        let e = check_in(
            "scenario.ego",
            "speed",
            f64::NAN,
            Interval::closed(0.0, 60.0),
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "scenario.ego.speed = NaN is out of range; allowed: [0, 60]"
        );
        let e = check("planner.eps", 1.0, Interval::closed_open(0.0, 1.0))
            .unwrap_err()
            .note("0 = off");
        assert_eq!(e.allowed, "[0, 1) (0 = off)");
        let e = check_int("planner.max_depth", 0u32, 1, 10_000).unwrap_err();
        assert_eq!(
            e.to_string(),
            "planner.max_depth = 0 is out of range; allowed: 1 ..= 10000"
        );
        assert!(check_int("x", 10_000u32, 1, 10_000).is_ok());
        let o = check_order("w.jerk_min", 1.0, "w.jerk_max", 0.5).unwrap_err();
        assert_eq!(
            o.to_string(),
            "w.jerk_min = 1 must not exceed w.jerk_max = 0.5"
        );
        assert_eq!(join("", "a"), "a");
    }
}
