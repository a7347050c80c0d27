//! The `mergeplan` command: `run` one trial with a summary on screen (and its trace and
//! estimation plot on disk), run the whole `experiment` (table and plots), `sweep` one or two
//! settings over a grid of experiments, `compare` two experiment directories, `combine` (formerly
//! `merge`) the directories of experiment shards, redraw the `report` of a directory,
//! write a trial's `replay`, print the `config`, time the planner (`bench`), evaluate the
//! `estimation` of a directory. Exit codes: 0 success, 1 runtime failure, 2 usage or
//! configuration error, decided here once from the command's [`error::CliError`]; 141 when
//! the reader of stdout closed the pipe early (see [`out`]).

mod cli;
mod commands;
mod error;
mod interrupt;
mod out;
mod progress;

use clap::Parser;
use cli::{Cli, Command};
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    // An interrupt ends the process at once: the SUMO sessions' work directories go with it
    // (their SUMO processes end with their connections), the locks are removed, and the user
    // is told what stays and how to go on.
    let argv: Vec<String> = std::env::args().collect();
    let _ = ctrlc::set_handler(move || {
        sumo_world::remove_session_dirs();
        for line in interrupt::on_interrupt(&argv) {
            out::err_line(format_args!("{line}"));
        }
        std::process::exit(130);
    });
    let result = match &cli.command {
        Command::Config(args) => commands::config(args),
        Command::Run(args) => commands::run(args),
        Command::Experiment(args) => commands::experiment(args),
        Command::Sweep(args) => commands::sweep(args),
        Command::Compare(args) => commands::compare(args),
        Command::Combine(args) => commands::combine(args),
        Command::Report(args) => commands::report(args),
        Command::Replay(args) => commands::replay(args),
        Command::Bench(args) => commands::bench(args),
        Command::Estimation(args) => commands::estimation(args),
    };
    // The worker threads' SUMO sessions outlive the command (a pool's threads are not
    // joined): their work directories are removed here.
    sumo_world::remove_session_dirs();
    let stdout_failure = out::finish();
    match (result, stdout_failure) {
        // The command's own error says more than a lost stdout.
        (Err(e), _) => {
            out::err_line(format_args!("error: {}", e.one_line()));
            ExitCode::from(e.exit_code())
        }
        (Ok(()), None) => ExitCode::SUCCESS,
        (Ok(()), Some(e)) if e.kind() == std::io::ErrorKind::BrokenPipe => {
            ExitCode::from(out::BROKEN_PIPE_EXIT)
        }
        (Ok(()), Some(e)) => {
            out::err_line(format_args!("error: writing to stdout: {e}"));
            ExitCode::from(1)
        }
    }
}
