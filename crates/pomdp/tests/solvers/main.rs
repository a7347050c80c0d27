//! POMCP and POMCPOW against closed forms, hand calculations and exact counts; POMCP tree
//! reuse; randomised configurations. One test binary (linking one binary per file cost more
//! than running the tests).

#[path = "../common/mod.rs"]
mod common;
mod depth;

mod pomcp;
mod pomcpow;
mod random_configs;
mod reuse;
