//! The commands: each loads what it needs, calls the library and prints what it did.

use crate::cli::{ExperimentArgs, MergeArgs, ReportArgs, RunArgs};
use crate::error::CliError;
use anyhow::Context;
use mergeplan::config::Config;
use mergeplan::experiment::{StudyOutcome, run_study};
use mergeplan::record::TrialSpec;
use mergeplan::shards::{ShardsReport, combine_shards};
use mergeplan::store::SUMMARY_MD;
use mergeplan::trial::{check_world, experiment_trial, run_trial};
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
    let mut cfg = load_config(args.config.as_deref())?;
    if let Some(kind) = args.world {
        cfg.set_world(kind);
        cfg.validate()?;
    }
    check_world(&cfg)?;
    let c = args.c;
    if !(0.0..=1.0).contains(&c) {
        return Err(CliError::usage(anyhow::anyhow!(
            "--c = {c} is out of range; allowed: [0, 1]"
        )));
    }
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
    if let Some(dir) = args.out.as_deref() {
        let written = || -> anyhow::Result<()> {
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
        };
        written().map_err(CliError::runtime)?;
    }
    Ok(())
}

/// `mergeplan experiment`: the study, then its report; failed trials make it a runtime
/// failure once everything else is written.
pub fn experiment(config: Option<&Path>, args: &ExperimentArgs) -> Result<(), CliError> {
    let mut cfg = load_config(config)?;
    args.apply_overrides(&mut cfg.experiment);
    if let Some(kind) = args.world {
        cfg.set_world(kind);
    }
    cfg.validate()?;
    if !args.dry_run {
        check_world(&cfg)?;
    }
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
            "FAILED {} #{} (c {}, seed {}): {}",
            t.spec.strategy, t.spec.trial_id, t.spec.c_true, t.spec.seed, t.error
        );
    }
    if !r.failed.is_empty() {
        println!("rerun with --resume to retry the failed trials");
    }
    println!("wrote {}", o.out_dir.join(SUMMARY_MD).display());
    for p in &o.plots {
        println!("wrote {}.{{png,svg}}", p.display());
    }
}

/// `mergeplan merge` (alias `combine`): shard directories into one.
pub fn merge(args: &MergeArgs) -> Result<(), CliError> {
    let report = combine_shards(&args.inputs, &args.out, args.force, !args.no_plots)?;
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
    for s in r.missing.iter().take(20) {
        println!(
            "  missing: {} #{} (c {}, seed {})",
            s.strategy, s.trial_id, s.c_true, s.seed
        );
    }
    if r.missing.len() > 20 {
        println!("  ... and {} more", r.missing.len() - 20);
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
