//! Arbitrary bytes as a configuration file: an error with a message, or a configuration
//! that validates and round-trips (core shared with the proptest suite).
#![no_main]

#[path = "../../crates/mergeplan/tests/robust/fuzz_props/robust_fuzz_core/mod.rs"]
mod core;

libfuzzer_sys::fuzz_target!(|data: &[u8]| core::config_bytes(data));
