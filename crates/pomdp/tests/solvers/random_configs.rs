//! Randomised configurations (seeded, so reproducible): planning never panics, runs the
//! requested number of iterations and keeps the root statistics consistent and finite.

use crate::common::*;
use pomdp::Planner;
use pomdp::solvers::{
    FinalAction, Pomcp, PomcpConfig, Pomcpow, PomcpowConfig, SearchConfig, Widening,
};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

fn pick<T: Copy>(rng: &mut Xoshiro256PlusPlus, xs: &[T]) -> T {
    xs[rng.random_range(0..xs.len())]
}

#[test]
fn random_pomcp_configs_are_consistent() {
    let mut cfg_rng = Xoshiro256PlusPlus::seed_from_u64(2024);
    for case in 0..150 {
        let queries = pick(&mut cfg_rng, &[0u64, 1, 2, 17, 200]);
        let config = PomcpConfig {
            search: SearchConfig {
                exploration: pick(&mut cfg_rng, &[0.0, 0.5, 10.0, 1e6]),
                ucb_log_offset: pick(&mut cfg_rng, &[0.0, 1.0, 3.5]),
                eps: pick(&mut cfg_rng, &[None, Some(0.5), Some(0.01)]),
                max_depth: pick(&mut cfg_rng, &[None, Some(1), Some(4)]).or(Some(30)),
                max_queries: Some(queries),
                final_action: pick(
                    &mut cfg_rng,
                    &[FinalAction::BestQ, FinalAction::MostVisited],
                ),
                ..Default::default()
            },
            prior_counts_in_parent: cfg_rng.random_bool(0.5),
            ..Default::default()
        };
        let n0 = pick(&mut cfg_rng, &[0u32, 1, 10]);
        let q0 = pick(&mut cfg_rng, &[0.0, -5.0, f64::NEG_INFINITY, f64::NAN]);
        let prior = move |_: &Tiger, _: &bool, a: &u8| {
            if *a == OPEN_LEFT { (n0, q0) } else { (0, 0.0) }
        };
        let mut p = Pomcp::new(&Tiger, config.clone())
            .unwrap()
            .with_prior(prior);
        let b = pick(&mut cfg_rng, &[0.0, 0.3, 1.0]);
        let (a, info) = p.plan(
            &Tiger,
            &Bern(b),
            &mut Xoshiro256PlusPlus::seed_from_u64(case),
        );
        assert!(tiger_actions().contains(&a));
        assert_eq!(info.iterations, queries, "case {case}: {config:?}");
        assert!(info.tree_depth < info.depth_cap.max(1), "case {case}");
        let visits: u64 = info.root.iter().map(|s| s.n as u64).sum();
        let prior_n: u64 = if q0.is_finite() || q0 == f64::NEG_INFINITY {
            n0 as u64
        } else {
            0
        };
        assert_eq!(
            visits,
            queries + prior_n,
            "case {case}: {config:?} {info:?}"
        );
        for s in &info.root {
            assert!(
                s.q.is_finite() || s.q == f64::NEG_INFINITY,
                "case {case}: {info:?}"
            );
        }
    }
}

fn tiger_actions() -> [u8; 3] {
    [LISTEN, OPEN_LEFT, OPEN_RIGHT]
}

#[test]
fn random_pomcpow_configs_are_consistent() {
    let mut cfg_rng = Xoshiro256PlusPlus::seed_from_u64(4048);
    for case in 0..150 {
        let queries = pick(&mut cfg_rng, &[0u64, 1, 2, 17, 200]);
        let w = |r: &mut Xoshiro256PlusPlus| Widening {
            k: pick(r, &[0.0, 1.0, 4.0, 1e3]),
            alpha: pick(r, &[0.0, 0.1, 0.5, 1.0]),
        };
        let config = PomcpowConfig {
            search: SearchConfig {
                exploration: pick(&mut cfg_rng, &[0.0, 0.5, 10.0, 1e6]),
                ucb_log_offset: pick(&mut cfg_rng, &[0.0, 1.0]),
                eps: pick(&mut cfg_rng, &[None, Some(0.5), Some(0.01)]),
                max_depth: pick(&mut cfg_rng, &[None, Some(1), Some(4)]).or(Some(30)),
                max_queries: Some(queries),
                final_action: pick(
                    &mut cfg_rng,
                    &[FinalAction::BestQ, FinalAction::MostVisited],
                ),
                max_time: None,
            },
            action_widening: if cfg_rng.random_bool(0.5) {
                Some(w(&mut cfg_rng))
            } else {
                None
            },
            obs_widening: w(&mut cfg_rng),
            check_repeat_obs: cfg_rng.random_bool(0.5),
            check_repeat_action: cfg_rng.random_bool(0.5),
            prior_counts_in_parent: cfg_rng.random_bool(0.5),
        };
        let mut p = Pomcpow::new(&Tiger, config.clone()).unwrap();
        let b = pick(&mut cfg_rng, &[0.0, 0.3, 1.0]);
        let (a, info) = p.plan(
            &Tiger,
            &Bern(b),
            &mut Xoshiro256PlusPlus::seed_from_u64(case),
        );
        assert!(tiger_actions().contains(&a));
        assert_eq!(info.iterations, queries, "case {case}: {config:?}");
        let visits: u64 = info.root.iter().map(|s| s.n as u64).sum();
        assert_eq!(visits, queries, "case {case}: {config:?}");
        assert_eq!(info.root_n as u64, queries);
        assert!(
            info.root.iter().all(|s| s.q.is_finite()),
            "case {case}: {info:?}"
        );
        assert!(info.tree_depth <= info.depth_cap, "case {case}");
    }
}
