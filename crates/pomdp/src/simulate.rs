//! The simulation loop: a true state evolves under the model, the agent sees only
//! observations, updates its belief and plans each step.

use crate::model::{Planner, Pomdp, Updater};
use rand::Rng;

/// One step of a simulated episode.
#[derive(Clone, Debug)]
pub struct HistoryStep<S, A, O, I> {
    /// True state before the action.
    pub state: S,
    /// Action the planner chose.
    pub action: A,
    /// Observation received after the action.
    pub obs: O,
    /// Reward received.
    pub reward: f64,
    /// The planner's record for this step.
    pub info: I,
}

/// The record of a simulated episode.
#[derive(Clone, Debug)]
pub struct History<S, A, O, I> {
    /// Steps in order.
    pub steps: Vec<HistoryStep<S, A, O, I>>,
    /// State after the last step.
    pub final_state: S,
    /// Sum of gamma^t r_t.
    pub discounted_return: f64,
    /// Sum of r_t.
    pub undiscounted_return: f64,
}

/// Runs one episode of at most `max_steps` steps (stopping early at a terminal state).
///
/// Two random streams keep the world and the agent apart: `world_rng` draws the initial
/// state and the transitions, `agent_rng` drives the updater and planner. With common
/// random numbers, two planners facing the same `world_rng` seed see the same initial state.
pub fn simulate<M, U, P, R1, R2>(
    model: &M,
    updater: &mut U,
    planner: &mut P,
    max_steps: usize,
    world_rng: &mut R1,
    agent_rng: &mut R2,
) -> History<M::State, M::Action, M::Obs, P::Info>
where
    M: Pomdp,
    U: Updater<M>,
    P: Planner<M, U::Belief>,
    R1: Rng + ?Sized,
    R2: Rng + ?Sized,
{
    let mut state = model.initial_state(world_rng);
    let mut belief = updater.initial_belief(model, agent_rng);
    let gamma = model.discount();
    let mut discount = 1.0;
    let mut history = History {
        steps: Vec::with_capacity(max_steps),
        final_state: state.clone(),
        discounted_return: 0.0,
        undiscounted_return: 0.0,
    };
    for _ in 0..max_steps {
        if model.is_terminal(&state) {
            break;
        }
        let (action, info) = planner.plan(model, &belief, agent_rng);
        let step = model.step(&state, &action, world_rng);
        history.discounted_return += discount * step.reward;
        history.undiscounted_return += step.reward;
        discount *= gamma;
        updater.update(model, &mut belief, &action, &step.obs, agent_rng);
        let prev = std::mem::replace(&mut state, step.state);
        history.steps.push(HistoryStep {
            state: prev,
            action,
            obs: step.obs,
            reward: step.reward,
            info,
        });
    }
    history.final_state = state;
    history
}
