//! The world interface: what a trial loop needs of any merge world, so that the same loop
//! (and the same strategies, metrics and traces) runs in this crate's [`crate::world::World`]
//! or in another simulator (the SUMO world of the `sumo-world` crate).
//!
//! A world is built for one trial (true cooperation level, trial seed) by its own
//! constructor, which this trait leaves open: worlds need different things to start (the
//! built-in world only the configuration; an external simulator its process). From then on
//! the loop *observes* ([`Sim::observation`]), *acts* and *steps*
//! ([`Sim::step_planner`] with an [`EgoCommand`]: one planner step made of the world's own
//! sub-steps), reads the true state ([`Sim::snapshot`]) for its trace and the *metrics*
//! ([`Sim::metrics`], recorded from snapshots by [`crate::metrics::MetricsRecorder`]), until
//! [`Sim::is_done`]. What the world knows of the trailing driver (the truth a planner does
//! not see) comes from [`Sim::ground_truth`].
//!
//! The planner's model, the road it assumes and the driver the built-in world draws are
//! internals of each world and not part of the interface.
//!
//! Observations and snapshots hold three vehicles (ego, trailing, lead), the merge of the
//! paper; a world with more traffic reports the two that matter to the merge and keeps the
//! others to itself.

use crate::metrics::{Termination, TrialMetrics};
use crate::sensor::Observation;
use crate::snapshot::Snapshot;

/// What the ego strategy commands for the next step(s). A NaN command is treated as zero
/// jerk (`Jerk`) or as holding the current commanded acceleration (`Accel`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EgoCommand {
    /// Jerk in m/s^3 (clamped to the ego's jerk limits): the planner's action.
    Jerk(f64),
    /// Commanded acceleration in m/s^2 (clamped to the ego's acceleration limits), for
    /// drivers such as the SIDM ego.
    Accel(f64),
}

/// Result of one planner step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepResult {
    /// The observation at the end of the step.
    pub observation: Observation,
    /// The paper's reward of the state reached.
    pub reward: f64,
    /// Set once the trial has ended.
    pub termination: Option<Termination>,
}

/// What the world knows of the trailing driver of one trial: its model and parameters, and
/// (where the world can tell) whether it actually gave way to the ego. Units: m, s, m/s,
/// m/s^2.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DriverTruth {
    /// The driver's name in its population (`None`: the world has no population).
    pub name: Option<String>,
    /// Its car-following model (`C-IDM` in the built-in world; SUMO's `carFollowModel`).
    pub model: String,
    /// Its cooperation: c of C-IDM, or SUMO's `lcCooperative`.
    pub cooperation: f64,
    /// Desired speed (IDM's v0; in SUMO the maximum speed it drives on the main lane).
    pub desired_speed: f64,
    /// Maximum acceleration (IDM's a).
    pub accel: f64,
    /// Comfortable deceleration (IDM's b; SUMO's `decel`).
    pub decel: f64,
    /// Desired time headway (IDM's T; SUMO's `tau`).
    pub time_headway: f64,
    /// Gap at standstill (IDM's s0; SUMO's `minGap`).
    pub min_gap: f64,
    /// Driver imperfection (SUMO's `sigma`; `None` where the model has none).
    pub sigma: Option<f64>,
    /// Speed factor on the lane's speed limit (SUMO), if any.
    pub speed_factor: Option<f64>,
    /// The driver gave way: its speed fell more than a threshold below the same trial
    /// replayed without the ego (`None`: the world does not replay).
    pub gave_way: Option<bool>,
    /// The largest speed loss against that replay, m/s (`None`: no replay).
    pub speed_loss: Option<f64>,
    /// When the ego changed onto the main lane, if the world has a lane change (`None`:
    /// it did not, or the world's merge is by geometry at s = 0).
    pub lane_change_time: Option<f64>,
    /// When the driver changed its mind (its cooperation switched), if it did; `cooperation`
    /// is then the value at the end of the trial.
    pub switch_time: Option<f64>,
    /// How many times the driver's cooperation switched (0 without a switch).
    pub switches: u32,
    /// The switch changed what the driver did: its speed differs by more than a threshold,
    /// at some step after the first switch, from the same trial run without the switch with
    /// the ego under the same commands (`None`: no switch, or the world does not run that
    /// counterfactual).
    pub behaviour_changed: Option<bool>,
    /// The largest difference of the driver's speed between the trial and that run without
    /// the switch, m/s (`None` as for `behaviour_changed`).
    pub switch_speed_difference: Option<f64>,
}

/// A merge world as the trial loop drives it.
///
/// `step_planner` is fallible because a world may live in another process that can die or
/// hang; the built-in world never fails ([`std::convert::Infallible`]).
///
/// # Example
/// ```
/// use traffic::config::TrafficConfig;
/// use traffic::sim::{EgoCommand, Sim};
/// use traffic::world::World;
///
/// /// Drives any world at zero jerk to its end.
/// fn drive<W: Sim>(mut w: W) -> Result<f64, W::Error> {
///     while !w.is_done() {
///         w.step_planner(EgoCommand::Jerk(0.0))?;
///     }
///     Ok(w.metrics().min_distance)
/// }
/// let w = World::new(&TrafficConfig::default(), 0.0, 1).unwrap();
/// assert!(drive(w).unwrap() > 0.0);
/// ```
pub trait Sim {
    /// Why a step failed.
    type Error: std::error::Error + Send + Sync + 'static;

    /// The latest observation (taken at the start and after each planner step).
    fn observation(&self) -> &Observation;

    /// The true state now.
    fn snapshot(&self) -> &Snapshot;

    /// One planner step holding `cmd` (the world's sub-steps, fewer if the trial ends
    /// inside). Once the trial has ended it returns the last observation with reward 0.
    fn step_planner(&mut self, cmd: EgoCommand) -> Result<StepResult, Self::Error>;

    /// The metrics so far.
    fn metrics(&self) -> &TrialMetrics;

    /// True once the trial has ended.
    fn is_done(&self) -> bool;

    /// Why the trial ended, `None` while it runs.
    fn termination(&self) -> Option<Termination>;

    /// Simulated time now, s.
    fn time(&self) -> f64;

    /// What the world knows of the trailing driver.
    fn ground_truth(&self) -> DriverTruth;

    /// T's cooperation now, where the world can change it during a trial (a driver who
    /// changes its mind); `None` where it stays the trial's c.
    fn cooperation_now(&self) -> Option<f64> {
        None
    }

    /// What the world's simulator warned of during the trial, one message each (SUMO's
    /// warnings, such as a vehicle type it corrected); none from the built-in world. Read
    /// once the trial has ended.
    fn warnings(&self) -> &[String] {
        &[]
    }
}
