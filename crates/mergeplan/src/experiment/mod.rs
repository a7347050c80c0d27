//! The experiment harness: runs the trial plan of [`crate::experiment_config`] (every strategy against the
//! same seeded trials, common random numbers, optionally one shard of it) on a parallel
//! runner that appends each finished trial as one flushed CSV line (so a killed run loses
//! only the trials in flight), resumes with torn-line repair, and tells a [`Progress`] what
//! it does (the binary draws a bar from it) ([`run`]); then writes the report
//! ([`crate::report`]). The results directory and its
//! lock are [`crate::store`]'s.
//!
//! The harness is generic over the trial function: it never looks inside a trial, so it can
//! be tested with [`synthetic_trial`] ([`synthetic`]) and driven by the real one-trial runner
//! ([`crate::trial::experiment_trial`]) in the binary.
//!
//! ```
//! use mergeplan::experiment::{run_study, synthetic_trial, Hooks, StudyOptions};
//! use mergeplan::experiment_config::ExperimentConfig;
//! let dir = std::env::temp_dir().join(format!("mergeplan-study-doc-{}", std::process::id()));
//! let _ = std::fs::remove_dir_all(&dir);
//! let exp = ExperimentConfig { trials: 4, ..ExperimentConfig::default() };
//! let opts = StudyOptions { plots: false, ..StudyOptions::new(&dir) };
//! let out = run_study(&opts, &exp, "[experiment]\ntrials = 4\n".into(), synthetic_trial, &Hooks::SILENT).unwrap();
//! assert_eq!(out.run.completed, 20);
//! assert_eq!(out.summary.trials_missing, 0);
//! # std::fs::remove_dir_all(&dir).unwrap();
//! ```

pub mod run;
pub mod synthetic;

pub use run::{FailedTrial, Progress, RunOptions, RunReport, Silent, run_experiment};

/// What the caller adds to a study: who watches it run, and who draws its plots (the study
/// itself draws nothing).
#[derive(Clone, Copy)]
pub struct Hooks<'a> {
    /// Told what the run does ([`Progress`]).
    pub progress: &'a dyn Progress,
    /// Draws the plots when [`StudyOptions::plots`] asks for them.
    pub plots: &'a dyn DrawPlots,
}

impl Hooks<'static> {
    /// No progress display, no plots.
    pub const SILENT: Hooks<'static> = Hooks {
        progress: &Silent,
        plots: &NoPlots,
    };
}
pub use synthetic::{DRY_RUN_KEY, StandInFailure, synthetic_trial, synthetic_trial_failing};

use crate::experiment_config::{ExperimentConfig, ExperimentConfigError, Shard, plan_trials};
use crate::record::{StrategyName, TrialOutput, TrialSpec};
use crate::report::{DrawPlots, NoPlots, ReportError, write_report};
use crate::store::{StoreError, config_differences};
use crate::summary::Summary;
use std::fmt;
use std::path::PathBuf;
use std::time::Instant;

/// Errors of the harness.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// Bad `[experiment]` value.
    #[error(transparent)]
    Config(#[from] ExperimentConfigError),
    /// The results directory cannot be used or written.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The report could not be written.
    #[error(transparent)]
    Report(#[from] ReportError),
    /// `--resume` and `--force` together.
    #[error("--resume and --force exclude each other")]
    ResumeAndForce,
    /// The plan passed to the runner lists a trial twice.
    #[error(
        "trial {strategy} #{trial_id} appears more than once (the trial plan passed to run_experiment)"
    )]
    PlanRepeats {
        /// Strategy.
        strategy: StrategyName,
        /// Trial index.
        trial_id: u64,
    },
    /// The rayon pool could not be built.
    #[error("cannot start {threads} worker threads: {message}")]
    ThreadPool {
        /// Requested threads.
        threads: usize,
        /// Cause.
        message: String,
    },
    /// The configuration text to record does not carry the `[experiment]` section passed.
    #[error(
        "the [experiment] section of the configuration text differs from the experiment \
         configuration passed (apply the overrides before serialising the configuration)"
    )]
    ConfigTextMismatch,
}

/// How [`run_study`] runs: the runner's options without the configuration text, plus the
/// report's.
#[derive(Clone, Debug)]
pub struct StudyOptions {
    /// Output directory.
    pub out_dir: PathBuf,
    /// Worker threads; `None` = `experiment.threads`, else one per core.
    pub threads: Option<usize>,
    /// Finish an interrupted run in `out_dir`.
    pub resume: bool,
    /// Delete previous results in `out_dir` and start over.
    pub force: bool,
    /// The slice of trials to run.
    pub shard: Shard,
    /// Draw the plots.
    pub plots: bool,
    /// Run [`synthetic_trial`] instead of the trial function, marked in `config.toml`.
    pub dry_run: bool,
    /// With `dry_run`, the fraction of the trials the stand-in fails
    /// ([`synthetic_trial_failing`]); 0 by default.
    pub dry_run_failures: f64,
}

impl StudyOptions {
    /// A fresh run of the whole plan into `out_dir` with plots, no progress bar.
    pub fn new(out_dir: impl Into<PathBuf>) -> Self {
        StudyOptions {
            out_dir: out_dir.into(),
            threads: None,
            resume: false,
            force: false,
            shard: Shard::WHOLE,
            plots: true,
            dry_run: false,
            dry_run_failures: 0.0,
        }
    }
}

/// What [`run_study`] did.
#[derive(Clone, Debug)]
pub struct StudyOutcome {
    /// Output directory.
    pub out_dir: PathBuf,
    /// The run.
    pub run: RunReport,
    /// The summary written.
    pub summary: Summary,
    /// Plot stems written.
    pub plots: Vec<PathBuf>,
}

/// Runs a study: plans the trials of `exp`, runs the selected shard with `trial_fn` (or the
/// synthetic trial for a dry run), then writes the summary and plots, holding the output
/// directory's lock throughout. `config_toml` is the whole configuration actually used
/// (with any overrides applied to `exp` already); its `[experiment]` section must equal
/// `exp`.
pub fn run_study<F, E>(
    opts: &StudyOptions,
    exp: &ExperimentConfig,
    config_toml: String,
    trial_fn: F,
    hooks: &Hooks,
) -> Result<StudyOutcome, ExperimentError>
where
    F: Fn(&TrialSpec) -> Result<TrialOutput, E> + Sync,
    E: fmt::Display,
{
    exp.validate()?;
    let stored = ExperimentConfig::from_project_toml(&config_toml)?;
    if !config_differences(&toml_section(&stored)?, &toml_section(exp)?)?.is_empty() {
        return Err(ExperimentError::ConfigTextMismatch);
    }
    let specs = plan_trials(exp);
    let mut run_opts = RunOptions {
        out_dir: opts.out_dir.clone(),
        threads: opts.threads.or(exp.threads),
        resume: opts.resume,
        force: opts.force,
        shard: opts.shard,
        config_toml,
    };
    if opts.dry_run {
        run_opts.config_toml = format!("{DRY_RUN_KEY} = true\n{}", run_opts.config_toml);
    }
    let start = Instant::now();
    let lock = run::lock_run_dir(&specs, &run_opts)?;
    let run = if opts.dry_run {
        run::run_locked(
            &lock,
            &specs,
            synthetic_trial_failing(opts.dry_run_failures),
            &run_opts,
            start,
            hooks.progress,
        )?
    } else {
        run::run_locked(&lock, &specs, trial_fn, &run_opts, start, hooks.progress)?
    };
    let plots = opts.plots.then_some(hooks.plots);
    let (summary, plots) = write_report(&opts.out_dir, run.wall_seconds, plots)?;
    drop(lock);
    Ok(StudyOutcome {
        out_dir: opts.out_dir.clone(),
        run,
        summary,
        plots,
    })
}

/// The `[experiment]` section alone, as TOML text.
fn toml_section(exp: &ExperimentConfig) -> Result<String, StoreError> {
    let mut t = toml::Table::new();
    t.insert(
        "experiment".into(),
        toml::Value::try_from(exp).map_err(|e| StoreError::Toml {
            what: "experiment configuration".into(),
            message: e.to_string(),
        })?,
    );
    Ok(t.to_string())
}
