//! Trials that fail at run time, end to end through the built binary: a trailing speed that
//! some of T's drawn desired speeds lie below (issue: `[scenario.trailing] speed = 28`) is
//! warned about with its expected fraction, its failed trials are recorded in `failed.csv`
//! with their reason and counted apart in the report, `--resume` says the failure is
//! deterministic, and a speed at which every trial would fail is refused before any trial.

use mergeplan::config::Config;
use mergeplan::experiment_config::plan_trials;
use std::collections::BTreeSet;
use std::fs;
use std::path::PathBuf;
use std::process::{Command, Output};
use traffic::config::TrafficConfig;
use traffic::world::World;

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

/// sidm only (no planner: cheap), 30 trials, T at 28 +- 1 m/s against desired speeds
/// 30 x U(0.9, 1.1): about 1/6 of the initial draws have no equilibrium lead gap.
const RISKY: &str = "[experiment]\ntrials = 30\nstrategies = [\"sidm\"]\n\
                     [scenario.trailing]\nspeed = 28.0\n";

#[test]
fn failed_trials_are_recorded_counted_and_called_deterministic_on_resume() {
    let d = tmp("risky");
    let cfg_path = d.join("risky.toml");
    fs::write(&cfg_path, RISKY).unwrap();
    let c = cfg_path.to_str().unwrap();
    let out = d.join("out");
    let o = out.to_str().unwrap();

    // The reference: the trials of the plan whose world cannot be built, by the world itself.
    let cfg = Config::from_toml_str(RISKY).unwrap();
    let tc = TrafficConfig {
        scenario: cfg.scenario,
        world: cfg.world,
        reward: cfg.reward,
    };
    let expected: BTreeSet<u64> = plan_trials(&cfg.experiment)
        .iter()
        .filter(|s| World::new(&tc, s.c_true, s.seed).is_err())
        .map(|s| s.trial_id)
        .collect();
    assert!(!expected.is_empty() && expected.len() < 30, "{expected:?}");

    let r = run(&["experiment", "--config", c, "--out", o, "--no-plots"]);
    let stderr = String::from_utf8_lossy(&r.stderr).into_owned();
    let stdout = String::from_utf8_lossy(&r.stdout).into_owned();
    assert_eq!(r.status.code(), Some(1), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        stderr.contains("warning: about 16.7 % of the trials will fail at their initial draw"),
        "{stderr}"
    );
    assert!(!stdout.contains("deterministic"), "{stdout}");
    let (rows, torn) = mergeplan::store::read_failed(&out.join("failed.csv")).unwrap();
    assert!(!torn);
    let failed: BTreeSet<u64> = rows.iter().map(|f| f.trial_id).collect();
    assert_eq!(failed, expected);
    assert!(rows.iter().all(|f| f.attempt == 1));
    assert!(
        rows.iter()
            .all(|f| f.error.contains("scenario.trailing.speed")),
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
    let r = run(&[
        "experiment",
        "--config",
        c,
        "--out",
        o,
        "--no-plots",
        "--resume",
    ]);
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
    fs::remove_dir_all(d).unwrap();
}

#[test]
fn a_trailing_speed_at_which_every_trial_fails_is_refused_before_any_trial() {
    let d = tmp("hopeless");
    let cfg_path = d.join("hopeless.toml");
    fs::write(&cfg_path, "[scenario.trailing]\nspeed = 34.0\n").unwrap();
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
    assert!(
        stderr.contains("scenario.trailing.speed = 34: every trial would fail"),
        "{stderr}"
    );
    assert!(
        !out.exists(),
        "nothing may be written for a refused configuration"
    );
    fs::remove_dir_all(d).unwrap();
}
