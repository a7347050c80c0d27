//! The merge world in Eclipse SUMO, an independent world to judge the planner against
//! drivers it did not write: the road of the `[scenario]` on an on-ramp with an acceleration
//! lane, the ego driven by the strategy over TraCI, the trailing driver a SUMO vehicle type
//! drawn per trial from a configured population (car-following model and parameters,
//! `lcCooperative` = the trial's c, `sigma`, speed factor), behind the trial loop's world
//! interface [`traffic::sim::Sim`] ([`SumoWorld`]).
//!
//! - [`config`]: the `[sumo]` section ([`SumoSection`]).
//! - [`network`]: the SUMO road built by netconvert (cached), the map from SUMO's lane
//!   positions to path coordinates (merge point `s = 0` at the start of the acceleration
//!   lane), poses for the sensor, the lanes for drawing the road.
//! - [`driver`]: the population draw and the vehicle type of one trial's driver.
//! - [`session`]: one SUMO process per thread, reused with `load` per trial.
//! - [`world`]: the trial itself ([`SumoWorldSetup`], [`SumoWorld`]).
//!
//! It depends on `traffic` (the interface, the sensor, the metrics) and `traci` (the SUMO
//! client); `traffic` knows nothing of SUMO.
//!
//! # Layering
//!
//! Each module imports only the modules after its colon (checked by `cargo test -p tidy`):
//!
//! ```text
//! error:                                   # what can go wrong, with the field or the SUMO step
//! config: error                            # the [sumo] section
//! driver: config                           # the population draw, one trial's vehicle type
//! network: config error                    # the road (netconvert), lane positions -> path coordinates
//! session: error network                   # one SUMO process per thread, load per trial
//! world: config driver error network session  # one trial behind traffic's world interface
//! ```

#![warn(missing_docs)]

pub mod config;
pub mod driver;
pub mod error;
pub mod network;
pub mod session;
pub mod world;

pub use config::{DriverType, Param, StepMethod, SumoSection};
pub use error::{Error, SumoConfigError};
pub use session::{Session, remove_session_dirs, with_thread_session};
pub use world::{SumoWorld, SumoWorldSetup, TrailingPoint, run_without_ego};
