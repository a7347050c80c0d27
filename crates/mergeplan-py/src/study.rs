//! A study as `mergeplan experiment` runs it, without the plots: the trials of the
//! configuration's `[experiment]` (with the command's `--trials`, `--seed` and
//! `--strategies` overrides) into a results directory, the same `trials.csv`,
//! `summary.json`, `summary.md` and `config.toml` as the command writes.

use mergeplan::config::Config;
use mergeplan::experiment::{Hooks, StudyOptions, run_study};
use mergeplan::record::{StrategyName, TrialSpec};
use mergeplan::trial::{check_world, experiment_trial};
use std::path::PathBuf;

/// What to run, beyond the configuration (the command's flags).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StudyArgs {
    /// The results directory.
    pub out: PathBuf,
    /// `--trials`.
    pub trials: Option<u64>,
    /// `--seed`.
    pub seed: Option<u64>,
    /// `--strategies`, by name.
    pub strategies: Option<Vec<String>>,
    /// `--threads`.
    pub threads: Option<usize>,
    /// `--resume`.
    pub resume: bool,
    /// `--force`.
    pub force: bool,
}

/// What a study did.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyRun {
    /// Trials of the plan.
    pub planned: usize,
    /// Of those, already in the directory (resume).
    pub already_done: usize,
    /// Run now.
    pub completed: usize,
    /// Failed now, one line each (also in `failed.csv`).
    pub failed: Vec<String>,
    /// Wall time, s.
    pub wall_seconds: f64,
}

/// Runs the study of `cfg` with `args`; errors are the command's messages.
pub fn run(mut cfg: Config, args: &StudyArgs) -> Result<StudyRun, String> {
    if let Some(t) = args.trials {
        cfg.experiment.trials = t;
    }
    if let Some(s) = args.seed {
        cfg.experiment.seed = s;
    }
    if let Some(names) = &args.strategies {
        cfg.experiment.strategies = names
            .iter()
            .map(|n| n.parse::<StrategyName>().map_err(|e| e.to_string()))
            .collect::<Result<_, _>>()?;
    }
    cfg.validate().map_err(|e| e.to_string())?;
    cfg.check_switch_rate(&cfg.experiment.strategies)
        .map_err(|e| e.to_string())?;
    check_world(&cfg).map_err(|e| e.to_string())?;
    let mut opts = StudyOptions::new(&args.out);
    opts.threads = args.threads;
    opts.resume = args.resume;
    opts.force = args.force;
    opts.plots = false;
    let trial_fn = |spec: &TrialSpec| experiment_trial(&cfg, spec);
    let outcome = run_study(
        &opts,
        &cfg.experiment,
        cfg.to_toml_string(),
        trial_fn,
        &Hooks::SILENT,
    )
    .map_err(|e| e.to_string())?;
    let r = outcome.run;
    Ok(StudyRun {
        planned: r.planned,
        already_done: r.already_done,
        completed: r.completed,
        failed: r
            .failed
            .iter()
            .map(|t| {
                format!(
                    "{} #{} (c {}, seed {}): {}",
                    t.spec.strategy, t.spec.trial_id, t.spec.c_true, t.spec.seed, t.error
                )
            })
            .collect(),
        wall_seconds: r.wall_seconds,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use mergeplan::store::{TRIALS_CSV, read_trials};

    #[test]
    fn a_small_study_writes_its_trials_and_a_bad_one_writes_nothing() {
        let dir = std::env::temp_dir().join(format!("mergeplan-py-study-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut cfg = Config::default();
        cfg.planner.search.max_queries = Some(20);
        let args = StudyArgs {
            out: dir.clone(),
            trials: Some(2),
            strategies: Some(vec!["fixed0".into(), "oracle".into()]),
            threads: Some(1),
            ..StudyArgs::default()
        };
        let r = run(cfg.clone(), &args).unwrap();
        assert_eq!((r.planned, r.completed, r.failed.len()), (4, 4, 0));
        let (records, _) = read_trials(&dir.join(TRIALS_CSV)).unwrap();
        assert_eq!(records.len(), 4);
        assert!(dir.join("summary.json").is_file() && !dir.join("plots").exists());
        // Running again without resume or force is refused; resume has nothing to do.
        assert!(run(cfg.clone(), &args).is_err());
        let again = run(
            cfg.clone(),
            &StudyArgs {
                resume: true,
                ..args.clone()
            },
        )
        .unwrap();
        assert_eq!((again.already_done, again.completed), (4, 0));
        let bad = dir.join("bad");
        let e = run(
            cfg.clone(),
            &StudyArgs {
                out: bad.clone(),
                strategies: Some(vec!["nope".into()]),
                ..args.clone()
            },
        )
        .unwrap_err();
        assert!(e.contains("nope"), "{e}");
        let e = run(
            cfg,
            &StudyArgs {
                out: bad.clone(),
                trials: Some(0),
                ..args
            },
        )
        .unwrap_err();
        assert!(e.contains("experiment.trials"), "{e}");
        assert!(!bad.exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
