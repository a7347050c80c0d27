//! The cooperation estimator alone, on observations and jerks supplied from outside: the
//! learned agent's own estimator ([`merge_planner::strategy::Agent::observe`]), so that a
//! user's world (recorded data, SUMO through Python TraCI, another simulator) gets the
//! posterior over c, and over the driver's parameters with `[driver] learn`, that the
//! planner would plan with.

use merge_planner::driver::DriverPoint;
use merge_planner::strategy::Agent;
use merge_planner::strategy_name::StrategyName;
use mergeplan::config::Config;
use rand_xoshiro::Xoshiro256PlusPlus;
use traffic::rng::TrialStreams;

/// The estimates after one observation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimateStep {
    /// Posterior mean of c.
    pub c_mean: f64,
    /// Its 5 % quantile.
    pub c_q05: f64,
    /// Its 95 % quantile.
    pub c_q95: f64,
    /// The driver's parameters (mean, 5 % and 95 % quantiles; NaN where not learned).
    pub driver: Option<DriverPoint>,
}

/// An estimator of the trailing driver's cooperation.
pub struct EstimatorCore {
    agent: Agent,
    rng: Xoshiro256PlusPlus,
    started: bool,
}

impl EstimatorCore {
    /// The estimator of `strategy` (`learned`: the paper's, or the joint one with
    /// `[driver] learn`; `learned_switching`: the switching one of `filter.switch_rate`)
    /// with `cfg`'s `[filter]`, drawing on the `strategy` stream of trial seed `seed`.
    pub fn new(cfg: &Config, strategy: &str, seed: u64) -> Result<Self, String> {
        let s: StrategyName = strategy.parse().map_err(|e| format!("{e}"))?;
        if !s.is_learned() {
            return Err(format!(
                "strategy {s} has no estimator; an estimator is learned or learned_switching"
            ));
        }
        cfg.validate().map_err(|e| e.to_string())?;
        cfg.check_switch_rate(&[s]).map_err(|e| e.to_string())?;
        let agent = Agent::new(&cfg.agent(), s, f64::NAN).map_err(|e| e.to_string())?;
        Ok(EstimatorCore {
            agent,
            rng: TrialStreams::new(seed).strategy,
            started: false,
        })
    }

    /// Updates on `obs` (the environment's 7 numbers), the ego having held `jerk` since the
    /// previous observation (ignored at the first observation, which starts the estimator;
    /// required after it).
    pub fn update(&mut self, obs: [f64; 7], jerk: Option<f64>) -> Result<EstimateStep, String> {
        let last = if self.started {
            match jerk {
                Some(j) if j.is_finite() => Some(j),
                Some(j) => return Err(format!("jerk = {j}: expected a finite number")),
                None => {
                    return Err(
                        "jerk: the jerk the ego held since the previous observation is needed \
                         after the first update"
                            .into(),
                    );
                }
            }
        } else {
            None
        };
        let o = crate::env::obs_from_vector(obs);
        let (e, driver) = self.agent.observe(&o, last, &mut self.rng);
        self.started = true;
        let e = e.expect("learned strategies estimate");
        Ok(EstimateStep {
            c_mean: e.mean,
            c_q05: e.q05,
            c_q95: e.q95,
            driver,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use merge_planner::estimator::GridEstimator;
    use merge_planner::model::MergePomdp;

    /// The observations of a trial of `strategy` and the jerk held after each (0 once the
    /// planner's episode is over, as the agent passes its estimator).
    fn drive(cfg: &Config, strategy: StrategyName, c: f64, seed: u64) -> Vec<([f64; 7], f64)> {
        let spec = mergeplan::record::TrialSpec {
            strategy,
            c_true: c,
            trial_id: 0,
            seed,
        };
        let rows = mergeplan::trial::run_trial(cfg, &spec, true)
            .unwrap()
            .trace
            .unwrap();
        rows.iter()
            .map(|r| {
                let o = crate::env::obs_vector(&r.observation());
                (o, if r.jerk.is_nan() { 0.0 } else { r.jerk })
            })
            .collect()
    }

    #[test]
    fn the_particle_estimate_follows_the_exact_grid_filter() {
        // On trials of the fixed strategies, as the filter's own check against the grid
        // (crates/mergeplan/tests/model/filter.rs), with the default 500 particles.
        let cfg = Config::default();
        let model = MergePomdp::for_filter(&cfg.agent()).unwrap();
        let (mut worst, mut total, mut n) = (0.0f64, 0.0, 0usize);
        let cases = [
            (StrategyName::Fixed1, 1.0, 3),
            (StrategyName::Fixed1, 0.0, 3),
            (StrategyName::Fixed0, 1.0, 8),
            (StrategyName::Fixed0, 0.0, 8),
        ];
        for (strategy, c, seed) in cases {
            let steps = drive(&cfg, strategy, c, seed);
            let mut est = EstimatorCore::new(&cfg, "learned", seed).unwrap();
            let first = &steps[0].0;
            let o = |x: &[f64; 7]| crate::env::obs_from_vector(*x);
            let mut grid = GridEstimator::new(&cfg.agent().filter, &o(first)).unwrap();
            let mut last = None;
            for (i, (obs, jerk)) in steps.iter().enumerate() {
                let p = est.update(*obs, last).unwrap();
                if let Some(j) = last {
                    grid.update(&model, j, &o(obs));
                }
                let g = grid.estimate();
                let d = (p.c_mean - g.mean).abs();
                worst = worst.max(d);
                total += d;
                n += 1;
                assert!(p.c_q05 <= p.c_mean && p.c_mean <= p.c_q95, "step {i}");
                last = Some(*jerk);
            }
        }
        let mean = total / n as f64;
        // The bound of the filter's own check; here about 0.006 on average, 0.02 at worst.
        assert!(
            worst <= 0.05,
            "worst |particle - grid| = {worst} (mean {mean}, {n} steps)"
        );
    }

    #[test]
    fn the_same_seed_gives_the_same_estimates_and_bad_input_is_refused() {
        let cfg = Config::default();
        let steps = drive(&cfg, StrategyName::Fixed1, 0.0, 5);
        let run = |seed| {
            let mut e = EstimatorCore::new(&cfg, "learned", seed).unwrap();
            let mut last = None;
            steps
                .iter()
                .map(|(o, j)| {
                    let s = e.update(*o, last).unwrap().c_mean;
                    last = Some(*j);
                    s
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(run(1), run(1));
        assert_ne!(run(1), run(2));
        let mut e = EstimatorCore::new(&cfg, "learned", 1).unwrap();
        e.update(steps[0].0, None).unwrap();
        assert!(e.update(steps[1].0, None).unwrap_err().contains("jerk"));
        assert!(e.update(steps[1].0, Some(f64::NAN)).is_err());
        let err = |s| EstimatorCore::new(&cfg, s, 1).err().expect("refused");
        assert!(err("fixed0").contains("no estimator"));
        assert!(err("learned_switching").contains("switch_rate"));
    }
}
