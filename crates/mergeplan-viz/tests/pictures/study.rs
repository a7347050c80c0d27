//! The experiment's plots drawn from a study's files ([`ExperimentPlots`]): failed trials
//! counted per panel, box and bar and left out of the estimate, combined shards drawing the
//! same images as one run, and a report rewritten from the files drawing them again byte
//! for byte.

use crate::svg::subscript_ts;
use mergeplan::experiment::{RunOptions, run_experiment, synthetic_trial};
use mergeplan::experiment_config::{ExperimentConfig, Shard, plan_trials};
use mergeplan::record::{StrategyName, TrialOutput, TrialSpec};
use mergeplan::report::{rewrite_report, write_report};
use mergeplan::shards::{CombineOptions, combine_shards};
use mergeplan_viz::plot::{EXPERIMENT_PLOTS, ExperimentPlots};
use std::fs;
use std::path::{Path, PathBuf};

/// Every file of the experiment's plots, SVG and PNG.
const PLOTS: [&str; 10] = [
    "estimation.svg",
    "estimation.png",
    "estimation_example.svg",
    "estimation_example.png",
    "hard_brakes.svg",
    "hard_brakes.png",
    "min_ttc.svg",
    "min_ttc.png",
    "time_to_merge.svg",
    "time_to_merge.png",
];

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mergeplan-viz-{}-{name}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    d
}

fn cfg() -> ExperimentConfig {
    ExperimentConfig {
        trials: 24,
        seed: 99,
        ..ExperimentConfig::default()
    }
}

fn opts(dir: &Path) -> RunOptions {
    let mut t = toml::Table::new();
    t.insert("experiment".into(), toml::Value::try_from(cfg()).unwrap());
    RunOptions {
        threads: Some(2),
        ..RunOptions::new(dir, t.to_string())
    }
}

fn plot(dir: &Path, name: &str) -> Vec<u8> {
    fs::read(dir.join("plots").join(name)).unwrap()
}

#[test]
fn failed_trials_are_counted_in_the_panels_and_under_the_boxes() {
    let dir = tmp("failed");
    let flaky = |s: &TrialSpec| -> Result<TrialOutput, String> {
        match s.trial_id {
            5 => Err(format!("diverged at seed {}", s.seed)),
            6 if s.strategy == StrategyName::Sidm => Err("boom".into()),
            _ => Ok(synthetic_trial(s).unwrap()),
        }
    };
    let r = run_experiment(&plan_trials(&cfg()), flaky, &opts(&dir)).unwrap();
    assert_eq!(r.failed.len(), 6);
    let (_, stems) = write_report(&dir, r.wall_seconds, Some(&ExperimentPlots)).unwrap();
    let names: Vec<String> = stems
        .iter()
        .map(|s| s.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, EXPERIMENT_PLOTS);
    // The estimate over every learned trial with a record: trial 5 (c = 1) failed.
    let svg = fs::read_to_string(dir.join("plots").join("estimation.svg")).unwrap();
    assert!(svg.contains("n = 11 trials") && svg.contains("n = 12 trials"));
    // The headline rates count the failed trials under their bars.
    let svg = fs::read_to_string(dir.join("plots").join("hard_brakes.svg")).unwrap();
    assert!(svg.contains("n = 11, 1 failed"), "no bar note");
    // Trial 5 has c = 1 (all five strategies failed), sidm's trial 6 has c = 0.
    let svg = fs::read_to_string(dir.join("plots").join("min_ttc.svg")).unwrap();
    assert!(svg.contains("5 failed trials left out"), "no panel note");
    assert!(svg.contains("1 failed trial left out"), "no panel note");
    assert!(svg.contains(", 1 failed"), "no box note");
    // Every plot writes the trailing driver's c with a subscript T, none a literal c_T.
    for name in PLOTS.iter().filter(|n| n.ends_with(".svg")) {
        let svg = fs::read_to_string(dir.join("plots").join(name)).unwrap();
        assert!(subscript_ts(&svg) >= 2, "{name}");
    }
    fs::remove_dir_all(dir).unwrap();
}

#[test]
fn combined_shards_and_a_rewritten_report_draw_the_plots_of_one_run() {
    let single = tmp("single");
    let specs = plan_trials(&cfg());
    let r = run_experiment(&specs, synthetic_trial, &opts(&single)).unwrap();
    write_report(&single, r.wall_seconds, Some(&ExperimentPlots)).unwrap();
    let mut shards = Vec::new();
    for k in 1..=3 {
        let d = tmp(&format!("shard{k}"));
        let mut o = opts(&d);
        o.shard = Shard { index: k, count: 3 };
        run_experiment(&specs, synthetic_trial, &o).unwrap();
        shards.push(d);
    }
    let out = tmp("merged");
    let m = combine_shards(&shards, &out, &CombineOptions::default(), &ExperimentPlots).unwrap();
    assert_eq!(m.plots.len(), EXPERIMENT_PLOTS.len());
    for name in PLOTS {
        assert!(plot(&single, name) == plot(&out, name), "{name} differs");
    }
    // Redrawn from the files after the plots are gone: the same bytes.
    let before: Vec<_> = PLOTS.iter().map(|n| plot(&single, n)).collect();
    fs::remove_dir_all(single.join("plots")).unwrap();
    rewrite_report(&single, Some(&ExperimentPlots)).unwrap();
    let after: Vec<_> = PLOTS.iter().map(|n| plot(&single, n)).collect();
    assert!(before == after, "a rewritten report draws other plots");
    for d in shards.into_iter().chain([single, out]) {
        fs::remove_dir_all(d).unwrap();
    }
}
