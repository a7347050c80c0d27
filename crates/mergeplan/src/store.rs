//! The results directory: the files an experiment leaves in its output directory `DIR`, how
//! they are written so that a killed process never leaves a half-written one, how they are
//! read back, and the lock that keeps two processes out of one directory. Every other module
//! reads and writes results through this one; it knows only the records of [`crate::record`]
//! (nothing of the plan, the runner or the report).
//!
//! - `DIR/config.toml`: the configuration actually used (compared on resume and merge);
//! - `DIR/trials.csv`: one [`TrialRecord`] per line, in completion order;
//! - `DIR/estimates.csv`: the estimation trace ([`EstimateRow`]) of every trial that returned
//!   one (the `learned` strategy), written *before* its trial line, so a line in `trials.csv`
//!   marks its trace complete;
//! - `DIR/warnings.csv`: the world's warnings ([`WarningRow`], SUMO's) of the trials that
//!   gave any, written before their trial lines like the traces;
//! - `DIR/failed.csv`: one [`FailedRow`] per failed attempt at a trial (an error or a
//!   panic), with its reason; a trial that later succeeds (on `--resume`) has its line in
//!   `trials.csv` too, which supersedes its failures ([`current_failures`]);
//! - `DIR/shard.txt`: which slice of the plan the directory holds (`K/N`, `1/1` for a whole
//!   run), so that a resume with another `--shard` is refused instead of mixing shards; the
//!   store keeps it as an opaque label ([`read_shard_record`]), the plan gives it meaning;
//! - `DIR/summary.json`, `DIR/summary.md`, `DIR/plots/`: the report;
//! - `DIR/mergeplan.lock`: present while a process writes to `DIR` ([`DirLock`]).
//!
//! Appends are whole lines, one `write_all` per trial ([`TrialAppender`]); every other file
//! goes to a temporary name and is renamed into place ([`write_atomic`]); a torn last line
//! (a writer killed mid-line) is cut off on resume ([`repair_torn_tail`]) and skipped by the
//! readers.
//!
//! ```
//! use mergeplan::store::{write_atomic, read_trials, TRIALS_CSV};
//! let dir = std::env::temp_dir().join(format!("mergeplan-store-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join(TRIALS_CSV);
//! // A header and a torn line (a writer killed mid-line): the torn line is not a record.
//! write_atomic(&path, b"strategy,c_true\nfixed0,0.").unwrap();
//! let (records, torn) = read_trials(&path).unwrap();
//! assert!(records.is_empty() && torn);
//! # std::fs::remove_dir_all(&dir).unwrap();
//! ```

use crate::record::{
    EstimateRow, FailedRow, StrategyName, TrialKey, TrialOutput, TrialRecord, TrialSpec, WarningRow,
};
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet, HashSet};
use std::fmt;
use std::fs::{self, File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// Name of the per-trial results file inside an experiment directory.
pub const TRIALS_CSV: &str = "trials.csv";
/// Name of the estimation-trace file inside an experiment directory.
pub const ESTIMATES_CSV: &str = "estimates.csv";
/// Top-level key added to `config.toml` by a dry run, so that a dry run and a real run never
/// resume or combine into each other (their configurations differ at this key), and the
/// report can say that its trials are synthetic.
pub const DRY_RUN_KEY: &str = "dry_run";
/// Name of the failed-attempts file inside an experiment directory.
pub const FAILED_CSV: &str = "failed.csv";
/// Name of the file of the world's warnings inside an experiment directory (written at the
/// first warning, like `failed.csv`).
pub const WARNINGS_CSV: &str = "warnings.csv";
/// Name of the configuration copy inside an experiment directory.
pub const CONFIG_TOML: &str = "config.toml";
/// File name of the JSON summary.
pub const SUMMARY_JSON: &str = "summary.json";
/// File name of the Markdown report.
pub const SUMMARY_MD: &str = "summary.md";
/// Subdirectory of the plots.
pub const PLOTS_DIR: &str = "plots";
/// Name of the lock file held while a process writes to the directory.
pub const LOCK_FILE: &str = "mergeplan.lock";
/// Name of the shard record: the `K/N` label of the slice of the plan the directory holds.
pub const SHARD_TXT: &str = "shard.txt";

/// Files the harness and the report own inside an experiment directory (removed by
/// `--force`, with [`PLOTS_DIR`]; nothing else is touched).
pub const OWNED_FILES: [&str; 8] = [
    TRIALS_CSV,
    ESTIMATES_CSV,
    FAILED_CSV,
    WARNINGS_CSV,
    CONFIG_TOML,
    SHARD_TXT,
    SUMMARY_JSON,
    SUMMARY_MD,
];

/// A results directory that cannot be read, written or used as asked.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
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
    /// Unreadable TOML.
    #[error("cannot parse {what}: {message}")]
    Toml {
        /// Which text.
        what: String,
        /// Parser message.
        message: String,
    },
    /// The output directory holds files and neither resume nor force was asked for.
    #[error(
        "output directory {0} already exists and is not empty: pass --resume to finish it or --force to start over"
    )]
    ExistingDir(PathBuf),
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
    /// A resume asked for another shard than the one the directory holds.
    #[error(
        "{dir} holds shard {stored} (recorded in {record}), not shard {requested}: resume it with --shard {stored}, or give shard {requested} a directory of its own"
    )]
    ShardMismatch {
        /// The directory.
        dir: PathBuf,
        /// Its shard record file.
        record: PathBuf,
        /// The shard it holds.
        stored: String,
        /// The shard asked for.
        requested: String,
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
    /// Another live process holds the directory's lock.
    #[error(
        "{dir} is in use by {holder} (lock file {lock}); wait for that run to finish or stop it"
    )]
    Locked {
        /// The directory.
        dir: PathBuf,
        /// Its lock file.
        lock: PathBuf,
        /// Who holds it, as recorded in the lock file.
        holder: LockHolder,
    },
}

pub(crate) fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> StoreError + '_ {
    move |source| StoreError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `bytes` to `path` through a temporary file in the same directory and a rename, so
/// readers never see a half-written file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), StoreError> {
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
pub fn repair_torn_tail(path: &Path) -> Result<bool, StoreError> {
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
) -> Result<(Vec<T>, bool), StoreError> {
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
        out.push(row.map_err(|e| {
            let mut message = e.to_string();
            if message.contains("missing field") {
                // The one way a column goes missing from a file this crate wrote.
                message.push_str(
                    " (written by another version of mergeplan, whose columns or metric \
                     definitions differ: run the study again into a new directory)",
                );
            }
            StoreError::Csv {
                path: path.to_path_buf(),
                message,
            }
        })?);
    }
    Ok((out, torn))
}

/// Reads `trials.csv` (complete lines only; the flag says whether a torn last line was
/// skipped).
pub fn read_trials(path: &Path) -> Result<(Vec<TrialRecord>, bool), StoreError> {
    read_complete(path)
}

/// Reads `failed.csv` (complete lines only; a missing file holds no failures).
pub fn read_failed(path: &Path) -> Result<(Vec<FailedRow>, bool), StoreError> {
    read_complete(path)
}

/// The failures that stand: for each trial of `failed` with no line in `records`, its last
/// failed attempt (the highest `attempt`), ordered by strategy and trial.
///
/// ```
/// use mergeplan::record::{FailedRow, StrategyName, TrialSpec};
/// use mergeplan::store::current_failures;
/// let spec = |id| TrialSpec { strategy: StrategyName::Fixed0, c_true: 0.0, trial_id: id, seed: id };
/// let failed = [
///     FailedRow::new(&spec(1), 1, "first"),
///     FailedRow::new(&spec(1), 2, "second"),
///     FailedRow::new(&spec(2), 1, "later succeeded"),
/// ];
/// let now = current_failures(&failed, &[(StrategyName::Fixed0, 2)].into_iter().collect());
/// assert_eq!(now.len(), 1);
/// assert_eq!((now[0].trial_id, now[0].error.as_str()), (1, "second"));
/// ```
pub fn current_failures(failed: &[FailedRow], done: &HashSet<TrialKey>) -> Vec<FailedRow> {
    let mut last: BTreeMap<TrialKey, &FailedRow> = BTreeMap::new();
    for f in failed.iter().filter(|f| !done.contains(&f.key())) {
        let e = last.entry(f.key()).or_insert(f);
        if f.attempt >= e.attempt {
            *e = f;
        }
    }
    last.into_values().cloned().collect()
}

/// Reads `warnings.csv` (complete lines only; a missing file holds no warnings).
pub fn read_warnings(path: &Path) -> Result<(Vec<WarningRow>, bool), StoreError> {
    read_complete(path)
}

/// Reads `estimates.csv` (complete lines only).
pub fn read_estimates(path: &Path) -> Result<(Vec<EstimateRow>, bool), StoreError> {
    read_complete(path)
}

/// Reads a text file of the directory (e.g. `config.toml`).
pub fn read_text(path: &Path) -> Result<String, StoreError> {
    fs::read_to_string(path).map_err(io_err(path))
}

/// Serialises rows as CSV lines, with the header line first when `header` is set.
pub fn csv_bytes<T: Serialize>(
    rows: &[T],
    header: bool,
    path: &Path,
) -> Result<Vec<u8>, StoreError> {
    let mut w = csv::WriterBuilder::new()
        .has_headers(header)
        .from_writer(Vec::new());
    for r in rows {
        w.serialize(r).map_err(|e| StoreError::Csv {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    }
    w.into_inner().map_err(|e| StoreError::Csv {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Dotted keys where two TOML configurations differ, ignoring `experiment.threads` (the
/// thread count changes no result).
///
/// ```
/// use mergeplan::store::config_differences;
/// let a = "[experiment]\nseed = 1\nthreads = 2\n[world]\ndt = 0.1\n";
/// let b = "[experiment]\nseed = 2\n[world]\ndt = 0.1\n";
/// assert_eq!(config_differences(a, b).unwrap(), ["experiment.seed"]);
/// ```
pub fn config_differences(a: &str, b: &str) -> Result<Vec<String>, StoreError> {
    let parse = |text: &str, what: &str| -> Result<toml::Table, StoreError> {
        let mut t: toml::Table = toml::from_str(text).map_err(|e| StoreError::Toml {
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

/// The keys that keep a run with `new` from resuming a directory written with `stored`:
/// [`config_differences`], except that a larger `experiment.trials` extends the study (trial
/// k's seed and true c depend only on k, so the stored trials are the first trials of the
/// larger plan). A smaller one is named with both values, as a study is not cut.
///
/// ```
/// use mergeplan::store::resume_differences;
/// let stored = "[experiment]\ntrials = 40\n";
/// assert!(resume_differences(stored, "[experiment]\ntrials = 60\n").unwrap().is_empty());
/// let cut = resume_differences(stored, "[experiment]\ntrials = 30\n").unwrap();
/// assert!(cut[0].starts_with("experiment.trials (30 here, 40 in the directory"));
/// ```
pub fn resume_differences(stored: &str, new: &str) -> Result<Vec<String>, StoreError> {
    let mut diffs = config_differences(stored, new)?;
    let Some(at) = diffs.iter().position(|k| k == "experiment.trials") else {
        return Ok(diffs);
    };
    let trials = |text: &str| {
        toml::from_str::<toml::Table>(text)
            .ok()
            .and_then(|t| t.get("experiment")?.get("trials")?.as_integer())
    };
    match (trials(stored), trials(new)) {
        (Some(old), Some(now)) if now > old => {
            diffs.remove(at);
        }
        (Some(old), Some(now)) => {
            diffs[at] = format!(
                "experiment.trials ({now} here, {old} in the directory: a study is extended with \
                 more trials, never cut; pass --trials {old} or more)"
            );
        }
        // An absent key is the default; no extension is read into it.
        _ => {}
    }
    Ok(diffs)
}

fn diff_tables(prefix: &str, a: &toml::Table, b: &toml::Table, out: &mut Vec<String>) {
    let keys: BTreeSet<&String> = a.keys().chain(b.keys()).collect();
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

/// The `wall_seconds` of the `summary.json` in `dir`, 0 when there is none.
pub fn stored_wall_seconds(dir: &Path) -> f64 {
    fs::read_to_string(dir.join(SUMMARY_JSON))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v.get("wall_seconds").and_then(|w| w.as_f64()))
        .unwrap_or(0.0)
}

/// Whether `dir` holds anything besides its lock file (a missing directory holds nothing).
pub fn holds_files(dir: &Path) -> Result<bool, StoreError> {
    match fs::read_dir(dir) {
        Ok(entries) => {
            for e in entries {
                let e = e.map_err(io_err(dir))?;
                if e.file_name() != LOCK_FILE {
                    return Ok(true);
                }
            }
            Ok(false)
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(io_err(dir)(e)),
    }
}

/// Removes the files of [`OWNED_FILES`] and the plots directory from `dir`, nothing else.
pub fn remove_owned(dir: &Path) -> Result<(), StoreError> {
    for f in OWNED_FILES {
        let p = dir.join(f);
        match fs::remove_file(&p) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(io_err(&p)(e)),
        }
    }
    let plots = dir.join(PLOTS_DIR);
    if plots.is_dir() {
        fs::remove_dir_all(&plots).map_err(io_err(&plots))?;
    }
    Ok(())
}

/// What [`prepare_run_dir`] found in the directory.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Prepared {
    /// Trials already in `trials.csv` (resume).
    pub done: HashSet<TrialKey>,
    /// Files whose torn last line was cut off.
    pub repaired: Vec<PathBuf>,
    /// Failed attempts recorded in `failed.csv` before this run (resume).
    pub failed: Vec<FailedRow>,
}

/// Prepares the existing directory `dir` (held with a [`DirLock`]) for a run of `plan` (the
/// trials of the shard labelled `shard`, e.g. `"2/4"`) with the configuration
/// `config_toml`: refuses a directory with files unless `resume` or `force`; with `force`
/// removes the owned files; with `resume` checks the stored configuration, the shard record
/// and the stored trials against this run's, repairs torn tails and drops the trace rows of
/// trials that have no trial line. Finally writes `config.toml` and the shard record.
/// Nothing is written when a check fails.
///
/// A directory without a shard record (written before the record existed) is resumed when
/// every trial it holds belongs to `plan`.
pub fn prepare_run_dir(
    dir: &Path,
    config_toml: &str,
    shard: &str,
    resume: bool,
    force: bool,
    plan: &[TrialSpec],
) -> Result<Prepared, StoreError> {
    let config_path = dir.join(CONFIG_TOML);
    let trials_path = dir.join(TRIALS_CSV);
    let est_path = dir.join(ESTIMATES_CSV);
    let failed_path = dir.join(FAILED_CSV);
    if !resume && !force && holds_files(dir)? {
        return Err(StoreError::ExistingDir(dir.to_path_buf()));
    }
    if force {
        remove_owned(dir)?;
    }
    if resume
        && let Some(stored) = read_shard_record(dir)?
        && stored != shard.trim()
    {
        return Err(StoreError::ShardMismatch {
            dir: dir.to_path_buf(),
            record: dir.join(SHARD_TXT),
            stored,
            requested: shard.trim().to_string(),
        });
    }
    let mut prepared = Prepared::default();
    if resume && config_path.exists() {
        let stored = read_text(&config_path)?;
        let diffs = resume_differences(&stored, config_toml)?;
        if !diffs.is_empty() {
            return Err(StoreError::ConfigMismatch {
                path: config_path,
                keys: diffs.join(", "),
            });
        }
    } else if resume && trials_path.exists() {
        return Err(StoreError::PlanMismatch {
            path: trials_path,
            message: "trials.csv exists without config.toml beside it: cannot check that it \
                      belongs to this configuration"
                .into(),
        });
    }
    if resume {
        for p in [&trials_path, &est_path, &failed_path] {
            if repair_torn_tail(p)? {
                prepared.repaired.push(p.clone());
            }
        }
        let (records, _) = read_trials(&trials_path)?;
        let by_key: BTreeMap<TrialKey, &TrialSpec> =
            plan.iter().map(|s| ((s.strategy, s.trial_id), s)).collect();
        for r in &records {
            let key = (r.strategy, r.trial_id);
            match by_key.get(&key) {
                Some(s) if s.seed == r.seed && s.c_true == r.c_true => {}
                _ => {
                    return Err(StoreError::PlanMismatch {
                        path: trials_path.clone(),
                        message: format!(
                            "trial {} #{} (seed {}, c {}) is not in the plan of this \
                             configuration and shard {}",
                            r.strategy,
                            r.trial_id,
                            r.seed,
                            r.c_true,
                            shard.trim()
                        ),
                    });
                }
            }
            if !prepared.done.insert(key) {
                return Err(StoreError::DuplicateTrial {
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
            .filter(|r| prepared.done.contains(&(r.strategy, r.trial_id)))
            .copied()
            .collect();
        if kept.len() != rows.len() {
            let bytes = csv_bytes(&kept, true, &est_path)?;
            write_atomic(&est_path, &bytes)?;
        }
        // Their warnings likewise.
        let warnings_path = dir.join(WARNINGS_CSV);
        let (rows, _) = read_warnings(&warnings_path)?;
        let kept: Vec<&WarningRow> = rows
            .iter()
            .filter(|r| prepared.done.contains(&(r.strategy, r.trial_id)))
            .collect();
        if kept.len() != rows.len() {
            let bytes = csv_bytes(&kept, true, &warnings_path)?;
            write_atomic(&warnings_path, &bytes)?;
        }
        prepared.failed = read_failed(&failed_path)?.0;
    }
    write_atomic(&config_path, config_toml.as_bytes())?;
    write_shard_record(dir, shard)?;
    Ok(prepared)
}

/// The shard label recorded in `dir` (`DIR/shard.txt`, trimmed), `None` when there is none.
///
/// ```
/// use mergeplan::store::{read_shard_record, write_shard_record};
/// let dir = std::env::temp_dir().join(format!("mergeplan-shard-doc-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// assert_eq!(read_shard_record(&dir).unwrap(), None);
/// write_shard_record(&dir, "2/4").unwrap();
/// assert_eq!(read_shard_record(&dir).unwrap().as_deref(), Some("2/4"));
/// # std::fs::remove_dir_all(&dir).unwrap();
/// ```
pub fn read_shard_record(dir: &Path) -> Result<Option<String>, StoreError> {
    let path = dir.join(SHARD_TXT);
    match fs::read_to_string(&path) {
        Ok(text) => Ok(Some(text.trim().to_string())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(io_err(&path)(e)),
    }
}

/// Records the shard label `shard` in `dir` (atomically, one line).
pub fn write_shard_record(dir: &Path, shard: &str) -> Result<(), StoreError> {
    write_atomic(
        &dir.join(SHARD_TXT),
        format!("{}\n", shard.trim()).as_bytes(),
    )
}

/// Appends whole trials to `trials.csv` and `estimates.csv`: each trial's rows are
/// serialised in memory and written with one `write_all` per file, the trace first, so a
/// killed process leaves at most a torn last line and a line in `trials.csv` marks its trace
/// complete.
pub struct TrialAppender {
    trials: File,
    trials_path: PathBuf,
    trials_header: bool,
    estimates: File,
    estimates_path: PathBuf,
    estimates_header: bool,
    failed: Option<(File, bool)>,
    failed_path: PathBuf,
    warnings: Option<(File, bool)>,
    warnings_path: PathBuf,
}

/// Opens `path` for appending, creating it; whether it was empty (a header is due).
fn open_append(path: &Path) -> Result<(File, bool), StoreError> {
    let f = OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(io_err(path))?;
    let empty = f.metadata().map_err(io_err(path))?.len() == 0;
    Ok((f, empty))
}

/// Appends `rows` to the file of `slot` at `path` as whole lines (opening it at the first
/// rows, so that a run without any leaves no file), the header first into an empty file.
fn append_rows<T: Serialize>(
    slot: &mut Option<(File, bool)>,
    path: &Path,
    rows: &[T],
) -> Result<(), StoreError> {
    if slot.is_none() {
        *slot = Some(open_append(path)?);
    }
    let (file, header) = slot.as_mut().expect("opened above");
    let bytes = csv_bytes(rows, *header, path)?;
    file.write_all(&bytes)
        .and_then(|_| file.flush())
        .map_err(io_err(path))?;
    *header = false;
    Ok(())
}

impl TrialAppender {
    /// Opens (creating if needed) the two files of `dir` for appending; a header line is
    /// written first into a file that is empty. `failed.csv` and `warnings.csv` are
    /// opened at their first line, so that a run without any leaves no such file.
    pub fn open(dir: &Path) -> Result<TrialAppender, StoreError> {
        let trials_path = dir.join(TRIALS_CSV);
        let estimates_path = dir.join(ESTIMATES_CSV);
        let (trials, trials_header) = open_append(&trials_path)?;
        let (estimates, estimates_header) = open_append(&estimates_path)?;
        let failed_path = dir.join(FAILED_CSV);
        let warnings_path = dir.join(WARNINGS_CSV);
        let existing = |p: &Path| -> Result<Option<(File, bool)>, StoreError> {
            if p.exists() {
                open_append(p).map(Some)
            } else {
                Ok(None)
            }
        };
        Ok(TrialAppender {
            trials,
            trials_path,
            trials_header,
            estimates,
            estimates_path,
            estimates_header,
            failed: existing(&failed_path)?,
            failed_path,
            warnings: existing(&warnings_path)?,
            warnings_path,
        })
    }

    /// Appends one failed attempt to `failed.csv` (one flushed line).
    pub fn append_failure(&mut self, row: &FailedRow) -> Result<(), StoreError> {
        append_rows(
            &mut self.failed,
            &self.failed_path,
            std::slice::from_ref(row),
        )
    }

    /// Appends one trial: its estimate rows and its warnings (if any), then its trial line
    /// (which marks the other two complete).
    pub fn append(&mut self, out: &TrialOutput) -> Result<(), StoreError> {
        if !out.warnings.is_empty() {
            append_rows(&mut self.warnings, &self.warnings_path, &out.warning_rows())?;
        }
        if !out.estimates.is_empty() {
            let rows = out.estimate_rows();
            let bytes = csv_bytes(&rows, self.estimates_header, &self.estimates_path)?;
            self.estimates
                .write_all(&bytes)
                .and_then(|_| self.estimates.flush())
                .map_err(io_err(&self.estimates_path))?;
            self.estimates_header = false;
        }
        let bytes = csv_bytes(
            std::slice::from_ref(&out.record),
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

/// The process recorded in a lock file.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LockHolder {
    /// Its process id.
    pub pid: Option<u32>,
    /// The host it runs on.
    pub host: Option<String>,
}

impl LockHolder {
    /// This process.
    pub fn current() -> LockHolder {
        LockHolder {
            pid: Some(std::process::id()),
            host: host_name(),
        }
    }

    /// Reads the lock file's text (`pid N` and `host NAME` lines; anything else is ignored).
    pub fn parse(text: &str) -> LockHolder {
        let mut h = LockHolder::default();
        for line in text.lines() {
            if let Some(p) = line.strip_prefix("pid ") {
                h.pid = p.trim().parse().ok();
            } else if let Some(n) = line.strip_prefix("host ") {
                h.host = Some(n.trim().to_string()).filter(|n| !n.is_empty());
            }
        }
        h
    }

    /// The lock file's text for this holder.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        if let Some(p) = self.pid {
            s.push_str(&format!("pid {p}\n"));
        }
        if let Some(h) = &self.host {
            s.push_str(&format!("host {h}\n"));
        }
        s
    }
}

impl fmt::Display for LockHolder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.pid, &self.host) {
            (Some(p), Some(h)) => write!(f, "pid {p} on host {h}"),
            (Some(p), None) => write!(f, "pid {p}"),
            (None, _) => f.write_str("a process that has not recorded its pid"),
        }
    }
}

/// The host name (Linux: the kernel's, as `hostname` prints it); `None` where unknown.
fn host_name() -> Option<String> {
    fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| fs::read_to_string("/etc/hostname"))
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
}

/// Whether process `pid` exists on this host (Linux: `/proc/PID`). Elsewhere it cannot be
/// told, and every process is taken to be alive.
fn pid_is_running(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        Path::new("/proc").join(pid.to_string()).exists()
    } else {
        true
    }
}

/// A lock file left by a process that no longer holds it, taken over by [`DirLock::acquire`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StaleLock {
    /// The lock file.
    pub path: PathBuf,
    /// The process it names.
    pub holder: LockHolder,
}

impl fmt::Display for StaleLock {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "taking over the stale lock {} of {}: that process is no longer running",
            self.path.display(),
            self.holder
        )
    }
}

/// How liveness of a lock's holder is decided.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Liveness {
    /// The kernel's advisory lock (`flock`) on the lock file: held exactly as long as the
    /// holder's process lives, released by the kernel however it ends (SIGKILL included),
    /// across hosts on a network file system that supports locks, and blind to pid reuse.
    KernelLock,
    /// Fallback where the file system has no locks: the recorded pid is alive on this host.
    /// A lock of another host counts as alive (it cannot be checked from here).
    RecordedPid,
}

/// Exclusive use of a results directory by this process, for as long as the value lives.
///
/// The lock file `DIR/mergeplan.lock` names its holder (pid and host). Liveness is the
/// kernel's advisory lock on that file, so a process killed with SIGKILL leaves a file that
/// nobody holds: the next [`DirLock::acquire`] takes it over ([`DirLock::took_over`] says
/// whose it was). On a file system without advisory locks the recorded pid is checked
/// (`/proc/PID`) instead. Dropping the value removes the file.
///
/// ```
/// use mergeplan::store::{DirLock, StoreError};
/// let dir = std::env::temp_dir().join(format!("mergeplan-lock-doc-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// let lock = DirLock::acquire(&dir).unwrap();
/// // A second holder, even in the same process, is refused, naming the first.
/// let err = DirLock::acquire(&dir).unwrap_err();
/// assert!(matches!(err, StoreError::Locked { .. }));
/// assert!(err.to_string().contains(&format!("pid {}", std::process::id())));
/// drop(lock);
/// assert!(!dir.join("mergeplan.lock").exists());
/// # std::fs::remove_dir_all(&dir).unwrap();
/// ```
#[derive(Debug)]
pub struct DirLock {
    path: PathBuf,
    took_over: Option<StaleLock>,
    // Held open: closing it releases the kernel lock.
    _file: File,
}

impl DirLock {
    /// Takes the lock of the existing directory `dir`, or fails at once with
    /// [`StoreError::Locked`] naming the live holder.
    pub fn acquire(dir: &Path) -> Result<DirLock, StoreError> {
        Self::acquire_with(dir, Liveness::KernelLock)
    }

    fn acquire_with(dir: &Path, mut liveness: Liveness) -> Result<DirLock, StoreError> {
        let path = dir.join(LOCK_FILE);
        let locked = |holder: LockHolder| StoreError::Locked {
            dir: dir.to_path_buf(),
            lock: path.clone(),
            holder,
        };
        loop {
            let mut file = OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .map_err(io_err(&path))?;
            if liveness == Liveness::KernelLock {
                match file.try_lock() {
                    Ok(()) => {}
                    Err(fs::TryLockError::WouldBlock) => {
                        return Err(locked(read_holder(&path)));
                    }
                    Err(fs::TryLockError::Error(e))
                        if e.kind() == std::io::ErrorKind::Unsupported =>
                    {
                        liveness = Liveness::RecordedPid;
                    }
                    Err(fs::TryLockError::Error(e)) => return Err(io_err(&path)(e)),
                }
                // The previous holder removes the file on release: if it did so between our
                // open and our lock, we hold an orphan; start again on the new file.
                if liveness == Liveness::KernelLock && !is_same_file(&file, &path) {
                    continue;
                }
            }
            let mut previous = String::new();
            file.read_to_string(&mut previous).map_err(io_err(&path))?;
            let me = LockHolder::current();
            let took_over = if previous.trim().is_empty() {
                None
            } else {
                let holder = LockHolder::parse(&previous);
                if liveness == Liveness::RecordedPid && is_alive(&holder, &me) {
                    return Err(locked(holder));
                }
                Some(StaleLock {
                    path: path.clone(),
                    holder,
                })
            };
            file.set_len(0)
                .and_then(|_| file.seek(SeekFrom::Start(0)))
                .and_then(|_| file.write_all(me.to_text().as_bytes()))
                .and_then(|_| file.flush())
                .map_err(io_err(&path))?;
            held_locks().push(path.clone());
            return Ok(DirLock {
                path,
                took_over,
                _file: file,
            });
        }
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The stale lock this one replaced, if the file was left by a process that had died.
    pub fn took_over(&self) -> Option<&StaleLock> {
        self.took_over.as_ref()
    }

    /// The live process holding `dir`'s lock, if any (without taking it).
    pub fn holder_of(dir: &Path) -> Result<Option<LockHolder>, StoreError> {
        let path = dir.join(LOCK_FILE);
        let file = match File::open(&path) {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(io_err(&path)(e)),
        };
        match file.try_lock_shared() {
            Ok(()) => Ok(None),
            Err(fs::TryLockError::WouldBlock) => Ok(Some(read_holder(&path))),
            Err(fs::TryLockError::Error(e)) if e.kind() == std::io::ErrorKind::Unsupported => {
                let holder = read_holder(&path);
                Ok(is_alive(&holder, &LockHolder::current()).then_some(holder))
            }
            Err(fs::TryLockError::Error(e)) => Err(io_err(&path)(e)),
        }
    }
}

impl Drop for DirLock {
    fn drop(&mut self) {
        let mut held = held_locks();
        if let Some(i) = held.iter().position(|p| *p == self.path) {
            held.swap_remove(i);
        }
        // Removed while still held, so nobody can take the file over in between.
        let _ = fs::remove_file(&self.path);
    }
}

/// The lock files this process holds, for [`release_held_locks`].
fn held_locks() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    static HELD: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());
    // A panic while holding the list left it whole (every change is one push or remove).
    HELD.lock().unwrap_or_else(|e| e.into_inner())
}

/// Removes the lock files of the [`DirLock`]s this process holds and returns their
/// directories, for an interrupt handler that ends the process without unwinding (so
/// without their `Drop`): the next run finds no lock to take over.
///
/// ```
/// use mergeplan::store::{release_held_locks, DirLock};
/// let dir = std::env::temp_dir().join(format!("mergeplan-doc-release-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// let lock = DirLock::acquire(&dir).unwrap();
/// assert_eq!(release_held_locks(), vec![dir.clone()]);
/// assert!(!dir.join("mergeplan.lock").exists());
/// # drop(lock);
/// # std::fs::remove_dir_all(&dir).unwrap();
/// ```
pub fn release_held_locks() -> Vec<PathBuf> {
    let mut held = held_locks();
    held.drain(..)
        .map(|path| {
            let _ = fs::remove_file(&path);
            path.parent().map(Path::to_path_buf).unwrap_or_default()
        })
        .collect()
}

/// The holder recorded in a lock file that is held; its holder writes the file right after
/// taking the lock, so an empty file is read again for a moment.
fn read_holder(path: &Path) -> LockHolder {
    for _ in 0..50 {
        if let Ok(text) = fs::read_to_string(path)
            && !text.trim().is_empty()
        {
            return LockHolder::parse(&text);
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    LockHolder::default()
}

/// [`Liveness::RecordedPid`]: whether the recorded holder may still be running.
fn is_alive(holder: &LockHolder, me: &LockHolder) -> bool {
    match holder.pid {
        None => false,
        Some(_) if holder.host != me.host => true,
        Some(p) => pid_is_running(p),
    }
}

#[cfg(unix)]
fn is_same_file(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn is_same_file(_file: &File, path: &Path) -> bool {
    path.exists()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("mergeplan-store-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    /// The pid of a process that has exited (and been reaped): not running.
    fn dead_pid() -> u32 {
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let pid = child.id();
        child.wait().unwrap();
        pid
    }

    #[test]
    fn lock_text_round_trips_and_names_the_holder() {
        let h = LockHolder {
            pid: Some(42),
            host: Some("node7".into()),
        };
        assert_eq!(h.to_text(), "pid 42\nhost node7\n");
        assert_eq!(LockHolder::parse(&h.to_text()), h);
        assert_eq!(h.to_string(), "pid 42 on host node7");
        assert_eq!(LockHolder::parse("garbage"), LockHolder::default());
    }

    #[test]
    fn pid_liveness_sees_this_process_and_not_an_exited_one() {
        assert!(pid_is_running(std::process::id()));
        assert!(!pid_is_running(dead_pid()));
    }

    #[test]
    fn kernel_lock_refuses_a_live_holder_and_takes_over_a_dead_one() {
        let d = tmp("kernel");
        let first = DirLock::acquire(&d).unwrap();
        assert!(first.took_over().is_none());
        let text = fs::read_to_string(d.join(LOCK_FILE)).unwrap();
        assert_eq!(LockHolder::parse(&text), LockHolder::current());
        match DirLock::acquire(&d) {
            Err(StoreError::Locked { holder, .. }) => assert_eq!(holder, LockHolder::current()),
            other => panic!("{other:?}"),
        }
        assert_eq!(DirLock::holder_of(&d).unwrap(), Some(LockHolder::current()));
        drop(first);
        assert!(!d.join(LOCK_FILE).exists());
        assert_eq!(DirLock::holder_of(&d).unwrap(), None);
        // A file left by a killed process: nobody holds it, whatever pid it names.
        let pid = dead_pid();
        fs::write(d.join(LOCK_FILE), format!("pid {pid}\nhost elsewhere\n")).unwrap();
        assert_eq!(DirLock::holder_of(&d).unwrap(), None);
        let lock = DirLock::acquire(&d).unwrap();
        let stale = lock.took_over().unwrap();
        assert_eq!(stale.holder.pid, Some(pid));
        assert!(
            stale
                .to_string()
                .contains(&format!("pid {pid} on host elsewhere"))
        );
        drop(lock);
        fs::remove_dir_all(d).unwrap();
    }

    #[test]
    fn recorded_pid_fallback_refuses_live_and_foreign_holders_and_takes_over_dead_ones() {
        let d = tmp("pid");
        let me = LockHolder::current();
        let write = |h: &LockHolder| fs::write(d.join(LOCK_FILE), h.to_text()).unwrap();
        write(&me);
        assert!(matches!(
            DirLock::acquire_with(&d, Liveness::RecordedPid),
            Err(StoreError::Locked { .. })
        ));
        let foreign = LockHolder {
            pid: Some(dead_pid()),
            host: Some(format!("not-{}", me.host.clone().unwrap_or_default())),
        };
        write(&foreign);
        assert!(matches!(
            DirLock::acquire_with(&d, Liveness::RecordedPid),
            Err(StoreError::Locked { .. })
        ));
        let dead = LockHolder {
            pid: Some(dead_pid()),
            host: me.host.clone(),
        };
        write(&dead);
        let lock = DirLock::acquire_with(&d, Liveness::RecordedPid).unwrap();
        assert_eq!(lock.took_over().unwrap().holder, dead);
        drop(lock);
        fs::remove_dir_all(d).unwrap();
    }

    #[test]
    fn only_the_lock_file_leaves_a_directory_empty() {
        let d = tmp("empty");
        assert!(!holds_files(&d).unwrap());
        assert!(!holds_files(&d.join("missing")).unwrap());
        let lock = DirLock::acquire(&d).unwrap();
        assert!(!holds_files(&d).unwrap());
        fs::write(d.join("notes.txt"), "x").unwrap();
        assert!(holds_files(&d).unwrap());
        drop(lock);
        fs::remove_dir_all(d).unwrap();
    }
}
