//! POMCPOW (Sunberg & Kochenderfer 2018): Monte Carlo tree search with observation
//! progressive widening and weighted state buckets, for continuous (or large) observation
//! spaces, with optional action progressive widening.

use super::{
    ActionPrior, ActionStat, Budget, Common, FinalAction, LeafEstimator, NONE, NoPrior, PlanInfo,
    RandomRollout, SolverConfigError, backup, check_range, checked_prior, parent_share,
    sanitize_weight, select_final, select_ucb, ucb_log,
};
use crate::model::{Belief, ObservationModel, Planner, Pomdp};
use rand::{Rng, RngExt};
use std::time::{Duration, Instant};

/// Progressive widening: a node with `N` visits and `|C|` children gets a new child
/// whenever `|C| <= k * N^alpha` (so always on its first visit).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Widening {
    /// Scale `k` (finite, >= 0). `k = 0` keeps a single child.
    pub k: f64,
    /// Exponent `alpha` in [0, 1]. Small values (1/15 .. 1/100 in the paper) keep the tree
    /// narrow and deep.
    pub alpha: f64,
}

impl Widening {
    fn validate(
        &self,
        k_field: &'static str,
        a_field: &'static str,
    ) -> Result<(), SolverConfigError> {
        check_range(
            k_field,
            self.k,
            self.k >= 0.0 && self.k.is_finite(),
            "finite, >= 0",
        )?;
        check_range(
            a_field,
            self.alpha,
            (0.0..=1.0).contains(&self.alpha),
            "[0, 1]",
        )
    }

    #[inline(always)]
    fn allows(&self, children: u32, visits: u32) -> bool {
        children as f64 <= self.k * (visits as f64).powf(self.alpha)
    }
}

/// Settings of [`Pomcpow`]. Build with struct update syntax from [`Default`].
#[derive(Clone, Debug, PartialEq)]
pub struct PomcpowConfig {
    /// UCB exploration constant `c` (finite, >= 0; default 1.0). Scale it with the range of
    /// returns (the paper uses 17 to 110 on its problems).
    pub exploration: f64,
    /// `offset` in the UCB term `c*sqrt(ln(N + offset)/n)` (finite, >= 0; default 0.0).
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
    /// children (see [`ActionPrior`](super::ActionPrior); default true, as in POMCPOW.jl).
    /// Irrelevant without a prior.
    pub prior_counts_in_parent: bool,
    /// Action progressive widening with new actions from [`Pomdp::sample_action`]
    /// (default `None`: every node gets all of [`Pomdp::actions`] on its first visit).
    pub action_widening: Option<Widening>,
    /// Observation progressive widening (default `k = 10, alpha = 0.5`, POMCPOW.jl's).
    pub obs_widening: Widening,
    /// When widening, reuse an existing observation child equal to the new observation
    /// instead of adding a duplicate (default true; costs a linear scan of the children,
    /// which are few; needed for discrete observations).
    pub check_repeat_obs: bool,
    /// With action widening, skip a sampled action already among the children (default
    /// true).
    pub check_repeat_action: bool,
}

impl Default for PomcpowConfig {
    fn default() -> Self {
        PomcpowConfig {
            exploration: 1.0,
            ucb_log_offset: 0.0,
            eps: Some(0.01),
            max_depth: None,
            max_queries: Some(1000),
            max_time: None,
            final_action: FinalAction::BestQ,
            prior_counts_in_parent: true,
            action_widening: None,
            obs_widening: Widening {
                k: 10.0,
                alpha: 0.5,
            },
            check_repeat_obs: true,
            check_repeat_action: true,
        }
    }
}

impl PomcpowConfig {
    /// Checks every field against `model` (its discount and action count) and returns the
    /// depth cap.
    pub fn validate<M: Pomdp>(&self, model: &M) -> Result<usize, SolverConfigError> {
        if let Some(w) = &self.action_widening {
            w.validate("action_widening.k", "action_widening.alpha")?;
        }
        self.obs_widening
            .validate("obs_widening.k", "obs_widening.alpha")?;
        Common {
            exploration: self.exploration,
            ucb_log_offset: self.ucb_log_offset,
            eps: self.eps,
            max_depth: self.max_depth,
            max_queries: self.max_queries,
            max_time: self.max_time,
        }
        .validate(model.discount(), model.actions().len())
    }
}

/// An observation node `hao` (or the root).
#[derive(Clone, Copy, Debug)]
struct HNode {
    /// Visits `N(h)`.
    n: u32,
    /// Action children, a linked list in insertion order.
    first_action: u32,
    last_action: u32,
    num_actions: u32,
    /// `M(hao)`: how often widening produced this observation (selection weight).
    m: u32,
    /// Next observation child of the same action node.
    next_sibling: u32,
}

/// An action node `ha`.
#[derive(Clone, Copy, Debug)]
struct ANode {
    n: u32,
    q: f64,
    next_sibling: u32,
    /// Observation children, a linked list (newest first).
    first_child: u32,
    num_children: u32,
    /// Sum of the children's `m`.
    m_total: u32,
}

/// The weighted (state, reward) bucket `B(hao), W(hao)` of an observation node, with
/// cumulative weights for sampling by bisection.
struct Bucket<S> {
    entries: Vec<(S, f64)>,
    cum: Vec<f64>,
}

impl<S: Clone> Bucket<S> {
    #[inline]
    fn push(&mut self, s: S, r: f64, w: f64) {
        let total = self.cum.last().copied().unwrap_or(0.0);
        self.entries.push((s, r));
        self.cum.push(total + w);
    }

    /// Index of an entry drawn with probability proportional to its weight; the last entry
    /// when all weights are zero.
    #[inline]
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> usize {
        let last = self.entries.len() - 1;
        let total = self.cum[last];
        if !(total > 0.0 && total.is_finite()) {
            return last;
        }
        let u = rng.random::<f64>() * total;
        self.cum.partition_point(|&c| c <= u).min(last)
    }
}

/// POMCPOW, partially observable Monte Carlo planning with observation widening
/// (Sunberg & Kochenderfer 2018, Algorithm 1 with the paper's `SIMULATE`).
///
/// At an observation node the action is picked by MaxUCB, optionally after action
/// progressive widening. The generated `(s', o, r)` either opens a new observation child
/// (while `|C(ha)| <= k_o N(ha)^alpha_o`; the new child's value is the leaf estimate from
/// `s'`) or, once the widening limit is reached, is routed to an existing child drawn with
/// probability `M(hao) / sum M`, taking that child's observation `o`. The generated `s'` and
/// `r` join the child's bucket with weight `Z(o | s, a, s')`, and the simulation continues
/// from a `(s', r)` drawn from the bucket by weight. A negative or non-finite likelihood
/// counts as weight 0; if a bucket's weights are all 0 the newest entry is used.
///
/// Observations need `PartialEq` only for `check_repeat_obs`, actions only for
/// `check_repeat_action`; both bounds are on the [`Planner`] impl so that one type serves.
///
/// # Example
/// ```
/// use pomdp::solvers::{Pomcpow, PomcpowConfig, Widening};
/// use pomdp::{Belief, ObservationModel, Planner, Pomdp, Step};
/// use rand::{Rng, RngExt, SeedableRng};
///
/// /// Guess the sign of a hidden s = +-1 after optionally measuring it with unit Gaussian
/// /// noise (cost 0.1).
/// struct Sign;
/// impl Pomdp for Sign {
///     type State = f64;
///     type Action = u8; // 0 = measure, 1 = guess +, 2 = guess -
///     type Obs = f64;
///     fn discount(&self) -> f64 { 0.95 }
///     fn initial_state<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
///         if rng.random_bool(0.5) { 1.0 } else { -1.0 }
///     }
///     fn step<R: Rng + ?Sized>(&self, s: &f64, a: &u8, rng: &mut R) -> Step<f64, f64> {
///         match a {
///             0 => {
///                 // Box-Muller normal draw.
///                 let (u, v): (f64, f64) = (1.0 - rng.random::<f64>(), rng.random());
///                 let z = (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos();
///                 Step { state: *s, obs: s + z, reward: -0.1 }
///             }
///             _ => Step { state: *s, obs: 0.0, reward: if (*a == 1) == (*s > 0.0) { 1.0 } else { -1.0 } },
///         }
///     }
///     fn is_terminal(&self, _s: &f64) -> bool { false }
///     fn actions(&self) -> &[u8] { &[0, 1, 2] }
/// }
/// impl ObservationModel for Sign {
///     fn obs_likelihood(&self, _s: &f64, a: &u8, sp: &f64, o: &f64) -> f64 {
///         if *a == 0 { (-(o - sp).powi(2) / 2.0).exp() } else { 1.0 }
///     }
/// }
/// struct Prior;
/// impl Belief<f64> for Prior {
///     fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 { Sign.initial_state(rng) }
/// }
///
/// let config = PomcpowConfig {
///     max_depth: Some(2),
///     max_queries: Some(20_000),
///     obs_widening: Widening { k: 4.0, alpha: 0.5 },
///     ..Default::default()
/// };
/// let mut planner = Pomcpow::new(&Sign, config).unwrap();
/// let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
/// let (action, info) = planner.plan(&Sign, &Prior, &mut rng);
/// // Measuring then guessing is worth -0.1 + 0.95 * (2 * Phi(1) - 1) = 0.55 > 0.
/// assert_eq!(action, 0);
/// assert_eq!(info.iterations, 20_000);
/// ```
pub struct Pomcpow<M: Pomdp, E = RandomRollout, P = NoPrior> {
    config: PomcpowConfig,
    depth_cap: usize,
    estimator: E,
    prior: P,
    hnodes: Vec<HNode>,
    /// Observation label of node `h` at index `h - 1` (the root has none).
    labels: Vec<M::Obs>,
    /// Bucket of node `h` at index `h - 1`; kept (with capacity) between calls.
    buckets: Vec<Bucket<M::State>>,
    anodes: Vec<ANode>,
    actions: Vec<M::Action>,
    path: Vec<(u32, u32, f64)>,
    tree_depth: usize,
}

impl<M: Pomdp> Pomcpow<M, RandomRollout, NoPrior> {
    /// A planner with random rollouts and no action prior; errors name the first invalid
    /// field of `config` (checked against `model`'s discount and actions).
    pub fn new(model: &M, config: PomcpowConfig) -> Result<Self, SolverConfigError> {
        Self::with_parts(model, config, RandomRollout, NoPrior)
    }
}

impl<M: Pomdp, E, P> Pomcpow<M, E, P> {
    /// A planner with the given leaf estimator and action prior.
    pub fn with_parts(
        model: &M,
        config: PomcpowConfig,
        estimator: E,
        prior: P,
    ) -> Result<Self, SolverConfigError> {
        let depth_cap = config.validate(model)?;
        Ok(Pomcpow {
            config,
            depth_cap,
            estimator,
            prior,
            hnodes: Vec::new(),
            labels: Vec::new(),
            buckets: Vec::new(),
            anodes: Vec::new(),
            actions: Vec::new(),
            path: Vec::with_capacity(depth_cap.min(4096)),
            tree_depth: 0,
        })
    }

    /// Replaces the leaf estimator.
    pub fn with_estimator<E2>(self, estimator: E2) -> Pomcpow<M, E2, P> {
        Pomcpow {
            config: self.config,
            depth_cap: self.depth_cap,
            estimator,
            prior: self.prior,
            hnodes: self.hnodes,
            labels: self.labels,
            buckets: self.buckets,
            anodes: self.anodes,
            actions: self.actions,
            path: self.path,
            tree_depth: 0,
        }
    }

    /// Replaces the action prior.
    pub fn with_prior<P2>(self, prior: P2) -> Pomcpow<M, E, P2> {
        Pomcpow {
            config: self.config,
            depth_cap: self.depth_cap,
            estimator: self.estimator,
            prior,
            hnodes: self.hnodes,
            labels: self.labels,
            buckets: self.buckets,
            anodes: self.anodes,
            actions: self.actions,
            path: self.path,
            tree_depth: 0,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &PomcpowConfig {
        &self.config
    }

    /// The depth cap in force (steps per simulation).
    pub fn depth_cap(&self) -> usize {
        self.depth_cap
    }
}

impl<M, E, P> Pomcpow<M, E, P>
where
    M: ObservationModel,
    M::Obs: PartialEq,
    M::Action: PartialEq,
    E: LeafEstimator<M>,
    P: ActionPrior<M>,
{
    fn clear(&mut self) {
        let used = self.hnodes.len().saturating_sub(1);
        for b in &mut self.buckets[..used] {
            b.entries.clear();
            b.cum.clear();
        }
        self.hnodes.clear();
        self.labels.clear();
        self.anodes.clear();
        self.actions.clear();
        self.tree_depth = 0;
    }

    fn new_hnode(&mut self) -> u32 {
        let id = self.hnodes.len() as u32;
        self.hnodes.push(HNode {
            n: 0,
            first_action: NONE,
            last_action: NONE,
            num_actions: 0,
            m: 0,
            next_sibling: NONE,
        });
        id
    }

    /// Appends action `a` to node `h`, with the prior asked at state `s`.
    #[inline]
    fn add_action(&mut self, model: &M, h: u32, a: M::Action, s: &M::State) {
        let (n0, q0) = checked_prior(&mut self.prior, model, s, &a);
        let id = self.anodes.len() as u32;
        self.anodes.push(ANode {
            n: n0,
            q: q0,
            next_sibling: NONE,
            first_child: NONE,
            num_children: 0,
            m_total: 0,
        });
        self.actions.push(a);
        let node = &mut self.hnodes[h as usize];
        if node.last_action == NONE {
            node.first_action = id;
        } else {
            let last = node.last_action;
            self.anodes[last as usize].next_sibling = id;
        }
        let node = &mut self.hnodes[h as usize];
        node.last_action = id;
        node.num_actions += 1;
        node.n = node
            .n
            .saturating_add(parent_share(n0, q0, self.config.prior_counts_in_parent));
    }

    fn expand_all(&mut self, model: &M, h: u32, s: &M::State) {
        for a in model.actions() {
            self.add_action(model, h, a.clone(), s);
        }
    }

    /// Action children of `h` as `(id, n, q)`.
    #[inline(always)]
    fn children(&self, h: u32) -> ActionIter<'_> {
        ActionIter {
            anodes: &self.anodes,
            next: self.hnodes[h as usize].first_action,
        }
    }

    /// One simulation from the root with root state `s`.
    #[inline]
    fn simulate<R: Rng + ?Sized>(&mut self, model: &M, s: M::State, rng: &mut R) {
        let gamma = model.discount();
        let c = self.config.exploration;
        let offset = self.config.ucb_log_offset;
        let cap = self.depth_cap;
        let ow = self.config.obs_widening;
        self.path.clear();

        let mut s = s;
        let mut h = 0u32;
        let mut depth = 0usize;
        let leaf = loop {
            if depth >= cap || model.is_terminal(&s) {
                break 0.0;
            }
            // Actions.
            match self.config.action_widening {
                Some(aw) => {
                    let node = self.hnodes[h as usize];
                    if aw.allows(node.num_actions, node.n) {
                        let a = model.sample_action(rng);
                        let repeat = self.config.check_repeat_action
                            && self
                                .children(h)
                                .any(|(id, _, _)| self.actions[id as usize] == a);
                        if !repeat {
                            self.add_action(model, h, a, &s);
                        }
                    }
                }
                None => {
                    if self.hnodes[h as usize].first_action == NONE {
                        self.expand_all(model, h, &s);
                    }
                }
            }
            let ln_n = ucb_log(self.hnodes[h as usize].n, offset);
            let an = select_ucb(self.children(h), ln_n, c, rng);
            let step = model.step(&s, &self.actions[an as usize], rng);

            // Observations.
            let anode = self.anodes[an as usize];
            let mut child = NONE;
            let mut new = false;
            if ow.allows(anode.num_children, anode.n) {
                if self.config.check_repeat_obs {
                    let mut k = anode.first_child;
                    while k != NONE {
                        if self.labels[k as usize - 1] == step.obs {
                            child = k;
                            break;
                        }
                        k = self.hnodes[k as usize].next_sibling;
                    }
                }
                if child == NONE {
                    child = self.new_hnode();
                    new = true;
                    self.hnodes[child as usize].next_sibling = anode.first_child;
                    let a = &mut self.anodes[an as usize];
                    a.first_child = child;
                    a.num_children += 1;
                }
                self.hnodes[child as usize].m += 1;
                self.anodes[an as usize].m_total += 1;
            } else {
                let mut u = rng.random_range(0..anode.m_total);
                let mut k = anode.first_child;
                loop {
                    let m = self.hnodes[k as usize].m;
                    if u < m {
                        break;
                    }
                    u -= m;
                    k = self.hnodes[k as usize].next_sibling;
                }
                child = k;
            }

            let a = &self.actions[an as usize];
            let w = if new {
                sanitize_weight(model.obs_likelihood(&s, a, &step.state, &step.obs))
            } else {
                sanitize_weight(model.obs_likelihood(
                    &s,
                    a,
                    &step.state,
                    &self.labels[child as usize - 1],
                ))
            };
            let bi = child as usize - 1;
            if new {
                self.labels.push(step.obs);
                if self.buckets.len() <= bi {
                    self.buckets.push(Bucket {
                        entries: Vec::new(),
                        cum: Vec::new(),
                    });
                }
                if depth + 1 > self.tree_depth {
                    self.tree_depth = depth + 1;
                }
                self.path.push((h, an, step.reward));
                let remaining = cap - (depth + 1);
                let v = if remaining > 0 && !model.is_terminal(&step.state) {
                    self.estimator.estimate(model, &step.state, remaining, rng)
                } else {
                    0.0
                };
                self.buckets[bi].push(step.state, step.reward, w);
                break v;
            }
            let bucket = &mut self.buckets[bi];
            bucket.push(step.state, step.reward, w);
            let i = bucket.sample(rng);
            let (sp, r) = &bucket.entries[i];
            self.path.push((h, an, *r));
            s = sp.clone();
            h = child;
            depth += 1;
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

/// Walks an action-children linked list.
#[derive(Clone)]
struct ActionIter<'a> {
    anodes: &'a [ANode],
    next: u32,
}

impl Iterator for ActionIter<'_> {
    type Item = (u32, u32, f64);

    #[inline(always)]
    fn next(&mut self) -> Option<Self::Item> {
        if self.next == NONE {
            return None;
        }
        let id = self.next;
        let a = &self.anodes[id as usize];
        self.next = a.next_sibling;
        Some((id, a.n, a.q))
    }
}

impl<M, B, E, P> Planner<M, B> for Pomcpow<M, E, P>
where
    M: ObservationModel,
    M::Obs: PartialEq,
    M::Action: PartialEq,
    B: Belief<M::State>,
    E: LeafEstimator<M>,
    P: ActionPrior<M>,
{
    type Info = PlanInfo<M::Action>;

    /// Searches from `belief` until the budget runs out. Without action widening the root
    /// is expanded first with one state drawn from `belief` (for the prior); each iteration
    /// then draws a fresh root state. With 0 iterations the result is the first action (or
    /// the one with the best prior value); with action widening and 0 iterations the root
    /// has no children and the result is `model.actions()[0]`.
    fn plan<R: Rng + ?Sized>(
        &mut self,
        model: &M,
        belief: &B,
        rng: &mut R,
    ) -> (M::Action, Self::Info) {
        let start = Instant::now();
        let budget = Budget::new(start, self.config.max_queries, self.config.max_time);
        self.clear();
        self.new_hnode();
        if self.config.action_widening.is_none() {
            let s0 = belief.sample(rng);
            self.expand_all(model, 0, &s0);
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

        let action = if self.hnodes[0].first_action == NONE {
            model.actions()[0].clone()
        } else {
            let id = select_final(self.children(0), self.config.final_action);
            self.actions[id as usize].clone()
        };
        let root = self
            .children(0)
            .map(|(id, n, q)| ActionStat {
                action: self.actions[id as usize].clone(),
                n,
                q,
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
        (action, info)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Step;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// s = +-1 uniformly; action 0 measures (o = s + z, z ~ N(0, 1)), 1 guesses +, 2
    /// guesses - (reward +1 if right, -1 if wrong). Posterior mean E[s | o] = tanh(o).
    struct Sign;
    impl Pomdp for Sign {
        type State = f64;
        type Action = u8;
        type Obs = f64;
        fn discount(&self) -> f64 {
            0.95
        }
        fn initial_state<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
            if rng.random_bool(0.5) { 1.0 } else { -1.0 }
        }
        fn step<R: Rng + ?Sized>(&self, s: &f64, a: &u8, rng: &mut R) -> Step<f64, f64> {
            if *a == 0 {
                let u = 1.0 - rng.random::<f64>();
                let v = rng.random::<f64>();
                let z = (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos();
                Step {
                    state: *s,
                    obs: s + z,
                    reward: 0.0,
                }
            } else {
                let right = (*a == 1) == (*s > 0.0);
                Step {
                    state: *s,
                    obs: 0.0,
                    reward: if right { 1.0 } else { -1.0 },
                }
            }
        }
        fn actions(&self) -> &[u8] {
            &[0, 1, 2]
        }
    }
    impl ObservationModel for Sign {
        fn obs_likelihood(&self, _s: &f64, a: &u8, sp: &f64, o: &f64) -> f64 {
            if *a == 0 {
                (-(o - sp).powi(2) / 2.0).exp()
            } else {
                1.0
            }
        }
    }
    struct Prior;
    impl Belief<f64> for Prior {
        fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
            Sign.initial_state(rng)
        }
    }

    #[test]
    fn buckets_are_weighted_by_the_observation_likelihood() {
        // k_o = 0: one observation child per action, so every measurement is routed to the
        // first label o1 and the child's bucket holds prior states weighted by Z(o1 | s').
        // The weighted mean must be the exact posterior mean tanh(o1) (unweighted: 0), and
        // the child's guess values +-tanh(o1).
        let config = PomcpowConfig {
            exploration: 2.0,
            max_depth: Some(2),
            max_queries: Some(20_000),
            obs_widening: Widening { k: 0.0, alpha: 0.5 },
            ..Default::default()
        };
        let mut checked = 0;
        for seed in 0..20 {
            let mut p = Pomcpow::new(&Sign, config.clone()).unwrap();
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            p.plan(&Sign, &Prior, &mut rng);
            let measure = p
                .children(0)
                .find(|&(id, _, _)| p.actions[id as usize] == 0)
                .unwrap()
                .0;
            let child = p.anodes[measure as usize].first_child;
            assert_eq!(p.anodes[measure as usize].num_children, 1);
            let o1 = p.labels[child as usize - 1];
            let t = o1.tanh();
            if t.abs() < 0.4 {
                continue; // too close to the unweighted mean 0 to tell them apart
            }
            let b = &p.buckets[child as usize - 1];
            let (mut sw, mut sw2, mut sws) = (0.0, 0.0, 0.0);
            let mut prev = 0.0;
            for (i, (s, _)) in b.entries.iter().enumerate() {
                let w = b.cum[i] - prev;
                prev = b.cum[i];
                assert!((w - (-(o1 - s).powi(2) / 2.0).exp()).abs() < 1e-12);
                sw += w;
                sw2 += w * w;
                sws += w * s;
            }
            let n_eff = sw * sw / sw2;
            let sd = ((1.0 - t * t) / n_eff).sqrt();
            assert!(
                (sws / sw - t).abs() < 5.0 * sd,
                "o1 {o1}: {} vs {t}",
                sws / sw
            );
            assert!(n_eff > 100.0);
            // Values of guessing at the child: E[r | o1] = +-tanh(o1), up to the bucket
            // resampling (variance about 3 (1 - t^2) / n).
            for (id, n, q) in p.children(child) {
                let exact = match p.actions[id as usize] {
                    1 => t,
                    2 => -t,
                    _ => continue,
                };
                if n < 100 {
                    // The worse guess gets few visits; the better one is always checked.
                    assert!(exact < 0.0, "better guess visited {n} times");
                    continue;
                }
                let sd = (3.0 * (1.0 - t * t) / n as f64).sqrt();
                assert!(
                    (q - exact).abs() < 5.0 * sd + 0.02,
                    "o1 {o1}: Q {q} vs {exact} (n {n})"
                );
            }
            checked += 1;
        }
        assert!(checked >= 5, "only {checked} informative seeds");
    }

    #[test]
    fn bucket_sampling_follows_the_weights() {
        // Weights 1, 0, 3: entry 1 never drawn, entries 0 and 2 in ratio 1:3.
        let mut b = Bucket {
            entries: Vec::new(),
            cum: Vec::new(),
        };
        b.push(0u8, 0.0, 1.0);
        b.push(1u8, 0.0, 0.0);
        b.push(2u8, 0.0, 3.0);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let mut counts = [0u32; 3];
        for _ in 0..40_000 {
            counts[b.sample(&mut rng)] += 1;
        }
        assert_eq!(counts[1], 0);
        // Binomial(40000, 1/4): sd 86.6; 5 sd.
        assert!((counts[0] as f64 - 10_000.0).abs() < 433.0, "{counts:?}");
        // All-zero weights fall back to the newest entry.
        let mut z = Bucket {
            entries: Vec::new(),
            cum: Vec::new(),
        };
        z.push(0u8, 0.0, 0.0);
        z.push(1u8, 0.0, sanitize_weight(f64::NAN));
        assert_eq!(z.sample(&mut rng), 1);
    }
}
