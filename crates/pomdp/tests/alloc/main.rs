//! Allocation counts: warmed-up planning calls, POMCP tree reuse and bootstrap-filter updates
//! must not allocate in their loops. The binary of its own installs a counting global
//! allocator (`counting`), which the other test binaries do not need.

#[path = "../common/mod.rs"]
mod common;
mod counting;

mod particle;
mod reuse;
mod solvers;
