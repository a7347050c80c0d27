//! The built-in merge world one planner step at a time, as a reinforcement-learning
//! environment sees it: a reset builds the world of a trial (true c, seed) exactly as
//! `mergeplan run` does ([`traffic::world::World::new`], what `mergeplan::trial::run_trial`
//! builds), a step holds a jerk for one planner step and returns the planner's observation,
//! the paper's reward and whether the trial ended and how.

use merge_planner::model::MergeObs;
use merge_planner::strategy::Decision;
use mergeplan::config::Config;
use mergeplan::trace::TraceRow;
use traffic::config::{TrafficConfig, WorldKind};
use traffic::metrics::{Termination, TrialMetrics};
use traffic::sim::{EgoCommand, Sim};
use traffic::world::World;

/// The observation's entries, in order: what the planner sees ([`MergeObs`] without
/// `ego_beside`, which the built-in road never sets).
pub const OBS_NAMES: [&str; 7] = [
    "ego_s",
    "ego_v",
    "ego_a",
    "trailing_s",
    "trailing_v",
    "lead_s",
    "lead_v",
];

/// Bounds of the observation space, per entry of [`OBS_NAMES`]: finite (so that
/// normalising wrappers and gymnasium's checker accept them) and wide enough for every
/// observation of any valid configuration: path coordinates within the world's +-1e5 m,
/// noisy speeds of up to 200 m/s either way, commanded accelerations within the
/// configurable limits' +-50 m/s^2.
pub const OBS_BOUNDS: [(f64, f64); 7] = [
    (-1e5, 1e5),
    (-200.0, 200.0),
    (-50.0, 50.0),
    (-1e5, 1e5),
    (-200.0, 200.0),
    (-1e5, 1e5),
    (-200.0, 200.0),
];

/// What an environment cannot do.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvError {
    /// The configuration or the trial's c is unusable (a Python `ValueError`).
    #[error("{0}")]
    Value(String),
    /// A step without a running trial (a Python `RuntimeError`).
    #[error("{0}")]
    State(String),
}

/// How a trial ended, as an environment reports it: `terminated` for a success or a
/// collision, `truncated` for the time limit.
pub fn termination_name(t: Termination) -> &'static str {
    match t {
        Termination::PastMerge => "past_merge",
        Termination::TimeLimit => "time_limit",
        Termination::Collision => "collision",
    }
}

/// One step's outcome.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvStep {
    /// The observation at the end of the step.
    pub obs: [f64; 7],
    /// The paper's reward of the state reached.
    pub reward: f64,
    /// The trial ended by success or collision.
    pub terminated: bool,
    /// The trial ended at the time limit.
    pub truncated: bool,
    /// Why it ended, if it did.
    pub termination: Option<Termination>,
}

/// The observation as the environment's vector.
pub fn obs_vector(o: &MergeObs) -> [f64; 7] {
    [
        o.ego_s,
        o.ego_v,
        o.ego_a,
        o.trailing_s,
        o.trailing_v,
        o.lead_s,
        o.lead_v,
    ]
}

/// The planner's observation of the environment's vector (the inverse of [`obs_vector`]).
pub fn obs_from_vector(x: [f64; 7]) -> MergeObs {
    MergeObs {
        ego_s: x[0],
        ego_v: x[1],
        ego_a: x[2],
        trailing_s: x[3],
        trailing_v: x[4],
        lead_s: x[5],
        lead_v: x[6],
        ego_beside: false,
    }
}

/// The environment: a validated configuration and the world of the current trial.
#[derive(Debug, Clone)]
pub struct EnvCore {
    cfg: Config,
    tc: TrafficConfig,
    world: Option<World>,
    c: f64,
    seed: u64,
    /// The trial's rows so far, kept only when asked for (rendering needs the past frames'
    /// road extent; stepping for learning should not pay for them).
    trace: Option<Vec<TraceRow>>,
}

/// What the environment's agent decided, as a trace row wants it: the command alone.
fn decision(command: EgoCommand) -> Decision {
    Decision {
        command,
        jerk: match command {
            EgoCommand::Jerk(j) => j,
            EgoCommand::Accel(_) => f64::NAN,
        },
        plan_ms: 0.0,
        iterations: 0,
        estimate: None,
        driver: None,
        planned: false,
    }
}

impl EnvCore {
    /// An environment of `cfg` (validated; the built-in world only) with no trial yet.
    pub fn new(cfg: Config) -> Result<Self, EnvError> {
        cfg.validate().map_err(|e| EnvError::Value(e.to_string()))?;
        if cfg.world.kind != WorldKind::Builtin {
            return Err(EnvError::Value(
                "world.kind = \"sumo\": the environment runs the built-in world only; use \
                 world.kind = \"builtin\""
                    .into(),
            ));
        }
        let tc = cfg.traffic();
        Ok(EnvCore {
            cfg,
            tc,
            world: None,
            c: f64::NAN,
            seed: 0,
            trace: None,
        })
    }

    /// Keeps the trial's trace from the next reset on (`true`), or stops keeping it.
    pub fn set_recording(&mut self, on: bool) {
        self.trace = on.then(Vec::new);
    }

    /// The rows of the steps taken in this trial, as `trace.csv` has them (command, reward,
    /// no estimate); `None` unless recording.
    pub fn trace(&self) -> Option<&[TraceRow]> {
        self.trace.as_deref()
    }

    /// The row of the present moment: the state the next step starts from, its command not
    /// yet known (NaN). `None` before the first reset.
    pub fn current_row(&self) -> Option<TraceRow> {
        let w = self.world.as_ref()?;
        let obs = MergeObs::from(w.observation());
        let c_now = self.cooperation_now()?;
        Some(TraceRow::new(
            w.snapshot(),
            c_now,
            &obs,
            &decision(EgoCommand::Jerk(f64::NAN)),
            f64::NAN,
        ))
    }

    /// The configuration.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// Starts the trial of true cooperation `c` and seed `seed` (the world of
    /// `mergeplan run --c C --seed SEED`) and returns its first observation.
    pub fn reset(&mut self, c: f64, seed: u64) -> Result<[f64; 7], EnvError> {
        let world = World::new(&self.tc, c, seed).map_err(|e| EnvError::Value(e.to_string()))?;
        self.world = Some(world);
        self.c = c;
        self.seed = seed;
        if let Some(t) = self.trace.as_mut() {
            t.clear();
        }
        Ok(self.observation().expect("a world was just built"))
    }

    /// The latest observation, `None` before the first reset.
    pub fn observation(&self) -> Option<[f64; 7]> {
        self.world
            .as_ref()
            .map(|w| obs_vector(&MergeObs::from(w.observation())))
    }

    /// One planner step holding jerk `jerk` (m/s^3, clamped by the world to the ego's jerk
    /// limits).
    pub fn step(&mut self, jerk: f64) -> Result<EnvStep, EnvError> {
        self.step_command(EgoCommand::Jerk(jerk))
    }

    /// One planner step holding `cmd`: a jerk, or a commanded acceleration (what the
    /// agent commands once the planner's own episode is over, so that a trial's trace
    /// replays to its end).
    pub fn step_command(&mut self, cmd: EgoCommand) -> Result<EnvStep, EnvError> {
        let (EgoCommand::Jerk(x) | EgoCommand::Accel(x)) = cmd;
        if !x.is_finite() {
            return Err(EnvError::Value(format!(
                "{cmd:?}: the action must be a finite number"
            )));
        }
        let world = self
            .world
            .as_mut()
            .ok_or_else(|| EnvError::State("step() before reset()".into()))?;
        if world.is_done() {
            return Err(EnvError::State(
                "step() after the trial ended; call reset() first".into(),
            ));
        }
        let c = self.c;
        let before = self.trace.is_some().then(|| {
            (
                *world.snapshot(),
                MergeObs::from(world.observation()),
                Sim::cooperation_now(&*world).unwrap_or(c),
            )
        });
        let r = world.step_planner(cmd);
        if let (Some(rows), Some((snap, obs, c_now))) = (self.trace.as_mut(), before) {
            rows.push(TraceRow::new(&snap, c_now, &obs, &decision(cmd), r.reward));
        }
        Ok(EnvStep {
            obs: obs_vector(&MergeObs::from(&r.observation)),
            reward: r.reward,
            terminated: matches!(
                r.termination,
                Some(Termination::PastMerge | Termination::Collision)
            ),
            truncated: r.termination == Some(Termination::TimeLimit),
            termination: r.termination,
        })
    }

    /// The world of the current trial, `None` before the first reset.
    pub fn world(&self) -> Option<&World> {
        self.world.as_ref()
    }

    /// The trial's true c (its value at the start when the driver changes its mind).
    pub fn c(&self) -> f64 {
        self.c
    }

    /// The trial's seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The trial's metrics so far, `None` before the first reset.
    pub fn metrics(&self) -> Option<&TrialMetrics> {
        self.world.as_ref().map(|w| w.metrics())
    }

    /// T's cooperation now (it changes only with `world.cooperation_switch`).
    pub fn cooperation_now(&self) -> Option<f64> {
        let w = self.world.as_ref()?;
        Some(Sim::cooperation_now(w).unwrap_or(self.c))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mergeplan::record::{StrategyName, TrialSpec};

    fn quick() -> Config {
        let mut cfg = Config::default();
        cfg.planner.search.max_queries = Some(40);
        cfg
    }

    #[test]
    fn replaying_a_trials_jerks_gives_its_observations_and_rewards() {
        let cfg = quick();
        // Past its own horizon the agent commands accelerations: those replay too.
        let mut saw_accel = false;
        for (strategy, c) in [(StrategyName::Fixed0, 0.0), (StrategyName::Fixed1, 1.0)] {
            let spec = TrialSpec {
                strategy,
                c_true: c,
                trial_id: 0,
                seed: 3,
            };
            let rows = mergeplan::trial::run_trial(&cfg, &spec, true)
                .unwrap()
                .trace
                .unwrap();
            saw_accel |= rows.iter().any(|r| r.jerk.is_nan());
            let mut env = EnvCore::new(cfg.clone()).unwrap();
            let mut obs = env.reset(c, 3).unwrap();
            for (i, row) in rows.iter().enumerate() {
                let seen = [
                    row.obs_ego_s,
                    row.obs_ego_v,
                    row.obs_ego_a,
                    row.obs_trailing_s,
                    row.obs_trailing_v,
                    row.obs_lead_s,
                    row.obs_lead_v,
                ];
                assert_eq!(obs, seen, "{strategy} step {i}");
                let cmd = if row.jerk.is_nan() {
                    EgoCommand::Accel(row.accel_cmd)
                } else {
                    EgoCommand::Jerk(row.jerk)
                };
                let step = env.step_command(cmd).unwrap();
                assert_eq!(step.reward.to_bits(), row.reward.to_bits(), "step {i}");
                let last = i + 1 == rows.len();
                assert_eq!(step.termination.is_some(), last, "step {i}");
                obs = step.obs;
            }
            assert!(env.step(0.0).is_err());
        }
        assert!(saw_accel);
    }

    #[test]
    fn observations_lie_within_the_bounds() {
        let mut env = EnvCore::new(Config::default()).unwrap();
        for seed in 0..5 {
            let mut obs = env.reset(0.5, seed).unwrap();
            loop {
                for (x, (lo, hi)) in obs.iter().zip(OBS_BOUNDS) {
                    assert!((lo..=hi).contains(x), "{x} outside [{lo}, {hi}]");
                }
                let s = env.step(0.6).unwrap();
                obs = s.obs;
                if s.terminated || s.truncated {
                    break;
                }
            }
        }
    }

    #[test]
    fn a_bad_c_or_a_bad_jerk_is_a_value_error() {
        let mut env = EnvCore::new(Config::default()).unwrap();
        assert!(matches!(env.step(0.0), Err(EnvError::State(_))));
        let err = env.reset(1.5, 1).unwrap_err();
        assert!(
            matches!(&err, EnvError::Value(m) if m.contains("c = 1.5")),
            "{err}"
        );
        env.reset(1.0, 1).unwrap();
        assert!(matches!(env.step(f64::NAN), Err(EnvError::Value(_))));
    }

    #[test]
    fn the_sumo_world_is_refused() {
        let mut cfg = Config::default();
        cfg.set_world(WorldKind::Sumo);
        let err = EnvCore::new(cfg).unwrap_err();
        assert!(err.to_string().contains("world.kind"), "{err}");
    }
}
