//! The commands: each loads what it needs, calls the library and prints what it did.

use crate::cli::{ExperimentArgs, MergeArgs, ReplayArgs, ReportArgs, RunArgs};
use crate::error::CliError;
use anyhow::Context;
use mergeplan::config::Config;
use mergeplan::experiment::{StudyOutcome, run_study};
use mergeplan::playback;
use mergeplan::record::TrialSpec;
use mergeplan::replay::ReplayOptions;
use mergeplan::shards::{ShardsReport, combine_shards};
use mergeplan::store::SUMMARY_MD;
use mergeplan::trial::{experiment_trial, run_trial};
use std::path::Path;

/// The configuration in `path`, or the defaults; any problem is the user's to fix.
fn load_config(path: Option<&Path>) -> Result<Config, CliError> {
    let Some(path) = path else {
        return Ok(Config::default());
    };
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading configuration {}", path.display()))
        .map_err(CliError::usage)?;
    Config::from_toml_str(&text)
        .with_context(|| format!("configuration {}", path.display()))
        .map_err(CliError::usage)
}

/// One line on stderr per place where the estimators' models disagree with the world.
fn warn_about(cfg: &Config) {
    for w in cfg.warnings() {
        eprintln!("warning: {w}");
    }
}

fn fmt_opt(x: Option<f64>, unit: &str) -> String {
    x.map_or_else(|| "-".to_string(), |v| format!("{v:.2} {unit}"))
}

/// `mergeplan config`.
pub fn config() -> Result<(), CliError> {
    print!("{}", Config::commented_default());
    Ok(())
}

/// `mergeplan run`: one trial, its summary on screen, its trace and plot in `--out`.
pub fn run(args: &RunArgs) -> Result<(), CliError> {
    let cfg = load_config(args.config.as_deref())?;
    warn_about(&cfg);
    let c = args.c;
    if !(0.0..=1.0).contains(&c) {
        return Err(CliError::usage(anyhow::anyhow!(
            "--c = {c} is out of range; allowed: [0, 1]"
        )));
    }
    let replay = ReplayOptions {
        speed: args.speed,
        ..ReplayOptions::default()
    };
    replay.validate().map_err(replay_usage)?;
    let (strategy, seed) = (args.strategy, args.seed);
    let spec = TrialSpec {
        strategy,
        c_true: c,
        trial_id: 0,
        seed,
    };
    let outcome = run_trial(&cfg, &spec, args.out.is_some())?;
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
    println!(
        "minimum TTC:     {:.2} s in the main lane ({:.2} s projected E-T over the whole trial)",
        r.min_ttc, r.min_ttc_projected_all
    );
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
    println!(
        "ended:           {} at {:.2} s",
        playback::termination_text(
            outcome.termination,
            cfg.world.end_past_merge,
            cfg.world.max_time
        ),
        outcome.end_time
    );
    if let Some(dir) = args.out.as_deref() {
        let files = playback::write_run_dir(dir, &cfg, &spec, &outcome, &replay)?;
        print_written(&files);
    }
    Ok(())
}

/// A replay option out of range, worded as the command-line flag (`--speed = 0 ...`).
fn replay_usage(e: mergeplan::replay::ReplayError) -> CliError {
    CliError::usage(anyhow::anyhow!("--{e}"))
}

fn print_written(files: &[std::path::PathBuf]) {
    for f in files {
        println!("wrote {}", f.display());
    }
}

/// `mergeplan replay`: a run directory's replay redrawn from its files, or an experiment
/// trial re-run (and checked against its stored row) into its own run directory.
pub fn replay(args: &ReplayArgs) -> Result<(), CliError> {
    let opts = ReplayOptions {
        speed: args.speed,
        ..ReplayOptions::default()
    };
    opts.validate().map_err(replay_usage)?;
    let files = match (args.trial, args.strategy) {
        (Some(trial), Some(strategy)) => {
            let r = playback::replay_experiment_trial(
                &args.dir,
                strategy,
                trial,
                args.out.as_deref(),
                &opts,
            )?;
            println!(
                "re-ran {} #{} (c {}, seed {}): its record equals the stored row",
                r.spec.strategy, r.spec.trial_id, r.spec.c_true, r.spec.seed
            );
            r.files
        }
        _ if playback::is_experiment_dir(&args.dir) && !playback::is_run_dir(&args.dir) => {
            return Err(playback::PlaybackError::NeedTrial(args.dir.clone()).into());
        }
        _ => playback::rewrite_run_dir(&args.dir, &opts)?,
    };
    print_written(&files);
    Ok(())
}

/// `mergeplan experiment`: the study, then its report; failed trials make it a runtime
/// failure once everything else is written.
pub fn experiment(config: Option<&Path>, args: &ExperimentArgs) -> Result<(), CliError> {
    let mut cfg = load_config(config)?;
    args.apply_overrides(&mut cfg.experiment);
    cfg.validate()?;
    warn_about(&cfg);
    let trial_fn = |spec: &TrialSpec| experiment_trial(&cfg, spec);
    let outcome = run_study(
        &args.study_options(),
        &cfg.experiment,
        cfg.to_toml_string(),
        trial_fn,
    )?;
    print_study(&outcome);
    match outcome.run.failed.len() {
        0 => Ok(()),
        failed => Err(CliError::runtime(anyhow::anyhow!("{failed} trials failed"))),
    }
}

fn print_study(o: &StudyOutcome) {
    let r = &o.run;
    println!(
        "{} trials in this shard: {} already done, {} run now, {} failed ({:.1} s)",
        r.planned,
        r.already_done,
        r.completed,
        r.failed.len(),
        r.wall_seconds
    );
    for p in &r.repaired {
        println!("repaired a torn last line in {}", p.display());
    }
    for t in &r.failed {
        println!(
            "FAILED {} #{} (c {}, seed {}, attempt {}): {}{}",
            t.spec.strategy,
            t.spec.trial_id,
            t.spec.c_true,
            t.spec.seed,
            t.attempt,
            t.error,
            if t.is_deterministic() {
                " [deterministic: the previous attempt failed the same way]"
            } else {
                ""
            }
        );
    }
    let deterministic = r.failed.iter().filter(|t| t.is_deterministic()).count();
    if deterministic > 0 {
        println!(
            "{deterministic} of the failures repeat their previous attempt exactly: with the \
             same seed the trial fails the same way, so --resume will not help; change the \
             configuration"
        );
    }
    if r.failed.len() > deterministic {
        println!("rerun with --resume to retry the failed trials (recorded in failed.csv)");
    }
    let s = &o.summary;
    if s.trials_failed > 0 {
        println!(
            "the summary counts {} failed trials apart and is computed on the others",
            s.trials_failed
        );
    }
    println!("wrote {}", o.out_dir.join(SUMMARY_MD).display());
    for p in &o.plots {
        println!("wrote {}.{{png,svg}}", p.display());
    }
}

/// `mergeplan merge` (alias `combine`): shard directories into one.
pub fn merge(args: &MergeArgs) -> Result<(), CliError> {
    let report = combine_shards(&args.inputs, &args.out, &args.merge_options())?;
    print_shards(&report);
    println!("wrote {}", args.out.join(SUMMARY_MD).display());
    Ok(())
}

fn print_shards(r: &ShardsReport) {
    println!(
        "merged {} directories: {} trials, {} of the plan missing",
        r.inputs.len(),
        r.trials,
        r.missing.len()
    );
    for p in &r.torn {
        println!("  ignored a torn last line in {}", p.display());
    }
    for s in &r.incomplete {
        println!("  missing from {s}");
    }
    for s in r.missing.iter().take(20) {
        println!(
            "  missing: {} #{} (c {}, seed {})",
            s.strategy, s.trial_id, s.c_true, s.seed
        );
    }
    if r.missing.len() > 20 {
        println!("  ... and {} more", r.missing.len() - 20);
    }
    if !r.failed.is_empty() {
        println!("{} of the plan failed (in failed.csv):", r.failed.len());
    }
    for f in r.failed.iter().take(20) {
        println!(
            "  failed: {} #{} (c {}, seed {}, attempt {}): {}",
            f.strategy, f.trial_id, f.c_true, f.seed, f.attempt, f.error
        );
    }
    if r.failed.len() > 20 {
        println!("  ... and {} more", r.failed.len() - 20);
    }
}

/// `mergeplan report`: the summary and plots of a directory, redrawn from its files.
pub fn report(args: &ReportArgs) -> Result<(), CliError> {
    let (_, plots) = mergeplan::report::rewrite_report(&args.dir, !args.no_plots)?;
    println!("wrote {}", args.dir.join(SUMMARY_MD).display());
    for p in plots {
        println!("wrote {}.{{png,svg}}", p.display());
    }
    Ok(())
}
