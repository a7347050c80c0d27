//! The merge world in SUMO ([`SumoWorld`]), behind the trial loop's world interface
//! ([`traffic::sim::Sim`]).
//!
//! One trial:
//! 1. From the trial seed's streams ([`TrialStreams`]): the trailing driver T from the
//!    population (parameter stream, [`DrawnDriver::draw`]), the initial scene from the
//!    scenario exactly as the built-in world draws it (jitter stream,
//!    [`sample_initial_scene`]; L at T's own equilibrium gap), SUMO's `--seed` (the first
//!    draw of the world stream).
//! 2. The route file of the trial (types of E, T, L; the two routes) in the session's
//!    directory; with `sumo.replay`, the trial without the ego first (L and T only, for the
//!    whole `world.max_time`), recording T's speed at every step.
//! 3. The trial: L, T and E inserted in that order (T's random stream does not depend on
//!    the ego, which comes last) with `moveTo`, which places each at once where the scene
//!    says at its speed (SUMO's own insertion would delay a car its driver model finds too
//!    close), so the state before SUMO's first step is the scene's; then the loop.
//!
//! Each SUMO step (`sumo.step_length`, `world.dt` by default; a planner step is
//! `world.planner_dt / step` of them), on the state at its start, as the built-in world:
//! - *a driver who changes its mind* (`world.cooperation_switch`): the built-in world's
//!   [`CooperationProcess`] on the trial's `switch` stream (so a trial seed switches at the
//!   same threshold in both worlds), stepped with the ego's time to the merge point; on a
//!   switch T's `lcCooperative` is set over TraCI, with `lcCooperativeSpeed` and
//!   `lcCooperativeRoundabout`, which SUMO derives from it once, when the vehicle is created
//!   (unless the driver type sets them): it is `lcCooperativeSpeed` that weighs a follower's
//!   speed advice for a car that wants into its lane, so `lcCooperative` alone changes
//!   nothing T does here (measured). A switch at the first step gives T's speeds of a driver
//!   with the new value from the start, bit for bit (tested);
//! - *safety layer* (`safety_layer`): with the E-T centre distance below `d_safety` while
//!   the ego is in T's lane (after its lane change; beside T before that, T passing it is no
//!   conflict: SUMO's lane-change model keeps the ego there until the gap is safe), the
//!   vehicle behind in path order (E on a tie) brakes at `b_hard` or harder; T only while
//!   it closes in on the ego (faster than the ego ahead of it: a finite TTC), since behind
//!   an ego that pulls away SUMO's driver needs no braking and decides for itself how it
//!   reacts. For E the world's own command does it; T is commanded `v - b_hard dt` with
//!   SUMO's safe-speed check kept (so its own harder braking wins) and its deceleration
//!   bound off, and handed back to its driver when the layer releases;
//! - *ego*: the strategy's command, the actuator lag and the speed update of the built-in
//!   world (`v' = max(0, v + a dt)` with the actual acceleration `a` at the start), set as
//!   its speed with every SUMO check off (speed mode 32); SUMO moves it (`x' = x + v' dt`
//!   with SUMO's Euler, or ballistic) and detects collisions. On the acceleration lane its
//!   end is a wall ([`traffic::accel_lane`]): the lane-end guard brakes the ego as a last
//!   resort ([`AccelerationLane::guard_decel`], through the same lag) and its speed is
//!   capped so that the step never carries its front past the end;
//! - *lateral*: SUMO's lane-change model moves the ego from the acceleration lane onto the
//!   main lane (strategic changes only, respecting the gaps of others: lane-change mode
//!   513). That is where SUMO's cooperation lives: a main-lane driver gives way (by its
//!   `lcCooperative`) to a car that *wants* to change into its lane. The strategies
//!   command only the longitudinal motion (the paper's action is jerk). Nothing else moves
//!   the ego across: one that gets no gap stands at the lane's end (a failed merge) until
//!   SUMO finds one;
//! - *L* drives at its initial speed (speed mode 32, no lane changes); *T* is SUMO's driver;
//! - collisions: SUMO's (`--collision.action warn`, checked on junctions, only physical
//!   contact: `--collision.mingap-factor 0`), read whenever two cars are within 10 m, and the
//!   built-in world's footprint overlap (which also sees cars side by side).
//!
//! With a switch in the trial (and `sumo.counterfactual`), once it has ended the world runs
//! it again without the switch: the same driver, start and SUMO seed, the ego under the
//! commands it had at every step (open loop; the world's own safety layer and lane-end guard
//! still act on the state). T's speeds in the two runs are equal up to the switch (tested
//! bit for bit); T's behaviour *changed* when they differ by more than
//! `world.cooperation_switch.behaviour_threshold` at some step after it
//! (`DriverTruth::behaviour_changed`, the largest difference `switch_speed_difference`). A cooperative SUMO driver that would not
//! have given way anyway does not change by a switch to 0.
//!
//! The trial ends as the built-in one ([`traffic::episode::termination`]): at a collision
//! (`world.terminate_on_collision`), once the ego has been in T's lane (since its lane
//! change) for `world.observe_after_merge` and is `world.end_past_merge` past the merge
//! point, or at `world.max_time`. T's hard brakes are judged against the no-ego replay
//! (`Snapshot::trailing_accel_free`), and what SUMO warned of during the trial is kept
//! ([`Sim::warnings`]).
//!
//! The snapshot's `decision` is SUMO's T seen from outside: `Yield` while T drives more than
//! `sumo.gave_way_threshold` below its no-ego replay, `NoYield` otherwise (and always without
//! the replay). Observations go through the project's sensor ([`Sensor::observe_on`], the
//! same noise and draws as the built-in world) with poses on the SUMO road.

use std::path::PathBuf;
use std::time::Duration;

use bounds::{Interval, check};
use rand::Rng;
use rand_xoshiro::Xoshiro256PlusPlus;
use traci::routes::{Route, VehicleType, write_routes};
use traci::{
    LaneChangeMode, NewVehicle, SimulationSetup, SpeedMode, SubscriptionResult, Sumo, Value, var,
};
use traffic::accel_lane::AccelerationLane;
use traffic::cidm::{YieldDecision, ttm};
use traffic::config::{SafetyConfig, TrafficConfig};
use traffic::episode::{Episode, step_limit};
use traffic::geometry::Rect;
use traffic::metrics::{Termination, TrialMetrics, projected_ttc};
use traffic::rng::TrialStreams;
use traffic::road::Lane;
use traffic::scene::Scene;
use traffic::sensor::{Observation, Sensor};
use traffic::sim::{DriverTruth, EgoCommand, Sim, StepResult};
use traffic::snapshot::Snapshot;
use traffic::switch::CooperationProcess;
use traffic::vehicle::{VehicleId, VehicleState};
use traffic::world::{ego_acceleration, sample_initial_scene};

use crate::config::{StepMethod, SumoSection};
use crate::driver::DrawnDriver;
use crate::error::{Error, SumoConfigError};
use crate::network::{LaneMap, Network, OnRampNumbers, SumoRoad, lanes};
use crate::session::Session;

/// SUMO ids of the three vehicles.
pub mod ids {
    /// The ego.
    pub const EGO: &str = "ego";
    /// The trailing driver.
    pub const TRAILING: &str = "trailing";
    /// The lead car.
    pub const LEAD: &str = "lead";
}

/// The ego's lane-change mode: strategic changes (the acceleration lane ends) that respect
/// the gaps of others, and nothing else (no cooperative, speed-gain or keep-right changes).
pub const EGO_LANE_CHANGE_MODE: LaneChangeMode = LaneChangeMode(1 | 512);

/// T's speed mode while the safety layer brakes it: safe speed, right of way and red lights
/// kept; the acceleration and deceleration bounds off (`b_hard` may exceed its `decel`).
const LAYER_SPEED_MODE: SpeedMode =
    SpeedMode(SpeedMode::SAFE_SPEED | SpeedMode::RIGHT_OF_WAY | SpeedMode::RED_LIGHT);

/// The lane-change parameters that default to `lcCooperative` when a vehicle type is read,
/// and so follow it when the type does not set them: SUMO copies them once, at the vehicle's
/// creation, and setting `lcCooperative` later changes neither. `lcCooperativeSpeed` is the
/// one that weighs a follower's speed advice for a car that wants into its lane, i.e. whether
/// T gives way; without it a switch of `lcCooperative` alone changes nothing T does here.
const FOLLOWS_LC_COOPERATIVE: [&str; 2] = ["lcCooperativeSpeed", "lcCooperativeRoundabout"];

/// Two cars closer than this (centres, m) may touch: SUMO's collision list is read.
const COLLISION_QUERY_DISTANCE: f64 = 10.0;

/// The variables read of each vehicle every step (one subscription each).
const SUBSCRIBED: [u8; 5] = [
    var::LANE_ID,
    var::LANE_POSITION,
    var::POSITION,
    var::SPEED,
    var::ACCELERATION,
];

/// A configuration checked for the SUMO world, with its network built: what every trial of
/// it shares.
#[derive(Debug, Clone)]
pub struct SumoWorldSetup {
    traffic: TrafficConfig,
    sumo: SumoSection,
    network: Network,
    road: SumoRoad,
    work_dir: PathBuf,
    step: f64,
    substeps: usize,
}

impl SumoWorldSetup {
    /// Checks `traffic` and `sumo` together, without SUMO: what [`SumoWorldSetup::new`]
    /// checks before it builds the network. Returns SUMO's step and the planner step's
    /// number of SUMO steps.
    ///
    /// Beyond each section's own checks: the ego must start on the ramp
    /// (`scenario.ego.distance_to_merge` + its jitter + half a length within
    /// `scenario.road.merge_length`), every driver's desired speed must exceed T's fastest
    /// start (SUMO refuses to insert a car above it), SUMO's step must divide the planner's.
    pub fn check(
        traffic: &TrafficConfig,
        sumo: &SumoSection,
    ) -> Result<(f64, usize), SumoConfigError> {
        sumo.validate()?;
        for (i, d) in sumo.drivers.iter().enumerate() {
            for k in d.attrs.keys() {
                if crate::driver::RESERVED_ATTRS.contains(&k.as_str()) {
                    return Err(SumoConfigError::Inconsistent {
                        field: format!("sumo.drivers[{i}].attrs.{k}"),
                        value: k.clone(),
                        reason: "set by its own key or by the world; remove it from attrs".into(),
                    });
                }
            }
        }
        let sc = &traffic.scenario;
        let w = &traffic.world;
        let start = sc.ego.distance_to_merge + sc.jitter.ego_position + sc.vehicle.length / 2.0;
        if start > sc.road.merge_length - 1.0 {
            return Err(SumoConfigError::Inconsistent {
                field: "scenario.ego.distance_to_merge".into(),
                value: sc.ego.distance_to_merge.to_string(),
                reason: format!(
                    "the SUMO world starts the ego on the ramp: distance_to_merge + \
                     jitter.ego_position + length / 2 = {start} must be at most \
                     scenario.road.merge_length - 1 = {}",
                    sc.road.merge_length - 1.0
                ),
            });
        }
        let v_t_max = sc.trailing.speed + sc.jitter.trailing_speed;
        for (i, d) in sumo.drivers.iter().enumerate() {
            let slowest = d
                .max_speed
                .min()
                .min(d.speed_factor.min() * sumo.speed_limit);
            if slowest <= v_t_max {
                return Err(SumoConfigError::Inconsistent {
                    field: format!("sumo.drivers[{i}].max_speed"),
                    value: format!("{:?}", d.max_speed),
                    reason: format!(
                        "the lowest desired speed min(max_speed, speed_factor * \
                         sumo.speed_limit) = {slowest} must exceed the trailing car's \
                         fastest start scenario.trailing.speed + jitter.trailing_speed = \
                         {v_t_max}"
                    ),
                });
            }
        }
        let step = sumo.step_length.unwrap_or(w.dt);
        let ratio = w.planner_dt / step;
        if (ratio - ratio.round()).abs() > 1e-9 * ratio || ratio.round() < 1.0 {
            return Err(SumoConfigError::Inconsistent {
                field: "sumo.step_length".into(),
                value: step.to_string(),
                reason: format!(
                    "must divide world.planner_dt = {} into a whole number of steps",
                    w.planner_dt
                ),
            });
        }
        Ok((step, ratio.round() as usize))
    }

    /// Checks `traffic` and `sumo` together ([`SumoWorldSetup::check`]) and builds (or
    /// finds in the cache) the network.
    pub fn new(traffic: &TrafficConfig, sumo: &SumoSection) -> Result<Self, Error> {
        traffic
            .validate()
            .map_err(|e| Error::Setup(e.to_string()))?;
        let (step, substeps) = Self::check(traffic, sumo)?;
        let sc = &traffic.scenario;
        let w = &traffic.world;
        let work_dir = sumo
            .work_dir
            .clone()
            .unwrap_or_else(crate::session::default_work_dir);
        let numbers = OnRampNumbers::new(sc, sumo, w.max_time);
        let network = Network::build(&numbers, &work_dir, sumo.netconvert.as_deref())?;
        Ok(SumoWorldSetup {
            traffic: *traffic,
            sumo: sumo.clone(),
            network,
            road: SumoRoad::new(sc, sumo)?,
            work_dir,
            step,
            substeps,
        })
    }

    /// Checks that the `sumo` binary is there (the configured one, else through `SUMO_HOME`
    /// or `PATH`), so that a run without SUMO stops before its first trial with one line
    /// saying how to install it. The network, and with it netconvert, was checked by
    /// [`SumoWorldSetup::new`].
    pub fn preflight(&self) -> Result<(), Error> {
        match &self.sumo.binary {
            Some(p) if p.is_file() => Ok(()),
            Some(p) => Err(Error::Setup(format!(
                "sumo.binary = {} does not exist; {}",
                p.display(),
                traci::INSTALL_HINT
            ))),
            None => traci::find_program("sumo")
                .map(|_| ())
                .map_err(Error::sumo("finding sumo")),
        }
    }

    /// The work directory (networks, sessions).
    pub fn work_dir(&self) -> &std::path::Path {
        &self.work_dir
    }

    /// The network.
    pub fn network(&self) -> &Network {
        &self.network
    }

    /// SUMO's step, s.
    pub fn step_length(&self) -> f64 {
        self.step
    }

    /// The traffic sections.
    pub fn traffic(&self) -> &TrafficConfig {
        &self.traffic
    }

    /// The `[sumo]` section.
    pub fn sumo(&self) -> &SumoSection {
        &self.sumo
    }

    fn simulation(&self, route_file: PathBuf, seed: u32) -> SimulationSetup {
        let mut s = SimulationSetup::new(&self.network.net_file);
        s.route_files.push(route_file);
        s.step_length = self.step;
        s.seed = seed;
        s.extra_args = [
            "--collision.action",
            "warn",
            "--collision.check-junctions",
            "true",
            "--collision.mingap-factor",
            "0",
            "--time-to-teleport",
            "-1",
            "--step-method.ballistic",
            if self.sumo.step_method == StepMethod::Ballistic {
                "true"
            } else {
                "false"
            },
        ]
        .map(String::from)
        .to_vec();
        s
    }

    fn timeout(&self) -> Duration {
        Duration::from_secs_f64(self.sumo.timeout)
    }

    /// Vehicle length, m (all three cars).
    fn length(&self) -> f64 {
        self.traffic.scenario.vehicle.length
    }

    /// SUMO steps of a whole trial (`world.max_time`).
    pub fn max_steps(&self) -> u64 {
        step_limit(self.traffic.world.max_time, self.step)
    }

    /// Writes the route file of a trial with trailing driver `driver` into the session's
    /// directory (types of E, T, L; the two routes) and returns the simulation to load.
    fn trial_files(
        &self,
        session: &Session,
        driver: &DrawnDriver,
        seed: u32,
    ) -> Result<SimulationSetup, Error> {
        let route_file = session.dir().join("trial.rou.xml");
        let sc = &self.traffic.scenario;
        let (length, width) = (sc.vehicle.length, sc.vehicle.width);
        let plain = |id: &str| {
            VehicleType::new(id)
                .attr("length", length)
                .attr("width", width)
                .attr("speedDev", 0)
                // Their speeds are set over TraCI: the type's limits must not refuse them
                // (SUMO refuses a departure above speedFactor times the speed limit).
                .attr("maxSpeed", 100)
                .attr("speedFactor", 3)
        };
        let numbers = &self.network.numbers.0;
        write_routes(
            &route_file,
            &[
                plain("ego_type"),
                plain("lead_type"),
                driver.vtype("driver_type", length, width),
            ],
            &[
                Route::new("main", &numbers.main_route()),
                Route::new("ramp", &numbers.ramp_route()),
            ],
        )
        .map_err(Error::sumo("writing the route file"))?;
        Ok(self.simulation(route_file, seed))
    }

    /// Loads `sim` into the session's SUMO and returns the network's lane map.
    fn load(&self, session: &mut Session, sim: &SimulationSetup) -> Result<LaneMap, Error> {
        session.load(sim, self.sumo.binary.as_deref(), self.timeout())?;
        session.lane_map(&self.network.net_file)
    }
}

/// T's path coordinate (centre, m) and speed (m/s) at one SUMO step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrailingPoint {
    /// Path coordinate of its centre, m.
    pub s: f64,
    /// Speed, m/s.
    pub v: f64,
}

/// Runs L and T of `scene` without the ego for `steps` SUMO steps (fewer if T leaves the
/// network) and returns T at the start and after every step.
fn no_ego(
    session: &mut Session,
    setup: &SumoWorldSetup,
    sim: &SimulationSetup,
    scene: &Scene,
    steps: u64,
) -> Result<Vec<TrailingPoint>, Error> {
    let lanes = setup.load(session, sim)?;
    let half = setup.length() / 2.0;
    let sumo = session.sumo()?;
    insert(sumo, &lanes, scene, setup.length(), false)?;
    let mut out = Vec::with_capacity(steps as usize + 1);
    out.push(TrailingPoint {
        s: scene.trailing.s,
        v: scene.trailing.v,
    });
    sumo.vehicle()
        .subscribe(
            ids::TRAILING,
            &[var::LANE_ID, var::LANE_POSITION, var::SPEED],
        )
        .map_err(Error::sumo("subscribing in the run without the ego"))?;
    for _ in 0..steps {
        let subs = sumo
            .step()
            .map_err(Error::sumo("stepping the run without the ego"))?;
        let Some(r) = subs.iter().find(|r| r.object == ids::TRAILING) else {
            break;
        };
        let get = |v: u8| {
            r.values
                .iter()
                .find(|(id, _)| *id == v)
                .and_then(|(_, x)| x.as_ref().ok())
        };
        let (Some(Value::String(lane)), Some(Value::Double(p)), Some(Value::Double(v))) =
            (get(var::LANE_ID), get(var::LANE_POSITION), get(var::SPEED))
        else {
            break;
        };
        out.push(TrailingPoint {
            s: lanes.front_s(lane, *p)? - half,
            v: *v,
        });
    }
    Ok(out)
}

/// The trial of `driver` and `scene` (as [`SumoWorld::with_initial`] would start it)
/// without the ego: L at its constant speed and T, SUMO's driver, for the whole
/// `world.max_time`; T's path coordinate and speed at the start and after every SUMO step.
/// The replay behind `gave_way`, and a way to compare SUMO's driver with a model.
pub fn run_without_ego(
    session: &mut Session,
    setup: &SumoWorldSetup,
    driver: &DrawnDriver,
    scene: &Scene,
    sumo_seed: u32,
) -> Result<Vec<TrailingPoint>, Error> {
    let sim = setup.trial_files(session, driver, sumo_seed)?;
    let r = no_ego(session, setup, &sim, scene, setup.max_steps());
    if r.is_err() {
        session.mark_broken();
    }
    r
}

/// One vehicle as SUMO reports it after a step.
#[derive(Debug, Clone, PartialEq)]
struct Raw {
    lane: String,
    lane_pos: f64,
    x: f64,
    y: f64,
    v: f64,
    a: f64,
}

impl Raw {
    fn from_subscription(r: &SubscriptionResult) -> Result<Raw, Error> {
        let get = |v: u8| -> Result<&Value, Error> {
            match r.values.iter().find(|(id, _)| *id == v) {
                Some((_, Ok(val))) => Ok(val),
                Some((_, Err(msg))) => Err(Error::Setup(format!(
                    "SUMO could not read variable {v:#04x} of {}: {msg}",
                    r.object
                ))),
                None => Err(Error::Setup(format!(
                    "no variable {v:#04x} of {} in the subscription",
                    r.object
                ))),
            }
        };
        let num = |v: u8| -> Result<f64, Error> {
            match get(v)? {
                Value::Double(x) => Ok(*x),
                other => Err(Error::Setup(format!("variable {v:#04x}: {other:?}"))),
            }
        };
        let lane = match get(var::LANE_ID)? {
            Value::String(s) => s.clone(),
            other => return Err(Error::Setup(format!("lane id: {other:?}"))),
        };
        let (x, y) = match get(var::POSITION)? {
            Value::Position2D { x, y } | Value::Position3D { x, y, .. } => (*x, *y),
            other => return Err(Error::Setup(format!("position: {other:?}"))),
        };
        Ok(Raw {
            lane,
            lane_pos: num(var::LANE_POSITION)?,
            x,
            y,
            v: num(var::SPEED)?,
            a: num(var::ACCELERATION)?,
        })
    }
}

/// The SUMO world of one trial, running in a [`Session`]'s SUMO.
pub struct SumoWorld<'s> {
    session: &'s mut Session,
    setup: SumoWorldSetup,
    lanes: LaneMap,
    /// The acceleration lane, if the road has one (where E and T are in conflict).
    accel_lane: Option<AccelerationLane>,
    sensor: Sensor,
    rng_sensor: Xoshiro256PlusPlus,
    driver: DrawnDriver,
    truth: DriverTruth,
    replay: Option<Vec<f64>>,
    snap: Snapshot,
    episode: Episode,
    t_braked: bool,
    t_braked_once: bool,
    speed_loss: f64,
    fronts: [(f64, f64); 3],
    warnings: Vec<String>,
    /// How T's `lcCooperative` moves during the trial (`world.cooperation_switch`).
    cooperation: CooperationProcess,
    /// The world step at whose start T first changed its mind.
    switch_step: Option<usize>,
    /// T's speed at the start and after every SUMO step.
    trailing_v: Vec<f64>,
    /// The run without the switch, while it is still to come.
    counterfactual: Option<Counterfactual>,
    /// T's speed in the run without the switch, once it ran.
    counterfactual_v: Option<Vec<f64>>,
}

/// What the run of a trial without its switch needs: the trial's start, and the ego's
/// command at every SUMO step of the trial (replayed open loop, so that any difference in
/// what T does comes from the switch alone).
#[derive(Debug, Clone)]
struct Counterfactual {
    driver: DrawnDriver,
    scene: Scene,
    streams: TrialStreams,
    commands: Vec<EgoCommand>,
}

impl std::fmt::Debug for SumoWorld<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SumoWorld")
            .field("driver", &self.driver)
            .field("steps", &self.episode.steps())
            .field("snapshot", &self.snap)
            .finish_non_exhaustive()
    }
}

/// What the world itself did in a step, which SUMO's report of the vehicles does not say.
#[derive(Clone, Copy)]
struct StepFacts {
    /// The ego's actual and commanded acceleration.
    ego_a: f64,
    ego_a_cmd: f64,
    /// The vehicle the safety layer braked.
    safety: Option<VehicleId>,
    /// T against its no-ego replay (`None` without the replay).
    decision: Option<YieldDecision>,
    /// T's acceleration in the replay (0 without it).
    trailing_accel_free: f64,
}

/// A SUMO step's record of the three vehicles.
struct Three {
    ego: Raw,
    trailing: Raw,
    lead: Raw,
}

impl<'s> SumoWorld<'s> {
    /// The trial with cooperation level `c` (T's `lcCooperative`) and trial seed `seed` in
    /// `session`'s SUMO.
    pub fn new(
        session: &'s mut Session,
        setup: &SumoWorldSetup,
        c: f64,
        seed: u64,
    ) -> Result<Self, Error> {
        check("c", c, Interval::closed(0.0, 1.0)).map_err(SumoConfigError::from)?;
        let mut streams = TrialStreams::new(seed);
        let driver = DrawnDriver::draw(&setup.sumo.drivers, c, &mut streams.params);
        let gap_model = driver.gap_model(setup.sumo.speed_limit);
        let scene = sample_initial_scene(&setup.traffic.scenario, &gap_model, &mut streams.jitter)
            .map_err(|e| Error::Setup(format!("initial scene: {e}")))?;
        Self::with_initial(session, setup, driver, scene, streams)
    }

    /// The trial of a given driver and initial scene (for tests and replays); the streams'
    /// `world` (SUMO's seed) and `sensor` members are used.
    pub fn with_initial(
        session: &'s mut Session,
        setup: &SumoWorldSetup,
        driver: DrawnDriver,
        scene: Scene,
        streams: TrialStreams,
    ) -> Result<Self, Error> {
        Self::start(session, setup, driver, scene, streams, None)
    }

    /// [`SumoWorld::with_initial`], with the no-ego replay given (`replay`: the run without
    /// the switch takes its trial's, which the same start and seed would only repeat).
    fn start(
        session: &'s mut Session,
        setup: &SumoWorldSetup,
        driver: DrawnDriver,
        scene: Scene,
        mut streams: TrialStreams,
        replay: Option<Vec<f64>>,
    ) -> Result<Self, Error> {
        let switch = &setup.traffic.world.cooperation_switch;
        let counterfactual =
            (switch.enabled && setup.sumo.counterfactual).then(|| Counterfactual {
                driver: driver.clone(),
                scene,
                streams: streams.clone(),
                commands: Vec::new(),
            });
        let cooperation =
            CooperationProcess::new(switch, driver.cooperation, streams.switch.clone());
        let seed = streams.world.next_u32() >> 1;
        // What SUMO wrote before this trial is not this trial's.
        let _ = session.take_stderr();
        let sim = setup.trial_files(session, &driver, seed)?;
        let max_steps = setup.max_steps();
        let run = |session: &mut Session| -> Result<(LaneMap, Option<Vec<f64>>), Error> {
            let replay = match replay {
                Some(r) => Some(r),
                None if setup.sumo.replay => {
                    let run = no_ego(session, setup, &sim, &scene, max_steps)?;
                    Some(run.into_iter().map(|p| p.v).collect())
                }
                None => None,
            };
            let lanes = setup.load(session, &sim)?;
            insert(session.sumo()?, &lanes, &scene, setup.length(), true)?;
            Ok((lanes, replay))
        };
        let (lanes, replay) = match run(session) {
            Ok(x) => x,
            Err(e) => {
                session.mark_broken();
                return Err(e);
            }
        };
        let wc = &setup.traffic.world;
        let accel_lane = if setup.sumo.accel_lane > 0.0 {
            Some(AccelerationLane {
                end_s: lanes.end_s(lanes::ACCEL)?,
            })
        } else {
            None
        };
        let mut w = SumoWorld {
            session,
            setup: setup.clone(),
            lanes,
            accel_lane,
            sensor: Sensor::new(wc.sensor),
            rng_sensor: streams.sensor,
            truth: driver.truth(setup.sumo.speed_limit),
            driver,
            replay,
            snap: empty_snapshot(),
            episode: Episode::new(&setup.traffic, max_steps, accel_lane),
            t_braked: false,
            t_braked_once: false,
            speed_loss: 0.0,
            fronts: [(0.0, 0.0); 3],
            warnings: Vec::new(),
            cooperation,
            switch_step: None,
            trailing_v: vec![scene.trailing.v],
            counterfactual,
            counterfactual_v: None,
        };
        let first = w.read_initial(&scene);
        let first = match first {
            Ok(s) => s,
            Err(e) => {
                w.session.mark_broken();
                return Err(e);
            }
        };
        w.snap = first;
        let ended = w.episode.start(&w.setup.traffic, &first, || {
            observe(
                &w.sensor,
                &w.setup.road,
                w.accel_lane,
                &first,
                &mut w.rng_sensor,
            )
        });
        w.ended(ended);
        Ok(w)
    }

    fn sumo(&mut self) -> Result<&mut Sumo, Error> {
        self.session.sumo()
    }

    /// Reads the state after the insertion (before SUMO's first step), subscribes, and
    /// checks that SUMO placed the cars where the scene says.
    fn read_initial(&mut self, scene: &Scene) -> Result<Snapshot, Error> {
        let sumo = self.sumo()?;
        let mut subs = Vec::with_capacity(3);
        for id in [ids::EGO, ids::TRAILING, ids::LEAD] {
            subs.push(
                sumo.vehicle()
                    .subscribe(id, &SUBSCRIBED)
                    .map_err(Error::sumo("subscribing to the vehicles"))?,
            );
        }
        let three = three(&subs, 0.0)?;
        let initial = StepFacts {
            ego_a: scene.ego.a,
            ego_a_cmd: scene.ego.a,
            safety: None,
            decision: None,
            trailing_accel_free: 0.0,
        };
        let snap = self.snapshot_of(&three, 0.0, &initial)?;
        for (name, got, want, v, v_want) in [
            ("ego", snap.ego.s, scene.ego.s, snap.ego.v, scene.ego.v),
            (
                "trailing",
                snap.trailing.s,
                scene.trailing.s,
                snap.trailing.v,
                scene.trailing.v,
            ),
            ("lead", snap.lead.s, scene.lead.s, snap.lead.v, scene.lead.v),
        ] {
            if (got - want).abs() > 1e-6 || (v - v_want).abs() > 1e-9 {
                return Err(Error::Setup(format!(
                    "SUMO placed the {name} at s = {got} with v = {v}, not at {want} with {v_want}"
                )));
            }
        }
        Ok(snap)
    }

    /// A vehicle's state from SUMO's report: its path coordinate from the lane position
    /// ([`LaneMap`]), its pose on our copy of the road at that coordinate ([`SumoRoad`]).
    /// SUMO's own position agrees with that pose (to the chords of its ramp polyline, tested)
    /// except during the step of a lane change, which SUMO draws with the car turned by a
    /// cosmetic angle; the pose keeps the footprint on the lane instead.
    fn vehicle_state(&self, r: &Raw, is_ego: bool, a: f64) -> Result<VehicleState, Error> {
        let length = self.setup.traffic.scenario.vehicle.length;
        vehicle_state(&self.lanes, &self.setup.road, length, r, is_ego, a)
    }

    /// The lane map SUMO's network gave this world (read from the running SUMO).
    pub fn lane_map(&self) -> &LaneMap {
        &self.lanes
    }

    /// SUMO's front-bumper positions (network coordinates) of the ego, T and L after the last
    /// step: what SUMO itself says, for checking the path coordinates and poses against.
    pub fn sumo_fronts(&self) -> [(f64, f64); 3] {
        self.fronts
    }

    fn snapshot_of(
        &mut self,
        three: &Three,
        time: f64,
        step: &StepFacts,
    ) -> Result<Snapshot, Error> {
        let StepFacts {
            ego_a,
            ego_a_cmd,
            safety,
            decision,
            trailing_accel_free,
        } = *step;
        self.fronts = [
            (three.ego.x, three.ego.y),
            (three.trailing.x, three.trailing.y),
            (three.lead.x, three.lead.y),
        ];
        let ego = self.vehicle_state(&three.ego, true, ego_a)?;
        let trailing = self.vehicle_state(&three.trailing, false, three.trailing.a)?;
        let lead = self.vehicle_state(&three.lead, false, three.lead.a)?;
        let distance_et = (ego.x - trailing.x).hypot(ego.y - trailing.y);
        let mut snap = Snapshot {
            time,
            ego,
            ego_accel_cmd: ego_a_cmd,
            trailing,
            trailing_accel_free,
            lead,
            distance_et,
            safety,
            decision: decision.unwrap_or(YieldDecision::NoYield),
            collision: None,
        };
        snap.collision = self.collision(&snap)?;
        Ok(snap)
    }

    fn rect(&self, v: &VehicleState) -> Rect {
        let size = self.setup.traffic.scenario.vehicle;
        Rect {
            cx: v.x,
            cy: v.y,
            heading: v.heading,
            length: size.length,
            width: size.width,
        }
    }

    /// The colliding pair at this instant: SUMO's collision list (read when two cars are
    /// close enough to touch) or overlapping footprints, E-T before E-L before T-L.
    fn collision(&mut self, s: &Snapshot) -> Result<Option<(VehicleId, VehicleId)>, Error> {
        let pairs = [
            (VehicleId::Ego, VehicleId::Trailing, &s.ego, &s.trailing),
            (VehicleId::Ego, VehicleId::Lead, &s.ego, &s.lead),
            (VehicleId::Trailing, VehicleId::Lead, &s.trailing, &s.lead),
        ];
        let close = pairs
            .iter()
            .any(|(_, _, a, b)| (a.x - b.x).hypot(a.y - b.y) < COLLISION_QUERY_DISTANCE);
        let mut sumo_pairs = Vec::new();
        if close {
            let list = self
                .sumo()?
                .simulation()
                .collisions()
                .map_err(Error::sumo("reading collisions"))?;
            for c in list {
                let id = |s: &str| match s {
                    ids::EGO => Some(VehicleId::Ego),
                    ids::TRAILING => Some(VehicleId::Trailing),
                    ids::LEAD => Some(VehicleId::Lead),
                    _ => None,
                };
                if let (Some(a), Some(b)) = (id(&c.collider), id(&c.victim)) {
                    sumo_pairs.push((a, b));
                }
            }
        }
        for (a, b, va, vb) in pairs {
            let in_sumo = sumo_pairs
                .iter()
                .any(|&(x, y)| (x, y) == (a, b) || (x, y) == (b, a));
            if in_sumo || self.rect(va).overlaps(&self.rect(vb)) {
                return Ok(Some((a, b)));
            }
        }
        Ok(None)
    }

    /// Keeps what SUMO warned of once the trial has ended (`ended`: it ended just now).
    fn ended(&mut self, ended: Option<Termination>) {
        if ended.is_some() {
            self.warnings = sumo_warnings(&self.session.take_stderr());
        }
    }

    /// One SUMO step under `cmd`. Does nothing once the trial has ended.
    pub fn step(&mut self, cmd: EgoCommand) -> Result<(), Error> {
        if self.episode.is_done() {
            return Ok(());
        }
        // Where in the trial it failed: the reason in failed.csv says when, not only what.
        let steps = self.episode.steps();
        let at = steps as f64 * self.setup.step;
        if let Some(cf) = self.counterfactual.as_mut() {
            cf.commands.push(cmd);
        }
        let mut r = self.step_inner(cmd).map_err(|e| e.at_time(at, steps + 1));
        if r.is_ok() && self.episode.is_done() && self.switch_step.is_some() {
            r = self.run_counterfactual();
        }
        if r.is_err() {
            self.session.mark_broken();
        }
        r
    }

    /// The trial again without the switch, the ego under the commands it had: T's speed at
    /// every step, for comparison with the trial's. Once the trial has ended (it reloads
    /// SUMO); does nothing without a pending run.
    fn run_counterfactual(&mut self) -> Result<(), Error> {
        let Some(plan) = self.counterfactual.take() else {
            return Ok(());
        };
        let mut setup = self.setup.clone();
        setup.traffic.world.cooperation_switch.enabled = false;
        let mut w = SumoWorld::start(
            self.session,
            &setup,
            plan.driver,
            plan.scene,
            plan.streams,
            self.replay.clone(),
        )
        .map_err(Error::in_counterfactual)?;
        for &cmd in &plan.commands {
            if w.is_done() {
                break;
            }
            w.step(cmd).map_err(Error::in_counterfactual)?;
        }
        self.counterfactual_v = Some(std::mem::take(&mut w.trailing_v));
        Ok(())
    }

    /// Makes T the driver whose type had `lcCooperative = c` from the start: sets it, and the
    /// parameters that follow it unless the driver type sets them itself.
    fn switch_cooperation(&mut self, c: f64) -> Result<(), Error> {
        let value = c.to_string();
        let attrs: Vec<&str> = std::iter::once("lcCooperative")
            .chain(FOLLOWS_LC_COOPERATIVE)
            .filter(|k| *k == "lcCooperative" || !self.driver.attrs.contains_key(*k))
            .collect();
        let mut v = self.sumo()?.vehicle();
        for attr in attrs {
            v.set_parameter(ids::TRAILING, &format!("laneChangeModel.{attr}"), &value)
                .map_err(Error::sumo(format!(
                    "switching the trailing driver's {attr}"
                )))?;
        }
        Ok(())
    }

    /// The largest difference of T's speed between the trial and its run without the
    /// switch over the steps after the first switch, m/s; `None` before that run.
    fn switch_speed_difference(&self) -> Option<f64> {
        let (cf, k) = (self.counterfactual_v.as_ref()?, self.switch_step?);
        let after = self.trailing_v.iter().zip(cf).skip(k + 1);
        Some(after.map(|(a, b)| (a - b).abs()).fold(0.0, f64::max))
    }

    fn step_inner(&mut self, cmd: EgoCommand) -> Result<(), Error> {
        let tc = self.setup.traffic;
        let wc = tc.world;
        let dt = self.setup.step;
        let prev = self.snap;
        let switched = self
            .cooperation
            .step(prev.time, ttm(prev.ego.s, prev.ego.v), dt);
        if let Some(c) = switched {
            self.switch_step
                .get_or_insert(self.episode.steps() as usize);
            self.switch_cooperation(c)?;
        }

        let on_accel_lane = self.accel_lane.filter(|_| prev.ego.lane == Lane::Merge);
        let safety = safety_layer(
            &wc.safety,
            &prev,
            on_accel_lane.is_some(),
            self.setup.length(),
        );
        // The end of the acceleration lane is a wall: the guard brakes the ego for it as a
        // last resort, and no speed is set that would carry its front past it.
        let half = 0.5 * self.setup.length();
        let guard = on_accel_lane
            .and_then(|l| l.guard_decel(prev.ego.s, prev.ego.v, half, wc.safety.b_hard));
        let layer = (safety == Some(VehicleId::Ego)).then_some(wc.safety.b_hard);
        let brake = match (layer, guard) {
            (Some(a), Some(b)) => Some(a.max(b)),
            (a, b) => a.or(b),
        };

        // The ego: the built-in world's command, lag and speed update.
        let (a_cmd, a_act) = ego_acceleration(
            cmd,
            &tc.scenario.ego.limits(),
            &wc,
            prev.ego_accel_cmd,
            prev.ego.a,
            brake,
            dt,
        );
        let mut v_next = (prev.ego.v + prev.ego.a * dt).max(0.0);
        if let Some(l) = on_accel_lane {
            let room_speed = l.wall_speed(prev.ego.s, half, dt);
            v_next = v_next.min(match self.setup.sumo.step_method {
                // SUMO moves the car by the new speed, or by the mean of the two.
                StepMethod::Euler => room_speed,
                StepMethod::Ballistic => (2.0 * room_speed - prev.ego.v).max(0.0),
            });
        }

        let brake_t = safety == Some(VehicleId::Trailing);
        let release_t = !brake_t && self.t_braked;
        let v_t = (prev.trailing.v - wc.safety.b_hard * dt).max(0.0);
        let t_braked = self.t_braked;
        let sumo = self.sumo()?;
        let mut v = sumo.vehicle();
        v.set_speed(ids::EGO, v_next)
            .map_err(Error::sumo("commanding the ego"))?;
        if brake_t {
            if !t_braked {
                v.set_speed_mode(ids::TRAILING, LAYER_SPEED_MODE)
                    .map_err(Error::sumo("braking the trailing car"))?;
            }
            v.set_speed(ids::TRAILING, v_t)
                .map_err(Error::sumo("braking the trailing car"))?;
        } else if release_t {
            v.set_speed(ids::TRAILING, -1.0)
                .and_then(|_| v.set_speed_mode(ids::TRAILING, SpeedMode::DEFAULT))
                .map_err(Error::sumo("releasing the trailing car"))?;
        }
        let subs = sumo.step().map_err(Error::sumo("stepping"))?;
        self.t_braked = brake_t;
        self.t_braked_once |= brake_t;
        let steps = self.episode.count_world_step();
        let time = steps as f64 * dt;
        let three = three(&subs, time)?;
        self.trailing_v.push(three.trailing.v);

        // T against its no-ego replay at this step: whether it is giving way, and the
        // acceleration it would have driven at without the ego.
        let k = steps as usize;
        let replay = self.replay.as_ref().map(|r| {
            let at = |i: usize| r[i.min(r.len() - 1)];
            (at(k), (at(k) - at(k.saturating_sub(1))) / dt)
        });
        let decision = replay.map(|(v_free, _)| {
            if v_free - three.trailing.v > self.setup.sumo.gave_way_threshold {
                YieldDecision::Yield
            } else {
                YieldDecision::NoYield
            }
        });
        let a_free = replay.map_or(0.0, |(_, a)| a);
        let facts = StepFacts {
            ego_a: a_act,
            ego_a_cmd: a_cmd,
            safety,
            decision,
            trailing_accel_free: a_free,
        };
        let next = self.snapshot_of(&three, time, &facts)?;
        if let Some((v_free, _)) = replay {
            // Giving way is slowing for an ego not yet ahead of T in its lane: behind an ego
            // that has merged ahead, T slowing is following it, and before the layer ever
            // braked T (its braking is not T's choice).
            let following = next.ego.lane == Lane::Main && next.ego.s > next.trailing.s;
            if !self.t_braked_once && !following {
                self.speed_loss = self.speed_loss.max(v_free - next.trailing.v);
            }
        }
        if self.truth.lane_change_time.is_none()
            && prev.ego.lane == Lane::Merge
            && next.ego.lane == Lane::Main
        {
            self.truth.lane_change_time = Some(time);
        }
        self.snap = next;
        let ended = self.episode.after_world_step(&tc, &prev, &next);
        self.ended(ended);
        Ok(())
    }

    /// Closes a planner step made of explicit [`SumoWorld::step`] calls: the reward of the
    /// state reached and the observation.
    pub fn finish_planner_step(&mut self) -> StepResult {
        let (tc, snap) = (&self.setup.traffic, &self.snap);
        self.episode.finish_planner_step(tc, snap, || {
            observe(
                &self.sensor,
                &self.setup.road,
                self.accel_lane,
                snap,
                &mut self.rng_sensor,
            )
        })
    }

    /// The acceleration lane as the safety layer and the metrics see it (its end where
    /// netconvert drew it), if the road has one.
    pub fn acceleration_lane(&self) -> Option<AccelerationLane> {
        self.accel_lane
    }

    /// The trailing driver of this trial.
    pub fn driver(&self) -> &DrawnDriver {
        &self.driver
    }

    /// T's speed at every SUMO step of the no-ego replay (from the initial state on), if it
    /// was run.
    pub fn replay(&self) -> Option<&[f64]> {
        self.replay.as_deref()
    }

    /// T's speed at the start and after every SUMO step of the trial.
    pub fn trailing_speeds(&self) -> &[f64] {
        &self.trailing_v
    }

    /// T's speed at the start and after every SUMO step of the same trial run without the
    /// switch (`sumo.counterfactual`), the ego under the trial's commands; once the trial
    /// has ended, if T changed its mind in it.
    pub fn counterfactual_speeds(&self) -> Option<&[f64]> {
        self.counterfactual_v.as_deref()
    }

    /// T's lane-change model parameter `attr` (`lcCooperative`, `lcCooperativeSpeed`) as
    /// SUMO has it now, while the trial runs.
    pub fn trailing_lane_change_parameter(&mut self, attr: &str) -> Result<f64, Error> {
        let text = self
            .sumo()?
            .vehicle()
            .parameter(ids::TRAILING, &format!("laneChangeModel.{attr}"))
            .map_err(Error::sumo(format!("reading the trailing driver's {attr}")))?;
        text.trim()
            .parse()
            .map_err(|_| Error::Setup(format!("{attr} of the trailing car reads {text:?}")))
    }

    /// What SUMO wrote to standard error.
    pub fn sumo_stderr(&self) -> String {
        self.session.stderr()
    }

    /// The process id of the SUMO this trial runs in (for tests that kill it).
    pub fn sumo_pid(&self) -> Option<u32> {
        self.session.pid()
    }
}

/// The car the safety layer brakes in a SUMO step that starts in `prev` (`beside`: the ego
/// is still on the acceleration lane), if any: with the E-T centre distance below
/// `d_safety`, the ego when it is behind T (or level with it), T when it is behind the ego
/// and closes in on it (a finite projected TTC, [`projected_ttc`]).
///
/// Beside the acceleration lane the ego is in T's lane only after its lane change: T
/// passing it one lane over is no conflict, and braking T for it would be the layer, not
/// SUMO's driver, deciding. For the same reason T is braked only while it closes in: T is
/// SUMO's driver, whose own safe speed keeps it off the ego, and an ego that changed lanes
/// ahead of a slower T pulls away from it; braking T there (at `b_hard`, for as long as the
/// centres stay within `d_safety`) was a hard brake of nobody's choosing, made T slow down
/// far below its own reaction to the ego and was counted with a TTC that never became
/// finite. The ego has no driver of its own in SUMO (its checks are off), so it is braked
/// behind T whatever the speeds, as in the built-in world.
fn safety_layer(
    safety: &SafetyConfig,
    prev: &Snapshot,
    beside: bool,
    length: f64,
) -> Option<VehicleId> {
    if !safety.enabled || beside || prev.distance_et >= safety.d_safety {
        return None;
    }
    if prev.ego.s <= prev.trailing.s {
        return Some(VehicleId::Ego);
    }
    projected_ttc(prev.ego.path_state(), prev.trailing.path_state(), length)
        .is_finite()
        .then_some(VehicleId::Trailing)
}

/// SUMO's warnings (and errors) in what it wrote to standard error, one message each: a
/// line that starts with `Warning:` or `Error:` and the lines that continue it.
fn sumo_warnings(stderr: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for line in stderr.lines() {
        let line = line.trim_end();
        if line.starts_with("Warning:") || line.starts_with("Error:") {
            out.push(line.to_string());
        } else if let Some(last) = out.last_mut()
            && !line.is_empty()
            && line.starts_with(' ')
        {
            last.push(' ');
            last.push_str(line.trim_start());
        }
    }
    out
}

/// The state of a vehicle of length `length` that SUMO reports as `r`, on `road` through
/// `map`. Only the ego is ever on the merge lane: T and L drive the main road, and so does a
/// car SUMO reports on a main-road lane whatever its lateral offset.
fn vehicle_state(
    map: &LaneMap,
    road: &SumoRoad,
    length: f64,
    r: &Raw,
    is_ego: bool,
    a: f64,
) -> Result<VehicleState, Error> {
    let s = map.front_s(&r.lane, r.lane_pos)? - length / 2.0;
    let lane = if is_ego && lanes::is_merge_lane(&r.lane) {
        Lane::Merge
    } else {
        Lane::Main
    };
    let p = road.pose(lane, s);
    Ok(VehicleState {
        lane,
        s,
        x: p.x,
        y: p.y,
        heading: p.heading,
        v: r.v,
        a,
    })
}

fn three(subs: &[SubscriptionResult], time: f64) -> Result<Three, Error> {
    let find = |id: &str| -> Result<Raw, Error> {
        let r = subs.iter().find(|r| r.object == id).ok_or_else(|| {
            Error::Setup(format!(
                "the {id} car is no longer in the simulation at t = {time:.2} s"
            ))
        })?;
        Raw::from_subscription(r)
    };
    Ok(Three {
        ego: find(ids::EGO)?,
        trailing: find(ids::TRAILING)?,
        lead: find(ids::LEAD)?,
    })
}

/// Inserts L, T (and the ego) where `scene` puts their centres, at once (`moveTo`, no step), checks that SUMO
/// took them, and hands L (and the ego) to TraCI: every SUMO check off, no lane changes of
/// L's own, the ego's lane-change mode [`EGO_LANE_CHANGE_MODE`], both at their initial
/// speeds.
fn insert(
    sumo: &mut Sumo,
    lanes_map: &LaneMap,
    scene: &Scene,
    length: f64,
    with_ego: bool,
) -> Result<(), Error> {
    let half = length / 2.0;
    let main_up = lanes_map.end_s("main_up_0")?;
    let main_pos = |s: f64| -> Result<f64, Error> {
        if s + half > main_up {
            return Err(Error::Setup(format!(
                "a main-lane car would start at s = {s}, past the ramp's junction at x = \
                 {main_up}: the SUMO world starts T and L before it"
            )));
        }
        lanes_map.lane_pos("main_up_0", s + half)
    };
    let mut cars = vec![
        (
            ids::LEAD,
            "main",
            "lead_type",
            "main_up_0",
            main_pos(scene.lead.s)?,
            scene.lead.v,
        ),
        (
            ids::TRAILING,
            "main",
            "driver_type",
            "main_up_0",
            main_pos(scene.trailing.s)?,
            scene.trailing.v,
        ),
    ];
    if with_ego {
        cars.push((
            ids::EGO,
            "ramp",
            "ego_type",
            lanes::RAMP,
            lanes_map.lane_pos(lanes::RAMP, scene.ego.s + half)?,
            scene.ego.v,
        ));
    }
    for (id, route, vtype, lane, pos, speed) in &cars {
        let mut v = sumo.vehicle();
        v.add(&NewVehicle::new(id, route, vtype).pos(*pos).speed(*speed))
            .map_err(Error::sumo(format!("inserting the {id} car")))?;
        // SUMO delays the insertion of a car its own driver model would not start at that
        // gap and speed (a T closing in on L, a Krauss driver a hair inside its safe gap);
        // moveTo inserts it at once, where it is asked to be and at its departure speed, so
        // the state SUMO reports before its first step is the scene's.
        v.move_to(id, lane, *pos)
            .map_err(Error::sumo(format!("placing the {id} car")))?;
    }
    let present = sumo
        .vehicle()
        .ids()
        .map_err(Error::sumo("listing the vehicles"))?;
    for (id, ..) in &cars {
        if !present.iter().any(|p| p == id) {
            return Err(Error::Setup(format!(
                "SUMO did not insert the {id} car (stderr: {})",
                sumo.stderr().trim()
            )));
        }
    }
    let mut v = sumo.vehicle();
    v.set_speed_mode(ids::LEAD, SpeedMode::UNCHECKED)
        .and_then(|_| v.set_lane_change_mode(ids::LEAD, LaneChangeMode::ONLY_TRACI_UNCHECKED))
        .and_then(|_| v.set_speed(ids::LEAD, scene.lead.v))
        .map_err(Error::sumo("setting up the lead car"))?;
    if with_ego {
        v.set_speed_mode(ids::EGO, SpeedMode::UNCHECKED)
            .and_then(|_| v.set_lane_change_mode(ids::EGO, EGO_LANE_CHANGE_MODE))
            .and_then(|_| v.set_speed(ids::EGO, scene.ego.v))
            .map_err(Error::sumo("setting up the ego"))?;
    }
    Ok(())
}

impl Sim for SumoWorld<'_> {
    type Error = Error;

    fn observation(&self) -> &Observation {
        self.episode.observation()
    }

    fn snapshot(&self) -> &Snapshot {
        &self.snap
    }

    fn step_planner(&mut self, cmd: EgoCommand) -> Result<StepResult, Error> {
        for _ in 0..self.setup.substeps {
            if self.episode.is_done() {
                break;
            }
            self.step(cmd)?;
        }
        Ok(self.finish_planner_step())
    }

    fn metrics(&self) -> &TrialMetrics {
        self.episode.metrics()
    }

    fn is_done(&self) -> bool {
        self.episode.is_done()
    }

    fn termination(&self) -> Option<Termination> {
        self.episode.termination()
    }

    fn time(&self) -> f64 {
        self.snap.time
    }

    fn warnings(&self) -> &[String] {
        &self.warnings
    }

    fn cooperation_now(&self) -> Option<f64> {
        self.setup
            .traffic
            .world
            .cooperation_switch
            .enabled
            .then(|| self.cooperation.c())
    }

    fn ground_truth(&self) -> DriverTruth {
        let mut t = self.truth.clone();
        if self.replay.is_some() {
            t.speed_loss = Some(self.speed_loss);
            t.gave_way = Some(self.speed_loss > self.setup.sumo.gave_way_threshold);
        }
        t.cooperation = self.cooperation.c();
        t.switch_time = self.cooperation.first_switch();
        t.switches = self.cooperation.switches();
        t.switch_speed_difference = self.switch_speed_difference();
        t.behaviour_changed = t.switch_speed_difference.map(|d| {
            d > self
                .setup
                .traffic
                .world
                .cooperation_switch
                .behaviour_threshold
        });
        t
    }
}

fn empty_snapshot() -> Snapshot {
    let v = VehicleState {
        lane: Lane::Main,
        s: 0.0,
        x: 0.0,
        y: 0.0,
        heading: 0.0,
        v: 0.0,
        a: 0.0,
    };
    Snapshot {
        time: 0.0,
        ego: v,
        ego_accel_cmd: 0.0,
        trailing: v,
        trailing_accel_free: 0.0,
        lead: v,
        distance_et: f64::INFINITY,
        safety: None,
        decision: YieldDecision::NoYield,
        collision: None,
    }
}

/// The sensor's observation of `s` on `road`: a function of the parts it reads, not a method,
/// so that the episode can hold the world's bookkeeping while it observes.
fn observe(
    sensor: &Sensor,
    road: &SumoRoad,
    accel_lane: Option<AccelerationLane>,
    s: &Snapshot,
    rng: &mut Xoshiro256PlusPlus,
) -> Observation {
    let mut o = sensor.observe_on(
        |lane, x| road.pose(lane, x),
        s.time,
        &s.ego,
        s.ego_accel_cmd,
        &s.trailing,
        &s.lead,
        rng,
    );
    // The acceleration lane: past the merge point the ego is beside the main lane
    // until SUMO's lane-change model moves it across. Said before the merge point too,
    // so that the models predict the ego beside T there, not in T's lane.
    o.ego_accel_lane = accel_lane.filter(|_| s.ego.lane == Lane::Merge);
    o
}

#[cfg(test)]
mod tests {
    use super::{Raw, empty_snapshot, safety_layer, sumo_warnings, vehicle_state};
    use crate::config::SumoSection;
    use crate::network::{LaneMap, SumoRoad, lanes};
    use traffic::config::TrafficConfig;
    use traffic::metrics::lane_ttc;
    use traffic::road::Lane;
    use traffic::snapshot::Snapshot;
    use traffic::vehicle::{VehicleId, VehicleState};

    /// The default configuration's network as netconvert 1.28 builds it (committed; the SUMO
    /// test `lane_map_of_a_running_sumo_is_the_net_files_and_the_fixture_is_todays_network`
    /// checks that SUMO reads the same map from it and that it is still today's network).
    fn fixture() -> LaneMap {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/data/onramp-default.net.xml"
        );
        LaneMap::from_net_file(std::path::Path::new(path)).unwrap()
    }

    fn raw(lane: &str, lane_pos: f64) -> Raw {
        Raw {
            lane: lane.into(),
            lane_pos,
            x: f64::NAN,
            y: f64::NAN,
            v: 20.0,
            a: 0.0,
        }
    }

    #[test]
    fn lane_map_of_the_default_network_puts_the_merge_point_at_zero() {
        let map = fixture();
        let tc = TrafficConfig::default();
        let sumo = SumoSection::default();
        assert_eq!(
            map.lane_ids(),
            [
                ":acc_end_0_0",
                ":join_0_0",
                ":join_1_0",
                "main_acc_0",
                "main_acc_1",
                "main_down_0",
                "main_up_0",
                "ramp_0"
            ]
        );
        // The ramp is the merge lane's arc: it starts merge_length before the merge point
        // (its last 1.5 m are the junction's), to the 0.01 m the file rounds to.
        let ramp_start = map.front_s(lanes::RAMP, 0.0).unwrap();
        assert!(
            (ramp_start + tc.scenario.road.merge_length).abs() < 0.01,
            "{ramp_start}"
        );
        // The acceleration lane and the main lane beside it run from the junction's end to
        // accel_lane past the merge point, less the 4 m of the lane drop's junction.
        for lane in [lanes::ACCEL, lanes::MAIN_BESIDE] {
            assert_eq!(map.front_s(lane, 0.0).unwrap(), 1.5, "{lane}");
            assert_eq!(map.end_s(lane).unwrap(), sumo.accel_lane - 4.0, "{lane}");
            assert_eq!(map.front_s(lane, 10.0).unwrap(), 11.5, "{lane}");
            assert_eq!(map.lane_pos(lane, 11.5).unwrap(), 10.0, "{lane}");
        }
        // Each lane ends where the next on a route begins: s runs on across lanes.
        for (from, to) in [
            ("main_up_0", ":join_1_0"),
            (":join_1_0", "main_acc_1"),
            ("main_acc_1", ":acc_end_0_0"),
            (":acc_end_0_0", "main_down_0"),
            ("ramp_0", ":join_0_0"),
            (":join_0_0", "main_acc_0"),
        ] {
            let (end, start) = (map.end_s(from).unwrap(), map.front_s(to, 0.0).unwrap());
            assert!(
                (end - start).abs() < 1e-9,
                "{from} ends at {end}, {to} starts at {start}"
            );
        }
        assert!(map.front_s("nowhere_0", 0.0).is_err());
    }

    #[test]
    fn only_the_ramp_its_junction_and_the_acceleration_lane_are_the_merge_lane() {
        let merge = [lanes::RAMP, ":join_0_0", lanes::ACCEL];
        for id in fixture().lane_ids() {
            assert_eq!(lanes::is_merge_lane(id), merge.contains(&id), "{id}");
        }
    }

    #[test]
    fn vehicle_state_takes_s_from_the_lane_and_the_lane_from_who_drives_it() {
        let map = fixture();
        let tc = TrafficConfig::default();
        let road = SumoRoad::new(&tc.scenario, &SumoSection::default()).unwrap();
        let len = tc.scenario.vehicle.length;
        let state = |lane: &str, p: f64, is_ego: bool| {
            vehicle_state(&map, &road, len, &raw(lane, p), is_ego, 0.5).unwrap()
        };
        // The ego 50 m along the ramp: its front at 50 - 200 m, its centre half a car back.
        let e = state(lanes::RAMP, 50.0, true);
        let want_s = map.front_s(lanes::RAMP, 0.0).unwrap() + 50.0 - len / 2.0;
        assert_eq!((e.lane, e.s, e.v, e.a), (Lane::Merge, want_s, 20.0, 0.5));
        let p = road.pose(Lane::Merge, want_s);
        assert_eq!((e.x, e.y, e.heading), (p.x, p.y, p.heading));
        assert!(e.y < -3.0, "the ramp is below the main road: y = {}", e.y);
        // On the acceleration lane: still the merge lane, one lane width beside the main road.
        let e = state(lanes::ACCEL, 30.0, true);
        assert_eq!((e.lane, e.s), (Lane::Merge, 31.5 - len / 2.0));
        assert_eq!(e.y, -SumoSection::default().lane_width);
        // After the lane change, beside the acceleration lane: the main road.
        let e = state(lanes::MAIN_BESIDE, 30.0, true);
        assert_eq!((e.lane, e.s, e.y), (Lane::Main, 31.5 - len / 2.0, 0.0));
        // T and L are on the main road wherever SUMO reports them.
        for lane in [lanes::ACCEL, lanes::MAIN_BESIDE, "main_up_0"] {
            assert_eq!(state(lane, 5.0, false).lane, Lane::Main, "{lane}");
        }
        let t = state("main_up_0", 100.0, false);
        assert_eq!(t.s, -300.0 + 100.0 - len / 2.0);
        assert!(
            vehicle_state(&map, &road, len, &raw("nowhere_0", 1.0), true, 0.0).is_err(),
            "an unknown lane is an error, not s = 0"
        );
    }

    #[test]
    fn a_net_file_that_is_not_the_on_ramp_is_refused_with_the_lane_and_the_reason() {
        let lane = |id: &str, length: &str, shape: &str| {
            format!(r#"<lane id="{id}" index="0" length="{length}" shape="{shape}"/>"#)
        };
        let err = |text: &str| LaneMap::from_net_xml(text).unwrap_err();
        let bent = lane("main_up_0", "10.00", "0.00,0.00 10.00,5.00");
        assert!(
            err(&bent).contains("main_up_0 is not straight"),
            "{}",
            err(&bent)
        );
        let short = lane("main_up_0", "11.00", "0.00,0.00 10.00,0.00");
        assert!(
            err(&short).contains("main_up_0 is not straight"),
            "{}",
            err(&short)
        );
        let no_len = lane("a_0", "x", "0.00,0.00 10.00,0.00");
        assert_eq!(err(&no_len), "lane a_0: no numeric length");
        let bad_pt = lane("a_0", "10.00", "0.00,0.00 10.00");
        assert!(
            err(&bad_pt).starts_with("lane a_0: a shape point"),
            "{}",
            err(&bad_pt)
        );
        assert_eq!(err("<net></net>"), "no <lane> elements");
        assert!(err("<net><lane id=\"a\"").contains("closing"));
        // The ramp bends: accepted, its offset from its end point.
        let ramp = lane(lanes::RAMP, "20.00", "-20.00,-5.00 -10.00,-1.00 0.00,0.00");
        let map = LaneMap::from_net_xml(&ramp).unwrap();
        assert_eq!(map.front_s(lanes::RAMP, 0.0).unwrap(), -20.0);
        let missing = std::path::Path::new("/nonexistent/onramp.net.xml");
        let e = LaneMap::from_net_file(missing).unwrap_err().to_string();
        assert!(e.contains("/nonexistent/onramp.net.xml"), "{e}");
    }

    /// A snapshot after the lane change: the ego at `(s, v)`, T at `(s, v)` in its lane,
    /// `distance_et` their centre distance, L far ahead.
    fn in_lane(ego: (f64, f64), t: (f64, f64)) -> Snapshot {
        let car = |s: f64, v: f64| VehicleState {
            lane: Lane::Main,
            s,
            x: s,
            y: 0.0,
            heading: 0.0,
            v,
            a: 0.0,
        };
        Snapshot {
            distance_et: (ego.0 - t.0).abs(),
            ego: car(ego.0, ego.1),
            trailing: car(t.0, t.1),
            lead: car(ego.0 + 100.0, 25.0),
            ..empty_snapshot()
        }
    }

    #[test]
    fn the_layer_brakes_t_only_while_it_closes_in_on_the_ego() {
        let tc = TrafficConfig::default();
        let (safety, len) = (tc.world.safety, tc.scenario.vehicle.length);
        let layer = |s: &Snapshot, beside: bool| safety_layer(&safety, s, beside, len);
        // The ego changed lanes 12 m ahead of T: T faster closes in and is braked, T slower
        // (the ego pulls away) is left to its driver. The second was braked at b_hard until
        // the centres were 15 m apart: a hard brake whose trial's TTC stayed infinite.
        let closing = in_lane((50.0, 20.0), (38.0, 23.0));
        let opening = in_lane((50.0, 23.9), (38.0, 20.7));
        assert_eq!(layer(&closing, false), Some(VehicleId::Trailing));
        assert_eq!(layer(&opening, false), None);
        assert_eq!(layer(&in_lane((50.0, 21.0), (38.0, 21.0)), false), None);
        // Whenever it brakes T, the TTC the metrics take of that state is finite.
        for v_t in [15.0, 19.0, 20.0, 20.5, 25.0, 30.0] {
            for gap in [4.0, 8.0, 12.0, 14.9] {
                let s = in_lane((50.0, 20.0), (50.0 - gap, v_t));
                let ttc = lane_ttc(50.0, 20.0, &[(s.trailing.s, v_t), (s.lead.s, 25.0)], len);
                assert_eq!(
                    layer(&s, false) == Some(VehicleId::Trailing),
                    ttc.is_finite(),
                    "T {v_t} m/s, {gap} m behind: TTC {ttc}"
                );
            }
        }
        // The ego behind T, or level with it, is braked whatever the speeds: it has no
        // driver of its own in SUMO.
        for v_t in [15.0, 25.0] {
            assert_eq!(
                layer(&in_lane((40.0, 20.0), (50.0, v_t)), false),
                Some(VehicleId::Ego)
            );
        }
        assert_eq!(
            layer(&in_lane((40.0, 20.0), (40.0, 20.0)), false),
            Some(VehicleId::Ego)
        );
        // Beside T on the acceleration lane, at or beyond d_safety, or with the layer off:
        // nobody.
        assert_eq!(layer(&closing, true), None);
        assert_eq!(layer(&in_lane((50.0, 20.0), (35.0, 25.0)), false), None);
        let off = traffic::config::SafetyConfig {
            enabled: false,
            ..safety
        };
        assert_eq!(safety_layer(&off, &closing, false, len), None);
    }

    #[test]
    fn warnings_are_the_warning_and_error_lines_with_their_continuations() {
        let stderr = "Loading net-file from 'x.net.xml' ... done (3ms).\n\
Warning: Vehicle type 'driver_type' has a emergencyDecel of 4.00 which is lower than its\n  decel of 4.50.\n\
Step #0.00\n\
Error: something failed\n\
Warning: Teleporting vehicle 'ego'; waited too long.\n";
        assert_eq!(
            sumo_warnings(stderr),
            [
                "Warning: Vehicle type 'driver_type' has a emergencyDecel of 4.00 which is lower than its decel of 4.50.",
                "Error: something failed",
                "Warning: Teleporting vehicle 'ego'; waited too long.",
            ]
        );
        assert!(sumo_warnings("Loading done.\n").is_empty());
    }
}
