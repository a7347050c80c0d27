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
//! assert_eq!(s.drivers[0].sigma, Param::Uniform(0.2, 0.6));
//! assert_eq!(s.drivers[0].decel, Param::Fixed(4.5)); // SUMO's default
//! ```

use std::collections::BTreeMap;
use std::fmt;
use std::path::PathBuf;

use bounds::{Interval, RangeError, check, check_in};
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::{Deserialize, Serialize, Serializer};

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

/// One kind of main-lane driver: a SUMO vehicle type whose parameters each trial draws.
/// Defaults are SUMO 1.28's own for a passenger car (IDM: accel 2.6, decel 4.5, tau 1,
/// minGap 2.5, delta 4; Krauss's sigma 0.5), a desired speed of 30 m/s and no speed
/// deviation. Its
/// `lcCooperative` is the trial's cooperation level c (`experiment.c_values`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DriverType {
    /// Name, recorded with each trial.
    pub name: String,
    /// Relative weight in the population (> 0).
    pub weight: f64,
    /// SUMO's `carFollowModel` (`IDM`, `Krauss`, `EIDM`, `IDMM`, `ACC`, ...).
    pub model: String,
    /// The vehicle's maximum speed (`maxSpeed`), m/s; its desired speed on the main lane is
    /// `min(max_speed, speed_factor * sumo.speed_limit)`.
    pub max_speed: Param,
    /// Multiplier on the speed limit (`speedFactor`; SUMO's own deviation is off).
    pub speed_factor: Param,
    /// Maximum acceleration (`accel`; IDM's a), m/s^2.
    pub accel: Param,
    /// Comfortable deceleration (`decel`; IDM's b), m/s^2.
    pub decel: Param,
    /// Desired time headway (`tau`; IDM's T), s.
    pub tau: Param,
    /// Gap at standstill (`minGap`; IDM's s0), m.
    pub min_gap: Param,
    /// Driver imperfection (`sigma`, Krauss family only; SUMO's IDM has none), in [0, 1].
    pub sigma: Param,
    /// Further numeric vType attributes, written as given (e.g. `delta`, `emergencyDecel`,
    /// `lcAssertive`).
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub attrs: BTreeMap<String, f64>,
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
            sigma: Param::Fixed(0.5),
            attrs: BTreeMap::new(),
        }
    }
}

/// The car-following models of SUMO 1.28 (`carFollowModel` values).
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
];

/// `[sumo]`: the SUMO world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SumoSection {
    /// The `sumo` binary; absent: `$SUMO_HOME/bin/sumo`, else `sumo` on `PATH`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub binary: Option<PathBuf>,
    /// The `netconvert` binary; absent: found like `sumo`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub netconvert: Option<PathBuf>,
    /// SUMO's step, s; absent: `world.dt` (a planner step is `world.planner_dt / step`
    /// SUMO steps).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step_length: Option<f64>,
    /// SUMO's position update.
    pub step_method: StepMethod,
    /// Length of the acceleration lane from the merge point, m (0: the ramp joins the main
    /// lane itself at a priority junction, where no SUMO driver gives way).
    pub accel_lane: f64,
    /// Lane width, m.
    pub lane_width: f64,
    /// Speed limit of the main road and the ramp, m/s.
    pub speed_limit: f64,
    /// T gave way when its speed fell more than this below the no-ego replay, m/s.
    pub gave_way_threshold: f64,
    /// Replay every trial without the ego (for `gave_way`, `speed_loss` and the per-step
    /// yielding column); off saves a second simulation per trial.
    pub replay: bool,
    /// Longest wait for one reply of SUMO before the trial fails, s.
    pub timeout: f64,
    /// Directory for the cached networks and per-thread route files; absent: the system's
    /// temporary directory.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub work_dir: Option<PathBuf>,
    /// The population of trailing drivers.
    pub drivers: Vec<DriverType>,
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
            timeout: 30.0,
            work_dir: None,
            drivers: vec![DriverType::default()],
        }
    }
}

impl SumoSection {
    /// Checks every field on its own (paths start with `sumo.`); the checks against the
    /// scenario are [`crate::SumoWorldSetup::new`]'s.
    pub fn validate(&self) -> Result<(), RangeError> {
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
            return Err(RangeError::new(
                "sumo.drivers",
                "[]",
                "at least one driver type",
            ));
        }
        for (i, d) in self.drivers.iter().enumerate() {
            let p = format!("sumo.drivers[{i}]");
            if d.name.is_empty() || d.name.contains(['"', '<', '&']) {
                return Err(RangeError::new(
                    format!("{p}.name"),
                    format!("{:?}", d.name),
                    "a non-empty name without '\"', '<' or '&'",
                ));
            }
            check_in(&p, "weight", d.weight, Interval::open_closed(0.0, 1e9))?;
            if !MODELS.contains(&d.model.as_str()) {
                return Err(RangeError::new(
                    format!("{p}.model"),
                    format!("{:?}", d.model),
                    format!("one of SUMO's car-following models: {}", MODELS.join(", ")),
                ));
            }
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
            d.sigma.check(&at("sigma"), Interval::closed(0.0, 1.0))?;
            for (k, v) in &d.attrs {
                if k.is_empty() || !k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                    return Err(RangeError::new(
                        format!("{p}.attrs"),
                        format!("{k:?}"),
                        "SUMO attribute names (letters, digits, '_')",
                    ));
                }
                check(&format!("{p}.attrs.{k}"), *v, Interval::closed(-1e9, 1e9))?;
            }
        }
        Ok(())
    }
}
