//! The experiment harness and its report: statistics and seeds (`stats`), the runner,
//! resume and shards with the synthetic trial (`harness`), and a whole study (`study`).
//! What runs through the `mergeplan` binary is tested in its crate, `crates/mergeplan-cli`;
//! the plots in theirs, `crates/mergeplan-viz`. One test binary for the group. (The crate's
//! layering table is checked by `cargo test -p tidy`.)

mod harness;
mod stats;
mod study;
