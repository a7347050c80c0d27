//! Kill test: an experiment process is killed (SIGKILL) at several random moments; after
//! each kill every row of `trials.csv` must parse and no trial may appear twice; `--resume`
//! then completes the set, and the completed results equal those of an uninterrupted run
//! (up to the wall-clock planning times).
//!
//! The moments come from a fixed seed and are tied to the run's progress rather than to the
//! clock, so that the kills land mid-run on a fast or a loaded machine alike: the first
//! kill at a random 1-10 ms after start (inside start-up), each later one once a random
//! 1-6 more rows are in `trials.csv`, plus a random 0-15 ms (inside a trial, or during a
//! write).

use mergeplan::record::{StrategyName, TrialRecord};
use rand::{RngExt, SeedableRng};
use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_mergeplan");

/// Small and fast: 16 trials x 5 strategies, a 30-query planner, 100 particles.
const CONFIG: &str = "\
[experiment]
trials = 16
seed = 11
[planner]
max_queries = 30
[filter]
particles = 100
";

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "mergeplan-robust-kill-{}-{name}",
        std::process::id()
    ));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

fn experiment(cfg: &Path, out: &Path, resume: bool) -> Command {
    let mut c = Command::new(BIN);
    c.args(["experiment", "--config"])
        .arg(cfg)
        .arg("--out")
        .arg(out)
        .args(["--threads", "2", "--no-plots", "--no-progress"])
        .stdout(Stdio::null())
        .stderr(Stdio::null());
    if resume {
        c.arg("--resume");
    }
    c
}

type Key = (StrategyName, u64);

/// Every row of `trials.csv` (absent file: none); panics on a row that does not parse, on
/// a torn last line (the harness writes whole lines with one write call) and on a trial
/// that appears twice.
fn rows(path: &Path) -> BTreeMap<Key, TrialRecord> {
    let Ok(text) = fs::read_to_string(path) else {
        return BTreeMap::new();
    };
    assert!(
        text.is_empty() || text.ends_with('\n'),
        "torn last line in {}",
        path.display()
    );
    let mut out = BTreeMap::new();
    let mut r = csv::Reader::from_reader(text.as_bytes());
    for (i, row) in r.deserialize::<TrialRecord>().enumerate() {
        let mut rec = row.unwrap_or_else(|e| panic!("row {} does not parse: {e}", i + 1));
        // Wall-clock fields: the only ones allowed to differ between runs.
        rec.plan_ms_median = 0.0;
        rec.plan_ms_max = 0.0;
        let key = (rec.strategy, rec.trial_id);
        assert!(out.insert(key, rec).is_none(), "{key:?} twice");
    }
    out
}

#[test]
fn killed_experiment_leaves_readable_rows_and_resume_completes_it() {
    let started = Instant::now();
    let d = tmp("main");
    let cfg = d.join("small.toml");
    fs::write(&cfg, CONFIG).unwrap();

    // The reference: one uninterrupted run.
    let reference_dir = d.join("reference");
    let t0 = Instant::now();
    let status = experiment(&cfg, &reference_dir, false).status().unwrap();
    let run_time = t0.elapsed();
    assert!(status.success());
    let reference = rows(&reference_dir.join("trials.csv"));
    assert_eq!(reference.len(), 80);

    // Kills at random moments.
    let out = d.join("killed");
    let trials = out.join("trials.csv");
    let count_lines = || fs::read(&trials).map_or(0, |b| b.iter().filter(|&&c| c == b'\n').count());
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(20261213);
    let mut kills = 0;
    let mut progress = Vec::new();
    for round in 0..20 {
        if kills >= 6 {
            break;
        }
        let lines_before = count_lines();
        let mut child = experiment(&cfg, &out, round > 0).spawn().unwrap();
        if round == 0 {
            std::thread::sleep(Duration::from_micros(rng.random_range(1_000..10_000)));
        } else {
            // Header line included once the file exists.
            let target = lines_before.max(1) + rng.random_range(1..=6usize);
            let deadline = Instant::now() + Duration::from_secs(30);
            while count_lines() < target
                && child.try_wait().unwrap().is_none()
                && Instant::now() < deadline
            {
                std::thread::sleep(Duration::from_micros(500));
            }
            std::thread::sleep(Duration::from_micros(rng.random_range(0..15_000)));
        }
        match child.try_wait().unwrap() {
            Some(status) => {
                // Finished before the kill: only near the end of the set.
                assert!(status.success());
                break;
            }
            None => {
                child.kill().unwrap();
                child.wait().unwrap();
                kills += 1;
            }
        }
        let now = rows(&trials);
        // Whatever was written is a subset of the reference, identical row by row.
        for (k, rec) in &now {
            assert_eq!(
                Some(rec),
                reference.get(k),
                "{k:?} differs from the reference"
            );
        }
        progress.push(now.len());
    }
    assert!(
        kills >= 4,
        "only {kills} kills landed (progress {progress:?})"
    );

    // Resume to completion.
    let status = experiment(&cfg, &out, true).status().unwrap();
    assert!(status.success());
    let done = rows(&trials);
    assert_eq!(
        done, reference,
        "resumed set differs from the uninterrupted run"
    );
    // The estimation traces too: rows of trials that were in flight at a kill were dropped
    // on resume and written again, once.
    let sorted_lines = |dir: &Path| {
        let text = fs::read_to_string(dir.join("estimates.csv")).unwrap();
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        lines.sort();
        lines
    };
    let est = sorted_lines(&out);
    assert!(est.len() > 80, "{} estimate rows", est.len());
    assert_eq!(est, sorted_lines(&reference_dir));
    // The summary was written (atomically) and names the full set.
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["trials_missing"], 0, "{summary}");
    eprintln!(
        "kill test: {kills} kills, rows after each {progress:?}, one run {:.2} s, test {:.1} s",
        run_time.as_secs_f64(),
        started.elapsed().as_secs_f64()
    );
    fs::remove_dir_all(d).unwrap();
}
