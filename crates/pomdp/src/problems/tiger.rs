//! The Tiger problem (Kaelbling, Littman & Cassandra 1998).
//!
//! A tiger sits behind one of two doors, the treasure behind the other. Listening costs 1 and
//! reports the tiger's side correctly with probability 0.85; opening the treasure door pays
//! +10, the tiger door -100. Opening either door resets the tiger uniformly and the
//! observation that follows an open is uniform (it carries no information). Rewards depend on
//! the state before the transition. Discount 0.95.
//!
//! Two forms:
//! - continuing ([`Tiger::new`], the default): the problem goes on after an open; its optimal
//!   value from the uniform belief is V*(b0) = 19.37 (infinite horizon), and 19.25 for the
//!   first 100 steps (what a 100-step episode scores); the optimal policy opens after two
//!   more of one observation than the other (exact value iteration in the tests);
//! - episodic ([`Tiger::episodic`], the scoring of pomdp-py's benchmark script): the first
//!   open moves to the terminal state [`TigerState::Done`]; optimum 3.77.
//!
//! [`TigerExactBelief`] is the exact Bayes filter (one probability), for tests and for
//! planners that want an exact root belief.

use super::ProblemError;
use crate::model::{Belief, ObservationModel, Pomdp, Step, Updater};
use bounds::{Interval, check};
use rand::{Rng, RngExt};

/// Where the tiger is (or, in the episodic form, that the episode is over).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum TigerState {
    /// Tiger behind the left door.
    TigerLeft,
    /// Tiger behind the right door.
    TigerRight,
    /// Terminal state of the episodic form, reached by opening a door.
    Done,
}

/// The three actions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum TigerAction {
    /// Listen (-1), hear the tiger's side with probability `listen_accuracy`.
    Listen,
    /// Open the left door.
    OpenLeft,
    /// Open the right door.
    OpenRight,
}

/// What the agent hears.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum TigerObs {
    /// The tiger seems to be on the left.
    HearLeft,
    /// The tiger seems to be on the right.
    HearRight,
}

const ACTIONS: [TigerAction; 3] = [
    TigerAction::Listen,
    TigerAction::OpenLeft,
    TigerAction::OpenRight,
];

/// The Tiger POMDP.
///
/// # Example
/// ```
/// use pomdp::problems::tiger::{Tiger, TigerAction, TigerState};
/// use pomdp::Pomdp;
/// use rand::SeedableRng;
///
/// let tiger = Tiger::new();
/// let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
/// let step = tiger.step(&TigerState::TigerLeft, &TigerAction::OpenRight, &mut rng);
/// assert_eq!(step.reward, 10.0);
/// assert!(!tiger.is_terminal(&step.state)); // continuing form: the tiger is reset
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Tiger {
    discount: f64,
    listen_accuracy: f64,
    episodic: bool,
}

impl Default for Tiger {
    fn default() -> Self {
        Self::new()
    }
}

impl Tiger {
    /// Reward for listening.
    pub const LISTEN_REWARD: f64 = -1.0;
    /// Reward for opening the treasure door.
    pub const TREASURE_REWARD: f64 = 10.0;
    /// Reward for opening the tiger door.
    pub const TIGER_REWARD: f64 = -100.0;

    /// The standard continuing problem: gamma 0.95, accuracy 0.85.
    pub fn new() -> Self {
        Self {
            discount: 0.95,
            listen_accuracy: 0.85,
            episodic: false,
        }
    }

    /// The episodic form: the first door opening ends the episode (pomdp-py's scoring).
    pub fn episodic() -> Self {
        Self {
            episodic: true,
            ..Self::new()
        }
    }

    /// Custom parameters. `discount` must lie in (0, 1], `listen_accuracy` in [0, 1].
    pub fn with_params(
        discount: f64,
        listen_accuracy: f64,
        episodic: bool,
    ) -> Result<Self, ProblemError> {
        check("discount", discount, Interval::open_closed(0.0, 1.0))?;
        check(
            "listen_accuracy",
            listen_accuracy,
            Interval::closed(0.0, 1.0),
        )?;
        Ok(Self {
            discount,
            listen_accuracy,
            episodic,
        })
    }

    /// Probability that listening reports the tiger's true side.
    pub fn listen_accuracy(&self) -> f64 {
        self.listen_accuracy
    }

    /// True for the episodic form.
    pub fn is_episodic(&self) -> bool {
        self.episodic
    }

    /// Reward of taking `a` in `s` (depends on the state before the transition only).
    pub fn reward(&self, s: &TigerState, a: &TigerAction) -> f64 {
        match (s, a) {
            (TigerState::Done, _) => 0.0,
            (_, TigerAction::Listen) => Self::LISTEN_REWARD,
            (TigerState::TigerLeft, TigerAction::OpenLeft)
            | (TigerState::TigerRight, TigerAction::OpenRight) => Self::TIGER_REWARD,
            _ => Self::TREASURE_REWARD,
        }
    }

    /// Transition probability T(sp | s, a).
    pub fn transition_prob(&self, s: &TigerState, a: &TigerAction, sp: &TigerState) -> f64 {
        match (s, a) {
            (TigerState::Done, _) => f64::from(*sp == TigerState::Done),
            (_, TigerAction::Listen) => f64::from(sp == s),
            _ if self.episodic => f64::from(*sp == TigerState::Done),
            _ => {
                if *sp == TigerState::Done {
                    0.0
                } else {
                    0.5
                }
            }
        }
    }
}

impl Pomdp for Tiger {
    type State = TigerState;
    type Action = TigerAction;
    type Obs = TigerObs;

    fn discount(&self) -> f64 {
        self.discount
    }

    fn initial_state<R: Rng + ?Sized>(&self, rng: &mut R) -> TigerState {
        if rng.random_bool(0.5) {
            TigerState::TigerLeft
        } else {
            TigerState::TigerRight
        }
    }

    fn step<R: Rng + ?Sized>(
        &self,
        s: &TigerState,
        a: &TigerAction,
        rng: &mut R,
    ) -> Step<TigerState, TigerObs> {
        let reward = self.reward(s, a);
        let state = match (s, a) {
            (TigerState::Done, _) => TigerState::Done,
            (_, TigerAction::Listen) => *s,
            _ if self.episodic => TigerState::Done,
            _ => self.initial_state(rng),
        };
        let obs = match (a, state) {
            (TigerAction::Listen, TigerState::TigerLeft) => {
                if rng.random_bool(self.listen_accuracy) {
                    TigerObs::HearLeft
                } else {
                    TigerObs::HearRight
                }
            }
            (TigerAction::Listen, TigerState::TigerRight) => {
                if rng.random_bool(self.listen_accuracy) {
                    TigerObs::HearRight
                } else {
                    TigerObs::HearLeft
                }
            }
            _ => {
                if rng.random_bool(0.5) {
                    TigerObs::HearLeft
                } else {
                    TigerObs::HearRight
                }
            }
        };
        Step { state, obs, reward }
    }

    fn is_terminal(&self, s: &TigerState) -> bool {
        *s == TigerState::Done
    }

    fn actions(&self) -> &[TigerAction] {
        &ACTIONS
    }
}

impl ObservationModel for Tiger {
    fn obs_likelihood(
        &self,
        _s: &TigerState,
        a: &TigerAction,
        sp: &TigerState,
        o: &TigerObs,
    ) -> f64 {
        match (a, sp, o) {
            (TigerAction::Listen, TigerState::TigerLeft, TigerObs::HearLeft)
            | (TigerAction::Listen, TigerState::TigerRight, TigerObs::HearRight) => {
                self.listen_accuracy
            }
            (TigerAction::Listen, TigerState::TigerLeft, TigerObs::HearRight)
            | (TigerAction::Listen, TigerState::TigerRight, TigerObs::HearLeft) => {
                1.0 - self.listen_accuracy
            }
            _ => 0.5,
        }
    }
}

/// The exact Tiger belief: the probability that the tiger is on the left (and, in the
/// episodic form, that the episode is over).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TigerExactBelief {
    /// P(tiger behind the left door), conditioned on the episode not being over.
    pub p_left: f64,
    /// True once a door has been opened in the episodic form.
    pub done: bool,
}

impl Belief<TigerState> for TigerExactBelief {
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> TigerState {
        if self.done {
            TigerState::Done
        } else if rng.random_bool(self.p_left.clamp(0.0, 1.0)) {
            TigerState::TigerLeft
        } else {
            TigerState::TigerRight
        }
    }
}

/// Exact Bayes updater for [`Tiger`], producing [`TigerExactBelief`].
///
/// # Example
/// ```
/// use pomdp::problems::tiger::{Tiger, TigerAction, TigerExactUpdater, TigerObs};
/// use pomdp::Updater;
/// use rand::SeedableRng;
///
/// let tiger = Tiger::new();
/// let mut up = TigerExactUpdater;
/// let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0);
/// let mut b = up.initial_belief(&tiger, &mut rng);
/// up.update(&tiger, &mut b, &TigerAction::Listen, &TigerObs::HearLeft, &mut rng);
/// assert!((b.p_left - 0.85).abs() < 1e-12);
/// ```
#[derive(Clone, Copy, Debug, Default)]
pub struct TigerExactUpdater;

impl Updater<Tiger> for TigerExactUpdater {
    type Belief = TigerExactBelief;

    fn initial_belief<R: Rng + ?Sized>(&mut self, _model: &Tiger, _rng: &mut R) -> Self::Belief {
        TigerExactBelief {
            p_left: 0.5,
            done: false,
        }
    }

    fn update<R: Rng + ?Sized>(
        &mut self,
        model: &Tiger,
        belief: &mut Self::Belief,
        a: &TigerAction,
        o: &TigerObs,
        _rng: &mut R,
    ) {
        if belief.done {
            return;
        }
        match a {
            TigerAction::Listen => {
                let acc = model.listen_accuracy;
                let (l_left, l_right) = match o {
                    TigerObs::HearLeft => (acc, 1.0 - acc),
                    TigerObs::HearRight => (1.0 - acc, acc),
                };
                let num = l_left * belief.p_left;
                let den = num + l_right * (1.0 - belief.p_left);
                // An impossible observation (accuracy 0 or 1) leaves the belief as it was
                // rather than dividing by zero.
                if den > 0.0 {
                    belief.p_left = num / den;
                }
            }
            _ => {
                belief.p_left = 0.5;
                belief.done = model.episodic;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn rewards_follow_the_state_before_the_transition() {
        let t = Tiger::new();
        use TigerAction::*;
        use TigerState::*;
        assert_eq!(t.reward(&TigerLeft, &Listen), -1.0);
        assert_eq!(t.reward(&TigerLeft, &OpenLeft), -100.0);
        assert_eq!(t.reward(&TigerLeft, &OpenRight), 10.0);
        assert_eq!(t.reward(&TigerRight, &OpenRight), -100.0);
        assert_eq!(t.reward(&TigerRight, &OpenLeft), 10.0);
    }

    #[test]
    fn sampled_transitions_and_observations_match_the_tables() {
        // Empirical frequencies from `step` against transition_prob / obs_likelihood.
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let n = 200_000;
        for episodic in [false, true] {
            let t = Tiger::with_params(0.95, 0.85, episodic).unwrap();
            for s in [TigerState::TigerLeft, TigerState::TigerRight] {
                for a in ACTIONS {
                    let mut counts = [[0usize; 2]; 3];
                    for _ in 0..n {
                        let st = t.step(&s, &a, &mut rng);
                        assert_eq!(st.reward, t.reward(&s, &a));
                        counts[st.state as usize][st.obs as usize] += 1;
                    }
                    for sp in [
                        TigerState::TigerLeft,
                        TigerState::TigerRight,
                        TigerState::Done,
                    ] {
                        for o in [TigerObs::HearLeft, TigerObs::HearRight] {
                            let p =
                                t.transition_prob(&s, &a, &sp) * t.obs_likelihood(&s, &a, &sp, &o);
                            let f = counts[sp as usize][o as usize] as f64 / n as f64;
                            let se = (p * (1.0 - p) / n as f64).sqrt();
                            assert!(
                                (f - p).abs() <= 5.0 * se + 1e-12,
                                "{s:?} {a:?} {sp:?} {o:?}: {f} vs {p}"
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn episodic_form_terminates_at_first_open() {
        let t = Tiger::episodic();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let st = t.step(&TigerState::TigerLeft, &TigerAction::OpenLeft, &mut rng);
        assert_eq!(st.state, TigerState::Done);
        assert!(t.is_terminal(&st.state));
        assert!(!Tiger::new().is_terminal(&TigerState::TigerLeft));
    }

    #[test]
    fn exact_belief_matches_closed_form() {
        // After d more "left" than "right" observations, P(left) = 1 / (1 + (0.15/0.85)^d).
        let t = Tiger::new();
        let mut up = TigerExactUpdater;
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
        let mut b = up.initial_belief(&t, &mut rng);
        let seq = [
            TigerObs::HearLeft,
            TigerObs::HearLeft,
            TigerObs::HearRight,
            TigerObs::HearLeft,
            TigerObs::HearLeft,
        ];
        let mut d = 0i32;
        for o in seq {
            up.update(&t, &mut b, &TigerAction::Listen, &o, &mut rng);
            d += if o == TigerObs::HearLeft { 1 } else { -1 };
            let closed = 1.0 / (1.0 + (0.15f64 / 0.85).powi(d));
            assert!((b.p_left - closed).abs() < 1e-12);
        }
        up.update(
            &t,
            &mut b,
            &TigerAction::OpenLeft,
            &TigerObs::HearLeft,
            &mut rng,
        );
        assert_eq!(b.p_left, 0.5);
    }

    /// Optimal `n`-step values of continuing Tiger on the beliefs reachable from the uniform
    /// one. Those are indexed by the net count `k` of "left" over "right" since the last
    /// open (P(left) = 1 / (1 + (0.15/0.85)^k)), and an open returns to `k = 0`, so value
    /// iteration on `k` is exact. The table spans `|k| <= 2n`; its edge (where the next
    /// count is missing and the edge value stands in) moves inwards one index per
    /// iteration, so after `n` iterations every `|k| <= n` is exact. Returns
    /// `(V_n(k), Q_n(k, a))` at index `k + 2n`, actions in [`ACTIONS`] order.
    fn chain_values(t: &Tiger, n: usize) -> (Vec<f64>, Vec<[f64; 3]>) {
        let g = t.discount();
        let acc = t.listen_accuracy();
        let m = 2 * n as i64;
        let size = (2 * m + 1) as usize;
        let at = |k: i64| (k.clamp(-m, m) + m) as usize;
        let p_left = |k: i64| 1.0 / (1.0 + ((1.0 - acc) / acc).powi(k as i32));
        let mut v = vec![0.0; size];
        let mut q = vec![[0.0; 3]; size];
        for _ in 0..n {
            let mut next = vec![0.0; size];
            for k in -m..=m {
                let p = p_left(k);
                let hear_left = acc * p + (1.0 - acc) * (1.0 - p);
                let listen = Tiger::LISTEN_REWARD
                    + g * (hear_left * v[at(k + 1)] + (1.0 - hear_left) * v[at(k - 1)]);
                let open = |p_tiger: f64| {
                    p_tiger * Tiger::TIGER_REWARD
                        + (1.0 - p_tiger) * Tiger::TREASURE_REWARD
                        + g * v[at(0)]
                };
                let i = at(k);
                q[i] = [listen, open(p), open(1.0 - p)];
                next[i] = q[i].iter().copied().fold(f64::NEG_INFINITY, f64::max);
            }
            v = next;
        }
        (v, q)
    }

    /// Optimal `depth`-step value of a belief by full expectimax, with the belief updated by
    /// Bayes' rule from the model's own tables (`reward`, `transition_prob`,
    /// `obs_likelihood`): independent of the net-count indexing of `chain_values`.
    fn expectimax(t: &Tiger, b_left: f64, depth: usize) -> f64 {
        if depth == 0 {
            return 0.0;
        }
        let states = [TigerState::TigerLeft, TigerState::TigerRight];
        let b = [b_left, 1.0 - b_left];
        let mut best = f64::NEG_INFINITY;
        for a in ACTIONS {
            let mut value: f64 = (0..2).map(|i| b[i] * t.reward(&states[i], &a)).sum();
            for o in [TigerObs::HearLeft, TigerObs::HearRight] {
                // Unnormalised next belief over (left, right).
                let mut nb = [0.0; 2];
                for (j, sp) in states.iter().enumerate() {
                    for (i, s) in states.iter().enumerate() {
                        nb[j] +=
                            b[i] * t.transition_prob(s, &a, sp) * t.obs_likelihood(s, &a, sp, &o);
                    }
                }
                let p_o = nb[0] + nb[1];
                if p_o > 0.0 {
                    value += t.discount() * p_o * expectimax(t, nb[0] / p_o, depth - 1);
                }
            }
            best = best.max(value);
        }
        best
    }

    #[test]
    fn exact_value_of_continuing_tiger() {
        let t = Tiger::new();
        // The net-count recursion against full expectimax on the belief, short horizons.
        for n in 1..=7 {
            let (v, _) = chain_values(&t, n);
            let direct = expectimax(&t, 0.5, n);
            assert!(
                (v[2 * n] - direct).abs() < 1e-9,
                "n = {n}: {} vs {direct}",
                v[2 * n]
            );
        }
        // Infinite horizon: 400 steps leave at most 0.95^400 * 100 / 0.05 = 2.4e-6.
        let (v_inf, q_inf) = chain_values(&t, 400);
        let v_inf0 = v_inf[800];
        // The published optimum of tiger.95 from the uniform belief.
        assert!((v_inf0 - 19.37).abs() < 0.005, "V*(b0) = {v_inf0}");
        // The 100-step value pomdp-bench scores lies below it by gamma^100 times a value
        // between min V* = V*(b0) (uniform belief) and max V* = 10 + gamma V*(b0) (certainty).
        let (v_100, _) = chain_values(&t, 100);
        let gap = v_inf0 - v_100[200];
        let g100 = t.discount().powi(100);
        assert!(gap >= g100 * v_inf0 - 1e-6, "gap {gap}");
        assert!(
            gap <= g100 * (10.0 + t.discount() * v_inf0) + 1e-6,
            "gap {gap}"
        );
        // The optimal policy listens at |k| <= 1 and opens the far door at |k| >= 2, where
        // opening beats listening once more by less than 1.
        for k in -6i64..=6 {
            let q = q_inf[(k + 800) as usize];
            let best = (0..3).max_by(|&a, &b| q[a].total_cmp(&q[b])).unwrap();
            let want = match k {
                -1..=1 => 0,
                k if k >= 2 => 2, // tiger likely left: open right
                _ => 1,
            };
            assert_eq!(best, want, "k = {k}: {q:?}");
        }
        let q2 = q_inf[802];
        assert!(q2[2] - q2[0] > 0.0 && q2[2] - q2[0] < 1.0, "{q2:?}");
        println!(
            "V*(b0) = {v_inf0:.4} (infinite horizon), V_100(b0) = {:.4} (100 steps); \
             at k = 2: Q(open) - Q(listen) = {:.3}",
            v_100[200],
            q2[2] - q2[0]
        );
    }

    #[test]
    fn bad_parameters_are_rejected() {
        assert!(Tiger::with_params(0.0, 0.85, false).is_err());
        assert!(Tiger::with_params(0.95, f64::NAN, false).is_err());
        assert!(Tiger::with_params(0.95, 1.2, false).is_err());
    }
}
