//! The parallel, resumable runner: runs the trials of a plan not yet in the directory on a
//! rayon pool, appending each finished trial through [`TrialAppender`], while holding the
//! directory's [`DirLock`].

use super::ExperimentError;
use crate::experiment_config::{Shard, check_threads};
use crate::record::{FailedRow, StrategyName, TrialKey, TrialOutput, TrialSpec};
use crate::store::{DirLock, StaleLock, TrialAppender, io_err, prepare_run_dir};
use rayon::iter::{ParallelBridge, ParallelIterator};
use std::collections::{BTreeMap, HashMap, HashSet};
use std::fmt;
use std::io::Write;
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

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
}

/// What a run tells whoever watches it: the binary draws a progress bar from it, a test
/// can count. The library itself draws nothing; a failed trial is one line on stderr
/// unless [`Progress::trial_failed`] says otherwise.
pub trait Progress: Sync {
    /// The run starts: `planned` trials in the shard, of which `done` were already there.
    fn start(&self, planned: u64, done: u64) {
        let _ = (planned, done);
    }
    /// One trial ended (completed or failed).
    fn trial_ended(&self) {}
    /// A trial failed, described by `line`; `failed` have failed in this run so far.
    fn trial_failed(&self, line: &str, failed: usize) {
        let _ = failed;
        let _ = writeln!(std::io::stderr(), "{line}");
    }
    /// The run ended.
    fn finish(&self) {}
}

/// No progress display: failed trials are still one line each on stderr.
#[derive(Clone, Copy, Debug, Default)]
pub struct Silent;

impl Progress for Silent {}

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
        }
    }
}

/// A trial that returned an error or panicked; the other trials are unaffected, the
/// failure is recorded in `failed.csv` with its reason, and `--resume` runs it again.
#[derive(Clone, Debug, PartialEq)]
pub struct FailedTrial {
    /// The trial.
    pub spec: TrialSpec,
    /// Its error message.
    pub error: String,
    /// Which attempt this was (1 = the first run; more after `--resume`).
    pub attempt: u32,
    /// The error of the previous attempt, if there was one.
    pub previous_error: Option<String>,
}

impl FailedTrial {
    /// The previous attempt failed in exactly the same way: with the same seed the trial is
    /// deterministic, so running it again will not help.
    pub fn is_deterministic(&self) -> bool {
        self.previous_error.as_deref() == Some(self.error.as_str())
    }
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
    /// The lock file of a killed run that this run took over.
    pub stale_lock: Option<StaleLock>,
    /// Wall-clock time of this invocation, s.
    pub wall_seconds: f64,
}

/// Runs the trials of `specs` (the whole plan; `opts.shard` selects the slice) not yet in
/// `DIR/trials.csv`, in parallel on `opts.threads` threads, appending each result as it
/// finishes. A trial returning `Err` (or panicking) is listed in the report and loses no
/// other result; running again with `resume` retries it. File errors stop the run. The
/// directory is locked for the run ([`DirLock`]): a second process on it fails at once, and
/// the lock file of a killed run is taken over with one line on stderr.
///
/// ```
/// use mergeplan::experiment::{run_experiment, synthetic_trial, RunOptions};
/// use mergeplan::experiment_config::{plan_trials, ExperimentConfig};
/// use mergeplan::store::{read_trials, TRIALS_CSV};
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
    let lock = lock_run_dir(specs, opts)?;
    run_locked(&lock, specs, trial_fn, opts, start, &Silent)
}

/// Checks the options and the plan, then creates the output directory and takes its lock
/// (reporting a stale lock taken over on stderr at once). Nothing is written to disk when a
/// check fails.
pub(crate) fn lock_run_dir(
    specs: &[TrialSpec],
    opts: &RunOptions,
) -> Result<DirLock, ExperimentError> {
    if let Some(t) = opts.threads {
        check_threads(t).map_err(crate::experiment_config::ExperimentConfigError::from)?;
    }
    let mut keys = HashSet::with_capacity(specs.len());
    for s in specs {
        if !keys.insert((s.strategy, s.trial_id)) {
            return Err(ExperimentError::PlanRepeats {
                strategy: s.strategy,
                trial_id: s.trial_id,
            });
        }
    }
    if opts.resume && opts.force {
        return Err(ExperimentError::ResumeAndForce);
    }
    // Catch an unreadable configuration before anything is written.
    toml::from_str::<toml::Table>(&opts.config_toml).map_err(|e| {
        crate::store::StoreError::Toml {
            what: "the configuration to record in config.toml".into(),
            message: e.to_string(),
        }
    })?;
    let dir = &opts.out_dir;
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let lock = DirLock::acquire(dir)?;
    if let Some(stale) = lock.took_over() {
        // Never a panic when stderr is gone (a closed pipe): the note is only a note.
        let _ = writeln!(std::io::stderr(), "{stale}");
    }
    Ok(lock)
}

/// [`run_experiment`] in the directory held by `lock` (from [`lock_run_dir`]).
pub(crate) fn run_locked<F, E>(
    lock: &DirLock,
    specs: &[TrialSpec],
    trial_fn: F,
    opts: &RunOptions,
    start: Instant,
    progress: &dyn Progress,
) -> Result<RunReport, ExperimentError>
where
    F: Fn(&TrialSpec) -> Result<TrialOutput, E> + Sync,
    E: fmt::Display,
{
    let selected = opts.shard.select(specs);
    // The shard's trials, not the whole plan: a resume that finds another shard's trials
    // refuses instead of mixing them in.
    let prepared = prepare_run_dir(
        &opts.out_dir,
        &opts.config_toml,
        &opts.shard.to_string(),
        opts.resume,
        opts.force,
        &selected,
    )?;
    let done = prepared.done;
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
    // The last recorded attempt at each trial that failed before (resume).
    let mut previous: HashMap<TrialKey, (u32, String)> = HashMap::new();
    for f in &prepared.failed {
        let e = previous.entry(f.key()).or_insert((0, String::new()));
        if f.attempt >= e.0 {
            *e = (f.attempt, f.error.clone());
        }
    }
    // Trial-major order: a partial run covers all strategies evenly.
    pending.sort_by_key(|s| (s.trial_id, order[&s.strategy]));

    let sink = Mutex::new(TrialAppender::open(&opts.out_dir)?);
    let failed = Mutex::new(Vec::new());
    let fatal: Mutex<Option<ExperimentError>> = Mutex::new(None);
    let completed = std::sync::atomic::AtomicUsize::new(0);
    progress.start(planned as u64, already_done as u64);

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
                                *fatal.lock().expect("lock poisoned") = Some(e.into());
                                None
                            }
                        }
                    }
                }
                Ok(Err(e)) => Some(e.to_string()),
                Err(p) => Some(format!("panicked: {}", panic_message(p.as_ref()))),
            };
            if let Some(error) = failure {
                let prev = previous.get(&(spec.strategy, spec.trial_id));
                let trial = FailedTrial {
                    spec: *spec,
                    attempt: prev.map_or(1, |p| p.0 + 1),
                    previous_error: prev.map(|p| p.1.clone()),
                    error,
                };
                let row = FailedRow::new(spec, trial.attempt, trial.error.clone());
                let res = sink
                    .lock()
                    .expect("sink lock poisoned")
                    .append_failure(&row);
                if let Err(e) = res {
                    *fatal.lock().expect("lock poisoned") = Some(e.into());
                }
                let line = format!(
                    "trial {} #{} (c {}, seed {}) failed: {}{}",
                    spec.strategy,
                    spec.trial_id,
                    spec.c_true,
                    spec.seed,
                    trial.error,
                    if trial.is_deterministic() {
                        " (deterministic: the previous attempt failed the same way)"
                    } else {
                        ""
                    }
                );
                let mut f = failed.lock().expect("lock poisoned");
                f.push(trial);
                progress.trial_failed(&line, f.len());
            }
            progress.trial_ended();
        })
    });
    progress.finish();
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
        repaired: prepared.repaired,
        stale_lock: lock.took_over().cloned(),
        wall_seconds: start.elapsed().as_secs_f64(),
    })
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
