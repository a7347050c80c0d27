//! The bookkeeping of one trial that every world does alike, whatever moves its vehicles
//! ([`crate::world::World`] here, the SUMO world elsewhere): an [`Episode`] owns the metrics
//! recorder, the step count and its limit, the termination, whether a planner step is open
//! and the last observation; a world builds its snapshots (collisions included, detected its
//! own way) and hands each to the episode, which records it, decides by [`termination`]
//! whether the trial has ended and closes planner steps with the paper's reward. Kept in one
//! place so that a rule of the trial (when it ends, what a step's reward is, when the
//! observation is taken) cannot differ between worlds.

use crate::accel_lane::AccelerationLane;
use crate::config::{TrafficConfig, WorldConfig};
use crate::metrics::{MetricsRecorder, Termination, TrialMetrics};
use crate::sensor::{Observation, ObservedVehicle};
use crate::sim::StepResult;
use crate::snapshot::Snapshot;

/// The world steps of a trial of `max_time` at steps of `dt` (at least one).
pub fn step_limit(max_time: f64, dt: f64) -> u64 {
    (max_time / dt).round().max(1.0) as u64
}

/// Whether the interaction of a trial is over: the ego has been in T's lane (since
/// [`TrialMetrics::ttc_window_start`]) for `world.observe_after_merge` and is at least
/// `world.end_past_merge` past the merge point at `time`. One rule for every world, so
/// that a trial measures T's reaction to the ego in its lane wherever it runs.
pub fn interaction_over(w: &WorldConfig, m: &TrialMetrics, ego_s: f64, time: f64) -> bool {
    // Half a world step of slack: times are step counts times dt.
    ego_s >= w.end_past_merge
        && m.ttc_window_start
            .is_some_and(|t0| time - t0 >= w.observe_after_merge - 0.5 * w.dt)
}

/// Why a trial in state `s` after `steps` of its `max_steps` world steps ends, with the
/// metrics `m` recorded up to and including `s`; `None` while it runs. A collision comes
/// first (if `world.terminate_on_collision`), then the end of the interaction
/// ([`interaction_over`]), then the step limit.
pub fn termination(
    w: &WorldConfig,
    m: &TrialMetrics,
    s: &Snapshot,
    steps: u64,
    max_steps: u64,
) -> Option<Termination> {
    if s.collision.is_some() && w.terminate_on_collision {
        Some(Termination::Collision)
    } else if interaction_over(w, m, s.ego.s, s.time) {
        Some(Termination::PastMerge)
    } else if steps >= max_steps {
        Some(Termination::TimeLimit)
    } else {
        None
    }
}

/// One trial's bookkeeping, fed by its world: [`Episode::start`] with the initial
/// snapshot, per world step [`Episode::count_world_step`] then [`Episode::after_world_step`],
/// per planner step [`Episode::finish_planner_step`].
///
/// # Example
/// ```
/// use traffic::config::TrafficConfig;
/// use traffic::episode::Episode;
/// use traffic::metrics::Termination;
/// use traffic::world::World;
/// let cfg = TrafficConfig::default();
/// let w = World::new(&cfg, 0.0, 1).unwrap();
/// let s = *w.snapshot();
/// let mut ep = Episode::new(&cfg, 1, None);
/// assert_eq!(ep.start(&cfg, &s, || *w.observation()), None);
/// assert_eq!(ep.count_world_step(), 1);
/// // A limit of one step: the first ends the trial.
/// assert_eq!(ep.after_world_step(&cfg, &s, &s), Some(Termination::TimeLimit));
/// let r = ep.finish_planner_step(&cfg, &s, || *w.observation());
/// assert_eq!(r.termination, Some(Termination::TimeLimit));
/// // No world step since: reward 0, and no observation is taken.
/// assert_eq!(ep.finish_planner_step(&cfg, &s, || unreachable!()).reward, 0.0);
/// assert_eq!(ep.metrics().planner_steps, 1);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Episode {
    recorder: MetricsRecorder,
    steps: u64,
    max_steps: u64,
    done: Option<Termination>,
    pending: bool,
    observation: Observation,
}

impl Episode {
    /// The bookkeeping of a trial of `cfg` that ends after at most `max_steps` world steps
    /// ([`step_limit`]), on a road with `acceleration_lane` beside T's lane if any
    /// ([`MetricsRecorder::with_acceleration_lane`]). Its observation is a placeholder until
    /// [`Episode::start`].
    pub fn new(
        cfg: &TrafficConfig,
        max_steps: u64,
        acceleration_lane: Option<AccelerationLane>,
    ) -> Self {
        let recorder = MetricsRecorder::new(
            cfg.world.safety.d_safety,
            cfg.world.safety.b_hard,
            cfg.reward.discount,
            cfg.scenario.vehicle.length,
            cfg.scenario.vehicle.width,
        );
        let nowhere = ObservedVehicle {
            s: 0.0,
            x: 0.0,
            y: 0.0,
            heading: 0.0,
            v: 0.0,
        };
        Self {
            recorder: match acceleration_lane {
                Some(l) => recorder.with_acceleration_lane(l),
                None => recorder,
            },
            steps: 0,
            max_steps,
            done: None,
            pending: false,
            observation: Observation {
                time: 0.0,
                ego: nowhere,
                ego_accel: 0.0,
                ego_accel_cmd: 0.0,
                trailing: nowhere,
                lead: nowhere,
                ego_accel_lane: None,
            },
        }
    }

    /// Records the initial snapshot `first`, checks whether the trial is over already, then
    /// takes the first observation by `observe`. Returns the termination if the trial ended
    /// here.
    pub fn start(
        &mut self,
        cfg: &TrafficConfig,
        first: &Snapshot,
        observe: impl FnOnce() -> Observation,
    ) -> Option<Termination> {
        self.recorder.record_initial(first);
        let ended = self.check_termination(&cfg.world, first);
        self.observation = observe();
        ended
    }

    /// Counts a world step about to be reported and opens a planner step; returns the
    /// number of world steps so far, this one included (the step's time is that times the
    /// step length). Called before the step's snapshot exists, because a world needs the
    /// count to build it.
    pub fn count_world_step(&mut self) -> u64 {
        self.steps += 1;
        self.pending = true;
        self.steps
    }

    /// Records the world step from `prev` to `next` (whose collision the world has filled
    /// in) and checks whether the trial ended with it. Returns the termination if it ended
    /// here (not if it had ended before).
    pub fn after_world_step(
        &mut self,
        cfg: &TrafficConfig,
        prev: &Snapshot,
        next: &Snapshot,
    ) -> Option<Termination> {
        self.recorder.record_step(prev, next);
        self.check_termination(&cfg.world, next)
    }

    fn check_termination(&mut self, w: &WorldConfig, s: &Snapshot) -> Option<Termination> {
        if self.done.is_some() {
            return None;
        }
        let t = termination(w, self.recorder.metrics(), s, self.steps, self.max_steps)?;
        self.done = Some(t);
        self.recorder.record_termination(t);
        Some(t)
    }

    /// Closes a planner step in state `reached`: records the paper's reward of it, then takes
    /// the observation by `observe`. Without world steps since the last call it only returns
    /// the last observation with reward 0 (and does not call `observe`, whose sensor draws
    /// must not happen then).
    pub fn finish_planner_step(
        &mut self,
        cfg: &TrafficConfig,
        reached: &Snapshot,
        observe: impl FnOnce() -> Observation,
    ) -> StepResult {
        if !self.pending {
            return StepResult {
                observation: self.observation,
                reward: 0.0,
                termination: self.done,
            };
        }
        self.pending = false;
        let (e, d) = (&reached.ego, reached.distance_et);
        let reward = cfg.reward.reward(e.v, e.a, d, cfg.scenario.ego.v_ref);
        self.recorder.record_reward(reward);
        self.observation = observe();
        StepResult {
            observation: self.observation,
            reward,
            termination: self.done,
        }
    }

    /// World steps so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The latest observation (taken at the start and at the end of each planner step).
    pub fn observation(&self) -> &Observation {
        &self.observation
    }

    /// The metrics so far.
    pub fn metrics(&self) -> &TrialMetrics {
        self.recorder.metrics()
    }

    /// Why the trial ended, `None` while it runs.
    pub fn termination(&self) -> Option<Termination> {
        self.done
    }

    /// True once the trial has ended.
    pub fn is_done(&self) -> bool {
        self.done.is_some()
    }
}
