//! The experiment harness end to end with the synthetic trial function: thread-count
//! independence, resume after a kill (torn line, traces of in-flight trials), existing
//! directories, configuration checks, failing trials, and shards merged into one report.
//! The plots are drawn through a stand-in [`DrawPlots`] that writes a digest of the files it
//! was handed (the real plots are tested in `crates/mergeplan-viz`).

use mergeplan::experiment::{ExperimentError, RunOptions, run_experiment, synthetic_trial};
use mergeplan::experiment_config::{ExperimentConfig, Shard, plan_trials};
use mergeplan::record::{TrialOutput, TrialRecord, TrialSpec};
use mergeplan::report::{DrawPlots, write_report};
use mergeplan::shards::{CombineOptions, ShardsError, combine_shards};
use mergeplan::store::{
    ESTIMATES_CSV, SUMMARY_JSON, SUMMARY_MD, StoreError, TRIALS_CSV, read_estimates, read_trials,
};
use std::fs;
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mergeplan-exp-{}-{name}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    d
}

const TRIALS: u64 = 24;

const NO_PLOTS: CombineOptions = CombineOptions {
    force: false,
    plots: false,
    require_complete: false,
};

fn cfg() -> ExperimentConfig {
    ExperimentConfig {
        trials: TRIALS,
        seed: 99,
        ..ExperimentConfig::default()
    }
}

fn config_toml(cfg: &ExperimentConfig) -> String {
    let mut t = toml::Table::new();
    t.insert("experiment".into(), toml::Value::try_from(cfg).unwrap());
    let mut world = toml::Table::new();
    world.insert("d_safety".into(), toml::Value::Float(15.0));
    t.insert("world".into(), toml::Value::Table(world));
    t.to_string()
}

fn opts(dir: &Path, threads: usize) -> RunOptions {
    RunOptions {
        threads: Some(threads),
        ..RunOptions::new(dir, config_toml(&cfg()))
    }
}

fn sorted_trials(dir: &Path) -> Vec<TrialRecord> {
    let (mut r, torn) = read_trials(&dir.join(TRIALS_CSV)).unwrap();
    assert!(!torn);
    r.sort_by_key(|r| (r.strategy, r.trial_id));
    r
}

fn sorted_estimate_lines(dir: &Path) -> Vec<String> {
    let (rows, _) = read_estimates(&dir.join(ESTIMATES_CSV)).unwrap();
    let mut v: Vec<String> = rows.iter().map(|r| format!("{r:?}")).collect();
    v.sort();
    v
}

/// summary.json without wall_seconds, and summary.md.
fn report(dir: &Path) -> (serde_json::Value, String) {
    let mut j: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(dir.join(SUMMARY_JSON)).unwrap()).unwrap();
    j.as_object_mut().unwrap().remove("wall_seconds");
    (j, fs::read_to_string(dir.join(SUMMARY_MD)).unwrap())
}

/// Draws one "plot": the directory's trial and failure lines, sorted, so that two
/// directories with the same records draw the same file, and a drawer handed the wrong
/// directory (or called before the records are written) draws a different one.
struct Digest;

impl DrawPlots for Digest {
    fn draw(&self, dir: &Path) -> Result<Vec<PathBuf>, Box<dyn std::error::Error + Send + Sync>> {
        let mut lines = Vec::new();
        for file in [TRIALS_CSV, mergeplan::store::FAILED_CSV] {
            if let Ok(text) = fs::read_to_string(dir.join(file)) {
                lines.extend(text.lines().map(|l| format!("{file}: {l}")));
            }
        }
        lines.sort();
        let out = dir.join("plots");
        fs::create_dir_all(&out)?;
        fs::write(out.join("digest.txt"), lines.join("\n"))?;
        Ok(vec![out.join("digest")])
    }
}

fn drawer(plots: bool) -> Option<&'static dyn DrawPlots> {
    plots.then_some(&Digest as &dyn DrawPlots)
}

fn digest(dir: &Path) -> String {
    fs::read_to_string(dir.join("plots").join("digest.txt")).unwrap()
}

fn full_run(name: &str, plots: bool) -> PathBuf {
    let dir = tmp(name);
    let r = run_experiment(&plan_trials(&cfg()), synthetic_trial, &opts(&dir, 2)).unwrap();
    assert_eq!(
        (r.completed, r.already_done, r.failed.len()),
        (5 * TRIALS as usize, 0, 0)
    );
    write_report(&dir, r.wall_seconds, drawer(plots)).unwrap();
    dir
}

#[test]
fn results_do_not_depend_on_thread_count() {
    let specs = plan_trials(&cfg());
    let a = tmp("t1");
    let b = tmp("t2");
    run_experiment(&specs, synthetic_trial, &opts(&a, 1)).unwrap();
    run_experiment(&specs, synthetic_trial, &opts(&b, 2)).unwrap();
    let (ra, rb) = (sorted_trials(&a), sorted_trials(&b));
    assert_eq!(ra.len(), specs.len());
    assert_eq!(ra, rb);
    // Byte-identical after sorting the lines.
    let lines = |d: &Path| {
        let text = fs::read_to_string(d.join(TRIALS_CSV)).unwrap();
        let mut l: Vec<String> = text.lines().map(String::from).collect();
        l.sort();
        l
    };
    assert_eq!(lines(&a), lines(&b));
    assert_eq!(sorted_estimate_lines(&a), sorted_estimate_lines(&b));
    // Learned trials wrote their traces; no other strategy did.
    let (rows, _) = read_estimates(&a.join(ESTIMATES_CSV)).unwrap();
    assert!(
        rows.iter()
            .all(|r| r.strategy == mergeplan::record::StrategyName::Learned)
    );
    let ids: std::collections::HashSet<u64> = rows.iter().map(|r| r.trial_id).collect();
    assert_eq!(ids.len(), TRIALS as usize);
    for d in [a, b] {
        fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn resume_after_kill_repairs_torn_line_and_matches_uninterrupted_run() {
    let reference = full_run("ref-resume", false);
    let dir = tmp("resume");
    let specs = plan_trials(&cfg());
    // A "killed" run: only trials below 10 complete (the others fail as if never run).
    let partial = |s: &TrialSpec| -> Result<TrialOutput, String> {
        if s.trial_id < 10 {
            Ok(synthetic_trial(s).unwrap())
        } else {
            Err("killed".into())
        }
    };
    let r = run_experiment(&specs, partial, &opts(&dir, 2)).unwrap();
    assert_eq!(r.completed, 50);
    assert_eq!(r.failed.len(), specs.len() - 50);
    // The kill tore the last trial line, and left the trace of an in-flight learned trial.
    let trials_path = dir.join(TRIALS_CSV);
    let mut text = fs::read_to_string(&trials_path).unwrap();
    text.push_str("fixed1,1.0,11,12345,tr");
    fs::write(&trials_path, text).unwrap();
    let in_flight = specs
        .iter()
        .find(|s| s.trial_id == 13 && s.strategy == mergeplan::record::StrategyName::Learned)
        .unwrap();
    let trace = synthetic_trial(in_flight).unwrap().estimates;
    let mut est = fs::read_to_string(dir.join(ESTIMATES_CSV)).unwrap();
    for p in &trace[..5] {
        est.push_str(&format!(
            "learned,{},13,{},{},{},{}\n",
            in_flight.c_true, p.time, p.mean, p.q05, p.q95
        ));
    }
    est.push_str("learned,1.0,13,0.");
    fs::write(dir.join(ESTIMATES_CSV), est).unwrap();
    // Without --resume the directory is refused.
    let err = run_experiment(&specs, synthetic_trial, &opts(&dir, 2)).unwrap_err();
    assert!(
        matches!(err, ExperimentError::Store(StoreError::ExistingDir(_))),
        "{err}"
    );
    assert!(err.to_string().contains("--resume"));
    let mut o = opts(&dir, 1);
    o.resume = true;
    let r = run_experiment(&specs, synthetic_trial, &o).unwrap();
    assert_eq!(r.already_done, 50);
    assert_eq!(r.completed, specs.len() - 50);
    assert_eq!(r.repaired.len(), 2);
    assert_eq!(sorted_trials(&dir), sorted_trials(&reference));
    assert_eq!(
        sorted_estimate_lines(&dir),
        sorted_estimate_lines(&reference)
    );
    write_report(&dir, r.wall_seconds, None).unwrap();
    assert_eq!(report(&dir), report(&reference));
    // Resuming a finished run runs nothing.
    let r = run_experiment(&specs, synthetic_trial, &o).unwrap();
    assert_eq!((r.completed, r.already_done), (0, specs.len()));
    for d in [dir, reference] {
        fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn resume_refuses_a_different_configuration_but_ignores_threads() {
    let dir = tmp("cfg");
    let specs = plan_trials(&cfg());
    run_experiment(&specs, synthetic_trial, &opts(&dir, 1)).unwrap();
    let mut other = cfg();
    other.seed = 100;
    let mut o = opts(&dir, 1);
    o.resume = true;
    o.config_toml = config_toml(&other);
    let err = run_experiment(&plan_trials(&other), synthetic_trial, &o).unwrap_err();
    let msg = err.to_string();
    assert!(
        matches!(
            err,
            ExperimentError::Store(StoreError::ConfigMismatch { .. })
        ),
        "{msg}"
    );
    assert!(msg.contains("experiment.seed"), "{msg}");
    // Only the thread count differs: accepted.
    let mut same = cfg();
    same.threads = Some(7);
    o.config_toml = config_toml(&same);
    let r = run_experiment(&specs, synthetic_trial, &o).unwrap();
    assert_eq!(r.already_done, specs.len());
    // --force starts over; --resume with --force is refused.
    let mut f = opts(&dir, 1);
    f.force = true;
    let r = run_experiment(&specs, synthetic_trial, &f).unwrap();
    assert_eq!((r.already_done, r.completed), (0, specs.len()));
    assert_eq!(sorted_trials(&dir).len(), specs.len());
    f.resume = true;
    assert!(matches!(
        run_experiment(&specs, synthetic_trial, &f),
        Err(ExperimentError::ResumeAndForce)
    ));
    // Zero threads is refused (rayon would silently take one per core).
    let mut zero = opts(&dir, 1);
    zero.threads = Some(0);
    zero.resume = true;
    let err = run_experiment(&specs, synthetic_trial, &zero).unwrap_err();
    assert!(err.to_string().contains("experiment.threads = 0"), "{err}");
    // A plan listing a trial twice is refused before anything runs.
    let mut twice = specs.clone();
    twice.push(specs[3]);
    let twice_dir = tmp("twice");
    let err = run_experiment(&twice, synthetic_trial, &opts(&twice_dir, 1)).unwrap_err();
    assert!(matches!(err, ExperimentError::PlanRepeats { .. }), "{err}");
    assert!(!twice_dir.exists());
    fs::remove_dir_all(dir).unwrap();
}

#[test]
fn failing_and_panicking_trials_are_reported_without_losing_others() {
    let dir = tmp("fail");
    let specs = plan_trials(&cfg());
    let flaky = |s: &TrialSpec| -> Result<TrialOutput, String> {
        match s.trial_id {
            5 => Err(format!("diverged at seed {}", s.seed)),
            6 if s.strategy == mergeplan::record::StrategyName::Sidm => panic!("boom"),
            _ => Ok(synthetic_trial(s).unwrap()),
        }
    };
    let r = run_experiment(&specs, flaky, &opts(&dir, 2)).unwrap();
    assert_eq!(r.failed.len(), 6);
    assert!(r.failed.iter().any(|f| f.error.contains("panicked: boom")));
    assert!(r.failed.iter().any(|f| f.error.contains("diverged")));
    assert_eq!(sorted_trials(&dir).len(), specs.len() - 6);
    // The summary counts them as failed, with their reasons, not as missing.
    let (s, stems) = write_report(&dir, r.wall_seconds, drawer(true)).unwrap();
    assert_eq!(stems.len(), 1);
    assert_eq!((s.trials_failed, s.trials_missing), (6, 0));
    let md = fs::read_to_string(dir.join(SUMMARY_MD)).unwrap();
    assert!(
        md.contains("**This summary is computed on 114 of 120 planned trials**: 6 failed"),
        "{md}"
    );
    assert!(!md.contains("missing"), "{md}");
    assert!(md.contains("`diverged at seed N` (e.g. trial #5)"), "{md}");
    // Trial 5 has c = 1 (every strategy failed), sidm's trial 6 has c = 0.
    assert!(md.contains("- sidm at c_T = 0.0: 1 failed: "), "{md}");
    assert!(md.contains("- fixed0 at c_T = 1.0: 1 failed: "), "{md}");
    // The plots are drawn after the failures are written.
    assert!(
        digest(&dir).contains("diverged at seed"),
        "{}",
        digest(&dir)
    );
    fs::remove_dir_all(dir).unwrap();
}

#[test]
fn failed_trials_are_recorded_and_resume_says_when_a_failure_repeats() {
    use mergeplan::record::StrategyName;
    use mergeplan::store::{FAILED_CSV, read_failed};
    let dir = tmp("fail-resume");
    let specs = plan_trials(&cfg());
    // Trial 3 always fails the same way (as a trial whose draw is infeasible does);
    // trial 4's learned fails only on its first attempt.
    let first = |s: &TrialSpec| -> Result<TrialOutput, String> {
        match (s.trial_id, s.strategy) {
            (3, _) => Err(format!(
                "trial {}: drawn speed 28.{} too high",
                s.trial_id,
                s.seed % 10
            )),
            (4, StrategyName::Learned) => Err("flaky".into()),
            _ => Ok(synthetic_trial(s).unwrap()),
        }
    };
    let r = run_experiment(&specs, first, &opts(&dir, 2)).unwrap();
    assert_eq!(r.failed.len(), 6);
    assert!(
        r.failed
            .iter()
            .all(|f| f.attempt == 1 && !f.is_deterministic())
    );
    let (rows, torn) = read_failed(&dir.join(FAILED_CSV)).unwrap();
    assert!(!torn);
    assert_eq!(rows.len(), 6);
    assert!(rows.iter().all(|f| f.attempt == 1));
    // Resume runs exactly the failed trials again.
    let second = |s: &TrialSpec| -> Result<TrialOutput, String> {
        match s.trial_id {
            3 => first(s),
            _ => Ok(synthetic_trial(s).unwrap()),
        }
    };
    let resumed = RunOptions {
        resume: true,
        ..opts(&dir, 2)
    };
    let r = run_experiment(&specs, second, &resumed).unwrap();
    assert_eq!((r.already_done, r.completed), (specs.len() - 6, 1));
    assert_eq!(r.failed.len(), 5);
    for f in &r.failed {
        assert_eq!(f.spec.trial_id, 3);
        assert_eq!(f.attempt, 2);
        assert!(f.is_deterministic(), "{f:?}");
    }
    let (rows, _) = read_failed(&dir.join(FAILED_CSV)).unwrap();
    assert_eq!(rows.len(), 11);
    // The summary counts the 5 that still fail; learned #4 succeeded and counts as present.
    let (s, _) = write_report(&dir, r.wall_seconds, None).unwrap();
    assert_eq!((s.trials_failed, s.trials_missing), (5, 0));
    let present: u64 = s.strategies.iter().map(|g| g.trials).sum();
    assert_eq!(present, specs.len() as u64 - 5);
    let reasons: Vec<&str> = s
        .failures
        .iter()
        .flat_map(|f| f.reasons.iter().map(|r| r.reason.as_str()))
        .collect();
    assert!(
        reasons
            .iter()
            .all(|r| *r == "trial N: drawn speed N too high"),
        "{reasons:?}"
    );
    // A merge that requires completeness refuses a study with failed trials (they are not
    // "missing", but the study is not complete either), writing nothing; without it the
    // merged directory keeps them as failed.
    use mergeplan::shards::{CombineOptions, ShardsError, combine_shards};
    let out = tmp("fail-resume-merged");
    let strict = CombineOptions {
        require_complete: true,
        ..CombineOptions::default()
    };
    match combine_shards(std::slice::from_ref(&dir), &out, &strict, &Digest) {
        Err(e @ ShardsError::FailedTrials { failed: 5, .. }) => {
            assert!(
                e.to_string()
                    .starts_with("incomplete study: 5 of 120 planned trials failed")
            )
        }
        other => panic!("{:?}", other.map(|r| r.trials)),
    }
    assert!(!out.exists());
    let r = combine_shards(
        std::slice::from_ref(&dir),
        &out,
        &CombineOptions::default(),
        &Digest,
    )
    .unwrap();
    assert_eq!((r.failed.len(), r.missing.len()), (5, 0));
    assert_eq!(read_failed(&out.join(FAILED_CSV)).unwrap().0.len(), 5);
    fs::remove_dir_all(out).unwrap();
    fs::remove_dir_all(dir).unwrap();
}

#[test]
fn three_shards_merged_equal_a_single_run() {
    let single = full_run("single", true);
    let specs = plan_trials(&cfg());
    let mut shard_dirs = Vec::new();
    for k in 1..=3 {
        let d = tmp(&format!("shard{k}"));
        let mut o = opts(&d, 1);
        o.shard = Shard { index: k, count: 3 };
        let r = run_experiment(&specs, synthetic_trial, &o).unwrap();
        assert_eq!(r.completed, specs.len() / 3);
        write_report(&d, r.wall_seconds, None).unwrap();
        shard_dirs.push(d);
    }
    let out = tmp("merged");
    let m = combine_shards(&shard_dirs, &out, &CombineOptions::default(), &Digest).unwrap();
    assert!(m.missing.is_empty());
    assert_eq!(m.trials, specs.len());
    assert_eq!(sorted_trials(&out), sorted_trials(&single));
    assert_eq!(report(&out), report(&single));
    assert_eq!(digest(&out), digest(&single));
    // Merging again into the same directory needs --force.
    assert!(matches!(
        combine_shards(&shard_dirs, &out, &NO_PLOTS, &Digest),
        Err(ShardsError::ExistingOutput(_))
    ));
    // Two shards of three: the third's trials are reported missing.
    let partial = tmp("merged-partial");
    let m = combine_shards(&shard_dirs[..2], &partial, &NO_PLOTS, &Digest).unwrap();
    assert_eq!(m.missing.len(), specs.len() / 3);
    assert!(m.missing.iter().all(|s| (s.trial_id / 2) % 3 == 2));
    assert_eq!(m.summary.trials_missing, (specs.len() / 3) as u64);
    // The same shard twice: refused by its shard record, and without the record (a
    // directory of an older version) by its duplicate trials.
    let dup = tmp("merged-dup");
    let twice = [shard_dirs[0].clone(), shard_dirs[0].clone()];
    let err = combine_shards(&twice, &dup, &NO_PLOTS, &Digest).unwrap_err();
    assert!(matches!(err, ShardsError::ShardTwice { .. }), "{err}");
    fs::remove_file(shard_dirs[0].join(mergeplan::store::SHARD_TXT)).unwrap();
    let err = combine_shards(&twice, &dup, &NO_PLOTS, &Digest).unwrap_err();
    assert!(
        matches!(err, ShardsError::Store(StoreError::DuplicateTrial { .. })),
        "{err}"
    );
    for d in shard_dirs.into_iter().chain([single, out, partial, dup]) {
        let _ = fs::remove_dir_all(d);
    }
}

#[test]
fn merge_refuses_shards_of_different_configurations() {
    let a = tmp("mix-a");
    let b = tmp("mix-b");
    let specs = plan_trials(&cfg());
    let mut o = opts(&a, 1);
    o.shard = Shard { index: 1, count: 2 };
    run_experiment(&specs, synthetic_trial, &o).unwrap();
    let mut other = cfg();
    other.trials = TRIALS + 2;
    let mut o = RunOptions::new(&b, config_toml(&other));
    o.shard = Shard { index: 2, count: 2 };
    run_experiment(&plan_trials(&other), synthetic_trial, &o).unwrap();
    let out = tmp("mix-out");
    let err = combine_shards(&[a.clone(), b.clone()], &out, &NO_PLOTS, &Digest).unwrap_err();
    assert!(
        matches!(err, ShardsError::Store(StoreError::ConfigMismatch { .. })),
        "{err}"
    );
    assert!(err.to_string().contains("experiment.trials"), "{err}");
    for d in [a, b, out] {
        let _ = fs::remove_dir_all(d);
    }
}

#[test]
fn rewrite_report_rebuilds_summary_and_plots_from_the_files() {
    use mergeplan::report::rewrite_report;
    let dir = full_run("report", true);
    let before = report(&dir);
    let drawn = digest(&dir);
    let wall = mergeplan::store::stored_wall_seconds(&dir);
    assert!(wall > 0.0);
    fs::remove_file(dir.join(SUMMARY_MD)).unwrap();
    fs::remove_dir_all(dir.join("plots")).unwrap();
    let (summary, plots) = rewrite_report(&dir, Some(&Digest)).unwrap();
    assert_eq!(plots.len(), 1);
    assert_eq!(summary.wall_seconds, wall);
    assert_eq!(report(&dir), before);
    assert_eq!(digest(&dir), drawn);
    let not_exp = tmp("not-an-experiment");
    fs::create_dir_all(&not_exp).unwrap();
    let err = rewrite_report(&not_exp, None).unwrap_err();
    assert!(
        err.to_string().contains("not an experiment directory"),
        "{err}"
    );
    for d in [dir, not_exp] {
        fs::remove_dir_all(d).unwrap();
    }
}

/// Real trials of the built-in world (every strategy, and learned with the joint estimator),
/// through the harness at 1 and at 2 threads: the same records (planning wall times aside)
/// and the same estimation rows. A trial whose outcome depended on which worker ran it would
/// differ here.
#[test]
fn real_trials_do_not_depend_on_thread_count() {
    use mergeplan::config::Config;
    use mergeplan::record::StrategyName;
    use mergeplan::trial::experiment_trial;
    for learn in [false, true] {
        let mut cfg = Config::default();
        cfg.planner.search.max_queries = Some(60);
        cfg.filter.particles = 200;
        cfg.driver.learn = learn;
        cfg.experiment.trials = 8;
        if learn {
            cfg.experiment.strategies = vec![StrategyName::Learned];
        }
        let specs = plan_trials(&cfg.experiment);
        let run = |threads: usize| {
            let dir = tmp(&format!("real-{learn}-{threads}"));
            let opts = RunOptions {
                threads: Some(threads),
                ..RunOptions::new(&dir, cfg.to_toml_string())
            };
            let r = run_experiment(&specs, |s| experiment_trial(&cfg, s), &opts).unwrap();
            assert_eq!(r.completed, specs.len());
            let mut recs = sorted_trials(&dir);
            for r in &mut recs {
                r.plan_ms_median = 0.0;
                r.plan_ms_max = 0.0;
            }
            let est = sorted_estimate_lines(&dir);
            fs::remove_dir_all(&dir).unwrap();
            (recs, est)
        };
        let (one, two) = (run(1), run(2));
        assert_eq!(one.0.len(), specs.len());
        assert!(!one.1.is_empty());
        assert_eq!(one, two, "learn = {learn}");
    }
}
