//! The trial plan of an experiment: the `[experiment]` section ([`ExperimentConfig`]), the
//! seeded list of trials it stands for ([`plan_trials`]: every strategy against the same
//! trials, common random numbers) and its slices for clusters ([`Shard`]). A pure function of
//! the configuration: the runner ([`crate::experiment`]), the report ([`crate::report`]) and
//! the shard combiner ([`crate::shards`]) all derive the same plan from `config.toml`.
//!
//! ```
//! use mergeplan::experiment_config::{plan_trials, ExperimentConfig, Shard};
//! let cfg = ExperimentConfig { trials: 4, ..ExperimentConfig::default() };
//! let specs = plan_trials(&cfg);
//! assert_eq!(specs.len(), 5 * 4);
//! // Common random numbers: trial 3 has the same seed and true c under every strategy.
//! let t3: Vec<_> = specs.iter().filter(|s| s.trial_id == 3).collect();
//! assert!(t3.iter().all(|s| s.seed == t3[0].seed && s.c_true == t3[0].c_true));
//! // Shard 2 of 3 takes blocks 1, 4, 7, ... of one trial per c value (here 2 values).
//! let shard: Shard = "2/3".parse().unwrap();
//! assert!(shard.contains(2, 2) && shard.contains(3, 2) && !shard.contains(4, 2));
//! ```

use crate::record::{StrategyName, TrialSpec};
use bounds::{Interval, RangeError, check_int};
use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::fmt;
use std::str::FromStr;

/// Largest number of trials per strategy accepted by [`ExperimentConfig::validate`]; far above
/// any study, it only catches typos that would plan billions of trials.
pub const MAX_TRIALS: u64 = 100_000_000;
/// Largest thread count accepted.
pub const MAX_THREADS: usize = 4096;

bounds::key_docs! {
    /// The `[experiment]` section of the project configuration. Defaults are the paper's
    /// experiment: five strategies, 500 trials each, half with true c = 0 and half with c = 1.
    ///
    /// ```
    /// use mergeplan::experiment_config::ExperimentConfig;
    /// let cfg: ExperimentConfig = toml::from_str("trials = 20\nseed = 7").unwrap();
    /// cfg.validate().unwrap();
    /// assert_eq!(cfg.strategies.len(), 5);
    /// assert!(toml::from_str::<ExperimentConfig>("trails = 20").is_err());
    /// ```
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    #[serde(default, deny_unknown_fields)]
    pub struct ExperimentConfig {
        /// Strategies to run, in report order; each of learned, fixed0, fixed1, oracle, sidm,
        /// fixed:C (C in [0, 1]; fixed:0 is fixed0) at most once.
        pub strategies: Vec<StrategyName>,
        /// Trials per strategy; trial k gets `c_values[k % c_values.len()]`; 1 ..= 1e8.
        pub trials: u64,
        /// True cooperation levels, assigned to trials in turn (so any prefix of the trials, and
        /// every shard, is balanced between them); distinct values in [0, 1].
        pub c_values: Vec<f64>,
        /// Experiment seed; trial k's world seed is the k-th SplitMix64 output from it; any u64.
        pub seed: u64,
        /// Worker threads; absent = one per core; does not change any result; 1 ..= 4096.
        pub threads: Option<usize>,
    }
}

impl Default for ExperimentConfig {
    fn default() -> Self {
        ExperimentConfig {
            strategies: StrategyName::ALL.to_vec(),
            trials: 500,
            c_values: vec![0.0, 1.0],
            seed: 2026,
            threads: None,
        }
    }
}

/// An `[experiment]` section that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExperimentConfigError {
    /// A value outside its allowed range (or set), worded by [`bounds`].
    #[error(transparent)]
    Range(#[from] RangeError),
    /// The text does not parse into a configuration.
    #[error("cannot parse {what}: {message}")]
    Parse {
        /// Which text.
        what: String,
        /// Parser message.
        message: String,
    },
}

impl ExperimentConfig {
    /// Checks every field; the error names the field, the value and the allowed range.
    ///
    /// ```
    /// use mergeplan::experiment_config::ExperimentConfig;
    /// let cfg = ExperimentConfig { c_values: vec![0.0, 2.0], ..ExperimentConfig::default() };
    /// assert_eq!(
    ///     cfg.validate().unwrap_err().to_string(),
    ///     "experiment.c_values = 2 (entry 1) is out of range; allowed: [0, 1]"
    /// );
    /// ```
    pub fn validate(&self) -> Result<(), ExperimentConfigError> {
        if self.strategies.is_empty() {
            return Err(
                RangeError::new("experiment.strategies", "[]", "at least one strategy").into(),
            );
        }
        let mut seen = HashSet::new();
        for s in &self.strategies {
            if !seen.insert(*s) {
                return Err(RangeError::new(
                    "experiment.strategies",
                    format!("{:?}", self.strategies),
                    format!("each strategy at most once (`{s}` is repeated)"),
                )
                .into());
            }
        }
        check_int("experiment.trials", self.trials, 1, MAX_TRIALS)?;
        if self.c_values.is_empty() {
            return Err(RangeError::new(
                "experiment.c_values",
                "[]",
                "at least one value in [0, 1]",
            )
            .into());
        }
        for (i, &c) in self.c_values.iter().enumerate() {
            let allowed = Interval::closed(0.0, 1.0);
            if !allowed.contains(c) {
                return Err(RangeError::new(
                    "experiment.c_values",
                    format!("{c} (entry {i})"),
                    allowed.to_string(),
                )
                .into());
            }
            if self.c_values[..i].contains(&c) {
                return Err(RangeError::new(
                    "experiment.c_values",
                    format!("{:?}", self.c_values),
                    format!("distinct values (`{c}` is repeated)"),
                )
                .into());
            }
        }
        if (self.c_values.len() as u64) > self.trials {
            return Err(RangeError::new(
                "experiment.trials",
                self.trials,
                format!(
                    "at least one trial per true c value ({} values)",
                    self.c_values.len()
                ),
            )
            .into());
        }
        if let Some(t) = self.threads {
            check_threads(t)?;
        }
        Ok(())
    }

    /// Reads the `[experiment]` section of a whole project configuration (absent section =
    /// defaults) and validates it.
    pub fn from_project_toml(text: &str) -> Result<Self, ExperimentConfigError> {
        let table: toml::Table =
            toml::from_str(text).map_err(|e| ExperimentConfigError::Parse {
                what: "configuration".into(),
                message: e.to_string(),
            })?;
        let cfg = match table.get("experiment") {
            Some(v) => v.clone().try_into::<ExperimentConfig>().map_err(|e| {
                ExperimentConfigError::Parse {
                    what: "[experiment] section".into(),
                    message: e.to_string(),
                }
            })?,
            None => ExperimentConfig::default(),
        };
        cfg.validate()?;
        Ok(cfg)
    }
}

/// Checks a worker-thread count (`experiment.threads`, or the runner's override): 0 is
/// refused rather than read as "one per core", which rayon would silently do.
pub fn check_threads(threads: usize) -> Result<(), RangeError> {
    check_int("experiment.threads", threads, 1, MAX_THREADS)
}

/// SplitMix64 (Steele, Lea, Flood 2014): the `k`-th output (0-based) of the generator started
/// at `seed`. A bijective mixer, so distinct trials get well-spread, distinct seeds.
///
/// ```
/// // First output from state 0 in the reference implementation.
/// assert_eq!(mergeplan::experiment_config::splitmix64(0, 0), 0xe220a8397b1dcdaf);
/// ```
pub fn splitmix64(seed: u64, k: u64) -> u64 {
    let mut z = seed.wrapping_add(k.wrapping_add(1).wrapping_mul(0x9e37_79b9_7f4a_7c15));
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The whole trial plan: for each strategy (config order) trials 0..trials. Trial k has the
/// same world seed and the same true c under every strategy (common random numbers); both
/// depend only on the experiment seed and k.
pub fn plan_trials(cfg: &ExperimentConfig) -> Vec<TrialSpec> {
    let mut specs = Vec::with_capacity(cfg.strategies.len() * cfg.trials as usize);
    for &strategy in &cfg.strategies {
        for k in 0..cfg.trials {
            specs.push(TrialSpec {
                strategy,
                c_true: cfg.c_values[(k % cfg.c_values.len() as u64) as usize],
                trial_id: k,
                seed: splitmix64(cfg.seed, k),
            });
        }
    }
    specs
}
/// One 1/N slice of the trials, parsed from `"K/N"`. Trials are taken in blocks of one
/// trial per true c (the plan interleaves the c values, so block b = trial_id / n_c holds
/// trials b*n_c .. b*n_c + n_c - 1, one per c); block b belongs to shard `(b mod N) + 1`.
/// Every strategy and every true c thus appear in every shard (given enough trials).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// 1-based shard number, 1 ..= count.
    pub index: u64,
    /// Number of shards.
    pub count: u64,
}

impl Shard {
    /// The whole experiment as one shard.
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    /// Whether trial `trial_id` of a plan with `n_c` true-c values belongs to this shard.
    pub fn contains(&self, trial_id: u64, n_c: u64) -> bool {
        (trial_id / n_c.max(1)) % self.count == self.index - 1
    }

    /// The specs of this shard, in plan order; `n_c` is the number of distinct true-c
    /// values among `specs`.
    pub fn select(&self, specs: &[TrialSpec]) -> Vec<TrialSpec> {
        let mut cs: Vec<u64> = specs.iter().map(|s| s.c_true.to_bits()).collect();
        cs.sort_unstable();
        cs.dedup();
        let n_c = cs.len() as u64;
        specs
            .iter()
            .filter(|s| self.contains(s.trial_id, n_c))
            .copied()
            .collect()
    }
}

impl Default for Shard {
    fn default() -> Self {
        Shard::WHOLE
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// A shard string that is not `K/N` with 1 <= K <= N.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("invalid shard `{text}`: {reason}; expected K/N with integers 1 <= K <= N, e.g. 2/8")]
pub struct ShardParseError {
    /// The text given.
    pub text: String,
    /// What is wrong with it.
    pub reason: String,
}

impl FromStr for Shard {
    type Err = ShardParseError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let err = |reason: &str| ShardParseError {
            text: s.to_string(),
            reason: reason.to_string(),
        };
        let (k, n) = s.trim().split_once('/').ok_or_else(|| err("no `/`"))?;
        let k: u64 = k
            .trim()
            .parse()
            .map_err(|_| err("K is not a non-negative integer"))?;
        let n: u64 = n
            .trim()
            .parse()
            .map_err(|_| err("N is not a non-negative integer"))?;
        if n == 0 {
            return Err(err("N is 0"));
        }
        if k == 0 {
            return Err(err("K is 0 (shards are numbered from 1)"));
        }
        if k > n {
            return Err(err("K is larger than N"));
        }
        Ok(Shard { index: k, count: n })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Extending a study (`--trials 60 --resume` on 40 trials) relies on this: the plan of
    /// fewer trials is, strategy by strategy, the start of the plan of more, so trial k's seed
    /// and true c do not depend on the total (nor does its shard).
    #[test]
    fn the_plan_of_fewer_trials_is_the_start_of_the_plan_of_more() {
        let exp = |trials| ExperimentConfig {
            trials,
            c_values: vec![0.0, 0.5, 1.0],
            ..ExperimentConfig::default()
        };
        let (short, long) = (plan_trials(&exp(40)), plan_trials(&exp(61)));
        for s in &short {
            let same = long
                .iter()
                .find(|l| l.strategy == s.strategy && l.trial_id == s.trial_id)
                .expect("every trial of the short plan is in the long one");
            assert_eq!(same, s);
        }
        // Independently of either plan: seed k is SplitMix64's k-th output, c cycles.
        let t45 = long
            .iter()
            .find(|l| l.trial_id == 45 && l.strategy == StrategyName::Oracle)
            .unwrap();
        assert_eq!(t45.seed, splitmix64(2026, 45));
        assert_eq!(t45.c_true, 0.0);
        let shard: Shard = "2/3".parse().unwrap();
        let in_short: Vec<_> = shard.select(&short);
        let in_long: Vec<_> = shard.select(&long);
        assert!(in_short.iter().all(|s| in_long.contains(s)));
    }
}
