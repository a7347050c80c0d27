//! World-level checks against hand calculations: the ideal world is the planner's
//! point-mass model, determinism and common random numbers, safety layer, actuator lag,
//! collisions, termination and metrics.

use traffic::cidm::ttm;
use traffic::config::{TrafficConfig, WorldConfig};
use traffic::ego::SimpleEgo;
use traffic::idm::IdmParams;
use traffic::metrics::Termination;
use traffic::rng::TrialStreams;
use traffic::scene::Scene;
use traffic::sidm::NoiseState;
use traffic::vehicle::{Lon, VehicleId};
use traffic::world::{EgoCommand, World};

fn ideal() -> TrafficConfig {
    TrafficConfig {
        world: WorldConfig::ideal(),
        ..TrafficConfig::default()
    }
}

/// IDM written out from docs/model.md, independent of the crate's implementation.
fn idm_ref(p: &IdmParams, v: f64, leader: Option<(f64, f64)>) -> f64 {
    let free = 1.0 - (v / p.v0).powf(p.delta);
    let a = match leader {
        None => p.a_max * free,
        Some((gap, _)) if gap <= 0.0 => -p.b_max,
        Some((gap, vl)) => {
            let s_star = p.s0
                + (v * p.time_headway + v * (v - vl) / (2.0 * (p.a_max * p.b_comf).sqrt()))
                    .max(0.0);
            p.a_max * (free - (s_star / gap).powi(2))
        }
    };
    a.clamp(-p.b_max, p.a_max)
}

/// One step of docs/model.md section 3, written out by hand.
fn model_ref(sc: &Scene, c: f64, j: f64, dt: f64, p: &IdmParams, len: f64) -> Scene {
    let (e, t, l) = (sc.ego, sc.trailing, sc.lead);
    // Real leader of T: L, or E once merged and ahead of T and nearer than L.
    let mut leader = if l.s > t.s {
        Some((l.s - t.s - len, l.v))
    } else {
        None
    };
    if e.s >= 0.0 && e.s > t.s && (l.s <= t.s || e.s < l.s) {
        leader = Some((e.s - t.s - len, e.v));
    }
    let mut a_t = idm_ref(p, t.v, leader);
    let (tte, ttt) = (-e.s / e.v, -t.s / t.v);
    let considered = e.s < 0.0 && t.s <= 0.0 && t.v > 0.0 && ttt >= tte && e.v > 0.0;
    if considered && tte < c * ttt {
        a_t = a_t.min(idm_ref(p, t.v, Some((e.s - t.s - len, e.v))));
    }
    let tv = t.v + a_t * dt;
    assert!(tv > 0.0, "reference has no stopping branch");
    Scene {
        ego: Lon {
            s: e.s + e.v * dt,
            v: (e.v + e.a * dt).max(0.0),
            a: (e.a + j * dt).clamp(-8.0, 4.0),
        },
        trailing: Lon {
            s: t.s + t.v * dt + 0.5 * a_t * dt * dt,
            v: tv,
            a: a_t,
        },
        lead: Lon {
            s: l.s + l.v * dt,
            v: l.v,
            a: 0.0,
        },
    }
}

#[test]
fn ideal_world_step_is_the_point_mass_model() {
    let cfg = ideal();
    let jerks = [0.6, 0.6, 0.3, 0.0, -0.3, -0.6, 0.0, 0.6];
    for c in [0.0, 0.5, 0.97, 1.0] {
        for seed in 0..20 {
            let mut w = World::new(&cfg, c, seed).unwrap();
            let model = *w.model();
            let p = cfg.scenario.trailing.idm;
            // Ideal world: driver parameters are the nominal ones.
            assert_eq!(w.trailing_driver().idm, p);
            let mut k = 0;
            while !w.is_done() {
                let before = w.scene();
                let j = jerks[k % jerks.len()];
                let r = w.step_planner(EgoCommand::Jerk(j));
                let after = w.scene();
                // Bit for bit the planner's model.
                let planned = model.step(&before, c, j, cfg.world.planner_dt);
                assert_eq!(after, planned, "c {c} seed {seed} step {k}");
                // And the hand-written docs/model.md formulas up to rounding.
                let hand = model_ref(&before, c, j, cfg.world.planner_dt, &p, 4.5);
                for (x, y) in [
                    (after.ego, hand.ego),
                    (after.trailing, hand.trailing),
                    (after.lead, hand.lead),
                ] {
                    assert!(
                        (x.s - y.s).abs() < 1e-9
                            && (x.v - y.v).abs() < 1e-12
                            && (x.a - y.a).abs() < 1e-12
                    );
                }
                // Exact sensor and the paper's reward on the planner's state.
                assert_eq!(r.observation.to_scene().ego, after.ego);
                assert_eq!(r.observation.trailing.s, after.trailing.s);
                let d = model.distance_et(&after);
                assert_eq!(
                    r.reward,
                    cfg.reward.reward(after.ego.v, after.ego.a, d, 20.0)
                );
                k += 1;
            }
        }
    }
}

fn run_trace(cfg: &TrafficConfig, c: f64, seed: u64, mut ego: SimpleEgo) -> Vec<u64> {
    let mut w = World::new(cfg, c, seed).unwrap();
    let mut rng = TrialStreams::new(seed).strategy;
    let mut bits = Vec::new();
    while !w.is_done() {
        let cmd = ego.command(
            w.observation(),
            w.model(),
            &cfg.scenario.ego,
            cfg.world.planner_dt,
            &mut rng,
        );
        let r = w.step_planner(cmd);
        let s = w.snapshot();
        for x in [
            s.ego.s,
            s.ego.v,
            s.ego.a,
            s.ego.x,
            s.ego.y,
            s.trailing.s,
            s.trailing.v,
            s.lead.s,
        ] {
            bits.push(x.to_bits());
        }
        for x in [
            r.observation.ego.s,
            r.observation.trailing.s,
            r.observation.trailing.v,
            r.reward,
        ] {
            bits.push(x.to_bits());
        }
    }
    bits.push(w.metrics().discounted_return.to_bits());
    bits
}

#[test]
fn same_seed_same_trajectory_bit_for_bit() {
    let cfg = TrafficConfig::default();
    for seed in [0, 1, 99] {
        let a = run_trace(&cfg, 0.0, seed, SimpleEgo::Sidm(NoiseState::default()));
        let b = run_trace(&cfg, 0.0, seed, SimpleEgo::Sidm(NoiseState::default()));
        assert_eq!(a, b);
        let other = run_trace(
            &cfg,
            0.0,
            seed + 1000,
            SimpleEgo::Sidm(NoiseState::default()),
        );
        assert_ne!(a, other);
    }
}

#[test]
fn common_random_numbers_across_strategies() {
    let cfg = TrafficConfig::default();
    for seed in 0..10 {
        let mut w1 = World::new(&cfg, 1.0, seed).unwrap();
        let mut w2 = World::new(&cfg, 1.0, seed).unwrap();
        assert_eq!(w1.scene(), w2.scene());
        assert_eq!(w1.trailing_driver(), w2.trailing_driver());
        // Different strategies: the sensor errors are still the same draws.
        let mut rng = TrialStreams::new(seed).strategy;
        let mut sidm = SimpleEgo::Sidm(NoiseState::default());
        for _ in 0..30 {
            let o1 = w1.step_planner(EgoCommand::Jerk(0.6)).observation;
            let cmd = sidm.command(
                w2.observation(),
                w2.model(),
                &cfg.scenario.ego,
                0.2,
                &mut rng,
            );
            let o2 = w2.step_planner(cmd).observation;
            let e1 = o1.lead.s - w1.snapshot().lead.s;
            let e2 = o2.lead.s - w2.snapshot().lead.s;
            assert!((e1 - e2).abs() < 1e-9, "sensor error differs: {e1} vs {e2}");
            let v1 = o1.ego.v - w1.snapshot().ego.v;
            let v2 = o2.ego.v - w2.snapshot().ego.v;
            // Same draw unless the clamp at 0 was active.
            assert!((v1 - v2).abs() < 1e-9);
        }
    }
}

fn scene(e: (f64, f64), t: (f64, f64), l: (f64, f64)) -> Scene {
    Scene {
        ego: Lon {
            s: e.0,
            v: e.1,
            a: 0.0,
        },
        trailing: Lon {
            s: t.0,
            v: t.1,
            a: 0.0,
        },
        lead: Lon {
            s: l.0,
            v: l.1,
            a: 0.0,
        },
    }
}

fn world_from(cfg: &TrafficConfig, c: f64, sc: Scene) -> World {
    World::with_initial(cfg, c, sc, cfg.scenario.trailing.idm, TrialStreams::new(0)).unwrap()
}

#[test]
fn safety_layer_brakes_the_vehicle_behind() {
    let mut cfg = TrafficConfig {
        world: WorldConfig {
            safety: WorldConfig::default().safety,
            dt: 0.05,
            ..WorldConfig::ideal()
        },
        ..TrafficConfig::default()
    };
    // T 10 m behind the merged ego: distance 10 < 15, and T's own IDM brakes harder than 6.
    let sc = scene((5.0, 20.0), (-5.0, 20.0), (100.0, 20.0));
    let mut w = world_from(&cfg, 0.0, sc);
    w.step(EgoCommand::Jerk(0.0));
    let s = *w.snapshot();
    assert_eq!(s.safety, Some(VehicleId::Trailing));
    // T's IDM behind the ego at bumper gap 5.5 and equal speeds: s* = 32, a = 2(1 - 0.1975 - 33.85) < -6: clamp -8.
    assert_eq!(s.trailing.a, -8.0);
    assert_eq!(s.ego.a, 0.0);
    // A hard brake: T brakes at 8 because of the ego; without it T would follow L 105 m
    // ahead at its speed and accelerate.
    assert!(s.trailing_accel_free > 0.0);
    assert!(w.metrics().hard_brake && w.metrics().first_hard_brake_time == Some(0.05));
    // With a larger gap where IDM brakes softly the layer imposes exactly -6.
    let sc = scene((-2.0, 30.0), (-14.0, 10.0), (100.0, 20.0));
    let mut w = world_from(&cfg, 0.0, sc);
    w.step(EgoCommand::Jerk(0.0));
    assert_eq!(w.snapshot().safety, Some(VehicleId::Trailing));
    assert_eq!(w.snapshot().trailing.a, -6.0);
    // Ego behind in projected order: the ego brakes, its command is overridden but kept.
    let sc = scene((-10.0, 20.0), (0.0, 20.0), (100.0, 20.0));
    let mut w = world_from(&cfg, 0.0, sc);
    w.step(EgoCommand::Accel(1.0));
    let s = *w.snapshot();
    assert_eq!(s.safety, Some(VehicleId::Ego));
    assert_eq!((s.ego.a, s.ego_accel_cmd), (-6.0, 1.0));
    // The layer braked the ego, not T: a close approach, no main-lane hard brake.
    assert!(w.metrics().close_approach && !w.metrics().hard_brake);
    // The ego's speed falls by 6 dt per step from the next step (explicit Euler).
    w.step(EgoCommand::Accel(1.0));
    assert_eq!(w.snapshot().ego.v, 20.0 - 6.0 * 0.05);
    // Run on: the distance opens (T at 20 m/s pulls away), the event ends and is recorded.
    for _ in 0..200 {
        w.step(EgoCommand::Accel(0.0));
    }
    let m = w.metrics();
    assert!(m.close_approach && !m.hard_brake);
    assert_eq!(m.safety_events.len(), 1);
    let ev = m.safety_events[0];
    assert_eq!((ev.vehicle, ev.start), (VehicleId::Ego, 0.0));
    let end = ev.end.expect("distance reopened");
    assert!(end > 0.0 && ev.min_distance < 15.0);
    // Safety off: nobody brakes, but the metric still counts the close approach.
    cfg.world.safety.enabled = false;
    let mut w = world_from(&cfg, 0.0, sc);
    w.step(EgoCommand::Accel(1.0));
    assert_eq!(w.snapshot().safety, None);
    assert!(w.metrics().close_approach && w.metrics().safety_events.is_empty());
}

#[test]
fn actuator_lag_follows_first_order_step_response() {
    let mut cfg = ideal();
    cfg.world.dt = 0.05;
    cfg.world.actuator_lag.enabled = true;
    let tau = cfg.world.actuator_lag.time_constant;
    let sc = scene((-190.0, 10.0), (-300.0, 10.0), (-200.0, 10.0));
    let mut w = world_from(&cfg, 0.0, sc);
    for n in 1..=40 {
        w.step(EgoCommand::Accel(1.0));
        let expect = 1.0 - (-(n as f64) * 0.05 / tau).exp();
        assert!((w.snapshot().ego.a - expect).abs() < 1e-12, "n {n}");
        assert_eq!(w.snapshot().ego_accel_cmd, 1.0);
    }
}

#[test]
fn collision_is_detected_and_ends_the_trial() {
    let cfg = ideal();
    // L stopped 6 m ahead of T (bumper gap 1.5 m) while T drives at 20 m/s: T cannot stop.
    let sc = scene((-150.0, 20.0), (-100.0, 20.0), (-94.0, 0.0));
    let mut w = world_from(&cfg, 0.0, sc);
    w.step_planner(EgoCommand::Jerk(0.0));
    let m = w.metrics();
    let c = m.collision.expect("collision");
    assert_eq!(
        (c.first, c.second, c.time),
        (VehicleId::Trailing, VehicleId::Lead, 0.2)
    );
    assert_eq!(w.termination(), Some(Termination::Collision));
}

#[test]
fn termination_and_metrics_for_a_constant_speed_ego() {
    let cfg = ideal();
    // T and L far ahead, T accelerating away (v0 = 30): nothing interacts, TTC stays
    // infinite. Ego 140 m before the merge at 20 m/s.
    let sc = scene((-140.0, 20.0), (400.0, 20.0), (800.0, 20.0));
    let mut w = world_from(&cfg, 1.0, sc);
    let mut rewards = Vec::new();
    while !w.is_done() {
        rewards.push(w.step_planner(EgoCommand::Accel(0.0)).reward);
    }
    let m = w.metrics();
    assert_eq!(w.termination(), Some(Termination::PastMerge));
    // 140 m + 60 m at 20 m/s: 10 s = 50 planner steps.
    assert_eq!(m.planner_steps, 50);
    assert!((m.time_to_merge.unwrap() - 7.0).abs() < 1e-9);
    assert_eq!(
        (m.max_abs_accel, m.max_abs_jerk, m.close_approach),
        (0.0, 0.0, false)
    );
    assert!(rewards.iter().all(|&r| r == 0.0));
    assert_eq!(m.min_ttc, f64::INFINITY);
    // Time limit: a slow ego never gets 60 m past the merge point in 20 s.
    let sc = scene((-140.0, 5.0), (400.0, 20.0), (800.0, 20.0));
    let mut w = world_from(&cfg, 1.0, sc);
    let mut n = 0;
    let mut disc = 0.0;
    let mut g = 1.0;
    while !w.is_done() {
        let r = w.step_planner(EgoCommand::Accel(0.0)).reward;
        disc += g * r;
        g *= 0.95;
        n += 1;
    }
    assert_eq!(w.termination(), Some(Termination::TimeLimit));
    assert_eq!(n, 100);
    // Every step: -|5 - 20| = -15.
    let m = w.metrics();
    assert_eq!(m.undiscounted_return, -1500.0);
    assert!((m.discounted_return - disc).abs() < 1e-9);
    assert!((m.discounted_return - (-15.0 * (1.0 - 0.95f64.powi(100)) / 0.05)).abs() < 1e-9);
}

#[test]
fn min_ttc_projected_all_matches_initial_closing() {
    let cfg = ideal();
    // Ego ahead at -100 (20 m/s), T at -140 (25 m/s), c = 0: closing, TTC at start
    // (40 - 4.5) / 5 = 7.1 s; it only shrinks while T closes in.
    let sc = scene((-100.0, 20.0), (-140.0, 25.0), (300.0, 25.0));
    let mut w = world_from(&cfg, 0.0, sc);
    assert!((w.metrics().min_ttc_projected_all - 7.1).abs() < 1e-12);
    // The ego is far from the main lane: the lane TTC has no window yet.
    assert_eq!(w.metrics().min_ttc, f64::INFINITY);
    w.step_planner(EgoCommand::Accel(0.0));
    assert!(w.metrics().min_ttc_projected_all < 7.1);
}

#[test]
fn min_ttc_window_opens_where_the_footprints_overlap_laterally() {
    let cfg = ideal();
    // A constant-speed ego (20 m/s) from -140 m, T behind its projection, L ahead; the
    // ideal world steps at the planner's dt, so every planner step is one recorded state.
    let sc = scene((-140.0, 20.0), (-200.0, 20.0), (300.0, 20.0));
    let mut w = world_from(&cfg, 0.0, sc);
    let (len, width) = (cfg.scenario.vehicle.length, cfg.scenario.vehicle.width);
    let mut states = vec![*w.snapshot()];
    while !w.is_done() {
        w.step_planner(EgoCommand::Accel(0.0));
        states.push(*w.snapshot());
    }
    // The arc's lateral offset is -2 R sin^2(theta / 2), theta = -s / R: below the width
    // once -s < d = 2 R asin(sqrt(width / (2 R))); at 20 m/s from -140 m that is after
    // (140 - d) / 20 s, so at the next planner step.
    let r = cfg.scenario.road.merge_length / cfg.scenario.road.start_heading_deg.to_radians();
    let d = 2.0 * r * (0.5 * width / r).sqrt().asin();
    let dt = cfg.world.planner_dt;
    let opens = ((140.0 - d) / 20.0 / dt).ceil() * dt;
    let m = w.metrics();
    let start = m.ttc_window_start.unwrap();
    assert!((start - opens).abs() < 1e-9, "{start} vs {opens} (d = {d})");
    // The minimum over the window, by hand: T is behind the ego throughout and L ahead.
    let hand = |a_s: f64, a_v: f64, b_s: f64, b_v: f64| {
        let gap = b_s - a_s - len;
        if gap <= 0.0 {
            0.0
        } else if a_v > b_v {
            gap / (a_v - b_v)
        } else {
            f64::INFINITY
        }
    };
    let expected = states
        .iter()
        .filter(|s| s.time >= start - 1e-9)
        .map(|s| {
            assert!(s.trailing.s <= s.ego.s && s.lead.s > s.ego.s);
            hand(s.trailing.s, s.trailing.v, s.ego.s, s.ego.v)
                .min(hand(s.ego.s, s.ego.v, s.lead.s, s.lead.v))
        })
        .fold(f64::INFINITY, f64::min);
    assert_eq!(m.min_ttc, expected);
    assert!(expected.is_finite(), "T (v0 = 30) closes in on the ego");
}

#[test]
fn initial_scene_follows_the_scenario() {
    let cfg = TrafficConfig::default();
    for seed in 0..200 {
        let w = World::new(&cfg, 0.0, seed).unwrap();
        let sc = w.scene();
        let p = w.trailing_driver().idm;
        assert!((sc.ego.s + 140.0).abs() <= 3.0 && (sc.ego.v - 20.0).abs() <= 1.0);
        assert!((sc.trailing.v - 25.0).abs() <= 1.0);
        // T: TTM(T) - TTM(E) in [0, 0.5] before its own +-3 m position jitter.
        let dt = ttm(sc.trailing.s, sc.trailing.v) - ttm(sc.ego.s, sc.ego.v);
        assert!(dt >= -3.0 / sc.trailing.v - 1e-12 && dt <= 0.5 + 3.0 / sc.trailing.v + 1e-12);
        // L at T's equilibrium gap and speed.
        let gap = sc.lead.s - sc.trailing.s - 4.5;
        assert!((gap - p.equilibrium_gap(sc.trailing.v).unwrap()).abs() < 1e-9);
        assert_eq!(sc.lead.v, sc.trailing.v);
        // Parameters drawn within +-10 %.
        let n = IdmParams::default();
        for (x, y) in [
            (p.v0, n.v0),
            (p.time_headway, n.time_headway),
            (p.a_max, n.a_max),
            (p.b_comf, n.b_comf),
        ] {
            assert!(x >= 0.9 * y - 1e-12 && x <= 1.1 * y + 1e-12);
        }
        assert_eq!((p.s0, p.b_max, p.delta), (n.s0, n.b_max, n.delta));
    }
}

#[test]
fn trailing_noise_increments_have_variance_q_dt_in_the_world() {
    // One world step from a fixed state with and without T's noise: the difference of T's
    // speed is the Euler-Maruyama increment, variance Q dt.
    let mut noisy = ideal();
    noisy.world.dt = 0.05;
    noisy.world.trailing_noise.enabled = true;
    let q = noisy.world.trailing_noise.q;
    let mut quiet = noisy;
    quiet.world.trailing_noise.enabled = false;
    let sc = scene((-140.0, 20.0), (-250.0, 25.0), (-150.0, 25.0));
    let mut base = World::with_initial(
        &quiet,
        0.0,
        sc,
        quiet.scenario.trailing.idm,
        TrialStreams::new(0),
    )
    .unwrap();
    base.step(EgoCommand::Jerk(0.0));
    let v_det = base.snapshot().trailing.v;
    let s_det = base.snapshot().trailing.s;
    let n = 20_000;
    let mut sum = 0.0;
    let mut sum2 = 0.0;
    for seed in 0..n {
        let mut w = World::with_initial(
            &noisy,
            0.0,
            sc,
            noisy.scenario.trailing.idm,
            TrialStreams::new(seed),
        )
        .unwrap();
        w.step(EgoCommand::Jerk(0.0));
        // Position is not perturbed within the step (Euler-Maruyama for dx = v dt).
        assert_eq!(w.snapshot().trailing.s, s_det);
        let d = w.snapshot().trailing.v - v_det;
        sum += d;
        sum2 += d * d;
    }
    let nf = n as f64;
    let var = sum2 / nf - (sum / nf).powi(2);
    // Relative sd of the variance estimate: sqrt(2 / 2e4) = 1 %.
    assert!(
        (var / (q * 0.05) - 1.0).abs() < 0.05,
        "{var} vs {}",
        q * 0.05
    );
}

#[test]
fn driver_parameter_draws_are_uniform_on_the_scale_range() {
    let cfg = TrafficConfig::default();
    let nominal = cfg.scenario.trailing.idm;
    let n = 20_000;
    let (mut mean, mut lo, mut hi) = (0.0, f64::INFINITY, f64::NEG_INFINITY);
    for seed in 0..n {
        let mut s = TrialStreams::new(seed);
        let p = traffic::world::draw_trailing_idm(&nominal, &cfg.world, &mut s.params);
        let f = p.time_headway / nominal.time_headway;
        mean += f / n as f64;
        lo = f64::min(lo, f);
        hi = f64::max(hi, f);
    }
    // U(0.9, 1.1): mean 1, sd 0.0577; sd of the mean over 2e4 draws 4e-4.
    assert!((mean - 1.0).abs() < 2e-3, "{mean}");
    assert!(
        (0.9..0.901).contains(&lo) && hi <= 1.1 && hi > 1.099,
        "{lo} {hi}"
    );
    // The cooperation level does not touch any draw: same initial scene for c = 0 and 1.
    for seed in 0..20 {
        assert_eq!(
            World::new(&cfg, 0.0, seed).unwrap().scene(),
            World::new(&cfg, 1.0, seed).unwrap().scene()
        );
    }
}

/// `TrafficConfig::infeasible_draw_fraction` is the closed form of how many initial draws
/// fail; here the world's own draws are counted (the draws of `World::new` over many seeds,
/// which the configuration check now refuses to start) and must agree within a binomial
/// band of 4.5 standard errors.
#[test]
fn infeasible_draw_fraction_matches_the_worlds_failing_draws() {
    let n = 20_000u64;
    for (speed, jitter, expected) in [
        // U(27, 29) against U(27, 33): (28 - 27) / 6.
        (28.0, 1.0, 1.0 / 6.0),
        // U(29, 31) against U(27, 33): half of the draws.
        (30.0, 1.0, 0.5),
        // U(31.5, 33.5) against U(27, 33): 1 - E[(33 - x)+ ] / 6 = 1 - 1.5^2 / 2 / 2 / 6.
        (32.5, 1.0, 1.0 - 1.125 / 2.0 / 6.0),
    ] {
        let mut cfg = TrafficConfig::default();
        cfg.scenario.trailing.speed = speed;
        cfg.scenario.jitter.trailing_speed = jitter;
        let f = cfg.infeasible_draw_fraction();
        assert!(
            (f - expected).abs() < 1e-12,
            "speed {speed}: {f} vs {expected}"
        );
        assert!(cfg.validate().is_err(), "speed {speed} is refused up front");
        let draw = |seed: u64| {
            let mut streams = TrialStreams::new(seed);
            let idm = traffic::world::draw_trailing_idm(
                &cfg.scenario.trailing.idm,
                &cfg.world,
                &mut streams.params,
            );
            traffic::world::sample_initial_scene(&cfg.scenario, &idm, &mut streams.jitter)
        };
        let failed = (0..n)
            .filter(|&seed| match draw(seed) {
                Ok(_) => false,
                Err(e) => {
                    assert!(e.to_string().contains("scenario.trailing.speed"), "{e}");
                    true
                }
            })
            .count() as f64;
        let se = (expected * (1.0 - expected) / n as f64).sqrt();
        let seen = failed / n as f64;
        assert!(
            (seen - expected).abs() < 4.5 * se,
            "speed {speed}: {seen} of the draws failed, expected {expected} +- {se}"
        );
    }
}

/// The trial runs on past the merge point until T's reaction has been seen: it ends once
/// the ego has been in T's lane for `world.observe_after_merge` and is `end_past_merge`
/// past the merge point, whichever comes later; with no observation time it ends where it
/// always did, at the first world step 60 m past the merge point.
#[test]
fn trial_ends_once_the_interaction_has_been_observed() {
    let cfg = TrafficConfig::default();
    for (observe, c) in [(5.0, 0.0), (5.0, 1.0), (0.0, 0.0), (12.0, 1.0)] {
        let mut cfg = cfg;
        cfg.world.observe_after_merge = observe;
        let mut w = World::new(&cfg, c, 7).unwrap();
        let mut last_s = f64::NEG_INFINITY;
        while !w.is_done() {
            last_s = w.snapshot().ego.s;
            w.step_planner(EgoCommand::Jerk(0.0));
        }
        let m = w.metrics();
        assert_eq!(w.termination(), Some(Termination::PastMerge), "{observe}");
        let entry = m.ttc_window_start.unwrap();
        let end = w.time();
        let s = w.snapshot().ego.s;
        assert!(s >= cfg.world.end_past_merge && end - entry >= observe - 1e-9);
        // One planner step earlier neither had held together (the world steps are inside it).
        let one_before = end - cfg.world.planner_dt;
        assert!(
            last_s < cfg.world.end_past_merge || one_before - entry < observe - 1e-9,
            "{observe}: {last_s} at {one_before}"
        );
        if observe == 0.0 {
            // The old end: the first planner step at or past 60 m.
            assert!(last_s < cfg.world.end_past_merge);
        }
    }
}

/// A driver who changes its mind (`world.cooperation_switch`): T's c becomes 1 - c (or the
/// configured value) at the first step at which the ego's time to the merge point is at or
/// below a threshold drawn from U(ttm_min, ttm_max) on its own stream; the trial's other
/// draws (T's parameters, the initial scene) are those of the same seed without the switch.
#[test]
fn a_cooperation_switch_comes_once_at_its_drawn_time_to_the_merge_point() {
    let off = TrafficConfig::default();
    let mut on = off;
    on.world.cooperation_switch.enabled = true;
    on.validate().unwrap();
    let mut thresholds = Vec::new();
    for (seed, c) in (0..40u64).map(|k| (k, if k % 2 == 0 { 1.0 } else { 0.0 })) {
        let mut a = World::new(&on, c, seed).unwrap();
        let b = World::new(&off, c, seed).unwrap();
        assert_eq!(a.scene(), b.scene(), "seed {seed}: the initial scene moved");
        assert_eq!(a.trailing_driver().idm, b.trailing_driver().idm);
        let mut last_ttm = f64::INFINITY;
        while !a.is_done() {
            let e = a.snapshot().ego;
            let (ttm_now, t_now) = (ttm(e.s, e.v), a.time());
            let before = a.trailing_driver().c;
            a.step(EgoCommand::Jerk(0.0));
            if a.trailing_driver().c != before {
                assert_eq!(a.trailing_driver().c, 1.0 - c);
                assert_eq!(a.switch_time(), Some(t_now));
                // The threshold lies between the TTM of the step before and this one's.
                assert!((0.0..=3.0 + 1e-9).contains(&ttm_now.max(0.0)), "{ttm_now}");
                thresholds.push((ttm_now, last_ttm));
            }
            last_ttm = ttm_now;
        }
        assert!(a.switch_time().is_some(), "seed {seed}: never switched");
        assert_eq!(a.trailing_driver().c, 1.0 - c);
    }
    // The thresholds spread over the whole window: some switch early (TTM near 3 s), some
    // late (near 0).
    assert!(thresholds.iter().any(|(t, _)| *t > 2.0));
    assert!(thresholds.iter().any(|(t, _)| *t < 1.0));
    // A given value, and the checks of the section.
    on.world.cooperation_switch.to = Some(0.4);
    let mut w = World::new(&on, 1.0, 3).unwrap();
    while !w.is_done() {
        w.step(EgoCommand::Jerk(0.0));
    }
    assert_eq!(w.trailing_driver().c, 0.4);
    on.world.cooperation_switch.ttm_min = 4.0;
    let e = on.validate().unwrap_err().to_string();
    assert!(e.contains("world.cooperation_switch.ttm_max"), "{e}");
}

/// The world's own run without the switch (its twin, from the switch on) is the trial with
/// the switch off under the same commands: T's speed differences against a second world run
/// by hand agree exactly, and some switches change T's driving while others do not.
#[test]
fn the_twin_without_the_switch_is_the_same_trial_with_the_switch_off() {
    let off = TrafficConfig::default();
    let mut on = off;
    on.world.cooperation_switch.enabled = true;
    let (mut changed, mut unchanged) = (0, 0);
    for (seed, c) in (0..30u64).map(|k| (k, if k % 2 == 0 { 1.0 } else { 0.0 })) {
        let mut a = World::new(&on, c, seed).unwrap();
        let mut b = World::new(&off, c, seed).unwrap();
        let mut largest = 0.0f64;
        let mut k = 0;
        while !a.is_done() {
            // A command that varies, as a planner's would.
            let cmd = EgoCommand::Jerk(if k % 7 < 3 { 0.6 } else { -0.3 });
            k += 1;
            assert_eq!(
                a.switch_speed_difference().is_some(),
                a.switch_time().is_some()
            );
            a.step(cmd);
            if !b.is_done() {
                b.step(cmd);
            }
            if a.switch_time().is_some() {
                largest = largest.max((a.snapshot().trailing.v - b.snapshot().trailing.v).abs());
            } else {
                assert_eq!(a.snapshot(), b.snapshot(), "seed {seed}: before the switch");
            }
        }
        let d = a.switch_speed_difference().expect("switched");
        assert_eq!(d, largest, "seed {seed}");
        if d > 0.5 {
            changed += 1;
        } else {
            unchanged += 1;
        }
    }
    assert!(
        changed > 0 && unchanged > 0,
        "{changed} changed, {unchanged} not"
    );
}
