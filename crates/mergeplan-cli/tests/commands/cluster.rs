//! Running a study as cluster tasks (EXPERIMENT.md, *Spreading a study over a cluster*): the
//! shard record of each directory and the refusal of a resume with another shard, the
//! completeness mode of `merge` (which shards lack which trials), shards of different counts
//! that still cover the plan, and the same through the built binary (exit codes and one-line
//! errors), with the synthetic trial.

use mergeplan::experiment::{ExperimentError, RunOptions, run_experiment, synthetic_trial};
use mergeplan::experiment_config::{ExperimentConfig, Shard, plan_trials};
use mergeplan::record::{TrialOutput, TrialRecord, TrialSpec};
use mergeplan::report::{NoPlots, write_report};
use mergeplan::shards::{CombineOptions, IncompleteShard, ShardsError, combine_shards};
use mergeplan::store::{SHARD_TXT, StoreError, TRIALS_CSV, read_trials};
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_mergeplan");

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mergeplan-cluster-{}-{name}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    d
}

/// 24 trials per strategy, two true c values: 12 blocks of 2 trials; with 3 shards, shard k
/// holds blocks k-1, k+2, k+5, k+8, i.e. 4 blocks x 2 trials x 5 strategies = 40 trials.
const TRIALS: u64 = 24;

fn cfg() -> ExperimentConfig {
    ExperimentConfig {
        trials: TRIALS,
        seed: 7,
        ..ExperimentConfig::default()
    }
}

fn config_toml() -> String {
    let mut t = toml::Table::new();
    t.insert("experiment".into(), toml::Value::try_from(cfg()).unwrap());
    t.to_string()
}

fn shard(index: u64, count: u64) -> Shard {
    Shard { index, count }
}

fn opts(dir: &Path, s: Shard, resume: bool) -> RunOptions {
    RunOptions {
        threads: Some(2),
        shard: s,
        resume,
        ..RunOptions::new(dir, config_toml())
    }
}

fn run_shard(dir: &Path, s: Shard) -> usize {
    let r = run_experiment(&plan_trials(&cfg()), synthetic_trial, &opts(dir, s, false)).unwrap();
    assert!(r.failed.is_empty());
    write_report(dir, r.wall_seconds, None).unwrap();
    r.completed
}

fn sorted_trials(dir: &Path) -> Vec<TrialRecord> {
    let (mut r, _) = read_trials(&dir.join(TRIALS_CSV)).unwrap();
    r.sort_by_key(|r| (r.strategy, r.trial_id));
    r
}

const NO_PLOTS: CombineOptions = CombineOptions {
    force: false,
    plots: false,
    require_complete: false,
};

const COMPLETE: CombineOptions = CombineOptions {
    require_complete: true,
    ..NO_PLOTS
};

#[test]
fn a_directory_records_its_shard_and_a_resume_with_another_is_refused() {
    let d = tmp("record");
    assert_eq!(run_shard(&d, shard(2, 4)), 5 * TRIALS as usize / 4);
    assert_eq!(fs::read_to_string(d.join(SHARD_TXT)).unwrap(), "2/4\n");
    let before = fs::read(d.join(TRIALS_CSV)).unwrap();
    let specs = plan_trials(&cfg());
    for other in [shard(3, 4), shard(2, 3), Shard::WHOLE] {
        let err = run_experiment(&specs, synthetic_trial, &opts(&d, other, true)).unwrap_err();
        match &err {
            ExperimentError::Store(StoreError::ShardMismatch {
                stored, requested, ..
            }) => assert_eq!(
                (stored.as_str(), requested.clone()),
                ("2/4", other.to_string())
            ),
            e => panic!("{e}"),
        }
        let msg = err.to_string();
        assert!(
            msg.contains("holds shard 2/4") && msg.contains("resume it with --shard 2/4"),
            "{msg}"
        );
        assert_eq!(
            fs::read(d.join(TRIALS_CSV)).unwrap(),
            before,
            "nothing written"
        );
        assert_eq!(fs::read_to_string(d.join(SHARD_TXT)).unwrap(), "2/4\n");
    }
    // Its own shard resumes (nothing left to run).
    let r = run_experiment(&specs, synthetic_trial, &opts(&d, shard(2, 4), true)).unwrap();
    assert_eq!((r.already_done, r.completed), (30, 0));
    // --force starts over as another shard, and records it.
    let mut o = opts(&d, shard(3, 4), false);
    o.force = true;
    run_experiment(&specs, synthetic_trial, &o).unwrap();
    assert_eq!(fs::read_to_string(d.join(SHARD_TXT)).unwrap(), "3/4\n");
    // A whole run records 1/1.
    let w = tmp("record-whole");
    run_shard(&w, Shard::WHOLE);
    assert_eq!(fs::read_to_string(w.join(SHARD_TXT)).unwrap(), "1/1\n");
    for x in [d, w] {
        fs::remove_dir_all(x).unwrap();
    }
}

#[test]
fn a_directory_without_record_resumes_only_as_the_shard_of_its_trials() {
    // A directory written before shard records existed: its trials tell which shard it is.
    let d = tmp("norecord");
    run_shard(&d, shard(2, 4));
    fs::remove_file(d.join(SHARD_TXT)).unwrap();
    let specs = plan_trials(&cfg());
    let err = run_experiment(&specs, synthetic_trial, &opts(&d, shard(3, 4), true)).unwrap_err();
    assert!(
        matches!(err, ExperimentError::Store(StoreError::PlanMismatch { .. })),
        "{err}"
    );
    assert!(err.to_string().contains("shard 3/4"), "{err}");
    assert!(!d.join(SHARD_TXT).exists(), "nothing written");
    let r = run_experiment(&specs, synthetic_trial, &opts(&d, shard(2, 4), true)).unwrap();
    assert_eq!(r.completed, 0);
    assert_eq!(fs::read_to_string(d.join(SHARD_TXT)).unwrap(), "2/4\n");
    fs::remove_dir_all(d).unwrap();
}

#[test]
fn require_complete_names_the_shards_that_lack_trials_and_writes_nothing() {
    let single = tmp("complete-single");
    run_shard(&single, Shard::WHOLE);
    let dirs: Vec<PathBuf> = (1..=3).map(|k| tmp(&format!("complete-s{k}"))).collect();
    run_shard(&dirs[0], shard(1, 3));
    // Shard 2 loses trials 2 and 3 (block 1, which is shard 2's) of every strategy, as if its
    // task had been cancelled; shard 3 never ran.
    let specs = plan_trials(&cfg());
    let cancelled = |s: &TrialSpec| -> Result<TrialOutput, String> {
        if s.trial_id == 2 || s.trial_id == 3 {
            Err("cancelled".into())
        } else {
            Ok(synthetic_trial(s).unwrap())
        }
    };
    let r = run_experiment(&specs, cancelled, &opts(&dirs[1], shard(2, 3), false)).unwrap();
    assert_eq!((r.completed, r.failed.len()), (30, 10));
    // A cancelled task records no failures (failed trials are counted apart from missing
    // ones, and refused by `require_complete` on their own, see `harness`).
    fs::remove_file(dirs[1].join(mergeplan::store::FAILED_CSV)).unwrap();
    let inputs = &dirs[..2];
    let out = tmp("complete-out");
    let expected = vec![
        IncompleteShard {
            shard: shard(2, 3),
            missing: 10,
            planned: 40,
            dir: Some(dirs[1].clone()),
        },
        IncompleteShard {
            shard: shard(3, 3),
            missing: 40,
            planned: 40,
            dir: None,
        },
    ];
    let err = combine_shards(inputs, &out, &COMPLETE, &NoPlots).unwrap_err();
    match &err {
        ShardsError::Incomplete {
            missing,
            planned,
            shards,
        } => assert_eq!((*missing, *planned, shards), (50, 120, &expected)),
        e => panic!("{e}"),
    }
    assert_eq!(
        err.to_string(),
        format!(
            "incomplete study: 50 of 120 planned trials are missing (shard 2/3: 10 of 40 \
             trials, in {}; shard 3/3: 40 of 40 trials, no input directory); finish those \
             shards with `mergeplan experiment --resume --shard K/N` and the study's \
             configuration, then merge again",
            dirs[1].display()
        )
    );
    assert!(!out.exists(), "nothing written");
    // Without the requirement the same merge writes its report and lists the same shards.
    let m = combine_shards(inputs, &out, &NO_PLOTS, &NoPlots).unwrap();
    assert_eq!((m.missing.len(), &m.incomplete), (50, &expected));
    assert_eq!(fs::read_to_string(out.join(SHARD_TXT)).unwrap(), "1/1\n");
    // Finishing the shards completes the study, equal to a single run.
    let r = run_experiment(&specs, synthetic_trial, &opts(&dirs[1], shard(2, 3), true)).unwrap();
    assert_eq!((r.already_done, r.completed), (30, 10));
    run_shard(&dirs[2], shard(3, 3));
    let all = tmp("complete-all");
    let m = combine_shards(&dirs, &all, &COMPLETE, &NoPlots).unwrap();
    assert!(m.missing.is_empty() && m.incomplete.is_empty());
    assert_eq!(sorted_trials(&all), sorted_trials(&single));
    // The incomplete merged directory is a whole run's: its resume runs what it lacked.
    let r = run_experiment(&specs, synthetic_trial, &opts(&out, Shard::WHOLE, true)).unwrap();
    assert_eq!((r.already_done, r.completed), (70, 50));
    assert_eq!(sorted_trials(&out), sorted_trials(&single));
    for d in dirs.into_iter().chain([single, out, all]) {
        fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn shards_of_different_counts_that_cover_the_plan_merge_whole() {
    // Shard 1/2 holds the even blocks, 2/4 the blocks b % 4 = 1 and 4/4 those with b % 4 = 3:
    // disjoint, and together every block.
    let single = tmp("counts-single");
    run_shard(&single, Shard::WHOLE);
    let parts = [shard(1, 2), shard(2, 4), shard(4, 4)];
    let dirs: Vec<PathBuf> = (0..3).map(|i| tmp(&format!("counts-{i}"))).collect();
    let sizes: Vec<usize> = dirs
        .iter()
        .zip(parts)
        .map(|(d, s)| run_shard(d, s))
        .collect();
    assert_eq!(sizes, [60, 30, 30]);
    let out = tmp("counts-out");
    let m = combine_shards(&dirs, &out, &COMPLETE, &NoPlots).unwrap();
    assert_eq!(m.trials, 120);
    assert_eq!(sorted_trials(&out), sorted_trials(&single));
    // Without 4/4 the study is incomplete, and with no common count the shards are not named.
    let partial = tmp("counts-partial");
    let err = combine_shards(&dirs[..2], &partial, &COMPLETE, &NoPlots).unwrap_err();
    match &err {
        ShardsError::Incomplete {
            missing, shards, ..
        } => {
            assert_eq!((*missing, shards.len()), (30, 0))
        }
        e => panic!("{e}"),
    }
    assert!(err.to_string().contains("no common shard count"), "{err}");
    for d in dirs.into_iter().chain([single, out]) {
        fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn an_unreadable_shard_record_is_refused_naming_its_file() {
    let d = tmp("badrecord");
    run_shard(&d, shard(1, 2));
    fs::write(d.join(SHARD_TXT), "3/2\n").unwrap();
    let out = tmp("badrecord-out");
    let err = combine_shards(std::slice::from_ref(&d), &out, &NO_PLOTS, &NoPlots).unwrap_err();
    assert!(matches!(err, ShardsError::BadShardRecord { .. }), "{err}");
    let msg = err.to_string();
    assert!(
        msg.contains(SHARD_TXT) && msg.contains("`3/2`") && msg.contains("K is larger than N"),
        "{msg}"
    );
    assert!(!out.exists());
    fs::remove_dir_all(d).unwrap();
}

// ---- the same through the built binary ----

fn mergeplan(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .env_remove("RUST_BACKTRACE")
        .output()
        .expect("the binary runs")
}

/// Exit code `code` and exactly one `error:` line on stderr, containing each of `needles`
/// and none of `absent`.
fn assert_error(o: &Output, code: i32, needles: &[&str], absent: &[&str]) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(code), "stderr: {err}");
    assert!(!err.contains("panicked"), "{err}");
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("error")).collect();
    assert_eq!(lines.len(), 1, "{err}");
    for n in needles {
        assert!(lines[0].contains(n), "`{n}` not in: {err}");
    }
    for n in absent {
        assert!(!lines[0].contains(n), "`{n}` in: {err}");
    }
    lines[0].to_string()
}

/// A dry-run shard of a 6-trial study (3 blocks: one per shard of 3, 10 trials each).
fn dry_shard(dir: &Path, s: &str, extra: &[&str]) -> Output {
    let d = dir.to_str().unwrap();
    let mut args = vec![
        "experiment",
        "--dry-run",
        "--trials",
        "6",
        "--no-plots",
        "--no-progress",
        "--out",
        d,
        "--shard",
        s,
    ];
    args.extend_from_slice(extra);
    mergeplan(&args)
}

#[test]
fn cli_merge_require_complete_fails_naming_the_missing_shard_and_writes_nothing() {
    let root = tmp("cli-complete");
    let (s1, s2, s3) = (
        root.join("shard-1"),
        root.join("shard-2"),
        root.join("shard-3"),
    );
    for (d, s) in [(&s1, "1/3"), (&s2, "2/3")] {
        assert!(dry_shard(d, s, &[]).status.success());
    }
    let out = root.join("all");
    let (a, b, o) = (
        s1.to_str().unwrap(),
        s2.to_str().unwrap(),
        out.to_str().unwrap(),
    );
    let r = mergeplan(&[
        "combine",
        a,
        b,
        "--out",
        o,
        "--no-plots",
        "--require-complete",
    ]);
    assert_error(
        &r,
        1,
        &[
            "incomplete study: 10 of 30 planned trials are missing",
            "shard 3/3: 10 of 10 trials, no input directory",
        ],
        &[],
    );
    assert!(!out.exists(), "nothing written");
    // The default still writes the report, exits 0 and says what is missing.
    let r = mergeplan(&["combine", a, b, "--out", o, "--no-plots"]);
    assert!(r.status.success());
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(
        stdout.contains("10 of the plan missing")
            && stdout.contains("missing from shard 3/3: 10 of 10 trials, no input directory"),
        "{stdout}"
    );
    // Merging into that existing output says how, and not with an option merge lacks.
    assert!(dry_shard(&s3, "3/3", &[]).status.success());
    let c = s3.to_str().unwrap();
    let r = mergeplan(&["combine", a, b, c, "--out", o, "--require-complete"]);
    assert_error(
        &r,
        2,
        &[
            "already exists and is not empty",
            "--force",
            "another --out",
        ],
        &["--resume"],
    );
    let r = mergeplan(&[
        "combine",
        a,
        b,
        c,
        "--out",
        o,
        "--require-complete",
        "--force",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(String::from_utf8_lossy(&r.stdout).contains("30 trials, 0 of the plan missing"));
    fs::remove_dir_all(root).unwrap();
}

#[test]
fn cli_resume_with_another_shard_is_refused_in_one_line() {
    let root = tmp("cli-shard");
    let d = root.join("shard-2");
    assert!(dry_shard(&d, "2/4", &[]).status.success());
    let before = fs::read(d.join(TRIALS_CSV)).unwrap();
    let r = dry_shard(&d, "3/4", &["--resume"]);
    let line = assert_error(
        &r,
        2,
        &["holds shard 2/4", "not shard 3/4", "--shard 2/4"],
        &[],
    );
    assert!(line.contains(SHARD_TXT), "{line}");
    assert_eq!(fs::read(d.join(TRIALS_CSV)).unwrap(), before);
    assert!(dry_shard(&d, "2/4", &["--resume"]).status.success());
    fs::remove_dir_all(root).unwrap();
}

// ---- scripts/slurm-study.sh: the job scripts it writes, run as Slurm would run them ----

fn repo_file(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(rel)
}

fn slurm_study(args: &[&str], path_env: Option<&str>, fake: Option<&Path>) -> Output {
    let mut c = Command::new("bash");
    c.arg(repo_file("scripts/slurm-study.sh")).args(args);
    if let Some(p) = path_env {
        c.env("PATH", p);
    }
    if let Some(f) = fake {
        c.env("FAKE_SLURM", f);
    }
    c.output().expect("bash runs")
}

#[test]
fn the_documented_slurm_job_scripts_are_what_the_script_writes() {
    let printed = slurm_study(
        &[
            "--print",
            "--out",
            "/scratch/me/study",
            "--shards",
            "16",
            "--trials",
            "5000",
            "--cpus",
            "4",
            "--bin",
            "/home/me/.cargo/bin/mergeplan",
        ],
        None,
        None,
    );
    assert!(
        printed.status.success(),
        "{}",
        String::from_utf8_lossy(&printed.stderr)
    );
    let printed = String::from_utf8(printed.stdout).unwrap();
    let doc = fs::read_to_string(repo_file("crates/mergeplan/EXPERIMENT.md")).unwrap();
    let start = doc
        .find("```bash\n# ---- /scratch/me/study/study.sbatch\n")
        .expect("EXPERIMENT.md shows the job scripts")
        + "```bash\n".len();
    let len = doc[start..].find("```\n").unwrap();
    assert_eq!(&doc[start..start + len], printed);
    // The settings that the literal recipe lacked are in them.
    for needle in [
        "#SBATCH --open-mode=append",
        "#SBATCH --output=/scratch/me/study/logs/task-%a.out",
        "#SBATCH --cpus-per-task=4",
        "\nN=16\n",
        "--threads \"${SLURM_CPUS_PER_TASK:-1}\" --resume",
        "combine /scratch/me/study/shard-* --out /scratch/me/study/all --require-complete",
    ] {
        assert!(printed.contains(needle), "`{needle}` not in:\n{printed}");
    }
}

/// Stand-ins for sinfo, sbatch, squeue and scancel: each call is logged to
/// `$FAKE_SLURM/calls`; sbatch answers job ids 100, 101, ...; `squeue -j J` prints
/// `$FAKE_SLURM/tasks-J` (with `-o %K`: the array indices still queued or running) or
/// `$FAKE_SLURM/state-J` (with `-o %T`).
fn fake_slurm(dir: &Path) -> String {
    let bin = dir.join("bin");
    fs::create_dir_all(&bin).unwrap();
    let tools = [
        (
            "sinfo",
            "echo \"sinfo $*\" >>\"$FAKE_SLURM/calls\"\necho 2\necho 1\n",
        ),
        (
            "sbatch",
            "echo \"sbatch $*\" >>\"$FAKE_SLURM/calls\"\n\
             n=$(cat \"$FAKE_SLURM/next\" 2>/dev/null || echo 100)\n\
             echo $((n + 1)) >\"$FAKE_SLURM/next\"\necho \"$n;cluster\"\n",
        ),
        (
            "squeue",
            "j=\"\"; o=\"\"\nwhile [ $# -gt 0 ]; do case \"$1\" in -j) j=$2; shift 2;; \
             -o) o=$2; shift 2;; *) shift;; esac; done\n\
             case \"$o\" in %K) f=tasks;; *) f=state;; esac\n\
             cat \"$FAKE_SLURM/$f-$j\" 2>/dev/null || true\n",
        ),
        ("scancel", "echo \"scancel $*\" >>\"$FAKE_SLURM/calls\"\n"),
    ];
    for (name, body) in tools {
        let p = bin.join(name);
        fs::write(&p, format!("#!/bin/bash\n{body}")).unwrap();
        use std::os::unix::fs::PermissionsExt;
        fs::set_permissions(&p, fs::Permissions::from_mode(0o755)).unwrap();
    }
    format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    )
}

/// Runs a job script as slurmd would: bash, with the job's environment.
fn run_job(script: &Path, array_index: Option<u64>) -> Output {
    let mut c = Command::new("bash");
    c.arg(script)
        .env("SLURM_JOB_ID", "7")
        .env("SLURM_CPUS_PER_TASK", "1")
        .env_remove("RUST_BACKTRACE");
    if let Some(i) = array_index {
        c.env("SLURM_ARRAY_TASK_ID", i.to_string());
    }
    c.output().expect("bash runs")
}

fn calls(fake: &Path) -> Vec<String> {
    let text = fs::read_to_string(fake.join("calls")).unwrap_or_default();
    let lines = text
        .lines()
        .filter(|l| !l.starts_with("sinfo"))
        .map(String::from);
    let v = lines.collect();
    fs::remove_file(fake.join("calls")).ok();
    v
}

#[test]
fn slurm_study_submits_the_chain_and_reruns_a_shard_with_one_command() {
    let root = tmp("slurm-study");
    let fake = root.join("fake");
    fs::create_dir_all(&fake).unwrap();
    let path = fake_slurm(&fake);
    let cfg_file = root.join("my-study.toml");
    fs::write(&cfg_file, "[experiment]\ntrials = 6\n").unwrap();
    let out = root.join("study");
    let (o, c) = (out.to_str().unwrap(), cfg_file.to_str().unwrap());
    let new_study = |extra: &[&str]| {
        let mut a = vec![
            "--out",
            o,
            "--shards",
            "3",
            "--config",
            c,
            "--bin",
            BIN,
            "--dry-run",
        ];
        a.extend_from_slice(extra);
        slurm_study(&a, Some(&path), Some(&fake))
    };
    // More CPUs than the largest node (2): refused before anything is written.
    let r = new_study(&["--cpus", "3"]);
    assert_eq!(r.status.code(), Some(2));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("--cpus 3: the largest node has 2 CPUs") && err.contains("at most 2"),
        "{err}"
    );
    assert!(!out.exists());
    assert!(calls(&fake).is_empty());
    // The study: logs/ made, the configuration copied, the array and the merge submitted.
    let r = new_study(&[]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(out.join("logs").is_dir());
    assert_eq!(
        fs::read_to_string(out.join("study.toml")).unwrap(),
        "[experiment]\ntrials = 6\n"
    );
    let sbatch = fs::read_to_string(out.join("study.sbatch")).unwrap();
    assert!(sbatch.contains("#SBATCH --cpus-per-task=2\n"), "{sbatch}");
    assert_eq!(
        calls(&fake),
        [
            format!("sbatch --parsable {o}/study.sbatch"),
            format!(
                "sbatch --parsable --dependency=afterok:100 --kill-on-invalid-dep=yes {o}/merge.sbatch"
            ),
        ]
    );
    let jobs = fs::read_to_string(out.join("slurm-jobs.txt")).unwrap();
    assert!(
        jobs.starts_with("array 100 ") && jobs.contains("\nmerge 101 "),
        "{jobs}"
    );
    // A second submission into the same directory is refused.
    let r = new_study(&[]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("--rerun K"));
    // Tasks 0 and 1 run (shards 1/3 and 2/3); task 2 was cancelled before it started.
    for i in 0..2 {
        let r = run_job(&out.join("study.sbatch"), Some(i));
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let log = String::from_utf8_lossy(&r.stdout);
        assert!(
            log.starts_with(&format!("== shard {}/3: job 7 (array task {i})", i + 1)),
            "{log}"
        );
    }
    // Its merge (had Slurm not cancelled it) fails, naming the shard that never ran.
    let r = run_job(&out.join("merge.sbatch"), None);
    assert_eq!(r.status.code(), Some(1));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("shard 3/3: 10 of 10 trials, no input directory"),
        "{err}"
    );
    assert!(!out.join("all").exists());
    // --rerun: shard numbers checked; a shard still queued or running refused.
    fs::write(fake.join("tasks-100"), "1\n").unwrap();
    for (k, why) in [
        ("4", "shards are 1 ..= 3"),
        ("0", "shards are 1 ..= 3"),
        ("2", "still queued or running"),
    ] {
        let r = slurm_study(&["--out", o, "--rerun", k], Some(&path), Some(&fake));
        assert_eq!(r.status.code(), Some(2));
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(err.contains(why), "--rerun {k}: {err}");
    }
    assert!(calls(&fake).is_empty());
    // Shard 3 while task 1 still runs: the new merge waits for it too; the old pending merge
    // is cancelled.
    fs::write(fake.join("state-101"), "PENDING\n").unwrap();
    let r = slurm_study(&["--out", o, "--rerun", "3"], Some(&path), Some(&fake));
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(
        calls(&fake),
        [
            "scancel 101".to_string(),
            format!("sbatch --parsable --array=2 {o}/study.sbatch"),
            format!(
                "sbatch --parsable --dependency=afterok:102,afterany:100 --kill-on-invalid-dep=yes {o}/merge.sbatch"
            ),
        ]
    );
    // The rerun task (array index 2 = shard 3) and the merge, as Slurm would run them.
    let r = run_job(&out.join("study.sbatch"), Some(2));
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let r = run_job(&out.join("merge.sbatch"), None);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(String::from_utf8_lossy(&r.stdout).contains("30 trials, 0 of the plan missing"));
    // Equal to the same study on one machine.
    let one = root.join("one");
    let r = mergeplan(&[
        "experiment",
        "--config",
        c,
        "--dry-run",
        "--no-plots",
        "--no-progress",
        "--out",
        one.to_str().unwrap(),
    ]);
    assert!(r.status.success());
    assert_eq!(sorted_trials(&out.join("all")), sorted_trials(&one));
    fs::remove_dir_all(root).unwrap();
}
