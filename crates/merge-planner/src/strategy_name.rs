//! The strategies' names: the paper's five, `oracle_full`, and POMCPOW assuming any fixed
//! cooperation level, with one spelling each on the command line and in files.

use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::fmt;
use std::str::FromStr;

/// The ego strategies of the experiment (docs/model.md section 5): the paper's five, and
/// POMCPOW assuming any fixed cooperation level C ([`StrategyName::Fixed`], written
/// `fixed:C`), of which the paper's `fixed0` and `fixed1` are the two ends.
///
/// Every strategy has one value and one name: `fixed:0` is [`StrategyName::Fixed0`] (named
/// `fixed0`, as in the paper's tables), `fixed:1` is [`StrategyName::Fixed1`], and
/// [`StrategyName::Fixed`] holds only the C strictly between 0 and 1 ([`StrategyName::fixed`]
/// makes the right one), so equal strategies compare equal and a repeated one is caught.
///
/// ```
/// use merge_planner::strategy_name::StrategyName;
/// let s: StrategyName = "fixed:0.30".parse().unwrap();
/// assert_eq!(s.to_string(), "fixed:0.3");
/// assert_eq!(s.fixed_c(), Some(0.3));
/// assert_eq!("fixed:0".parse::<StrategyName>().unwrap(), StrategyName::Fixed0);
/// assert_eq!(StrategyName::fixed(1.0).unwrap().to_string(), "fixed1");
/// assert!("fixed:1.5".parse::<StrategyName>().is_err());
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum StrategyName {
    /// Particle filter over c + POMCPOW; root states take c from the particles.
    Learned,
    /// POMCPOW assuming c = 0 (never cooperates); also `fixed:0`.
    Fixed0,
    /// POMCPOW assuming c = 1 (always cooperates); also `fixed:1`.
    Fixed1,
    /// POMCPOW assuming c = C for a C strictly between 0 and 1 (`fixed:C`).
    Fixed(FixedC),
    /// POMCPOW knowing the true c.
    Oracle,
    /// Stochastic IDM ego, no planner.
    Sidm,
    /// POMCPOW knowing the true c and T's true driver parameters (not one of the paper's
    /// five, so not in [`StrategyName::ALL`]).
    OracleFull,
    /// `learned` with a driver who may change its mind: the estimator and the planner's tree
    /// redraw c at the hazard `filter.switch_rate` (`learned` itself is the paper's, whose c
    /// never changes).
    LearnedSwitching,
}

/// The cooperation level C of a [`StrategyName::Fixed`] strategy: a number strictly between
/// 0 and 1 (the ends are [`StrategyName::Fixed0`] and [`StrategyName::Fixed1`]). Kept as the
/// bits of the `f64`, so that it is `Eq`, `Hash` and `Ord` (for positive numbers the order of
/// the bits is the order of the numbers); made only by [`StrategyName::fixed`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FixedC(u64);

impl FixedC {
    /// The cooperation level.
    pub fn value(self) -> f64 {
        f64::from_bits(self.0)
    }
}

impl StrategyName {
    /// The paper's five strategies, in report order (the default of `experiment.strategies`).
    pub const ALL: [StrategyName; 5] = [
        StrategyName::Learned,
        StrategyName::Fixed0,
        StrategyName::Fixed1,
        StrategyName::Oracle,
        StrategyName::Sidm,
    ];

    /// Every strategy: the paper's five, then `oracle_full` and `learned_switching`.
    pub const EVERY: [StrategyName; 7] = [
        StrategyName::Learned,
        StrategyName::Fixed0,
        StrategyName::Fixed1,
        StrategyName::Oracle,
        StrategyName::Sidm,
        StrategyName::OracleFull,
        StrategyName::LearnedSwitching,
    ];

    /// The strategies that estimate c from what T does: `learned` and `learned_switching`.
    pub fn is_learned(self) -> bool {
        matches!(self, StrategyName::Learned | StrategyName::LearnedSwitching)
    }

    /// The strategy assuming the cooperation level `c` in every root state: `fixed0` for 0,
    /// `fixed1` for 1, `fixed:C` in between; a `c` outside [0, 1] (or NaN) is refused.
    pub fn fixed(c: f64) -> Result<StrategyName, StrategyParseError> {
        if !(0.0..=1.0).contains(&c) {
            return Err(StrategyParseError::FixedOutOfRange {
                text: format!("fixed:{c}"),
                value: c,
            });
        }
        Ok(if c == 0.0 {
            // Also -0.0: one value, one name.
            StrategyName::Fixed0
        } else if c == 1.0 {
            StrategyName::Fixed1
        } else {
            StrategyName::Fixed(FixedC(c.to_bits()))
        })
    }

    /// The cooperation level a fixed strategy assumes (`fixed0`: 0, `fixed1`: 1, `fixed:C`:
    /// C); `None` for the others.
    pub fn fixed_c(self) -> Option<f64> {
        match self {
            StrategyName::Fixed0 => Some(0.0),
            StrategyName::Fixed1 => Some(1.0),
            StrategyName::Fixed(c) => Some(c.value()),
            StrategyName::Learned
            | StrategyName::LearnedSwitching
            | StrategyName::Oracle
            | StrategyName::Sidm
            | StrategyName::OracleFull => None,
        }
    }

    /// The name used on the command line and in files: `learned`, `fixed0`, `fixed1`,
    /// `fixed:C` (C written in the shortest form that reads back to the same number),
    /// `oracle`, `sidm`, `oracle_full`, `learned_switching`.
    pub fn as_str(self) -> Cow<'static, str> {
        match self {
            StrategyName::Learned => "learned".into(),
            StrategyName::Fixed0 => "fixed0".into(),
            StrategyName::Fixed1 => "fixed1".into(),
            StrategyName::Fixed(c) => format!("{FIXED_PREFIX}{}", c.value()).into(),
            StrategyName::Oracle => "oracle".into(),
            StrategyName::Sidm => "sidm".into(),
            StrategyName::OracleFull => "oracle_full".into(),
            StrategyName::LearnedSwitching => "learned_switching".into(),
        }
    }

    /// Position in the report order of the paper's table, with the fixed strategies ordered
    /// by their C: learned, learned_switching, fixed0, fixed:C ascending, fixed1, oracle,
    /// sidm, oracle_full.
    fn sort_key(self) -> (u8, f64) {
        match self {
            StrategyName::Learned => (0, 0.0),
            StrategyName::LearnedSwitching => (0, 1.0),
            StrategyName::Fixed0 | StrategyName::Fixed1 | StrategyName::Fixed(_) => {
                (1, self.fixed_c().unwrap_or(0.0))
            }
            StrategyName::Oracle => (2, 0.0),
            StrategyName::Sidm => (3, 0.0),
            StrategyName::OracleFull => (4, 0.0),
        }
    }
}

/// The prefix of the `fixed:C` strategy names.
const FIXED_PREFIX: &str = "fixed:";

impl PartialOrd for StrategyName {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for StrategyName {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        let (a, b) = (self.sort_key(), other.sort_key());
        a.0.cmp(&b.0).then(a.1.total_cmp(&b.1))
    }
}

impl fmt::Display for StrategyName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.as_str())
    }
}

/// A strategy name that names no strategy.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StrategyParseError {
    /// Not one of the names.
    #[error(
        "unknown strategy `{0}`: expected one of learned, fixed0, fixed1, oracle, sidm, \
         oracle_full, learned_switching, or fixed:C with C in [0, 1] (e.g. fixed:0.3)"
    )]
    Unknown(String),
    /// `fixed:C` with a C that is not a number in [0, 1].
    #[error("strategy `{text}`: C = {value} is out of range; allowed: [0, 1]")]
    FixedOutOfRange {
        /// The name given.
        text: String,
        /// Its C.
        value: f64,
    },
}

impl FromStr for StrategyName {
    type Err = StrategyParseError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if let Some(c) = s.strip_prefix(FIXED_PREFIX) {
            let value: f64 = c
                .trim()
                .parse()
                .map_err(|_| StrategyParseError::Unknown(s.to_string()))?;
            return StrategyName::fixed(value).map_err(|_| StrategyParseError::FixedOutOfRange {
                text: s.to_string(),
                value,
            });
        }
        StrategyName::EVERY
            .into_iter()
            .find(|n| n.as_str() == s)
            .ok_or_else(|| StrategyParseError::Unknown(s.to_string()))
    }
}

// As its name, in every format: `fixed:0.3` is a string in CSV, JSON and TOML alike.
impl Serialize for StrategyName {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(&self.as_str())
    }
}

impl<'de> Deserialize<'de> for StrategyName {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let text = Cow::<'de, str>::deserialize(deserializer)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}
