//! The ego strategies of the experiment (docs/model.md section 5) behind one interface,
//! [`Agent::act`]: given the newest observation it updates the estimator (if any), plans
//! (if it plans) and returns the command for the next planner step.
//!
//! - `learned`: the cooperation estimator of `[filter]` plus POMCPOW; every root state takes
//!   the vehicles from the observation and c drawn from the estimator's posterior.
//! - `fixed0` / `fixed1`: POMCPOW with c = 0 / 1 in every root state, no estimator;
//!   `fixed:C` the same with c = C for any C in [0, 1] (`fixed:0` is `fixed0`).
//! - `oracle`: POMCPOW with the trial's true c (and T's nominal driver parameters).
//! - `oracle_full`: POMCPOW with the trial's true c and T's true driver parameters (not
//!   one of the paper's five; the reference for a learned driver).
//! - With `[driver] learn = true`, `learned`'s root states take (c, theta) jointly from the
//!   posterior: the plan reflects what was learned about the driver, not only c.
//! - `sidm`: the stochastic IDM ego, no planner: IDM along the merge lane (v0 = v_ref,
//!   `[scenario.ego.idm]`) behind the first of T and L ahead of its main-lane projection,
//!   computed from the observation at each planner step, plus the SIDM acceleration noise
//!   of `[scenario.ego.sidm]` (Euler-Maruyama over the planner step, held as a commanded
//!   acceleration; noise off below s0).
//!
//! The planner's root belief is [`RootBelief`]: the observed positions and speeds taken as
//! the current state (optionally with extra Gaussian noise per root sample,
//! `planner.root_position_std` / `root_speed_std`), c from a [`CSource`]. For `learned`
//! the root's action nodes start from a [`RootPrior`] ([`root_prior`],
//! `planner.root_prior_samples`): the actions' first-visit values averaged over the same
//! posterior draws of c, so that under a wide posterior the search does not lock onto the
//! action whose single first draw happened to be a yielding T. The planner and
//! the estimator keep their buffers between steps: after the first few steps an
//! [`Agent::act`] call allocates only the solver's small [`pomdp::PlanInfo`] root list.
//!
//! ```
//! use merge_planner::config::AgentConfig;
//! use merge_planner::model::MergeObs;
//! use merge_planner::strategy_name::StrategyName;
//! use merge_planner::strategy::Agent;
//! use rand::SeedableRng;
//!
//! let mut cfg = AgentConfig::default();
//! cfg.planner.search.max_queries = Some(50);
//! let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(2);
//! let mut agent = Agent::new(&cfg, StrategyName::Learned, 1.0).unwrap();
//! let obs = MergeObs::exact(&agent.planner_model().initial_scene);
//! let d = agent.act(&obs, &mut rng);
//! assert!(d.jerk.abs() <= 0.6 && d.iterations == 50);
//! assert!(d.estimate.is_some());
//! ```

use crate::config::{AgentConfig, ConfigError, LeafKind};
use crate::driver::DriverPoint;
use crate::driver::{DriverPrior, DriverSlot, Nominal, Theta};
use crate::estimator::{DriverEstimate, Estimate, Estimator};
use crate::model::{MergeObs, MergePomdp, MergeState};
use crate::strategy_name::StrategyName;
use pomdp::solvers::LeafEstimator;
use pomdp::{Belief, Planner, Pomcpow, Pomdp};
use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};
use traffic::accel_lane::AccelerationLane;
use traffic::idm::IdmParams;
use traffic::scene::{LaneModel, Scene};
use traffic::sidm::{NoiseParams, NoiseState};
use traffic::vehicle::{Lon, ego_jerk_step};
use traffic::world::EgoCommand;

/// Where root states take their c from.
#[derive(Clone, Copy, Debug)]
pub enum CSource<'a, D = Nominal> {
    /// Always this value.
    Fixed(f64),
    /// Drawn from the estimator's posterior.
    Estimator(&'a Estimator<D>),
}

/// The planner's root belief over [`MergeState<D>`]: the observed scene, c (and, from a
/// learning estimator, the driver parameters) from `c`, optional extra noise.
#[derive(Clone, Copy, Debug)]
pub struct RootBelief<'a, D = Nominal> {
    /// The scene taken from the last observation.
    pub scene: Scene,
    /// Source of c; an estimator that learns the driver also gives theta, drawn jointly.
    pub c: CSource<'a, D>,
    /// The driver slot where the source does not give one (the planner's nominal driver,
    /// or for `oracle_full` the true parameters).
    pub driver: D,
    /// Extra noise on T's and L's positions per root sample, m (0 = none).
    pub position_std: f64,
    /// Extra noise on T's and L's speeds per root sample, m/s (0 = none).
    pub speed_std: f64,
    /// The ego is still beside T on an acceleration lane (from the observation).
    pub beside: bool,
}

impl<D: DriverSlot> Belief<MergeState<D>> for RootBelief<'_, D> {
    #[inline]
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> MergeState<D> {
        let (c, driver) = match self.c {
            CSource::Fixed(c) => (c, self.driver),
            // The same draw either way; without a slot for theta, nothing to take from it.
            CSource::Estimator(e) if !D::CARRIES_THETA => (e.sample_c(rng), self.driver),
            CSource::Estimator(e) => {
                let (c, th) = e.sample_driver(rng);
                (c, th.map_or(self.driver, D::from_theta))
            }
        };
        let mut scene = self.scene;
        if self.position_std > 0.0 || self.speed_std > 0.0 {
            for l in [&mut scene.trailing, &mut scene.lead] {
                let (zs, zv): (f64, f64) = (StandardNormal.sample(rng), StandardNormal.sample(rng));
                l.s += self.position_std * zs;
                l.v = (l.v + self.speed_std * zv).max(0.0);
            }
        }
        MergeState {
            scene,
            c,
            driver,
            beside: self.beside,
        }
    }
}

/// The planner's leaf estimate: the discounted return of a simple rollout policy run on
/// the deterministic transition (no observations generated), to the depth cap.
#[derive(Clone, Copy, Debug)]
pub struct MergeLeaf {
    /// The rollout policy.
    pub kind: LeafKind,
    /// `commit`: the acceleration magnitude to ramp to, m/s^2.
    pub commit_accel: f64,
    /// `commit`: |a| below which the ego is not committed, m/s^2.
    pub commit_deadband: f64,
}

impl MergeLeaf {
    /// The leaf estimator of `[planner]`.
    pub fn from_config(cfg: &crate::config::PlannerConfig) -> Self {
        MergeLeaf {
            kind: cfg.leaf,
            commit_accel: cfg.commit_accel,
            commit_deadband: cfg.commit_deadband,
        }
    }

    /// The rollout policy's jerk for an ego in state `ego` (every policy looks at the ego
    /// alone, which is what lets [`MergeLeaf::rollout`] leave T and L behind).
    #[inline(always)]
    fn jerk<D: DriverSlot, R: Rng + ?Sized>(
        &self,
        m: &MergePomdp<D>,
        ego: &Lon,
        rng: &mut R,
    ) -> f64 {
        match self.kind {
            LeafKind::Random => {
                let acts = m.actions();
                acts[rng.random_range(0..acts.len())]
            }
            _ => self.deterministic_jerk(m, ego),
        }
    }

    /// [`MergeLeaf::jerk`] of the policies that draw nothing (`random`: 0).
    #[inline(always)]
    fn deterministic_jerk<D: DriverSlot>(&self, m: &MergePomdp<D>, ego: &Lon) -> f64 {
        match self.kind {
            LeafKind::Hold | LeafKind::Zero | LeafKind::Random => 0.0,
            LeafKind::Relax => {
                let lim = &m.scene_model.limits;
                (-ego.a / m.dt).clamp(lim.jerk_min, lim.jerk_max)
            }
            LeafKind::Commit => {
                let lim = &m.scene_model.limits;
                let a = ego.a;
                if ego.s < 0.0 && a.abs() > self.commit_deadband {
                    let target = self.commit_accel.copysign(a);
                    ((target - a) / m.dt).clamp(lim.jerk_min, lim.jerk_max)
                } else {
                    (-a / m.dt).clamp(lim.jerk_min, lim.jerk_max)
                }
            }
        }
    }

    /// The leaf estimate by its definition: the policy run on the full transition for at
    /// most `steps` steps (fewer when the episode ends first), the discounted sum of the
    /// rewards of the states reached; and the number of steps taken (0 for `zero`).
    /// [`MergeLeaf::rollout`] computes the same value, bit for bit, with less work.
    pub fn rollout_reference<D: DriverSlot, R: Rng + ?Sized>(
        &self,
        m: &MergePomdp<D>,
        s: &MergeState<D>,
        steps: usize,
        rng: &mut R,
    ) -> (f64, usize) {
        if self.kind == LeafKind::Zero {
            return (0.0, 0);
        }
        let gamma = m.discount();
        let mut state = *s;
        let mut total = 0.0;
        let mut disc = 1.0;
        for k in 0..steps {
            if m.done(&state) {
                return (total, k);
            }
            let j = self.jerk(m, &state.scene.ego, rng);
            state = m.transition(&state, j);
            total += disc * m.state_reward(&state);
            disc *= gamma;
        }
        (total, steps)
    }

    /// [`MergeLeaf::rollout_reference`]'s value and steps with T and L simulated lazily.
    ///
    /// Neither the rollout policy nor the end of the episode looks at T or L, and the
    /// reward looks at them only through the hard-brake indicator. So the ego runs alone
    /// while [`MergePomdp::surely_apart`] proves the indicator 0 for every position T can
    /// have reached ([`TrailingReach`](crate::model::TrailingReach) from T's last exactly computed state); its states are
    /// kept in `hist`, and when the proof fails T and L catch up through exactly the steps
    /// the full transition would have taken (the same function on the same ego states), so
    /// every number equals the reference's. `hist` is a scratch buffer (cleared here; kept
    /// by the caller for its capacity).
    ///
    /// The reach bounds and the catch-up steps are the nominal driver's, so states that
    /// carry their own driver ([`Theta`]) take the full transition
    /// ([`MergeLeaf::rollout_reference`], every step simulating T).
    #[inline]
    pub fn rollout<D: DriverSlot, R: Rng + ?Sized>(
        &self,
        m: &MergePomdp<D>,
        s: &MergeState<D>,
        steps: usize,
        hist: &mut Vec<Lon>,
        rng: &mut R,
    ) -> Rollout {
        let mut out = Rollout {
            value: 0.0,
            steps: 0,
            trailing_steps: 0,
        };
        if self.kind == LeafKind::Zero {
            return out;
        }
        if D::CARRIES_THETA {
            // The reach bounds and the catch-up steps assume the nominal driver; a state's
            // own driver needs the full transition.
            let (value, n) = self.rollout_reference(m, s, steps, rng);
            return Rollout {
                value,
                steps: n,
                trailing_steps: n,
            };
        }
        if s.beside {
            // An ego beside T changes lanes by where T and L are: no path of its own.
            return full_rollout(self, m, s, steps, rng);
        }
        let gamma = m.discount();
        let (dt, limits) = (m.dt, &m.scene_model.limits);
        let mut ego = s.scene.ego;
        // T and L as of the step the ego was at in hist[0].
        let (mut trailing, mut lead) = (s.scene.trailing, s.scene.lead);
        let mut reach = m.trailing_reach(&trailing);
        hist.clear();
        hist.push(ego);
        let mut disc = 1.0;
        out.steps = steps;
        for k in 0..steps {
            if ego.s >= m.end_past_merge {
                out.steps = k;
                break;
            }
            let j = self.jerk(m, &ego, rng);
            ego = ego_jerk_step(ego, j, dt, limits);
            m.advance_reach(&mut reach);
            let r = if m.surely_apart(ego.s, &reach) {
                hist.push(ego);
                m.reward.reward(ego.v, ego.a, f64::INFINITY, m.v_ref)
            } else {
                catch_up(m, hist, s.c, &mut trailing, &mut lead);
                out.trailing_steps += hist.len();
                hist.clear();
                hist.push(ego);
                reach = m.trailing_reach(&trailing);
                let scene = Scene {
                    ego,
                    trailing,
                    lead,
                };
                m.state_reward(&MergeState {
                    scene,
                    c: s.c,
                    driver: s.driver,
                    beside: false,
                })
            };
            out.value += disc * r;
            disc *= gamma;
        }
        out
    }
}

/// [`MergeLeaf::rollout_reference`] as a [`Rollout`], out of line: the rollout of a state
/// whose ego is beside T, which the built-in road never has, kept out of the inlined
/// search.
#[inline(never)]
#[cold]
fn full_rollout<D: DriverSlot, R: Rng + ?Sized>(
    leaf: &MergeLeaf,
    m: &MergePomdp<D>,
    s: &MergeState<D>,
    steps: usize,
    rng: &mut R,
) -> Rollout {
    let (value, n) = leaf.rollout_reference(m, s, steps, rng);
    Rollout {
        value,
        steps: n,
        trailing_steps: n,
    }
}

/// T and L advanced through the steps the ego took from each state of `egos` (the ego's
/// state at the start of each step), exactly as the full transition of a [`Nominal`] state
/// would have moved them: how the lazy rollouts catch T and L up once they may be near the
/// ego again (only for [`Nominal`] states: the reach bounds, [`MergePomdp::trailing_reach`],
/// are the nominal IDM's).
#[inline(always)]
fn catch_up<D: DriverSlot>(
    m: &MergePomdp<D>,
    egos: &[Lon],
    c: f64,
    trailing: &mut Lon,
    lead: &mut Lon,
) {
    for e in egos {
        let sc = Scene {
            ego: *e,
            trailing: *trailing,
            lead: *lead,
        };
        let next = m.scene_model.step(&sc, c, 0.0, m.dt);
        (*trailing, *lead) = (next.trailing, next.lead);
    }
}

/// What one [`MergeLeaf::rollout`] computed and what it cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rollout {
    /// The leaf estimate: the discounted return.
    pub value: f64,
    /// Steps taken (fewer than asked when the episode ended first).
    pub steps: usize,
    /// Of those, the steps for which T and L were simulated.
    pub trailing_steps: usize,
}

/// The leaf estimate by its definition ([`MergeLeaf::rollout_reference`]).
impl<D: DriverSlot> LeafEstimator<MergePomdp<D>> for MergeLeaf {
    #[inline]
    fn estimate<R: Rng + ?Sized>(
        &mut self,
        m: &MergePomdp<D>,
        s: &MergeState<D>,
        steps: usize,
        rng: &mut R,
    ) -> f64 {
        self.rollout_reference(m, s, steps, rng).0
    }
}

/// What of the model a rollout reads: cached rollouts are valid only for the model they
/// were computed with (the leaf policy is the estimator's own and fixed).
#[derive(Clone, Copy, Debug, PartialEq)]
struct RolloutModel {
    scene_model: traffic::scene::SceneModel,
    reward: traffic::config::RewardConfig,
    v_ref: f64,
    dt: f64,
    end_past_merge: f64,
}

impl RolloutModel {
    /// Whether this is [`RolloutModel::of`] `m`.
    #[inline(always)]
    fn is_of<D: DriverSlot>(&self, m: &MergePomdp<D>) -> bool {
        self.scene_model == m.scene_model
            && self.reward == m.reward
            && self.v_ref == m.v_ref
            && self.dt == m.dt
            && self.end_past_merge == m.end_past_merge
    }

    fn of<D: DriverSlot>(m: &MergePomdp<D>) -> Self {
        RolloutModel {
            scene_model: m.scene_model,
            reward: m.reward,
            v_ref: m.v_ref,
            dt: m.dt,
            end_past_merge: m.end_past_merge,
        }
    }
}

/// A fast hash of a key of bits (multiply-rotate; the tables need spread, not strength).
#[inline(always)]
fn hash_bits(key: &[u64]) -> u64 {
    key.iter().fold(0u64, |h, &k| {
        (h ^ k).wrapping_mul(0x9E37_79B9_7F4A_7C15).rotate_left(23)
    })
}

/// Slot of [`EgoPaths`]' open-addressing table: the key (the ego's state as bits and the
/// steps asked for) and where the path lies in the arena.
#[derive(Clone, Copy, Debug, Default)]
struct Slot {
    key: [u64; 4],
    /// Arena offset + 1 (0 = empty slot).
    off: u32,
    /// Steps the path takes (fewer than asked when the episode ends first).
    n: u32,
}

/// Slots of [`EgoPaths`]' table (a power of two); it is emptied when half are used.
const EGO_SLOTS: usize = 1024;

/// The ego's part of the leaf rollouts, computed once per start state. The rollout policy
/// looks at the ego alone, so the ego's states, the rewards without the hard-brake term and
/// their discounted running sum are a function of the ego's start state and the steps asked
/// for; in the search they repeat, since the ego has no noise and every root sample starts
/// it from the observation: all states of a tree node share one ego state, and the root
/// prior's draws share one per action. Kept in one arena; paths are found by exact key.
#[derive(Clone, Debug)]
struct EgoPaths {
    slots: Vec<Slot>,
    used: usize,
    /// Ego after k steps (k = 0 ..= n) of each path, back to back.
    ego: Vec<Lon>,
    /// Reward of step k without the hard-brake term (k = 0 .. n; one unused entry per path
    /// keeps the offsets common).
    reward: Vec<f64>,
    /// The rollout's running total after k steps when no step is penalised, summed as
    /// [`MergeLeaf::rollout_reference`] sums.
    prefix: Vec<f64>,
    /// `gamma^k` as the reference's running product computes it.
    disc: Vec<f64>,
}

impl EgoPaths {
    fn new() -> Self {
        EgoPaths {
            slots: vec![Slot::default(); EGO_SLOTS],
            used: 0,
            ego: Vec::new(),
            reward: Vec::new(),
            prefix: Vec::new(),
            disc: vec![1.0],
        }
    }

    fn clear(&mut self) {
        self.slots.fill(Slot::default());
        self.used = 0;
        self.ego.clear();
        self.reward.clear();
        self.prefix.clear();
    }

    /// The path of `leaf` (a deterministic policy) from `ego` over at most `steps` steps:
    /// its arena offset and its length.
    #[inline]
    fn get<D: DriverSlot>(
        &mut self,
        leaf: &MergeLeaf,
        m: &MergePomdp<D>,
        ego: Lon,
        steps: usize,
    ) -> (usize, usize) {
        let key = [
            ego.s.to_bits(),
            ego.v.to_bits(),
            ego.a.to_bits(),
            steps as u64,
        ];
        let mask = EGO_SLOTS - 1;
        let mut i = (hash_bits(&key) >> 40) as usize & mask;
        loop {
            let slot = self.slots[i];
            if slot.off == 0 {
                break;
            }
            if slot.key == key {
                return (slot.off as usize - 1, slot.n as usize);
            }
            i = (i + 1) & mask;
        }
        if self.used >= EGO_SLOTS / 2 || self.ego.len() + steps + 1 >= u32::MAX as usize {
            self.clear();
            return self.get(leaf, m, ego, steps);
        }
        let off = self.ego.len();
        let n = self.build(leaf, m, ego, steps);
        self.slots[i] = Slot {
            key,
            off: off as u32 + 1,
            n: n as u32,
        };
        self.used += 1;
        (off, n)
    }

    /// Appends the path from `ego`; returns its steps.
    fn build<D: DriverSlot>(
        &mut self,
        leaf: &MergeLeaf,
        m: &MergePomdp<D>,
        ego: Lon,
        steps: usize,
    ) -> usize {
        let gamma = m.discount();
        while self.disc.len() <= steps {
            let d = self.disc[self.disc.len() - 1] * gamma;
            self.disc.push(d);
        }
        let (dt, limits) = (m.dt, &m.scene_model.limits);
        let mut e = ego;
        let mut total = 0.0;
        self.ego.push(e);
        self.prefix.push(total);
        for k in 0..steps {
            if e.s >= m.end_past_merge {
                self.reward.push(0.0);
                return k;
            }
            let j = leaf.deterministic_jerk(m, &e);
            e = ego_jerk_step(e, j, dt, limits);
            let r = m.reward.reward(e.v, e.a, f64::INFINITY, m.v_ref);
            total += self.disc[k] * r;
            self.ego.push(e);
            self.reward.push(r);
            self.prefix.push(total);
        }
        self.reward.push(0.0);
        steps
    }
}

/// Slots of [`RolloutMemo`]'s table (a power of two); it is emptied when half are used.
const MEMO_SLOTS: usize = 1024;

/// A memo slot: the start state as bits and the steps asked for, and what the rollout gave.
#[derive(Clone, Copy, Debug, Default)]
struct MemoSlot {
    key: [u64; 11],
    hash: u64,
    used: bool,
    rollout: (f64, u32, u32),
}

/// Rollouts of a deterministic policy by exact start state. A rollout is a function of its
/// start state and steps, and in a search whose root samples are all alike (`fixed0`,
/// `fixed1`, `oracle`: the observed scene and one c) every state of a tree node is the same,
/// so each node's later rollouts repeat its first.
#[derive(Clone, Debug)]
struct RolloutMemo {
    slots: Vec<MemoSlot>,
    used: usize,
}

impl RolloutMemo {
    fn new() -> Self {
        RolloutMemo {
            slots: vec![MemoSlot::default(); MEMO_SLOTS],
            used: 0,
        }
    }

    fn clear(&mut self) {
        self.slots.fill(MemoSlot::default());
        self.used = 0;
    }

    #[inline(always)]
    fn key<D>(s: &MergeState<D>, steps: usize) -> [u64; 11] {
        let sc = &s.scene;
        let (e, t, l) = (&sc.ego, &sc.trailing, &sc.lead);
        [
            e.s.to_bits(),
            e.v.to_bits(),
            e.a.to_bits(),
            t.s.to_bits(),
            t.v.to_bits(),
            t.a.to_bits(),
            l.s.to_bits(),
            l.v.to_bits(),
            l.a.to_bits(),
            s.c.to_bits(),
            steps as u64,
        ]
    }

    /// The slot for `key`: `Ok` with the rollout if it is stored, else `Err` with the empty
    /// slot to store it in.
    #[inline]
    fn find(&mut self, key: &[u64; 11], hash: u64) -> Result<Rollout, usize> {
        if self.used >= MEMO_SLOTS / 2 {
            self.clear();
        }
        let mask = MEMO_SLOTS - 1;
        let mut i = (hash >> 40) as usize & mask;
        loop {
            let slot = &self.slots[i];
            if !slot.used {
                return Err(i);
            }
            if slot.hash == hash && slot.key == *key {
                let (value, steps, trailing_steps) = slot.rollout;
                return Ok(Rollout {
                    value,
                    steps: steps as usize,
                    trailing_steps: trailing_steps as usize,
                });
            }
            i = (i + 1) & mask;
        }
    }

    #[inline]
    fn store(&mut self, i: usize, key: [u64; 11], hash: u64, r: &Rollout) {
        self.slots[i] = MemoSlot {
            key,
            hash,
            used: true,
            rollout: (r.value, r.steps as u32, r.trailing_steps as u32),
        };
        self.used += 1;
    }
}

/// The planner's leaf estimator: the value of [`MergeLeaf::rollout_reference`], bit for
/// bit, for less work. For the deterministic policies, rollouts are remembered by exact
/// start state and computed on cached ego paths ([`PlannerLeaf::rollout`]); `random` runs
/// [`MergeLeaf::rollout`]. It counts the model steps the rollouts take (what a query costs
/// beyond its steps in the tree), a remembered rollout's steps again, and how many rollouts
/// were remembered.
#[derive(Clone, Debug)]
pub struct PlannerLeaf {
    leaf: MergeLeaf,
    hist: Vec<Lon>,
    /// The model the caches hold results of.
    model: Option<RolloutModel>,
    paths: EgoPaths,
    memo: RolloutMemo,
    model_steps: u64,
    trailing_steps: u64,
    rollouts: u64,
    memo_hits: u64,
}

impl PlannerLeaf {
    /// The estimator of `leaf`, its counts at 0.
    pub fn new(leaf: MergeLeaf) -> Self {
        PlannerLeaf {
            leaf,
            hist: Vec::new(),
            model: None,
            paths: EgoPaths::new(),
            memo: RolloutMemo::new(),
            model_steps: 0,
            trailing_steps: 0,
            rollouts: 0,
            memo_hits: 0,
        }
    }

    /// Empties the caches if `m` is not the model they were filled with.
    #[inline]
    fn check_model<D: DriverSlot>(&mut self, m: &MergePomdp<D>) {
        // Compared in place: this runs once per rollout.
        if !self.model.as_ref().is_some_and(|k| k.is_of(m)) {
            self.paths.clear();
            self.paths.disc.truncate(1);
            self.memo.clear();
            self.model = Some(RolloutModel::of(m));
        }
    }

    /// The rollout of a deterministic policy (not `random`, whose draws this does not
    /// make) on the cached ego path, equal to [`MergeLeaf::rollout`] bit for bit, steps
    /// included. While the ego is surely apart from every position T can have reached
    /// ([`TrailingBound`] from T's last exactly computed state, then the tighter
    /// [`TrailingReach`], stepped only when the former fails), the step's reward is the
    /// path's; otherwise T and L catch up through the steps the full transition would have
    /// taken, as in [`MergeLeaf::rollout`]. The total is the path's running sum until a
    /// step's reward differs from the path's (a penalised step), then summed on from there
    /// as the reference sums.
    ///
    /// [`TrailingBound`]: crate::model::TrailingBound
    /// [`TrailingReach`]: crate::model::TrailingReach
    #[inline]
    pub fn rollout<D: DriverSlot>(
        &mut self,
        m: &MergePomdp<D>,
        s: &MergeState<D>,
        steps: usize,
    ) -> Rollout {
        self.check_model(m);
        self.rollout_checked(m, s, steps)
    }

    /// [`PlannerLeaf::rollout`] once the caches are known to hold `m`'s results.
    #[inline]
    fn rollout_checked<D: DriverSlot>(
        &mut self,
        m: &MergePomdp<D>,
        s: &MergeState<D>,
        steps: usize,
    ) -> Rollout {
        let (off, n) = self.paths.get(&self.leaf, m, s.scene.ego, steps);
        let p = &self.paths;
        let ego = &p.ego[off..=off + n];
        let mut out = Rollout {
            value: 0.0,
            steps: n,
            trailing_steps: 0,
        };
        let dt = m.dt;
        let thr = m.apart_threshold();
        let merge_start = -m.scene_model.road.merge_length();
        // T and L as of step `anchor`.
        let (mut trailing, mut lead) = (s.scene.trailing, s.scene.lead);
        let mut anchor = 0usize;
        let mut bound = m.trailing_bound(&trailing);
        let mut reach = m.trailing_reach(&trailing);
        let mut reach_k = 0usize;
        let mut total: Option<f64> = None;
        for k in 0..n {
            let e = ego[k + 1];
            let since = k + 1 - anchor;
            let t = since as f64 * dt;
            let apart = e.s >= merge_start
                && (e.s - bound.hi_s(t) > thr
                    || bound.lo_s(t) - e.s > thr
                    || (e.s - trailing.s > thr && {
                        while reach_k < since {
                            m.advance_reach(&mut reach);
                            reach_k += 1;
                        }
                        e.s - reach.hi_s > thr
                    }));
            let r = if apart {
                p.reward[off + k]
            } else {
                catch_up(m, &ego[anchor..=k], s.c, &mut trailing, &mut lead);
                out.trailing_steps += k + 1 - anchor;
                anchor = k + 1;
                bound = m.trailing_bound(&trailing);
                reach = m.trailing_reach(&trailing);
                reach_k = 0;
                let scene = Scene {
                    ego: e,
                    trailing,
                    lead,
                };
                m.state_reward(&MergeState {
                    scene,
                    c: s.c,
                    driver: s.driver,
                    beside: false,
                })
            };
            match &mut total {
                Some(v) => *v += p.disc[k] * r,
                None if r.to_bits() != p.reward[off + k].to_bits() => {
                    total = Some(p.prefix[off + k] + p.disc[k] * r);
                }
                None => {}
            }
        }
        out.value = total.unwrap_or(p.prefix[off + n]);
        out
    }

    /// [`PlannerLeaf::rollout`] remembered by exact start state and steps (deterministic
    /// policies only): computed once, then looked up.
    #[inline]
    pub fn remembered_rollout<D: DriverSlot>(
        &mut self,
        m: &MergePomdp<D>,
        s: &MergeState<D>,
        steps: usize,
    ) -> Rollout {
        self.check_model(m);
        let key = RolloutMemo::key(s, steps);
        let hash = hash_bits(&key);
        match self.memo.find(&key, hash) {
            Ok(r) => {
                self.memo_hits += 1;
                r
            }
            Err(i) => {
                let r = self.rollout_checked(m, s, steps);
                self.memo.store(i, key, hash, &r);
                r
            }
        }
    }

    /// The rollout policy.
    pub fn leaf(&self) -> &MergeLeaf {
        &self.leaf
    }

    /// Model steps taken by the rollouts so far (a remembered rollout's counted again).
    pub fn model_steps(&self) -> u64 {
        self.model_steps
    }

    /// Of [`PlannerLeaf::model_steps`], the steps for which T and L were simulated.
    pub fn trailing_steps(&self) -> u64 {
        self.trailing_steps
    }

    /// Rollouts so far, and of them those that were looked up instead of computed.
    pub fn rollouts(&self) -> (u64, u64) {
        (self.rollouts, self.memo_hits)
    }
}

impl<D: DriverSlot> LeafEstimator<MergePomdp<D>> for PlannerLeaf {
    #[inline(always)]
    fn estimate<R: Rng + ?Sized>(
        &mut self,
        m: &MergePomdp<D>,
        s: &MergeState<D>,
        steps: usize,
        rng: &mut R,
    ) -> f64 {
        let r = match self.leaf.kind {
            LeafKind::Zero => return 0.0,
            LeafKind::Random => self.leaf.rollout(m, s, steps, &mut self.hist, rng),
            // The memo's key and the cached paths' bounds hold for the nominal driver with
            // the ego in T's lane (or before the merge point) only.
            _ if D::CARRIES_THETA => self.leaf.rollout(m, s, steps, &mut self.hist, rng),
            _ if s.beside => full_rollout(&self.leaf, m, s, steps, rng),
            LeafKind::Hold | LeafKind::Relax | LeafKind::Commit => {
                self.remembered_rollout(m, s, steps)
            }
        };
        self.rollouts += 1;
        self.model_steps += r.steps as u64;
        self.trailing_steps += r.trailing_steps as u64;
        r.value
    }
}

/// Most discrete actions [`RootPrior`] holds values for.
pub const ROOT_PRIOR_MAX_ACTIONS: usize = 16;

/// Initial statistics of the root's action nodes: `n0` pseudo-visits at the mean of the
/// first-visit value (reward of the action, then the leaf estimate) over `n0` values of c
/// drawn once and shared by every action (common random numbers). Without it each root
/// action starts from one first visit with its own draw of c, and under a wide posterior
/// the UCB search locks onto whichever action drew a favourable c.
#[derive(Clone, Copy, Debug)]
pub struct RootPrior {
    /// The ego's state at the root (the prior applies only to nodes reached with it).
    pub ego: traffic::vehicle::Lon,
    /// Pseudo-visits (0 = no prior).
    pub n0: u32,
    /// The value per action, in the order of `MergePomdp::actions`.
    pub q: [f64; ROOT_PRIOR_MAX_ACTIONS],
}

impl Default for RootPrior {
    fn default() -> Self {
        RootPrior {
            ego: traffic::vehicle::Lon::default(),
            n0: 0,
            q: [0.0; ROOT_PRIOR_MAX_ACTIONS],
        }
    }
}

impl<D: DriverSlot> pomdp::ActionPrior<MergePomdp<D>> for RootPrior {
    #[inline]
    fn prior(&mut self, m: &MergePomdp<D>, s: &MergeState<D>, a: &f64) -> (u32, f64) {
        if self.n0 == 0 || s.scene.ego != self.ego {
            return (0, 0.0);
        }
        match m.actions().iter().position(|b| b == a) {
            Some(i) if i < ROOT_PRIOR_MAX_ACTIONS => (self.n0, self.q[i]),
            _ => (0, 0.0),
        }
    }
}

/// The [`RootPrior`] of `root`: `samples` root states drawn once from `root` (so their
/// c from the posterior), and for every action the mean over them of the first-visit value
/// of a tree query, `R(s') + gamma * leaf(s', depth_cap - 1)` with `s'` the state the
/// action leads to (no leaf term once `s'` is terminal). `samples = 0`, or more actions than
/// [`ROOT_PRIOR_MAX_ACTIONS`], gives the empty prior.
///
/// ```
/// use merge_planner::config::{AgentConfig, LeafKind};
/// use merge_planner::model::{MergePomdp, MergeState};
/// use merge_planner::strategy::{root_prior, CSource, MergeLeaf, RootBelief};
/// use pomdp::Pomdp;
/// use rand::SeedableRng;
///
/// let m = MergePomdp::for_planner(&AgentConfig::default()).unwrap();
/// let leaf = MergeLeaf { kind: LeafKind::Zero, commit_accel: 2.0, commit_deadband: 0.05 };
/// let root = RootBelief {
///     scene: m.initial_scene, c: CSource::Fixed(1.0), driver: m.nominal_driver(),
///     position_std: 0.0, speed_std: 0.0, beside: false,
/// };
/// let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0);
/// let p = root_prior(&m, leaf, &root, 4, 40, &mut rng);
/// // The zero leaf adds nothing: the value is the reward of the state reached.
/// let s = MergeState { scene: m.initial_scene, c: 1.0, driver: m.nominal_driver(), beside: false };
/// assert_eq!(p.n0, 4);
/// assert!((p.q[0] - m.state_reward(&m.transition(&s, m.actions()[0]))).abs() < 1e-12);
/// ```
pub fn root_prior<D: DriverSlot, R: Rng + ?Sized>(
    m: &MergePomdp<D>,
    mut leaf: MergeLeaf,
    root: &RootBelief<'_, D>,
    samples: usize,
    depth_cap: usize,
    rng: &mut R,
) -> RootPrior {
    root_prior_with(m, &mut leaf, root, samples, depth_cap, rng)
}

/// [`root_prior`] with any leaf estimator (the planner's own, see [`plan_step`]).
pub fn root_prior_with<D: DriverSlot, L: LeafEstimator<MergePomdp<D>>, R: Rng + ?Sized>(
    m: &MergePomdp<D>,
    leaf: &mut L,
    root: &RootBelief<'_, D>,
    samples: usize,
    depth_cap: usize,
    rng: &mut R,
) -> RootPrior {
    let acts = m.actions();
    let mut prior = RootPrior {
        ego: root.scene.ego,
        ..RootPrior::default()
    };
    if samples == 0 || acts.len() > ROOT_PRIOR_MAX_ACTIONS {
        return prior;
    }
    let depth = depth_cap.saturating_sub(1);
    let gamma = m.discount();
    for _ in 0..samples {
        // One draw serves every action: the actions are compared on the same c.
        let s = root.sample(rng);
        for (q, a) in prior.q.iter_mut().zip(acts) {
            let s1 = m.transition(&s, *a);
            let mut v = m.state_reward(&s1);
            if !m.done(&s1) {
                v += gamma * leaf.estimate(m, &s1, depth, rng);
            }
            *q += v / samples as f64;
        }
    }
    prior.n0 = u32::try_from(samples).unwrap_or(u32::MAX);
    prior
}

/// The POMCPOW planner used by the planning strategies, over [`MergeState<D>`].
pub type MergePlanner<D = Nominal> = Pomcpow<MergePomdp<D>, PlannerLeaf, RootPrior>;

/// The planner of `[planner]` for `model`, with the empty root prior.
pub fn merge_planner<D: DriverSlot>(
    cfg: &AgentConfig,
    model: &MergePomdp<D>,
) -> Result<MergePlanner<D>, ConfigError> {
    Ok(Pomcpow::with_parts(
        model,
        cfg.planner.pomcpow(),
        PlannerLeaf::new(MergeLeaf::from_config(&cfg.planner)),
        RootPrior::default(),
    )?)
}

/// One planning step from `root`: with `prior_samples > 0` the root prior over that many
/// draws (rolled out by the planner's own leaf estimator), then the search. What
/// [`Agent::act`] does after updating its estimator.
pub fn plan_step<D: DriverSlot, R: Rng + ?Sized>(
    planner: &mut MergePlanner<D>,
    model: &MergePomdp<D>,
    root: &RootBelief<'_, D>,
    prior_samples: usize,
    rng: &mut R,
) -> (f64, pomdp::PlanInfo<f64>) {
    if prior_samples > 0 {
        let cap = planner.depth_cap();
        let prior = root_prior_with(
            model,
            planner.estimator_mut(),
            root,
            prior_samples,
            cap,
            rng,
        );
        *planner.prior_mut() = prior;
    }
    planner.plan(model, root, rng)
}

/// What an agent decided for the next planner step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Decision {
    /// The command for the world.
    pub command: EgoCommand,
    /// The jerk (planning strategies; NaN for `sidm`).
    pub jerk: f64,
    /// Wall time of the planning call, ms (0 for `sidm`).
    pub plan_ms: f64,
    /// Tree queries run (0 for `sidm`).
    pub iterations: u64,
    /// The cooperation estimate after this observation (`learned` only).
    pub estimate: Option<Estimate>,
    /// The learned driver parameters' estimates (`learned` with `[driver] learn`; truth
    /// NaN, the trial fills it in).
    pub driver: Option<DriverPoint>,
    /// The command came from the planner (false for `sidm` and once the planner's episode
    /// is over).
    pub planned: bool,
}

/// The driver parameters' estimates as a record (NaN where not learned; truth NaN).
pub fn driver_point(d: &DriverEstimate) -> DriverPoint {
    let mut p = DriverPoint::default();
    for (i, e) in d.iter().enumerate() {
        if let Some(e) = e {
            p.mean[i] = e.mean;
            p.q05[i] = e.q05;
            p.q95[i] = e.q95;
        }
    }
    p
}

/// The parts of an agent whose type depends on the driver slot of its states: the models,
/// the planner, the estimator and the root's driver.
struct Parts<D: DriverSlot> {
    plan_model: MergePomdp<D>,
    filter_model: MergePomdp<D>,
    planner: Option<MergePlanner<D>>,
    estimator: Option<Estimator<D>>,
    root_driver: D,
}

impl<D: DriverSlot> Parts<D> {
    fn new(
        cfg: &AgentConfig,
        strategy: StrategyName,
        root: Option<Theta>,
    ) -> Result<Self, ConfigError> {
        let mut plan_model = MergePomdp::for_planner(cfg)?.with_driver::<D>();
        if strategy == StrategyName::LearnedSwitching {
            // The planner assumes the driver its estimator assumes.
            plan_model.switch_probability = cfg.filter.switch_probability(cfg.planner_dt);
        }
        let filter_model = MergePomdp::for_filter(cfg)?.with_driver::<D>();
        let planner = if strategy == StrategyName::Sidm {
            None
        } else {
            Some(merge_planner(cfg, &plan_model)?)
        };
        let root_driver = D::from_theta(root.unwrap_or(plan_model.nominal_theta));
        Ok(Parts {
            plan_model,
            filter_model,
            planner,
            estimator: None,
            root_driver,
        })
    }

    /// The estimator's update on `obs` (made by `start` at the first observation), and its
    /// estimates of c and of the driver.
    fn observe<R: Rng + ?Sized>(
        &mut self,
        last_jerk: Option<f64>,
        obs: &MergeObs,
        rng: &mut R,
        start: impl FnOnce(&MergePomdp<D>, &mut R) -> Estimator<D>,
    ) -> (Option<Estimate>, Option<DriverPoint>) {
        match (&mut self.estimator, last_jerk) {
            (Some(est), Some(j)) => est.update(&self.filter_model, j, obs, rng),
            _ => self.estimator = Some(start(&self.filter_model, rng)),
        }
        let estimate = self.estimator.as_mut().map(|e| e.estimate());
        let driver = self
            .estimator
            .as_mut()
            .and_then(|e| e.driver_estimate())
            .map(|d| driver_point(&d));
        (estimate, driver)
    }

    fn plan<R: Rng + ?Sized>(
        &mut self,
        obs: &MergeObs,
        c_fixed: f64,
        noise: (f64, f64),
        root_prior_samples: usize,
        rng: &mut R,
    ) -> (f64, pomdp::PlanInfo<f64>) {
        let c = match &self.estimator {
            Some(e) => CSource::Estimator(e),
            None => CSource::Fixed(c_fixed),
        };
        let root = RootBelief {
            scene: obs.scene(),
            c,
            driver: self.root_driver,
            position_std: noise.0,
            speed_std: noise.1,
            beside: obs.ego_beside,
        };
        let prior_samples = if self.estimator.is_some() {
            root_prior_samples
        } else {
            0
        };
        let planner = self
            .planner
            .as_mut()
            .expect("planning strategies own a planner");
        plan_step(planner, &self.plan_model, &root, prior_samples, rng)
    }

    fn leaf(&self) -> Option<&PlannerLeaf> {
        self.planner.as_ref().map(|p| p.estimator())
    }
}

/// The agent's instantiation, chosen once at construction: the paper's model, or the joint
/// one whose states carry T's parameters (`learned` with `[driver] learn = true`, and
/// `oracle_full`).
enum Instance {
    Nominal(Parts<Nominal>),
    Theta(Parts<Theta>),
}

/// Runs `$body` on the agent's parts `$p`, of whichever instantiation.
macro_rules! with_parts {
    ($instance:expr, $p:ident => $body:expr) => {
        match $instance {
            Instance::Nominal($p) => $body,
            Instance::Theta($p) => $body,
        }
    };
}

/// An agent's estimator, of the instantiation the agent plans with (a copy, to plan from
/// again later, see [`Agent::set_estimator`]).
#[derive(Clone, Debug)]
pub enum AgentEstimator {
    /// Over c, the paper's states.
    Nominal(Estimator),
    /// Over states that carry T's parameters (`[driver] learn = true`).
    Theta(Estimator<Theta>),
}

impl AgentEstimator {
    /// Degenerate-weight recoveries so far.
    pub fn recoveries(&self) -> u64 {
        match self {
            AgentEstimator::Nominal(e) => e.recoveries(),
            AgentEstimator::Theta(e) => e.recoveries(),
        }
    }
}

/// An ego strategy with its planner, estimator and buffers (reused across steps).
pub struct Agent {
    strategy: StrategyName,
    /// The planner's model as the paper's instantiation (what [`Agent::planner_model`]
    /// shows and the `sidm` ego reads).
    paper_model: MergePomdp,
    instance: Instance,
    filter_cfg: crate::config::FilterSection,
    driver_prior: Option<DriverPrior>,
    c_fixed: f64,
    root_position_std: f64,
    root_speed_std: f64,
    last_jerk: Option<f64>,
    // Whether the ego was beside the main lane at the last observation the filter took
    // (the state its next prediction starts from).
    ego_beside_last: bool,
    // The planner's model of an acceleration lane once the ego has been seen on one: the
    // gap acceptance's b_safe, the guard's b_hard, the ego's IDM.
    lane_change_b_safe: f64,
    b_hard: f64,
    // The E-T distance below which the world's safety layer may brake T (its d_safety
    // plus three standard deviations of an observed distance), and the scene the filter's
    // next prediction starts from (read by the joint filter only).
    silence_distance: f64,
    last_scene: Option<Scene>,
    root_prior_samples: usize,
    // SIDM ego.
    ego_idm: IdmParams,
    ego_noise: NoiseParams,
    noise_state: NoiseState,
}

impl Agent {
    /// The agent of `strategy` for a trial whose true cooperation level is `c_true` (read
    /// only by `oracle` and `oracle_full`); `oracle_full` plans with T's nominal parameters
    /// here, see [`Agent::with_truth`].
    pub fn new(
        cfg: &AgentConfig,
        strategy: StrategyName,
        c_true: f64,
    ) -> Result<Self, ConfigError> {
        Self::with_truth(cfg, strategy, c_true, None)
    }

    /// [`Agent::new`] with T's true driver parameters, which `oracle_full` plans with (the
    /// other strategies ignore them). `learned` with `[driver] learn = true` and
    /// `oracle_full` plan over states that carry T's parameters (`MergeState<Theta>`),
    /// every other strategy over the paper's states.
    pub fn with_truth(
        cfg: &AgentConfig,
        strategy: StrategyName,
        c_true: f64,
        theta_true: Option<Theta>,
    ) -> Result<Self, ConfigError> {
        cfg.validate()?;
        if strategy == StrategyName::LearnedSwitching && cfg.filter.switch_rate == 0.0 {
            // At rate 0 it would be `learned` under another name.
            return Err(bounds::RangeError::new(
                "filter.switch_rate",
                0,
                "(0, 100] with the strategy learned_switching (1/s: the hazard of a switch)",
            )
            .into());
        }
        let paper_model = MergePomdp::for_planner(cfg)?;
        let c_fixed = strategy.fixed_c().unwrap_or_else(|| c_true.clamp(0.0, 1.0));
        let instance = match strategy {
            StrategyName::OracleFull => Instance::Theta(Parts::new(cfg, strategy, theta_true)?),
            StrategyName::Learned | StrategyName::LearnedSwitching if cfg.driver.learn => {
                Instance::Theta(Parts::new(cfg, strategy, None)?)
            }
            _ => Instance::Nominal(Parts::new(cfg, strategy, None)?),
        };
        Ok(Agent {
            strategy,
            paper_model,
            instance,
            filter_cfg: if strategy == StrategyName::LearnedSwitching {
                cfg.filter.clone()
            } else {
                // The paper's estimator: c never changes.
                crate::config::FilterSection {
                    switch_rate: 0.0,
                    ..cfg.filter.clone()
                }
            },
            driver_prior: DriverPrior::new(&cfg.driver, &cfg.scenario.trailing.idm),
            c_fixed,
            root_position_std: cfg.planner.root_position_std,
            root_speed_std: cfg.planner.root_speed_std,
            last_jerk: None,
            ego_beside_last: false,
            lane_change_b_safe: cfg.planner.lane_change_b_safe,
            b_hard: cfg.safety.b_hard,
            silence_distance: cfg.safety.d_safety + 3.0 * cfg.widths.filter_position_std,
            last_scene: None,
            root_prior_samples: cfg.planner.root_prior_samples as usize,
            ego_idm: cfg.scenario.ego.idm,
            ego_noise: cfg.scenario.ego.sidm,
            noise_state: NoiseState::default(),
        })
    }

    /// The strategy.
    pub fn strategy(&self) -> StrategyName {
        self.strategy
    }

    /// The planner's model, as the paper's instantiation (the same numbers; an agent that
    /// plans over states with T's parameters runs it as `MergePomdp<Theta>`).
    pub fn planner_model(&self) -> &MergePomdp {
        &self.paper_model
    }

    /// Whether the agent's states carry T's parameters (`MergeState<Theta>`).
    pub fn carries_theta(&self) -> bool {
        matches!(self.instance, Instance::Theta(_))
    }

    /// A copy of the estimator (`learned`, after the first observation).
    pub fn estimator(&self) -> Option<AgentEstimator> {
        match &self.instance {
            Instance::Nominal(p) => p.estimator.clone().map(AgentEstimator::Nominal),
            Instance::Theta(p) => p.estimator.clone().map(AgentEstimator::Theta),
        }
    }

    /// Degenerate-weight recoveries of the estimator so far (0 without one).
    pub fn filter_recoveries(&self) -> u64 {
        with_parts!(&self.instance, p => p.estimator.as_ref().map_or(0, |e| e.recoveries()))
    }

    /// Tells the agent the acceleration lane the ego is on at the observation the next
    /// [`Agent::act`] receives, while its lane runs on beside the main lane past the merge
    /// point and it has not changed into the main lane yet
    /// ([`traffic::sensor::Observation::ego_accel_lane`]; the observation itself says
    /// only whether the ego is beside T, [`MergeObs::ego_beside`]). The planner's model
    /// then knows where the lane ends and when the ego takes a gap
    /// ([`traffic::scene::LaneModel`]); the model keeps it after the lane change (its
    /// states in T's lane never read it). Worlds without an acceleration lane never need
    /// it.
    pub fn observe_ego_lane(&mut self, lane: Option<AccelerationLane>) {
        let Some(lane) = lane else {
            return;
        };
        let model = LaneModel {
            lane,
            b_safe: self.lane_change_b_safe,
            b_hard: self.b_hard,
            ego_idm: self.ego_idm,
        };
        with_parts!(&mut self.instance, p => p.plan_model.scene_model.accel_lane = Some(model));
    }

    /// Updates on `obs` (the observation at the start of the coming planner step) and
    /// decides the command for that step.
    pub fn act<R: Rng + ?Sized>(&mut self, obs: &MergeObs, rng: &mut R) -> Decision {
        let scene = obs.scene();
        if self.strategy == StrategyName::Sidm {
            return self.act_sidm(&scene, rng);
        }
        let (estimate, driver) = self.observe(obs, self.last_jerk, rng);
        let root = MergeState::<Nominal> {
            scene,
            beside: obs.ego_beside,
            ..Default::default()
        };
        if self.paper_model.done(&root) {
            // The planner's episode is over: the ego follows its leader.
            return self.act_after_episode(&scene, estimate, driver);
        }
        let (jerk, info) = self.plan(obs, rng);
        self.last_jerk = Some(jerk);
        Decision {
            command: EgoCommand::Jerk(jerk),
            jerk,
            plan_ms: info.elapsed.as_secs_f64() * 1e3,
            iterations: info.iterations,
            estimate,
            driver,
            planned: true,
        }
    }

    /// Updates the estimator on `obs` and returns its estimates of c and of the driver:
    /// what [`Agent::act`] does first, with the jerk it commanded. `last_jerk` is the jerk
    /// the ego held since the previous observation (`None` at the first, which starts the
    /// estimator from the prior; 0 once the planner's episode is over, as the agent itself
    /// passes). Nothing for the strategies without an estimator.
    ///
    /// ```
    /// use merge_planner::config::AgentConfig;
    /// use merge_planner::model::MergeObs;
    /// use merge_planner::strategy::Agent;
    /// use merge_planner::strategy_name::StrategyName;
    /// use rand::SeedableRng;
    /// let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
    /// let mut agent = Agent::new(&AgentConfig::default(), StrategyName::Learned, 0.5).unwrap();
    /// let obs = MergeObs {
    ///     ego_s: -100.0, ego_v: 20.0, ego_a: 0.0, trailing_s: -110.0, trailing_v: 20.0,
    ///     lead_s: -60.0, lead_v: 20.0, ego_beside: false,
    /// };
    /// let (first, _) = agent.observe(&obs, None, &mut rng);
    /// assert!((first.unwrap().mean - 0.5).abs() < 0.1); // the uniform prior
    /// ```
    pub fn observe<R: Rng + ?Sized>(
        &mut self,
        obs: &MergeObs,
        last_jerk: Option<f64>,
        rng: &mut R,
    ) -> (Option<Estimate>, Option<DriverPoint>) {
        if !self.strategy.is_learned() {
            return (None, None);
        }
        let scene = obs.scene();
        // Only the joint model reads the silence (the paper's filter weighs every step).
        if let Instance::Theta(p) = &mut self.instance {
            let fm = &mut p.filter_model;
            let near = |sc: &Scene| fm.scene_model.distance_et(sc) < self.silence_distance;
            let silent = self.ego_beside_last != obs.ego_beside
                || near(&scene)
                || self.last_scene.as_ref().is_some_and(near);
            fm.observation_silent = silent;
        }
        self.last_scene = Some(scene);
        self.ego_beside_last = obs.ego_beside;
        let cfg = &self.filter_cfg;
        const VALID: &str = "the filter section was validated with the configuration";
        match &mut self.instance {
            Instance::Nominal(p) => p.observe(last_jerk, obs, rng, |m, rng| {
                Estimator::new(cfg, m, obs, rng).expect(VALID)
            }),
            // The prior is cloned only when the estimator is made (the first step).
            Instance::Theta(p) => p.observe(last_jerk, obs, rng, |m, rng| {
                Estimator::with_driver(cfg, self.driver_prior.clone(), m, obs, rng).expect(VALID)
            }),
        }
    }

    /// The command once the planner's episode is over (the ego in T's lane
    /// `planner.end_past_merge` past the merge point): the ego's IDM (`scenario.ego.idm`,
    /// no noise) behind the nearest of T and L ahead of it, as a driver's adaptive cruise
    /// control would take over after the merge.
    fn act_after_episode(
        &mut self,
        scene: &Scene,
        estimate: Option<Estimate>,
        driver: Option<DriverPoint>,
    ) -> Decision {
        let leader = self.paper_model.scene_model.ego_leader(scene);
        // The filter predicts T from the state at the step's start, whatever the ego does.
        self.last_jerk = Some(0.0);
        Decision {
            command: EgoCommand::Accel(self.ego_idm.accel(scene.ego.v, leader)),
            jerk: f64::NAN,
            plan_ms: 0.0,
            iterations: 0,
            estimate,
            driver,
            planned: false,
        }
    }

    /// Tells the oracles T's cooperation as it is now (a driver who changed its mind): they
    /// plan with the c of the moment, not the future's. Every other strategy ignores it (a
    /// fixed strategy keeps its c, `learned` its estimate).
    ///
    /// ```
    /// use merge_planner::config::AgentConfig;
    /// use merge_planner::strategy::Agent;
    /// use merge_planner::strategy_name::StrategyName;
    /// let cfg = AgentConfig::default();
    /// let mut oracle = Agent::with_truth(&cfg, StrategyName::Oracle, 1.0, None).unwrap();
    /// oracle.know_cooperation(0.0);
    /// assert_eq!(oracle.known_cooperation(), Some(0.0));
    /// let mut fixed = Agent::with_truth(&cfg, StrategyName::Fixed1, 1.0, None).unwrap();
    /// fixed.know_cooperation(0.0);
    /// assert_eq!(fixed.known_cooperation(), None);
    /// ```
    pub fn know_cooperation(&mut self, c: f64) {
        if self.is_oracle() {
            self.c_fixed = c.clamp(0.0, 1.0);
        }
    }

    /// The c an oracle plans with now; `None` for the other strategies.
    pub fn known_cooperation(&self) -> Option<f64> {
        self.is_oracle().then_some(self.c_fixed)
    }

    fn is_oracle(&self) -> bool {
        matches!(
            self.strategy,
            StrategyName::Oracle | StrategyName::OracleFull
        )
    }

    /// The planning step of [`Agent::act`] without the estimator update: the root belief
    /// of `obs` with the current estimator (or the agent's fixed c), the root prior when
    /// there is an estimator, the search. Panics for `sidm`, which does not plan.
    pub fn plan<R: Rng + ?Sized>(
        &mut self,
        obs: &MergeObs,
        rng: &mut R,
    ) -> (f64, pomdp::PlanInfo<f64>) {
        let noise = (self.root_position_std, self.root_speed_std);
        let (c, samples) = (self.c_fixed, self.root_prior_samples);
        with_parts!(&mut self.instance, p => p.plan(obs, c, noise, samples, rng))
    }

    /// Model steps the planner's leaf rollouts (root prior included) have taken so far;
    /// 0 for `sidm`. A rollout looked up instead of computed counts the steps its value
    /// stands for (see [`PlannerLeaf`]). The root prior's own first steps (one per draw and
    /// action) are not rollouts and not counted.
    pub fn leaf_model_steps(&self) -> u64 {
        with_parts!(&self.instance, p => p.leaf().map_or(0, |l| l.model_steps()))
    }

    /// Of [`Agent::leaf_model_steps`], the steps for which the rollouts simulated T and L
    /// (see [`MergeLeaf::rollout`]).
    pub fn leaf_trailing_steps(&self) -> u64 {
        with_parts!(&self.instance, p => p.leaf().map_or(0, |l| l.trailing_steps()))
    }

    /// The planner's leaf rollouts so far (root prior included) and of them those that were
    /// looked up, not computed (see [`PlannerLeaf`]); zeros for `sidm`.
    pub fn leaf_rollouts(&self) -> (u64, u64) {
        with_parts!(&self.instance, p => p.leaf().map_or((0, 0), |l| l.rollouts()))
    }

    /// Replaces the estimator (`learned`: a recorded belief to plan from; `None`: the next
    /// [`Agent::act`] starts a new one from the prior). Panics if the estimator is of the
    /// other instantiation than the agent's (recorded under another `[driver] learn`).
    pub fn set_estimator(&mut self, estimator: Option<AgentEstimator>) {
        match (&mut self.instance, estimator) {
            (Instance::Nominal(p), None) => p.estimator = None,
            (Instance::Theta(p), None) => p.estimator = None,
            (Instance::Nominal(p), Some(AgentEstimator::Nominal(e))) => p.estimator = Some(e),
            (Instance::Theta(p), Some(AgentEstimator::Theta(e))) => p.estimator = Some(e),
            _ => panic!("an estimator of another driver slot than the agent's"),
        }
    }

    fn act_sidm<R: Rng + ?Sized>(&mut self, scene: &Scene, rng: &mut R) -> Decision {
        let sm = &self.paper_model.scene_model;
        let leader = sm.ego_leader(scene);
        let a_idm = self.ego_idm.accel(scene.ego.v, leader);
        let active = leader.is_none_or(|l| l.gap >= self.ego_idm.s0);
        let a =
            self.noise_state
                .noisy_accel(&self.ego_noise, a_idm, self.paper_model.dt, active, rng);
        Decision {
            command: EgoCommand::Accel(a),
            jerk: f64::NAN,
            plan_ms: 0.0,
            iterations: 0,
            estimate: None,
            driver: None,
            planned: false,
        }
    }
}
