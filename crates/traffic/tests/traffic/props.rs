//! Property tests over random valid scenarios and random command sequences within the
//! limits: speeds never negative, everything finite, path positions never go backwards.

use proptest::prelude::*;
use traffic::config::TrafficConfig;
use traffic::world::{EgoCommand, World};

#[derive(Debug, Clone)]
struct Case {
    cfg: TrafficConfig,
    c: f64,
    seed: u64,
    cmds: Vec<EgoCommand>,
}

fn case() -> impl Strategy<Value = Case> {
    let scenario = (
        (60.0..250.0f64, 2.0..30.0f64, 0.0..30.0f64, 25.0..35.0f64),
        (0.05..0.95f64, 0.0..1.0f64, 50.0..400.0f64, 3.0..30.0f64),
        (any::<[bool; 5]>(), 0.0..1.0f64, any::<u64>()),
    );
    let cmds = prop::collection::vec(
        prop_oneof![
            (-0.6..0.6f64).prop_map(EgoCommand::Jerk),
            (-8.0..4.0f64).prop_map(EgoCommand::Accel)
        ],
        100,
    );
    (scenario, cmds).prop_map(
        |(((dist, v_e, v_ref, v0), (t_frac, ttm_off, len, head), (feat, c, seed)), cmds)| {
            let mut cfg = TrafficConfig::default();
            let s = &mut cfg.scenario;
            s.ego.distance_to_merge = dist;
            s.ego.speed = v_e;
            s.ego.v_ref = v_ref;
            s.trailing.idm.v0 = v0;
            // T below the lowest drawn v0 minus the speed jitter, so the lead gap exists.
            s.trailing.speed = 1.0 + t_frac * (0.9 * v0 - 2.5);
            s.trailing.ttm_offset_max = ttm_off;
            s.road.merge_length = len;
            s.road.start_heading_deg = head;
            let w = &mut cfg.world;
            w.driver_variation.enabled = feat[0];
            w.trailing_noise.enabled = feat[1];
            w.actuator_lag.enabled = feat[2];
            w.sensor.enabled = feat[3];
            w.safety.enabled = feat[4];
            Case { cfg, c, seed, cmds }
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn world_stays_physical(case in case()) {
        case.cfg.validate().unwrap();
        let mut w = World::new(&case.cfg, case.c, case.seed).unwrap();
        let mut prev = *w.snapshot();
        for cmd in &case.cmds {
            for _ in 0..case.cfg.world.substeps() {
                w.step(*cmd);
                let s = *w.snapshot();
                for (a, b) in [(prev.ego, s.ego), (prev.trailing, s.trailing), (prev.lead, s.lead)] {
                    prop_assert!(b.v >= 0.0, "negative speed {b:?}");
                    prop_assert!(b.s >= a.s, "went backwards: {} -> {}", a.s, b.s);
                    for x in [b.s, b.x, b.y, b.heading, b.v, b.a] {
                        prop_assert!(x.is_finite(), "non-finite state {b:?}");
                    }
                }
                prop_assert!(s.distance_et.is_finite() && s.ego_accel_cmd.is_finite());
                prop_assert!(s.ego_accel_cmd >= -8.0 && s.ego_accel_cmd <= 4.0);
                prev = s;
            }
            let r = w.finish_planner_step();
            prop_assert!(r.reward.is_finite());
            let o = r.observation;
            for v in [o.ego, o.trailing, o.lead] {
                for x in [v.s, v.x, v.y, v.heading, v.v] {
                    prop_assert!(x.is_finite());
                }
                prop_assert!(v.v >= 0.0);
            }
            if w.is_done() {
                break;
            }
        }
        let m = w.metrics();
        prop_assert!(m.discounted_return.is_finite() && m.undiscounted_return.is_finite());
        prop_assert!(m.min_distance.is_finite() && m.max_abs_accel.is_finite() && m.max_abs_jerk.is_finite());
        prop_assert!(m.min_ttc >= 0.0 && !m.min_ttc.is_nan());
        if let Some(t) = m.time_to_merge { prop_assert!(t.is_finite() && t >= 0.0); }
    }
}
