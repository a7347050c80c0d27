//! The `[scenario]`, `[world]` and `[reward]` sections of the project's configuration file
//! (serde, TOML). `Default` gives the values of docs/model.md (or the documented tuned values);
//! every numeric field is validated with an error naming its dotted path, value and range.
//!
//! The full project file also holds sections owned by other crates, so each section is its
//! own struct; [`TrafficConfig`] bundles the three for tools that need only these.

use bounds::{Interval, check_in, check_order, join};
use serde::{Deserialize, Serialize};

use crate::error::TrafficConfigError;
use crate::idm::IdmParams;
use crate::road::RoadConfig;
use crate::sidm::NoiseParams;
use crate::vehicle::EgoLimits;

bounds::key_docs! {
    /// Vehicle footprint (all three vehicles share it).
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    #[serde(default, deny_unknown_fields)]
    pub struct VehicleSize {
        /// Vehicle length (all three vehicles), m; (0, 30].
        pub length: f64,
        /// Vehicle width, m; (0, 5].
        pub width: f64,
    }
}

impl Default for VehicleSize {
    fn default() -> Self {
        Self {
            length: 4.5,
            width: 1.8,
        }
    }
}

bounds::key_docs! {
    /// The ego: initial condition, reference speed, limits and its own driver model (used by
    /// the IDM/SIDM ego strategies only).
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    #[serde(default, deny_unknown_fields)]
    pub struct EgoConfig {
        /// The ego's initial arc distance to the merge point, m; (0, 5000], more than
        /// scenario.jitter.ego_position.
        pub distance_to_merge: f64,
        /// The ego's initial speed, m/s; [0, 60], more than scenario.jitter.ego_speed.
        pub speed: f64,
        /// The ego's initial commanded acceleration, m/s^2; [accel_min, accel_max].
        pub accel: f64,
        /// Reference speed v_ref of the reward (and v0 of the SIDM ego), m/s; [0, 60].
        pub v_ref: f64,
        /// Lowest jerk, m/s^3; [-50, 0].
        pub jerk_min: f64,
        /// Highest jerk, m/s^3; [0, 50].
        pub jerk_max: f64,
        /// Lowest commanded acceleration, m/s^2; [-50, 0].
        pub accel_min: f64,
        /// Highest commanded acceleration, m/s^2; [0, 50].
        pub accel_max: f64,
        /// IDM of the IDM/SIDM ego (v0 = v_ref by default).
        pub idm: IdmParams,
        /// Acceleration noise of the SIDM ego.
        pub sidm: NoiseParams,
    }
}

impl Default for EgoConfig {
    fn default() -> Self {
        Self {
            distance_to_merge: 140.0,
            speed: 20.0,
            accel: 0.0,
            v_ref: 20.0,
            jerk_min: -0.6,
            jerk_max: 0.6,
            accel_min: -8.0,
            accel_max: 4.0,
            idm: IdmParams {
                v0: 20.0,
                ..IdmParams::default()
            },
            sidm: NoiseParams::default(),
        }
    }
}

impl EgoConfig {
    /// Its jerk and acceleration limits.
    pub fn limits(&self) -> EgoLimits {
        EgoLimits {
            jerk_min: self.jerk_min,
            jerk_max: self.jerk_max,
            accel_min: self.accel_min,
            accel_max: self.accel_max,
        }
    }

    fn validate(&self, p: &str) -> Result<(), TrafficConfigError> {
        check_in(
            p,
            "distance_to_merge",
            self.distance_to_merge,
            Interval::open_closed(0.0, 5000.0),
        )?;
        check_in(p, "speed", self.speed, Interval::closed(0.0, 60.0))?;
        check_in(p, "v_ref", self.v_ref, Interval::closed(0.0, 60.0))?;
        check_in(p, "jerk_min", self.jerk_min, Interval::closed(-50.0, 0.0))?;
        check_in(p, "jerk_max", self.jerk_max, Interval::closed(0.0, 50.0))?;
        check_order(
            &join(p, "jerk_min"),
            self.jerk_min,
            &join(p, "jerk_max"),
            self.jerk_max,
        )?;
        check_in(p, "accel_min", self.accel_min, Interval::closed(-50.0, 0.0))?;
        check_in(p, "accel_max", self.accel_max, Interval::closed(0.0, 50.0))?;
        check_order(
            &join(p, "accel_min"),
            self.accel_min,
            &join(p, "accel_max"),
            self.accel_max,
        )?;
        check_in(
            p,
            "accel",
            self.accel,
            Interval::closed(self.accel_min, self.accel_max),
        )?;
        self.idm.validate(&join(p, "idm"))?;
        self.sidm.validate(&join(p, "sidm"))?;
        Ok(())
    }
}

bounds::key_docs! {
    /// The trailing vehicle T: initial condition and nominal C-IDM driver (without c, which the
    /// experiment sets per trial).
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    #[serde(default, deny_unknown_fields)]
    pub struct TrailingConfig {
        /// T's initial speed, m/s; (0, 60]. A file or --set that gives it without idm.v0 gives T
        /// the desired speed 1.2 x speed (30 at the default 25), so that T keeps cruising below
        /// it. With scenario.lead.gap absent it must stay below every drawn desired speed (idm.v0
        /// x world.driver_variation), or the lead car has no equilibrium gap to start at: a
        /// setting that lets a trial draw it at or above is refused with the value to change.
        pub speed: f64,
        /// T is placed so that TTM(T) = TTM(E) + U(ttm_offset_min, ttm_offset_max): the lower end,
        /// s; [-60, 60].
        pub ttm_offset_min: f64,
        /// Upper end of that offset, s; [-60, 60], at least ttm_offset_min.
        pub ttm_offset_max: f64,
        /// The trailing driver's nominal IDM parameters (c is the trial's).
        pub idm: IdmParams,
    }
}

impl Default for TrailingConfig {
    fn default() -> Self {
        Self {
            speed: 25.0,
            ttm_offset_min: 0.0,
            ttm_offset_max: 0.5,
            idm: IdmParams::default(),
        }
    }
}

impl TrailingConfig {
    /// T's desired speed over its initial speed when the configuration gives the speed alone
    /// (the paper's 30 / 25).
    pub const DESIRED_SPEED_RATIO: f64 = 1.2;

    fn validate(&self, p: &str) -> Result<(), TrafficConfigError> {
        check_in(p, "speed", self.speed, Interval::open_closed(0.0, 60.0))?;
        check_in(
            p,
            "ttm_offset_min",
            self.ttm_offset_min,
            Interval::closed(-60.0, 60.0),
        )?;
        check_in(
            p,
            "ttm_offset_max",
            self.ttm_offset_max,
            Interval::closed(-60.0, 60.0),
        )?;
        check_order(
            &join(p, "ttm_offset_min"),
            self.ttm_offset_min,
            &join(p, "ttm_offset_max"),
            self.ttm_offset_max,
        )?;
        self.idm.validate(&join(p, "idm"))
    }
}

bounds::key_docs! {
    /// The lead vehicle L (constant speed).
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
    #[serde(default, deny_unknown_fields)]
    pub struct LeadConfig {
        /// The lead car's speed, m/s; [0, 60]; absent: T's (jittered) initial speed.
        pub speed: Option<f64>,
        /// The lead car's bumper-to-bumper gap ahead of T, m; (0, 1000]; absent: T's IDM
        /// equilibrium gap at T's speed with T's (drawn) parameters.
        pub gap: Option<f64>,
    }
}

impl LeadConfig {
    fn validate(&self, p: &str) -> Result<(), TrafficConfigError> {
        if let Some(v) = self.speed {
            check_in(p, "speed", v, Interval::closed(0.0, 60.0))?;
        }
        if let Some(g) = self.gap {
            check_in(p, "gap", g, Interval::open_closed(0.0, 1000.0))?;
        }
        Ok(())
    }
}

bounds::key_docs! {
    /// Per-trial jitter of the initial conditions: each value is the half-width of a uniform,
    /// symmetric perturbation. T is placed *after* E's and T's speeds are jittered, so that
    /// the TTM offset keeps them on an intercept course; `trailing_position` then moves T off
    /// that course.
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    #[serde(default, deny_unknown_fields)]
    pub struct JitterConfig {
        /// Half-width of the uniform jitter of the ego's position, m; [0, 100].
        pub ego_position: f64,
        /// Half-width of the ego's speed jitter, m/s; [0, 20].
        pub ego_speed: f64,
        /// Half-width of T's position jitter (after its placement by the TTM offset), m; [0, 100].
        pub trailing_position: f64,
        /// Half-width of T's speed jitter, m/s; [0, 20].
        pub trailing_speed: f64,
    }
}

impl Default for JitterConfig {
    fn default() -> Self {
        Self {
            ego_position: 3.0,
            ego_speed: 1.0,
            trailing_position: 3.0,
            trailing_speed: 1.0,
        }
    }
}

impl JitterConfig {
    fn validate(&self, p: &str) -> Result<(), TrafficConfigError> {
        check_in(
            p,
            "ego_position",
            self.ego_position,
            Interval::closed(0.0, 100.0),
        )?;
        check_in(p, "ego_speed", self.ego_speed, Interval::closed(0.0, 20.0))?;
        check_in(
            p,
            "trailing_position",
            self.trailing_position,
            Interval::closed(0.0, 100.0),
        )?;
        check_in(
            p,
            "trailing_speed",
            self.trailing_speed,
            Interval::closed(0.0, 20.0),
        )?;
        Ok(())
    }
}

bounds::key_docs! {
    /// `[scenario]`: road, vehicles and initial conditions.
    ///
    /// # Example
    /// ```
    /// use traffic::config::ScenarioConfig;
    /// let s: ScenarioConfig = toml::from_str("[ego]\nspeed = 18.0").unwrap();
    /// assert_eq!(s.ego.speed, 18.0);
    /// assert_eq!(s.trailing.speed, 25.0); // default
    /// s.validate().unwrap();
    /// let bad: ScenarioConfig = toml::from_str("[ego]\nspeed = -1.0").unwrap();
    /// assert!(bad.validate().unwrap_err().to_string().contains("scenario.ego.speed"));
    /// ```
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
    #[serde(default, deny_unknown_fields)]
    pub struct ScenarioConfig {
        /// The merge lane's shape.
        pub road: RoadConfig,
        /// The vehicles' footprint.
        pub vehicle: VehicleSize,
        /// The ego: initial condition, reference speed, limits.
        pub ego: EgoConfig,
        /// The trailing vehicle T: initial condition and nominal driver.
        pub trailing: TrailingConfig,
        /// The lead vehicle L, at constant speed.
        pub lead: LeadConfig,
        /// Per-trial jitter of the initial conditions (half-widths of uniform perturbations).
        pub jitter: JitterConfig,
    }
}

impl ScenarioConfig {
    /// Checks every field (paths start with `scenario.`).
    pub fn validate(&self) -> Result<(), TrafficConfigError> {
        let p = "scenario";
        self.road.validate(&join(p, "road"))?;
        check_in(
            "scenario.vehicle",
            "length",
            self.vehicle.length,
            Interval::open_closed(0.0, 30.0),
        )?;
        check_in(
            "scenario.vehicle",
            "width",
            self.vehicle.width,
            Interval::open_closed(0.0, 5.0),
        )?;
        self.ego.validate(&join(p, "ego"))?;
        self.trailing.validate(&join(p, "trailing"))?;
        self.lead.validate(&join(p, "lead"))?;
        self.jitter.validate(&join(p, "jitter"))?;
        // An ego jittered onto or past the merge point has no time to merge to place T by.
        if self.ego.distance_to_merge <= self.jitter.ego_position {
            return Err(TrafficConfigError::Inconsistent {
                field: "scenario.ego.distance_to_merge".into(),
                value: self.ego.distance_to_merge,
                reason: format!(
                    "must exceed scenario.jitter.ego_position = {} so that every trial's ego \
                     starts before the merge point",
                    self.jitter.ego_position
                ),
            });
        }
        // A standing ego has an infinite time to merge, for which T cannot be placed on its
        // intercept course: refuse it here rather than in some trials' initial draw.
        if self.ego.speed <= self.jitter.ego_speed {
            return Err(TrafficConfigError::Inconsistent {
                field: "scenario.ego.speed".into(),
                value: self.ego.speed,
                reason: format!(
                    "must exceed scenario.jitter.ego_speed = {} so that every trial's ego \
                     starts moving (a standing ego never reaches the merge point)",
                    self.jitter.ego_speed
                ),
            });
        }
        Ok(())
    }
}

bounds::key_docs! {
    /// Per-trial draw of T's driver parameters around the nominal ones.
    ///
    /// Each parameter's scale range defaults to `[scale_min, scale_max]`; a parameter's own
    /// range (`v0_scale = [lo, hi]`, ...) replaces it for that parameter only, so wide draws of
    /// headway, acceleration and deceleration can keep the desired speed above the starting
    /// speed (a trial's lead car sits at T's equilibrium gap, which exists only below v0; the
    /// configuration check refuses ranges for which every draw of v0 is at or below T's start,
    /// and warns with the fraction of failing trials when some are).
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    #[serde(default, deny_unknown_fields)]
    pub struct DriverVariation {
        /// Draw T's v0, T, a_max and b per trial (feature switch); true/false.
        pub enabled: bool,
        /// Each of them is multiplied by U(scale_min, scale_max): the lower end; (0, 10].
        pub scale_min: f64,
        /// Upper end of the scale factor; (0, 10], at least scale_min.
        pub scale_max: f64,
        /// v0's own scale range [lo, hi], each end in (0, 10] (absent: [scale_min, scale_max]);
        /// a range under which a trial could draw v0 at or below T's start is refused.
        #[serde(skip_serializing_if = "Option::is_none")]
        pub v0_scale: Option<[f64; 2]>,
        /// The time headway's own scale range [lo, hi] (absent: [scale_min, scale_max]).
        #[serde(skip_serializing_if = "Option::is_none")]
        pub time_headway_scale: Option<[f64; 2]>,
        /// a_max's own scale range [lo, hi] (absent: [scale_min, scale_max]).
        #[serde(skip_serializing_if = "Option::is_none")]
        pub a_max_scale: Option<[f64; 2]>,
        /// b_comf's own scale range [lo, hi] (absent: [scale_min, scale_max]); hi x b_comf <=
        /// b_max.
        #[serde(skip_serializing_if = "Option::is_none")]
        pub b_comf_scale: Option<[f64; 2]>,
    }
}

impl Default for DriverVariation {
    fn default() -> Self {
        Self {
            enabled: true,
            scale_min: 0.9,
            scale_max: 1.1,
            v0_scale: None,
            time_headway_scale: None,
            a_max_scale: None,
            b_comf_scale: None,
        }
    }
}

impl DriverVariation {
    /// The scale ranges of v0, T, a_max and b_comf, in the order they are drawn.
    pub fn ranges(&self) -> [(&'static str, [f64; 2]); 4] {
        let common = [self.scale_min, self.scale_max];
        [
            ("v0_scale", self.v0_scale.unwrap_or(common)),
            (
                "time_headway_scale",
                self.time_headway_scale.unwrap_or(common),
            ),
            ("a_max_scale", self.a_max_scale.unwrap_or(common)),
            ("b_comf_scale", self.b_comf_scale.unwrap_or(common)),
        ]
    }
}

bounds::key_docs! {
    /// Acceleration noise on T (SIDM formulation of [`crate::sidm`]).
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    #[serde(default, deny_unknown_fields)]
    pub struct TrailingNoise {
        /// SIDM acceleration noise on T (feature switch); true/false.
        pub enabled: bool,
        /// Its intensity Q, m^2/s^3; [0, 10].
        pub q: f64,
        /// Its correlation time, s (0 = white noise); [0, 100].
        pub correlation_time: f64,
    }
}

impl Default for TrailingNoise {
    fn default() -> Self {
        let n = NoiseParams::default();
        Self {
            enabled: true,
            q: n.q,
            correlation_time: n.correlation_time,
        }
    }
}

impl TrailingNoise {
    /// The noise parameters.
    pub fn noise(&self) -> NoiseParams {
        NoiseParams {
            q: self.q,
            correlation_time: self.correlation_time,
        }
    }
}

bounds::key_docs! {
    /// First-order lag between the ego's commanded and actual acceleration.
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    #[serde(default, deny_unknown_fields)]
    pub struct ActuatorLag {
        /// First-order lag on the ego's acceleration (feature switch); true/false.
        pub enabled: bool,
        /// Its time constant, s; (0, 10].
        pub time_constant: f64,
    }
}

impl Default for ActuatorLag {
    fn default() -> Self {
        Self {
            enabled: true,
            time_constant: 0.2,
        }
    }
}

bounds::key_docs! {
    /// Gaussian sensor noise on observed path positions and speeds of all three vehicles.
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    #[serde(default, deny_unknown_fields)]
    pub struct SensorConfig {
        /// Gaussian sensor noise on observed positions and speeds (off: exact observations);
        /// true/false.
        pub enabled: bool,
        /// Standard deviation of the position noise, m; [0, 100].
        pub position_std: f64,
        /// Standard deviation of the speed noise, m/s; [0, 100].
        pub speed_std: f64,
    }
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            position_std: 0.3,
            speed_std: 0.2,
        }
    }
}

bounds::key_docs! {
    /// The safety layer: hard braking when E and T are closer than `d_safety`.
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    #[serde(default, deny_unknown_fields)]
    pub struct SafetyConfig {
        /// The safety layer: the vehicle behind brakes when E and T are closer than d_safety (off:
        /// nobody brakes; the hard-brake metric still counts distances); true/false.
        pub enabled: bool,
        /// Its distance threshold between centres, m; [0, 1000]; equal to reward.d_safety.
        pub d_safety: f64,
        /// Its braking deceleration (positive), m/s^2; (0, 50].
        pub b_hard: f64,
    }
}

impl Default for SafetyConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            d_safety: 15.0,
            b_hard: 6.0,
        }
    }
}

/// How T's cooperation changes during a trial (`world.cooperation_switch.mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SwitchMode {
    /// One switch, when the ego's time to the merge point first drops to a threshold drawn
    /// from U(ttm_min, ttm_max).
    #[default]
    Once,
    /// A two-state Markov chain between the trial's c and the other regime: at each world
    /// step T switches with probability `1 - exp(-rate dt)`, from the trial's start on.
    Markov,
}

bounds::key_docs! {
    /// T changing its mind during the trial: its cooperation switches between the trial's c
    /// and another value, once at a drawn moment or as a two-state Markov chain, drawn from a
    /// stream of its own (so that every other draw of the trial stays as it is).
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    #[serde(default, deny_unknown_fields)]
    pub struct CooperationSwitch {
        /// Switch T's cooperation during the trial; true/false.
        pub enabled: bool,
        /// "once" (a single switch before the merge point) or "markov" (switches at a rate).
        #[serde(skip_serializing_if = "is_once")]
        pub mode: SwitchMode,
        /// c after the switch; [0, 1]; absent: 1 - c (a yielding driver stops yielding, a
        /// non-yielding one starts).
        pub to: Option<f64>,
        /// The switch comes when the ego's time to the merge point first drops to U(ttm_min,
        /// ttm_max): the lower end, s; [0, 60] (mode "once").
        pub ttm_min: f64,
        /// Upper end of that time, s; [0, 60], at least ttm_min (mode "once").
        pub ttm_max: f64,
        /// Hazard of a switch, 1/s: T switches at each world step with probability
        /// 1 - exp(-rate dt); [0, 100] (mode "markov").
        #[serde(skip_serializing_if = "is_default_rate")]
        pub rate: f64,
        /// The switch changed T's driving when its speed differs by more than this, at some
        /// step after the switch, from the same trial without the switch under the same ego
        /// commands (`behaviour_changed`), m/s; (0, 50].
        #[serde(skip_serializing_if = "is_default_behaviour_threshold")]
        pub behaviour_threshold: f64,
    }
}

fn is_default_behaviour_threshold(x: &f64) -> bool {
    *x == CooperationSwitch::default().behaviour_threshold
}

fn is_once(m: &SwitchMode) -> bool {
    *m == SwitchMode::Once
}

fn is_default_rate(r: &f64) -> bool {
    *r == CooperationSwitch::default().rate
}

impl Default for CooperationSwitch {
    fn default() -> Self {
        Self {
            enabled: false,
            mode: SwitchMode::Once,
            to: None,
            ttm_min: 0.0,
            ttm_max: 3.0,
            rate: 0.1,
            behaviour_threshold: 0.5,
        }
    }
}

impl CooperationSwitch {
    fn is_default(&self) -> bool {
        *self == Self::default()
    }

    fn validate(&self) -> Result<(), TrafficConfigError> {
        let p = "world.cooperation_switch";
        if let Some(to) = self.to {
            check_in(p, "to", to, Interval::closed(0.0, 1.0))?;
        }
        check_in(p, "ttm_min", self.ttm_min, Interval::closed(0.0, 60.0))?;
        check_in(p, "ttm_max", self.ttm_max, Interval::closed(0.0, 60.0))?;
        check_order(
            &join(p, "ttm_min"),
            self.ttm_min,
            &join(p, "ttm_max"),
            self.ttm_max,
        )?;
        check_in(p, "rate", self.rate, Interval::closed(0.0, 100.0))?;
        check_in(
            p,
            "behaviour_threshold",
            self.behaviour_threshold,
            Interval::open_closed(0.0, 50.0),
        )?;
        Ok(())
    }

    /// The c after the switch of a trial whose c is `c`.
    pub fn target(&self, c: f64) -> f64 {
        self.to.unwrap_or(1.0 - c)
    }
}

/// Which world runs the trials (`[world] kind`). The built-in world ignores it; the trial
/// loop of the `mergeplan` crate picks the world by it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WorldKind {
    /// This crate's merge world (`crate::world::World`).
    #[default]
    Builtin,
    /// Eclipse SUMO through TraCI, configured by the `[sumo]` section (the `sumo-world`
    /// crate).
    Sumo,
}

impl WorldKind {
    /// True for [`WorldKind::Builtin`] (the default, left out when a configuration is
    /// written, so that files of the built-in world read as they always have).
    pub fn is_builtin(&self) -> bool {
        *self == WorldKind::Builtin
    }
}

bounds::key_docs! {
    /// `[world]`: time steps, termination, fidelity features, sensor, safety layer.
    ///
    /// # Example
    /// ```
    /// use traffic::config::WorldConfig;
    /// let w = WorldConfig::default();
    /// assert_eq!(w.substeps(), 4); // 0.2 s planner step / 0.05 s world step
    /// let ideal = WorldConfig::ideal();
    /// assert!(!ideal.sensor.enabled && ideal.dt == ideal.planner_dt);
    /// ```
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    #[serde(default, deny_unknown_fields)]
    pub struct WorldConfig {
        /// The world the trials run in: "builtin" (this project's merge world, the default, not
        /// written) or "sumo" (Eclipse SUMO over TraCI, configured by the `[sumo]` section;
        /// scripts/install-sumo.sh installs it).
        #[serde(skip_serializing_if = "WorldKind::is_builtin")]
        pub kind: WorldKind,
        /// World integration step, s; (0, 1].
        pub dt: f64,
        /// Planner step, s; an integer multiple of dt, (0, 10].
        pub planner_dt: f64,
        /// Trial time limit, s; (0, 3600].
        pub max_time: f64,
        /// The trial ends only once the ego is at least this far past the merge point (and
        /// observe_after_merge has passed), m; [0, 5000]. The world's end alone: the planner's
        /// episode has its own (planner.end_past_merge).
        pub end_past_merge: f64,
        /// The trial runs on this long after the ego has entered T's lane (where its lane joins the
        /// main lane on the built-in road, at its lane change beside an acceleration lane), so that
        /// T's reaction to the ego in its lane is seen, s; [0, 3600]. The trial ends when both this
        /// and end_past_merge hold.
        pub observe_after_merge: f64,
        /// End the trial at the first collision; true/false.
        pub terminate_on_collision: bool,
        /// Per-trial draw of T's driver parameters around the nominal ones.
        pub driver_variation: DriverVariation,
        /// SIDM acceleration noise on T.
        pub trailing_noise: TrailingNoise,
        /// Actuator lag on the ego.
        pub actuator_lag: ActuatorLag,
        /// Gaussian sensor noise.
        pub sensor: SensorConfig,
        /// The safety layer.
        pub safety: SafetyConfig,
        /// T changing its mind during the trial (off by default, the paper; written only when
        /// set).
        #[serde(skip_serializing_if = "CooperationSwitch::is_default")]
        pub cooperation_switch: CooperationSwitch,
    }
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            kind: WorldKind::Builtin,
            dt: 0.05,
            planner_dt: 0.2,
            max_time: 20.0,
            end_past_merge: 60.0,
            observe_after_merge: 5.0,
            terminate_on_collision: true,
            driver_variation: DriverVariation::default(),
            trailing_noise: TrailingNoise::default(),
            actuator_lag: ActuatorLag::default(),
            sensor: SensorConfig::default(),
            safety: SafetyConfig::default(),
            cooperation_switch: CooperationSwitch::default(),
        }
    }
}

impl WorldConfig {
    /// Every fidelity feature off (including the safety layer) and the world stepped at the
    /// planner's dt: then a world step is exactly the planner's point-mass model.
    pub fn ideal() -> Self {
        let d = Self::default();
        Self {
            dt: d.planner_dt,
            driver_variation: DriverVariation {
                enabled: false,
                ..d.driver_variation
            },
            trailing_noise: TrailingNoise {
                enabled: false,
                ..d.trailing_noise
            },
            actuator_lag: ActuatorLag {
                enabled: false,
                ..d.actuator_lag
            },
            sensor: SensorConfig {
                enabled: false,
                ..d.sensor
            },
            safety: SafetyConfig {
                enabled: false,
                ..d.safety
            },
            ..d
        }
    }

    /// World steps per planner step (`planner_dt / dt`, validated to be an integer).
    pub fn substeps(&self) -> usize {
        (self.planner_dt / self.dt).round() as usize
    }

    /// Checks every field (paths start with `world.`).
    pub fn validate(&self) -> Result<(), TrafficConfigError> {
        let p = "world";
        check_in(p, "dt", self.dt, Interval::open_closed(0.0, 1.0))?;
        check_in(
            p,
            "planner_dt",
            self.planner_dt,
            Interval::open_closed(0.0, 10.0),
        )?;
        let ratio = self.planner_dt / self.dt;
        if (ratio - ratio.round()).abs() > 1e-9 * ratio || ratio.round() < 1.0 {
            return Err(TrafficConfigError::Inconsistent {
                field: "world.planner_dt".into(),
                value: self.planner_dt,
                reason: format!(
                    "must be a positive integer multiple of world.dt = {}",
                    self.dt
                ),
            });
        }
        check_in(
            p,
            "max_time",
            self.max_time,
            Interval::open_closed(0.0, 3600.0),
        )?;
        check_in(
            p,
            "end_past_merge",
            self.end_past_merge,
            Interval::closed(0.0, 5000.0),
        )?;
        check_in(
            p,
            "observe_after_merge",
            self.observe_after_merge,
            Interval::closed(0.0, 3600.0),
        )?;
        self.cooperation_switch.validate()?;
        let dv = &self.driver_variation;
        check_in(
            "world.driver_variation",
            "scale_min",
            dv.scale_min,
            Interval::open_closed(0.0, 10.0),
        )?;
        check_in(
            "world.driver_variation",
            "scale_max",
            dv.scale_max,
            Interval::open_closed(0.0, 10.0),
        )?;
        check_order(
            "world.driver_variation.scale_min",
            dv.scale_min,
            "world.driver_variation.scale_max",
            dv.scale_max,
        )?;
        for (name, [lo, hi]) in dv.ranges() {
            let field = format!("world.driver_variation.{name}");
            check_in(&field, "0", lo, Interval::open_closed(0.0, 10.0))?;
            check_in(&field, "1", hi, Interval::open_closed(0.0, 10.0))?;
            check_order(&format!("{field}[0]"), lo, &format!("{field}[1]"), hi)?;
        }
        self.trailing_noise
            .noise()
            .validate("world.trailing_noise")?;
        check_in(
            "world.actuator_lag",
            "time_constant",
            self.actuator_lag.time_constant,
            Interval::open_closed(0.0, 10.0),
        )?;
        check_in(
            "world.sensor",
            "position_std",
            self.sensor.position_std,
            Interval::closed(0.0, 100.0),
        )?;
        check_in(
            "world.sensor",
            "speed_std",
            self.sensor.speed_std,
            Interval::closed(0.0, 100.0),
        )?;
        check_in(
            "world.safety",
            "d_safety",
            self.safety.d_safety,
            Interval::closed(0.0, 1000.0),
        )?;
        check_in(
            "world.safety",
            "b_hard",
            self.safety.b_hard,
            Interval::open_closed(0.0, 50.0),
        )?;
        Ok(())
    }
}

bounds::key_docs! {
    /// `[reward]`: the paper's reward
    /// `R(s) = -lambda_speed |v_E - v_ref| - lambda_accel |a_E| -
    /// lambda_hard_brake 1[d(E,T) < d_safety]`
    /// and the discount.
    ///
    /// # Example
    /// ```
    /// use traffic::config::RewardConfig;
    /// let r = RewardConfig::default();
    /// assert_eq!(r.reward(22.0, -0.5, 14.0, 20.0), -2.0 - 0.5 - 100.0);
    /// assert_eq!(r.reward(20.0, 0.0, 15.0, 20.0), 0.0);
    /// ```
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    #[serde(default, deny_unknown_fields)]
    pub struct RewardConfig {
        /// lambda_1, weight of the speed deviation |v_E - v_ref| per step; [0, 1e6].
        pub lambda_speed: f64,
        /// lambda_2, weight of |a_E| per step; [0, 1e6].
        pub lambda_accel: f64,
        /// lambda_3, penalty per step of the hard-brake indicator dist(E, T) < d_safety; [0, 1e9].
        pub lambda_hard_brake: f64,
        /// The indicator's distance threshold, m; [0, 1000]; equal to world.safety.d_safety.
        pub d_safety: f64,
        /// Discount factor per planner step; (0, 1].
        pub discount: f64,
    }
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            lambda_speed: 1.0,
            lambda_accel: 1.0,
            lambda_hard_brake: 100.0,
            d_safety: 15.0,
            discount: 0.95,
        }
    }
}

impl RewardConfig {
    /// The reward of a state with ego speed `v_e`, ego acceleration `a_e`, Euclidean E-T
    /// centre distance `dist`, for reference speed `v_ref`.
    #[inline]
    pub fn reward(&self, v_e: f64, a_e: f64, dist: f64, v_ref: f64) -> f64 {
        let brake = if dist < self.d_safety {
            self.lambda_hard_brake
        } else {
            0.0
        };
        -self.lambda_speed * (v_e - v_ref).abs() - self.lambda_accel * a_e.abs() - brake
    }

    /// Checks every field (paths start with `reward.`).
    pub fn validate(&self) -> Result<(), TrafficConfigError> {
        let p = "reward";
        check_in(
            p,
            "lambda_speed",
            self.lambda_speed,
            Interval::closed(0.0, 1e6),
        )?;
        check_in(
            p,
            "lambda_accel",
            self.lambda_accel,
            Interval::closed(0.0, 1e6),
        )?;
        check_in(
            p,
            "lambda_hard_brake",
            self.lambda_hard_brake,
            Interval::closed(0.0, 1e9),
        )?;
        check_in(p, "d_safety", self.d_safety, Interval::closed(0.0, 1000.0))?;
        check_in(
            p,
            "discount",
            self.discount,
            Interval::open_closed(0.0, 1.0),
        )?;
        Ok(())
    }
}

/// The three sections together, for tools that read only them (the full project file is
/// assembled by the `mergeplan` crate).
///
/// # Example
/// ```
/// use traffic::config::TrafficConfig;
/// let cfg = TrafficConfig::from_toml_str("[world]\ndt = 0.1\n[reward]\ndiscount = 0.9").unwrap();
/// assert_eq!(cfg.world.dt, 0.1);
/// assert!(TrafficConfig::from_toml_str("[world]\ndt = 0.0").is_err());
/// assert!(TrafficConfig::from_toml_str("[world]\nbogus = 1").is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct TrafficConfig {
    /// `[scenario]`.
    pub scenario: ScenarioConfig,
    /// `[world]`.
    pub world: WorldConfig,
    /// `[reward]`.
    pub reward: RewardConfig,
}

impl TrafficConfig {
    /// Validates each section and their consistency (`reward.d_safety` must equal
    /// `world.safety.d_safety`: the planner's penalty and the world's layer use one
    /// threshold).
    pub fn validate(&self) -> Result<(), TrafficConfigError> {
        self.scenario.validate()?;
        self.world.validate()?;
        self.reward.validate()?;
        let dv = &self.world.driver_variation;
        if dv.enabled {
            let t = &self.scenario.trailing;
            let ranges = dv.ranges();
            // A v0 range that could draw v0 at or below T's start is refused below
            // ([`TrafficConfig::infeasible_draw_fraction`]).
            let b_hi = ranges[3].1[1];
            if t.idm.b_comf * b_hi > t.idm.b_max {
                return Err(TrafficConfigError::Inconsistent {
                    field: "world.driver_variation.b_comf_scale".into(),
                    value: b_hi,
                    reason: format!(
                        "the highest drawn b_comf = {} x {} must not exceed \
                         scenario.trailing.idm.b_max = {}",
                        b_hi, t.idm.b_comf, t.idm.b_max
                    ),
                });
            }
        }
        if self.reward.d_safety != self.world.safety.d_safety {
            return Err(TrafficConfigError::Inconsistent {
                field: "reward.d_safety".into(),
                value: self.reward.d_safety,
                reason: format!(
                    "must equal world.safety.d_safety = {}",
                    self.world.safety.d_safety
                ),
            });
        }
        let f = self.infeasible_draw_fraction();
        if f > 0.0 {
            let t = &self.scenario.trailing;
            let j = self.scenario.jitter.trailing_speed;
            let low = if dv.enabled { dv.ranges()[0].1[0] } else { 1.0 };
            // The draws are continuous, so either bound itself is safe; both are rounded
            // to the tenth on the safe side.
            let v0_needed = ((t.speed + j) / low * 10.0).ceil() / 10.0;
            let speed_max = ((t.idm.v0 * low - j) * 10.0).floor() / 10.0;
            let mut lower = if speed_max > 0.0 {
                format!(", lower scenario.trailing.speed to at most {speed_max:.1}")
            } else {
                String::new()
            };
            if dv.enabled {
                let scale_needed = ((t.speed + j) / t.idm.v0 * 100.0).ceil() / 100.0;
                lower += &format!(
                    ", raise the low end of world.driver_variation.v0_scale to at least \
                     {scale_needed:.2}"
                );
            }
            return Err(TrafficConfigError::Inconsistent {
                field: "scenario.trailing.speed".into(),
                value: t.speed,
                reason: format!(
                    "T could start at {:.1} m/s (+- scenario.jitter.trailing_speed = {j}), at or \
                     above its lowest drawn desired speed scenario.trailing.idm.v0 = {} x {low} \
                     (world.driver_variation) = {:.1} m/s, where the lead car has no \
                     equilibrium gap to start at: {:.1} % of the trials would fail. Set \
                     scenario.trailing.idm.v0 to at least {v0_needed:.1}{lower}, or give \
                     scenario.lead.gap",
                    t.speed + j,
                    t.idm.v0,
                    t.idm.v0 * low,
                    100.0 * f,
                ),
            });
        }
        Ok(())
    }

    /// The fraction of trials whose initial draw fails because T starts at or above its
    /// drawn desired speed, where the lead car's equilibrium gap does not exist (with
    /// `scenario.lead.gap` absent): T's speed is `U(speed - j, speed + j)` (`j` =
    /// `scenario.jitter.trailing_speed`), its desired speed `v0 * U(scale_min, scale_max)`
    /// (`world.driver_variation`; `v0` itself when off), independent draws, and a draw fails
    /// when the speed is at least the desired speed. 0 with a given lead gap.
    ///
    /// ```
    /// use traffic::config::TrafficConfig;
    /// let mut cfg = TrafficConfig::default();
    /// assert_eq!(cfg.infeasible_draw_fraction(), 0.0); // 25 +- 1 against 30 * [0.9, 1.1]
    /// cfg.scenario.trailing.speed = 28.0; // U(27, 29) against U(27, 33): (28 - 27) / 6
    /// assert!((cfg.infeasible_draw_fraction() - 1.0 / 6.0).abs() < 1e-12);
    /// ```
    pub fn infeasible_draw_fraction(&self) -> f64 {
        if self.scenario.lead.gap.is_some() {
            return 0.0;
        }
        let t = &self.scenario.trailing;
        let j = self.scenario.jitter.trailing_speed;
        let dv = &self.world.driver_variation;
        let (smin, smax) = if dv.enabled {
            let [lo, hi] = dv.ranges()[0].1;
            (lo, hi)
        } else {
            (1.0, 1.0)
        };
        let (c, d) = (t.idm.v0 * smin, t.idm.v0 * smax);
        let (a, b) = ((t.speed - j).max(0.0), (t.speed + j).max(0.0));
        // P(x >= y) for x ~ U(a, b), y ~ U(c, d): the mean over x of P(y <= x), which is
        // (clamp(x, c, d) - c) / (d - c) (a step at c when c = d).
        let cdf = |x: f64| {
            if d > c {
                ((x.clamp(c, d) - c) / (d - c)).clamp(0.0, 1.0)
            } else if x >= c {
                1.0
            } else {
                0.0
            }
        };
        if b <= a {
            return cdf(a);
        }
        // The integral of the piecewise linear cdf over [a, b], exact by the trapezoid rule
        // on the pieces split at c and d.
        let mut knots = vec![a, b];
        for k in [c, d] {
            if k > a && k < b {
                knots.push(k);
            }
        }
        knots.sort_by(f64::total_cmp);
        let area: f64 = knots
            .windows(2)
            .map(|w| 0.5 * (cdf(w[0]) + cdf(w[1])) * (w[1] - w[0]))
            .sum();
        (area / (b - a)).clamp(0.0, 1.0)
    }

    /// Parses TOML text ([`complete_dependent_settings`] applied) and validates it.
    #[cfg(feature = "toml")]
    pub fn from_toml_str(text: &str) -> Result<Self, TrafficConfigError> {
        let parse = |e: toml::de::Error| TrafficConfigError::Parse(e.to_string());
        let mut table: toml::Table = toml::from_str(text).map_err(parse)?;
        let cfg: Self = if complete_dependent_settings(&mut table) {
            table.try_into().map_err(parse)?
        } else {
            toml::from_str(text).map_err(parse)?
        };
        cfg.validate()?;
        Ok(cfg)
    }

    /// The configuration as TOML text (every field written out).
    #[cfg(feature = "toml")]
    pub fn to_toml_string(&self) -> String {
        toml::to_string_pretty(self)
            .expect("plain structs of numbers and booleans always serialise")
    }
}

/// Fills in, in a configuration's TOML table, the settings that follow others the table gives
/// without them: `scenario.trailing.speed` without `scenario.trailing.idm.v0` gives T the
/// desired speed [`TrailingConfig::DESIRED_SPEED_RATIO`] x the speed, so that raising the speed
/// keeps T a driver who cruises below its desired speed, as at the defaults (25 and 30). True
/// when it changed the table.
///
/// ```
/// let mut t: toml::Table = toml::from_str("[scenario.trailing]\nspeed = 28").unwrap();
/// assert!(traffic::config::complete_dependent_settings(&mut t));
/// let cfg: traffic::config::ScenarioConfig = t["scenario"].clone().try_into().unwrap();
/// assert!((cfg.trailing.idm.v0 - 33.6).abs() < 1e-12);
/// ```
#[cfg(feature = "toml")]
pub fn complete_dependent_settings(table: &mut toml::Table) -> bool {
    let Some(toml::Value::Table(trailing)) = table
        .get_mut("scenario")
        .and_then(|s| s.as_table_mut())
        .and_then(|s| s.get_mut("trailing"))
    else {
        return false;
    };
    let speed = match trailing.get("speed") {
        Some(toml::Value::Float(x)) => *x,
        Some(toml::Value::Integer(i)) => *i as f64,
        // Absent, or of a wrong type that parsing reports.
        _ => return false,
    };
    let idm = trailing
        .entry("idm")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let Some(idm) = idm.as_table_mut() else {
        return false;
    };
    if idm.contains_key("v0") {
        return false;
    }
    idm.insert(
        "v0".into(),
        toml::Value::Float(TrailingConfig::DESIRED_SPEED_RATIO * speed),
    );
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_roundtrip() {
        let cfg = TrafficConfig::default();
        cfg.validate().unwrap();
        let text = cfg.to_toml_string();
        assert_eq!(TrafficConfig::from_toml_str(&text).unwrap(), cfg);
        WorldConfig::ideal().validate().unwrap();
    }

    fn err_field(text: &str) -> String {
        match TrafficConfig::from_toml_str(text).unwrap_err() {
            TrafficConfigError::OutOfRange(e) => e.field,
            TrafficConfigError::Misordered(e) => e.low_field,
            TrafficConfigError::Inconsistent { field, .. } => field,
            TrafficConfigError::Parse(m) => format!("parse: {m}"),
        }
    }

    #[test]
    fn errors_name_the_field() {
        assert_eq!(
            err_field("[scenario.ego]\nspeed = 100.0"),
            "scenario.ego.speed"
        );
        assert_eq!(
            err_field("[scenario.ego]\njerk_min = 0.5\njerk_max = 0.6"),
            "scenario.ego.jerk_min"
        );
        assert_eq!(
            err_field("[scenario.ego]\njerk_min = -0.5\njerk_max = -0.6"),
            "scenario.ego.jerk_max"
        );
        assert_eq!(
            err_field("[scenario.trailing.idm]\nv0 = nan"),
            "scenario.trailing.idm.v0"
        );
        assert_eq!(
            err_field("[scenario.ego.idm]\ndelta = inf"),
            "scenario.ego.idm.delta"
        );
        assert_eq!(
            err_field("[scenario.road]\nstart_heading_deg = 0.0"),
            "scenario.road.start_heading_deg"
        );
        assert_eq!(
            err_field("[scenario.lead]\ngap = -1.0"),
            "scenario.lead.gap"
        );
        assert_eq!(err_field("[world]\ndt = 0.03"), "world.planner_dt");
        assert_eq!(
            err_field("[world.safety]\nb_hard = 0.0"),
            "world.safety.b_hard"
        );
        assert_eq!(
            err_field("[world.trailing_noise]\nq = -0.1"),
            "world.trailing_noise.q"
        );
        assert_eq!(
            err_field("[world.driver_variation]\nscale_min = 1.2"),
            "world.driver_variation.scale_min"
        );
        // Wide draws that could put v0 below T's start are refused, one v0 range fixes it.
        let wide = "[world.driver_variation]\nscale_min = 0.6\nscale_max = 1.4\n";
        // v0 x U(0.6, 1.4) = U(18, 42) against T's start U(24, 26): some trials would fail
        // (P(v0 <= x) = (25 - 18) / 24 by hand), so it is refused with the values to set.
        let mut w = TrafficConfig::default();
        w.world.driver_variation.scale_min = 0.6;
        w.world.driver_variation.scale_max = 1.4;
        assert!((w.infeasible_draw_fraction() - 7.0 / 24.0).abs() < 1e-12);
        let e = TrafficConfig::from_toml_str(wide).unwrap_err().to_string();
        assert!(e.contains("29.2 % of the trials would fail"), "{e}");
        assert!(e.contains("v0_scale to at least 0.87"), "{e}");
        w.world.driver_variation.v0_scale = Some([0.87, 1.4]);
        w.validate().unwrap();
        TrafficConfig::from_toml_str(&format!("{wide}v0_scale = [0.9, 1.4]")).unwrap();
        assert_eq!(
            err_field(&format!("{wide}v0_scale = [1.4, 0.9]")),
            "world.driver_variation.v0_scale[0]"
        );
        assert_eq!(
            err_field("[world.driver_variation]\nb_comf_scale = [1.0, 4.5]"),
            "world.driver_variation.b_comf_scale"
        );
        assert_eq!(err_field("[reward]\ndiscount = 1.5"), "reward.discount");
        assert_eq!(err_field("[reward]\nd_safety = 10.0"), "reward.d_safety");
        assert!(err_field("[scenario.ego]\nspeeed = 1.0").starts_with("parse"));
        let msg = TrafficConfig::from_toml_str("[scenario.ego]\nspeed = 100.0")
            .unwrap_err()
            .to_string();
        assert_eq!(
            msg,
            "scenario.ego.speed = 100 is out of range; allowed: [0, 60]"
        );
    }
}
