//! `mergeplan merge`: combines the directories of shards (`--shard K/N` runs, e.g. the tasks
//! of a cluster array job) into one experiment directory whose report is identical, wall
//! time aside, to that of a single run. Checks that every shard was made with the same
//! configuration, that no trial appears twice, and reports the planned trials that no shard
//! holds.
//!
//! ```no_run
//! use mergeplan::merge_dirs::merge_dirs;
//! use std::path::PathBuf;
//! let shards: Vec<PathBuf> = (1..=3).map(|k| PathBuf::from(format!("runs/shard-{k}"))).collect();
//! let report = merge_dirs(&shards, "runs/all".as_ref(), false, true).unwrap();
//! println!("{report}");
//! ```

use crate::experiment::{
    CONFIG_TOML, ESTIMATES_CSV, EstimateRow, ExperimentConfig, ExperimentError, OWNED_FILES,
    TRIALS_CSV, config_differences, csv_bytes, io_err, plan_trials, read_estimates, read_trials,
    write_atomic,
};
use crate::record::{StrategyName, TrialRecord, TrialSpec};
use crate::summary::Summary;
use std::collections::{HashMap, HashSet};
use std::fmt;
use std::fs;
use std::path::{Path, PathBuf};

/// What a merge found and wrote.
#[derive(Clone, Debug)]
pub struct MergeReport {
    /// Input directories.
    pub inputs: Vec<PathBuf>,
    /// Trials in the merged directory.
    pub trials: usize,
    /// Planned trials held by no input.
    pub missing: Vec<TrialSpec>,
    /// Inputs whose `trials.csv` ended in a torn line (ignored).
    pub torn: Vec<PathBuf>,
    /// The merged summary.
    pub summary: Summary,
    /// Plot stems written.
    pub plots: Vec<PathBuf>,
}

impl fmt::Display for MergeReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "merged {} directories: {} trials, {} of the plan missing",
            self.inputs.len(),
            self.trials,
            self.missing.len()
        )?;
        for p in &self.torn {
            writeln!(f, "  ignored a torn last line in {}", p.display())?;
        }
        for s in self.missing.iter().take(20) {
            writeln!(
                f,
                "  missing: {} #{} (c {}, seed {})",
                s.strategy, s.trial_id, s.c_true, s.seed
            )?;
        }
        if self.missing.len() > 20 {
            writeln!(f, "  ... and {} more", self.missing.len() - 20)?;
        }
        Ok(())
    }
}

/// Merges the experiment directories `inputs` into `out` (which must be new or empty unless
/// `force`), writes its `trials.csv` and `estimates.csv` sorted by strategy and trial, its
/// `config.toml`, the summary and (if `plots`) the plots. `wall_seconds` of the result is
/// the sum of the inputs' (from their `summary.json`, 0 where absent).
pub fn merge_dirs(
    inputs: &[PathBuf],
    out: &Path,
    force: bool,
    plots: bool,
) -> Result<MergeReport, ExperimentError> {
    if inputs.is_empty() {
        return Err(ExperimentError::Usage(
            "merge needs at least one input directory".into(),
        ));
    }
    let out_canon = fs::canonicalize(out).ok();
    for d in inputs {
        if out_canon.is_some() && fs::canonicalize(d).ok() == out_canon {
            return Err(ExperimentError::Usage(format!(
                "the output directory {} is also an input",
                out.display()
            )));
        }
    }
    let first_config_path = inputs[0].join(CONFIG_TOML);
    let config_text = fs::read_to_string(&first_config_path).map_err(io_err(&first_config_path))?;
    for d in &inputs[1..] {
        let p = d.join(CONFIG_TOML);
        let text = fs::read_to_string(&p).map_err(io_err(&p))?;
        let diffs = config_differences(&config_text, &text)?;
        if !diffs.is_empty() {
            return Err(ExperimentError::ConfigMismatch {
                path: p,
                keys: format!(
                    "{} (compared with {})",
                    diffs.join(", "),
                    first_config_path.display()
                ),
            });
        }
    }
    let exp = ExperimentConfig::from_project_toml(&config_text)?;
    let plan = plan_trials(&exp);
    let plan_map: HashMap<(StrategyName, u64), TrialSpec> = plan
        .iter()
        .map(|s| ((s.strategy, s.trial_id), *s))
        .collect();

    let mut owner: HashMap<(StrategyName, u64), usize> = HashMap::new();
    let mut records: Vec<TrialRecord> = Vec::new();
    let mut estimates: Vec<EstimateRow> = Vec::new();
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
                    return Err(ExperimentError::PlanMismatch {
                        path: tp.clone(),
                        message: format!(
                            "trial {} #{} is not in the plan of the configuration",
                            r.strategy, r.trial_id
                        ),
                    });
                }
            }
            if let Some(&j) = owner.get(&key) {
                return Err(ExperimentError::DuplicateTrial {
                    strategy: r.strategy,
                    trial_id: r.trial_id,
                    where_: format!("in {} and {}", inputs[j].display(), d.display()),
                });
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
        wall += crate::summary::stored_wall_seconds(d);
    }
    let missing: Vec<TrialSpec> = plan
        .iter()
        .filter(|s| !owner.contains_key(&(s.strategy, s.trial_id)))
        .copied()
        .collect();

    let non_empty = fs::read_dir(out)
        .map(|mut it| it.next().is_some())
        .unwrap_or(false);
    if non_empty && !force {
        return Err(ExperimentError::ExistingDir(out.to_path_buf()));
    }
    if force {
        for f in OWNED_FILES {
            let _ = fs::remove_file(out.join(f));
        }
        let _ = fs::remove_dir_all(out.join(crate::plot::PLOTS_DIR));
    }
    fs::create_dir_all(out).map_err(io_err(out))?;
    let rank = |s: StrategyName| exp.strategies.iter().position(|x| *x == s);
    records.sort_by_key(|r| (rank(r.strategy), r.trial_id));
    // Stable: within a trial the rows keep their time order.
    estimates.sort_by_key(|r| (rank(r.strategy), r.trial_id));
    write_atomic(&out.join(CONFIG_TOML), config_text.as_bytes())?;
    let tp = out.join(TRIALS_CSV);
    write_atomic(&tp, &csv_bytes(&records, true, &tp)?)?;
    let ep = out.join(ESTIMATES_CSV);
    write_atomic(&ep, &csv_bytes(&estimates, true, &ep)?)?;
    let (summary, plot_stems) = crate::experiment::write_report(out, wall, plots)?;
    Ok(MergeReport {
        inputs: inputs.to_vec(),
        trials: records.len(),
        missing,
        torn,
        summary,
        plots: plot_stems,
    })
}

/// Command-line arguments of `mergeplan merge`.
#[derive(clap::Args, Debug, Clone)]
pub struct MergeArgs {
    /// Shard directories to combine.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Output directory of the combined experiment.
    #[arg(long, short)]
    pub out: PathBuf,
    /// Overwrite the results in an existing output directory.
    #[arg(long)]
    pub force: bool,
    /// Skip the plots.
    #[arg(long)]
    pub no_plots: bool,
}

/// Runs `mergeplan merge` with parsed arguments.
pub fn merge_command(args: &MergeArgs) -> Result<MergeReport, ExperimentError> {
    merge_dirs(&args.inputs, &args.out, args.force, !args.no_plots)
}
