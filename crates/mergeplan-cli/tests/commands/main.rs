//! The `mergeplan` command through the built binary: bad input and exit codes (`cli`),
//! trials that fail at run time (`failing`), SIGKILL and resume (`kill`), studies run as
//! cluster tasks (`cluster`: shard records, `merge --require-complete`, through the library
//! and the binary, and `scripts/slurm-study.sh` against stand-in Slurm tools), single
//! trials' traces and replays (`replay`), and studies from the command line: `--set`,
//! `--strategies`, extension, `compare`, `sweep` (`studies`). One test binary for the group.

mod cli;
mod cluster;
mod failing;
mod kill;
mod replay;
mod studies;
