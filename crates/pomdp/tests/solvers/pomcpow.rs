//! POMCPOW against closed forms, hand calculations and exact counts.

use crate::common::*;
use pomdp::solvers::{
    PlanInfo, Pomcpow, PomcpowConfig, SearchConfig, SolverConfigError, StopReason, Widening,
};
use pomdp::{Belief, ObservationModel, Planner, Pomdp, Step};
use rand::{Rng, RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::time::Duration;

fn rng(seed: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(seed)
}

fn root_n(info: &PlanInfo<u8>) -> u64 {
    info.root.iter().map(|a| a.n as u64).sum()
}

/// One-step problem with continuous observations: s = +1 w.p. 0.6 else -1;
/// s' = s + MU[a] + 0.5 z1, o = s' + z2, r = s' (z1, z2 standard normal).
/// Exact E[r | a] = E[s] + MU[a] = 0.2 + MU[a].
struct Noisy;
const MU: [f64; 3] = [0.0, 1.0, -0.5];

impl Pomdp for Noisy {
    type State = f64;
    type Action = u8;
    type Obs = f64;
    fn discount(&self) -> f64 {
        0.9
    }
    fn initial_state<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        if rng.random_bool(0.6) { 1.0 } else { -1.0 }
    }
    fn step<R: Rng + ?Sized>(&self, s: &f64, a: &u8, rng: &mut R) -> Step<f64, f64> {
        let sp = s + MU[*a as usize] + 0.5 * std_normal(rng);
        Step {
            state: sp,
            obs: sp + std_normal(rng),
            reward: sp,
        }
    }
    fn actions(&self) -> &[u8] {
        &[0, 1, 2]
    }
}

impl ObservationModel for Noisy {
    fn obs_likelihood(&self, _s: &f64, _a: &u8, sp: &f64, o: &f64) -> f64 {
        (-(o - sp).powi(2) / 2.0).exp()
    }
}

struct NoisyPrior;
impl Belief<f64> for NoisyPrior {
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        Noisy.initial_state(rng)
    }
}

/// Continuous actions in [-1, 1] (sampled by `sample_action`), continuous observations.
struct Drift;

impl Pomdp for Drift {
    type State = f64;
    type Action = f64;
    type Obs = f64;
    fn discount(&self) -> f64 {
        0.9
    }
    fn initial_state<R: Rng + ?Sized>(&self, _rng: &mut R) -> f64 {
        0.0
    }
    fn step<R: Rng + ?Sized>(&self, s: &f64, a: &f64, rng: &mut R) -> Step<f64, f64> {
        let sp = s + a;
        Step {
            state: sp,
            obs: sp + std_normal(rng),
            reward: -sp.abs(),
        }
    }
    fn actions(&self) -> &[f64] {
        &[0.0]
    }
    fn sample_action<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        rng.random::<f64>() * 2.0 - 1.0
    }
}

impl ObservationModel for Drift {
    fn obs_likelihood(&self, _s: &f64, _a: &f64, sp: &f64, o: &f64) -> f64 {
        (-(o - sp).powi(2) / 2.0).exp()
    }
}

#[test]
fn query_budget_runs_exactly_n_iterations() {
    for n in [1u64, 9, 400] {
        let model = Counting::new(0.9);
        let config = PomcpowConfig {
            search: SearchConfig {
                max_queries: Some(n),
                max_time: Some(Duration::from_secs(3600)),
                max_depth: Some(5),
                ..Default::default()
            },
            ..Default::default()
        };
        let mut p = Pomcpow::new(&model, config).unwrap();
        let (_, info) = p.plan(&model, &Point(0u32), &mut rng(1));
        assert_eq!(info.iterations, n);
        assert_eq!(info.stopped_by, StopReason::Queries);
        assert_eq!(root_n(&info), n);
        // Tree part plus rollout: exactly depth_cap steps per simulation.
        assert_eq!(model.steps.get(), 5 * n);
    }
}

#[test]
fn zero_queries_return_first_action() {
    let config = PomcpowConfig {
        search: SearchConfig {
            max_queries: Some(0),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut p = Pomcpow::new(&Tiger, config.clone()).unwrap();
    let (a, info) = p.plan(&Tiger, &Bern(0.5), &mut rng(2));
    assert_eq!(a, LISTEN);
    assert_eq!(info.iterations, 0);
    assert_eq!(info.root.len(), 3);
    // With action widening the root has no child yet: the documented fallback.
    let config = PomcpowConfig {
        action_widening: Some(Widening { k: 1.0, alpha: 0.5 }),
        ..config
    };
    let mut p = Pomcpow::new(&Drift, config).unwrap();
    let (a, info) = p.plan(&Drift, &Point(0.0), &mut rng(2));
    assert_eq!(a, 0.0);
    assert!(info.root.is_empty());
}

#[test]
fn depth_cap_bounds_every_simulation() {
    // ln 0.05 / ln 0.8 = 13.43 -> cap 14.
    let model = Counting::new(0.8);
    let config = PomcpowConfig {
        search: SearchConfig {
            eps: Some(0.05),
            max_queries: Some(300),
            ..Default::default()
        },
        obs_widening: Widening { k: 2.0, alpha: 0.3 },
        ..Default::default()
    };
    let mut p = Pomcpow::new(&model, config).unwrap();
    assert_eq!(p.depth_cap(), 14);
    let (_, info) = p.plan(&model, &Point(0u32), &mut rng(3));
    assert_eq!(model.deepest.get(), 13);
    assert_eq!(model.steps.get(), 14 * 300);
    assert!(info.tree_depth <= 14);
}

#[test]
fn time_budget_stops_the_search() {
    let mut model = Counting::new(0.9);
    model.spin = Duration::from_micros(100);
    let budget = Duration::from_millis(50);
    let config = PomcpowConfig {
        search: SearchConfig {
            max_queries: None,
            max_time: Some(budget),
            max_depth: Some(3),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut p = Pomcpow::new(&model, config).unwrap();
    let (_, info) = p.plan(&model, &Point(0u32), &mut rng(5));
    let returned = std::time::Instant::now();
    assert_eq!(info.stopped_by, StopReason::Time);
    assert!(info.elapsed >= budget, "{:?}", info.elapsed);
    assert_stopped_within_one_simulation(&model, budget, info.elapsed, returned);
    assert!(info.iterations >= 1);
    assert_eq!(model.steps.get(), 3 * info.iterations);
    let spun = Duration::from_micros(300) * info.iterations as u32;
    assert!(
        spun <= info.elapsed,
        "{} iterations in {:?}",
        info.iterations,
        info.elapsed
    );
}

#[test]
fn observation_widening_child_counts_follow_k_n_alpha() {
    // One root action, depth 1: every observation node below the root is a child of that
    // action. With |C| <= k N^alpha checked before visit i (N = i):
    // k = 1, alpha = 1/2: visits 0..n-1 give floor(sqrt(n-1)) + 1 children (n = 1000: 32);
    // k = 2.5, alpha = 0: at most 3 children (|C| = 0, 1, 2 pass); k = 0: a single child.
    for (w, expected) in [
        (Widening { k: 1.0, alpha: 0.5 }, 32),
        (Widening { k: 2.5, alpha: 0.0 }, 3),
        (Widening { k: 0.0, alpha: 0.7 }, 1),
    ] {
        let config = PomcpowConfig {
            search: SearchConfig {
                max_depth: Some(1),
                max_queries: Some(1000),
                ..Default::default()
            },
            obs_widening: w,
            ..Default::default()
        };
        let mut p = Pomcpow::new(&Drift, config).unwrap();
        let (_, info) = p.plan(&Drift, &Point(0.0), &mut rng(4));
        assert_eq!(info.obs_nodes, 1 + expected, "{w:?}");
    }
}

#[test]
fn repeated_discrete_observations_share_a_node() {
    // Counting emits 3 distinct observations: with the repeat check every action has at
    // most 3 observation children however wide the widening allows.
    let model = Counting::new(0.9);
    let config = PomcpowConfig {
        search: SearchConfig {
            max_depth: Some(1),
            max_queries: Some(500),
            ..Default::default()
        },
        obs_widening: Widening {
            k: 100.0,
            alpha: 1.0,
        },
        ..Default::default()
    };
    let mut p = Pomcpow::new(&model, config.clone()).unwrap();
    let (_, info) = p.plan(&model, &Point(0u32), &mut rng(5));
    assert_eq!(info.obs_nodes, 1 + 2 * 3);
    // Without it, every visit opens a node (|C| <= 100 N holds throughout).
    let config = PomcpowConfig {
        check_repeat_obs: false,
        ..config
    };
    let mut p = Pomcpow::new(&model, config).unwrap();
    let (_, info) = p.plan(&model, &Point(0u32), &mut rng(5));
    assert_eq!(info.obs_nodes, 1 + 500);
}

#[test]
fn action_widening_child_counts_follow_k_n_alpha() {
    // Continuous actions never repeat: k = 1, alpha = 1/2 over 100 root visits gives
    // floor(sqrt(99)) + 1 = 10 root actions.
    let config = PomcpowConfig {
        search: SearchConfig {
            max_depth: Some(2),
            max_queries: Some(100),
            ..Default::default()
        },
        action_widening: Some(Widening { k: 1.0, alpha: 0.5 }),
        ..Default::default()
    };
    let mut p = Pomcpow::new(&Drift, config).unwrap();
    let (a, info) = p.plan(&Drift, &Point(0.0), &mut rng(6));
    assert_eq!(info.root.len(), 10);
    assert_eq!(info.root.iter().map(|s| s.n as u64).sum::<u64>(), 100);
    assert!((-1.0..=1.0).contains(&a));
    // The repeat check keeps a discrete action set to its size: Tiger has 3 actions.
    let config = PomcpowConfig {
        search: SearchConfig {
            max_depth: Some(2),
            max_queries: Some(2000),
            ..Default::default()
        },
        action_widening: Some(Widening { k: 5.0, alpha: 0.5 }),
        ..Default::default()
    };
    let mut p = Pomcpow::new(&Tiger, config).unwrap();
    let (_, info) = p.plan(&Tiger, &Bern(0.5), &mut rng(6));
    assert_eq!(info.root.len(), 3);
}

#[test]
fn one_step_continuous_observation_root_values_match_exact_expectation() {
    // Depth 1: Q(root, a) averages rewards drawn from the weighted buckets of the
    // observation children, an estimate of E[r | a] = 0.2 + MU[a] = [0.2, 1.2, -0.3].
    // Error: the children's labels are a sample of o (about 30 sqrt(n) of them) and the
    // bucket draws a sample of r: sd about sqrt(Var r / (30 sqrt n) + Var r / n), with
    // Var r = Var s + 0.25 = 0.96 + 0.25 = 1.21. Allow 4 sd.
    let config = PomcpowConfig {
        search: SearchConfig {
            exploration: 30.0,
            max_depth: Some(1),
            max_queries: Some(30_000),
            ..Default::default()
        },
        obs_widening: Widening {
            k: 30.0,
            alpha: 0.5,
        },
        ..Default::default()
    };
    let mut p = Pomcpow::new(&Noisy, config).unwrap();
    for seed in 0..3 {
        let (a, info) = p.plan(&Noisy, &NoisyPrior, &mut rng(seed));
        assert_eq!(a, 1);
        for (k, stat) in info.root.iter().enumerate() {
            let exact = 0.2 + MU[k];
            let n = stat.n as f64;
            let sd = (1.21 / (30.0 * n.sqrt()) + 1.21 / n).sqrt();
            assert!(stat.n > 200, "{:?}", info.root);
            assert!(
                (stat.q - exact).abs() < 4.0 * sd,
                "seed {seed} action {k}: Q = {} vs {exact}, 4 sd = {}",
                stat.q,
                4.0 * sd
            );
        }
    }
}

#[test]
fn tiger_choices_match_exact_expectimax() {
    let config = PomcpowConfig {
        search: SearchConfig {
            exploration: 200.0,
            max_queries: Some(100_000),
            max_depth: Some(3),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut p = Pomcpow::new(&Tiger, config).unwrap();
    for seed in 0..3 {
        for b in [0.5, 0.999, 0.001] {
            let exact = argmax(&tiger_exact_q(b, 3)) as u8;
            let (a, info) = p.plan(&Tiger, &Bern(b), &mut rng(seed));
            assert_eq!(a, exact, "seed {seed}, b = {b}: {:?}", info.root);
        }
    }
}

#[test]
fn same_seed_same_action_and_info() {
    let config = PomcpowConfig {
        search: SearchConfig {
            exploration: 3.0,
            max_queries: Some(3_000),
            max_depth: Some(4),
            ..Default::default()
        },
        action_widening: Some(Widening { k: 2.0, alpha: 0.5 }),
        ..Default::default()
    };
    let mut p1 = Pomcpow::new(&Drift, config.clone()).unwrap();
    let mut p2 = Pomcpow::new(&Drift, config).unwrap();
    let (a1, i1) = p1.plan(&Drift, &Point(0.3), &mut rng(10));
    p2.plan(&Drift, &Point(-2.0), &mut rng(99));
    let (a2, i2) = p2.plan(&Drift, &Point(0.3), &mut rng(10));
    assert_eq!(a1.to_bits(), a2.to_bits());
    assert!(i1.same_search(&i2), "{i1:?}\n{i2:?}");
    let (_, i3) = p2.plan(&Drift, &Point(0.3), &mut rng(11));
    assert!(!i1.same_search(&i3));
}

#[test]
fn config_errors_name_field_value_and_range() {
    let bad = |c: PomcpowConfig| Pomcpow::new(&Tiger, c).err().unwrap();
    let e = bad(PomcpowConfig {
        obs_widening: Widening {
            k: -1.0,
            alpha: 0.5,
        },
        ..Default::default()
    });
    assert_eq!(
        e.to_string(),
        "solver config: obs_widening.k = -1 is out of range; allowed: [0, inf)"
    );
    let e = bad(PomcpowConfig {
        obs_widening: Widening { k: 1.0, alpha: 1.5 },
        ..Default::default()
    });
    assert!(
        matches!(e, SolverConfigError::OutOfRange(ref r) if r.field == "obs_widening.alpha" && r.value == "1.5")
    );
    let e = bad(PomcpowConfig {
        action_widening: Some(Widening {
            k: 1.0,
            alpha: f64::NAN,
        }),
        ..Default::default()
    });
    assert!(matches!(
        e,
        SolverConfigError::OutOfRange(ref r) if r.field == "action_widening.alpha"
    ));
    let e = bad(PomcpowConfig {
        search: SearchConfig {
            exploration: f64::INFINITY,
            ..Default::default()
        },
        ..Default::default()
    });
    assert!(matches!(
        e,
        SolverConfigError::OutOfRange(ref r) if r.field == "exploration"
    ));
    let e = bad(PomcpowConfig {
        search: SearchConfig {
            max_queries: None,
            ..Default::default()
        },
        ..Default::default()
    });
    assert_eq!(e, SolverConfigError::NoBudget);
}

/// [`Noisy`] with the observation drawn after the state, and only when asked for
/// ([`Pomdp::step_observing`]), counting the draws.
struct LazyNoisy {
    obs_draws: std::cell::Cell<u64>,
}

impl Pomdp for LazyNoisy {
    type State = f64;
    type Action = u8;
    type Obs = f64;
    fn discount(&self) -> f64 {
        Noisy.discount()
    }
    fn initial_state<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        Noisy.initial_state(rng)
    }
    fn step<R: Rng + ?Sized>(&self, s: &f64, a: &u8, rng: &mut R) -> Step<f64, f64> {
        let step = self.step_observing(s, a, true, rng);
        Step {
            state: step.state,
            obs: step.obs.unwrap(),
            reward: step.reward,
        }
    }
    fn step_observing<R: Rng + ?Sized>(
        &self,
        s: &f64,
        a: &u8,
        observe: bool,
        rng: &mut R,
    ) -> Step<f64, Option<f64>> {
        let sp = s + MU[*a as usize] + 0.5 * std_normal(rng);
        let obs = observe.then(|| {
            self.obs_draws.set(self.obs_draws.get() + 1);
            sp + std_normal(rng)
        });
        Step {
            state: sp,
            obs,
            reward: sp,
        }
    }
    fn actions(&self) -> &[u8] {
        Noisy.actions()
    }
}

impl ObservationModel for LazyNoisy {
    fn obs_likelihood(&self, s: &f64, a: &u8, sp: &f64, o: &f64) -> f64 {
        Noisy.obs_likelihood(s, a, sp, o)
    }
}

/// The default `step_observing` is `step` with the observation kept or dropped, from the
/// same random stream.
#[test]
fn default_step_observing_is_step() {
    for seed in 0..20 {
        let full = Noisy.step(&1.0, &1, &mut rng(seed));
        let with = Noisy.step_observing(&1.0, &1, true, &mut rng(seed));
        let without = Noisy.step_observing(&1.0, &1, false, &mut rng(seed));
        assert_eq!(with.obs, Some(full.obs));
        assert_eq!(without.obs, None);
        for s in [&with, &without] {
            assert_eq!((s.state, s.reward), (full.state, full.reward));
        }
    }
}

/// POMCPOW asks for an observation only where it opens a child: with the repeat check off,
/// a model that draws observations lazily draws exactly one per observation node below the
/// root, far fewer than its transitions. Its root values still match the exact expectation
/// E[r | a] = 0.2 + MU[a] (as in
/// `one_step_continuous_observation_root_values_match_exact_expectation`, 4 sd).
#[test]
fn observations_are_drawn_only_for_new_children() {
    let config = PomcpowConfig {
        search: SearchConfig {
            exploration: 30.0,
            max_depth: Some(1),
            max_queries: Some(30_000),
            ..Default::default()
        },
        obs_widening: Widening {
            k: 30.0,
            alpha: 0.5,
        },
        check_repeat_obs: false,
        ..Default::default()
    };
    let model = LazyNoisy {
        obs_draws: std::cell::Cell::new(0),
    };
    let mut p = Pomcpow::new(&model, config).unwrap();
    for seed in 0..3 {
        model.obs_draws.set(0);
        let (a, info) = p.plan(&model, &NoisyPrior, &mut rng(seed));
        assert_eq!(model.obs_draws.get(), info.obs_nodes as u64 - 1);
        // k N^alpha children per action: about 30 sqrt(n) of the 30,000 transitions.
        assert!(model.obs_draws.get() < info.iterations / 3, "{info:?}");
        assert_eq!(a, 1);
        for (k, stat) in info.root.iter().enumerate() {
            let exact = 0.2 + MU[k];
            let n = stat.n as f64;
            let sd = (1.21 / (30.0 * n.sqrt()) + 1.21 / n).sqrt();
            assert!(
                (stat.q - exact).abs() < 4.0 * sd,
                "seed {seed} action {k}: Q = {} vs {exact}, 4 sd = {}",
                stat.q,
                4.0 * sd
            );
        }
    }
}
