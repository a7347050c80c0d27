//! The conflict of the paper exists in this world: an ego that ignores T comes within
//! d_safety of a non-cooperative T (c = 0) in at least 95 % of 200 jittered trials and of a
//! cooperative T (c = 1) in at most 10 %; a ramp of positive jerk escapes c = 0.
//! 200 trials per cell take well under a second in the optimised test profile.

use traffic::config::TrafficConfig;
use traffic::ego::SimpleEgo;
use traffic::rng::TrialStreams;
use traffic::world::World;

fn close_count(ego0: SimpleEgo, c: f64, trials: u64) -> usize {
    let cfg = TrafficConfig::default();
    (0..trials)
        .filter(|&seed| {
            let mut w = World::new(&cfg, c, seed).unwrap();
            let mut rng = TrialStreams::new(seed).strategy;
            let mut ego = ego0;
            while !w.is_done() {
                let cmd = ego.command(
                    w.observation(),
                    w.model(),
                    &cfg.scenario.ego,
                    cfg.world.planner_dt,
                    &mut rng,
                );
                w.step_planner(cmd);
            }
            w.metrics().close_approach
        })
        .count()
}

#[test]
fn constant_speed_ego_conflicts_with_non_cooperative_trailer_only() {
    let n = 200;
    let k0 = close_count(SimpleEgo::ConstantSpeed, 0.0, n);
    let k1 = close_count(SimpleEgo::ConstantSpeed, 1.0, n);
    assert!(k0 >= 190, "c = 0: {k0}/{n}");
    assert!(k1 <= 20, "c = 1: {k1}/{n}");
}

#[test]
fn idm_ego_conflicts_with_non_cooperative_trailer_only() {
    let n = 200;
    let k0 = close_count(SimpleEgo::Idm, 0.0, n);
    let k1 = close_count(SimpleEgo::Idm, 1.0, n);
    assert!(k0 >= 190, "c = 0: {k0}/{n}");
    assert!(k1 <= 20, "c = 1: {k1}/{n}");
}

/// (close, collide) counts of a jerk pulse ego: +0.6 m/s^3 for `half`, then -0.6 for `half`.
fn pulse_counts(half: f64, c: f64, trials: u64) -> (usize, usize) {
    let cfg = TrafficConfig::default();
    let (mut close, mut collide) = (0, 0);
    for seed in 0..trials {
        let mut w = World::new(&cfg, c, seed).unwrap();
        let mut ego = SimpleEgo::JerkPulse { jerk: 0.6, half };
        let mut rng = TrialStreams::new(seed).strategy;
        while !w.is_done() {
            // Hand-written schedule, checked against the JerkPulse driver.
            let t = w.time();
            let j = if t < half - 1e-9 {
                0.6
            } else if t < 2.0 * half - 1e-9 {
                -0.6
            } else {
                0.0
            };
            let cmd = ego.command(w.observation(), w.model(), &cfg.scenario.ego, 0.2, &mut rng);
            assert_eq!(cmd, traffic::world::EgoCommand::Jerk(j));
            w.step_planner(cmd);
        }
        close += usize::from(w.metrics().close_approach);
        collide += usize::from(w.metrics().collision.is_some());
    }
    (close, collide)
}

#[test]
fn speeding_up_early_within_the_jerk_limits_avoids_the_conflict() {
    // The escape a planner that knows c = 0 needs exists: a 3.5 s jerk pulse puts the ego
    // ahead of T without running into L (measured 0/200 close, 0/200 collisions).
    for c in [0.0, 1.0] {
        let (close, collide) = pulse_counts(3.5, c, 200);
        assert!(
            close <= 4 && collide == 0,
            "c = {c}: close {close}, collide {collide}"
        );
    }
    // Too short a pulse does not get ahead of a non-cooperative T in every trial.
    let (close, _) = pulse_counts(2.0, 0.0, 200);
    assert!(close >= 10, "{close}");
}
