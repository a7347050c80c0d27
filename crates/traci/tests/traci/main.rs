//! The TraCI client against a stand-in server (`fake_server`, no SUMO needed) and against
//! real SUMO (`sumo`, `onramp`: skipped without SUMO unless `SUMO_REQUIRED=1`). One test
//! binary for the group; `common` finds the SUMO tools.

#[macro_use]
mod common;
mod fake_server;
mod onramp;
mod sumo;
