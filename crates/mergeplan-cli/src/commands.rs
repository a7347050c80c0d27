//! The commands: each loads what it needs, calls the library and prints what it did (through
//! [`crate::out`], so a reader closing the pipe early costs no result).

use crate::cli::{
    BenchArgs, CombineArgs, CompareArgs, ConfigArgs, EstimationArgs, ExperimentArgs, ReplayArgs,
    ReportArgs, RunArgs, SweepArgs,
};
use crate::error::CliError;
use crate::out::say;
use crate::progress::Bar;
use anyhow::Context;
use mergeplan::config::{Config, ConfigSource};
use mergeplan::experiment::{Hooks, StudyOutcome, run_study};
use mergeplan::experiment_config::Shard;
use mergeplan::record::TrialSpec;
use mergeplan::report::DrawPlots;
use mergeplan::settings::{Setting, SweepAxis, grid, point_name};
use mergeplan::shards::{ShardsReport, combine_shards};
use mergeplan::store::{
    CONFIG_TOML, PLOTS_DIR, SUMMARY_MD, TRIALS_CSV, config_differences, write_atomic,
};
use mergeplan::sweep::{SWEEP_CSV, SWEEP_JSON, SWEEP_MD, SweepPoint, SweepTable};
use mergeplan::trial::{check_world, experiment_trial, run_trial};
use mergeplan_viz::plot::ExperimentPlots;
use mergeplan_viz::render::ReplayOptions;
use mergeplan_viz::trial_replay;
use traffic::config::WorldKind;

/// The configuration of `--config FILE` (or the defaults) with the `--set` settings applied
/// in order; any problem is the user's to fix. A problem of the file alone is reported at the
/// file's line, one of a setting alone names the setting, and a value out of range names its
/// key as usual.
pub fn load_config(args: &ConfigArgs) -> Result<Config, CliError> {
    load_config_in(args, None)
}

/// [`load_config`] in the world of `--world` when given: the world is set before the
/// configuration is validated, so that `--world sumo --set sumo.lane_width=3.5` is the
/// SUMO world with that lane width (its `[sumo]` section is valid only there), and
/// `--world builtin` drops a file's `[sumo]` section.
pub fn load_config_in(args: &ConfigArgs, world: Option<WorldKind>) -> Result<Config, CliError> {
    let (text, source) = match args.config.as_deref() {
        Some(p) => (
            std::fs::read_to_string(p)
                .with_context(|| format!("reading configuration {}", p.display()))
                .map_err(CliError::usage)?,
            ConfigSource::File(p.display().to_string()),
        ),
        None => (String::new(), ConfigSource::Defaults),
    };
    Config::load(&text, &source, &args.set, world).map_err(CliError::usage)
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

/// `mergeplan config`: the commented default, or the configuration that `--config` and
/// `--set` make.
pub fn config(args: &ConfigArgs) -> Result<(), CliError> {
    if args.config.is_none() && args.set.is_empty() {
        crate::out::text(&Config::commented_default());
        return Ok(());
    }
    let cfg = load_config(args)?;
    let mut from: Vec<String> = args
        .config
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    from.extend(args.set.iter().map(|s| format!("--set {s}")));
    say!(
        "# mergeplan configuration from {} (every key; `mergeplan config` without options \
         prints the defaults with comments)",
        from.join(" ")
    );
    crate::out::text(&cfg.to_toml_string());
    Ok(())
}

/// `mergeplan run`: one trial, its summary on screen, its trace, plot and configuration in
/// `--out`.
pub fn run(args: &RunArgs) -> Result<(), CliError> {
    if let Some(v) = &args.speed {
        return Err(CliError::usage(anyhow::anyhow!(
            "--speed {v}: which speed? The replay's playback speed is --replay-speed {v}; the \
             trailing car's initial speed is --set scenario.trailing.speed={v}"
        )));
    }
    let cfg = load_config_in(&args.config, args.world)?;
    cfg.check_switch_rate(&[args.strategy])?;
    check_world(&cfg)?;
    warn_about(&cfg);
    let c = args.c;
    if !(0.0..=1.0).contains(&c) {
        return Err(CliError::usage(anyhow::anyhow!(
            "--c = {c} is out of range; allowed: [0, 1]"
        )));
    }
    let replay = ReplayOptions {
        speed: args.replay_speed,
        ..ReplayOptions::default()
    };
    replay.validate().map_err(run_replay_usage)?;
    if let Some(dir) = args.out.as_deref() {
        check_run_out(dir, args.force)?;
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
    say!("strategy {strategy}, true c = {c}, seed {seed}");
    say!(
        "merged:          {}",
        if r.time_to_merge.is_some() {
            "yes"
        } else {
            "no"
        }
    );
    say!("time to merge:   {}", fmt_opt(r.time_to_merge, "s"));
    let at = |t: Option<f64>| t.map_or(String::new(), |t| format!(" (first at {t:.2} s)"));
    let yes = |b: bool| if b { "yes" } else { "no" };
    say!(
        "close approach:  {}{} (E-T centres closer than d_safety with the ego in T's lane)",
        yes(r.close_approach),
        at(r.close_approach_time)
    );
    say!(
        "hard brake:      {}{} (T decelerating at b_hard or harder because of the ego, at any time)",
        yes(r.hard_brake),
        at(r.hard_brake_time)
    );
    if let Some(t) = r.lane_change_time {
        say!("lane change:     at {t:.2} s");
    }
    if r.failed_merge {
        say!("failed merge:    the ego stood at the end of its acceleration lane");
    }
    say!(
        "collision:       {}",
        match (&r.collision_with, r.collision) {
            (Some(pair), _) => format!("yes ({pair})"),
            (None, true) => "yes".into(),
            (None, false) => "no".into(),
        }
    );
    let ttc = if r.min_ttc.is_finite() {
        format!("{:.2} s", r.min_ttc)
    } else {
        "inf (nobody closed in on the ego)".into()
    };
    say!(
        "minimum TTC:     {ttc} once the ego shares T's lane ({:.2} s projected E-T over the \
         whole trial)",
        r.min_ttc_projected_all
    );
    say!(
        "return:          {:.2} discounted, {:.2} undiscounted",
        r.discounted_return,
        r.undiscounted_return
    );
    say!(
        "max |a|, |j|:    {:.2} m/s^2, {:.2} m/s^3",
        r.max_abs_accel,
        r.max_abs_jerk
    );
    if let Some(e) = outcome.estimates.last() {
        say!(
            "final c:         {:.3} (90 % band {:.2} .. {:.2})",
            e.mean,
            e.q05,
            e.q95
        );
    }
    say!(
        "planning:        {:.2} ms median, {:.2} ms max per step, {:.0} tree queries per step",
        r.plan_ms_median,
        r.plan_ms_max,
        r.iterations_mean
    );
    say!("steps:           {}", r.steps);
    say!(
        "ended:           {} at {:.2} s",
        trial_replay::termination_text(
            outcome.termination,
            cfg.world.end_past_merge,
            cfg.world.max_time
        ),
        outcome.end_time
    );
    if let Some(dir) = args.out.as_deref() {
        let files = trial_replay::write_run_dir(dir, &cfg, &spec, &outcome, &replay)?;
        print_written(&files);
    }
    Ok(())
}

/// Whether `dir` is what a previous `run --out` left ([`trial_replay::is_run_dir`]) and no
/// experiment's (one with a replayed trial in it still has its trials.csv).
fn is_previous_run_dir(dir: &std::path::Path) -> bool {
    trial_replay::is_run_dir(dir) && !dir.join(TRIALS_CSV).exists()
}

/// Refuses `run --out DIR` before the trial runs when `DIR` holds files of something else
/// (an experiment's config.toml would be replaced, breaking its `report` and `--resume`);
/// `--force` takes the risk.
fn check_run_out(dir: &std::path::Path, force: bool) -> Result<(), CliError> {
    if force || is_previous_run_dir(dir) || !mergeplan::store::holds_files(dir)? {
        return Ok(());
    }
    Err(CliError::usage(anyhow::anyhow!(
        "--out {}: the directory is not empty and is not a previous `run --out` directory; \
         --force overwrites it",
        dir.display()
    )))
}

/// A replay option out of range, worded as the command-line flag (`--speed = 0 ...`).
fn replay_usage(e: mergeplan_viz::render::ReplayError) -> CliError {
    CliError::usage(anyhow::anyhow!("--{e}"))
}

/// `run`'s replay option out of range: its flag is `--replay-speed` (a trial's `--speed` would
/// read as a vehicle's).
fn run_replay_usage(e: mergeplan_viz::render::ReplayError) -> CliError {
    match e {
        mergeplan_viz::render::ReplayError::Option(mut r) if r.field == "speed" => {
            r.field = "replay-speed".into();
            replay_usage(r.into())
        }
        e => replay_usage(e),
    }
}

fn print_written(files: &[std::path::PathBuf]) {
    for f in files {
        say!("wrote {}", f.display());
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
            let r = trial_replay::replay_experiment_trial(
                &args.dir,
                strategy,
                trial,
                args.out.as_deref(),
                &opts,
            )?;
            say!(
                "re-ran {} #{} (c {}, seed {}): its record equals the stored row",
                r.spec.strategy,
                r.spec.trial_id,
                r.spec.c_true,
                r.spec.seed
            );
            r.files
        }
        _ if trial_replay::is_experiment_dir(&args.dir) && !trial_replay::is_run_dir(&args.dir) => {
            return Err(trial_replay::PlaybackError::NeedTrial(args.dir.clone()).into());
        }
        _ => trial_replay::rewrite_run_dir(&args.dir, &opts)?,
    };
    print_written(&files);
    Ok(())
}

/// The configuration of a study: the file and settings, then the `[experiment]` flags and
/// `--world`.
fn study_config(
    config: &ConfigArgs,
    plan: &crate::cli::PlanArgs,
    world: Option<WorldKind>,
) -> Result<Config, CliError> {
    let mut cfg = load_config_in(config, world)?;
    plan.apply_overrides(&mut cfg.experiment);
    cfg.validate()?;
    cfg.check_switch_rate(&cfg.experiment.strategies)?;
    Ok(cfg)
}

/// Says so when `--resume` with a larger `--trials` is about to extend the study in
/// `opts.out_dir`, as that runs new trials rather than finishing old ones. Silent when the
/// directory holds no readable configuration: the runner then reports what is wrong.
fn note_extension(cfg: &Config, opts: &mergeplan::experiment::StudyOptions) {
    if !opts.resume {
        return;
    }
    let stored = std::fs::read_to_string(opts.out_dir.join(CONFIG_TOML))
        .ok()
        .and_then(|t| mergeplan::experiment_config::ExperimentConfig::from_project_toml(&t).ok());
    if let Some(old) = stored
        && old.trials < cfg.experiment.trials
    {
        say!(
            "extending {} from {} to {} trials per strategy (trials {}..{} are new)",
            opts.out_dir.display(),
            old.trials,
            cfg.experiment.trials,
            old.trials,
            cfg.experiment.trials - 1
        );
    }
}

fn run_one_study(
    cfg: &Config,
    opts: &mergeplan::experiment::StudyOptions,
    progress: bool,
) -> Result<StudyOutcome, CliError> {
    if !opts.dry_run {
        check_world(cfg)?;
    }
    note_extension(cfg, opts);
    warn_about(cfg);
    let trial_fn = |spec: &TrialSpec| experiment_trial(cfg, spec);
    Ok(run_study(
        opts,
        &cfg.experiment,
        cfg.to_toml_string(),
        trial_fn,
        &Hooks {
            progress: &Bar::new(progress),
            plots: &ExperimentPlots,
        },
    )?)
}

/// `mergeplan experiment`: the study, then its report; failed trials make it a runtime
/// failure once everything else is written.
pub fn experiment(args: &ExperimentArgs) -> Result<(), CliError> {
    let cfg = study_config(&args.config, &args.plan, args.runner.world)?;
    let outcome = run_one_study(&cfg, &args.study_options(), !args.runner.no_progress)?;
    print_study(&outcome);
    match outcome.run.failed.len() {
        0 => Ok(()),
        failed => Err(CliError::runtime(anyhow::anyhow!("{failed} trials failed"))),
    }
}

fn print_study(o: &StudyOutcome) {
    let r = &o.run;
    say!(
        "{} trials in this shard: {} already done, {} run now, {} failed ({:.1} s)",
        r.planned,
        r.already_done,
        r.completed,
        r.failed.len(),
        r.wall_seconds
    );
    for p in &r.repaired {
        say!("repaired a torn last line in {}", p.display());
    }
    for t in &r.failed {
        say!(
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
        say!(
            "{deterministic} of the failures repeat their previous attempt exactly: with the \
             same seed the trial fails the same way, so --resume will not help; change the \
             configuration"
        );
    }
    if r.failed.len() > deterministic {
        say!("rerun with --resume to retry the failed trials (recorded in failed.csv)");
    }
    let s = &o.summary;
    if s.trials_failed > 0 {
        say!(
            "the summary counts {} failed trials apart and is computed on the others",
            s.trials_failed
        );
    }
    say!("wrote {}", o.out_dir.join(SUMMARY_MD).display());
    for p in &o.plots {
        say!("wrote {}.{{png,svg}}", p.display());
    }
}

/// The most keys a sweep varies at once (the plots' x axis and one line style).
const MAX_SWEPT_KEYS: usize = 2;

/// `mergeplan sweep`: one experiment per point of the grid, each in its own directory, then
/// the comparison table and its plots. Every point's configuration is checked before the
/// first trial runs; a point with failed trials does not stop the others.
pub fn sweep(args: &SweepArgs) -> Result<(), CliError> {
    let mut keys: Vec<&str> = Vec::new();
    for a in &args.set {
        if keys.contains(&a.key.as_str()) {
            return Err(CliError::usage(anyhow::anyhow!(
                "--set {}: the key is given twice; give all its values in one --set {}=V1,V2,...",
                a.key,
                a.key
            )));
        }
        keys.push(&a.key);
    }
    let (swept, fixed): (Vec<&SweepAxis>, Vec<&SweepAxis>) =
        args.set.iter().partition(|a| a.values.len() > 1);
    if swept.len() > MAX_SWEPT_KEYS {
        let names: Vec<&str> = swept.iter().map(|a| a.key.as_str()).collect();
        return Err(CliError::usage(anyhow::anyhow!(
            "--set: {} keys have several values ({}); a sweep varies 1 ..= {MAX_SWEPT_KEYS} \
             keys (run one sweep per extra value)",
            swept.len(),
            names.join(", ")
        )));
    }
    if swept.is_empty() {
        return Err(CliError::usage(anyhow::anyhow!(
            "--set: no key has several values, so there is nothing to sweep; give one key \
             two or more values (--set planner.max_queries=100,300,1000), or run `mergeplan \
             experiment --set ...` for a single point"
        )));
    }
    let shared: Vec<Setting> = fixed.iter().map(|a| a.setting(0)).collect();
    let axes: Vec<SweepAxis> = swept.into_iter().cloned().collect();
    let points = grid(&axes);
    let mut names: Vec<String> = Vec::new();
    let mut configs = Vec::new();
    for p in &points {
        let name = point_name(p);
        if names.contains(&name) {
            return Err(CliError::usage(anyhow::anyhow!(
                "--set: two points get the directory name `{name}`; make the values differ in \
                 letters, digits or . _ - + = :"
            )));
        }
        let config = ConfigArgs {
            config: args.config.clone(),
            set: shared.iter().chain(p).cloned().collect(),
        };
        configs.push(study_config(&config, &args.plan, args.runner.world)?);
        names.push(name);
    }
    let out = &args.out;
    if !args.runner.resume
        && !args.runner.force
        && mergeplan::store::holds_files(out).map_err(CliError::from)?
    {
        return Err(mergeplan::store::StoreError::ExistingDir(out.clone()).into());
    }
    let mut results = Vec::new();
    let mut failed = 0;
    for (i, ((p, cfg), name)) in points.iter().zip(&configs).zip(&names).enumerate() {
        say!("point {} of {}: {name}", i + 1, points.len());
        let opts = args.runner.study_options(out.join(name), Shard::WHOLE);
        let outcome = run_one_study(cfg, &opts, !args.runner.no_progress)?;
        print_study(&outcome);
        failed += outcome.run.failed.len();
        results.push(SweepPoint {
            name: name.clone(),
            settings: p.clone(),
            strategies: outcome.summary.strategies,
            trials_missing: outcome.summary.trials_missing,
        });
    }
    let mut table = SweepTable::new(&results);
    table.dry_run = args.runner.dry_run;
    let written = || -> anyhow::Result<Vec<std::path::PathBuf>> {
        write_atomic(&out.join(SWEEP_MD), table.markdown().as_bytes())?;
        write_atomic(&out.join(SWEEP_CSV), table.csv()?.as_bytes())?;
        let mut json = serde_json::to_string_pretty(&table)?;
        json.push('\n');
        write_atomic(&out.join(SWEEP_JSON), json.as_bytes())?;
        Ok(if args.runner.no_plots {
            Vec::new()
        } else {
            mergeplan_viz::sweep_plot::sweep_plots(&out.join(PLOTS_DIR), &table)?
        })
    };
    let plots = written().map_err(CliError::runtime)?;
    for f in [SWEEP_MD, SWEEP_CSV, SWEEP_JSON] {
        say!("wrote {}", out.join(f).display());
    }
    for p in &plots {
        say!("wrote {}.{{png,svg}}", p.display());
    }
    match failed {
        0 => Ok(()),
        n => Err(CliError::runtime(anyhow::anyhow!(
            "{n} trials failed (rerun with --resume to retry them)"
        ))),
    }
}

/// `mergeplan compare`: B - A per strategy and true c, as Markdown or JSON on stdout.
pub fn compare(args: &CompareArgs) -> Result<(), CliError> {
    use mergeplan::compare::{compare, read_study, render_markdown};
    let a = read_study(&args.a)?;
    let b = read_study(&args.b)?;
    let differences = config_differences(&a.config_text, &b.config_text)?;
    let mut order = a.experiment.strategies.clone();
    for s in &b.experiment.strategies {
        if !order.contains(s) {
            order.push(*s);
        }
    }
    let c = compare(&a.records, &b.records, &order)?;
    let (la, lb) = (args.a.display().to_string(), args.b.display().to_string());
    if args.json {
        let json = serde_json::json!({
            "a": la,
            "b": lb,
            "config_differences": differences,
            "comparison": c,
        });
        let text = serde_json::to_string_pretty(&json)
            .context("writing the comparison as JSON")
            .map_err(CliError::runtime)?;
        say!("{text}");
    } else {
        crate::out::text(&render_markdown(&c, &la, &lb, &differences));
    }
    Ok(())
}

/// `mergeplan combine` (alias `combine`): shard directories into one.
pub fn combine(args: &CombineArgs) -> Result<(), CliError> {
    let report = combine_shards(
        &args.inputs,
        &args.out,
        &args.combine_options(),
        &ExperimentPlots,
    )?;
    print_shards(&report);
    say!("wrote {}", args.out.join(SUMMARY_MD).display());
    Ok(())
}

fn print_shards(r: &ShardsReport) {
    say!(
        "merged {} directories: {} trials, {} of the plan missing",
        r.inputs.len(),
        r.trials,
        r.missing.len()
    );
    for p in &r.torn {
        say!("  ignored a torn last line in {}", p.display());
    }
    for s in &r.incomplete {
        say!("  missing from {s}");
    }
    for s in r.missing.iter().take(20) {
        say!(
            "  missing: {} #{} (c {}, seed {})",
            s.strategy,
            s.trial_id,
            s.c_true,
            s.seed
        );
    }
    if r.missing.len() > 20 {
        say!("  ... and {} more", r.missing.len() - 20);
    }
    if !r.failed.is_empty() {
        say!("{} of the plan failed (in failed.csv):", r.failed.len());
    }
    for f in r.failed.iter().take(20) {
        say!(
            "  failed: {} #{} (c {}, seed {}, attempt {}): {}",
            f.strategy,
            f.trial_id,
            f.c_true,
            f.seed,
            f.attempt,
            f.error
        );
    }
    if r.failed.len() > 20 {
        say!("  ... and {} more", r.failed.len() - 20);
    }
}

/// `mergeplan report`: the summary and plots of a directory, redrawn from its files.
pub fn report(args: &ReportArgs) -> Result<(), CliError> {
    let (_, plots) = mergeplan::report::rewrite_report(
        &args.dir,
        (!args.no_plots).then_some(&ExperimentPlots as &dyn DrawPlots),
    )?;
    say!("wrote {}", args.dir.join(SUMMARY_MD).display());
    for p in plots {
        say!("wrote {}.{{png,svg}}", p.display());
    }
    Ok(())
}

/// `mergeplan estimation`: the estimation benchmark of a directory, on stdout.
pub fn estimation(args: &EstimationArgs) -> Result<(), CliError> {
    if let Some(t) = args.at.iter().find(|t| !(t.is_finite() && **t >= 0.0)) {
        return Err(CliError::usage(anyhow::anyhow!(
            "--at = {t} is out of range; allowed: finite times >= 0 s"
        )));
    }
    let r = mergeplan::report::estimation_dir(&args.dir, args.strategy, &args.at)?;
    if args.json {
        let json = serde_json::to_string_pretty(&r)
            .context("writing JSON")
            .map_err(CliError::runtime)?;
        println!("{json}");
    } else {
        print!("{}", mergeplan::estimation_benchmark::render_markdown(&r));
    }
    Ok(())
}

/// `mergeplan bench`: record the roots, then time them (or, with `--profile`, only plan).
pub fn bench(args: &BenchArgs) -> Result<(), CliError> {
    use mergeplan::bench::{BenchOptions, markdown, profile_run, record_roots, run_bench};
    let cfg = load_config(&args.config)?;
    let Some(&first) = args.queries.first() else {
        return Err(CliError::usage(anyhow::anyhow!(
            "--queries needs at least one budget"
        )));
    };
    // Every benchmark error is a configuration or option the user can fix.
    let usage = CliError::usage;
    let roots = record_roots(&cfg).map_err(usage)?;
    say!("{} roots recorded:", roots.len());
    for r in &roots {
        say!(
            "  {:<22} t {:4.1} s, ego {:7.1} m at {:5.2} m/s, T {:7.1} m at {:5.2} m/s",
            r.label(),
            r.time,
            r.obs.ego_s,
            r.obs.ego_v,
            r.obs.trailing_s,
            r.obs.trailing_v
        );
    }
    if let Some(plans) = args.profile {
        let t0 = std::time::Instant::now();
        let q = profile_run(&cfg, &roots, first, plans, args.seed).map_err(usage)?;
        say!(
            "profile: {plans} plans per root at {first} queries, {q} queries in {:.2} s",
            t0.elapsed().as_secs_f64()
        );
        return Ok(());
    }
    let opts = BenchOptions {
        budgets: args.queries.clone(),
        repetitions: args.reps,
        seed: args.seed,
    };
    let rows = run_bench(&cfg, &roots, &opts).map_err(usage)?;
    crate::out::text(&markdown(&rows));
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&rows)
            .context("serialising the measurements")
            .map_err(CliError::runtime)?;
        std::fs::write(path, text)
            .with_context(|| format!("writing {}", path.display()))
            .map_err(CliError::runtime)?;
        say!("wrote {}", path.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(set: &[&str]) -> Result<Config, CliError> {
        load_config(&ConfigArgs {
            config: None,
            set: set.iter().map(|s| s.parse().unwrap()).collect(),
        })
    }

    #[test]
    fn settings_apply_in_order_and_errors_name_the_setting() {
        let c = cfg(&["planner.max_queries=300", "filter.particles=200"]).unwrap();
        assert_eq!(c.planner.search.max_queries, Some(300));
        assert_eq!(c.filter.particles, 200);
        // The last setting of a key wins.
        let c = cfg(&["planner.max_queries=300", "planner.max_queries=50"]).unwrap();
        assert_eq!(c.planner.search.max_queries, Some(50));
        let c = cfg(&["experiment.strategies=[\"learned\", \"fixed:0.3\"]"]).unwrap();
        assert_eq!(c.experiment.strategies[1].fixed_c(), Some(0.3));
        let e = cfg(&["planner.max_queries=0"]).unwrap_err().one_line();
        assert!(e.contains("planner.max_queries = 0 is out of range"), "{e}");
        assert!(
            e.contains("configuration with --set planner.max_queries=0"),
            "{e}"
        );
        let e = cfg(&["max_queries=100"]).unwrap_err().one_line();
        assert!(e.starts_with("--set max_queries=100: "), "{e}");
        assert!(e.contains("`[planner] max_queries`"), "{e}");
        let e = cfg(&["planner.max_queries=lots"]).unwrap_err().one_line();
        assert!(
            e.contains("--set planner.max_queries=\"lots\"") && e.contains("u64"),
            "{e}"
        );
    }
}
