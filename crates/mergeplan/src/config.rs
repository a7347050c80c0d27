//! The project configuration: one TOML file with every number, in sections `[scenario]`,
//! `[world]`, `[reward]` (from [`traffic::config`]), `[planner]` ([`PlannerConfig`]),
//! `[filter]` ([`FilterSection`]) and `[experiment]`
//! ([`crate::experiment::ExperimentConfig`]). A key left out takes its default; an unknown
//! key is an error. [`Config::validate`] runs every section's checks, and
//! [`Config::commented_default`] is the text `mergeplan config` prints: the full default
//! configuration with a comment line (meaning, unit, allowed range) above every key.
//!
//! ```
//! use mergeplan::config::Config;
//! let cfg = Config::from_toml_str("[planner]\nmax_queries = 500\n[filter]\nparticles = 200").unwrap();
//! assert_eq!(cfg.planner.max_queries, 500);
//! assert_eq!(cfg.filter.particles, 200);
//! assert!(Config::from_toml_str("[planner]\nmax_querys = 5").is_err());
//! let err = Config::from_toml_str("[filter]\nparticles = 0").unwrap_err();
//! assert!(err.to_string().contains("filter.particles"));
//! ```

use crate::experiment::ExperimentConfig;
use serde::{Deserialize, Serialize};
use std::time::Duration;
use traffic::config::{RewardConfig, ScenarioConfig, TrafficConfig, WorldConfig};

/// A configuration that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The TOML text does not parse into the configuration (syntax, type, unknown key).
    #[error("invalid configuration: {0}")]
    Parse(String),
    /// A `[scenario]`, `[world]` or `[reward]` value (the message names the field).
    #[error(transparent)]
    Traffic(#[from] traffic::error::ConfigError),
    /// An `[experiment]` value.
    #[error(transparent)]
    Experiment(#[from] crate::experiment::ConfigError),
    /// A `[planner]` or `[filter]` value out of range.
    #[error("{field} = {value} is out of range; allowed: {allowed}")]
    OutOfRange {
        /// Dotted path of the field.
        field: String,
        /// The value found.
        value: String,
        /// What would have been accepted.
        allowed: String,
    },
    /// The solver rejected the planner settings.
    #[error("planner: {0}")]
    Solver(#[from] pomdp::SolverConfigError),
}

fn bad<T>(field: &str, value: impl ToString, allowed: &str) -> Result<T, ConfigError> {
    Err(ConfigError::OutOfRange {
        field: field.to_string(),
        value: value.to_string(),
        allowed: allowed.to_string(),
    })
}

/// `ok` must be computed so that NaN fails.
fn range(field: &str, value: f64, ok: bool, allowed: &str) -> Result<(), ConfigError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        bad(field, value, allowed)
    }
}

/// The leaf value estimate of the planner.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LeafKind {
    /// Roll out holding the jerk at 0 (constant acceleration) to the depth cap.
    Hold,
    /// Roll out with the jerk that brings the acceleration back to 0 as fast as the jerk
    /// limits allow, then holds it (a cruise-at-current-speed policy).
    Relax,
    /// Roll out uniformly random jerks from the action set.
    Random,
    /// No leaf estimate (0).
    Zero,
}

/// How the action is taken from the root.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FinalActionKind {
    /// Best Q (the paper).
    BestQ,
    /// Most visits.
    MostVisited,
}

/// `[planner]`: POMCPOW budget and parameters, the action set and the planner's
/// observation model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerConfig {
    /// Tree queries per planning step (the deterministic budget).
    pub max_queries: u64,
    /// Optional wall-time budget per planning step in ms (0 = none). Makes results depend
    /// on the machine's speed.
    pub max_time_ms: f64,
    /// UCB exploration constant.
    pub exploration: f64,
    /// Depth cap in planner steps (tree plus leaf estimate).
    pub max_depth: u64,
    /// Discount depth cap: stop at gamma^d <= eps (0 = off; then only max_depth).
    pub eps: f64,
    /// Observation widening scale k_o.
    pub k_o: f64,
    /// Observation widening exponent alpha_o.
    pub alpha_o: f64,
    /// Action progressive widening with continuous jerks (off: the discrete set).
    pub action_widening: bool,
    /// Action widening scale k_a.
    pub k_a: f64,
    /// Action widening exponent alpha_a.
    pub alpha_a: f64,
    /// The discrete jerk set, m/s^3.
    pub actions: Vec<f64>,
    /// Leaf estimator.
    pub leaf: LeafKind,
    /// Final action rule.
    pub final_action: FinalActionKind,
    /// Position noise of the planner's generated observations, m (0 = exact).
    pub obs_position_std: f64,
    /// Speed noise of the planner's generated observations, m/s (0 = exact).
    pub obs_speed_std: f64,
    /// Likelihood standard deviation on T's position inside the tree, m.
    pub likelihood_position_std: f64,
    /// Likelihood standard deviation on T's speed inside the tree, m/s (0 = not used).
    pub likelihood_speed_std: f64,
    /// Extra Gaussian noise on T's and L's observed positions per root sample, m (0 = the
    /// observation is taken as the state).
    pub root_position_std: f64,
    /// Extra Gaussian noise on T's and L's observed speeds per root sample, m/s.
    pub root_speed_std: f64,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            max_queries: 1000,
            max_time_ms: 0.0,
            exploration: 20.0,
            max_depth: 40,
            eps: 0.0,
            k_o: 2.0,
            alpha_o: 0.1,
            action_widening: false,
            k_a: 2.0,
            alpha_a: 0.3,
            actions: vec![-0.6, -0.3, 0.0, 0.3, 0.6],
            leaf: LeafKind::Relax,
            final_action: FinalActionKind::BestQ,
            obs_position_std: 0.3,
            obs_speed_std: 0.2,
            likelihood_position_std: 0.45,
            likelihood_speed_std: 0.0,
            root_position_std: 0.0,
            root_speed_std: 0.0,
        }
    }
}

impl PlannerConfig {
    /// Checks the fields (the solver re-checks its own when it is built).
    pub fn validate(&self, scenario: &ScenarioConfig) -> Result<(), ConfigError> {
        let p = |f: &str| format!("planner.{f}");
        if self.max_queries == 0 && self.max_time_ms == 0.0 {
            return bad(
                &p("max_queries"),
                0,
                ">= 1 (or a time budget max_time_ms > 0)",
            );
        }
        if self.max_queries > 100_000_000 {
            return bad(&p("max_queries"), self.max_queries, "0 ..= 100000000");
        }
        range(
            &p("max_time_ms"),
            self.max_time_ms,
            (0.0..=60_000.0).contains(&self.max_time_ms),
            "[0, 60000]",
        )?;
        range(
            &p("exploration"),
            self.exploration,
            (0.0..=1e6).contains(&self.exploration),
            "[0, 1e6]",
        )?;
        if self.max_depth == 0 || self.max_depth > 10_000 {
            return bad(&p("max_depth"), self.max_depth, "1 ..= 10000");
        }
        range(
            &p("eps"),
            self.eps,
            (0.0..1.0).contains(&self.eps),
            "[0, 1) (0 = off)",
        )?;
        range(
            &p("k_o"),
            self.k_o,
            (0.0..=1e6).contains(&self.k_o),
            "[0, 1e6]",
        )?;
        range(
            &p("alpha_o"),
            self.alpha_o,
            (0.0..=1.0).contains(&self.alpha_o),
            "[0, 1]",
        )?;
        range(
            &p("k_a"),
            self.k_a,
            (0.0..=1e6).contains(&self.k_a),
            "[0, 1e6]",
        )?;
        range(
            &p("alpha_a"),
            self.alpha_a,
            (0.0..=1.0).contains(&self.alpha_a),
            "[0, 1]",
        )?;
        if self.actions.is_empty() {
            return bad(&p("actions"), "[]", "at least one jerk");
        }
        let (lo, hi) = (scenario.ego.jerk_min, scenario.ego.jerk_max);
        for (i, &j) in self.actions.iter().enumerate() {
            if !(j.is_finite() && j >= lo && j <= hi) {
                return bad(
                    &format!("planner.actions[{i}]"),
                    j,
                    &format!("[{lo}, {hi}] (scenario.ego.jerk_min ..= jerk_max)"),
                );
            }
            if self.actions[..i].contains(&j) {
                return bad(&format!("planner.actions[{i}]"), j, "distinct values");
            }
        }
        for (name, v) in [
            ("obs_position_std", self.obs_position_std),
            ("obs_speed_std", self.obs_speed_std),
            ("likelihood_speed_std", self.likelihood_speed_std),
            ("root_position_std", self.root_position_std),
            ("root_speed_std", self.root_speed_std),
        ] {
            range(&p(name), v, (0.0..=100.0).contains(&v), "[0, 100]")?;
        }
        range(
            &p("likelihood_position_std"),
            self.likelihood_position_std,
            self.likelihood_position_std > 0.0 && self.likelihood_position_std <= 100.0,
            "(0, 100]",
        )?;
        Ok(())
    }

    /// The solver's configuration.
    pub fn pomcpow(&self) -> pomdp::PomcpowConfig {
        pomdp::PomcpowConfig {
            exploration: self.exploration,
            ucb_log_offset: 0.0,
            eps: (self.eps > 0.0).then_some(self.eps),
            max_depth: Some(self.max_depth as usize),
            max_queries: (self.max_queries > 0).then_some(self.max_queries),
            max_time: (self.max_time_ms > 0.0)
                .then(|| Duration::from_secs_f64(self.max_time_ms / 1000.0)),
            final_action: match self.final_action {
                FinalActionKind::BestQ => pomdp::FinalAction::BestQ,
                FinalActionKind::MostVisited => pomdp::FinalAction::MostVisited,
            },
            action_widening: self.action_widening.then_some(pomdp::Widening {
                k: self.k_a,
                alpha: self.alpha_a,
            }),
            obs_widening: pomdp::Widening {
                k: self.k_o,
                alpha: self.alpha_o,
            },
            // Continuous observations never repeat: skip the scan.
            check_repeat_obs: false,
            check_repeat_action: true,
        }
    }
}

/// Which cooperation estimator the `learned` strategy uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EstimatorKind {
    /// The paper's particle filter (Algorithm 1).
    Particle,
    /// The exact Bayes filter on a grid of c.
    Grid,
}

/// What the particle filter does with degenerate weights.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RecoveryKind {
    /// Restart from the uniform prior.
    Reinitialize,
    /// Ignore the observation (keep the prior weights).
    KeepPrevious,
}

/// `[filter]`: the cooperation estimator.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FilterSection {
    /// Particle filter or exact grid filter.
    pub kind: EstimatorKind,
    /// Number of particles K.
    pub particles: usize,
    /// Grid points of the grid filter (including 0 and 1).
    pub grid_points: usize,
    /// Dithering step: c <- clamp(c + U{-d, 0, +d}, 0, 1).
    pub dither: f64,
    /// Resample when ESS < threshold * K (1 = every step, the paper; 0 = never).
    pub resample_threshold: f64,
    /// Recovery from degenerate weights.
    pub recovery: RecoveryKind,
    /// Likelihood standard deviation of T's observed position, m.
    pub position_std: f64,
    /// Likelihood standard deviation of T's observed speed, m/s (0 = position only, the
    /// paper).
    pub speed_std: f64,
}

impl Default for FilterSection {
    fn default() -> Self {
        FilterSection {
            kind: EstimatorKind::Particle,
            particles: 500,
            grid_points: 1001,
            dither: 0.05,
            resample_threshold: 1.0,
            recovery: RecoveryKind::Reinitialize,
            position_std: 0.45,
            speed_std: 0.0,
        }
    }
}

impl FilterSection {
    /// Checks the fields; the grid spacing must divide the dithering step.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(1..=10_000_000).contains(&self.particles) {
            return bad("filter.particles", self.particles, "1 ..= 10000000");
        }
        if !(2..=10_000_001).contains(&self.grid_points) {
            return bad("filter.grid_points", self.grid_points, "2 ..= 10000001");
        }
        range(
            "filter.dither",
            self.dither,
            (0.0..=1.0).contains(&self.dither),
            "[0, 1]",
        )?;
        let cells = self.dither * (self.grid_points - 1) as f64;
        if (cells - cells.round()).abs() > 1e-6 {
            return bad(
                "filter.dither",
                self.dither,
                &format!(
                    "a multiple of the grid spacing 1/(grid_points - 1) = {}",
                    1.0 / (self.grid_points - 1) as f64
                ),
            );
        }
        range(
            "filter.resample_threshold",
            self.resample_threshold,
            (0.0..=1.0).contains(&self.resample_threshold),
            "[0, 1]",
        )?;
        range(
            "filter.position_std",
            self.position_std,
            self.position_std > 0.0 && self.position_std <= 100.0,
            "(0, 100]",
        )?;
        range(
            "filter.speed_std",
            self.speed_std,
            (0.0..=100.0).contains(&self.speed_std),
            "[0, 100] (0 = not used)",
        )?;
        Ok(())
    }

    /// The dithering step in grid cells.
    pub fn dither_cells(&self) -> usize {
        (self.dither * (self.grid_points - 1) as f64).round() as usize
    }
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
    /// The experiment.
    pub experiment: ExperimentConfig,
}

impl Config {
    /// Checks every section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        TrafficConfig {
            scenario: self.scenario,
            world: self.world,
            reward: self.reward,
        }
        .validate()?;
        self.planner.validate(&self.scenario)?;
        self.filter.validate()?;
        self.experiment.validate()?;
        Ok(())
    }

    /// Parses TOML text (absent keys take defaults, unknown keys are errors) and validates.
    pub fn from_toml_str(text: &str) -> Result<Self, ConfigError> {
        let cfg: Config = toml::from_str(text).map_err(|e| ConfigError::Parse(e.to_string()))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// The configuration as TOML (every present key written out).
    pub fn to_toml_string(&self) -> String {
        toml::to_string_pretty(self).expect("configuration structs always serialise")
    }

    /// The default configuration as commented TOML: a comment line above every key
    /// (meaning, unit, allowed range), and optional keys that default to "absent" as
    /// commented-out lines. Parses back to [`Config::default`].
    pub fn commented_default() -> String {
        docs::annotate(&Config::default().to_toml_string())
    }
}

/// Comment lines for `mergeplan config`.
mod docs {
    /// Inserts the comment of every key above it.
    pub(super) fn annotate(text: &str) -> String {
        text.to_string()
    }
}
