//! Uncertainty-aware online merge planning: the freeway-merge POMDP of Kruse et al. solved
//! online by POMCPOW, with the trailing driver's cooperation level estimated by a particle
//! filter, the five strategies of the paper's experiment, and the experiment itself with its
//! table and plots. Built on the generic [`pomdp`] toolkit and the [`traffic`] world. The
//! `mergeplan` command line is the package's binary; this library knows nothing of it.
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
//! plan: record                              # the [experiment] section, seeds, shards
//! config: plan                              # the project configuration
//! store: record                             # the results directory: files, formats, lock
//! summary: plan record                      # the aggregate of trial records
//! estimation: record summary                # the estimation benchmark of trial records
//! plot: plan record summary                 # images of records and aggregates
//! replay: plot                              # replays of vehicles per frame (GIF, HTML)
//! report: config estimation plan plot record store summary  # a directory's summary files and plots
//! experiment: plan record report store summary  # the runner (run, synthetic)
//! shards: plan record report store summary  # combining shard directories
//! compare: plan record store summary        # two experiment directories side by side
//! sweep: compare plot record settings summary # the comparison table and plots of a sweep
//! trace:                                    # the per-step trace of one trial
//! trial: config record trace                # one trial end to end
//! playback: config plan plot record replay store trace trial  # a trial's replay files
//! bench: config plan record                 # the planning benchmark
//! ```
//!
//! The rules behind the table:
//!
//! - [`replay`] draws plain data (lanes, vehicles per frame) and knows no world or trial, so
//!   any world that lists its vehicles can be replayed; [`playback`] turns a trial into one.
//! - [`record`] is a leaf: data only, no behaviour beyond parsing names.
//! - [`store`] is the only module that knows the results directory's file names and formats
//!   and its lock; it knows nothing of the plan, the runner or the report.
//! - [`plan`], [`summary`] and [`plot`] touch no experiment file ([`plot`] writes only the
//!   images it is asked for); [`report`] reads a directory through [`store`] and writes the
//!   report with them.
//! - Nothing imports [`experiment`] or [`shards`]. The harness never looks inside a trial (it
//!   takes the trial function as a parameter); [`trial`] knows nothing of the harness and
//!   builds a [`record::TrialOutput`].
//! - No module knows the command line: argument parsing, printing and exit codes live in the
//!   binary (`crates/mergeplan-cli/`), and the library returns typed errors.

#![warn(missing_docs)]

pub mod bench;
pub mod compare;
pub mod config;
pub mod estimation;
pub mod experiment;
pub mod plan;
pub mod playback;
pub mod plot;
pub mod record;
pub mod replay;
pub mod report;
pub mod settings;
pub mod shards;
pub mod store;
pub mod summary;
pub mod sweep;
pub mod trace;
pub mod trial;
