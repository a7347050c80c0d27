//! A small TraCI client for [Eclipse SUMO](https://eclipse.dev/sumo/), over
//! `std::net::TcpStream`: it finds the `sumo` binary (`SUMO_HOME` or `PATH`), starts it
//! without GUI on a free local port with a seed and a step length, connects, refuses a SUMO
//! other than the tested release ([`TESTED_SUMO`], TraCI API [`TESTED_API`]), steps the
//! simulation, reloads it in the same process, and reads and drives vehicles (insert, state,
//! speed or acceleration commands with SUMO's checks switched off or on, lane changes,
//! vehicle type parameters, collisions, subscriptions). Every request has a timeout, so a
//! hung or dead SUMO is an [`Error`], and dropping a [`Sumo`] kills its process.
//!
//! It is a transport and nothing more: it knows nothing of merging, planning, path
//! coordinates or the project's world, and must not. [`onramp`] writes SUMO plain-XML road
//! networks (a main road with an on-ramp and an acceleration lane) from lengths and angles;
//! [`routes`] writes vehicle types and routes. Which SUMO position means what for a planner
//! is decided by its user.
//!
//! ```no_run
//! use traci::{NewVehicle, SimulationSetup, Sumo, SumoConfig};
//!
//! let mut setup = SimulationSetup::new("road.net.xml");
//! setup.route_files.push("types.rou.xml".into());
//! setup.seed = 7;
//! let mut sumo = Sumo::start(&SumoConfig::new(setup))?;
//! sumo.vehicle().add(&NewVehicle::new("ego", "main", "car").speed(20.0))?;
//! sumo.step()?;
//! let (x, y) = sumo.vehicle().position("ego")?;
//! sumo.vehicle().set_speed("ego", 15.0)?;
//! sumo.step()?;
//! sumo.close()?;
//! # Ok::<(), traci::Error>(())
//! ```
//!
//! # Layering
//!
//! Each module imports only the modules after its colon (checked by `cargo test -p tidy`):
//!
//! ```text
//! error:
//! wire: error                    # the byte format
//! connection: error wire         # one TCP connection, requests and replies
//! process: connection error wire # finding, starting and stopping SUMO
//! api: error process wire        # typed commands
//! onramp: error                  # network files
//! routes: error                  # route files
//! ```

#![warn(missing_docs)]

mod api;
mod connection;
pub mod error;
pub mod onramp;
mod process;
pub mod routes;
pub mod wire;

pub use api::{
    Collision, LaneChangeMode, Lanes, Leader, NewVehicle, Routes, Simulation, SpeedMode, TypeParam,
    VehicleTypes, Vehicles, var,
};
pub use error::{Error, INSTALL_HINT, Result, WireError};
pub use process::{SimulationSetup, Sumo, SumoConfig, TESTED_API, TESTED_SUMO, find_program};
pub use wire::{SubscriptionResult, Value};
