//! The integration tests of the traffic crate, as one test binary (one link instead of one
//! per file). Each module is one topic; `cargo test -p traffic --test traffic MODULE::`
//! runs one of them.

mod conflict;
mod lead_overtakes;
mod props;
mod robust_config;
mod robust_world;
mod world;
