//! Warmed-up planning calls must not allocate in the search loop: a counting global
//! allocator checks that a repeated call (same seed, so the same tree) allocates only the
//! root statistics of its `PlanInfo`.

use crate::counting::*;

use crate::common::*;
use pomdp::Planner;
use pomdp::solvers::{Pomcp, PomcpConfig, Pomcpow, PomcpowConfig, SearchConfig, Widening};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

#[test]
fn warmed_up_planning_calls_allocate_only_the_info() {
    let config = PomcpConfig {
        search: SearchConfig {
            exploration: 100.0,
            max_queries: Some(20_000),
            max_depth: Some(10),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut p = Pomcp::new(&Tiger, config).unwrap();
    let seed = Xoshiro256PlusPlus::seed_from_u64(1);
    let first = allocations_during(|| {
        p.plan(&Tiger, &Bern(0.5), &mut seed.clone());
    });
    // The first call grows the arena (the counter itself must see that).
    assert!(first > 10, "{first}");
    let second = allocations_during(|| {
        p.plan(&Tiger, &Bern(0.5), &mut seed.clone());
    });
    assert_eq!(second, 1, "POMCP");

    let config = PomcpowConfig {
        search: SearchConfig {
            exploration: 100.0,
            max_queries: Some(20_000),
            max_depth: Some(10),
            ..Default::default()
        },
        obs_widening: Widening { k: 4.0, alpha: 0.3 },
        ..Default::default()
    };
    let mut p = Pomcpow::new(&Tiger, config).unwrap();
    let first = allocations_during(|| {
        p.plan(&Tiger, &Bern(0.5), &mut seed.clone());
    });
    assert!(first > 10, "{first}");
    let second = allocations_during(|| {
        p.plan(&Tiger, &Bern(0.5), &mut seed.clone());
    });
    assert_eq!(second, 1, "POMCPOW");
}
