//! Combining shard directories: the directories of `--shard K/N` runs (e.g. the tasks of a
//! cluster array job) become one experiment directory whose report is identical, wall time
//! aside, to that of a single run (`mergeplan combine`). Checks that every shard was made with
//! the same configuration, that no trial and no shard appears twice and that no shard is
//! still being written, and reports the planned trials that no shard holds, per shard (from
//! the shard record each directory keeps, [`crate::store::read_shard_record`]). With
//! [`CombineOptions::require_complete`] a study with missing trials is an error and nothing is
//! written, so that a job chain can tell a complete study from an incomplete one.
//!
//! ```no_run
//! use mergeplan::report::NoPlots;
//! use mergeplan::shards::{combine_shards, CombineOptions};
//! use std::path::PathBuf;
//! let shards: Vec<PathBuf> = (1..=3).map(|k| PathBuf::from(format!("runs/shard-{k}"))).collect();
//! let opts = CombineOptions { require_complete: true, plots: false, ..CombineOptions::default() };
//! let report = combine_shards(&shards, "runs/all".as_ref(), &opts, &NoPlots).unwrap();
//! assert!(report.missing.is_empty());
//! ```

use crate::experiment_config::{ExperimentConfig, ExperimentConfigError, Shard, plan_trials};
use crate::record::{EstimateRow, FailedRow, TrialKey, TrialRecord, TrialSpec, WarningRow};
use crate::report::{DrawPlots, ReportError, write_report};
use crate::store::{
    self, CONFIG_TOML, DirLock, ESTIMATES_CSV, FAILED_CSV, LockHolder, SHARD_TXT, StaleLock,
    StoreError, TRIALS_CSV, WARNINGS_CSV, config_differences, csv_bytes, current_failures, io_err,
    read_estimates, read_failed, read_shard_record, read_trials, read_warnings, write_atomic,
    write_shard_record,
};
use crate::summary::Summary;
use std::collections::{HashMap, HashSet};
use std::fmt;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Why shards could not be combined.
#[derive(Debug, thiserror::Error)]
pub enum ShardsError {
    /// No input directory.
    #[error("merge needs at least one input directory")]
    NoInputs,
    /// The output directory is one of the inputs.
    #[error("the output directory {0} is also an input")]
    OutputIsInput(PathBuf),
    /// An input is still being written by a live run.
    #[error("shard {dir} is still being written by {holder}; combine it when that run has ended")]
    InputInUse {
        /// The input directory.
        dir: PathBuf,
        /// The process holding its lock.
        holder: LockHolder,
    },
    /// The output directory holds results and `force` was not given.
    #[error(
        "output directory {0} already exists and is not empty: pass --force to replace the merged results in it (the shard directories are only read), or choose another --out"
    )]
    ExistingOutput(PathBuf),
    /// An input's shard record is not a shard.
    #[error("{path}: `{text}` is not a shard record: {reason}")]
    BadShardRecord {
        /// The record file.
        path: PathBuf,
        /// Its text.
        text: String,
        /// Why it does not parse.
        reason: String,
    },
    /// Two inputs hold the same shard.
    #[error("shard {shard} is given twice: {first} and {second}; pass each shard's directory once")]
    ShardTwice {
        /// The shard.
        shard: Shard,
        /// The first directory holding it.
        first: PathBuf,
        /// The second.
        second: PathBuf,
    },
    /// Trials of the plan are missing and completeness was required; nothing was written.
    #[error("incomplete study: {missing} of {planned} planned trials are missing{}", incomplete_detail(.shards))]
    Incomplete {
        /// Planned trials that no input holds.
        missing: usize,
        /// Trials of the whole plan.
        planned: usize,
        /// The shards those trials belong to; empty when the inputs do not record one shard
        /// count.
        shards: Vec<IncompleteShard>,
    },
    /// Trials of the plan failed in the inputs that ran them (`failed.csv`) and
    /// completeness was required; nothing was written.
    #[error(
        "incomplete study: {failed} of {planned} planned trials failed (listed with their \
         reasons in the inputs' failed.csv); run their shards again with --resume, or change \
         the configuration if the failures repeat"
    )]
    FailedTrials {
        /// Planned trials whose last attempt failed.
        failed: usize,
        /// Trials of the whole plan.
        planned: usize,
    },
    /// A directory cannot be read or written, or the shards do not fit together.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The shards' stored configuration is unusable.
    #[error(transparent)]
    Config(#[from] ExperimentConfigError),
    /// The combined report could not be written.
    #[error(transparent)]
    Report(#[from] ReportError),
}

/// The rest of [`ShardsError::Incomplete`]'s line: which shards to finish, and how.
fn incomplete_detail(shards: &[IncompleteShard]) -> String {
    if shards.is_empty() {
        return " (the inputs record no common shard count; `mergeplan combine` without \
                 --require-complete lists them)"
            .into();
    }
    let list: Vec<String> = shards.iter().map(|s| s.to_string()).collect();
    format!(
        " ({}); finish those shards with `mergeplan experiment --resume --shard K/N` and \
         the study's configuration, then merge again",
        list.join("; ")
    )
}

/// How [`combine_shards`] works. The default draws the plots, refuses an output directory
/// that holds results and accepts missing trials (listing them).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CombineOptions {
    /// Replace the results in an existing output directory.
    pub force: bool,
    /// Draw the plots.
    pub plots: bool,
    /// Fail with [`ShardsError::Incomplete`] (or [`ShardsError::FailedTrials`]), writing
    /// nothing, when a planned trial is
    /// missing.
    pub require_complete: bool,
}

impl Default for CombineOptions {
    fn default() -> Self {
        CombineOptions {
            force: false,
            plots: true,
            require_complete: false,
        }
    }
}

/// A shard of the plan some of whose trials no input holds.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct IncompleteShard {
    /// The shard.
    pub shard: Shard,
    /// Its planned trials that no input holds.
    pub missing: usize,
    /// Its planned trials.
    pub planned: usize,
    /// The input recorded as this shard; `None` when no input is.
    pub dir: Option<PathBuf>,
}

impl fmt::Display for IncompleteShard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "shard {}: {} of {} trials",
            self.shard, self.missing, self.planned
        )?;
        match &self.dir {
            Some(d) => write!(f, ", in {}", d.display()),
            None => f.write_str(", no input directory"),
        }
    }
}

/// What combining shards found and wrote.
#[derive(Clone, Debug)]
pub struct ShardsReport {
    /// Input directories.
    pub inputs: Vec<PathBuf>,
    /// Trials in the combined directory.
    pub trials: usize,
    /// Planned trials held by no input and failed in none.
    pub missing: Vec<TrialSpec>,
    /// Planned trials that failed in an input and succeeded in none (their last attempt).
    pub failed: Vec<FailedRow>,
    /// The shards of the missing trials, in shard order; empty when nothing is missing or
    /// when the inputs do not all record one shard count.
    pub incomplete: Vec<IncompleteShard>,
    /// Inputs whose `trials.csv` ended in a torn line (ignored).
    pub torn: Vec<PathBuf>,
    /// The lock file of a killed process in the output directory, taken over.
    pub stale_lock: Option<StaleLock>,
    /// The combined summary.
    pub summary: Summary,
    /// Plot stems written.
    pub plots: Vec<PathBuf>,
}

/// Combines the experiment directories `inputs` into `out` (which must be new or empty unless
/// `opts.force`), writes its `trials.csv` and `estimates.csv` sorted by strategy and trial,
/// its `config.toml`, the shard record of a whole run (`1/1`: a resume of `out` runs what
/// the inputs lacked), the summary and (if `opts.plots`) the plots `plots` draws. `wall_seconds` of the
/// result is the sum of the inputs' (from their `summary.json`, 0 where absent). Holds the
/// lock of `out` from the start (if it exists; a killed process's lock is taken over with one
/// line on stderr) and refuses inputs that a live run still holds. Every check, including
/// [`CombineOptions::require_complete`], comes before anything is written.
pub fn combine_shards(
    inputs: &[PathBuf],
    out: &Path,
    opts: &CombineOptions,
    plots: &dyn DrawPlots,
) -> Result<ShardsReport, ShardsError> {
    let force = opts.force;
    if inputs.is_empty() {
        return Err(ShardsError::NoInputs);
    }
    let out_canon = fs::canonicalize(out).ok();
    for d in inputs {
        if out_canon.is_some() && fs::canonicalize(d).ok() == out_canon {
            return Err(ShardsError::OutputIsInput(out.to_path_buf()));
        }
    }
    // An existing output directory is locked at once; a new one when it is made below.
    let early_lock = if out.is_dir() {
        Some(lock_output(out)?)
    } else {
        None
    };
    for d in inputs {
        if let Some(holder) = DirLock::holder_of(d)? {
            return Err(ShardsError::InputInUse {
                dir: d.clone(),
                holder,
            });
        }
    }
    let first_config_path = inputs[0].join(CONFIG_TOML);
    let config_text = store::read_text(&first_config_path)?;
    for d in &inputs[1..] {
        let p = d.join(CONFIG_TOML);
        let text = store::read_text(&p)?;
        let diffs = config_differences(&config_text, &text)?;
        if !diffs.is_empty() {
            return Err(StoreError::ConfigMismatch {
                path: p,
                keys: format!(
                    "{} (compared with {})",
                    diffs.join(", "),
                    first_config_path.display()
                ),
            }
            .into());
        }
    }
    let exp = ExperimentConfig::from_project_toml(&config_text)?;
    let plan = plan_trials(&exp);
    let shards = read_shards(inputs)?;
    let plan_map: HashMap<TrialKey, TrialSpec> = plan
        .iter()
        .map(|s| ((s.strategy, s.trial_id), *s))
        .collect();

    let mut owner: HashMap<TrialKey, usize> = HashMap::new();
    let mut records: Vec<TrialRecord> = Vec::new();
    let mut estimates: Vec<EstimateRow> = Vec::new();
    let mut failed_rows: Vec<FailedRow> = Vec::new();
    let mut warnings: Vec<WarningRow> = Vec::new();
    let mut torn = Vec::new();
    let mut wall = 0.0;
    for (i, d) in inputs.iter().enumerate() {
        let tp = d.join(TRIALS_CSV);
        let (recs, was_torn) = read_trials(&tp)?;
        if was_torn {
            torn.push(tp.clone());
        }
        let mut here = HashSet::new();
        for r in recs {
            let key = (r.strategy, r.trial_id);
            match plan_map.get(&key) {
                Some(s) if s.seed == r.seed && s.c_true == r.c_true => {}
                _ => {
                    return Err(StoreError::PlanMismatch {
                        path: tp.clone(),
                        message: format!(
                            "trial {} #{} is not in the plan of the configuration",
                            r.strategy, r.trial_id
                        ),
                    }
                    .into());
                }
            }
            if let Some(&j) = owner.get(&key) {
                return Err(StoreError::DuplicateTrial {
                    strategy: r.strategy,
                    trial_id: r.trial_id,
                    where_: format!("in {} and {}", inputs[j].display(), d.display()),
                }
                .into());
            }
            owner.insert(key, i);
            here.insert(key);
            records.push(r);
        }
        let (rows, _) = read_estimates(&d.join(ESTIMATES_CSV))?;
        estimates.extend(
            rows.into_iter()
                .filter(|r| here.contains(&(r.strategy, r.trial_id))),
        );
        let (rows, _) = read_warnings(&d.join(WARNINGS_CSV))?;
        warnings.extend(
            rows.into_iter()
                .filter(|r| here.contains(&(r.strategy, r.trial_id))),
        );
        let (failed, _) = read_failed(&d.join(FAILED_CSV))?;
        failed_rows.extend(
            failed
                .into_iter()
                .filter(|f| plan_map.contains_key(&f.key())),
        );
        wall += store::stored_wall_seconds(d);
    }
    let done: HashSet<TrialKey> = owner.keys().copied().collect();
    let failed = current_failures(&failed_rows, &done);
    let failed_keys: HashSet<TrialKey> = failed.iter().map(FailedRow::key).collect();
    let missing: Vec<TrialSpec> = plan
        .iter()
        .filter(|s| {
            let key = (s.strategy, s.trial_id);
            !owner.contains_key(&key) && !failed_keys.contains(&key)
        })
        .copied()
        .collect();
    let incomplete = match common_shard_count(&shards) {
        Some(count) if !missing.is_empty() => {
            incomplete_shards(&plan, &missing, count, inputs, &shards, exp.c_values.len())
        }
        _ => Vec::new(),
    };
    if opts.require_complete && !missing.is_empty() {
        return Err(ShardsError::Incomplete {
            missing: missing.len(),
            planned: plan.len(),
            shards: incomplete,
        });
    }
    if opts.require_complete && !failed.is_empty() {
        return Err(ShardsError::FailedTrials {
            failed: failed.len(),
            planned: plan.len(),
        });
    }

    if store::holds_files(out)? && !force {
        return Err(ShardsError::ExistingOutput(out.to_path_buf()));
    }
    fs::create_dir_all(out).map_err(io_err(out))?;
    let lock = match early_lock {
        Some(l) => l,
        None => lock_output(out)?,
    };
    if force {
        store::remove_owned(out)?;
    }
    let rank = |s| exp.strategies.iter().position(|x| *x == s);
    records.sort_by_key(|r| (rank(r.strategy), r.trial_id));
    // Stable: within a trial the rows keep their time order.
    estimates.sort_by_key(|r| (rank(r.strategy), r.trial_id));
    warnings.sort_by_key(|r| (rank(r.strategy), r.trial_id));
    write_atomic(&out.join(CONFIG_TOML), config_text.as_bytes())?;
    write_shard_record(out, &Shard::WHOLE.to_string())?;
    let tp = out.join(TRIALS_CSV);
    write_atomic(&tp, &csv_bytes(&records, true, &tp)?)?;
    let ep = out.join(ESTIMATES_CSV);
    write_atomic(&ep, &csv_bytes(&estimates, true, &ep)?)?;
    if !failed.is_empty() {
        let fp = out.join(FAILED_CSV);
        write_atomic(&fp, &csv_bytes(&failed, true, &fp)?)?;
    }
    if !warnings.is_empty() {
        let wp = out.join(WARNINGS_CSV);
        write_atomic(&wp, &csv_bytes(&warnings, true, &wp)?)?;
    }
    let (summary, plot_stems) = write_report(out, wall, opts.plots.then_some(plots))?;
    let stale_lock = lock.took_over().cloned();
    drop(lock);
    Ok(ShardsReport {
        inputs: inputs.to_vec(),
        trials: records.len(),
        missing,
        failed,
        incomplete,
        torn,
        stale_lock,
        summary,
        plots: plot_stems,
    })
}

/// The shard recorded by each input (`None` for a directory written before shard records
/// existed); the same shard in two inputs is refused.
fn read_shards(inputs: &[PathBuf]) -> Result<Vec<Option<Shard>>, ShardsError> {
    let mut shards: Vec<Option<Shard>> = Vec::with_capacity(inputs.len());
    for (i, d) in inputs.iter().enumerate() {
        let shard = match read_shard_record(d)? {
            None => None,
            Some(text) => Some(
                text.parse::<Shard>()
                    .map_err(|e| ShardsError::BadShardRecord {
                        path: d.join(SHARD_TXT),
                        text: text.clone(),
                        reason: e.reason,
                    })?,
            ),
        };
        if let Some(s) = shard
            && let Some(j) = shards.iter().position(|x| *x == Some(s))
        {
            return Err(ShardsError::ShardTwice {
                shard: s,
                first: inputs[j].clone(),
                second: inputs[i].clone(),
            });
        }
        shards.push(shard);
    }
    Ok(shards)
}

/// The shard count N that every input records, if they all record one and agree.
fn common_shard_count(shards: &[Option<Shard>]) -> Option<u64> {
    let first = shards.first().copied().flatten()?.count;
    shards
        .iter()
        .all(|s| s.map(|s| s.count) == Some(first))
        .then_some(first)
}

/// The shards of `count` that `missing` (a subset of `plan`) falls into, in shard order,
/// with the input recorded as each.
fn incomplete_shards(
    plan: &[TrialSpec],
    missing: &[TrialSpec],
    count: u64,
    inputs: &[PathBuf],
    shards: &[Option<Shard>],
    n_c: usize,
) -> Vec<IncompleteShard> {
    let n_c = n_c as u64;
    (1..=count)
        .map(|index| Shard { index, count })
        .filter_map(|shard| {
            let in_shard = |s: &&TrialSpec| shard.contains(s.trial_id, n_c);
            let missing = missing.iter().filter(in_shard).count();
            (missing > 0).then(|| IncompleteShard {
                shard,
                missing,
                planned: plan.iter().filter(in_shard).count(),
                dir: shards
                    .iter()
                    .position(|s| *s == Some(shard))
                    .map(|i| inputs[i].clone()),
            })
        })
        .collect()
}

/// Locks the output directory, reporting a stale lock taken over on stderr at once.
fn lock_output(out: &Path) -> Result<DirLock, StoreError> {
    let lock = DirLock::acquire(out)?;
    if let Some(stale) = lock.took_over() {
        // Never a panic when stderr is gone (a closed pipe): the note is only a note.
        let _ = writeln!(std::io::stderr(), "{stale}");
    }
    Ok(lock)
}
