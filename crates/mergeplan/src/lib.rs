//! Uncertainty-aware online merge planning: the freeway-merge POMDP of Kruse et al. solved
//! online by POMCPOW, with the trailing driver's cooperation level estimated by a particle
//! filter, the five strategies of the paper's experiment, and the experiment itself with its
//! table and plots. Built on the generic [`pomdp`] toolkit and the [`traffic`] world. The
//! `mergeplan` command line is the package's binary; this library knows nothing of it.
//!
//! # Layering
//!
//! Data flows one way, and the modules import only along it (checked against the `use`
//! lines; no module imports one that imports it back):
//!
//! ```text
//! config -> model -> estimator -> strategy -> trace -> trial        (one trial)
//! record                                                            (what a trial yields)
//! record -> plan, store -> summary -> plot -> report                (records -> aggregate -> report)
//! plan, store, report -> experiment (run, synthetic), shards        (the harness)
//! ```
//!
//! - [`record`] is a leaf: the trial spec and the rows a trial produces, no behaviour.
//! - [`store`] is the only module that knows the results directory's file names and formats
//!   (and its lock); it knows nothing of the plan, the runner or the report.
//! - [`plan`] (the `[experiment]` section, seeds, shards) is pure: no files, no threads.
//! - [`summary`] and [`plot`] are pure functions of records: they read and write no
//!   experiment files (plot writes the images it is asked for); [`report`] reads the
//!   directory through [`store`] and writes the report with them.
//! - Nothing below [`experiment`] and [`shards`] imports them; [`trial`] builds
//!   [`record::TrialOutput`] and knows nothing of the harness, which in turn never looks
//!   inside a trial (it takes the trial function as a parameter).
//! - [`config`] imports only [`plan`] of the harness (for the `[experiment]` section).

#![warn(missing_docs)]

pub mod config;
pub mod estimator;
pub mod experiment;
pub mod model;
pub mod plan;
pub mod plot;
pub mod record;
pub mod report;
pub mod shards;
pub mod store;
pub mod strategy;
pub mod summary;
pub mod trace;
pub mod trial;
