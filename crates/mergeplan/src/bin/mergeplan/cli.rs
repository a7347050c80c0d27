//! The command line: clap's argument types of every subcommand, and their translation into
//! the library's options.

use clap::{Args, Parser, Subcommand};
use mergeplan::experiment::StudyOptions;
use mergeplan::plan::{ExperimentConfig, MAX_THREADS, Shard};
use mergeplan::record::StrategyName;
use std::path::PathBuf;
use traffic::config::WorldKind;

#[derive(Parser)]
#[command(
    name = "mergeplan",
    version,
    about = "Uncertainty-aware online merge planning"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Run one trial and print its summary.
    Run(RunArgs),
    /// Run the experiment: every strategy on the same seeded trials, then the table
    /// (summary.md, summary.json) and the plots, all in --out.
    Experiment {
        /// Configuration file (TOML); absent: the defaults.
        #[arg(long)]
        config: Option<PathBuf>,
        #[command(flatten)]
        args: ExperimentArgs,
    },
    /// Combine the directories of `experiment --shard K/N` runs into one report.
    #[command(visible_alias = "combine")]
    Merge(MergeArgs),
    /// Rewrite the summary and plots of an experiment directory from its files.
    Report(ReportArgs),
    /// Print the full default configuration, commented, ready to edit.
    Config,
}

/// Arguments of `mergeplan run`.
#[derive(Args, Debug, Clone)]
pub struct RunArgs {
    /// Strategy: learned, fixed0, fixed1, oracle or sidm.
    #[arg(long)]
    pub strategy: StrategyName,
    /// True cooperation level of the trailing driver, in [0, 1].
    #[arg(long)]
    pub c: f64,
    /// Trial seed (initial jitter, driver parameters, world and sensor noise).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Configuration file (TOML); absent: the defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Output directory for trace.csv and estimation.png / .svg.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The world the trial runs in: builtin or sumo (overrides world.kind; sumo takes the
    /// configuration's [sumo] section, else its defaults).
    #[arg(long, value_parser = parse_world)]
    pub world: Option<WorldKind>,
}

/// `--world`: `builtin` or `sumo`.
fn parse_world(s: &str) -> Result<WorldKind, String> {
    match s {
        "builtin" => Ok(WorldKind::Builtin),
        "sumo" => Ok(WorldKind::Sumo),
        _ => Err(format!("unknown world `{s}`: expected builtin or sumo")),
    }
}

/// Arguments of `mergeplan experiment` (besides `--config`).
#[derive(Args, Debug, Clone)]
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
    /// The world the trials run in: builtin or sumo (overrides world.kind; sumo takes the
    /// configuration's [sumo] section, else its defaults).
    #[arg(long, value_parser = parse_world)]
    pub world: Option<WorldKind>,
}

impl ExperimentArgs {
    /// Applies the command-line overrides to the `[experiment]` section; called before the
    /// configuration is serialised for `config.toml`.
    pub fn apply_overrides(&self, cfg: &mut ExperimentConfig) {
        if let Some(t) = self.trials {
            cfg.trials = t;
        }
        if let Some(s) = self.seed {
            cfg.seed = s;
        }
    }

    /// The library's options of this run.
    pub fn study_options(&self) -> StudyOptions {
        StudyOptions {
            out_dir: self.out.clone(),
            threads: self.threads,
            resume: self.resume,
            force: self.force,
            shard: self.shard,
            progress: !self.no_progress,
            plots: !self.no_plots,
            dry_run: self.dry_run,
        }
    }
}

/// Arguments of `mergeplan merge`.
#[derive(Args, Debug, Clone)]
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

/// Arguments of `mergeplan report`.
#[derive(Args, Debug, Clone)]
pub struct ReportArgs {
    /// Experiment directory (from `experiment` or `merge`).
    pub dir: PathBuf,
    /// Skip the plots.
    #[arg(long)]
    pub no_plots: bool,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> Result<Cli, clap::Error> {
        Cli::try_parse_from(std::iter::once("mergeplan").chain(args.iter().copied()))
    }

    fn experiment(args: &[&str]) -> Result<ExperimentArgs, clap::Error> {
        let mut all = vec!["experiment"];
        all.extend_from_slice(args);
        match parse(&all)?.command {
            Command::Experiment { args, .. } => Ok(args),
            _ => panic!("not the experiment command"),
        }
    }

    #[test]
    fn experiment_arguments_refuse_bad_values_and_apply_overrides() {
        assert!(experiment(&["--out", "d", "--shard", "0/3"]).is_err());
        assert!(experiment(&["--out", "d", "--resume", "--force"]).is_err());
        let e = experiment(&["--out", "d", "--threads", "0"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("--threads") && e.contains('0'), "{e}");
        let a = experiment(&[
            "--out",
            "d",
            "--trials",
            "6",
            "--seed",
            "5",
            "--threads",
            "2",
            "--no-plots",
            "--shard",
            "2/3",
            "--dry-run",
        ])
        .unwrap();
        let mut exp = ExperimentConfig::default();
        a.apply_overrides(&mut exp);
        assert_eq!((exp.trials, exp.seed), (6, 5));
        let o = a.study_options();
        assert_eq!(o.out_dir, PathBuf::from("d"));
        assert_eq!(
            (o.threads, o.shard),
            (Some(2), Shard { index: 2, count: 3 })
        );
        assert!(!o.plots && o.progress && o.dry_run && !o.resume && !o.force);
        // Without overrides the configuration keeps its values.
        let mut exp2 = ExperimentConfig::default();
        experiment(&["--out", "d"])
            .unwrap()
            .apply_overrides(&mut exp2);
        assert_eq!(exp2, ExperimentConfig::default());
    }

    #[test]
    fn merge_is_also_called_combine() {
        for name in ["merge", "combine"] {
            match parse(&[name, "a", "b", "--out", "c"]).unwrap().command {
                Command::Merge(m) => {
                    assert_eq!(m.inputs, [PathBuf::from("a"), PathBuf::from("b")]);
                    assert_eq!(m.out, PathBuf::from("c"));
                }
                _ => panic!("{name} is not the merge command"),
            }
        }
        assert!(
            parse(&["merge", "--out", "c"]).is_err(),
            "inputs are required"
        );
    }
}
