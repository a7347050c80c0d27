//! The planner's fast leaf rollout against its definition, and the reach bounds it rests
//! on against simulated trailing cars.

use merge_planner::driver::Nominal;
use merge_planner::model::{MergePomdp, MergeState, TrailingReach};
use merge_planner::strategy::{MergeLeaf, PlannerLeaf};
use mergeplan::config::{Config, LeafKind};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use traffic::scene::Scene;
use traffic::vehicle::{Lon, point_mass_step};

fn random_state(rng: &mut Xoshiro256PlusPlus) -> MergeState {
    let ego_s = rng.random_range(-210.0..70.0);
    let t_s = ego_s + rng.random_range(-90.0..60.0);
    let c = match rng.random_range(0..4) {
        0 => 0.0,
        1 => 1.0,
        _ => rng.random::<f64>(),
    };
    MergeState {
        scene: Scene {
            ego: Lon {
                s: ego_s,
                v: rng.random_range(0.0..35.0),
                a: rng.random_range(-4.0..4.0),
            },
            trailing: Lon {
                s: t_s,
                v: rng.random_range(0.0..35.0),
                a: 0.0,
            },
            lead: Lon {
                s: t_s + rng.random_range(-10.0..120.0),
                v: rng.random_range(0.0..35.0),
                a: 0.0,
            },
        },
        c,
        // The paper's driver slot: T driven by the model's nominal driver.
        driver: Nominal,
        beside: false,
    }
}

/// The lazy rollout returns the reference rollout's value bit for bit, and the same number
/// of steps, for every leaf policy, on states all over the road (both sides of the merge
/// point, T behind and ahead, every kind of c); both of its paths are exercised.
#[test]
fn lazy_rollout_equals_reference_bit_for_bit() {
    let m = MergePomdp::for_planner(&Config::default().agent()).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(12);
    let mut hist = Vec::new();
    let (mut skipped, mut simulated, mut penalised) = (0usize, 0usize, 0usize);
    for kind in [
        LeafKind::Commit,
        LeafKind::Relax,
        LeafKind::Hold,
        LeafKind::Random,
        LeafKind::Zero,
    ] {
        let leaf = MergeLeaf {
            kind,
            commit_accel: 2.0,
            commit_deadband: 0.05,
        };
        for i in 0..4000 {
            let s = random_state(&mut rng);
            let steps = rng.random_range(0..46);
            let seed = 1000 + i;
            let (want, want_steps) =
                leaf.rollout_reference(&m, &s, steps, &mut Xoshiro256PlusPlus::seed_from_u64(seed));
            let got = leaf.rollout(
                &m,
                &s,
                steps,
                &mut hist,
                &mut Xoshiro256PlusPlus::seed_from_u64(seed),
            );
            assert_eq!(
                got.value.to_bits(),
                want.to_bits(),
                "{kind:?} {s:?} {steps}"
            );
            assert_eq!(got.steps, want_steps);
            assert!(got.trailing_steps <= got.steps);
            skipped += got.steps - got.trailing_steps;
            simulated += got.trailing_steps;
            penalised += usize::from(want < -100.0);
        }
    }
    assert!(
        skipped > 10_000 && simulated > 10_000,
        "{skipped} {simulated}"
    );
    assert!(penalised > 100, "{penalised}");
}

/// Every simulated trailing car stays inside its reach: C-IDM cars behind random egos and
/// leads, and cars driven by arbitrary accelerations between `-b_max` and the free-road
/// IDM's. On a free road and at full braking from the start the bounds are attained (so
/// they are not loose by construction).
#[test]
fn trailing_reach_contains_every_trajectory() {
    let cfg = Config::default();
    let m = MergePomdp::for_planner(&cfg.agent()).unwrap();
    let idm = m.scene_model.trailing_idm;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let inside = |r: &TrailingReach, t: &Lon| {
        r.lo_s <= t.s + 1e-9 && t.s <= r.hi_s + 1e-9 && r.lo_v <= t.v + 1e-9 && t.v <= r.hi_v + 1e-9
    };
    for _ in 0..3000 {
        let mut s = random_state(&mut rng);
        let mut reach = m.trailing_reach(&s.scene.trailing);
        for _ in 0..50 {
            let j = rng.random_range(-0.6..0.6);
            s = m.transition(&s, j);
            m.advance_reach(&mut reach);
            assert!(inside(&reach, &s.scene.trailing), "{reach:?} {s:?}");
        }
    }
    // Extremes and random accelerations on the point-mass step alone.
    for _ in 0..2000 {
        let v0: f64 = rng.random_range(0.0..35.0);
        let start = Lon {
            s: -100.0,
            v: v0,
            a: 0.0,
        };
        let mut reach = m.trailing_reach(&start);
        let (mut up, mut down, mut any) = (start, start, start);
        for _ in 0..50 {
            // The highest acceleration the IDM can give at this speed.
            let a_up = idm.free_accel(up.v);
            up = point_mass_step(up, a_up, m.dt);
            down = point_mass_step(down, -idm.b_max, m.dt);
            let a = rng
                .random_range(-idm.b_max..=idm.a_max)
                .min(idm.free_accel(any.v));
            any = point_mass_step(any, a, m.dt);
            m.advance_reach(&mut reach);
            for t in [&up, &down, &any] {
                assert!(inside(&reach, t), "{reach:?} {t:?}");
            }
        }
        assert!((reach.lo_s - down.s).abs() < 1e-9, "{reach:?} {down:?}");
        assert_eq!(reach.hi_s, up.s);
    }
    // The upper bound is the free-road car itself; from 10 m/s over 4 s it is below
    // accelerating at a_max (40 + 16 = 56 m, by hand) and above constant speed (40 m).
    let start = Lon {
        s: 0.0,
        v: 10.0,
        a: 0.0,
    };
    let mut reach = m.trailing_reach(&start);
    assert!(reach.free_road);
    let mut t = start;
    for _ in 0..20 {
        t = point_mass_step(t, idm.free_accel(t.v), m.dt);
        m.advance_reach(&mut reach);
    }
    assert_eq!((reach.hi_s, reach.hi_v), (t.s, t.v));
    assert!(
        reach.hi_s > 40.0 + 15.0 && reach.hi_s < 56.0,
        "{}",
        reach.hi_s
    );
}

/// The planner's leaf estimator returns the reference rollout's value and steps bit for bit
/// for the deterministic policies, whether a rollout is computed on a fresh ego path, on a
/// cached one with other T and L (and c), or looked up: states are drawn in groups that
/// share the ego's state, some repeated whole, over both sides of the merge point. A model
/// with another reward, used afterwards by the same estimator, gets its own values.
#[test]
fn planner_leaf_equals_reference_bit_for_bit() {
    let cfg = Config::default();
    let m = MergePomdp::for_planner(&cfg.agent()).unwrap();
    let mut other = m.clone();
    other.reward.d_safety += 6.0;
    other.v_ref += 1.5;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(21);
    let mut no_draws = Xoshiro256PlusPlus::seed_from_u64(0);
    for kind in [LeafKind::Commit, LeafKind::Relax, LeafKind::Hold] {
        let leaf = MergeLeaf {
            kind,
            commit_accel: 2.0,
            commit_deadband: 0.05,
        };
        let mut planner_leaf = PlannerLeaf::new(leaf);
        let (mut penalised, mut simulated) = (0usize, 0usize);
        for model in [&m, &other, &m] {
            for _ in 0..600 {
                let base = random_state(&mut rng);
                let steps = rng.random_range(0..46);
                let mut group = vec![base];
                for _ in 0..4 {
                    let mut s = random_state(&mut rng);
                    s.scene.ego = base.scene.ego;
                    group.push(s);
                }
                group.push(base);
                for s in &group {
                    let (want, want_steps) = leaf.rollout_reference(model, s, steps, &mut no_draws);
                    let fresh = planner_leaf.rollout(model, s, steps);
                    let memo = planner_leaf.remembered_rollout(model, s, steps);
                    for got in [fresh, memo] {
                        assert_eq!(
                            got.value.to_bits(),
                            want.to_bits(),
                            "{kind:?} {s:?} {steps}"
                        );
                        assert_eq!(got.steps, want_steps);
                    }
                    assert_eq!(memo, fresh);
                    penalised += usize::from(want < -100.0);
                    simulated += fresh.trailing_steps;
                }
            }
        }
        assert!(
            penalised > 100 && simulated > 10_000,
            "{penalised} {simulated}"
        );
        // Nearly every group's repeated state was looked up (the memo is emptied when half
        // full, now and then between a state and its repeat).
        assert!(
            planner_leaf.rollouts().1 >= 3 * 500,
            "{:?}",
            planner_leaf.rollouts()
        );
    }
}

/// [`TrailingBound`]'s ends contain [`TrailingReach`]'s at every step (so everything the
/// reach contains), and the lower end equals it: braking to a stop in closed form.
#[test]
fn trailing_bound_contains_the_reach() {
    let m = MergePomdp::for_planner(&Config::default().agent()).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    for i in 0..5000 {
        let v = if i % 10 == 0 {
            m.scene_model.trailing_idm.v0
        } else {
            rng.random_range(0.0..45.0)
        };
        let start = Lon {
            s: rng.random_range(-200.0..50.0),
            v,
            a: 0.0,
        };
        let bound = m.trailing_bound(&start);
        let mut reach = m.trailing_reach(&start);
        for k in 1..=50 {
            m.advance_reach(&mut reach);
            let t = k as f64 * m.dt;
            assert!(
                bound.hi_s(t) >= reach.hi_s - 1e-9,
                "{bound:?} {reach:?} {k}"
            );
            assert!(
                (bound.lo_s(t) - reach.lo_s).abs() < 1e-9,
                "{bound:?} {reach:?} {k}"
            );
        }
    }
}
