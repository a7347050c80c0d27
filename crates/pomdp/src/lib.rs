//! A generic, allocation-free-in-the-hot-loop toolkit for partially observable Markov decision
//! processes: small separate interfaces for the problem ([`Pomdp`], [`ObservationModel`]), the
//! belief ([`Belief`], [`Updater`]), the planner ([`Planner`], [`Policy`]) and the simulation
//! loop ([`simulate()`]), with particle filters, the online solvers POMCP and POMCPOW, and
//! the classic test problems Tiger, RockSample and SimpleLightDark to check them on. It knows
//! nothing of driving; `mergeplan` builds its merge planner on it.
//!
//! # Random numbers
//!
//! Every interface takes its generator as `R: Rng + ?Sized` of **rand 0.10**, and the
//! crate re-exports that rand as [`pomdp::rand`](rand). A model or a generator from another
//! rand version (0.9, say) does not satisfy these bounds, and the compiler's message does not
//! mention versions: implementing [`Pomdp`] with rand 0.9's `Rng` in scope gives
//! "the trait bound `R: Rng` is not satisfied" (and "the requirement `R: Rng` appears on the
//! `impl`'s method `initial_state` but not on the corresponding trait's method"); passing a
//! rand 0.9 generator gives "the trait bound `StdRng: rand_core::Rng` is not satisfied".
//! Importing through the re-export (`use pomdp::rand::{Rng, RngExt, SeedableRng};`) names
//! the right traits whatever rand the rest of a program depends on, and needs no rand
//! dependency of one's own.
//!
//! In rand 0.10, `Rng` is the generator trait itself (what rand 0.9 called `RngCore`); the
//! sampling methods (`random_bool`, `random_range`, `random`) are on the extension trait
//! `RngExt`, which must be imported to call them. Seedable generators need `SeedableRng` in
//! scope for `seed_from_u64`. `rand::rngs::Xoshiro256PlusPlus` is seedable and one of rand's
//! portable generators (documented as reproducible across platforms and releases), and
//! gives the same stream as `rand_xoshiro::Xoshiro256PlusPlus`, which this crate's tests use;
//! `StdRng` is seedable too, but rand may change its algorithm in any release.
//!
//! # Defining a POMDP
//!
//! A model implements [`Pomdp`] (a generative model: initial state, `step` to `(s', o, r)`,
//! actions) and, for the particle filter and POMCPOW, [`ObservationModel`] (the likelihood
//! `Z(o | s, a, s')`). This example defines a machine-maintenance problem from scratch,
//! keeps a particle belief with [`BootstrapFilter`], plans with [`Pomcpow`] and [`Pomcp`]
//! and checks both against a hand calculation. The same program is
//! `examples/own_pomdp.rs` (`cargo run -p pomdp --example own_pomdp`).
//!
//! The machine is `Ok` or `Worn` (hidden). `Produce` earns +10 on an `Ok` machine, which then
//! wears out with probability 0.2, and costs -40 on a `Worn` one (scrap), which stays worn.
//! `Repair` costs -5 and leaves the machine `Ok`. After every step a sensor reads the
//! machine as the step left it: an alarm with probability 0.7 if worn, 0.1 if fine. The
//! machine starts worn with probability 0.5; discount 0.9. By hand:
//!
//! - **Repair whenever P(worn) = p > 0.3.** Producing earns 10 - 50 p in expectation now,
//!   repairing -5. After a repair the machine is known to be fine (belief "Ok"), and no
//!   belief is worth more: from "Worn" the best move is to repair (producing costs -40 and
//!   teaches nothing), so V(Worn) = -5 + 0.9 V(Ok) <= V(Ok) (repairing is open from "Ok"
//!   too), and V is convex in the belief, so V(b) <= p V(Worn) + (1 - p) V(Ok) <= V(Ok).
//!   Hence Q(b, Produce) <= 10 - 50 p + 0.9 V(Ok) < -5 + 0.9 V(Ok) = Q(b, Repair). At the
//!   start (p = 0.5) the margin is 10 now: -15 against -5.
//! - **Produce when the machine is known to be fine (p = 0).** If repairing were best there,
//!   V(Ok) = -5 + 0.9 V(Ok), so V(Ok) = -50; but producing and repairing in turn is worth
//!   (10 - 0.9 * 5) / (1 - 0.81) = 28.9 from "Ok".
//! - **The belief** follows Bayes' rule: after producing from p the machine is worn with
//!   prior q = p + 0.2 (1 - p), after an alarm with 0.7 q / (0.7 q + 0.1 (1 - q)) and
//!   without one with 0.3 q / (0.3 q + 0.9 (1 - q)) (from p = 0: 0.636 and 0.077). After a
//!   repair it is 0. `exact_update` computes
//!   this, and the particle filter must agree within 0.05 (2000 particles: a standard error
//!   of at most 0.011).
//!
//! Between p = 0 and 0.3 the answer needs the whole value function, so the example only
//! prints what the planners do there. (Value iteration on a belief grid: V(Ok) = 44.1,
//! repairing is best from p = 0.14 on, and the beliefs without an alarm, 0.077, 0.106, ...
//! towards 0.125, stay below that, producing being better there by 4.1 at first and by
//! less than 1 in the limit: close calls for a search of 4000 queries.)
//!
//! ```
//! // Only the rand that pomdp re-exports, so that the generator's traits are the ones the
//! // model's traits name, whatever rand version the caller's own dependencies pull in.
//! use pomdp::rand::rngs::Xoshiro256PlusPlus;
//! use pomdp::rand::{Rng, RngExt, SeedableRng};
//! use pomdp::solvers::{Pomcp, PomcpConfig, Pomcpow, PomcpowConfig, SearchConfig};
//! use pomdp::{
//!     BootstrapFilter, FilterConfig, ObservationModel, PlanInfo, Planner, Pomdp, Step, Updater,
//! };
//!
//! /// The hidden state.
//! #[derive(Clone, Copy, Debug, PartialEq)]
//! enum Machine {
//!     Ok,
//!     Worn,
//! }
//!
//! /// The two actions.
//! #[derive(Clone, Copy, Debug, PartialEq)]
//! enum Act {
//!     Produce,
//!     Repair,
//! }
//!
//! /// P(Ok -> Worn) in one production run.
//! const P_WEAR: f64 = 0.2;
//!
//! /// P(alarm | the machine, as the step leaves it).
//! fn p_alarm(m: Machine) -> f64 {
//!     match m {
//!         Machine::Ok => 0.1,
//!         Machine::Worn => 0.7,
//!     }
//! }
//!
//! struct Maintenance;
//!
//! impl Pomdp for Maintenance {
//!     type State = Machine;
//!     type Action = Act;
//!     /// The sensor's alarm.
//!     type Obs = bool;
//!
//!     fn discount(&self) -> f64 {
//!         0.9
//!     }
//!
//!     fn initial_state<R: Rng + ?Sized>(&self, rng: &mut R) -> Machine {
//!         // `random_bool` is on `RngExt`: in rand 0.10 `Rng` is the generator itself.
//!         if rng.random_bool(0.5) {
//!             Machine::Worn
//!         } else {
//!             Machine::Ok
//!         }
//!     }
//!
//!     fn step<R: Rng + ?Sized>(&self, s: &Machine, a: &Act, rng: &mut R) -> Step<Machine, bool> {
//!         let (state, reward) = match (a, s) {
//!             (Act::Repair, _) => (Machine::Ok, -5.0),
//!             (Act::Produce, Machine::Worn) => (Machine::Worn, -40.0),
//!             (Act::Produce, Machine::Ok) if rng.random_bool(P_WEAR) => (Machine::Worn, 10.0),
//!             (Act::Produce, Machine::Ok) => (Machine::Ok, 10.0),
//!         };
//!         let obs = rng.random_bool(p_alarm(state));
//!         Step { state, obs, reward }
//!     }
//!
//!     fn actions(&self) -> &[Act] {
//!         &[Act::Produce, Act::Repair]
//!     }
//! }
//!
//! // The filter weighs particles by this, and POMCPOW its state buckets.
//! impl ObservationModel for Maintenance {
//!     fn obs_likelihood(&self, _s: &Machine, _a: &Act, sp: &Machine, alarm: &bool) -> f64 {
//!         if *alarm {
//!             p_alarm(*sp)
//!         } else {
//!             1.0 - p_alarm(*sp)
//!         }
//!     }
//! }
//!
//! /// The exact Bayes filter of this two-state problem, to check the particle filter against:
//! /// P(worn) after taking `a` and then hearing `alarm`.
//! fn exact_update(p_worn: f64, a: Act, alarm: bool) -> f64 {
//!     let prior = match a {
//!         Act::Repair => 0.0,
//!         Act::Produce => p_worn + (1.0 - p_worn) * P_WEAR,
//!     };
//!     let like = |m| Maintenance.obs_likelihood(&m, &a, &m, &alarm);
//!     let worn = prior * like(Machine::Worn);
//!     worn / (worn + (1.0 - prior) * like(Machine::Ok))
//! }
//!
//! /// The root's value estimates, for printing.
//! fn root_q(info: &PlanInfo<Act>) -> String {
//!     let q: Vec<String> = info
//!         .root
//!         .iter()
//!         .map(|a| format!("Q({:?}) = {:.1}", a.action, a.q))
//!         .collect();
//!     q.join(", ")
//! }
//!
//! fn main() -> Result<(), Box<dyn std::error::Error>> {
//!     let model = Maintenance;
//!     // The UCB constant should be of the size of the spread of returns: a random rollout that
//!     // scraps a few times costs -100 or more. With 50, an action whose first rollout went that
//!     // badly was never tried again in some runs.
//!     let search = SearchConfig {
//!         exploration: 100.0,
//!         max_depth: Some(10),
//!         max_queries: Some(4000),
//!         ..SearchConfig::default()
//!     };
//!     let mut pomcpow = Pomcpow::new(
//!         &model,
//!         PomcpowConfig {
//!             search: search.clone(),
//!             ..PomcpowConfig::default()
//!         },
//!     )?;
//!     // The alarm is a bool, so POMCP (one tree node per distinct observation) applies too.
//!     let mut pomcp = Pomcp::new(
//!         &model,
//!         PomcpConfig {
//!             search,
//!             ..PomcpConfig::default()
//!         },
//!     )?;
//!     let mut filter = BootstrapFilter::new(FilterConfig {
//!         n_particles: 2000,
//!         ..FilterConfig::default()
//!     })?;
//!
//!     // Separate generators for the world and for the agent (filter and planners), so that
//!     // changing a planner setting does not change what the world does.
//!     let mut world = Xoshiro256PlusPlus::seed_from_u64(1);
//!     let mut agent = Xoshiro256PlusPlus::seed_from_u64(2);
//!     let mut state = model.initial_state(&mut world);
//!     let mut belief = filter.initial_belief(&model, &mut agent);
//!     let mut p_worn = 0.5;
//!     let mut total = 0.0;
//!
//!     for t in 0..8 {
//!         let (action, info) = pomcpow.plan(&model, &belief, &mut agent);
//!         let (pomcp_action, pomcp_info) = pomcp.plan(&model, &belief, &mut agent);
//!         println!("t={t} machine {state:?}, P(worn) = {p_worn:.3}:");
//!         println!("  POMCPOW {action:?} ({})", root_q(&info));
//!         println!("  POMCP {pomcp_action:?} ({})", root_q(&pomcp_info));
//!         // The two facts worked out by hand above.
//!         if p_worn > 0.3 {
//!             assert_eq!((action, pomcp_action), (Act::Repair, Act::Repair));
//!         }
//!         if p_worn == 0.0 {
//!             assert_eq!((action, pomcp_action), (Act::Produce, Act::Produce));
//!         }
//!
//!         let step = model.step(&state, &action, &mut world);
//!         total += model.discount().powi(t) * step.reward;
//!         filter.update(&model, &mut belief, &action, &step.obs, &mut agent);
//!         state = step.state;
//!         p_worn = exact_update(p_worn, action, step.obs);
//!         // 2000 particles: a standard error of at most 0.011 in P(worn).
//!         let estimate = belief.mean(|m| f64::from(*m == Machine::Worn));
//!         assert!((estimate - p_worn).abs() < 0.05, "{estimate} vs {p_worn}");
//!     }
//!     println!("discounted return {total:.1}");
//!     Ok(())
//! }
//! ```
//!
//! # Layering
//!
//! Each module imports only the modules after its colon (checked by `cargo test -p tidy`):
//!
//! ```text
//! model:                     # the interfaces: problem, belief, updater, planner, policy
//! particle: model            # particle beliefs and filters
//! simulate: model            # the simulation loop
//! problems: model particle   # Tiger, RockSample, SimpleLightDark
//! solvers: model particle    # search configuration, trees, POMCP, POMCPOW
//! ```

#![warn(missing_docs)]

pub mod model;
pub mod particle;
pub mod problems;
pub mod simulate;
pub mod solvers;

/// The `rand` (0.10) whose traits this crate's interfaces name: see "Random numbers" in the
/// crate documentation.
pub use rand;

pub use model::{Belief, ObservationModel, Planner, Policy, Pomdp, RandomPolicy, Step, Updater};
pub use simulate::{History, HistoryStep, simulate};

// Particle filters and classic problems.
pub use particle::{
    BootstrapFilter, FilterConfig, FilterError, FilterStats, NoPostProcess, ParticleBelief,
    ParticleSet, PostProcess, Recovery,
};
// Online solvers.
pub use solvers::{
    ActionPrior, ActionStat, FinalAction, LeafEstimator, NoPrior, PlanInfo, PolicyRollout, Pomcp,
    PomcpConfig, Pomcpow, PomcpowConfig, RandomRollout, SearchConfig, SolverConfigError,
    StopReason, ValueFunction, Widening,
};
