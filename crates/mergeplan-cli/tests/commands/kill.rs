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

/// Ctrl-C (SIGINT) mid-run: exit 130, one line per output directory with the trials it
/// keeps, the command that continues the study, and no lock file left; that command then
/// completes the set.
#[test]
fn interrupted_experiment_says_what_it_kept_and_how_to_go_on() {
    let d = tmp("interrupt");
    let cfg = d.join("longer.toml");
    // Long enough (400 trials) that the interrupt lands mid-run.
    fs::write(&cfg, CONFIG.replace("trials = 16", "trials = 80")).unwrap();
    let out = d.join("out");
    let trials = out.join("trials.csv");
    let count_rows = || {
        fs::read(&trials).map_or(0, |b| {
            b.iter().filter(|&&c| c == b'\n').count().saturating_sub(1)
        })
    };
    let child = experiment(&cfg, &out, false)
        .arg("--force")
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    while count_rows() < 3 && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(1));
    }
    let sent = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(130), "{stderr}");
    let kept_after = count_rows();
    assert!(kept_after < 400, "the run finished before the interrupt");
    let line = stderr
        .lines()
        .find(|l| l.starts_with("interrupted: "))
        .unwrap_or_else(|| panic!("{stderr}"));
    let n: usize = line
        .split(" keeps ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{line}"));
    // Counted as the process ended: trials still in flight may have landed after the count.
    assert!(
        n >= 3 && n <= kept_after,
        "{n} said, {kept_after} in the file: {line}"
    );
    assert!(line.contains(&out.display().to_string()), "{line}");
    assert!(
        !out.join("mergeplan.lock").exists(),
        "the lock file was left"
    );
    let resume = stderr
        .lines()
        .find_map(|l| l.strip_prefix("continue with: "))
        .unwrap_or_else(|| panic!("{stderr}"));
    assert!(
        resume.ends_with("--resume") && !resume.contains("--force"),
        "{resume}"
    );
    // The command as printed (no word of it needs quoting here) completes the study.
    let words: Vec<&str> = resume.split(' ').collect();
    assert_eq!(words[0], BIN);
    let status = Command::new(words[0])
        .args(&words[1..])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    assert_eq!(rows(&trials).len(), 400);
    fs::remove_dir_all(d).unwrap();
}
