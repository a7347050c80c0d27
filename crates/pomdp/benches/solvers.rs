//! Planning speed of the online solvers, in simulations (tree queries) per second.
//!
//! Run with `cargo bench -p pomdp --bench solvers` (add `-- quick` for a shorter run).
//! Each case warms the planner up with one call, then times `calls` planning calls of
//! `queries` queries each and prints the overall rate and the spread over calls.

use pomdp::particle::ParticleBelief;
use pomdp::problems::lightdark::SimpleLightDark;
use pomdp::problems::rocksample::{PreferredActions, RockSample};
use pomdp::problems::tiger::{Tiger, TigerExactBelief};
use pomdp::solvers::{
    PolicyRollout, Pomcp, PomcpConfig, Pomcpow, PomcpowConfig, SearchConfig, Widening,
};
use pomdp::{Belief, Planner, Pomdp};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::hint::black_box;
use std::time::Instant;

fn run<M, B, P>(name: &str, model: &M, belief: &B, planner: &mut P, queries: u64, calls: usize)
where
    M: Pomdp,
    P: Planner<M, B, Info = pomdp::PlanInfo<M::Action>>,
{
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    black_box(planner.plan(model, belief, &mut rng));
    let mut rates = Vec::with_capacity(calls);
    let mut total_iters = 0u64;
    let t0 = Instant::now();
    for _ in 0..calls {
        let (a, info) = planner.plan(model, belief, &mut rng);
        black_box(a);
        assert_eq!(info.iterations, queries);
        total_iters += info.iterations;
        rates.push(info.iterations as f64 / info.elapsed.as_secs_f64());
    }
    let secs = t0.elapsed().as_secs_f64();
    rates.sort_by(f64::total_cmp);
    println!(
        "{name:<48} {:>10.0} sims/s  (calls {calls} x {queries} queries; per call min {:.0} median {:.0} max {:.0})",
        total_iters as f64 / secs,
        rates[0],
        rates[calls / 2],
        rates[calls - 1]
    );
}

fn prior_particles<M: Pomdp>(model: &M, n: usize) -> ParticleBelief<M::State> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    ParticleBelief::new((0..n).map(|_| model.initial_state(&mut rng)).collect()).unwrap()
}

fn main() {
    let quick = std::env::args().any(|a| a == "quick");
    let calls = if quick { 3 } else { 15 };

    // Tiger, depth 3, pomdp-py's UCB1 variant, uniform exact belief.
    let tiger = Tiger::new();
    let b = TigerExactBelief {
        p_left: 0.5,
        done: false,
    };
    let config = PomcpConfig {
        search: SearchConfig {
            exploration: 110.0,
            ucb_log_offset: 1.0,
            eps: None,
            max_depth: Some(3),
            max_queries: Some(200_000),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut p = Pomcp::new(&tiger, config.clone()).unwrap();
    run(
        "POMCP Tiger depth 3 (exact belief)",
        &tiger,
        &b,
        &mut p,
        200_000,
        calls,
    );
    let tb = prior_particles(&tiger, 1000);
    run(
        "POMCP Tiger depth 3 (1000 particles)",
        &tiger,
        &tb,
        &mut p,
        200_000,
        calls,
    );

    // RockSample(7,8), depth 30, root belief 1000 prior particles.
    let rs = RockSample::rs_7_8();
    let rb = prior_particles(&rs, 1000);
    let config = PomcpConfig {
        search: SearchConfig {
            exploration: 20.0,
            ucb_log_offset: 1.0,
            eps: None,
            max_depth: Some(30),
            max_queries: Some(20_000),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut p = Pomcp::new(&rs, config.clone()).unwrap();
    run(
        "POMCP RockSample(7,8) depth 30 random rollout",
        &rs,
        &rb,
        &mut p,
        20_000,
        calls,
    );
    let mut p = Pomcp::new(&rs, config)
        .unwrap()
        .with_estimator(PolicyRollout(PreferredActions));
    run(
        "POMCP RockSample(7,8) depth 30 preferred rollout",
        &rs,
        &rb,
        &mut p,
        20_000,
        calls,
    );

    // SimpleLightDark, POMCPOW with the paper's style of narrow observation widening.
    let ld = SimpleLightDark::new();
    let lb = prior_particles(&ld, 1000);
    let config = PomcpowConfig {
        search: SearchConfig {
            exploration: 90.0,
            eps: Some(0.01),
            max_queries: Some(20_000),
            ..Default::default()
        },
        obs_widening: Widening {
            k: 5.0,
            alpha: 1.0 / 15.0,
        },
        ..Default::default()
    };
    let mut p = Pomcpow::new(&ld, config).unwrap();
    run(
        "POMCPOW SimpleLightDark eps 0.01 (depth 90)",
        &ld,
        &lb,
        &mut p,
        20_000,
        calls,
    );
    let _ = black_box(lb.sample(&mut Xoshiro256PlusPlus::seed_from_u64(0)));
}
