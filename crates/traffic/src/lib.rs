//! Driver models (IDM, Cooperative IDM, stochastic IDM, constant speed), the merge road
//! (straight main lane, arc-length-parameterised merge curve, projection onto the main
//! lane), the planner's point-mass model of the merge as cheap pure functions, and a more
//! faithful merge world simulator (driver-parameter draws, noise, actuator lag, sensor,
//! safety layer, collision checks) with per-trial metrics and a validated TOML
//! configuration of the `[scenario]`, `[world]` and `[reward]` sections.

#![warn(missing_docs)]

pub mod cidm;
pub mod config;
pub mod ego;
pub mod error;
pub mod geometry;
pub mod idm;
pub mod metrics;
pub mod rng;
pub mod road;
pub mod scene;
pub mod sensor;
pub mod sidm;
pub mod vehicle;
pub mod world;

pub use config::{RewardConfig, ScenarioConfig, TrafficConfig, WorldConfig};
pub use error::ConfigError;
pub use world::{EgoCommand, World};
