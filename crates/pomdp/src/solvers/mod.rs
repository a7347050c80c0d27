//! Online Monte Carlo tree-search solvers: [`Pomcp`] (Silver & Veness 2010) for small
//! discrete observation sets and [`Pomcpow`] (Sunberg & Kochenderfer 2018) for continuous
//! observations, plus the pieces they share: the leaf estimators ([`LeafEstimator`]:
//! [`RandomRollout`], [`PolicyRollout`], [`ValueFunction`]), the action priors
//! ([`ActionPrior`], [`NoPrior`]), the planning record ([`PlanInfo`]), the search settings
//! ([`SearchConfig`], embedded in [`PomcpConfig`] and [`PomcpowConfig`] and validated in one
//! place, [`SearchConfig::validate`]) and the configuration error ([`SolverConfigError`]).
//!
//! A planner is a few parts: its configuration, the depth cap derived from it, its search
//! tree, its leaf estimator and its action prior; [`Pomcp::with_estimator`] and
//! [`Pomcp::with_prior`] (and POMCPOW's) replace one hook and move the rest. Each solver's
//! tree is a type of its own (`pomcp/tree.rs`, `pomcpow/tree.rs`, as POMCPOW.jl's
//! `tree.jl`; the node layouts differ): flat `Vec`s of small node structs addressed by `u32`
//! ids, cleared, not freed, at the start of every planning call (unless [`Pomcp::advance`]
//! kept the subtree of the real history, copied into a second tree of the same type that is
//! swapped in), so once the tree has reached its working size a call allocates only its
//! [`PlanInfo`]. Every random draw comes from the `rng` handed to
//! [`Planner::plan`](crate::Planner::plan): with a query budget (and no time budget) the
//! same seed gives the same action and the same record, bit for bit.
//!
//! Shared conventions:
//! - Node selection is MaxUCB: a child never tried (`n = 0`) is taken first (uniformly at
//!   random among the untried); otherwise the child maximising
//!   `Q + c * sqrt(ln(N + log_offset) / n)` is taken, exact ties broken uniformly at random.
//!   `log_offset = 0` is the textbook rule; `log_offset = 1` is the
//!   `Q + c*sqrt(ln(N+1)/n)` of pomdp-py and of Silver & Veness's code. When
//!   `N + log_offset <= 1` the exploration term is 0.
//! - Depth: a simulation takes at most `depth_cap` steps from the root (tree and leaf
//!   estimate together), where the cap is the smaller of `max_depth` and
//!   [`depth_cap`]`(eps, gamma)` = `ceil(ln eps / ln gamma)`, the first depth at which
//!   `gamma^d <= eps`. (POMCP's `extra_tree_step` option, pomdp-py's convention, lets paths
//!   through existing tree nodes take one step more.)
//! - Budget: iterations stop as soon as either `max_queries` iterations have run or
//!   `max_time` has elapsed, both checked before every iteration.
//! - The final action is the root child with the best `Q` (or the most visits, see
//!   [`FinalAction`]) among the children with `n > 0`; ties go to the earlier child, which
//!   for a fully expanded node is the earlier entry of [`Pomdp::actions`]. With no visited
//!   child (for instance a budget of 0 queries) the first root child is returned, i.e.
//!   `model.actions()[0]` unless an [`ActionPrior`] gave some action a count (or excluded
//!   the first).
//! - Action priors ([`ActionPrior`]) may seed new action nodes with `(n0, q0)` or exclude
//!   an action at a node with `q0 = -inf`. `prior_counts_in_parent` chooses whether `N(h)`
//!   starts at the sum of the children's `n0` (POMCPOW.jl) or at 0 (Silver & Veness's
//!   POMCP code, where priors only weigh the child's `Q`).

mod config;
mod pomcp;
mod pomcpow;

/// POMCP's belief across tree reuse, kept here for the code that found it here; it lives in
/// [`particle`](crate::particle).
pub use crate::particle::ParticleSet;
pub use config::{FinalAction, SearchConfig, SolverConfigError, depth_cap};
pub use pomcp::{NodeStats, Pomcp, PomcpConfig};
pub use pomcpow::{Pomcpow, PomcpowConfig, Widening};

pub(crate) use config::Budget;

use crate::model::{Policy, Pomdp};
use rand::{Rng, RngExt};
use std::time::Duration;

/// Marks "no node" in the `u32` links of the flat trees.
pub(crate) const NONE: u32 = u32::MAX;

/// Why a planning call stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// `max_queries` iterations were run.
    Queries,
    /// `max_time` had elapsed.
    Time,
}

/// Statistics of one action at the root after the search.
#[derive(Clone, Debug, PartialEq)]
pub struct ActionStat<A> {
    /// The action.
    pub action: A,
    /// Visit count `N(root, a)` (prior counts included).
    pub n: u32,
    /// Value estimate `Q(root, a)`.
    pub q: f64,
}

/// The record of one planning call.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanInfo<A> {
    /// Tree queries (simulations from the root) that were run.
    pub iterations: u64,
    /// Model steps simulated inside the tree over all iterations (the steps of leaf
    /// estimates not included): the summed length of the iterations' tree paths.
    pub tree_steps: u64,
    /// Wall-clock time of the whole call.
    pub elapsed: Duration,
    /// Why the search stopped.
    pub stopped_by: StopReason,
    /// The depth cap in force (steps per simulation, tree plus leaf estimate).
    pub depth_cap: usize,
    /// Deepest observation node created, in steps from the root (0: only the root).
    pub tree_depth: usize,
    /// Observation (history) nodes in the tree, root included.
    pub obs_nodes: usize,
    /// Action nodes in the tree.
    pub action_nodes: usize,
    /// The root's count `N(root)`: iterations from non-terminal root states, plus the
    /// root children's prior counts when `prior_counts_in_parent` is set.
    pub root_n: u32,
    /// Root statistics, one entry per root child in tree order.
    pub root: Vec<ActionStat<A>>,
}

impl<A> PlanInfo<A> {
    /// Same search, ignoring the wall-clock time: what "same seed, same result" promises.
    pub fn same_search(&self, other: &Self) -> bool
    where
        A: PartialEq,
    {
        self.iterations == other.iterations
            && self.tree_steps == other.tree_steps
            && self.stopped_by == other.stopped_by
            && self.depth_cap == other.depth_cap
            && self.tree_depth == other.tree_depth
            && self.obs_nodes == other.obs_nodes
            && self.action_nodes == other.action_nodes
            && self.root_n == other.root_n
            && self.root.len() == other.root.len()
            && self
                .root
                .iter()
                .zip(&other.root)
                .all(|(a, b)| a.action == b.action && a.n == b.n && a.q.to_bits() == b.q.to_bits())
    }
}

/// Estimates the value of a state at a leaf of the search tree.
///
/// `steps` (at least 1) is how many steps are left before the depth cap; the estimate is of
/// the discounted return `sum_{k < steps} gamma^k r_k` from `s`. It is never called on a
/// terminal state nor at the cap. Implementations: [`RandomRollout`], [`PolicyRollout`],
/// [`ValueFunction`].
///
/// # Example
/// ```
/// use pomdp::solvers::{LeafEstimator, PolicyRollout, ValueFunction};
/// use pomdp::{Policy, Pomdp, Step};
/// use rand::{Rng, SeedableRng};
///
/// /// Walk right (+1 per step) or stay (0), gamma 0.5.
/// struct Walk;
/// impl Pomdp for Walk {
///     type State = i32;
///     type Action = bool;
///     type Obs = ();
///     fn discount(&self) -> f64 { 0.5 }
///     fn initial_state<R: Rng + ?Sized>(&self, _: &mut R) -> i32 { 0 }
///     fn step<R: Rng + ?Sized>(&self, s: &i32, a: &bool, _: &mut R) -> Step<i32, ()> {
///         Step { state: s + *a as i32, obs: (), reward: if *a { 1.0 } else { 0.0 } }
///     }
///     fn actions(&self) -> &[bool] { &[true, false] }
/// }
/// struct Right;
/// impl Policy<Walk> for Right {
///     fn action<R: Rng + ?Sized>(&self, _: &Walk, _: &i32, _: &mut R) -> bool { true }
/// }
///
/// let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0);
/// // Three steps of the policy: 1 + 0.5 + 0.25.
/// assert_eq!(PolicyRollout(Right).estimate(&Walk, &0, 3, &mut rng), 1.75);
/// // A closed-form value: the infinite-horizon return of always walking right.
/// let mut v = ValueFunction(|_: &Walk, _: &i32, _steps: usize| 1.0 / (1.0 - 0.5));
/// assert_eq!(v.estimate(&Walk, &0, 3, &mut rng), 2.0);
/// ```
pub trait LeafEstimator<M: Pomdp> {
    /// Value estimate of `s` with `steps` steps to go.
    fn estimate<R: Rng + ?Sized>(
        &mut self,
        model: &M,
        s: &M::State,
        steps: usize,
        rng: &mut R,
    ) -> f64;
}

/// Runs `policy` from `s` for at most `steps` steps (stopping at a terminal state) and
/// returns the discounted return.
#[inline]
fn rollout<M, R, F>(model: &M, s: &M::State, steps: usize, rng: &mut R, mut policy: F) -> f64
where
    M: Pomdp,
    R: Rng + ?Sized,
    F: FnMut(&M, &M::State, &mut R) -> M::Action,
{
    if steps == 0 {
        return 0.0;
    }
    let gamma = model.discount();
    let a = policy(model, s, rng);
    let first = model.step(s, &a, rng);
    let mut total = first.reward;
    let mut state = first.state;
    let mut discount = gamma;
    for _ in 1..steps {
        if model.is_terminal(&state) {
            break;
        }
        let a = policy(model, &state, rng);
        let step = model.step(&state, &a, rng);
        total += discount * step.reward;
        discount *= gamma;
        state = step.state;
    }
    total
}

/// Leaf estimate by a rollout with uniformly random actions ([`Pomdp::sample_action`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct RandomRollout;

impl<M: Pomdp> LeafEstimator<M> for RandomRollout {
    #[inline]
    fn estimate<R: Rng + ?Sized>(
        &mut self,
        model: &M,
        s: &M::State,
        steps: usize,
        rng: &mut R,
    ) -> f64 {
        rollout(model, s, steps, rng, |m, _, r| m.sample_action(r))
    }
}

/// Leaf estimate by a rollout of a state-feedback [`Policy`].
#[derive(Clone, Copy, Debug, Default)]
pub struct PolicyRollout<P>(pub P);

impl<M: Pomdp, P: Policy<M>> LeafEstimator<M> for PolicyRollout<P> {
    #[inline]
    fn estimate<R: Rng + ?Sized>(
        &mut self,
        model: &M,
        s: &M::State,
        steps: usize,
        rng: &mut R,
    ) -> f64 {
        let policy = &self.0;
        rollout(model, s, steps, rng, |m, st, r| policy.action(m, st, r))
    }
}

/// Leaf estimate by a value function `f(model, s, steps)`, for instance a heuristic or an
/// offline solution; `ValueFunction(|_, _, _| 0.0)` turns leaf estimates off.
#[derive(Clone, Copy, Debug, Default)]
pub struct ValueFunction<F>(pub F);

impl<M, F> LeafEstimator<M> for ValueFunction<F>
where
    M: Pomdp,
    F: FnMut(&M, &M::State, usize) -> f64,
{
    #[inline]
    fn estimate<R: Rng + ?Sized>(
        &mut self,
        model: &M,
        s: &M::State,
        steps: usize,
        _rng: &mut R,
    ) -> f64 {
        (self.0)(model, s, steps)
    }
}

/// Prior knowledge for new action nodes: an initial visit count `n0` and value `q0`
/// (Silver & Veness's "preferred actions": e.g. `(10, 1.0)` for a preferred action and
/// `(0, 0.0)` otherwise).
///
/// Called once per action node when it is created, with the state of the simulation that
/// created it. Whether the parent's count `N(h)` starts at the sum of the children's `n0`
/// is the solver's `prior_counts_in_parent` setting. Special values:
/// - `q0 = f64::NEG_INFINITY` excludes the action at that node (Silver & Veness's
///   illegal actions): it is never selected, never counted as untried and never returned,
///   unless every child of the node is excluded, in which case the first child is used
///   (its value stays -inf, no NaN arises). Its `n0` is not added to `N(h)`.
/// - any other non-finite `q0` (NaN, +inf) is ignored: the node starts at `(0, 0)`.
///
/// Closures `FnMut(&M, &M::State, &M::Action) -> (u32, f64)` implement it.
///
/// # Example
/// ```
/// use pomdp::solvers::{Pomcp, PomcpConfig, SearchConfig};
/// use pomdp::{Belief, Planner, Pomdp, Step};
/// use rand::{Rng, SeedableRng};
///
/// /// Three arms paying 0, 1 and 2; arm 2 is "illegal" in state 0.
/// struct Arms;
/// impl Pomdp for Arms {
///     type State = u8;
///     type Action = u8;
///     type Obs = ();
///     fn discount(&self) -> f64 { 0.9 }
///     fn initial_state<R: Rng + ?Sized>(&self, _: &mut R) -> u8 { 0 }
///     fn step<R: Rng + ?Sized>(&self, s: &u8, a: &u8, _: &mut R) -> Step<u8, ()> {
///         Step { state: *s, obs: (), reward: *a as f64 }
///     }
///     fn actions(&self) -> &[u8] { &[0, 1, 2] }
/// }
/// struct Zero;
/// impl Belief<u8> for Zero {
///     fn sample<R: Rng + ?Sized>(&self, _: &mut R) -> u8 { 0 }
/// }
///
/// // Arm 1 is preferred (10 visits of value 1); arm 2 is excluded where s == 0.
/// let prior = |_: &Arms, s: &u8, a: &u8| match a {
///     1 => (10, 1.0),
///     2 if *s == 0 => (0, f64::NEG_INFINITY),
///     _ => (0, 0.0),
/// };
/// let search = SearchConfig { max_depth: Some(1), max_queries: Some(100), ..Default::default() };
/// let config = PomcpConfig { search, ..Default::default() };
/// let mut planner = Pomcp::new(&Arms, config).unwrap().with_prior(prior);
/// let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0);
/// let (a, info) = planner.plan(&Arms, &Zero, &mut rng);
/// assert_eq!(a, 1);
/// assert_eq!(info.root[2].n, 0); // never tried
/// ```
pub trait ActionPrior<M: Pomdp> {
    /// `(n0, q0)` for action `a` at a new node reached with state `s`.
    fn prior(&mut self, model: &M, s: &M::State, a: &M::Action) -> (u32, f64);
}

/// No prior knowledge: every action node starts at `n = 0`, `Q = 0`.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoPrior;

impl<M: Pomdp> ActionPrior<M> for NoPrior {
    #[inline(always)]
    fn prior(&mut self, _: &M, _: &M::State, _: &M::Action) -> (u32, f64) {
        (0, 0.0)
    }
}

impl<M, F> ActionPrior<M> for F
where
    M: Pomdp,
    F: FnMut(&M, &M::State, &M::Action) -> (u32, f64),
{
    #[inline]
    fn prior(&mut self, model: &M, s: &M::State, a: &M::Action) -> (u32, f64) {
        self(model, s, a)
    }
}

/// Calls the prior: keeps a finite value or -inf (exclusion), drops NaN and +inf.
#[inline(always)]
pub(crate) fn checked_prior<M: Pomdp, P: ActionPrior<M>>(
    prior: &mut P,
    model: &M,
    s: &M::State,
    a: &M::Action,
) -> (u32, f64) {
    let (n0, q0) = prior.prior(model, s, a);
    if q0.is_finite() || q0 == f64::NEG_INFINITY {
        (n0, q0)
    } else {
        (0, 0.0)
    }
}

/// What a new child adds to its parent's count.
#[inline(always)]
pub(crate) fn parent_share(n0: u32, q0: f64, counts_in_parent: bool) -> u32 {
    if counts_in_parent && q0 != f64::NEG_INFINITY {
        n0
    } else {
        0
    }
}

/// The running-mean backup of one action node (an excluded node keeps its -inf).
#[inline(always)]
pub(crate) fn backup(n: &mut u32, q: &mut f64, g: f64) {
    *n = n.saturating_add(1);
    if *q != f64::NEG_INFINITY {
        *q += (g - *q) / *n as f64;
    }
}

/// The UCB exploration numerator `ln(N + offset)`, 0 when the argument is at most 1.
#[inline(always)]
pub(crate) fn ucb_log(total_n: u32, offset: f64) -> f64 {
    let x = total_n as f64 + offset;
    if x > 1.0 { x.ln() } else { 0.0 }
}

/// MaxUCB over `children`, given as `(id, n, q)`: an untried child (n = 0) first, uniformly
/// among the untried; else the largest `q + c*sqrt(ln_n/n)`, exact ties uniformly at random.
/// Children with `q = -inf` are excluded; if all are, the first child is returned.
/// `children` must not be empty. The iterator is walked twice when there are untried
/// children, so that one random draw picks among them.
#[inline(always)]
pub(crate) fn select_ucb<I, R>(children: I, ln_n: f64, c: f64, rng: &mut R) -> u32
where
    I: Iterator<Item = (u32, u32, f64)> + Clone,
    R: Rng + ?Sized,
{
    select_ucb_by(children, |n| c * (ln_n / n as f64).sqrt(), rng)
}

/// Counts below which [`UcbBonus`] keeps its factors in tables.
const UCB_TABLE: usize = 2048;

/// UCB's exploration bonus `c sqrt(ln(N + offset) / n)` computed as `c sqrt(ln(N +
/// offset))` times `1 / sqrt(n)`, each factor taken from a table for counts below
/// [`UCB_TABLE`] (computed once, for one `c` and offset), so that a selection costs no
/// logarithm and no division or square root per child. The product rounds differently from
/// the direct expression (by a few ulps), which can only move exact ties.
#[derive(Clone, Debug)]
pub(crate) struct UcbBonus {
    c: f64,
    offset: f64,
    /// `c sqrt(ucb_log(N, offset))` for `N < UCB_TABLE`.
    scale: Vec<f64>,
    /// `1 / sqrt(n)` for `n < UCB_TABLE` (index 0 unused).
    inv_sqrt: Vec<f64>,
}

impl UcbBonus {
    pub(crate) fn new(c: f64, offset: f64) -> Self {
        UcbBonus {
            c,
            offset,
            scale: (0..UCB_TABLE as u32)
                .map(|n| c * ucb_log(n, offset).sqrt())
                .collect(),
            inv_sqrt: (0..UCB_TABLE).map(|n| 1.0 / (n as f64).sqrt()).collect(),
        }
    }

    /// `c sqrt(ln(N + offset))` for a parent with `total_n` visits.
    #[inline(always)]
    pub(crate) fn scale(&self, total_n: u32) -> f64 {
        match self.scale.get(total_n as usize) {
            Some(&s) => s,
            None => self.c * ucb_log(total_n, self.offset).sqrt(),
        }
    }

    /// `1 / sqrt(n)` for a child with `n > 0` visits.
    #[inline(always)]
    pub(crate) fn inv_sqrt(&self, n: u32) -> f64 {
        match self.inv_sqrt.get(n as usize) {
            Some(&s) => s,
            None => 1.0 / (n as f64).sqrt(),
        }
    }
}

/// [`select_ucb`] with the exploration bonus of a child with `n > 0` visits given as
/// `bonus(n)`: the score is `q + bonus(n)`.
#[inline(always)]
pub(crate) fn select_ucb_by<I, R, B>(children: I, bonus: B, rng: &mut R) -> u32
where
    I: Iterator<Item = (u32, u32, f64)> + Clone,
    R: Rng + ?Sized,
    B: Fn(u32) -> f64,
{
    let mut untried = 0u32;
    let mut first = NONE;
    let mut best = NONE;
    let mut best_score = f64::NEG_INFINITY;
    let mut ties = 0u32;
    for (id, n, q) in children.clone() {
        if first == NONE {
            first = id;
        }
        if q == f64::NEG_INFINITY {
            continue;
        }
        if n == 0 {
            untried += 1;
            continue;
        }
        if untried > 0 {
            continue;
        }
        let score = q + bonus(n);
        if score > best_score || best == NONE {
            best_score = score;
            best = id;
            ties = 1;
        } else if score == best_score {
            ties += 1;
            if rng.random_range(0..ties) == 0 {
                best = id;
            }
        }
    }
    if untried > 0 {
        let mut k = if untried == 1 {
            0
        } else {
            rng.random_range(0..untried)
        };
        for (id, n, q) in children {
            if n == 0 && q != f64::NEG_INFINITY {
                if k == 0 {
                    return id;
                }
                k -= 1;
            }
        }
    }
    if best == NONE { first } else { best }
}

/// The final action's child among `(id, n, q)`: best `q` (or most visits) among the
/// children with `n > 0` that are not excluded (`q = -inf`), ties to the earlier; else the
/// first child that is not excluded; else the first child.
pub(crate) fn select_final<I>(children: I, rule: FinalAction) -> u32
where
    I: Iterator<Item = (u32, u32, f64)>,
{
    let mut first = NONE;
    let mut first_allowed = NONE;
    let mut best = NONE;
    let mut best_q = f64::NEG_INFINITY;
    let mut best_n = 0u32;
    for (id, n, q) in children {
        if first == NONE {
            first = id;
        }
        if q == f64::NEG_INFINITY {
            continue;
        }
        if first_allowed == NONE {
            first_allowed = id;
        }
        if n == 0 {
            continue;
        }
        let better = match rule {
            FinalAction::BestQ => best == NONE || q > best_q,
            FinalAction::MostVisited => best == NONE || n > best_n,
        };
        if better {
            best = id;
            best_q = q;
            best_n = n;
        }
    }
    if best != NONE {
        best
    } else if first_allowed != NONE {
        first_allowed
    } else {
        first
    }
}

/// Weight of a bucket entry: a negative or non-finite likelihood counts as 0.
#[inline(always)]
pub(crate) fn sanitize_weight(w: f64) -> f64 {
    if w.is_finite() && w > 0.0 { w } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn kids(v: &[(u32, f64)]) -> impl Iterator<Item = (u32, u32, f64)> + Clone + '_ {
        v.iter().enumerate().map(|(i, &(n, q))| (i as u32, n, q))
    }

    #[test]
    fn ucb_formula_matches_hand_calculation() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
        // N = 3, children (n=2, Q=1) and (n=1, Q=0.5).
        // c = 1: 1 + sqrt(ln3/2) = 1.7412 vs 0.5 + sqrt(ln3) = 1.5481 -> child 0.
        // c = 2: 1 + 2*0.7412 = 2.4823 vs 0.5 + 2*1.0481 = 2.5963 -> child 1.
        let v = [(2, 1.0), (1, 0.5)];
        let ln3 = ucb_log(3, 0.0);
        assert!((ln3 - 1.0986122886681098).abs() < 1e-15);
        assert_eq!(select_ucb(kids(&v), ln3, 1.0, &mut rng), 0);
        assert_eq!(select_ucb(kids(&v), ln3, 2.0, &mut rng), 1);
        // Crossover c* solves 1 + c*0.74115 = 0.5 + c*1.04815: c* = 0.5/0.30700 = 1.6287.
        assert_eq!(select_ucb(kids(&v), ln3, 1.62, &mut rng), 0);
        assert_eq!(select_ucb(kids(&v), ln3, 1.64, &mut rng), 1);
        // pomdp-py offset: ln(N+1) = ln 4; with c = 1.5: 1 + 1.5*sqrt(ln4/2) = 2.2488,
        // 0.5 + 1.5*sqrt(ln4) = 2.2661 -> child 1, while ln 3 gives 2.1117 vs 2.0722 -> 0.
        assert_eq!(select_ucb(kids(&v), ucb_log(3, 1.0), 1.5, &mut rng), 1);
        assert_eq!(select_ucb(kids(&v), ucb_log(3, 0.0), 1.5, &mut rng), 0);
    }

    /// The tabled bonus equals the direct expression `c sqrt(ln(N + offset) / n)` to a few
    /// ulps, inside and beyond the tables, with and without an offset.
    #[test]
    fn tabled_ucb_bonus_is_the_direct_expression() {
        for (c, offset) in [(20.0, 0.0), (1.0, 1.0), (0.3, 2.5)] {
            let b = UcbBonus::new(c, offset);
            for total in (0..3000u32).chain([10_000, 1 << 20, u32::MAX]) {
                for n in [1u32, 2, 3, 7, 50, 999, 2047, 2048, 5000, total.max(1)] {
                    let direct = c * (ucb_log(total, offset) / n as f64).sqrt();
                    let tabled = b.scale(total) * b.inv_sqrt(n);
                    assert!(
                        (tabled - direct).abs() <= 4.0 * f64::EPSILON * direct,
                        "c {c} offset {offset} N {total} n {n}: {tabled} vs {direct}"
                    );
                }
            }
        }
        // By hand: c = 2, N = 3, n = 2: 2 sqrt(ln 3 / 2) = 2 sqrt(0.549306) = 1.4823038...
        let b = UcbBonus::new(2.0, 0.0);
        assert!((b.scale(3) * b.inv_sqrt(2) - 1.482_303_807_4).abs() < 1e-9);
    }

    #[test]
    fn ucb_log_is_zero_below_one() {
        assert_eq!(ucb_log(0, 0.0), 0.0);
        assert_eq!(ucb_log(1, 0.0), 0.0);
        assert!((ucb_log(0, 1.0)).abs() < 1e-300);
        assert!((ucb_log(1, 1.0) - std::f64::consts::LN_2).abs() < 1e-15);
    }

    #[test]
    fn untried_child_goes_first() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        // Child 1 is untried; child 0 has a huge Q.
        let v = [(5, 1e9), (0, 0.0), (3, 2.0)];
        for _ in 0..100 {
            assert_eq!(select_ucb(kids(&v), ucb_log(8, 0.0), 1.0, &mut rng), 1);
        }
    }

    #[test]
    fn untried_ties_are_random_and_cover_every_child() {
        // Three untried among four: each must come up, with frequency near 1/3.
        let v = [(0, 0.0), (4, 100.0), (0, 0.0), (0, 0.0)];
        let mut counts = [0u32; 4];
        for seed in 0..3000 {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            counts[select_ucb(kids(&v), ucb_log(4, 0.0), 1.0, &mut rng) as usize] += 1;
        }
        assert_eq!(counts[1], 0);
        // Binomial(3000, 1/3): sd = 25.8; allow 5 sd around 1000.
        for i in [0, 2, 3] {
            assert!((counts[i] as i64 - 1000).abs() < 130, "{counts:?}");
        }
    }

    #[test]
    fn exact_ucb_ties_are_random_and_cover_every_child() {
        // Children 0, 2 and 3 have the same (n, Q) and so the same score; child 1 is lower.
        let v = [(3, 1.0), (3, 0.5), (3, 1.0), (3, 1.0)];
        let mut counts = [0u32; 4];
        for seed in 0..3000 {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            counts[select_ucb(kids(&v), ucb_log(12, 0.0), 1.0, &mut rng) as usize] += 1;
        }
        assert_eq!(counts[1], 0);
        for i in [0, 2, 3] {
            assert!((counts[i] as i64 - 1000).abs() < 130, "{counts:?}");
        }
    }

    #[test]
    fn excluded_children_are_never_selected() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
        let ninf = f64::NEG_INFINITY;
        // Child 0 is excluded and untried, child 2 excluded with a count; 1 and 3 tie.
        let v = [(0, ninf), (4, 1.0), (7, ninf), (4, 1.0)];
        let mut seen = [0u32; 4];
        for _ in 0..200 {
            seen[select_ucb(kids(&v), ucb_log(13, 0.0), 5.0, &mut rng) as usize] += 1;
        }
        assert_eq!((seen[0], seen[2]), (0, 0));
        assert!(seen[1] > 0 && seen[3] > 0, "{seen:?}");
        // All excluded: the first child, no panic.
        let all = [(0, ninf), (3, ninf)];
        assert_eq!(select_ucb(kids(&all), 0.0, 1.0, &mut rng), 0);
        assert_eq!(select_final(kids(&all), FinalAction::BestQ), 0);
        // Final choice skips excluded children, visited or not.
        let f = [(9, ninf), (0, 0.0), (2, -3.0)];
        assert_eq!(select_final(kids(&f), FinalAction::MostVisited), 2);
        let f = [(0, ninf), (0, 0.0)];
        assert_eq!(select_final(kids(&f), FinalAction::BestQ), 1);
    }

    #[test]
    fn backup_is_a_running_mean_and_keeps_exclusion() {
        let (mut n, mut q) = (0u32, 0.0);
        for g in [3.0, 5.0, 10.0] {
            backup(&mut n, &mut q, g);
        }
        assert_eq!((n, q), (3, 6.0));
        // A prior (10, 1.0) then one return of 12: (10*1 + 12)/11 = 2.
        let (mut n, mut q) = (10u32, 1.0);
        backup(&mut n, &mut q, 12.0);
        assert_eq!((n, q), (11, 2.0));
        let (mut n, mut q) = (0u32, f64::NEG_INFINITY);
        backup(&mut n, &mut q, 1.0);
        assert_eq!((n, q), (1, f64::NEG_INFINITY));
    }

    #[test]
    fn final_action_rules() {
        let v = [(0, 50.0), (4, 1.0), (9, 0.5), (4, 1.0)];
        assert_eq!(select_final(kids(&v), FinalAction::BestQ), 1);
        assert_eq!(select_final(kids(&v), FinalAction::MostVisited), 2);
        let none = [(0, 0.0), (0, 0.0)];
        assert_eq!(select_final(kids(&none), FinalAction::BestQ), 0);
    }

    #[test]
    fn depth_cap_hand_values() {
        // ln 0.01 / ln 0.95 = -4.605170 / -0.051293 = 89.78 -> 90.
        assert_eq!(depth_cap(0.01, 0.95).unwrap(), 90);
        // ln 0.1 / ln 0.5 = 3.32 -> 4; and 0.5^4 = 0.0625 <= 0.1 < 0.5^3 = 0.125.
        assert_eq!(depth_cap(0.1, 0.5).unwrap(), 4);
        // Exact power: 0.5^2 = 0.25.
        assert_eq!(depth_cap(0.25, 0.5).unwrap(), 2);
        assert!(matches!(
            depth_cap(0.01, 1.0),
            Err(SolverConfigError::NoDepthCap { .. })
        ));
        assert_eq!(
            depth_cap(f64::NAN, 0.9).unwrap_err().to_string(),
            "solver config: eps = NaN is out of range; allowed: (0, 1)"
        );
        assert_eq!(
            depth_cap(0.1, 0.0).unwrap_err().to_string(),
            "solver config: gamma = 0 is out of range; allowed: (0, 1]"
        );
    }
}
