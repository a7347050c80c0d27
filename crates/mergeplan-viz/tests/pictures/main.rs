//! The pictures: plots against the data they draw (`plots`; the estimate over all trials,
//! `estimation`; the headline rates as bars, `rates`; a sweep's plots, `sweep`), and the
//! experiment's plots of a study's directory, from a single run, combined shards and a
//! rewritten report (`study`), all read back from their SVG (`svg`). One test binary for the
//! group.

mod estimation;
mod plots;
mod rates;
mod study;
mod svg;
mod sweep;
