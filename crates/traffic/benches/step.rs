//! Cost of the hot functions a planner calls: the point-mass scene step (with C-IDM),
//! the E-T distance, and a full world planner step for comparison.
//!
//! `cargo bench -p traffic --bench step`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use traffic::config::TrafficConfig;
use traffic::scene::{Scene, SceneModel};
use traffic::vehicle::Lon;
use traffic::world::{EgoCommand, World};

fn bench(c: &mut Criterion) {
    let cfg = TrafficConfig::default();
    let model = SceneModel::from_config(&cfg.scenario).unwrap();
    let sc = Scene {
        ego: Lon {
            s: -140.0,
            v: 20.0,
            a: 0.0,
        },
        trailing: Lon {
            s: -181.25,
            v: 25.0,
            a: 0.0,
        },
        lead: Lon {
            s: -121.8,
            v: 25.0,
            a: 0.0,
        },
    };
    c.bench_function("scene_step_c1", |b| {
        b.iter(|| model.step(black_box(&sc), black_box(1.0), black_box(0.3), 0.2))
    });
    c.bench_function("scene_step_20_steps_plus_distance", |b| {
        b.iter(|| {
            let mut s = *black_box(&sc);
            let mut d = 0.0;
            for _ in 0..20 {
                s = model.step(&s, 0.5, 0.0, 0.2);
                d += model.distance_et(&s);
            }
            (s, d)
        })
    });
    c.bench_function("world_trial_constant_speed", |b| {
        b.iter(|| {
            let mut w = World::new(&cfg, 0.0, black_box(1)).unwrap();
            while !w.is_done() {
                w.step_planner(EgoCommand::Accel(0.0));
            }
            w.metrics().min_distance
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
