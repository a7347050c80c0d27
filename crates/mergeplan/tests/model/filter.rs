//! The cooperation estimators against exact references: the grid filter against a
//! brute-force Bayes computation over every path of dithering moves (and switches) on a
//! small grid, and the particle filter (K = 2000) against the grid filter (1001 points) on
//! recorded trials and on trials whose driver changes its mind.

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
/// prior x prod(likelihood x move) over every path of grid indices. Each step the index
/// dithers (three moves, probability (1 - h)/3 each, clamped at the ends) or, with switch
/// probability `h` > 0, jumps to any of the n points (h/n each): the hidden Markov model the
/// switching filters assume (`h = 0`: the paper's dithering alone, three moves a step).
fn brute_force(
    model: &MergePomdp,
    n: usize,
    m: usize,
    h: f64,
    obs: &[MergeObs],
    jerks: &[f64],
) -> Vec<f64> {
    let steps = obs.len() - 1;
    let moves = if h > 0.0 { 3 + n } else { 3 };
    let mut post = vec![0.0; n];
    let paths = moves.pow(steps as u32);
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
                let mv = k % moves;
                k /= moves;
                (i, p) = match mv {
                    0 => (i.saturating_sub(m), p * (1.0 - h) / 3.0),
                    1 => (i, p * (1.0 - h) / 3.0),
                    2 => ((i + m).min(n - 1), p * (1.0 - h) / 3.0),
                    jump => (jump - 3, p * h / n as f64),
                };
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
        let reference = brute_force(&model, 11, 2, 0.0, &obs, &jerks);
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

#[test]
fn switching_grid_filter_equals_brute_force_bayes_on_a_small_grid() {
    let mut cfg = Config::default();
    cfg.planner.search.max_queries = Some(100);
    cfg.filter = FilterSection {
        kind: EstimatorKind::Grid,
        grid_points: 11,
        dither: 0.2,
        switch_rate: 1.0,
        ..FilterSection::default()
    };
    let model = MergePomdp::for_filter(&cfg.agent()).unwrap();
    let h = cfg.filter.switch_probability(model.dt);
    assert!((h - (1.0 - (-0.2f64).exp())).abs() < 1e-15);
    let mut without = cfg.filter.clone();
    without.switch_rate = 0.0;
    for (c, seed) in [(1.0, 11u64), (0.0, 12)] {
        let rows = record(&cfg, c, seed);
        let obs: Vec<MergeObs> = rows[8..14].iter().map(|r| r.observation()).collect();
        let jerks: Vec<f64> = rows[8..14].iter().map(|r| r.jerk).collect();
        let mut g = GridEstimator::new(&cfg.filter, &obs[0]).unwrap();
        let mut g0 = GridEstimator::new(&without, &obs[0]).unwrap();
        for t in 1..obs.len() {
            g.update(&model, jerks[t - 1], &obs[t]);
            g0.update(&model, jerks[t - 1], &obs[t]);
        }
        let reference = brute_force(&model, 11, 2, h, &obs, &jerks);
        // 14^5 paths per start point: their sum rounds a little more than the plain grid's.
        for (a, b) in g.probabilities().iter().zip(&reference) {
            assert!((a - b).abs() < 1e-10, "c = {c}: {a} vs {b}");
        }
        // The switches are seen: the posterior differs from the fixed-c filter's.
        let tv = total_variation(g.probabilities(), g0.probabilities());
        assert!(
            tv > 0.01,
            "c = {c}: switching changed the posterior by TV {tv}"
        );
    }
}

/// Histogram of weighted values of c on 21 bins centred on the dithering lattice k / 20
/// (edges at odd multiples of 0.025). A likelihood sharper than the grid spacing, as on
/// these traces near c = 1, leaves mass on lattice points, which bins with edges on the
/// lattice would split at random between neighbours (a particle at 0.9499 and a grid point
/// at 0.95 in different bins); centred bins keep such mass together.
fn lattice_histogram(points: impl Iterator<Item = (f64, f64)>, out: &mut Vec<f64>) {
    out.clear();
    out.resize(21, 0.0);
    let mut total = 0.0;
    for (c, w) in points {
        out[((c * 20.0).round() as usize).min(20)] += w;
        total += w;
    }
    for x in out.iter_mut() {
        *x /= total;
    }
}

fn pf_points(pf: &ParticleEstimator) -> impl Iterator<Item = (f64, f64)> + '_ {
    let b = pf.belief();
    b.particles()
        .iter()
        .map(|p| p.c)
        .zip(b.weights().iter().copied())
}

fn grid_points(g: &GridEstimator) -> impl Iterator<Item = (f64, f64)> + '_ {
    g.probabilities()
        .iter()
        .enumerate()
        .map(|(i, &p)| (g.point(i), p))
}

/// A trial in the built-in world whose trailing driver changes its mind: c0 until the
/// ego's time to the merge point first drops below a time drawn from U(0, 3) s, then
/// 1 - c0. The ego holds its speed (jerk 0), so the filters' propagation of the ego is
/// exact. Returns the observations, the jerks and the switch step.
fn switching_trace(cfg: &Config, c0: f64, seed: u64) -> (Vec<MergeObs>, Vec<f64>, usize) {
    use rand::RngExt;
    use traffic::world::{EgoCommand, World};
    let mut w = World::new(&cfg.traffic(), c0, seed).unwrap();
    let at = Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x5157).random_range(0.0..3.0);
    let (mut obs, mut jerks) = (vec![MergeObs::from(w.observation())], Vec::new());
    let mut switched = None;
    while !w.is_done() {
        let e = w.snapshot().ego;
        if switched.is_none() && traffic::cidm::ttm(e.s, e.v) <= at {
            w.set_cooperation(1.0 - c0).unwrap();
            switched = Some(obs.len() - 1);
        }
        w.step_planner(EgoCommand::Jerk(0.0));
        obs.push(MergeObs::from(w.observation()));
        jerks.push(0.0);
    }
    (
        obs,
        jerks,
        switched.expect("the ego reaches the merge point"),
    )
}

/// 10 trials switching 1 -> 0 and 10 switching 0 -> 1 in the 3 s before the ego reaches the
/// merge point: with the same switch rate, the particle filter (K = 2000) stays within 0.05
/// of the grid filter's posterior mean and within total variation 0.1 on 21 bins at every
/// step ([`lattice_histogram`]), and the switch moves the grid's posterior toward the new c.
#[test]
fn switching_particle_filter_agrees_with_switching_grid_filter() {
    let cfg = Config::default();
    let mut fcfg = cfg.filter.clone();
    fcfg.particles = 2000;
    fcfg.switch_rate = 0.5;
    let model = MergePomdp::for_filter(&cfg.agent()).unwrap();
    let cases: Vec<(f64, u64)> = (0..10u64)
        .flat_map(|k| [(1.0, 300 + k), (0.0, 400 + k)])
        .collect();
    let results: Vec<(f64, u64, f64, f64, f64, usize)> = cases
        .par_iter()
        .map(|&(c0, seed)| {
            let (obs, jerks, at) = switching_trace(&cfg, c0, seed);
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            let mut pf = ParticleEstimator::new(&fcfg, &obs[0], &mut rng).unwrap();
            let mut grid = GridEstimator::new(&fcfg, &obs[0]).unwrap();
            let (mut worst_mean, mut worst_tv) = (0.0f64, 0.0f64);
            let (mut hp, mut hg) = (Vec::new(), Vec::new());
            let mut at_switch = 0.5;
            for t in 1..obs.len() {
                pf.update(&model, jerks[t - 1], &obs[t], &mut rng);
                grid.update(&model, jerks[t - 1], &obs[t]);
                if t == at {
                    at_switch = grid.estimate().mean;
                }
                worst_mean = worst_mean.max((pf.estimate().mean - grid.estimate().mean).abs());
                lattice_histogram(pf_points(&pf), &mut hp);
                lattice_histogram(grid_points(&grid), &mut hg);
                let tv = total_variation(&hp, &hg);
                worst_tv = worst_tv.max(tv);
            }
            // How far the posterior mean moved toward the new c after the switch.
            let moved = (grid.estimate().mean - at_switch) * (1.0 - 2.0 * c0);
            (c0, seed, worst_mean, worst_tv, moved, obs.len())
        })
        .collect();
    let mut worst = (0.0f64, 0.0f64);
    let mut toward = 0;
    for &(c0, seed, m, tv, moved, n) in &results {
        println!(
            "c {c0} -> {}, seed {seed}: {n} steps, worst |mean diff| {m:.4}, worst TV {tv:.4}, \
             moved {moved:+.3} toward the new c",
            1.0 - c0
        );
        worst.0 = worst.0.max(m);
        worst.1 = worst.1.max(tv);
        toward += usize::from(moved > 0.1);
    }
    println!(
        "worst over 20 traces: |mean diff| {:.4}, TV {:.4}; {toward} of 20 moved toward the new c",
        worst.0, worst.1
    );
    assert!(worst.0 <= 0.05, "mean difference {}", worst.0);
    assert!(worst.1 <= 0.1, "total variation {}", worst.1);
    assert!(toward >= 10, "only {toward} of 20 traces show the switch");
}
