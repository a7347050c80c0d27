//! The problem interface: a generative POMDP and, separately, its observation likelihood.

use rand::{Rng, RngExt};

/// One generative transition: the next state, the observation emitted on arriving there and
/// the reward collected on the way.
#[derive(Clone, Debug, PartialEq)]
pub struct Step<S, O> {
    /// s' ~ T(. | s, a)
    pub state: S,
    /// o ~ Z(. | s, a, s')
    pub obs: O,
    /// r(s, a, s')
    pub reward: f64,
}

/// A partially observable Markov decision process given as a generative model.
///
/// This is all that Monte Carlo planners such as POMCP need: a way to sample an initial
/// state and to sample `(s', o, r)` from `(s, a)`. Belief updaters that weight particles and
/// observation-widening planners (POMCPOW) additionally need [`ObservationModel`].
///
/// Actions come as a finite list ([`Pomdp::actions`]); problems with continuous actions
/// return a representative finite set there and override [`Pomdp::sample_action`], which
/// planners with action progressive widening call.
///
/// # Example
/// ```
/// use pomdp::{Pomdp, Step};
/// use rand::{Rng, RngExt, SeedableRng};
///
/// /// A coin that is heads with probability 0.7; guessing right pays 1.
/// struct Coin;
/// impl Pomdp for Coin {
///     type State = bool;
///     type Action = bool;
///     type Obs = ();
///     fn discount(&self) -> f64 { 0.9 }
///     fn initial_state<R: Rng + ?Sized>(&self, rng: &mut R) -> bool { rng.random_bool(0.7) }
///     fn step<R: Rng + ?Sized>(&self, s: &bool, a: &bool, rng: &mut R) -> Step<bool, ()> {
///         let reward = if a == s { 1.0 } else { 0.0 };
///         Step { state: rng.random_bool(0.7), obs: (), reward }
///     }
///     fn actions(&self) -> &[bool] { &[true, false] }
/// }
///
/// let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
/// let s = Coin.initial_state(&mut rng);
/// let step = Coin.step(&s, &true, &mut rng);
/// assert!(step.reward == 0.0 || step.reward == 1.0);
/// ```
pub trait Pomdp {
    /// Full (hidden) state.
    type State: Clone;
    /// Action.
    type Action: Clone;
    /// Observation.
    type Obs: Clone;

    /// Discount factor gamma in (0, 1].
    fn discount(&self) -> f64;

    /// Draws a state from the initial state distribution b0.
    fn initial_state<R: Rng + ?Sized>(&self, rng: &mut R) -> Self::State;

    /// Samples `(s', o, r)` given `(s, a)`.
    fn step<R: Rng + ?Sized>(
        &self,
        s: &Self::State,
        a: &Self::Action,
        rng: &mut R,
    ) -> Step<Self::State, Self::Obs>;

    /// [`Pomdp::step`] for a caller that may not need the observation: `(s', r)` as `step`
    /// draws them and, when `observe` is true, `o ~ Z(. | s, a, s')`; when false, `obs` is
    /// `None`. The default runs `step` and drops the observation. A model whose observation
    /// is drawn after the state (from `s'`) overrides it to skip that draw, and then must
    /// give, with `observe` true, exactly what `step` gives from the same random stream.
    /// POMCPOW calls it: once an action node is fully widened, the observation of a new
    /// transition is never used.
    #[inline]
    fn step_observing<R: Rng + ?Sized>(
        &self,
        s: &Self::State,
        a: &Self::Action,
        observe: bool,
        rng: &mut R,
    ) -> Step<Self::State, Option<Self::Obs>> {
        let step = self.step(s, a, rng);
        Step {
            state: step.state,
            obs: observe.then_some(step.obs),
            reward: step.reward,
        }
    }

    /// True when no further reward can be collected from `s`.
    fn is_terminal(&self, _s: &Self::State) -> bool {
        false
    }

    /// The finite action set (or a representative finite subset of a continuous one).
    fn actions(&self) -> &[Self::Action];

    /// Samples an action, used by action progressive widening. The default draws uniformly
    /// from [`Pomdp::actions`].
    fn sample_action<R: Rng + ?Sized>(&self, rng: &mut R) -> Self::Action {
        let acts = self.actions();
        acts[rng.random_range(0..acts.len())].clone()
    }
}

/// The observation likelihood `Z(o | s, a, s')` of a [`Pomdp`].
///
/// Values are probabilities for discrete observations and densities for continuous ones;
/// only ratios between states matter to the algorithms that use it. Must be finite and
/// non-negative.
pub trait ObservationModel: Pomdp {
    /// Likelihood of observing `o` after taking `a` in `s` and arriving in `sp`.
    fn obs_likelihood(
        &self,
        s: &Self::State,
        a: &Self::Action,
        sp: &Self::State,
        o: &Self::Obs,
    ) -> f64;
}

/// Anything planners can draw root states from.
pub trait Belief<S> {
    /// Draws one state from the belief.
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> S;
}

/// A belief updater: keeps a belief over the hidden state as actions and observations arrive.
///
/// The update works in place so that a filter can reuse its buffers and not allocate once
/// warmed up.
pub trait Updater<M: Pomdp> {
    /// The belief representation this updater maintains.
    type Belief;

    /// The belief before any observation.
    fn initial_belief<R: Rng + ?Sized>(&mut self, model: &M, rng: &mut R) -> Self::Belief;

    /// Conditions `belief` on having taken `a` and then observed `o`.
    fn update<R: Rng + ?Sized>(
        &mut self,
        model: &M,
        belief: &mut Self::Belief,
        a: &M::Action,
        o: &M::Obs,
        rng: &mut R,
    );
}

/// An online planner: maps the current belief to an action (and a record of how it got there).
pub trait Planner<M: Pomdp, B> {
    /// Diagnostic record of one planning call (iterations, time, root statistics, ...).
    type Info;

    /// Chooses an action for `belief`. All randomness comes from `rng`, so the same seed
    /// gives the same action.
    fn plan<R: Rng + ?Sized>(
        &mut self,
        model: &M,
        belief: &B,
        rng: &mut R,
    ) -> (M::Action, Self::Info);
}

/// A state-feedback policy, used for rollouts inside planners and as a baseline.
pub trait Policy<M: Pomdp> {
    /// Action to take in (fully known) state `s`.
    fn action<R: Rng + ?Sized>(&self, model: &M, s: &M::State, rng: &mut R) -> M::Action;
}

/// The uniformly random policy over [`Pomdp::actions`] (through [`Pomdp::sample_action`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct RandomPolicy;

impl<M: Pomdp> Policy<M> for RandomPolicy {
    fn action<R: Rng + ?Sized>(&self, model: &M, _s: &M::State, rng: &mut R) -> M::Action {
        model.sample_action(rng)
    }
}
