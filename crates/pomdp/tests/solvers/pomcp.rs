//! POMCP against closed forms, hand calculations and exact counts.

use crate::common::*;
use pomdp::solvers::{
    ActionStat, FinalAction, PlanInfo, PolicyRollout, Pomcp, PomcpConfig, SearchConfig,
    SolverConfigError, StopReason, ValueFunction,
};
use pomdp::{Planner, Policy, Pomdp};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::time::Duration;

fn rng(seed: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(seed)
}

fn root_n(info: &PlanInfo<u8>) -> u64 {
    info.root.iter().map(|a| a.n as u64).sum()
}

#[test]
fn query_budget_runs_exactly_n_iterations() {
    for n in [1u64, 7, 500] {
        let model = Counting::new(0.9);
        let config = PomcpConfig {
            search: SearchConfig {
                max_queries: Some(n),
                max_time: Some(Duration::from_secs(3600)),
                max_depth: Some(4),
                ..Default::default()
            },
            ..Default::default()
        };
        let mut p = Pomcp::new(&model, config).unwrap();
        let (_, info) = p.plan(&model, &Point(0u32), &mut rng(1));
        assert_eq!(info.iterations, n);
        assert_eq!(info.stopped_by, StopReason::Queries);
        // Each iteration visits the root once.
        assert_eq!(root_n(&info), n);
        // Each simulation runs exactly depth_cap = 4 steps (tree + rollout, no terminal).
        assert_eq!(model.steps.get(), 4 * n);
    }
}

#[test]
fn zero_queries_returns_first_action_without_panicking() {
    let config = PomcpConfig {
        search: SearchConfig {
            max_queries: Some(0),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut p = Pomcp::new(&Tiger, config).unwrap();
    let (a, info) = p.plan(&Tiger, &Bern(0.5), &mut rng(2));
    assert_eq!(a, Tiger.actions()[0]);
    assert_eq!(info.iterations, 0);
    assert_eq!(info.root.len(), 3);
    assert!(info.root.iter().all(|s| s.n == 0 && s.q == 0.0));
    assert_eq!(info.obs_nodes, 1);
    assert_eq!(info.action_nodes, 3);
}

#[test]
fn zero_queries_with_prior_returns_best_prior_action() {
    let config = PomcpConfig {
        search: SearchConfig {
            max_queries: Some(0),
            ..Default::default()
        },
        ..Default::default()
    };
    let prior = |_: &Tiger, _: &bool, a: &u8| {
        if *a == OPEN_RIGHT {
            (10, 1.0)
        } else {
            (0, 0.0)
        }
    };
    let mut p = Pomcp::new(&Tiger, config).unwrap().with_prior(prior);
    let (a, info) = p.plan(&Tiger, &Bern(0.5), &mut rng(2));
    assert_eq!(a, OPEN_RIGHT);
    assert_eq!(
        info.root[2],
        ActionStat {
            action: OPEN_RIGHT,
            n: 10,
            q: 1.0
        }
    );
}

#[test]
fn depth_cap_from_eps_and_gamma_bounds_every_simulation() {
    // ln 0.1 / ln 0.5 = 3.32 -> cap 4.
    let model = Counting::new(0.5);
    let config = PomcpConfig {
        search: SearchConfig {
            eps: Some(0.1),
            max_queries: Some(300),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut p = Pomcp::new(&model, config).unwrap();
    assert_eq!(p.depth_cap(), 4);
    let (_, info) = p.plan(&model, &Point(0u32), &mut rng(3));
    assert_eq!(info.depth_cap, 4);
    // States count steps from the root: the deepest step starts from depth 3 = cap - 1.
    assert_eq!(model.deepest.get(), 3);
    assert_eq!(model.steps.get(), 4 * 300);
    // The tree itself stays above the cap.
    assert!(info.tree_depth <= 3, "{}", info.tree_depth);

    // max_depth below the eps cap wins.
    let model = Counting::new(0.95);
    let config = PomcpConfig {
        search: SearchConfig {
            eps: Some(0.01),
            max_depth: Some(6),
            max_queries: Some(200),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut p = Pomcp::new(&model, config).unwrap();
    assert_eq!(p.depth_cap(), 6);
    p.plan(&model, &Point(0u32), &mut rng(4));
    assert_eq!(model.deepest.get(), 5);
    assert_eq!(model.steps.get(), 6 * 200);
}

#[test]
fn time_budget_stops_the_search() {
    // Each step spins 100 us, each simulation takes 3 steps: at most ~167 iterations fit
    // in 50 ms.
    let mut model = Counting::new(0.9);
    model.spin = Duration::from_micros(100);
    let budget = Duration::from_millis(50);
    let config = PomcpConfig {
        search: SearchConfig {
            max_queries: None,
            max_time: Some(budget),
            max_depth: Some(3),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut p = Pomcp::new(&model, config).unwrap();
    let (_, info) = p.plan(&model, &Point(0u32), &mut rng(5));
    let returned = std::time::Instant::now();
    assert_eq!(info.stopped_by, StopReason::Time);
    assert!(info.elapsed >= budget, "{:?}", info.elapsed);
    assert_stopped_within_one_simulation(&model, budget, info.elapsed, returned);
    assert!(info.iterations >= 1);
    assert_eq!(model.steps.get(), 3 * info.iterations);
    // Every iteration spun at least 300 us, so no more iterations than time allows.
    let spun = Duration::from_micros(300) * info.iterations as u32;
    assert!(
        spun <= info.elapsed,
        "{} iterations in {:?}",
        info.iterations,
        info.elapsed
    );
}

#[test]
fn tiger_exact_reference_values() {
    // Hand check of the reference at depth 1: listen -1; open left at b = 0.999:
    // -100*0.999 + 10*0.001 = -99.89; open right: 9.99 - 0.1 = 9.89.
    let q = tiger_exact_q(0.999, 1);
    assert!(
        (q[0] + 1.0).abs() < 1e-12 && (q[1] + 99.89).abs() < 1e-9 && (q[2] - 9.89).abs() < 1e-9
    );
    // Depth 3 (the planners' horizon below): listen at the uniform belief, open the
    // far door when confident.
    assert_eq!(argmax(&tiger_exact_q(0.5, 3)), LISTEN as usize);
    assert_eq!(argmax(&tiger_exact_q(0.999, 3)), OPEN_RIGHT as usize);
    assert_eq!(argmax(&tiger_exact_q(0.001, 3)), OPEN_LEFT as usize);
}

#[test]
fn tiger_choices_match_exact_expectimax() {
    // Depth 3 as in pomdp-py's Tiger example; c = 200 covers the spread of random-rollout
    // returns (about +-100), and 100k queries make the depth-3 tree converge.
    let config = PomcpConfig {
        search: SearchConfig {
            exploration: 200.0,
            max_queries: Some(100_000),
            max_depth: Some(3),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut p = Pomcp::new(&Tiger, config).unwrap();
    for seed in 0..3 {
        for b in [0.5, 0.999, 0.001] {
            let exact = argmax(&tiger_exact_q(b, 3)) as u8;
            let (a, info) = p.plan(&Tiger, &Bern(b), &mut rng(seed));
            assert_eq!(a, exact, "seed {seed}, b = {b}: {:?}", info.root);
        }
    }
}

#[test]
fn bandit_root_values_converge_to_exact_expectations() {
    // One step (max_depth 1): Q(root, a) is the sample mean of the rewards of a.
    // Per-pull sd of the reward: sqrt(0.21 (HIGH-LOW)^2 + 1/12).
    let config = PomcpConfig {
        search: SearchConfig {
            exploration: 20.0,
            max_depth: Some(1),
            max_queries: Some(40_000),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut p = Pomcp::new(&Bandit, config).unwrap();
    let (a, info) = p.plan(&Bandit, &Bern(0.3), &mut rng(6));
    // Exact: [0.3, 0.9, 0.7, 1.65] -> action 3.
    assert_eq!(a, 3);
    for (k, stat) in info.root.iter().enumerate() {
        let exact = bandit_expectation(k);
        let d = HIGH[k] - LOW[k];
        let sd = (0.21 * d * d + 1.0 / 12.0).sqrt() / (stat.n as f64).sqrt();
        assert!(stat.n > 100, "{:?}", info.root);
        assert!(
            (stat.q - exact).abs() < 4.0 * sd,
            "action {k}: Q = {} vs exact {exact} (4 sd = {})",
            stat.q,
            4.0 * sd
        );
    }
}

#[test]
fn value_function_leaf_gives_hand_calculated_root_values() {
    // Chain, cap 3, gamma 0.5, leaf value 8 (constant). Two queries: both root actions are
    // tried once (untried first); each creates a depth-1 node valued by the leaf:
    // Q(0) = 1 + 0.5 * 8 = 5, Q(1) = 0 + 0.5 * 8 = 4.
    let config = PomcpConfig {
        search: SearchConfig {
            eps: None,
            max_depth: Some(3),
            max_queries: Some(2),
            ..Default::default()
        },
        ..Default::default()
    };
    let calls = std::cell::Cell::new(0usize);
    let leaf = ValueFunction(|_: &Chain, s: &u32, steps: usize| {
        assert_eq!((*s, steps), (1, 2));
        calls.set(calls.get() + 1);
        8.0
    });
    let mut p = Pomcp::new(&Chain, config).unwrap().with_estimator(leaf);
    let (a, info) = p.plan(&Chain, &Point(0u32), &mut rng(7));
    assert_eq!(calls.get(), 2);
    assert_eq!(a, 0);
    assert_eq!(info.root[0].q, 5.0);
    assert_eq!(info.root[1].q, 4.0);
}

struct AlwaysZero;
impl Policy<Chain> for AlwaysZero {
    fn action<R: Rng + ?Sized>(&self, _: &Chain, _: &u32, _: &mut R) -> u8 {
        0
    }
}

#[test]
fn policy_rollout_leaf_gives_hand_calculated_root_values() {
    // Cap 4: the rollout from depth 1 takes 3 steps of action 0: 1 + 0.5 + 0.25 = 1.75.
    // Q(0) = 1 + 0.5 * 1.75 = 1.875, Q(1) = 0.875.
    let config = PomcpConfig {
        search: SearchConfig {
            eps: None,
            max_depth: Some(4),
            max_queries: Some(2),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut p = Pomcp::new(&Chain, config)
        .unwrap()
        .with_estimator(PolicyRollout(AlwaysZero));
    let (_, info) = p.plan(&Chain, &Point(0u32), &mut rng(8));
    assert_eq!(info.root[0].q, 1.875);
    assert_eq!(info.root[1].q, 0.875);
}

#[test]
fn most_visited_final_action_option() {
    let config = PomcpConfig {
        search: SearchConfig {
            exploration: 20.0,
            max_depth: Some(1),
            max_queries: Some(5_000),
            final_action: FinalAction::MostVisited,
            ..Default::default()
        },
        ..Default::default()
    };
    let mut p = Pomcp::new(&Bandit, config).unwrap();
    let (a, info) = p.plan(&Bandit, &Bern(0.3), &mut rng(9));
    let most = info
        .root
        .iter()
        .enumerate()
        .max_by_key(|(_, s)| s.n)
        .unwrap()
        .0;
    assert_eq!(a as usize, most);
}

#[test]
fn same_seed_same_action_and_info() {
    let config = PomcpConfig {
        search: SearchConfig {
            exploration: 50.0,
            max_queries: Some(3_000),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut p1 = Pomcp::new(&Tiger, config.clone()).unwrap();
    let mut p2 = Pomcp::new(&Tiger, config).unwrap();
    let (a1, i1) = p1.plan(&Tiger, &Bern(0.7), &mut rng(10));
    // A warmed-up planner (arena reused) must give the same result as a fresh one.
    p2.plan(&Tiger, &Bern(0.2), &mut rng(99));
    let (a2, i2) = p2.plan(&Tiger, &Bern(0.7), &mut rng(10));
    assert_eq!(a1, a2);
    assert!(i1.same_search(&i2), "{i1:?}\n{i2:?}");
    // A different seed gives a different tree.
    let (_, i3) = p2.plan(&Tiger, &Bern(0.7), &mut rng(11));
    assert!(!i1.same_search(&i3));
}

#[test]
fn config_errors_name_field_value_and_range() {
    let bad = |c: PomcpConfig| Pomcp::new(&Tiger, c).err().unwrap();
    let e = bad(PomcpConfig {
        search: SearchConfig {
            exploration: f64::NAN,
            ..Default::default()
        },
        ..Default::default()
    });
    assert!(
        matches!(e, SolverConfigError::OutOfRange(ref r) if r.field == "exploration" && r.value == "NaN")
    );
    assert!(e.to_string().contains("exploration"));
    let e = bad(PomcpConfig {
        search: SearchConfig {
            exploration: -1.0,
            ..Default::default()
        },
        ..Default::default()
    });
    assert_eq!(
        e.to_string(),
        "solver config: exploration = -1 is out of range; allowed: [0, inf)"
    );
    let e = bad(PomcpConfig {
        search: SearchConfig {
            eps: Some(1.5),
            ..Default::default()
        },
        ..Default::default()
    });
    assert!(
        matches!(e, SolverConfigError::OutOfRange(ref r) if r.field == "eps" && r.value == "1.5")
    );
    let e = bad(PomcpConfig {
        search: SearchConfig {
            ucb_log_offset: f64::INFINITY,
            ..Default::default()
        },
        ..Default::default()
    });
    assert!(matches!(
        e,
        SolverConfigError::OutOfRange(ref r) if r.field == "ucb_log_offset"
    ));
    let e = bad(PomcpConfig {
        search: SearchConfig {
            max_depth: Some(0),
            ..Default::default()
        },
        ..Default::default()
    });
    assert!(matches!(
        e,
        SolverConfigError::OutOfRange(ref r) if r.field == "max_depth"
    ));
    let e = bad(PomcpConfig {
        search: SearchConfig {
            max_queries: None,
            max_time: None,
            ..Default::default()
        },
        ..Default::default()
    });
    assert_eq!(e, SolverConfigError::NoBudget);
    let e = bad(PomcpConfig {
        search: SearchConfig {
            eps: None,
            max_depth: None,
            ..Default::default()
        },
        ..Default::default()
    });
    assert!(matches!(e, SolverConfigError::NoDepthCap { .. }));

    // gamma = 1: eps cannot cap the depth, max_depth must.
    let undiscounted = Counting::new(1.0);
    assert!(matches!(
        Pomcp::new(&undiscounted, PomcpConfig::default())
            .err()
            .unwrap(),
        SolverConfigError::NoDepthCap { .. }
    ));
    let p = Pomcp::new(
        &undiscounted,
        PomcpConfig {
            search: SearchConfig {
                max_depth: Some(5),
                ..Default::default()
            },
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(p.depth_cap(), 5);
    let bad_gamma = Counting::new(1.2);
    assert!(matches!(
        Pomcp::new(&bad_gamma, PomcpConfig::default())
            .err()
            .unwrap(),
        SolverConfigError::OutOfRange(ref r) if r.field == "gamma"
    ));
}

#[test]
fn excluded_actions_are_never_tried_nor_returned() {
    // Exclude the best arm (3, exact 1.65) with q0 = -inf: the search must return the next
    // best (1, exact 0.9) and never visit arm 3; its n0 stays and its Q stays -inf.
    let config = PomcpConfig {
        search: SearchConfig {
            exploration: 20.0,
            max_depth: Some(1),
            max_queries: Some(5_000),
            ..Default::default()
        },
        prior_counts_in_parent: true,
        ..Default::default()
    };
    let prior = |_: &Bandit, _: &bool, a: &u8| {
        if *a == 3 {
            (7, f64::NEG_INFINITY)
        } else {
            (0, 0.0)
        }
    };
    let mut p = Pomcp::new(&Bandit, config.clone())
        .unwrap()
        .with_prior(prior);
    let (a, info) = p.plan(&Bandit, &Bern(0.3), &mut rng(12));
    assert_eq!(a, 1);
    assert_eq!((info.root[3].n, info.root[3].q), (7, f64::NEG_INFINITY));
    // The excluded n0 is not part of N(root).
    assert_eq!(info.root_n, 5_000);
    assert!(info.root[..3].iter().all(|s| s.q.is_finite()));

    // Everything excluded: a defined action (the first), no NaN.
    let none = |_: &Bandit, _: &bool, _: &u8| (0, f64::NEG_INFINITY);
    let mut p = Pomcp::new(&Bandit, config).unwrap().with_prior(none);
    let (a, info) = p.plan(&Bandit, &Bern(0.3), &mut rng(12));
    assert_eq!(a, 0);
    assert!(info.root.iter().all(|s| s.q == f64::NEG_INFINITY));
}

#[test]
fn prior_counts_enter_the_parent_only_when_asked() {
    let prior = |_: &Tiger, _: &bool, a: &u8| if *a == LISTEN { (10, 1.0) } else { (0, 0.0) };
    for (in_parent, expected) in [(false, 0), (true, 10)] {
        let config = PomcpConfig {
            search: SearchConfig {
                max_queries: Some(0),
                ..Default::default()
            },
            prior_counts_in_parent: in_parent,
            ..Default::default()
        };
        let mut p = Pomcp::new(&Tiger, config).unwrap().with_prior(prior);
        let (_, info) = p.plan(&Tiger, &Bern(0.5), &mut rng(13));
        assert_eq!(info.root_n, expected);
        assert_eq!(info.root[0].n, 10);
    }
    // After 100 queries N(root) = 100 (+ 10).
    let config = PomcpConfig {
        search: SearchConfig {
            max_queries: Some(100),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut p = Pomcp::new(&Tiger, config).unwrap().with_prior(prior);
    let (_, info) = p.plan(&Tiger, &Bern(0.5), &mut rng(13));
    assert_eq!(info.root_n, 100);
    assert_eq!(root_n(&info), 110);
}
