//! Experiments in the SUMO world (`[world] kind = "sumo"`) through the built binary and the
//! harness: every strategy runs, the results are the same at one and two threads, a killed
//! experiment resumes to the same results and leaves no SUMO behind, and a SUMO killed in
//! the middle of a trial fails that trial alone, which `--resume` runs again.
//!
//! SUMO is found through `SUMO_HOME` or `PATH`, else in the repository's `.venv-sumo`
//! (`scripts/install-sumo.sh`). Without it each test prints one line naming itself and how to
//! enable it, and passes; `SUMO_REQUIRED=1` (set by `.ci/run`) makes that a failure.

use mergeplan::config::Config;
use mergeplan::experiment::{Hooks, StudyOptions, run_study};
use mergeplan::record::{StrategyName, TrialOutput, TrialRecord, TrialSpec};
use mergeplan::trial::{TrialError, experiment_trial, run_in};
use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use sumo_world::{SumoWorld, SumoWorldSetup, with_thread_session};
use traffic::config::TrafficConfig;
use traffic::sim::{EgoCommand, Sim};

const BIN: &str = env!("CARGO_BIN_EXE_mergeplan");

/// `sumo` and `netconvert`, or `None` after printing which test is skipped and how to enable
/// it (a panic with `SUMO_REQUIRED=1`).
fn tools(test: &str) -> Option<(PathBuf, PathBuf)> {
    let venv_bin = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../.venv-sumo/sumo-home/bin");
    let find = |name: &str| -> Option<PathBuf> {
        let home = std::env::var_os("SUMO_HOME")
            .filter(|h| !h.is_empty())
            .map(|h| Path::new(&h).join("bin").join(name));
        let on_path = std::env::var_os("PATH").and_then(|p| {
            std::env::split_paths(&p)
                .map(|d| d.join(name))
                .find(|p| p.is_file())
        });
        home.filter(|p| p.is_file())
            .or(on_path)
            .or_else(|| Some(venv_bin.join(name)).filter(|p| p.is_file()))
    };
    match (find("sumo"), find("netconvert")) {
        (Some(s), Some(n)) => Some((s, n)),
        _ => {
            if std::env::var("SUMO_REQUIRED").is_ok_and(|v| v == "1") {
                panic!(
                    "{test}: SUMO_REQUIRED=1 but SUMO was not found (install: scripts/install-sumo.sh)"
                );
            }
            use std::io::Write;
            let _ = writeln!(
                std::io::stderr(),
                "skipped mergeplan sumo::{test}: SUMO not found (install: scripts/install-sumo.sh, \
                 then export SUMO_HOME=\"$(scripts/install-sumo.sh --print-home)\")"
            );
            None
        }
    }
}

macro_rules! require_sumo {
    ($name:expr) => {
        match tools($name) {
            Some(t) => t,
            None => return,
        }
    };
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mergeplan-sumo-{}-{name}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

/// A small SUMO experiment: 4 trials x 5 strategies, a 30-query planner, 100 particles, an
/// IDM and a Krauss driver type, T 1-2 s behind the ego.
fn config_text(tools: &(PathBuf, PathBuf), work: &Path) -> String {
    format!(
        "\
[scenario.trailing]
ttm_offset_min = 1.0
ttm_offset_max = 2.0
[world]
kind = \"sumo\"
[experiment]
trials = 4
seed = 21
[planner]
max_queries = 30
[filter]
particles = 100
[sumo]
binary = {:?}
netconvert = {:?}
work_dir = {:?}
[[sumo.drivers]]
name = \"idm\"
model = \"IDM\"
[[sumo.drivers]]
name = \"krauss\"
model = \"Krauss\"
sigma = [0.0, 0.5]
",
        tools.0, tools.1, work
    )
}

fn experiment(cfg: &Path, out: &Path, threads: u32, resume: bool) -> Command {
    let mut c = Command::new(BIN);
    c.args(["experiment", "--config"])
        .arg(cfg)
        .arg("--out")
        .arg(out)
        .args([
            "--threads",
            &threads.to_string(),
            "--no-plots",
            "--no-progress",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    if resume {
        c.arg("--resume");
    }
    c
}

type Key = (StrategyName, u64);

/// The rows of `trials.csv` by trial, with the wall-clock columns zeroed; panics on a row
/// that does not parse and on a trial that appears twice.
fn rows(path: &Path) -> BTreeMap<Key, TrialRecord> {
    let Ok(text) = fs::read_to_string(path) else {
        return BTreeMap::new();
    };
    assert!(text.is_empty() || text.ends_with('\n'), "torn last line");
    let mut out = BTreeMap::new();
    for row in csv::Reader::from_reader(text.as_bytes()).deserialize::<TrialRecord>() {
        let mut r = row.unwrap();
        r.plan_ms_median = 0.0;
        r.plan_ms_max = 0.0;
        assert!(
            out.insert((r.strategy, r.trial_id), r).is_none(),
            "a trial twice"
        );
    }
    out
}

/// SUMO processes whose command line names `needle` (the work directory of one test).
fn sumo_processes_with(needle: &str) -> Vec<u32> {
    let mut pids = Vec::new();
    for e in fs::read_dir("/proc").into_iter().flatten().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(cmd) = fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
        if cmd.contains("sumo") && cmd.contains(needle) {
            pids.push(pid);
        }
    }
    pids
}

/// The SUMO sessions' work directories under `work` (`session-PID-N`).
fn session_dirs(work: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(work)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("session-"))
        .collect();
    v.sort();
    v
}

#[test]
fn sumo_experiment_same_at_any_thread_count_and_after_kill_and_resume() {
    let t = require_sumo!("sumo_experiment_same_at_any_thread_count_and_after_kill_and_resume");
    let started = Instant::now();
    let d = tmp("exp");
    let work = d.join("sumo-work");
    let cfg = d.join("sumo.toml");
    fs::write(&cfg, config_text(&t, &work)).unwrap();

    let one = d.join("one");
    let t0 = Instant::now();
    let out = experiment(&cfg, &one, 1, false).output().unwrap();
    let one_thread = t0.elapsed();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let reference = rows(&one.join("trials.csv"));
    assert_eq!(reference.len(), 20);
    // Every strategy ran; each trial records its SUMO driver and whether it gave way.
    for s in StrategyName::ALL {
        assert_eq!(reference.keys().filter(|k| k.0 == s).count(), 4, "{s}");
    }
    for r in reference.values() {
        assert_eq!(r.driver_coop, Some(r.c_true));
        assert!(
            matches!(r.driver.as_deref(), Some("idm" | "krauss")),
            "{:?}",
            r.driver
        );
        assert!(r.gave_way.is_some() && r.speed_loss.is_some());
        assert!(!r.collision, "{r:?}");
    }
    let summary = fs::read_to_string(one.join("summary.md")).unwrap();
    assert!(summary.contains("learned"), "{summary}");
    // The run's SUMO sessions left no work directory behind (the network cache stays).
    assert_eq!(session_dirs(&work), Vec::<String>::new());
    assert!(work.is_dir());

    let two = d.join("two");
    let out = experiment(&cfg, &two, 2, false).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        rows(&two.join("trials.csv")),
        reference,
        "2 threads differ from 1"
    );

    // Killed once a few rows are in, then resumed.
    let killed = d.join("killed");
    let trials = killed.join("trials.csv");
    let count = || fs::read(&trials).map_or(0, |b| b.iter().filter(|&&c| c == b'\n').count());
    let mut child = experiment(&cfg, &killed, 2, false).spawn().unwrap();
    let deadline = Instant::now() + Duration::from_secs(120);
    while count() < 6 && child.try_wait().unwrap().is_none() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(
        child.try_wait().unwrap().is_none(),
        "finished before the kill"
    );
    child.kill().unwrap();
    child.wait().unwrap();
    let partial = rows(&trials);
    assert!(
        partial.len() >= 5 && partial.len() < 20,
        "{}",
        partial.len()
    );
    for (k, r) in &partial {
        assert_eq!(Some(r), reference.get(k), "{k:?}");
    }
    // The killed run's SUMO processes see their connection close and exit.
    let needle = work.to_string_lossy().into_owned();
    let wait_until = Instant::now() + Duration::from_secs(10);
    while !sumo_processes_with(&needle).is_empty() && Instant::now() < wait_until {
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_eq!(
        sumo_processes_with(&needle),
        Vec::<u32>::new(),
        "SUMO outlived its runner"
    );
    // A killed run cannot clean up: its sessions' directories stay until the next run.
    assert!(!session_dirs(&work).is_empty());
    let out = experiment(&cfg, &killed, 2, true).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(rows(&trials), reference, "resumed set differs");
    // ... which removes them (their process no longer runs) and its own.
    assert_eq!(session_dirs(&work), Vec::<String>::new());

    // Interrupted (Ctrl-C, SIGINT): it says so, exits 130 and removes its directories.
    let interrupted = d.join("interrupted");
    let trials = interrupted.join("trials.csv");
    let count = || fs::read(&trials).map_or(0, |b| b.iter().filter(|&&c| c == b'\n').count());
    let mut child = experiment(&cfg, &interrupted, 2, false).spawn().unwrap();
    let deadline = Instant::now() + Duration::from_secs(120);
    while count() < 4 && child.try_wait().unwrap().is_none() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(child.try_wait().unwrap().is_none(), "finished first");
    let ok = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok);
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted"), "{err}");
    assert_eq!(session_dirs(&work), Vec::<String>::new());
    eprintln!(
        "SUMO experiment: 20 trials in {:.1} s at one thread, {} rows at the kill, test {:.1} s",
        one_thread.as_secs_f64(),
        partial.len(),
        started.elapsed().as_secs_f64()
    );
    fs::remove_dir_all(&d).unwrap();
}

/// The trial `victim` has its SUMO killed after 5 planner steps; every other trial runs as
/// usual.
fn trial_with_a_killed_sumo(
    cfg: &Config,
    spec: &TrialSpec,
    victim: Key,
) -> Result<TrialOutput, TrialError> {
    if (spec.strategy, spec.trial_id) != victim {
        return experiment_trial(cfg, spec);
    }
    let tc = TrafficConfig {
        scenario: cfg.scenario,
        world: cfg.world,
        reward: cfg.reward,
    };
    let section = cfg.sumo.clone().unwrap();
    let setup = SumoWorldSetup::new(&tc, &section).unwrap();
    with_thread_session(setup.work_dir(), |session| {
        let mut w = SumoWorld::new(session, &setup, spec.c_true, spec.seed).unwrap();
        for _ in 0..5 {
            w.step_planner(EgoCommand::Jerk(0.0)).unwrap();
        }
        let pid = w.sumo_pid().unwrap();
        let ok = Command::new("kill")
            .args(["-KILL", &pid.to_string()])
            .status()
            .unwrap()
            .success();
        assert!(ok);
        run_in(cfg, spec, w, false).map(Into::into)
    })
    .unwrap()
}

#[test]
fn a_sumo_killed_mid_trial_fails_that_trial_alone_and_resume_reruns_it() {
    let t = require_sumo!("a_sumo_killed_mid_trial_fails_that_trial_alone_and_resume_reruns_it");
    let d = tmp("victim");
    let cfg = Config::from_toml_str(&config_text(&t, &d.join("sumo-work"))).unwrap();
    let victim = (StrategyName::Fixed0, 1);
    let reference_dir = d.join("reference");
    let opts = |dir: &Path, resume: bool| StudyOptions {
        threads: Some(2),
        plots: false,
        resume,
        ..StudyOptions::new(dir)
    };
    let reference = run_study(
        &opts(&reference_dir, false),
        &cfg.experiment,
        cfg.to_toml_string(),
        |s: &TrialSpec| experiment_trial(&cfg, s),
        &Hooks::SILENT,
    )
    .unwrap();
    assert!(reference.run.failed.is_empty());

    let dir = d.join("victim");
    let first = run_study(
        &opts(&dir, false),
        &cfg.experiment,
        cfg.to_toml_string(),
        |s: &TrialSpec| trial_with_a_killed_sumo(&cfg, s, victim),
        &Hooks::SILENT,
    )
    .unwrap();
    assert_eq!(first.run.completed, 19);
    assert_eq!(first.run.failed.len(), 1);
    let f = &first.run.failed[0];
    assert_eq!((f.spec.strategy, f.spec.trial_id), victim);
    // The reason says what died, what the world was doing, when, and which request found
    // it out: after 5 planner steps (20 SUMO steps of 0.05 s), at the 21st step's command.
    assert!(
        f.error.contains("SUMO exited (signal: 9")
            && f.error
                .contains("commanding the ego at t = 1.00 s (step 21): SUMO exited")
            && f.error
                .contains("set vehicle variable 0x40 (speed) of \"ego\""),
        "the reason names what failed, when: {}",
        f.error
    );
    // failed.csv holds that reason.
    let (stored, _) = mergeplan::store::read_failed(&dir.join("failed.csv")).unwrap();
    assert_eq!(stored.len(), 1);
    assert_eq!(stored[0].error, f.error);
    // The failed trial is counted apart (failed.csv), not as missing.
    assert_eq!(
        (first.summary.trials_failed, first.summary.trials_missing),
        (1, 0)
    );
    assert!(dir.join("failed.csv").exists());

    let again = run_study(
        &opts(&dir, true),
        &cfg.experiment,
        cfg.to_toml_string(),
        |s: &TrialSpec| experiment_trial(&cfg, s),
        &Hooks::SILENT,
    )
    .unwrap();
    assert_eq!((again.run.already_done, again.run.completed), (19, 1));
    assert!(again.run.failed.is_empty());
    assert_eq!(
        rows(&dir.join("trials.csv")),
        rows(&reference_dir.join("trials.csv"))
    );
    eprintln!("killed SUMO mid-trial: {}", f.error);
    fs::remove_dir_all(&d).unwrap();
}

#[test]
fn without_sumo_a_sumo_run_stops_with_one_line_on_how_to_install_it() {
    // Needs no SUMO: the configured binaries do not exist.
    let d = tmp("missing");
    let cfg = d.join("missing.toml");
    let text = format!(
        "[world]\nkind = \"sumo\"\n[sumo]\nbinary = {:?}\nnetconvert = {:?}\nwork_dir = {:?}\n",
        d.join("no-sumo"),
        d.join("no-netconvert"),
        d.join("work")
    );
    fs::write(&cfg, text).unwrap();
    let out = Command::new(BIN)
        .args(["run", "--strategy", "fixed0", "--c", "0", "--config"])
        .arg(&cfg)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("netconvert") && err.contains("scripts/install-sumo.sh"),
        "{err}"
    );
    let out = Command::new(BIN)
        .args(["experiment", "--no-plots", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(d.join("out"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(!d.join("out").join("trials.csv").exists());
    fs::remove_dir_all(&d).unwrap();
}

#[test]
fn the_committed_sumo_experiment_configurations_parse() {
    // Needs no SUMO: the SUMO runs of docs/results/sumo-world.md use these files.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    for (name, model) in [
        ("experiment-idm.toml", "IDM"),
        ("experiment-krauss.toml", "Krauss"),
    ] {
        let text = fs::read_to_string(root.join("sumo").join(name)).unwrap();
        let cfg = Config::from_toml_str(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(cfg.world.kind, traffic::config::WorldKind::Sumo, "{name}");
        assert_eq!(cfg.experiment.trials, 400, "{name}");
        let drivers = &cfg.sumo.as_ref().unwrap().drivers;
        assert_eq!(drivers.len(), 1);
        assert_eq!(drivers[0].model, model);
    }
    let text = fs::read_to_string(root.join("sumo/builtin-same-scenario.toml")).unwrap();
    let cfg = Config::from_toml_str(&text).unwrap();
    assert_eq!(cfg.world.kind, traffic::config::WorldKind::Builtin);
    assert_eq!(cfg.scenario.trailing.ttm_offset_min, 1.0);
}

/// `mergeplan run` of the SUMO quick start (crates/sumo-world/README.md) with `args` added,
/// SUMO found through `SUMO_HOME` and its networks and sessions in `tmpdir`: the run's exit
/// status must be success; returns the summary it printed.
fn quick_start(t: &(PathBuf, PathBuf), tmpdir: &Path, out: &Path, args: &[&str]) -> String {
    let home = t.0.parent().and_then(Path::parent).unwrap();
    let o = Command::new(BIN)
        .args(["run", "--strategy", "learned", "--world", "sumo"])
        .args(args)
        .arg("--out")
        .arg(out)
        .env("SUMO_HOME", home)
        .env("TMPDIR", tmpdir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "{args:?}: {stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    stdout
}

/// The SUMO quick start gives a sensible trial: `run --strategy learned --c C --seed S
/// --world sumo` (the default scenario) and the same with `--config
/// sumo/experiment-idm.toml`, seeds 1-5 and c = 0 and 1, each merge by a lane change
/// without a collision, without standing at the lane's end, and say so. Before the
/// acceleration lane's end was a wall, seed 3 of the default scenario ended in a collision
/// with the lead car at 12.7 s at both c: the ego, beside L at the lane's end, was moved
/// across into it.
#[test]
fn the_quick_start_trials_merge_without_a_collision() {
    let t = require_sumo!("the_quick_start_trials_merge_without_a_collision");
    let d = tmp("quick-start");
    let idm = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../sumo/experiment-idm.toml");
    let idm = idm.to_str().unwrap();
    for config in [None, Some(idm)] {
        for c in ["0", "1"] {
            for seed in 1..=5 {
                let seed = seed.to_string();
                let mut args = vec!["--c", c, "--seed", &seed];
                args.extend(config.map(|p| ["--config", p]).into_iter().flatten());
                let out = d.join(format!("run-{}-{c}-{seed}", config.is_some()));
                let summary = quick_start(&t, &d, &out, &args);
                let r = mergeplan_viz::trial_replay::read_trial_file(&out)
                    .unwrap()
                    .record;
                eprintln!(
                    "{args:?}: lane change {:?}, close approach {:?}, hard brake {:?}, min TTC \
                     {:.2}, collision {:?}",
                    r.lane_change_time,
                    r.close_approach_time,
                    r.hard_brake_time,
                    r.min_ttc,
                    r.collision_with
                );
                assert!(!r.collision, "{args:?}: {summary}");
                assert!(summary.contains("\ncollision:       no\n"), "{summary}");
                assert!(r.lane_change_time.is_some(), "{args:?}: {summary}");
                assert!(!r.failed_merge, "{args:?}: {summary}");
            }
        }
    }
    fs::remove_dir_all(&d).unwrap();
}

/// The replay of a SUMO trial draws the road SUMO drove: in the quick start's `replay.gif`
/// (learned, c = 1, seed 3), every frame in which the ego drives the acceleration lane has
/// road under the lane's centre line as the network SUMO ran has it (`main_acc_0`), clear of
/// the marks drawn over it, and road just beside the ego; past the lane's end there is none.
/// Before, the replay drew the built-in road, whose merge lane converges onto the main lane:
/// the ego drove beside it, on the verge, for the 5.5 s it spent on the acceleration lane.
#[test]
fn the_replay_of_a_sumo_trial_draws_its_acceleration_lane() {
    use mergeplan_viz::render::{Geometry, OFF_ROAD_COLOR, ROAD_COLOR, ReplayOptions, Rgb};
    let t = require_sumo!("the_replay_of_a_sumo_trial_draws_its_acceleration_lane");
    let d = tmp("replay-road");
    let out = d.join("run");
    quick_start(&t, &d, &out, &["--c", "1", "--seed", "3"]);
    let cfg = Config::from_toml_str(&fs::read_to_string(out.join("config.toml")).unwrap()).unwrap();
    let rows = mergeplan::trace::read_trace(&out.join("trace.csv")).unwrap();
    let file = mergeplan_viz::trial_replay::read_trial_file(&out).unwrap();
    let anim = mergeplan_viz::trial_replay::scene(&cfg, &file.spec, &file.record, &rows);
    let geo = Geometry::of(&anim, &ReplayOptions::default());
    // The acceleration lane of the network the trial ran on.
    let nets: Vec<PathBuf> = fs::read_dir(d.join("mergeplan-sumo"))
        .unwrap()
        .flatten()
        .map(|e| e.path().join("onramp.net.xml"))
        .filter(|p| p.is_file())
        .collect();
    assert_eq!(nets.len(), 1, "{nets:?}");
    let net = fs::read_to_string(&nets[0]).unwrap();
    let lane = &net[net.find("<lane id=\"main_acc_0\"").unwrap()..];
    let shape = lane.split("shape=\"").nth(1).unwrap();
    let shape: Vec<(f64, f64)> = shape[..shape.find('"').unwrap()]
        .split_whitespace()
        .map(|p| {
            let (x, y) = p.split_once(',').unwrap();
            (x.parse().unwrap(), y.parse().unwrap())
        })
        .collect();
    let ((x0, y), (x1, _)) = (shape[0], *shape.last().unwrap());
    let bytes = fs::read(out.join("replay.gif")).unwrap();
    let mut o = gif::DecodeOptions::new();
    o.set_color_output(gif::ColorOutput::RGBA);
    let mut dec = o.read_info(&bytes[..]).unwrap();
    let w = dec.width() as usize;
    let (mut on_lane, mut checked, mut past_end) = (0, 0, 0);
    let mut k = 0;
    while let Some(f) = dec.read_next_frame().unwrap() {
        let frame = &anim.frames[k];
        let r = &rows[k];
        k += 1;
        let cam = Geometry::camera_x(frame);
        let colour = |x: f64, y: f64| -> Option<Rgb> {
            let (px, py) = geo.image_pixel(cam, x, y);
            let inside = px >= 1.0 && px < w as f64 - 1.0;
            inside.then(|| {
                let i = 4 * (py as usize * w + px as usize);
                Rgb(f.buffer[i], f.buffer[i + 1], f.buffer[i + 2])
            })
        };
        // The line from the ego to its nearest car and its label, the planner's command
        // under the ego with its value (up to 15 m long) and the landmarks are drawn over
        // the road.
        let near_x = [(r.trailing_x, r.trailing_y), (r.lead_x, r.lead_y)]
            .into_iter()
            .min_by(|a, b| {
                let d = |p: &(f64, f64)| (p.0 - r.ego_x).hypot(p.1 - r.ego_y);
                d(a).total_cmp(&d(b))
            })
            .unwrap()
            .0;
        let clear = |x: f64| {
            (x < r.ego_x.min(near_x) - 16.0 || x > r.ego_x.max(near_x) + 16.0)
                && x.abs() > 1.5
                && (x - x1).abs() > 1.5
        };
        if r.obs_ego_beside && r.ego_s > 0.0 {
            on_lane += 1;
            let beside = colour(r.ego_x, r.ego_y - 1.3);
            assert_eq!(beside, Some(ROAD_COLOR), "t = {}: beside the ego", r.time);
            let mut x = x0;
            while x <= x1 {
                if clear(x)
                    && let Some(c) = colour(x, y)
                {
                    assert_eq!(c, ROAD_COLOR, "t = {}: ({x}, {y})", r.time);
                    checked += 1;
                }
                x += 1.0;
            }
        }
        let past = x1 + 10.0;
        if clear(past)
            && let Some(c) = colour(past, y)
        {
            assert_eq!(c, OFF_ROAD_COLOR, "t = {}: ({past}, {y})", r.time);
            past_end += 1;
        }
    }
    assert_eq!(k, rows.len());
    eprintln!(
        "{on_lane} frames on the acceleration lane, {checked} road pixels on it, {past_end} \
         frames past its end"
    );
    assert!(on_lane >= 10 && checked >= 20 * on_lane && past_end >= 5);
    fs::remove_dir_all(&d).unwrap();
}
