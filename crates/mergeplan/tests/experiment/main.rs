//! The experiment harness and its report: statistics and seeds (`stats`), the runner,
//! resume and shards with the synthetic trial (`harness`), plots and a whole study
//! (`plots`), and the crate's layering rules checked against its `use` lines (`layering`).
//! One test binary for the group.

mod harness;
mod layering;
mod plots;
mod stats;
