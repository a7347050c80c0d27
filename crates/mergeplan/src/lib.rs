//! The study of the merge planner ([`merge_planner`]): one trial end to end in the built-in
//! or the SUMO world ([`trial`], with its per-step [`trace`]), the project configuration
//! that composes the world's and the planner's sections ([`config`]), the experiment's plan
//! of trials ([`experiment_config`]), the parallel, resumable, sharded harness ([`experiment`],
//! [`shards`]), the results directory ([`store`]), the aggregate and its summary files
//! ([`summary`], [`report`]), paired differences of strategies and of studies ([`paired`]),
//! drivers who change their mind measured ([`switching`]), the estimation benchmark
//! ([`estimation_benchmark`]), two directories compared ([`compare`]), a sweep's table
//! ([`sweep`]) and the planning benchmark ([`bench`](mod@bench)). It draws nothing (plots and replays are `mergeplan-viz`'s, handed in through
//! [`report::DrawPlots`]) and knows no command line (`mergeplan-cli`).
//!
//! # Layering
//!
//! Data flows one way: *scenario config -> world -> sensor -> belief -> planner -> action*
//! within a trial, then *trial records -> aggregate -> report* across trials. The modules
//! import only along that flow. Each module (`name:`) may import the modules listed after it
//! and nothing else of the crate; each row names only modules of the rows above it, so there
//! is no import circle (`cargo test -p tidy` checks the `crate::` paths of every source
//! file against this table):
//!
//! ```text
//! record:                                   # the trial spec and the rows a trial yields
//! settings:                                 # `--set key=value` on a configuration's TOML
//! experiment_config: record                 # the [experiment] section, seeds, shards
//! config: experiment_config settings        # the project configuration, loaded from text and settings
//! store: record                             # the results directory: files, formats, lock
//! paired: record                            # paired differences of trials that ran the same situations
//! switching: paired record                  # a driver who changes its mind, measured
//! summary: experiment_config paired record switching  # the aggregate of trial records
//! estimation_benchmark: record summary switching  # the estimation benchmark of trial records
//! report: config estimation_benchmark experiment_config record store summary  # a directory's summary files
//! experiment: experiment_config record report store summary  # the runner (run, synthetic)
//! shards: experiment_config record report store summary  # combining shard directories
//! compare: experiment_config paired record store summary  # two experiment directories side by side
//! sweep: compare paired record settings summary  # the comparison table of a sweep
//! trace:                                    # the per-step trace of one trial
//! trial: config record trace                # one trial end to end
//! bench: config experiment_config record    # the planning benchmark
//! stream_study: config estimation_benchmark experiment_config  # merging into a stream of traffic, trial by trial
//! ```
//!
//! The rules behind the table:
//!
//! - [`record`] is a leaf: data only, no behaviour beyond parsing names.
//! - [`store`] is the only module that knows the results directory's file names and formats
//!   and its lock; it knows nothing of the plan, the runner or the report.
//! - [`experiment_config`] and [`summary`] touch no experiment file; [`report`] reads a directory
//!   through [`store`] and writes the summary files with them.
//! - Nothing imports [`experiment`] or [`shards`]. The harness never looks inside a trial (it
//!   takes the trial function as a parameter); [`trial`] knows nothing of the harness and
//!   builds a [`record::TrialOutput`].
//! - No module knows the command line: argument parsing, printing and exit codes live in the
//!   binary (`crates/mergeplan-cli/`), and the library returns typed errors.

#![warn(missing_docs)]

pub mod bench;
pub mod compare;
pub mod config;
pub mod estimation_benchmark;
pub mod experiment;
pub mod experiment_config;
pub mod paired;
pub mod record;
pub mod report;
pub mod settings;
pub mod shards;
pub mod store;
pub mod stream_study;
pub mod summary;
pub mod sweep;
pub mod switching;
pub mod trace;
pub mod trial;
