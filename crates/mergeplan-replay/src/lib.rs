//! The replay view of a merge trial: what a person watches. [`render`] draws plain frames
//! (lanes, and vehicles as oriented rectangles with their state and estimate) as an animated
//! GIF, a self-contained HTML page or one RGB image; [`scene`] turns a trial's trace
//! ([`mergeplan::trace::TraceRow`]s) into those frames, on the road of the trial's world.
//!
//! It draws no plot and writes no results directory (that is `mergeplan-viz`, which
//! re-exports [`render`]), so the Python package can render its environment with the very
//! view `mergeplan replay` writes, without the plots.
//!
//! # Layering
//!
//! Each module (`name:`) may import the modules listed after it and nothing else of the
//! crate; rows name only modules of earlier rows (`cargo test -p tidy` checks it):
//!
//! ```text
//! render:                    # replays of vehicles per frame (GIF, HTML, RGB)
//! scene: render              # a trial's trace as frames on its road
//! ```

#![warn(missing_docs)]

pub mod render;
pub mod scene;
