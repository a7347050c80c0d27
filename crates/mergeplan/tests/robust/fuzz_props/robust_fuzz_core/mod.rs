//! The cores of the `cargo fuzz` targets (fuzz/fuzz_targets/*.rs include this file), also
//! run as proptest properties by `tests/robust/fuzz_props.rs` so that the ordinary test
//! suite exercises them. Each takes arbitrary bytes and panics only on a violated property.
//!
//! - [`config_bytes`]: the bytes as a configuration file. Either [`Config::from_toml_str`]
//!   returns an error with a non-empty message, or the configuration validates and
//!   survives a round trip through its own TOML unchanged.
//! - [`step_numbers`]: the bytes as little-endian `f64`s (so NaN, infinities, subnormals and
//!   huge values all occur), used as an initial scene, a cooperation level, observations and
//!   commands for one world step, one model step, one estimator update (particle and grid)
//!   and one planning step. The world is refused at construction or stays finite; a model
//!   step on finite, physical numbers stays finite; estimates are always finite and in
//!   [0, 1]; the planner's jerk is always one of the configured actions.

#![allow(dead_code)]

use merge_planner::estimator::Estimator;
use merge_planner::model::{MergeObs, MergePomdp, MergeState};
use merge_planner::strategy::Agent;
use mergeplan::config::{Config, EstimatorKind};
use mergeplan::record::StrategyName;
use pomdp::{ObservationModel, Pomdp};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use traffic::config::{TrafficConfig, WorldConfig};
use traffic::rng::TrialStreams;
use traffic::scene::Scene;
use traffic::vehicle::Lon;
use traffic::world::{EgoCommand, World};

/// Parses `data` as a configuration file (see the module documentation).
pub fn config_bytes(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match Config::from_toml_str(text) {
        Ok(cfg) => {
            cfg.validate().expect("a parsed configuration validates");
            let again = Config::from_toml_str(&cfg.to_toml_string())
                .expect("the serialised configuration parses back");
            assert_eq!(again, cfg, "round trip changed the configuration");
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
}

/// Reads `f64`s from bytes, 8 at a time, then zeros.
pub struct Numbers<'a> {
    data: &'a [u8],
}

impl<'a> Numbers<'a> {
    /// Numbers from `data`.
    pub fn new(data: &'a [u8]) -> Self {
        Numbers { data }
    }

    /// The next number (0 once the bytes run out).
    pub fn next_f64(&mut self) -> f64 {
        if self.data.len() < 8 {
            self.data = &[];
            return 0.0;
        }
        let (head, tail) = self.data.split_at(8);
        self.data = tail;
        f64::from_le_bytes(head.try_into().expect("8 bytes"))
    }

    /// The next byte (0 once the bytes run out).
    pub fn next_u8(&mut self) -> u8 {
        match self.data.split_first() {
            Some((b, tail)) => {
                self.data = tail;
                *b
            }
            None => 0,
        }
    }
}

/// Encodes numbers as [`Numbers`] reads them (for generating inputs).
pub fn encode(xs: &[f64]) -> Vec<u8> {
    xs.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn lon(n: &mut Numbers) -> Lon {
    Lon {
        s: n.next_f64(),
        v: n.next_f64(),
        a: n.next_f64(),
    }
}

fn finite_scene(s: &Scene) -> bool {
    [s.ego, s.trailing, s.lead]
        .iter()
        .all(|l| l.s.is_finite() && l.v.is_finite() && l.a.is_finite())
}

/// Finite and of road scale: what a world or a sensor can produce.
fn physical(s: &Scene) -> bool {
    [s.ego, s.trailing, s.lead].iter().all(|l| {
        l.s.is_finite() && l.s.abs() <= 1e5 && (0.0..=100.0).contains(&l.v) && l.a.abs() <= 100.0
    })
}

fn obs(n: &mut Numbers) -> MergeObs {
    MergeObs {
        ego_s: n.next_f64(),
        ego_v: n.next_f64(),
        ego_a: n.next_f64(),
        trailing_s: n.next_f64(),
        trailing_v: n.next_f64(),
        lead_s: n.next_f64(),
        lead_v: n.next_f64(),
        ego_beside: false,
    }
}

fn small_config(kind: EstimatorKind) -> Config {
    let mut cfg = Config::default();
    cfg.planner.search.max_queries = Some(3);
    cfg.planner.search.max_depth = Some(8);
    cfg.filter.kind = kind;
    cfg.filter.particles = 16;
    cfg.filter.grid_points = 21;
    cfg
}

/// Runs the world, model, estimator and planner on numbers from `data` (see the module
/// documentation).
pub fn step_numbers(data: &[u8]) {
    let mut n = Numbers::new(data);
    let selector = n.next_u8();
    let scene = Scene {
        ego: lon(&mut n),
        trailing: lon(&mut n),
        lead: lon(&mut n),
    };
    let c = n.next_f64();
    let jerk = n.next_f64();

    // 1. The world: refused at construction, or finite after a step under any command.
    let cfg = if selector & 1 == 0 {
        TrafficConfig::default()
    } else {
        TrafficConfig {
            world: WorldConfig::ideal(),
            ..TrafficConfig::default()
        }
    };
    if let Ok(mut w) = World::with_initial(
        &cfg,
        c,
        scene,
        cfg.scenario.trailing.idm,
        TrialStreams::new(u64::from(selector)),
    ) {
        let cmd = if selector & 2 == 0 {
            EgoCommand::Jerk(jerk)
        } else {
            EgoCommand::Accel(jerk)
        };
        let r = w.step_planner(cmd);
        let s = w.scene();
        assert!(finite_scene(&s), "world left the finite numbers: {s:?}");
        assert!(s.ego.v >= 0.0 && s.trailing.v >= 0.0 && s.lead.v >= 0.0);
        assert!(r.reward.is_finite());
        assert!(!w.metrics().min_ttc.is_nan());
    }

    // 2. The model: any numbers in, no panic; finite, physical numbers in, finite out.
    let kind = if selector & 4 == 0 {
        EstimatorKind::Particle
    } else {
        EstimatorKind::Grid
    };
    let full = small_config(kind);
    let model = MergePomdp::for_planner(&full.agent()).expect("the default model builds");
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(u64::from(selector));
    let state = MergeState {
        scene,
        c,
        driver: model.nominal_driver(),
        beside: false,
    };
    let step = model.step(&state, &jerk, &mut rng);
    let o = obs(&mut n);
    let lik = model.obs_likelihood(&state, &jerk, &step.state, &o);
    assert!(lik.is_nan() || lik >= 0.0, "negative likelihood {lik}");
    let physical_in = physical(&scene) && (0.0..=1.0).contains(&c) && jerk.is_finite();
    if physical_in {
        assert!(
            finite_scene(&step.state.scene),
            "finite in, non-finite out: {scene:?} -> {:?}",
            step.state.scene
        );
        assert!(step.reward.is_finite());
        if o.trailing_s.is_finite() && o.trailing_v.is_finite() {
            assert!(lik.is_finite());
        }
    }

    // 3. The estimator and the planner on arbitrary observations: first anchored on one,
    // then updated with another.
    let first = obs(&mut n);
    let second = obs(&mut n);
    let filter_model = MergePomdp::for_filter(&full.agent()).expect("the default model builds");
    let mut est = Estimator::new(&full.filter, &filter_model, &first, &mut rng)
        .expect("the small filter section is valid");
    est.update(&filter_model, jerk, &second, &mut rng);
    let e = est.estimate();
    for x in [e.mean, e.q05, e.q95] {
        assert!((0.0..=1.0).contains(&x), "estimate {e:?}");
    }
    assert!(e.q05 <= e.q95);
    let sampled = est.sample_c(&mut rng);
    assert!((0.0..=1.0).contains(&sampled));

    let strategy = StrategyName::ALL[usize::from(selector >> 3) % StrategyName::ALL.len()];
    let c_true = if (0.0..=1.0).contains(&c) { c } else { 0.5 };
    let mut agent = Agent::new(&full.agent(), strategy, c_true).expect("the small config is valid");
    for o in [first, second] {
        let d = agent.act(&o, &mut rng);
        if strategy == StrategyName::Sidm || !d.planned {
            // The SIDM ego, and any ego once the planner's episode is over, commands an
            // acceleration; the world maps NaN to "hold".
            assert!(matches!(d.command, EgoCommand::Accel(_)));
            assert_eq!(d.iterations, 0);
        } else {
            assert!(
                full.planner.actions.contains(&d.jerk),
                "jerk {} not an action",
                d.jerk
            );
            assert_eq!(Some(d.iterations), full.planner.search.max_queries);
        }
        if let Some(e) = d.estimate {
            for x in [e.mean, e.q05, e.q95] {
                assert!((0.0..=1.0).contains(&x), "estimate {e:?}");
            }
        }
    }
}
