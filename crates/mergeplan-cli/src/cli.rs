//! The command line: clap's argument types of every subcommand, and their translation into
//! the library's options.

use clap::{Args, Parser, Subcommand};
use mergeplan::experiment::StudyOptions;
use mergeplan::experiment_config::{ExperimentConfig, MAX_THREADS, Shard};
use mergeplan::record::StrategyName;
use mergeplan::settings::{Setting, SweepAxis};
use mergeplan::shards::CombineOptions;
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
    Experiment(ExperimentArgs),
    /// Run one experiment per value of one or two settings (--set KEY=V1,V2,...), each in its
    /// own directory under --out, then one comparison table (sweep.md, .csv, .json) and its
    /// plots.
    Sweep(SweepArgs),
    /// Compare two experiment directories: hard-brake rate differences (Newcombe intervals)
    /// and paired differences on the trials they share, per strategy and true c.
    Compare(CompareArgs),
    /// Combine the directories of `experiment --shard K/N` runs into one report (also
    /// `merge`, its former name).
    #[command(alias = "merge")]
    Combine(CombineArgs),
    /// Rewrite the summary and plots of an experiment directory from its files.
    Report(ReportArgs),
    /// Write a trial's replay (replay.gif, replay.html) and plots: from a `run --out`
    /// directory's files, or re-run from an experiment directory (--trial, --strategy).
    Replay(ReplayArgs),
    /// Print the configuration: the full default, commented, ready to edit; with --config
    /// or --set, the configuration they make (what `run` and `experiment` would use).
    Config(ConfigArgs),
    /// Time the planner on root beliefs recorded from real trials (queries per second,
    /// model steps per query, milliseconds per planning step).
    Bench(BenchArgs),
    /// The estimation benchmark of an experiment directory: the AUC between cooperative and
    /// non-cooperative drivers, the 90 % band's coverage of the true c and the errors of the
    /// learned driver parameters, at fixed times and when the ego reaches the merge point.
    Estimation(EstimationArgs),
}

/// Where the configuration comes from: a file, then `--set` settings on top of it.
#[derive(Args, Debug, Clone, Default)]
pub struct ConfigArgs {
    /// Configuration file (TOML); absent: the defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Set one configuration key, e.g. --set planner.max_queries=300 or --set
    /// scenario.trailing.speed=26 (repeatable; the last setting of a key wins). Applied to the
    /// file's TOML before validation and recorded in config.toml. The value is TOML (300,
    /// 0.5, true, "text", [0.0, 1.0]); a bare word such as commit is a string.
    #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
    pub set: Vec<Setting>,
}

/// Arguments of `mergeplan bench`.
#[derive(Args, Debug, Clone)]
pub struct BenchArgs {
    /// The configuration to record and time the roots with (e.g. --set driver.learn=true
    /// for the joint model's planner).
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Tree queries per planning step, comma-separated; one measurement each.
    #[arg(long, value_delimiter = ',', default_value = "1000,10000")]
    pub queries: Vec<u64>,
    /// Timed planning steps per root and budget.
    #[arg(long, default_value_t = 7)]
    pub reps: usize,
    /// Seed of the first repetition's random stream.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Also write the measurements as JSON to this file.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// No timing: plan this many times from every root at the first budget and print the
    /// queries run (a fixed workload for `valgrind --tool=callgrind`).
    #[arg(long)]
    pub profile: Option<usize>,
}

/// Arguments of `mergeplan estimation`.
#[derive(Args, Debug, Clone)]
pub struct EstimationArgs {
    /// Experiment directory (from `experiment` or `combine`).
    pub dir: PathBuf,
    /// The strategy whose estimates are evaluated.
    #[arg(long, default_value = "learned")]
    pub strategy: StrategyName,
    /// Times (s) at which to read the estimates, besides the merge point, e.g. --at 2 4
    /// (or --at 2,4).
    #[arg(long, num_args = 1.., value_delimiter = ',', default_values_t = [2.0, 4.0, 6.0])]
    pub at: Vec<f64>,
    /// Print JSON instead of Markdown.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `mergeplan run`.
#[derive(Args, Debug, Clone)]
pub struct RunArgs {
    /// Strategy: learned, fixed0, fixed1, oracle, sidm, oracle_full, learned_switching, or
    /// fixed:C for any C in [0, 1].
    #[arg(long)]
    pub strategy: StrategyName,
    /// True cooperation level of the trailing driver, in [0, 1].
    #[arg(long)]
    pub c: f64,
    /// Trial seed (initial jitter, driver parameters, world and sensor noise).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Output directory: trace.csv, config.toml, trial.json, the estimation and trajectory
    /// plots (.png, .svg), replay.gif and replay.html. An existing directory must be empty or
    /// a previous `run --out` directory (trial.json present, no trials.csv), whose files are
    /// replaced; any other needs --force.
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    /// Write into --out even when it is not empty and not a previous `run --out` directory
    /// (an experiment's, say): the run's files replace those of the same names.
    #[arg(long, requires = "out")]
    pub force: bool,
    /// The world the trial runs in: builtin or sumo (overrides world.kind; sumo takes the
    /// configuration's `[sumo]` section, else its defaults).
    #[arg(long, value_parser = parse_world)]
    pub world: Option<WorldKind>,
    /// Playback speed of replay.gif and replay.html relative to real time (not a vehicle's
    /// speed: that is --set scenario.trailing.speed=V).
    #[arg(long, default_value_t = 1.0)]
    pub replay_speed: f64,
    /// Refused with what to use instead: the replay's playback speed (--replay-speed) and a
    /// vehicle's speed (--set scenario.trailing.speed=V) are both "speed" here.
    #[arg(long, hide = true, value_name = "V")]
    pub speed: Option<String>,
}

/// `--world`: `builtin` or `sumo`.
fn parse_fraction(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if (0.0..=1.0).contains(&x) => Ok(x),
        _ => Err(format!("{s:?} is not a fraction in [0, 1]")),
    }
}

fn parse_world(s: &str) -> Result<WorldKind, String> {
    match s {
        "builtin" => Ok(WorldKind::Builtin),
        "sumo" => Ok(WorldKind::Sumo),
        _ => Err(format!("unknown world `{s}`: expected builtin or sumo")),
    }
}

/// Arguments of `mergeplan replay`.
#[derive(Args, Debug, Clone)]
pub struct ReplayArgs {
    /// A `run --out` directory, or an experiment directory with --trial and --strategy.
    pub dir: PathBuf,
    /// Trial index in the experiment.
    #[arg(long, requires = "strategy")]
    pub trial: Option<u64>,
    /// Strategy of the trial in the experiment.
    #[arg(long, requires = "trial")]
    pub strategy: Option<StrategyName>,
    /// Output directory for an experiment's trial (default DIR/replays/STRATEGY-K).
    #[arg(long, short, requires = "trial")]
    pub out: Option<PathBuf>,
    /// Replay speed relative to real time (also --replay-speed, as `run` names it).
    #[arg(long, alias = "replay-speed", default_value_t = 1.0)]
    pub speed: f64,
}

/// Command-line overrides of the `[experiment]` section, applied after `--set`.
#[derive(Args, Debug, Clone, Default)]
pub struct PlanArgs {
    /// Override experiment.trials (trials per strategy). With --resume on a directory of
    /// fewer trials, extends it: trial k is the same trial whatever the total.
    #[arg(long)]
    pub trials: Option<u64>,
    /// Override experiment.seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override experiment.strategies, e.g. --strategies learned,fixed:0.3 (report order).
    #[arg(long, value_delimiter = ',', value_name = "A,B,...")]
    pub strategies: Option<Vec<StrategyName>>,
}

impl PlanArgs {
    /// Applies the command-line overrides to the `[experiment]` section; called before the
    /// configuration is serialised for `config.toml`.
    pub fn apply_overrides(&self, cfg: &mut ExperimentConfig) {
        if let Some(t) = self.trials {
            cfg.trials = t;
        }
        if let Some(s) = self.seed {
            cfg.seed = s;
        }
        if let Some(s) = &self.strategies {
            cfg.strategies = s.clone();
        }
    }
}

/// How the trials of a study are run (`experiment`, and each point of `sweep`).
#[derive(Args, Debug, Clone, Default)]
pub struct RunnerArgs {
    /// Worker threads (default: experiment.threads, else one per core). Changes no result.
    /// 1 ..= 4096: `--threads 0` is refused, not read as "one per core".
    #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=MAX_THREADS as u64))]
    pub threads: Option<usize>,
    /// Finish an interrupted run in --out: skip the trials already in trials.csv (with a
    /// larger --trials: extend the study).
    #[arg(long, conflicts_with = "force")]
    pub resume: bool,
    /// Delete the previous results in --out and start over.
    #[arg(long)]
    pub force: bool,
    /// No progress on stderr: neither the bar nor, when stderr is not a terminal (a job's
    /// log), the line written every 10 s instead.
    #[arg(long)]
    pub no_progress: bool,
    /// Skip the plots.
    #[arg(long)]
    pub no_plots: bool,
    /// Run a synthetic stand-in trial instead of the simulation (no model is run): tests a
    /// study's layout, sharding, resume and merge in seconds. Marked in config.toml.
    #[arg(long)]
    pub dry_run: bool,
    /// With --dry-run: fail this fraction of the stand-in trials (the same ones each time;
    /// [0, 1]), to see how a study's scripts meet failed trials.
    #[arg(long, requires = "dry_run", value_name = "FRACTION", value_parser = parse_fraction)]
    pub dry_run_failures: Option<f64>,
    /// The world the trials run in: builtin or sumo (overrides world.kind; sumo takes the
    /// configuration's `[sumo]` section, else its defaults).
    #[arg(long, value_parser = parse_world)]
    pub world: Option<WorldKind>,
}

impl RunnerArgs {
    /// The library's options of a run into `out_dir`.
    pub fn study_options(&self, out_dir: PathBuf, shard: Shard) -> StudyOptions {
        StudyOptions {
            out_dir,
            threads: self.threads,
            resume: self.resume,
            force: self.force,
            shard,
            plots: !self.no_plots,
            dry_run: self.dry_run,
            dry_run_failures: self.dry_run_failures.unwrap_or(0.0),
        }
    }
}

/// Arguments of `mergeplan experiment`.
#[derive(Args, Debug, Clone)]
pub struct ExperimentArgs {
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Output directory (trials.csv, estimates.csv, config.toml, summary.*, plots/).
    #[arg(long, short)]
    pub out: PathBuf,
    #[command(flatten)]
    pub plan: PlanArgs,
    #[command(flatten)]
    pub runner: RunnerArgs,
    /// Run only shard K of N (1-based), e.g. --shard 3/8; put the shards together with `mergeplan combine`.
    #[arg(long, default_value = "1/1")]
    pub shard: Shard,
}

impl ExperimentArgs {
    /// The library's options of this run.
    pub fn study_options(&self) -> StudyOptions {
        self.runner.study_options(self.out.clone(), self.shard)
    }
}

/// Arguments of `mergeplan sweep`.
#[derive(Args, Debug, Clone)]
pub struct SweepArgs {
    /// Configuration file (TOML) shared by every point; absent: the defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// A swept key and its values, e.g. --set planner.max_queries=100,300,1000 (commas inside
    /// [...] or quotes do not separate values). At most two keys with several values (the
    /// grid of their combinations); a key with one value is a setting of every point.
    #[arg(long = "set", value_name = "SECTION.KEY=V1,V2,...", required = true)]
    pub set: Vec<SweepAxis>,
    /// Output directory: one experiment directory per point (named by its settings), and
    /// sweep.md, sweep.csv, sweep.json, plots/.
    #[arg(long, short)]
    pub out: PathBuf,
    #[command(flatten)]
    pub plan: PlanArgs,
    #[command(flatten)]
    pub runner: RunnerArgs,
}

/// Arguments of `mergeplan compare`.
#[derive(Args, Debug, Clone)]
pub struct CompareArgs {
    /// The reference experiment directory (A).
    pub a: PathBuf,
    /// The experiment directory compared with it (B); differences are B - A.
    pub b: PathBuf,
    /// Print the comparison as JSON instead of Markdown.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `mergeplan combine`.
#[derive(Args, Debug, Clone)]
pub struct CombineArgs {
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
    /// Fail (exit 1, nothing written) when a planned trial is missing, naming the shards it
    /// belongs to: for job chains, which must tell a complete study from an incomplete one.
    #[arg(long)]
    pub require_complete: bool,
}

impl CombineArgs {
    /// The library's options of this merge.
    pub fn combine_options(&self) -> CombineOptions {
        CombineOptions {
            force: self.force,
            plots: !self.no_plots,
            require_complete: self.require_complete,
        }
    }
}

/// Arguments of `mergeplan report`.
#[derive(Args, Debug, Clone)]
pub struct ReportArgs {
    /// Experiment directory (from `experiment` or `combine`).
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
            Command::Experiment(args) => Ok(args),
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
        let e = experiment(&["--out", "d", "--strategies", "learned,fixed:2"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("fixed:2") && e.contains("[0, 1]"), "{e}");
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
            "--strategies",
            "learned,fixed:0.3,fixed0",
            "--set",
            "planner.max_queries=300",
            "--set",
            "planner.leaf=commit",
            "--config",
            "c.toml",
        ])
        .unwrap();
        let mut exp = ExperimentConfig::default();
        a.plan.apply_overrides(&mut exp);
        assert_eq!((exp.trials, exp.seed), (6, 5));
        assert_eq!(
            exp.strategies,
            [
                StrategyName::Learned,
                StrategyName::fixed(0.3).unwrap(),
                StrategyName::Fixed0
            ]
        );
        assert_eq!(a.config.config, Some(PathBuf::from("c.toml")));
        let sets: Vec<String> = a.config.set.iter().map(|s| s.to_string()).collect();
        assert_eq!(sets, ["planner.max_queries=300", "planner.leaf=\"commit\""]);
        let o = a.study_options();
        assert_eq!(o.out_dir, PathBuf::from("d"));
        assert_eq!(
            (o.threads, o.shard),
            (Some(2), Shard { index: 2, count: 3 })
        );
        assert!(!o.plots && !a.runner.no_progress && o.dry_run && !o.resume && !o.force);
        // Without overrides the configuration keeps its values.
        let mut exp2 = ExperimentConfig::default();
        experiment(&["--out", "d"])
            .unwrap()
            .plan
            .apply_overrides(&mut exp2);
        assert_eq!(exp2, ExperimentConfig::default());
    }

    #[test]
    fn sweep_and_compare_arguments() {
        let Command::Sweep(s) = parse(&[
            "sweep",
            "--set",
            "planner.max_queries=100,300",
            "--set",
            "experiment.c_values=[0.0,1.0],[0.5]",
            "--out",
            "d",
            "--trials",
            "10",
            "--resume",
        ])
        .unwrap()
        .command
        else {
            panic!("not the sweep command")
        };
        assert_eq!(s.set.len(), 2);
        assert_eq!(s.set[0].values.len(), 2);
        assert_eq!(s.set[1].values.len(), 2);
        assert!(s.runner.resume && s.plan.trials == Some(10));
        assert!(
            parse(&["sweep", "--out", "d"]).is_err(),
            "--set is required"
        );
        let Command::Compare(c) = parse(&["compare", "a", "b", "--json"]).unwrap().command else {
            panic!("not the compare command")
        };
        assert_eq!((c.a, c.b, c.json), ("a".into(), "b".into(), true));
        assert!(parse(&["compare", "a"]).is_err());
    }

    #[test]
    fn replay_takes_a_directory_and_optionally_one_trial() {
        match parse(&["replay", "d"]).unwrap().command {
            Command::Replay(r) => {
                assert_eq!(r.dir, PathBuf::from("d"));
                assert!(r.trial.is_none() && r.strategy.is_none() && r.speed == 1.0);
            }
            _ => panic!("not the replay command"),
        }
        match parse(&[
            "replay",
            "d",
            "--trial",
            "3",
            "--strategy",
            "fixed1",
            "--speed",
            "2",
        ])
        .unwrap()
        .command
        {
            Command::Replay(r) => {
                assert_eq!((r.trial, r.strategy), (Some(3), Some(StrategyName::Fixed1)));
                assert_eq!(r.speed, 2.0);
            }
            _ => panic!("not the replay command"),
        }
        assert!(
            parse(&["replay", "d", "--trial", "3"]).is_err(),
            "--trial needs --strategy"
        );
    }

    /// The long help of `mergeplan SUBCOMMAND`, as `--help` prints it.
    fn help(sub: &str) -> String {
        use clap::CommandFactory;
        let mut cmd = Cli::command();
        cmd.find_subcommand_mut(sub)
            .expect("a subcommand")
            .render_long_help()
            .to_string()
    }

    #[test]
    fn run_names_its_replay_speed_and_takes_o_for_out() {
        let run = |args: &[&str]| -> RunArgs {
            let all = [&["run", "--strategy", "fixed0", "--c", "0.5"][..], args].concat();
            match parse(&all).unwrap().command {
                Command::Run(r) => r,
                _ => panic!("not the run command"),
            }
        };
        let r = run(&["--replay-speed", "2", "-o", "d", "--force"]);
        assert_eq!(
            (r.replay_speed, r.out, r.force),
            (2.0, Some("d".into()), true)
        );
        // The ambiguous name parses, out of sight, for `run` to refuse with both meanings.
        assert_eq!(run(&["--speed", "3"]).speed.as_deref(), Some("3"));
        assert_eq!(run(&[]).replay_speed, 1.0);
        let h = help("run");
        assert!(
            h.contains("--replay-speed") && !h.contains(" --speed"),
            "{h}"
        );
        assert!(h.contains("-o, --out"), "{h}");
        assert!(
            parse(&["run", "--strategy", "fixed0", "--c", "0", "--force"]).is_err(),
            "--force needs --out"
        );
        let Command::Replay(r) = parse(&[
            "replay",
            "d",
            "--trial",
            "1",
            "--strategy",
            "fixed0",
            "-o",
            "x",
        ])
        .unwrap()
        .command
        else {
            panic!("not the replay command")
        };
        assert_eq!(r.out, Some("x".into()));
        assert!(help("replay").contains("-o, --out"));
    }

    #[test]
    fn estimation_times_are_separated_by_spaces_or_commas() {
        let at = |args: &[&str]| -> Vec<f64> {
            match parse(&[&["estimation", "d"][..], args].concat())
                .unwrap()
                .command
            {
                Command::Estimation(e) => e.at,
                _ => panic!("not the estimation command"),
            }
        };
        assert_eq!(at(&[]), [2.0, 4.0, 6.0]);
        assert_eq!(at(&["--at", "2", "4"]), [2.0, 4.0]);
        assert_eq!(at(&["--at", "2,4", "8"]), [2.0, 4.0, 8.0]);
        assert_eq!(at(&["--at", "1.5", "--json"]), [1.5]);
        let h = help("estimation");
        assert!(
            h.contains("[default: 2 4 6]") && h.contains("--at 2 4"),
            "{h}"
        );
    }

    #[test]
    fn bench_takes_a_configuration_and_settings() {
        let Command::Bench(b) = parse(&[
            "bench",
            "--config",
            "c.toml",
            "--set",
            "driver.learn=true",
            "--queries",
            "1000",
        ])
        .unwrap()
        .command
        else {
            panic!("not the bench command")
        };
        assert_eq!(b.config.config, Some(PathBuf::from("c.toml")));
        let sets: Vec<String> = b.config.set.iter().map(|s| s.to_string()).collect();
        assert_eq!(sets, ["driver.learn=true"]);
        assert_eq!((b.queries, b.reps), (vec![1000], 7));
    }

    #[test]
    fn combine_is_also_called_merge() {
        for name in ["merge", "combine"] {
            match parse(&[name, "a", "b", "--out", "c"]).unwrap().command {
                Command::Combine(m) => {
                    assert_eq!(m.inputs, [PathBuf::from("a"), PathBuf::from("b")]);
                    assert_eq!(m.out, PathBuf::from("c"));
                }
                _ => panic!("{name} is not the combine command"),
            }
        }
        assert!(
            parse(&["combine", "--out", "c"]).is_err(),
            "inputs are required"
        );
        let Command::Combine(m) = parse(&["combine", "a", "--out", "c"]).unwrap().command else {
            panic!("not the combine command")
        };
        assert_eq!(m.combine_options(), CombineOptions::default());
        let Command::Combine(m) = parse(&[
            "merge",
            "a",
            "--out",
            "c",
            "--require-complete",
            "--force",
            "--no-plots",
        ])
        .unwrap()
        .command
        else {
            panic!("not the combine command")
        };
        assert_eq!(
            m.combine_options(),
            CombineOptions {
                force: true,
                plots: false,
                require_complete: true
            }
        );
    }
}
