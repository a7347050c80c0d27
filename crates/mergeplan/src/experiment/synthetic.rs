//! The dry-run trial: a stand-in for the simulation that tests the harness and a study's
//! layout (sharding, resume, combining shards) in seconds.

use crate::experiment_config::splitmix64;
use crate::record::{EstimatePoint, StrategyName, TrialOutput, TrialRecord, TrialSpec};
use rand::RngExt;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

pub use crate::store::DRY_RUN_KEY;

/// The failure of a stand-in trial chosen to fail ([`synthetic_trial_failing`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("stand-in failure of a dry run (trial {trial_id}: --dry-run-failures)")]
pub struct StandInFailure {
    /// The trial that failed.
    pub trial_id: u64,
}

/// [`synthetic_trial`], failing a `fraction` of the trials (each with its trial id, the same
/// ones at every call): tests how a study's scripts meet failed trials, recorded, counted
/// and retried by `--resume`.
///
/// ```
/// use mergeplan::experiment::synthetic_trial_failing;
/// use mergeplan::experiment_config::{plan_trials, ExperimentConfig};
/// let exp = ExperimentConfig { trials: 100, ..ExperimentConfig::default() };
/// let trial = synthetic_trial_failing(0.25);
/// let failed = plan_trials(&exp).iter().filter(|s| trial(s).is_err()).count();
/// assert!((100..=150).contains(&failed), "{failed} of 500"); // 125 expected
/// assert!(plan_trials(&exp).iter().all(|s| synthetic_trial_failing(0.0)(s).is_ok()));
/// ```
pub fn synthetic_trial_failing(
    fraction: f64,
) -> impl Fn(&TrialSpec) -> Result<TrialOutput, StandInFailure> + Sync {
    move |spec| {
        // The top 53 bits of a hash of the trial id: uniform on [0, 1).
        let u = (splitmix64(spec.trial_id, 0x5eed) >> 11) as f64 / (1u64 << 53) as f64;
        if u < fraction {
            return Err(StandInFailure {
                trial_id: spec.trial_id,
            });
        }
        let Ok(out) = synthetic_trial(spec);
        Ok(out)
    }
}

/// A stand-in trial function for testing the harness and dry-running a study layout: it
/// runs no simulation, but returns values of the right kind and rough size, deterministic in
/// the spec (shaped after the paper: `fixed1` and `sidm` brake hard against c = 0, `learned`
/// returns an estimation trace that converges towards the true c).
pub fn synthetic_trial(spec: &TrialSpec) -> Result<TrialOutput, std::convert::Infallible> {
    let strategy_index = StrategyName::EVERY
        .iter()
        .position(|s| *s == spec.strategy)
        .unwrap_or(0) as u64;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(splitmix64(spec.seed, strategy_index));
    let coop = spec.c_true >= 0.5;
    let p_brake = match (spec.strategy, coop) {
        (StrategyName::Fixed1, false) => 0.652,
        (StrategyName::Fixed1, true) => 0.004,
        (StrategyName::Sidm, false) => 1.0,
        (StrategyName::Sidm, true) => 0.04,
        _ => 0.0,
    };
    // One draw stands for both indicators: in a stand-in, a close approach is braked for.
    let close_approach = rng.random_bool(p_brake);
    let close_approach_time = close_approach.then(|| rng.random_range(4.0..8.0));
    let min_ttc = if close_approach {
        rng.random_range(0.5..3.0)
    } else if rng.random_bool(0.25) {
        f64::INFINITY
    } else {
        rng.random_range(4.0..30.0)
    };
    let base_ttm = match (spec.strategy, coop) {
        (StrategyName::Sidm, _) => 8.5,
        (StrategyName::Fixed0, _) | (_, false) => 6.4,
        _ => 7.0,
    };
    let time_to_merge = (!rng.random_bool(0.02)).then(|| base_ttm + rng.random_range(-0.6..0.6));
    let steps = 80u32;
    let estimates = if spec.strategy.is_learned() {
        let target = if coop { 0.85 } else { 0.12 };
        (0..=steps / 2)
            .map(|i| {
                let t = i as f64 * 0.2;
                let w = (-t / 1.5).exp();
                let mean = target + (0.5 - target) * w + rng.random_range(-0.02..0.02);
                let half = 0.05 + 0.4 * w;
                EstimatePoint {
                    time: t,
                    mean: mean.clamp(0.0, 1.0),
                    q05: (mean - half).clamp(0.0, 1.0),
                    q95: (mean + half).clamp(0.0, 1.0),
                    driver: None,
                }
            })
            .collect()
    } else {
        Vec::new()
    };
    let plan_ms_median = if spec.strategy == StrategyName::Sidm {
        0.01
    } else {
        rng.random_range(40.0..60.0)
    };
    let collision = close_approach && rng.random_bool(0.01);
    let record = TrialRecord {
        close_approach,
        close_approach_time,
        hard_brake: close_approach,
        hard_brake_time: close_approach_time,
        failed_merge: false,
        collision,
        collision_with: collision.then(|| "ego-trailing".into()),
        min_ttc,
        min_ttc_projected_all: min_ttc.min(7.3),
        time_to_merge,
        discounted_return: -rng.random_range(20.0..60.0) - if close_approach { 100.0 } else { 0.0 },
        undiscounted_return: -rng.random_range(60.0..120.0),
        max_abs_accel: rng.random_range(0.5..3.0),
        max_abs_jerk: rng.random_range(0.3..0.6),
        final_c_estimate: estimates.last().map(|p| p.mean),
        plan_ms_median,
        plan_ms_max: plan_ms_median * rng.random_range(1.2..2.5),
        iterations_mean: if spec.strategy == StrategyName::Sidm {
            0.0
        } else {
            1000.0
        },
        steps,
        ..TrialRecord::new(spec)
    };
    Ok(TrialOutput {
        record,
        estimates,
        warnings: Vec::new(),
    })
}
