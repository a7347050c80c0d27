//! POMCP tree reuse must not allocate once warmed up: a counting global allocator checks that
//! replaying the same seeded episode (plan, advance, reinvigorate at every step) allocates
//! only the root statistics of each `PlanInfo`, once the arenas and particle buffers have
//! grown to their working size.

use crate::counting::*;

use crate::common::*;
use pomdp::particle::ParticleSet;
use pomdp::solvers::{Pomcp, PomcpConfig, SearchConfig};
use pomdp::{Planner, Pomdp};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// One seeded episode of `steps` steps; returns (allocations, plan calls, kept trees).
fn episode(
    p: &mut Pomcp<Tiger>,
    belief: &mut ParticleSet<bool>,
    steps: usize,
) -> (usize, usize, usize) {
    let before = allocations();
    let mut w = Xoshiro256PlusPlus::seed_from_u64(11);
    let mut g = Xoshiro256PlusPlus::seed_from_u64(12);
    p.reset();
    belief.reinvigorate(&[true, false], 1000, &mut g);
    let mut state = Tiger.initial_state(&mut w);
    let mut kept = 0;
    for _ in 0..steps {
        let (a, _info) = p.plan(&Tiger, &*belief, &mut g);
        let step = Tiger.step(&state, &a, &mut w);
        state = step.state;
        if p.advance(&Tiger, &a, &step.obs) && belief.reinvigorate(p.root_particles(), 1000, &mut g)
        {
            kept += 1;
        } else {
            p.reset();
        }
    }
    (allocations() - before, steps, kept)
}

#[test]
fn warmed_up_reuse_allocates_only_the_info() {
    let config = PomcpConfig {
        search: SearchConfig {
            exploration: 110.0,
            ucb_log_offset: 1.0,
            eps: None,
            max_depth: Some(6),
            max_queries: Some(5000),
            ..Default::default()
        },
        keep_particles: true,
        ..Default::default()
    };
    let mut p = Pomcp::new(&Tiger, config).unwrap();
    let mut belief = ParticleSet::new(vec![true, false]).unwrap();
    let (first, _, kept) = episode(&mut p, &mut belief, 15);
    // The counter must see the warm-up growth, and the episode must exercise re-rooting.
    assert!(first > 20, "{first}");
    assert!(kept >= 5, "{kept}");
    // The two arenas trade places at every re-rooting, so let each reach the largest size
    // any step needs, then replay once more.
    for _ in 0..4 {
        episode(&mut p, &mut belief, 15);
    }
    let (last, plans, _) = episode(&mut p, &mut belief, 15);
    assert_eq!(last, plans, "one allocation (PlanInfo::root) per plan call");
}
