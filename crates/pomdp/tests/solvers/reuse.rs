//! POMCP tree reuse: re-rooting keeps the kept subtree's statistics exactly, a history that
//! was never simulated gives a fresh tree, the particles handed over are posterior samples
//! (checked against Bayes' rule), and the same seed gives the same results.

use crate::common::*;
use pomdp::particle::FilterError;
use pomdp::particle::ParticleSet;
use pomdp::solvers::{NodeStats, Pomcp, PomcpConfig, SearchConfig};
use pomdp::{Planner, Pomdp};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

fn rng(seed: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(seed)
}

fn config(queries: u64, depth: usize, keep: bool) -> PomcpConfig {
    PomcpConfig {
        search: SearchConfig {
            exploration: 110.0,
            ucb_log_offset: 1.0,
            eps: None,
            max_depth: Some(depth),
            max_queries: Some(queries),
            ..Default::default()
        },
        keep_particles: keep,
        ..Default::default()
    }
}

/// A history below some node, with the statistics of the node it leads to.
type Entry = (Vec<(u8, bool)>, NodeStats<u8>);

/// Every history (as `(action, obs)` pairs after `prefix`) of at most `len` steps that is in
/// the tree, with its statistics, found by walking `node_stats` over all action and
/// observation sequences.
fn subtree(p: &Pomcp<Tiger>, prefix: &[(u8, bool)], len: usize) -> Vec<Entry> {
    let mut out = Vec::new();
    let mut todo = vec![Vec::new()];
    while let Some(suffix) = todo.pop() {
        let mut full = prefix.to_vec();
        full.extend_from_slice(&suffix);
        let Some(stats) = p.node_stats(&Tiger, &full) else {
            continue;
        };
        out.push((suffix.clone(), stats));
        if suffix.len() < len {
            for &a in Tiger.actions() {
                for o in [false, true] {
                    let mut next = suffix.clone();
                    next.push((a, o));
                    todo.push(next);
                }
            }
        }
    }
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

#[test]
fn reroot_keeps_every_count_and_value_of_the_subtree() {
    // Depth cap 4: nodes reach depth 3, so histories of 3 steps cover the whole tree.
    let mut p = Pomcp::new(&Tiger, config(3000, 4, false)).unwrap();
    let (_, before_info) = p.plan(&Tiger, &Bern(0.5), &mut rng(1));
    let whole = subtree(&p, &[], 3);
    assert_eq!(
        whole.len(),
        before_info.obs_nodes,
        "enumeration covers the tree"
    );
    let taken = [(LISTEN, true)];
    let kept = subtree(&p, &taken, 2);
    assert!(kept.len() > 10, "{}", kept.len());
    let child_n = kept[0].1.n;
    assert!(p.advance(&Tiger, &LISTEN, &true));
    assert!(p.has_kept_tree());
    // The same histories, with the taken step removed, with the same N(h), N(h,a), Q(h,a)
    // (bit for bit: copying must not touch the floats).
    let after = subtree(&p, &[], 2);
    assert_eq!(after.len(), kept.len());
    for ((h1, s1), (h2, s2)) in kept.iter().zip(&after) {
        assert_eq!(h1, h2);
        assert_eq!(s1.n, s2.n, "{h1:?}");
        for (a, b) in s1.actions.iter().zip(&s2.actions) {
            assert_eq!((a.action, a.n), (b.action, b.n), "{h1:?}");
            assert_eq!(a.q.to_bits(), b.q.to_bits(), "{h1:?}");
        }
    }
    // Nothing else survives: the arena holds exactly the kept subtree.
    assert_eq!(p.node_counts(), (kept.len(), 3 * kept.len()));
    // The next search continues from the kept counts: Tiger never ends and there is no
    // prior, so N(root) grows by exactly one per simulation.
    let (_, info) = p.plan(&Tiger, &Bern(0.85), &mut rng(2));
    assert_eq!(info.root_n, child_n + 3000);
    assert_eq!(
        info.root.iter().map(|a| a.n as u64).sum::<u64>(),
        child_n as u64 + 3000
    );
    // A plan call without advance starts afresh again.
    let (_, fresh) = p.plan(&Tiger, &Bern(0.85), &mut rng(2));
    assert_eq!(fresh.root_n, 3000);
}

#[test]
fn missing_history_gives_a_fresh_tree() {
    // Before any search there is nothing to keep.
    let mut p = Pomcp::new(&Tiger, config(3, 4, true)).unwrap();
    assert!(!p.advance(&Tiger, &LISTEN, &true));
    // Three simulations try each root action once (untried first) and create one of the
    // two observation children of each: find a missing one.
    p.plan(&Tiger, &Bern(0.5), &mut rng(3));
    let missing = [true, false]
        .into_iter()
        .find(|&o| p.node_stats(&Tiger, &[(LISTEN, o)]).is_none())
        .expect("one listen observation is unsimulated");
    assert!(p.node_stats(&Tiger, &[(LISTEN, !missing)]).is_some());
    assert!(!p.advance(&Tiger, &LISTEN, &missing));
    assert!(!p.has_kept_tree());
    assert_eq!(p.node_counts(), (0, 0));
    assert!(p.root_particles().is_empty());
    // The next call is exactly a fresh planner's call with the same seed.
    let mut fresh = Pomcp::new(&Tiger, config(3, 4, true)).unwrap();
    let (a1, i1) = p.plan(&Tiger, &Bern(0.3), &mut rng(4));
    let (a2, i2) = fresh.plan(&Tiger, &Bern(0.3), &mut rng(4));
    assert_eq!(a1, a2);
    assert!(i1.same_search(&i2), "{i1:?} vs {i2:?}");

    // With a depth cap of 1 the tree has no history below the root at all.
    let mut p = Pomcp::new(&Tiger, config(100, 1, true)).unwrap();
    p.plan(&Tiger, &Bern(0.5), &mut rng(5));
    assert!(!p.advance(&Tiger, &LISTEN, &true));
    // An action not in the model's list is not in the tree either.
    p.plan(&Tiger, &Bern(0.5), &mut rng(5));
    assert!(!p.advance(&Tiger, &7, &true));
}

#[test]
fn root_particles_are_the_simulations_through_the_new_root_and_follow_bayes() {
    let mut p = Pomcp::new(&Tiger, config(20_000, 3, true)).unwrap();
    p.plan(&Tiger, &Bern(0.5), &mut rng(6));
    let child = p.node_stats(&Tiger, &[(LISTEN, true)]).unwrap();
    assert!(p.advance(&Tiger, &LISTEN, &true));
    let parts = p.root_particles();
    // Every simulation through the node left its state: the creating one (which does not
    // count in N(h)) and the N(h) later ones.
    assert_eq!(parts.len(), child.n as usize + 1);
    assert!(parts.len() > 2000, "{}", parts.len());
    // Rejection sampling from b = 0.5 on hearing left: P(left | heard left) = 0.85.
    let n = parts.len() as f64;
    let left = parts.iter().filter(|&&s| s).count() as f64;
    let sd = (0.85 * 0.15 / n).sqrt();
    assert!((left / n - 0.85).abs() < 5.0 * sd, "{} vs 0.85", left / n);

    // Without keep_particles nothing is recorded.
    let mut q = Pomcp::new(&Tiger, config(2000, 3, false)).unwrap();
    q.plan(&Tiger, &Bern(0.5), &mut rng(6));
    assert!(q.advance(&Tiger, &LISTEN, &true));
    assert!(q.root_particles().is_empty());
}

#[test]
fn reinvigoration_tops_up_with_uniform_copies_of_survivors() {
    let mut r = rng(7);
    let mut b = ParticleSet::new(vec![false; 3]).unwrap();
    assert!(b.reinvigorate(&[true, false], 4000, &mut r));
    assert_eq!(b.len(), 4000);
    assert_eq!(&b.particles()[..2], &[true, false]);
    // The 3998 copies: Binomial(3998, 1/2) trues, sd 31.6.
    let copies = b.particles()[2..].iter().filter(|&&s| s).count() as f64;
    assert!((copies - 1999.0).abs() < 5.0 * 31.6, "{copies}");
    // More survivors than wanted: all are kept, in order, as pomdp-py does.
    let many: Vec<bool> = (0..10).map(|i| i % 3 == 0).collect();
    assert!(b.reinvigorate(&many, 4, &mut r));
    assert_eq!(b.particles(), &many[..]);
    // Deprivation: false, belief unchanged.
    assert!(!b.reinvigorate(&[], 4, &mut r));
    assert_eq!(b.particles(), &many[..]);
    assert_eq!(
        ParticleSet::<bool>::new(Vec::new()),
        Err(FilterError::Empty)
    );
}

/// Plays `steps` real Tiger steps with tree reuse from seeds `(world, agent)` and returns the
/// actions, the planning records' searches and the final belief.
fn episode(world: u64, agent: u64, steps: usize) -> (Vec<u8>, Vec<pomdp::PlanInfo<u8>>, Vec<bool>) {
    let mut p = Pomcp::new(&Tiger, config(500, 3, true)).unwrap();
    let mut w = rng(world);
    let mut g = rng(agent);
    let mut state = Tiger.initial_state(&mut w);
    let mut belief = ParticleSet::new(vec![true, false]).unwrap();
    let (mut acts, mut infos) = (Vec::new(), Vec::new());
    for _ in 0..steps {
        let (a, info) = p.plan(&Tiger, &belief, &mut g);
        let step = Tiger.step(&state, &a, &mut w);
        state = step.state;
        if !(p.advance(&Tiger, &a, &step.obs)
            && belief.reinvigorate(p.root_particles(), 300, &mut g))
        {
            p.reset();
        }
        acts.push(a);
        infos.push(info);
    }
    (acts, infos, belief.particles().to_vec())
}

#[test]
fn same_seed_same_results_with_reuse() {
    let (a1, i1, b1) = episode(8, 9, 12);
    let (a2, i2, b2) = episode(8, 9, 12);
    assert_eq!(a1, a2);
    assert_eq!(b1, b2);
    for (x, y) in i1.iter().zip(&i2) {
        assert!(x.same_search(y));
    }
    // Reuse is in effect: some later step starts from kept statistics.
    assert!(i1.iter().skip(1).any(|i| i.root_n > 500));
    // A different agent seed gives a different search.
    let (_, i3, _) = episode(8, 10, 12);
    assert!(!i1[0].same_search(&i3[0]));
}

/// One action, one observation, reward 1 per step: a chain whose every simulation is
/// countable by hand. Counts `step` calls.
struct Chain {
    steps: std::cell::Cell<u64>,
}

impl Pomdp for Chain {
    type State = u32;
    type Action = u8;
    type Obs = ();
    fn discount(&self) -> f64 {
        0.5
    }
    fn initial_state<R: rand::Rng + ?Sized>(&self, _: &mut R) -> u32 {
        0
    }
    fn step<R: rand::Rng + ?Sized>(&self, s: &u32, _: &u8, _: &mut R) -> pomdp::Step<u32, ()> {
        self.steps.set(self.steps.get() + 1);
        pomdp::Step {
            state: s + 1,
            obs: (),
            reward: 1.0,
        }
    }
    fn actions(&self) -> &[u8] {
        &[0]
    }
}

#[test]
fn extra_tree_step_follows_pomdp_py_depth_convention() {
    // Depth cap d = 3, n = 10 simulations down a chain. Simulation k (1-based) creates the
    // node at depth k and rolls out d - k steps, so the first d simulations take d steps
    // each; from then on every path runs through existing nodes at depths 0..=d: d + 1 steps
    // (pomdp-py) instead of d (ours by default, where nodes stop at depth d - 1).
    let (d, n) = (3u64, 10u64);
    for (extra, steps, sim_return) in [
        (false, n * d, vec![1.75; 10]),
        (true, d * d + (n - d) * (d + 1), {
            let mut v = vec![1.75; 3];
            v.extend([1.875; 7]);
            v
        }),
    ] {
        let chain = Chain {
            steps: std::cell::Cell::new(0),
        };
        let cfg = PomcpConfig {
            search: SearchConfig {
                eps: None,
                max_depth: Some(d as usize),
                max_queries: Some(n),
                ..Default::default()
            },
            extra_tree_step: extra,
            ..Default::default()
        };
        let mut p = Pomcp::new(&chain, cfg).unwrap();
        let (_, info) = p.plan(
            &chain,
            &pomdp::solvers::ParticleSet::new(vec![0u32]).unwrap(),
            &mut rng(1),
        );
        assert_eq!(chain.steps.get(), steps, "extra = {extra}");
        assert_eq!(info.tree_depth, if extra { 3 } else { 2 });
        // Q(root) is the mean of the returns 1 + 1/2 + 1/4 (= 1.75) and, for the paths of
        // d + 1 steps, 1.875.
        let mean = sim_return.iter().sum::<f64>() / n as f64;
        assert!(
            (info.root[0].q - mean).abs() < 1e-12,
            "{} vs {mean}",
            info.root[0].q
        );
    }
}
