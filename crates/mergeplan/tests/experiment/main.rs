//! The experiment harness and its report: statistics and seeds (`stats`), the runner,
//! resume and shards with the synthetic trial (`harness`), studies run as cluster tasks
//! (`cluster`: shard records, `merge --require-complete`, through the library and the
//! binary, and `scripts/slurm-study.sh` against stand-in Slurm tools), plots and a whole
//! study (`plots`), single trials' traces and replays (`replay`), and studies from the
//! command line: `--set`, `--strategies`, extension, `compare`, `sweep` (`studies`). One
//! test binary for the group. (The crate's layering table is checked by `cargo test -p
//! tidy`.)

mod cluster;
mod harness;
mod plots;
mod replay;
mod stats;
mod studies;
