//! Bad command lines and files, through the built `mergeplan` binary: each gets a short
//! error on stderr (one `error:` line, no panic message, no backtrace) and the documented
//! exit code: 2 for usage and configuration errors, 1 for runtime failures (ROBUSTNESS.md).
//! Also: a `trials.csv` with a torn last line is repaired by `--resume`.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_mergeplan");

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "mergeplan-robust-cli-{}-{name}",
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

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Exit code `code`, exactly one `error:` line, which contains every one of `needles`, and
/// nothing that looks like a panic or a backtrace.
fn assert_error(o: &Output, code: i32, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(code), "stderr: {err}");
    assert!(
        !err.contains("panicked") && !err.contains("backtrace"),
        "{err}"
    );
    let error_lines: Vec<&str> = err.lines().filter(|l| l.starts_with("error")).collect();
    assert_eq!(error_lines.len(), 1, "{err}");
    for n in needles {
        assert!(error_lines[0].contains(n), "`{n}` not in: {err}");
    }
}

/// A quick configuration: 2 trials per strategy, a small planner and filter.
const SMALL: &str =
    "[experiment]\ntrials = 2\n[planner]\nmax_queries = 20\n[filter]\nparticles = 50\n";

fn write_small(dir: &Path) -> PathBuf {
    let p = dir.join("small.toml");
    fs::write(&p, SMALL).unwrap();
    p
}

#[test]
fn missing_config_file_is_a_usage_error() {
    let d = tmp("missing");
    let missing = d.join("nope.toml");
    let m = missing.to_str().unwrap();
    let o = run(&["run", "--strategy", "fixed0", "--c", "0.5", "--config", m]);
    assert_error(&o, 2, &["nope.toml"]);
    let out = d.join("out");
    let o = run(&["experiment", "--config", m, "--out", out.to_str().unwrap()]);
    assert_error(&o, 2, &["nope.toml"]);
    assert!(
        !out.exists(),
        "nothing may be written for a bad configuration"
    );
    fs::remove_dir_all(d).unwrap();
}

#[test]
fn invalid_configuration_values_are_usage_errors_naming_the_field() {
    let d = tmp("badcfg");
    let cases = [
        ("[world]\ndt = nan\n", vec!["world.dt", "NaN"]),
        (
            "[filter]\nparticles = 0\n",
            vec!["filter.particles = 0", "1 ..= 10000000"],
        ),
        (
            "[scenario.ego]\njerk_min = 0.7\n",
            vec!["scenario.ego.jerk_min = 0.7"],
        ),
        (
            "[experiment]\nc_values = [2.0]\n",
            vec!["experiment.c_values", "[0, 1]"],
        ),
        (
            "[scenario.ego]\nspeed = 0.0\n",
            vec!["scenario.ego.speed = 0", "scenario.jitter.ego_speed"],
        ),
    ];
    for (i, (text, needles)) in cases.iter().enumerate() {
        let p = d.join(format!("c{i}.toml"));
        fs::write(&p, text).unwrap();
        let c = p.to_str().unwrap();
        let o = run(&["run", "--strategy", "fixed0", "--c", "0.5", "--config", c]);
        assert_error(&o, 2, needles);
        let out = d.join(format!("out{i}"));
        let o = run(&["experiment", "--config", c, "--out", out.to_str().unwrap()]);
        assert_error(&o, 2, needles);
        assert!(!out.exists());
    }
    fs::remove_dir_all(d).unwrap();
}

#[test]
fn unknown_key_and_syntax_error_are_usage_errors_with_position() {
    let d = tmp("syntax");
    let p = d.join("typo.toml");
    fs::write(&p, "[planner]\nmax_querys = 5\n").unwrap();
    let o = run(&[
        "run",
        "--strategy",
        "fixed0",
        "--c",
        "0",
        "--config",
        p.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(err.contains("line 2, column 1"), "{err}");
    assert!(err.contains("did you mean `max_queries`?"), "{err}");
    assert!(!err.contains("panicked"));
    let p = d.join("syntax.toml");
    fs::write(&p, "[planner]\nmax_queries = = 5\n").unwrap();
    let o = run(&[
        "run",
        "--strategy",
        "fixed0",
        "--c",
        "0",
        "--config",
        p.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("line 2, column"), "{}", stderr(&o));
    fs::remove_dir_all(d).unwrap();
}

#[test]
fn bad_command_line_values_are_usage_errors() {
    let d = tmp("args");
    let cfg = write_small(&d);
    let c = cfg.to_str().unwrap();
    let out = d.join("out");
    let o = out.to_str().unwrap();
    for (shard, why) in [
        ("0/3", "K is 0"),
        ("4/3", "K is larger than N"),
        ("1/0", "N is 0"),
        ("abc", "no `/`"),
        ("1/x", "N is not"),
    ] {
        let r = run(&["experiment", "--config", c, "--out", o, "--shard", shard]);
        assert_error(&r, 2, &[shard, why]);
    }
    let r = run(&["experiment", "--config", c, "--out", o, "--threads", "0"]);
    assert_error(&r, 2, &["--threads", "0"]);
    let r = run(&["experiment", "--config", c, "--out", o, "--threads=-2"]);
    assert_error(&r, 2, &["--threads"]);
    let r = run(&[
        "experiment",
        "--config",
        c,
        "--out",
        o,
        "--resume",
        "--force",
    ]);
    assert_error(&r, 2, &["--resume"]);
    let r = run(&["experiment", "--config", c, "--out", o, "--trials", "0"]);
    assert_error(&r, 2, &["experiment.trials = 0", "1 ..= 100000000"]);
    let r = run(&["run", "--strategy", "fixed0", "--c", "1.5"]);
    assert_error(&r, 2, &["--c = 1.5", "[0, 1]"]);
    let r = run(&["run", "--strategy", "fixed0", "--c", "nan"]);
    assert_error(&r, 2, &["NaN"]);
    let r = run(&["run", "--strategy", "fixed2", "--c", "0"]);
    assert_error(&r, 2, &["fixed2"]);
    // `run --speed` could mean the replay's or a car's: refused, naming both.
    let r = run(&[
        "run",
        "--strategy",
        "fixed0",
        "--c",
        "0",
        "--speed",
        "28",
        "--out",
        o,
    ]);
    assert_error(
        &r,
        2,
        &["--replay-speed 28", "--set scenario.trailing.speed=28"],
    );
    assert!(!out.exists(), "no run may start on a bad command line");
    fs::remove_dir_all(d).unwrap();
}

#[test]
fn existing_output_directory_needs_resume_or_force() {
    let d = tmp("existing");
    let cfg = write_small(&d);
    let c = cfg.to_str().unwrap();
    let out = d.join("out");
    fs::create_dir_all(&out).unwrap();
    fs::write(out.join("notes.txt"), "mine").unwrap();
    let o = out.to_str().unwrap();
    let r = run(&["experiment", "--config", c, "--out", o, "--no-plots"]);
    assert_error(&r, 2, &["already exists", "--resume", "--force"]);
    assert_eq!(fs::read_dir(&out).unwrap().count(), 1, "nothing written");
    // --force starts over and leaves files it does not own alone.
    let r = run(&[
        "experiment",
        "--config",
        c,
        "--out",
        o,
        "--no-plots",
        "--force",
    ]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    assert_eq!(fs::read_to_string(out.join("notes.txt")).unwrap(), "mine");
    fs::remove_dir_all(d).unwrap();
}

/// Every file of `dir` and its contents, to see that a refused command changed nothing.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut files: Vec<(PathBuf, Vec<u8>)> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p| (p.clone(), fs::read(&p).unwrap()))
        .collect();
    files.sort();
    files
}

#[test]
fn run_refuses_a_directory_it_did_not_write_unless_forced() {
    let d = tmp("run-out");
    let cfg = write_small(&d);
    let c = cfg.to_str().unwrap();
    let exp = d.join("exp");
    let e = exp.to_str().unwrap();
    let r = run(&[
        "experiment",
        "--dry-run",
        "--trials",
        "2",
        "--out",
        e,
        "--no-plots",
    ]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let before = snapshot(&exp);
    let one = ["run", "--strategy", "fixed0", "--c", "0.5", "--config", c];
    let r = run(&[&one[..], &["--out", e]].concat());
    assert_error(&r, 2, &[e, "--force"]);
    assert_eq!(snapshot(&exp), before, "a refused run writes nothing");
    // A run directory is reused without --force: its own files are replaced.
    let rd = d.join("run");
    let rs = rd.to_str().unwrap();
    for _ in 0..2 {
        let r = run(&[&one[..], &["--out", rs]].concat());
        assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    }
    assert!(rd.join("trial.json").is_file());
    let r = run(&[&one[..], &["--out", e, "--force"]].concat());
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    assert!(exp.join("trial.json").is_file());
    fs::remove_dir_all(d).unwrap();
}

#[test]
fn unwritable_output_directory_is_a_runtime_error() {
    let d = tmp("unwritable");
    let cfg = write_small(&d);
    let c = cfg.to_str().unwrap();
    // A regular file where the directory should go: no directory can be made there
    // (works as root too, unlike permission bits).
    let blocker = d.join("file");
    fs::write(&blocker, "x").unwrap();
    let out = blocker.join("out");
    let r = run(&[
        "experiment",
        "--config",
        c,
        "--out",
        out.to_str().unwrap(),
        "--no-plots",
    ]);
    assert_error(&r, 1, &["file/out: Not a directory"]);
    assert_eq!(
        stderr(&r).matches("Not a directory").count(),
        1,
        "{}",
        stderr(&r)
    );
    let r = run(&[
        "run",
        "--strategy",
        "fixed0",
        "--c",
        "0",
        "--config",
        c,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_error(&r, 1, &["file/out: Not a directory"]);
    assert_eq!(
        stderr(&r).matches("Not a directory").count(),
        1,
        "{}",
        stderr(&r)
    );
    fs::remove_dir_all(d).unwrap();
}

fn parse_rows(path: &Path) -> Vec<mergeplan::record::TrialRecord> {
    let text = fs::read_to_string(path).unwrap();
    assert!(text.is_empty() || text.ends_with('\n'), "torn last line");
    let mut r = csv::Reader::from_reader(text.as_bytes());
    r.deserialize()
        .map(|row| row.expect("every row parses"))
        .collect()
}

#[test]
fn torn_last_line_is_repaired_on_resume() {
    let d = tmp("torn");
    let cfg = write_small(&d);
    let c = cfg.to_str().unwrap();
    let out = d.join("out");
    let o = out.to_str().unwrap();
    let r = run(&["experiment", "--config", c, "--out", o, "--no-plots"]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let trials = out.join("trials.csv");
    let complete = fs::read_to_string(&trials).unwrap();
    let rows = parse_rows(&trials);
    assert_eq!(rows.len(), 10);
    // Keep the header and 4 rows, then half of the 5th: what a crash mid-write leaves.
    let lines: Vec<&str> = complete.lines().collect();
    let mut torn = lines[..5].join("\n");
    torn.push('\n');
    torn.push_str(&lines[5][..lines[5].len() / 2]);
    fs::write(&trials, &torn).unwrap();
    // Without --resume the directory is refused; with it the torn line is cut off and the
    // missing trials are run again.
    let r = run(&["experiment", "--config", c, "--out", o, "--no-plots"]);
    assert_eq!(r.status.code(), Some(2));
    let r = run(&[
        "experiment",
        "--config",
        c,
        "--out",
        o,
        "--no-plots",
        "--resume",
    ]);
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    assert!(stdout.contains("repaired a torn last line"), "{stdout}");
    assert!(stdout.contains("4 already done, 6 run now"), "{stdout}");
    let mut again = parse_rows(&trials);
    let mut first = rows;
    let key = |r: &mergeplan::record::TrialRecord| (r.strategy, r.trial_id);
    again.sort_by_key(key);
    first.sort_by_key(key);
    // Same trials with the same outcomes (planning times are wall clock).
    for (a, b) in again.iter_mut().zip(first.iter_mut()) {
        a.plan_ms_median = 0.0;
        a.plan_ms_max = 0.0;
        b.plan_ms_median = 0.0;
        b.plan_ms_max = 0.0;
    }
    assert_eq!(again, first);
    fs::remove_dir_all(d).unwrap();
}

/// Until `lock` names `pid` (the process has taken the directory), while it runs.
fn wait_for_lock(lock: &Path, child: &mut std::process::Child) {
    let want = format!("pid {}\n", child.id());
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while !fs::read_to_string(lock).is_ok_and(|t| t.starts_with(&want)) {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the first run ended before it was seen holding its lock"
        );
        assert!(std::time::Instant::now() < deadline, "no lock after 60 s");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

#[test]
fn a_directory_in_use_is_refused_and_a_killed_runs_lock_is_taken_over() {
    let d = tmp("in-use");
    let out = d.join("out");
    let o = out.to_str().unwrap();
    // A dry run of 500,000 trials: seconds of work, killed long before it ends.
    let mut first = Command::new(BIN)
        .args([
            "experiment",
            "--dry-run",
            "--trials",
            "100000",
            "--threads",
            "1",
        ])
        .args(["--no-plots", "--no-progress", "--out", o])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let lock = out.join("mergeplan.lock");
    wait_for_lock(&lock, &mut first);
    let holder = format!("pid {}", first.id());
    let other = d.join("other");
    for args in [
        vec!["experiment", "--dry-run", "--trials", "100000", "--resume"],
        vec!["experiment", "--dry-run", "--trials", "3"],
        vec!["combine", "no-such-shard"],
    ] {
        let mut args = args;
        args.extend(["--no-plots", "--out", o]);
        let r = run(&args);
        assert_error(&r, 2, &["is in use by", &holder, "mergeplan.lock"]);
    }
    // Combining a shard that is still being written is refused too.
    let r = run(&["combine", o, "--out", other.to_str().unwrap()]);
    assert_error(&r, 2, &["still being written", &holder]);
    assert!(!other.exists());
    assert!(
        first.try_wait().unwrap().is_none(),
        "the first run must still hold the directory for these checks to mean anything"
    );
    // SIGKILL leaves the lock file behind; the kernel has released the lock itself.
    first.kill().unwrap();
    first.wait().unwrap();
    assert!(
        fs::read_to_string(&lock)
            .unwrap()
            .starts_with(&format!("{holder}\n"))
    );
    let r = run(&[
        "experiment",
        "--dry-run",
        "--trials",
        "3",
        "--force",
        "--no-plots",
        "--out",
        o,
    ]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let notes: Vec<String> = stderr(&r)
        .lines()
        .filter(|l| l.contains("taking over the stale lock"))
        .map(String::from)
        .collect();
    assert_eq!(notes.len(), 1, "{}", stderr(&r));
    assert!(notes[0].contains(&holder), "{}", notes[0]);
    assert!(!lock.exists(), "a finished run leaves no lock");
    assert!(String::from_utf8_lossy(&r.stdout).contains("15 run now"));
    fs::remove_dir_all(d).unwrap();
}

#[test]
fn a_stale_lock_file_of_a_process_that_is_not_running_is_taken_over() {
    let d = tmp("stale");
    // A pid that is certainly not running: a child that has exited and been reaped.
    let mut gone = Command::new("true").spawn().unwrap();
    let pid = gone.id();
    gone.wait().unwrap();
    let out = d.join("out");
    fs::create_dir_all(&out).unwrap();
    let lock = out.join("mergeplan.lock");
    fs::write(&lock, format!("pid {pid}\nhost some-node\n")).unwrap();
    let o = out.to_str().unwrap();
    // A directory holding only a lock file is empty: no --resume needed.
    let r = run(&[
        "experiment",
        "--dry-run",
        "--trials",
        "4",
        "--no-plots",
        "--out",
        o,
    ]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let err = stderr(&r);
    assert_eq!(
        err.lines().filter(|l| !l.trim().is_empty()).count(),
        1,
        "one line: {err}"
    );
    assert!(
        err.contains(&format!("taking over the stale lock {}", lock.display()))
            && err.contains(&format!("pid {pid} on host some-node")),
        "{err}"
    );
    assert!(!lock.exists());
    assert_eq!(parse_rows(&out.join("trials.csv")).len(), 20);
    // The same for `merge` into a directory left locked by a dead process.
    let merged = d.join("merged");
    fs::create_dir_all(&merged).unwrap();
    fs::write(merged.join("mergeplan.lock"), format!("pid {pid}\n")).unwrap();
    let r = run(&[
        "combine",
        o,
        "--no-plots",
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    assert!(
        stderr(&r).contains(&format!("of pid {pid}:")),
        "{}",
        stderr(&r)
    );
    assert!(!merged.join("mergeplan.lock").exists());
    assert_eq!(parse_rows(&merged.join("trials.csv")).len(), 20);
    fs::remove_dir_all(d).unwrap();
}

/// Runs the binary with a stdout whose reader has already gone (the pipe's read end closed
/// before the start, as `| true` or `| head` after its lines do), so that every write to
/// stdout fails with EPIPE, deterministically.
fn run_with_closed_stdout(args: &[&str]) -> Output {
    let (reader, writer) = std::io::pipe().expect("a pipe");
    drop(reader);
    Command::new(BIN)
        .args(args)
        .env_remove("RUST_BACKTRACE")
        .stdout(writer)
        .stderr(std::process::Stdio::piped())
        .output()
        .expect("the binary runs")
}

#[test]
fn a_reader_closing_stdout_early_gets_no_panic_and_every_file_is_written() {
    let d = tmp("pipe");
    let cfg = write_small(&d);
    let c = cfg.to_str().unwrap();
    let one = d.join("one");
    let study = d.join("study");
    let cases: [Vec<&str>; 4] = [
        vec!["config"],
        vec!["config", "--set", "planner.max_queries=300"],
        vec![
            "run",
            "--strategy",
            "learned",
            "--c",
            "0",
            "--config",
            c,
            "--out",
            one.to_str().unwrap(),
        ],
        vec![
            "experiment",
            "--dry-run",
            "--trials",
            "4",
            "--out",
            study.to_str().unwrap(),
        ],
    ];
    for args in &cases {
        let o = run_with_closed_stdout(args);
        let err = stderr(&o);
        // 128 + SIGPIPE, what the shell reports for `cat` or `yes` in the same place.
        assert_eq!(o.status.code(), Some(141), "{args:?}: {err}");
        assert!(
            err.is_empty(),
            "{args:?}: nothing to say on stderr, got {err}"
        );
    }
    // The work was done although nobody read what was printed about it.
    for f in ["trace.csv", "config.toml", "estimation.png"] {
        assert!(one.join(f).is_file(), "{f}");
    }
    assert!(study.join("summary.md").is_file());
    let rows = parse_rows(&study.join("trials.csv"));
    assert_eq!(rows.len(), 20);
    // An error still reaches stderr, with its own exit code.
    let o = run_with_closed_stdout(&["run", "--strategy", "fixed0", "--c", "2"]);
    assert_error(&o, 2, &["--c = 2"]);
    fs::remove_dir_all(d).unwrap();
}

/// Exit 2, no panic, and stderr holds every one of `needles` (a TOML parse error spans
/// several lines: the parser's snippet, then its message).
fn assert_config_error(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert!(
        err.starts_with("error: ") && !err.contains("panicked"),
        "{err}"
    );
    for n in needles {
        assert!(err.contains(n), "`{n}` not in: {err}");
    }
}

#[test]
fn a_key_in_the_wrong_section_is_told_where_it_lives() {
    let d = tmp("section");
    let p = d.join("top.toml");
    fs::write(&p, "max_queries = 100\n").unwrap();
    let o = run(&[
        "run",
        "--strategy",
        "fixed0",
        "--c",
        "0",
        "--config",
        p.to_str().unwrap(),
    ]);
    assert_config_error(
        &o,
        &["`max_queries` lives in another section: `[planner] max_queries`"],
    );
    assert!(!stderr(&o).contains("did you mean"), "{}", stderr(&o));
    // The same through --set, named by the setting; nothing is run or written.
    let out = d.join("out");
    let o_ = out.to_str().unwrap();
    let o = run(&["experiment", "--set", "max_queries=100", "--out", o_]);
    assert_config_error(&o, &["--set max_queries=100", "`[planner] max_queries`"]);
    let o = run(&["experiment", "--set", "scenario.d_safety=15.0", "--out", o_]);
    assert_config_error(&o, &["`[world.safety] d_safety`", "`[reward] d_safety`"]);
    // A typo is still a typo.
    let o = run(&["experiment", "--set", "planner.max_querys=100", "--out", o_]);
    assert_config_error(&o, &["did you mean `max_queries`?"]);
    assert!(!out.exists());
    fs::remove_dir_all(d).unwrap();
}

/// A collision names the pair, in `run`'s summary and in the record: on the SUMO
/// experiment's scenario (T 1-2 s behind) this trial ends with the lead car running into the
/// ego (docs/model.md section 2.3), which "collision: yes" alone would not tell apart from
/// the merge going wrong.
#[test]
fn a_collision_names_the_vehicles_that_collided() {
    let d = tmp("pair");
    let p = d.join("late-t.toml");
    fs::write(
        &p,
        "[scenario.trailing]\nttm_offset_min = 1.0\nttm_offset_max = 2.0\n",
    )
    .unwrap();
    let out = d.join("out");
    let o = run(&[
        "run",
        "--strategy",
        "sidm",
        "--c",
        "1",
        "--seed",
        "13399792675488815619",
        "--config",
        p.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("collision:       yes (ego-lead)"), "{text}");
    let json: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("trial.json")).unwrap()).unwrap();
    assert_eq!(json["record"]["collision_with"], "ego-lead");
    fs::remove_dir_all(d).unwrap();
}
