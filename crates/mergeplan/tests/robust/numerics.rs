//! Degenerate numerics end to end, each with its documented outcome (ROBUSTNESS.md):
//! - an observation far from every particle: all weights 0, the configured recovery runs
//!   (default: restart from the uniform prior); the grid filter weighs in log space, so it
//!   takes the exact Bayes update instead;
//! - NaN or infinite values from the sensor: the weights are degenerate (at once, or at the
//!   next update through the propagation from that observation), the recovery runs;
//!   `keep_previous` keeps what was learned, `reinitialize` restarts; planning goes on and
//!   returns one of the configured jerks;
//! - zero speeds: an ego that could start at 0 m/s is a configuration error; a stopped
//!   lead car or an all-stopped observation plans and runs normally;
//! - vehicles starting overlapped: the trial ends at t = 0 as a collision, with 0 steps;
//! - a planner budget of 1 query runs 1 query per step; 0 without a time budget is a
//!   configuration error.
//!
//! No result is NaN in any of them.

use merge_planner::estimator::Estimator;
use merge_planner::model::{MergeObs, MergePomdp, MergeState};
use merge_planner::strategy::Agent;
use mergeplan::config::{Config, EstimatorKind, RecoveryKind};
use mergeplan::record::{StrategyName, TrialRecord, TrialSpec};
use mergeplan::trial::{TrialError, run_trial};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

fn rng(seed: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(seed)
}

fn quick() -> Config {
    let mut cfg = Config::default();
    cfg.planner.search.max_queries = Some(20);
    cfg.filter.particles = 200;
    cfg
}

/// No NaN anywhere; only `min_ttc` may be infinite (+inf: never closing).
fn record_sane(r: &TrialRecord) {
    let plain = [
        r.c_true,
        r.discounted_return,
        r.undiscounted_return,
        r.max_abs_accel,
        r.max_abs_jerk,
        r.plan_ms_median,
        r.plan_ms_max,
        r.iterations_mean,
    ];
    assert!(plain.iter().all(|x| x.is_finite()), "{r:?}");
    assert!(!r.min_ttc.is_nan() && r.min_ttc >= 0.0, "{r:?}");
    for x in [r.hard_brake_time, r.time_to_merge, r.final_c_estimate]
        .into_iter()
        .flatten()
    {
        assert!(x.is_finite(), "{r:?}");
    }
    // And it survives the CSV file.
    let mut w = csv::Writer::from_writer(Vec::new());
    w.serialize(r).unwrap();
    let bytes = w.into_inner().unwrap();
    let back: TrialRecord = csv::Reader::from_reader(bytes.as_slice())
        .deserialize()
        .next()
        .unwrap()
        .unwrap();
    assert_eq!(&back, r);
}

fn spec(strategy: StrategyName, c: f64, seed: u64) -> TrialSpec {
    TrialSpec {
        strategy,
        c_true: c,
        trial_id: 0,
        seed,
    }
}

/// Observations of the filter model's own deterministic transition with true c = 1 from
/// the nominal scene: T yields (c = 1 > TTM_E / TTM_T = 0.966), so the posterior moves to
/// the top of [0, 1].
fn cooperative_observations(model: &MergePomdp, n: usize) -> Vec<MergeObs> {
    let mut s = MergeState {
        scene: model.initial_scene,
        c: 1.0,
        driver: model.nominal_driver(),
        beside: false,
    };
    let mut out = vec![MergeObs::exact(&s.scene)];
    for _ in 0..n {
        s = model.transition(&s, 0.0);
        out.push(MergeObs::exact(&s.scene));
    }
    out
}

fn estimator(cfg: &Config, model: &MergePomdp, first: &MergeObs, seed: u64) -> Estimator {
    Estimator::new(&cfg.filter, model, first, &mut rng(seed)).unwrap()
}

#[test]
fn observation_far_from_every_particle_restarts_the_particle_filter_from_the_prior() {
    let mut cfg = Config::default();
    cfg.filter.particles = 4000;
    let model = MergePomdp::for_filter(&cfg.agent()).unwrap();
    let obs = cooperative_observations(&model, 12);
    let mut r = rng(1);
    let mut est = estimator(&cfg, &model, &obs[0], 1);
    for o in &obs[1..12] {
        est.update(&model, 0.0, o, &mut r);
    }
    assert!(est.estimate().mean > 0.8, "{:?}", est.estimate());
    assert_eq!(est.recoveries(), 0);
    // T observed 10 km from where any particle put it: every weight underflows to 0.
    let mut far = obs[12];
    far.trailing_s += 1e4;
    est.update(&model, 0.0, &far, &mut r);
    assert_eq!(est.recoveries(), 1);
    // Fresh c ~ U(0, 1) for every particle, then one dithering move (symmetric, clamped
    // symmetrically): mean 1/2 with standard error sqrt(1/12 / K) = 0.0046.
    let e = est.estimate();
    assert!(
        (e.mean - 0.5).abs() < 5.0 * (1.0 / 12.0 / 4000.0f64).sqrt(),
        "{e:?}"
    );
    assert!(
        (e.q05 - 0.05).abs() < 0.03 && (e.q95 - 0.95).abs() < 0.03,
        "{e:?}"
    );
}

/// The dithering kernel of the grid filter, written out: 1/3 stays, 1/3 to each of
/// i -+ m, clamped to the end points.
fn dither_kernel(p: &[f64], m: usize) -> Vec<f64> {
    let n = p.len();
    let mut out = vec![0.0; n];
    for i in 0..n {
        let third = p[i] / 3.0;
        out[i] += third;
        out[i.saturating_sub(m)] += third;
        out[(i + m).min(n - 1)] += third;
    }
    out
}

#[test]
fn observation_far_from_every_grid_point_is_weighed_exactly_in_log_space() {
    // The grid filter works in log space, so a far observation does not underflow: the
    // posterior is the exact Bayes update (mass on the points whose prediction is nearest).
    let mut cfg = Config::default();
    cfg.filter.kind = EstimatorKind::Grid;
    cfg.filter.grid_points = 101;
    let model = MergePomdp::for_filter(&cfg.agent()).unwrap();
    let obs = cooperative_observations(&model, 12);
    let mut r = rng(2);
    let mut est = estimator(&cfg, &model, &obs[0], 2);
    for o in &obs[1..12] {
        est.update(&model, 0.0, o, &mut r);
    }
    assert!(est.estimate().mean > 0.8);
    let Estimator::Grid(g) = &est else {
        panic!("grid expected")
    };
    let prior = g.probabilities().to_vec();
    let mut far = obs[12];
    far.trailing_s -= 1e4;
    // Reference: log prior + Gaussian log-likelihood of T's position and speed predicted
    // from the last observed scene, normalised by log-sum-exp, then the dithering kernel.
    let n = prior.len();
    let (sp, sv) = (
        cfg.derived().filter_position_std,
        cfg.derived().filter_speed_std,
    );
    let ll: Vec<f64> = (0..n)
        .map(|i| {
            let c = i as f64 / (n - 1) as f64;
            let pred = model.transition(
                &MergeState {
                    scene: obs[11].scene(),
                    c,
                    driver: model.nominal_driver(),
                    beside: false,
                },
                0.0,
            );
            let zs = (far.trailing_s - pred.scene.trailing.s) / sp;
            let zv = (far.trailing_v - pred.scene.trailing.v) / sv;
            prior[i].ln() - 0.5 * zs * zs - 0.5 * zv * zv
        })
        .collect();
    let max = ll.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let w: Vec<f64> = ll.iter().map(|l| (l - max).exp()).collect();
    let total: f64 = w.iter().sum();
    let post: Vec<f64> = w.iter().map(|x| x / total).collect();
    let expected = dither_kernel(&post, 5);
    est.update(&model, 0.0, &far, &mut r);
    assert_eq!(est.recoveries(), 0);
    let Estimator::Grid(g) = &est else {
        panic!("grid expected")
    };
    for (a, b) in g.probabilities().iter().zip(&expected) {
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }
    let e = est.estimate();
    assert!((0.0..=1.0).contains(&e.mean) && e.q05 <= e.q95);
}

#[test]
fn non_finite_observation_resets_the_grid_to_the_dithered_uniform() {
    let mut cfg = Config::default();
    cfg.filter.kind = EstimatorKind::Grid;
    cfg.filter.grid_points = 101;
    let model = MergePomdp::for_filter(&cfg.agent()).unwrap();
    let obs = cooperative_observations(&model, 12);
    let mut r = rng(2);
    let mut est = estimator(&cfg, &model, &obs[0], 2);
    for o in &obs[1..12] {
        est.update(&model, 0.0, o, &mut r);
    }
    let mut bad = obs[12];
    bad.trailing_s = f64::NAN;
    est.update(&model, 0.0, &bad, &mut r);
    assert_eq!(est.recoveries(), 1);
    // Exact reference: the uniform 1/n through the dithering kernel (m = 0.05 * 100).
    let expected = dither_kernel(&[1.0 / 101.0; 101], 5);
    let Estimator::Grid(g) = &est else {
        panic!("grid expected")
    };
    for (a, b) in g.probabilities().iter().zip(&expected) {
        assert!((a - b).abs() < 1e-15, "{a} vs {b}");
    }
    // Symmetric about 1/2.
    assert!((est.estimate().mean - 0.5).abs() < 1e-12);
}

#[test]
fn non_finite_sensor_values_run_the_recovery_and_never_give_nan() {
    let fields: [fn(&mut MergeObs) -> &mut f64; 7] = [
        |o| &mut o.ego_s,
        |o| &mut o.ego_v,
        |o| &mut o.ego_a,
        |o| &mut o.trailing_s,
        |o| &mut o.trailing_v,
        |o| &mut o.lead_s,
        |o| &mut o.lead_v,
    ];
    for kind in [EstimatorKind::Particle, EstimatorKind::Grid] {
        for recovery in [RecoveryKind::Reinitialize, RecoveryKind::KeepPrevious] {
            for (fi, field) in fields.iter().enumerate() {
                for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let mut cfg = Config::default();
                    cfg.filter.kind = kind;
                    cfg.filter.recovery = recovery;
                    cfg.filter.particles = 2000;
                    cfg.filter.grid_points = 101;
                    let model = MergePomdp::for_filter(&cfg.agent()).unwrap();
                    let obs = cooperative_observations(&model, 14);
                    let mut r = rng(3);
                    let mut est = estimator(&cfg, &model, &obs[0], 3);
                    for o in &obs[1..12] {
                        est.update(&model, 0.0, o, &mut r);
                    }
                    let learned = est.estimate().mean;
                    assert!(learned > 0.8);
                    let mut o = obs[12];
                    *field(&mut o) = bad;
                    est.update(&model, 0.0, &o, &mut r);
                    // The next good observation is propagated from the bad one.
                    est.update(&model, 0.0, &obs[13], &mut r);
                    est.update(&model, 0.0, &obs[14], &mut r);
                    let e = est.estimate();
                    let what = format!("{kind:?} {recovery:?} field {fi} = {bad}: {e:?}");
                    for x in [e.mean, e.q05, e.q95] {
                        assert!((0.0..=1.0).contains(&x), "{what}");
                    }
                    // Only T's observed position and speed enter the likelihood, and the
                    // ego's and L's only through the propagation; a bad lead position
                    // behind T, or a bad acceleration of the ego, can leave the weights
                    // usable; every other case recovers at least once.
                    let recovered = est.recoveries();
                    assert!(recovered <= 2, "{what}");
                    if recovered > 0 {
                        match recovery {
                            // What was learned survives.
                            RecoveryKind::KeepPrevious => assert!(e.mean > 0.7, "{what}"),
                            // Back near the prior (two good updates since cannot move
                            // it past 0.8 from 1/2 at K = 2000 or the grid).
                            RecoveryKind::Reinitialize => assert!(e.mean < learned, "{what}"),
                        }
                    }
                    if fi == 3 || fi == 4 {
                        // T's own observation: degenerate at once.
                        assert!(recovered >= 1, "{what}");
                    }
                }
            }
        }
    }
}

#[test]
fn planning_on_non_finite_observations_returns_a_configured_jerk() {
    let cfg = quick();
    let model = MergePomdp::for_planner(&cfg.agent()).unwrap();
    let good = MergeObs::exact(&model.initial_scene);
    for strategy in StrategyName::ALL {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300] {
            let mut agent = Agent::new(&cfg.agent(), strategy, 1.0).unwrap();
            let mut r = rng(4);
            let mut o = good;
            o.trailing_s = bad;
            o.ego_v = bad;
            for obs in [good, o, good, good] {
                let d = agent.act(&obs, &mut r);
                if strategy != StrategyName::Sidm {
                    assert!(
                        cfg.planner.actions.contains(&d.jerk),
                        "{strategy} {bad}: {d:?}"
                    );
                    assert_eq!(d.iterations, 20);
                }
                if let Some(e) = d.estimate {
                    assert!((0.0..=1.0).contains(&e.mean) && e.q05 <= e.q95, "{e:?}");
                }
            }
        }
    }
}

#[test]
fn zero_ego_speed_is_refused_naming_the_field() {
    let mut cfg = quick();
    cfg.scenario.ego.speed = 0.0;
    cfg.scenario.jitter.ego_speed = 0.0;
    let err = run_trial(&cfg, &spec(StrategyName::Fixed0, 0.0, 1), false).unwrap_err();
    match &err {
        TrialError::Config(mergeplan::config::ConfigError::Traffic(
            traffic::error::TrafficConfigError::Inconsistent { field, value, .. },
        )) => assert_eq!((field.as_str(), *value), ("scenario.ego.speed", 0.0)),
        other => panic!("{other:?}"),
    }
    assert!(err.to_string().contains("scenario.ego.speed = 0"), "{err}");
    assert!(Config::from_toml_str("[scenario.ego]\nspeed = 0.5").is_err());
}

#[test]
fn stopped_vehicles_plan_and_run_without_nan() {
    // A lead car standing still 40 m ahead of T: T must stop behind it.
    let mut cfg = quick();
    cfg.scenario.lead.speed = Some(0.0);
    cfg.scenario.lead.gap = Some(40.0);
    for strategy in StrategyName::ALL {
        let out = run_trial(&cfg, &spec(strategy, 0.0, 5), false).unwrap();
        record_sane(&out.record);
    }
    // Everything observed at a standstill: the time to merge is infinite for everyone.
    let model = MergePomdp::for_planner(&cfg.agent()).unwrap();
    let mut still = model.initial_scene;
    still.ego.v = 0.0;
    still.trailing.v = 0.0;
    still.lead.v = 0.0;
    let obs = MergeObs::exact(&still);
    for strategy in StrategyName::ALL {
        let mut agent = Agent::new(&cfg.agent(), strategy, 0.5).unwrap();
        let mut r = rng(6);
        let d = agent.act(&obs, &mut r);
        let d2 = agent.act(&obs, &mut r);
        if strategy != StrategyName::Sidm {
            assert!(cfg.planner.actions.contains(&d.jerk));
            assert!(cfg.planner.actions.contains(&d2.jerk));
        }
    }
    // The model's step from a standstill is finite and the reward is -v_ref exactly.
    let s = model.transition(
        &MergeState {
            scene: still,
            c: 0.5,
            driver: model.nominal_driver(),
            beside: false,
        },
        0.0,
    );
    assert_eq!(s.scene.ego.s, still.ego.s);
    assert_eq!(model.state_reward(&s), -cfg.scenario.ego.v_ref);
}

#[test]
fn vehicles_starting_overlapped_end_the_trial_at_once_as_a_collision() {
    // E and T both 0.5 m before the merge point (T placed by the TTM offset 0 at the same
    // speed, no jitter): their footprints overlap at t = 0.
    let mut cfg = quick();
    let sc = &mut cfg.scenario;
    sc.ego.distance_to_merge = 0.5;
    sc.trailing.speed = sc.ego.speed;
    sc.trailing.ttm_offset_min = 0.0;
    sc.trailing.ttm_offset_max = 0.0;
    sc.jitter.ego_position = 0.0;
    sc.jitter.ego_speed = 0.0;
    sc.jitter.trailing_position = 0.0;
    sc.jitter.trailing_speed = 0.0;
    for strategy in StrategyName::ALL {
        let out = run_trial(&cfg, &spec(strategy, 1.0, 7), true).unwrap();
        let r = &out.record;
        record_sane(r);
        assert!(r.collision, "{r:?}");
        assert_eq!(r.steps, 0);
        assert!(out.trace.unwrap().is_empty());
        assert_eq!((r.discounted_return, r.undiscounted_return), (0.0, 0.0));
        assert_eq!(r.min_ttc, 0.0);
        assert!(r.close_approach && r.close_approach_time == Some(0.0));
        // Nobody braked: the trial ended before its first step.
        assert!(!r.hard_brake);
        assert_eq!(r.time_to_merge, None);
        assert_eq!((r.plan_ms_median, r.iterations_mean), (0.0, 0.0));
        assert_eq!(r.final_c_estimate, None);
    }
}

#[test]
fn planner_budget_of_one_query_and_of_none() {
    let mut cfg = quick();
    cfg.planner.search.max_queries = Some(1);
    for strategy in [
        StrategyName::Learned,
        StrategyName::Fixed1,
        StrategyName::Oracle,
    ] {
        let out = run_trial(&cfg, &spec(strategy, 0.0, 8), false).unwrap();
        record_sane(&out.record);
        assert_eq!(out.record.iterations_mean, 1.0);
        assert!(out.record.steps > 0);
    }
    // 0 queries and no time budget: planning would never start.
    cfg.planner.search.max_queries = None;
    let err = run_trial(&cfg, &spec(StrategyName::Fixed0, 0.0, 8), false).unwrap_err();
    assert!(
        err.to_string()
            .starts_with("planner.max_queries = 0 is out of range"),
        "{err}"
    );
    // 0 queries with a time budget is valid; whatever the clock allows, nothing is NaN.
    cfg.planner.search.max_time = Some(std::time::Duration::from_micros(50));
    let out = run_trial(&cfg, &spec(StrategyName::Fixed0, 0.0, 8), false).unwrap();
    record_sane(&out.record);
}

#[test]
fn results_of_every_strategy_are_free_of_nan() {
    let cfg = quick();
    for strategy in StrategyName::ALL {
        for (c, seed) in [(0.0, 11), (1.0, 12)] {
            let out = run_trial(&cfg, &spec(strategy, c, seed), false).unwrap();
            record_sane(&out.record);
            for e in &out.estimates {
                assert!(e.time.is_finite() && (0.0..=1.0).contains(&e.mean));
            }
        }
    }
}
