//! The agent's own configuration: the sections `[planner]` ([`PlannerConfig`]), `[filter]`
//! ([`FilterSection`]) and `[driver]` ([`DriverSection`]) with their checks, and
//! [`AgentConfig`], what an agent is built from: those sections with the scenario, the reward
//! and the few world settings the agent models (its step, the world's safety layer), and the
//! likelihood widths derived from the world's sensor once, when the two are composed
//! ([`AgentConfig::new`]). Reading and writing a whole configuration file is the study's
//! business; this module knows only the sections' own keys.
//!
//! ```
//! use merge_planner::config::AgentConfig;
//! use traffic::config::TrafficConfig;
//! let mut traffic = TrafficConfig::default();
//! traffic.world.sensor.position_std = 0.6; // twice the default sensor noise
//! let agent = AgentConfig::new(&traffic, Default::default(), Default::default(), Default::default());
//! assert_eq!(agent.widths.filter_position_std, 0.9);
//! agent.validate().unwrap();
//! ```

use bounds::{Interval, KeyDocs, RangeError, check_in, check_int};
use pomdp::{FinalAction, SearchConfig};
use serde::de::{self, DeserializeSeed, Deserializer, MapAccess, Visitor};
use serde::ser::{SerializeStruct, Serializer};
use serde::{Deserialize, Serialize};
use std::sync::LazyLock;
use traffic::config::{RewardConfig, SafetyConfig, ScenarioConfig, TrafficConfig, WorldConfig};

/// An agent configuration that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// A `[scenario]` value the agent's model refuses (the message names the field).
    #[error(transparent)]
    Traffic(#[from] traffic::error::TrafficConfigError),
    /// A `[planner]`, `[filter]` or `[driver]` value out of range (the message names the
    /// field, the value and the allowed range).
    #[error(transparent)]
    OutOfRange(#[from] RangeError),
    /// The solver rejected the planner settings.
    #[error("planner: {0}")]
    Solver(#[from] pomdp::SolverConfigError),
}

/// A setting derived from others unless it is given: `"auto"` (or the key left out) takes
/// the value [`derived_widths`] computes from the world's settings, a number overrides it.
///
/// ```
/// use merge_planner::config::{AgentConfig, Derivable};
/// assert_eq!(Derivable::Auto.or(0.35), 0.35);
/// assert_eq!(Derivable::Value(0.6).or(0.35), 0.6);
/// let mut agent = AgentConfig::default();
/// assert_eq!(agent.widths.filter_speed_std, 0.35);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Derivable {
    /// Derived from the world's settings.
    Auto,
    /// Given explicitly.
    Value(f64),
}

impl Derivable {
    /// The given value, or `derived`.
    pub fn or(self, derived: f64) -> f64 {
        match self {
            Derivable::Auto => derived,
            Derivable::Value(v) => v,
        }
    }
}

impl Serialize for Derivable {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Derivable::Auto => s.serialize_str("auto"),
            Derivable::Value(v) => s.serialize_f64(*v),
        }
    }
}

impl<'de> Deserialize<'de> for Derivable {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Derivable;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or \"auto\"")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Derivable, E> {
                Ok(Derivable::Value(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Derivable, E> {
                Ok(Derivable::Value(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Derivable, E> {
                Ok(Derivable::Value(v as f64))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Derivable, E> {
                if v == "auto" {
                    Ok(Derivable::Auto)
                } else {
                    Err(E::invalid_value(de::Unexpected::Str(v), &self))
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// The effective values of the derivable settings ([`derived_widths`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DerivedSettings {
    /// `filter.position_std`, m.
    pub filter_position_std: f64,
    /// `filter.speed_std`, m/s.
    pub filter_speed_std: f64,
    /// `planner.obs_position_std`, m.
    pub obs_position_std: f64,
    /// `planner.obs_speed_std`, m/s.
    pub obs_speed_std: f64,
    /// `planner.likelihood_position_std`, m.
    pub likelihood_position_std: f64,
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

/// Declares `[planner]`: the struct and, from its fields after `search` and `tree_likelihood`
/// (the planner's own keys, in the order they are written), their reading and writing and the
/// key list of the unknown-key check; and the documentation of every key, the search's
/// included, for [`KeyDocs`] and the struct's rustdoc. One declaration, so that none of them
/// can drift from the fields.
macro_rules! planner_config {
    (
        $(#[$attr:meta])*
        pub struct PlannerConfig {
            $(#[$search_attr:meta])*
            pub search: SearchConfig,
            $(#[$($tree_attr:tt)*])*
            pub tree_likelihood: TreeLikelihood,
            $(
                $(#[$($own_attr:tt)*])*
                pub $key:ident: $ty:ty,
            )+
        }

        search_keys {
            $(
                $(#[doc = $search_doc:literal])+
                $search_key:ident,
            )+
        }
    ) => {
        $(#[$attr])*
        ///
        /// The search's keys, with the limits [`PlannerConfig::validate`] holds them to:
        ///
        $(#[doc = concat!("- `", stringify!($search_key), "`:", $($search_doc),+)])+
        pub struct PlannerConfig {
            $(#[$search_attr])*
            pub search: SearchConfig,
            $(#[$($tree_attr)*])*
            pub tree_likelihood: TreeLikelihood,
            $(
                $(#[$($own_attr)*])*
                pub $key: $ty,
            )+
        }

        impl PlannerConfig {
            /// The keys of the fields outside `search`, in the order they are written
            /// (`tree_likelihood` aside: it is written only when set).
            const OWN_KEYS: &'static [&'static str] = &[$(stringify!($key)),+];

            /// Reads `key`'s value into its field; false if `key` is not one of `OWN_KEYS`.
            fn deserialize_own<'de, A: MapAccess<'de>>(
                &mut self,
                key: &str,
                map: &mut A,
            ) -> Result<bool, A::Error> {
                match key {
                    $(stringify!($key) => self.$key = map.next_value()?,)+
                    _ => return Ok(false),
                }
                Ok(true)
            }

            fn serialize_own<S: SerializeStruct>(&self, s: &mut S) -> Result<(), S::Error> {
                $(s.serialize_field(stringify!($key), &self.$key)?;)+
                Ok(())
            }
        }

        impl KeyDocs for PlannerConfig {
            const KEY_DOCS: &'static [(&'static str, &'static str)] = &[
                $((stringify!($search_key), concat!($($search_doc),+).trim_ascii()),)+
                $((stringify!($key), bounds::field_doc!($([$($own_attr)*])*)),)+
                ("tree_likelihood", bounds::field_doc!($([$($tree_attr)*])*)),
            ];
        }
    };
}

planner_config! {
    /// `[planner]`: POMCPOW budget and parameters, the action set and the planner's
    /// observation model.
    ///
    /// The search settings are the solver's own [`SearchConfig`] (field `search`), whose keys
    /// (listed below) sit in the same table as the others, as they always have. The table is
    /// read and written by hand (see the `Deserialize` impl) because serde's `flatten` cannot
    /// share a table with `deny_unknown_fields`.
    #[derive(Clone, Debug, PartialEq)]
    pub struct PlannerConfig {
        /// Budget, UCB constants, depth cap and final-action rule of the search (its keys are
        /// listed above).
        pub search: SearchConfig,
        /// The likelihood weighting the tree's belief: "planner" (likelihood_position_std /
        /// likelihood_speed_std, Gaussian; absent = this) or "filter" (the `[filter]` likelihood,
        /// as the estimator: its standard deviations and noise model).
        pub tree_likelihood: TreeLikelihood,
        /// Observation widening scale k_o; [0, 1e6].
        pub k_o: f64,
        /// Observation widening exponent alpha_o; [0, 1].
        pub alpha_o: f64,
        /// Continuous jerks with action progressive widening instead of the discrete set;
        /// true/false.
        pub action_widening: bool,
        /// Action widening scale k_a; [0, 1e6].
        pub k_a: f64,
        /// Action widening exponent alpha_a; [0, 1].
        pub alpha_a: f64,
        /// The discrete jerk set, m/s^3; distinct values in [jerk_min, jerk_max] (scenario.ego).
        pub actions: Vec<f64>,
        /// Leaf estimate, a rollout to the depth cap: "commit" (ramp the acceleration in its sign
        /// to commit_accel until merged, then relax), "relax" (steer a to 0), "hold" (jerk 0),
        /// "random", "zero".
        pub leaf: LeafKind,
        /// Margin added to reward.d_safety in the planner's reward only, m; [0, 100]: the planner
        /// otherwise plans to pass exactly at d_safety, and the world's model mismatch (drawn
        /// driver parameters, noise, actuator lag) then crosses it.
        pub safety_margin: f64,
        /// Acceleration magnitude the commit rollout ramps to, m/s^2; [0, 50].
        pub commit_accel: f64,
        /// |a| below which the commit rollout takes the ego as not committed and relaxes instead,
        /// m/s^2; [0, 50].
        pub commit_deadband: f64,
        /// Position noise of the observations generated in the tree, m (0 = exact); [0, 100].
        /// "auto" (or absent) = world.sensor.position_std (0 with the sensor off). No effect on
        /// fixed0, fixed1, oracle (identical root samples, deterministic model: the weights only
        /// choose among copies of one state) except that 0 draws nothing and so shifts the tree's
        /// random stream; sidm has no planner.
        pub obs_position_std: Derivable,
        /// Speed noise of the observations generated in the tree, m/s (0 = exact); [0, 100]. "auto"
        /// (or absent) = world.sensor.speed_std (0 with the sensor off). No effect on fixed0,
        /// fixed1, oracle, as obs_position_std.
        pub obs_speed_std: Derivable,
        /// Likelihood standard deviation of T's position in the tree's weights, m; (0, 100]. "auto"
        /// (or absent) = filter.position_std as in effect. No effect on fixed0, fixed1, oracle
        /// (weights among copies of one state; a width so narrow that every weight underflows only
        /// shifts the random stream).
        pub likelihood_position_std: Derivable,
        /// Likelihood standard deviation of T's speed in the tree, m/s (0 = not used); [0, 100];
        /// not derived (the tree weighs position only, as the paper). No effect on fixed0, fixed1,
        /// oracle.
        pub likelihood_speed_std: f64,
        /// Extra Gaussian noise on T's and L's observed positions per root sample, m (0 = the
        /// observation is taken as the state); [0, 100]. Changes every planning strategy (with it
        /// the root samples of fixed0, fixed1, oracle differ).
        pub root_position_std: f64,
        /// Extra Gaussian noise on T's and L's observed speeds per root sample, m/s; [0, 100].
        pub root_speed_std: f64,
        /// `learned` only: draws of c from the posterior shared by all root actions (common random
        /// numbers): each root action starts with this many pseudo-visits at the mean, over the
        /// shared draws, of its reward plus the leaf estimate (0 = off); 0 ..= 100000. Without it
        /// each root action's first visit draws its own c, and under a wide posterior UCB locks
        /// onto the action that happened to draw a yielding T.
        pub root_prior_samples: u64,
        /// The planner's episode ends once the ego is in T's lane this far past the merge point, m;
        /// [0, 5000]; from then on the ego follows its leader by its IDM (scenario.ego.idm). The
        /// planner's horizon alone: the trial runs on as `[world]` says.
        pub end_past_merge: f64,
        /// On a road with an acceleration lane, the planner's model of the lane change: the ego
        /// takes a gap in T's lane when neither the car that would follow it nor itself would brake
        /// harder than this (MOBIL's safety criterion), m/s^2; (0, 50].
        pub lane_change_b_safe: f64,
    }

    // The search's keys are the solver's (`SearchConfig::FIELDS`), whose rustdoc gives the
    // solver's own limits; these are the project's.
    search_keys {
        /// POMCPOW tree queries per planning step (deterministic budget); 0 ..= 1e8, 0 (none)
        /// only with a time budget max_time_ms > 0. The planning time per step at 1000 is
        /// measured in docs/results/planning-speed.md.
        max_queries,
        /// Optional wall-time budget per planning step, ms (0 = none; makes results
        /// machine-dependent); [0, 60000].
        max_time_ms,
        /// UCB exploration constant (root Q values span about 0 .. -1500 at the default
        /// weights, -100 per step inside the margin); [0, 1e6].
        exploration,
        /// Offset in the UCB term `c*sqrt(ln(N + offset)/n)` (absent = 0, the textbook rule;
        /// 1 = pomdp-py's); [0, 1e6].
        ucb_log_offset,
        /// Depth cap of a simulation, planner steps (40 = 8 s, past the merge); 1 ..= 10000.
        max_depth,
        /// Extra depth cap at gamma^d <= eps (0 = off); [0, 1).
        eps,
        /// Action from the root: "best_q" (the paper) or "most_visited".
        final_action,
    }
}

/// Which likelihood weights the planner's tree.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TreeLikelihood {
    /// `planner.likelihood_position_std` / `likelihood_speed_std`, Gaussian.
    Planner,
    /// The `[filter]` likelihood.
    Filter,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            search: SearchConfig {
                max_queries: Some(1000),
                max_time: None,
                exploration: 20.0,
                ucb_log_offset: 0.0,
                max_depth: Some(40),
                eps: None,
                final_action: FinalAction::BestQ,
            },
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
            obs_position_std: Derivable::Auto,
            obs_speed_std: Derivable::Auto,
            likelihood_position_std: Derivable::Auto,
            likelihood_speed_std: 0.0,
            root_position_std: 0.0,
            root_speed_std: 0.0,
            root_prior_samples: 50,
            tree_likelihood: TreeLikelihood::Planner,
            end_past_merge: 60.0,
            lane_change_b_safe: 4.0,
        }
    }
}

impl PlannerConfig {
    /// Checks the fields against the project's limits (tighter than the solver's, to catch
    /// absurd values); the solver checks the search settings again against the model when
    /// the planner is built.
    /// A derivable width is checked here when given; [`AgentConfig::validate`] checks the
    /// effective values.
    pub fn validate(&self, scenario: &ScenarioConfig) -> Result<(), ConfigError> {
        const P: &str = "planner";
        let s = &self.search;
        let queries = s.max_queries.unwrap_or(0);
        if s.max_time.is_some() {
            check_int("planner.max_queries", queries, 0, 100_000_000)
                .map_err(|e| e.note("0 = none"))?;
        } else {
            check_int("planner.max_queries", queries, 1, 100_000_000)
                .map_err(|e| e.note("0 only with a time budget max_time_ms > 0"))?;
        }
        let time_ms = s.max_time.map_or(0.0, |d| d.as_nanos() as f64 / 1e6);
        check_in(P, "max_time_ms", time_ms, Interval::closed(0.0, 60_000.0))
            .map_err(|e| e.note("0 = none"))?;
        check_in(P, "exploration", s.exploration, Interval::closed(0.0, 1e6))?;
        check_in(
            P,
            "ucb_log_offset",
            s.ucb_log_offset,
            Interval::closed(0.0, 1e6),
        )?;
        check_int("planner.max_depth", s.max_depth.unwrap_or(0), 1, 10_000)?;
        check_int(
            "planner.root_prior_samples",
            self.root_prior_samples,
            0,
            100_000,
        )?;
        check_in(
            P,
            "eps",
            s.eps.unwrap_or(0.0),
            Interval::closed_open(0.0, 1.0),
        )
        .map_err(|e| e.note("0 = off"))?;
        let widening = Interval::closed(0.0, 1e6);
        let exponent = Interval::closed(0.0, 1.0);
        check_in(P, "k_o", self.k_o, widening)?;
        check_in(P, "alpha_o", self.alpha_o, exponent)?;
        check_in(P, "k_a", self.k_a, widening)?;
        check_in(P, "alpha_a", self.alpha_a, exponent)?;
        check_in(
            P,
            "safety_margin",
            self.safety_margin,
            Interval::closed(0.0, 100.0),
        )?;
        check_in(
            P,
            "end_past_merge",
            self.end_past_merge,
            Interval::closed(0.0, 5000.0),
        )?;
        check_in(
            P,
            "lane_change_b_safe",
            self.lane_change_b_safe,
            Interval::open_closed(0.0, 50.0),
        )?;
        let accel = Interval::closed(0.0, 50.0);
        check_in(P, "commit_accel", self.commit_accel, accel)?;
        check_in(P, "commit_deadband", self.commit_deadband, accel)?;
        if self.actions.is_empty() {
            return Err(RangeError::new("planner.actions", "[]", "at least one jerk").into());
        }
        let (lo, hi) = (scenario.ego.jerk_min, scenario.ego.jerk_max);
        for (i, &j) in self.actions.iter().enumerate() {
            let field = format!("planner.actions[{i}]");
            bounds::check(&field, j, Interval::closed(lo, hi))
                .map_err(|e| e.note("scenario.ego.jerk_min ..= jerk_max"))?;
            if self.actions[..i].contains(&j) {
                return Err(RangeError::new(field, j, "distinct values").into());
            }
        }
        let std = Interval::closed(0.0, 100.0);
        let given = |d: Derivable| d.or(0.0);
        for (name, v) in [
            ("obs_position_std", given(self.obs_position_std)),
            ("obs_speed_std", given(self.obs_speed_std)),
            ("likelihood_speed_std", self.likelihood_speed_std),
            ("root_position_std", self.root_position_std),
            ("root_speed_std", self.root_speed_std),
        ] {
            check_in(P, name, v, std)?;
        }
        if let Derivable::Value(v) = self.likelihood_position_std {
            check_in(
                P,
                "likelihood_position_std",
                v,
                Interval::open_closed(0.0, 100.0),
            )?;
        }
        Ok(())
    }

    /// The solver's configuration.
    pub fn pomcpow(&self) -> pomdp::PomcpowConfig {
        pomdp::PomcpowConfig {
            search: self.search.clone(),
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

/// Every key of `[planner]`: the search's, then the planner's own.
static PLANNER_KEYS: LazyLock<Vec<&'static str>> = LazyLock::new(|| {
    SearchConfig::FIELDS
        .iter()
        .chain(PlannerConfig::OWN_KEYS)
        .chain(&["tree_likelihood"])
        .copied()
        .collect()
});

impl PlannerConfig {
    /// Every key of `[planner]`: the search's ([`SearchConfig::FIELDS`]), then the planner's
    /// own, then `tree_likelihood`.
    pub fn keys() -> &'static [&'static str] {
        &PLANNER_KEYS
    }
}

/// A key of a table with the known keys `.0`, checked while it is read: the TOML parser then
/// reports an unknown key at its line and column, with the list of valid keys that
/// [`suggest_key`] picks the nearest from (the same message a derived `deny_unknown_fields`
/// gives).
struct KnownKey(&'static [&'static str]);

impl<'de> DeserializeSeed<'de> for KnownKey {
    type Value = String;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<String, D::Error> {
        let key = String::deserialize(d)?;
        if self.0.contains(&key.as_str()) {
            Ok(key)
        } else {
            Err(de::Error::unknown_field(&key, self.0))
        }
    }
}

impl Serialize for PlannerConfig {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let len = self.search.serialized_len() + Self::OWN_KEYS.len();
        let mut s = serializer.serialize_struct("PlannerConfig", len)?;
        self.search.serialize_fields(&mut s)?;
        self.serialize_own(&mut s)?;
        // Written only when set, so that the default table is the one written before.
        if self.tree_likelihood != TreeLikelihood::Planner {
            s.serialize_field("tree_likelihood", &self.tree_likelihood)?;
        }
        s.end()
    }
}

/// Reads the table key by key: an unknown key is an error at its position, a search key goes
/// to [`SearchConfig::deserialize_field`], the others to their fields; absent keys keep
/// [`PlannerConfig::default`].
impl<'de> Deserialize<'de> for PlannerConfig {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Table;
        impl<'de> Visitor<'de> for Table {
            type Value = PlannerConfig;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("the [planner] table")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<PlannerConfig, A::Error> {
                let mut cfg = PlannerConfig::default();
                while let Some(key) = map.next_key_seed(KnownKey(&PLANNER_KEYS))? {
                    if key == "tree_likelihood" {
                        cfg.tree_likelihood = map.next_value()?;
                    } else if !cfg.search.deserialize_field(&key, &mut map)? {
                        cfg.deserialize_own(&key, &mut map)?;
                    }
                }
                Ok(cfg)
            }
        }
        d.deserialize_struct("PlannerConfig", &PLANNER_KEYS, Table)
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

bounds::key_docs! {
    /// `[filter]`: the cooperation estimator.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    #[serde(default, deny_unknown_fields)]
    pub struct FilterSection {
        /// Estimator of c for `learned`: "particle" (the paper's particle filter, Algorithm 1) or
        /// "grid" (the exact Bayes filter on a grid of c).
        pub kind: EstimatorKind,
        /// Number of particles K; 1 ..= 1e7.
        pub particles: usize,
        /// Points of the grid filter, including 0 and 1; 2 ..= 10000001.
        pub grid_points: usize,
        /// Dithering step d: c <- clamp(c + U{-d, 0, d}, 0, 1); [0, 1], a multiple of
        /// 1/(grid_points - 1).
        pub dither: f64,
        /// Resample when ESS < threshold * K (1 = every step, the paper; 0 = never); [0, 1].
        pub resample_threshold: f64,
        /// Recovery from degenerate weights: "reinitialize" (restart from the uniform prior) or
        /// "keep_previous" (ignore the observation).
        pub recovery: RecoveryKind,
        /// Likelihood standard deviation of T's observed position, m; (0, 100]. "auto" (or absent)
        /// = 0.45 x world.sensor.position_std / 0.3 (= 1.5 sigma_x: it covers two sensor readings,
        /// sqrt(2) x 0.3 = 0.42 m at the defaults, rounded up to 0.45; 0.45 exactly with the
        /// default sensor, and 0.45 with the sensor off). `learned` only.
        pub position_std: Derivable,
        /// Likelihood standard deviation of T's observed speed, m/s (0 = position only, as the
        /// paper); [0, 100]. "auto" (or absent) = 0.35 x d_v / 0.30 with d_v = sqrt(2
        /// world.sensor.speed_std^2 + world.trailing_noise.q x world.planner_dt) (two speed
        /// readings and T's acceleration noise over a step; 0.30 at the defaults, rounded up to
        /// 0.35; 0.35 exactly with the default world, and 0.35 when d_v = 0). `learned` only.
        pub speed_std: Derivable,
        // The keys below are written only when they differ from their defaults, so that the
        // paper's configuration writes the `config.toml` (and `summary.json`) it wrote before
        // they existed.
        /// Shape of the likelihood of each residual (position, speed): "gaussian" (the paper),
        /// "student_t" (heavy tails, student_nu) or "mixture" (an outlier component).
        #[serde(skip_serializing_if = "FilterSection::is_default_noise_model")]
        pub noise_model: NoiseModel,
        /// `student_t`: degrees of freedom nu; [0.1, 1e6].
        #[serde(skip_serializing_if = "FilterSection::is_default_student_nu")]
        pub student_nu: f64,
        /// `mixture`: weight of the broad outlier component; [0, 1].
        #[serde(skip_serializing_if = "FilterSection::is_default_outlier_weight")]
        pub outlier_weight: f64,
        /// `mixture`: standard deviation of the outlier component as a multiple of the residual's;
        /// [1, 1e6].
        #[serde(skip_serializing_if = "FilterSection::is_default_outlier_scale")]
        pub outlier_scale: f64,
        /// Grid filter with driver.learn = true: points of the grid of the one learned driver
        /// parameter (its prior range, end points included); 2 ..= 100001.
        #[serde(skip_serializing_if = "FilterSection::is_default_grid_theta_points")]
        pub grid_theta_points: usize,
        /// Rate at which the filter lets T's cooperation change during the trial, 1/s: at each
        /// update c is redrawn from its prior U(0, 1) with probability h = 1 - exp(-rate x
        /// world.planner_dt), else dithered (a hidden regime with a hazard; 0 = c fixed for
        /// the trial, the paper); [0, 100].
        #[serde(skip_serializing_if = "FilterSection::is_default_switch_rate")]
        pub switch_rate: f64,
    }
}

/// The shape of the likelihood of a residual `x - mu` with scale `sigma`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoiseModel {
    /// Gaussian (the paper).
    Gaussian,
    /// Student-t with `filter.student_nu` degrees of freedom and scale sigma: heavy tails,
    /// so one residual the model cannot explain does not decide the posterior.
    StudentT,
    /// `(1 - w) N(0, sigma^2) + w N(0, (k sigma)^2)`, `w = filter.outlier_weight`,
    /// `k = filter.outlier_scale`: an explicit outlier component.
    Mixture,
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
            position_std: Derivable::Auto,
            speed_std: Derivable::Auto,
            noise_model: NoiseModel::Gaussian,
            student_nu: 4.0,
            outlier_weight: 0.05,
            outlier_scale: 10.0,
            grid_theta_points: 21,
            switch_rate: 0.0,
        }
    }
}

impl FilterSection {
    /// Checks the fields (a derivable width when given; [`AgentConfig::validate`] checks the
    /// effective values); the grid spacing must divide the dithering step.
    pub fn validate(&self) -> Result<(), ConfigError> {
        const F: &str = "filter";
        check_int("filter.particles", self.particles, 1, 10_000_000)?;
        check_int("filter.grid_points", self.grid_points, 2, 10_000_001)?;
        check_in(F, "dither", self.dither, Interval::closed(0.0, 1.0))?;
        let cells = self.dither * (self.grid_points - 1) as f64;
        if (cells - cells.round()).abs() > 1e-6 {
            let spacing = 1.0 / (self.grid_points - 1) as f64;
            return Err(RangeError::new(
                "filter.dither",
                self.dither,
                format!("a multiple of the grid spacing 1/(grid_points - 1) = {spacing}"),
            )
            .into());
        }
        let fraction = Interval::closed(0.0, 1.0);
        check_in(F, "resample_threshold", self.resample_threshold, fraction)?;
        let std = Interval::open_closed(0.0, 100.0);
        if let Derivable::Value(v) = self.position_std {
            check_in(F, "position_std", v, std)?;
        }
        if let Derivable::Value(v) = self.speed_std {
            check_in(F, "speed_std", v, Interval::closed(0.0, 100.0))
                .map_err(|e| e.note("0 = not used"))?;
        }
        check_in(F, "student_nu", self.student_nu, Interval::closed(0.1, 1e6))?;
        check_in(
            F,
            "outlier_weight",
            self.outlier_weight,
            Interval::closed(0.0, 1.0),
        )?;
        check_in(
            F,
            "outlier_scale",
            self.outlier_scale,
            Interval::closed(1.0, 1e6),
        )?;
        check_int(
            "filter.grid_theta_points",
            self.grid_theta_points,
            2,
            100_001,
        )?;
        check_in(
            F,
            "switch_rate",
            self.switch_rate,
            Interval::closed(0.0, 100.0),
        )?;
        Ok(())
    }

    fn is_default_switch_rate(x: &f64) -> bool {
        *x == Self::default().switch_rate
    }

    /// The probability that c switches (is redrawn from its prior) over one update of
    /// `dt` seconds: `1 - exp(-switch_rate dt)`, exactly 0 at rate 0.
    ///
    /// ```
    /// let mut f = merge_planner::config::FilterSection::default();
    /// assert_eq!(f.switch_probability(0.2), 0.0);
    /// f.switch_rate = 0.5;
    /// assert!((f.switch_probability(0.2) - (1.0 - (-0.1f64).exp())).abs() < 1e-15);
    /// ```
    pub fn switch_probability(&self, dt: f64) -> f64 {
        switch_probability(self.switch_rate, dt)
    }

    fn is_default_noise_model(x: &NoiseModel) -> bool {
        *x == Self::default().noise_model
    }

    fn is_default_student_nu(x: &f64) -> bool {
        *x == Self::default().student_nu
    }

    fn is_default_outlier_weight(x: &f64) -> bool {
        *x == Self::default().outlier_weight
    }

    fn is_default_outlier_scale(x: &f64) -> bool {
        *x == Self::default().outlier_scale
    }

    fn is_default_grid_theta_points(x: &usize) -> bool {
        *x == Self::default().grid_theta_points
    }

    /// The dithering step in grid cells.
    pub fn dither_cells(&self) -> usize {
        (self.dither * (self.grid_points - 1) as f64).round() as usize
    }
}

/// The probability of at least one event of a Poisson process of `rate` (1/s) in `dt` s:
/// `1 - exp(-rate dt)` (`-expm1` for accuracy at small rates), 0 at rate 0.
pub fn switch_probability(rate: f64, dt: f64) -> f64 {
    if rate > 0.0 {
        -(-rate * dt).exp_m1()
    } else {
        0.0
    }
}

/// How the filter and the planner model the trailing driver's yield reaction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum YieldModelKind {
    /// The paper's C-IDM: react from the first moment, brake as IDM toward the ego says.
    Cidm,
    /// React only once the ego's time to the merge point is at most `onset_time`, brake at
    /// most `c * strength * b_comf` for the ego: c sets how much of its comfortable
    /// deceleration the driver spends on the ego (`traffic::cidm::YieldShape`).
    Shaped,
}

/// The shape of a parameter's prior on `[min, max]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PriorShape {
    /// Uniform on `[min, max]`.
    Uniform,
    /// Uniform in `ln` on `[ln min, ln max]` (scale parameters; `min > 0`).
    LogUniform,
}

bounds::key_docs! {
    /// The prior of one driver parameter. `min == max` fixes the parameter at that value. In a
    /// file or a `--set`, a prior given in part takes its other fields from the parameter's
    /// default prior, and a bare number fixes it (`onset_time = 0`).
    #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct ParamPrior {
        /// Lower end (min = max fixes the parameter; a bare number for the prior fixes it there,
        /// and fields left out take the parameter's default prior's).
        pub min: f64,
        /// Upper end; at least min.
        pub max: f64,
        /// Shape: "uniform" or "log_uniform" (min > 0).
        pub shape: PriorShape,
    }
}

impl ParamPrior {
    /// Log-uniform on `[min, max]` (`min > 0`).
    pub const fn log(min: f64, max: f64) -> Self {
        ParamPrior {
            min,
            max,
            shape: PriorShape::LogUniform,
        }
    }

    /// Uniform on `[min, max]`.
    pub const fn uniform(min: f64, max: f64) -> Self {
        ParamPrior {
            min,
            max,
            shape: PriorShape::Uniform,
        }
    }

    /// True when the range is a single value (the parameter is not learned).
    pub fn is_fixed(&self) -> bool {
        self.min == self.max
    }
}

/// How the particles' driver parameters move after each resampling.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ThetaMove {
    /// No move (the particles keep the values drawn from the prior).
    None,
    /// Liu and West's shrinkage kernel: towards the cloud's mean by `a`, plus Gaussian noise
    /// of variance `(1 - a^2)` times the cloud's, in the prior's coordinates; mean and
    /// variance of the cloud are kept, so an uninformative stretch does not drift.
    LiuWest,
    /// `U{-d, 0, +d}` in the prior's coordinates scaled to [0, 1] (`d =
    /// driver.dither_fraction`), clamped at the ends: the exact grid filter's kernel.
    Dither,
}

bounds::key_docs! {
    /// `[driver]`: which of the trailing driver's parameters the filter learns with c, their
    /// priors, the yield model, and the move step that keeps the particles diverse.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    #[serde(default, deny_unknown_fields)]
    pub struct DriverSection {
        /// Learn T's driver parameters jointly with c (false: c only, with the nominal
        /// scenario.trailing.idm, the paper's filter; the priors are then unused); true/false.
        pub learn: bool,
        /// Yield model of the filter and the planner: "cidm" (the paper) or "shaped" (onset_time,
        /// strength; needs learn = true; fix a quantity with min = max).
        pub yield_model: YieldModelKind,
        /// Prior of the desired speed v0, m/s; min and max in [0.1, 100]: uniform or log_uniform on
        /// [min, max] (min = max fixes it; log_uniform needs min > 0).
        pub v0: ParamPrior,
        /// Prior of the desired time headway, s; min and max in [0, 10]: uniform or log_uniform on
        /// [min, max] (min = max fixes it; log_uniform needs min > 0).
        pub time_headway: ParamPrior,
        /// Prior of the maximum acceleration, m/s^2; min and max in [0.01, 20]: uniform or
        /// log_uniform on [min, max] (min = max fixes it; log_uniform needs min > 0).
        pub a_max: ParamPrior,
        /// Prior of the comfortable deceleration, m/s^2; min and max in [0.01, 20], max <=
        /// scenario.trailing.idm.b_max: uniform or log_uniform on [min, max] (min = max fixes it;
        /// log_uniform needs min > 0).
        pub b_comf: ParamPrior,
        /// Prior of `shaped`'s onset: the ego's time to the merge point at or below which T reacts,
        /// s (0: only once the ego is at the merge point or beside T on an acceleration lane); min
        /// and max in [0, 100]: uniform or log_uniform on [min, max] (min = max fixes it;
        /// log_uniform needs min > 0).
        pub onset_time: ParamPrior,
        /// Prior of `shaped`'s strength: the bound on the yielding deceleration as a multiple of c
        /// * b_comf (fixed at 1 by default: with c free the two would explain the same braking);
        /// min and max in [0.01, 100]: uniform or log_uniform on [min, max] (min = max fixes it;
        /// log_uniform needs min > 0).
        pub strength: ParamPrior,
        /// Move of the driver parameters after each resampling: "liu_west" (shrinkage kernel, no
        /// drift), "dither" (the grid's kernel) or "none".
        pub theta_move: ThetaMove,
        /// `liu_west`: the discount delta, shrinkage a = (3 delta - 1) / (2 delta); (0, 1].
        pub liu_west_delta: f64,
        /// `dither`: the step as a fraction of the prior's range (a multiple of the grid spacing
        /// 1/(filter.grid_theta_points - 1) for the grid filter); [0, 1].
        pub dither_fraction: f64,
        /// The prior's assumption that T was in steady following before the trial: each particle's
        /// driver is weighted by a normal density, of this standard deviation, of the IDM
        /// acceleration its parameters give toward L at the first observation, m/s^2 (0 = off, the
        /// plain prior); [0, 10]. Headways, desired speeds and accelerations that would have T
        /// closing on or falling back from L are then unlikely from the start; without it a
        /// non-yielding driver with a longer headway, opening its gap to L, explains a yielding
        /// driver's braking.
        pub steady_start_std: f64,
    }
}

impl Default for DriverSection {
    fn default() -> Self {
        DriverSection {
            learn: false,
            yield_model: YieldModelKind::Cidm,
            v0: ParamPrior::log(20.0, 45.0),
            time_headway: ParamPrior::log(0.5, 2.5),
            a_max: ParamPrior::log(0.8, 4.0),
            b_comf: ParamPrior::log(0.8, 5.0),
            onset_time: ParamPrior::uniform(0.0, 8.0),
            strength: ParamPrior::uniform(1.0, 1.0),
            theta_move: ThetaMove::LiuWest,
            liu_west_delta: 0.98,
            dither_fraction: 0.05,
            steady_start_std: 0.25,
        }
    }
}

impl DriverSection {
    /// True for [`DriverSection::default`].
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// The six priors with their keys, in the order of [`crate::driver::Theta`].
    pub fn priors(&self) -> [(&'static str, ParamPrior); 6] {
        [
            ("v0", self.v0),
            ("time_headway", self.time_headway),
            ("a_max", self.a_max),
            ("b_comf", self.b_comf),
            ("onset_time", self.onset_time),
            ("strength", self.strength),
        ]
    }

    /// Checks the fields against each other and against T's fixed IDM parameters.
    pub fn validate(&self, scenario: &ScenarioConfig) -> Result<(), ConfigError> {
        let limits = [
            Interval::closed(0.1, 100.0),
            Interval::closed(0.0, 10.0),
            Interval::closed(0.01, 20.0),
            Interval::closed(0.01, 20.0),
            Interval::closed(0.0, 100.0),
            Interval::closed(0.01, 100.0),
        ];
        for ((name, p), lim) in self.priors().into_iter().zip(limits) {
            let path = format!("driver.{name}");
            check_in(&path, "min", p.min, lim)?;
            check_in(&path, "max", p.max, lim)?;
            if p.max < p.min {
                return Err(RangeError::new(
                    format!("{path}.max"),
                    p.max,
                    format!("at least {path}.min = {}", p.min),
                )
                .into());
            }
            if p.shape == PriorShape::LogUniform && p.min <= 0.0 {
                return Err(RangeError::new(
                    format!("{path}.min"),
                    p.min,
                    "> 0 for a log_uniform prior",
                )
                .into());
            }
        }
        let b_max = scenario.trailing.idm.b_max;
        if self.learn && self.b_comf.max > b_max {
            return Err(RangeError::new(
                "driver.b_comf.max",
                self.b_comf.max,
                format!("at most scenario.trailing.idm.b_max = {b_max}"),
            )
            .into());
        }
        if !self.learn && self.yield_model == YieldModelKind::Shaped {
            return Err(RangeError::new(
                "driver.yield_model",
                "\"shaped\"",
                "\"cidm\" unless driver.learn = true (fix a quantity with min = max)",
            )
            .into());
        }
        check_in(
            "driver",
            "liu_west_delta",
            self.liu_west_delta,
            Interval::open_closed(0.0, 1.0),
        )?;
        check_in(
            "driver",
            "dither_fraction",
            self.dither_fraction,
            Interval::closed(0.0, 1.0),
        )?;
        check_in(
            "driver",
            "steady_start_std",
            self.steady_start_std,
            Interval::closed(0.0, 10.0),
        )?;
        Ok(())
    }
}

/// What an agent (its merge POMDP, its estimator, its strategy) is built from: its own
/// sections, the scenario and reward it plans on, the world settings it models, and the
/// effective likelihood widths ([`derived_widths`]), decided once by [`AgentConfig::new`].
#[derive(Clone, Debug, PartialEq)]
pub struct AgentConfig {
    /// Road, vehicles and initial conditions (the planner's model of them).
    pub scenario: ScenarioConfig,
    /// The paper's reward and discount.
    pub reward: RewardConfig,
    /// The agent's decision period, s (`world.planner_dt`).
    pub planner_dt: f64,
    /// The world's safety layer, which the estimator must know of: a step the layer shaped
    /// says nothing of the trailing driver (`world.safety`).
    pub safety: SafetyConfig,
    /// `[planner]`.
    pub planner: PlannerConfig,
    /// `[filter]`.
    pub filter: FilterSection,
    /// `[driver]`.
    pub driver: DriverSection,
    /// The effective values of the derivable widths.
    pub widths: DerivedSettings,
}

impl Default for AgentConfig {
    fn default() -> Self {
        AgentConfig::new(
            &TrafficConfig::default(),
            PlannerConfig::default(),
            FilterSection::default(),
            DriverSection::default(),
        )
    }
}

impl AgentConfig {
    /// The agent of `planner`, `filter` and `driver` in the world of `traffic`: the
    /// derivable widths are derived from its sensor here ([`derived_widths`]).
    pub fn new(
        traffic: &TrafficConfig,
        planner: PlannerConfig,
        filter: FilterSection,
        driver: DriverSection,
    ) -> Self {
        let widths = derived_widths(&traffic.world, &planner, &filter);
        AgentConfig {
            scenario: traffic.scenario,
            reward: traffic.reward,
            planner_dt: traffic.world.planner_dt,
            safety: traffic.world.safety,
            planner,
            filter,
            driver,
            widths,
        }
    }

    /// Checks the agent's sections, their consistency (the grid filter's limits) and the
    /// effective widths. The scenario, reward and world are the world's to check.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.planner.validate(&self.scenario)?;
        self.filter.validate()?;
        self.driver.validate(&self.scenario)?;
        if self.driver.learn && self.filter.kind == EstimatorKind::Grid {
            let learned = self
                .driver
                .priors()
                .iter()
                .filter(|p| !p.1.is_fixed())
                .count();
            let yield_fixed = self.driver.yield_model == YieldModelKind::Cidm
                || (self.driver.onset_time.is_fixed() && self.driver.strength.is_fixed());
            if learned > 1 || !yield_fixed {
                return Err(RangeError::new(
                    "driver",
                    format!("{learned} learned parameters"),
                    "at most one parameter with min < max for filter.kind = \"grid\" \
                     (the exact grid is c x one driver parameter)",
                )
                .into());
            }
            let cells = self.driver.dither_fraction * (self.filter.grid_theta_points - 1) as f64;
            if self.driver.theta_move == ThetaMove::Dither && (cells - cells.round()).abs() > 1e-6 {
                return Err(RangeError::new(
                    "driver.dither_fraction",
                    self.driver.dither_fraction,
                    "a multiple of 1/(filter.grid_theta_points - 1)",
                )
                .into());
            }
            if self.driver.theta_move == ThetaMove::LiuWest {
                return Err(RangeError::new(
                    "driver.theta_move",
                    "\"liu_west\"",
                    "\"dither\" or \"none\" for filter.kind = \"grid\" (Liu and West's \
                     kernel depends on the particle cloud)",
                )
                .into());
            }
        }
        self.validate_widths()
    }

    /// The derived widths follow the world's noise, which can take them out of range.
    fn validate_widths(&self) -> Result<(), ConfigError> {
        let d = self.widths;
        let note = |e: RangeError| e.note("derived from world.sensor (\"auto\"); set a value");
        let wide = Interval::open_closed(0.0, 100.0);
        let std = Interval::closed(0.0, 100.0);
        check_in("filter", "position_std", d.filter_position_std, wide).map_err(note)?;
        check_in("filter", "speed_std", d.filter_speed_std, std).map_err(note)?;
        check_in("planner", "obs_position_std", d.obs_position_std, std).map_err(note)?;
        check_in("planner", "obs_speed_std", d.obs_speed_std, std).map_err(note)?;
        check_in(
            "planner",
            "likelihood_position_std",
            d.likelihood_position_std,
            wide,
        )
        .map_err(note)?;
        Ok(())
    }
}

/// The effective values of the derivable settings: a given number as it is, `auto` by
/// these formulas (`sigma_x`, `sigma_v`: `world.sensor.position_std` / `speed_std`, 0 with
/// the sensor off; `Q_T`: `world.trailing_noise.q`, 0 with the noise off):
///
/// - `planner.obs_position_std = sigma_x`, `planner.obs_speed_std = sigma_v` (the tree
///   generates the observations the world's sensor makes);
/// - `filter.position_std = 0.45 m * sigma_x / 0.3 m` (= 1.5 sigma_x): the prediction
///   starts from one reading and is compared with the next, so it covers two sensor
///   noises, `sqrt(2) sigma_x = 0.42 m` at the defaults, which was rounded up to 0.45 m;
///   the derivation keeps that ratio;
/// - `filter.speed_std = 0.35 m/s * d_v / d_v0` with `d_v = sqrt(2 sigma_v^2 + Q_T
///   dt_planner)` (two speed readings and T's acceleration noise over a step; 0.30 m/s
///   at the defaults, `d_v0`), which was rounded up to 0.35 m/s; the same ratio;
/// - `planner.likelihood_position_std = filter.position_std` (effective).
///
/// The filter's widths are the hand-set defaults scaled by the noise's ratio to the
/// default world's, so with the default world they are exactly 0.45 and 0.35, bit for
/// bit. With no noise to scale (sensor off or zero noise) they keep those defaults.
///
/// ```
/// use merge_planner::config::derived_widths;
/// use traffic::config::WorldConfig;
/// let mut world = WorldConfig::default();
/// let d = derived_widths(&world, &Default::default(), &Default::default());
/// assert_eq!(d.filter_position_std, 0.45);
/// world.sensor.position_std = 0.6; // doubled
/// let d = derived_widths(&world, &Default::default(), &Default::default());
/// assert_eq!(d.filter_position_std, 0.9);
/// assert_eq!(d.likelihood_position_std, 0.9);
/// assert_eq!(d.obs_position_std, 0.6);
/// ```
pub fn derived_widths(
    world: &WorldConfig,
    planner: &PlannerConfig,
    filter: &FilterSection,
) -> DerivedSettings {
    const FILTER_POSITION_STD: f64 = 0.45;
    const FILTER_SPEED_STD: f64 = 0.35;
    let reference = WorldConfig::default();
    let (sx, sv) = sensor_noise(world);
    let (sx0, _) = sensor_noise(&reference);
    let (dv, dv0) = (
        speed_innovation_std(world),
        speed_innovation_std(&reference),
    );
    let scaled = |default: f64, noise: f64, noise0: f64| {
        if noise > 0.0 {
            default * (noise / noise0)
        } else {
            default
        }
    };
    let filter_position_std = filter.position_std.or(scaled(FILTER_POSITION_STD, sx, sx0));
    DerivedSettings {
        filter_position_std,
        filter_speed_std: filter.speed_std.or(scaled(FILTER_SPEED_STD, dv, dv0)),
        obs_position_std: planner.obs_position_std.or(sx),
        obs_speed_std: planner.obs_speed_std.or(sv),
        likelihood_position_std: planner.likelihood_position_std.or(filter_position_std),
    }
}

/// The world's sensor noise as the estimators see it: (position, speed) standard
/// deviations, 0 with the sensor off.
pub fn sensor_noise(world: &WorldConfig) -> (f64, f64) {
    let s = &world.sensor;
    if s.enabled {
        (s.position_std, s.speed_std)
    } else {
        (0.0, 0.0)
    }
}

/// The noise in the difference between T's speed predicted from one reading and the next
/// reading, m/s: `sqrt(2 sigma_v^2 + Q_T dt_planner)` (two speed readings, and T's
/// acceleration noise over a planner step; `Q_T = 0` with the noise off).
pub fn speed_innovation_std(world: &WorldConfig) -> f64 {
    let (_, sv) = sensor_noise(world);
    let n = &world.trailing_noise;
    let q = if n.enabled { n.q } else { 0.0 };
    (2.0 * sv * sv + q * world.planner_dt).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `[planner]` documents each of its keys once, the search's included, in the order of
    /// the unknown-key check's list: a search key added to the solver's file form without
    /// its comment here fails.
    #[test]
    fn every_planner_key_is_documented_once() {
        let documented: Vec<&str> = PlannerConfig::KEY_DOCS.iter().map(|(k, _)| *k).collect();
        assert_eq!(documented, PlannerConfig::keys());
        for (key, doc) in PlannerConfig::KEY_DOCS {
            assert!(!doc.is_empty(), "planner.{key}");
        }
        let eps = PlannerConfig::KEY_DOCS.iter().find(|(k, _)| *k == "eps");
        assert_eq!(
            eps.map(|(_, d)| *d),
            Some("Extra depth cap at gamma^d <= eps (0 = off); [0, 1).")
        );
    }
}
