//! Arbitrary bytes as numbers for one world step, one model step, one estimator update and
//! one planning step (core shared with the proptest suite).
#![no_main]

#[path = "../../crates/mergeplan/tests/robust/fuzz_props/robust_fuzz_core/mod.rs"]
mod core;

libfuzzer_sys::fuzz_target!(|data: &[u8]| core::step_numbers(data));
