//! The project configuration: one TOML file with every number, in sections `[scenario]`,
//! `[world]`, `[reward]` (from [`traffic::config`]), `[planner]` ([`PlannerConfig`]),
//! `[filter]` ([`FilterSection`]), `[experiment]` ([`crate::experiment_config::ExperimentConfig`]) and,
//! for trials in SUMO (`[world] kind = "sumo"`), `[sumo]` ([`sumo_world::SumoSection`]). A key left out takes its default; an unknown
//! key is an error. [`Config::validate`] runs every section's checks, and
//! [`Config::commented_default`] is the text `mergeplan config` prints: the full default
//! configuration with a comment line (meaning, unit, allowed range) above every key.
//!
//! ```
//! use mergeplan::config::Config;
//! let cfg = Config::from_toml_str("[planner]\nmax_queries = 500\n[filter]\nparticles = 200").unwrap();
//! assert_eq!(cfg.planner.search.max_queries, Some(500));
//! assert_eq!(cfg.filter.particles, 200);
//! assert!(Config::from_toml_str("[planner]\nmax_querys = 5").is_err());
//! let err = Config::from_toml_str("[filter]\nparticles = 0").unwrap_err();
//! assert!(err.to_string().contains("filter.particles"));
//! ```

use crate::experiment_config::ExperimentConfig;
use bounds::RangeError;
use serde::{Deserialize, Serialize};
use sumo_world::{SumoConfigError, SumoSection, SumoWorldSetup};
use traffic::config::{RewardConfig, ScenarioConfig, TrafficConfig, WorldConfig, WorldKind};

pub use merge_planner::config::{
    AgentConfig, Derivable, DerivedSettings, DriverSection, EstimatorKind, FilterSection, LeafKind,
    NoiseModel, ParamPrior, PlannerConfig, PriorShape, RecoveryKind, ThetaMove, TreeLikelihood,
    YieldModelKind,
};
use merge_planner::config::{sensor_noise, speed_innovation_std};

/// A configuration that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The TOML text does not parse into the configuration (syntax, type, unknown key).
    #[error("invalid configuration: {0}")]
    Parse(String),
    /// A `[scenario]`, `[world]` or `[reward]` value (the message names the field).
    #[error(transparent)]
    Traffic(#[from] traffic::error::TrafficConfigError),
    /// An `[experiment]` value.
    #[error(transparent)]
    Experiment(#[from] crate::experiment_config::ExperimentConfigError),
    /// A `[planner]` or `[filter]` value out of range (the message names the field, the
    /// value and the allowed range).
    #[error(transparent)]
    OutOfRange(#[from] RangeError),
    /// The solver rejected the planner settings.
    #[error("planner: {0}")]
    Solver(#[from] pomdp::SolverConfigError),
    /// A `[sumo]` value, or a setting the SUMO world cannot run (the message names the
    /// field).
    #[error(transparent)]
    Sumo(#[from] SumoConfigError),
}

/// The agent's errors are the study's, variant for variant.
impl From<merge_planner::config::ConfigError> for ConfigError {
    fn from(e: merge_planner::config::ConfigError) -> Self {
        use merge_planner::config::ConfigError as Agent;
        match e {
            Agent::Traffic(e) => ConfigError::Traffic(e),
            Agent::OutOfRange(e) => ConfigError::OutOfRange(e),
            Agent::Solver(e) => ConfigError::Solver(e),
        }
    }
}

/// Adds "did you mean `key`?" to an unknown-key message of the TOML parser, naming the
/// valid key of that table nearest to the unknown one in edit distance (a typo is the
/// usual cause, and the parser's list of every valid key hides the one meant); or, when
/// the unknown key is a valid key or section elsewhere (`max_queries` at the top level), says
/// where it lives (`` `[planner] max_queries` ``).
fn suggest_key(msg: &str) -> String {
    const MARK: &str = "unknown field `";
    let Some(start) = msg.find(MARK).map(|i| i + MARK.len()) else {
        return msg.to_string();
    };
    let rest = &msg[start..];
    let Some(name_end) = rest.find('`') else {
        return msg.to_string();
    };
    let unknown = &rest[..name_end];
    let line_end = rest.find('\n').unwrap_or(rest.len());
    // A valid key in the wrong section is no typo: say where it lives instead.
    let homes = key_homes(unknown);
    if !homes.is_empty() {
        let at = start + line_end;
        let (lives, places) = if homes.len() == 1 {
            ("lives in another section", homes[0].clone())
        } else {
            ("lives in other sections", homes.join(", "))
        };
        return format!(
            "{}; `{unknown}` {lives}: {places}{}",
            &msg[..at],
            &msg[at..]
        );
    }
    let Some(expected) = rest[..line_end].find("expected") else {
        return msg.to_string();
    };
    // The valid keys are the back-quoted words after "expected".
    let best = rest[expected..line_end]
        .split('`')
        .skip(1)
        .step_by(2)
        .min_by_key(|k| edit_distance(unknown, k));
    match best {
        Some(k) => {
            let at = start + line_end;
            format!("{}; did you mean `{k}`?{}", &msg[..at], &msg[at..])
        }
        None => msg.to_string(),
    }
}

/// Where `name` is a key or a section of the configuration: `` `[planner] max_queries`
/// (planner.max_queries) `` for a key, `` `[scenario.trailing]` `` for a section, in the
/// order of the documented keys.
fn key_homes(name: &str) -> Vec<String> {
    let mut homes: Vec<String> = Vec::new();
    for (path, _) in docs::KEYS {
        let parts: Vec<&str> = path.split('.').collect();
        for (i, part) in parts.iter().enumerate() {
            if *part != name {
                continue;
            }
            let parent = parts[..i].join(".");
            let home = if i + 1 == parts.len() {
                if parent.is_empty() {
                    format!("`{name}` at the top level")
                } else {
                    format!("`[{parent}] {name}` ({path})")
                }
            } else {
                format!("`[{}]`", parts[..=i].join("."))
            };
            if !homes.contains(&home) {
                homes.push(home);
            }
        }
    }
    homes
}

/// Optimal-string-alignment distance: insertions, deletions, substitutions and swaps of
/// adjacent characters each cost 1.
fn edit_distance(a: &str, b: &str) -> usize {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    let w = b.len() + 1;
    let mut d = vec![0usize; (a.len() + 1) * w];
    for i in 0..=a.len() {
        for j in 0..=b.len() {
            d[i * w + j] = if i == 0 || j == 0 {
                i + j
            } else {
                let sub = d[(i - 1) * w + j - 1] + usize::from(a[i - 1] != b[j - 1]);
                let mut v = sub.min(d[(i - 1) * w + j] + 1).min(d[i * w + j - 1] + 1);
                if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                    v = v.min(d[(i - 2) * w + j - 2] + 1);
                }
                v
            };
        }
    }
    d[a.len() * w + b.len()]
}

/// Completes the `[driver]` priors given in part: a table without some of `min`, `max`,
/// `shape` (`onset_time = { min = 0.0 }`, or `--set driver.onset_time.min=0`) takes them from
/// that parameter's default prior, and a bare number fixes the parameter at it
/// (`onset_time = 0` is `{ min = 0, max = 0, shape = "uniform" }`). True when it changed
/// anything.
fn complete_driver_priors(table: &mut toml::Table) -> bool {
    let Some(toml::Value::Table(driver)) = table.get_mut("driver") else {
        return false;
    };
    let mut changed = false;
    for (name, prior) in DriverSection::default().priors() {
        let Some(given) = driver.get_mut(name) else {
            continue;
        };
        let Ok(toml::Value::Table(full)) = toml::Value::try_from(prior) else {
            unreachable!("a prior serialises to a table");
        };
        let number = match given {
            toml::Value::Float(x) => Some(*x),
            toml::Value::Integer(i) => Some(*i as f64),
            _ => None,
        };
        if let Some(x) = number {
            let mut t = toml::Table::new();
            t.insert("min".into(), toml::Value::Float(x));
            t.insert("max".into(), toml::Value::Float(x));
            t.insert("shape".into(), toml::Value::String("uniform".into()));
            *given = toml::Value::Table(t);
            changed = true;
        } else if let toml::Value::Table(t) = given {
            for (k, v) in full {
                if !t.contains_key(&k) {
                    // An integer where a float is meant (`min = 0`) is read as one below.
                    t.insert(k, v);
                    changed = true;
                }
            }
            for k in ["min", "max"] {
                if let Some(toml::Value::Integer(i)) = t.get(k) {
                    let x = *i as f64;
                    t.insert(k.into(), toml::Value::Float(x));
                    changed = true;
                }
            }
        }
    }
    changed
}

/// The whole configuration file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// Road, vehicles and initial conditions.
    pub scenario: ScenarioConfig,
    /// Time steps, fidelity features, sensor, safety layer.
    pub world: WorldConfig,
    /// The paper's reward and discount.
    pub reward: RewardConfig,
    /// POMCPOW budget and parameters.
    pub planner: PlannerConfig,
    /// The cooperation estimator.
    pub filter: FilterSection,
    /// The trailing driver's parameters the estimator learns (written only when not the
    /// default, so that the paper's configuration writes the `config.toml` it wrote before
    /// the section existed).
    #[serde(skip_serializing_if = "DriverSection::is_default")]
    pub driver: DriverSection,
    /// The experiment.
    pub experiment: ExperimentConfig,
    /// The SUMO world (only with `world.kind = "sumo"`; absent there: its defaults).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sumo: Option<SumoSection>,
}

impl Config {
    /// Checks every section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let traffic = TrafficConfig {
            scenario: self.scenario,
            world: self.world,
            reward: self.reward,
        };
        traffic.validate()?;
        self.agent().validate()?;
        self.experiment.validate()?;
        match (self.world.kind, &self.sumo) {
            (WorldKind::Builtin, Some(_)) => {
                return Err(SumoConfigError::Inconsistent {
                    field: "sumo".into(),
                    value: "[sumo]".into(),
                    reason: "is set but world.kind = \"builtin\": set world.kind = \"sumo\" \
                             to run the trials in SUMO, or remove the section"
                        .into(),
                }
                .into());
            }
            (WorldKind::Sumo, section) => {
                SumoWorldSetup::check(&traffic, &section.clone().unwrap_or_default())?;
            }
            (WorldKind::Builtin, None) => {}
        }
        Ok(())
    }

    /// The effective values of the derivable settings
    /// ([`merge_planner::config::derived_widths`] of this world).
    ///
    /// ```
    /// use mergeplan::config::Config;
    /// let mut cfg = Config::default();
    /// assert_eq!(cfg.derived().filter_position_std, 0.45);
    /// cfg.world.sensor.position_std = 0.6; // doubled
    /// assert_eq!(cfg.derived().filter_position_std, 0.9);
    /// ```
    pub fn derived(&self) -> DerivedSettings {
        merge_planner::config::derived_widths(&self.world, &self.planner, &self.filter)
    }

    /// The world's sections: `[scenario]`, `[world]`, `[reward]`.
    pub fn traffic(&self) -> TrafficConfig {
        TrafficConfig {
            scenario: self.scenario,
            world: self.world,
            reward: self.reward,
        }
    }

    /// What the agent is built from: its sections in this world, the widths derived from
    /// its sensor here, once.
    pub fn agent(&self) -> AgentConfig {
        AgentConfig::new(
            &self.traffic(),
            self.planner.clone(),
            self.filter.clone(),
            self.driver.clone(),
        )
    }

    /// Where the estimator's or the planner's model disagrees with the world, and settings
    /// that will make some trials fail ([`TrafficConfig::warnings`]): one line each (empty
    /// for the defaults). `mergeplan` prints them on stderr and the report repeats them.
    /// Flags a likelihood narrower than the noise it has to cover (the filter would rule
    /// out the true c on noise alone) and tree observations whose noise is not the
    /// sensor's.
    ///
    /// ```
    /// use mergeplan::config::{Config, Derivable};
    /// let mut cfg = Config::default();
    /// assert!(cfg.warnings().is_empty());
    /// cfg.world.sensor.position_std = 0.6;
    /// assert!(cfg.warnings().is_empty()); // the derived widths follow the sensor
    /// cfg.filter.position_std = Derivable::Value(0.45);
    /// // The filter's width, and the planner's, which follows it, are narrower than the noise.
    /// assert_eq!(cfg.warnings().len(), 2);
    /// assert!(cfg.warnings()[0].contains("filter.position_std = 0.45"));
    /// ```
    pub fn warnings(&self) -> Vec<String> {
        let d = self.derived();
        let (sx, sv) = sensor_noise(&self.world);
        let dx = std::f64::consts::SQRT_2 * sx;
        let dv = speed_innovation_std(&self.world);
        let sensor = if self.world.sensor.enabled {
            ""
        } else {
            " (the sensor is off: 0)"
        };
        let mut out = TrafficConfig {
            scenario: self.scenario,
            world: self.world,
            reward: self.reward,
        }
        .warnings();
        // Relative slack so that a width equal to the noise up to rounding passes.
        let narrower = |width: f64, noise: f64| width < noise * (1.0 - 1e-9);
        for (key, width) in [
            ("filter.position_std", d.filter_position_std),
            ("planner.likelihood_position_std", d.likelihood_position_std),
        ] {
            if narrower(width, dx) {
                out.push(format!(
                    "{key} = {width} m is narrower than the noise of the position difference \
                     it weighs, sqrt(2) x world.sensor.position_std = {dx:.3} m: the \
                     likelihood is overconfident (leave it out or set \"auto\" to derive it)"
                ));
            }
        }
        if d.filter_speed_std > 0.0 && narrower(d.filter_speed_std, dv) {
            out.push(format!(
                "filter.speed_std = {} m/s is narrower than the noise of the speed difference \
                 it weighs, sqrt(2 world.sensor.speed_std^2 + world.trailing_noise.q \
                 world.planner_dt) = {dv:.3} m/s: the likelihood is overconfident (leave it \
                 out or set \"auto\" to derive it)",
                d.filter_speed_std
            ));
        }
        for (key, value, noise, sensor_key) in [
            (
                "planner.obs_position_std",
                d.obs_position_std,
                sx,
                "world.sensor.position_std",
            ),
            (
                "planner.obs_speed_std",
                d.obs_speed_std,
                sv,
                "world.sensor.speed_std",
            ),
        ] {
            if (value - noise).abs() > 1e-9 * noise.max(1e-9) {
                out.push(format!(
                    "{key} = {value} differs from the world's sensor noise {sensor_key} = \
                     {noise}{sensor}: the planner's tree observes another sensor than the \
                     world's (leave it out or set \"auto\" to use the sensor's)"
                ));
            }
        }
        out
    }

    /// The settings that make the paper's scenario, as TOML text: `[scenario]`, `[world]`,
    /// `[reward]` and the true c values (as a sorted set; the paper's are 0 and 1).
    /// Comparing the text of two configurations ([`crate::store::config_differences`]
    /// does it key by key) tells whether a run is on the paper's scenario.
    pub fn scenario_toml(&self) -> String {
        let mut cs = self.experiment.c_values.clone();
        cs.sort_by(f64::total_cmp);
        let mut t = toml::Table::new();
        let value = |v: Result<toml::Value, toml::ser::Error>| {
            v.expect("configuration structs always serialise")
        };
        t.insert(
            "scenario".into(),
            value(toml::Value::try_from(self.scenario)),
        );
        t.insert("world".into(), value(toml::Value::try_from(self.world)));
        t.insert("reward".into(), value(toml::Value::try_from(self.reward)));
        let mut exp = toml::Table::new();
        exp.insert("c_values".into(), value(toml::Value::try_from(cs)));
        t.insert("experiment".into(), toml::Value::Table(exp));
        t.to_string()
    }

    /// The strategies' own settings, `[planner]` and `[filter]`, as TOML text.
    pub fn strategy_toml(&self) -> String {
        let mut t = toml::Table::new();
        let value = |v: Result<toml::Value, toml::ser::Error>| {
            v.expect("configuration structs always serialise")
        };
        t.insert(
            "planner".into(),
            value(toml::Value::try_from(&self.planner)),
        );
        t.insert("filter".into(), value(toml::Value::try_from(&self.filter)));
        t.to_string()
    }

    /// Parses TOML text (absent keys take defaults, unknown keys are errors) and validates.
    /// With `world.kind = "sumo"` an absent `[sumo]` becomes its defaults, so that the
    /// configuration written out records them.
    pub fn from_toml_str(text: &str) -> Result<Self, ConfigError> {
        let parse = |e: toml::de::Error| ConfigError::Parse(suggest_key(&e.to_string()));
        let mut table: toml::Table = toml::from_str(text).map_err(parse)?;
        // Parsed from the text when nothing was completed, so that errors keep its lines.
        let mut cfg: Config = if complete_driver_priors(&mut table) {
            table.try_into().map_err(parse)?
        } else {
            toml::from_str(text).map_err(parse)?
        };
        if cfg.world.kind == WorldKind::Sumo && cfg.sumo.is_none() {
            cfg.sumo = Some(SumoSection::default());
        }
        cfg.validate()?;
        Ok(cfg)
    }

    /// The configuration as TOML (every present key written out).
    pub fn to_toml_string(&self) -> String {
        toml::to_string_pretty(self).expect("configuration structs always serialise")
    }

    /// Runs the trials in world `kind` (the command line's `--world`): SUMO takes the
    /// `[sumo]` section as configured, or its defaults; the built-in world drops the section,
    /// which it does not use. Call [`Config::validate`] afterwards.
    pub fn set_world(&mut self, kind: WorldKind) {
        self.world.kind = kind;
        match kind {
            WorldKind::Sumo => {
                self.sumo.get_or_insert_with(SumoSection::default);
            }
            WorldKind::Builtin => self.sumo = None,
        }
    }

    /// The default configuration as commented TOML: a comment line above every key
    /// (meaning, unit, allowed range), and optional keys that default to "absent" as
    /// commented-out lines. Parses back to [`Config::default`].
    pub fn commented_default() -> String {
        let mut text = docs::annotate(&Config::default().to_toml_string());
        text.push_str(&docs::sumo_block());
        text
    }
}

/// Comment lines for `mergeplan config`.
mod docs {
    /// `(dotted key, comment)`: meaning, unit, allowed range.
    pub(super) const KEYS: &[(&str, &str)] = &[
        (
            "scenario.road.merge_length",
            "arc length of the merge lane, m; (0, 5000]",
        ),
        (
            "scenario.road.start_heading_deg",
            "angle of the merge lane's start to the main lane, degrees; (0, 60]",
        ),
        (
            "scenario.vehicle.length",
            "vehicle length (all three), m; (0, 30]",
        ),
        ("scenario.vehicle.width", "vehicle width, m; (0, 5]"),
        (
            "scenario.ego.distance_to_merge",
            "ego's initial arc distance to the merge point, m; (0, 5000]",
        ),
        ("scenario.ego.speed", "ego's initial speed, m/s; [0, 60]"),
        (
            "scenario.ego.accel",
            "ego's initial commanded acceleration, m/s^2; [accel_min, accel_max]",
        ),
        (
            "scenario.ego.v_ref",
            "reference speed of the reward (and v0 of the SIDM ego), m/s; [0, 60]",
        ),
        ("scenario.ego.jerk_min", "lowest jerk, m/s^3; [-50, 0]"),
        ("scenario.ego.jerk_max", "highest jerk, m/s^3; [0, 50]"),
        (
            "scenario.ego.accel_min",
            "lowest commanded acceleration, m/s^2; [-50, 0]",
        ),
        (
            "scenario.ego.accel_max",
            "highest commanded acceleration, m/s^2; [0, 50]",
        ),
        (
            "scenario.ego.idm.v0",
            "SIDM ego: desired speed, m/s; (0, 100]",
        ),
        (
            "scenario.ego.idm.time_headway",
            "SIDM ego: time headway T, s; [0, 10]",
        ),
        ("scenario.ego.idm.s0", "SIDM ego: jam gap s0, m; [0, 50]"),
        (
            "scenario.ego.idm.a_max",
            "SIDM ego: maximum acceleration, m/s^2; (0, 20]",
        ),
        (
            "scenario.ego.idm.b_comf",
            "SIDM ego: comfortable deceleration b, m/s^2; (0, 20], <= b_max",
        ),
        (
            "scenario.ego.idm.b_max",
            "SIDM ego: hardest deceleration (output clamp), m/s^2; (0, 50]",
        ),
        (
            "scenario.ego.idm.delta",
            "SIDM ego: free-road exponent; (0, 20]",
        ),
        (
            "scenario.ego.sidm.q",
            "SIDM ego: acceleration noise intensity Q, m^2/s^3; [0, 10]",
        ),
        (
            "scenario.ego.sidm.correlation_time",
            "SIDM ego: noise correlation time, s (0 = white); [0, 100]",
        ),
        (
            "scenario.trailing.speed",
            "trailing car's initial speed, m/s; (0, 60]. With scenario.lead.gap absent it must stay below T's drawn desired speed (idm.v0 x world.driver_variation): a trial that draws it at or above fails (warned, counted in the report), and a value at which every trial would fail is refused",
        ),
        (
            "scenario.trailing.ttm_offset_min",
            "T placed so that TTM(T) = TTM(E) + U(min, max): lower end, s; [-60, 60]",
        ),
        (
            "scenario.trailing.ttm_offset_max",
            "upper end of that offset, s; [-60, 60], >= min",
        ),
        (
            "scenario.trailing.idm.v0",
            "trailing driver: desired speed, m/s; (0, 100]",
        ),
        (
            "scenario.trailing.idm.time_headway",
            "trailing driver: time headway T, s; [0, 10]",
        ),
        (
            "scenario.trailing.idm.s0",
            "trailing driver: jam gap s0, m; [0, 50]",
        ),
        (
            "scenario.trailing.idm.a_max",
            "trailing driver: maximum acceleration, m/s^2; (0, 20]",
        ),
        (
            "scenario.trailing.idm.b_comf",
            "trailing driver: comfortable deceleration, m/s^2; (0, 20], <= b_max",
        ),
        (
            "scenario.trailing.idm.b_max",
            "trailing driver: hardest deceleration, m/s^2; (0, 50]",
        ),
        (
            "scenario.trailing.idm.delta",
            "trailing driver: free-road exponent; (0, 20]",
        ),
        (
            "scenario.lead.speed",
            "lead car's speed, m/s; [0, 60]; absent = T's initial speed",
        ),
        (
            "scenario.lead.gap",
            "lead car's bumper gap ahead of T, m; (0, 1000]; absent = T's IDM equilibrium gap",
        ),
        (
            "scenario.jitter.ego_position",
            "half-width of the uniform jitter of the ego's position, m; [0, 100]",
        ),
        (
            "scenario.jitter.ego_speed",
            "half-width of the ego's speed jitter, m/s; [0, 20]",
        ),
        (
            "scenario.jitter.trailing_position",
            "half-width of T's position jitter (after placement), m; [0, 100]",
        ),
        (
            "scenario.jitter.trailing_speed",
            "half-width of T's speed jitter, m/s; [0, 20]",
        ),
        (
            "scenario.jitter.position",
            "half-width of E's and T's position jitter, m; [0, 100]",
        ),
        (
            "scenario.jitter.speed",
            "half-width of E's and T's speed jitter, m/s; [0, 20]",
        ),
        (
            "world.kind",
            "the world the trials run in: \"builtin\" (this project's merge world) or \"sumo\" (Eclipse SUMO over TraCI, the [sumo] section below; scripts/install-sumo.sh installs it)",
        ),
        ("world.dt", "world integration step, s; (0, 1]"),
        (
            "world.planner_dt",
            "planner step, s; an integer multiple of dt, (0, 10]",
        ),
        ("world.max_time", "trial time limit, s; (0, 3600]"),
        (
            "world.end_past_merge",
            "the trial ends only once the ego is at least this far past the merge point (and observe_after_merge has passed), m; [0, 5000]",
        ),
        (
            "world.observe_after_merge",
            "the trial runs on this long after the ego has entered T's lane (its lane change beside an acceleration lane), so that T's reaction is seen, s; [0, 3600]",
        ),
        (
            "world.terminate_on_collision",
            "end the trial at the first collision; true/false",
        ),
        (
            "world.driver_variation.enabled",
            "draw T's v0, T, a_max, b per trial; true/false",
        ),
        (
            "world.driver_variation.scale_min",
            "each scaled by U(scale_min, scale_max): lower end; (0, 10]",
        ),
        (
            "world.driver_variation.scale_max",
            "upper end; (0, 10], >= scale_min",
        ),
        (
            "world.driver_variation.v0_scale",
            "v0's own scale range [lo, hi] (absent: [scale_min, scale_max]); trials drawing v0 at or below T's start fail (refused if all would, else warned)",
        ),
        (
            "world.driver_variation.time_headway_scale",
            "the time headway's own scale range [lo, hi] (absent: [scale_min, scale_max])",
        ),
        (
            "world.driver_variation.a_max_scale",
            "a_max's own scale range [lo, hi] (absent: [scale_min, scale_max])",
        ),
        (
            "world.driver_variation.b_comf_scale",
            "b_comf's own scale range [lo, hi] (absent: [scale_min, scale_max]); hi x b_comf <= b_max",
        ),
        (
            "world.trailing_noise.enabled",
            "SIDM acceleration noise on T; true/false",
        ),
        (
            "world.trailing_noise.q",
            "its intensity Q, m^2/s^3; [0, 10]",
        ),
        (
            "world.trailing_noise.correlation_time",
            "its correlation time, s (0 = white); [0, 100]",
        ),
        (
            "world.trailing_noise.noise.q",
            "its intensity Q, m^2/s^3; [0, 10]",
        ),
        (
            "world.trailing_noise.noise.correlation_time",
            "its correlation time, s (0 = white); [0, 100]",
        ),
        (
            "world.actuator_lag.enabled",
            "first-order lag on the ego's acceleration; true/false",
        ),
        (
            "world.actuator_lag.time_constant",
            "its time constant, s; (0, 10]",
        ),
        (
            "world.sensor.enabled",
            "Gaussian sensor noise on observed positions and speeds; true/false",
        ),
        (
            "world.sensor.position_std",
            "position noise standard deviation, m; [0, 100]",
        ),
        (
            "world.sensor.speed_std",
            "speed noise standard deviation, m/s; [0, 100]",
        ),
        (
            "world.safety.enabled",
            "safety layer (the vehicle behind brakes when E-T < d_safety); true/false",
        ),
        (
            "world.safety.d_safety",
            "its distance threshold between centres, m; [0, 1000]; = reward.d_safety",
        ),
        (
            "world.safety.b_hard",
            "its braking deceleration, m/s^2; (0, 50]",
        ),
        (
            "reward.lambda_speed",
            "lambda_1, weight of |v_E - v_ref| per step; [0, 1e6]",
        ),
        (
            "reward.lambda_accel",
            "lambda_2, weight of |a_E| per step; [0, 1e6]",
        ),
        (
            "reward.lambda_hard_brake",
            "lambda_3, penalty per step with dist(E, T) < d_safety; [0, 1e9]",
        ),
        (
            "reward.d_safety",
            "the penalty's distance threshold, m; = world.safety.d_safety",
        ),
        (
            "reward.discount",
            "discount factor per planner step; (0, 1]",
        ),
        (
            "planner.max_queries",
            "POMCPOW tree queries per planning step (deterministic budget); 0 ..= 1e8, 0 only with a time budget. The planning time per step at 1000 is measured in docs/results/planning-speed.md",
        ),
        (
            "planner.max_time_ms",
            "optional wall-time budget per planning step, ms (0 = none; makes results machine-dependent); [0, 60000]",
        ),
        (
            "planner.exploration",
            "UCB exploration constant (root Q values span about 0 .. -1500 at the default weights, -100 per step inside the margin); [0, 1e6]",
        ),
        (
            "planner.ucb_log_offset",
            "offset in the UCB term c*sqrt(ln(N + offset)/n) (absent = 0, the textbook rule; 1 = pomdp-py's); [0, 1e6]",
        ),
        (
            "planner.max_depth",
            "depth cap of a simulation, planner steps (40 = 8 s, past the merge); 1 ..= 10000",
        ),
        (
            "planner.eps",
            "extra depth cap at gamma^d <= eps (0 = off); [0, 1)",
        ),
        ("planner.k_o", "observation widening scale k_o; [0, 1e6]"),
        (
            "planner.alpha_o",
            "observation widening exponent alpha_o; [0, 1]",
        ),
        (
            "planner.action_widening",
            "continuous jerks with action progressive widening instead of the discrete set; true/false",
        ),
        ("planner.k_a", "action widening scale k_a; [0, 1e6]"),
        (
            "planner.alpha_a",
            "action widening exponent alpha_a; [0, 1]",
        ),
        (
            "planner.actions",
            "the discrete jerk set, m/s^3; distinct values in [jerk_min, jerk_max]",
        ),
        (
            "planner.leaf",
            "leaf estimate, a rollout to the depth cap: \"commit\" (ramp the acceleration in its sign to commit_accel until merged, then relax), \"relax\" (steer a to 0), \"hold\" (jerk 0), \"random\", \"zero\"",
        ),
        (
            "planner.end_past_merge",
            "the planner's episode ends once the ego is in T's lane this far past the merge point; then the ego follows its leader by scenario.ego.idm, m; [0, 5000]",
        ),
        (
            "planner.lane_change_b_safe",
            "beside an acceleration lane, the planner's model takes a gap in T's lane when neither the new follower nor the ego would brake harder than this (MOBIL), m/s^2; (0, 50]",
        ),
        (
            "planner.safety_margin",
            "added to reward.d_safety in the planner's reward only (robustness to model mismatch), m; [0, 100]",
        ),
        (
            "planner.commit_accel",
            "acceleration magnitude the commit rollout ramps to, m/s^2; [0, 50]",
        ),
        (
            "planner.commit_deadband",
            "|a| below which the commit rollout relaxes instead, m/s^2; [0, 50]",
        ),
        (
            "planner.final_action",
            "action from the root: \"best_q\" (the paper) or \"most_visited\"",
        ),
        (
            "planner.obs_position_std",
            "position noise of observations generated in the tree, m; [0, 100]. \"auto\" (or absent) = world.sensor.position_std (0 with the sensor off). No effect on fixed0, fixed1, oracle (identical root samples, deterministic model: the weights only choose among copies of one state) except that 0 draws nothing and so shifts the tree's random stream; sidm has no planner",
        ),
        (
            "planner.obs_speed_std",
            "speed noise of observations generated in the tree, m/s; [0, 100]. \"auto\" (or absent) = world.sensor.speed_std (0 with the sensor off). No effect on fixed0, fixed1, oracle, as obs_position_std",
        ),
        (
            "planner.likelihood_position_std",
            "likelihood std of T's position in the tree's weights, m; (0, 100]. \"auto\" (or absent) = filter.position_std as in effect. No effect on fixed0, fixed1, oracle (weights among copies of one state; a width so narrow that every weight underflows only shifts the random stream)",
        ),
        (
            "planner.likelihood_speed_std",
            "likelihood std of T's speed in the tree (0 = not used), m/s; [0, 100]; not derived (the tree weighs position only, as the paper). No effect on fixed0, fixed1, oracle",
        ),
        (
            "planner.root_position_std",
            "extra noise on T's and L's observed positions per root sample, m (0 = observation taken as state); [0, 100]. Changes every planning strategy (with it the root samples of fixed0, fixed1, oracle differ)",
        ),
        (
            "planner.root_speed_std",
            "extra noise on T's and L's observed speeds per root sample, m/s; [0, 100]",
        ),
        (
            "planner.tree_likelihood",
            "likelihood weighting the tree's belief: \"planner\" (likelihood_position_std / likelihood_speed_std, Gaussian; absent = this) or \"filter\" (the [filter] likelihood, as the estimator)",
        ),
        (
            "planner.root_prior_samples",
            "learned only: c draws shared by all root actions (common random numbers); each root action starts with this many pseudo-visits at its mean first-visit value over them, so UCB does not lock onto the action whose single first draw of c happened to yield (0 = off); 0 ..= 100000",
        ),
        (
            "filter.kind",
            "estimator of c for `learned`: \"particle\" (Algorithm 1) or \"grid\" (exact Bayes)",
        ),
        ("filter.particles", "number of particles K; 1 ..= 1e7"),
        (
            "filter.grid_points",
            "points of the grid filter, including 0 and 1; 2 ..= 10000001",
        ),
        (
            "filter.dither",
            "dithering step d: c <- clamp(c + U{-d, 0, d}, 0, 1); [0, 1], a multiple of 1/(grid_points - 1)",
        ),
        (
            "filter.resample_threshold",
            "resample when ESS < threshold * K (1 = every step, the paper; 0 = never); [0, 1]",
        ),
        (
            "filter.recovery",
            "degenerate weights: \"reinitialize\" (uniform prior) or \"keep_previous\"",
        ),
        (
            "filter.position_std",
            "likelihood std of T's observed position, m; (0, 100]. \"auto\" (or absent) = 0.45 x world.sensor.position_std / 0.3 (= 1.5 sigma_x: it covers two sensor readings, sqrt(2) x 0.3 = 0.42 m at the defaults, rounded up to 0.45; 0.45 exactly with the default sensor, and 0.45 with the sensor off). learned only",
        ),
        (
            "filter.speed_std",
            "likelihood std of T's observed speed, m/s (0 = position only as in the paper); [0, 100]. \"auto\" (or absent) = 0.35 x d_v / 0.30 with d_v = sqrt(2 world.sensor.speed_std^2 + world.trailing_noise.q x world.planner_dt) (two speed readings and T's acceleration noise over a step; 0.30 at the defaults, rounded up to 0.35; 0.35 exactly with the default world, and 0.35 when d_v = 0). learned only",
        ),
        (
            "sumo.binary",
            "the sumo binary (absent: $SUMO_HOME/bin/sumo, else sumo on PATH)",
        ),
        (
            "sumo.netconvert",
            "the netconvert binary, run once per road to build the network (absent: found like sumo)",
        ),
        (
            "sumo.step_length",
            "SUMO's step, s (absent: world.dt); divides world.planner_dt; (0, 1]",
        ),
        (
            "sumo.step_method",
            "SUMO's position update: \"euler\" (SUMO's default, x' = x + v' dt) or \"ballistic\" (x' = x + v dt + a dt^2/2, as the built-in world)",
        ),
        (
            "sumo.accel_lane",
            "length of the acceleration lane from the merge point, m (0: the ramp joins the main lane at a priority junction); [0, 5000]",
        ),
        ("sumo.lane_width", "lane width, m; [2, 6]"),
        (
            "sumo.speed_limit",
            "speed limit of the main road and the ramp, m/s (a driver's desired speed is min(max_speed, speed_factor * speed_limit)); (0, 80]",
        ),
        (
            "sumo.gave_way_threshold",
            "T gave way when its speed fell more than this below the same trial replayed without the ego, m/s; (0, 50]",
        ),
        (
            "sumo.replay",
            "replay each trial without the ego for gave_way, speed_loss and the trace's yielding column (a second simulation per trial); true/false",
        ),
        (
            "sumo.timeout",
            "longest wait for one reply of SUMO before the trial fails (a hung SUMO), s; [0.1, 3600]",
        ),
        (
            "sumo.work_dir",
            "directory for the cached networks and per-thread route files (absent: the system's temporary directory)",
        ),
        (
            "sumo.drivers.name",
            "a driver type of the population (one [[sumo.drivers]] table each); its lcCooperative is the trial's c; its name, recorded per trial",
        ),
        (
            "sumo.drivers.weight",
            "its relative weight in the population; (0, 1e9]",
        ),
        (
            "sumo.drivers.model",
            "SUMO's carFollowModel: Krauss, KraussOrig1, KraussPS, KraussX, SmartSK, Daniel1, IDM, IDMM, EIDM, PWagner2009, BKerner, Wiedemann, W99, Rail, ACC, CACC, CC, NaSch",
        ),
        (
            "sumo.drivers.max_speed",
            "maxSpeed, m/s; a number, or [low, high] drawn uniformly per trial (so every parameter below); (0, 80]",
        ),
        (
            "sumo.drivers.speed_factor",
            "speedFactor on the speed limit (SUMO's own deviation off); (0, 3]",
        ),
        ("sumo.drivers.accel", "accel (IDM's a), m/s^2; (0, 20]"),
        (
            "sumo.drivers.decel",
            "decel (IDM's comfortable b), m/s^2; (0, 20]",
        ),
        ("sumo.drivers.tau", "tau (desired time headway), s; (0, 10]"),
        (
            "sumo.drivers.min_gap",
            "minGap (gap at standstill), m; [0, 20]",
        ),
        (
            "sumo.drivers.sigma",
            "sigma, driver imperfection, only for the models that read it (the Krauss family, SmartSK, Daniel1, PWagner2009, NaSch; refused for the others, e.g. IDM); absent = SUMO's 0.5; [0, 1]",
        ),
        (
            "sumo.drivers.attrs",
            "further numeric vType attributes written as given, e.g. { delta = 4.0, emergencyDecel = 9.0 }: each must be a parameter of the driver's model or a general vType, lane-change (lc*) or junction (jm*) attribute (the error lists them)",
        ),
        (
            "filter.noise_model",
            "shape of each residual's likelihood: \"gaussian\" (the paper), \"student_t\" (heavy tails, student_nu) or \"mixture\" (outlier component)",
        ),
        (
            "filter.student_nu",
            "student_t: degrees of freedom; [0.1, 1e6]",
        ),
        (
            "filter.outlier_weight",
            "mixture: weight of the outlier component; [0, 1]",
        ),
        (
            "filter.outlier_scale",
            "mixture: the outlier component's std as a multiple of the residual's; [1, 1e6]",
        ),
        (
            "filter.grid_theta_points",
            "grid filter with driver.learn: grid points of the one learned driver parameter; 2 ..= 100001",
        ),
        (
            "driver.learn",
            "learn T's driver parameters jointly with c (false: c only, nominal scenario.trailing.idm, the paper); true/false",
        ),
        (
            "driver.yield_model",
            "yield model of filter and planner: \"cidm\" (the paper) or \"shaped\" (onset_time, strength; needs learn = true)",
        ),
        (
            "driver.theta_move",
            "move of the driver parameters after resampling: \"liu_west\" (shrinkage kernel, no drift), \"dither\" (the grid's kernel) or \"none\"",
        ),
        (
            "driver.liu_west_delta",
            "liu_west: discount delta, shrinkage a = (3 delta - 1) / (2 delta); (0, 1]",
        ),
        (
            "driver.dither_fraction",
            "dither: step as a fraction of the prior range (a multiple of 1/(filter.grid_theta_points - 1) for the grid); [0, 1]",
        ),
        (
            "driver.steady_start_std",
            "prior: T was in steady following before the trial; each particle's driver weighted by N(0, this) of its IDM acceleration toward L at the first observation, m/s^2 (0 = off); [0, 10]",
        ),
        (
            "driver.v0",
            "prior of the desired speed v0, m/s; min in [0.1, 100]: uniform or log-uniform on [min, max] (min = max fixes it; log_uniform needs min > 0)",
        ),
        (
            "driver.time_headway",
            "prior of the desired time headway, s; min in [0, 10]: uniform or log-uniform on [min, max] (min = max fixes it; log_uniform needs min > 0)",
        ),
        (
            "driver.a_max",
            "prior of the maximum acceleration, m/s^2; in [0.01, 20]: uniform or log-uniform on [min, max] (min = max fixes it; log_uniform needs min > 0)",
        ),
        (
            "driver.b_comf",
            "prior of the comfortable deceleration, m/s^2; in [0.01, 20], max <= scenario.trailing.idm.b_max: uniform or log-uniform on [min, max] (min = max fixes it; log_uniform needs min > 0)",
        ),
        (
            "driver.onset_time",
            "prior of shaped: the ego's time to the merge point at or below which T reacts, s (0: only once the ego is at the merge point or beside T); in [0, 100]: uniform or log-uniform on [min, max] (min = max fixes it; log_uniform needs min > 0)",
        ),
        (
            "driver.strength",
            "prior of shaped: the bound on the yielding braking, multiple of c * b_comf (default fixed at 1: c alone sets the share of b_comf, the two would otherwise explain the same braking); in [0.01, 100]: uniform or log-uniform on [min, max] (min = max fixes it; log_uniform needs min > 0)",
        ),
        (
            "driver.v0.min",
            "prior of the desired speed v0, m/s: lower end (min = max fixes it; a bare number fixes it, absent fields take the default); [0.1, 100]",
        ),
        ("driver.v0.max", "upper end, >= min"),
        (
            "driver.v0.shape",
            "\"uniform\" or \"log_uniform\" (min > 0)",
        ),
        (
            "driver.time_headway.min",
            "prior of the desired time headway, s: lower end (min = max fixes it; a bare number fixes it, absent fields take the default); [0, 10]",
        ),
        ("driver.time_headway.max", "upper end, >= min"),
        (
            "driver.time_headway.shape",
            "\"uniform\" or \"log_uniform\" (min > 0)",
        ),
        (
            "driver.a_max.min",
            "prior of the maximum acceleration, m/s^2: lower end (min = max fixes it; a bare number fixes it, absent fields take the default); [0.01, 20]",
        ),
        ("driver.a_max.max", "upper end, >= min"),
        (
            "driver.a_max.shape",
            "\"uniform\" or \"log_uniform\" (min > 0)",
        ),
        (
            "driver.b_comf.min",
            "prior of the comfortable deceleration, m/s^2: lower end (min = max fixes it; a bare number fixes it, absent fields take the default); [0.01, 20], max <= scenario.trailing.idm.b_max",
        ),
        ("driver.b_comf.max", "upper end, >= min"),
        (
            "driver.b_comf.shape",
            "\"uniform\" or \"log_uniform\" (min > 0)",
        ),
        (
            "driver.onset_time.min",
            "prior of shaped: the ego's time to the merge point at or below which T reacts, s: lower end (min = max fixes it; a bare number fixes it, absent fields take the default); [0, 100]",
        ),
        ("driver.onset_time.max", "upper end, >= min"),
        (
            "driver.onset_time.shape",
            "\"uniform\" or \"log_uniform\" (min > 0)",
        ),
        (
            "driver.strength.min",
            "prior of shaped: the bound on the yielding braking, multiple of c * b_comf: lower end (min = max fixes it; a bare number fixes it, absent fields take the default); [0.01, 100]",
        ),
        ("driver.strength.max", "upper end, >= min"),
        (
            "driver.strength.shape",
            "\"uniform\" or \"log_uniform\" (min > 0)",
        ),
        (
            "experiment.strategies",
            "strategies to run, in report order; each of learned, fixed0, fixed1, oracle, sidm, fixed:C (C in [0, 1]; fixed:0 is fixed0) at most once",
        ),
        (
            "experiment.trials",
            "trials per strategy; trial k gets c_values[k % len]; 1 ..= 1e8",
        ),
        (
            "experiment.c_values",
            "true cooperation levels, assigned to trials in turn; distinct values in [0, 1]",
        ),
        (
            "experiment.seed",
            "experiment seed; trial k's world seed is the k-th SplitMix64 output; any u64",
        ),
        (
            "experiment.threads",
            "worker threads; absent = one per core; does not change results; 1 ..= 4096",
        ),
    ];

    /// Keys that default to absent: `(section, key, example value)`.
    const OPTIONAL: &[(&str, &str, &str)] = &[
        ("scenario.lead", "speed", "25.0"),
        ("scenario.lead", "gap", "55.0"),
        ("world", "kind", "\"sumo\""),
        ("planner", "ucb_log_offset", "1.0"),
        ("planner", "tree_likelihood", "\"filter\""),
        ("filter", "noise_model", "\"gaussian\""),
        ("filter", "student_nu", "4.0"),
        ("filter", "outlier_weight", "0.05"),
        ("filter", "outlier_scale", "10.0"),
        ("filter", "grid_theta_points", "21"),
        ("driver", "learn", "true"),
        ("driver", "yield_model", "\"cidm\""),
        ("driver", "theta_move", "\"liu_west\""),
        ("driver", "liu_west_delta", "0.98"),
        ("driver", "dither_fraction", "0.05"),
        ("driver", "steady_start_std", "0.25"),
        (
            "driver",
            "v0",
            "{ min = 20.0, max = 45.0, shape = \"log_uniform\" }",
        ),
        (
            "driver",
            "time_headway",
            "{ min = 0.5, max = 2.5, shape = \"log_uniform\" }",
        ),
        (
            "driver",
            "a_max",
            "{ min = 0.8, max = 4.0, shape = \"log_uniform\" }",
        ),
        (
            "driver",
            "b_comf",
            "{ min = 0.8, max = 5.0, shape = \"log_uniform\" }",
        ),
        (
            "driver",
            "onset_time",
            "{ min = 5.0, max = 80.0, shape = \"log_uniform\" }",
        ),
        (
            "driver",
            "strength",
            "{ min = 0.3, max = 3.0, shape = \"log_uniform\" }",
        ),
        ("world.driver_variation", "v0_scale", "[0.9, 1.4]"),
        ("world.driver_variation", "time_headway_scale", "[0.6, 1.4]"),
        ("world.driver_variation", "a_max_scale", "[0.6, 1.4]"),
        ("world.driver_variation", "b_comf_scale", "[0.6, 1.4]"),
        ("experiment", "threads", "2"),
        ("sumo", "binary", "\"/opt/sumo/bin/sumo\""),
        ("sumo", "netconvert", "\"/opt/sumo/bin/netconvert\""),
        ("sumo", "step_length", "0.05"),
        ("sumo", "work_dir", "\"/tmp/mergeplan-sumo\""),
        (
            "sumo.drivers",
            "attrs",
            "{ delta = 4.0, emergencyDecel = 9.0 }",
        ),
    ];

    /// `[sumo]` with its defaults, every line commented out (the section is an error unless
    /// `world.kind = "sumo"`), with the comment of each key.
    pub(super) fn sumo_block() -> String {
        #[derive(serde::Serialize)]
        struct File {
            sumo: sumo_world::SumoSection,
        }
        let text = toml::to_string_pretty(&File {
            sumo: sumo_world::SumoSection::default(),
        })
        .expect("the [sumo] defaults serialise");
        let annotated = annotate_sections(&text, |_| false);
        let mut out = String::from(
            "\n# With world.kind = \"sumo\" the trials run in SUMO, configured by this section (the\n\
             # defaults; uncomment what you change). Add [[sumo.drivers]] tables for a population.\n",
        );
        for line in annotated.lines().skip(3) {
            if line.is_empty() {
                out.push_str("#\n");
            } else {
                out.push_str(&format!("# {line}\n"));
            }
        }
        out
    }

    fn doc(path: &str) -> Option<&'static str> {
        KEYS.iter().find(|(k, _)| *k == path).map(|(_, d)| *d)
    }

    /// Appends the section's absent optional keys, commented out, to its last key (before
    /// the blank line that separates it from the next section).
    fn flush_optional(section: &str, present: &[String], out: &mut String) {
        let body = out.trim_end_matches('\n').len() + 1;
        let gap = out.split_off(body.min(out.len()));
        for (sec, key, example) in OPTIONAL {
            if *sec == section && !present.iter().any(|p| p == key) {
                let path = format!("{sec}.{key}");
                out.push_str(&format!(
                    "# {}\n# {key} = {example}\n",
                    doc(&path).unwrap_or("")
                ));
            }
        }
        out.push_str(&gap);
    }

    /// Inserts the comment of every key above it; keys without a documentation entry get
    /// `# (undocumented)` (a test checks there are none).
    pub(super) fn annotate(text: &str) -> String {
        annotate_sections(text, |sec| !sec.starts_with("sumo"))
    }

    /// [`annotate`], adding the sections of absent optional keys for which `add` is true.
    fn annotate_sections(text: &str, add: impl Fn(&str) -> bool) -> String {
        let mut out = String::from(
            "# mergeplan configuration: every key with its default. Absent keys take the\n\
             # default, unknown keys are errors. Comment: meaning, unit, allowed range.\n\
             # \"auto\" marks a setting derived from the world's (its comment gives the\n\
             # formula); a number overrides it.\n\n",
        );
        let mut section = String::new();
        let mut present: Vec<String> = Vec::new();
        let mut seen_sections: Vec<String> = Vec::new();
        for line in text.lines() {
            let t = line.trim_start();
            if t.starts_with('[') && !line.starts_with(' ') && t.ends_with(']') && !t.contains('=')
            {
                flush_optional(&section, &present, &mut out);
                section = t.trim_matches(|c| c == '[' || c == ']').to_string();
                seen_sections.push(section.clone());
                present.clear();
                out.push_str(line);
                out.push('\n');
                continue;
            }
            if !line.starts_with(' ')
                && let Some((key, _)) = line.split_once(" = ")
            {
                let key = key.trim();
                let path = if section.is_empty() {
                    key.to_string()
                } else {
                    format!("{section}.{key}")
                };
                present.push(key.to_string());
                out.push_str(&format!("# {}\n", doc(&path).unwrap_or("(undocumented)")));
            }
            out.push_str(line);
            out.push('\n');
        }
        flush_optional(&section, &present, &mut out);
        // Sections that serialise empty (all their keys optional and absent); [sumo] is
        // written commented out by `sumo_block`.
        for (sec, _, _) in OPTIONAL {
            if add(sec) && !seen_sections.iter().any(|s| s == sec) {
                seen_sections.push(sec.to_string());
                out.push_str(&format!("\n[{sec}]\n"));
                flush_optional(sec, &[], &mut out);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pomdp::{FinalAction, SearchConfig};
    use std::time::Duration;

    /// A driver prior given in part takes the rest from that parameter's default prior; a
    /// bare number fixes it; what is given wins; bad values are still named.
    #[test]
    fn partial_driver_priors_are_completed_from_the_defaults() {
        let d = DriverSection::default();
        let cfg = |extra: &str| {
            Config::from_toml_str(&format!(
                "[driver]\nlearn = true\nyield_model = \"shaped\"\n{extra}"
            ))
        };
        // Only min: max and shape are onset_time's default (uniform on [0, 8]).
        let c = cfg("onset_time = { min = 2 }").unwrap();
        assert_eq!(
            c.driver.onset_time,
            ParamPrior::uniform(2.0, d.onset_time.max)
        );
        // A number fixes the parameter (shape uniform, so that 0 is allowed).
        let c = cfg("onset_time = 0").unwrap();
        assert_eq!(c.driver.onset_time, ParamPrior::uniform(0.0, 0.0));
        assert!(c.driver.onset_time.is_fixed());
        let c = cfg("b_comf = 3.5").unwrap();
        assert_eq!(c.driver.b_comf, ParamPrior::uniform(3.5, 3.5));
        // Only max of a log-uniform default: min and shape kept.
        let c = cfg("a_max = { max = 3.0 }").unwrap();
        assert_eq!(c.driver.a_max, ParamPrior::log(d.a_max.min, 3.0));
        // Everything given: as given; nothing given: the defaults.
        let c = cfg("v0 = { min = 25.0, max = 30.0, shape = \"uniform\" }").unwrap();
        assert_eq!(c.driver.v0, ParamPrior::uniform(25.0, 30.0));
        assert_eq!(c.driver.time_headway, d.time_headway);
        // Completed but out of range: the error names the field and its range.
        let e = cfg("a_max = { max = 50.0 }").unwrap_err().to_string();
        assert!(e.contains("driver.a_max") && e.contains("max"), "{e}");
        let e = cfg("b_comf = { min = 0 }").unwrap_err().to_string();
        assert!(e.contains("driver.b_comf") && e.contains("min"), "{e}");
        // Not a number or a table: a parse error.
        assert!(cfg("v0 = \"fast\"").is_err());
        // The same through `--set`, which writes `driver.onset_time.min = 0` into the table.
        let mut t: toml::Table =
            toml::from_str("[driver]\nlearn = true\nyield_model = \"shaped\"").unwrap();
        let set: crate::settings::Setting = "driver.onset_time.max=3".parse().unwrap();
        set.apply(&mut t).unwrap();
        let c = Config::from_toml_str(&t.to_string()).unwrap();
        assert_eq!(
            c.driver.onset_time,
            ParamPrior::uniform(d.onset_time.min, 3.0)
        );
    }

    /// `[planner]` as files were written before its search settings became the solver's
    /// [`SearchConfig`]: the same keys with the same values and TOML types, so that an
    /// experiment's `config.toml` (and the configuration `summary.json` repeats) is as it
    /// was; except the three widths that became derived, now written `"auto"`.
    #[test]
    fn default_planner_table_is_the_one_written_before() {
        let written: toml::Table = toml::from_str(&Config::default().to_toml_string()).unwrap();
        let before: toml::Table = toml::from_str(
            r#"
            max_queries = 1000
            max_time_ms = 0.0
            exploration = 20.0
            max_depth = 40
            eps = 0.0
            k_o = 2.0
            alpha_o = 0.1
            action_widening = false
            k_a = 2.0
            alpha_a = 0.3
            actions = [-0.6, -0.3, 0.0, 0.3, 0.6]
            leaf = "commit"
            safety_margin = 2.0
            commit_accel = 2.0
            commit_deadband = 0.05
            final_action = "best_q"
            obs_position_std = "auto"
            obs_speed_std = "auto"
            likelihood_position_std = "auto"
            likelihood_speed_std = 0.0
            root_position_std = 0.0
            root_speed_std = 0.0
            root_prior_samples = 50
            end_past_merge = 60.0
            lane_change_b_safe = 4.0
            "#,
        )
        .unwrap();
        assert_eq!(written["planner"].as_table(), Some(&before));
        let keys: Vec<&str> = PlannerConfig::keys()
            .iter()
            .copied()
            .filter(|k| *k != "ucb_log_offset" && *k != "tree_likelihood")
            .collect();
        let mut listed: Vec<&str> = before.keys().map(String::as_str).collect();
        listed.sort_unstable();
        let mut known = keys.clone();
        known.sort_unstable();
        assert_eq!(known, listed, "the key list of the unknown-key check");
    }

    #[test]
    fn search_keys_share_the_planner_table() {
        let cfg = Config::from_toml_str(
            "[planner]\nmax_queries = 0\nmax_time_ms = 2.5\nucb_log_offset = 1.0\neps = 0.05\n\
             final_action = \"most_visited\"\nk_o = 3.0\n",
        )
        .unwrap();
        assert_eq!(
            cfg.planner.search,
            SearchConfig {
                max_queries: None,
                max_time: Some(Duration::from_micros(2500)),
                exploration: 20.0,
                ucb_log_offset: 1.0,
                max_depth: Some(40),
                eps: Some(0.05),
                final_action: FinalAction::MostVisited,
            }
        );
        assert_eq!(cfg.planner.k_o, 3.0);
        assert_eq!(Config::from_toml_str(&cfg.to_toml_string()).unwrap(), cfg);
        assert_eq!(cfg.planner.pomcpow().search, cfg.planner.search);
        let err = |text: &str| Config::from_toml_str(text).unwrap_err().to_string();
        let e = err("[planner]\nucb_log_ofset = 1.0");
        assert!(e.contains("did you mean `ucb_log_offset`?"), "{e}");
        // A key or a section in the wrong place is told where it lives.
        for (text, home) in [
            (
                "max_queries = 100",
                "`max_queries` lives in another section: `[planner] max_queries` \
                 (planner.max_queries)",
            ),
            (
                "[planner]\nparticles = 100",
                "`particles` lives in another section: `[filter] particles` (filter.particles)",
            ),
            (
                "[scenario]\nd_safety = 15.0",
                "`d_safety` lives in other sections: `[world.safety] d_safety` \
                 (world.safety.d_safety), `[reward] d_safety` (reward.d_safety)",
            ),
            (
                "[world]\ntrailing = 1",
                "`trailing` lives in another section: `[scenario.trailing]`",
            ),
        ] {
            let e = err(text);
            assert!(e.contains(home), "{text}: {e}");
            assert!(!e.contains("did you mean"), "{text}: {e}");
        }
        // Messages derived from the checked bounds, with the notes on special values.
        for (text, msg) in [
            (
                "[planner]\neps = 1.0",
                "planner.eps = 1 is out of range; allowed: [0, 1) (0 = off)",
            ),
            (
                "[planner]\nmax_queries = 0",
                "planner.max_queries = 0 is out of range; allowed: 1 ..= 100000000 \
                 (0 only with a time budget max_time_ms > 0)",
            ),
            (
                "[planner]\nmax_queries = 100000001\nmax_time_ms = 5.0",
                "planner.max_queries = 100000001 is out of range; allowed: 0 ..= 100000000 \
                 (0 = none)",
            ),
            (
                "[planner]\nmax_time_ms = 60000.5",
                "planner.max_time_ms = 60000.5 is out of range; allowed: [0, 60000] (0 = none)",
            ),
            (
                "[planner]\nucb_log_offset = -1.0",
                "planner.ucb_log_offset = -1 is out of range; allowed: [0, 1000000]",
            ),
            (
                "[planner]\nmax_depth = 0",
                "planner.max_depth = 0 is out of range; allowed: 1 ..= 10000",
            ),
            (
                "[planner]\nactions = [0.0, 0.7]",
                "planner.actions[1] = 0.7 is out of range; allowed: [-0.6, 0.6] \
                 (scenario.ego.jerk_min ..= jerk_max)",
            ),
            (
                "[filter]\nspeed_std = -1.0",
                "filter.speed_std = -1 is out of range; allowed: [0, 100] (0 = not used)",
            ),
            (
                "[filter]\ngrid_points = 11\ndither = 0.05",
                "filter.dither = 0.05 is out of range; allowed: a multiple of the grid spacing \
                 1/(grid_points - 1) = 0.1",
            ),
        ] {
            assert_eq!(err(text), msg);
        }
    }

    #[test]
    fn derived_widths_reproduce_the_former_defaults_bit_for_bit() {
        let d = Config::default().derived();
        // The literals the defaults were before they became derived.
        assert_eq!(d.filter_position_std.to_bits(), 0.45f64.to_bits());
        assert_eq!(d.filter_speed_std.to_bits(), 0.35f64.to_bits());
        assert_eq!(d.obs_position_std.to_bits(), 0.3f64.to_bits());
        assert_eq!(d.obs_speed_std.to_bits(), 0.2f64.to_bits());
        assert_eq!(d.likelihood_position_std.to_bits(), 0.45f64.to_bits());
        // "auto" written out, absent, and the default all agree.
        let auto = Config::from_toml_str(
            "[filter]\nposition_std = \"auto\"\nspeed_std = \"auto\"\n[planner]\n\
             obs_position_std = \"auto\"\nobs_speed_std = \"auto\"\n\
             likelihood_position_std = \"auto\"\n",
        )
        .unwrap();
        assert_eq!(auto, Config::default());
        assert_eq!(Config::from_toml_str("").unwrap(), Config::default());
        let e = Config::from_toml_str("[filter]\nposition_std = \"atuo\"").unwrap_err();
        assert!(e.to_string().contains("a number or \"auto\""), "{e}");
    }

    #[test]
    fn doubled_sensor_noise_doubles_the_derived_widths() {
        let mut cfg = Config::default();
        cfg.world.sensor.position_std = 0.6;
        cfg.world.sensor.speed_std = 0.4;
        let d = cfg.derived();
        assert_eq!(d.filter_position_std, 0.9);
        assert_eq!(d.likelihood_position_std, 0.9);
        assert_eq!((d.obs_position_std, d.obs_speed_std), (0.6, 0.4));
        // Speed: 0.35 * sqrt(2 * 0.4^2 + 0.05 * 0.2) / sqrt(2 * 0.2^2 + 0.05 * 0.2), by hand:
        // sqrt(0.33) / sqrt(0.09) = 1.9149...; T's own noise does not double.
        let expected = 0.35 * (0.33f64).sqrt() / 0.3;
        assert!((d.filter_speed_std - expected).abs() < 1e-12, "{d:?}");
        assert!(cfg.warnings().is_empty(), "{:?}", cfg.warnings());
        // Explicit numbers override, and the one narrower than the noise is reported.
        cfg.filter.position_std = Derivable::Value(0.45);
        cfg.planner.likelihood_position_std = Derivable::Value(2.0);
        let d = cfg.derived();
        assert_eq!(
            (d.filter_position_std, d.likelihood_position_std),
            (0.45, 2.0)
        );
        let w = cfg.warnings();
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(
            w[0].starts_with("filter.position_std = 0.45 m is narrower"),
            "{w:?}"
        );
        assert!(w[0].contains("0.849 m"), "{w:?}");
        // With the filter's explicit 0.45, the planner's auto width follows it.
        cfg.planner.likelihood_position_std = Derivable::Auto;
        assert_eq!(cfg.derived().likelihood_position_std, 0.45);
        assert_eq!(cfg.warnings().len(), 2);
        // Tree observations that are not the sensor's are reported too.
        let mut cfg = Config::default();
        cfg.planner.obs_speed_std = Derivable::Value(0.5);
        let w = cfg.warnings();
        assert_eq!(w.len(), 1);
        assert!(w[0].contains("planner.obs_speed_std = 0.5 differs") && w[0].contains("0.2"));
    }

    #[test]
    fn no_sensor_keeps_the_filter_defaults_and_exact_tree_observations() {
        let mut cfg = Config::default();
        cfg.world.sensor.enabled = false;
        let d = cfg.derived();
        assert_eq!((d.filter_position_std, d.obs_position_std), (0.45, 0.0));
        // Speed: only T's acceleration noise is left, sqrt(0.05 * 0.2) = 0.1 against 0.3.
        assert!((d.filter_speed_std - 0.35 / 3.0).abs() < 1e-12);
        assert!(cfg.warnings().is_empty(), "{:?}", cfg.warnings());
        cfg.validate().unwrap();
        // A derived width pushed out of range is refused by name.
        let mut cfg = Config::default();
        cfg.world.sensor.position_std = 90.0;
        let e = cfg.validate().unwrap_err().to_string();
        assert!(e.starts_with("filter.position_std = 135"), "{e}");
        assert!(e.contains("derived from world.sensor"), "{e}");
    }

    #[test]
    fn the_paper_scenario_is_told_apart_from_strategy_settings() {
        let base = Config::default();
        let mut cfg = base.clone();
        cfg.planner.search.max_queries = Some(300);
        cfg.experiment.c_values = vec![1.0, 0.0];
        assert_eq!(cfg.scenario_toml(), base.scenario_toml());
        assert_ne!(cfg.strategy_toml(), base.strategy_toml());
        cfg.world.sensor.position_std = 0.6;
        assert_ne!(cfg.scenario_toml(), base.scenario_toml());
    }

    #[test]
    fn a_trailing_speed_every_trial_fails_at_is_refused_and_a_risky_one_warned() {
        let with_speed = |v: f64| {
            let mut cfg = Config::default();
            cfg.scenario.trailing.speed = v;
            cfg
        };
        // 34 - 1 = 33 = 30 x 1.1: no draw of T's desired speed is above its speed.
        let e = with_speed(34.0).validate().unwrap_err().to_string();
        assert!(
            e.starts_with("scenario.trailing.speed = 34: every trial would fail"),
            "{e}"
        );
        assert!(e.contains("scenario.trailing.idm.v0 = 30") && e.contains("scale_max"));
        // 28: U(27, 29) against U(27, 33), P = (28 - 27) / 6.
        let cfg = with_speed(28.0);
        cfg.validate().unwrap();
        let w = cfg.warnings();
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(
            w[0].starts_with("about 16.7 % of the trials will fail"),
            "{w:?}"
        );
        // A given lead gap needs no equilibrium gap.
        let mut cfg = with_speed(34.0);
        cfg.scenario.lead.gap = Some(50.0);
        cfg.validate().unwrap();
        assert!(cfg.warnings().is_empty());
    }
}
