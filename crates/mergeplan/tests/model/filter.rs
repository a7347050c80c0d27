//! The cooperation estimators against exact references: the grid filter against a
//! brute-force Bayes computation over every dithering path on a small grid, and the
//! particle filter (K = 2000) against the grid filter (1001 points) on recorded trials.

use merge_planner::estimator::{GridEstimator, ParticleEstimator};
use merge_planner::model::{MergeObs, MergePomdp, MergeState};
use mergeplan::config::{Config, EstimatorKind, FilterSection};
use mergeplan::record::{StrategyName, TrialSpec};
use mergeplan::trace::TraceRow;
use mergeplan::trial::run_trial;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;

/// A recorded trace of the `learned` strategy (its observations and jerks).
fn record(cfg: &Config, c: f64, seed: u64) -> Vec<TraceRow> {
    let spec = TrialSpec {
        strategy: StrategyName::Learned,
        c_true: c,
        trial_id: seed,
        seed,
    };
    run_trial(cfg, &spec, true).unwrap().trace.unwrap()
}

/// Brute force: the posterior over the grid after conditioning on `obs[1..]`, by summing
/// prior x prod(likelihood x dither move) over every path of grid indices (each step has
/// three moves of probability 1/3, clamped at the ends).
fn brute_force(
    model: &MergePomdp,
    n: usize,
    m: usize,
    obs: &[MergeObs],
    jerks: &[f64],
) -> Vec<f64> {
    let steps = obs.len() - 1;
    let mut post = vec![0.0; n];
    let paths = 3usize.pow(steps as u32);
    for start in 0..n {
        for code in 0..paths {
            let mut i = start;
            let mut p = 1.0 / n as f64;
            let mut k = code;
            for t in 0..steps {
                let s = MergeState {
                    scene: obs[t].scene(),
                    c: i as f64 / (n - 1) as f64,
                    driver: model.nominal_driver(),
                    beside: false,
                };
                let next = model.transition(&s, jerks[t]);
                p *= model.trailing_likelihood(&next.scene.trailing, &obs[t + 1]);
                let mv = k % 3;
                k /= 3;
                i = match mv {
                    0 => i.saturating_sub(m),
                    1 => i,
                    _ => (i + m).min(n - 1),
                };
                p /= 3.0;
            }
            post[i] += p;
        }
    }
    let z: f64 = post.iter().sum();
    post.iter().map(|p| p / z).collect()
}

#[test]
fn grid_filter_equals_brute_force_bayes_on_a_small_grid() {
    let mut cfg = Config::default();
    cfg.planner.search.max_queries = Some(100);
    // 11 points, dither 0.2 = 2 cells, a likelihood sharp enough to discriminate.
    cfg.filter = FilterSection {
        kind: EstimatorKind::Grid,
        grid_points: 11,
        dither: 0.2,
        ..FilterSection::default()
    };
    let model = MergePomdp::for_filter(&cfg.agent()).unwrap();
    for (c, seed) in [(1.0, 11u64), (0.0, 12)] {
        let rows = record(&cfg, c, seed);
        // Steps 8..15: T is reacting (or not) to the ego, so c matters.
        let obs: Vec<MergeObs> = rows[8..15].iter().map(|r| r.observation()).collect();
        let jerks: Vec<f64> = rows[8..15].iter().map(|r| r.jerk).collect();
        let mut g = GridEstimator::new(&cfg.filter, &obs[0]).unwrap();
        for t in 1..obs.len() {
            g.update(&model, jerks[t - 1], &obs[t]);
        }
        let reference = brute_force(&model, 11, 2, &obs, &jerks);
        let mut informative = false;
        for (a, b) in g.probabilities().iter().zip(&reference) {
            assert!((a - b).abs() < 1e-12, "c = {c}: {a} vs {b}");
            informative |= (b - 1.0 / 11.0).abs() > 0.01;
        }
        assert!(informative, "c = {c}: the window does not discriminate c");
        // Mean and quantiles from the reference.
        let mean: f64 = reference
            .iter()
            .enumerate()
            .map(|(i, p)| p * i as f64 / 10.0)
            .sum();
        assert!((g.estimate().mean - mean).abs() < 1e-12);
        let mut acc = 0.0;
        let q05 = reference
            .iter()
            .position(|p| {
                acc += p;
                acc >= 0.05
            })
            .unwrap();
        assert_eq!(g.estimate().q05, q05 as f64 / 10.0);
    }
}

fn total_variation(a: &[f64], b: &[f64]) -> f64 {
    0.5 * a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f64>()
}

/// 10 trials with c = 0 and 10 with c = 1: the particle filter with K = 2000 stays within
/// 0.05 of the grid posterior mean and within total variation 0.1 on 20 bins at every step.
#[test]
fn particle_filter_agrees_with_grid_filter_on_recorded_trials() {
    let cfg = Config::default();
    let mut fcfg = cfg.filter.clone();
    fcfg.particles = 2000;
    let model = MergePomdp::for_filter(&cfg.agent()).unwrap();
    let cases: Vec<(f64, u64)> = (0..10u64)
        .flat_map(|k| [(0.0, 100 + k), (1.0, 200 + k)])
        .collect();
    let results: Vec<(f64, u64, f64, f64, usize)> = cases
        .par_iter()
        .map(|&(c, seed)| {
            let rows = record(&cfg, c, seed);
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            let first = rows[0].observation();
            let mut pf = ParticleEstimator::new(&fcfg, &first, &mut rng).unwrap();
            let mut grid = GridEstimator::new(&fcfg, &first).unwrap();
            let (mut worst_mean, mut worst_tv) = (0.0f64, 0.0f64);
            let (mut hp, mut hg) = (Vec::new(), Vec::new());
            for t in 1..rows.len() {
                let o = rows[t].observation();
                let j = rows[t - 1].jerk;
                pf.update(&model, j, &o, &mut rng);
                grid.update(&model, j, &o);
                worst_mean = worst_mean.max((pf.estimate().mean - grid.estimate().mean).abs());
                pf.histogram(20, &mut hp);
                grid.histogram(20, &mut hg);
                worst_tv = worst_tv.max(total_variation(&hp, &hg));
            }
            (c, seed, worst_mean, worst_tv, rows.len())
        })
        .collect();
    let mut worst = (0.0f64, 0.0f64);
    for &(c, seed, m, tv, n) in &results {
        println!("c = {c}, seed {seed}: {n} steps, worst |mean diff| {m:.4}, worst TV {tv:.4}");
        worst.0 = worst.0.max(m);
        worst.1 = worst.1.max(tv);
    }
    println!(
        "worst over 20 traces: |mean diff| {:.4}, TV {:.4}",
        worst.0, worst.1
    );
    assert!(worst.0 <= 0.05, "mean difference {}", worst.0);
    assert!(worst.1 <= 0.1, "total variation {}", worst.1);
}
