//! `pomdp-bench`: plays episodes of a classic problem with an online solver and reports the
//! mean discounted return and the planning speed as one JSON line.
//!
//! Each episode re-plans at every step. Without tree reuse (`pomdp::simulate`) every step
//! plans a fresh tree with the bootstrap particle filter as belief updater. With
//! `--reuse-tree true` (POMCP only; the default on Tiger and under `--rules pomdp-py`, as in
//! Silver & Veness's POMCP and in pomdp-py)
//! the tree is kept after each real step (`Pomcp::advance`) and the belief is the set of
//! particles that passed through the new root, topped up to `--particles` with copies of
//! survivors (`ParticleSet::reinvigorate`); when the real history was never simulated
//! (particle deprivation) the tree starts afresh and the belief is updated by rejection
//! (each particle stepped once, kept if its observation matches; unchanged if none does).
//! `--extra-tree-step` (default true under `--rules pomdp-py`) applies pomdp-py's depth
//! convention (`PomcpConfig::extra_tree_step`). Episode i uses its own world and agent
//! seeds derived from `--seed` and i, so results do not depend on `--threads` (episodes run
//! in parallel with rayon). `sims_per_second` is the sum of tree queries over the sum of
//! planning wall time, both measured inside each planning call: with `--threads 1` (the
//! default) it is single-threaded planning speed; with more threads it is the per-thread
//! rate. `model_steps_per_second` counts generative-model calls made during planning.
//!
//! Defaults per problem are in `Settings::resolve`; `crates/pomdp/README.md` ("Benchmarks")
//! explains them.

use anyhow::{Result, bail};
use clap::{Parser, ValueEnum};
use pomdp::particle::{
    BootstrapFilter, FilterConfig, NoPostProcess, ParticleSet, PostProcess, Recovery,
};
use pomdp::problems::rocksample::{
    KnowledgeSync, PreferredActions, RockAction, RockSample, RockSampleRules, RockState,
};
use pomdp::problems::{SimpleLightDark, Tiger, TigerAction};
use pomdp::solvers::{
    ActionPrior, FinalAction, LeafEstimator, PlanInfo, PolicyRollout, Pomcp, PomcpConfig, Pomcpow,
    PomcpowConfig, RandomRollout, SearchConfig, ValueFunction, Widening,
};
use pomdp::{ObservationModel, ParticleBelief, Planner, Policy, Pomdp, Step, simulate};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;
use std::cell::Cell;
use std::time::{Duration, Instant};

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum ProblemName {
    Tiger,
    #[value(name = "rocksample-7-8")]
    RockSample78,
    #[value(name = "rocksample-11-11")]
    RockSample1111,
    Lightdark,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum SolverName {
    Pomcp,
    Pomcpow,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Rules {
    /// The textbook problems (continuing Tiger, RockSample with -100 for illegal moves).
    Standard,
    /// pomdp-py 1.3.5.1's versions and planner settings (see bench/pomdp-py/README.md).
    #[value(name = "pomdp-py")]
    PomdpPy,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Leaf {
    /// Uniformly random rollout to the depth cap.
    Random,
    /// Leaf value 0.
    Zero,
    /// Rollout of the problem's heuristic policy (RockSample: Silver & Veness's preferred
    /// actions).
    Policy,
    /// Fully observable optimal value (SimpleLightDark's `mdp_value`, the paper's FOValue).
    Mdp,
}

/// Plays episodes of a classic POMDP with an online solver and prints the mean discounted
/// return and planning speed.
#[derive(Parser, Debug, Clone)]
#[command(version, about)]
struct Args {
    /// Problem.
    #[arg(long, value_enum)]
    problem: ProblemName,
    /// Solver.
    #[arg(long, value_enum, default_value = "pomcp")]
    solver: SolverName,
    /// Tree queries (simulations) per planning step.
    #[arg(long, default_value_t = 1000)]
    sims: u64,
    /// Number of episodes.
    #[arg(long, default_value_t = 100)]
    episodes: usize,
    /// Master seed; episode i uses seeds derived from (seed, i).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Depth cap of a simulation (tree plus leaf estimate). Default: per problem.
    #[arg(long)]
    max_depth: Option<usize>,
    /// UCB exploration constant. Default: per problem.
    #[arg(long)]
    exploration: Option<f64>,
    /// Leaf estimator. Default: per problem.
    #[arg(long, value_enum)]
    leaf: Option<Leaf>,
    /// RockSample (standard rules): also start Silver & Veness's preferred actions at 10
    /// visits of value 1 in the tree (default false; actions their code does not offer always
    /// start at 1 visit of value -100).
    #[arg(long)]
    prior: Option<bool>,
    /// Particles in the belief filter. Default: per problem.
    #[arg(long)]
    particles: Option<usize>,
    /// Resample when ESS < this fraction of the particle count. Default: per problem.
    #[arg(long)]
    resample: Option<f64>,
    /// Steps per episode at most. Default: per problem.
    #[arg(long)]
    max_steps: Option<usize>,
    /// Problem and planner rules.
    #[arg(long, value_enum, default_value = "standard")]
    rules: Rules,
    /// POMCP: keep the search tree after each real step and take the belief from the
    /// particles in it, reinvigorated to --particles (Silver & Veness's and pomdp-py's
    /// POMCP). Default: true with POMCP on Tiger and under --rules pomdp-py, false otherwise.
    #[arg(long)]
    reuse_tree: Option<bool>,
    /// POMCP: pomdp-py's depth convention, in-tree paths may take one step beyond
    /// --max-depth (`PomcpConfig::extra_tree_step`). Default: true under --rules pomdp-py
    /// with POMCP, false otherwise.
    #[arg(long)]
    extra_tree_step: Option<bool>,
    /// Worker threads for episodes (each episode plans single-threaded).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// POMCPOW observation widening k_o. Default: per problem.
    #[arg(long)]
    k_obs: Option<f64>,
    /// POMCPOW observation widening alpha_o. Default: per problem.
    #[arg(long)]
    alpha_obs: Option<f64>,
    /// Print one JSON line (otherwise a readable summary).
    #[arg(long)]
    json: bool,
}

/// Resolved settings of a run.
#[derive(Clone, Debug)]
struct Settings {
    /// The search settings every planner of the run is built from (both solvers).
    search: SearchConfig,
    /// The depth cap, `search.max_depth` (always set here: the bench has no eps cap).
    max_depth: usize,
    leaf: Leaf,
    prior: bool,
    particles: usize,
    resample: f64,
    max_steps: usize,
    k_obs: f64,
    alpha_obs: f64,
    reuse_tree: bool,
    extra_tree_step: bool,
}

impl Settings {
    fn resolve(a: &Args) -> Result<Self> {
        use ProblemName::*;
        let pp = a.rules == Rules::PomdpPy;
        // (depth, c, leaf, prior, particles, resample, max_steps, k_o, alpha_o)
        let d = match a.problem {
            Tiger if pp => (
                3,
                110.0,
                Leaf::Random,
                false,
                1000,
                0.5,
                30,
                5.0,
                1.0 / 15.0,
            ),
            Tiger => (
                15,
                110.0,
                Leaf::Zero,
                false,
                1000,
                0.5,
                100,
                5.0,
                1.0 / 15.0,
            ),
            RockSample78 | RockSample1111 if pp => (
                30,
                20.0,
                Leaf::Random,
                false,
                1000,
                0.0,
                100,
                5.0,
                1.0 / 15.0,
            ),
            RockSample78 | RockSample1111 => (
                90,
                20.0,
                Leaf::Policy,
                false,
                // About 16 initial draws per rock configuration (2^8 and 2^11 of them).
                if a.problem == RockSample78 {
                    4096
                } else {
                    32_768
                },
                0.0,
                200,
                5.0,
                1.0 / 15.0,
            ),
            Lightdark => (
                20,
                90.0,
                Leaf::Mdp,
                false,
                10_000,
                0.5,
                100,
                5.0,
                1.0 / 15.0,
            ),
        };
        let max_depth = a.max_depth.unwrap_or(d.0);
        let s = Settings {
            search: SearchConfig {
                exploration: a.exploration.unwrap_or(d.1),
                ucb_log_offset: if pp { 1.0 } else { 0.0 },
                eps: None,
                max_depth: Some(max_depth),
                max_queries: Some(a.sims),
                max_time: None,
                final_action: FinalAction::BestQ,
            },
            max_depth,
            leaf: a.leaf.unwrap_or(d.2),
            prior: a.prior.unwrap_or(d.3),
            particles: a.particles.unwrap_or(d.4),
            resample: a.resample.unwrap_or(d.5),
            max_steps: a.max_steps.unwrap_or(d.6),
            k_obs: a.k_obs.unwrap_or(d.7),
            alpha_obs: a.alpha_obs.unwrap_or(d.8),
            // Tiger (either rules) keeps the tree: a fresh 4096-query tree cannot separate
            // opening after two net listens from listening once more (advantage 0.70 in a
            // root Q difference whose spread is about 3), and the kept subtree roughly doubles
            // the statistics there (crate README, "Why these choices").
            reuse_tree: a
                .reuse_tree
                .unwrap_or((pp || a.problem == Tiger) && a.solver == SolverName::Pomcp),
            extra_tree_step: a
                .extra_tree_step
                .unwrap_or(pp && a.solver == SolverName::Pomcp),
        };
        if s.reuse_tree && a.solver != SolverName::Pomcp {
            bail!("--reuse-tree true is available for --solver pomcp only");
        }
        if s.extra_tree_step && a.solver != SolverName::Pomcp {
            bail!("--extra-tree-step true is available for --solver pomcp only");
        }
        if s.leaf == Leaf::Mdp && a.problem != Lightdark {
            bail!("--leaf mdp is available for lightdark only");
        }
        if s.leaf == Leaf::Policy && !matches!(a.problem, RockSample78 | RockSample1111) {
            bail!("--leaf policy is available for rocksample only");
        }
        if a.threads == 0 {
            bail!("--threads = 0 is out of range (allowed: >= 1)");
        }
        if a.episodes == 0 {
            bail!("--episodes = 0 is out of range (allowed: >= 1)");
        }
        Ok(s)
    }
}

/// A model wrapper that counts generative steps, so that planning work can also be reported
/// in model steps per second (pomdp-py's rollouts run to the depth cap regardless of terminal
/// states, ours stop there, so sims/s alone would flatter us on RockSample).
#[derive(Clone)]
struct Counted<M> {
    inner: M,
    steps: Cell<u64>,
}

impl<M: Pomdp> Pomdp for Counted<M> {
    type State = M::State;
    type Action = M::Action;
    type Obs = M::Obs;
    fn discount(&self) -> f64 {
        self.inner.discount()
    }
    fn initial_state<R: Rng + ?Sized>(&self, rng: &mut R) -> M::State {
        self.inner.initial_state(rng)
    }
    #[inline]
    fn step<R: Rng + ?Sized>(
        &self,
        s: &M::State,
        a: &M::Action,
        rng: &mut R,
    ) -> Step<M::State, M::Obs> {
        self.steps.set(self.steps.get() + 1);
        self.inner.step(s, a, rng)
    }
    #[inline]
    fn is_terminal(&self, s: &M::State) -> bool {
        self.inner.is_terminal(s)
    }
    fn actions(&self) -> &[M::Action] {
        self.inner.actions()
    }
    #[inline]
    fn sample_action<R: Rng + ?Sized>(&self, rng: &mut R) -> M::Action {
        self.inner.sample_action(rng)
    }
}

impl<M: ObservationModel> ObservationModel for Counted<M> {
    #[inline]
    fn obs_likelihood(&self, s: &M::State, a: &M::Action, sp: &M::State, o: &M::Obs) -> f64 {
        self.inner.obs_likelihood(s, a, sp, o)
    }
}

/// A policy or filter hook of the bare model, used on the counted model.
struct Lift<T>(T);

impl<M: Pomdp, P: Policy<M>> Policy<Counted<M>> for Lift<P> {
    #[inline]
    fn action<R: Rng + ?Sized>(&self, m: &Counted<M>, s: &M::State, rng: &mut R) -> M::Action {
        self.0.action(&m.inner, s, rng)
    }
}

impl<M: Pomdp, H: PostProcess<M>> PostProcess<Counted<M>> for Lift<H> {
    fn post_process<R: Rng + ?Sized>(
        &mut self,
        m: &Counted<M>,
        b: &mut ParticleBelief<M::State>,
        a: &M::Action,
        o: &M::Obs,
        rng: &mut R,
    ) {
        self.0.post_process(&m.inner, b, a, o, rng)
    }
}

/// Planner wrapper recording the planning work (queries, time, model steps).
struct Metered<P> {
    inner: P,
    queries: u64,
    time: Duration,
    model_steps: u64,
}

impl<M, B, P> Planner<Counted<M>, B> for Metered<P>
where
    M: Pomdp,
    P: Planner<Counted<M>, B, Info = PlanInfo<M::Action>>,
{
    type Info = ();
    fn plan<R: Rng + ?Sized>(
        &mut self,
        model: &Counted<M>,
        belief: &B,
        rng: &mut R,
    ) -> (M::Action, ()) {
        let before = model.steps.get();
        let (a, info) = self.inner.plan(model, belief, rng);
        self.model_steps += model.steps.get() - before;
        self.queries += info.iterations;
        self.time += info.elapsed;
        (a, ())
    }
}

/// Outcome of one episode.
#[derive(Clone, Copy, Debug, Default)]
struct Episode {
    ret: f64,
    steps: usize,
    queries: u64,
    plan_time: f64,
    model_steps: u64,
    recoveries: u64,
    resamples: u64,
    /// Tree reuse: steps where the real history was not in the tree (or no particle
    /// reached it).
    deprived: u64,
}

/// SplitMix64 finaliser over (master seed, episode, stream): decorrelated per-episode seeds.
fn derive_seed(seed: u64, episode: u64, stream: u64) -> u64 {
    let mut z = seed
        .wrapping_add(episode.wrapping_mul(0x9E37_79B9_7F4A_7C15))
        .wrapping_add(stream.wrapping_mul(0xD1B5_4A32_D192_ED03));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Runs all episodes (in parallel over `--threads` workers); `make` builds the per-episode
/// filter hook and planner for the episode's counted model.
/// Where an episode's score stops. pomdp-py's benchmark plans Tiger as the continuing problem
/// but scores an episode only up to the first door opening.
trait Scoring: Pomdp {
    /// True when the score ends after taking `a` (under the pomdp-py rules).
    fn ends_score(&self, _a: &Self::Action) -> bool {
        false
    }
}

impl Scoring for Tiger {
    fn ends_score(&self, a: &TigerAction) -> bool {
        *a != TigerAction::Listen
    }
}
impl Scoring for RockSample {}
impl Scoring for SimpleLightDark {}

fn run_all<M, H, P, F>(model: &M, args: &Args, set: &Settings, make: F) -> Result<Vec<Episode>>
where
    M: ObservationModel + Scoring + Clone + Sync,
    H: PostProcess<M>,
    P: Planner<Counted<M>, ParticleBelief<M::State>, Info = PlanInfo<M::Action>>,
    F: Fn(&Counted<M>) -> Result<(H, P)> + Sync,
{
    let filter_cfg = FilterConfig {
        n_particles: set.particles,
        resample_threshold: set.resample,
        recovery: Recovery::Reinitialize,
    };
    filter_cfg.validate()?;
    let probe = Counted {
        inner: model.clone(),
        steps: Cell::new(0),
    };
    make(&probe)?; // surface configuration errors before the run
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()?;
    let out = pool.install(|| {
        (0..args.episodes as u64)
            .into_par_iter()
            .map(|i| {
                let counted = Counted {
                    inner: model.clone(),
                    steps: Cell::new(0),
                };
                let (hook, planner) = make(&counted).expect("validated above");
                let mut filter = BootstrapFilter::with_post_process(filter_cfg, Lift(hook))
                    .expect("validated above");
                let mut metered = Metered {
                    inner: planner,
                    queries: 0,
                    time: Duration::ZERO,
                    model_steps: 0,
                };
                let mut world = Xoshiro256PlusPlus::seed_from_u64(derive_seed(args.seed, i, 1));
                let mut agent = Xoshiro256PlusPlus::seed_from_u64(derive_seed(args.seed, i, 2));
                let h = simulate(
                    &counted,
                    &mut filter,
                    &mut metered,
                    set.max_steps,
                    &mut world,
                    &mut agent,
                );
                let ret = if args.rules == Rules::PomdpPy {
                    let gamma = model.discount();
                    let (mut ret, mut disc) = (0.0, 1.0);
                    for st in &h.steps {
                        ret += disc * st.reward;
                        disc *= gamma;
                        if model.ends_score(&st.action) {
                            break;
                        }
                    }
                    ret
                } else {
                    h.discounted_return
                };
                Episode {
                    ret,
                    steps: h.steps.len(),
                    queries: metered.queries,
                    plan_time: metered.time.as_secs_f64(),
                    model_steps: metered.model_steps,
                    recoveries: filter.stats().recoveries,
                    resamples: filter.stats().resamples,
                    deprived: 0,
                }
            })
            .collect()
    });
    Ok(out)
}

/// Runs all episodes with POMCP tree reuse (see the module doc); `make` builds the planner
/// for the episode's counted model.
fn run_reuse<M, E, P, F>(model: &M, args: &Args, set: &Settings, make: F) -> Result<Vec<Episode>>
where
    M: Pomdp + Scoring + Clone + Sync,
    M::Obs: PartialEq,
    M::Action: PartialEq,
    E: LeafEstimator<Counted<M>>,
    P: ActionPrior<Counted<M>>,
    F: Fn(&Counted<M>) -> Result<Pomcp<Counted<M>, E, P>> + Sync,
{
    if set.particles == 0 {
        bail!("--particles = 0 is out of range (allowed: >= 1)");
    }
    let probe = Counted {
        inner: model.clone(),
        steps: Cell::new(0),
    };
    make(&probe)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()?;
    let n = set.particles;
    let pp = args.rules == Rules::PomdpPy;
    let out = pool.install(|| {
        (0..args.episodes as u64)
            .into_par_iter()
            .map(|i| {
                let counted = Counted {
                    inner: model.clone(),
                    steps: Cell::new(0),
                };
                let mut planner = make(&counted).expect("validated above");
                let mut world = Xoshiro256PlusPlus::seed_from_u64(derive_seed(args.seed, i, 1));
                let mut agent = Xoshiro256PlusPlus::seed_from_u64(derive_seed(args.seed, i, 2));
                let mut state = model.initial_state(&mut world);
                let mut belief =
                    ParticleSet::new((0..n).map(|_| model.initial_state(&mut agent)).collect())
                        .expect("n >= 1");
                let mut survivors = Vec::with_capacity(n);
                let gamma = model.discount();
                let (mut disc, mut ep) = (1.0, Episode::default());
                for _ in 0..set.max_steps {
                    if model.is_terminal(&state) {
                        break;
                    }
                    let before = counted.steps.get();
                    let (a, info) = planner.plan(&counted, &belief, &mut agent);
                    ep.model_steps += counted.steps.get() - before;
                    ep.queries += info.iterations;
                    ep.plan_time += info.elapsed.as_secs_f64();
                    let step = model.step(&state, &a, &mut world);
                    ep.ret += disc * step.reward;
                    disc *= gamma;
                    ep.steps += 1;
                    if pp && model.ends_score(&a) {
                        break; // the score ends here; pomdp-py's loop stops too
                    }
                    state = step.state;
                    if model.is_terminal(&state) {
                        break; // no tree node below a terminal state; nothing left to plan
                    }
                    if planner.advance(&counted, &a, &step.obs)
                        && belief.reinvigorate(planner.root_particles(), n, &mut agent)
                    {
                        continue;
                    }
                    ep.deprived += 1;
                    planner.reset();
                    survivors.clear();
                    for s in belief.particles() {
                        let st = model.step(s, &a, &mut agent);
                        if st.obs == step.obs {
                            survivors.push(st.state);
                        }
                    }
                    belief.reinvigorate(&survivors, n, &mut agent);
                }
                ep
            })
            .collect()
    });
    Ok(out)
}

fn pomcp_config(set: &Settings) -> PomcpConfig {
    PomcpConfig {
        search: set.search.clone(),
        keep_particles: set.reuse_tree,
        extra_tree_step: set.extra_tree_step,
        ..PomcpConfig::default()
    }
}

fn pomcpow_config(set: &Settings) -> PomcpowConfig {
    PomcpowConfig {
        search: set.search.clone(),
        action_widening: None,
        obs_widening: Widening {
            k: set.k_obs,
            alpha: set.alpha_obs,
        },
        ..PomcpowConfig::default()
    }
}

/// Runs `model` with the chosen solver and a given leaf estimator `leaf` and hook `hook`.
fn with_solver<M, H, E>(
    model: &M,
    args: &Args,
    set: &Settings,
    hook: impl Fn() -> H + Sync,
    leaf: impl Fn() -> E + Sync,
) -> Result<Vec<Episode>>
where
    M: ObservationModel + Scoring + Clone + Sync,
    M::Obs: PartialEq,
    M::Action: PartialEq,
    H: PostProcess<M>,
    E: LeafEstimator<Counted<M>>,
{
    match args.solver {
        SolverName::Pomcp if set.reuse_tree => run_reuse(model, args, set, |m| {
            Ok(Pomcp::new(m, pomcp_config(set))?.with_estimator(leaf()))
        }),
        SolverName::Pomcp => run_all(model, args, set, |m| {
            let p = Pomcp::new(m, pomcp_config(set))?.with_estimator(leaf());
            Ok((hook(), p))
        }),
        SolverName::Pomcpow => run_all(model, args, set, |m| {
            let p = Pomcpow::new(m, pomcpow_config(set))?.with_estimator(leaf());
            Ok((hook(), p))
        }),
    }
}

/// The zero leaf value.
type ZeroLeaf<M> = ValueFunction<fn(&Counted<M>, &<M as Pomdp>::State, usize) -> f64>;

fn zero_leaf<M: Pomdp>() -> ZeroLeaf<M> {
    ValueFunction(|_, _, _| 0.0)
}

fn dispatch(args: &Args, set: &Settings) -> Result<Vec<Episode>> {
    let pp = args.rules == Rules::PomdpPy;
    match args.problem {
        ProblemName::Tiger => {
            // pomdp-py plans the continuing problem and scores to the first opening (`Scoring`).
            let tiger = Tiger::new();
            let _ = pp;
            match set.leaf {
                Leaf::Random => with_solver(&tiger, args, set, || NoPostProcess, || RandomRollout),
                _ => with_solver(&tiger, args, set, || NoPostProcess, zero_leaf::<Tiger>),
            }
        }
        ProblemName::RockSample78 | ProblemName::RockSample1111 => {
            let mut rs = if args.problem == ProblemName::RockSample78 {
                RockSample::rs_7_8()
            } else {
                RockSample::rs_11_11()
            };
            if pp {
                rs = rs.with_rules(RockSampleRules::PomdpPy);
            }
            rocksample(&rs, args, set)
        }
        ProblemName::Lightdark => {
            let ld = SimpleLightDark::new();
            match set.leaf {
                Leaf::Random => with_solver(&ld, args, set, || NoPostProcess, || RandomRollout),
                Leaf::Zero => with_solver(
                    &ld,
                    args,
                    set,
                    || NoPostProcess,
                    zero_leaf::<SimpleLightDark>,
                ),
                _ => with_solver(
                    &ld,
                    args,
                    set,
                    || NoPostProcess,
                    || {
                        ValueFunction(|m: &Counted<SimpleLightDark>, s: &i32, _| {
                            m.inner.mdp_value(*s)
                        })
                    },
                ),
            }
        }
    }
}

/// Tree prior for RockSample. Actions Silver & Veness's code does not offer (off-grid moves,
/// sampling where there is no unsampled rock, checking a sampled rock) start as if tried
/// once at -100, so the search does not spend a visit of every new node on them (their code
/// leaves them out of the tree). With `--prior true` the preferred actions also start at
/// (n0, q0) = `PREFERRED_PRIOR`.
fn rock_prior(
    preferred: bool,
) -> impl Fn(&Counted<RockSample>, &RockState, &RockAction) -> (u32, f64) + Clone {
    move |m, s, a| {
        if !m.inner.is_legal(s, a) {
            (1, RockSample::ILLEGAL_REWARD)
        } else if preferred && PreferredActions.is_preferred(&m.inner, s, a) {
            PREFERRED_PRIOR
        } else {
            (0, 0.0)
        }
    }
}

/// Silver & Veness's "smart" tree knowledge: 10 visits of value 1.
const PREFERRED_PRIOR: (u32, f64) = (10, 1.0);

fn rocksample(rs: &RockSample, args: &Args, set: &Settings) -> Result<Vec<Episode>> {
    macro_rules! go {
        ($leaf:expr) => {
            match (args.solver, args.rules) {
                (SolverName::Pomcp, Rules::Standard) if set.reuse_tree => {
                    run_reuse(rs, args, set, |m| {
                        Ok(Pomcp::new(m, pomcp_config(set))?
                            .with_estimator($leaf)
                            .with_prior(rock_prior(set.prior)))
                    })
                }
                (SolverName::Pomcp, Rules::PomdpPy) if set.reuse_tree => {
                    run_reuse(rs, args, set, |m| {
                        Ok(Pomcp::new(m, pomcp_config(set))?.with_estimator($leaf))
                    })
                }
                (SolverName::Pomcp, Rules::Standard) => run_all(rs, args, set, |m| {
                    let p = Pomcp::new(m, pomcp_config(set))?
                        .with_estimator($leaf)
                        .with_prior(rock_prior(set.prior));
                    Ok((KnowledgeSync::default(), p))
                }),
                (SolverName::Pomcp, Rules::PomdpPy) => run_all(rs, args, set, |m| {
                    let p = Pomcp::new(m, pomcp_config(set))?.with_estimator($leaf);
                    Ok((KnowledgeSync::default(), p))
                }),
                (SolverName::Pomcpow, Rules::Standard) => run_all(rs, args, set, |m| {
                    let p = Pomcpow::new(m, pomcpow_config(set))?
                        .with_estimator($leaf)
                        .with_prior(rock_prior(set.prior));
                    Ok((KnowledgeSync::default(), p))
                }),
                (SolverName::Pomcpow, Rules::PomdpPy) => run_all(rs, args, set, |m| {
                    let p = Pomcpow::new(m, pomcpow_config(set))?.with_estimator($leaf);
                    Ok((KnowledgeSync::default(), p))
                }),
            }
        };
    }
    match set.leaf {
        Leaf::Random => go!(RandomRollout),
        Leaf::Zero => go!(zero_leaf::<RockSample>()),
        _ => go!(PolicyRollout(Lift(PreferredActions))),
    }
}

fn report(args: &Args, set: &Settings, eps: &[Episode], seconds: f64) {
    let n = eps.len() as f64;
    let mean = eps.iter().map(|e| e.ret).sum::<f64>() / n;
    let var = if eps.len() > 1 {
        eps.iter().map(|e| (e.ret - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        f64::NAN
    };
    let stderr = (var / n).sqrt();
    let queries: u64 = eps.iter().map(|e| e.queries).sum();
    let plan_time: f64 = eps.iter().map(|e| e.plan_time).sum();
    let model_steps: u64 = eps.iter().map(|e| e.model_steps).sum();
    let steps: usize = eps.iter().map(|e| e.steps).sum();
    let recoveries: u64 = eps.iter().map(|e| e.recoveries).sum();
    let resamples: u64 = eps.iter().map(|e| e.resamples).sum();
    let deprived: u64 = eps.iter().map(|e| e.deprived).sum();
    let problem = args
        .problem
        .to_possible_value()
        .expect("named")
        .get_name()
        .to_string();
    let solver = args
        .solver
        .to_possible_value()
        .expect("named")
        .get_name()
        .to_string();
    let rules = args
        .rules
        .to_possible_value()
        .expect("named")
        .get_name()
        .to_string();
    let leaf = set
        .leaf
        .to_possible_value()
        .expect("named")
        .get_name()
        .to_string();
    let v = serde_json::json!({
        "problem": problem,
        "solver": solver,
        "rules": rules,
        "sims_per_step": args.sims,
        "episodes": eps.len(),
        "seed": args.seed,
        "mean_discounted_return": mean,
        "stderr": stderr,
        "ci95": [mean - 1.96 * stderr, mean + 1.96 * stderr],
        "sims_per_second": queries as f64 / plan_time,
        "model_steps_per_second": model_steps as f64 / plan_time,
        "model_steps_per_sim": model_steps as f64 / queries as f64,
        "seconds": seconds,
        "planning_seconds": plan_time,
        "threads": args.threads,
        "max_depth": set.max_depth,
        "exploration": set.search.exploration,
        "ucb_log_offset": set.search.ucb_log_offset,
        "leaf": leaf,
        "preferred_prior": set.prior,
        "particles": set.particles,
        "resample_threshold": set.resample,
        "max_steps": set.max_steps,
        "k_obs": set.k_obs,
        "alpha_obs": set.alpha_obs,
        "mean_steps": steps as f64 / n,
        "filter_resamples": resamples,
        "filter_recoveries": recoveries,
        "reuse_tree": set.reuse_tree,
        "tree_deprivations": deprived,
        "extra_tree_step": set.extra_tree_step,
    });
    if args.json {
        println!("{v}");
    } else {
        println!(
            "{problem} {solver} rules={rules} sims/step={} episodes={} return={mean:.3} +- {stderr:.3} (se) \
             95% [{:.3}, {:.3}] sims/s={:.0} steps/s={:.0} depth={} c={} leaf={leaf} prior={} \
             particles={} reuse_tree={} wall={seconds:.1}s recoveries={recoveries} \
             deprived={deprived}",
            args.sims,
            eps.len(),
            mean - 1.96 * stderr,
            mean + 1.96 * stderr,
            queries as f64 / plan_time,
            model_steps as f64 / plan_time,
            set.max_depth,
            set.search.exploration,
            set.prior,
            set.particles,
            set.reuse_tree,
        );
    }
}

fn run() -> Result<()> {
    let args = Args::parse();
    let set = Settings::resolve(&args)?;
    let wall = Instant::now();
    let episodes = dispatch(&args, &set)?;
    let seconds = wall.elapsed().as_secs_f64();
    report(&args, &set, &episodes, seconds);
    Ok(())
}

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // The message names the field, its value and the allowed range; a backtrace
            // would only bury it.
            eprintln!("pomdp-bench: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}
