//! Planner budgets of 0 and 1 iterations, and no budget at all. Documented outcomes
//! (solvers module docs): with 0 queries no simulation runs and the first root child, i.e.
//! `model.actions()[0]`, is returned; with 1 query exactly one root child has been visited
//! once and it is the action returned (best Q among visited children); without any budget
//! the solver refuses to be built (`SolverConfigError::NoBudget`). Nothing is NaN.

use pomdp::problems::tiger::{Tiger, TigerAction, TigerExactBelief};
use pomdp::{
    Planner, Pomcp, PomcpConfig, Pomcpow, PomcpowConfig, Pomdp, SearchConfig, SolverConfigError,
    StopReason, Widening,
};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::time::Duration;

fn belief() -> TigerExactBelief {
    TigerExactBelief {
        p_left: 0.5,
        done: false,
    }
}

fn pomcp(q: Option<u64>, t: Option<Duration>) -> Result<Pomcp<Tiger>, SolverConfigError> {
    Pomcp::new(
        &Tiger::new(),
        PomcpConfig {
            search: SearchConfig {
                max_queries: q,
                max_time: t,
                exploration: 100.0,
                ..Default::default()
            },
            ..PomcpConfig::default()
        },
    )
}

fn pomcpow(
    q: Option<u64>,
    widening: Option<Widening>,
) -> Result<Pomcpow<Tiger>, SolverConfigError> {
    Pomcpow::new(
        &Tiger::new(),
        PomcpowConfig {
            search: SearchConfig {
                max_queries: q,
                exploration: 100.0,
                ..Default::default()
            },
            action_widening: widening,
            ..PomcpowConfig::default()
        },
    )
}

#[test]
fn zero_queries_return_the_first_action_without_searching() {
    let tiger = Tiger::new();
    let first = tiger.actions()[0];
    assert_eq!(first, TigerAction::Listen);
    for seed in 0..5 {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let (a, info) = pomcp(Some(0), None)
            .unwrap()
            .plan(&tiger, &belief(), &mut rng);
        assert_eq!(
            (a, info.iterations, info.stopped_by),
            (first, 0, StopReason::Queries)
        );
        assert!(info.root.iter().all(|s| s.n == 0 && !s.q.is_nan()));

        let (a, info) = pomcpow(Some(0), None)
            .unwrap()
            .plan(&tiger, &belief(), &mut rng);
        assert_eq!((a, info.iterations), (first, 0));
        assert!(info.root.iter().all(|s| s.n == 0 && !s.q.is_nan()));

        // With action widening the root has no child at all: still the first action.
        let w = Some(Widening { k: 1.0, alpha: 0.5 });
        let (a, info) = pomcpow(Some(0), w)
            .unwrap()
            .plan(&tiger, &belief(), &mut rng);
        assert_eq!((a, info.iterations), (first, 0));
        assert!(info.root.is_empty());
    }
}

#[test]
fn one_query_visits_exactly_one_root_child_and_returns_it() {
    let tiger = Tiger::new();
    let mut seen = std::collections::BTreeSet::new();
    for seed in 0..30 {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        for which in 0..2 {
            let (a, info) = if which == 0 {
                pomcp(Some(1), None)
                    .unwrap()
                    .plan(&tiger, &belief(), &mut rng)
            } else {
                pomcpow(Some(1), None)
                    .unwrap()
                    .plan(&tiger, &belief(), &mut rng)
            };
            assert_eq!(info.iterations, 1);
            let visited: Vec<_> = info.root.iter().filter(|s| s.n > 0).collect();
            assert_eq!(visited.len(), 1, "{:?}", info.root);
            assert_eq!(visited[0].n, 1);
            assert_eq!(visited[0].action, a);
            assert!(visited[0].q.is_finite());
            // One simulation's return: the first reward (-1 listen, +10 or -100 open)
            // plus a discounted tail bounded by the rewards' range over 1 - gamma.
            let bound = 100.0 / (1.0 - tiger.discount()) + 100.0;
            assert!(visited[0].q.abs() <= bound);
            seen.insert(a);
        }
    }
    // The untried child is drawn uniformly: over 60 calls every action comes up.
    assert_eq!(seen.len(), 3, "{seen:?}");
}

#[test]
fn no_budget_is_refused_at_construction() {
    assert_eq!(pomcp(None, None).err(), Some(SolverConfigError::NoBudget));
    assert_eq!(pomcpow(None, None).err(), Some(SolverConfigError::NoBudget));
    // A time budget alone is a budget; a zero duration behaves as 0 queries.
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let (a, info) =
        pomcp(None, Some(Duration::ZERO))
            .unwrap()
            .plan(&Tiger::new(), &belief(), &mut rng);
    assert_eq!(
        (a, info.iterations, info.stopped_by),
        (TigerAction::Listen, 0, StopReason::Time)
    );
}

#[test]
fn non_finite_solver_parameters_are_refused_by_name() {
    let tiger = Tiger::new();
    for x in [f64::NAN, f64::INFINITY, -1.0] {
        let e = Pomcp::new(
            &tiger,
            PomcpConfig {
                search: SearchConfig {
                    exploration: x,
                    ..Default::default()
                },
                ..PomcpConfig::default()
            },
        )
        .err()
        .unwrap();
        assert!(
            matches!(
                e,
                SolverConfigError::OutOfRange(ref r) if r.field == "exploration"
            ),
            "{e}"
        );
        let e = Pomcpow::new(
            &tiger,
            PomcpowConfig {
                search: SearchConfig {
                    eps: Some(x),
                    ..Default::default()
                },
                ..PomcpowConfig::default()
            },
        )
        .err()
        .unwrap();
        assert!(
            matches!(e, SolverConfigError::OutOfRange(ref r) if r.field == "eps"),
            "{e}"
        );
    }
}
