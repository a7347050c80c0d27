//! The experiment harness: the trial plan of the paper's experiment (every strategy against
//! the same seeded trials, common random numbers), sharding for clusters, a parallel runner
//! that appends each finished trial as one flushed CSV line (so a killed run loses only the
//! trials in flight), `--resume` with torn-line repair, and a progress bar.
//!
//! The harness is generic over the trial function: it never looks inside a trial, so it can
//! be tested with [`synthetic_trial`] and driven by the real one-trial runner in the binary.
//! Files it writes in the output directory `DIR`:
//!
//! - `DIR/config.toml`: the configuration actually used (checked on resume);
//! - `DIR/trials.csv`: one [`TrialRecord`] per line, in completion order;
//! - `DIR/estimates.csv`: the estimation trace ([`EstimateRow`]) of every trial that returned
//!   one (the `learned` strategy), written *before* its trial line, so a line in `trials.csv`
//!   marks its trace complete.
//!
//! Aggregation ([`crate::summary`]) and plots ([`crate::plot`]) read these files back, so a
//! single run, a resumed run and merged shards ([`crate::merge_dirs`]) give the same report.
//!
//! ```
//! use mergeplan::experiment::{plan_trials, ExperimentConfig, Shard};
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

use crate::record::{EstimatePoint, StrategyName, TrialRecord, TrialSpec};
use rand::RngExt;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::iter::{ParallelBridge, ParallelIterator};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashSet};
use std::fmt;
use std::fs::{self, File, OpenOptions};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Mutex;
use std::time::Instant;

/// Name of the per-trial results file inside an experiment directory.
pub const TRIALS_CSV: &str = "trials.csv";
/// Name of the estimation-trace file inside an experiment directory.
pub const ESTIMATES_CSV: &str = "estimates.csv";
/// Name of the configuration copy inside an experiment directory.
pub const CONFIG_TOML: &str = "config.toml";

/// Largest number of trials per strategy accepted by [`ExperimentConfig::validate`]; far above
/// any study, it only catches typos that would plan billions of trials.
pub const MAX_TRIALS: u64 = 100_000_000;
/// Largest thread count accepted.
pub const MAX_THREADS: usize = 4096;

/// The `[experiment]` section of the project configuration. Defaults are the paper's
/// experiment: five strategies, 500 trials each, half with true c = 0 and half with c = 1.
///
/// ```
/// use mergeplan::experiment::ExperimentConfig;
/// let cfg: ExperimentConfig = toml::from_str("trials = 20\nseed = 7").unwrap();
/// cfg.validate().unwrap();
/// assert_eq!(cfg.strategies.len(), 5);
/// assert!(toml::from_str::<ExperimentConfig>("trails = 20").is_err());
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExperimentConfig {
    /// Strategies to run, in report order.
    pub strategies: Vec<StrategyName>,
    /// Trials per strategy; trial k gets `c_values[k % c_values.len()]`.
    pub trials: u64,
    /// True cooperation levels, assigned to trials in turn (so any prefix of the trials, and
    /// every shard, is balanced between them).
    pub c_values: Vec<f64>,
    /// Experiment seed; trial k's world seed is the k-th SplitMix64 output from it.
    pub seed: u64,
    /// Worker threads; absent = one per core. Does not change any result.
    pub threads: Option<usize>,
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

/// A configuration value outside its allowed range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid experiment.{field} = {value}: allowed {allowed}")]
pub struct ConfigError {
    /// The offending field, as written in the `[experiment]` section.
    pub field: &'static str,
    /// The value found.
    pub value: String,
    /// What would have been accepted.
    pub allowed: String,
}

impl ExperimentConfig {
    /// Checks every field; the error names the field, the value and the allowed range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |field, value: String, allowed: &str| {
            Err(ConfigError {
                field,
                value,
                allowed: allowed.to_string(),
            })
        };
        if self.strategies.is_empty() {
            return bad("strategies", "[]".into(), "at least one strategy");
        }
        let mut seen = HashSet::new();
        for s in &self.strategies {
            if !seen.insert(*s) {
                return bad(
                    "strategies",
                    format!("{:?}", self.strategies),
                    &format!("each strategy at most once (`{s}` is repeated)"),
                );
            }
        }
        if self.trials < 1 || self.trials > MAX_TRIALS {
            return bad(
                "trials",
                self.trials.to_string(),
                &format!("1 ..= {MAX_TRIALS}"),
            );
        }
        if self.c_values.is_empty() {
            return bad("c_values", "[]".into(), "at least one value in [0, 1]");
        }
        for (i, &c) in self.c_values.iter().enumerate() {
            if !(0.0..=1.0).contains(&c) {
                return bad("c_values", format!("{c} (entry {i})"), "values in [0, 1]");
            }
            if self.c_values[..i].contains(&c) {
                return bad(
                    "c_values",
                    format!("{:?}", self.c_values),
                    &format!("distinct values (`{c}` is repeated)"),
                );
            }
        }
        if (self.c_values.len() as u64) > self.trials {
            return bad(
                "trials",
                self.trials.to_string(),
                &format!(
                    "at least one trial per true c value ({} values)",
                    self.c_values.len()
                ),
            );
        }
        if let Some(t) = self.threads
            && !(1..=MAX_THREADS).contains(&t)
        {
            return bad("threads", t.to_string(), &format!("1 ..= {MAX_THREADS}"));
        }
        Ok(())
    }

    /// Reads the `[experiment]` section of a whole project configuration (absent section =
    /// defaults) and validates it.
    pub fn from_project_toml(text: &str) -> Result<Self, ExperimentError> {
        let table: toml::Table = toml::from_str(text).map_err(|e| ExperimentError::Toml {
            what: "configuration".into(),
            message: e.to_string(),
        })?;
        let cfg = match table.get("experiment") {
            Some(v) => {
                v.clone()
                    .try_into::<ExperimentConfig>()
                    .map_err(|e| ExperimentError::Toml {
                        what: "[experiment] section".into(),
                        message: e.to_string(),
                    })?
            }
            None => ExperimentConfig::default(),
        };
        cfg.validate()?;
        Ok(cfg)
    }
}

/// SplitMix64 (Steele, Lea, Flood 2014): the `k`-th output (0-based) of the generator started
/// at `seed`. A bijective mixer, so distinct trials get well-spread, distinct seeds.
///
/// ```
/// // First output from state 0 in the reference implementation.
/// assert_eq!(mergeplan::experiment::splitmix64(0, 0), 0xe220a8397b1dcdaf);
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

/// What a trial function returns: the summary row and the estimation trace (empty for
/// strategies without an estimator).
#[derive(Clone, Debug, PartialEq)]
pub struct TrialOutput {
    /// The row for `trials.csv`.
    pub record: TrialRecord,
    /// The cooperation estimate per planner step, for `estimates.csv`.
    pub estimates: Vec<EstimatePoint>,
}

/// One line of `estimates.csv`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EstimateRow {
    /// Strategy of the trial.
    pub strategy: StrategyName,
    /// True c of the trial.
    pub c_true: f64,
    /// Trial index.
    pub trial_id: u64,
    /// Simulation time, s.
    pub time: f64,
    /// Posterior mean of c.
    pub mean: f64,
    /// 5 % quantile of c.
    pub q05: f64,
    /// 95 % quantile of c.
    pub q95: f64,
}

impl EstimateRow {
    /// The estimate point of this row.
    pub fn point(&self) -> EstimatePoint {
        EstimatePoint {
            time: self.time,
            mean: self.mean,
            q05: self.q05,
            q95: self.q95,
        }
    }
}

/// How to run an experiment.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Output directory.
    pub out_dir: PathBuf,
    /// Worker threads (None = one per core).
    pub threads: Option<usize>,
    /// Finish an interrupted run in `out_dir`.
    pub resume: bool,
    /// Delete previous results in `out_dir` and start over.
    pub force: bool,
    /// The slice of trials to run.
    pub shard: Shard,
    /// The whole configuration actually used, written to `DIR/config.toml`.
    pub config_toml: String,
    /// Show a progress bar (only ever drawn when stderr is a terminal).
    pub progress: bool,
}

impl RunOptions {
    /// Options for a fresh run of the whole plan into `out_dir`, no progress bar.
    pub fn new(out_dir: impl Into<PathBuf>, config_toml: impl Into<String>) -> Self {
        RunOptions {
            out_dir: out_dir.into(),
            threads: None,
            resume: false,
            force: false,
            shard: Shard::WHOLE,
            config_toml: config_toml.into(),
            progress: false,
        }
    }
}

/// A trial that returned an error or panicked; the other trials are unaffected and it is
/// run again by `--resume`.
#[derive(Clone, Debug, PartialEq)]
pub struct FailedTrial {
    /// The trial.
    pub spec: TrialSpec,
    /// Its error message.
    pub error: String,
}

/// What one invocation of [`run_experiment`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct RunReport {
    /// Trials of the selected shard.
    pub planned: usize,
    /// Of those, already in `trials.csv` before this run (resume).
    pub already_done: usize,
    /// Trials completed by this run.
    pub completed: usize,
    /// Trials that failed in this run.
    pub failed: Vec<FailedTrial>,
    /// Files whose torn last line was cut off on resume.
    pub repaired: Vec<PathBuf>,
    /// Wall-clock time of this invocation, s.
    pub wall_seconds: f64,
}

/// Errors of the harness, the report and the merge.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// Bad configuration value.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// Unreadable TOML.
    #[error("cannot parse {what}: {message}")]
    Toml {
        /// Which text.
        what: String,
        /// Parser message.
        message: String,
    },
    /// File system error.
    #[error("{path}: {source}")]
    Io {
        /// File concerned.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// Malformed CSV.
    #[error("{path}: {message}")]
    Csv {
        /// File concerned.
        path: PathBuf,
        /// Parser message (with line).
        message: String,
    },
    /// The output directory holds files and neither resume nor force was asked for.
    #[error(
        "output directory {0} already exists and is not empty: pass --resume to finish it or --force to start over"
    )]
    ExistingDir(PathBuf),
    /// `--resume` and `--force` together.
    #[error("--resume and --force exclude each other")]
    ResumeAndForce,
    /// The configuration differs from the one the directory was made with.
    #[error(
        "{path} was written with a different configuration (differs at: {keys}); refusing to mix results; use a new directory or --force"
    )]
    ConfigMismatch {
        /// The stored configuration.
        path: PathBuf,
        /// Dotted keys that differ.
        keys: String,
    },
    /// A stored trial does not belong to the plan.
    #[error("{path}: {message}")]
    PlanMismatch {
        /// File concerned.
        path: PathBuf,
        /// What does not match.
        message: String,
    },
    /// The same trial appears twice.
    #[error("trial {strategy} #{trial_id} appears more than once ({where_})")]
    DuplicateTrial {
        /// Strategy.
        strategy: StrategyName,
        /// Trial index.
        trial_id: u64,
        /// Where.
        where_: String,
    },
    /// The rayon pool could not be built.
    #[error("cannot start {threads} worker threads: {message}")]
    ThreadPool {
        /// Requested threads.
        threads: usize,
        /// Cause.
        message: String,
    },
    /// JSON serialisation failure.
    #[error("cannot write JSON: {0}")]
    Json(String),
    /// Plotting failure.
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
    /// Merge called without inputs, or similar usage error.
    #[error("{0}")]
    Usage(String),
}

pub(crate) fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> ExperimentError + '_ {
    move |source| ExperimentError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `bytes` to `path` through a temporary file in the same directory and a rename, so
/// readers never see a half-written file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ExperimentError> {
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{file_name}.tmp"));
    fs::write(&tmp, bytes).map_err(io_err(&tmp))?;
    fs::rename(&tmp, path).map_err(io_err(path))
}

/// Cuts a torn last line (no final newline, as left by a killed writer) off `path`.
/// Returns whether anything was cut. A missing file is left missing.
pub fn repair_torn_tail(path: &Path) -> Result<bool, ExperimentError> {
    let bytes = match fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(false),
        Err(e) => return Err(io_err(path)(e)),
    };
    if bytes.is_empty() || bytes.ends_with(b"\n") {
        return Ok(false);
    }
    let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let f = OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(io_err(path))?;
    f.set_len(keep as u64).map_err(io_err(path))?;
    Ok(true)
}

/// The complete lines of a CSV file (everything up to the last newline); a torn last line is
/// ignored and reported by the flag. A missing file reads as empty.
fn read_complete<T: serde::de::DeserializeOwned>(
    path: &Path,
) -> Result<(Vec<T>, bool), ExperimentError> {
    let bytes = match fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((Vec::new(), false)),
        Err(e) => return Err(io_err(path)(e)),
    };
    let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let torn = keep < bytes.len();
    let mut reader = csv::Reader::from_reader(&bytes[..keep]);
    let mut out = Vec::new();
    for row in reader.deserialize() {
        out.push(row.map_err(|e| ExperimentError::Csv {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?);
    }
    Ok((out, torn))
}

/// Reads `trials.csv` (complete lines only; the flag says whether a torn last line was
/// skipped).
pub fn read_trials(path: &Path) -> Result<(Vec<TrialRecord>, bool), ExperimentError> {
    read_complete(path)
}

/// Reads `estimates.csv` (complete lines only).
pub fn read_estimates(path: &Path) -> Result<(Vec<EstimateRow>, bool), ExperimentError> {
    read_complete(path)
}

/// Serialises rows as CSV lines, with the header line first when `header` is set.
pub(crate) fn csv_bytes<T: Serialize>(
    rows: &[T],
    header: bool,
    path: &Path,
) -> Result<Vec<u8>, ExperimentError> {
    let mut w = csv::WriterBuilder::new()
        .has_headers(header)
        .from_writer(Vec::new());
    for r in rows {
        w.serialize(r).map_err(|e| ExperimentError::Csv {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    }
    w.into_inner().map_err(|e| ExperimentError::Csv {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Dotted keys where two TOML configurations differ, ignoring `experiment.threads` (the
/// thread count changes no result).
pub fn config_differences(a: &str, b: &str) -> Result<Vec<String>, ExperimentError> {
    let parse = |text: &str, what: &str| -> Result<toml::Table, ExperimentError> {
        let mut t: toml::Table = toml::from_str(text).map_err(|e| ExperimentError::Toml {
            what: what.into(),
            message: e.to_string(),
        })?;
        if let Some(toml::Value::Table(exp)) = t.get_mut("experiment") {
            exp.remove("threads");
        }
        Ok(t)
    };
    let (ta, tb) = (parse(a, "stored config")?, parse(b, "new config")?);
    let mut diffs = Vec::new();
    diff_tables("", &ta, &tb, &mut diffs);
    Ok(diffs)
}

fn diff_tables(prefix: &str, a: &toml::Table, b: &toml::Table, out: &mut Vec<String>) {
    let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
    for k in keys {
        let path = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match (a.get(k), b.get(k)) {
            (Some(toml::Value::Table(x)), Some(toml::Value::Table(y))) => {
                diff_tables(&path, x, y, out)
            }
            (x, y) if x != y => out.push(path),
            _ => {}
        }
    }
}

/// Identifies a trial within an experiment: strategy and trial index.
pub type TrialKey = (StrategyName, u64);

/// Files the harness and the report own inside an experiment directory (removed by
/// `--force`; nothing else is touched).
pub const OWNED_FILES: [&str; 5] = [
    TRIALS_CSV,
    ESTIMATES_CSV,
    CONFIG_TOML,
    crate::summary::SUMMARY_JSON,
    crate::summary::SUMMARY_MD,
];

/// Prepares `dir` for writing per the resume/force rules, returning which trials are already
/// done and the files repaired.
fn prepare_dir(
    opts: &RunOptions,
    all_specs: &[TrialSpec],
) -> Result<(HashSet<TrialKey>, Vec<PathBuf>), ExperimentError> {
    let dir = &opts.out_dir;
    if opts.resume && opts.force {
        return Err(ExperimentError::ResumeAndForce);
    }
    // Catch an unreadable configuration before anything is written.
    toml::from_str::<toml::Table>(&opts.config_toml).map_err(|e| ExperimentError::Toml {
        what: "the configuration to record in config.toml".into(),
        message: e.to_string(),
    })?;
    let non_empty = match fs::read_dir(dir) {
        Ok(mut it) => it.next().is_some(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => false,
        Err(e) => return Err(io_err(dir)(e)),
    };
    let config_path = dir.join(CONFIG_TOML);
    let trials_path = dir.join(TRIALS_CSV);
    let est_path = dir.join(ESTIMATES_CSV);
    if non_empty && !opts.resume && !opts.force {
        return Err(ExperimentError::ExistingDir(dir.clone()));
    }
    if opts.force {
        for f in OWNED_FILES {
            let p = dir.join(f);
            match fs::remove_file(&p) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(io_err(&p)(e)),
            }
        }
        let plots = dir.join(crate::plot::PLOTS_DIR);
        if plots.is_dir() {
            fs::remove_dir_all(&plots).map_err(io_err(&plots))?;
        }
    }
    fs::create_dir_all(dir).map_err(io_err(dir))?;

    let mut done = HashSet::new();
    let mut repaired = Vec::new();
    if opts.resume && config_path.exists() {
        let stored = fs::read_to_string(&config_path).map_err(io_err(&config_path))?;
        let diffs = config_differences(&stored, &opts.config_toml)?;
        if !diffs.is_empty() {
            return Err(ExperimentError::ConfigMismatch {
                path: config_path,
                keys: diffs.join(", "),
            });
        }
    } else if opts.resume && trials_path.exists() {
        return Err(ExperimentError::PlanMismatch {
            path: trials_path,
            message: "trials.csv exists without config.toml beside it: cannot check that it \
                      belongs to this configuration"
                .into(),
        });
    }
    if opts.resume {
        for p in [&trials_path, &est_path] {
            if repair_torn_tail(p)? {
                repaired.push(p.clone());
            }
        }
        let (records, _) = read_trials(&trials_path)?;
        let plan: BTreeMap<(StrategyName, u64), &TrialSpec> = all_specs
            .iter()
            .map(|s| ((s.strategy, s.trial_id), s))
            .collect();
        for r in &records {
            let key = (r.strategy, r.trial_id);
            match plan.get(&key) {
                Some(s) if s.seed == r.seed && s.c_true == r.c_true => {}
                _ => {
                    return Err(ExperimentError::PlanMismatch {
                        path: trials_path.clone(),
                        message: format!(
                            "trial {} #{} (seed {}, c {}) is not in the plan of this configuration",
                            r.strategy, r.trial_id, r.seed, r.c_true
                        ),
                    });
                }
            }
            if !done.insert(key) {
                return Err(ExperimentError::DuplicateTrial {
                    strategy: r.strategy,
                    trial_id: r.trial_id,
                    where_: trials_path.display().to_string(),
                });
            }
        }
        // Trace rows of trials that were in flight when the run stopped have no trial line:
        // drop them, as the trial is run again and writes its trace anew.
        let (rows, _) = read_estimates(&est_path)?;
        let kept: Vec<EstimateRow> = rows
            .iter()
            .filter(|r| done.contains(&(r.strategy, r.trial_id)))
            .copied()
            .collect();
        if kept.len() != rows.len() {
            let bytes = csv_bytes(&kept, true, &est_path)?;
            write_atomic(&est_path, &bytes)?;
        }
    }
    write_atomic(&config_path, opts.config_toml.as_bytes())?;
    Ok((done, repaired))
}

/// Appends whole lines to the result files; one lock, one write call per file per trial.
struct Sink {
    trials: File,
    trials_path: PathBuf,
    trials_header: bool,
    estimates: File,
    estimates_path: PathBuf,
    estimates_header: bool,
}

impl Sink {
    fn open(dir: &Path) -> Result<Sink, ExperimentError> {
        let open = |p: &Path| -> Result<(File, bool), ExperimentError> {
            let f = OpenOptions::new()
                .create(true)
                .append(true)
                .open(p)
                .map_err(io_err(p))?;
            let empty = f.metadata().map_err(io_err(p))?.len() == 0;
            Ok((f, empty))
        };
        let trials_path = dir.join(TRIALS_CSV);
        let estimates_path = dir.join(ESTIMATES_CSV);
        let (trials, trials_header) = open(&trials_path)?;
        let (estimates, estimates_header) = open(&estimates_path)?;
        Ok(Sink {
            trials,
            trials_path,
            trials_header,
            estimates,
            estimates_path,
            estimates_header,
        })
    }

    fn append(&mut self, out: &TrialOutput) -> Result<(), ExperimentError> {
        let r = &out.record;
        if !out.estimates.is_empty() {
            let rows: Vec<EstimateRow> = out
                .estimates
                .iter()
                .map(|p| EstimateRow {
                    strategy: r.strategy,
                    c_true: r.c_true,
                    trial_id: r.trial_id,
                    time: p.time,
                    mean: p.mean,
                    q05: p.q05,
                    q95: p.q95,
                })
                .collect();
            let bytes = csv_bytes(&rows, self.estimates_header, &self.estimates_path)?;
            self.estimates
                .write_all(&bytes)
                .and_then(|_| self.estimates.flush())
                .map_err(io_err(&self.estimates_path))?;
            self.estimates_header = false;
        }
        let bytes = csv_bytes(
            std::slice::from_ref(r),
            self.trials_header,
            &self.trials_path,
        )?;
        self.trials
            .write_all(&bytes)
            .and_then(|_| self.trials.flush())
            .map_err(io_err(&self.trials_path))?;
        self.trials_header = false;
        Ok(())
    }
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "non-string panic payload".into()
    }
}

/// Runs the trials of `specs` (the whole plan; `opts.shard` selects the slice) not yet in
/// `DIR/trials.csv`, in parallel on `opts.threads` threads, appending each result as it
/// finishes. A trial returning `Err` (or panicking) is listed in the report and loses no
/// other result; running again with `resume` retries it. File errors stop the run.
///
/// ```
/// use mergeplan::experiment::*;
/// let dir = std::env::temp_dir().join(format!("mergeplan-doc-{}", std::process::id()));
/// let _ = std::fs::remove_dir_all(&dir);
/// let cfg = ExperimentConfig { trials: 4, ..ExperimentConfig::default() };
/// let opts = RunOptions::new(&dir, "[experiment]\ntrials = 4\n");
/// let report = run_experiment(&plan_trials(&cfg), synthetic_trial, &opts).unwrap();
/// assert_eq!((report.completed, report.failed.len()), (20, 0));
/// let (records, _) = read_trials(&dir.join(TRIALS_CSV)).unwrap();
/// assert_eq!(records.len(), 20);
/// # std::fs::remove_dir_all(&dir).unwrap();
/// ```
pub fn run_experiment<F, E>(
    specs: &[TrialSpec],
    trial_fn: F,
    opts: &RunOptions,
) -> Result<RunReport, ExperimentError>
where
    F: Fn(&TrialSpec) -> Result<TrialOutput, E> + Sync,
    E: fmt::Display,
{
    let start = Instant::now();
    if let Some(t) = opts.threads
        && !(1..=MAX_THREADS).contains(&t)
    {
        return Err(ConfigError {
            field: "threads",
            value: t.to_string(),
            allowed: format!("1 ..= {MAX_THREADS}"),
        }
        .into());
    }
    let mut keys = HashSet::with_capacity(specs.len());
    for s in specs {
        if !keys.insert((s.strategy, s.trial_id)) {
            return Err(ExperimentError::DuplicateTrial {
                strategy: s.strategy,
                trial_id: s.trial_id,
                where_: "the trial plan passed to run_experiment".into(),
            });
        }
    }
    let (done, repaired) = prepare_dir(opts, specs)?;
    let selected = opts.shard.select(specs);
    let planned = selected.len();
    // Rank of each strategy by first appearance in the plan (config order).
    let mut order: BTreeMap<StrategyName, usize> = BTreeMap::new();
    for s in specs {
        let next = order.len();
        order.entry(s.strategy).or_insert(next);
    }
    let mut pending: Vec<TrialSpec> = selected
        .into_iter()
        .filter(|s| !done.contains(&(s.strategy, s.trial_id)))
        .collect();
    let already_done = planned - pending.len();
    // Trial-major order: a partial run covers all strategies evenly.
    pending.sort_by_key(|s| (s.trial_id, order[&s.strategy]));

    let sink = Mutex::new(Sink::open(&opts.out_dir)?);
    let failed = Mutex::new(Vec::new());
    let fatal: Mutex<Option<ExperimentError>> = Mutex::new(None);
    let completed = std::sync::atomic::AtomicUsize::new(0);
    let bar = progress_bar(planned as u64, already_done as u64, opts.progress);

    let threads = opts.threads.unwrap_or(0);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| ExperimentError::ThreadPool {
            threads,
            message: e.to_string(),
        })?;
    pool.install(|| {
        pending.iter().par_bridge().for_each(|spec| {
            if fatal.lock().map(|f| f.is_some()).unwrap_or(true) {
                return;
            }
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| trial_fn(spec)));
            let failure = match result {
                Ok(Ok(out)) => {
                    let r = &out.record;
                    if r.strategy != spec.strategy
                        || r.trial_id != spec.trial_id
                        || r.seed != spec.seed
                        || r.c_true != spec.c_true
                    {
                        Some(format!(
                            "trial function returned the record of {} #{} (seed {}, c {})",
                            r.strategy, r.trial_id, r.seed, r.c_true
                        ))
                    } else {
                        let res = sink.lock().expect("sink lock poisoned").append(&out);
                        match res {
                            Ok(()) => {
                                completed.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                                None
                            }
                            Err(e) => {
                                *fatal.lock().expect("lock poisoned") = Some(e);
                                None
                            }
                        }
                    }
                }
                Ok(Err(e)) => Some(e.to_string()),
                Err(p) => Some(format!("panicked: {}", panic_message(p.as_ref()))),
            };
            if let Some(error) = failure {
                bar.suspend(|| {
                    eprintln!(
                        "trial {} #{} (c {}, seed {}) failed: {error}",
                        spec.strategy, spec.trial_id, spec.c_true, spec.seed
                    )
                });
                let mut f = failed.lock().expect("lock poisoned");
                f.push(FailedTrial { spec: *spec, error });
                bar.set_message(format!("{} failed", f.len()));
            }
            bar.inc(1);
        })
    });
    bar.finish_and_clear();
    if let Some(e) = fatal.into_inner().expect("lock poisoned") {
        return Err(e);
    }
    let mut failed = failed.into_inner().expect("lock poisoned");
    failed.sort_by_key(|f| (order[&f.spec.strategy], f.spec.trial_id));
    Ok(RunReport {
        planned,
        already_done,
        completed: completed.into_inner(),
        failed,
        repaired,
        wall_seconds: start.elapsed().as_secs_f64(),
    })
}

/// Bar over the shard's trials, starting at those already done; the rate and ETA count only
/// this run's trials.
fn progress_bar(len: u64, done: u64, wanted: bool) -> indicatif::ProgressBar {
    if !wanted || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(len),
        indicatif::ProgressDrawTarget::stderr(),
    );
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{elapsed_precise} [{wide_bar}] {pos}/{len} trials  {per_sec}  ETA {eta_precise} {msg}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_position(done);
    bar.reset_eta();
    bar
}

/// A stand-in trial function for testing the harness and dry-running a study layout: it
/// runs no simulation, but returns values of the right kind and rough size, deterministic in
/// the spec (shaped after the paper: `fixed1` and `sidm` brake hard against c = 0, `learned`
/// returns an estimation trace that converges towards the true c).
pub fn synthetic_trial(spec: &TrialSpec) -> Result<TrialOutput, std::convert::Infallible> {
    let strategy_index = StrategyName::ALL
        .iter()
        .position(|s| *s == spec.strategy)
        .unwrap_or(0) as u64;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(splitmix64(spec.seed, strategy_index));
    let coop = spec.c_true >= 0.5;
    let p_brake = match (spec.strategy, coop) {
        (StrategyName::Fixed1, false) => 0.652,
        (StrategyName::Fixed1, true) => 0.004,
        (StrategyName::Sidm, false) => 1.0,
        (StrategyName::Sidm, true) => 0.04,
        _ => 0.0,
    };
    let hard_brake = rng.random_bool(p_brake);
    let hard_brake_time = hard_brake.then(|| rng.random_range(4.0..8.0));
    let min_ttc = if hard_brake {
        rng.random_range(0.5..3.0)
    } else if rng.random_bool(0.25) {
        f64::INFINITY
    } else {
        rng.random_range(4.0..30.0)
    };
    let base_ttm = match (spec.strategy, coop) {
        (StrategyName::Sidm, _) => 8.5,
        (StrategyName::Fixed0, _) | (_, false) => 6.4,
        _ => 7.0,
    };
    let time_to_merge = (!rng.random_bool(0.02)).then(|| base_ttm + rng.random_range(-0.6..0.6));
    let steps = 80u32;
    let estimates = if spec.strategy == StrategyName::Learned {
        let target = if coop { 0.85 } else { 0.12 };
        (0..=steps / 2)
            .map(|i| {
                let t = i as f64 * 0.2;
                let w = (-t / 1.5).exp();
                let mean = target + (0.5 - target) * w + rng.random_range(-0.02..0.02);
                let half = 0.05 + 0.4 * w;
                EstimatePoint {
                    time: t,
                    mean: mean.clamp(0.0, 1.0),
                    q05: (mean - half).clamp(0.0, 1.0),
                    q95: (mean + half).clamp(0.0, 1.0),
                }
            })
            .collect()
    } else {
        Vec::new()
    };
    let plan_ms_median = if spec.strategy == StrategyName::Sidm {
        0.01
    } else {
        rng.random_range(40.0..60.0)
    };
    let record = TrialRecord {
        strategy: spec.strategy,
        c_true: spec.c_true,
        trial_id: spec.trial_id,
        seed: spec.seed,
        hard_brake,
        hard_brake_time,
        collision: hard_brake && rng.random_bool(0.01),
        min_ttc,
        time_to_merge,
        discounted_return: -rng.random_range(20.0..60.0) - if hard_brake { 100.0 } else { 0.0 },
        undiscounted_return: -rng.random_range(60.0..120.0),
        max_abs_accel: rng.random_range(0.5..3.0),
        max_abs_jerk: rng.random_range(0.3..0.6),
        final_c_estimate: estimates.last().map(|p| p.mean),
        plan_ms_median,
        plan_ms_max: plan_ms_median * rng.random_range(1.2..2.5),
        iterations_mean: if spec.strategy == StrategyName::Sidm {
            0.0
        } else {
            1000.0
        },
        steps,
    };
    Ok(TrialOutput { record, estimates })
}

/// Writes the report of an experiment directory from its files: `summary.json`,
/// `summary.md` and (if `plots`) the plots. Returns the summary and the plot stems.
pub fn write_report(
    dir: &Path,
    wall_seconds: f64,
    plots: bool,
) -> Result<(crate::summary::Summary, Vec<PathBuf>), ExperimentError> {
    let summary = crate::summary::write_summary(dir, wall_seconds)?;
    let stems = if plots {
        crate::plot::plot_experiment(dir)?
    } else {
        Vec::new()
    };
    Ok((summary, stems))
}

/// Command-line arguments of `mergeplan experiment` (flatten into the binary's subcommand).
#[derive(clap::Args, Debug, Clone)]
pub struct ExperimentArgs {
    /// Output directory (trials.csv, estimates.csv, config.toml, summary.*, plots/).
    #[arg(long, short)]
    pub out: PathBuf,
    /// Override experiment.trials (trials per strategy).
    #[arg(long)]
    pub trials: Option<u64>,
    /// Override experiment.seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads (default: experiment.threads, else one per core). Changes no result.
    /// 1 ..= 4096: `--threads 0` is refused, not read as "one per core".
    #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=MAX_THREADS as u64))]
    pub threads: Option<usize>,
    /// Finish an interrupted run in --out: skip the trials already in trials.csv.
    #[arg(long, conflicts_with = "force")]
    pub resume: bool,
    /// Delete the previous results in --out and start over.
    #[arg(long)]
    pub force: bool,
    /// Run only shard K of N (1-based), e.g. --shard 3/8; combine with `mergeplan merge`.
    #[arg(long, default_value = "1/1")]
    pub shard: Shard,
    /// No progress bar (it is never drawn when stderr is not a terminal).
    #[arg(long)]
    pub no_progress: bool,
    /// Skip the plots.
    #[arg(long)]
    pub no_plots: bool,
    /// Run a synthetic stand-in trial instead of the simulation (no model is run): tests a
    /// study's layout, sharding, resume and merge in seconds. Marked in config.toml.
    #[arg(long)]
    pub dry_run: bool,
}

/// Top-level key added to `config.toml` by `--dry-run`.
pub const DRY_RUN_KEY: &str = "dry_run";

impl ExperimentArgs {
    /// Applies the command-line overrides to the `[experiment]` section; call before the
    /// configuration is serialised for `config.toml`.
    pub fn apply_overrides(&self, cfg: &mut ExperimentConfig) {
        if let Some(t) = self.trials {
            cfg.trials = t;
        }
        if let Some(s) = self.seed {
            cfg.seed = s;
        }
    }
}

/// Command-line arguments of `mergeplan report`.
#[derive(clap::Args, Debug, Clone)]
pub struct ReportArgs {
    /// Experiment directory (from `experiment` or `merge`).
    pub dir: PathBuf,
    /// Skip the plots.
    #[arg(long)]
    pub no_plots: bool,
}

/// Runs `mergeplan report`: rewrites the summary and the plots of an experiment directory
/// from its `config.toml`, `trials.csv` and `estimates.csv`, without running a trial (after a
/// change to the report or plot code, or to look at an unfinished run). Keeps the stored
/// `wall_seconds`.
pub fn report_command(
    args: &ReportArgs,
) -> Result<(crate::summary::Summary, Vec<PathBuf>), ExperimentError> {
    let config = args.dir.join(CONFIG_TOML);
    if !config.is_file() {
        return Err(ExperimentError::Usage(format!(
            "{} is not an experiment directory (no {CONFIG_TOML})",
            args.dir.display()
        )));
    }
    let wall = crate::summary::stored_wall_seconds(&args.dir);
    write_report(&args.dir, wall, !args.no_plots)
}

/// What `mergeplan experiment` did.
#[derive(Clone, Debug)]
pub struct CommandOutcome {
    /// Output directory.
    pub out: PathBuf,
    /// The run.
    pub run: RunReport,
    /// The summary written.
    pub summary: crate::summary::Summary,
    /// Plot stems written.
    pub plots: Vec<PathBuf>,
}

impl fmt::Display for CommandOutcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let r = &self.run;
        writeln!(
            f,
            "{} trials in this shard: {} already done, {} run now, {} failed ({:.1} s)",
            r.planned,
            r.already_done,
            r.completed,
            r.failed.len(),
            r.wall_seconds
        )?;
        for p in &r.repaired {
            writeln!(f, "repaired a torn last line in {}", p.display())?;
        }
        for t in &r.failed {
            writeln!(
                f,
                "FAILED {} #{} (c {}, seed {}): {}",
                t.spec.strategy, t.spec.trial_id, t.spec.c_true, t.spec.seed, t.error
            )?;
        }
        if !r.failed.is_empty() {
            writeln!(f, "rerun with --resume to retry the failed trials")?;
        }
        writeln!(
            f,
            "wrote {}",
            self.out.join(crate::summary::SUMMARY_MD).display()
        )?;
        for p in &self.plots {
            writeln!(f, "wrote {}.{{png,svg}}", p.display())?;
        }
        Ok(())
    }
}

/// Runs `mergeplan experiment`: plans the trials of `exp`, runs the selected shard with
/// `trial_fn`, then writes the summary and plots. `config_toml` is the whole configuration
/// actually used (after [`ExperimentArgs::apply_overrides`]).
pub fn run_command<F, E>(
    args: &ExperimentArgs,
    exp: &ExperimentConfig,
    config_toml: String,
    trial_fn: F,
) -> Result<CommandOutcome, ExperimentError>
where
    F: Fn(&TrialSpec) -> Result<TrialOutput, E> + Sync,
    E: fmt::Display,
{
    exp.validate()?;
    let stored = ExperimentConfig::from_project_toml(&config_toml)?;
    if config_differences(&toml_section(&stored)?, &toml_section(exp)?)?.is_empty() {
        let specs = plan_trials(exp);
        let mut opts = RunOptions {
            out_dir: args.out.clone(),
            threads: args.threads.or(exp.threads),
            resume: args.resume,
            force: args.force,
            shard: args.shard,
            config_toml,
            progress: !args.no_progress,
        };
        let run = if args.dry_run {
            // Marked in config.toml, so a dry run and a real run never resume or merge into
            // each other.
            opts.config_toml = format!("{DRY_RUN_KEY} = true\n{}", opts.config_toml);
            run_experiment(&specs, synthetic_trial, &opts)?
        } else {
            run_experiment(&specs, trial_fn, &opts)?
        };
        let (summary, plots) = write_report(&args.out, run.wall_seconds, !args.no_plots)?;
        Ok(CommandOutcome {
            out: args.out.clone(),
            run,
            summary,
            plots,
        })
    } else {
        Err(ExperimentError::Usage(
            "the [experiment] section of the configuration text differs from the experiment \
             configuration passed (apply the overrides before serialising the configuration)"
                .into(),
        ))
    }
}

fn toml_section(exp: &ExperimentConfig) -> Result<String, ExperimentError> {
    let mut t = toml::Table::new();
    t.insert(
        "experiment".into(),
        toml::Value::try_from(exp).map_err(|e| ExperimentError::Toml {
            what: "experiment configuration".into(),
            message: e.to_string(),
        })?,
    );
    Ok(t.to_string())
}
