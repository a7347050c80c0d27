//! The pictures of the merge study, on the study's records ([`mergeplan`]): the experiment's
//! plots ([`plot`], with [`plot::ExperimentPlots`] as the [`mergeplan::report::DrawPlots`]
//! a study hands its directory to), a sweep's plots ([`sweep_plot`]), and replays of a
//! trial as an animated GIF and a self-contained HTML page ([`trial_replay`] writes them,
//! with the replay view of `mergeplan-replay`, re-exported as [`render`]). The study and the
//! planner know nothing of this crate.
//!
//! # Layering
//!
//! Each module (`name:`) may import the modules listed after it and nothing else of the
//! crate; rows name only modules of earlier rows (`cargo test -p tidy` checks it):
//!
//! ```text
//! plot:                      # images of records and aggregates, the experiment's plots
//! trial_replay: plot         # a trial's replay files
//! sweep_plot: plot           # a sweep's plots
//! ```
//!
//! [`render`] draws plain data (lanes, vehicles per frame) and knows no world or trial, so
//! any world that lists its vehicles can be replayed.

#![warn(missing_docs)]

pub mod plot;
pub mod sweep_plot;
pub mod trial_replay;

/// The replay view's renderer, from `mergeplan-replay` (where the Python package shares it).
pub use mergeplan_replay::render;
