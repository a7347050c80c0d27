//! RockSample(n, k) (Smith & Simmons 2004), with the Silver & Veness (2010) layouts and their
//! "preferred actions" rollout policy.
//!
//! A rover on an n x n grid knows where k rocks are but not which are good (each good with
//! probability 1/2, independently). Actions: move north/east/south/west, sample the rock under
//! the rover, and check rock i, which reports its type correctly with probability
//! (1 + 2^(-d/20)) / 2, d the Euclidean distance from the rover to rock i. Moving east from the
//! last column exits (+10) into the terminal state. Sampling a good rock pays +10 and turns it
//! bad; sampling a bad rock costs -10. Discount 0.95.
//!
//! Two rule sets ([`RockSampleRules`]):
//! - [`RockSampleRules::Standard`] (default, as in Silver & Veness's `rocksample.cpp`): a move
//!   that would leave the grid west, north or south costs -100 and leaves the rover in place;
//!   sampling a cell without a rock costs -100.
//! - [`RockSampleRules::PomdpPy`] (pomdp-py 1.3.5.1, for the side-by-side speed comparison):
//!   such moves are not offered by pomdp-py; here they stay in the action list but are
//!   zero-reward no-ops (the closest a fixed action list gets), and sampling an empty cell
//!   gives 0.
//!
//! Layouts: [`RockSample::rs_7_8`] and [`RockSample::rs_11_11`] are the fixed layouts of
//! Silver & Veness's POMCP code (`rocksample.cpp`, `Init_7_8` and `Init_11_11`, "equivalent to
//! RockSample_7_8.pomdpx / RockSample_11_11.pomdp"), coordinates (x, y) with x the column
//! (east positive) and y the row. [`RockSample::generate`] places k rocks at random for
//! other sizes.
//!
//! The state is `Copy`: rover position, a bitmask of good rocks, and an agent-knowledge record
//! ([`RockKnowledge`]: which rocks were sampled, how often each was checked and the
//! good-minus-bad count of the answers) that the preferred-actions policy reads, as Silver &
//! Veness's state does. Knowledge never affects dynamics, rewards or likelihoods.

use super::ProblemError;
use crate::model::{ObservationModel, Policy, Pomdp, Step};
use crate::particle::{ParticleBelief, PostProcess};
use bounds::{Interval, check, check_int};
use rand::{Rng, RngExt};

/// Largest number of rocks (bitmask width).
pub const MAX_ROCKS: usize = 16;

/// Which version of the rules to play.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RockSampleRules {
    /// Textbook / Silver & Veness: off-grid moves and sampling an empty cell cost -100.
    #[default]
    Standard,
    /// pomdp-py 1.3.5.1: off-grid moves are zero-reward no-ops, sampling an empty cell is 0.
    PomdpPy,
}

/// An action.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum RockAction {
    /// y + 1.
    North,
    /// x + 1 (exits from the last column).
    East,
    /// y - 1.
    South,
    /// x - 1.
    West,
    /// Sample the rock under the rover.
    Sample,
    /// Check rock i.
    Check(u8),
}

/// An observation: checks answer good or bad, every other action answers nothing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum RockObs {
    /// No information (moves and samples).
    None,
    /// The checked rock seems good.
    Good,
    /// The checked rock seems bad.
    Bad,
}

/// What the agent knows from its own action-observation history (identical in all particles
/// of a belief); read by [`PreferredActions`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct RockKnowledge {
    /// Bit i: rock i has been sampled.
    pub sampled: u16,
    /// Bit i: rock i was checked from distance 0 (a perfect reading).
    pub certain: u16,
    /// Per rock: number of "good" minus number of "bad" answers.
    pub count: [i8; MAX_ROCKS],
    /// Per rock: number of checks.
    pub measured: [u8; MAX_ROCKS],
}

impl RockKnowledge {
    fn record_check(&mut self, rock: usize, obs: RockObs, certain: bool) {
        self.measured[rock] = self.measured[rock].saturating_add(1);
        let d = if obs == RockObs::Good { 1 } else { -1 };
        self.count[rock] = self.count[rock].saturating_add(d);
        if certain {
            self.certain |= 1 << rock;
        }
    }
}

/// A RockSample state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct RockState {
    /// Column, 0..n; `x == n` means the rover has exited (terminal).
    pub x: u8,
    /// Row, 0..n.
    pub y: u8,
    /// Bit i: rock i is good.
    pub rocks: u16,
    /// Agent knowledge (no effect on dynamics).
    pub knowledge: RockKnowledge,
}

impl RockState {
    /// True when rock `i` is good.
    pub fn is_good(&self, i: usize) -> bool {
        self.rocks >> i & 1 == 1
    }
}

/// The RockSample POMDP.
///
/// # Example
/// ```
/// use pomdp::problems::rocksample::{RockAction, RockSample};
/// use pomdp::Pomdp;
/// use rand::SeedableRng;
///
/// let rs = RockSample::rs_7_8();
/// let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
/// let s = rs.initial_state(&mut rng);
/// assert_eq!((s.x, s.y), (0, 3));
/// let step = rs.step(&s, &RockAction::West, &mut rng); // off the grid
/// assert_eq!(step.reward, -100.0);
/// assert_eq!(rs.check_accuracy(0, 3, 0), (1.0 + 2f64.powf(-(13f64).sqrt() / 20.0)) / 2.0);
/// ```
#[derive(Clone, Debug)]
pub struct RockSample {
    n: u8,
    rocks: Vec<(u8, u8)>,
    start: (u8, u8),
    rules: RockSampleRules,
    discount: f64,
    half_efficiency_distance: f64,
    actions: Vec<RockAction>,
    /// Rock index at each cell (y * n + x), -1 for none.
    rock_at: Vec<i8>,
    /// Check accuracy per (cell, rock): `accuracy[(y * n + x) * k + i]`.
    accuracy: Vec<f64>,
}

impl RockSample {
    /// Reward for exiting east.
    pub const EXIT_REWARD: f64 = 10.0;
    /// Reward for sampling a good rock.
    pub const GOOD_REWARD: f64 = 10.0;
    /// Reward for sampling a bad rock.
    pub const BAD_REWARD: f64 = -10.0;
    /// Reward for an illegal move or sample under [`RockSampleRules::Standard`].
    pub const ILLEGAL_REWARD: f64 = -100.0;

    /// A RockSample instance on an `n` x `n` grid with the given rock cells and start cell,
    /// gamma 0.95, half-efficiency distance 20, standard rules.
    pub fn new(n: u8, rocks: &[(u8, u8)], start: (u8, u8)) -> Result<Self, ProblemError> {
        check_int("n", n, 1, 100)?;
        check_int("k", rocks.len(), 0, MAX_ROCKS)?;
        if start.0 >= n || start.1 >= n {
            return Err(ProblemError::Layout(format!(
                "start {start:?} outside the {n}x{n} grid"
            )));
        }
        let nn = n as usize;
        let mut rock_at = vec![-1i8; nn * nn];
        for (i, &(x, y)) in rocks.iter().enumerate() {
            if x >= n || y >= n {
                return Err(ProblemError::Layout(format!(
                    "rock {i} at {:?} outside the {n}x{n} grid",
                    (x, y)
                )));
            }
            let c = y as usize * nn + x as usize;
            if rock_at[c] >= 0 {
                return Err(ProblemError::Layout(format!(
                    "rocks {} and {i} share cell {:?}",
                    rock_at[c],
                    (x, y)
                )));
            }
            rock_at[c] = i as i8;
        }
        let mut actions = vec![
            RockAction::North,
            RockAction::East,
            RockAction::South,
            RockAction::West,
            RockAction::Sample,
        ];
        actions.extend((0..rocks.len() as u8).map(RockAction::Check));
        let mut rs = Self {
            n,
            rocks: rocks.to_vec(),
            start,
            rules: RockSampleRules::Standard,
            discount: 0.95,
            half_efficiency_distance: 20.0,
            actions,
            rock_at,
            accuracy: Vec::new(),
        };
        rs.fill_accuracy();
        Ok(rs)
    }

    /// RockSample(7, 8), the Silver & Veness layout: rocks (2,0) (0,1) (3,1) (6,3) (2,4)
    /// (3,4) (5,5) (1,6), start (0,3).
    pub fn rs_7_8() -> Self {
        Self::new(
            7,
            &[
                (2, 0),
                (0, 1),
                (3, 1),
                (6, 3),
                (2, 4),
                (3, 4),
                (5, 5),
                (1, 6),
            ],
            (0, 3),
        )
        .expect("valid fixed layout")
    }

    /// RockSample(11, 11), the Silver & Veness layout (`Init_11_11` in their POMCP source):
    /// rocks (0,3) (0,7) (1,8) (2,4) (3,3) (3,8) (4,3) (5,8) (6,1) (9,3) (9,9), start (0,5).
    pub fn rs_11_11() -> Self {
        Self::new(
            11,
            &[
                (0, 3),
                (0, 7),
                (1, 8),
                (2, 4),
                (3, 3),
                (3, 8),
                (4, 3),
                (5, 8),
                (6, 1),
                (9, 3),
                (9, 9),
            ],
            (0, 5),
        )
        .expect("valid fixed layout")
    }

    /// RockSample(n, k) with rocks on k distinct random cells (not the start (0, n/2)).
    pub fn generate<R: Rng + ?Sized>(n: u8, k: usize, rng: &mut R) -> Result<Self, ProblemError> {
        check_int("n", n, 1, 100)?;
        let cells = n as usize * n as usize;
        check_int("k", k, 0, (cells - 1).min(MAX_ROCKS))
            .map_err(|e| e.note("at most 16 rocks, on cells other than the start"))?;
        let start = (0, n / 2);
        let mut rocks: Vec<(u8, u8)> = Vec::with_capacity(k);
        while rocks.len() < k {
            let c = (rng.random_range(0..n), rng.random_range(0..n));
            if c != start && !rocks.contains(&c) {
                rocks.push(c);
            }
        }
        Self::new(n, &rocks, start)
    }

    /// The same problem under other rules.
    pub fn with_rules(mut self, rules: RockSampleRules) -> Self {
        self.rules = rules;
        self
    }

    /// The same problem with another discount (in (0, 1]).
    pub fn with_discount(mut self, discount: f64) -> Result<Self, ProblemError> {
        check("discount", discount, Interval::open_closed(0.0, 1.0))?;
        self.discount = discount;
        Ok(self)
    }

    /// The same problem with another half-efficiency distance (> 0, finite).
    pub fn with_half_efficiency_distance(mut self, d: f64) -> Result<Self, ProblemError> {
        check("half_efficiency_distance", d, Interval::above(0.0))?;
        self.half_efficiency_distance = d;
        self.fill_accuracy();
        Ok(self)
    }

    fn fill_accuracy(&mut self) {
        let nn = self.n as usize;
        let k = self.rocks.len();
        self.accuracy = vec![0.0; nn * nn * k];
        for y in 0..nn {
            for x in 0..nn {
                for (i, &(rx, ry)) in self.rocks.iter().enumerate() {
                    let dx = x as f64 - f64::from(rx);
                    let dy = y as f64 - f64::from(ry);
                    let d = (dx * dx + dy * dy).sqrt();
                    self.accuracy[(y * nn + x) * k + i] =
                        (1.0 + (-d / self.half_efficiency_distance).exp2()) / 2.0;
                }
            }
        }
    }

    /// Grid size n.
    pub fn size(&self) -> u8 {
        self.n
    }

    /// Number of rocks k.
    pub fn num_rocks(&self) -> usize {
        self.rocks.len()
    }

    /// Rock cells.
    pub fn rocks(&self) -> &[(u8, u8)] {
        &self.rocks
    }

    /// Start cell.
    pub fn start(&self) -> (u8, u8) {
        self.start
    }

    /// The rule set in force.
    pub fn rules(&self) -> RockSampleRules {
        self.rules
    }

    /// Probability that checking `rock` from cell (x, y) reports its type correctly:
    /// (1 + 2^(-d / d_half)) / 2 with d the Euclidean distance.
    pub fn check_accuracy(&self, x: u8, y: u8, rock: usize) -> f64 {
        let nn = self.n as usize;
        self.accuracy[(y as usize * nn + x as usize) * self.rocks.len() + rock]
    }

    /// Index of the rock at (x, y), if any.
    pub fn rock_at(&self, x: u8, y: u8) -> Option<usize> {
        if x >= self.n || y >= self.n {
            return None;
        }
        let r = self.rock_at[y as usize * self.n as usize + x as usize];
        (r >= 0).then_some(r as usize)
    }

    /// Applies `a` in `s` without the observation: the next state (knowledge untouched except
    /// for sampling) and the reward.
    fn transition(&self, s: &RockState, a: &RockAction) -> (RockState, f64) {
        let mut sp = *s;
        if s.x >= self.n {
            return (sp, 0.0);
        }
        let illegal = match self.rules {
            RockSampleRules::Standard => Self::ILLEGAL_REWARD,
            RockSampleRules::PomdpPy => 0.0,
        };
        let reward = match a {
            RockAction::North => {
                if s.y + 1 < self.n {
                    sp.y += 1;
                    0.0
                } else {
                    illegal
                }
            }
            RockAction::South => {
                if s.y > 0 {
                    sp.y -= 1;
                    0.0
                } else {
                    illegal
                }
            }
            RockAction::West => {
                if s.x > 0 {
                    sp.x -= 1;
                    0.0
                } else {
                    illegal
                }
            }
            RockAction::East => {
                sp.x += 1;
                if sp.x == self.n {
                    Self::EXIT_REWARD
                } else {
                    0.0
                }
            }
            RockAction::Sample => match self.rock_at(s.x, s.y) {
                Some(i) => {
                    sp.knowledge.sampled |= 1 << i;
                    if s.is_good(i) {
                        sp.rocks &= !(1 << i);
                        Self::GOOD_REWARD
                    } else {
                        Self::BAD_REWARD
                    }
                }
                None => illegal,
            },
            RockAction::Check(_) => 0.0,
        };
        (sp, reward)
    }

    /// Updates `k` for having taken `a` at the rover cell (x, y) and observed `o`; this is
    /// what `step` does to the knowledge record, exposed for [`KnowledgeSync`].
    pub fn update_knowledge(
        &self,
        k: &mut RockKnowledge,
        x: u8,
        y: u8,
        a: &RockAction,
        o: &RockObs,
    ) {
        match a {
            RockAction::Sample => {
                if let Some(i) = self.rock_at(x, y) {
                    k.sampled |= 1 << i;
                }
            }
            RockAction::Check(i) if x < self.n && *o != RockObs::None => {
                let i = *i as usize;
                let certain = self.rocks[i] == (x, y);
                k.record_check(i, *o, certain);
            }
            _ => {}
        }
    }

    /// True when `a` is among [`RockSample::legal_actions`] in `s`.
    pub fn is_legal(&self, s: &RockState, a: &RockAction) -> bool {
        match *a {
            RockAction::North => s.y + 1 < self.n,
            RockAction::East => true,
            RockAction::South => s.y > 0,
            RockAction::West => s.x > 0,
            RockAction::Sample => self
                .rock_at(s.x, s.y)
                .is_some_and(|i| s.knowledge.sampled >> i & 1 == 0),
            RockAction::Check(i) => s.knowledge.sampled >> i & 1 == 0,
        }
    }

    /// The legal actions of Silver & Veness (no off-grid west/north/south moves, sample only
    /// on an unsampled rock, checks of unsampled rocks), written into `out`; returns the count.
    pub fn legal_actions(&self, s: &RockState, out: &mut [RockAction; 5 + MAX_ROCKS]) -> usize {
        let mut m = 0;
        let mut push = |a| {
            out[m] = a;
            m += 1;
        };
        if s.y + 1 < self.n {
            push(RockAction::North);
        }
        push(RockAction::East);
        if s.y > 0 {
            push(RockAction::South);
        }
        if s.x > 0 {
            push(RockAction::West);
        }
        if let Some(i) = self.rock_at(s.x, s.y)
            && s.knowledge.sampled >> i & 1 == 0
        {
            push(RockAction::Sample);
        }
        for i in 0..self.rocks.len() {
            if s.knowledge.sampled >> i & 1 == 0 {
                push(RockAction::Check(i as u8));
            }
        }
        m
    }
}

impl Pomdp for RockSample {
    type State = RockState;
    type Action = RockAction;
    type Obs = RockObs;

    fn discount(&self) -> f64 {
        self.discount
    }

    fn initial_state<R: Rng + ?Sized>(&self, rng: &mut R) -> RockState {
        let mask = ((1u32 << self.rocks.len()) - 1) as u16;
        RockState {
            x: self.start.0,
            y: self.start.1,
            rocks: (rng.next_u32() as u16) & mask,
            knowledge: RockKnowledge::default(),
        }
    }

    fn step<R: Rng + ?Sized>(
        &self,
        s: &RockState,
        a: &RockAction,
        rng: &mut R,
    ) -> Step<RockState, RockObs> {
        let (mut sp, reward) = self.transition(s, a);
        let obs = match a {
            RockAction::Check(i) if s.x < self.n => {
                let i = *i as usize;
                let acc = self.check_accuracy(s.x, s.y, i);
                let truth = s.is_good(i);
                let good = if rng.random::<f64>() < acc {
                    truth
                } else {
                    !truth
                };
                let o = if good { RockObs::Good } else { RockObs::Bad };
                sp.knowledge.record_check(i, o, self.rocks[i] == (s.x, s.y));
                o
            }
            _ => RockObs::None,
        };
        Step {
            state: sp,
            obs,
            reward,
        }
    }

    fn is_terminal(&self, s: &RockState) -> bool {
        s.x >= self.n
    }

    fn actions(&self) -> &[RockAction] {
        &self.actions
    }
}

impl ObservationModel for RockSample {
    fn obs_likelihood(&self, s: &RockState, a: &RockAction, sp: &RockState, o: &RockObs) -> f64 {
        match a {
            RockAction::Check(i) if s.x < self.n => {
                let i = *i as usize;
                let acc = self.check_accuracy(s.x, s.y, i);
                match (*o, sp.is_good(i)) {
                    (RockObs::Good, true) | (RockObs::Bad, false) => acc,
                    (RockObs::Good, false) | (RockObs::Bad, true) => 1.0 - acc,
                    (RockObs::None, _) => 0.0,
                }
            }
            _ => f64::from(*o == RockObs::None),
        }
    }
}

/// Silver & Veness's "preferred actions" rollout policy (their `GeneratePreferred` with
/// knowledge level "smart"), our reading of it:
///
/// 1. On an unsampled rock whose check answers so far are net positive (count > 0): sample.
/// 2. Rocks still "interesting" are the unsampled ones with count >= 0. If there are none,
///    move east (towards the exit).
/// 3. Otherwise choose uniformly among: each move that stays on the grid and brings the
///    rover closer (in that coordinate) to some interesting rock; each check of an unsampled
///    rock that has not been read perfectly (from distance 0), has been checked fewer than
///    5 times and has |count| < 2.
/// 4. If that set is empty, a uniformly random legal action ([`RockSample::legal_actions`]).
///
/// The counts come from the state's [`RockKnowledge`], which `step` updates with each
/// simulated answer (so rollouts see their own checks) and [`KnowledgeSync`] keeps equal to
/// the real history in a particle filter.
///
/// Silver & Veness also seed the search tree with these actions (prior counts and values);
/// that is the solver's business, not this policy's.
#[derive(Clone, Copy, Debug, Default)]
pub struct PreferredActions;

impl PreferredActions {
    /// Writes the preferred actions of steps 1-3 into `out` and returns how many there are
    /// (0 when step 4, the legal-action fallback, applies).
    pub fn preferred_set(
        &self,
        m: &RockSample,
        s: &RockState,
        out: &mut [RockAction; 5 + MAX_ROCKS],
    ) -> usize {
        let kn = &s.knowledge;
        if let Some(i) = m.rock_at(s.x, s.y)
            && kn.sampled >> i & 1 == 0
            && kn.count[i] > 0
        {
            out[0] = RockAction::Sample;
            return 1;
        }
        let (mut north, mut south, mut east, mut west, mut any) =
            (false, false, false, false, false);
        for (i, &(rx, ry)) in m.rocks.iter().enumerate() {
            if kn.sampled >> i & 1 == 0 && kn.count[i] >= 0 {
                any = true;
                north |= ry > s.y;
                south |= ry < s.y;
                east |= rx > s.x;
                west |= rx < s.x;
            }
        }
        if !any {
            out[0] = RockAction::East;
            return 1;
        }
        let mut c = 0;
        let mut push = |a| {
            out[c] = a;
            c += 1;
        };
        if north && s.y + 1 < m.n {
            push(RockAction::North);
        }
        if east {
            push(RockAction::East);
        }
        if south && s.y > 0 {
            push(RockAction::South);
        }
        if west && s.x > 0 {
            push(RockAction::West);
        }
        for i in 0..m.rocks.len() {
            if kn.sampled >> i & 1 == 0
                && kn.certain >> i & 1 == 0
                && kn.measured[i] < 5
                && kn.count[i].abs() < 2
            {
                push(RockAction::Check(i as u8));
            }
        }
        c
    }

    /// True when `a` is among the preferred actions in `s` (for a tree prior such as Silver
    /// & Veness's: preferred actions start with 10 visits of value 1).
    pub fn is_preferred(&self, m: &RockSample, s: &RockState, a: &RockAction) -> bool {
        let mut buf = [RockAction::East; 5 + MAX_ROCKS];
        let c = self.preferred_set(m, s, &mut buf);
        buf[..c].contains(a)
    }
}

impl Policy<RockSample> for PreferredActions {
    fn action<R: Rng + ?Sized>(&self, m: &RockSample, s: &RockState, rng: &mut R) -> RockAction {
        let mut buf = [RockAction::East; 5 + MAX_ROCKS];
        let c = self.preferred_set(m, s, &mut buf);
        match c {
            0 => {
                let l = m.legal_actions(s, &mut buf);
                buf[rng.random_range(0..l)]
            }
            1 => buf[0],
            _ => buf[rng.random_range(0..c)],
        }
    }
}

/// Particle-filter post-processing for RockSample: the knowledge record depends only on the
/// real action-observation history, but each particle's `step` records its own simulated
/// answer. This hook keeps the real record and writes it into every particle after each
/// update. Use one per episode (it starts from the empty record).
#[derive(Clone, Copy, Debug, Default)]
pub struct KnowledgeSync {
    knowledge: RockKnowledge,
}

impl KnowledgeSync {
    /// The record built from the real history so far.
    pub fn knowledge(&self) -> &RockKnowledge {
        &self.knowledge
    }
}

impl PostProcess<RockSample> for KnowledgeSync {
    fn post_process<R: Rng + ?Sized>(
        &mut self,
        model: &RockSample,
        belief: &mut ParticleBelief<RockState>,
        action: &RockAction,
        obs: &RockObs,
        _rng: &mut R,
    ) {
        // The rover position is known exactly (deterministic moves), so any particle has it;
        // checks and samples do not move the rover, so the post-step cell is where it acted.
        let p = belief.particles()[0];
        model.update_knowledge(&mut self.knowledge, p.x, p.y, action, obs);
        for q in belief.particles_mut() {
            q.knowledge = self.knowledge;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Updater;
    use crate::particle::{BootstrapFilter, FilterConfig};
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn state(rs: &RockSample, x: u8, y: u8, rocks: u16) -> RockState {
        let _ = rs;
        RockState {
            x,
            y,
            rocks,
            knowledge: RockKnowledge::default(),
        }
    }

    #[test]
    fn check_accuracy_formula() {
        let rs = RockSample::rs_7_8();
        // Rock 3 at (6, 3), rover at (0, 3): d = 6.
        let e = (1.0 + 2f64.powf(-6.0 / 20.0)) / 2.0;
        assert!((rs.check_accuracy(0, 3, 3) - e).abs() < 1e-15);
        // On the rock: perfect.
        assert_eq!(rs.check_accuracy(6, 3, 3), 1.0);
        // Rock 7 at (1, 6), rover at (4, 2): d = 5.
        let e = (1.0 + 2f64.powf(-0.25)) / 2.0;
        assert!((rs.check_accuracy(4, 2, 7) - e).abs() < 1e-15);
        // Empirical answer frequency from `step` matches, for a good and a bad rock.
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
        for rocks in [0u16, 0xff] {
            let s = state(&rs, 0, 3, rocks);
            let n = 100_000;
            let correct = (0..n)
                .filter(|_| {
                    let o = rs.step(&s, &RockAction::Check(3), &mut rng).obs;
                    (o == RockObs::Good) == (rocks != 0)
                })
                .count();
            let p = rs.check_accuracy(0, 3, 3);
            let f = correct as f64 / n as f64;
            assert!(
                (f - p).abs() < 5.0 * (p * (1.0 - p) / n as f64).sqrt(),
                "{f} vs {p}"
            );
            let sp = rs.step(&s, &RockAction::Check(3), &mut rng);
            let lik_good = rs.obs_likelihood(&s, &RockAction::Check(3), &sp.state, &RockObs::Good);
            assert_eq!(lik_good, if rocks != 0 { p } else { 1.0 - p });
        }
    }

    #[test]
    fn rewards_and_terminal_exit() {
        let rs = RockSample::rs_7_8();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
        // Rock 0 at (2, 0) good, others bad.
        let s = state(&rs, 2, 0, 0b1);
        let st = rs.step(&s, &RockAction::Sample, &mut rng);
        assert_eq!(st.reward, 10.0);
        assert!(!st.state.is_good(0), "sampling turns a good rock bad");
        assert_eq!(st.state.knowledge.sampled, 1);
        assert_eq!(
            rs.step(&st.state, &RockAction::Sample, &mut rng).reward,
            -10.0
        );
        // Sampling an empty cell, leaving the grid.
        let s = state(&rs, 1, 0, 0);
        assert_eq!(rs.step(&s, &RockAction::Sample, &mut rng).reward, -100.0);
        let st = rs.step(&s, &RockAction::South, &mut rng);
        assert_eq!((st.reward, st.state.x, st.state.y), (-100.0, 1, 0));
        let s0 = state(&rs, 0, 6, 0);
        assert_eq!(rs.step(&s0, &RockAction::West, &mut rng).reward, -100.0);
        assert_eq!(rs.step(&s0, &RockAction::North, &mut rng).reward, -100.0);
        // Legal moves are free.
        let st = rs.step(&s0, &RockAction::South, &mut rng);
        assert_eq!((st.reward, st.state.y), (0.0, 5));
        // Exit east from the last column: +10 and terminal; nothing afterwards.
        let s = state(&rs, 6, 2, 0);
        let st = rs.step(&s, &RockAction::East, &mut rng);
        assert_eq!(st.reward, 10.0);
        assert!(rs.is_terminal(&st.state));
        assert!(!rs.is_terminal(&s));
        let st2 = rs.step(&st.state, &RockAction::Sample, &mut rng);
        assert_eq!((st2.reward, st2.obs), (0.0, RockObs::None));
        // East inside the grid: a plain move.
        let st = rs.step(&state(&rs, 3, 2, 0), &RockAction::East, &mut rng);
        assert_eq!((st.reward, st.state.x), (0.0, 4));
    }

    #[test]
    fn pomdp_py_rules_make_illegal_moves_free_noops() {
        let rs = RockSample::rs_7_8().with_rules(RockSampleRules::PomdpPy);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
        let s = state(&rs, 0, 0, 0);
        for a in [RockAction::West, RockAction::South] {
            let st = rs.step(&s, &a, &mut rng);
            assert_eq!((st.reward, st.state.x, st.state.y), (0.0, 0, 0));
        }
        assert_eq!(
            rs.step(&state(&rs, 1, 0, 0), &RockAction::Sample, &mut rng)
                .reward,
            0.0
        );
        assert_eq!(
            rs.step(&state(&rs, 2, 0, 0), &RockAction::Sample, &mut rng)
                .reward,
            -10.0
        );
        assert_eq!(
            rs.step(&state(&rs, 6, 0, 0), &RockAction::East, &mut rng)
                .reward,
            10.0
        );
    }

    #[test]
    fn layouts_and_validation() {
        let rs = RockSample::rs_11_11();
        assert_eq!(rs.num_rocks(), 11);
        assert_eq!(rs.start(), (0, 5));
        assert_eq!(rs.rock_at(9, 9), Some(10));
        assert_eq!(rs.actions().len(), 16);
        assert!(RockSample::new(3, &[(3, 0)], (0, 0)).is_err());
        assert!(RockSample::new(3, &[(1, 0), (1, 0)], (0, 0)).is_err());
        assert!(RockSample::new(3, &[], (0, 5)).is_err());
        assert!(RockSample::rs_7_8().with_discount(1.5).is_err());
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
        let g = RockSample::generate(5, 6, &mut rng).unwrap();
        assert_eq!(g.num_rocks(), 6);
        // Initial rock types: each good with probability 1/2.
        let n = 40_000;
        let goods: u32 = (0..n)
            .map(|_| rs.initial_state(&mut rng).rocks.count_ones())
            .sum();
        let mean = f64::from(goods) / n as f64;
        assert!((mean - 5.5).abs() < 5.0 * (11.0f64 * 0.25 / n as f64).sqrt());
    }

    #[test]
    fn is_legal_agrees_with_legal_actions() {
        let rs = RockSample::rs_7_8();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
        let mut buf = [RockAction::East; 5 + MAX_ROCKS];
        for _ in 0..500 {
            let mut s = state(&rs, rng.random_range(0..7), rng.random_range(0..7), 0);
            s.knowledge.sampled = rng.random::<u16>() & 0xff;
            let l = rs.legal_actions(&s, &mut buf);
            for a in rs.actions() {
                assert_eq!(rs.is_legal(&s, a), buf[..l].contains(a), "{s:?} {a:?}");
            }
        }
    }

    #[test]
    fn preferred_actions_follow_the_rules() {
        let rs = RockSample::rs_7_8();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
        // On rock 0 at (2, 0) with one good answer: sample.
        let mut s = state(&rs, 2, 0, 0);
        s.knowledge.count[0] = 1;
        assert_eq!(
            PreferredActions.action(&rs, &s, &mut rng),
            RockAction::Sample
        );
        // All rocks believed bad: east.
        let mut s = state(&rs, 3, 3, 0);
        s.knowledge.count = [-2; MAX_ROCKS];
        assert_eq!(PreferredActions.action(&rs, &s, &mut rng), RockAction::East);
        // Only rock 3 at (6, 3) interesting, already checked 5 times, the others clearly bad
        // (|count| >= 2, so not worth checking): the move east only.
        s.knowledge.count[3] = 0;
        s.knowledge.measured[3] = 5;
        for _ in 0..50 {
            assert_eq!(PreferredActions.action(&rs, &s, &mut rng), RockAction::East);
        }
        // Fresh start at (0, 3): moves N, E, S (no west: nothing lies west) and all 8 checks.
        let s = state(&rs, 0, 3, 0);
        let mut seen = std::collections::HashSet::new();
        for _ in 0..2000 {
            seen.insert(PreferredActions.action(&rs, &s, &mut rng));
        }
        assert_eq!(seen.len(), 3 + 8);
        assert!(!seen.contains(&RockAction::West));
    }

    #[test]
    fn knowledge_sync_writes_the_real_record() {
        let rs = RockSample::rs_7_8();
        let cfg = FilterConfig {
            n_particles: 4000,
            ..FilterConfig::default()
        };
        let mut f = BootstrapFilter::with_post_process(cfg, KnowledgeSync::default()).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(6);
        let mut b = f.initial_belief(&rs, &mut rng);
        for o in [RockObs::Good, RockObs::Good, RockObs::Bad] {
            f.update(&rs, &mut b, &RockAction::Check(2), &o, &mut rng);
        }
        for p in b.particles() {
            assert_eq!(p.knowledge.count[2], 1);
            assert_eq!(p.knowledge.measured[2], 3);
        }
        // Posterior of rock 2 good against the closed form: prior 1/2, two good answers and
        // one bad at accuracy e give P = e / (e + (1 - e)).
        let e = rs.check_accuracy(0, 3, 2);
        let exact = e / (e + (1.0 - e));
        let est = b.mean(|s| f64::from(s.is_good(2) as u8));
        assert!((est - exact).abs() < 0.03, "{est} vs {exact}");
    }
}
