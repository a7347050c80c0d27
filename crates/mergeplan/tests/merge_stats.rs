//! Statistical checks of the merge planner: the estimate's side before the merge point, the
//! five strategies' table, the scenario's conflict; each runs a few hundred trials (about
//! 15 s together in the test profile on 2 cores, so they run in the default suite) and fails
//! when a target is missed. `MERGE_SEEDS=500` runs them at the paper's size. The cost of the
//! joint model is a measurement, not a check, and stays ignored. All of them, printing:
//! `cargo test --release -p mergeplan --test merge_stats -- --include-ignored --nocapture --test-threads 1`.

use mergeplan::config::Config;
use mergeplan::record::{StrategyName, TrialSpec};
use mergeplan::trial::{TrialOutcome, run_trial};
use rayon::prelude::*;
use traffic::metrics::{Z95, wilson_interval};

/// Seeds per (strategy, c); `MERGE_SEEDS` overrides (for quick tuning runs).
fn seeds() -> u64 {
    std::env::var("MERGE_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(50)
}

/// The configuration: defaults, or the file named by `MERGE_CONFIG`.
fn config() -> Config {
    match std::env::var("MERGE_CONFIG") {
        Ok(p) => Config::from_toml_str(&std::fs::read_to_string(p).unwrap()).unwrap(),
        Err(_) => Config::default(),
    }
}

/// Strategies of the table; `MERGE_STRATEGIES=oracle,fixed0` restricts it.
fn strategies() -> Vec<StrategyName> {
    match std::env::var("MERGE_STRATEGIES") {
        Ok(s) => s.split(',').map(|x| x.parse().unwrap()).collect(),
        Err(_) => StrategyName::ALL.to_vec(),
    }
}

/// Trial k's seed: the experiment's (SplitMix64 of 2026, or of `MERGE_SEED_BASE`).
fn seed_of(k: u64) -> u64 {
    let base = std::env::var("MERGE_SEED_BASE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2026);
    mergeplan::experiment_config::splitmix64(base, k)
}

fn run_many(cfg: &Config, strategy: StrategyName, c: f64, trace: bool) -> Vec<TrialOutcome> {
    (0..seeds())
        .into_par_iter()
        .map(|k| {
            let spec = TrialSpec {
                strategy,
                c_true: c,
                trial_id: k,
                seed: seed_of(k),
            };
            run_trial(cfg, &spec, trace).unwrap()
        })
        .collect()
}

fn rate(k: usize, n: usize) -> String {
    let (lo, hi) = wilson_interval(k as u64, n as u64, Z95);
    format!(
        "{k}/{n} = {:.1} % [{:.1}, {:.1}]",
        100.0 * k as f64 / n as f64,
        100.0 * lo,
        100.0 * hi
    )
}

/// Right side before the merge point: the last estimate taken before the ego reached the
/// merge point is above 0.7 (c = 1) or below 0.3 (c = 0); "ever" counts any earlier step.
#[test]
fn estimate_moves_to_the_right_side_before_the_merge_point() {
    let cfg = config();
    let mut worst = 1.0f64;
    for c in [0.0, 1.0] {
        let outs = run_many(&cfg, StrategyName::Learned, c, false);
        let right = |m: f64| if c > 0.5 { m > 0.7 } else { m < 0.3 };
        let (mut at_merge, mut ever, mut first_times) = (0usize, 0usize, Vec::new());
        for o in &outs {
            let t_merge = o.record.time_to_merge.unwrap_or(f64::INFINITY);
            let before: Vec<_> = o.estimates.iter().filter(|e| e.time < t_merge).collect();
            if before.last().is_some_and(|e| right(e.mean)) {
                at_merge += 1;
            }
            if let Some(e) = before.iter().find(|e| right(e.mean)) {
                ever += 1;
                first_times.push(e.time);
            }
        }
        first_times.sort_by(f64::total_cmp);
        let med = first_times
            .get(first_times.len() / 2)
            .copied()
            .unwrap_or(f64::NAN);
        println!(
            "c = {c}: last estimate before merge on the right side {}; at some step before merge {}; median first time {med:.1} s",
            rate(at_merge, outs.len()),
            rate(ever, outs.len())
        );
        worst = worst.min(at_merge as f64 / outs.len() as f64);
    }
    assert!(worst >= 0.9, "target 90 % missed: worst {worst}");
}

/// Hard-brake rates, collisions, time to merge and planning time of all five strategies.
#[test]
fn strategy_table() {
    let cfg = config();
    let mut plan_ms: Vec<f64> = Vec::new();
    let mut hb = std::collections::BTreeMap::new();
    println!(
        "strategy | c | close approach, the paper's hard brake (95 % Wilson) | collisions | time to merge mean (sd) | disc. return mean"
    );
    for strategy in strategies() {
        for c in [0.0, 1.0] {
            let outs = run_many(&cfg, strategy, c, true);
            let n = outs.len();
            let k = outs.iter().filter(|o| o.record.close_approach).count();
            let coll = outs.iter().filter(|o| o.record.collision).count();
            let ttm: Vec<f64> = outs.iter().filter_map(|o| o.record.time_to_merge).collect();
            let mean = ttm.iter().sum::<f64>() / ttm.len() as f64;
            let sd = (ttm.iter().map(|t| (t - mean).powi(2)).sum::<f64>()
                / (ttm.len() as f64 - 1.0))
                .sqrt();
            let ret = outs.iter().map(|o| o.record.discounted_return).sum::<f64>() / n as f64;
            println!(
                "{strategy} | {c} | {} | {coll} | {mean:.2} s ({sd:.2}, n = {}) | {ret:.1}",
                rate(k, n),
                ttm.len()
            );
            hb.insert((strategy, c as u8), (k, n, mean));
            if strategy != StrategyName::Sidm {
                for o in &outs {
                    // The steps it planned (not those after the planner's episode).
                    let steps = o.trace.as_ref().unwrap().iter();
                    plan_ms.extend(steps.filter(|r| r.iterations > 0).map(|r| r.plan_ms));
                }
            }
        }
    }
    plan_ms.sort_by(f64::total_cmp);
    let q = |p: f64| plan_ms[((plan_ms.len() - 1) as f64 * p).round() as usize];
    println!(
        "planning time per step over {} steps: median {:.2} ms, p99 {:.2} ms, max {:.2} ms",
        plan_ms.len(),
        q(0.5),
        q(0.99),
        q(1.0)
    );
    assert!(
        plan_ms.iter().all(|t| t.is_finite() && *t >= 0.0),
        "planning times finite"
    );
    // Each check whose strategies ran: a `MERGE_STRATEGIES` restriction skips only the checks
    // that need a strategy it left out.
    let r = |s, c| {
        hb.get(&(s, c))
            .map(|&(k, n, _): &(usize, usize, f64)| k as f64 / n as f64)
    };
    use StrategyName::{Fixed0, Fixed1, Learned, Oracle};
    if let Some(x) = r(Oracle, 0) {
        assert!(
            x <= 0.05,
            "oracle at c = 0: close approach {x}, target <= 5 %"
        );
    }
    if let Some(x) = r(Oracle, 1) {
        assert!(
            x <= 0.02,
            "oracle at c = 1: close approach {x}, target <= 2 %"
        );
    }
    if let (Some(f0), Some(f1)) = (r(Fixed0, 0), r(Fixed1, 0)) {
        assert!(f1 >= f0 + 0.3, "fixed1 {f1} vs fixed0 {f0} at c = 0");
    }
    if let (Some(l), Some(f0)) = (r(Learned, 0), r(Fixed0, 0)) {
        assert!(l <= f0 + 0.10, "learned {l} vs fixed0 {f0} at c = 0");
    }
}

/// Scenario check with open-loop egos at c = 0 and c = 1: a constant-speed ego (jerk 0)
/// and an ego that ramps its jerk to +0.6 for the whole trial (the fastest escape ahead of
/// a non-cooperative T). Prints the close-approach rates (the paper's hard brakes); the scenario is meant to make the
/// first conflict with c = 0 in nearly every trial while the second avoids it.
#[test]
fn scenario_conflict_exists() {
    let cfg = config();
    let tc = traffic::config::TrafficConfig {
        scenario: cfg.scenario,
        world: cfg.world,
        reward: cfg.reward,
    };
    for (name, jerk) in [("constant speed", 0.0), ("full acceleration", 0.6)] {
        for c in [0.0, 1.0] {
            let n = 200u64;
            let k = (0..n)
                .filter(|&i| {
                    let mut w = traffic::world::World::new(&tc, c, seed_of(i)).unwrap();
                    while !w.is_done() {
                        w.step_planner(traffic::world::EgoCommand::Jerk(jerk));
                    }
                    w.metrics().close_approach
                })
                .count();
            println!(
                "{name} ego, c = {c}: close approach {}",
                rate(k, n as usize)
            );
            let x = k as f64 / n as f64;
            if jerk == 0.0 && c == 0.0 {
                assert!(
                    x >= 0.9,
                    "{name} ego at c = 0 conflicts in {x}, target >= 90 %"
                );
            } else {
                assert!(
                    x <= 0.1,
                    "{name} ego at c = {c} conflicts in {x}, target <= 10 %"
                );
            }
        }
    }
}

/// A configuration shipped in `crates/mergeplan/configs/`.
fn shipped(name: &str) -> Config {
    let path = format!("{}/configs/{name}", env!("CARGO_MANIFEST_DIR"));
    Config::from_toml_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Median and 99th percentile of `xs`.
fn median_p99(xs: &mut [f64]) -> (f64, f64) {
    xs.sort_by(f64::total_cmp);
    let q = |p: f64| mergeplan::summary::quantile_sorted(xs, p).unwrap();
    (q(0.5), q(0.99))
}

/// The cost of the joint model against today's, side by side, on the world of
/// `configs/wide-drivers.toml`: `learned` trials with today's estimator (c only) and with the
/// joint one (c and four driver parameters), `MERGE_SEEDS` (default 50, at most 20 used
/// here) trials per c in {0, 1}, one thread. Per planning step: the planner's time (trace
/// column `plan_ms`); per filter update: the time of replaying each trial's observations
/// through a fresh estimator of the same configuration. Prints median and p99 of both.
#[test]
#[ignore]
fn cost_of_the_joint_model_side_by_side() {
    use merge_planner::driver::DriverPrior;
    use merge_planner::driver::{DriverSlot, Theta};
    use merge_planner::estimator::Estimator;
    use merge_planner::model::MergePomdp;
    use rand::SeedableRng;
    use std::time::Instant;
    fn time_updates<D: DriverSlot>(
        mut est: Estimator<D>,
        model: &MergePomdp<D>,
        rows: &[mergeplan::trace::TraceRow],
        rng: &mut rand_xoshiro::Xoshiro256PlusPlus,
        out: &mut Vec<f64>,
    ) {
        for t in 1..rows.len() {
            let o = rows[t].observation();
            let start = Instant::now();
            // Rows after the planner's episode carry no jerk (NaN): the ego follows its IDM.
            let jerk = if rows[t - 1].jerk.is_nan() {
                0.0
            } else {
                rows[t - 1].jerk
            };
            est.update(model, jerk, &o, rng);
            out.push(start.elapsed().as_secs_f64() * 1e6);
        }
    }
    let n = seeds().min(20);
    for (label, file) in [
        ("today (c only)", "wide-drivers-today.toml"),
        (
            "joint (c, v0, T, a_max, b_comf, onset; shaped yield)",
            "wide-drivers.toml",
        ),
    ] {
        let cfg = shipped(file);
        let model = MergePomdp::for_filter(&cfg.agent()).unwrap();
        let prior = DriverPrior::new(&cfg.driver, &cfg.scenario.trailing.idm);
        let (mut plan_ms, mut update_us) = (Vec::new(), Vec::new());
        for k in 0..n {
            for c in [0.0, 1.0] {
                let spec = TrialSpec {
                    strategy: StrategyName::Learned,
                    c_true: c,
                    trial_id: k,
                    seed: seed_of(k),
                };
                let rows = run_trial(&cfg, &spec, true).unwrap().trace.unwrap();
                // The steps it planned (not those after the planner's episode).
                plan_ms.extend(rows.iter().filter(|r| r.iterations > 0).map(|r| r.plan_ms));
                let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(k);
                let first = rows[0].observation();
                // The agent's instantiation: the paper's states unless the driver is learned.
                if cfg.driver.learn {
                    let model = model.clone().with_driver::<Theta>();
                    let est = Estimator::with_driver(
                        &cfg.filter,
                        prior.clone(),
                        &model,
                        &first,
                        &mut rng,
                    )
                    .unwrap();
                    time_updates(est, &model, &rows, &mut rng, &mut update_us);
                } else {
                    let est = Estimator::new(&cfg.filter, &model, &first, &mut rng).unwrap();
                    time_updates(est, &model, &rows, &mut rng, &mut update_us);
                }
            }
        }
        assert!(
            !plan_ms.is_empty() && !update_us.is_empty(),
            "{label}: no steps timed"
        );
        let (pm, pp) = median_p99(&mut plan_ms);
        let (um, up) = median_p99(&mut update_us);
        assert!(
            pm.is_finite() && pm > 0.0 && um.is_finite() && um > 0.0,
            "{label}: medians {pm} ms, {um} us"
        );
        println!(
            "{label}: planning step median {pm:.2} ms, p99 {pp:.2} ms over {} steps; \
             filter update ({} particles) median {um:.0} us, p99 {up:.0} us over {} updates",
            plan_ms.len(),
            cfg.filter.particles,
            update_us.len()
        );
    }
}
