//! The merge world: ego E on the merge lane, trailing T and lead L on the main lane,
//! stepped at the world dt, with the fidelity features of docs/model.md section 2 (per-trial
//! driver parameters, acceleration noise on T, actuator lag on E, sensor noise), the
//! safety layer and collision checks; termination and metrics are the shared bookkeeping of
//! [`crate::episode`].
//!
//! One world step of length `dt`, everything evaluated on the state at its start:
//! 1. Safety layer: if on and the E-T centre distance is below `d_safety`, the vehicle
//!    behind in projected order (E on a tie) brakes: its acceleration becomes
//!    `min(own, -b_hard)` (the layer never softens a harder braking).
//! 2. T: C-IDM with its (drawn) parameters and the true c, then point mass, then the
//!    SIDM speed increment (if on; off when T's gap is below s0), speed clamped at 0.
//! 3. L: constant speed.
//! 4. E: the command updates the commanded acceleration (`Jerk(j)`:
//!    `a_cmd + clamp(j) dt`, `Accel(a)`: `a`; both clamped to the ego's limits); the actual
//!    acceleration follows the target (`a_cmd`, or the safety override) with the first-order
//!    lag `a <- target + (a - target) e^(-dt/tau)` (exact for a held target), or equals it
//!    when the lag is off; speed and position by explicit Euler on the state at the start.
//! 5. Collision check of the footprints (oriented rectangles), termination check.
//!
//! With every feature off ([`WorldConfig::ideal`]) a step is exactly
//! [`crate::scene::SceneModel::step`].

use bounds::{Interval, check, check_in};
use rand::Rng;
use rand::RngExt;
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::cidm::Cidm;
use crate::config::{ScenarioConfig, TrafficConfig, WorldConfig};
use crate::episode::{Episode, step_limit};
use crate::error::TrafficConfigError;
use crate::geometry::Rect;
use crate::idm::IdmParams;
use crate::metrics::{Termination, TrialMetrics};
use crate::rng::TrialStreams;
use crate::road::{Lane, Road};
use crate::scene::{Scene, SceneModel};
use crate::sensor::{Observation, Sensor};
use crate::sidm::NoiseState;
use crate::sim::{DriverTruth, Sim};
use crate::snapshot::Snapshot;
use crate::switch::CooperationProcess;
use crate::vehicle::{EgoLimits, Lon, VehicleId, VehicleState, point_mass_step};

/// The command and step result of the world interface, re-exported where they were first
/// defined.
pub use crate::sim::{EgoCommand, StepResult};

/// Draws T's per-trial IDM parameters: v0, T, a_max and b each times a uniform scale factor
/// on its range ([`crate::config::DriverVariation::ranges`]; four draws, in that order) when
/// enabled.
pub fn draw_trailing_idm<R: Rng + ?Sized>(
    nominal: &IdmParams,
    world: &WorldConfig,
    rng: &mut R,
) -> IdmParams {
    let dv = &world.driver_variation;
    if !dv.enabled {
        return *nominal;
    }
    let [v0, th, am, bc] = dv.ranges().map(|r| r.1);
    let mut scale = |[lo, hi]: [f64; 2]| lo + (hi - lo) * rng.random::<f64>();
    IdmParams {
        v0: nominal.v0 * scale(v0),
        time_headway: nominal.time_headway * scale(th),
        a_max: nominal.a_max * scale(am),
        b_comf: nominal.b_comf * scale(bc),
        ..*nominal
    }
}

/// Samples the initial scene (five uniform draws, in this order): the TTM offset
/// `u ~ U(ttm_offset_min, ttm_offset_max)`; E `distance_to_merge` before the merge point
/// jittered by `U(-ego_position, ego_position)`, at its speed jittered by
/// `U(-ego_speed, ego_speed)`; T at its speed jittered by `U(-trailing_speed, trailing_speed)`,
/// placed so that `TTM(T) = TTM(E) + u` for the jittered E and speeds, then moved by
/// `U(-trailing_position, trailing_position)`; L ahead of T at the configured gap (default:
/// T's equilibrium gap under `trailing_idm` at T's speed) and speed (default T's speed).
pub fn sample_initial_scene<R: Rng + ?Sized>(
    cfg: &ScenarioConfig,
    trailing_idm: &IdmParams,
    rng: &mut R,
) -> Result<Scene, TrafficConfigError> {
    let mut u = || rng.random::<f64>();
    let offset = cfg.trailing.ttm_offset_min
        + (cfg.trailing.ttm_offset_max - cfg.trailing.ttm_offset_min) * u();
    let (je, jve, jt, jvt) = (u(), u(), u(), u());
    let jit = |unit: f64, half: f64| half * (2.0 * unit - 1.0);
    let j = &cfg.jitter;
    let ego = Lon {
        s: -cfg.ego.distance_to_merge + jit(je, j.ego_position),
        v: (cfg.ego.speed + jit(jve, j.ego_speed)).max(0.0),
        a: cfg.ego.accel,
    };
    let ttm_e = crate::cidm::ttm(ego.s, ego.v);
    if !ttm_e.is_finite() || ttm_e <= 0.0 {
        return Err(TrafficConfigError::Inconsistent {
            field: "scenario.ego.speed".into(),
            value: ego.v,
            reason: "the (jittered) ego must start before the merge point with a positive speed"
                .into(),
        });
    }
    let v_t = (cfg.trailing.speed + jit(jvt, j.trailing_speed)).max(0.0);
    let trailing = Lon {
        s: -v_t * (ttm_e + offset) + jit(jt, j.trailing_position),
        v: v_t,
        a: 0.0,
    };
    let gap = match cfg.lead.gap {
        Some(g) => g,
        None => trailing_idm.equilibrium_gap(trailing.v).ok_or_else(|| TrafficConfigError::Inconsistent {
            field: "scenario.trailing.speed".into(),
            value: trailing.v,
            reason: format!(
                "the (jittered) trailing speed must be below the trailing driver's v0 = {} for an \
                 equilibrium lead gap; lower the speed or set scenario.lead.gap",
                trailing_idm.v0
            ),
        })?,
    };
    let lead = Lon {
        s: trailing.s + cfg.vehicle.length + gap,
        v: cfg.lead.speed.unwrap_or(trailing.v),
        a: 0.0,
    };
    Ok(Scene {
        ego,
        trailing,
        lead,
    })
}

/// The merge world of one trial.
///
/// # Example
/// ```
/// use traffic::config::TrafficConfig;
/// use traffic::world::{EgoCommand, World};
/// let cfg = TrafficConfig::default();
/// let mut w = World::new(&cfg, 0.0, 1).unwrap();
/// while !w.is_done() {
///     w.step_planner(EgoCommand::Jerk(0.0));
/// }
/// let m = w.metrics();
/// assert!(m.min_distance.is_finite() && m.termination.is_some());
/// ```
#[derive(Debug, Clone)]
pub struct World {
    cfg: TrafficConfig,
    road: Road,
    model: SceneModel,
    driver: Cidm,
    sensor: Sensor,
    snap: Snapshot,
    t_noise: NoiseState,
    rng_world: Xoshiro256PlusPlus,
    rng_sensor: Xoshiro256PlusPlus,
    episode: Episode,
    /// How T's c moves during the trial (`world.cooperation_switch`).
    cooperation: CooperationProcess,
    /// From T's first switch on, the same trial without it, stepped under the same commands:
    /// what the switch changed in T's driving is measured against it.
    twin: Option<Box<World>>,
    /// The largest difference of T's speed from the twin's since the switch, m/s.
    switch_speed_difference: f64,
}

impl World {
    /// A trial with true cooperation level `c` from trial seed `seed` (streams of
    /// [`TrialStreams`]): draws T's parameters and the initial scene, then starts.
    pub fn new(cfg: &TrafficConfig, c: f64, seed: u64) -> Result<Self, TrafficConfigError> {
        cfg.validate()?;
        let mut streams = TrialStreams::new(seed);
        let idm = draw_trailing_idm(&cfg.scenario.trailing.idm, &cfg.world, &mut streams.params);
        let scene = sample_initial_scene(&cfg.scenario, &idm, &mut streams.jitter)?;
        Self::with_initial(cfg, c, scene, idm, streams)
    }

    /// A trial from a given initial scene and T driver (for tests and replays); the
    /// streams' `world` and `sensor` members are used.
    pub fn with_initial(
        cfg: &TrafficConfig,
        c: f64,
        scene: Scene,
        trailing_idm: IdmParams,
        streams: TrialStreams,
    ) -> Result<Self, TrafficConfigError> {
        cfg.validate()?;
        check("c", c, Interval::closed(0.0, 1.0))?;
        trailing_idm.validate("trailing_idm")?;
        for (name, l) in [
            ("ego", scene.ego),
            ("trailing", scene.trailing),
            ("lead", scene.lead),
        ] {
            let p = format!("initial.{name}");
            check_in(&p, "s", l.s, Interval::closed(-1e5, 1e5))?;
            check_in(&p, "v", l.v, Interval::closed(0.0, 100.0))?;
            check_in(&p, "a", l.a, Interval::closed(-100.0, 100.0))?;
        }
        let road = Road::new(&cfg.scenario.road)?;
        let model = SceneModel {
            trailing_idm,
            ..SceneModel::from_config(&cfg.scenario)?
        };
        let ego = VehicleState::on_road(&road, Lane::Merge, scene.ego.s, scene.ego.v, scene.ego.a);
        let trailing =
            VehicleState::on_road(&road, Lane::Main, scene.trailing.s, scene.trailing.v, 0.0);
        let lead = VehicleState::on_road(&road, Lane::Main, scene.lead.s, scene.lead.v, 0.0);
        let mut snap = Snapshot {
            time: 0.0,
            ego,
            ego_accel_cmd: scene.ego.a,
            trailing,
            trailing_accel_free: 0.0,
            lead,
            distance_et: road.merge_main_distance(ego.s, trailing.s),
            safety: None,
            decision: model.decision(&scene, c),
            collision: None,
        };
        let mut w = Self {
            cfg: *cfg,
            road,
            model,
            driver: Cidm {
                idm: trailing_idm,
                c,
            },
            sensor: Sensor::new(cfg.world.sensor),
            snap,
            t_noise: NoiseState::default(),
            rng_world: streams.world,
            rng_sensor: streams.sensor,
            episode: Episode::new(cfg, step_limit(cfg.world.max_time, cfg.world.dt), None),
            cooperation: CooperationProcess::new(&cfg.world.cooperation_switch, c, streams.switch),
            twin: None,
            switch_speed_difference: 0.0,
        };
        snap.collision = w.collision_pair(&snap);
        w.snap = snap;
        w.episode.start(cfg, &snap, || {
            observe(&w.sensor, &w.road, &snap, &mut w.rng_sensor)
        });
        Ok(w)
    }

    fn rect(&self, v: &VehicleState) -> Rect {
        let size = self.cfg.scenario.vehicle;
        Rect {
            cx: v.x,
            cy: v.y,
            heading: v.heading,
            length: size.length,
            width: size.width,
        }
    }

    fn collision_pair(&self, s: &Snapshot) -> Option<(VehicleId, VehicleId)> {
        let (e, t, l) = (
            self.rect(&s.ego),
            self.rect(&s.trailing),
            self.rect(&s.lead),
        );
        if e.overlaps(&t) {
            Some((VehicleId::Ego, VehicleId::Trailing))
        } else if e.overlaps(&l) {
            Some((VehicleId::Ego, VehicleId::Lead))
        } else if t.overlaps(&l) {
            Some((VehicleId::Trailing, VehicleId::Lead))
        } else {
            None
        }
    }

    /// The true scene in the planner's representation (ego `a` = commanded acceleration).
    pub fn scene(&self) -> Scene {
        let s = &self.snap;
        Scene {
            ego: Lon {
                s: s.ego.s,
                v: s.ego.v,
                a: s.ego_accel_cmd,
            },
            trailing: s.trailing.lon(),
            lead: s.lead.lon(),
        }
    }

    /// One world step (`world.dt`) under `cmd`. Does nothing once the trial has ended.
    pub fn step(&mut self, cmd: EgoCommand) {
        if self.episode.is_done() {
            return;
        }
        let wc = self.cfg.world;
        let dt = wc.dt;
        let e = &self.snap.ego;
        if let Some(c) = self
            .cooperation
            .step(self.snap.time, crate::cidm::ttm(e.s, e.v), dt)
        {
            if self.twin.is_none() {
                let mut twin = self.clone();
                twin.cooperation = CooperationProcess::constant(self.driver.c);
                self.twin = Some(Box::new(twin));
            }
            self.driver.c = c;
        }
        self.advance(cmd);
        if let Some(twin) = self.twin.as_mut()
            && !twin.episode.is_done()
        {
            twin.advance(cmd);
            let d = (self.snap.trailing.v - twin.snap.trailing.v).abs();
            self.switch_speed_difference = self.switch_speed_difference.max(d);
        }
    }

    /// The dynamics of one world step under `cmd`, with T's c as it is now.
    fn advance(&mut self, cmd: EgoCommand) {
        let wc = self.cfg.world;
        let dt = wc.dt;
        let prev = self.snap;
        let scene = self.scene();

        let safety = if wc.safety.enabled && prev.distance_et < wc.safety.d_safety {
            Some(if scene.ego.s <= scene.trailing.s {
                VehicleId::Ego
            } else {
                VehicleId::Trailing
            })
        } else {
            None
        };

        // Trailing vehicle.
        let leader = self.model.trailing_leader(&scene);
        let decision = self.model.decision(&scene, self.driver.c);
        let a_free = self
            .driver
            .idm
            .accel(scene.trailing.v, self.model.leader_in_lane(&scene, false));
        // T before the ego, as in `SceneModel::trailing_accel`.
        let (trailing, ego) = (scene.trailing.path_state(), scene.ego.path_state());
        let mut a_t = self.driver.accel(ego, trailing, leader, self.model.length);
        if safety == Some(VehicleId::Trailing) {
            a_t = a_t.min(-wc.safety.b_hard);
        }
        let mut t_lon = point_mass_step(scene.trailing, a_t, dt);
        if wc.trailing_noise.enabled {
            let active = leader.is_none_or(|l| l.gap >= self.driver.idm.s0);
            let dv = self.t_noise.speed_increment(
                &wc.trailing_noise.noise(),
                dt,
                active,
                &mut self.rng_world,
            );
            t_lon.v = (t_lon.v + dv).max(0.0);
        }

        // Lead vehicle.
        let l_lon = point_mass_step(scene.lead, 0.0, dt);

        // Ego.
        let (a_cmd, a_act) = ego_acceleration(
            cmd,
            &self.model.limits,
            &wc,
            prev.ego_accel_cmd,
            prev.ego.a,
            (safety == Some(VehicleId::Ego)).then_some(wc.safety.b_hard),
            dt,
        );
        let e_s = prev.ego.s + prev.ego.v * dt;
        let e_v = (prev.ego.v + prev.ego.a * dt).max(0.0);

        let steps = self.episode.count_world_step();
        let road = &self.road;
        let ego = VehicleState::on_road(road, Lane::Merge, e_s, e_v, a_act);
        let trailing = VehicleState::on_road(road, Lane::Main, t_lon.s, t_lon.v, a_t);
        let lead = VehicleState::on_road(road, Lane::Main, l_lon.s, l_lon.v, 0.0);
        let mut next = Snapshot {
            time: steps as f64 * dt,
            ego,
            ego_accel_cmd: a_cmd,
            trailing,
            trailing_accel_free: a_free,
            lead,
            distance_et: road.merge_main_distance(e_s, t_lon.s),
            safety,
            decision,
            collision: None,
        };
        next.collision = self.collision_pair(&next);
        self.snap = next;
        self.episode.after_world_step(&self.cfg, &prev, &next);
    }

    /// One planner step (`world.planner_dt`, i.e. [`WorldConfig::substeps`] world steps,
    /// fewer if the trial ends inside) holding `cmd`, then [`World::finish_planner_step`].
    /// Once the trial has ended it returns the last observation with reward 0.
    pub fn step_planner(&mut self, cmd: EgoCommand) -> StepResult {
        for _ in 0..self.cfg.world.substeps() {
            if self.episode.is_done() {
                break;
            }
            self.step(cmd);
        }
        self.finish_planner_step()
    }

    /// Closes a planner step made of explicit [`World::step`] calls (for callers that
    /// record every world step): records the paper's reward of the state reached and
    /// takes the observation. Without world steps since the last call it only returns the
    /// last observation with reward 0.
    pub fn finish_planner_step(&mut self) -> StepResult {
        self.episode.finish_planner_step(&self.cfg, &self.snap, || {
            observe(&self.sensor, &self.road, &self.snap, &mut self.rng_sensor)
        })
    }

    /// The current snapshot.
    pub fn snapshot(&self) -> &Snapshot {
        &self.snap
    }

    /// The latest observation (taken at the start and after each planner step).
    pub fn observation(&self) -> &Observation {
        self.episode.observation()
    }

    /// The metrics so far.
    pub fn metrics(&self) -> &TrialMetrics {
        self.episode.metrics()
    }

    /// Why the trial ended, if it has.
    pub fn termination(&self) -> Option<Termination> {
        self.episode.termination()
    }

    /// True once the trial has ended.
    pub fn is_done(&self) -> bool {
        self.episode.is_done()
    }

    /// The road.
    pub fn road(&self) -> &Road {
        &self.road
    }

    /// The point-mass model with T's drawn parameters (what a planner that knew them would use).
    pub fn model(&self) -> &SceneModel {
        &self.model
    }

    /// T's driver in this trial (drawn parameters, true c).
    pub fn trailing_driver(&self) -> &Cidm {
        &self.driver
    }

    /// When T changed its mind (`world.cooperation_switch`), s; `None` before, or without.
    pub fn switch_time(&self) -> Option<f64> {
        self.cooperation.first_switch()
    }

    /// What T's change of mind changed in its driving: the largest difference of its speed,
    /// m/s, from the same trial without the switch under the same ego commands, since the
    /// first switch; `None` before it, or without.
    pub fn switch_speed_difference(&self) -> Option<f64> {
        self.twin.as_ref().map(|_| self.switch_speed_difference)
    }

    /// Changes T's cooperation level from the next step on: a driver who changes its mind
    /// (c in [0, 1]; out of range or NaN is refused and changes nothing).
    ///
    /// ```
    /// use traffic::config::TrafficConfig;
    /// use traffic::world::World;
    /// let mut w = World::new(&TrafficConfig::default(), 1.0, 3).unwrap();
    /// w.set_cooperation(0.0).unwrap();
    /// assert_eq!(w.trailing_driver().c, 0.0);
    /// assert!(w.set_cooperation(f64::NAN).is_err());
    /// ```
    pub fn set_cooperation(&mut self, c: f64) -> Result<(), TrafficConfigError> {
        check("c", c, Interval::closed(0.0, 1.0))?;
        self.driver.c = c;
        Ok(())
    }

    /// The configuration.
    pub fn config(&self) -> &TrafficConfig {
        &self.cfg
    }

    /// Simulated time in s.
    pub fn time(&self) -> f64 {
        self.snap.time
    }
}

/// The built-in world behind the world interface: its inherent methods, which never fail.
impl Sim for World {
    type Error = std::convert::Infallible;

    fn observation(&self) -> &Observation {
        World::observation(self)
    }

    fn snapshot(&self) -> &Snapshot {
        World::snapshot(self)
    }

    fn step_planner(&mut self, cmd: EgoCommand) -> Result<StepResult, Self::Error> {
        Ok(World::step_planner(self, cmd))
    }

    fn metrics(&self) -> &TrialMetrics {
        World::metrics(self)
    }

    fn is_done(&self) -> bool {
        World::is_done(self)
    }

    fn termination(&self) -> Option<Termination> {
        World::termination(self)
    }

    fn time(&self) -> f64 {
        World::time(self)
    }

    fn cooperation_now(&self) -> Option<f64> {
        Some(self.driver.c)
    }

    /// T's drawn C-IDM parameters and true c, and what its switch changed against the
    /// world's twin without it; the built-in world does not replay trials without the ego,
    /// so whether T gave way is not known here.
    fn ground_truth(&self) -> DriverTruth {
        let idm = &self.driver.idm;
        DriverTruth {
            name: None,
            model: "C-IDM".into(),
            cooperation: self.driver.c,
            desired_speed: idm.v0,
            accel: idm.a_max,
            decel: idm.b_comf,
            time_headway: idm.time_headway,
            min_gap: idm.s0,
            sigma: None,
            speed_factor: None,
            gave_way: None,
            speed_loss: None,
            lane_change_time: None,
            switch_time: self.cooperation.first_switch(),
            switches: self.cooperation.switches(),
            behaviour_changed: self
                .switch_speed_difference()
                .map(|d| d > self.cfg.world.cooperation_switch.behaviour_threshold),
            switch_speed_difference: self.switch_speed_difference(),
        }
    }
}

/// The sensor's observation of `s`: a function of the parts it reads, not a method, so that
/// the episode can hold the world's bookkeeping while it observes.
fn observe(
    sensor: &Sensor,
    road: &Road,
    s: &Snapshot,
    rng: &mut Xoshiro256PlusPlus,
) -> Observation {
    sensor.observe(
        road,
        s.time,
        &s.ego,
        s.ego_accel_cmd,
        &s.trailing,
        &s.lead,
        rng,
    )
}

/// The ego's commanded and actual acceleration after one world step of `dt`: the command
/// (a jerk integrated from the previous commanded acceleration, or an acceleration; NaN
/// holds the previous command) clamped to the ego's limits, overridden by a layer's brake
/// (`brake`: the deceleration, positive, at which the safety layer or the lane-end guard
/// brakes the ego; never softening a harder command), then through the actuator lag from
/// the previous actual acceleration. One definition for every world that moves the ego
/// (the built-in world and the SUMO world), so their egos respond alike.
pub fn ego_acceleration(
    cmd: EgoCommand,
    lim: &EgoLimits,
    wc: &WorldConfig,
    prev_cmd: f64,
    prev_accel: f64,
    brake: Option<f64>,
    dt: f64,
) -> (f64, f64) {
    let a_cmd = match cmd {
        EgoCommand::Jerk(j) => {
            let j = if j.is_nan() {
                0.0
            } else {
                j.clamp(lim.jerk_min, lim.jerk_max)
            };
            (prev_cmd + j * dt).clamp(lim.accel_min, lim.accel_max)
        }
        EgoCommand::Accel(a) => {
            if a.is_nan() {
                prev_cmd
            } else {
                a.clamp(lim.accel_min, lim.accel_max)
            }
        }
    };
    let target = brake.map_or(a_cmd, |b| a_cmd.min(-b));
    let a_act = if wc.actuator_lag.enabled {
        target + (prev_accel - target) * (-dt / wc.actuator_lag.time_constant).exp()
    } else {
        target
    };
    (a_cmd, a_act)
}
