//! What an interrupt (Ctrl-C, SIGINT) tells the user: the trials each locked output directory
//! keeps, and the command line that continues the study. The process then ends at once with
//! 130; its locks are removed first, as no `Drop` runs.

use mergeplan::store::{TRIALS_CSV, read_trials, release_held_locks};
use std::path::Path;

/// The commands whose study `--resume` continues.
const RESUMABLE: [&str; 2] = ["experiment", "sweep"];

/// Releases this process's directory locks and returns the lines to print.
pub fn on_interrupt(args: &[String]) -> Vec<String> {
    let dirs = release_held_locks();
    let kept: Vec<(String, usize)> = dirs
        .iter()
        .map(|d| (d.display().to_string(), finished_trials(d)))
        .collect();
    message(&kept, resume_command(args).as_deref())
}

/// The trials in `dir`'s `trials.csv` (0 without one).
fn finished_trials(dir: &Path) -> usize {
    read_trials(&dir.join(TRIALS_CSV)).map_or(0, |(rows, _)| rows.len())
}

/// The lines of the interrupt message: per directory the trials kept, then how to go on.
fn message(kept: &[(String, usize)], resume: Option<&str>) -> Vec<String> {
    let mut out = Vec::new();
    if kept.is_empty() {
        out.push("interrupted: what was written so far is kept".to_string());
    }
    for (dir, n) in kept {
        let trials = if *n == 1 { "trial" } else { "trials" };
        out.push(format!(
            "interrupted: {dir} keeps {n} finished {trials} (the trials in flight are run \
             again); its lock is removed"
        ));
    }
    if let Some(cmd) = resume {
        out.push(format!("continue with: {cmd}"));
    }
    out
}

/// The command line `args` (the program first) with `--resume` in place of `--force`, for
/// the commands [`RESUMABLE`] continues; shell-quoted where needed.
pub fn resume_command(args: &[String]) -> Option<String> {
    let command = args.iter().skip(1).find(|a| !a.starts_with('-'))?;
    if !RESUMABLE.contains(&command.as_str()) {
        return None;
    }
    let mut words: Vec<&str> = args
        .iter()
        .map(String::as_str)
        .filter(|a| *a != "--force")
        .collect();
    if !words.contains(&"--resume") {
        words.push("--resume");
    }
    Some(
        words
            .iter()
            .map(|w| shell_quote(w))
            .collect::<Vec<_>>()
            .join(" "),
    )
}

/// `word` as one POSIX shell word.
fn shell_quote(word: &str) -> String {
    let plain = !word.is_empty()
        && word
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c));
    if plain {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', r"'\''"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &[&str]) -> Vec<String> {
        s.iter().map(|a| a.to_string()).collect()
    }

    #[test]
    fn the_resume_command_swaps_force_for_resume_and_quotes_what_the_shell_would_split() {
        let cmd = |s: &[&str]| resume_command(&args(s));
        assert_eq!(
            cmd(&["mergeplan", "experiment", "--out", "runs/a", "--force"]).as_deref(),
            Some("mergeplan experiment --out runs/a --resume")
        );
        assert_eq!(
            cmd(&[
                "target/release/mergeplan",
                "sweep",
                "--set",
                "planner.max_queries=1,2",
                "--out",
                "my runs",
                "--resume"
            ])
            .as_deref(),
            Some(
                "target/release/mergeplan sweep --set planner.max_queries=1,2 --out 'my runs' --resume"
            )
        );
        assert_eq!(
            cmd(&["mergeplan", "experiment", "--out", "it's"]).as_deref(),
            Some(r"mergeplan experiment --out 'it'\''s' --resume")
        );
        // Nothing to continue for a single trial, a benchmark or a report.
        for c in ["run", "bench", "report", "combine"] {
            assert_eq!(cmd(&["mergeplan", c, "--out", "x"]), None, "{c}");
        }
        assert_eq!(cmd(&["mergeplan"]), None);
    }

    #[test]
    fn the_message_names_each_directory_with_its_trials_and_then_the_command() {
        assert_eq!(
            message(
                &[("runs/a".into(), 37)],
                Some("mergeplan experiment --out runs/a --resume")
            ),
            vec![
                "interrupted: runs/a keeps 37 finished trials (the trials in flight are run \
                 again); its lock is removed"
                    .to_string(),
                "continue with: mergeplan experiment --out runs/a --resume".to_string(),
            ]
        );
        assert_eq!(
            message(&[], None),
            vec!["interrupted: what was written so far is kept".to_string()]
        );
        assert!(message(&[("d".into(), 1)], None)[0].contains("keeps 1 finished trial "));
    }
}
