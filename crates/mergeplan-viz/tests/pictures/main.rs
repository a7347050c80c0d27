//! The pictures: plots against the data they draw (`plots`), and the experiment's plots of
//! a study's directory, from a single run, combined shards and a rewritten report (`study`).
//! One test binary for the group.

mod plots;
mod study;
