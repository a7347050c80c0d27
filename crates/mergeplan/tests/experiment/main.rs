//! The experiment harness and its report: statistics and seeds (`stats`), the runner,
//! resume and shards with the synthetic trial (`harness`), plots and a whole study
//! (`plots`), and studies from the command line: `--set`, `--strategies`, extension,
//! `compare`, `sweep` (`studies`). One test binary for the group. (The crate's layering
//! table is checked by `cargo test -p tidy`.)

mod harness;
mod plots;
mod stats;
mod studies;
