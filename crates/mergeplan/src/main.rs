//! The `mergeplan` command: `run` one trial with a summary on screen (and its trace and
//! estimation plot on disk), run the whole `experiment` (table and plots), `merge` the
//! directories of experiment shards, redraw the `report` of a directory, print the
//! commented default `config`. Exit codes: 0 success,
//! 1 runtime failure, 2 usage or configuration error.

use anyhow::Context;
use clap::{Parser, Subcommand};
use mergeplan::config::Config;
use mergeplan::record::{StrategyName, TrialSpec};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "mergeplan",
    version,
    about = "Uncertainty-aware online merge planning"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one trial and print its summary.
    Run {
        /// Strategy: learned, fixed0, fixed1, oracle or sidm.
        #[arg(long)]
        strategy: StrategyName,
        /// True cooperation level of the trailing driver, in [0, 1].
        #[arg(long)]
        c: f64,
        /// Trial seed (initial jitter, driver parameters, world and sensor noise).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Configuration file (TOML); absent: the defaults.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Output directory for trace.csv and estimation.png / .svg.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Run the experiment: every strategy on the same seeded trials, then the table
    /// (summary.md, summary.json) and the plots, all in --out.
    Experiment {
        /// Configuration file (TOML); absent: the defaults.
        #[arg(long)]
        config: Option<PathBuf>,
        #[command(flatten)]
        args: mergeplan::experiment::ExperimentArgs,
    },
    /// Combine the directories of `experiment --shard K/N` runs into one report.
    Merge(mergeplan::merge_dirs::MergeArgs),
    /// Rewrite the summary and plots of an experiment directory from its files.
    Report(mergeplan::experiment::ReportArgs),
    /// Print the full default configuration, commented, ready to edit.
    Config,
}

/// A usage or configuration problem (exit code 2).
#[derive(Debug)]
struct UsageError(anyhow::Error);

fn load_config(path: Option<&Path>) -> Result<Config, UsageError> {
    let Some(path) = path else {
        return Ok(Config::default());
    };
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading configuration {}", path.display()))
        .map_err(UsageError)?;
    Config::from_toml_str(&text)
        .with_context(|| format!("configuration {}", path.display()))
        .map_err(UsageError)
}

fn fmt_opt(x: Option<f64>, unit: &str) -> String {
    x.map_or_else(|| "-".to_string(), |v| format!("{v:.2} {unit}"))
}

fn run(
    strategy: StrategyName,
    c: f64,
    seed: u64,
    config: Option<&Path>,
    out: Option<&Path>,
) -> Result<Result<(), anyhow::Error>, UsageError> {
    let cfg = load_config(config)?;
    if !(0.0..=1.0).contains(&c) {
        return Err(UsageError(anyhow::anyhow!(
            "--c = {c} is out of range; allowed: [0, 1]"
        )));
    }
    let spec = TrialSpec {
        strategy,
        c_true: c,
        trial_id: 0,
        seed,
    };
    let outcome = match mergeplan::trial::run_trial(&cfg, &spec, out.is_some()) {
        Ok(o) => o,
        Err(mergeplan::trial::TrialError::Config(e)) => return Err(UsageError(e.into())),
        Err(e) => return Ok(Err(e.into())),
    };
    let r = &outcome.record;
    println!("strategy {strategy}, true c = {c}, seed {seed}");
    println!(
        "merged:          {}",
        if r.time_to_merge.is_some() {
            "yes"
        } else {
            "no"
        }
    );
    println!("time to merge:   {}", fmt_opt(r.time_to_merge, "s"));
    println!(
        "hard brake:      {}{}",
        if r.hard_brake { "yes" } else { "no" },
        r.hard_brake_time
            .map_or(String::new(), |t| format!(" (first at {t:.2} s)"))
    );
    println!(
        "collision:       {}",
        if r.collision { "yes" } else { "no" }
    );
    println!("minimum TTC:     {:.2} s", r.min_ttc);
    println!(
        "return:          {:.2} discounted, {:.2} undiscounted",
        r.discounted_return, r.undiscounted_return
    );
    println!(
        "max |a|, |j|:    {:.2} m/s^2, {:.2} m/s^3",
        r.max_abs_accel, r.max_abs_jerk
    );
    if let Some(e) = outcome.estimates.last() {
        println!(
            "final c:         {:.3} (90 % band {:.2} .. {:.2})",
            e.mean, e.q05, e.q95
        );
    }
    println!(
        "planning:        {:.2} ms median, {:.2} ms max per step, {:.0} tree queries per step",
        r.plan_ms_median, r.plan_ms_max, r.iterations_mean
    );
    println!("steps:           {}", r.steps);
    if let Some(dir) = out {
        let written = (|| -> anyhow::Result<()> {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            let rows = outcome.trace.as_deref().unwrap_or(&[]);
            mergeplan::trace::write_trace(&dir.join("trace.csv"), rows)?;
            println!("wrote {}", dir.join("trace.csv").display());
            if !outcome.estimates.is_empty() {
                mergeplan::plot::estimation_single(&dir.join("estimation"), &outcome.estimates, c)
                    .context("plotting the estimation trace")?;
                println!("wrote {} and .svg", dir.join("estimation.png").display());
            }
            Ok(())
        })();
        return Ok(written);
    }
    Ok(Ok(()))
}

/// Whether an experiment error is the user's to fix (exit code 2) rather than a runtime
/// failure (exit code 1).
fn is_usage(e: &mergeplan::experiment::ExperimentError) -> bool {
    use mergeplan::experiment::ExperimentError as E;
    matches!(
        e,
        E::Config(_)
            | E::Toml { .. }
            | E::ExistingDir(_)
            | E::ResumeAndForce
            | E::ConfigMismatch { .. }
            | E::PlanMismatch { .. }
            | E::DuplicateTrial { .. }
            | E::Usage(_)
    )
}

fn experiment(
    config: Option<&Path>,
    args: &mergeplan::experiment::ExperimentArgs,
) -> Result<Result<(), anyhow::Error>, UsageError> {
    use mergeplan::experiment::{TrialOutput, run_command};
    let mut cfg = load_config(config)?;
    args.apply_overrides(&mut cfg.experiment);
    cfg.validate().map_err(|e| UsageError(e.into()))?;
    let trial_fn = |spec: &TrialSpec| {
        mergeplan::trial::run_trial(&cfg, spec, false).map(|o| TrialOutput {
            record: o.record,
            estimates: o.estimates,
        })
    };
    match run_command(args, &cfg.experiment, cfg.to_toml_string(), trial_fn) {
        Ok(outcome) => {
            print!("{outcome}");
            let failed = outcome.run.failed.len();
            Ok(if failed == 0 {
                Ok(())
            } else {
                Err(anyhow::anyhow!("{failed} trials failed"))
            })
        }
        Err(e) if is_usage(&e) => Err(UsageError(e.into())),
        Err(e) => Ok(Err(e.into())),
    }
}

fn merge(args: &mergeplan::merge_dirs::MergeArgs) -> Result<Result<(), anyhow::Error>, UsageError> {
    match mergeplan::merge_dirs::merge_command(args) {
        Ok(report) => {
            print!("{report}");
            println!(
                "wrote {}",
                args.out.join(mergeplan::summary::SUMMARY_MD).display()
            );
            Ok(Ok(()))
        }
        Err(e) if is_usage(&e) => Err(UsageError(e.into())),
        Err(e) => Ok(Err(e.into())),
    }
}

fn report(
    args: &mergeplan::experiment::ReportArgs,
) -> Result<Result<(), anyhow::Error>, UsageError> {
    match mergeplan::experiment::report_command(args) {
        Ok((_, plots)) => {
            println!(
                "wrote {}",
                args.dir.join(mergeplan::summary::SUMMARY_MD).display()
            );
            for p in plots {
                println!("wrote {}.{{png,svg}}", p.display());
            }
            Ok(Ok(()))
        }
        Err(e) if is_usage(&e) => Err(UsageError(e.into())),
        Err(e) => Ok(Err(e.into())),
    }
}

/// The error and its causes on one line; a cause whose text already ends the message (an
/// error that prints its own source) is not repeated.
fn one_line(e: &anyhow::Error) -> String {
    let mut msg = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !msg.ends_with(&c) {
            msg.push_str(": ");
            msg.push_str(&c);
        }
    }
    msg
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        Command::Config => {
            print!("{}", Config::commented_default());
            Ok(Ok(()))
        }
        Command::Run {
            strategy,
            c,
            seed,
            config,
            out,
        } => run(strategy, c, seed, config.as_deref(), out.as_deref()),
        Command::Experiment { config, args } => experiment(config.as_deref(), &args),
        Command::Merge(args) => merge(&args),
        Command::Report(args) => report(&args),
    };
    match result {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(e)) => {
            eprintln!("error: {}", one_line(&e));
            ExitCode::from(1)
        }
        Err(UsageError(e)) => {
            eprintln!("error: {}", one_line(&e));
            ExitCode::from(2)
        }
    }
}
