//! POMCP (Silver & Veness 2010): UCT over action-observation histories, with root states
//! drawn from the belief, for problems with a small discrete observation set; optionally the
//! search tree is kept from one real step to the next ([`Pomcp::advance`]) together with the
//! particles that reached the new root ([`ParticleSet`], Silver & Veness's belief).

use super::{
    ActionPrior, ActionStat, Budget, Common, FinalAction, LeafEstimator, NONE, NoPrior, PlanInfo,
    RandomRollout, SolverConfigError, backup, checked_prior, parent_share, select_final,
    select_ucb, ucb_log,
};
use crate::model::{Belief, Planner, Pomdp};
use crate::particle::FilterError;
use rand::{Rng, RngExt};
use std::time::{Duration, Instant};

/// Settings of [`Pomcp`]. Build with struct update syntax from [`Default`].
#[derive(Clone, Debug, PartialEq)]
pub struct PomcpConfig {
    /// UCB exploration constant `c` (finite, >= 0; default 1.0). Scale it with the range of
    /// returns (Silver & Veness use the difference between the best and worst return).
    pub exploration: f64,
    /// `offset` in the UCB term `c*sqrt(ln(N + offset)/n)` (finite, >= 0; default 0.0).
    /// 1.0 reproduces the `ln(N+1)` of pomdp-py and of Silver & Veness's POMCP code.
    pub ucb_log_offset: f64,
    /// Depth cap from discounting: simulations stop at the first depth `d` with
    /// `gamma^d <= eps` (in (0, 1); default `Some(0.01)`). `None`: only `max_depth` applies.
    pub eps: Option<f64>,
    /// Depth cap in steps from the root (>= 1; default `None`). With `eps` too, the smaller
    /// cap applies. At least one of the two must give a finite cap.
    pub max_depth: Option<usize>,
    /// Budget in tree queries (simulations) per planning call (default `Some(1000)`).
    pub max_queries: Option<u64>,
    /// Budget in wall-clock time per planning call (default `None`). With both budgets the
    /// search stops at whichever runs out first; at least one must be set.
    pub max_time: Option<Duration>,
    /// How the action is picked from the root (default best Q).
    pub final_action: FinalAction,
    /// Whether a node's count `N(h)` starts at the sum of the prior counts `n0` of its
    /// children (see [`ActionPrior`](super::ActionPrior); default false, as in Silver & Veness's POMCP code: priors only weigh the child's Q).
    /// Irrelevant without a prior.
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

impl Default for PomcpConfig {
    fn default() -> Self {
        PomcpConfig {
            exploration: 1.0,
            ucb_log_offset: 0.0,
            eps: Some(0.01),
            max_depth: None,
            max_queries: Some(1000),
            max_time: None,
            final_action: FinalAction::BestQ,
            prior_counts_in_parent: false,
            keep_particles: false,
            extra_tree_step: false,
        }
    }
}

impl PomcpConfig {
    fn common(&self) -> Common {
        Common {
            exploration: self.exploration,
            ucb_log_offset: self.ucb_log_offset,
            eps: self.eps,
            max_depth: self.max_depth,
            max_queries: self.max_queries,
            max_time: self.max_time,
        }
    }

    /// Checks every field against `model` (its discount and action count) and returns the
    /// depth cap.
    pub fn validate<M: Pomdp>(&self, model: &M) -> Result<usize, SolverConfigError> {
        self.common()
            .validate(model.discount(), model.actions().len())
    }
}

/// A history node: reached by an observation from its parent action node.
#[derive(Clone, Copy, Debug)]
struct HNode {
    /// Visits `N(h)`.
    n: u32,
    /// Id of the first of its `|A|` consecutive action nodes.
    first_action: u32,
    /// Next observation child of the same action node.
    next_sibling: u32,
}

/// An action node `(h, a)`.
#[derive(Clone, Copy, Debug)]
struct ANode {
    n: u32,
    q: f64,
    /// Head of the list of observation children.
    first_child: u32,
}

/// POMCP, the partially observable UCT of Silver & Veness (2010).
///
/// Every node is expanded with all of [`Pomdp::actions`] when it is created (action nodes
/// of a node are consecutive in the arena, so UCB scans a contiguous slice); a new node's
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
/// searching it; if that history was never simulated the next call starts afresh. The arena
/// keeps its capacity (re-rooting copies the subtree into a second arena that is then
/// swapped in), so warmed-up calls do not allocate in the search loop.
///
/// # Example
/// ```
/// use pomdp::solvers::{Pomcp, PomcpConfig};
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
/// let config = PomcpConfig { max_depth: Some(2), max_queries: Some(5000), ..Default::default() };
/// let mut planner = Pomcp::new(&Peek, config).unwrap();
/// let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
/// let (action, info) = planner.plan(&Peek, &Uniform, &mut rng);
/// assert_eq!(action, 0); // peeking (-0.1 + 0.9) beats guessing blind (0)
/// assert_eq!(info.iterations, 5000);
/// ```
pub struct Pomcp<M: Pomdp, E = RandomRollout, P = NoPrior> {
    config: PomcpConfig,
    depth_cap: usize,
    estimator: E,
    prior: P,
    hnodes: Vec<HNode>,
    /// Observation label of history node `h`, at index `h - 1` (the root has none).
    labels: Vec<M::Obs>,
    anodes: Vec<ANode>,
    /// Simulation path: (history node, action node, reward).
    path: Vec<(u32, u32, f64)>,
    tree_depth: usize,
    /// Buffers of the tree state kept between calls (see [`Reuse`]).
    reuse: Reuse<M>,
}

/// What tree reuse needs besides the arena: the re-rooting flag, the particles recorded at the
/// root's children, and the second arena the kept subtree is copied into.
struct Reuse<M: Pomdp> {
    /// Set by a successful [`Pomcp::advance`]: the next `plan` continues the tree.
    rerooted: bool,
    /// `(child of the root, state)` for every simulation that reached a child of the root
    /// during the last search (only with `keep_particles`).
    particles: Vec<(u32, M::State)>,
    /// The particles of the current root, filled by [`Pomcp::advance`].
    root_particles: Vec<M::State>,
    hnodes: Vec<HNode>,
    labels: Vec<M::Obs>,
    anodes: Vec<ANode>,
    /// Copy work list: (old history node, new history node, depth below the new root).
    stack: Vec<(u32, u32, usize)>,
}

impl<M: Pomdp> Reuse<M> {
    fn new() -> Self {
        Reuse {
            rerooted: false,
            particles: Vec::new(),
            root_particles: Vec::new(),
            hnodes: Vec::new(),
            labels: Vec::new(),
            anodes: Vec::new(),
            stack: Vec::new(),
        }
    }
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
            config,
            depth_cap,
            estimator,
            prior,
            hnodes: Vec::new(),
            labels: Vec::new(),
            anodes: Vec::new(),
            path: Vec::with_capacity(depth_cap.saturating_add(1).min(4096)),
            tree_depth: 0,
            reuse: Reuse::new(),
        })
    }

    /// Replaces the leaf estimator.
    pub fn with_estimator<E2>(self, estimator: E2) -> Pomcp<M, E2, P> {
        Pomcp {
            config: self.config,
            depth_cap: self.depth_cap,
            estimator,
            prior: self.prior,
            hnodes: self.hnodes,
            labels: self.labels,
            anodes: self.anodes,
            path: self.path,
            tree_depth: self.tree_depth,
            reuse: self.reuse,
        }
    }

    /// Replaces the action prior.
    pub fn with_prior<P2>(self, prior: P2) -> Pomcp<M, E, P2> {
        Pomcp {
            config: self.config,
            depth_cap: self.depth_cap,
            estimator: self.estimator,
            prior,
            hnodes: self.hnodes,
            labels: self.labels,
            anodes: self.anodes,
            path: self.path,
            tree_depth: self.tree_depth,
            reuse: self.reuse,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &PomcpConfig {
        &self.config
    }

    /// The depth cap in force (steps per simulation).
    pub fn depth_cap(&self) -> usize {
        self.depth_cap
    }

    fn clear(&mut self) {
        self.hnodes.clear();
        self.labels.clear();
        self.anodes.clear();
        self.tree_depth = 0;
        self.reuse.rerooted = false;
        self.reuse.particles.clear();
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
        let first = self.anodes.len() as u32;
        let in_parent = self.config.prior_counts_in_parent;
        let mut n_sum = 0u32;
        for a in model.actions() {
            let (n0, q0) = checked_prior(&mut self.prior, model, s, a);
            n_sum = n_sum.saturating_add(parent_share(n0, q0, in_parent));
            self.anodes.push(ANode {
                n: n0,
                q: q0,
                first_child: NONE,
            });
        }
        let node = &mut self.hnodes[h as usize];
        node.first_action = first;
        node.n = n_sum;
    }

    /// One simulation from the root with root state `s`.
    #[inline]
    fn simulate<R: Rng + ?Sized>(&mut self, model: &M, s: M::State, rng: &mut R) {
        if model.is_terminal(&s) {
            return;
        }
        let actions = model.actions();
        let na = actions.len() as u32;
        let gamma = model.discount();
        let c = self.config.exploration;
        let offset = self.config.ucb_log_offset;
        let cap = self.depth_cap;
        let tree_cap = cap.saturating_add(self.config.extra_tree_step as usize);
        self.path.clear();

        let mut s = s;
        let mut h = 0u32;
        let mut depth = 0usize;
        let leaf = loop {
            let node = self.hnodes[h as usize];
            let first = node.first_action;
            let kids = &self.anodes[first as usize..(first + na) as usize];
            let ln_n = ucb_log(node.n, offset);
            let k = select_ucb(
                kids.iter().enumerate().map(|(i, a)| (i as u32, a.n, a.q)),
                ln_n,
                c,
                rng,
            );
            let an = first + k;
            let step = model.step(&s, &actions[k as usize], rng);
            self.path.push((h, an, step.reward));
            depth += 1;
            if depth >= tree_cap || model.is_terminal(&step.state) {
                break 0.0;
            }
            // Find the observation child.
            let mut child = self.anodes[an as usize].first_child;
            while child != NONE {
                if self.labels[child as usize - 1] == step.obs {
                    break;
                }
                child = self.hnodes[child as usize].next_sibling;
            }
            if child != NONE {
                if depth == 1 && self.config.keep_particles {
                    self.reuse.particles.push((child, step.state.clone()));
                }
                h = child;
                s = step.state;
                continue;
            }
            // New history node: expand it and estimate its value.
            let new = self.hnodes.len() as u32;
            self.hnodes.push(HNode {
                n: 0,
                first_action: NONE,
                next_sibling: self.anodes[an as usize].first_child,
            });
            self.labels.push(step.obs);
            self.anodes[an as usize].first_child = new;
            self.expand(model, new, &step.state);
            if depth == 1 && self.config.keep_particles {
                self.reuse.particles.push((new, step.state.clone()));
            }
            if depth > self.tree_depth {
                self.tree_depth = depth;
            }
            if depth >= cap {
                break 0.0; // only with `extra_tree_step`: a node at the cap, no steps left
            }
            break self
                .estimator
                .estimate(model, &step.state, cap - depth, rng);
        };

        let mut g = leaf;
        for &(h, an, r) in self.path.iter().rev() {
            g = r + gamma * g;
            let a = &mut self.anodes[an as usize];
            backup(&mut a.n, &mut a.q, g);
            let node = &mut self.hnodes[h as usize];
            node.n = node.n.saturating_add(1);
        }
    }
}

impl<M, E, P> Pomcp<M, E, P>
where
    M: Pomdp,
    M::Action: PartialEq,
    M::Obs: PartialEq,
{
    /// The history node reached from the root by `action` then `obs`, if it is in the tree.
    fn child(&self, model: &M, h: u32, action: &M::Action, obs: &M::Obs) -> Option<u32> {
        let node = self.hnodes.get(h as usize)?;
        if node.first_action == NONE {
            return None;
        }
        let k = model.actions().iter().position(|a| a == action)? as u32;
        let mut child = self.anodes[(node.first_action + k) as usize].first_child;
        while child != NONE {
            if self.labels[child as usize - 1] == *obs {
                return Some(child);
            }
            child = self.hnodes[child as usize].next_sibling;
        }
        None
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
    /// use pomdp::problems::{Tiger, TigerAction, TigerObs, TigerState};
    /// use pomdp::solvers::{ParticleSet, Pomcp, PomcpConfig};
    /// use pomdp::Planner;
    /// use rand::SeedableRng;
    ///
    /// let tiger = Tiger::new();
    /// let config = PomcpConfig {
    ///     exploration: 110.0,
    ///     max_depth: Some(3),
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
        let Some(child) = self.child(model, 0, action, obs) else {
            self.clear();
            self.reuse.root_particles.clear();
            return false;
        };
        let r = &mut self.reuse;
        r.root_particles.clear();
        for (h, s) in r.particles.drain(..) {
            if h == child {
                r.root_particles.push(s);
            }
        }
        self.reroot(child, model.actions().len() as u32);
        self.reuse.rerooted = true;
        true
    }

    /// Copies the subtree under history node `top` into the spare arena (with `top` as its
    /// root, id 0) and swaps it in. Children lists keep their order.
    fn reroot(&mut self, top: u32, na: u32) {
        let r = &mut self.reuse;
        r.hnodes.clear();
        r.labels.clear();
        r.anodes.clear();
        r.stack.clear();
        r.hnodes.push(HNode {
            n: self.hnodes[top as usize].n,
            first_action: NONE,
            next_sibling: NONE,
        });
        r.stack.push((top, 0, 0));
        let mut deepest = 0;
        while let Some((old, new, depth)) = r.stack.pop() {
            deepest = deepest.max(depth);
            let of = self.hnodes[old as usize].first_action;
            if of == NONE {
                continue;
            }
            let nf = r.anodes.len() as u32;
            r.hnodes[new as usize].first_action = nf;
            for a in &self.anodes[of as usize..(of + na) as usize] {
                r.anodes.push(ANode {
                    n: a.n,
                    q: a.q,
                    first_child: NONE,
                });
            }
            for k in 0..na {
                let mut c = self.anodes[(of + k) as usize].first_child;
                let mut tail = NONE;
                while c != NONE {
                    let id = r.hnodes.len() as u32;
                    let old_child = self.hnodes[c as usize];
                    r.hnodes.push(HNode {
                        n: old_child.n,
                        first_action: NONE,
                        next_sibling: NONE,
                    });
                    r.labels.push(self.labels[c as usize - 1].clone());
                    if tail == NONE {
                        r.anodes[(nf + k) as usize].first_child = id;
                    } else {
                        r.hnodes[tail as usize].next_sibling = id;
                    }
                    tail = id;
                    r.stack.push((c, id, depth + 1));
                    c = old_child.next_sibling;
                }
            }
        }
        std::mem::swap(&mut self.hnodes, &mut r.hnodes);
        std::mem::swap(&mut self.labels, &mut r.labels);
        std::mem::swap(&mut self.anodes, &mut r.anodes);
        self.tree_depth = deepest;
        r.particles.clear();
    }

    /// Drops the tree and the particles (for instance at the start of a new episode): the
    /// next [`plan`](Planner::plan) call starts afresh. Buffers keep their capacity.
    pub fn reset(&mut self) {
        self.clear();
        self.reuse.root_particles.clear();
    }

    /// History and action nodes in the tree now (root included; 0 before the first plan and
    /// after a failed [`Pomcp::advance`] or [`Pomcp::reset`]).
    pub fn node_counts(&self) -> (usize, usize) {
        (self.hnodes.len(), self.anodes.len())
    }

    /// Whether the next [`plan`](Planner::plan) call continues a tree kept by
    /// [`Pomcp::advance`].
    pub fn has_kept_tree(&self) -> bool {
        self.reuse.rerooted
    }

    /// The states of the last search's simulations that passed through the current root,
    /// moved there by [`Pomcp::advance`] (empty unless [`PomcpConfig::keep_particles`] is
    /// set, and after a fresh start). Feed them to [`ParticleSet::reinvigorate`] for the
    /// next belief.
    pub fn root_particles(&self) -> &[M::State] {
        &self.reuse.root_particles
    }

    /// Statistics of the history node reached from the root by `history`
    /// (`(action, observation)` pairs; empty: the root), if it is in the tree.
    pub fn node_stats(
        &self,
        model: &M,
        history: &[(M::Action, M::Obs)],
    ) -> Option<NodeStats<M::Action>> {
        let mut h = 0u32;
        if self.hnodes.is_empty() {
            return None;
        }
        for (a, o) in history {
            h = self.child(model, h, a, o)?;
        }
        let node = self.hnodes[h as usize];
        let first = node.first_action as usize;
        let actions = model.actions();
        Some(NodeStats {
            n: node.n,
            actions: self.anodes[first..first + actions.len()]
                .iter()
                .zip(actions)
                .map(|(a, act)| ActionStat {
                    action: act.clone(),
                    n: a.n,
                    q: a.q,
                })
                .collect(),
        })
    }
}

/// An unweighted particle belief: uniform over a list of states, duplicates allowed.
///
/// This is the belief POMCP carries from its tree (Silver & Veness 2010; pomdp-py's
/// `Particles`): after a real step the states of the simulations that passed through the new
/// root ([`Pomcp::root_particles`]) are samples of the posterior by rejection, and
/// [`ParticleSet::reinvigorate`] tops them up to the wanted count with copies of uniformly
/// drawn survivors.
///
/// # Example
/// ```
/// use pomdp::solvers::ParticleSet;
/// use pomdp::Belief;
/// use rand::SeedableRng;
///
/// let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0);
/// let mut b = ParticleSet::new(vec![0u8; 10]).unwrap();
/// assert!(b.reinvigorate(&[1, 2], 5, &mut rng));
/// assert_eq!(b.len(), 5);
/// assert_eq!(&b.particles()[..2], &[1, 2]);
/// assert!(b.particles().iter().all(|&s| s == 1 || s == 2));
/// assert!(!b.reinvigorate(&[], 5, &mut rng)); // nothing survived: unchanged
/// assert_eq!(b.len(), 5);
/// let s = b.sample(&mut rng);
/// assert!(s == 1 || s == 2);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct ParticleSet<S> {
    particles: Vec<S>,
}

impl<S: Clone> ParticleSet<S> {
    /// A belief uniform over `particles`. Errors if `particles` is empty.
    pub fn new(particles: Vec<S>) -> Result<Self, FilterError> {
        if particles.is_empty() {
            return Err(FilterError::Empty);
        }
        Ok(ParticleSet { particles })
    }

    /// The particles.
    pub fn particles(&self) -> &[S] {
        &self.particles
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.particles.len()
    }

    /// Always false: a set is created non-empty and [`ParticleSet::reinvigorate`] never
    /// empties it.
    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }

    /// Replaces the particles with `survivors` and, while there are fewer than `n`, adds
    /// copies of survivors drawn uniformly (pomdp-py's `particle_reinvigoration` without a
    /// state transform; more than `n` survivors are all kept). Returns false and leaves the
    /// belief unchanged when `survivors` is empty (particle deprivation). Reuses the
    /// buffer: no allocation once its capacity suffices.
    pub fn reinvigorate<R: Rng + ?Sized>(
        &mut self,
        survivors: &[S],
        n: usize,
        rng: &mut R,
    ) -> bool {
        if survivors.is_empty() {
            return false;
        }
        self.particles.clear();
        self.particles.extend_from_slice(survivors);
        while self.particles.len() < n {
            let i = rng.random_range(0..survivors.len());
            self.particles.push(survivors[i].clone());
        }
        true
    }
}

impl<S: Clone> Belief<S> for ParticleSet<S> {
    /// A uniformly drawn particle.
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> S {
        self.particles[rng.random_range(0..self.particles.len())].clone()
    }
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
        let budget = Budget::new(start, self.config.max_queries, self.config.max_time);
        if self.reuse.rerooted {
            // Continue the subtree kept by `advance`: its root is already expanded.
            self.reuse.rerooted = false;
            self.reuse.particles.clear();
        } else {
            self.clear();
            self.hnodes.push(HNode {
                n: 0,
                first_action: NONE,
                next_sibling: NONE,
            });
            let s0 = belief.sample(rng);
            self.expand(model, 0, &s0);
            drop(s0);
        }

        let mut iterations = 0u64;
        let stopped_by = loop {
            if let Some(reason) = budget.exhausted(iterations) {
                break reason;
            }
            let s = belief.sample(rng);
            self.simulate(model, s, rng);
            iterations += 1;
        };

        let actions = model.actions();
        let first = self.hnodes[0].first_action as usize;
        let kids = &self.anodes[first..first + actions.len()];
        let k = select_final(
            kids.iter().enumerate().map(|(i, a)| (i as u32, a.n, a.q)),
            self.config.final_action,
        ) as usize;
        let root = kids
            .iter()
            .zip(actions)
            .map(|(a, act)| ActionStat {
                action: act.clone(),
                n: a.n,
                q: a.q,
            })
            .collect();
        let info = PlanInfo {
            iterations,
            elapsed: start.elapsed(),
            stopped_by,
            depth_cap: self.depth_cap,
            tree_depth: self.tree_depth,
            obs_nodes: self.hnodes.len(),
            action_nodes: self.anodes.len(),
            root_n: self.hnodes[0].n,
            root,
        };
        (actions[k].clone(), info)
    }
}
