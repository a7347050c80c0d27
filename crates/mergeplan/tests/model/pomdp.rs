//! The merge POMDP against hand calculations, the Gaussian density formula and the world.

use merge_planner::model::{MergeObs, MergePomdp, MergeState, gaussian_pdf};
use mergeplan::config::Config;
use pomdp::{ObservationModel, Pomdp};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use statrs::distribution::{Continuous, Normal};
use traffic::config::{TrafficConfig, WorldConfig};
use traffic::scene::Scene;
use traffic::vehicle::Lon;
use traffic::world::{EgoCommand, World};

fn state(c: f64) -> MergeState {
    MergeState {
        scene: Scene {
            ego: Lon {
                s: -140.0,
                v: 20.0,
                a: 0.5,
            },
            trailing: Lon {
                s: -181.25,
                v: 25.0,
                a: 0.0,
            },
            lead: Lon {
                s: -181.25 + 4.5 + 55.0,
                v: 25.0,
                a: 0.0,
            },
        },
        c,
        driver: Default::default(),
        beside: false,
    }
}

#[test]
fn transition_matches_hand_calculation() {
    let m = MergePomdp::for_planner(&Config::default().agent()).unwrap();
    let dt = 0.2;
    // IDM toward L (gap 55, same speed): s* = 2 + 25 * 1.5 = 39.5,
    // a = 2 (1 - (25/30)^4 - (39.5/55)^2).
    let free = 1.0 - (25.0f64 / 30.0).powi(4);
    let a_lead = 2.0 * (free - (39.5f64 / 55.0).powi(2));
    // IDM toward the ego's projection: gap -140 + 181.25 - 4.5 = 36.75, closing 5 m/s:
    // s* = 2 + 37.5 + 25 * 5 / (2 sqrt(2 * 2)) = 70.75.
    let a_ego = 2.0 * (free - (70.75f64 / 36.75).powi(2));
    assert!((a_lead - 0.003_922).abs() < 1e-5 && (a_ego + 6.3771).abs() < 1e-3);
    // TTM(E) = 7 s, TTM(T) = 7.25 s: c = 1 yields (7 < 7.25), c = 0.9 does not (7 >= 6.525).
    for (c, a_t) in [(1.0, a_ego.min(a_lead)), (0.9, a_lead), (0.0, a_lead)] {
        let n = m.transition(&state(c), 0.3);
        assert_eq!(n.c, c);
        // Ego: explicit Euler on the values at the start of the step.
        assert!((n.scene.ego.s - (-140.0 + 20.0 * dt)).abs() < 1e-12);
        assert!((n.scene.ego.v - (20.0 + 0.5 * dt)).abs() < 1e-12);
        assert!((n.scene.ego.a - (0.5 + 0.3 * dt)).abs() < 1e-12);
        // T: point mass under its C-IDM acceleration.
        let s_t = -181.25 + 25.0 * dt + 0.5 * a_t * dt * dt;
        assert!((n.scene.trailing.s - s_t).abs() < 1e-9, "c = {c}");
        assert!(
            (n.scene.trailing.v - (25.0 + a_t * dt)).abs() < 1e-9,
            "c = {c}"
        );
        // L: constant speed.
        assert!((n.scene.lead.s - (-121.75 + 5.0)).abs() < 1e-12);
        assert_eq!(n.scene.lead.v, 25.0);
    }
}

#[test]
fn reward_matches_hand_calculation() {
    let mut cfg = Config::default();
    cfg.planner.safety_margin = 0.0;
    let m = MergePomdp::for_planner(&cfg.agent()).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    // Far apart: R = -|20.1 - 20| - |0.56|.
    let step = m.step(&state(0.0), &0.3, &mut rng);
    assert!(
        (step.reward - (-0.1 - 0.56)).abs() < 1e-9,
        "{}",
        step.reward
    );
    // Close: the ego at s = -10 on the arc, T 5 m behind its projection. Arc radius
    // R = 200 / (12 pi / 180); the ego's centre (x, y) = (-R sin(th), -R (1 - cos(th))).
    let r = 200.0 / 12f64.to_radians();
    let mut s = state(0.0);
    s.scene.ego = Lon {
        s: -10.0,
        v: 22.0,
        a: -1.0,
    };
    s.scene.trailing = Lon {
        s: -15.0,
        v: 22.0,
        a: 0.0,
    };
    let th = 10.0 / r;
    let dist = (-r * th.sin() + 15.0).hypot(-r * (1.0 - th.cos()));
    assert!(dist < 15.0);
    assert!((m.state_reward(&s) - (-2.0 - 1.0 - 100.0)).abs() < 1e-12);
    // Just outside d_safety (T 15.5 m behind, the lateral offset adds to it): no penalty.
    s.scene.trailing.s = -25.5;
    assert!((m.state_reward(&s) - (-3.0)).abs() < 1e-12);
    // The planner's margin moves only the planner's threshold: 2 m more penalises it.
    cfg.planner.safety_margin = 2.0;
    let planner = MergePomdp::for_planner(&cfg.agent()).unwrap();
    assert!((planner.state_reward(&s) - (-103.0)).abs() < 1e-12);
    let filter_model = MergePomdp::for_filter(&cfg.agent()).unwrap();
    assert!((filter_model.state_reward(&s) - (-3.0)).abs() < 1e-12);
    assert_eq!(m.discount(), 0.95);
}

#[test]
fn likelihood_is_the_gaussian_density() {
    let mut cfg = Config::default();
    cfg.planner.likelihood_position_std = mergeplan::config::Derivable::Value(0.7);
    cfg.planner.likelihood_speed_std = 0.0;
    let m = MergePomdp::for_planner(&cfg.agent()).unwrap();
    let sp = state(1.0);
    let normal = Normal::new(-181.25, 0.7).unwrap();
    for dx in [-3.0, -0.5, 0.0, 0.1, 2.0] {
        let o = MergeObs {
            trailing_s: -181.25 + dx,
            trailing_v: 99.0, // ignored: speed not used
            ..MergeObs::exact(&sp.scene)
        };
        let l = m.obs_likelihood(&sp, &0.0, &sp, &o);
        let reference = normal.pdf(-181.25 + dx);
        assert!(
            (l - reference).abs() <= 1e-14 * reference.max(1e-300),
            "{l} vs {reference}"
        );
        // Hand form exp(-dx^2 / (2 sigma^2)) / (sigma sqrt(2 pi)).
        let hand = (-dx * dx / (2.0 * 0.49)).exp() / (0.7 * (2.0 * std::f64::consts::PI).sqrt());
        assert!((l - hand).abs() < 1e-14);
        assert!((m.trailing_log_likelihood(&sp.scene.trailing, &o) - hand.ln()).abs() < 1e-12);
    }
    // With the speed term: the product of both densities.
    let mut cfg2 = cfg.clone();
    cfg2.planner.likelihood_speed_std = 0.4;
    let m2 = MergePomdp::for_planner(&cfg2.agent()).unwrap();
    let o = MergeObs {
        trailing_s: -181.0,
        trailing_v: 24.5,
        ..MergeObs::exact(&sp.scene)
    };
    let both = normal.pdf(-181.0) * Normal::new(25.0, 0.4).unwrap().pdf(24.5);
    assert!((m2.obs_likelihood(&sp, &0.0, &sp, &o) - both).abs() < 1e-14);
    assert!((gaussian_pdf(0.3, 0.0, 1.0) - Normal::new(0.0, 1.0).unwrap().pdf(0.3)).abs() < 1e-15);
}

/// With every fidelity feature off and the world stepped at the planner's dt, one world
/// planner step equals one model transition with the true c, bit for bit, along a whole
/// trajectory with varying jerks.
#[test]
fn model_transition_equals_ideal_world_step() {
    let mut cfg = Config {
        world: WorldConfig::ideal(),
        ..Config::default()
    };
    cfg.world.safety.d_safety = cfg.reward.d_safety;
    // The world's reward has no planning margin.
    cfg.planner.safety_margin = 0.0;
    let m = MergePomdp::for_planner(&cfg.agent()).unwrap();
    let tc = TrafficConfig {
        scenario: cfg.scenario,
        world: cfg.world,
        reward: cfg.reward,
    };
    for (c, seed) in [(0.0, 1u64), (1.0, 2), (0.97, 3), (0.5, 4)] {
        let mut world = World::new(&tc, c, seed).unwrap();
        let mut s = MergeState {
            scene: world.scene(),
            c,
            driver: Default::default(),
            beside: false,
        };
        let jerks = [0.6, 0.6, 0.3, 0.0, -0.3, -0.6, -0.6, 0.0, 0.3, 0.6];
        let mut k = 0;
        while !world.is_done() {
            let j = jerks[k % jerks.len()];
            let before = world.scene();
            assert_eq!(before, s.scene, "c = {c}, before step {k}");
            let r = world.step_planner(EgoCommand::Jerk(j));
            let step = m.step(&s, &j, &mut Xoshiro256PlusPlus::seed_from_u64(0));
            s = step.state;
            assert_eq!(world.scene(), s.scene, "c = {c}, step {k}");
            assert_eq!(r.reward, step.reward, "c = {c}, step {k}");
            // The ideal sensor reports the state exactly.
            assert_eq!(MergeObs::from(&r.observation), MergeObs::exact(&s.scene));
            k += 1;
        }
        assert!(k > 30);
    }
}

/// The reward's shortcut (skipping the Euclidean distance when the path coordinates prove
/// it large) gives exactly the reward with the distance computed, on a dense sweep of ego
/// and trailing positions including the straight before the arc and the main lane.
#[test]
fn reward_shortcut_equals_full_computation() {
    let cfg = Config::default();
    let m = MergePomdp::for_planner(&cfg.agent()).unwrap();
    let mut s = state(0.0);
    let mut penalised = 0;
    for i in 0..=1200 {
        let s_e = -300.0 + i as f64 * 0.3;
        for k in 0..=400 {
            let s_t = s_e - 40.0 + k as f64 * 0.2;
            s.scene.ego.s = s_e;
            s.scene.trailing.s = s_t;
            let full = m.reward.reward(
                s.scene.ego.v,
                s.scene.ego.a,
                m.scene_model.distance_et(&s.scene),
                m.v_ref,
            );
            assert_eq!(m.state_reward(&s), full, "s_e {s_e}, s_t {s_t}");
            penalised += usize::from(full < -50.0);
        }
    }
    assert!(penalised > 10_000);
}

/// Generated observations: T's position carries N(0, obs_position_std) noise and T's speed
/// N(0, obs_speed_std), whether the likelihood reads the speed or not, checked by the sample
/// mean and variance against the configured values over 40,000 draws; every other component
/// is the state's exact value. `step_observing` gives `step`'s state, reward and observation from
/// the same stream when observing, and without observing draws nothing (the stream is
/// where it was).
#[test]
fn observations_draw_what_the_likelihood_reads() {
    for speed_std in [0.0, 0.4] {
        let mut cfg = Config::default();
        cfg.planner.obs_position_std = mergeplan::config::Derivable::Value(0.6);
        cfg.planner.obs_speed_std = mergeplan::config::Derivable::Value(0.3);
        cfg.planner.likelihood_speed_std = speed_std;
        let m = MergePomdp::for_planner(&cfg.agent()).unwrap();
        let s = state(0.5);
        let sp = m.transition(&s, 0.3);
        let exact = MergeObs::exact(&sp.scene);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let n = 40_000;
        let (mut sum, mut sum2, mut sum_v, mut sum_v2) = (0.0, 0.0, 0.0, 0.0);
        for _ in 0..n {
            let o = m.observe(&sp, &mut rng);
            assert_eq!(
                MergeObs {
                    trailing_s: exact.trailing_s,
                    trailing_v: exact.trailing_v,
                    ..o
                },
                exact
            );
            let (d, dv) = (
                o.trailing_s - exact.trailing_s,
                o.trailing_v - exact.trailing_v,
            );
            (sum, sum2, sum_v, sum_v2) = (sum + d, sum2 + d * d, sum_v + dv, sum_v2 + dv * dv);
        }
        let nf = n as f64;
        // Mean: sd sigma / sqrt(n); variance: sd sigma^2 sqrt(2 / n); 5 sd each.
        let check = |sum: f64, sum2: f64, sigma: f64| {
            let (mean, var) = (sum / nf, sum2 / nf - (sum / nf).powi(2));
            assert!(
                mean.abs() < 5.0 * sigma / nf.sqrt(),
                "mean {mean}, sigma {sigma}"
            );
            let var_sd = sigma * sigma * (2.0 / nf).sqrt();
            assert!(
                (var - sigma * sigma).abs() < 5.0 * var_sd,
                "var {var}, sigma {sigma}"
            );
        };
        check(sum, sum2, 0.6);
        check(sum_v, sum_v2, 0.3);

        for seed in 0..50 {
            let mut a = Xoshiro256PlusPlus::seed_from_u64(seed);
            let mut b = a.clone();
            let full = m.step(&s, &0.3, &mut a);
            let lazy = m.step_observing(&s, &0.3, true, &mut b);
            assert_eq!(
                (lazy.state, lazy.reward, lazy.obs),
                (full.state, full.reward, Some(full.obs))
            );
            assert_eq!(rand::Rng::next_u64(&mut a), rand::Rng::next_u64(&mut b));
            let mut c = Xoshiro256PlusPlus::seed_from_u64(seed);
            let none = m.step_observing(&s, &0.3, false, &mut c);
            assert_eq!(
                (none.state, none.reward, none.obs),
                (full.state, full.reward, None)
            );
            let fresh = rand::Rng::next_u64(&mut Xoshiro256PlusPlus::seed_from_u64(seed));
            assert_eq!(rand::Rng::next_u64(&mut c), fresh);
        }
    }
}

/// The paper's state carries no driver: 10 f64 (E, T, L as s, v, a, and c) and the lane
/// flag of a road with an acceleration lane, 88 bytes (80 before the flag, the size the
/// planner was tuned at: the flag and its branches cost 2.3 % more instructions in planning,
/// `mergeplan bench --profile 3` minus `--profile 0` under callgrind, 183.7 M against
/// 179.5 M, no difference in wall time beyond the machine's noise); the
/// joint model's adds T's 6 parameters (136 bytes).
/// Over the joint model's states with T's nominal parameters every step (state, reward and
/// observation, from the same random stream) is the paper's bit for bit, and a driver with
/// another headway changes T alone.
#[test]
fn driver_slot_costs_no_room_and_nominal_theta_steps_as_the_paper() {
    use merge_planner::driver::{Nominal, Theta};
    assert_eq!(std::mem::size_of::<MergeState>(), 88);
    assert_eq!(std::mem::size_of::<MergeState<Nominal>>(), 88);
    assert_eq!(std::mem::size_of::<MergeState<Theta>>(), 136);
    let m = MergePomdp::for_planner(&Config::default().agent()).unwrap();
    let mj = m.clone().with_driver::<Theta>();
    let (mut rng, mut rng_j) = (
        Xoshiro256PlusPlus::seed_from_u64(3),
        Xoshiro256PlusPlus::seed_from_u64(3),
    );
    for c in [0.0, 0.3, 1.0] {
        let (mut s, mut sj) = (
            state(c),
            MergeState {
                scene: state(c).scene,
                c,
                driver: mj.nominal_theta,
                beside: false,
            },
        );
        for k in 0..40 {
            let jerk = [-0.6, 0.0, 0.6][k % 3];
            let (a, b) = (m.step(&s, &jerk, &mut rng), mj.step(&sj, &jerk, &mut rng_j));
            assert_eq!(a.state.scene, b.state.scene, "c {c} step {k}");
            assert_eq!(a.reward.to_bits(), b.reward.to_bits(), "c {c} step {k}");
            assert_eq!(a.obs, b.obs, "c {c} step {k}");
            (s, sj) = (a.state, b.state);
        }
        let close = MergeState {
            driver: Theta {
                time_headway: 0.8,
                ..mj.nominal_theta
            },
            ..sj
        };
        let (a, b) = (m.transition(&s, 0.3), mj.transition(&close, 0.3));
        assert_eq!((a.scene.ego, a.scene.lead), (b.scene.ego, b.scene.lead));
        assert_ne!(a.scene.trailing, b.scene.trailing, "c {c}");
    }
}

/// A state whose ego is beside T on an acceleration lane: never terminal however far past
/// the merge point (the planner's episode ends in T's lane only), no closeness indicator
/// (T one lane over is no conflict), stepped by the lane model (`SceneModel::step_beside`:
/// the guard and the wall at the lane's end), and in T's lane once the gap is safe; the
/// generated observation carries the flag.
#[test]
fn beside_states_step_by_the_lane_model() {
    use traffic::accel_lane::AccelerationLane;
    use traffic::cidm::YieldShape;
    use traffic::scene::LaneModel;
    let mut m = MergePomdp::for_planner(&Config::default().agent()).unwrap();
    let lane = LaneModel {
        lane: AccelerationLane { end_s: 200.0 },
        b_safe: 4.0,
        b_hard: 6.0,
        ego_idm: m.scene_model.trailing_idm,
    };
    m.scene_model.accel_lane = Some(lane);
    let lon = |s: f64, v: f64| Lon { s, v, a: 0.0 };
    // Level with T at 25 m/s, 100 m past the merge point, L far ahead.
    let mut s = MergeState {
        scene: Scene {
            ego: lon(100.0, 25.0),
            trailing: lon(100.0, 25.0),
            lead: lon(400.0, 25.0),
        },
        beside: true,
        ..state(0.0)
    };
    assert!(m.end_past_merge < 100.0);
    assert!(!m.done(&s));
    let in_lane = MergeState { beside: false, ..s };
    assert!(m.done(&in_lane));
    // 0 m apart: in T's lane the indicator costs lambda_hard_brake, beside it nothing.
    let r_beside = m.state_reward(&s);
    let r_in = m.state_reward(&in_lane);
    assert_eq!(r_beside - r_in, m.reward.lambda_hard_brake);
    // The transition is the lane model's, whatever the slot.
    let next = m.transition(&s, 0.0);
    let (want, beside) = m.scene_model.step_beside(
        &s.scene,
        0.0,
        &m.scene_model.trailing_idm,
        &YieldShape::CIDM,
        0.0,
        m.dt,
    );
    assert_eq!((next.scene, next.beside), (want, beside));
    assert!(next.beside);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    assert!(m.observe(&next, &mut rng).ego_beside);
    // Held level with T, the ego stops at the wall and stays beside.
    for _ in 0..100 {
        s.scene.trailing.s = s.scene.ego.s;
        s = m.transition(&s, 0.0);
        assert!(s.beside && s.scene.ego.s + 2.25 <= 200.0 + 1e-9);
    }
    assert_eq!(s.scene.ego.v, 0.0);
    // T far behind: the gap is safe and the ego changes lanes in one step.
    s.scene.trailing = lon(s.scene.ego.s - 150.0, 25.0);
    s.scene.ego.v = 20.0;
    assert!(!m.transition(&s, 0.0).beside);
}
