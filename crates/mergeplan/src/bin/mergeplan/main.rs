//! The `mergeplan` command: `run` one trial with a summary on screen (and its trace and
//! estimation plot on disk), run the whole `experiment` (table and plots), `merge` (alias
//! `combine`) the directories of experiment shards, redraw the `report` of a directory,
//! write a trial's `replay`, print the commented default `config`. Exit codes: 0 success, 1 runtime failure, 2 usage
//! or configuration error, decided here once from the command's [`error::CliError`].

mod cli;
mod commands;
mod error;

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
    let result = match &cli.command {
        Command::Config => commands::config(),
        Command::Run(args) => commands::run(args),
        Command::Experiment { config, args } => commands::experiment(config.as_deref(), args),
        Command::Merge(args) => commands::merge(args),
        Command::Report(args) => commands::report(args),
        Command::Replay(args) => commands::replay(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", e.one_line());
            ExitCode::from(e.exit_code())
        }
    }
}
