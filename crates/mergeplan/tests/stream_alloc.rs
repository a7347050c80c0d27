//! A stream planning step allocates, once warmed up, exactly what a planning call of the
//! paper's model allocates in the same search: a fixed count per call (2 here, the root's
//! record among them), nothing that grows with the tree, the filters or the k vehicles. The
//! counting allocator of the toolkit's own allocation tests, on the learned agent (filters
//! and search) replaying a trial of AutonomousMerging.jl's scene a second time.

#[path = "../../pomdp/tests/alloc/counting.rs"]
mod counting;

use merge_planner::model::MergePomdp;
use merge_planner::stream_agent::{StreamAgent, StreamStrategy};
use merge_planner::stream_belief::StreamBelief;
use merge_planner::stream_model::StreamPomdp;
use mergeplan::stream_study::autonomous_merging;
use pomdp::solvers::PomcpowConfig;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use traffic::scene::SceneModel;
use traffic::stream::StreamScene;
use traffic::stream_world::StreamWorld;

const N: usize = 64;

/// One trial with `agent`: (allocations inside `act`, planning calls).
fn trial(agent: &mut StreamAgent<N, 4>, seed: u64) -> (usize, usize) {
    let study = autonomous_merging();
    let m = SceneModel::from_config(&study.config.scenario).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let cars = study.traffic.sample::<N, _>(&m, study.world.dt, &mut rng);
    let mut world = StreamWorld::new(
        m,
        study.world,
        StreamScene::<N>::new(study.ego_start, &cars).unwrap(),
    );
    agent.reset();
    let (mut allocs, mut plans) = (0, 0);
    loop {
        let obs = world.observe(&mut rng);
        let truth = *world.scene();
        let mut jerk = 0.0;
        allocs += counting::allocations_during(|| {
            let (j, info) = agent.act(&obs, &truth, &mut rng);
            plans += usize::from(info.is_some());
            jerk = j;
        });
        if world.step(jerk).is_some() {
            return (allocs, plans);
        }
    }
}

#[test]
fn a_warmed_up_stream_planning_step_allocates_only_its_root_record() {
    let study = autonomous_merging();
    let cfg = study.config.agent();
    let mut model = StreamPomdp::<4>::new(MergePomdp::for_planner(&cfg).unwrap());
    model.collision_penalty = study.collision_penalty;
    model.ramp_is_a_lane = true;
    let mut search = PomcpowConfig {
        search: cfg.planner.search.clone(),
        ..PomcpowConfig::default()
    };
    search.search.max_queries = Some(200);
    let mut agent = StreamAgent::<N, 4>::new(
        model,
        MergePomdp::for_filter(&cfg).unwrap(),
        search,
        StreamBelief::new(&cfg.filter, study.world.sensing_range).unwrap(),
        StreamStrategy::Learned,
    )
    .unwrap();
    let (first, _) = trial(&mut agent, 5);
    let (again, plans) = trial(&mut agent, 5);
    assert!(first > again, "warming up allocates: {first} then {again}");
    assert!(plans > 10, "{plans} planning calls");
    let per_call = paper_planning_call_allocations();
    assert_eq!(
        again,
        per_call * plans,
        "{again} allocations in {plans} planning calls; the paper's model: {per_call} per call"
    );
}

/// What one warmed-up POMCPOW call on the paper's model allocates (the reference).
fn paper_planning_call_allocations() -> usize {
    use merge_planner::model::MergeState;
    use pomdp::{Belief, Planner};
    struct At(MergeState);
    impl Belief<MergeState> for At {
        fn sample<R: rand::Rng + ?Sized>(&self, _: &mut R) -> MergeState {
            self.0
        }
    }
    let study = autonomous_merging();
    let m = MergePomdp::for_planner(&study.config.agent()).unwrap();
    let at = At(MergeState {
        scene: m.initial_scene,
        c: 0.5,
        driver: m.nominal_driver(),
        beside: false,
    });
    let mut search = PomcpowConfig::default();
    search.search.max_queries = Some(200);
    let mut p = pomdp::solvers::Pomcpow::new(&m, search).unwrap();
    p.plan(&m, &at, &mut Xoshiro256PlusPlus::seed_from_u64(1));
    counting::allocations_during(|| {
        p.plan(&m, &at, &mut Xoshiro256PlusPlus::seed_from_u64(1));
    })
}
