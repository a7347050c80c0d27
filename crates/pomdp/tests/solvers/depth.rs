//! Root values of POMCP and POMCPOW past depth 1, where the discount enters the backup and
//! the leaf value: a hand calculation on a deterministic line (every step of the backup and
//! the leaf's discount, exactly) and an exact expectimax over beliefs on a three-step
//! listen-then-open problem (the values the search converges to, within their sampling
//! error).

use crate::common::Point;
use pomdp::solvers::{Pomcp, PomcpConfig, Pomcpow, PomcpowConfig, SearchConfig, ValueFunction};
use pomdp::{Belief, ObservationModel, Planner, Pomdp, Step};
use rand::{Rng, RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::cell::RefCell;

fn rng(seed: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(seed)
}

/// One action that pays 1 per step, gamma 0.5; the state counts steps, the observation is
/// always 0.
struct Line;

impl Pomdp for Line {
    type State = u32;
    type Action = u8;
    type Obs = u8;
    fn discount(&self) -> f64 {
        0.5
    }
    fn initial_state<R: Rng + ?Sized>(&self, _rng: &mut R) -> u32 {
        0
    }
    fn step<R: Rng + ?Sized>(&self, s: &u32, _a: &u8, _rng: &mut R) -> Step<u32, u8> {
        Step {
            state: s + 1,
            obs: 0,
            reward: 1.0,
        }
    }
    fn actions(&self) -> &[u8] {
        &[0]
    }
}

impl ObservationModel for Line {
    fn obs_likelihood(&self, _s: &u32, _a: &u8, _sp: &u32, _o: &u8) -> f64 {
        1.0
    }
}

fn search(depth: usize, queries: u64, exploration: f64) -> SearchConfig {
    SearchConfig {
        eps: None,
        max_depth: Some(depth),
        max_queries: Some(queries),
        exploration,
        ..Default::default()
    }
}

/// The line with depth cap 4 and a leaf worth 8. Query k (k = 1..3) walks the k - 1 nodes
/// already below the root and opens one at depth k, valued by the leaf with 4 - k steps to
/// go; query 4 reaches the cap, where there is no leaf. Their returns:
/// 1 + 0.5 * 8 = 5; 1 + 0.5 * (1 + 0.5 * 8) = 3.5; 1 + 0.5 * 3.5 = 2.75;
/// 1 + 0.5 + 0.25 + 0.125 = 1.875. Q(root) is their mean, 13.125 / 4 = 3.28125.
const LINE_ROOT_Q: [f64; 4] = [5.0, 4.25, 3.75, 3.28125];

/// A leaf worth 8 that records where it was called: (state, steps to go).
fn recording_leaf(
    calls: &RefCell<Vec<(u32, usize)>>,
) -> ValueFunction<impl FnMut(&Line, &u32, usize) -> f64 + '_> {
    ValueFunction(move |_: &Line, s: &u32, steps: usize| {
        calls.borrow_mut().push((*s, steps));
        8.0
    })
}

#[test]
fn line_root_value_is_the_hand_calculated_discounted_return_at_each_depth() {
    for queries in 1..=4u64 {
        let want = LINE_ROOT_Q[queries as usize - 1];
        let opened: Vec<(u32, usize)> = (1..=queries.min(3) as u32)
            .map(|k| (k, 4 - k as usize))
            .collect();

        let calls = RefCell::new(Vec::new());
        let config = PomcpConfig {
            search: search(4, queries, 1.0),
            ..Default::default()
        };
        let mut p = Pomcp::new(&Line, config)
            .unwrap()
            .with_estimator(recording_leaf(&calls));
        let (_, info) = p.plan(&Line, &Point(0u32), &mut rng(1));
        assert_eq!(info.root[0].q, want, "POMCP, {queries} queries");
        assert_eq!(*calls.borrow(), opened, "POMCP leaf calls");

        let calls = RefCell::new(Vec::new());
        let config = PomcpowConfig {
            search: search(4, queries, 1.0),
            ..Default::default()
        };
        let mut p = Pomcpow::new(&Line, config)
            .unwrap()
            .with_estimator(recording_leaf(&calls));
        let (_, info) = p.plan(&Line, &Point(0u32), &mut rng(1));
        assert_eq!(info.root[0].q, want, "POMCPOW, {queries} queries");
        assert_eq!(*calls.borrow(), opened, "POMCPOW leaf calls");
    }
}

/// Three steps. A prize is behind door A (`x`) or door B. Step 0: listen (-1; hears the
/// prize's side w.p. 0.85) or skip (0; hears a fair coin). Step 1: open A or B (+10 at the
/// prize, -10 otherwise; a coin is heard). Step 2: either action pays 3. Gamma 0.9. The
/// state is `(x, step)`.
struct ListenOpen;

const LISTEN: u8 = 0;
const OPEN_A: u8 = 0;
const GAMMA: f64 = 0.9;

impl ListenOpen {
    fn reward(x: bool, t: u8, a: u8) -> f64 {
        match t {
            0 if a == LISTEN => -1.0,
            0 => 0.0,
            1 if (a == OPEN_A) == x => 10.0,
            1 => -10.0,
            _ => 3.0,
        }
    }
    /// P(hear true | x, t, a).
    fn p_true(x: bool, t: u8, a: u8) -> f64 {
        match (t, a) {
            (0, LISTEN) if x => 0.85,
            (0, LISTEN) => 0.15,
            _ => 0.5,
        }
    }
}

impl Pomdp for ListenOpen {
    type State = (bool, u8);
    type Action = u8;
    type Obs = bool;
    fn discount(&self) -> f64 {
        GAMMA
    }
    fn initial_state<R: Rng + ?Sized>(&self, rng: &mut R) -> (bool, u8) {
        (rng.random_bool(0.5), 0)
    }
    fn step<R: Rng + ?Sized>(&self, s: &(bool, u8), a: &u8, rng: &mut R) -> Step<(bool, u8), bool> {
        let (x, t) = *s;
        Step {
            state: (x, t + 1),
            obs: rng.random_bool(Self::p_true(x, t, *a)),
            reward: Self::reward(x, t, *a),
        }
    }
    fn actions(&self) -> &[u8] {
        &[0, 1]
    }
}

impl ObservationModel for ListenOpen {
    fn obs_likelihood(&self, s: &(bool, u8), a: &u8, _sp: &(bool, u8), o: &bool) -> f64 {
        let p = Self::p_true(s.0, s.1, *a);
        if *o { p } else { 1.0 - p }
    }
}

/// The root belief: P(x) = `0`, at step 0.
struct Prize(f64);

impl Belief<(bool, u8)> for Prize {
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> (bool, u8) {
        (rng.random_bool(self.0), 0)
    }
}

/// Exact Q values at belief `b` = P(x), step `t`, `d` steps to go, by expectimax over the
/// beliefs Bayes' rule reaches.
fn exact_q(b: f64, t: u8, d: usize) -> [f64; 2] {
    std::array::from_fn(|a| {
        let a = a as u8;
        let r = b * ListenOpen::reward(true, t, a) + (1.0 - b) * ListenOpen::reward(false, t, a);
        if d == 1 {
            return r;
        }
        let (pt, pf) = (
            ListenOpen::p_true(true, t, a),
            ListenOpen::p_true(false, t, a),
        );
        let mut future = 0.0;
        for o in [true, false] {
            let (lt, lf) = if o { (pt, pf) } else { (1.0 - pt, 1.0 - pf) };
            let p_o = b * lt + (1.0 - b) * lf;
            let q = exact_q(b * lt / p_o, t + 1, d - 1);
            future += p_o * q[0].max(q[1]);
        }
        r + GAMMA * future
    })
}

#[test]
fn listen_open_exact_values_by_hand() {
    // b = 0.5. Listen: -1 + 0.9 (0.85 * 10 - 0.15 * 10 + 0.9 * 3) = -1 + 0.9 * 9.7 = 7.73.
    // Skip: 0 + 0.9 (0 + 0.9 * 3) = 2.43. b = 0.99: skip 0.9 (9.8 + 2.7) = 11.25, listen
    // the same less 1 (what it hears never changes the door).
    let q = exact_q(0.5, 0, 3);
    assert!(
        (q[0] - 7.73).abs() < 1e-12 && (q[1] - 2.43).abs() < 1e-12,
        "{q:?}"
    );
    let q = exact_q(0.99, 0, 3);
    assert!(
        (q[0] - 10.25).abs() < 1e-12 && (q[1] - 11.25).abs() < 1e-12,
        "{q:?}"
    );
}

/// Checks the root values of one plan against [`exact_q`]. Each return lies within 20.4 of
/// any other (rewards -1..0, -10..10, 3, discounted), so its sd is at most 10.2, and a root
/// value over n independent returns is within 4 * 10.2 / sqrt(n) of its expectation but for
/// a 6e-5 chance. POMCPOW's returns are not independent (it follows states drawn again from
/// the buckets): over seeds 0-29 at b = 0.5 its root value varied with sd 0.046, POMCP's
/// with 0.015, against 0.032 for independent returns at the bound; `spread` (1 for POMCP, 2
/// for POMCPOW) widens the band by that. The expectation is the exact value less what
/// exploring the wrong door costs (about 40 tries at 14 to 20 of each door node's 25,000 or
/// more visits, under 0.05) and what the first simulations' random rollouts from new nodes
/// cost (a dozen nodes, each at most 20 off, over 10^5 simulations: under 0.003).
fn assert_root_values(solver: &str, spread: f64, b: f64, root: &[(u8, u32, f64)]) {
    let exact = exact_q(b, 0, 3);
    for &(a, n, q) in root {
        let tol = 4.0 * spread * 10.2 / f64::from(n).sqrt() + 0.05;
        let want = exact[a as usize];
        assert!(
            (q - want).abs() < tol,
            "{solver}, b = {b}, action {a}: Q = {q} over {n} simulations, exact {want}, \
             tolerance {tol}"
        );
    }
}

/// With discrete observations that repeat, POMCPOW's buckets hold the posterior only if a
/// repeated observation's child is drawn by the counts: a search that put each state into
/// the bucket of the observation it generated valued listening at 9.85 here (the exact
/// value is 7.73), as if it heard twice.
#[test]
fn root_values_at_depth_three_match_exact_expectimax() {
    for (seed, b) in [(1u64, 0.5), (2, 0.99)] {
        let config = PomcpConfig {
            search: search(3, 100_000, 10.0),
            ..Default::default()
        };
        let mut p = Pomcp::new(&ListenOpen, config).unwrap();
        let (_, info) = p.plan(&ListenOpen, &Prize(b), &mut rng(seed));
        let root: Vec<_> = info.root.iter().map(|s| (s.action, s.n, s.q)).collect();
        assert_root_values("POMCP", 1.0, b, &root);

        let config = PomcpowConfig {
            search: search(3, 100_000, 10.0),
            ..Default::default()
        };
        let mut p = Pomcpow::new(&ListenOpen, config).unwrap();
        let (_, info) = p.plan(&ListenOpen, &Prize(b), &mut rng(seed));
        let root: Vec<_> = info.root.iter().map(|s| (s.action, s.n, s.q)).collect();
        assert_root_values("POMCPOW", 2.0, b, &root);
    }
}
