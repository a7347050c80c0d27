//! The `[sumo]` section of the project's configuration: where SUMO is, how it steps, the
//! road's SUMO-only numbers (the acceleration lane), and the population of main-lane drivers
//! each trial draws its trailing driver from.
//!
//! ```
//! use sumo_world::config::{Param, SumoSection};
//! let s: SumoSection = toml::from_str(r#"
//!     accel_lane = 150.0
//!     [[drivers]]
//!     name = "krauss"
//!     model = "Krauss"
//!     sigma = [0.2, 0.6]
//! "#).unwrap();
//! assert_eq!(s.drivers[0].sigma, Some(Param::Uniform(0.2, 0.6)));
//! assert_eq!(s.drivers[0].decel, Param::Fixed(4.5)); // SUMO's default
//! ```

use std::collections::BTreeMap;
use std::fmt;
use std::path::PathBuf;

use bounds::{Interval, RangeError, check, check_in};
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::{Deserialize, Serialize, Serializer};

use crate::error::SumoConfigError;

/// A driver parameter: one value, or a range that each trial draws from uniformly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Param {
    /// Always this value (TOML: a number).
    Fixed(f64),
    /// Uniform on `[lo, hi]` per trial (TOML: `[lo, hi]`).
    Uniform(f64, f64),
}

impl Param {
    /// The smallest value it takes.
    pub fn min(&self) -> f64 {
        match *self {
            Param::Fixed(x) => x,
            Param::Uniform(lo, _) => lo,
        }
    }

    /// The largest value it takes.
    pub fn max(&self) -> f64 {
        match *self {
            Param::Fixed(x) => x,
            Param::Uniform(_, hi) => hi,
        }
    }

    /// Checks both ends against `allowed` and their order; `field` names it in the error.
    pub fn check(&self, field: &str, allowed: Interval) -> Result<(), RangeError> {
        match *self {
            Param::Fixed(x) => check(field, x, allowed),
            Param::Uniform(lo, hi) => {
                check(&format!("{field}[0]"), lo, allowed)?;
                check(&format!("{field}[1]"), hi, allowed)?;
                if lo > hi {
                    return Err(RangeError::new(
                        format!("{field}[1]"),
                        hi,
                        format!("at least {field}[0] = {lo}"),
                    ));
                }
                Ok(())
            }
        }
    }

    /// The value for a uniform draw `u` in `[0, 1)`: `lo + (hi - lo) u`.
    pub fn at(&self, u: f64) -> f64 {
        match *self {
            Param::Fixed(x) => x,
            Param::Uniform(lo, hi) => lo + (hi - lo) * u,
        }
    }
}

impl Serialize for Param {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match *self {
            Param::Fixed(x) => s.serialize_f64(x),
            Param::Uniform(lo, hi) => [lo, hi].serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for Param {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Param;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number or a range [low, high]")
            }
            fn visit_f64<E: de::Error>(self, x: f64) -> Result<Param, E> {
                Ok(Param::Fixed(x))
            }
            fn visit_i64<E: de::Error>(self, x: i64) -> Result<Param, E> {
                Ok(Param::Fixed(x as f64))
            }
            fn visit_u64<E: de::Error>(self, x: u64) -> Result<Param, E> {
                Ok(Param::Fixed(x as f64))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Param, A::Error> {
                let lo: f64 = seq
                    .next_element()?
                    .ok_or_else(|| de::Error::invalid_length(0, &self))?;
                let hi: f64 = seq
                    .next_element()?
                    .ok_or_else(|| de::Error::invalid_length(1, &self))?;
                if seq.next_element::<f64>()?.is_some() {
                    return Err(de::Error::invalid_length(3, &self));
                }
                Ok(Param::Uniform(lo, hi))
            }
        }
        d.deserialize_any(V)
    }
}

/// SUMO's integration of positions (`--step-method.ballistic`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepMethod {
    /// SUMO's default: `v' = v + a dt`, `x' = x + v' dt`.
    #[default]
    Euler,
    /// `x' = x + v dt + a dt^2 / 2` (the built-in world's point mass).
    Ballistic,
}

bounds::key_docs! {
    /// One kind of main-lane driver: a SUMO vehicle type whose parameters each trial draws.
    /// Defaults are SUMO 1.28's own for a passenger car (IDM: accel 2.6, decel 4.5, tau 1,
    /// minGap 2.5, delta 4; Krauss's sigma 0.5), a desired speed of 30 m/s and no speed
    /// deviation. Its
    /// `lcCooperative` is the trial's cooperation level c (`experiment.c_values`).
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    #[serde(default, deny_unknown_fields)]
    pub struct DriverType {
        /// A driver type of the population (one `[[sumo.drivers]]` table each; its lcCooperative is
        /// the trial's c): its name, recorded with each trial; not empty, without '"', '<' or '&'.
        pub name: String,
        /// Its relative weight in the population; (0, 1e9].
        pub weight: f64,
        /// SUMO's carFollowModel: Krauss, KraussOrig1, KraussPS, KraussX, SmartSK, Daniel1, IDM,
        /// IDMM, EIDM, PWagner2009, BKerner, Wiedemann, W99, Rail, ACC, CACC, CC, NaSch.
        pub model: String,
        /// The vehicle's maximum speed (maxSpeed), m/s: a number, or [low, high] drawn uniformly
        /// per trial (so every parameter below); (0, 80]. Its desired speed on the main lane is
        /// min(max_speed, speed_factor * sumo.speed_limit).
        pub max_speed: Param,
        /// Multiplier on the speed limit (speedFactor; SUMO's own deviation is off); (0, 3].
        pub speed_factor: Param,
        /// Maximum acceleration (accel; IDM's a), m/s^2; (0, 20].
        pub accel: Param,
        /// Comfortable deceleration (decel; IDM's b), m/s^2; (0, 20].
        pub decel: Param,
        /// Desired time headway (tau; IDM's T), s; (0, 10].
        pub tau: Param,
        /// Gap at standstill (minGap; IDM's s0), m; [0, 20].
        pub min_gap: Param,
        /// Driver imperfection (sigma), only for the models that dawdle (SUMO 1.28: the Krauss
        /// family, SmartSK, Daniel1, PWagner2009, NaSch); absent: SUMO's 0.5; [0, 1]. The others
        /// (IDM, EIDM, BKerner, Wiedemann, ...) have none: a sigma given for them is refused rather
        /// than silently dropped.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub sigma: Option<Param>,
        /// Further numeric vType attributes, written as given (e.g. `{ delta = 4.0, emergencyDecel
        /// = 9.0 }`): each must be a parameter of the driver's model or a general vType,
        /// lane-change (`lc*`) or junction (`jm*`) attribute (the error lists them), and not one
        /// the world writes itself.
        #[serde(skip_serializing_if = "BTreeMap::is_empty")]
        pub attrs: BTreeMap<String, f64>,
    }
}

impl Default for DriverType {
    fn default() -> Self {
        DriverType {
            name: "idm".into(),
            weight: 1.0,
            model: "IDM".into(),
            max_speed: Param::Fixed(30.0),
            speed_factor: Param::Fixed(1.0),
            accel: Param::Fixed(2.6),
            decel: Param::Fixed(4.5),
            tau: Param::Fixed(1.0),
            min_gap: Param::Fixed(2.5),
            sigma: None,
            attrs: BTreeMap::new(),
        }
    }
}

/// The car-following models of SUMO 1.28 (`carFollowModel` values), in the order of
/// [`CAR_FOLLOWING_MODELS`].
pub const MODELS: &[&str] = &[
    "Krauss",
    "KraussOrig1",
    "KraussPS",
    "KraussX",
    "SmartSK",
    "Daniel1",
    "IDM",
    "IDMM",
    "EIDM",
    "PWagner2009",
    "BKerner",
    "Wiedemann",
    "W99",
    "Rail",
    "ACC",
    "CACC",
    "CC",
    "NaSch",
];

/// One of SUMO's car-following models: its `carFollowModel` name and the numeric vType
/// attributes that it reads beyond the general ones ([`GENERAL_VTYPE_ATTRS`],
/// [`LANE_CHANGE_ATTRS`], [`JUNCTION_ATTRS`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CarFollowingModel {
    /// SUMO's `carFollowModel` value.
    pub name: &'static str,
    /// Its own parameters (`sigma` where it dawdles).
    pub params: &'static [&'static str],
}

impl CarFollowingModel {
    /// True when the model reads vType attribute `attr`: one of its own parameters or a
    /// general attribute.
    pub fn reads(&self, attr: &str) -> bool {
        self.params.contains(&attr) || is_general_vtype_attr(attr)
    }

    /// True when it reads `sigma` (driver imperfection).
    pub fn uses_sigma(&self) -> bool {
        self.params.contains(&"sigma")
    }
}

/// The parameters of SUMO 1.28's car-following models beyond the general attributes, against
/// which every driver type's vType attributes are checked: SUMO itself passes over an
/// attribute its model does not read without a word (an unknown name as much as another
/// model's parameter, e.g. IDM's `delta` on Krauss), so a misspelt or misplaced attribute
/// would silently give SUMO's default driver instead of the one configured.
///
/// Only numeric attributes are listed, as `attrs` holds numbers (the string-valued ones,
/// Rail's `trainType` and tables, EIDM's `maxAccelProfile` and `desAccelProfile`, cannot be
/// given). Sources: SUMO's `src/utils/vehicle/SUMOVehicleParserHelper.cpp`
/// (`getAllowedCFModelAttrs`), the "Car-Following-Models" and "Definition of Vehicles, Vehicle
/// Types, and Routes" pages of SUMO's documentation, and `data/xsd/types/route.xsd` of SUMO
/// 1.28.0; then the `sumo` 1.28.0 binary itself, which fails on an unparsable value of every
/// attribute it reads for the model and on no other (`tests/world/vtype.rs` holds the table to
/// that). The binary corrects the schema and this world's earlier list on `sigma`: only the
/// Krauss family, SmartSK, Daniel1, PWagner2009 and NaSch read it, not BKerner, Wiedemann or
/// EIDM (whose noise is `sigmaleader`, `sigmagap`, `sigmaerror`); it adds NaSch and Rail's
/// resistance and traction numbers.
pub const CAR_FOLLOWING_MODELS: &[CarFollowingModel] = &[
    CarFollowingModel {
        name: "Krauss",
        params: &["sigma", "sigmaStep"],
    },
    CarFollowingModel {
        name: "KraussOrig1",
        params: &["sigma", "sigmaStep"],
    },
    CarFollowingModel {
        name: "KraussPS",
        params: &["sigma", "sigmaStep"],
    },
    CarFollowingModel {
        name: "KraussX",
        params: &["sigma", "sigmaStep", "tmp1", "tmp2", "tmp3", "tmp4", "tmp5"],
    },
    CarFollowingModel {
        name: "SmartSK",
        params: &["sigma", "tmp1", "tmp2", "tmp3", "tmp4", "tmp5"],
    },
    CarFollowingModel {
        name: "Daniel1",
        params: &["sigma", "tmp1", "tmp2", "tmp3", "tmp4", "tmp5"],
    },
    CarFollowingModel {
        name: "IDM",
        params: &["delta", "stepping"],
    },
    CarFollowingModel {
        name: "IDMM",
        params: &["adaptFactor", "adaptTime", "stepping"],
    },
    CarFollowingModel {
        name: "EIDM",
        params: &[
            "ccoolness",
            "delta",
            "epsilonacc",
            "jerkmax",
            "Mbegin",
            "Mflatness",
            "maxvehpreview",
            "sigmaerror",
            "sigmagap",
            "sigmaleader",
            "stepping",
            "taccmax",
            "tPersDrive",
            "tPersEstimate",
            "tpreview",
            "treaction",
            "vehdynamics",
        ],
    },
    CarFollowingModel {
        name: "PWagner2009",
        params: &["apProb", "sigma", "tauLast"],
    },
    CarFollowingModel {
        name: "BKerner",
        params: &["k", "phi"],
    },
    CarFollowingModel {
        name: "Wiedemann",
        params: &["estimation", "security"],
    },
    CarFollowingModel {
        name: "W99",
        params: &[
            "cc1", "cc2", "cc3", "cc4", "cc5", "cc6", "cc7", "cc8", "cc9",
        ],
    },
    CarFollowingModel {
        name: "Rail",
        params: &[
            "curveIntegration",
            "curveResistance",
            "massFactor",
            "maxPower",
            "maxTraction",
            "resCoef_constant",
            "resCoef_linear",
            "resCoef_quadratic",
            "roeckl_numerator",
            "roeckl_numerator_sharp",
            "roeckl_offset",
            "roeckl_offset_sharp",
            "roeckl_sharp_radius",
        ],
    },
    CarFollowingModel {
        name: "ACC",
        params: &[
            "applyDriverState",
            "collisionAvoidanceGainSpace",
            "collisionAvoidanceGainSpeed",
            "collisionAvoidanceOverride",
            "gapClosingControlGainSpace",
            "gapClosingControlGainSpeed",
            "gapControlGainSpace",
            "gapControlGainSpeed",
            "speedControlGain",
        ],
    },
    CarFollowingModel {
        name: "CACC",
        params: &[
            "applyDriverState",
            "collisionAvoidanceGainGap",
            "collisionAvoidanceGainGapDot",
            "collisionAvoidanceGainSpace",
            "collisionAvoidanceGainSpeed",
            "collisionAvoidanceOverride",
            "gapClosingControlGainGap",
            "gapClosingControlGainGapDot",
            "gapClosingControlGainSpace",
            "gapClosingControlGainSpeed",
            "gapControlGainGap",
            "gapControlGainGapDot",
            "gapControlGainSpace",
            "gapControlGainSpeed",
            "speedControlGainCACC",
            "speedControlMinGap",
            "tauCACCToACC",
        ],
    },
    CarFollowingModel {
        name: "CC",
        params: &[
            "c1",
            "ccAccel",
            "ccDecel",
            "constSpacing",
            "flatbedD",
            "flatbedH",
            "flatbedKa",
            "flatbedKp",
            "flatbedKv",
            "kp",
            "lambda",
            "lanesCount",
            "omegaN",
            "ploegH",
            "ploegKd",
            "ploegKp",
            "tauEngine",
            "xi",
        ],
    },
    CarFollowingModel {
        name: "NaSch",
        params: &["sigma"],
    },
];

/// The numeric vType attributes that SUMO 1.28 reads whatever the car-following model: the
/// parameters every model shares beyond the world's own keys (`apparentDecel`,
/// `collisionMinGapFactor`, `emergencyDecel`, `startupDelay`) and those of the vehicle type
/// itself. Those the world writes ([`RESERVED_ATTRS`]: `accel`, `tau`, `speedDev`, ...) are
/// left out: they have their own keys or belong to the world.
pub const GENERAL_VTYPE_ATTRS: &[&str] = &[
    "actionStepLength",
    "apparentDecel",
    "boardingDuration",
    "boardingFactor",
    "collisionMinGapFactor",
    "containerCapacity",
    "desiredMaxSpeed",
    "emergencyDecel",
    "height",
    "impatience",
    "loadingDuration",
    "mass",
    "maxSpeedLat",
    "minGapLat",
    "personCapacity",
    "probability",
    "scale",
    "speedFactorPremature",
    "startupDelay",
    "timeToTeleport",
    "timeToTeleportBidi",
];

/// The numeric parameters of SUMO 1.28's lane-change model, allowed for every driver: the
/// world leaves `laneChangeModel` at its default, for which SUMO reads those of LC2013 and of
/// SL2015 alike (`lcCooperative` is the world's: the trial's c).
pub const LANE_CHANGE_ATTRS: &[&str] = &[
    "lcAccelLat",
    "lcAssertive",
    "lcContRight",
    "lcCooperativeHelpThreshold",
    "lcCooperativeHelpTime",
    "lcCooperativeMinSpeed",
    "lcCooperativeRoundabout",
    "lcCooperativeSpeed",
    "lcExperimental1",
    "lcImpatience",
    "lcKeepRight",
    "lcKeepRightAcceptanceTime",
    "lcLaneDiscipline",
    "lcLookaheadLeft",
    "lcMaxDistLatStanding",
    "lcMaxSpeedLatFactor",
    "lcMaxSpeedLatStanding",
    "lcOpposite",
    "lcOvertakeDeltaSpeedFactor",
    "lcOvertakeRight",
    "lcPushy",
    "lcPushyGap",
    "lcSigma",
    "lcSpeedGain",
    "lcSpeedGainLookahead",
    "lcSpeedGainRemainTime",
    "lcSpeedGainRight",
    "lcSpeedGainUrgency",
    "lcStrategic",
    "lcStrategicLookahead",
    "lcSublane",
    "lcTimeToImpatience",
    "lcTurnAlignmentDistance",
];

/// The numeric parameters of SUMO 1.28's junction model, allowed for every driver.
pub const JUNCTION_ATTRS: &[&str] = &[
    "jmAdvance",
    "jmAllwayStopWait",
    "jmCrossingGap",
    "jmDriveAfterRedTime",
    "jmDriveAfterYellowTime",
    "jmDriveRedSpeed",
    "jmExtraGap",
    "jmIgnoreFoeProb",
    "jmIgnoreFoeSpeed",
    "jmIgnoreJunctionFoeProb",
    "jmIgnoreKeepClearTime",
    "jmSigmaMinor",
    "jmStopSignWait",
    "jmStoplineGap",
    "jmStoplineGapMinor",
    "jmTimegapMinor",
];

/// The vType attributes the world writes itself (not allowed in `attrs`; refused by
/// [`crate::SumoWorldSetup::check`], which names the key to use instead).
pub const RESERVED_ATTRS: &[&str] = &[
    "id",
    "vClass",
    "carFollowModel",
    "maxSpeed",
    "speedFactor",
    "speedDev",
    "accel",
    "decel",
    "tau",
    "minGap",
    "sigma",
    "length",
    "width",
    "lcCooperative",
];

/// SUMO's default `sigma` (what `sigma` left out gives).
pub const DEFAULT_SIGMA: f64 = 0.5;

/// The model named `name` (SUMO's `carFollowModel`), if SUMO 1.28 has it.
pub fn car_following_model(name: &str) -> Option<&'static CarFollowingModel> {
    CAR_FOLLOWING_MODELS.iter().find(|m| m.name == name)
}

/// True for a vType attribute SUMO 1.28 reads whatever the car-following model
/// ([`GENERAL_VTYPE_ATTRS`], [`LANE_CHANGE_ATTRS`], [`JUNCTION_ATTRS`]).
pub fn is_general_vtype_attr(attr: &str) -> bool {
    GENERAL_VTYPE_ATTRS.contains(&attr)
        || LANE_CHANGE_ATTRS.contains(&attr)
        || JUNCTION_ATTRS.contains(&attr)
}

/// What `model` accepts in `attrs`, for an error: its own parameters, then the general ones.
fn allowed_attrs(model: &CarFollowingModel) -> String {
    let own: Vec<&str> = model
        .params
        .iter()
        .copied()
        .filter(|a| !RESERVED_ATTRS.contains(a))
        .collect();
    let own = if own.is_empty() {
        "none of its own".to_string()
    } else {
        own.join(", ")
    };
    format!(
        "{own} (and the general vType attributes: {}; the lane-change model's: {}; the \
         junction model's: {})",
        GENERAL_VTYPE_ATTRS.join(", "),
        LANE_CHANGE_ATTRS.join(", "),
        JUNCTION_ATTRS.join(", ")
    )
}

/// The models whose own parameters include `attr`.
fn models_reading(attr: &str) -> Vec<String> {
    CAR_FOLLOWING_MODELS
        .iter()
        .filter(|m| m.params.contains(&attr))
        .map(|m| m.name.to_string())
        .collect()
}

bounds::key_docs! {
    /// `[sumo]`: the SUMO world.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    #[serde(default, deny_unknown_fields)]
    pub struct SumoSection {
        /// The sumo binary; absent: $SUMO_HOME/bin/sumo, else sumo on PATH.
        #[serde(skip_serializing_if = "Option::is_none")]
        pub binary: Option<PathBuf>,
        /// The netconvert binary, run once per road to build the network; absent: found like sumo.
        #[serde(skip_serializing_if = "Option::is_none")]
        pub netconvert: Option<PathBuf>,
        /// SUMO's step, s (absent: world.dt); divides world.planner_dt (a planner step is
        /// world.planner_dt / step SUMO steps); (0, 1].
        #[serde(skip_serializing_if = "Option::is_none")]
        pub step_length: Option<f64>,
        /// SUMO's position update: "euler" (SUMO's default, x' = x + v' dt) or "ballistic" (x' = x
        /// + v dt + a dt^2/2, as the built-in world).
        pub step_method: StepMethod,
        /// Length of the acceleration lane from the merge point, m (0: the ramp joins the main lane
        /// itself at a priority junction, where no SUMO driver gives way); [0, 5000].
        pub accel_lane: f64,
        /// Lane width, m; [2, 6].
        pub lane_width: f64,
        /// Speed limit of the main road and the ramp, m/s (a driver's desired speed is
        /// min(max_speed, speed_factor * speed_limit)); (0, 80].
        pub speed_limit: f64,
        /// T gave way when its speed fell more than this below the same trial replayed without the
        /// ego, m/s; (0, 50].
        pub gave_way_threshold: f64,
        /// Replay each trial without the ego, for gave_way, speed_loss and the trace's yielding
        /// column (a second simulation per trial, which off saves); true/false.
        pub replay: bool,
        /// Run each trial whose driver changed its mind (world.cooperation_switch) a second time
        /// without the switch, the ego under the same commands, to tell whether the switch changed
        /// what T did (behaviour_changed, switch_speed_difference); only trials with a switch pay
        /// for it; true/false.
        pub counterfactual: bool,
        /// Longest wait for one reply of SUMO before the trial fails (a hung SUMO), s; [0.1, 3600].
        pub timeout: f64,
        /// Directory for the cached networks and per-thread route files; absent: the system's
        /// temporary directory.
        #[serde(skip_serializing_if = "Option::is_none")]
        pub work_dir: Option<PathBuf>,
        /// The population of trailing drivers, one `[[sumo.drivers]]` table per driver type.
        pub drivers: Vec<DriverType>,
    }
}

impl Default for SumoSection {
    fn default() -> Self {
        SumoSection {
            binary: None,
            netconvert: None,
            step_length: None,
            step_method: StepMethod::Euler,
            accel_lane: 200.0,
            lane_width: 3.2,
            speed_limit: 30.0,
            gave_way_threshold: 1.0,
            replay: true,
            counterfactual: true,
            timeout: 30.0,
            work_dir: None,
            drivers: vec![DriverType::default()],
        }
    }
}

impl SumoSection {
    /// Checks every field on its own (paths start with `sumo.`); the checks against the
    /// scenario are [`crate::SumoWorldSetup::new`]'s.
    ///
    /// Each driver type's vType attributes are held to its car-following model
    /// ([`CAR_FOLLOWING_MODELS`]): an attribute in `attrs` that the model does not read, and a
    /// `sigma` other than SUMO's default 0.5 or 0 on a model without one, are refused
    /// ([`SumoConfigError::NotAModelParameter`]), since SUMO would drop them without a word.
    /// The world's own attributes in `attrs` ([`RESERVED_ATTRS`]) are left to
    /// [`crate::SumoWorldSetup::check`].
    pub fn validate(&self) -> Result<(), SumoConfigError> {
        const P: &str = "sumo";
        if let Some(dt) = self.step_length {
            check_in(P, "step_length", dt, Interval::open_closed(0.0, 1.0))?;
        }
        check_in(
            P,
            "accel_lane",
            self.accel_lane,
            Interval::closed(0.0, 5000.0),
        )?;
        check_in(P, "lane_width", self.lane_width, Interval::closed(2.0, 6.0))?;
        check_in(
            P,
            "speed_limit",
            self.speed_limit,
            Interval::open_closed(0.0, 80.0),
        )?;
        check_in(
            P,
            "gave_way_threshold",
            self.gave_way_threshold,
            Interval::open_closed(0.0, 50.0),
        )?;
        check_in(P, "timeout", self.timeout, Interval::closed(0.1, 3600.0))?;
        if self.drivers.is_empty() {
            return Err(RangeError::new("sumo.drivers", "[]", "at least one driver type").into());
        }
        for (i, d) in self.drivers.iter().enumerate() {
            let p = format!("sumo.drivers[{i}]");
            if d.name.is_empty() || d.name.contains(['"', '<', '&']) {
                return Err(RangeError::new(
                    format!("{p}.name"),
                    format!("{:?}", d.name),
                    "a non-empty name without '\"', '<' or '&'",
                )
                .into());
            }
            check_in(&p, "weight", d.weight, Interval::open_closed(0.0, 1e9))?;
            let Some(model) = car_following_model(&d.model) else {
                return Err(RangeError::new(
                    format!("{p}.model"),
                    format!("{:?}", d.model),
                    format!("one of SUMO's car-following models: {}", MODELS.join(", ")),
                )
                .into());
            };
            let at = |k: &str| format!("{p}.{k}");
            d.max_speed
                .check(&at("max_speed"), Interval::open_closed(0.0, 80.0))?;
            d.speed_factor
                .check(&at("speed_factor"), Interval::open_closed(0.0, 3.0))?;
            d.accel
                .check(&at("accel"), Interval::open_closed(0.0, 20.0))?;
            d.decel
                .check(&at("decel"), Interval::open_closed(0.0, 20.0))?;
            d.tau.check(&at("tau"), Interval::open_closed(0.0, 10.0))?;
            d.min_gap
                .check(&at("min_gap"), Interval::closed(0.0, 20.0))?;
            if let Some(sigma) = &d.sigma {
                sigma.check(&at("sigma"), Interval::closed(0.0, 1.0))?;
                if !model.uses_sigma() {
                    return Err(SumoConfigError::NotAModelParameter {
                        field: at("sigma"),
                        attribute: "sigma".into(),
                        model: model.name.into(),
                        read_by: models_reading("sigma"),
                        allowed: "sigma left out (the model has no such imperfection)".into(),
                    });
                }
            }
            for (k, v) in &d.attrs {
                if k.is_empty() || !k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                    return Err(RangeError::new(
                        format!("{p}.attrs"),
                        format!("{k:?}"),
                        "SUMO attribute names (letters, digits, '_')",
                    )
                    .into());
                }
                check(&format!("{p}.attrs.{k}"), *v, Interval::closed(-1e9, 1e9))?;
                if !RESERVED_ATTRS.contains(&k.as_str()) && !model.reads(k) {
                    return Err(SumoConfigError::NotAModelParameter {
                        field: format!("{p}.attrs.{k}"),
                        attribute: k.clone(),
                        model: model.name.into(),
                        read_by: models_reading(k),
                        allowed: allowed_attrs(model),
                    });
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `[sumo]` with one driver type given as TOML (the `[[drivers]]` table's body).
    fn one_driver(body: &str) -> SumoSection {
        toml::from_str(&format!("[[drivers]]\nname = \"t\"\n{body}")).unwrap()
    }

    fn refusal(body: &str) -> SumoConfigError {
        one_driver(body).validate().unwrap_err()
    }

    /// `model`'s documentation (the comment `mergeplan config` prints) lists the models.
    #[test]
    fn the_model_key_is_documented_with_every_model() {
        use bounds::KeyDocs;
        let doc = DriverType::KEY_DOCS.iter().find(|(k, _)| *k == "model");
        let doc = doc.map(|(_, d)| *d).unwrap();
        assert_eq!(
            doc,
            format!("SUMO's carFollowModel: {}.", MODELS.join(", "))
        );
    }

    #[test]
    fn the_table_names_every_model_once_in_the_order_of_models() {
        let names: Vec<&str> = CAR_FOLLOWING_MODELS.iter().map(|m| m.name).collect();
        assert_eq!(names, MODELS);
        let mut general: Vec<&str> = GENERAL_VTYPE_ATTRS
            .iter()
            .chain(LANE_CHANGE_ATTRS)
            .chain(JUNCTION_ATTRS)
            .copied()
            .collect();
        let n = general.len();
        general.sort_unstable();
        general.dedup();
        assert_eq!(general.len(), n, "a general attribute listed twice");
        for m in CAR_FOLLOWING_MODELS {
            let mut own = m.params.to_vec();
            own.sort_unstable();
            own.dedup();
            assert_eq!(
                own.len(),
                m.params.len(),
                "{}: a parameter listed twice",
                m.name
            );
            for a in m.params {
                assert!(!is_general_vtype_attr(a), "{}: {a} is general", m.name);
                // Only sigma has its own key; the others go in attrs.
                assert!(
                    *a == "sigma" || !RESERVED_ATTRS.contains(a),
                    "{}: {a}",
                    m.name
                );
            }
        }
        for a in &general {
            assert!(!RESERVED_ATTRS.contains(a), "{a} is the world's");
        }
    }

    #[test]
    fn a_misspelt_attribute_is_refused_with_the_models_list() {
        let e = refusal("model = \"IDM\"\nattrs = { detla = 4.0 }");
        let SumoConfigError::NotAModelParameter {
            field,
            attribute,
            model,
            read_by,
            ..
        } = &e
        else {
            panic!("{e}");
        };
        assert_eq!(field, "sumo.drivers[0].attrs.detla");
        assert_eq!(attribute, "detla");
        assert_eq!(model, "IDM");
        assert!(read_by.is_empty());
        let msg = e.to_string();
        assert!(
            msg.starts_with(
                "sumo.drivers[0].attrs.detla: \"detla\" is not a parameter of SUMO's IDM \
                 car-following model; allowed: delta, stepping (and the general vType \
                 attributes: actionStepLength, apparentDecel,"
            ),
            "{msg}"
        );
        assert!(
            msg.contains("lcAssertive") && msg.contains("jmCrossingGap"),
            "{msg}"
        );
        // An unknown name on the default driver, as in the brief's example.
        let e = refusal("attrs = { bogus = 1.0 }").to_string();
        assert!(
            e.starts_with("sumo.drivers[0].attrs.bogus: \"bogus\" is not a parameter"),
            "{e}"
        );
    }

    #[test]
    fn delta_is_refused_on_krauss_and_allowed_on_the_idm_family() {
        let e = refusal("model = \"Krauss\"\nattrs = { delta = 4.0 }").to_string();
        assert!(
            e.starts_with(
                "sumo.drivers[0].attrs.delta: \"delta\" is not a parameter of SUMO's Krauss \
                 car-following model (a parameter of IDM, EIDM); allowed: sigmaStep (and the \
                 general vType attributes:"
            ),
            "{e}"
        );
        for m in ["IDM", "EIDM"] {
            one_driver(&format!("model = \"{m}\"\nattrs = {{ delta = 4.0 }}"))
                .validate()
                .unwrap();
        }
        // IDMM has no delta of its own.
        assert!(
            one_driver("model = \"IDMM\"\nattrs = { delta = 4.0 }")
                .validate()
                .is_err()
        );
    }

    #[test]
    fn general_lane_change_and_junction_attributes_go_with_any_model() {
        for m in MODELS {
            one_driver(&format!(
                "model = \"{m}\"\nattrs = {{ emergencyDecel = 9.0, actionStepLength = 0.5, \
                 lcAssertive = 1.5, jmCrossingGap = 5.0, startupDelay = 0.2 }}"
            ))
            .validate()
            .unwrap_or_else(|e| panic!("{m}: {e}"));
        }
    }

    #[test]
    fn sigma_set_on_a_model_without_one_is_refused() {
        let e = refusal("model = \"IDM\"\nsigma = 0.3");
        assert!(
            matches!(&e, SumoConfigError::NotAModelParameter { field, .. }
                if field == "sumo.drivers[0].sigma"),
            "{e}"
        );
        let msg = e.to_string();
        assert!(
            msg.starts_with(
                "sumo.drivers[0].sigma: \"sigma\" is not a parameter of SUMO's IDM \
                 car-following model (a parameter of Krauss, KraussOrig1, KraussPS, KraussX, \
                 SmartSK, Daniel1, PWagner2009, NaSch); allowed: sigma left out"
            ),
            "{msg}"
        );
        for model in ["IDM", "EIDM", "BKerner", "Wiedemann"] {
            for sigma in ["0.3", "1.0", "[0.0, 0.5]", "[0.5, 0.5]"] {
                assert!(
                    one_driver(&format!("model = \"{model}\"\nsigma = {sigma}"))
                        .validate()
                        .is_err(),
                    "{model} sigma = {sigma}"
                );
            }
            // Left out, nothing is said about it.
            one_driver(&format!("model = \"{model}\""))
                .validate()
                .unwrap_or_else(|e| panic!("{model}: {e}"));
            for sigma in ["0.5", "0.0"] {
                assert!(
                    one_driver(&format!("model = \"{model}\"\nsigma = {sigma}"))
                        .validate()
                        .is_err(),
                    "{model} sigma = {sigma}"
                );
            }
        }
        for model in ["Krauss", "KraussOrig1", "PWagner2009", "NaSch"] {
            for sigma in ["0.3", "[0.0, 0.5]", "1.0"] {
                one_driver(&format!("model = \"{model}\"\nsigma = {sigma}"))
                    .validate()
                    .unwrap_or_else(|e| panic!("{model} {sigma}: {e}"));
            }
        }
        // The range is checked first, with its own message.
        let e = refusal("model = \"IDM\"\nsigma = 1.5").to_string();
        assert!(
            e.contains("sumo.drivers[0].sigma = 1.5 is out of range"),
            "{e}"
        );
    }

    #[test]
    fn an_unknown_model_lists_the_known_ones_and_the_worlds_own_attributes_pass() {
        let e = refusal("model = \"Kraus\"").to_string();
        assert!(
            e.contains("sumo.drivers[0].model = \"Kraus\"") && e.contains(&MODELS.join(", ")),
            "{e}"
        );
        // Reserved attributes are refused by SumoWorldSetup::check, with its own message.
        one_driver("attrs = { lcCooperative = 0.5, sigma = 0.2 }")
            .validate()
            .unwrap();
    }

    #[test]
    fn the_default_section_validates_and_round_trips() {
        let s = SumoSection::default();
        s.validate().unwrap();
        let text = toml::to_string(&s).unwrap();
        // The default IDM driver has no sigma, and none is written.
        assert!(!text.contains("sigma"), "{text}");
        let back: SumoSection = toml::from_str(&text).unwrap();
        assert_eq!(back, s);
        back.validate().unwrap();
    }
}
