//! Studies from the command line, through the built binary: `--set` and `--strategies`
//! (with `fixed:C`) applied and recorded in `config.toml`, a finished study extended with
//! more trials, `compare` against a by-hand computation from the two `trials.csv`, and
//! `sweep` (one directory per point, its table equal to the points' own summaries).

use mergeplan::config::Config;
use mergeplan::experiment_config::splitmix64;
use mergeplan::record::{StrategyName, TrialRecord};
use mergeplan::store::read_trials;
use serde_json::Value;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_mergeplan");

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mergeplan-studies-{}-{name}", std::process::id()));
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

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok(o: &Output) -> String {
    assert_eq!(o.status.code(), Some(0), "{}{}", stdout(o), stderr(o));
    stdout(o)
}

/// Exit 2 with one `error:` line holding every needle.
fn usage_error(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` not in: {err}");
    }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn trials(dir: &Path) -> Vec<TrialRecord> {
    let (mut r, torn) = read_trials(&dir.join("trials.csv")).unwrap();
    assert!(!torn);
    r.sort_by_key(|r| (r.strategy, r.trial_id));
    r
}

fn summary(dir: &Path) -> Value {
    let text = fs::read_to_string(dir.join("summary.json")).unwrap();
    let mut v: Value = serde_json::from_str(&text).unwrap();
    // The one field that is wall-clock time, not a function of the trials.
    v.as_object_mut().unwrap().remove("wall_seconds");
    v
}

/// `config.toml` of a run directory as a configuration (the dry-run mark taken out).
fn recorded_config(dir: &Path) -> Config {
    let text = fs::read_to_string(dir.join("config.toml")).unwrap();
    let mut t: toml::Table = toml::from_str(&text).unwrap();
    t.remove("dry_run");
    Config::from_toml_str(&t.to_string()).unwrap()
}

fn strategy(name: &str) -> StrategyName {
    name.parse().unwrap()
}

#[test]
fn set_and_strategies_are_applied_and_recorded_in_config_toml() {
    let d = tmp("set");
    let out = d.join("study");
    let o = run(&[
        "experiment",
        "--dry-run",
        "--no-plots",
        "--out",
        s(&out),
        "--strategies",
        "learned,fixed:0.3",
        "--set",
        "planner.max_queries=300",
        "--set",
        "scenario.trailing.speed=26.5",
        "--set",
        "experiment.seed=7",
        "--set",
        "experiment.trials=9",
        "--set",
        "planner.max_queries=250",
        "--trials",
        "4",
    ]);
    ok(&o);
    let mut want = Config::default();
    want.planner.search.max_queries = Some(250); // the last setting of a key wins
    want.scenario.trailing.speed = 26.5;
    // T's desired speed follows a speed given without it.
    want.scenario.trailing.idm.v0 = 1.2 * 26.5;
    want.experiment.seed = 7;
    want.experiment.trials = 4; // --trials comes after the settings
    want.experiment.strategies = vec![StrategyName::Learned, strategy("fixed:0.3")];
    assert_eq!(recorded_config(&out), want);
    let rows = trials(&out);
    assert_eq!(rows.len(), 8);
    for r in &rows {
        assert!(want.experiment.strategies.contains(&r.strategy), "{r:?}");
        assert_eq!(r.seed, splitmix64(7, r.trial_id));
    }
    let sum = summary(&out);
    let names: Vec<&str> = sum["strategies"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["learned", "learned", "fixed:0.3", "fixed:0.3"]);

    // One trial of fixed:0.3 with settings: they reach the trial and its config.toml.
    let one = d.join("one");
    let o = run(&[
        "run",
        "--strategy",
        "fixed:0.3",
        "--c",
        "0",
        "--set",
        "planner.max_queries=20",
        "--set",
        "scenario.trailing.speed=26.5",
        "--out",
        s(&one),
    ]);
    let text = ok(&o);
    assert!(text.starts_with("strategy fixed:0.3, true c = 0"), "{text}");
    assert!(text.contains("20 tree queries per step"), "{text}");
    let mut want = Config::default();
    want.planner.search.max_queries = Some(20);
    want.scenario.trailing.speed = 26.5;
    want.scenario.trailing.idm.v0 = 1.2 * 26.5;
    assert_eq!(recorded_config(&one), want);
    // `config --set` prints the configuration the settings make.
    let o = run(&[
        "config",
        "--set",
        "planner.max_queries=20",
        "--set",
        "scenario.trailing.speed=26.5",
    ]);
    let text = ok(&o);
    let body: String = text.lines().skip(1).collect::<Vec<_>>().join("\n");
    assert_eq!(Config::from_toml_str(&body).unwrap(), want);
    // Bad strategies and settings are refused before anything is written.
    let bad = d.join("bad");
    for (args, needles) in [
        (
            vec!["--strategies", "learned,fixed:1.5"],
            vec!["fixed:1.5", "[0, 1]"],
        ),
        (
            vec!["--strategies", "fixed0,fixed:0"],
            vec!["`fixed0` is repeated"],
        ),
        (
            vec!["--set", "planner.max_queries"],
            vec!["expected section.key=value"],
        ),
        (
            vec!["--set", "planner.max_queries=0"],
            vec![
                "--set planner.max_queries=0",
                "planner.max_queries = 0 is out of range",
            ],
        ),
    ] {
        let mut all = vec!["experiment", "--dry-run", "--out", s(&bad)];
        all.extend(args);
        usage_error(&run(&all), &needles);
    }
    assert!(!bad.exists());
    fs::remove_dir_all(d).unwrap();
}

/// Two strategies of one study are set against each other trial by trial in summary.md and
/// summary.json: `learned` against each other strategy per true c, over the trials both ran,
/// the counts and differences as a count from trials.csv gives them.
#[test]
fn a_study_sets_each_strategy_against_learned_on_the_trials_both_ran() {
    let d = tmp("paired");
    let out = d.join("study");
    ok(&run(&[
        "experiment",
        "--dry-run",
        "--no-plots",
        "--trials",
        "40",
        "--strategies",
        "fixed1,learned,fixed:0.3",
        "--out",
        s(&out),
    ]));
    let rows = trials(&out);
    let json = summary(&out);
    let paired = json["paired"].as_array().unwrap();
    // fixed1 and fixed:0.3, each at c = 1 then c = 0; learned is the reference.
    let cells: Vec<(String, f64)> = paired
        .iter()
        .map(|p| {
            assert_eq!(p["a"], "learned");
            (
                p["b"].as_str().unwrap().to_string(),
                p["c_true"].as_f64().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        cells,
        [
            ("fixed1".to_string(), 1.0),
            ("fixed1".to_string(), 0.0),
            ("fixed:0.3".to_string(), 1.0),
            ("fixed:0.3".to_string(), 0.0)
        ]
    );
    for p in paired {
        let (b, c) = (
            strategy(p["b"].as_str().unwrap()),
            p["c_true"].as_f64().unwrap(),
        );
        let of = |st: StrategyName| -> Vec<&TrialRecord> {
            rows.iter()
                .filter(|r| r.strategy == st && r.c_true == c)
                .collect()
        };
        let (la, fb) = (of(StrategyName::Learned), of(b));
        assert_eq!(p["pairs"].as_u64(), Some(20));
        let hb = &p["hard_brakes"];
        let only = |x: &[&TrialRecord], y: &[&TrialRecord]| {
            x.iter()
                .filter(|r| {
                    r.hard_brake && !y.iter().any(|q| q.trial_id == r.trial_id && q.hard_brake)
                })
                .count() as u64
        };
        assert_eq!(hb["only_a"].as_u64(), Some(only(&la, &fb)), "{p}");
        assert_eq!(hb["only_b"].as_u64(), Some(only(&fb, &la)), "{p}");
        let rate = |x: &[&TrialRecord]| x.iter().filter(|r| r.hard_brake).count() as f64 / 20.0;
        let diff = rate(&fb) - rate(&la);
        assert!(
            (hb["difference"].as_f64().unwrap() - diff).abs() < 1e-12,
            "{p}"
        );
        let [lo, hi] = [
            hb["ci95"][0].as_f64().unwrap(),
            hb["ci95"][1].as_f64().unwrap(),
        ];
        assert!(lo <= diff && diff <= hi, "{p}");
    }
    // The stand-in's fixed1 brakes in about 65 % of the trials at c = 0, learned never:
    // an interval clear of 0.
    let f1_c0 = &paired[1]["hard_brakes"];
    assert!(f1_c0["ci95"][0].as_f64().unwrap() > 0.0, "{f1_c0}");
    let md = fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(
        md.contains("## Each strategy against learned, trial by trial"),
        "{md}"
    );
    let section: Vec<&str> = md
        .split("## Each strategy against learned, trial by trial")
        .nth(1)
        .unwrap()
        .split("\n## ")
        .next()
        .unwrap()
        .lines()
        .filter(|l| l.starts_with("| fixed"))
        .collect();
    assert_eq!(section.len(), 4, "{md}");
    let points = 100.0 * f1_c0["difference"].as_f64().unwrap();
    assert!(
        section[1].starts_with(&format!("| fixed1 | 0.0 | 20 | {points:+.1} [")),
        "{md}"
    );
    fs::remove_dir_all(d).unwrap();
}

#[test]
fn a_finished_study_is_extended_with_more_trials_not_refused() {
    let d = tmp("extend");
    let (small, big) = (d.join("small"), d.join("big"));
    let base = [
        "experiment",
        "--dry-run",
        "--no-plots",
        "--strategies",
        "learned,fixed1,sidm",
    ];
    let with = |out: &Path, more: &[&str]| {
        let mut a: Vec<&str> = base.to_vec();
        a.extend(["--out", s(out)]);
        a.extend(more);
        run(&a)
    };
    ok(&with(&small, &["--trials", "40"]));
    let text = ok(&with(&small, &["--trials", "60", "--resume"]));
    assert!(
        text.contains("from 40 to 60 trials per strategy (trials 40..59 are new)"),
        "{text}"
    );
    assert!(
        text.contains("180 trials in this shard: 120 already done, 60 run now"),
        "{text}"
    );
    // The same trials and report as a study of 60 from the start.
    ok(&with(&big, &["--trials", "60"]));
    assert_eq!(trials(&small), trials(&big));
    assert_eq!(summary(&small), summary(&big));
    assert_eq!(recorded_config(&small), recorded_config(&big));
    // Finishing it again runs nothing; cutting it is refused and names the way out.
    let text = ok(&with(&small, &["--trials", "60", "--resume"]));
    assert!(text.contains("180 already done, 0 run now"), "{text}");
    usage_error(
        &with(&small, &["--trials", "30", "--resume"]),
        &[
            "experiment.trials (30 here, 60 in the directory",
            "--trials 60 or more",
        ],
    );
    // Without --resume an existing study is still never touched.
    usage_error(
        &with(&small, &["--trials", "80"]),
        &["already exists", "--resume"],
    );
    assert_eq!(trials(&small).len(), 180);
    fs::remove_dir_all(d).unwrap();
}

/// Mean of `d` and the half width of its 95 % t interval, by hand.
fn mean_and_half_width(d: &[f64], t975: f64) -> (f64, f64) {
    let n = d.len() as f64;
    let mean = d.iter().sum::<f64>() / n;
    let var = d.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
    (mean, t975 * (var / n).sqrt())
}

#[test]
fn compare_matches_a_computation_by_hand_from_the_two_trial_files() {
    let d = tmp("compare");
    let (a, b, other) = (d.join("a"), d.join("b"), d.join("other"));
    // Real trials, small: 6 per strategy (3 per true c), two planner budgets.
    let study = |out: &Path, queries: &str, seed: &str| {
        let q = format!("planner.max_queries={queries}");
        ok(&run(&[
            "experiment",
            "--no-plots",
            "--trials",
            "6",
            "--seed",
            seed,
            "--strategies",
            "fixed0,fixed1,sidm",
            "--set",
            q.as_str(),
            "--out",
            s(out),
        ]));
    };
    study(&a, "20", "5");
    study(&b, "60", "5");
    study(&other, "20", "6");
    let o = run(&["compare", s(&a), s(&b), "--json"]);
    let json: Value = serde_json::from_str(&ok(&o)).unwrap();
    assert_eq!(
        json["config_differences"],
        serde_json::json!(["planner.max_queries"])
    );
    let groups = json["comparison"]["groups"].as_array().unwrap();
    assert_eq!(groups.len(), 6);
    let (ra, rb) = (trials(&a), trials(&b));
    // Student-t 97.5 % point for 2 degrees of freedom (3 pairs), in closed form: with 2
    // degrees of freedom the quantile of p is (2p - 1) sqrt(2 / (4 p (1 - p))).
    let t2 = 0.95 * (2.0f64 / (4.0 * 0.975 * 0.025)).sqrt();
    let mut some_difference = false;
    for g in groups {
        let st = strategy(g["strategy"].as_str().unwrap());
        let c = g["c_true"].as_f64().unwrap();
        let cell = |rs: &[TrialRecord]| -> Vec<TrialRecord> {
            rs.iter()
                .filter(|r| r.strategy == st && r.c_true == c)
                .cloned()
                .collect()
        };
        let (ca, cb) = (cell(&ra), cell(&rb));
        assert_eq!((ca.len(), cb.len()), (3, 3));
        type Event = fn(&TrialRecord) -> bool;
        let events: [(&str, Event); 2] = [
            ("close_approaches", |r| r.close_approach),
            ("hard_brakes", |r| r.hard_brake),
        ];
        for (name, event) in events {
            let count = |rs: &[TrialRecord]| rs.iter().filter(|r| event(r)).count() as u64;
            let d = &g[name];
            assert_eq!(d["a"].as_u64(), Some(count(&ca)), "{name}");
            assert_eq!(d["b"].as_u64(), Some(count(&cb)), "{name}");
            let diff = (count(&cb) as f64 - count(&ca) as f64) / 3.0;
            assert!((d["difference"].as_f64().unwrap() - diff).abs() < 1e-12);
            let ci = &d["ci95"];
            let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
            assert!(lo <= diff && diff <= hi && -1.0 <= lo && hi <= 1.0, "{g}");
        }
        assert_eq!(g["paired_trials"].as_u64(), Some(3));
        assert_eq!(g["same_trials"].as_bool(), Some(true));
        // The paired return difference, trial by trial (both sides sorted by trial).
        let dret: Vec<f64> = ca
            .iter()
            .zip(&cb)
            .map(|(x, y)| {
                assert_eq!((x.trial_id, x.seed), (y.trial_id, y.seed));
                y.discounted_return - x.discounted_return
            })
            .collect();
        let (mean, half) = mean_and_half_width(&dret, t2);
        let p = &g["discounted_return"];
        assert_eq!(p["pairs"].as_u64(), Some(3));
        assert!(
            (p["mean_difference"].as_f64().unwrap() - mean).abs() < 1e-9,
            "{g}"
        );
        if st == StrategyName::Sidm {
            // No planner: the budget changes nothing, trial for trial.
            assert_eq!(mean, 0.0);
            assert_eq!(p["ci95"], serde_json::json!([0.0, 0.0]));
        } else {
            some_difference |= mean != 0.0;
            let got = &p["ci95"];
            assert!(
                (got[0].as_f64().unwrap() - (mean - half)).abs() < 1e-9,
                "{g}"
            );
            assert!(
                (got[1].as_f64().unwrap() - (mean + half)).abs() < 1e-9,
                "{g}"
            );
        }
        // Time to merge over the pairs where both merged.
        let both: Vec<f64> = ca
            .iter()
            .zip(&cb)
            .filter_map(|(x, y)| Some(y.time_to_merge? - x.time_to_merge?))
            .collect();
        match &g["time_to_merge"] {
            Value::Null => assert!(both.is_empty()),
            p => {
                assert_eq!(p["pairs"].as_u64(), Some(both.len() as u64));
                let m = both.iter().sum::<f64>() / both.len() as f64;
                assert!((p["mean_difference"].as_f64().unwrap() - m).abs() < 1e-9);
            }
        }
    }
    assert!(
        some_difference,
        "a planner budget 3x larger changed no return at all"
    );
    // The Markdown names the directories and where their configurations differ.
    let md = ok(&run(&["compare", s(&a), s(&b)]));
    assert!(
        md.contains("- Configurations differ at: planner.max_queries"),
        "{md}"
    );
    assert!(md.contains(&format!("- A: `{}`", s(&a))), "{md}");
    assert_eq!(
        md.lines().filter(|l| l.starts_with("| fixed")).count(),
        4,
        "{md}"
    );
    // A larger study of the same seed holds A's trials and more: rates and differences are
    // taken over the trials both ran, paired, not over 3 against 12.
    let big = d.join("big");
    ok(&run(&[
        "experiment",
        "--no-plots",
        "--trials",
        "24",
        "--seed",
        "5",
        "--strategies",
        "fixed0,fixed1,sidm",
        "--set",
        "planner.max_queries=60",
        "--out",
        s(&big),
    ]));
    let json: Value =
        serde_json::from_str(&ok(&run(&["compare", s(&a), s(&big), "--json"]))).unwrap();
    let rbig = trials(&big);
    for g in json["comparison"]["groups"].as_array().unwrap() {
        let st = strategy(g["strategy"].as_str().unwrap());
        let c = g["c_true"].as_f64().unwrap();
        assert_eq!(g["trials_a"].as_u64(), Some(3));
        assert_eq!(g["trials_b"].as_u64(), Some(12));
        assert_eq!(g["paired_trials"].as_u64(), Some(3));
        let ids: Vec<u64> = ra
            .iter()
            .filter(|r| r.strategy == st && r.c_true == c)
            .map(|r| r.trial_id)
            .collect();
        let of_b: Vec<&TrialRecord> = rbig
            .iter()
            .filter(|r| r.strategy == st && r.c_true == c && ids.contains(&r.trial_id))
            .collect();
        let p = &g["paired_hard_brakes"];
        assert_eq!(p["pairs"].as_u64(), Some(3), "{g}");
        let kb = of_b.iter().filter(|r| r.hard_brake).count() as u64;
        assert_eq!(p["b"].as_u64(), Some(kb), "{g}");
        let ka = ra
            .iter()
            .filter(|r| r.strategy == st && r.c_true == c && r.hard_brake)
            .count() as u64;
        assert_eq!(p["a"].as_u64(), Some(ka), "{g}");
        let diff = (kb as f64 - ka as f64) / 3.0;
        assert!(
            (p["difference"].as_f64().unwrap() - diff).abs() < 1e-12,
            "{g}"
        );
    }
    let md = ok(&run(&["compare", s(&a), s(&big)]));
    assert!(md.contains("| 3, 12 (3) |"), "{md}");
    assert!(
        md.contains("not the same trials: 3 of A's 3 and B's 12 are paired"),
        "{md}"
    );
    // Other seeds: no trial in common, so rates only, and it says so.
    let md = ok(&run(&["compare", s(&a), s(&other)]));
    assert!(md.contains("experiment.seed"), "{md}");
    assert!(md.contains("share no trial"), "{md}");
    assert!(md.contains("indep."), "{md}");
    usage_error(
        &run(&["compare", s(&a), s(&d.join("nothing"))]),
        &["is not an experiment directory"],
    );
    fs::remove_dir_all(d).unwrap();
}

#[test]
fn a_sweep_runs_each_point_in_its_own_directory_and_tables_their_summaries() {
    let d = tmp("sweep");
    let out = d.join("sweep");
    let o = run(&[
        "sweep",
        "--dry-run",
        "--set",
        "planner.max_queries=100,300,1000",
        "--set",
        "experiment.trials=6",
        "--strategies",
        "learned,fixed:0.3",
        "--out",
        s(&out),
    ]);
    let text = ok(&o);
    assert!(
        text.contains("point 3 of 3: planner.max_queries=1000"),
        "{text}"
    );
    let csv_text = fs::read_to_string(out.join("sweep.csv")).unwrap();
    let mut rdr = csv::Reader::from_reader(csv_text.as_bytes());
    let header = rdr.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let rows: Vec<csv::StringRecord> = rdr.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), 3 * 2 * 2);
    for q in [100, 300, 1000] {
        let point = out.join(format!("planner.max_queries={q}"));
        let cfg = recorded_config(&point);
        assert_eq!(cfg.planner.search.max_queries, Some(q));
        assert_eq!(cfg.experiment.trials, 6);
        let groups = summary(&point)["strategies"].as_array().unwrap().clone();
        assert_eq!(groups.len(), 4);
        for g in groups {
            let row = rows
                .iter()
                .find(|r| {
                    r[col("planner.max_queries")] == *q.to_string()
                        && r[col("strategy")] == *g["name"].as_str().unwrap()
                        && r[col("c_true")].parse::<f64>().unwrap() == g["c_true"].as_f64().unwrap()
                })
                .expect("a row per point, strategy and c");
            assert_eq!(row[col("trials")], g["trials"].to_string());
            assert_eq!(row[col("hard_brakes")], g["hard_brakes"].to_string());
            let ret: f64 = row[col("mean_return")].parse().unwrap();
            assert_eq!(ret, g["mean_return"].as_f64().unwrap());
        }
    }
    let md = fs::read_to_string(out.join("sweep.md")).unwrap();
    assert!(
        md.starts_with("# Sweep over planner.max_queries (dry run: synthetic"),
        "{md}"
    );
    for f in [
        "sweep.md",
        "sweep.json",
        "plots/sweep_hard_brake.png",
        "plots/sweep_return.svg",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    // Every point is checked before any runs; bad sweeps are usage errors.
    let bad = d.join("bad");
    for (sets, needles) in [
        (
            vec!["planner.max_queries=100,0"],
            vec!["planner.max_queries = 0 is out of range"],
        ),
        (vec!["planner.max_queries=100"], vec!["nothing to sweep"]),
        (
            vec![
                "planner.max_queries=1,2",
                "filter.particles=50,60",
                "world.dt=0.05,0.025",
            ],
            vec!["3 keys have several values"],
        ),
        (
            vec!["planner.max_queries=1,2", "planner.max_queries=3"],
            vec!["the key is given twice"],
        ),
    ] {
        let mut all = vec!["sweep", "--dry-run", "--out", s(&bad)];
        for set in &sets {
            all.extend(["--set", *set]);
        }
        usage_error(&run(&all), &needles);
    }
    assert!(!bad.exists());
    // An existing sweep is neither overwritten nor mixed without --resume.
    usage_error(
        &run(&[
            "sweep",
            "--dry-run",
            "--set",
            "planner.max_queries=100,300",
            "--out",
            s(&out),
        ]),
        &["already exists"],
    );
    fs::remove_dir_all(d).unwrap();
}

/// `--world` is applied before the configuration is validated: `--world sumo` with a
/// `[sumo]` setting is the SUMO world with it (the section is valid only there), and
/// `--world builtin` drops a file's `[sumo]` section instead of refusing it.
#[test]
fn the_world_flag_comes_before_validation() {
    let d = tmp("world-flag");
    let out = d.join("sumo");
    ok(&run(&[
        "experiment",
        "--dry-run",
        "--no-plots",
        "--trials",
        "2",
        "--world",
        "sumo",
        "--set",
        "sumo.lane_width=3.5",
        "--out",
        s(&out),
    ]));
    let cfg = recorded_config(&out);
    assert_eq!(cfg.world.kind, traffic::config::WorldKind::Sumo);
    assert_eq!(cfg.sumo.unwrap().lane_width, 3.5);
    let file = d.join("sumo.toml");
    fs::write(
        &file,
        "[world]\nkind = \"sumo\"\n[sumo]\nlane_width = 3.5\n",
    )
    .unwrap();
    let out = d.join("builtin");
    ok(&run(&[
        "experiment",
        "--dry-run",
        "--no-plots",
        "--trials",
        "2",
        "--config",
        s(&file),
        "--world",
        "builtin",
        "--out",
        s(&out),
    ]));
    let cfg = recorded_config(&out);
    assert_eq!(cfg.world.kind, traffic::config::WorldKind::Builtin);
    assert!(cfg.sumo.is_none());
    fs::remove_dir_all(d).unwrap();
}
