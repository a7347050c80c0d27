//! Small models shared by the solver tests, written independently of `pomdp::problems`.
#![allow(dead_code)]

use pomdp::{Belief, ObservationModel, Pomdp, Step};
use rand::{Rng, RngExt};
use std::cell::Cell;
use std::time::{Duration, Instant};

/// Tiger (Kaelbling, Littman & Cassandra 1998): state true = tiger behind the left door.
/// Actions 0 = listen (-1, hears the correct side w.p. 0.85), 1 = open left, 2 = open right
/// (+10 without the tiger, -100 with it; the problem then resets uniformly).
/// Observation true = "heard left"; after an open it is uniform.
pub struct Tiger;

pub const LISTEN: u8 = 0;
pub const OPEN_LEFT: u8 = 1;
pub const OPEN_RIGHT: u8 = 2;

impl Pomdp for Tiger {
    type State = bool;
    type Action = u8;
    type Obs = bool;
    fn discount(&self) -> f64 {
        0.95
    }
    fn initial_state<R: Rng + ?Sized>(&self, rng: &mut R) -> bool {
        rng.random_bool(0.5)
    }
    fn step<R: Rng + ?Sized>(&self, s: &bool, a: &u8, rng: &mut R) -> Step<bool, bool> {
        match *a {
            LISTEN => {
                let correct = rng.random_bool(0.85);
                Step {
                    state: *s,
                    obs: if correct { *s } else { !*s },
                    reward: -1.0,
                }
            }
            _ => {
                let opened_left = *a == OPEN_LEFT;
                let reward = if opened_left == *s { -100.0 } else { 10.0 };
                Step {
                    state: rng.random_bool(0.5),
                    obs: rng.random_bool(0.5),
                    reward,
                }
            }
        }
    }
    fn actions(&self) -> &[u8] {
        &[LISTEN, OPEN_LEFT, OPEN_RIGHT]
    }
}

impl ObservationModel for Tiger {
    fn obs_likelihood(&self, _s: &bool, a: &u8, sp: &bool, o: &bool) -> f64 {
        if *a == LISTEN {
            if o == sp { 0.85 } else { 0.15 }
        } else {
            0.5
        }
    }
}

/// Checks a search of `model` (spinning) stopped by the time `budget` within its last
/// simulation: that simulation began before the deadline, so the overrun past the budget is
/// shorter than the time from its start to the return of `plan` at `returned`, whatever
/// the load. A planner that read the clock every k simulations would start up to k - 1 of
/// them after the deadline and fail this. The overrun itself is bounded too: the last
/// simulation spins 3 x 100 us, so it is under a millisecond unless the thread was
/// descheduled; 20 ms allows for that on a loaded machine.
pub fn assert_stopped_within_one_simulation(
    model: &Counting,
    budget: Duration,
    elapsed: Duration,
    returned: Instant,
) {
    let last = model.last_root_step.get().expect("at least one simulation");
    let overrun = elapsed.saturating_sub(budget);
    let last_to_return = returned - last;
    assert!(
        overrun < last_to_return,
        "overran the budget by {overrun:?}, more than the {last_to_return:?} from the last \
         simulation's start to the return: a simulation began after the deadline"
    );
    assert!(
        overrun < Duration::from_millis(20),
        "overran by {overrun:?}"
    );
}

/// A belief over a boolean state: true with probability `p`.
pub struct Bern(pub f64);

impl Belief<bool> for Bern {
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> bool {
        rng.random_bool(self.0)
    }
}

/// A belief that always returns the same state.
pub struct Point<S>(pub S);

impl<S: Clone> Belief<S> for Point<S> {
    fn sample<R: Rng + ?Sized>(&self, _rng: &mut R) -> S {
        self.0.clone()
    }
}

/// A standard normal draw by Box-Muller (the tests avoid depending on rand_distr).
pub fn std_normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    let u = 1.0 - rng.random::<f64>();
    let v = rng.random::<f64>();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// A model whose state is the number of steps taken since the root: it records every
/// call to `step` and the deepest state it was called from. Rewards are random in [0, 1),
/// observations random in {0, 1, 2}, two actions. Optionally spins `spin` per step. When
/// it spins it also records when the last step from the root state began (a simulation's
/// start).
pub struct Counting {
    pub gamma: f64,
    pub steps: Cell<u64>,
    pub deepest: Cell<u32>,
    pub spin: Duration,
    pub last_root_step: Cell<Option<Instant>>,
}

impl Counting {
    pub fn new(gamma: f64) -> Self {
        Counting {
            gamma,
            steps: Cell::new(0),
            deepest: Cell::new(0),
            spin: Duration::ZERO,
            last_root_step: Cell::new(None),
        }
    }
}

impl Pomdp for Counting {
    type State = u32;
    type Action = u8;
    type Obs = u8;
    fn discount(&self) -> f64 {
        self.gamma
    }
    fn initial_state<R: Rng + ?Sized>(&self, _rng: &mut R) -> u32 {
        0
    }
    fn step<R: Rng + ?Sized>(&self, s: &u32, _a: &u8, rng: &mut R) -> Step<u32, u8> {
        self.steps.set(self.steps.get() + 1);
        self.deepest.set(self.deepest.get().max(*s));
        if !self.spin.is_zero() {
            let t = Instant::now();
            if *s == 0 {
                self.last_root_step.set(Some(t));
            }
            while t.elapsed() < self.spin {
                std::hint::spin_loop();
            }
        }
        Step {
            state: s + 1,
            obs: rng.random_range(0..3),
            reward: rng.random(),
        }
    }
    fn actions(&self) -> &[u8] {
        &[0, 1]
    }
}

impl ObservationModel for Counting {
    fn obs_likelihood(&self, _s: &u32, _a: &u8, _sp: &u32, _o: &u8) -> f64 {
        1.0 / 3.0
    }
}

/// One-step bandit with a hidden state: s = true w.p. 0.3 (from the belief [`Bern`]`(0.3)`);
/// action a pays `HIGH[a]` when s is true and `LOW[a]` otherwise, plus uniform noise in
/// [-0.5, 0.5). Exact expected reward: 0.3 HIGH[a] + 0.7 LOW[a].
pub struct Bandit;

pub const HIGH: [f64; 4] = [1.0, 3.0, 0.0, 2.0];
pub const LOW: [f64; 4] = [0.0, 0.0, 1.0, 1.5];

pub fn bandit_expectation(a: usize) -> f64 {
    0.3 * HIGH[a] + 0.7 * LOW[a]
}

impl Pomdp for Bandit {
    type State = bool;
    type Action = u8;
    type Obs = u8;
    fn discount(&self) -> f64 {
        0.9
    }
    fn initial_state<R: Rng + ?Sized>(&self, rng: &mut R) -> bool {
        rng.random_bool(0.3)
    }
    fn step<R: Rng + ?Sized>(&self, s: &bool, a: &u8, rng: &mut R) -> Step<bool, u8> {
        let base = if *s {
            HIGH[*a as usize]
        } else {
            LOW[*a as usize]
        };
        Step {
            state: *s,
            obs: 0,
            reward: base + rng.random::<f64>() - 0.5,
        }
    }
    fn actions(&self) -> &[u8] {
        &[0, 1, 2, 3]
    }
}

/// Deterministic chain for leaf-estimator checks: action 0 pays 1, action 1 pays 0;
/// the state counts steps; observation always 0.
pub struct Chain;

impl Pomdp for Chain {
    type State = u32;
    type Action = u8;
    type Obs = u8;
    fn discount(&self) -> f64 {
        0.5
    }
    fn initial_state<R: Rng + ?Sized>(&self, _rng: &mut R) -> u32 {
        0
    }
    fn step<R: Rng + ?Sized>(&self, s: &u32, a: &u8, _rng: &mut R) -> Step<u32, u8> {
        Step {
            state: s + 1,
            obs: 0,
            reward: if *a == 0 { 1.0 } else { 0.0 },
        }
    }
    fn actions(&self) -> &[u8] {
        &[0, 1]
    }
}

impl ObservationModel for Chain {
    fn obs_likelihood(&self, _s: &u32, _a: &u8, _sp: &u32, _o: &u8) -> f64 {
        1.0
    }
}

/// Exact finite-horizon Q values of Tiger at belief `b` = P(tiger left) with `depth` steps
/// to go, by full expectimax over beliefs (the reference for the planners' choices).
pub fn tiger_exact_q(b: f64, depth: usize) -> [f64; 3] {
    let gamma = 0.95;
    let v = |b: f64, d: usize| -> f64 {
        if d == 0 {
            0.0
        } else {
            let q = tiger_exact_q(b, d);
            q[0].max(q[1]).max(q[2])
        }
    };
    // Listen: P(hear left) and the posteriors.
    let p_left = 0.85 * b + 0.15 * (1.0 - b);
    let b_left = 0.85 * b / p_left;
    let b_right = 0.15 * b / (1.0 - p_left);
    let listen =
        -1.0 + gamma * (p_left * v(b_left, depth - 1) + (1.0 - p_left) * v(b_right, depth - 1));
    let reset = gamma * v(0.5, depth - 1);
    let open_left = -100.0 * b + 10.0 * (1.0 - b) + reset;
    let open_right = 10.0 * b - 100.0 * (1.0 - b) + reset;
    [listen, open_left, open_right]
}

/// Index of the largest entry.
pub fn argmax(q: &[f64]) -> usize {
    let mut best = 0;
    for (i, &x) in q.iter().enumerate() {
        if x > q[best] {
            best = i;
        }
    }
    best
}
