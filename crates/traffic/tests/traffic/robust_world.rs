//! Degenerate numerics in the world: zero speeds (infinite time to merge), vehicles that
//! start overlapped, non-finite commands and initial states, and a world stepped on
//! arbitrary numbers (including NaN and infinities), which must either be refused at
//! construction with a named field or stay finite for the whole trial.

use proptest::prelude::*;
use traffic::config::{TrafficConfig, WorldConfig};
use traffic::error::TrafficConfigError;
use traffic::metrics::Termination;
use traffic::rng::TrialStreams;
use traffic::scene::Scene;
use traffic::snapshot::Snapshot;
use traffic::vehicle::{Lon, VehicleId};
use traffic::world::{EgoCommand, World};

fn ideal() -> TrafficConfig {
    TrafficConfig {
        world: WorldConfig::ideal(),
        ..TrafficConfig::default()
    }
}

fn lon(s: f64, v: f64, a: f64) -> Lon {
    Lon { s, v, a }
}

fn world(cfg: &TrafficConfig, c: f64, scene: Scene) -> Result<World, TrafficConfigError> {
    World::with_initial(
        cfg,
        c,
        scene,
        cfg.scenario.trailing.idm,
        TrialStreams::new(7),
    )
}

fn snapshot_finite(s: &Snapshot) -> bool {
    [
        s.time,
        s.ego_accel_cmd,
        s.distance_et,
        s.ego.s,
        s.ego.x,
        s.ego.y,
        s.ego.heading,
        s.ego.v,
        s.ego.a,
        s.trailing.s,
        s.trailing.x,
        s.trailing.y,
        s.trailing.v,
        s.trailing.a,
        s.lead.s,
        s.lead.x,
        s.lead.v,
        s.lead.a,
    ]
    .iter()
    .all(|x| x.is_finite())
}

/// Every number of the metrics is finite except `min_ttc`, which is +inf when E and T never
/// close in and otherwise finite; none is NaN.
fn metrics_sane(w: &World) -> bool {
    let m = w.metrics();
    !m.min_ttc.is_nan()
        && m.min_ttc >= 0.0
        && m.min_distance.is_finite()
        && m.max_abs_accel.is_finite()
        && m.max_abs_jerk.is_finite()
        && m.discounted_return.is_finite()
        && m.undiscounted_return.is_finite()
        && m.duration.is_finite()
        && m.time_to_merge.is_none_or(f64::is_finite)
        && m.first_hard_brake_time.is_none_or(f64::is_finite)
        && m.first_close_approach_time.is_none_or(f64::is_finite)
}

#[test]
fn all_speeds_zero_never_merges_and_returns_the_closed_form() {
    // Everyone stands still, far apart: the time to merge is infinite. The trial runs to
    // the time limit, reports no merge, an infinite TTC (nobody closes in) and the
    // discounted sum of the constant reward -lambda_speed * v_ref.
    let cfg = ideal();
    let scene = Scene {
        ego: lon(-140.0, 0.0, 0.0),
        // T 1 m behind L (below the IDM jam distance s0 = 2 m): it brakes at standstill.
        trailing: lon(-300.0, 0.0, 0.0),
        lead: lon(-300.0 + 4.5 + 1.0, 0.0, 0.0),
    };
    let mut w = world(&cfg, 0.5, scene).unwrap();
    let mut steps = 0;
    while !w.is_done() {
        w.step_planner(EgoCommand::Jerk(0.0));
        assert!(snapshot_finite(w.snapshot()));
        steps += 1;
    }
    let n = (cfg.world.max_time / cfg.world.planner_dt).round() as i32;
    assert_eq!(steps, n);
    let m = w.metrics();
    assert_eq!(m.termination, Some(Termination::TimeLimit));
    assert_eq!(m.time_to_merge, None);
    assert_eq!(m.min_ttc, f64::INFINITY);
    assert!(!m.close_approach && !m.hard_brake && m.collision.is_none());
    // Nobody moved, so the reward is -lambda_speed * v_ref at every step.
    assert_eq!(w.snapshot().ego.s, -140.0);
    assert_eq!(w.snapshot().trailing.s, -300.0);
    let r = -cfg.reward.lambda_speed * cfg.scenario.ego.v_ref;
    let g = cfg.reward.discount;
    let expected = r * (1.0 - g.powi(n)) / (1.0 - g);
    assert!(
        (m.discounted_return - expected).abs() < 1e-9 * expected.abs(),
        "{} vs {expected}",
        m.discounted_return
    );
    assert_eq!(m.undiscounted_return, r * n as f64);
    assert!(metrics_sane(&w));
}

#[test]
fn zero_ego_speed_in_the_configuration_is_refused_by_name() {
    // An ego that could start at 0 m/s (speed not above its jitter) would have an infinite
    // time to merge, for which T cannot be placed: the configuration is refused, naming
    // the field, before any trial.
    for (speed, jitter) in [(0.0, 0.0), (0.5, 1.0), (1.0, 1.0)] {
        let mut cfg = TrafficConfig::default();
        cfg.scenario.ego.speed = speed;
        cfg.scenario.jitter.ego_speed = jitter;
        for e in [
            cfg.validate().unwrap_err(),
            World::new(&cfg, 0.5, 1).unwrap_err(),
        ] {
            match &e {
                TrafficConfigError::Inconsistent { field, value, .. } => {
                    assert_eq!((field.as_str(), *value), ("scenario.ego.speed", speed))
                }
                other => panic!("{other:?}"),
            }
        }
    }
    let mut cfg = TrafficConfig::default();
    cfg.scenario.ego.speed = 1.01;
    cfg.scenario.jitter.ego_speed = 1.0;
    World::new(&cfg, 0.5, 1).unwrap();
}

#[test]
fn ego_and_trailing_starting_overlapped_end_the_trial_at_time_zero() {
    // Both at the merge point: the footprints coincide.
    let cfg = TrafficConfig::default();
    let scene = Scene {
        ego: lon(0.0, 20.0, 0.0),
        trailing: lon(0.0, 20.0, 0.0),
        lead: lon(50.0, 20.0, 0.0),
    };
    let mut w = world(&cfg, 1.0, scene).unwrap();
    assert!(w.is_done());
    assert_eq!(w.termination(), Some(Termination::Collision));
    let m = w.metrics().clone();
    let coll = m.collision.unwrap();
    assert_eq!(coll.time, 0.0);
    assert_eq!(
        (coll.first, coll.second),
        (VehicleId::Ego, VehicleId::Trailing)
    );
    assert_eq!(m.min_distance, 0.0);
    assert_eq!(m.min_ttc, 0.0); // gap <= 0
    assert_eq!(m.time_to_merge, Some(0.0)); // the ego starts at the merge point
    assert!(m.close_approach && m.first_close_approach_time == Some(0.0));
    // Nobody has braked in a trial that ended before its first step.
    assert!(!m.hard_brake);
    // Stepping a finished trial changes nothing and gives reward 0.
    let before = *w.snapshot();
    let r = w.step_planner(EgoCommand::Jerk(0.6));
    assert_eq!(r.reward, 0.0);
    assert_eq!(*w.snapshot(), before);
    assert_eq!(m.planner_steps, 0);
    assert!(metrics_sane(&w));
}

#[test]
fn overlapped_start_without_termination_runs_on_and_stays_finite() {
    // T and L on top of each other (gap < 0: IDM brakes at b_max, never NaN), E overlapping
    // T; with terminate_on_collision off the trial runs to its end.
    let mut cfg = TrafficConfig::default();
    cfg.world.terminate_on_collision = false;
    let scene = Scene {
        ego: lon(-1.0, 10.0, 0.0),
        trailing: lon(-1.0, 10.0, 0.0),
        lead: lon(0.0, 10.0, 0.0),
    };
    let mut w = world(&cfg, 0.0, scene).unwrap();
    assert_eq!(
        w.snapshot().collision,
        Some((VehicleId::Ego, VehicleId::Trailing))
    );
    while !w.is_done() {
        w.step_planner(EgoCommand::Jerk(0.3));
        assert!(snapshot_finite(w.snapshot()), "{:?}", w.snapshot());
    }
    assert_ne!(w.termination(), Some(Termination::Collision));
    assert!(w.metrics().collision.is_some());
    assert!(metrics_sane(&w));
}

#[test]
fn non_finite_commands_have_their_documented_meaning() {
    // NaN jerk = 0 jerk; +-inf jerk = the jerk limit; NaN acceleration = hold the commanded
    // one; +-inf acceleration = the acceleration limit.
    let cfg = ideal();
    let lim = cfg.scenario.ego.limits();
    let pairs = [
        (EgoCommand::Jerk(f64::NAN), EgoCommand::Jerk(0.0)),
        (
            EgoCommand::Jerk(f64::INFINITY),
            EgoCommand::Jerk(lim.jerk_max),
        ),
        (
            EgoCommand::Jerk(f64::NEG_INFINITY),
            EgoCommand::Jerk(lim.jerk_min),
        ),
        (
            EgoCommand::Accel(f64::INFINITY),
            EgoCommand::Accel(lim.accel_max),
        ),
        (
            EgoCommand::Accel(f64::NEG_INFINITY),
            EgoCommand::Accel(lim.accel_min),
        ),
    ];
    for (bad, good) in pairs {
        let mut a = World::new(&cfg, 0.5, 3).unwrap();
        let mut b = World::new(&cfg, 0.5, 3).unwrap();
        for _ in 0..30 {
            a.step_planner(bad);
            b.step_planner(good);
            assert_eq!(a.snapshot(), b.snapshot(), "{bad:?} vs {good:?}");
        }
    }
    // NaN acceleration holds the last commanded one.
    let mut a = World::new(&cfg, 0.5, 3).unwrap();
    let mut b = World::new(&cfg, 0.5, 3).unwrap();
    a.step_planner(EgoCommand::Accel(1.5));
    b.step_planner(EgoCommand::Accel(1.5));
    for _ in 0..10 {
        a.step_planner(EgoCommand::Accel(f64::NAN));
        b.step_planner(EgoCommand::Accel(1.5));
        assert_eq!(a.snapshot(), b.snapshot());
    }
    assert_eq!(a.snapshot().ego_accel_cmd, 1.5);
}

#[test]
fn non_finite_initial_states_and_c_are_refused_by_name() {
    let cfg = TrafficConfig::default();
    let good = Scene {
        ego: lon(-140.0, 20.0, 0.0),
        trailing: lon(-180.0, 25.0, 0.0),
        lead: lon(-120.0, 25.0, 0.0),
    };
    let field = |e: TrafficConfigError| match e {
        TrafficConfigError::OutOfRange(r) => r.field,
        other => panic!("{other:?}"),
    };
    let mut s = good;
    s.ego.s = f64::NAN;
    assert_eq!(field(world(&cfg, 0.5, s).unwrap_err()), "initial.ego.s");
    let mut s = good;
    s.trailing.v = f64::INFINITY;
    assert_eq!(
        field(world(&cfg, 0.5, s).unwrap_err()),
        "initial.trailing.v"
    );
    let mut s = good;
    s.lead.v = -1.0;
    assert_eq!(field(world(&cfg, 0.5, s).unwrap_err()), "initial.lead.v");
    for c in [f64::NAN, -0.1, 1.1, f64::INFINITY] {
        assert_eq!(field(world(&cfg, c, good).unwrap_err()), "c");
    }
}

/// The core of the `world_step` fuzz target: an initial scene, c and a command sequence of
/// arbitrary numbers. Construction either fails with a configuration error or gives a world
/// that stays finite (and keeps speeds >= 0) under any commands, NaN and infinities
/// included.
fn world_on_arbitrary_numbers(init: [f64; 9], c: f64, cmds: &[(bool, f64)], full: bool) {
    let cfg = if full {
        TrafficConfig::default()
    } else {
        ideal()
    };
    let scene = Scene {
        ego: lon(init[0], init[1], init[2]),
        trailing: lon(init[3], init[4], init[5]),
        lead: lon(init[6], init[7], init[8]),
    };
    let Ok(mut w) = world(&cfg, c, scene) else {
        return;
    };
    assert!(snapshot_finite(w.snapshot()));
    for &(jerk, x) in cmds {
        let cmd = if jerk {
            EgoCommand::Jerk(x)
        } else {
            EgoCommand::Accel(x)
        };
        let r = w.step_planner(cmd);
        let s = w.snapshot();
        assert!(snapshot_finite(s), "{s:?} after {cmd:?}");
        assert!(s.ego.v >= 0.0 && s.trailing.v >= 0.0 && s.lead.v >= 0.0);
        assert!(r.reward.is_finite());
        assert!(r.observation.trailing.s.is_finite() && r.observation.ego.v >= 0.0);
    }
    assert!(metrics_sane(&w));
}

fn any_number() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => -300.0..300.0f64,
        1 => any::<f64>(),
        1 => prop::sample::select(vec![
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
            1e5,
            -1e5
        ]),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn world_step_on_arbitrary_numbers_is_refused_or_finite(
        init in prop::array::uniform9(any_number()),
        c in any_number(),
        cmds in prop::collection::vec((any::<bool>(), any_number()), 0..60),
        full in any::<bool>(),
    ) {
        world_on_arbitrary_numbers(init, c, &cmds, full);
    }

    #[test]
    fn world_step_on_valid_starts_with_arbitrary_commands_is_finite(
        s in prop::array::uniform3(-300.0..-5.0f64),
        v in prop::array::uniform3(0.0..40.0f64),
        c in 0.0..=1.0f64,
        cmds in prop::collection::vec((any::<bool>(), any_number()), 1..60),
        full in any::<bool>(),
    ) {
        // Starts that construct (so the stepping half of the check is really exercised).
        let init = [s[0], v[0], 0.0, s[1], v[1], 0.0, s[1] + 10.0 + s[2].abs(), v[2], 0.0];
        let cfg = TrafficConfig::default();
        let scene = Scene {
            ego: lon(init[0], init[1], init[2]),
            trailing: lon(init[3], init[4], init[5]),
            lead: lon(init[6], init[7], init[8]),
        };
        prop_assert!(world(&cfg, c, scene).is_ok());
        world_on_arbitrary_numbers(init, c, &cmds, full);
    }
}
