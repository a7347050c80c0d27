//! POMCPOW (Sunberg & Kochenderfer 2018): Monte Carlo tree search with observation
//! progressive widening and weighted state buckets, for continuous (or large) observation
//! spaces, with optional action progressive widening.

mod tree;

use super::{
    ActionPrior, ActionStat, Budget, LeafEstimator, NONE, NoPrior, PlanInfo, RandomRollout,
    SearchConfig, SolverConfigError, UcbBonus, checked_prior, sanitize_weight, select_final,
    select_ucb_by,
};
use crate::model::{Belief, ObservationModel, Planner, Pomdp};
use bounds::{Interval, check};
use rand::Rng;
use std::time::Instant;
use tree::Tree;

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
    fn validate(&self, k_field: &str, a_field: &str) -> Result<(), SolverConfigError> {
        check(k_field, self.k, Interval::at_least(0.0))?;
        check(a_field, self.alpha, Interval::closed(0.0, 1.0))?;
        Ok(())
    }

    #[inline(always)]
    fn allows(&self, children: u32, visits: u32) -> bool {
        children as f64 <= self.k * (visits as f64).powf(self.alpha)
    }
}

/// Child counts for which [`WideningLimits`] keeps a threshold.
const WIDENING_TABLE: usize = 64;

/// [`Widening::allows`] with the `powf` taken out of the search: for each child count
/// below [`WIDENING_TABLE`], the smallest visit count the rule allows it at, found once by
/// bisection on the rule's own expression. That gives exactly the rule's answers whenever
/// the expression, as computed, is monotone in the visit count: for `alpha = 0` (constant)
/// and for `alpha >= 1e-3`, where `N^alpha` and `(N+1)^alpha` differ by a relative
/// `alpha / N >= 2e-13` for every `N < 2^32`, far above powf's rounding (under one ulp,
/// 2e-16). Other exponents, and larger child counts, evaluate the rule itself.
#[derive(Clone, Debug)]
struct WideningLimits {
    rule: Widening,
    /// `min_visits[c]`: the smallest `N` with `rule.allows(c, N)`; `u64::MAX`: no `u32`.
    min_visits: Option<[u64; WIDENING_TABLE]>,
}

impl WideningLimits {
    fn new(rule: Widening) -> Self {
        let exact = rule.k.is_finite() && (rule.alpha == 0.0 || rule.alpha >= 1e-3);
        let min_visits = exact.then(|| {
            std::array::from_fn(|c| {
                let c = c as u32;
                if !rule.allows(c, u32::MAX) {
                    return u64::MAX;
                }
                // Smallest n in [lo, hi] with allows(c, n); allows(c, hi) holds.
                let (mut lo, mut hi) = (0u32, u32::MAX);
                while lo < hi {
                    let mid = lo + (hi - lo) / 2;
                    if rule.allows(c, mid) {
                        hi = mid;
                    } else {
                        lo = mid + 1;
                    }
                }
                u64::from(lo)
            })
        });
        WideningLimits { rule, min_visits }
    }

    #[inline(always)]
    fn allows(&self, children: u32, visits: u32) -> bool {
        match &self.min_visits {
            Some(t) if (children as usize) < WIDENING_TABLE => {
                u64::from(visits) >= t[children as usize]
            }
            _ => self.rule.allows(children, visits),
        }
    }
}

/// Settings of [`Pomcpow`]: the shared [`SearchConfig`] and POMCPOW's own. Build with
/// struct update syntax from [`Default`].
#[derive(Clone, Debug, PartialEq)]
pub struct PomcpowConfig {
    /// UCB constants, depth cap, budget and final-action rule.
    pub search: SearchConfig,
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
    /// which are few; needed for discrete observations). The simulation then goes on below
    /// a child drawn by the counts, as POMCPOW.jl does, not necessarily the repeated one: the
    /// paper's pseudo-code puts the state that generated a repeated observation into that
    /// observation's bucket, weighted by the observation's likelihood, and so weighs the
    /// observation twice (the bucket holds the posterior squared).
    pub check_repeat_obs: bool,
    /// With action widening, skip a sampled action already among the children (default
    /// true).
    pub check_repeat_action: bool,
}

impl Default for PomcpowConfig {
    fn default() -> Self {
        PomcpowConfig {
            search: SearchConfig::default(),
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
        self.search
            .validate(model.discount(), model.actions().len())
    }
}

/// POMCPOW, partially observable Monte Carlo planning with observation widening
/// (Sunberg & Kochenderfer 2018, Algorithm 1 with the paper's `SIMULATE`).
///
/// At an observation node the action is picked by MaxUCB (the bonus `c sqrt(ln N / n)` as
/// the product of two tabled factors, which rounds a few ulps apart from the direct
/// expression), optionally after action progressive widening. The generated `(s', o, r)`
/// either opens a new observation child (while `|C(ha)| <= k_o N(ha)^alpha_o`; the new
/// child's value is the leaf estimate from `s'`) or, once the widening limit is reached,
/// is routed to an existing child drawn with probability `M(hao) / sum M`, taking that
/// child's observation `o` (the transition is then generated without one,
/// [`Pomdp::step_observing`]). The generated `s'` and `r` join the child's bucket with
/// weight `Z(o | s, a, s')`, and the simulation continues from a `(s', r)` drawn from the
/// bucket by weight. A negative or non-finite likelihood
/// counts as weight 0; if a bucket's weights are all 0 the newest entry is used.
///
/// Observations need `PartialEq` only for `check_repeat_obs`, actions only for
/// `check_repeat_action`; both bounds are on the [`Planner`] impl so that one type serves.
///
/// # Example
/// ```
/// use pomdp::solvers::{Pomcpow, PomcpowConfig, SearchConfig, Widening};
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
///     search: SearchConfig { max_depth: Some(2), max_queries: Some(20_000), ..Default::default() },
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
    /// Everything but the two hooks, so that replacing a hook moves one part.
    core: Core<M>,
    estimator: E,
    prior: P,
}

/// The planner without its leaf estimator and action prior.
struct Core<M: Pomdp> {
    config: PomcpowConfig,
    /// Derived from `config` and the model when the planner is built.
    depth_cap: usize,
    tree: Tree<M::State, M::Action, M::Obs>,
    /// Path of the current simulation: (observation node, action node, reward).
    path: Vec<(u32, u32, f64)>,
    /// `config`'s widening rules as tables.
    action_limits: Option<WideningLimits>,
    obs_limits: WideningLimits,
    /// `config`'s UCB bonus, its factors tabled.
    ucb: UcbBonus,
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
            core: Core {
                depth_cap,
                tree: Tree::new(),
                path: Vec::with_capacity(depth_cap.min(4096)),
                action_limits: config.action_widening.map(WideningLimits::new),
                obs_limits: WideningLimits::new(config.obs_widening),
                ucb: UcbBonus::new(config.search.exploration, config.search.ucb_log_offset),
                config,
            },
            estimator,
            prior,
        })
    }

    /// Replaces the leaf estimator.
    pub fn with_estimator<E2>(self, estimator: E2) -> Pomcpow<M, E2, P> {
        Pomcpow {
            core: self.core,
            estimator,
            prior: self.prior,
        }
    }

    /// Replaces the action prior.
    pub fn with_prior<P2>(self, prior: P2) -> Pomcpow<M, E, P2> {
        Pomcpow {
            core: self.core,
            estimator: self.estimator,
            prior,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &PomcpowConfig {
        &self.core.config
    }

    /// The depth cap in force (steps per simulation).
    pub fn depth_cap(&self) -> usize {
        self.core.depth_cap
    }

    /// The leaf estimator.
    pub fn estimator(&self) -> &E {
        &self.estimator
    }

    /// The leaf estimator, to use it outside the search (a planning step's root prior runs
    /// the planner's own rollouts) or to read what it recorded.
    pub fn estimator_mut(&mut self) -> &mut E {
        &mut self.estimator
    }

    /// The action prior, to replace it between planning calls without moving the planner
    /// (and its warm buffers).
    pub fn prior_mut(&mut self) -> &mut P {
        &mut self.prior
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
    /// Appends action `a` to node `h`, with the prior asked at state `s`.
    #[inline]
    fn add_action(&mut self, model: &M, h: u32, a: M::Action, s: &M::State) {
        let prior = checked_prior(&mut self.prior, model, s, &a);
        let in_parent = self.core.config.prior_counts_in_parent;
        self.core.tree.add_action(h, a, prior, in_parent);
    }

    fn expand_all(&mut self, model: &M, h: u32, s: &M::State) {
        for a in model.actions() {
            self.add_action(model, h, a.clone(), s);
        }
    }

    /// One simulation from the root with root state `s`.
    #[inline]
    fn simulate<R: Rng + ?Sized>(&mut self, model: &M, s: M::State, rng: &mut R) {
        let gamma = model.discount();
        let config = &self.core.config;
        let (repeat_obs, repeat_action) = (config.check_repeat_obs, config.check_repeat_action);
        let cap = self.core.depth_cap;
        self.core.path.clear();

        let mut s = s;
        let mut h = Tree::<M::State, M::Action, M::Obs>::ROOT;
        let mut depth = 0usize;
        let leaf = loop {
            if depth >= cap || model.is_terminal(&s) {
                break 0.0;
            }
            // Actions.
            match &self.core.action_limits {
                Some(aw) => {
                    let node = self.core.tree.node(h);
                    if aw.allows(node.num_actions, node.n) {
                        let a = model.sample_action(rng);
                        let tree = &self.core.tree;
                        let repeat = repeat_action
                            && tree.children(h).any(|(id, _, _)| *tree.action(id) == a);
                        if !repeat {
                            self.add_action(model, h, a, &s);
                        }
                    }
                }
                None => {
                    if self.core.tree.node(h).first_action == NONE {
                        self.expand_all(model, h, &s);
                    }
                }
            }
            let tree = &mut self.core.tree;
            let ucb = &self.core.ucb;
            let scale = ucb.scale(tree.node(h).n);
            let an = select_ucb_by(tree.children(h), |n| scale * ucb.inv_sqrt(n), rng);
            // Observations: a new child while widening allows, else a drawn one. Widening
            // depends on the counts alone, so it is decided first and the model draws an
            // observation only when it can be used.
            let anode = tree.anode(an);
            let widen = self.core.obs_limits.allows(anode.num_children, anode.n);
            let step = model.step_observing(&s, tree.action(an), widen, rng);
            let mut new = None;
            let child = if widen {
                let obs = step
                    .obs
                    .expect("step_observing gives the observation it is asked for");
                let found = if repeat_obs {
                    tree.find_child(an, &obs)
                } else {
                    None
                };
                match found {
                    // A repeat counts for its child, and then the child the simulation
                    // follows is drawn by the counts, as when not widening: putting `sp`
                    // into the bucket of the observation it generated, weighted by that
                    // observation's likelihood, would count the observation twice (the
                    // bucket's posterior squared). POMCPOW.jl draws here too.
                    Some(child) => {
                        tree.count_draw(an, child);
                        tree.draw_child(an, rng)
                    }
                    None => {
                        let child = tree.add_child(an);
                        new = Some(obs);
                        tree.count_draw(an, child);
                        child
                    }
                }
            } else {
                tree.draw_child(an, rng)
            };

            let a = tree.action(an);
            let o = new.as_ref().unwrap_or_else(|| tree.label(child));
            let w = sanitize_weight(model.obs_likelihood(&s, a, &step.state, o));
            if let Some(obs) = new {
                tree.label_new(child, obs, depth + 1);
                self.core.path.push((h, an, step.reward));
                let remaining = cap - (depth + 1);
                let v = if remaining > 0 && !model.is_terminal(&step.state) {
                    self.estimator.estimate(model, &step.state, remaining, rng)
                } else {
                    0.0
                };
                self.core
                    .tree
                    .bucket_mut(child)
                    .push(step.state, step.reward, w);
                break v;
            }
            let bucket = tree.bucket_mut(child);
            bucket.push(step.state, step.reward, w);
            let i = bucket.sample(rng);
            let (sp, r) = &bucket.entries[i];
            self.core.path.push((h, an, *r));
            s = sp.clone();
            h = child;
            depth += 1;
        };
        self.core.tree.backup(&self.core.path, leaf, gamma);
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
        let budget = Budget::new(start, &self.core.config.search);
        let root = Tree::<M::State, M::Action, M::Obs>::ROOT;
        self.core.tree.reset_to_root();
        if self.core.config.action_widening.is_none() {
            let s0 = belief.sample(rng);
            self.expand_all(model, root, &s0);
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

        let tree = &self.core.tree;
        let action = if tree.node(root).first_action == NONE {
            model.actions()[0].clone()
        } else {
            let id = select_final(tree.children(root), self.core.config.search.final_action);
            tree.action(id).clone()
        };
        let root_stats = tree
            .children(root)
            .map(|(id, n, q)| ActionStat {
                action: tree.action(id).clone(),
                n,
                q,
            })
            .collect();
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
            root: root_stats,
        };
        (action, info)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Step;
    use rand::RngExt;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;
    use tree::Bucket;

    /// The widening tables answer exactly as the rule (with powf) for every child count and
    /// visit count tried, on the default and other settings; hand values of the default
    /// rule k = 2, alpha = 0.1: a third child at N = 58 (2 * 58^0.1 = 3.002, 2 * 57^0.1 =
    /// 2.997); a tiny exponent keeps the rule.
    #[test]
    fn widening_table_answers_as_the_rule() {
        let visits = || {
            (0..3000u32)
                .chain((0..190).map(|i| 1.12f64.powi(i).min(u32::MAX as f64) as u32))
                .chain([u32::MAX - 1, u32::MAX])
        };
        for (k, alpha) in [
            (2.0, 0.1),
            (10.0, 0.5),
            (1.0, 1.0),
            (3.0, 0.0),
            (0.0, 0.5),
            (0.5, 0.001),
            (2.5, 0.3),
        ] {
            let rule = Widening { k, alpha };
            let lim = WideningLimits::new(rule);
            assert!(lim.min_visits.is_some());
            for c in 0..WIDENING_TABLE as u32 + 3 {
                for n in visits() {
                    assert_eq!(
                        lim.allows(c, n),
                        rule.allows(c, n),
                        "k {k} alpha {alpha} c {c} n {n}"
                    );
                }
            }
        }
        let t = WideningLimits::new(Widening { k: 2.0, alpha: 0.1 })
            .min_visits
            .unwrap();
        assert_eq!(&t[..4], &[0, 1, 1, 58]);
        assert_eq!(t[WIDENING_TABLE - 1], u64::MAX); // 2 * (2^32)^0.1 = 18.4 < 63
        assert!(
            WideningLimits::new(Widening {
                k: 2.0,
                alpha: 1e-4
            })
            .min_visits
            .is_none()
        );
    }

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
            search: SearchConfig {
                exploration: 2.0,
                max_depth: Some(2),
                max_queries: Some(20_000),
                ..Default::default()
            },
            obs_widening: Widening { k: 0.0, alpha: 0.5 },
            ..Default::default()
        };
        let mut checked = 0;
        for seed in 0..20 {
            let mut p = Pomcpow::new(&Sign, config.clone()).unwrap();
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            p.plan(&Sign, &Prior, &mut rng);
            let tree = &p.core.tree;
            let measure = tree
                .children(0)
                .find(|&(id, _, _)| *tree.action(id) == 0)
                .unwrap()
                .0;
            let child = tree.anode(measure).first_child;
            assert_eq!(tree.anode(measure).num_children, 1);
            let o1 = *tree.label(child);
            let t = o1.tanh();
            if t.abs() < 0.4 {
                continue; // too close to the unweighted mean 0 to tell them apart
            }
            let b = tree.bucket(child);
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
            for (id, n, q) in tree.children(child) {
                let exact = match *tree.action(id) {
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
        let mut b = Bucket::new();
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
        let mut z = Bucket::new();
        z.push(0u8, 0.0, 0.0);
        z.push(1u8, 0.0, sanitize_weight(f64::NAN));
        assert_eq!(z.sample(&mut rng), 1);
    }
}
