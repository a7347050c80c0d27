//! The report of an experiment directory: reads `config.toml`, `trials.csv`,
//! `failed.csv` and `estimates.csv` through [`crate::store`], aggregates them ([`crate::summary`]) and writes
//! `summary.json`, `summary.md` and, through a [`DrawPlots`] its caller hands in, the plots
//! (the visual crate, `mergeplan-viz`, draws them). A pure function of those
//! files except `wall_seconds`, so a single run, a resumed run and combined shards
//! ([`crate::shards`]) give the same report, and `mergeplan report` ([`rewrite_report`])
//! can redraw it at any time without running a trial.

use crate::config::Config;
use crate::estimation_benchmark::{EstimationReport, evaluate};
use crate::experiment_config::{ExperimentConfig, ExperimentConfigError};
use crate::record::{EstimateRow, FailedRow, StrategyName, TrialRecord};
use crate::store::{
    self, CONFIG_TOML, DRY_RUN_KEY, ESTIMATES_CSV, FAILED_CSV, SUMMARY_JSON, SUMMARY_MD,
    StoreError, TRIALS_CSV, config_differences, read_estimates, read_failed, read_trials,
    write_atomic,
};
use crate::summary::{Summary, render_markdown, summarise};
use std::collections::HashSet;
use std::path::{Path, PathBuf};

/// Why the report of a directory could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// Reading or writing the directory failed, or its files are inconsistent.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The stored configuration is unusable.
    #[error(transparent)]
    Config(#[from] ExperimentConfigError),
    /// JSON serialisation failure.
    #[error("cannot write JSON: {0}")]
    Json(String),
    /// Drawing the plots failed.
    #[error(transparent)]
    Plots(Box<dyn std::error::Error + Send + Sync>),
    /// The directory has no `config.toml`.
    #[error("{0} is not an experiment directory (no {CONFIG_TOML})")]
    NotExperimentDir(PathBuf),
    /// The estimation benchmark cannot evaluate the strategy asked for.
    #[error("{}: {source}", .dir.display())]
    Estimation {
        /// The directory.
        dir: PathBuf,
        /// Why.
        source: crate::estimation_benchmark::EstimationError,
    },
}

/// The stored configuration of `dir`: its text and its `[experiment]` section.
fn read_config(dir: &Path) -> Result<(String, ExperimentConfig), ReportError> {
    let text = store::read_text(&dir.join(CONFIG_TOML))?;
    let exp = ExperimentConfig::from_project_toml(&text)?;
    Ok((text, exp))
}

/// The complete trial records of `dir`; a trial appearing twice is an error.
fn read_unique_trials(dir: &Path) -> Result<Vec<TrialRecord>, ReportError> {
    let trials_path = dir.join(TRIALS_CSV);
    let (records, _) = read_trials(&trials_path)?;
    let mut seen = HashSet::new();
    for r in &records {
        if !seen.insert((r.strategy, r.trial_id)) {
            return Err(StoreError::DuplicateTrial {
                strategy: r.strategy,
                trial_id: r.trial_id,
                where_: trials_path.display().to_string(),
            }
            .into());
        }
    }
    Ok(records)
}

/// Builds the summary of an experiment directory from its `config.toml`, `trials.csv` and
/// `failed.csv`, and describes its configuration: a dry run or not, the settings where it
/// is not the paper's scenario, the strategy settings changed from the defaults, and where
/// the estimators' models disagree with the world ([`Config::warnings`]).
pub fn summarise_dir(dir: &Path, wall_seconds: f64) -> Result<Summary, ReportError> {
    let (text, exp) = read_config(dir)?;
    let mut table: toml::Table = toml::from_str(&text).map_err(|e| StoreError::Toml {
        what: dir.join(CONFIG_TOML).display().to_string(),
        message: e.to_string(),
    })?;
    let config = serde_json::to_value(&table).map_err(|e| ReportError::Json(e.to_string()))?;
    let records = read_unique_trials(dir)?;
    let (failed, _) = read_failed(&dir.join(FAILED_CSV))?;
    let mut summary = summarise(&exp, config, &records, &failed, wall_seconds);
    summary.dry_run = table.remove(DRY_RUN_KEY).and_then(|v| v.as_bool()) == Some(true);
    match Config::from_toml_str(&table.to_string()) {
        Ok(cfg) => {
            let default = Config::default();
            summary.paper_scenario_differences =
                config_differences(&default.scenario_toml(), &cfg.scenario_toml())?;
            summary.strategy_setting_differences =
                config_differences(&default.strategy_toml(), &cfg.strategy_toml())?;
            summary.config_warnings = cfg.warnings();
        }
        Err(e) => {
            summary.paper_scenario_differences =
                vec![format!("unknown settings ({CONFIG_TOML} does not parse)")];
            summary.config_warnings = vec![format!(
                "{CONFIG_TOML} is not a configuration of this version of mergeplan ({e}): its \
                 settings cannot be checked"
            )];
        }
    }
    Ok(summary)
}

/// Summarises `dir` and writes `summary.json` and `summary.md` (each through a temporary
/// file and a rename).
pub fn write_summary(dir: &Path, wall_seconds: f64) -> Result<Summary, ReportError> {
    let summary = summarise_dir(dir, wall_seconds)?;
    let mut json =
        serde_json::to_string_pretty(&summary).map_err(|e| ReportError::Json(e.to_string()))?;
    json.push('\n');
    write_atomic(&dir.join(SUMMARY_JSON), json.as_bytes())?;
    write_atomic(&dir.join(SUMMARY_MD), render_markdown(&summary).as_bytes())?;
    Ok(summary)
}

/// What the experiment's plots of a directory are drawn from, read through [`crate::store`]:
/// the strategies in the study's order, the trial records, the estimates, and the failures
/// that no later success superseded.
#[derive(Clone, Debug)]
pub struct PlotInputs {
    /// The `[experiment]` strategies, in their order.
    pub strategies: Vec<StrategyName>,
    /// The trial records.
    pub records: Vec<TrialRecord>,
    /// The estimate rows.
    pub estimates: Vec<EstimateRow>,
    /// The current failures ([`store::current_failures`]).
    pub failed: Vec<FailedRow>,
}

/// The [`PlotInputs`] of the experiment directory `dir`, so that a [`DrawPlots`] needs to
/// know no file of it.
pub fn plot_inputs(dir: &Path) -> Result<PlotInputs, ReportError> {
    let (_, exp) = read_config(dir)?;
    let (records, _) = read_trials(&dir.join(TRIALS_CSV))?;
    let (estimates, _) = read_estimates(&dir.join(ESTIMATES_CSV))?;
    let (failed, _) = read_failed(&dir.join(FAILED_CSV))?;
    let done: HashSet<_> = records.iter().map(|r| (r.strategy, r.trial_id)).collect();
    let failed = store::current_failures(&failed, &done);
    Ok(PlotInputs {
        strategies: exp.strategies,
        records,
        estimates,
        failed,
    })
}

/// Draws the plots of an experiment directory from its files (into `DIR/plots/`): what
/// the study hands the pictures to, so that it needs no plotting library. `mergeplan-viz`'s
/// `ExperimentPlots` draws the experiment's; [`NoPlots`] draws none.
pub trait DrawPlots: Sync {
    /// Draws the plots of `dir`; returns the stems written.
    fn draw(&self, dir: &Path) -> Result<Vec<PathBuf>, Box<dyn std::error::Error + Send + Sync>>;
}

/// Draws no plot.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoPlots;

impl DrawPlots for NoPlots {
    fn draw(&self, _dir: &Path) -> Result<Vec<PathBuf>, Box<dyn std::error::Error + Send + Sync>> {
        Ok(Vec::new())
    }
}

/// Writes the report of an experiment directory from its files: `summary.json`,
/// `summary.md` and (with `plots`) the plots it draws. Returns the summary and the plot
/// stems.
pub fn write_report(
    dir: &Path,
    wall_seconds: f64,
    plots: Option<&dyn DrawPlots>,
) -> Result<(Summary, Vec<PathBuf>), ReportError> {
    let summary = write_summary(dir, wall_seconds)?;
    let stems = match plots {
        Some(p) => p.draw(dir).map_err(ReportError::Plots)?,
        None => Vec::new(),
    };
    Ok((summary, stems))
}

/// Rewrites the summary and (with `plots`) the plots of the experiment directory `dir` from
/// its `config.toml`, `trials.csv` and `estimates.csv`, without running a trial (after a
/// change to the report or plot code, or to look at an unfinished run: it takes no lock).
/// Keeps the stored `wall_seconds`.
pub fn rewrite_report(
    dir: &Path,
    plots: Option<&dyn DrawPlots>,
) -> Result<(Summary, Vec<PathBuf>), ReportError> {
    if !dir.join(CONFIG_TOML).is_file() {
        return Err(ReportError::NotExperimentDir(dir.to_path_buf()));
    }
    write_report(dir, store::stored_wall_seconds(dir), plots)
}

/// The estimation benchmark ([`crate::estimation_benchmark::evaluate`]) of `strategy` in the
/// experiment directory `dir`, at `times` (s) and at the merge point, from its `trials.csv`
/// and `estimates.csv`.
pub fn estimation_dir(
    dir: &Path,
    strategy: StrategyName,
    times: &[f64],
) -> Result<EstimationReport, ReportError> {
    if !dir.join(CONFIG_TOML).is_file() {
        return Err(ReportError::NotExperimentDir(dir.to_path_buf()));
    }
    let records = read_unique_trials(dir)?;
    let (rows, _) = read_estimates(&dir.join(ESTIMATES_CSV))?;
    evaluate(&records, &rows, strategy, times).map_err(|source| ReportError::Estimation {
        dir: dir.to_path_buf(),
        source,
    })
}
