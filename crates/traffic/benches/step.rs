//! Cost of the hot functions a planner calls: the point-mass scene step (with C-IDM),
//! the E-T distance, and a full world planner step for comparison.
//!
//! `cargo bench -p traffic --bench step` (add `-- quick` for a shorter run). Each case is
//! warmed up, then timed in `samples` batches sized to take about 20 ms each; it prints the
//! median time per call and the spread over batches. A plain timing loop rather than
//! criterion: criterion and its dependencies were a fifth of the test suite's cold build,
//! and the medians here are what the README quotes.

use std::hint::black_box;
use std::time::Instant;

use traffic::config::TrafficConfig;
use traffic::scene::{Scene, SceneModel};
use traffic::vehicle::Lon;
use traffic::world::{EgoCommand, World};

/// Times `f` and prints the median nanoseconds per call over `samples` batches.
fn bench<T>(name: &str, samples: usize, mut f: impl FnMut() -> T) {
    // Warm-up, and a batch size that makes one batch about 20 ms.
    let t0 = Instant::now();
    let mut calls = 0u64;
    while t0.elapsed().as_secs_f64() < 0.05 {
        black_box(f());
        calls += 1;
    }
    let per_call = t0.elapsed().as_secs_f64() / calls as f64;
    let batch = ((0.02 / per_call) as u64).max(1);
    let mut ns: Vec<f64> = (0..samples)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..batch {
                black_box(f());
            }
            t.elapsed().as_secs_f64() * 1e9 / batch as f64
        })
        .collect();
    ns.sort_by(f64::total_cmp);
    println!(
        "{name:<40} median {:>12.1} ns/call  (min {:.1}, max {:.1}; {samples} batches x {batch} calls)",
        ns[samples / 2],
        ns[0],
        ns[samples - 1]
    );
}

fn main() {
    let quick = std::env::args().any(|a| a == "quick");
    let samples = if quick { 11 } else { 51 };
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
    bench("scene_step_c1", samples, || {
        model.step(black_box(&sc), black_box(1.0), black_box(0.3), 0.2)
    });
    bench("scene_step_20_steps_plus_distance", samples, || {
        let mut s = *black_box(&sc);
        let mut d = 0.0;
        for _ in 0..20 {
            s = model.step(&s, 0.5, 0.0, 0.2);
            d += model.distance_et(&s);
        }
        (s, d)
    });
    bench("world_trial_constant_speed", samples, || {
        let mut w = World::new(&cfg, 0.0, black_box(1)).unwrap();
        while !w.is_done() {
            w.step_planner(EgoCommand::Accel(0.0));
        }
        w.metrics().min_distance
    });
}
