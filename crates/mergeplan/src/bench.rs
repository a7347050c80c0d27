//! The planning benchmark (`mergeplan bench`): the merge planner timed on a fixed set of
//! root beliefs recorded from real trials, so that a change to the model or the solver can
//! be measured on the states the experiment actually plans from.
//!
//! - Roots ([`record_roots`]): the first trial of the experiment plan with c = 0 and the
//!   first with c = 1 (their world seeds), run with `learned` and with `oracle`, and the
//!   planner's root taken at three moments ([`Moment`]): early (1 s in), near the merge
//!   (ego 20 m before it) and after it (ego 10 m past). A `learned` root carries the
//!   particle belief the agent planned with at that step, an `oracle` root its fixed c.
//! - Timing ([`run_bench`]): for each budget, every root gets its own [`Agent`] (the
//!   planner the experiment uses, buffers warmed by one untimed call), then `repetitions`
//!   rounds each plan once from every root (rounds interleave the roots, so a change in
//!   the machine's load hits all of them alike). A planning step is what [`Agent::plan`]
//!   does: the root prior (for `learned`) and the search. Repetition `r` draws from a
//!   stream seeded with `seed + r`: the same searches on every run.
//! - Model steps per query: the tree's steps from [`pomdp::PlanInfo::tree_steps`], the
//!   leaf rollouts' (root prior included) from the planner's count
//!   ([`Agent::leaf_model_steps`]) plus the root prior's first steps (one per draw and
//!   action), all of repetition 0; and the share of the rollout steps that simulated the
//!   trailing and lead cars ([`Agent::leaf_trailing_steps`]; the rest skipped them, see
//!   [`merge_planner::strategy::MergeLeaf::rollout`]).
//!
//! ```
//! use mergeplan::bench::{record_roots, run_bench, BenchOptions};
//! use mergeplan::config::Config;
//!
//! let mut cfg = Config::default();
//! cfg.planner.search.max_queries = Some(20); // recording only: the trials run fast
//! let roots = record_roots(&cfg).unwrap();
//! assert_eq!(roots.len(), 12);
//! let opts = BenchOptions { budgets: vec![30], repetitions: 2, seed: 1 };
//! let rows = run_bench(&cfg, &roots[..2], &opts).unwrap();
//! assert_eq!(rows[0].queries, 30);
//! assert!(rows[0].leaf_steps_per_query > 0.0);
//! ```

use crate::config::{Config, ConfigError};
use crate::experiment_config::plan_trials;
use crate::record::StrategyName;
use merge_planner::model::{MergeObs, MergePomdp};
use merge_planner::strategy::{Agent, AgentEstimator};
use pomdp::Pomdp;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::Serialize;
use std::time::Instant;
use traffic::config::TrafficConfig;
use traffic::rng::TrialStreams;
use traffic::world::World;

/// Why the benchmark could not run.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// The configuration is unusable.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A recording trial's world could not be built.
    #[error("benchmark trial: {0}")]
    World(#[from] traffic::error::TrafficConfigError),
    /// The experiment plan has no trial with this true c.
    #[error(
        "experiment.c_values has no {0}: the benchmark records a trial with c = 0 and one with c = 1"
    )]
    NoTrial(f64),
    /// A benchmark option is out of range.
    #[error(transparent)]
    Range(#[from] bounds::RangeError),
}

impl From<merge_planner::config::ConfigError> for BenchError {
    fn from(e: merge_planner::config::ConfigError) -> Self {
        BenchError::Config(e.into())
    }
}

/// When in a trial a root is taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Moment {
    /// The first planner step at or after 1 s.
    Early,
    /// The first step with the ego at most 20 m before the merge point.
    NearMerge,
    /// The first step with the ego at least 10 m past the merge point.
    AfterMerge,
}

impl Moment {
    /// All three, in trial order.
    pub const ALL: [Moment; 3] = [Moment::Early, Moment::NearMerge, Moment::AfterMerge];

    /// Whether a step at `time` with the ego observed at `ego_s` has reached the moment.
    pub fn reached(self, time: f64, ego_s: f64) -> bool {
        match self {
            Moment::Early => time >= 1.0 - 1e-9,
            Moment::NearMerge => ego_s >= -20.0,
            Moment::AfterMerge => ego_s >= 10.0,
        }
    }

    /// Short name.
    pub fn name(self) -> &'static str {
        match self {
            Moment::Early => "early",
            Moment::NearMerge => "near",
            Moment::AfterMerge => "after",
        }
    }
}

/// One recorded root: the observation a strategy planned from and, for `learned`, its
/// belief over c at that step.
#[derive(Clone, Debug)]
pub struct BenchRoot {
    /// The strategy whose planner it was (`learned` or `oracle`).
    pub strategy: StrategyName,
    /// The trial's true c.
    pub c_true: f64,
    /// The trial's world seed.
    pub seed: u64,
    /// When in the trial.
    pub moment: Moment,
    /// Trial time of the step, s.
    pub time: f64,
    /// The observation of that step.
    pub obs: MergeObs,
    /// The estimator after that observation (`learned`).
    pub estimator: Option<AgentEstimator>,
}

impl BenchRoot {
    /// A name such as `learned c=0 near`.
    pub fn label(&self) -> String {
        format!("{} c={} {}", self.strategy, self.c_true, self.moment.name())
    }
}

/// Records the twelve roots described in the [module docs](self) with the planner of `cfg`.
pub fn record_roots(cfg: &Config) -> Result<Vec<BenchRoot>, BenchError> {
    cfg.validate()?;
    let specs = plan_trials(&cfg.experiment);
    let mut roots = Vec::new();
    for c in [0.0, 1.0] {
        let seed = specs
            .iter()
            .find(|s| s.c_true == c)
            .ok_or(BenchError::NoTrial(c))?
            .seed;
        for strategy in [StrategyName::Learned, StrategyName::Oracle] {
            record_trial(cfg, strategy, c, seed, &mut roots)?;
        }
    }
    Ok(roots)
}

/// Runs one trial as [`crate::trial::run_trial`] does and keeps the roots of its moments.
fn record_trial(
    cfg: &Config,
    strategy: StrategyName,
    c_true: f64,
    seed: u64,
    out: &mut Vec<BenchRoot>,
) -> Result<(), BenchError> {
    let tc = TrafficConfig {
        scenario: cfg.scenario,
        world: cfg.world,
        reward: cfg.reward,
    };
    let mut world = World::new(&tc, c_true, seed)?;
    let mut rng = TrialStreams::new(seed).strategy;
    let mut agent = Agent::new(&cfg.agent(), strategy, c_true)?;
    let mut moments = Moment::ALL.iter().peekable();
    while !world.is_done() {
        let obs_w = *world.observation();
        let obs = MergeObs::from(&obs_w);
        let d = agent.act(&obs, &mut rng);
        if let Some(&&m) = moments.peek()
            && m.reached(obs_w.time, obs.ego_s)
        {
            out.push(BenchRoot {
                strategy,
                c_true,
                seed,
                moment: m,
                time: obs_w.time,
                obs,
                estimator: agent.estimator(),
            });
            moments.next();
        }
        world.step_planner(d.command);
    }
    Ok(())
}

/// What to measure.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchOptions {
    /// Tree queries per planning step, one measurement per budget.
    pub budgets: Vec<u64>,
    /// Timed planning steps per root and budget (the median is reported).
    pub repetitions: usize,
    /// Seed of repetition 0's stream (repetition r: `seed + r`).
    pub seed: u64,
}

impl Default for BenchOptions {
    fn default() -> Self {
        BenchOptions {
            budgets: vec![1000, 10_000],
            repetitions: 7,
            seed: 1,
        }
    }
}

/// The measurements of one root at one budget.
#[derive(Clone, Debug, Serialize)]
pub struct BenchRow {
    /// [`BenchRoot::label`].
    pub root: String,
    /// Trial time of the root, s.
    pub time: f64,
    /// The ego's observed path coordinate at the root, m.
    pub ego_s: f64,
    /// Tree queries per planning step.
    pub queries: u64,
    /// Wall time of each timed planning step, ms, sorted.
    pub plan_ms: Vec<f64>,
    /// Median of `plan_ms`.
    pub median_ms: f64,
    /// `queries` per second at the median time.
    pub queries_per_s: f64,
    /// Model steps in the tree per query.
    pub tree_steps_per_query: f64,
    /// Model steps of leaf rollouts and of the root prior per query.
    pub leaf_steps_per_query: f64,
    /// Share of the rollouts' steps that simulated T and L, in [0, 1].
    pub trailing_share: f64,
    /// The planned jerk of repetition 0, m/s^3 (the same on every run).
    pub action: f64,
}

fn agent_for(cfg: &Config, root: &BenchRoot) -> Result<Agent, BenchError> {
    let mut agent = Agent::new(&cfg.agent(), root.strategy, root.c_true)?;
    agent.set_estimator(root.estimator.clone());
    Ok(agent)
}

/// The configuration with a budget of `queries` tree queries per step (and no time budget).
pub fn with_budget(cfg: &Config, queries: u64) -> Config {
    let mut c = cfg.clone();
    c.planner.search.max_queries = Some(queries);
    c.planner.search.max_time = None;
    c
}

/// Times every root at every budget of `opts` (see the [module docs](self)).
pub fn run_bench(
    cfg: &Config,
    roots: &[BenchRoot],
    opts: &BenchOptions,
) -> Result<Vec<BenchRow>, BenchError> {
    bounds::check_int("--reps", opts.repetitions, 1, 1_000_000)?;
    let mut rows = Vec::new();
    for &queries in &opts.budgets {
        bounds::check_int("--queries", queries, 1, 100_000_000)?;
        let bcfg = with_budget(cfg, queries);
        let model = MergePomdp::for_planner(&bcfg.agent())?;
        let mut agents = roots
            .iter()
            .map(|r| agent_for(&bcfg, r))
            .collect::<Result<Vec<_>, _>>()?;
        let mut times = vec![Vec::with_capacity(opts.repetitions); roots.len()];
        let mut first = Vec::with_capacity(roots.len());
        let prior_samples = |root: &BenchRoot| {
            if root.estimator.is_some() {
                bcfg.planner.root_prior_samples
            } else {
                0
            }
        };
        for (agent, root) in agents.iter_mut().zip(roots) {
            // Warm-up: the planner's buffers grow to their working size.
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(opts.seed.wrapping_sub(1));
            agent.plan(&root.obs, &mut rng);
        }
        for rep in 0..opts.repetitions {
            for (i, (agent, root)) in agents.iter_mut().zip(roots).enumerate() {
                let mut rng = Xoshiro256PlusPlus::seed_from_u64(opts.seed.wrapping_add(rep as u64));
                let steps0 = agent.leaf_model_steps();
                let trailing0 = agent.leaf_trailing_steps();
                let t0 = Instant::now();
                let (action, info) = agent.plan(&root.obs, &mut rng);
                times[i].push(t0.elapsed().as_secs_f64() * 1e3);
                if rep == 0 {
                    // The prior's own transitions (one per draw and action) besides its rollouts.
                    let prior = prior_samples(root) * model.actions().len() as u64;
                    let rolled = agent.leaf_model_steps() - steps0;
                    let trailing = agent.leaf_trailing_steps() - trailing0;
                    let share = trailing as f64 / rolled.max(1) as f64;
                    first.push((action, info.tree_steps, rolled + prior, share));
                }
            }
        }
        for (i, root) in roots.iter().enumerate() {
            let (action, tree_steps, leaf_steps, trailing_share) = first[i];
            let mut t = std::mem::take(&mut times[i]);
            t.sort_by(f64::total_cmp);
            let median_ms = median(&t);
            rows.push(BenchRow {
                root: root.label(),
                time: root.time,
                ego_s: root.obs.ego_s,
                queries,
                plan_ms: t,
                median_ms,
                queries_per_s: queries as f64 / (median_ms * 1e-3),
                tree_steps_per_query: tree_steps as f64 / queries as f64,
                leaf_steps_per_query: leaf_steps as f64 / queries as f64,
                trailing_share,
                action,
            });
        }
    }
    Ok(rows)
}

/// Plans `plans` times from every root at `queries`, untimed: a fixed amount of work for
/// an instruction-counting profiler (`valgrind --tool=callgrind`). Returns the tree queries
/// run.
pub fn profile_run(
    cfg: &Config,
    roots: &[BenchRoot],
    queries: u64,
    plans: usize,
    seed: u64,
) -> Result<u64, BenchError> {
    let bcfg = with_budget(cfg, queries);
    let mut total = 0;
    for root in roots {
        let mut agent = agent_for(&bcfg, root)?;
        for p in 0..plans {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed.wrapping_add(p as u64));
            total += agent.plan(&root.obs, &mut rng).1.iterations;
        }
    }
    Ok(total)
}

/// Median of a sorted, non-empty slice.
fn median(sorted: &[f64]) -> f64 {
    let n = sorted.len();
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    }
}

/// The rows as a Markdown table, one line per root and budget, then per budget the total
/// over the roots (queries over the summed medians).
pub fn markdown(rows: &[BenchRow]) -> String {
    let mut s = String::from(
        "| root | t (s) | ego s (m) | queries | ms per step, median [min, max] | queries/s | model steps per query, tree + leaf | ns per model step | rollout steps simulating T |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    let ns_per_step = |ms: f64, q: u64, steps: f64| ms * 1e6 / (q as f64 * steps);
    for r in rows {
        let steps = r.tree_steps_per_query + r.leaf_steps_per_query;
        s += &format!(
            "| {} | {:.1} | {:.1} | {} | {:.2} [{:.2}, {:.2}] | {:.0} | {:.1} + {:.1} | {:.1} | {:.0} % |\n",
            r.root,
            r.time,
            r.ego_s,
            r.queries,
            r.median_ms,
            r.plan_ms[0],
            r.plan_ms[r.plan_ms.len() - 1],
            r.queries_per_s,
            r.tree_steps_per_query,
            r.leaf_steps_per_query,
            ns_per_step(r.median_ms, r.queries, steps),
            100.0 * r.trailing_share
        );
    }
    let mut budgets: Vec<u64> = rows.iter().map(|r| r.queries).collect();
    budgets.dedup();
    for q in budgets {
        let sel: Vec<&BenchRow> = rows.iter().filter(|r| r.queries == q).collect();
        let n = sel.len() as f64;
        let ms: f64 = sel.iter().map(|r| r.median_ms).sum();
        let steps: f64 = sel
            .iter()
            .map(|r| r.tree_steps_per_query + r.leaf_steps_per_query)
            .sum::<f64>()
            / n;
        let share = sel.iter().map(|r| r.trailing_share).sum::<f64>() / n;
        s += &format!(
            "| **all {} roots** | | | {} | {:.2} mean | {:.0} | {:.1} mean | {:.1} | {:.0} % mean |\n",
            sel.len(),
            q,
            ms / n,
            (q as f64 * n) / (ms * 1e-3),
            steps,
            ns_per_step(ms / n, q, steps),
            100.0 * share
        );
    }
    s
}
