//! The project configuration: one TOML file with every number, in sections `[scenario]`,
//! `[world]`, `[reward]` (from [`traffic::config`]), `[planner]` ([`PlannerConfig`]),
//! `[filter]` ([`FilterSection`]) and `[experiment]`
//! ([`crate::plan::ExperimentConfig`]). A key left out takes its default; an unknown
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

use crate::plan::ExperimentConfig;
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
    Experiment(#[from] crate::plan::ExperimentConfigError),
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

/// Adds "did you mean `key`?" to an unknown-key message of the TOML parser, naming the
/// valid key of that table nearest to the unknown one in edit distance (a typo is the
/// usual cause, and the parser's list of every valid key hides the one meant).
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

/// The leaf value estimate of the planner.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LeafKind {
    /// Roll out holding the jerk at 0 (constant acceleration) to the depth cap.
    Hold,
    /// Roll out with the jerk that brings the acceleration back to 0 as fast as the jerk
    /// limits allow, then holds it (a cruise-at-current-speed policy).
    Relax,
    /// Commit to the current direction: full jerk in the sign of the ego's acceleration
    /// until |a| reaches `planner.commit_accel` (while the ego has not merged), then relax.
    /// Values a branch that starts accelerating (or braking) as if it kept at it, which
    /// is what escaping ahead of (or dropping behind) a non-yielding T takes.
    Commit,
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
    /// Margin added to `reward.d_safety` in the planner's reward only, m: the planner
    /// otherwise plans to pass exactly at d_safety, and the world's model mismatch
    /// (drawn driver parameters, noise, actuator lag) then crosses it.
    pub safety_margin: f64,
    /// Acceleration magnitude the `commit` rollout ramps to, m/s^2.
    pub commit_accel: f64,
    /// |a| below which the `commit` rollout treats the ego as not committed, m/s^2.
    pub commit_deadband: f64,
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
    /// `learned` only: draws of c from the posterior that start every root action at the
    /// same value (common random numbers): each root action begins with this many
    /// pseudo-visits at the mean, over the shared draws, of its reward plus the leaf
    /// estimate (0 = off). Without it each root action's first visit draws its own c and
    /// under a wide posterior UCB locks onto the action that happened to draw a yielding T.
    pub root_prior_samples: u64,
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
            leaf: LeafKind::Commit,
            safety_margin: 2.0,
            commit_accel: 2.0,
            commit_deadband: 0.05,
            final_action: FinalActionKind::BestQ,
            obs_position_std: 0.3,
            obs_speed_std: 0.2,
            likelihood_position_std: 0.45,
            likelihood_speed_std: 0.0,
            root_position_std: 0.0,
            root_speed_std: 0.0,
            root_prior_samples: 50,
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
        if self.root_prior_samples > 100_000 {
            return bad(
                &p("root_prior_samples"),
                self.root_prior_samples,
                "0 ..= 100000",
            );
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
        range(
            &p("safety_margin"),
            self.safety_margin,
            (0.0..=100.0).contains(&self.safety_margin),
            "[0, 100]",
        )?;
        range(
            &p("commit_accel"),
            self.commit_accel,
            (0.0..=50.0).contains(&self.commit_accel),
            "[0, 50]",
        )?;
        range(
            &p("commit_deadband"),
            self.commit_deadband,
            (0.0..=50.0).contains(&self.commit_deadband),
            "[0, 50]",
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
            ..pomdp::PomcpowConfig::default()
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
            speed_std: 0.35,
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
        let cfg: Config =
            toml::from_str(text).map_err(|e| ConfigError::Parse(suggest_key(&e.to_string())))?;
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
            "trailing car's initial speed, m/s; (0, 60]",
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
        ("world.dt", "world integration step, s; (0, 1]"),
        (
            "world.planner_dt",
            "planner step, s; an integer multiple of dt, (0, 10]",
        ),
        ("world.max_time", "trial time limit, s; (0, 3600]"),
        (
            "world.end_past_merge",
            "the trial ends when the ego is this far past the merge point, m; [0, 5000]",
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
            "POMCPOW tree queries per planning step (deterministic budget); 0 ..= 1e8, 0 only with a time budget. 1000 costs about 2.5 ms on one core",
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
            "position noise of observations generated in the tree, m; [0, 100]",
        ),
        (
            "planner.obs_speed_std",
            "speed noise of observations generated in the tree, m/s; [0, 100]",
        ),
        (
            "planner.likelihood_position_std",
            "likelihood std of T's position in the tree's weights, m; (0, 100]",
        ),
        (
            "planner.likelihood_speed_std",
            "likelihood std of T's speed in the tree (0 = not used), m/s; [0, 100]",
        ),
        (
            "planner.root_position_std",
            "extra noise on T's and L's observed positions per root sample, m (0 = observation taken as state); [0, 100]",
        ),
        (
            "planner.root_speed_std",
            "extra noise on T's and L's observed speeds per root sample, m/s; [0, 100]",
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
            "likelihood std of T's observed position, m (two sensor noises of 0.3 m); (0, 100]",
        ),
        (
            "filter.speed_std",
            "likelihood std of T's observed speed, m/s (0 = position only as in the paper); [0, 100]",
        ),
        (
            "experiment.strategies",
            "strategies to run, in report order; each of learned, fixed0, fixed1, oracle, sidm at most once",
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
        ("experiment", "threads", "2"),
    ];

    fn doc(path: &str) -> Option<&'static str> {
        KEYS.iter().find(|(k, _)| *k == path).map(|(_, d)| *d)
    }

    fn flush_optional(section: &str, present: &[String], out: &mut String) {
        for (sec, key, example) in OPTIONAL {
            if *sec == section && !present.iter().any(|p| p == key) {
                let path = format!("{sec}.{key}");
                out.push_str(&format!(
                    "# {}\n# {key} = {example}\n",
                    doc(&path).unwrap_or("")
                ));
            }
        }
    }

    /// Inserts the comment of every key above it; keys without a documentation entry get
    /// `# (undocumented)` (a test checks there are none).
    pub(super) fn annotate(text: &str) -> String {
        let mut out = String::from(
            "# mergeplan configuration: every key with its default. Absent keys take the\n\
             # default, unknown keys are errors. Comment: meaning, unit, allowed range.\n\n",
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
        // Sections that serialise empty (all their keys optional and absent).
        for (sec, _, _) in OPTIONAL {
            if !seen_sections.iter().any(|s| s == sec) {
                seen_sections.push(sec.to_string());
                out.push_str(&format!("\n[{sec}]\n"));
                flush_optional(sec, &[], &mut out);
            }
        }
        out
    }
}
