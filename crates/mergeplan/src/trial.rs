//! One trial end to end: build the world of a [`TrialSpec`] (its seed fixes the jitter, T's
//! drawn parameters, the world and sensor noise: common random numbers across strategies),
//! build the strategy's [`Agent`], then loop *observe, update, plan, act, step the world,
//! record* until the world ends the trial (ego 60 m past the merge point, time limit or
//! collision). The agent draws from the trial's `strategy` stream
//! ([`traffic::rng::TrialStreams`]), never from the world's.
//!
//! The world is any [`Sim`] ([`run_in`], static dispatch); [`run_trial`] picks it by
//! `world.kind`: the built-in [`World`], or SUMO ([`sumo_world::SumoWorld`], in the calling
//! thread's SUMO process, reused across trials). The planner keeps its own model whatever
//! the world.
//!
//! ```
//! use mergeplan::config::Config;
//! use mergeplan::record::{StrategyName, TrialSpec};
//! use mergeplan::trial::run_trial;
//!
//! let mut cfg = Config::default();
//! cfg.planner.search.max_queries = Some(30);
//! let spec = TrialSpec { strategy: StrategyName::Fixed0, c_true: 0.0, trial_id: 0, seed: 9 };
//! let out = run_trial(&cfg, &spec, true).unwrap();
//! assert_eq!(out.record.steps as usize, out.trace.as_ref().unwrap().len());
//! assert!(out.estimates.is_empty()); // fixed0 has no estimator
//! ```

use crate::config::{Config, ConfigError};
use crate::record::{EstimatePoint, TrialOutput, TrialRecord, TrialSpec};
use crate::trace::TraceRow;
use merge_planner::driver::Theta;
use merge_planner::model::MergeObs;
use merge_planner::strategy::Agent;
use sumo_world::network::{LaneShape, lane_shapes};
use sumo_world::{SumoWorld, SumoWorldSetup};
use traffic::config::{TrafficConfig, WorldKind};
use traffic::metrics::Termination;
use traffic::rng::TrialStreams;
use traffic::sim::Sim;
use traffic::world::World;

/// Why a trial could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrialError {
    /// The configuration is unusable.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The trial's parameters are unusable (e.g. a true c outside [0, 1]).
    #[error("trial {trial_id}: {source}")]
    Spec {
        /// The trial.
        trial_id: u64,
        /// What the world rejected.
        source: traffic::error::TrafficConfigError,
    },
    /// The world cannot run trials here (for SUMO: not installed; the message says how to
    /// install it).
    #[error("{0}")]
    WorldUnavailable(String),
    /// The world could not run the trial (for SUMO: missing, died, hung, refused a command,
    /// or a setting it cannot run; the message says which).
    #[error("trial {trial_id}: {message}")]
    World {
        /// The trial.
        trial_id: u64,
        /// What went wrong.
        message: String,
    },
}

impl From<merge_planner::config::ConfigError> for TrialError {
    fn from(e: merge_planner::config::ConfigError) -> Self {
        TrialError::Config(e.into())
    }
}

/// Checks that the world of `cfg` can run trials at all, before the first: for SUMO, that
/// `sumo` and `netconvert` are found and the network builds (the error says how to install
/// SUMO); the built-in world always can.
pub fn check_world(cfg: &Config) -> Result<(), TrialError> {
    if cfg.world.kind != WorldKind::Sumo {
        return Ok(());
    }
    let tc = TrafficConfig {
        scenario: cfg.scenario,
        world: cfg.world,
        reward: cfg.reward,
    };
    let section = cfg.sumo.clone().unwrap_or_default();
    SumoWorldSetup::new(&tc, &section)
        .and_then(|s| s.preflight())
        .map_err(|e| TrialError::WorldUnavailable(e.to_string()))
}

/// The lanes of the road the world of `cfg` drives when it is SUMO's (`world.kind = "sumo"`):
/// the on-ramp's main lane, ramp and acceleration lane as netconvert builds them from the
/// configuration ([`sumo_world::network::lane_shapes`]), without SUMO, for drawing a trial's
/// replay. `None` for the built-in world, whose road is [`traffic::road::Road`], and for a
/// road that does not validate.
///
/// ```
/// use mergeplan::config::Config;
/// use traffic::config::WorldKind;
/// let mut cfg = Config::default();
/// assert!(mergeplan::trial::sumo_lanes(&cfg).is_none());
/// cfg.world.kind = WorldKind::Sumo;
/// let lanes = mergeplan::trial::sumo_lanes(&cfg).unwrap();
/// assert!(lanes.iter().any(|l| l.name == "acceleration lane"));
/// ```
pub fn sumo_lanes(cfg: &Config) -> Option<Vec<LaneShape>> {
    if cfg.world.kind != WorldKind::Sumo {
        return None;
    }
    let section = cfg.sumo.clone().unwrap_or_default();
    lane_shapes(&cfg.scenario, &section, cfg.world.max_time).ok()
}

/// Everything one trial produced.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialOutcome {
    /// The summary row.
    pub record: TrialRecord,
    /// The cooperation estimate at each planner step (`learned` only).
    pub estimates: Vec<EstimatePoint>,
    /// One row per planner step, when asked for.
    pub trace: Option<Vec<TraceRow>>,
    /// Degenerate-weight recoveries of the estimator.
    pub filter_recoveries: u64,
    /// Why the trial ended.
    pub termination: Option<Termination>,
    /// Simulated time at the end of the trial, s.
    pub end_time: f64,
    /// The world's warnings ([`Sim::warnings`]).
    pub warnings: Vec<String>,
}

/// The median and maximum of `xs` (0, 0 when empty); sorts `xs`.
fn median_max(xs: &mut [f64]) -> (f64, f64) {
    if xs.is_empty() {
        return (0.0, 0.0);
    }
    xs.sort_unstable_by(f64::total_cmp);
    let n = xs.len();
    let med = if n % 2 == 1 {
        xs[n / 2]
    } else {
        0.5 * (xs[n / 2 - 1] + xs[n / 2])
    };
    (med, xs[n - 1])
}

/// Runs one trial in the world of `world.kind`. With `want_trace` the outcome carries one
/// [`TraceRow`] per planner step. Same configuration and spec give the same outcome bit for
/// bit, except the planning times (wall clock) unless a time budget is set.
pub fn run_trial(
    cfg: &Config,
    spec: &TrialSpec,
    want_trace: bool,
) -> Result<TrialOutcome, TrialError> {
    cfg.validate()?;
    let tc = TrafficConfig {
        scenario: cfg.scenario,
        world: cfg.world,
        reward: cfg.reward,
    };
    match cfg.world.kind {
        WorldKind::Builtin => {
            let world =
                World::new(&tc, spec.c_true, spec.seed).map_err(|source| TrialError::Spec {
                    trial_id: spec.trial_id,
                    source,
                })?;
            run_in(cfg, spec, world, want_trace)
        }
        WorldKind::Sumo => {
            let fail = |e: sumo_world::Error| TrialError::World {
                trial_id: spec.trial_id,
                message: e.to_string(),
            };
            let section = cfg.sumo.clone().unwrap_or_default();
            let setup = SumoWorldSetup::new(&tc, &section).map_err(fail)?;
            sumo_world::with_thread_session(setup.work_dir(), |session| {
                let world =
                    SumoWorld::new(session, &setup, spec.c_true, spec.seed).map_err(fail)?;
                run_in(cfg, spec, world, want_trace)
            })
            .map_err(fail)?
        }
    }
}

/// Runs one trial of `spec` in `world` (built for it: its c and seed), with the agent of
/// `cfg`.
pub fn run_in<W: Sim>(
    cfg: &Config,
    spec: &TrialSpec,
    mut world: W,
    want_trace: bool,
) -> Result<TrialOutcome, TrialError> {
    let mut rng = TrialStreams::new(spec.seed).strategy;
    // T's IDM parameters as the world reports them; its yield reaction is C-IDM's (onset
    // and strength infinite), which is what oracle_full plans with.
    let gt = world.ground_truth();
    let theta_true = Theta {
        v0: gt.desired_speed,
        time_headway: gt.time_headway,
        a_max: gt.accel,
        b_comf: gt.decel,
        onset_time: f64::INFINITY,
        strength: f64::INFINITY,
    };
    let mut agent = Agent::with_truth(&cfg.agent(), spec.strategy, spec.c_true, Some(theta_true))?;
    let truth: [f64; merge_planner::driver::N_THETA] = std::array::from_fn(|i| theta_true.get(i));

    let max_steps = (cfg.world.max_time / cfg.world.planner_dt).ceil() as usize + 1;
    let mut estimates = Vec::new();
    let mut plan_ms = Vec::with_capacity(max_steps);
    let mut iterations = 0u64;
    let mut trace = want_trace.then(|| Vec::with_capacity(max_steps));

    while !world.is_done() {
        let obs_w = *world.observation();
        let obs = MergeObs::from(&obs_w);
        let time = obs_w.time;
        agent.observe_ego_lane(obs_w.ego_accel_lane);
        if let Some(c) = world.cooperation_now() {
            agent.know_cooperation(c);
        }
        let mut d = agent.act(&obs, &mut rng);
        if let Some(p) = d.driver.as_mut() {
            p.truth = truth;
        }
        if let Some(e) = d.estimate {
            estimates.push(EstimatePoint {
                time,
                mean: e.mean,
                q05: e.q05,
                q95: e.q95,
                driver: d.driver,
            });
        }
        if d.planned {
            plan_ms.push(d.plan_ms);
            iterations += d.iterations;
        }
        let snap = *world.snapshot();
        let c_now = world.cooperation_now().unwrap_or(spec.c_true);
        let step = world
            .step_planner(d.command)
            .map_err(|e| TrialError::World {
                trial_id: spec.trial_id,
                message: e.to_string(),
            })?;
        if let Some(rows) = trace.as_mut() {
            rows.push(TraceRow::new(&snap, c_now, &obs, &d, step.reward));
        }
    }

    let m = world.metrics();
    let truth = world.ground_truth();
    let planned = plan_ms.len();
    let (plan_ms_median, plan_ms_max) = median_max(&mut plan_ms);
    let record = TrialRecord {
        strategy: spec.strategy,
        c_true: spec.c_true,
        trial_id: spec.trial_id,
        seed: spec.seed,
        close_approach: m.close_approach,
        close_approach_time: m.first_close_approach_time,
        hard_brake: m.hard_brake,
        hard_brake_time: m.first_hard_brake_time,
        failed_merge: m.failed_merge,
        collision: m.collision.is_some(),
        collision_with: m
            .collision
            .map(|c| format!("{}-{}", c.first.name(), c.second.name())),
        min_ttc: m.min_ttc,
        min_ttc_projected_all: m.min_ttc_projected_all,
        time_to_merge: m.time_to_merge,
        discounted_return: m.discounted_return,
        undiscounted_return: m.undiscounted_return,
        max_abs_accel: m.max_abs_accel,
        max_abs_jerk: m.max_abs_jerk,
        final_c_estimate: estimates.last().map(|e| e.mean),
        plan_ms_median,
        plan_ms_max,
        iterations_mean: if planned > 0 {
            iterations as f64 / planned as f64
        } else {
            0.0
        },
        steps: m.planner_steps as u32,
        // The world's ground truth of the trailing driver.
        driver: truth.name,
        driver_model: Some(truth.model),
        driver_coop: Some(truth.cooperation),
        driver_v0: Some(truth.desired_speed),
        driver_accel: Some(truth.accel),
        driver_decel: Some(truth.decel),
        driver_tau: Some(truth.time_headway),
        driver_min_gap: Some(truth.min_gap),
        driver_sigma: truth.sigma,
        driver_speed_factor: truth.speed_factor,
        gave_way: truth.gave_way,
        speed_loss: truth.speed_loss,
        behaviour_changed: truth.behaviour_changed,
        switch_speed_difference: truth.switch_speed_difference,
        lane_change_time: truth.lane_change_time,
        world_warnings: world.warnings().len() as u32,
        switch_time: truth.switch_time,
        switches: truth.switches,
    };
    Ok(TrialOutcome {
        record,
        estimates,
        trace,
        filter_recoveries: agent.filter_recoveries(),
        termination: world.termination(),
        end_time: world.time(),
        warnings: world.warnings().to_vec(),
    })
}

impl From<TrialOutcome> for TrialOutput {
    fn from(o: TrialOutcome) -> Self {
        TrialOutput {
            record: o.record,
            estimates: o.estimates,
            warnings: o.warnings,
        }
    }
}

/// The trial function of the experiment runner: [`run_trial`] without the trace.
///
/// ```
/// use mergeplan::config::Config;
/// use mergeplan::record::{StrategyName, TrialSpec};
/// let mut cfg = Config::default();
/// cfg.planner.search.max_queries = Some(20);
/// let spec = TrialSpec { strategy: StrategyName::Sidm, c_true: 0.0, trial_id: 0, seed: 1 };
/// let out = mergeplan::trial::experiment_trial(&cfg, &spec).unwrap();
/// assert_eq!(out.record.strategy, StrategyName::Sidm);
/// ```
pub fn experiment_trial(cfg: &Config, spec: &TrialSpec) -> Result<TrialOutput, TrialError> {
    run_trial(cfg, spec, false).map(Into::into)
}
