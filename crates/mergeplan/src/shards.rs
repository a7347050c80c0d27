//! Combining shard directories: the directories of `--shard K/N` runs (e.g. the tasks of a
//! cluster array job) become one experiment directory whose report is identical, wall time
//! aside, to that of a single run (`mergeplan merge`). Checks that every shard was made with
//! the same configuration, that no trial appears twice and that no shard is still being
//! written, and reports the planned trials that no shard holds.
//!
//! ```no_run
//! use mergeplan::shards::combine_shards;
//! use std::path::PathBuf;
//! let shards: Vec<PathBuf> = (1..=3).map(|k| PathBuf::from(format!("runs/shard-{k}"))).collect();
//! let report = combine_shards(&shards, "runs/all".as_ref(), false, true).unwrap();
//! assert!(report.missing.is_empty());
//! ```

use crate::plan::{ExperimentConfig, ExperimentConfigError, plan_trials};
use crate::record::{EstimateRow, FailedRow, TrialKey, TrialRecord, TrialSpec};
use crate::report::{ReportError, write_report};
use crate::store::{
    self, CONFIG_TOML, DirLock, ESTIMATES_CSV, FAILED_CSV, LockHolder, StaleLock, StoreError,
    TRIALS_CSV, config_differences, csv_bytes, current_failures, io_err, read_estimates,
    read_failed, read_trials, write_atomic,
};
use crate::summary::Summary;
use std::collections::{HashMap, HashSet};
use std::fs;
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
/// `force`), writes its `trials.csv` and `estimates.csv` sorted by strategy and trial, its
/// `config.toml`, the summary and (if `plots`) the plots. `wall_seconds` of the result is
/// the sum of the inputs' (from their `summary.json`, 0 where absent). Holds the lock of
/// `out` from the start (if it exists; a killed process's lock is taken over with one line
/// on stderr) and refuses inputs that a live run still holds.
pub fn combine_shards(
    inputs: &[PathBuf],
    out: &Path,
    force: bool,
    plots: bool,
) -> Result<ShardsReport, ShardsError> {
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
    let plan_map: HashMap<TrialKey, TrialSpec> = plan
        .iter()
        .map(|s| ((s.strategy, s.trial_id), *s))
        .collect();

    let mut owner: HashMap<TrialKey, usize> = HashMap::new();
    let mut records: Vec<TrialRecord> = Vec::new();
    let mut estimates: Vec<EstimateRow> = Vec::new();
    let mut failed_rows: Vec<FailedRow> = Vec::new();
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

    if store::holds_files(out)? && !force {
        return Err(StoreError::ExistingDir(out.to_path_buf()).into());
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
    write_atomic(&out.join(CONFIG_TOML), config_text.as_bytes())?;
    let tp = out.join(TRIALS_CSV);
    write_atomic(&tp, &csv_bytes(&records, true, &tp)?)?;
    let ep = out.join(ESTIMATES_CSV);
    write_atomic(&ep, &csv_bytes(&estimates, true, &ep)?)?;
    if !failed.is_empty() {
        let fp = out.join(FAILED_CSV);
        write_atomic(&fp, &csv_bytes(&failed, true, &fp)?)?;
    }
    let (summary, plot_stems) = write_report(out, wall, plots)?;
    let stale_lock = lock.took_over().cloned();
    drop(lock);
    Ok(ShardsReport {
        inputs: inputs.to_vec(),
        trials: records.len(),
        missing,
        failed,
        torn,
        stale_lock,
        summary,
        plots: plot_stems,
    })
}

/// Locks the output directory, reporting a stale lock taken over on stderr at once.
fn lock_output(out: &Path) -> Result<DirLock, StoreError> {
    let lock = DirLock::acquire(out)?;
    if let Some(stale) = lock.took_over() {
        eprintln!("{stale}");
    }
    Ok(lock)
}
