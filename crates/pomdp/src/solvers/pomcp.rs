//! POMCP (Silver & Veness 2010): UCT over action-observation histories, with root states
//! drawn from the belief, for problems with a small discrete observation set; optionally the
//! search tree is kept from one real step to the next ([`Pomcp::advance`]) together with the
//! particles that reached the new root (for a [`ParticleSet`](crate::particle::ParticleSet),
//! Silver & Veness's belief).

mod tree;

use super::{
    ActionPrior, ActionStat, Budget, LeafEstimator, NoPrior, PlanInfo, RandomRollout, SearchConfig,
    SolverConfigError, checked_prior, select_final, select_ucb, ucb_log,
};
use crate::model::{Belief, Planner, Pomdp};
use rand::Rng;
use std::time::Instant;
use tree::{CopyStack, Tree};

/// Settings of [`Pomcp`]: the shared [`SearchConfig`] and POMCP's own. Build with struct
/// update syntax from [`Default`].
///
/// ```
/// use pomdp::solvers::{PomcpConfig, SearchConfig};
/// let config = PomcpConfig {
///     search: SearchConfig { exploration: 110.0, max_depth: Some(3), ..Default::default() },
///     keep_particles: true,
///     ..Default::default()
/// };
/// assert_eq!(config.search.max_queries, Some(1000));
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PomcpConfig {
    /// UCB constants, depth cap, budget and final-action rule.
    pub search: SearchConfig,
    /// Whether a node's count `N(h)` starts at the sum of the prior counts `n0` of its
    /// children (see [`ActionPrior`](super::ActionPrior); default false, as in Silver &
    /// Veness's POMCP code: priors only weigh the child's Q). Irrelevant without a prior.
    pub prior_counts_in_parent: bool,
    /// Whether the search records the state of every simulation that reaches a child of the
    /// root (a history one real step ahead), so that after [`Pomcp::advance`] the particles
    /// of the new root are available from [`Pomcp::root_particles`] (default false). These
    /// are samples of the next belief by rejection (Silver & Veness 2010, as in pomdp-py);
    /// recording costs one state clone per simulation.
    pub keep_particles: bool,
    /// pomdp-py's depth convention (default false): a simulation that stays on existing tree
    /// nodes may take one step more than the depth cap, and nodes are created down to depth
    /// `cap` with leaf value 0 there. pomdp-py 1.3.5.1 returns 0 only at depth `> max_depth`
    /// and rolls out to `max_depth`, so with `max_depth = d` its in-tree paths take up to
    /// `d + 1` steps while rollouts end at `d`. Leaf estimates still end at the cap.
    pub extra_tree_step: bool,
}

impl PomcpConfig {
    /// Checks every field against `model` (its discount and action count) and returns the
    /// depth cap.
    pub fn validate<M: Pomdp>(&self, model: &M) -> Result<usize, SolverConfigError> {
        self.search
            .validate(model.discount(), model.actions().len())
    }
}

/// POMCP, the partially observable UCT of Silver & Veness (2010).
///
/// Every node is expanded with all of [`Pomdp::actions`] when it is created (action nodes
/// of a node are consecutive in the tree, so UCB scans a contiguous slice); a new node's
/// value comes from the [`LeafEstimator`] `E` (default [`RandomRollout`]) and its action
/// nodes may start from the counts and values of an [`ActionPrior`] `P` (default
/// [`NoPrior`]).
///
/// Observations need only `PartialEq`: the observation children of an action node sit in a
/// linked list that is scanned linearly, which is the fastest lookup for the handful of
/// distinct observations POMCP is meant for (Tiger: 2, RockSample: 3). For continuous or
/// large observation sets use [`Pomcpow`](super::Pomcpow).
///
/// By default the tree is rebuilt from scratch each call. After a real step,
/// [`Pomcp::advance`] keeps the subtree under the action taken and the observation received
/// (with all its counts and values) and the next [`plan`](Planner::plan) call continues
/// searching it; if that history was never simulated the next call starts afresh. Re-rooting
/// copies the subtree into a second tree of the same type that is then swapped in, the old
/// one becoming the next spare, so both keep their capacity and warmed-up calls do not
/// allocate in the search loop.
///
/// # Example
/// ```
/// use pomdp::solvers::{Pomcp, PomcpConfig, SearchConfig};
/// use pomdp::{Belief, Planner, Pomdp, Step};
/// use rand::{Rng, RngExt, SeedableRng};
///
/// /// Guess a hidden coin (heads w.p. `p`) after optionally peeking at it (cost 0.1,
/// /// the peek shows the true face).
/// struct Peek;
/// impl Pomdp for Peek {
///     type State = bool;
///     type Action = u8; // 0 = peek, 1 = guess heads, 2 = guess tails
///     type Obs = Option<bool>;
///     fn discount(&self) -> f64 { 0.9 }
///     fn initial_state<R: Rng + ?Sized>(&self, rng: &mut R) -> bool { rng.random_bool(0.5) }
///     fn step<R: Rng + ?Sized>(&self, s: &bool, a: &u8, _: &mut R) -> Step<bool, Option<bool>> {
///         match a {
///             0 => Step { state: *s, obs: Some(*s), reward: -0.1 },
///             _ => Step { state: *s, obs: None, reward: if (*a == 1) == *s { 1.0 } else { -1.0 } },
///         }
///     }
///     fn actions(&self) -> &[u8] { &[0, 1, 2] }
/// }
/// struct Uniform;
/// impl Belief<bool> for Uniform {
///     fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> bool { rng.random_bool(0.5) }
/// }
///
/// let search = SearchConfig { max_depth: Some(2), max_queries: Some(5000), ..Default::default() };
/// let mut planner = Pomcp::new(&Peek, PomcpConfig { search, ..Default::default() }).unwrap();
/// let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
/// let (action, info) = planner.plan(&Peek, &Uniform, &mut rng);
/// assert_eq!(action, 0); // peeking (-0.1 + 0.9) beats guessing blind (0)
/// assert_eq!(info.iterations, 5000);
/// ```
pub struct Pomcp<M: Pomdp, E = RandomRollout, P = NoPrior> {
    /// Everything but the two hooks, so that replacing a hook moves one part.
    core: Core<M>,
    estimator: E,
    prior: P,
}

/// The planner without its leaf estimator and action prior.
struct Core<M: Pomdp> {
    config: PomcpConfig,
    /// Derived from `config` and the model when the planner is built.
    depth_cap: usize,
    tree: Tree<M::Obs>,
    /// Path of the current simulation: (history node, action node, reward).
    path: Vec<(u32, u32, f64)>,
    reuse: Reuse<M>,
}

/// What tree reuse needs besides the tree: the re-rooting flag, the particles recorded at the
/// root's children, and the spare tree the kept subtree is copied into.
struct Reuse<M: Pomdp> {
    /// Set by a successful [`Pomcp::advance`]: the next `plan` continues the tree.
    rerooted: bool,
    /// `(child of the root, state)` for every simulation that reached a child of the root
    /// during the last search (only with `keep_particles`).
    particles: Vec<(u32, M::State)>,
    /// The particles of the current root, filled by [`Pomcp::advance`].
    root_particles: Vec<M::State>,
    spare: Tree<M::Obs>,
    stack: CopyStack,
}

/// Statistics of one history node of a [`Pomcp`] tree (see [`Pomcp::node_stats`]).
#[derive(Clone, Debug, PartialEq)]
pub struct NodeStats<A> {
    /// Visit count `N(h)`.
    pub n: u32,
    /// `(action, N(h, a), Q(h, a))` for every action, in [`Pomdp::actions`] order.
    pub actions: Vec<ActionStat<A>>,
}

impl<M: Pomdp> Pomcp<M, RandomRollout, NoPrior> {
    /// A planner with random rollouts and no action prior; errors name the first invalid
    /// field of `config` (checked against `model`'s discount and actions).
    pub fn new(model: &M, config: PomcpConfig) -> Result<Self, SolverConfigError> {
        Self::with_parts(model, config, RandomRollout, NoPrior)
    }
}

impl<M: Pomdp, E, P> Pomcp<M, E, P> {
    /// A planner with the given leaf estimator and action prior.
    pub fn with_parts(
        model: &M,
        config: PomcpConfig,
        estimator: E,
        prior: P,
    ) -> Result<Self, SolverConfigError> {
        let depth_cap = config.validate(model)?;
        Ok(Pomcp {
            core: Core {
                config,
                depth_cap,
                tree: Tree::new(),
                path: Vec::with_capacity(depth_cap.saturating_add(1).min(4096)),
                reuse: Reuse {
                    rerooted: false,
                    particles: Vec::new(),
                    root_particles: Vec::new(),
                    spare: Tree::new(),
                    stack: Vec::new(),
                },
            },
            estimator,
            prior,
        })
    }

    /// Replaces the leaf estimator (a kept tree stays kept).
    pub fn with_estimator<E2>(self, estimator: E2) -> Pomcp<M, E2, P> {
        Pomcp {
            core: self.core,
            estimator,
            prior: self.prior,
        }
    }

    /// Replaces the action prior (a kept tree stays kept).
    pub fn with_prior<P2>(self, prior: P2) -> Pomcp<M, E, P2> {
        Pomcp {
            core: self.core,
            estimator: self.estimator,
            prior,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &PomcpConfig {
        &self.core.config
    }

    /// The depth cap in force (steps per simulation).
    pub fn depth_cap(&self) -> usize {
        self.core.depth_cap
    }

    /// Drops the tree and the particles recorded by the last search.
    fn clear(&mut self) {
        self.core.tree.clear();
        self.core.reuse.rerooted = false;
        self.core.reuse.particles.clear();
    }
}

impl<M, E, P> Pomcp<M, E, P>
where
    M: Pomdp,
    M::Obs: PartialEq,
    E: LeafEstimator<M>,
    P: ActionPrior<M>,
{
    /// Creates the action nodes of history node `h`, asking the prior with state `s`.
    #[inline]
    fn expand(&mut self, model: &M, h: u32, s: &M::State) {
        let prior = &mut self.prior;
        let priors = model
            .actions()
            .iter()
            .map(|a| checked_prior(prior, model, s, a));
        self.core
            .tree
            .expand(h, priors, self.core.config.prior_counts_in_parent);
    }

    /// One simulation from the root with root state `s`.
    #[inline]
    fn simulate<R: Rng + ?Sized>(&mut self, model: &M, s: M::State, rng: &mut R) {
        // Cleared first: the caller counts the path's steps even when nothing is simulated.
        self.core.path.clear();
        if model.is_terminal(&s) {
            return;
        }
        let actions = model.actions();
        let na = actions.len() as u32;
        let gamma = model.discount();
        let config = &self.core.config;
        let (c, offset) = (config.search.exploration, config.search.ucb_log_offset);
        let keep_particles = config.keep_particles;
        let cap = self.core.depth_cap;
        let tree_cap = cap.saturating_add(config.extra_tree_step as usize);

        let mut s = s;
        let mut h = Tree::<M::Obs>::ROOT;
        let mut depth = 0usize;
        let leaf = loop {
            let tree = &self.core.tree;
            let first = tree.node(h).first_action;
            let ln_n = ucb_log(tree.node(h).n, offset);
            let k = select_ucb(
                tree.actions(h, na)
                    .iter()
                    .enumerate()
                    .map(|(i, a)| (i as u32, a.n, a.q)),
                ln_n,
                c,
                rng,
            );
            let an = first + k;
            let step = model.step(&s, &actions[k as usize], rng);
            self.core.path.push((h, an, step.reward));
            depth += 1;
            if depth >= tree_cap || model.is_terminal(&step.state) {
                break 0.0;
            }
            if let Some(child) = self.core.tree.find_child(an, &step.obs) {
                if depth == 1 && keep_particles {
                    self.core.reuse.particles.push((child, step.state.clone()));
                }
                h = child;
                s = step.state;
                continue;
            }
            // New history node: expand it and estimate its value.
            let new = self.core.tree.add_child(an, step.obs, depth);
            self.expand(model, new, &step.state);
            if depth == 1 && keep_particles {
                self.core.reuse.particles.push((new, step.state.clone()));
            }
            if depth >= cap {
                break 0.0; // only with `extra_tree_step`: a node at the cap, no steps left
            }
            break self
                .estimator
                .estimate(model, &step.state, cap - depth, rng);
        };
        self.core.tree.backup(&self.core.path, leaf, gamma);
    }
}

impl<M, E, P> Pomcp<M, E, P>
where
    M: Pomdp,
    M::Action: PartialEq,
    M::Obs: PartialEq,
{
    /// The history node reached from `h` by `action` then `obs`, if it is in the tree.
    fn child(&self, model: &M, h: u32, action: &M::Action, obs: &M::Obs) -> Option<u32> {
        let k = model.actions().iter().position(|a| a == action)? as u32;
        self.core.tree.child(h, k, obs)
    }

    /// Re-roots the tree after a real step: keeps the subtree of the history reached from the
    /// root by `action` and `obs`, with every count and value in it, so that the next
    /// [`plan`](Planner::plan) call continues it. Returns false (and drops the tree, so the
    /// next call starts afresh) when there is no tree or that history was never simulated.
    ///
    /// With [`PomcpConfig::keep_particles`] the states of the last search's simulations that
    /// passed through the new root become [`Pomcp::root_particles`]. Calling `advance` twice
    /// without planning in between descends two levels, the second time without particles
    /// (only the root's children record them).
    ///
    /// # Example
    /// ```
    /// use pomdp::particle::ParticleSet;
    /// use pomdp::problems::{Tiger, TigerAction, TigerObs, TigerState};
    /// use pomdp::solvers::{Pomcp, PomcpConfig, SearchConfig};
    /// use pomdp::Planner;
    /// use rand::SeedableRng;
    ///
    /// let tiger = Tiger::new();
    /// let config = PomcpConfig {
    ///     search: SearchConfig { exploration: 110.0, max_depth: Some(3), ..Default::default() },
    ///     keep_particles: true,
    ///     ..Default::default()
    /// };
    /// let mut planner = Pomcp::new(&tiger, config).unwrap();
    /// let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
    /// let mut belief =
    ///     ParticleSet::new(vec![TigerState::TigerLeft, TigerState::TigerRight]).unwrap();
    /// planner.plan(&tiger, &belief, &mut rng);
    /// // Suppose we listened and heard the tiger on the left.
    /// assert!(planner.advance(&tiger, &TigerAction::Listen, &TigerObs::HearLeft));
    /// assert!(belief.reinvigorate(planner.root_particles(), 1000, &mut rng));
    /// let left = belief.particles().iter().filter(|s| **s == TigerState::TigerLeft).count();
    /// assert!(left > 700); // Bayes: P(tiger left | heard left) = 0.85
    /// let (_, info) = planner.plan(&tiger, &belief, &mut rng);
    /// assert!(info.root_n > 1000); // the kept statistics plus 1000 new simulations
    /// ```
    pub fn advance(&mut self, model: &M, action: &M::Action, obs: &M::Obs) -> bool {
        let Some(child) = self.child(model, Tree::<M::Obs>::ROOT, action, obs) else {
            self.reset();
            return false;
        };
        let Core { tree, reuse, .. } = &mut self.core;
        reuse.root_particles.clear();
        for (h, s) in reuse.particles.drain(..) {
            if h == child {
                reuse.root_particles.push(s);
            }
        }
        let na = model.actions().len() as u32;
        tree.copy_subtree(child, na, &mut reuse.spare, &mut reuse.stack);
        std::mem::swap(tree, &mut reuse.spare);
        reuse.rerooted = true;
        true
    }

    /// Drops the tree and the particles (for instance at the start of a new episode): the
    /// next [`plan`](Planner::plan) call starts afresh. Buffers keep their capacity.
    pub fn reset(&mut self) {
        self.clear();
        self.core.reuse.root_particles.clear();
    }

    /// History and action nodes in the tree now (root included; 0 before the first plan and
    /// after a failed [`Pomcp::advance`] or [`Pomcp::reset`]).
    pub fn node_counts(&self) -> (usize, usize) {
        self.core.tree.counts()
    }

    /// Whether the next [`plan`](Planner::plan) call continues a tree kept by
    /// [`Pomcp::advance`].
    pub fn has_kept_tree(&self) -> bool {
        self.core.reuse.rerooted
    }

    /// The states of the last search's simulations that passed through the current root,
    /// moved there by [`Pomcp::advance`] (empty unless [`PomcpConfig::keep_particles`] is
    /// set, and after a fresh start). Feed them to
    /// [`ParticleSet::reinvigorate`](crate::particle::ParticleSet::reinvigorate) for the
    /// next belief.
    pub fn root_particles(&self) -> &[M::State] {
        &self.core.reuse.root_particles
    }

    /// Statistics of the history node reached from the root by `history`
    /// (`(action, observation)` pairs; empty: the root), if it is in the tree.
    pub fn node_stats(
        &self,
        model: &M,
        history: &[(M::Action, M::Obs)],
    ) -> Option<NodeStats<M::Action>> {
        let tree = &self.core.tree;
        if tree.is_empty() {
            return None;
        }
        let mut h = Tree::<M::Obs>::ROOT;
        for (a, o) in history {
            h = self.child(model, h, a, o)?;
        }
        let actions = model.actions();
        Some(NodeStats {
            n: tree.node(h).n,
            actions: root_stats(tree, h, actions),
        })
    }
}

/// `(action, N(h, a), Q(h, a))` of every action of the expanded node `h`.
fn root_stats<O, A: Clone>(tree: &Tree<O>, h: u32, actions: &[A]) -> Vec<ActionStat<A>> {
    tree.actions(h, actions.len() as u32)
        .iter()
        .zip(actions)
        .map(|(a, act)| ActionStat {
            action: act.clone(),
            n: a.n,
            q: a.q,
        })
        .collect()
}

impl<M, B, E, P> Planner<M, B> for Pomcp<M, E, P>
where
    M: Pomdp,
    M::Obs: PartialEq,
    B: Belief<M::State>,
    E: LeafEstimator<M>,
    P: ActionPrior<M>,
{
    type Info = PlanInfo<M::Action>;

    /// Searches from `belief` until the budget runs out. The root is expanded first with
    /// one state drawn from `belief` (for the prior); each iteration then draws a fresh
    /// root state. With 0 iterations the result is the first action (or the one with the
    /// best prior value). After a successful [`Pomcp::advance`] the search continues the
    /// kept subtree instead (no expansion draw) and the record's counts include its earlier
    /// statistics.
    fn plan<R: Rng + ?Sized>(
        &mut self,
        model: &M,
        belief: &B,
        rng: &mut R,
    ) -> (M::Action, Self::Info) {
        let start = Instant::now();
        let budget = Budget::new(start, &self.core.config.search);
        let root = Tree::<M::Obs>::ROOT;
        if self.core.reuse.rerooted {
            // Continue the subtree kept by `advance`: its root is already expanded.
            self.core.reuse.rerooted = false;
            self.core.reuse.particles.clear();
        } else {
            self.clear();
            self.core.tree.reset_to_root();
            let s0 = belief.sample(rng);
            self.expand(model, root, &s0);
            drop(s0);
        }

        let mut iterations = 0u64;
        let mut tree_steps = 0u64;
        let stopped_by = loop {
            if let Some(reason) = budget.exhausted(iterations) {
                break reason;
            }
            let s = belief.sample(rng);
            self.simulate(model, s, rng);
            tree_steps += self.core.path.len() as u64;
            iterations += 1;
        };

        let actions = model.actions();
        let tree = &self.core.tree;
        let k = select_final(
            tree.actions(root, actions.len() as u32)
                .iter()
                .enumerate()
                .map(|(i, a)| (i as u32, a.n, a.q)),
            self.core.config.search.final_action,
        ) as usize;
        let (obs_nodes, action_nodes) = tree.counts();
        let info = PlanInfo {
            iterations,
            tree_steps,
            elapsed: start.elapsed(),
            stopped_by,
            depth_cap: self.core.depth_cap,
            tree_depth: tree.depth(),
            obs_nodes,
            action_nodes,
            root_n: tree.node(root).n,
            root: root_stats(tree, root, actions),
        };
        (actions[k].clone(), info)
    }
}
