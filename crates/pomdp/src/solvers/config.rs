//! The search settings both solvers share ([`SearchConfig`]), their one validation, the
//! configuration error ([`SolverConfigError`]) and the per-call budget.

use super::NONE;
use bounds::{Interval, RangeError, check, check_int};
use std::time::{Duration, Instant};
use thiserror::Error;

/// A configuration value outside its allowed range.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum SolverConfigError {
    /// A numeric field is out of range (or NaN); the error names the field, the value and
    /// the allowed range.
    #[error("solver config: {0}")]
    OutOfRange(#[from] RangeError),
    /// Neither a query budget nor a time budget was given, so planning would never stop.
    #[error("solver config: no budget (set max_queries and/or max_time)")]
    NoBudget,
    /// Neither `eps` nor `max_depth` bounds the depth (or `eps` cannot, because gamma = 1).
    #[error("solver config: no depth cap (eps = {eps:?}, gamma = {gamma}): set max_depth")]
    NoDepthCap {
        /// The configured eps.
        eps: Option<f64>,
        /// The model's discount.
        gamma: f64,
    },
    /// The model has no actions, or more than `u32::MAX - 1`.
    #[error("solver config: the model has {count} actions (allowed: 1..=4294967294)")]
    ActionCount {
        /// `model.actions().len()`.
        count: usize,
    },
}

/// How the action is chosen from the root once the search has stopped.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum FinalAction {
    /// Highest `Q` among the visited root children (the paper's choice).
    #[default]
    BestQ,
    /// Most visits among the root children.
    MostVisited,
}

/// The settings every tree search here shares: the UCB rule, the depth cap, the budget and
/// the final-action rule. [`PomcpConfig`](super::PomcpConfig) and
/// [`PomcpowConfig`](super::PomcpowConfig) embed it as their `search` field; build it with
/// struct update syntax from [`Default`].
///
/// With the `serde` feature it has a flat file form (for a TOML table, say) whose keys are
/// `SearchConfig::FIELDS`: `max_queries` (0 = none), `max_time_ms` (milliseconds, 0 =
/// none), `exploration`, `ucb_log_offset` (written only when not 0), `max_depth` (0 =
/// none), `eps` (0 = off) and `final_action` (`"best_q"` or `"most_visited"`). Every key is
/// optional (absent: the [`Default`]) and an unknown key is an error. A struct that shares
/// its table with these keys reads them with `SearchConfig::deserialize_field` and writes
/// them with `SearchConfig::serialize_fields` (`mergeplan`'s `[planner]` does).
///
/// # Example
/// ```
/// use pomdp::solvers::SearchConfig;
/// use std::time::Duration;
///
/// let search = SearchConfig {
///     exploration: 20.0,
///     eps: None,
///     max_depth: Some(40),
///     max_time: Some(Duration::from_millis(5)),
///     ..SearchConfig::default()
/// };
/// // gamma 0.95, five actions: the depth cap is max_depth.
/// assert_eq!(search.validate(0.95, 5).unwrap(), 40);
/// // With eps too, the smaller cap applies: 0.95^59 <= 0.05 < 0.95^58.
/// let both = SearchConfig { eps: Some(0.05), ..search.clone() };
/// assert_eq!(both.validate(0.95, 5).unwrap(), 40);
/// let e = SearchConfig { exploration: -1.0, ..search }.validate(0.95, 5).unwrap_err();
/// assert_eq!(
///     e.to_string(),
///     "solver config: exploration = -1 is out of range; allowed: [0, inf)"
/// );
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct SearchConfig {
    /// UCB exploration constant `c` (finite, >= 0; default 1.0). Scale it with the range of
    /// returns (Silver & Veness use the difference between the best and worst return; the
    /// POMCPOW paper uses 17 to 110 on its problems).
    pub exploration: f64,
    /// `offset` in the UCB term `c*sqrt(ln(N + offset)/n)` (finite, >= 0; default 0.0).
    /// 1.0 reproduces the `ln(N+1)` of pomdp-py and of Silver & Veness's POMCP code.
    pub ucb_log_offset: f64,
    /// Depth cap from discounting: simulations stop at the first depth `d` with
    /// `gamma^d <= eps` (in (0, 1); default `Some(0.01)`). `None`: only `max_depth` applies.
    pub eps: Option<f64>,
    /// Depth cap in steps from the root (>= 1; default `None`). With `eps` too, the smaller
    /// cap applies. At least one of the two must give a finite cap.
    pub max_depth: Option<usize>,
    /// Budget in tree queries (simulations) per planning call (default `Some(1000)`).
    pub max_queries: Option<u64>,
    /// Budget in wall-clock time per planning call (default `None`). With both budgets the
    /// search stops at whichever runs out first; at least one must be set.
    pub max_time: Option<Duration>,
    /// How the action is picked from the root (default best Q).
    pub final_action: FinalAction,
}

impl Default for SearchConfig {
    fn default() -> Self {
        SearchConfig {
            exploration: 1.0,
            ucb_log_offset: 0.0,
            eps: Some(0.01),
            max_depth: None,
            max_queries: Some(1000),
            max_time: None,
            final_action: FinalAction::BestQ,
        }
    }
}

impl SearchConfig {
    /// Validates the settings for a model with discount `gamma` and `num_actions` actions
    /// and returns the depth cap in force: the smaller of `max_depth` and
    /// [`depth_cap`]`(eps, gamma)`.
    pub fn validate(&self, gamma: f64, num_actions: usize) -> Result<usize, SolverConfigError> {
        check("exploration", self.exploration, Interval::at_least(0.0))?;
        check(
            "ucb_log_offset",
            self.ucb_log_offset,
            Interval::at_least(0.0),
        )?;
        check_gamma(gamma)?;
        if let Some(d) = self.max_depth {
            check_int("max_depth", d, 1, usize::MAX)?;
        }
        if self.max_queries.is_none() && self.max_time.is_none() {
            return Err(SolverConfigError::NoBudget);
        }
        if num_actions == 0 || num_actions >= NONE as usize {
            return Err(SolverConfigError::ActionCount { count: num_actions });
        }
        let from_eps = match self.eps {
            Some(eps) if gamma < 1.0 => Some(depth_cap(eps, gamma)?),
            Some(eps) => {
                check_eps(eps)?;
                None
            }
            None => None,
        };
        match (from_eps, self.max_depth) {
            (Some(a), Some(b)) => Ok(a.min(b)),
            (Some(a), None) => Ok(a),
            (None, Some(b)) => Ok(b),
            (None, None) => Err(SolverConfigError::NoDepthCap {
                eps: self.eps,
                gamma,
            }),
        }
    }
}

fn check_eps(eps: f64) -> Result<(), RangeError> {
    check("eps", eps, Interval::open(0.0, 1.0))
}

fn check_gamma(gamma: f64) -> Result<(), RangeError> {
    check("gamma", gamma, Interval::open_closed(0.0, 1.0))
}

/// The depth cap implied by `eps` and `gamma`: the smallest `d >= 0` with `gamma^d <= eps`,
/// i.e. `ceil(ln eps / ln gamma)` (with a 1e-9 tolerance so that exact powers such as
/// `eps = 0.25, gamma = 0.5` give 2, not 3).
///
/// Errors when `eps` is not in (0, 1), `gamma` not in (0, 1], or `gamma = 1` (no finite cap).
///
/// ```
/// assert_eq!(pomdp::solvers::depth_cap(0.01, 0.95).unwrap(), 90);
/// ```
pub fn depth_cap(eps: f64, gamma: f64) -> Result<usize, SolverConfigError> {
    check_eps(eps)?;
    check_gamma(gamma)?;
    if gamma == 1.0 {
        return Err(SolverConfigError::NoDepthCap {
            eps: Some(eps),
            gamma,
        });
    }
    let d = (eps.ln() / gamma.ln() - 1e-9).ceil().max(0.0);
    if d >= u32::MAX as f64 {
        return Err(SolverConfigError::NoDepthCap {
            eps: Some(eps),
            gamma,
        });
    }
    Ok(d as usize)
}

/// Tracks the query and time budget of one planning call.
pub(crate) struct Budget {
    start: Instant,
    max_queries: u64,
    max_time: Option<Duration>,
}

impl Budget {
    pub fn new(start: Instant, search: &SearchConfig) -> Self {
        Budget {
            start,
            max_queries: search.max_queries.unwrap_or(u64::MAX),
            max_time: search.max_time,
        }
    }

    /// `Some(reason)` once the budget is used up after `done` iterations.
    #[inline]
    pub fn exhausted(&self, done: u64) -> Option<super::StopReason> {
        if done >= self.max_queries {
            return Some(super::StopReason::Queries);
        }
        match self.max_time {
            Some(t) if self.start.elapsed() >= t => Some(super::StopReason::Time),
            _ => None,
        }
    }
}

#[cfg(feature = "serde")]
mod file_form {
    //! The flat file form of [`SearchConfig`]. Written by hand rather than derived because
    //! the form is not the struct: `Option`s are written as 0 (a file format such as TOML
    //! has no null), the time budget in milliseconds, and a containing struct must be able
    //! to share its table with these keys while still rejecting unknown ones (serde's
    //! `flatten` cannot be combined with `deny_unknown_fields`, and loses the position of
    //! errors), hence [`SearchConfig::deserialize_field`] and
    //! [`SearchConfig::serialize_fields`].

    use super::{FinalAction, SearchConfig};
    use bounds::{Interval, RangeError};
    use serde::de::{self, DeserializeSeed, Deserializer, MapAccess, Visitor};
    use serde::ser::{SerializeStruct, Serializer};
    use serde::{Deserialize, Serialize};
    use std::fmt;
    use std::time::Duration;

    /// The largest time budget the form accepts, ms (about 31 million years): a round
    /// number well inside what a [`Duration`] can hold.
    const MAX_TIME_MS: f64 = 1e18;

    impl SearchConfig {
        /// The keys of the file form, in the order they are written.
        pub const FIELDS: &'static [&'static str] = &[
            "max_queries",
            "max_time_ms",
            "exploration",
            "ucb_log_offset",
            "max_depth",
            "eps",
            "final_action",
        ];

        /// If `key` is one of [`SearchConfig::FIELDS`], reads its value from `map` into
        /// the field and returns true; otherwise returns false and leaves the value unread.
        /// For the `Deserialize` of a struct whose table holds these keys beside its own.
        pub fn deserialize_field<'de, A: MapAccess<'de>>(
            &mut self,
            key: &str,
            map: &mut A,
        ) -> Result<bool, A::Error> {
            match key {
                "max_queries" => {
                    let q: u64 = map.next_value()?;
                    self.max_queries = (q > 0).then_some(q);
                }
                "max_time_ms" => self.max_time = map.next_value_seed(TimeMs)?,
                "exploration" => self.exploration = map.next_value()?,
                "ucb_log_offset" => self.ucb_log_offset = map.next_value()?,
                "max_depth" => {
                    let d: u64 = map.next_value()?;
                    // A depth that does not fit usize is as good as no limit from the file.
                    self.max_depth = (d > 0).then(|| usize::try_from(d).unwrap_or(usize::MAX));
                }
                "eps" => {
                    let eps: f64 = map.next_value()?;
                    self.eps = (eps != 0.0).then_some(eps);
                }
                "final_action" => self.final_action = map.next_value::<FinalAction>()?,
                _ => return Ok(false),
            }
            Ok(true)
        }

        /// How many fields [`SearchConfig::serialize_fields`] writes (for
        /// `serialize_struct`'s length hint).
        pub fn serialized_len(&self) -> usize {
            Self::FIELDS.len() - usize::from(self.ucb_log_offset == 0.0)
        }

        /// Writes the file form's fields into a struct being serialised (the `Serialize`
        /// of a struct whose table holds these keys beside its own). `ucb_log_offset` is
        /// written only when it is not 0, so that files written before it was a key keep
        /// their exact contents.
        pub fn serialize_fields<S: SerializeStruct>(&self, s: &mut S) -> Result<(), S::Error> {
            s.serialize_field("max_queries", &self.max_queries.unwrap_or(0))?;
            // Whole nanoseconds over 1e6: the correctly rounded millisecond count, so a
            // value read from a file is written back as it was.
            let ms = self.max_time.map_or(0.0, |d| d.as_nanos() as f64 / 1e6);
            s.serialize_field("max_time_ms", &ms)?;
            s.serialize_field("exploration", &self.exploration)?;
            if self.ucb_log_offset == 0.0 {
                s.skip_field("ucb_log_offset")?;
            } else {
                s.serialize_field("ucb_log_offset", &self.ucb_log_offset)?;
            }
            s.serialize_field("max_depth", &(self.max_depth.unwrap_or(0) as u64))?;
            s.serialize_field("eps", &self.eps.unwrap_or(0.0))?;
            s.serialize_field("final_action", &self.final_action)
        }
    }

    /// `max_time_ms` to a time budget: 0 is none, anything else must be a duration. Checked
    /// while the value is read, so the error carries the value's position in the file.
    struct TimeMs;

    impl<'de> DeserializeSeed<'de> for TimeMs {
        type Value = Option<Duration>;
        fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
            let ms = f64::deserialize(d)?;
            if ms == 0.0 {
                return Ok(None);
            }
            // Same conversion as a caller that builds the Duration itself from milliseconds.
            bounds::check("max_time_ms", ms, Interval::closed(0.0, MAX_TIME_MS))
                .map_err(|e: RangeError| de::Error::custom(e.note("0 = none")))?;
            Ok(Some(Duration::from_secs_f64(ms / 1000.0)))
        }
    }

    /// A key of the form, checked while it is read so that an unknown one is reported at
    /// its position in the file.
    struct Key;

    impl<'de> DeserializeSeed<'de> for Key {
        type Value = String;
        fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<String, D::Error> {
            let key = String::deserialize(d)?;
            if SearchConfig::FIELDS.contains(&key.as_str()) {
                Ok(key)
            } else {
                Err(de::Error::unknown_field(&key, SearchConfig::FIELDS))
            }
        }
    }

    impl Serialize for SearchConfig {
        fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
            let mut s = serializer.serialize_struct("SearchConfig", self.serialized_len())?;
            self.serialize_fields(&mut s)?;
            s.end()
        }
    }

    impl<'de> Deserialize<'de> for SearchConfig {
        fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            struct V;
            impl<'de> Visitor<'de> for V {
                type Value = SearchConfig;
                fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                    f.write_str("a table of search settings")
                }
                fn visit_map<A: MapAccess<'de>>(
                    self,
                    mut map: A,
                ) -> Result<SearchConfig, A::Error> {
                    let mut search = SearchConfig::default();
                    while let Some(key) = map.next_key_seed(Key)? {
                        search.deserialize_field(&key, &mut map)?;
                    }
                    Ok(search)
                }
            }
            d.deserialize_struct("SearchConfig", SearchConfig::FIELDS, V)
        }
    }
}

#[cfg(all(test, feature = "serde"))]
mod file_form_tests {
    use super::*;

    fn parse(text: &str) -> Result<SearchConfig, String> {
        toml::from_str(text).map_err(|e| e.to_string())
    }

    #[test]
    fn zero_means_none_and_milliseconds_are_a_duration() {
        let s = parse(
            "max_queries = 0\nmax_time_ms = 2.5\nexploration = 20.0\nmax_depth = 0\neps = 0.0\n\
             final_action = \"most_visited\"\nucb_log_offset = 1.0\n",
        )
        .unwrap();
        assert_eq!(
            s,
            SearchConfig {
                exploration: 20.0,
                ucb_log_offset: 1.0,
                eps: None,
                max_depth: None,
                max_queries: None,
                max_time: Some(Duration::from_micros(2500)),
                final_action: FinalAction::MostVisited,
            }
        );
        // Absent keys keep the default.
        assert_eq!(parse("").unwrap(), SearchConfig::default());
        let s = parse("max_depth = 7\neps = 0.05\nmax_time_ms = 0.0").unwrap();
        assert_eq!(
            (s.max_depth, s.eps, s.max_time),
            (Some(7), Some(0.05), None)
        );
    }

    #[test]
    fn round_trip_writes_every_key_and_the_offset_only_when_set() {
        let d = SearchConfig::default();
        let text = toml::to_string(&d).unwrap();
        assert_eq!(
            text,
            "max_queries = 1000\nmax_time_ms = 0.0\nexploration = 1.0\nmax_depth = 0\n\
             eps = 0.01\nfinal_action = \"best_q\"\n"
        );
        assert_eq!(parse(&text).unwrap(), d);
        let s = SearchConfig {
            ucb_log_offset: 1.0,
            max_time: Some(Duration::from_micros(50)),
            max_depth: Some(3),
            ..d
        };
        let text = toml::to_string(&s).unwrap();
        assert!(text.contains("ucb_log_offset = 1.0") && text.contains("max_time_ms = 0.05"));
        assert_eq!(parse(&text).unwrap(), s);
    }

    #[test]
    fn unknown_keys_and_bad_time_budgets_are_errors_at_their_line() {
        let e = parse("exploration = 2.0\nmax_querys = 5\n").unwrap_err();
        assert!(e.contains("line 2, column 1"), "{e}");
        assert!(
            e.contains("unknown field `max_querys`, expected one of `max_queries`"),
            "{e}"
        );
        for (v, shown) in [("nan", "NaN"), ("-1.0", "-1"), ("1e300", "1000000000")] {
            let e = parse(&format!("max_time_ms = {v}")).unwrap_err();
            assert!(e.contains("line 1, column 15"), "{e}");
            assert!(
                e.contains(&format!("max_time_ms = {shown}")) && e.contains("(0 = none)"),
                "{e}"
            );
        }
    }
}
