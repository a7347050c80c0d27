//! Python bindings of the merge planner and its world (the `mergeplan` Python package,
//! built by maturin from `pyproject.toml` beside this crate's `Cargo.toml`): the built-in
//! world one planner step at a time for a gymnasium environment ([`env`]), drawn with the
//! replay view ([`view`]), many of them stepped together for gymnasium's vector API
//! ([`vector`]), one trial as `mergeplan run` runs it ([`trial`]), a study as `mergeplan
//! experiment` runs it ([`study`]), and the agent and its estimator on observations supplied
//! from outside ([`planner`], [`estimator`]). The modules are plain Rust, tested by
//! `cargo test` without Python; the bindings themselves ([`python`]) are compiled only with
//! the `python` feature, which maturin turns on, so the workspace's build and tests never
//! need a Python interpreter or its headers. It knows no plot (only the replay view of
//! `mergeplan-replay`), no SUMO process and no command line; the configuration is `mergeplan::config::Config::load`, the command's own.
//!
//! # Layering
//!
//! ```text
//! env:                            # the built-in world one planner step at a time
//! view: env                       # the environment drawn as the replay draws a trial
//! vector: env                     # many worlds stepped together, with autoreset
//! estimator: env                  # the learned agent's estimator on supplied observations
//! trial:                          # one trial as `mergeplan run` runs it, as columns
//! study:                          # a study as `mergeplan experiment` runs it, no plots
//! planner: env                    # the agent on observations supplied from outside
//! python: env view vector estimator planner trial study  # the bindings (feature `python`)
//! ```

#![warn(missing_docs)]

pub mod env;
pub mod estimator;
pub mod planner;
#[cfg(feature = "python")]
pub mod python;
pub mod study;
pub mod trial;
pub mod vector;
pub mod view;
