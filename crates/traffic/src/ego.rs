//! Simple ego drivers that need no planner: constant speed, a constant-jerk ramp, IDM and
//! stochastic IDM (the paper's SIDM baseline). They act on the observation, like any
//! strategy, and return the [`EgoCommand`] for the next planner step.
//!
//! The IDM/SIDM ego follows the first vehicle ahead of its projection on the main lane
//! ([`SceneModel::ego_leader`]) with the ego's own IDM (`scenario.ego.idm`, v0 = v_ref); it
//! does not reason about T's cooperation. SIDM adds the Euler-Maruyama noise of
//! [`crate::sidm`] over the planner step `h`, commanded as the held acceleration
//! `a_IDM + dv_noise / h`.

use rand::Rng;

use crate::config::EgoConfig;
use crate::scene::SceneModel;
use crate::sensor::Observation;
use crate::sidm::NoiseState;
use crate::sim::EgoCommand;

/// A simple ego driver.
///
/// # Example
/// ```
/// use traffic::config::TrafficConfig;
/// use traffic::ego::SimpleEgo;
/// use traffic::rng::TrialStreams;
/// use traffic::world::World;
/// let cfg = TrafficConfig::default();
/// let mut world = World::new(&cfg, 1.0, 3).unwrap();
/// let mut rng = TrialStreams::new(3).strategy;
/// let mut ego = SimpleEgo::Idm;
/// while !world.is_done() {
///     let cmd = ego.command(world.observation(), world.model(), &cfg.scenario.ego, 0.2, &mut rng);
///     world.step_planner(cmd);
/// }
/// assert!(world.metrics().time_to_merge.is_some());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SimpleEgo {
    /// Commanded acceleration 0 (the ego keeps its speed, lag aside).
    ConstantSpeed,
    /// Jerk `jerk` until time `until`, then 0 (the acceleration reached is held).
    ConstantJerk {
        /// Jerk in m/s^3.
        jerk: f64,
        /// End of the ramp in s.
        until: f64,
    },
    /// Jerk `jerk` for `half` seconds, then `-jerk` for `half` (the acceleration returns
    /// to its start value), then 0: a speed change of `jerk * half^2`.
    JerkPulse {
        /// Jerk of the first half in m/s^3.
        jerk: f64,
        /// Duration of each half in s.
        half: f64,
    },
    /// IDM toward the first vehicle ahead of the ego's projection.
    Idm,
    /// IDM plus acceleration noise (SIDM).
    Sidm(NoiseState),
}

impl SimpleEgo {
    /// The command for the next planner step of length `h` given observation `obs`.
    /// Only [`SimpleEgo::Sidm`] draws from `rng` (one normal draw per call).
    pub fn command<R: Rng + ?Sized>(
        &mut self,
        obs: &Observation,
        model: &SceneModel,
        ego: &EgoConfig,
        h: f64,
        rng: &mut R,
    ) -> EgoCommand {
        match self {
            SimpleEgo::ConstantSpeed => EgoCommand::Accel(0.0),
            SimpleEgo::ConstantJerk { jerk, until } => {
                EgoCommand::Jerk(if obs.time + 1e-9 < *until { *jerk } else { 0.0 })
            }
            SimpleEgo::JerkPulse { jerk, half } => EgoCommand::Jerk(if obs.time + 1e-9 < *half {
                *jerk
            } else if obs.time + 1e-9 < 2.0 * *half {
                -*jerk
            } else {
                0.0
            }),
            SimpleEgo::Idm | SimpleEgo::Sidm(_) => {
                let sc = obs.to_scene();
                let leader = model.ego_leader(&sc);
                let a = ego.idm.accel(sc.ego.v, leader);
                match self {
                    SimpleEgo::Sidm(noise) => {
                        let active = leader.is_none_or(|l| l.gap >= ego.idm.s0);
                        EgoCommand::Accel(noise.noisy_accel(&ego.sidm, a, h, active, rng))
                    }
                    _ => EgoCommand::Accel(a),
                }
            }
        }
    }
}
