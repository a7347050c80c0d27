//! Trials that fail at run time, end to end through the built binary: a dry run whose
//! stand-in fails some trials (`--dry-run-failures`) has them recorded in `failed.csv` with
//! their reason and counted apart in the report, `--resume` with the same failures says they
//! are deterministic, and without them completes the study. Settings under which some trial
//! would fail at its initial draw (a trailing speed at or above T's desired speed) are
//! refused before any trial, while a trailing speed given alone brings T's desired speed
//! along, so that a sweep of it over highway speeds runs without a failed trial.

use mergeplan::experiment::synthetic_trial_failing;
use mergeplan::experiment_config::{ExperimentConfig, plan_trials};
use mergeplan::sweep::SWEEP_CSV;
use std::collections::BTreeSet;
use std::fs;
use std::path::PathBuf;
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_mergeplan");

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "mergeplan-robust-failing-{}-{name}",
        std::process::id()
    ));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .env_remove("RUST_BACKTRACE")
        .output()
        .expect("the binary runs")
}

#[test]
fn failed_trials_are_recorded_counted_and_called_deterministic_on_resume() {
    let d = tmp("stand-in");
    let out = d.join("out");
    let o = out.to_str().unwrap();
    let args = |extra: &[&'static str]| {
        let mut a = vec![
            "experiment",
            "--dry-run",
            "--trials",
            "30",
            "--strategies",
            "sidm",
            "--out",
            o,
            "--no-plots",
        ];
        a.extend(extra);
        a
    };

    // The reference: the trials the stand-in fails, by the library's own function.
    let exp = ExperimentConfig {
        trials: 30,
        strategies: vec!["sidm".parse().unwrap()],
        ..ExperimentConfig::default()
    };
    let fail = synthetic_trial_failing(0.2);
    let expected: BTreeSet<u64> = plan_trials(&exp)
        .iter()
        .filter(|s| fail(s).is_err())
        .map(|s| s.trial_id)
        .collect();
    assert!(!expected.is_empty() && expected.len() < 30, "{expected:?}");

    let r = run(&args(&["--dry-run-failures", "0.2"]));
    let stderr = String::from_utf8_lossy(&r.stderr).into_owned();
    let stdout = String::from_utf8_lossy(&r.stdout).into_owned();
    assert_eq!(r.status.code(), Some(1), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(!stdout.contains("deterministic"), "{stdout}");
    assert!(
        stdout.contains("rerun with --resume to retry the failed trials"),
        "{stdout}"
    );
    let (rows, torn) = mergeplan::store::read_failed(&out.join("failed.csv")).unwrap();
    assert!(!torn);
    let failed: BTreeSet<u64> = rows.iter().map(|f| f.trial_id).collect();
    assert_eq!(failed, expected);
    assert!(rows.iter().all(|f| f.attempt == 1));
    assert!(
        rows.iter().all(|f| f.error.contains("stand-in failure")),
        "{rows:?}"
    );
    let n = expected.len();
    let md = fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(
        md.contains(&format!(
            "**This summary is computed on {} of 30 planned trials**: {n} failed",
            30 - n
        )),
        "{md}"
    );
    assert!(!md.contains("missing"), "{md}");
    let json: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["trials_failed"], n as u64);
    assert_eq!(json["trials_missing"], 0);

    // --resume runs exactly the failed trials again (none completes), and they fail the
    // same way.
    let r = run(&args(&["--dry-run-failures", "0.2", "--resume"]));
    let stdout = String::from_utf8_lossy(&r.stdout).into_owned();
    assert_eq!(r.status.code(), Some(1));
    assert!(
        stdout.contains(&format!("{} already done, 0 run now, {n} failed", 30 - n)),
        "{stdout}"
    );
    assert!(
        stdout.contains(&format!(
            "{n} of the failures repeat their previous attempt exactly"
        )),
        "{stdout}"
    );
    assert!(!stdout.contains("rerun with --resume"), "{stdout}");
    let (rows, _) = mergeplan::store::read_failed(&out.join("failed.csv")).unwrap();
    assert_eq!(rows.len(), 2 * n);
    assert_eq!(rows.iter().filter(|f| f.attempt == 2).count(), n);

    // Once the cause is gone, --resume completes the study.
    let r = run(&args(&["--resume"]));
    let stdout = String::from_utf8_lossy(&r.stdout).into_owned();
    assert_eq!(r.status.code(), Some(0), "{stdout}");
    assert!(
        stdout.contains(&format!("{} already done, {n} run now, 0 failed", 30 - n)),
        "{stdout}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["trials_failed"], 0);
    fs::remove_dir_all(d).unwrap();
}

#[test]
fn a_trailing_speed_some_trial_would_fail_at_is_refused_before_any_trial() {
    let d = tmp("risky");
    let cfg_path = d.join("risky.toml");
    // T's desired speed given with the speed: 30 x U(0.9, 1.1) against 28 +- 1.
    fs::write(
        &cfg_path,
        "[scenario.trailing]\nspeed = 28.0\nidm.v0 = 30.0\n",
    )
    .unwrap();
    let out = d.join("out");
    let r = run(&[
        "experiment",
        "--config",
        cfg_path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&r.stderr).into_owned();
    assert_eq!(r.status.code(), Some(2), "{stderr}");
    for needle in [
        "scenario.trailing.speed = 28: T could start at 29.0 m/s",
        "16.7 % of the trials would fail",
        "scenario.trailing.idm.v0 to at least 32.3",
        "scenario.trailing.speed to at most 26.0",
    ] {
        assert!(stderr.contains(needle), "{needle}: {stderr}");
    }
    assert!(
        !out.exists(),
        "nothing may be written for a refused configuration"
    );
    fs::remove_dir_all(d).unwrap();
}

#[test]
fn a_sweep_of_the_trailing_speed_over_highway_speeds_fails_no_trial() {
    let d = tmp("speeds");
    let out = d.join("sweep");
    let r = run(&[
        "sweep",
        "--set",
        "scenario.trailing.speed=20,22,24,26,28,30,32,34",
        "--set",
        "experiment.trials=4",
        "--set",
        "planner.max_queries=100",
        "--no-plots",
        "--no-progress",
        "--out",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&r.stderr).into_owned();
    assert_eq!(r.status.code(), Some(0), "{stderr}");
    assert!(!stderr.contains("warning"), "{stderr}");
    for v in [20, 22, 24, 26, 28, 30, 32, 34] {
        let point = out.join(format!("scenario.trailing.speed={v}"));
        let cfg = mergeplan::config::Config::from_toml_str(
            &fs::read_to_string(point.join("config.toml")).unwrap(),
        )
        .unwrap();
        assert_eq!(cfg.scenario.trailing.idm.v0, 1.2 * v as f64);
        assert!(
            !point.join("failed.csv").exists() || {
                let (rows, _) = mergeplan::store::read_failed(&point.join("failed.csv")).unwrap();
                rows.is_empty()
            }
        );
        let json: serde_json::Value =
            serde_json::from_str(&fs::read_to_string(point.join("summary.json")).unwrap()).unwrap();
        assert_eq!(json["trials_failed"], 0, "{v}");
        assert_eq!(json["trials_missing"], 0, "{v}");
    }
    assert!(out.join(SWEEP_CSV).exists());
    fs::remove_dir_all(d).unwrap();
}
