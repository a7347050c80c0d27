//! The traffic side of the merge: driver models (IDM, Cooperative IDM, stochastic IDM,
//! constant speed), the merge road, the planner's point-mass model of the merge as cheap pure
//! functions ([`scene`]), and a more faithful merge world ([`world`]: per-trial driver
//! parameters, noise, actuator lag, sensor, safety layer, collisions) that reports what it
//! looks like at each instant ([`snapshot`]) and what a trial measured ([`metrics`]), all
//! configured by the validated `[scenario]`, `[world]` and `[reward]` sections ([`config`]).
//! A stream of any number of main-lane drivers has its point-mass model ([`stream`]) and a
//! world that draws, senses and measures it ([`stream_world`]).
//!
//! What this crate must not know about: planners, beliefs and the POMDP toolkit (it depends on
//! neither `pomdp` nor `mergeplan`), files, and the command line (configuration comes in as
//! TOML text or structs; traces are returned as strings).
//!
//! # Layering
//!
//! Each module imports only the modules after its colon (checked by `cargo test -p tidy`);
//! `scene` (the planner's model) is pure, and `snapshot` / `metrics` know nothing of the world,
//! so another world that fills in snapshots is measured by the same code:
//!
//! ```text
//! error:
//! geometry:
//! rng:
//! idm: error
//! sidm: error
//! road: error
//! vehicle: road
//! cidm: idm vehicle
//! accel_lane: idm vehicle                               # an acceleration lane's end, gap acceptance
//! config: error idm road sidm vehicle
//! switch: config                                        # a driver who changes its mind
//! scene: accel_lane cidm config error idm road vehicle  # the planner's point-mass model
//! stream: cidm idm scene vehicle                        # the point-mass model of a stream of cars
//! stream_world: cidm idm scene stream vehicle           # traffic drawn, sensed and measured
//! sensor: accel_lane config road scene vehicle
//! snapshot: cidm vehicle                                # one instant of any world
//! metrics: accel_lane road snapshot vehicle            # fed snapshots and rewards only
//! sim: metrics sensor snapshot                          # the world interface a trial loop drives
//! episode: accel_lane config metrics sensor sim snapshot # a trial's bookkeeping, shared by the worlds
//! world: cidm config episode error geometry idm metrics rng road scene sensor sidm sim snapshot switch vehicle
//! ego: config scene sensor sidm sim
//! ```

#![warn(missing_docs)]

pub mod accel_lane;
pub mod cidm;
pub mod config;
pub mod ego;
pub mod episode;
pub mod error;
pub mod geometry;
pub mod idm;
pub mod metrics;
pub mod rng;
pub mod road;
pub mod scene;
pub mod sensor;
pub mod sidm;
pub mod sim;
pub mod snapshot;
pub mod stream;
pub mod stream_world;
pub mod switch;
pub mod vehicle;
pub mod world;

pub use config::{RewardConfig, ScenarioConfig, TrafficConfig, WorldConfig, WorldKind};
pub use error::TrafficConfigError;
pub use sim::{EgoCommand, Sim, StepResult};
pub use world::World;
