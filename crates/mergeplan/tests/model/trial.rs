//! One trial end to end: determinism, records consistent with the trace, the
//! configuration's round trips and its errors.

use merge_planner::model::MergePomdp;
use mergeplan::config::{Config, ConfigError};
use mergeplan::record::{StrategyName, TrialSpec};
use mergeplan::trial::{TrialOutcome, run_trial};

fn fast() -> Config {
    let mut cfg = Config::default();
    cfg.planner.search.max_queries = Some(200);
    cfg
}

/// Wall-clock fields zeroed: everything else must repeat bit for bit.
fn without_times(mut o: TrialOutcome) -> TrialOutcome {
    o.record.plan_ms_median = 0.0;
    o.record.plan_ms_max = 0.0;
    if let Some(rows) = o.trace.as_mut() {
        for r in rows {
            r.plan_ms = 0.0;
        }
    }
    o
}

#[test]
fn same_seed_same_trial_bit_for_bit() {
    let cfg = fast();
    for strategy in StrategyName::ALL {
        let spec = TrialSpec {
            strategy,
            c_true: 1.0,
            trial_id: 4,
            seed: 77,
        };
        let a = without_times(run_trial(&cfg, &spec, true).unwrap());
        let b = without_times(run_trial(&cfg, &spec, true).unwrap());
        // NaN columns (no estimate) compare unequal with ==: compare the bits.
        let bits = |o: &TrialOutcome| -> Vec<u64> {
            o.trace
                .as_ref()
                .unwrap()
                .iter()
                .flat_map(|r| {
                    [
                        r.ego_s,
                        r.ego_v,
                        r.trailing_s,
                        r.trailing_v,
                        r.jerk,
                        r.accel_cmd,
                        r.c_mean,
                        r.c_q05,
                        r.c_q95,
                        r.obs_trailing_s,
                    ]
                })
                .map(f64::to_bits)
                .collect()
        };
        assert_eq!(bits(&a), bits(&b), "{strategy}");
        assert_eq!(a.record, b.record, "{strategy}");
        assert_eq!(a.estimates, b.estimates, "{strategy}");
        // A different seed gives a different trial.
        let c = run_trial(&cfg, &TrialSpec { seed: 78, ..spec }, false).unwrap();
        assert_ne!(c.record.discounted_return, a.record.discounted_return);
    }
}

/// The jerks of a trial's trace, as bits (every step's decision).
fn jerk_bits(o: &TrialOutcome) -> Vec<u64> {
    o.trace
        .as_ref()
        .unwrap()
        .iter()
        .map(|r| r.jerk.to_bits())
        .collect()
}

/// `fixed:C` plans with c = C in every root state, whatever the true c: when C is the true
/// c it is the oracle, decision for decision (an independent strategy with the same root
/// belief); against another true c it is neither fixed0 nor fixed1 (the assumption is
/// used), and `fixed:0` / `fixed:1` are the paper's fixed0 / fixed1 themselves.
#[test]
fn fixed_c_is_the_oracle_when_c_is_the_true_c() {
    let cfg = fast();
    let fixed: StrategyName = "fixed:0.3".parse().unwrap();
    assert_eq!(fixed.fixed_c(), Some(0.3));
    let trial = |strategy, c_true| {
        let spec = TrialSpec {
            strategy,
            c_true,
            trial_id: 2,
            seed: 41,
        };
        without_times(run_trial(&cfg, &spec, true).unwrap())
    };
    let f = trial(fixed, 0.3);
    let o = trial(StrategyName::Oracle, 0.3);
    assert_eq!(f.record.strategy, fixed);
    assert_eq!(jerk_bits(&f), jerk_bits(&o));
    assert_eq!(
        f.record,
        mergeplan::record::TrialRecord {
            strategy: fixed,
            ..o.record
        }
    );
    // The same trial with a true c of 1: fixed:0.3 keeps assuming 0.3.
    let f1 = trial(fixed, 1.0);
    let ends = [
        jerk_bits(&trial(StrategyName::Fixed0, 1.0)),
        jerk_bits(&trial(StrategyName::Fixed1, 1.0)),
    ];
    assert!(ends.iter().all(|e| *e != jerk_bits(&f1)));
    for (name, end) in [
        ("fixed:0", StrategyName::Fixed0),
        ("fixed:1", StrategyName::Fixed1),
    ] {
        assert_eq!(name.parse::<StrategyName>().unwrap(), end);
    }
}

/// `planner.obs_position_std`, `obs_speed_std`, `likelihood_position_std` and
/// `likelihood_speed_std` do nothing for fixed0, fixed1 and oracle (as `mergeplan config`
/// says): their root samples are identical and the model is deterministic, so every state in
/// a tree node is the same and the weights only choose among copies of it. The same trial
/// with all four changed must repeat bit for bit; for learned (whose root samples differ in
/// c) the likelihood matters, which shows the test can fail.
#[test]
fn observation_settings_change_nothing_for_the_fixed_and_oracle_planners() {
    use mergeplan::config::Derivable;
    let base = fast();
    let mut changed = base.clone();
    changed.planner.obs_position_std = Derivable::Value(0.9);
    changed.planner.obs_speed_std = Derivable::Value(0.7);
    changed.planner.likelihood_position_std = Derivable::Value(2.0);
    changed.planner.likelihood_speed_std = 0.5;
    let trace_bits = |o: &TrialOutcome| -> Vec<u64> {
        o.trace
            .as_ref()
            .unwrap()
            .iter()
            .flat_map(|r| [r.ego_s, r.ego_v, r.jerk, r.accel_cmd, r.trailing_s])
            .map(f64::to_bits)
            .collect()
    };
    let mut learned_differs = false;
    for seed in [3, 11] {
        for c in [0.0, 1.0] {
            for strategy in StrategyName::ALL {
                let spec = TrialSpec {
                    strategy,
                    c_true: c,
                    trial_id: 0,
                    seed,
                };
                let a = without_times(run_trial(&base, &spec, true).unwrap());
                let b = without_times(run_trial(&changed, &spec, true).unwrap());
                if strategy == StrategyName::Learned {
                    learned_differs |= trace_bits(&a) != trace_bits(&b);
                } else {
                    assert_eq!(
                        trace_bits(&a),
                        trace_bits(&b),
                        "{strategy} c {c} seed {seed}"
                    );
                    assert_eq!(a.record, b.record, "{strategy} c {c} seed {seed}");
                }
            }
        }
    }
    assert!(learned_differs, "the settings do reach learned's planner");
}

#[test]
fn record_is_consistent_with_trace() {
    let cfg = fast();
    let spec = TrialSpec {
        strategy: StrategyName::Learned,
        c_true: 0.0,
        trial_id: 0,
        seed: 5,
    };
    let o = run_trial(&cfg, &spec, true).unwrap();
    let rows = o.trace.as_ref().unwrap();
    assert_eq!(rows.len(), o.record.steps as usize);
    assert_eq!(o.estimates.len(), rows.len());
    assert!(rows.iter().all(|r| r.iterations == 200));
    assert_eq!(o.record.iterations_mean, 200.0);
    assert_eq!(o.record.final_c_estimate, Some(rows.last().unwrap().c_mean));
    // Time steps of the planner.
    for (k, r) in rows.iter().enumerate() {
        assert!((r.time - 0.2 * k as f64).abs() < 1e-9);
        assert!(r.c_q05 <= r.c_mean && r.c_mean <= r.c_q95);
        assert!(r.jerk.abs() <= 0.6);
    }
    // Median and max of the per-step planning times.
    let mut ms: Vec<f64> = rows.iter().map(|r| r.plan_ms).collect();
    ms.sort_by(f64::total_cmp);
    assert_eq!(o.record.plan_ms_max, *ms.last().unwrap());
    let n = ms.len();
    let med = if n % 2 == 1 {
        ms[n / 2]
    } else {
        0.5 * (ms[n / 2 - 1] + ms[n / 2])
    };
    assert_eq!(o.record.plan_ms_median, med);
    // The ego's speed deviation dominates nothing strange: the undiscounted return is at
    // most 0 (every reward term is a penalty).
    assert!(o.record.undiscounted_return <= 0.0);
}

#[test]
fn config_round_trips_and_commented_default_parses_to_default() {
    let d = Config::default();
    d.validate().unwrap();
    assert_eq!(Config::from_toml_str(&d.to_toml_string()).unwrap(), d);
    let text = Config::commented_default();
    assert!(!text.contains("(undocumented)"), "{text}");
    assert_eq!(Config::from_toml_str(&text).unwrap(), d);
    // Every key line has a comment line right above it.
    let lines: Vec<&str> = text.lines().collect();
    for (i, l) in lines.iter().enumerate() {
        if !l.starts_with('#') && !l.starts_with('[') && !l.starts_with(' ') && l.contains(" = ") {
            assert!(lines[i - 1].starts_with("# "), "no comment above `{l}`");
        }
    }
    // The optional keys appear commented out and parse when uncommented.
    assert!(text.contains("# threads = 2"));
    let uncommented = text.replace("# threads = 2", "threads = 2");
    assert_eq!(
        Config::from_toml_str(&uncommented)
            .unwrap()
            .experiment
            .threads,
        Some(2)
    );
    // A non-default value survives the round trip.
    let mut c = d.clone();
    c.planner.actions = vec![-0.6, 0.0, 0.6];
    c.filter.kind = mergeplan::config::EstimatorKind::Grid;
    assert_eq!(Config::from_toml_str(&c.to_toml_string()).unwrap(), c);
}

#[test]
fn config_errors_name_the_field() {
    let field = |text: &str| match Config::from_toml_str(text).unwrap_err() {
        ConfigError::OutOfRange(e) => e.field,
        e => e.to_string(),
    };
    assert_eq!(field("[filter]\nparticles = 0"), "filter.particles");
    assert_eq!(field("[filter]\ndither = 0.0501"), "filter.dither");
    assert_eq!(field("[filter]\nposition_std = nan"), "filter.position_std");
    assert_eq!(
        field("[planner]\nexploration = -1.0"),
        "planner.exploration"
    );
    assert_eq!(
        field("[planner]\nactions = [0.0, 0.7]"),
        "planner.actions[1]"
    );
    assert_eq!(
        field("[planner]\nactions = [0.3, 0.3]"),
        "planner.actions[1]"
    );
    assert_eq!(field("[planner]\nmax_depth = 0"), "planner.max_depth");
    assert_eq!(
        field("[planner]\nroot_prior_samples = 100001"),
        "planner.root_prior_samples"
    );
    assert_eq!(field("[planner]\nalpha_o = 1.5"), "planner.alpha_o");
    let msg = Config::from_toml_str("[planner]\nk_o = inf")
        .unwrap_err()
        .to_string();
    assert!(msg.contains("planner.k_o") && msg.contains("inf"), "{msg}");
    // Unknown keys and sections are errors; so are other sections' bad values.
    assert!(matches!(
        Config::from_toml_str("[filter]\nparticle = 10"),
        Err(ConfigError::Parse(_))
    ));
    assert!(matches!(
        Config::from_toml_str("[bogus]\nx = 1"),
        Err(ConfigError::Parse(_))
    ));
    assert!(
        Config::from_toml_str("[scenario.ego]\nspeed = -1.0")
            .unwrap_err()
            .to_string()
            .contains("scenario.ego.speed")
    );
    assert!(
        Config::from_toml_str("[experiment]\ntrials = 0")
            .unwrap_err()
            .to_string()
            .contains("experiment.trials")
    );
    // A bad true c is a trial error, not a panic.
    let spec = TrialSpec {
        strategy: StrategyName::Oracle,
        c_true: 1.5,
        trial_id: 0,
        seed: 1,
    };
    assert!(run_trial(&Config::default(), &spec, false).is_err());
}

/// The discounted return of holding the jerk at 0 from `s` for `steps` steps, by hand on
/// the model's transition (the `hold` leaf's definition), stopping at the terminal state.
fn hold_return(
    m: &merge_planner::model::MergePomdp,
    mut s: merge_planner::model::MergeState,
    steps: usize,
) -> f64 {
    use pomdp::Pomdp;
    let (mut total, mut disc) = (0.0, 1.0);
    for _ in 0..steps {
        if m.done(&s) {
            break;
        }
        s = m.transition(&s, 0.0);
        total += disc * m.state_reward(&s);
        disc *= m.discount();
    }
    total
}

#[test]
fn root_prior_is_the_mean_first_visit_value_over_draws_shared_by_all_actions() {
    use merge_planner::estimator::Estimator;
    use merge_planner::model::{MergeObs, MergePomdp, MergeState};
    use merge_planner::strategy::{CSource, MergeLeaf, RootBelief, RootPrior, root_prior};
    use mergeplan::config::LeafKind;
    use pomdp::{ActionPrior, Belief, Pomdp};
    use rand::SeedableRng;
    type Rng = rand_xoshiro::Xoshiro256PlusPlus;

    let cfg = Config::default();
    let m = MergePomdp::for_planner(&cfg.agent()).unwrap();
    let fm = MergePomdp::for_filter(&cfg.agent()).unwrap();
    let leaf = MergeLeaf {
        kind: LeafKind::Hold,
        commit_accel: 2.0,
        commit_deadband: 0.05,
    };
    let obs = MergeObs::exact(&m.initial_scene);
    let est = Estimator::new(&cfg.filter, &fm, &obs, &mut Rng::seed_from_u64(5)).unwrap();
    let root = RootBelief {
        scene: obs.scene(),
        c: CSource::Estimator(&est),
        driver: fm.nominal_driver(),
        position_std: 0.0,
        speed_std: 0.0,
        beside: false,
    };
    let (n, cap) = (7, 40);
    let p = root_prior(&m, leaf, &root, n, cap, &mut Rng::seed_from_u64(11));
    // Reference: the same n draws (same stream, the hold leaf draws nothing), each used for
    // every action: R(s') + gamma * (hold return from s' over cap - 1 steps).
    let mut rng = Rng::seed_from_u64(11);
    let draws: Vec<MergeState> = (0..n).map(|_| root.sample(&mut rng)).collect();
    let cs: Vec<f64> = draws.iter().map(|s| s.c).collect();
    assert!(
        cs.iter().any(|&c| (c - cs[0]).abs() > 0.05),
        "draws spread: {cs:?}"
    );
    assert_eq!(p.n0, n as u32);
    for (i, a) in m.actions().iter().enumerate() {
        let want: f64 = draws
            .iter()
            .map(|s| {
                let s1 = m.transition(s, *a);
                m.state_reward(&s1) + m.discount() * hold_return(&m, s1, cap - 1)
            })
            .sum::<f64>()
            / n as f64;
        assert!(
            (p.q[i] - want).abs() < 1e-9 * want.abs().max(1.0),
            "action {a}: {} vs {want}",
            p.q[i]
        );
    }
    // The prior answers only at the root (the observed ego state), for the listed actions.
    let mut pr = p;
    let at_root = MergeState {
        scene: root.scene,
        c: 0.3,
        driver: m.nominal_driver(),
        beside: false,
    };
    assert_eq!(pr.prior(&m, &at_root, &m.actions()[2]), (n as u32, p.q[2]));
    let deeper = m.transition(&at_root, 0.3);
    assert_eq!(pr.prior(&m, &deeper, &0.3), (0, 0.0));
    assert_eq!(pr.prior(&m, &at_root, &0.123), (0, 0.0));
    assert_eq!(RootPrior::default().prior(&m, &at_root, &0.3), (0, 0.0));
    // No samples: the empty prior.
    assert_eq!(root_prior(&m, leaf, &root, 0, cap, &mut rng).n0, 0);
}

/// Once the planner's episode is over (the ego in T's lane `planner.end_past_merge` past the
/// merge point) the ego follows its leader by its IDM, and the world runs the trial on until
/// T's reaction has been seen: the steps after the planner's end plan nothing and command
/// the IDM's acceleration on the observation, and the trial goes on past 60 m.
#[test]
fn after_the_planners_episode_the_ego_follows_by_its_idm() {
    let cfg = fast();
    let spec = mergeplan::record::TrialSpec {
        strategy: StrategyName::Fixed0,
        c_true: 0.0,
        trial_id: 0,
        seed: 3,
    };
    let out = run_trial(&cfg, &spec, true).unwrap();
    let rows = out.trace.unwrap();
    let end = cfg.planner.end_past_merge;
    let m = MergePomdp::for_planner(&cfg.agent()).unwrap();
    let (mut planned, mut cruised) = (0, 0);
    for r in &rows {
        if r.obs_ego_s >= end {
            cruised += 1;
            assert_eq!(r.iterations, 0, "t = {}", r.time);
            assert!(r.jerk.is_nan());
            let o = r.observation();
            let leader = m.scene_model.ego_leader(&o.scene());
            let want = cfg.scenario.ego.idm.accel(o.ego_v.max(0.0), leader);
            assert_eq!(r.accel_cmd, want, "t = {}", r.time);
        } else {
            planned += 1;
            assert!(r.iterations > 0 && r.accel_cmd.is_nan(), "t = {}", r.time);
        }
    }
    // Steps past 60 m at all: the trial did not end there.
    assert!(planned > 0 && cruised > 0, "{planned} {cruised}");
    assert_eq!(
        out.termination,
        Some(traffic::metrics::Termination::PastMerge)
    );
}

/// A trial whose driver changes its mind records when (`switch_time`) and its c after
/// (`driver_coop`); the oracle plans with the c of the moment (after the switch it plans
/// as the oracle of the new c would), and the SUMO world takes the same switch.
#[test]
fn a_switching_driver_is_recorded_and_the_oracle_follows_it() {
    let mut cfg = Config::default();
    cfg.planner.search.max_queries = Some(100);
    cfg.world.cooperation_switch.enabled = true;
    cfg.validate().unwrap();
    let spec = |strategy, c_true, seed| TrialSpec {
        strategy,
        c_true,
        trial_id: seed,
        seed,
    };
    for (c, seed) in [(1.0, 21u64), (0.0, 22)] {
        let out = run_trial(&cfg, &spec(StrategyName::Oracle, c, seed), true).unwrap();
        let r = &out.record;
        let at = r.switch_time.expect("the driver switched");
        assert_eq!(r.driver_coop, Some(1.0 - c));
        assert!(at > 0.0 && at < r.time_to_merge.unwrap() + 0.2, "{at}");
        // Without the switch the same seed runs another trial once T has switched.
        let mut fixed = cfg.clone();
        fixed.world.cooperation_switch.enabled = false;
        let same = run_trial(&fixed, &spec(StrategyName::Oracle, c, seed), true).unwrap();
        assert_eq!(same.record.switch_time, None);
        assert_eq!(same.record.driver_coop, Some(c));
        let (a, b) = (out.trace.unwrap(), same.trace.unwrap());
        let first_differs = a.iter().zip(&b).position(|(x, y)| x.jerk != y.jerk);
        if let Some(k) = first_differs {
            // The oracle's plan changes only once the c it plans with has.
            assert!(
                a[k].time >= at - 1e-9,
                "step {k} at {} before the switch at {at}",
                a[k].time
            );
        }
    }
    cfg.world.kind = traffic::config::WorldKind::Sumo;
    cfg.validate().unwrap();
}

#[test]
fn learned_stays_the_papers_estimator_and_learned_switching_follows_the_rate() {
    let mut cfg = Config::default();
    cfg.planner.search.max_queries = Some(100);
    let spec = |strategy| TrialSpec {
        strategy,
        c_true: 1.0,
        trial_id: 5,
        seed: 5,
    };
    let paper = without_times(run_trial(&cfg, &spec(StrategyName::Learned), true).unwrap());
    cfg.filter.switch_rate = 0.5;
    let learned = without_times(run_trial(&cfg, &spec(StrategyName::Learned), true).unwrap());
    let switching =
        without_times(run_trial(&cfg, &spec(StrategyName::LearnedSwitching), true).unwrap());
    // The rate is not `learned`'s: the same trial bit for bit.
    assert_eq!(format!("{:?}", paper.trace), format!("{:?}", learned.trace));
    let (a, b) = (paper.trace.unwrap(), switching.trace.unwrap());
    // Against a driver who does not switch, the switching estimate stays nearer the prior.
    let k = a.len().min(b.len()) - 1;
    assert!(
        (b[k].c_mean - 0.5).abs() < (a[k].c_mean - 0.5).abs(),
        "{} against {}",
        b[k].c_mean,
        a[k].c_mean
    );
    // At rate 0 it would be `learned` under another name.
    cfg.filter.switch_rate = 0.0;
    let e = run_trial(&cfg, &spec(StrategyName::LearnedSwitching), false)
        .unwrap_err()
        .to_string();
    assert!(e.contains("filter.switch_rate"), "{e}");
    let e = cfg
        .check_switch_rate(&[StrategyName::LearnedSwitching])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("filter.switch_rate") && e.contains("(0, 100]"),
        "{e}"
    );
}

#[test]
fn the_trace_carries_c_of_the_moment_through_markov_switches() {
    let mut cfg = Config::default();
    cfg.planner.search.max_queries = Some(50);
    let sw = &mut cfg.world.cooperation_switch;
    sw.enabled = true;
    sw.mode = traffic::config::SwitchMode::Markov;
    sw.rate = 0.5;
    cfg.validate().unwrap();
    let mut several = 0;
    for seed in 0..12u64 {
        let spec = TrialSpec {
            strategy: StrategyName::Oracle,
            c_true: 1.0,
            trial_id: seed,
            seed,
        };
        let out = run_trial(&cfg, &spec, true).unwrap();
        let (r, rows) = (&out.record, out.trace.unwrap());
        // The first row is the trial's c, every row one of the two regimes, and each change
        // between rows is at least one recorded switch.
        assert_eq!(rows[0].trailing_c, 1.0);
        assert!(
            rows.iter()
                .all(|x| x.trailing_c == 0.0 || x.trailing_c == 1.0)
        );
        let changes = rows
            .windows(2)
            .filter(|w| w[0].trailing_c != w[1].trailing_c)
            .count() as u32;
        assert!(
            changes <= r.switches,
            "{changes} changes, {} switches",
            r.switches
        );
        // The rows see c once per planner step, so the regime of the last row is the parity
        // of the changes they saw.
        let last = rows.last().unwrap().trailing_c;
        assert_eq!(last, if changes.is_multiple_of(2) { 1.0 } else { 0.0 });
        let end = if r.switches.is_multiple_of(2) {
            1.0
        } else {
            0.0
        };
        assert_eq!(r.driver_coop, Some(end));
        assert_eq!(r.switch_time.is_some(), r.switches > 0);
        // Every row that starts before the first switch has the trial's c.
        let at = r.switch_time.unwrap_or(f64::INFINITY);
        assert!(
            rows.iter()
                .filter(|x| x.time < at)
                .all(|x| x.trailing_c == 1.0)
        );
        several += usize::from(r.switches >= 2);
    }
    // At 0.5/s over trials of about 8 s, two or more switches come in about half of them.
    assert!(several >= 2, "{several}");
}
