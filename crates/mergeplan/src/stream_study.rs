//! Merging into a stream of traffic, trial by trial and in aggregate: the ego of a
//! strategy ([`merge_planner::stream_agent`]) in the point-mass stream world
//! ([`traffic::stream_world`]), every strategy on the same traffic (trial `k` draws the
//! same vehicles and drivers for each), and the table of collisions, timeouts and times
//! with their 95 % intervals.
//!
//! [`autonomous_merging`] is the scene of AutonomousMerging.jl (Bouton et al., ITSC 2019):
//! its road, traffic and step, with our reward and planner.

use crate::config::Config;
use crate::estimation_benchmark::mean_ci;
use crate::experiment_config::splitmix64;
use merge_planner::model::MergePomdp;
use merge_planner::stream_agent::{StreamAgent, StreamStrategy};
use merge_planner::stream_belief::StreamBelief;
use merge_planner::stream_model::StreamPomdp;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;
use std::time::Instant;
use traffic::metrics::{Z95, wilson_interval};
use traffic::scene::SceneModel;
use traffic::stream::StreamScene;
use traffic::stream_world::{StreamEnd, StreamTraffic, StreamWorld, StreamWorldConfig};
use traffic::vehicle::Lon;

/// The most main-lane vehicles of a stream trial.
pub const STREAM_CAPACITY: usize = 64;

/// A stream study: the configuration (road, ego, reward, planner, filter), the traffic,
/// the world, the ego's start and the planner's `k`.
#[derive(Debug, Clone)]
pub struct StreamStudy {
    /// Road, ego, reward, planner and filter settings.
    pub config: Config,
    /// The main-lane traffic.
    pub traffic: StreamTraffic,
    /// The world's step, limits and sensor.
    pub world: StreamWorldConfig,
    /// The ego's state at the start (path coordinates).
    pub ego_start: Lon,
    /// The vehicles the planner plans over (1, 2, 4 or 8).
    pub k: usize,
    /// The planner's penalty of a collision (which ends its episode).
    pub collision_penalty: f64,
}

/// AutonomousMerging.jl's scene: a 50 m ramp, traffic at 10 to 14 cars per 150 m with
/// desired speeds 4, 5 or 6 m/s and c = 0 or 1 at 50/50 ([`StreamTraffic::autonomous_merging`]),
/// the ego entering at 10 m/s, steps of 0.5 s, a timeout at 100 steps, success 50 m past
/// the merge point (the end of their main lane). Our reward with the hard-brake distance
/// at 5 m (a bumper gap of half a metre at their density, where 15 m would forbid every
/// gap), the reference speed at the traffic's 5 m/s, jerks of up to 4 m/s^3.
pub fn autonomous_merging() -> StreamStudy {
    let text = "\
[scenario.road]
merge_length = 50.0
[scenario.ego]
distance_to_merge = 50.0
speed = 10.0
v_ref = 5.0
jerk_min = -4.0
jerk_max = 4.0
accel_min = -4.0
accel_max = 3.0
[scenario.trailing]
speed = 3.5
[scenario.trailing.idm]
v0 = 5.3
time_headway = 1.5
s0 = 2.0
a_max = 2.0
b_comf = 2.0
[world]
planner_dt = 0.5
[world.safety]
d_safety = 5.0
[reward]
d_safety = 5.0
[planner]
actions = [-4.0, -2.0, 0.0, 2.0, 4.0]
max_queries = 300
max_depth = 20
";
    let config = Config::from_toml_str(text).expect("the scene's settings are valid");
    StreamStudy {
        config,
        traffic: StreamTraffic::autonomous_merging(),
        world: StreamWorldConfig {
            dt: 0.5,
            max_time: 50.0,
            end_past_merge: 50.0,
            sensing_range: 50.0,
            position_std: 0.1,
            speed_std: 0.1,
            hard_brake_decel: 4.0,
        },
        ego_start: Lon {
            s: -50.0,
            v: 10.0,
            a: 0.0,
        },
        k: 4,
        collision_penalty: 1000.0,
    }
}

/// One trial's row.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamRecord {
    /// The strategy.
    pub strategy: StreamStrategy,
    /// The trial (the same traffic for every strategy).
    pub trial: u64,
    /// How it ended.
    pub end: StreamEnd,
    /// When it ended, s.
    pub time: f64,
    /// When the ego reached the merge point, s.
    pub time_to_merge: Option<f64>,
    /// The gap taken ([`traffic::stream_world::StreamOutcome::gap_rank`]).
    pub gap_rank: Option<i64>,
    /// Main-lane drivers who braked hard.
    pub hard_braked: usize,
    /// Smallest ego-vehicle centre distance, m.
    pub min_distance: f64,
    /// Planning time per step: median and largest, ms.
    pub plan_ms: (f64, f64),
}

/// One step of a traced trial: the true state at its start and the jerk held.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamStep {
    /// Time, s.
    pub time: f64,
    /// The ego.
    pub ego: Lon,
    /// The jerk held over the step, m/s^3.
    pub jerk: f64,
    /// Wall time of the agent's update and plan for this step, ms.
    pub plan_ms: f64,
    /// The main-lane vehicles within 30 m of the ego's projection: id, position, speed, c.
    pub near: Vec<(u32, f64, f64, f64)>,
}

/// Runs trial `trial` of `study` with `strategy`, from the study seed `seed`.
pub fn run_trial(
    study: &StreamStudy,
    strategy: StreamStrategy,
    seed: u64,
    trial: u64,
) -> StreamRecord {
    run_traced(study, strategy, seed, trial, None)
}

/// [`run_trial`], with its steps pushed onto `trace` when given.
pub fn run_traced(
    study: &StreamStudy,
    strategy: StreamStrategy,
    seed: u64,
    trial: u64,
    trace: Option<&mut Vec<StreamStep>>,
) -> StreamRecord {
    match study.k {
        1 => run_k::<1>(study, strategy, seed, trial, trace),
        2 => run_k::<2>(study, strategy, seed, trial, trace),
        4 => run_k::<4>(study, strategy, seed, trial, trace),
        _ => run_k::<8>(study, strategy, seed, trial, trace),
    }
}

fn run_k<const K: usize>(
    study: &StreamStudy,
    strategy: StreamStrategy,
    seed: u64,
    trial: u64,
    mut trace: Option<&mut Vec<StreamStep>>,
) -> StreamRecord {
    let agent_cfg = study.config.agent();
    let plan = MergePomdp::for_planner(&agent_cfg).expect("validated");
    let filter = MergePomdp::for_filter(&agent_cfg).expect("validated");
    let scene_model = SceneModel::from_config(&study.config.scenario).expect("validated");
    // One stream per purpose, so that the traffic is the trial's whatever the strategy.
    let base = splitmix64(seed, trial);
    let mut traffic_rng = Xoshiro256PlusPlus::seed_from_u64(splitmix64(base, 1));
    let mut sensor_rng = Xoshiro256PlusPlus::seed_from_u64(splitmix64(base, 2));
    let mut agent_rng = Xoshiro256PlusPlus::seed_from_u64(splitmix64(base, 3));
    let cars =
        study
            .traffic
            .sample::<STREAM_CAPACITY, _>(&scene_model, study.world.dt, &mut traffic_rng);
    let scene =
        StreamScene::<STREAM_CAPACITY>::new(study.ego_start, &cars).expect("drawn in lane order");
    let mut world = StreamWorld::new(scene_model, study.world, scene);
    // The configured [planner]: its search and its widening, as the paper's planner uses.
    let search = agent_cfg.planner.pomcpow();
    let belief = StreamBelief::<STREAM_CAPACITY>::new(&agent_cfg.filter, study.world.sensing_range)
        .expect("validated");
    let mut model = StreamPomdp::<K>::new(plan);
    model.collision_penalty = study.collision_penalty;
    model.ramp_is_a_lane = true;
    let mut agent = StreamAgent::<STREAM_CAPACITY, K>::new(model, filter, search, belief, strategy)
        .expect("validated");
    let mut ms = Vec::new();
    let end = loop {
        let obs = world.observe(&mut sensor_rng);
        let t0 = Instant::now();
        let (jerk, _) = agent.act(&obs, world.scene(), &mut agent_rng);
        ms.push(t0.elapsed().as_secs_f64() * 1e3);
        if let Some(t) = trace.as_deref_mut() {
            let sc = world.scene();
            let near = sc
                .vehicles()
                .iter()
                .filter(|v| (v.lon.s - sc.ego.s).abs() <= 30.0)
                .map(|v| {
                    let c = match v.driver {
                        traffic::stream::MainDriver::Cidm(d) => d.c,
                        traffic::stream::MainDriver::ConstantSpeed => f64::NAN,
                    };
                    (v.id, v.lon.s, v.lon.v, c)
                })
                .collect();
            t.push(StreamStep {
                time: world.outcome().time,
                ego: sc.ego,
                jerk,
                plan_ms: ms[ms.len() - 1],
                near,
            });
        }
        if let Some(end) = world.step(jerk) {
            break end;
        }
    };
    ms.sort_by(f64::total_cmp);
    let o = world.outcome();
    StreamRecord {
        strategy,
        trial,
        end,
        time: o.time,
        time_to_merge: o.time_to_merge,
        gap_rank: o.gap_rank,
        hard_braked: o.hard_braked,
        min_distance: o.min_distance,
        plan_ms: (ms[ms.len() / 2], ms[ms.len() - 1]),
    }
}

/// Every strategy on trials `0..trials`, in parallel; rows in (strategy, trial) order,
/// the same whatever the thread count.
pub fn run_study(
    study: &StreamStudy,
    strategies: &[StreamStrategy],
    seed: u64,
    trials: u64,
) -> Vec<StreamRecord> {
    let jobs: Vec<(StreamStrategy, u64)> = strategies
        .iter()
        .flat_map(|&s| (0..trials).map(move |t| (s, t)))
        .collect();
    jobs.par_iter()
        .map(|&(s, t)| run_trial(study, s, seed, t))
        .collect()
}

/// One strategy's aggregate.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamSummary {
    /// The strategy.
    pub strategy: StreamStrategy,
    /// Trials.
    pub n: usize,
    /// Collisions, and their rate's Wilson 95 % interval.
    pub collisions: (usize, (f64, f64)),
    /// Timeouts, and their interval.
    pub timeouts: (usize, (f64, f64)),
    /// Mean trial time over every trial (a timeout counts its whole time), s, and its 95 %
    /// interval (normal, from the standard error).
    pub mean_time: (f64, (f64, f64)),
    /// Mean time to the merge point over the trials that reached it, s.
    pub mean_time_to_merge: (f64, (f64, f64)),
    /// Trials in which the gap taken was the oracle's on the same traffic (when an oracle
    /// ran), of those where both merged.
    pub oracle_gap: Option<(usize, usize)>,
    /// Mean number of main-lane drivers who braked hard per trial.
    pub hard_braked_mean: f64,
    /// Median and largest planning time per step over the trials, ms.
    pub plan_ms: (f64, f64),
}

/// A mean and its normal 95 % interval ([`mean_ci`]'s half-width either side).
fn mean_interval(x: &[f64]) -> (f64, (f64, f64)) {
    let (m, h) = mean_ci(x);
    (m, (m - h, m + h))
}

/// The aggregate per strategy of `records` (in the strategies' order).
pub fn summarize(records: &[StreamRecord], strategies: &[StreamStrategy]) -> Vec<StreamSummary> {
    let oracle: Vec<&StreamRecord> = records
        .iter()
        .filter(|r| r.strategy == StreamStrategy::Oracle)
        .collect();
    strategies
        .iter()
        .map(|&s| {
            let rs: Vec<&StreamRecord> = records.iter().filter(|r| r.strategy == s).collect();
            let n = rs.len();
            let count = |e| rs.iter().filter(|r| r.end == e).count();
            let (col, to) = (count(StreamEnd::Collision), count(StreamEnd::Timeout));
            let times: Vec<f64> = rs.iter().map(|r| r.time).collect();
            let merges: Vec<f64> = rs.iter().filter_map(|r| r.time_to_merge).collect();
            let oracle_gap = (!oracle.is_empty()).then(|| {
                let mut both = 0;
                let mut same = 0;
                for r in &rs {
                    if let Some(o) = oracle.iter().find(|o| o.trial == r.trial)
                        && let (Some(a), Some(b)) = (r.gap_rank, o.gap_rank)
                    {
                        both += 1;
                        same += usize::from(a == b);
                    }
                }
                (same, both)
            });
            let mut med: Vec<f64> = rs.iter().map(|r| r.plan_ms.0).collect();
            med.sort_by(f64::total_cmp);
            let max = rs.iter().map(|r| r.plan_ms.1).fold(0.0, f64::max);
            StreamSummary {
                strategy: s,
                n,
                collisions: (col, wilson_interval(col as u64, n as u64, Z95)),
                timeouts: (to, wilson_interval(to as u64, n as u64, Z95)),
                mean_time: mean_interval(&times),
                mean_time_to_merge: mean_interval(&merges),
                oracle_gap,
                hard_braked_mean: rs.iter().map(|r| r.hard_braked as f64).sum::<f64>()
                    / n.max(1) as f64,
                plan_ms: (med.get(med.len() / 2).copied().unwrap_or(f64::NAN), max),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trials_are_reproducible_and_every_strategy_meets_the_same_traffic() {
        let mut study = autonomous_merging();
        study.config.planner.search.max_queries = Some(60);
        let a = run_trial(&study, StreamStrategy::Learned, 7, 3);
        let b = run_trial(&study, StreamStrategy::Learned, 7, 3);
        assert_eq!(
            (a.end, a.time.to_bits(), a.gap_rank),
            (b.end, b.time.to_bits(), b.gap_rank)
        );
        // The traffic of a trial does not depend on the strategy.
        let m = SceneModel::from_config(&study.config.scenario).unwrap();
        let draw = |trial| {
            let base = splitmix64(7, trial);
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(splitmix64(base, 1));
            study
                .traffic
                .sample::<STREAM_CAPACITY, _>(&m, 0.5, &mut rng)
        };
        assert_eq!(draw(3), draw(3));
        assert_ne!(draw(3), draw(4));
    }
}
