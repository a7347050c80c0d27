//! The experiment harness and its report: statistics and seeds (`stats`), the runner,
//! resume and shards with the synthetic trial (`harness`), studies run as cluster tasks
//! (`cluster`: shard records, `merge --require-complete`, through the library and the
//! binary), plots and a whole study (`plots`), and the crate's layering rules checked
//! against its `use` lines (`layering`). One test binary for the group.

mod cluster;
mod harness;
mod layering;
mod plots;
mod stats;
