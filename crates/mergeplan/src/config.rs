//! The project configuration: one TOML file with every number, in sections `[scenario]`,
//! `[world]`, `[reward]` (from [`traffic::config`]), `[planner]` ([`PlannerConfig`]),
//! `[filter]` ([`FilterSection`]), `[experiment]` ([`crate::experiment_config::ExperimentConfig`]) and,
//! for trials in SUMO (`[world] kind = "sumo"`), `[sumo]` ([`sumo_world::SumoSection`]). A key left out takes its default; an unknown
//! key is an error. [`Config::validate`] runs every section's checks, and
//! [`Config::commented_default`] is the text `mergeplan config` prints: the full default
//! configuration with a comment line (meaning, unit, allowed range) above every key and table,
//! which is the doc comment of its field (each section is declared through
//! [`bounds::key_docs!`]), so the file and the rustdoc say the same; the optional keys are
//! commented out, at their defaults or marked as examples.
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

use crate::settings::{Setting, SettingError};
pub use merge_planner::config::{
    AgentConfig, Derivable, DerivedSettings, DriverSection, EstimatorKind, FilterSection, LeafKind,
    NoiseModel, ParamPrior, PlannerConfig, PriorShape, RecoveryKind, ThetaMove, TreeLikelihood,
    YieldModelKind,
};
use merge_planner::config::{sensor_noise, speed_innovation_std};
use merge_planner::strategy_name::StrategyName;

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
    for (path, _) in docs::KEYS.iter() {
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

bounds::key_docs! {
    /// The whole configuration file.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
    #[serde(default, deny_unknown_fields)]
    pub struct Config {
        /// Road, vehicles and initial conditions.
        pub scenario: ScenarioConfig,
        /// Time steps, termination, fidelity features, sensor, safety layer.
        pub world: WorldConfig,
        /// The paper's reward and discount.
        pub reward: RewardConfig,
        /// The planner: POMCPOW budget and parameters, the action set, its observation model.
        pub planner: PlannerConfig,
        /// The cooperation estimator of the `learned` strategy.
        pub filter: FilterSection,
        /// The trailing driver's parameters the estimator learns with c (written only when not the
        /// default, so that the paper's configuration writes the `config.toml` it wrote before
        /// the section existed).
        #[serde(skip_serializing_if = "DriverSection::is_default")]
        pub driver: DriverSection,
        /// The experiment: strategies, trials, true c values, seed.
        pub experiment: ExperimentConfig,
        /// The SUMO world (only with `world.kind = "sumo"`; absent there: its defaults).
        #[serde(skip_serializing_if = "Option::is_none")]
        pub sumo: Option<SumoSection>,
    }
}

/// Where a configuration's TOML text came from, as [`Config::load`]'s messages name it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ConfigSource {
    /// No text: the defaults.
    Defaults,
    /// Text given directly (not from a file): "configuration".
    Text,
    /// The text of a file: "configuration FILE".
    File(String),
}

impl ConfigSource {
    fn label(&self) -> Option<String> {
        match self {
            ConfigSource::Defaults => None,
            ConfigSource::Text => Some("configuration".into()),
            ConfigSource::File(p) => Some(format!("configuration {p}")),
        }
    }
}

/// What [`Config::load`] found wrong.
#[derive(Debug, thiserror::Error)]
pub enum LoadCause {
    /// The text, a setting or their combination does not make a valid configuration.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A setting cannot be applied to the text.
    #[error(transparent)]
    Setting(#[from] SettingError),
    /// The text is not TOML.
    #[error(transparent)]
    Toml(#[from] toml::de::Error),
}

/// A configuration [`Config::load`] refused: `context` names the text and the settings
/// blamed (none for a setting that cannot be applied, whose own message names it).
#[derive(Debug, thiserror::Error)]
pub struct LoadError {
    /// Which text and settings, e.g. "configuration a.toml with --set world.max_time=-1".
    pub context: Option<String>,
    /// What is wrong with them.
    #[source]
    pub cause: Box<LoadCause>,
}

impl std::fmt::Display for LoadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.context {
            Some(c) => f.write_str(c),
            None => write!(f, "{}", self.cause),
        }
    }
}

impl LoadError {
    fn new(context: Option<&str>, cause: impl Into<LoadCause>) -> Self {
        LoadError {
            context: context.map(str::to_string),
            cause: Box::new(cause.into()),
        }
    }

    /// The error and its causes on one line, as the command prints it after `error: `.
    pub fn one_line(&self) -> String {
        let mut msg = self.to_string();
        let mut cause: Option<&dyn std::error::Error> = std::error::Error::source(self);
        while let Some(c) = cause {
            let text = c.to_string();
            if !msg.ends_with(&text) {
                msg.push_str(": ");
                msg.push_str(&text);
            }
            cause = c.source();
        }
        msg
    }
}

/// Parses without validating, so that a text or a setting on its own is blamed only for
/// its own syntax, unknown keys and types.
fn parse_only(text: &str) -> Result<(), ConfigError> {
    match toml::from_str::<Config>(text) {
        Ok(_) => Ok(()),
        // The same parse again, through [`Config::from_toml_str`], for its message with the
        // key hints.
        Err(_) => Config::from_toml_str(text).map(|_| ()),
    }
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

    /// The configuration of TOML `text` (from `source`) with `sets` applied in order, in
    /// the world `world` when given, validated once at the end: the command line's
    /// `--config FILE --set key=value ... --world KIND`, and the Python package's. A problem
    /// of the text alone is blamed on the text (at its line), one of a setting alone on the
    /// setting, and a value out of range on the text with every setting. `world` is set
    /// before validation, so that a `[sumo]` setting is valid in the SUMO world, and
    /// `WorldKind::Builtin` drops the text's `[sumo]` section.
    ///
    /// ```
    /// use mergeplan::config::{Config, ConfigSource};
    /// let sets = ["filter.particles=0".parse().unwrap()];
    /// let e = Config::load("", &ConfigSource::Defaults, &sets, None).unwrap_err();
    /// assert!(e.one_line().starts_with("configuration with --set filter.particles=0: filter.particles = 0"));
    /// let sets = ["planner.max_queries=70".parse().unwrap()];
    /// let cfg = Config::load("[planner]\nmax_queries = 50\n", &ConfigSource::Text, &sets, None).unwrap();
    /// assert_eq!(cfg.planner.search.max_queries, Some(70));
    /// ```
    pub fn load(
        text: &str,
        source: &ConfigSource,
        sets: &[Setting],
        world: Option<WorldKind>,
    ) -> Result<Config, LoadError> {
        let label = source.label();
        if sets.is_empty() && world.is_none() {
            return match &label {
                None => Ok(Config::default()),
                Some(what) => {
                    Config::from_toml_str(text).map_err(|e| LoadError::new(Some(what), e))
                }
            };
        }
        if let Some(what) = &label {
            parse_only(text).map_err(|e| LoadError::new(Some(what), e))?;
        }
        for s in sets {
            parse_only(&s.alone().to_string())
                .map_err(|e| LoadError::new(Some(&format!("--set {s}")), e))?;
        }
        let mut table: toml::Table = toml::from_str(text)
            .map_err(|e| LoadError::new(Some(label.as_deref().unwrap_or_default()), e))?;
        for s in sets {
            s.apply(&mut table).map_err(|e| LoadError::new(None, e))?;
        }
        // `world.kind` as a file spells it (serde's name of the kind).
        let world_name = world
            .map(|kind| toml::Value::try_from(kind).expect("a unit enum serialises to its name"));
        if let Some(name) = &world_name {
            let world_table = table
                .entry("world")
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            if let Some(w) = world_table.as_table_mut() {
                w.insert("kind".into(), name.clone());
            }
            if world == Some(WorldKind::Builtin) {
                table.remove("sumo");
            }
        }
        let mut what: Vec<String> = sets.iter().map(|s| format!("--set {s}")).collect();
        what.extend(
            world_name
                .as_ref()
                .and_then(|name| name.as_str())
                .map(|name| format!("--world {name}")),
        );
        let what = format!(
            "{} with {}",
            label.as_deref().unwrap_or("configuration"),
            what.join(" ")
        );
        Config::from_toml_str(&table.to_string()).map_err(|e| LoadError::new(Some(&what), e))
    }

    /// Refuses a `filter.switch_rate` that the strategies to run would not read, or
    /// `learned_switching` without one: either would run a study other than the one asked
    /// for. Checked where the strategies are final (after the command line's
    /// `--strategies`), not in [`Config::validate`].
    ///
    /// ```
    /// use merge_planner::strategy_name::StrategyName;
    /// use mergeplan::config::Config;
    /// let mut cfg = Config::default();
    /// assert!(cfg.check_switch_rate(&[StrategyName::Learned]).is_ok());
    /// assert!(cfg.check_switch_rate(&[StrategyName::LearnedSwitching]).is_err());
    /// cfg.filter.switch_rate = 0.3;
    /// assert!(cfg.check_switch_rate(&[StrategyName::Learned, StrategyName::LearnedSwitching]).is_ok());
    /// let e = cfg.check_switch_rate(&[StrategyName::Learned]).unwrap_err();
    /// assert!(e.to_string().contains("filter.switch_rate"));
    /// ```
    pub fn check_switch_rate(&self, strategies: &[StrategyName]) -> Result<(), ConfigError> {
        let switching = strategies.contains(&StrategyName::LearnedSwitching);
        if switching == (self.filter.switch_rate > 0.0) {
            return Ok(());
        }
        Err(RangeError::new(
            "filter.switch_rate",
            self.filter.switch_rate,
            if switching {
                "(0, 100] with the strategy learned_switching (1/s: the hazard of a switch)"
            } else {
                "0 unless the strategies include learned_switching, the only one that reads \
                 it (learned is the paper's estimator, whose c never changes)"
            },
        )
        .into())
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

    /// Where the estimator's or the planner's model disagrees with the world: one line each
    /// (empty for the defaults); settings that would make some trials fail are refused by
    /// [`Config::validate`] instead. `mergeplan` prints them on stderr and the report repeats them.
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
        let mut out = Vec::new();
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

    /// Parses TOML text (absent keys take defaults, or follow the keys they depend on:
    /// [`traffic::config::complete_dependent_settings`]; unknown keys are errors) and validates.
    /// With `world.kind = "sumo"` an absent `[sumo]` becomes its defaults, so that the
    /// configuration written out records them.
    pub fn from_toml_str(text: &str) -> Result<Self, ConfigError> {
        let parse = |e: toml::de::Error| ConfigError::Parse(suggest_key(&e.to_string()));
        let mut table: toml::Table = toml::from_str(text).map_err(parse)?;
        // Parsed from the text when nothing was completed, so that errors keep its lines.
        let completed = complete_driver_priors(&mut table);
        let followed = traffic::config::complete_dependent_settings(&mut table);
        let mut cfg: Config = if completed || followed {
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
    /// (meaning, unit, allowed range: its field's doc comment) and table, and the optional
    /// keys (not written when absent) as commented-out lines: at the default in force,
    /// marked `# default`, or, where no value stands for absence, at an example value,
    /// marked `# example; absent: ...`. Parses back to [`Config::default`], and so does it
    /// with the `# default` lines uncommented.
    pub fn commented_default() -> String {
        let mut text = docs::annotate(&Config::default().to_toml_string());
        text.push_str(&docs::sumo_block());
        text
    }
}

/// Comment lines for `mergeplan config`: each key's is the doc comment of its field.
mod docs {
    use bounds::{KeyDocs, join};
    use std::sync::LazyLock;
    use sumo_world::{DriverType, SumoSection};
    use traffic::config::{
        ActuatorLag, CooperationSwitch, DriverVariation, EgoConfig, JitterConfig, LeadConfig,
        RewardConfig, SafetyConfig, ScenarioConfig, SensorConfig, TrailingConfig, TrailingNoise,
        VehicleSize, WorldConfig,
    };
    use traffic::{idm::IdmParams, road::RoadConfig, sidm::NoiseParams};

    use super::{
        Config, DriverSection, ExperimentConfig, FilterSection, ParamPrior, PlannerConfig,
    };

    /// Every table, with the struct whose fields are its keys, in the order of the file. A
    /// table without its row here has its keys undocumented, which a test catches.
    const TABLES: &[(&str, &[(&str, &str)])] = &[
        ("", Config::KEY_DOCS),
        ("scenario", ScenarioConfig::KEY_DOCS),
        ("scenario.road", RoadConfig::KEY_DOCS),
        ("scenario.vehicle", VehicleSize::KEY_DOCS),
        ("scenario.ego", EgoConfig::KEY_DOCS),
        ("scenario.ego.idm", IdmParams::KEY_DOCS),
        ("scenario.ego.sidm", NoiseParams::KEY_DOCS),
        ("scenario.trailing", TrailingConfig::KEY_DOCS),
        ("scenario.trailing.idm", IdmParams::KEY_DOCS),
        ("scenario.lead", LeadConfig::KEY_DOCS),
        ("scenario.jitter", JitterConfig::KEY_DOCS),
        ("world", WorldConfig::KEY_DOCS),
        ("world.driver_variation", DriverVariation::KEY_DOCS),
        ("world.trailing_noise", TrailingNoise::KEY_DOCS),
        ("world.actuator_lag", ActuatorLag::KEY_DOCS),
        ("world.sensor", SensorConfig::KEY_DOCS),
        ("world.safety", SafetyConfig::KEY_DOCS),
        ("world.cooperation_switch", CooperationSwitch::KEY_DOCS),
        ("reward", RewardConfig::KEY_DOCS),
        ("planner", PlannerConfig::KEY_DOCS),
        ("filter", FilterSection::KEY_DOCS),
        ("driver", DriverSection::KEY_DOCS),
        ("experiment", ExperimentConfig::KEY_DOCS),
        ("sumo", SumoSection::KEY_DOCS),
        ("sumo.drivers", DriverType::KEY_DOCS),
    ];

    /// The fields of [`TABLES`] with their dotted paths: those that hold a table of their own
    /// (`scenario.ego.idm`, whose doc is the table's) when `tables`, else the keys.
    fn fields(tables: bool) -> Vec<(String, &'static str)> {
        let mut out = Vec::new();
        for (table, docs) in TABLES {
            for (key, doc) in *docs {
                let path = join(table, key);
                if TABLES.iter().any(|(t, _)| *t == path) == tables {
                    out.push((path, *doc));
                }
            }
        }
        out
    }

    /// `(dotted key, comment)` of every key, in the order of [`TABLES`], then the keys of the
    /// driver priors.
    pub(super) static KEYS: LazyLock<Vec<(String, &'static str)>> = LazyLock::new(|| {
        let mut keys = fields(false);
        // A prior is a key of `[driver]` (`v0 = { min = 20.0, ... }`) and a table of its own.
        for (name, _) in DriverSection::default().priors() {
            for (key, doc) in ParamPrior::KEY_DOCS {
                keys.push((format!("driver.{name}.{key}"), *doc));
            }
        }
        keys
    });

    /// `(dotted table, comment)` of every table.
    static TABLE_DOCS: LazyLock<Vec<(String, &'static str)>> = LazyLock::new(|| fields(true));

    /// What an optional key's absence means, and so what `mergeplan config` prints for it
    /// (commented out, since the key is not written).
    pub(super) enum Absent {
        /// A value, the one in force: printed as taken from [`Config::default`] and marked
        /// `# default`, so that the file cannot claim a default the code does not have.
        Default(fn(&Config) -> String),
        /// No value stands for absence (it derives the value from other settings, or turns
        /// the feature off): `value` is printed as an example, marked so, with `absent`,
        /// what absence means.
        Example {
            value: &'static str,
            absent: &'static str,
        },
    }

    /// `x` as an inline TOML value, for [`Absent::Default`]; a struct's keys in the order of
    /// its fields (`{ min = .., max = .., shape = .. }`), as a file writes them.
    fn value(x: impl serde::Serialize) -> String {
        let mut out = String::new();
        x.serialize(toml::ser::ValueSerializer::new(&mut out))
            .expect("configuration values always serialise");
        out
    }

    /// An [`Absent::Example`].
    const fn example(value: &'static str, absent: &'static str) -> Absent {
        Absent::Example { value, absent }
    }

    /// Keys that are not written when absent (or at their default): `(section, key, what
    /// absence means)`.
    pub(super) const OPTIONAL: &[(&str, &str, Absent)] = &[
        (
            "scenario.lead",
            "speed",
            example("25.0", "derived from T's initial speed"),
        ),
        (
            "scenario.lead",
            "gap",
            example("55.0", "derived from T's speed and IDM parameters"),
        ),
        ("world", "kind", Absent::Default(|c| value(c.world.kind))),
        (
            "planner",
            "ucb_log_offset",
            Absent::Default(|c| value(c.planner.search.ucb_log_offset)),
        ),
        (
            "planner",
            "tree_likelihood",
            Absent::Default(|c| value(c.planner.tree_likelihood)),
        ),
        (
            "filter",
            "noise_model",
            Absent::Default(|c| value(c.filter.noise_model)),
        ),
        (
            "filter",
            "student_nu",
            Absent::Default(|c| value(c.filter.student_nu)),
        ),
        (
            "filter",
            "outlier_weight",
            Absent::Default(|c| value(c.filter.outlier_weight)),
        ),
        (
            "filter",
            "outlier_scale",
            Absent::Default(|c| value(c.filter.outlier_scale)),
        ),
        (
            "filter",
            "grid_theta_points",
            Absent::Default(|c| value(c.filter.grid_theta_points)),
        ),
        (
            "filter",
            "switch_rate",
            Absent::Default(|c| value(c.filter.switch_rate)),
        ),
        // `[world.cooperation_switch]` is written only when not the default.
        (
            "world.cooperation_switch",
            "enabled",
            Absent::Default(|c| value(c.world.cooperation_switch.enabled)),
        ),
        (
            "world.cooperation_switch",
            "mode",
            Absent::Default(|c| value(c.world.cooperation_switch.mode)),
        ),
        (
            "world.cooperation_switch",
            "to",
            example("0.0", "1 - c, the other regime"),
        ),
        (
            "world.cooperation_switch",
            "ttm_min",
            Absent::Default(|c| value(c.world.cooperation_switch.ttm_min)),
        ),
        (
            "world.cooperation_switch",
            "ttm_max",
            Absent::Default(|c| value(c.world.cooperation_switch.ttm_max)),
        ),
        (
            "world.cooperation_switch",
            "rate",
            Absent::Default(|c| value(c.world.cooperation_switch.rate)),
        ),
        (
            "world.cooperation_switch",
            "behaviour_threshold",
            Absent::Default(|c| value(c.world.cooperation_switch.behaviour_threshold)),
        ),
        // `[driver]` is written only when not the default: all its keys are here, at the
        // values in force (its priors are used only with learn = true, and are the same
        // then: `mergeplan config --set driver.learn=true` writes them).
        (
            "driver",
            "learn",
            Absent::Default(|c| value(c.driver.learn)),
        ),
        (
            "driver",
            "yield_model",
            Absent::Default(|c| value(c.driver.yield_model)),
        ),
        (
            "driver",
            "theta_move",
            Absent::Default(|c| value(c.driver.theta_move)),
        ),
        (
            "driver",
            "liu_west_delta",
            Absent::Default(|c| value(c.driver.liu_west_delta)),
        ),
        (
            "driver",
            "dither_fraction",
            Absent::Default(|c| value(c.driver.dither_fraction)),
        ),
        (
            "driver",
            "steady_start_std",
            Absent::Default(|c| value(c.driver.steady_start_std)),
        ),
        ("driver", "v0", Absent::Default(|c| value(c.driver.v0))),
        (
            "driver",
            "time_headway",
            Absent::Default(|c| value(c.driver.time_headway)),
        ),
        (
            "driver",
            "a_max",
            Absent::Default(|c| value(c.driver.a_max)),
        ),
        (
            "driver",
            "b_comf",
            Absent::Default(|c| value(c.driver.b_comf)),
        ),
        (
            "driver",
            "onset_time",
            Absent::Default(|c| value(c.driver.onset_time)),
        ),
        (
            "driver",
            "strength",
            Absent::Default(|c| value(c.driver.strength)),
        ),
        (
            "world.driver_variation",
            "v0_scale",
            example("[0.9, 1.4]", "derived from scale_min, scale_max"),
        ),
        (
            "world.driver_variation",
            "time_headway_scale",
            example("[0.6, 1.4]", "derived from scale_min, scale_max"),
        ),
        (
            "world.driver_variation",
            "a_max_scale",
            example("[0.6, 1.4]", "derived from scale_min, scale_max"),
        ),
        (
            "world.driver_variation",
            "b_comf_scale",
            example("[0.6, 1.4]", "derived from scale_min, scale_max"),
        ),
        ("experiment", "threads", example("2", "one per core")),
        (
            "sumo",
            "binary",
            example("\"/opt/sumo/bin/sumo\"", "found from $SUMO_HOME or PATH"),
        ),
        (
            "sumo",
            "netconvert",
            example("\"/opt/sumo/bin/netconvert\"", "found like sumo"),
        ),
        (
            "sumo",
            "step_length",
            example("0.05", "derived from world.dt"),
        ),
        (
            "sumo",
            "work_dir",
            example(
                "\"/tmp/mergeplan-sumo\"",
                "the system's temporary directory",
            ),
        ),
        (
            "sumo.drivers",
            "attrs",
            example("{ delta = 4.0, emergencyDecel = 9.0 }", "none"),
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
        // The blank line that ends the header stays, to set the section off the lines above.
        let body = &annotated[HEADER.len() - 1..];
        for line in body.lines() {
            if line.is_empty() {
                out.push_str("#\n");
            } else {
                out.push_str(&format!("# {line}\n"));
            }
        }
        out
    }

    /// The comment of key `path`; none for a key without a doc comment.
    pub(super) fn doc(path: &str) -> Option<&'static str> {
        find(&KEYS, path)
    }

    /// The comment of table `path` (`scenario.ego.idm`), if it has one.
    fn table_doc(path: &str) -> Option<&'static str> {
        find(&TABLE_DOCS, path)
    }

    fn find(docs: &[(String, &'static str)], path: &str) -> Option<&'static str> {
        docs.iter()
            .find(|(k, _)| k == path)
            .map(|(_, d)| *d)
            .filter(|d| !d.is_empty())
    }

    /// Appends the section's absent optional keys, commented out, to its last key (before
    /// the blank line that separates it from the next section).
    fn flush_optional(section: &str, present: &[String], out: &mut String) {
        let body = out.trim_end_matches('\n').len() + 1;
        let gap = out.split_off(body.min(out.len()));
        let defaults = Config::default();
        for (sec, key, absent) in OPTIONAL {
            if *sec == section && !present.iter().any(|p| p == key) {
                let path = format!("{sec}.{key}");
                // The marker is a TOML comment, so that the line uncommented still parses.
                let shown = match absent {
                    Absent::Default(of) => format!("{}  # default", of(&defaults)),
                    Absent::Example { value, absent } => {
                        format!("{value}  # example; absent: {absent}")
                    }
                };
                out.push_str(&format!(
                    "# {}\n# {key} = {shown}\n",
                    doc(&path).unwrap_or("(undocumented)")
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

    /// The first lines of [`annotate`]'s text.
    const HEADER: &str = "# mergeplan configuration: every key, with a comment above it (meaning, unit,\n\
         # allowed range). Absent keys take their defaults, unknown keys are errors. A key\n\
         # written out is at its default. An optional key is commented out: at its default,\n\
         # marked \"# default\", or, where absence derives its value from other settings or\n\
         # leaves a feature off, at an example value, marked \"# example; absent: ...\".\n\
         # \"auto\" marks a setting derived from the world's (its comment gives the\n\
         # formula); a number overrides it.\n\n";

    /// [`annotate`], adding the sections of absent optional keys for which `add` is true.
    fn annotate_sections(text: &str, add: impl Fn(&str) -> bool) -> String {
        let mut out = String::from(HEADER);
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
                if let Some(d) = table_doc(&section) {
                    out.push_str(&format!("# {d}\n"));
                }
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
                out.push('\n');
                if let Some(d) = table_doc(sec) {
                    out.push_str(&format!("# {d}\n"));
                }
                out.push_str(&format!("[{sec}]\n"));
                flush_optional(sec, &[], &mut out);
            }
        }
        out
    }
}

#[cfg(test)]
mod load_tests {
    use super::*;
    use crate::settings::Setting;

    fn set(s: &str) -> Setting {
        s.parse().unwrap()
    }

    #[test]
    fn no_text_and_no_settings_is_the_default() {
        assert_eq!(
            Config::load("", &ConfigSource::Defaults, &[], None).unwrap(),
            Config::default()
        );
    }

    #[test]
    fn settings_apply_in_order_over_the_text() {
        let cfg = Config::load(
            "[planner]\nmax_queries = 50\n",
            &ConfigSource::Text,
            &[set("planner.max_queries=70"), set("filter.particles=300")],
            None,
        )
        .unwrap();
        assert_eq!(cfg.planner.search.max_queries, Some(70));
        assert_eq!(cfg.filter.particles, 300);
    }

    #[test]
    fn a_misspelt_key_names_the_setting_and_the_key_meant() {
        let err = Config::load(
            "",
            &ConfigSource::Defaults,
            &[set("planner.max_querys=5")],
            None,
        )
        .unwrap_err();
        assert!(
            err.one_line().starts_with("--set planner.max_querys=5: "),
            "{}",
            err.one_line()
        );
        assert!(
            err.one_line().contains("did you mean `max_queries`?"),
            "{}",
            err.one_line()
        );
    }

    #[test]
    fn a_value_out_of_range_names_the_field_and_the_text() {
        let err =
            Config::load("[filter]\nparticles = 0\n", &ConfigSource::Text, &[], None).unwrap_err();
        assert!(
            err.one_line()
                .starts_with("configuration: filter.particles = 0 is out of range"),
            "{}",
            err.one_line()
        );
        let err = Config::load(
            "",
            &ConfigSource::File("a.toml".into()),
            &[set("world.max_time=-1")],
            None,
        )
        .unwrap_err();
        assert!(
            err.one_line()
                .starts_with("configuration a.toml with --set world.max_time=-1: world.max_time"),
            "{}",
            err.one_line()
        );
    }

    #[test]
    fn a_setting_below_a_value_is_refused_on_its_own() {
        let err = Config::load(
            "",
            &ConfigSource::Defaults,
            &[set("planner.max_queries=5"), set("planner.max_queries.x=1")],
            None,
        )
        .unwrap_err();
        assert!(
            err.one_line()
                .starts_with("--set planner.max_queries.x=1: invalid configuration"),
            "{}",
            err.one_line()
        );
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
    fn a_trailing_speed_some_trial_would_fail_at_is_refused_with_the_values_to_set() {
        let with_speed = |v: f64| {
            let mut cfg = Config::default();
            cfg.scenario.trailing.speed = v;
            cfg
        };
        // 28: U(27, 29) against U(27, 33), P = (28 - 27) / 6; v0 >= 29 / 0.9 = 32.2..,
        // speed <= 30 x 0.9 - 1 = 26.
        let e = with_speed(28.0).validate().unwrap_err().to_string();
        assert!(
            e.starts_with("scenario.trailing.speed = 28: T could start at 29.0"),
            "{e}"
        );
        assert!(e.contains("16.7 % of the trials would fail"), "{e}");
        assert!(
            e.contains("scenario.trailing.idm.v0 to at least 32.3"),
            "{e}"
        );
        assert!(e.contains("scenario.trailing.speed to at most 26.0"), "{e}");
        // Each advised value passes.
        let mut cfg = with_speed(28.0);
        cfg.scenario.trailing.idm.v0 = 32.3;
        cfg.validate().unwrap();
        with_speed(26.0).validate().unwrap();
        // A given lead gap needs no equilibrium gap.
        let mut cfg = with_speed(34.0);
        cfg.scenario.lead.gap = Some(50.0);
        cfg.validate().unwrap();
    }

    #[test]
    fn a_trailing_speed_given_alone_brings_its_desired_speed_along() {
        for v in [20, 24, 28, 30, 34] {
            for text in [
                format!("[scenario.trailing]\nspeed = {v}"),
                format!("[scenario.trailing]\nspeed = {v}.0\n[scenario.trailing.idm]\ns0 = 2.5"),
            ] {
                let cfg = Config::from_toml_str(&text).unwrap();
                assert_eq!(cfg.scenario.trailing.idm.v0, 1.2 * v as f64, "{text}");
                // What the run writes reads back as itself.
                assert_eq!(Config::from_toml_str(&cfg.to_toml_string()).unwrap(), cfg);
            }
        }
        // A desired speed given with it is kept, and refused when too low.
        let e = Config::from_toml_str("[scenario.trailing]\nspeed = 28\nidm.v0 = 30")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("scenario.trailing.idm.v0 to at least 32.3"),
            "{e}"
        );
        // The defaults are the paper's: 25 and 30.
        let cfg = Config::from_toml_str("[scenario.trailing]\nspeed = 25").unwrap();
        assert_eq!(cfg, Config::default());
    }

    /// The dotted paths of the keys in `table` (each table of an array of tables alike).
    fn key_paths(prefix: &str, table: &toml::Table, out: &mut Vec<String>) {
        for (k, v) in table {
            let path = bounds::join(prefix, k);
            match v {
                toml::Value::Table(t) => key_paths(&path, t, out),
                toml::Value::Array(a) if a.iter().all(toml::Value::is_table) && !a.is_empty() => {
                    for t in a.iter().filter_map(toml::Value::as_table) {
                        key_paths(&path, t, out);
                    }
                }
                _ => out.push(path),
            }
        }
    }

    /// Every field of every section has a doc comment, which is its key's comment, and
    /// every key a configuration writes is one of them: the defaults, `[driver]` and
    /// `[sumo]` written out, the optional keys.
    #[test]
    fn every_key_is_documented_by_its_field() {
        for (path, doc) in docs::KEYS.iter() {
            assert!(!doc.is_empty(), "`{path}` has no doc comment");
            // Read in a TOML file, where rustdoc's links would show as markup.
            assert!(!doc.contains("[`"), "`{path}`: a link in {doc:?}");
        }
        let mut cfg = Config::default();
        cfg.driver.learn = true;
        cfg.set_world(WorldKind::Sumo);
        let table: toml::Table = toml::from_str(&cfg.to_toml_string()).unwrap();
        let mut paths = Vec::new();
        key_paths("", &table, &mut paths);
        assert!(paths.iter().any(|p| p == "driver.v0.min"), "{paths:?}");
        assert!(paths.iter().any(|p| p == "sumo.drivers.model"), "{paths:?}");
        for (sec, key, _) in docs::OPTIONAL {
            paths.push(format!("{sec}.{key}"));
        }
        for path in paths {
            assert!(docs::doc(&path).is_some(), "`{path}` is not documented");
        }
        // Every table header has its comment too.
        let text = Config::commented_default();
        let lines: Vec<&str> = text.lines().collect();
        for (i, l) in lines.iter().enumerate() {
            let header = l.trim_start_matches("# ");
            if header.starts_with('[') && header.ends_with(']') {
                assert!(lines[i - 1].starts_with('#'), "no comment above `{l}`");
                assert_ne!(lines[i - 1].trim_start_matches('#').trim(), "", "`{l}`");
            }
        }
    }

    /// `mergeplan config` prints every documented key, set or commented out: a key added
    /// with `skip_serializing_if` but without its [`docs::OPTIONAL`] row would be missing.
    #[test]
    fn the_commented_default_names_every_key() {
        let text = Config::commented_default();
        let mut section = String::new();
        let mut printed = std::collections::HashSet::new();
        for line in text.lines() {
            let l = line.trim_start_matches("# ").trim();
            if l.starts_with('[') && l.ends_with(']') && !l.contains('=') {
                section = l.trim_matches(|c| c == '[' || c == ']').to_string();
            } else if let Some((key, _)) = l.split_once(" = ")
                && !key.contains(' ')
            {
                printed.insert(format!("{section}.{key}"));
            }
        }
        for (path, _) in docs::KEYS.iter() {
            // Keys of a driver prior are printed inline (`v0 = { min = ... }`), and `[sumo]`
            // only for a configuration of the SUMO world.
            let (table, _) = path.rsplit_once('.').unwrap_or(("", path));
            if table.starts_with("driver.") || table.starts_with("sumo") {
                continue;
            }
            assert!(
                printed.contains(path),
                "`{path}` is not in `mergeplan config`"
            );
        }
    }

    /// `mergeplan config` says what the rustdoc says: a key's comment is its field's doc
    /// comment, joined into one line.
    #[test]
    fn a_keys_comment_is_its_fields_rustdoc() {
        use bounds::KeyDocs;
        let text = Config::commented_default();
        let lines: Vec<&str> = text.lines().collect();
        let comment_above = |key: &str| {
            let i = lines
                .iter()
                .position(|l| l.starts_with(&format!("{key} = ")))
                .unwrap_or_else(|| panic!("no `{key}` in {text}"));
            lines[i - 1].strip_prefix("# ").unwrap()
        };
        let doc = |docs: &[(&'static str, &'static str)], key: &str| {
            docs.iter().find(|(k, _)| *k == key).unwrap().1
        };
        let merge_length = doc(traffic::road::RoadConfig::KEY_DOCS, "merge_length");
        assert_eq!(
            merge_length,
            "Arc length L of the merge lane, m; (0, 5000]."
        );
        assert_eq!(comment_above("merge_length"), merge_length);
        // `[planner]`'s own declaration: one of its fields, one of the search's keys.
        for key in ["k_o", "max_queries"] {
            assert_eq!(comment_above(key), doc(PlannerConfig::KEY_DOCS, key));
        }
        // A doc comment of several lines, in a table of an array of tables.
        let attrs = doc(sumo_world::DriverType::KEY_DOCS, "attrs");
        assert!(attrs.starts_with("Further numeric vType attributes, written as given (e.g."));
        assert!(
            text.contains(&format!("# # {attrs}\n# # attrs = ")),
            "{text}"
        );
    }
}
